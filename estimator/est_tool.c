/* hil-estimate's run (estimator/est_tool.h). */
#include "estimator/est_tool.h"

#include <errno.h>
#include <math.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "common/hil_robot.h"
#include "common/hil_scenario.h"
#include "estimator/est_msg.h"
#include "estimator/est_plaus.h"
#include "estimator/estimator.h"

static const char *const OWNED[] = {"JOINT_STATE", "GYRO", "CAMERA_POSE", "MASS_ESTIMATE"};
#define TOOL_NOWN 4
#define TOOL_JHIST 64 /* joint states kept for the plausibility's configuration (40 Hz: 1.6 s) */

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
    /* the controller's checks of a camera pose (ctl_set_camera_in()) */
    hil_robot_t arm; /* the nominal carrier's: the rates' robot */
    double m0_nom, r_EC;
    hil_vec3_t b0_nom;
    est_plaus_t pl;
    int have_cam;
    int64_t cam_utime; /* the last accepted pose's */
    int nj, hj;        /* joint history: count, index of the newest */
    int64_t j_utime[TOOL_JHIST];
    double j_theta[TOOL_JHIST][HIL_NJ];
    long rejects[HIL_REJECT_N];
    /* over a log: the node's owner rule (docs/ARCHITECTURE.md "Identity"), per input channel */
    struct tool_owner {
        int have;
        int64_t sender, last_us, period_us; /* period: a running mean of the owner's intervals */
        long refused;
    } own[TOOL_NOWN];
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
    if (r->nj == 0 || js->utime > r->j_utime[r->hj]) {
        r->hj = (r->hj + 1) % TOOL_JHIST;
        r->j_utime[r->hj] = js->utime;
        memcpy(r->j_theta[r->hj], js->theta, sizeof r->j_theta[0]);
        if (r->nj < TOOL_JHIST)
            r->nj++;
    }
    est_asm_joint(r->as, (double)js->utime * 1e-6, js->theta, js->theta_dot);
    drain(r);
}

void est_tool_gyro(est_tool_t *r, const hil_gyro_t *g)
{
    if (g->valid)
        est_asm_gyro(r->as, (double)g->utime * 1e-6, hil_quat_load(g->q_IB), hil_v3_load(g->omega_B));
    drain(r);
}

/* The joint angles at t as the controller takes them (ctl_meas_at(): the
 * two states around t within 0.1 s, interpolated; else the newest): 0, or
 * -1 when there is no joint state. */
static int joints_at(const est_tool_t *r, int64_t t, double *theta)
{
    if (r->nj == 0)
        return -1;
    const int64_t near = 100000;
    int a = -1, b = -1;
    for (int k = 0; k < r->nj; k++) {
        int i = (r->hj - k + TOOL_JHIST) % TOOL_JHIST;
        if (r->j_utime[i] > t)
            b = i;
        else {
            a = i;
            break;
        }
    }
    if ((a < 0 || t - r->j_utime[a] > near) && (b < 0 || r->j_utime[b] - t > near)) {
        memcpy(theta, r->j_theta[r->hj], sizeof r->j_theta[0]);
        return 0;
    }
    int ia = a >= 0 ? a : b, ib = b >= 0 ? b : a;
    double s = a >= 0 && b >= 0 ? (double)(t - r->j_utime[ia]) / (double)(r->j_utime[ib] - r->j_utime[ia]) : 0.0;
    for (int i = 0; i < HIL_NJ; i++)
        theta[i] = r->j_theta[ia][i] + s * (r->j_theta[ib][i] - r->j_theta[ia][i]);
    return 0;
}

static int rates_at(const est_tool_t *r, int64_t t, double *v, double *w)
{
    double th[HIL_NJ];
    if (joints_at(r, t, th) != 0)
        return -1;
    return est_plaus_rates(&r->arm, r->m0_nom, r->b0_nom, r->r_EC, th, v, w);
}

/* hil-controller's checks of a camera pose (controller.c ctl_set_camera_in(),
 * with est_plaus.h's): HIL_ACCEPT or the reason. */
static hil_reject_t camera_check(est_tool_t *r, const hil_camera_pose_t *c)
{
    if (c->n_tags < 0)
        return HIL_REJECT_SIZE;
    if (c->status < HIL_CAMERA_POSE_T_STATUS_OK || c->status > HIL_CAMERA_POSE_T_STATUS_STALE_INPUT)
        return HIL_REJECT_RANGE;
    if (!est_plaus_tags_ok(&r->pl, c->n_tags, c->tag_ids))
        return HIL_REJECT_TAG_ID;
    if (c->status != HIL_CAMERA_POSE_T_STATUS_OK)
        return HIL_ACCEPT; /* a valid message without a measurement */
    hil_vec3_t p = hil_v3_load(c->p_CM);
    hil_quat_t q = hil_quat_load(c->q_CM);
    if (!hil_v3_isfinite(p) || !isfinite(q.w) || !isfinite(q.x) || !isfinite(q.y) || !isfinite(q.z))
        return HIL_REJECT_NONFINITE;
    if (!(p.z > 0.0) || fabs(hil_quat_norm(q) - 1.0) > 1e-3)
        return HIL_REJECT_RANGE;
    if (r->have_cam && c->utime <= r->cam_utime)
        return HIL_REJECT_STALE;
    est_plaus_pose_t in = {.utime = c->utime, .p_CM = p, .q_CM = q, .cov = c->cov, .exposure_s = c->exposure_s};
    double v = 0.0, w = 0.0;
    int have_vw = rates_at(r, c->utime, &v, &w) == 0;
    switch (est_plaus_check(&r->pl, &in, have_vw, v, w, NULL)) {
    case EST_PLAUS_OK: break;
    case EST_PLAUS_NONFINITE: return HIL_REJECT_NONFINITE;
    case EST_PLAUS_RANGE: return HIL_REJECT_RANGE;
    case EST_PLAUS_TAG_ID: return HIL_REJECT_TAG_ID;
    case EST_PLAUS_COV_FLOOR: return HIL_REJECT_COV_FLOOR;
    case EST_PLAUS_JUMP:
    default: return HIL_REJECT_JUMP;
    }
    est_plaus_commit(&r->pl, &in, have_vw, v, w);
    r->have_cam = 1;
    r->cam_utime = c->utime;
    return HIL_ACCEPT;
}

void est_tool_camera(est_tool_t *r, const hil_camera_pose_t *c)
{
    hil_reject_t why = camera_check(r, c);
    if (why != HIL_ACCEPT) {
        r->rejects[why]++;
    } else if (c->status == HIL_CAMERA_POSE_T_STATUS_OK) {
        est_asm_camera(r->as, (double)c->utime * 1e-6, hil_v3_load(c->p_CM), hil_quat_load(c->q_CM));
        r->cams++;
    }
    drain(r);
}

long est_tool_rejects(const est_tool_t *r, int why) { return why >= 0 && why < HIL_REJECT_N ? r->rejects[why] : 0; }

void est_tool_logged(est_tool_t *r, const hil_mass_estimate_t *me) { g_array_append_val(r->logged, *me); }

/* The node's owner rule over a log (hil-record keeps every sender of the
 * run, the controller took only the owner's): the first sender of a channel
 * owns it; another sender's message is refused (second_publisher) unless
 * the owner has been silent for the handover time, max(0.5 s, 2 periods),
 * the period the owner's own (a running mean of its intervals, on the
 * log's receive stamps; hil_node_owner_handover_us() of the declared rate
 * live). 1: take the message. */
static int owner_takes(est_tool_t *r, const char *channel, const void *data, int32_t len, int64_t t_us)
{
    int ch = -1;
    for (int k = 0; k < TOOL_NOWN && ch < 0; k++)
        if (strcmp(channel, OWNED[k]) == 0)
            ch = k;
    hil_msg_peek_t pk;
    if (ch < 0 || hil_msg_peek(data, (size_t)(len > 0 ? len : 0), &pk) != 0)
        return 1; /* not an owned channel, or undecodable: the decoder counts it */
    struct tool_owner *o = &r->own[ch];
    if (o->have && pk.sender != o->sender) {
        double handover = fmax((double)HIL_NODE_OWNER_HANDOVER_US, HIL_NODE_OWNER_PERIODS * (double)o->period_us);
        if (!((double)(t_us - o->last_us) > handover)) {
            o->refused++;
            return 0;
        }
        o->have = 0; /* handed over */
    }
    if (o->have) {
        int64_t d = t_us - o->last_us;
        o->period_us = o->period_us ? o->period_us + (d - o->period_us) / 8 : d;
    } else {
        o->period_us = 0;
    }
    o->have = 1;
    o->sender = pk.sender;
    o->last_us = t_us;
    return 1;
}

/* One event of a log by channel, received at t_us (the log's stamp). */
void est_tool_event(est_tool_t *r, const char *channel, const void *data, int32_t len, int64_t t_us)
{
    if (!owner_takes(r, channel, data, len, t_us))
        return;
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
static int load_scenario(const char *path, double *m0, hil_vec3_t *b0, hil_scn_target_t *target, GError **err)
{
    hil_scenario_t s;
    if (hil_scenario_load(path, HIL_SCN_NOMINAL | HIL_SCN_TARGET, &s, err) != 0)
        return -1;
    *m0 = s.nominal.m0;
    *b0 = s.nominal.b0_B;
    *target = s.target;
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
    hil_vec3_t b0_nom;
    hil_scn_target_t tg;
    est_plaus_cfg_t pc;
    if (hil_robot_load(o->robot ? o->robot : "config/robot/table1.ini", &robot, err) != 0 ||
        est_frames_load(o->frames ? o->frames : "config/frames.ini", &frames, err) != 0 ||
        load_estimator(o->config ? o->config : "config/estimator.ini", r, &gap, err) != 0 ||
        load_scenario(o->scenario ? o->scenario : "config/scenario/paper.ini", &m0_nom, &b0_nom, &tg, err) != 0 ||
        est_plaus_cfg_load(o->camera ? o->camera : "config/camera/camera.ini",
                           o->bundle ? o->bundle : "config/camera/bundle.ini", &pc, err) != 0) {
        g_free(r);
        return NULL;
    }
    const hil_vec3_t v_t = tg.v_I;
    /* the controller's plausibility: its robot on the nominal carrier (Eq. 58) */
    est_plaus_cfg_drift(&pc, v_t, v_t, tg.omega_I, tg.p_TG, frames.T_GM.p);
    est_plaus_init(&r->pl, &pc);
    r->arm = robot;
    r->m0_nom = m0_nom;
    r->b0_nom = b0_nom;
    r->r_EC = hil_v3_norm(frames.T_EC.p);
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
                    "%-8s  bound (Cramer-Rao of its data, camera %.3g mm tau %.3g s, attitude %.3g urad) m0 %.2f kg, "
                    "b0_B (%.1f %.1f %.1f) mm; efficiency sigma/bound m0 %.2f, b0 %.2f %.2f %.2f\n",
                    est_method_name(m), r->ecfg[m].sigma_camera_m * 1e3, r->ecfg[m].tau_camera_s,
                    r->ecfg[m].sigma_attitude_rad * 1e6, e.crb_m0, e.crb_b0_B[0] * 1e3, e.crb_b0_B[1] * 1e3,
                    e.crb_b0_B[2] * 1e3, e.sigma_m0 / e.crb_m0, e.sigma_b0_B[0] / e.crb_b0_B[0],
                    e.sigma_b0_B[1] / e.crb_b0_B[1], e.sigma_b0_B[2] / e.crb_b0_B[2]);
        else
            fprintf(sum, "%-8s  bound: none (no accepted solve)\n", est_method_name(m));
    }
}

int est_tool_finish(est_tool_t *r, const char *head, const char *where, FILE *sum, int status)
{
    fprintf(sum, "%s%ld valid camera poses, %ld estimates, %ld undecodable\n", head, r->cams, r->rows,
            r->decode_errors);
    /* what the controller's checks refused (est_plaus.h): a forged or damaged pose */
    static const hil_reject_t shown[] = {HIL_REJECT_NONFINITE, HIL_REJECT_RANGE, HIL_REJECT_SIZE,     HIL_REJECT_STALE,
                                         HIL_REJECT_TAG_ID,    HIL_REJECT_JUMP,  HIL_REJECT_COV_FLOOR};
    long total = 0;
    for (size_t k = 0; k < G_N_ELEMENTS(shown); k++)
        total += r->rejects[shown[k]];
    fprintf(sum, "camera poses refused: %ld (", total);
    for (size_t k = 0; k < G_N_ELEMENTS(shown); k++)
        fprintf(sum, "%s%s %ld", k ? ", " : "", hil_reject_name(shown[k]), r->rejects[shown[k]]);
    fprintf(sum, ")\n");
    fprintf(sum, "other senders refused (a channel's first sender owns it):");
    for (int k = 0; k < TOOL_NOWN; k++)
        fprintf(sum, "%s %s %ld", k ? "," : "", OWNED[k], r->own[k].refused);
    fprintf(sum, "\n");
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
        est_tool_event(r, ev.channel, ev.data, ev.datalen, ev.timestamp);
    }
    hil_log_close(log);
    g_autofree gchar *head = g_strdup_printf("log: %s: %ld events, ", path, events);
    rc = est_tool_finish(r, head, "in the log", o->out ? stdout : stderr, rc);
    est_tool_destroy(r);
    return rc;
}

long est_tool_refused_sender(const est_tool_t *r, const char *channel)
{
    for (int k = 0; k < TOOL_NOWN; k++)
        if (strcmp(channel, OWNED[k]) == 0)
            return r->own[k].refused;
    return 0;
}
