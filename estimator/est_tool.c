/* hil-estimate's run (estimator/est_tool.h). */
#include "estimator/est_tool.h"

#include <errno.h>
#include <math.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "common/hil_robot.h"
#include "common/hil_scenario.h"
#include "estimator/est_msg.h"
#include "estimator/estimator.h"

struct est_tool {
    est_tool_opts_t o;
    est_t *est[EST_NMETHODS];
    int use[EST_NMETHODS];
    est_config_t ecfg[EST_NMETHODS];
    est_method_t in_use;
    FILE *csv;
    est_asm_t *as;
    GArray *mine;   /* hil_mass_estimate_t produced here (for --compare) */
    GArray *logged; /* hil_mass_estimate_t of the log or the bus (for --compare) */
    long rows;
    long samples;
    long cams;
    long decode_errors;
};

static void csv_header(FILE *f)
{
    fprintf(f, "t_s,method,status,skip_reason,in_use,gamma,m0,b0x_B,b0y_B,b0z_B,sigma_gamma,sigma_m0,sigma_b0x_B,"
               "sigma_b0y_B,sigma_b0z_B,cond_A,cond_A_raw,bound_rel,bound_m0,bound_b0,residual,n_samples,window_s,"
               "carrier_rot_rad,crb_m0,crb_b0x_B,crb_b0y_B,crb_b0z_B,n_refused\n");
}

static void csv_row(FILE *f, const est_estimate_t *e, int in_use)
{
    fprintf(f,
            "%.6f,%s,%s,%s,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
            "%.17g,%.17g,%d,%.6f,%.17g,%.17g,%.17g,%.17g,%.17g,%d\n",
            e->t, est_method_name(e->method), est_status_name(e->status), est_skip_name(e->skip_reason), in_use,
            e->gamma, e->m0, e->b0_B.x, e->b0_B.y, e->b0_B.z, e->sigma_gamma, e->sigma_m0, e->sigma_b0_B[0],
            e->sigma_b0_B[1], e->sigma_b0_B[2], e->cond_A, e->cond_A_raw, e->bound_rel, e->bound_m0, e->bound_b0,
            e->residual, e->n_samples, e->window_s, e->carrier_rot_rad, e->crb_m0, e->crb_b0_B[0], e->crb_b0_B[1],
            e->crb_b0_B[2], e->n_refused);
}

static int decode(const void *data, int32_t len, const hil_msg_type_t *type, void *msg)
{
    return hil_msg_decode(type, data, len, msg) == HIL_MSG_OK ? 0 : -1;
}

static void feed_sample(est_tool_t *r, const est_sample_t *s)
{
    for (int m = 0; m < EST_NMETHODS; m++) {
        if (!r->use[m])
            continue;
        est_estimate_t e;
        est_update(r->est[m], s, &e);
        if (r->csv)
            csv_row(r->csv, &e, m == (int)r->in_use && !r->o.fixed_nominal);
        /* seq as hil-controller numbers its MASS_ESTIMATE: every method of every sample */
        hil_mass_estimate_t msg;
        est_to_mass_estimate(&e, m == (int)r->in_use && !r->o.fixed_nominal, r->samples * EST_NMETHODS + m, &msg);
        g_array_append_val(r->mine, msg);
        r->rows++;
    }
    r->samples++;
}

static void drain(est_tool_t *r)
{
    est_sample_t s;
    while (est_asm_next(r->as, &s))
        feed_sample(r, &s);
}

/* The inputs, the same for a log and the bus. */
void est_tool_joints(est_tool_t *r, const hil_joint_state_t *js)
{
    est_asm_joint(r->as, (double)js->utime * 1e-6, js->theta, js->theta_dot);
    drain(r);
}

void est_tool_gyro(est_tool_t *r, const hil_gyro_t *g)
{
    if (g->valid)
        est_asm_gyro(r->as, (double)g->utime * 1e-6, hil_quat_load(g->q_IB), hil_v3_load(g->omega_B));
    drain(r);
}

void est_tool_camera(est_tool_t *r, const hil_camera_pose_t *c)
{
    if (c->status == HIL_CAMERA_POSE_T_STATUS_OK) {
        est_asm_camera(r->as, (double)c->utime * 1e-6, hil_v3_load(c->p_CM), hil_quat_load(c->q_CM));
        r->cams++;
    }
    drain(r);
}

void est_tool_logged(est_tool_t *r, const hil_mass_estimate_t *me) { g_array_append_val(r->logged, *me); }

/* One event of a log (or a message of the bus) by channel. */
void est_tool_event(est_tool_t *r, const char *channel, const void *data, int32_t len)
{
    if (strcmp(channel, "JOINT_STATE") == 0) {
        hil_joint_state_t js;
        if (decode(data, len, HIL_MSG(hil_joint_state_t), &js) == 0) {
            est_tool_joints(r, &js);
            HIL_MSG(hil_joint_state_t)->decode_cleanup(&js);
        } else {
            r->decode_errors++;
        }
    } else if (strcmp(channel, "GYRO") == 0) {
        hil_gyro_t g;
        if (decode(data, len, HIL_MSG(hil_gyro_t), &g) == 0) {
            est_tool_gyro(r, &g);
            HIL_MSG(hil_gyro_t)->decode_cleanup(&g);
        } else {
            r->decode_errors++;
        }
    } else if (strcmp(channel, "CAMERA_POSE") == 0) {
        hil_camera_pose_t c;
        if (decode(data, len, HIL_MSG(hil_camera_pose_t), &c) == 0) {
            est_tool_camera(r, &c);
            HIL_MSG(hil_camera_pose_t)->decode_cleanup(&c);
        } else {
            r->decode_errors++;
        }
    } else if (r->o.compare && strcmp(channel, "MASS_ESTIMATE") == 0) {
        hil_mass_estimate_t me;
        if (decode(data, len, HIL_MSG(hil_mass_estimate_t), &me) == 0) {
            est_tool_logged(r, &me);
            HIL_MSG(hil_mass_estimate_t)->decode_cleanup(&me);
        } else {
            r->decode_errors++;
        }
    }
}

/* The scenario's [nominal] (Eq. 58) and [target] v, with the scenario's
 * one loader (hil_scenario_load()): hil-controller's default ([target]
 * v_t_from_scenario) takes v_t from there too. */
static int load_scenario(const char *path, double *m0, hil_vec3_t *b0, hil_vec3_t *v_t, GError **err)
{
    hil_scenario_t s;
    if (hil_scenario_load(path, HIL_SCN_NOMINAL | HIL_SCN_TARGET, &s, err) != 0)
        return -1;
    *m0 = s.nominal.m0;
    *b0 = s.nominal.b0_B;
    *v_t = s.target.v_I;
    return 0;
}

/* config/estimator.ini through its one loader (est_file_load()): the method
 * in use, every method's settings, and the pairing's gap. */
static int load_estimator(const char *path, est_tool_t *r, double *gap, GError **err)
{
    est_file_t ef;
    if (est_file_load(path, &ef, err) != 0)
        return -1;
    r->in_use = ef.in_use;
    memcpy(r->ecfg, ef.cfg, sizeof r->ecfg);
    *gap = ef.stream_gap_max_s;
    return 0;
}

int est_tool_check_method(const char *method, GError **err)
{
    if (!method || strcmp(method, "all") == 0 || est_method_from_name(method) >= 0)
        return 0;
    g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
                "--method: expected paper, rls, integral or all, got '%s'", method);
    return -1;
}

est_tool_t *est_tool_create(const est_tool_opts_t *o, GError **err)
{
    if (est_tool_check_method(o->method, err) != 0)
        return NULL;
    est_tool_t *r = g_new0(est_tool_t, 1);
    r->o = *o;
    for (int m = 0; m < EST_NMETHODS; m++)
        r->use[m] = !o->method || strcmp(o->method, "all") == 0 || m == est_method_from_name(o->method);
    hil_robot_t robot;
    est_frames_t frames;
    double gap = 0.0, m0_nom = 0.0;
    hil_vec3_t b0_nom, v_t;
    if (hil_robot_load(o->robot ? o->robot : "config/robot/table1.ini", &robot, err) != 0 ||
        est_frames_load(o->frames ? o->frames : "config/frames.ini", &frames, err) != 0 ||
        load_estimator(o->config ? o->config : "config/estimator.ini", r, &gap, err) != 0 ||
        load_scenario(o->scenario ? o->scenario : "config/scenario/paper.ini", &m0_nom, &b0_nom, &v_t, err) != 0) {
        g_free(r);
        return NULL;
    }
    for (int m = 0; m < EST_NMETHODS; m++)
        r->ecfg[m].v_t_I = v_t; /* as hil-controller: one v_t, the scenario's */
    for (int m = 0; m < EST_NMETHODS; m++)
        if (r->use[m])
            r->est[m] = est_create(&r->ecfg[m], &robot, m0_nom, b0_nom);
    r->as = est_asm_create(&robot, &frames, gap);
    r->mine = g_array_new(FALSE, TRUE, sizeof(hil_mass_estimate_t));
    r->logged = g_array_new(FALSE, TRUE, sizeof(hil_mass_estimate_t));
    return r;
}

int est_tool_open_out(est_tool_t *r, GError **err)
{
    if (r->o.out) {
        r->csv = fopen(r->o.out, "w");
        if (!r->csv) {
            g_set_error(err, G_FILE_ERROR, g_file_error_from_errno(errno), "cannot write %s: %s", r->o.out,
                        strerror(errno));
            return -1;
        }
    } else {
        r->csv = stdout;
    }
    csv_header(r->csv);
    return 0;
}

void est_tool_destroy(est_tool_t *r)
{
    if (!r)
        return;
    if (r->o.out && r->csv)
        fclose(r->csv); /* not finished (a run that failed to start) */
    for (int m = 0; m < EST_NMETHODS; m++)
        est_destroy(r->est[m]);
    est_asm_destroy(r->as);
    g_array_free(r->mine, TRUE);
    g_array_free(r->logged, TRUE);
    g_free(r);
}

/* The wire encoding of a mass_estimate_t: NULL on failure, else g_free() it. */
static uint8_t *encode(const hil_mass_estimate_t *m, int *len)
{
    *len = HIL_MSG(hil_mass_estimate_t)->encoded_size(m);
    if (*len <= 0)
        return NULL;
    uint8_t *buf = g_malloc((gsize)*len);
    if (HIL_MSG(hil_mass_estimate_t)->encode(buf, 0, *len, m) != *len) {
        g_free(buf);
        return NULL;
    }
    return buf;
}

/* Compare the MASS_ESTIMATE messages of the log (or the bus) with ours:
 * the one of the same (utime, method) must be the same message, payload
 * for payload (seq and every field; the header's identity bytes aside). Returns the number of differences (1
 * when there is none to compare). */
static long compare(const char *where, const GArray *logged, const GArray *mine)
{
    if (!logged->len) { /* nothing compared is no agreement */
        printf("compare: no MASS_ESTIMATE %s: nothing to compare\n", where);
        return 1;
    }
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
        int la, lb;
        g_autofree uint8_t *ea = encode(a, &la);
        g_autofree uint8_t *eb = encode(b, &lb);
        /* the log's run and sender are not this tool's: identity masked (common/hil_msg.h) */
        if (!ea || !eb || !hil_msg_same_masked(ea, (size_t)la, eb, (size_t)lb))
            differ++;
    }
    printf("compare: %u MASS_ESTIMATE %s, %ld matched by (utime, method), %ld not reproduced, %ld differ "
           "(payloads compared byte for byte, identity masked; max |difference| of m0, b0 %.3g)\n",
           logged->len, where, matched, missing, differ, dmax);
    return missing + differ;
}

/* Every method's last estimate, and the bound of its data. */
static void summary(const est_tool_t *r, FILE *sum)
{
    for (int m = 0; m < EST_NMETHODS; m++) {
        if (!r->use[m])
            continue;
        est_estimate_t e;
        est_current(r->est[m], &e);
        fprintf(sum,
                "%-8s%s m0 %.2f kg (sigma %.2f), b0_B (%.1f %.1f %.1f) mm (sigma %.1f %.1f %.1f), last status %s, "
                "cond %.3g, skipped:",
                est_method_name(m), m == (int)r->in_use ? "*" : " ", e.m0, e.sigma_m0, e.b0_B.x * 1e3, e.b0_B.y * 1e3,
                e.b0_B.z * 1e3, e.sigma_b0_B[0] * 1e3, e.sigma_b0_B[1] * 1e3, e.sigma_b0_B[2] * 1e3,
                est_status_name(e.status), e.cond_A);
        for (int k = 1; k < EST_SKIP_COUNT; k++)
            fprintf(sum, " %s %lu", est_skip_name(k), est_skip_count(r->est[m], (est_skip_t)k));
        fprintf(sum, ", refused %d\n", e.n_refused);
        /* what these data can identify at all, whatever the method */
        if (e.crb_m0 > 0.0)
            fprintf(sum,
                    "%-8s  bound (Cramer-Rao of its data, camera %.3g mm tau %.3g s) m0 %.2f kg, b0_B (%.1f %.1f "
                    "%.1f) mm; efficiency sigma/bound m0 %.2f, b0 %.2f %.2f %.2f\n",
                    est_method_name(m), r->ecfg[m].sigma_camera_m * 1e3, r->ecfg[m].tau_camera_s, e.crb_m0,
                    e.crb_b0_B[0] * 1e3, e.crb_b0_B[1] * 1e3, e.crb_b0_B[2] * 1e3, e.sigma_m0 / e.crb_m0,
                    e.sigma_b0_B[0] / e.crb_b0_B[0], e.sigma_b0_B[1] / e.crb_b0_B[1], e.sigma_b0_B[2] / e.crb_b0_B[2]);
        else
            fprintf(sum, "%-8s  bound: none (no accepted solve)\n", est_method_name(m));
    }
}

int est_tool_finish(est_tool_t *r, const char *head, const char *where, FILE *sum, int status)
{
    fprintf(sum, "%s%ld valid camera poses, %ld estimates, %ld undecodable\n", head, r->cams, r->rows,
            r->decode_errors);
    summary(r, sum);
    if (r->o.compare && compare(where, r->logged, r->mine) != 0 && status == 0)
        status = 1;
    if (r->o.out && r->csv && fclose(r->csv) != 0) {
        fprintf(stderr, "%s: writing %s: %s\n", r->o.prog, r->o.out, strerror(errno));
        status = 2;
    }
    r->csv = NULL;
    return status;
}

int est_tool_run_log(const est_tool_opts_t *o, const char *path, GError **err)
{
    est_tool_t *r = est_tool_create(o, err);
    if (!r)
        return 2;
    hil_log_t *log = hil_log_open(path, err);
    if (!log || est_tool_open_out(r, err) != 0) {
        hil_log_close(log);
        est_tool_destroy(r);
        return 2;
    }
    int rc = 0;
    long events = 0;
    hil_log_event_t ev;
    int lr;
    while ((lr = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (lr == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            fprintf(stderr, "%s: %s: damaged at byte %" G_GINT64_FORMAT " (%" G_GINT64_FORMAT " bytes, %s)\n", o->prog,
                    path, d->offset, d->length, d->reason);
            rc = 2;
            continue;
        }
        events++;
        est_tool_event(r, ev.channel, ev.data, ev.datalen);
    }
    hil_log_close(log);
    g_autofree gchar *head = g_strdup_printf("log: %s: %ld events, ", path, events);
    rc = est_tool_finish(r, head, "in the log", o->out ? stdout : stderr, rc);
    est_tool_destroy(r);
    return rc;
}
