/* hil-estimate: the online mass-property estimator (estimator.h) run over a
 * recorded log, with the log's own times (LCM eventlog API, no bus).
 *
 *   hil-estimate LOG [--method M] [--out FILE.csv] [--compare] ...
 *
 * Reads JOINT_STATE, GYRO and CAMERA_POSE, pairs them into samples with
 * est_asm_* and feeds each method's estimator with est_update, exactly as
 * hil-controller does live; writes the estimate history as CSV. --compare
 * checks the result against the MASS_ESTIMATE messages in the log.
 * Exit status: 0 ok; 1 --compare found a difference; 2 bad command line,
 * config or log.
 */
#include <errno.h>
#include <glib.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_node.h"
#include "common/hil_robot.h"
#include "estimator/est_msg.h"
#include "estimator/estimator.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_joint_state_t.h"

#define PROG "hil-estimate"

typedef struct run {
    est_t *est[EST_NMETHODS];
    int use[EST_NMETHODS];
    est_method_t in_use;
    FILE *csv;
    GArray *mine; /* hil_mass_estimate_t produced here (for --compare) */
    long rows;
    long decode_errors;
} run_t;

static void csv_header(FILE *f)
{
    fprintf(f, "t_s,method,status,skip_reason,in_use,gamma,m0,b0x_B,b0y_B,b0z_B,sigma_gamma,sigma_m0,sigma_b0x_B,"
               "sigma_b0y_B,sigma_b0z_B,cond_A,cond_A_raw,bound_rel,bound_m0,bound_b0,residual,n_samples,window_s,"
               "carrier_rot_rad\n");
}

static void csv_row(FILE *f, const est_estimate_t *e, int in_use)
{
    fprintf(f,
            "%.6f,%s,%s,%s,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
            "%.17g,%.17g,%d,%.6f,%.17g\n",
            e->t, est_method_name(e->method), est_status_name(e->status), est_skip_name(e->skip_reason), in_use,
            e->gamma, e->m0, e->b0_B.x, e->b0_B.y, e->b0_B.z, e->sigma_gamma, e->sigma_m0, e->sigma_b0_B[0],
            e->sigma_b0_B[1], e->sigma_b0_B[2], e->cond_A, e->cond_A_raw, e->bound_rel, e->bound_m0, e->bound_b0,
            e->residual, e->n_samples, e->window_s, e->carrier_rot_rad);
}

static int decode(const lcm_eventlog_event_t *ev, const hil_msg_type_t *type, void *msg)
{
    if (ev->datalen > INT32_MAX)
        return -1;
    return type->decode(ev->data, 0, (int)ev->datalen, msg) >= 0 ? 0 : -1;
}

static void feed_sample(run_t *r, const est_sample_t *s)
{
    for (int m = 0; m < EST_NMETHODS; m++) {
        if (!r->use[m])
            continue;
        est_estimate_t e;
        est_update(r->est[m], s, &e);
        if (r->csv)
            csv_row(r->csv, &e, m == (int)r->in_use);
        hil_mass_estimate_t msg;
        est_to_mass_estimate(&e, m == (int)r->in_use, 0, &msg);
        g_array_append_val(r->mine, msg);
        r->rows++;
    }
}

static int load_nominal(const char *path, double *m0, hil_vec3_t *b0)
{
    GError *err = NULL;
    hil_config_t *cfg = hil_config_load(path, &err);
    double b[3];
    if (!cfg || hil_config_get_double_in(cfg, "nominal", "m0", 1e-3, 1e9, m0, &err) != 0 ||
        hil_config_get_doubles(cfg, "nominal", "b0", b, 3, &err) != 0) {
        fprintf(stderr, PROG ": %s\n", err->message);
        g_error_free(err);
        hil_config_destroy(cfg);
        return -1;
    }
    /* only [nominal] is read: the rest of the scenario is the plant's and the controller's */
    *b0 = hil_v3_load(b);
    hil_config_destroy(cfg);
    return 0;
}

/* Compare the MASS_ESTIMATE messages of the log with ours: same (utime,
 * method) must carry the same numbers. Returns the number of differences. */
static long compare(const GArray *logged, const GArray *mine)
{
    long matched = 0, missing = 0, differ = 0;
    double dmax = 0.0;
    for (guint i = 0; i < logged->len; i++) {
        const hil_mass_estimate_t *a = &g_array_index(logged, hil_mass_estimate_t, i);
        const hil_mass_estimate_t *b = NULL;
        for (guint j = 0; j < mine->len && !b; j++) {
            const hil_mass_estimate_t *c = &g_array_index(mine, hil_mass_estimate_t, j);
            if (c->utime == a->utime && c->method == a->method)
                b = c;
        }
        if (!b) {
            missing++;
            continue;
        }
        matched++;
        double d = fabs(a->m0 - b->m0);
        for (int k = 0; k < 3; k++)
            d = fmax(d, fabs(a->b0_B[k] - b->b0_B[k]));
        dmax = fmax(dmax, d);
        if (a->m0 != b->m0 || memcmp(a->b0_B, b->b0_B, sizeof a->b0_B) != 0 || a->status != b->status ||
            a->gamma != b->gamma || a->n_samples != b->n_samples)
            differ++;
    }
    printf("compare: %u MASS_ESTIMATE in the log, %ld matched by (utime, method), %ld not reproduced, %ld differ "
           "(max |difference| %.3g)\n",
           logged->len, matched, missing, differ, dmax);
    return missing + differ;
}

int main(int argc, char **argv)
{
    g_autofree char *method = NULL, *out = NULL, *config = NULL, *frames_path = NULL, *robot_path = NULL,
                    *scenario = NULL;
    gboolean do_compare = FALSE;
    GOptionEntry entries[] = {
        {"method", 'm', 0, G_OPTION_ARG_STRING, &method, "paper, rls, integral or all (default all)", "M"},
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out, "write the estimate history as CSV to FILE (default: stdout)",
         "FILE.csv"},
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &config, "estimator config (default config/estimator.ini)", "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames_path,
         "hand-eye and mockup transforms (default config/frames.ini)", "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &robot_path, "robot (default config/robot/table1.ini)", "FILE"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &scenario,
         "scenario whose [nominal] m0, b0 start the estimator (Eq. 58; default config/scenario/paper.ini)", "FILE"},
        {"compare", 0, 0, G_OPTION_ARG_NONE, &do_compare,
         "check the result against the log's MASS_ESTIMATE messages (exit 1 on a difference)", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("LOG - the mass-property estimator over a recorded log");
    g_option_context_set_summary(
        ctx, "Runs the estimator of hil-controller (estimator/estimator.h; Li, Wang, Liu 2016, Section 3.4)\n"
             "over an lcm-logger LOG with the log's own times: JOINT_STATE, GYRO and CAMERA_POSE are paired\n"
             "into samples exactly as hil-controller pairs them, and every selected method is updated.");
    g_option_context_set_description(
        ctx, "Output: one CSV row per method per camera sample: t_s, method, status, skip_reason, in_use,\n"
             "gamma [1/kg], m0 [kg], b0_B [m], the Cramer-Rao sigmas, cond(A), the Appendix A bounds,\n"
             "residual, n_samples, window_s, carrier_rot_rad. With --out a per-method summary goes to stdout.\n"
             "Exit status: 0 ok, 1 --compare found a difference, 2 bad command line, config or log.\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2) {
        fprintf(stderr, PROG ": %s\n", err ? err->message : "expected exactly one LOG argument (see --help)");
        return 2;
    }
    run_t r;
    memset(&r, 0, sizeof r);
    if (!method || strcmp(method, "all") == 0) {
        for (int m = 0; m < EST_NMETHODS; m++)
            r.use[m] = 1;
    } else {
        int m = est_method_from_name(method);
        if (m < 0) {
            fprintf(stderr, PROG ": --method: expected paper, rls, integral or all, got '%s'\n", method);
            return 2;
        }
        r.use[m] = 1;
    }

    /* configuration */
    hil_robot_t robot;
    est_frames_t frames;
    est_config_t ecfg[EST_NMETHODS];
    double gap = 0.0, m0_nom = 0.0;
    hil_vec3_t b0_nom;
    {
        GError *e = NULL;
        if (hil_robot_load(robot_path ? robot_path : "config/robot/table1.ini", &robot, &e) != 0) {
            fprintf(stderr, PROG ": %s\n", e->message);
            g_error_free(e);
            return 2;
        }
        hil_config_t *fc = hil_config_load(frames_path ? frames_path : "config/frames.ini", &e);
        if (!fc || est_frames_load(fc, &frames, &e) != 0 || hil_config_finish(fc, &e) != 0) {
            fprintf(stderr, PROG ": %s\n", e->message);
            g_error_free(e);
            hil_config_destroy(fc);
            return 2;
        }
        hil_config_destroy(fc);
        hil_config_t *cc = hil_config_load(config ? config : "config/estimator.ini", &e);
        int bad = !cc || est_config_method_in_use(cc, &r.in_use, &e) != 0;
        for (int m = 0; m < EST_NMETHODS && !bad; m++)
            bad = est_config_load(cc, (est_method_t)m, &ecfg[m], &e) != 0;
        est_excite_t ex;
        bad = bad || est_excite_load(cc, "excitation", &ex, &e) != 0 || est_asm_config_load(cc, &gap, &e) != 0 ||
              hil_config_finish(cc, &e) != 0;
        if (bad) {
            fprintf(stderr, PROG ": %s\n", e->message);
            g_error_free(e);
            hil_config_destroy(cc);
            return 2;
        }
        hil_config_destroy(cc);
        if (load_nominal(scenario ? scenario : "config/scenario/paper.ini", &m0_nom, &b0_nom) != 0)
            return 2;
    }

    lcm_eventlog_t *log = lcm_eventlog_create(argv[1], "r");
    if (!log) {
        fprintf(stderr, PROG ": cannot open log %s: %s\n", argv[1], strerror(errno));
        return 2;
    }
    for (int m = 0; m < EST_NMETHODS; m++)
        if (r.use[m])
            r.est[m] = est_create(&ecfg[m], &robot, m0_nom, b0_nom);
    est_asm_t *as = est_asm_create(&robot, &frames, gap);
    r.mine = g_array_new(FALSE, TRUE, sizeof(hil_mass_estimate_t));
    GArray *logged = g_array_new(FALSE, TRUE, sizeof(hil_mass_estimate_t));
    if (out) {
        r.csv = fopen(out, "w");
        if (!r.csv) {
            fprintf(stderr, PROG ": cannot write %s: %s\n", out, strerror(errno));
            lcm_eventlog_destroy(log);
            return 2;
        }
    } else {
        r.csv = stdout;
    }
    csv_header(r.csv);

    long events = 0, cams = 0;
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        events++;
        if (strcmp(ev->channel, "JOINT_STATE") == 0) {
            hil_joint_state_t js;
            if (decode(ev, HIL_MSG(hil_joint_state_t), &js) == 0) {
                est_asm_joint(as, (double)js.utime * 1e-6, js.theta, js.theta_dot);
                HIL_MSG(hil_joint_state_t)->decode_cleanup(&js);
            } else {
                r.decode_errors++;
            }
        } else if (strcmp(ev->channel, "GYRO") == 0) {
            hil_gyro_t g;
            if (decode(ev, HIL_MSG(hil_gyro_t), &g) == 0) {
                if (g.valid)
                    est_asm_gyro(as, (double)g.utime * 1e-6, hil_quat_load(g.q_IB), hil_v3_load(g.omega_B));
                HIL_MSG(hil_gyro_t)->decode_cleanup(&g);
            } else {
                r.decode_errors++;
            }
        } else if (strcmp(ev->channel, "CAMERA_POSE") == 0) {
            hil_camera_pose_t c;
            if (decode(ev, HIL_MSG(hil_camera_pose_t), &c) == 0) {
                if (c.status == HIL_CAMERA_POSE_T_STATUS_OK) {
                    est_asm_camera(as, (double)c.utime * 1e-6, hil_v3_load(c.p_CM), hil_quat_load(c.q_CM));
                    cams++;
                }
                HIL_MSG(hil_camera_pose_t)->decode_cleanup(&c);
            } else {
                r.decode_errors++;
            }
        } else if (do_compare && strcmp(ev->channel, "MASS_ESTIMATE") == 0) {
            hil_mass_estimate_t me;
            if (decode(ev, HIL_MSG(hil_mass_estimate_t), &me) == 0) {
                g_array_append_val(logged, me);
                HIL_MSG(hil_mass_estimate_t)->decode_cleanup(&me);
            } else {
                r.decode_errors++;
            }
        }
        lcm_eventlog_free_event(ev);
        est_sample_t s;
        while (est_asm_next(as, &s))
            feed_sample(&r, &s);
    }
    lcm_eventlog_destroy(log);

    int rc = 0;
    FILE *sum = out ? stdout : stderr;
    fprintf(sum, "log: %s: %ld events, %ld valid camera poses, %ld estimates, %ld undecodable\n", argv[1], events,
            cams, r.rows, r.decode_errors);
    for (int m = 0; m < EST_NMETHODS; m++) {
        if (!r.use[m])
            continue;
        est_estimate_t e;
        est_current(r.est[m], &e);
        fprintf(sum,
                "%-8s%s m0 %.2f kg (sigma %.2f), b0_B (%.1f %.1f %.1f) mm (sigma %.1f %.1f %.1f), last status %s, "
                "cond %.3g, skipped:",
                est_method_name(m), m == (int)r.in_use ? "*" : " ", e.m0, e.sigma_m0, e.b0_B.x * 1e3,
                e.b0_B.y * 1e3, e.b0_B.z * 1e3, e.sigma_b0_B[0] * 1e3, e.sigma_b0_B[1] * 1e3,
                e.sigma_b0_B[2] * 1e3, est_status_name(e.status), e.cond_A);
        for (int k = 1; k < EST_SKIP_COUNT; k++)
            fprintf(sum, " %s %lu", est_skip_name(k), est_skip_count(r.est[m], (est_skip_t)k));
        fprintf(sum, "\n");
    }
    if (do_compare && compare(logged, r.mine) != 0)
        rc = 1;
    if (out && fclose(r.csv) != 0) {
        fprintf(stderr, PROG ": writing %s: %s\n", out, strerror(errno));
        rc = 2;
    }
    for (int m = 0; m < EST_NMETHODS; m++)
        est_destroy(r.est[m]);
    est_asm_destroy(as);
    g_array_free(r.mine, TRUE);
    g_array_free(logged, TRUE);
    return rc;
}
