/* Run report core (tools/report.h). */
#include "tools/report.h"

#include <glib.h>
#include <math.h>
#include <string.h>

#include "common/hil_math.h"
#include "common/hil_node.h" /* HIL_REJECT_N: heartbeat_t.rejects */
#include "tools/plot.h"

typedef struct channel_stats {
    long n, n_bad;
    int64_t first_utime, last_utime;
} channel_stats_t;

typedef struct proc_stats {
    char *name;
    int8_t state;
    int64_t msgs_in, msgs_out;
    int64_t rejects[HIL_REJECT_N];
    char *detail;
} proc_stats_t;

/* Time series are GArrays of doubles, one per quantity. */
enum { TRUTH_T, TRUTH_COM, TRUTH_PLIN, TRUTH_HDRIFT, TRUTH_W0X, TRUTH_W0Y, TRUTH_W0Z, TRUTH_N };
enum { JS_T, JS_RATE0, JS_ERR0 = JS_RATE0 + 6, JS_N = JS_ERR0 + 6 };
enum { GY_T, GY_X, GY_Y, GY_Z, GY_N };
enum { CT_T, CT_DP0, CT_DPHI0 = CT_DP0 + 3, CT_CHI = CT_DPHI0 + 3, CT_DIST, CT_N };
enum { ES_T, ES_DM0, ES_DB0, ES_N = ES_DB0 + 3 };

struct report {
    GHashTable *channels; /* name -> channel_stats_t */
    GHashTable *procs;    /* name -> proc_stats_t */
    GArray *truth[TRUTH_N], *js[JS_N], *gy[GY_N], *ct[CT_N], *es[ES_N];
    int have_h0, have_com0;
    hil_vec3_t h0, com0;
    double com_drift, p_lin_max, h_drift, h_max;
    long watchdog_samples, limit_samples, js_samples;
    double track_sq;
    long track_n;
    int have_truth_params;
    double m0_true;
    double b0_true[3];
    int64_t t0;
    int have_t0;
    long cmd_count;
};

static GArray *series_new(void)
{
    return g_array_new(FALSE, FALSE, sizeof(double));
}
static void push(GArray *a, double v)
{
    g_array_append_val(a, v);
}

static void proc_free(gpointer p)
{
    proc_stats_t *s = p;
    g_free(s->name);
    g_free(s->detail);
    g_free(s);
}

report_t *report_create(void)
{
    report_t *r = g_new0(report_t, 1);
    r->channels = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    r->procs = g_hash_table_new_full(g_str_hash, g_str_equal, NULL, proc_free);
    for (int i = 0; i < TRUTH_N; i++)
        r->truth[i] = series_new();
    for (int i = 0; i < JS_N; i++)
        r->js[i] = series_new();
    for (int i = 0; i < GY_N; i++)
        r->gy[i] = series_new();
    for (int i = 0; i < CT_N; i++)
        r->ct[i] = series_new();
    for (int i = 0; i < ES_N; i++)
        r->es[i] = series_new();
    r->com_drift = r->p_lin_max = r->h_drift = -1.0;
    return r;
}

void report_destroy(report_t *r)
{
    if (!r)
        return;
    g_hash_table_destroy(r->channels);
    g_hash_table_destroy(r->procs);
    GArray **all[] = {r->truth, r->js, r->gy, r->ct, r->es};
    int counts[] = {TRUTH_N, JS_N, GY_N, CT_N, ES_N};
    for (int g = 0; g < 5; g++)
        for (int i = 0; i < counts[g]; i++)
            g_array_free(all[g][i], TRUE);
    g_free(r);
}

void report_set_truth(report_t *r, double m0, const double b0_B[3])
{
    r->have_truth_params = 1;
    r->m0_true = m0;
    memcpy(r->b0_true, b0_B, sizeof r->b0_true);
}

/* Seconds since the first event of the run. */
static double rel_t(report_t *r, int64_t utime)
{
    if (!r->have_t0) {
        r->t0 = utime;
        r->have_t0 = 1;
    }
    return (double)(utime - r->t0) * 1e-6;
}

void report_count(report_t *r, const char *channel, int64_t utime, int decoded)
{
    channel_stats_t *s = g_hash_table_lookup(r->channels, channel);
    if (!s) {
        s = g_new0(channel_stats_t, 1);
        s->first_utime = utime;
        g_hash_table_insert(r->channels, g_strdup(channel), s);
    }
    s->n++;
    if (!decoded)
        s->n_bad++;
    s->last_utime = utime;
}

void report_add_truth(report_t *r, const hil_plant_truth_t *m)
{
    hil_vec3_t com = hil_v3_load(m->com_I), h = hil_v3_load(m->h_ang_I), p = hil_v3_load(m->p_lin_I);
    if (!r->have_com0) {
        r->com0 = com;
        r->h0 = h;
        r->have_com0 = 1;
    }
    double dc = hil_v3_norm(hil_v3_sub(com, r->com0));
    double dh = hil_v3_norm(hil_v3_sub(h, r->h0));
    double pl = hil_v3_norm(p);
    r->com_drift = fmax(r->com_drift, dc);
    r->h_drift = fmax(r->h_drift, dh);
    r->p_lin_max = fmax(r->p_lin_max, pl);
    r->h_max = fmax(r->h_max, hil_v3_norm(h));
    push(r->truth[TRUTH_T], rel_t(r, m->utime));
    push(r->truth[TRUTH_COM], dc);
    push(r->truth[TRUTH_PLIN], pl);
    push(r->truth[TRUTH_HDRIFT], dh);
    for (int i = 0; i < 3; i++)
        push(r->truth[TRUTH_W0X + i], m->omega0_B[i]);
}

void report_add_joint_state(report_t *r, const hil_joint_state_t *m)
{
    push(r->js[JS_T], rel_t(r, m->utime));
    for (int i = 0; i < 6; i++) {
        double e = m->theta_dot[i] - m->theta_dot_cmd[i];
        push(r->js[JS_RATE0 + i], m->theta_dot[i]);
        push(r->js[JS_ERR0 + i], e);
        r->track_sq += e * e;
        r->track_n++;
    }
    r->js_samples++;
    if (m->watchdog)
        r->watchdog_samples++;
    if (m->limit_flags)
        r->limit_samples++;
}

void report_add_joint_cmd(report_t *r, const hil_joint_cmd_t *m)
{
    (void)rel_t(r, m->utime);
    r->cmd_count++;
}

void report_add_gyro(report_t *r, const hil_gyro_t *m)
{
    push(r->gy[GY_T], rel_t(r, m->utime));
    for (int i = 0; i < 3; i++)
        push(r->gy[GY_X + i], m->omega_B[i]);
}

void report_add_heartbeat(report_t *r, const hil_heartbeat_t *m)
{
    proc_stats_t *s = g_hash_table_lookup(r->procs, m->name);
    if (!s) {
        s = g_new0(proc_stats_t, 1);
        s->name = g_strdup(m->name);
        g_hash_table_insert(r->procs, s->name, s);
    }
    s->state = m->state;
    s->msgs_in = m->msgs_in;
    s->msgs_out = m->msgs_out;
    memcpy(s->rejects, m->rejects, sizeof s->rejects);
    g_free(s->detail);
    s->detail = g_strdup(m->detail);
}

void report_add_controller(report_t *r, const hil_controller_status_t *m)
{
    push(r->ct[CT_T], rel_t(r, m->utime));
    for (int i = 0; i < 3; i++) {
        push(r->ct[CT_DP0 + i], m->dP_I[i]);
        push(r->ct[CT_DPHI0 + i], m->dPhi_I[i] * 180.0 / M_PI);
    }
    push(r->ct[CT_CHI], hil_v3_norm(hil_v3_load(m->dPhi_I)) * 180.0 / M_PI);
    push(r->ct[CT_DIST], hil_v3_norm(hil_v3_load(m->dP_I)));
}

void report_add_estimate(report_t *r, const hil_mass_estimate_t *m)
{
    if (!r->have_truth_params)
        return;
    push(r->es[ES_T], rel_t(r, m->utime));
    push(r->es[ES_DM0], m->m0 - r->m0_true); /* Eq. 60 */
    for (int i = 0; i < 3; i++)
        push(r->es[ES_DB0 + i], (m->b0_B[i] - r->b0_true[i]) * 1000.0);
}

double report_com_drift(const report_t *r)
{
    return r->com_drift;
}
double report_max_linear_momentum(const report_t *r)
{
    return r->p_lin_max;
}
double report_angular_momentum_drift(const report_t *r)
{
    return r->h_drift;
}

static const double *data(GArray *a)
{
    return (const double *)(void *)a->data;
}

/* One figure: series g[idx[k]] against g[t]; skipped when there is no data. */
static int figure(const char *dir, const char *file, const char *title, const char *ylabel, GArray *t,
                  GArray *const *ys, const char *const *labels, int n, int *written)
{
    if (t->len == 0)
        return 0;
    hil_plot_t *p = hil_plot_create(900, 420, title, "time (s)", ylabel);
    for (int k = 0; k < n; k++)
        hil_plot_add(p, labels[k], data(t), data(ys[k]), (int)t->len);
    char *path = g_build_filename(dir, file, NULL);
    int rc = hil_plot_write_png(p, path);
    g_free(path);
    hil_plot_destroy(p);
    if (rc != 0)
        return -1;
    (*written)++;
    return 0;
}

int report_write_figures(report_t *r, const char *dir)
{
    int n = 0;
    static const char *const joints[] = {"joint 1", "joint 2", "joint 3", "joint 4", "joint 5", "joint 6"};
    static const char *const xyz[] = {"x", "y", "z"};
    if (figure(dir, "joint_rates.png", "Joint rates (JOINT_STATE)", "rad/s", r->js[JS_T], &r->js[JS_RATE0], joints, 6,
               &n) ||
        figure(dir, "joint_tracking.png", "Joint rate tracking error (measured - set point)", "rad/s", r->js[JS_T],
               &r->js[JS_ERR0], joints, 6, &n) ||
        figure(dir, "base_rate.png", "Carrier angular rate in B (truth)", "rad/s", r->truth[TRUTH_T],
               &r->truth[TRUTH_W0X], xyz, 3, &n) ||
        figure(dir, "gyro.png", "Gyro rate in B (measured)", "rad/s", r->gy[GY_T], &r->gy[GY_X], xyz, 3, &n))
        return -1;
    static const char *const com[] = {"|r_g(t) - r_g(0)|"};
    static const char *const hd[] = {"|h(t) - h(0)|"};
    if (figure(dir, "com_drift.png", "System centroid drift", "m", r->truth[TRUTH_T], &r->truth[TRUTH_COM], com, 1,
               &n) ||
        figure(dir, "angular_momentum_drift.png", "Angular momentum drift about the centroid", "N m s",
               r->truth[TRUTH_T], &r->truth[TRUTH_HDRIFT], hd, 1, &n))
        return -1;
    /* The paper's Figures 7 and 8, when the run had a controller. */
    static const char *const dp[] = {"dP x", "dP y", "dP z"};
    static const char *const dphi[] = {"dPhi x", "dPhi y", "dPhi z"};
    static const char *const dm[] = {"m0_hat - m0"};
    static const char *const db[] = {"b0x", "b0y", "b0z"};
    if (figure(dir, "fig7a_position_error.png", "Closed-loop position error (Fig. 7a)", "m", r->ct[CT_T],
               &r->ct[CT_DP0], dp, 3, &n) ||
        figure(dir, "fig7b_angle_error.png", "Closed-loop angle error (Fig. 7b)", "deg", r->ct[CT_T], &r->ct[CT_DPHI0],
               dphi, 3, &n) ||
        figure(dir, "fig8a_m0_error.png", "Estimation error of m0 (Fig. 8a)", "kg", r->es[ES_T], &r->es[ES_DM0], dm, 1,
               &n) ||
        figure(dir, "fig8b_b0_error.png", "Estimation error of b0 (Fig. 8b)", "mm", r->es[ES_T], &r->es[ES_DB0], db, 3,
               &n))
        return -1;
    return n;
}

static gint str_cmp(gconstpointer a, gconstpointer b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

void report_print_summary(const report_t *r, FILE *out)
{
    fprintf(out, "channels (rates in message time):\n");
    GList *keys = g_list_sort(g_hash_table_get_keys(r->channels), (GCompareFunc)strcmp);
    for (GList *k = keys; k; k = k->next) {
        const channel_stats_t *s = g_hash_table_lookup(r->channels, k->data);
        double span = (double)(s->last_utime - s->first_utime) * 1e-6;
        fprintf(out, "  %-18s %8ld msgs  %8.1f Hz  %ld undecodable\n", (const char *)k->data, s->n,
                span > 0 ? (double)(s->n - 1) / span : 0.0, s->n_bad);
    }
    g_list_free(keys);

    if (r->truth[TRUTH_T]->len) {
        double dur = g_array_index(r->truth[TRUTH_T], double, r->truth[TRUTH_T]->len - 1);
        fprintf(out, "plant:\n");
        fprintf(out, "  truth_duration_s: %.3f\n", dur);
        fprintf(out, "  com_drift_m: %.3e\n", r->com_drift);
        fprintf(out, "  linear_momentum_max_Ns: %.3e\n", r->p_lin_max);
        fprintf(out, "  angular_momentum_drift_Nms: %.3e\n", r->h_drift);
    }
    if (r->js_samples) {
        fprintf(out, "joints:\n");
        fprintf(out, "  rate_tracking_rms_rad_s: %.3e\n", r->track_n ? sqrt(r->track_sq / (double)r->track_n) : 0.0);
        fprintf(out, "  watchdog_fraction: %.3f\n", (double)r->watchdog_samples / (double)r->js_samples);
        fprintf(out, "  limit_flag_fraction: %.3f\n", (double)r->limit_samples / (double)r->js_samples);
        fprintf(out, "  joint_cmds: %ld\n", r->cmd_count);
    }
    if (r->ct[CT_T]->len) {
        unsigned last = r->ct[CT_T]->len - 1;
        fprintf(out, "capture:\n");
        fprintf(out, "  final_position_error_m: %.4f\n", g_array_index(r->ct[CT_DIST], double, last));
        fprintf(out, "  final_angle_error_deg: %.3f\n", g_array_index(r->ct[CT_CHI], double, last));
    }
    if (r->es[ES_T]->len) {
        unsigned last = r->es[ES_T]->len - 1;
        fprintf(out, "estimate:\n");
        fprintf(out, "  final_m0_error_kg: %.3f\n", g_array_index(r->es[ES_DM0], double, last));
        fprintf(out, "  final_b0_error_mm: %.2f %.2f %.2f\n", g_array_index(r->es[ES_DB0], double, last),
                g_array_index(r->es[ES_DB0 + 1], double, last), g_array_index(r->es[ES_DB0 + 2], double, last));
    }

    GPtrArray *names = g_ptr_array_new();
    GHashTableIter it;
    gpointer key, val;
    g_hash_table_iter_init(&it, r->procs);
    while (g_hash_table_iter_next(&it, &key, &val))
        g_ptr_array_add(names, key);
    g_ptr_array_sort(names, str_cmp);
    if (names->len)
        fprintf(out, "processes (last heartbeat):\n");
    static const char *const states[] = {"starting", "running", "safe", "stopping", "error"};
    for (unsigned i = 0; i < names->len; i++) {
        const proc_stats_t *s = g_hash_table_lookup(r->procs, g_ptr_array_index(names, i));
        int64_t rej = 0;
        for (int k = 0; k < HIL_REJECT_N; k++)
            rej += s->rejects[k];
        fprintf(out,
                "  %-14s %-8s in %-8" G_GINT64_FORMAT " out %-8" G_GINT64_FORMAT " rejects %" G_GINT64_FORMAT "%s%s\n",
                s->name, (s->state >= 0 && s->state < 5) ? states[s->state] : "?", s->msgs_in, s->msgs_out, rej,
                (s->detail && *s->detail) ? "  " : "", s->detail ? s->detail : "");
    }
    g_ptr_array_free(names, TRUE);
}
