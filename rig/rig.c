/* The whole rig: truth in, mapping (rig_map.c), supervisor (rig_sup.c), two
 * emulated robots (rig_servo.c), the camera and mockup frames out, margins
 * kept (docs/RIG.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rig/draw.h"
#include "rig/rig.h"

struct rig {
    rig_config_t cfg;
    rig_servo_t servo[2];
    rig_sup_t sup;
    rig_anchor_t anchor;
    int anchored, placed;
    int have_truth, rebase;
    rig_truth_t truth;
    rig_truth_acc_t acc; /* of truth, from the sample before it (compensation) */
    int pending_jump;
    char jump_text[160];
    int64_t rejects[RIG_TRUTH_NREJ];
    rig_margins_t m;
    double prev_qd[2][RIG_NJ];
    hil_vec3_t prev_flange[2];
    int have_prev;
    double cmd_c[2][RIG_NJ], cmd_x[2][RIG_NJ]; /* compensation: this cycle's joint targets */
    char comp_text[120];
    int comp_robot;
    char text[160];
    double act_q[2][RIG_NJ], act_qd[2][RIG_NJ]; /* rig_set_actual(), for the next step */
    int have_act[2];
    double q0[2][RIG_NJ]; /* the placement */
};

const char *rig_truth_reject_name(rig_truth_reject_t r)
{
    static const char *const n[] = {"ok", "nonfinite", "nonunit", "jump", "reorder"};
    return r >= 0 && r < RIG_TRUTH_NREJ ? n[r] : "?";
}

static void margins_reset(rig_margins_t *m)
{
    memset(m, 0, sizeof *m);
    for (int r = 0; r < 2; r++)
        for (int j = 0; j < RIG_NJ; j++)
            m->joint_min[r][j] = INFINITY;
    m->box_min = INFINITY;
    m->clearance_min = INFINITY;
}

rig_t *rig_create(const rig_config_t *cfg)
{
    rig_t *rig = calloc(1, sizeof *rig);
    if (!rig)
        return NULL;
    rig->cfg = *cfg;
    for (int r = 0; r < 2; r++)
        rig_servo_init(&rig->servo[r], &rig->cfg.servo, &rig->cfg.robot[r], rig->cfg.home[r]);
    rig_sup_init(&rig->sup, rig->cfg.home);
    margins_reset(&rig->m);
    return rig;
}

void rig_destroy(rig_t *rig) { free(rig); }

const rig_config_t *rig_config(const rig_t *rig) { return &rig->cfg; }

int64_t rig_truth_rejects(const rig_t *rig, rig_truth_reject_t r)
{
    return r >= 0 && r < RIG_TRUTH_NREJ ? rig->rejects[r] : 0;
}

const rig_margins_t *rig_margins(const rig_t *rig) { return &rig->m; }

/* E and G in I of tr, extrapolated by dt seconds with its velocities. */
static void truth_poses(const rig_config_t *cfg, const rig_truth_t *tr, double dt, hil_xform_t *T_IE, hil_xform_t *T_IG)
{
    hil_quat_t qE = hil_quat_integrate_I(tr->q_IE, tr->omegae_I, dt);
    hil_quat_t qT = hil_quat_integrate_I(tr->q_IT, tr->omegat_I, dt);
    *T_IE = hil_xform(hil_quat_to_mat3(qE), hil_v3_axpy(tr->pe_I, dt, tr->ve_I));
    hil_xform_t T_IT = hil_xform(hil_quat_to_mat3(qT), hil_v3_axpy(tr->rt_I, dt, tr->vt_I));
    *T_IG = hil_xform_mul(T_IT, cfg->T_TG);
}

/* The same predicted by h seconds with the accelerations too: positions to
 * second order, attitudes by the mean rate over h (exact for a rotation
 * about a fixed axis with constant angular acceleration). */
static void truth_poses_ahead(const rig_config_t *cfg, const rig_truth_t *tr, const rig_truth_acc_t *ac, double h,
                              hil_xform_t *T_IE, hil_xform_t *T_IG)
{
    hil_quat_t qE = hil_quat_integrate_I(tr->q_IE, hil_v3_axpy(tr->omegae_I, 0.5 * h, ac->alphae_I), h);
    hil_quat_t qT = hil_quat_integrate_I(tr->q_IT, hil_v3_axpy(tr->omegat_I, 0.5 * h, ac->alphat_I), h);
    hil_vec3_t pE = hil_v3_axpy(hil_v3_axpy(tr->pe_I, h, tr->ve_I), 0.5 * h * h, ac->ae_I);
    hil_vec3_t pT = hil_v3_axpy(hil_v3_axpy(tr->rt_I, h, tr->vt_I), 0.5 * h * h, ac->at_I);
    *T_IE = hil_xform(hil_quat_to_mat3(qE), pE);
    *T_IG = hil_xform_mul(hil_xform(hil_quat_to_mat3(qT), pT), cfg->T_TG);
}

static double rot_angle(hil_mat3_t A, hil_mat3_t B)
{
    return hil_quat_angle_between(hil_mat3_to_quat(A), hil_mat3_to_quat(B));
}

rig_truth_reject_t rig_set_truth(rig_t *rig, const rig_truth_t *tr)
{
    const double v[] = {tr->pe_I.x,     tr->pe_I.y,     tr->pe_I.z,     tr->ve_I.x,     tr->ve_I.y, tr->ve_I.z,
                        tr->omegae_I.x, tr->omegae_I.y, tr->omegae_I.z, tr->q_IE.w,     tr->q_IE.x, tr->q_IE.y,
                        tr->q_IE.z,     tr->rt_I.x,     tr->rt_I.y,     tr->rt_I.z,     tr->vt_I.x, tr->vt_I.y,
                        tr->vt_I.z,     tr->omegat_I.x, tr->omegat_I.y, tr->omegat_I.z, tr->q_IT.w, tr->q_IT.x,
                        tr->q_IT.y,     tr->q_IT.z};
    rig_truth_reject_t rej = RIG_TRUTH_OK;
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        if (!isfinite(v[i]))
            rej = RIG_TRUTH_NONFINITE;
    if (rej == RIG_TRUTH_OK &&
        (fabs(hil_quat_norm(tr->q_IE) - 1.0) > 1e-6 || fabs(hil_quat_norm(tr->q_IT) - 1.0) > 1e-6))
        rej = RIG_TRUTH_NONUNIT;
    if (rej == RIG_TRUTH_OK && rig->have_truth && tr->utime <= rig->truth.utime)
        rej = RIG_TRUTH_REORDER;
    if (rej == RIG_TRUTH_OK && rig->have_truth && !rig->rebase) {
        double dt = (double)(tr->utime - rig->truth.utime) * 1e-6;
        if (dt <= rig->cfg.sup.truth_timeout) {
            hil_xform_t E0, G0, E1, G1;
            truth_poses(&rig->cfg, &rig->truth, dt, &E0, &G0);
            truth_poses(&rig->cfg, tr, 0.0, &E1, &G1);
            double dE = hil_v3_norm(hil_v3_sub(E1.p, E0.p)), dG = hil_v3_norm(hil_v3_sub(G1.p, G0.p));
            double aE = rot_angle(E0.R, E1.R), aG = rot_angle(G0.R, G1.R);
            if (dE > rig->cfg.sup.jump_m || dG > rig->cfg.sup.jump_m || aE > rig->cfg.sup.jump_rad ||
                aG > rig->cfg.sup.jump_rad) {
                rej = RIG_TRUTH_JUMP;
                if (!rig->pending_jump)
                    snprintf(rig->jump_text, sizeof rig->jump_text,
                             "PLANT_TRUTH jump: E %.4f m %.4f rad, G %.4f m %.4f rad off the prediction", dE, aE, dG,
                             aG);
                rig->pending_jump = 1;
            }
        }
    }
    if (rej != RIG_TRUTH_OK) {
        rig->rejects[rej]++;
        return rej;
    }
    rig_truth_acc_t acc;
    memset(&acc, 0, sizeof acc);
    double dts = rig->have_truth ? (double)(tr->utime - rig->truth.utime) * 1e-6 : 0.0;
    if (rig->have_truth && !rig->rebase && dts > 0.0 && dts <= rig->cfg.sup.truth_timeout) {
        acc.ae_I = hil_v3_scale(hil_v3_sub(tr->ve_I, rig->truth.ve_I), 1.0 / dts);
        acc.alphae_I = hil_v3_scale(hil_v3_sub(tr->omegae_I, rig->truth.omegae_I), 1.0 / dts);
        acc.at_I = hil_v3_scale(hil_v3_sub(tr->vt_I, rig->truth.vt_I), 1.0 / dts);
        acc.alphat_I = hil_v3_scale(hil_v3_sub(tr->omegat_I, rig->truth.omegat_I), 1.0 / dts);
    }
    rig->acc = acc;
    rig->truth = *tr;
    rig->truth.q_IE = hil_quat_normalize(tr->q_IE);
    rig->truth.q_IT = hil_quat_normalize(tr->q_IT);
    rig->have_truth = 1;
    rig->rebase = 0;
    return RIG_TRUTH_OK;
}

static double box_distance(const rig_sup_config_t *sc, hil_vec3_t p)
{
    double d = fmin(fmin(p.x - sc->box_min.x, sc->box_max.x - p.x), fmin(p.y - sc->box_min.y, sc->box_max.y - p.y));
    return fmin(d, fmin(p.z - sc->box_min.z, sc->box_max.z - p.z));
}

static void margins_update(rig_t *rig, const rig_out_t *o, const rig_geom_t *g)
{
    rig_margins_t *m = &rig->m;
    const double dt = rig->cfg.servo.cycle;
    for (int r = 0; r < 2; r++) {
        const rig_robot_t *rb = &rig->cfg.robot[r];
        for (int j = 0; j < RIG_NJ; j++) {
            double d = fmin(o->q[r][j] - rb->q_min[j], rb->q_max[j] - o->q[r][j]);
            m->joint_min[r][j] = fmin(m->joint_min[r][j], d);
            m->rate_peak[r][j] = fmax(m->rate_peak[r][j], fabs(o->qd[r][j]));
            if (rig->have_prev)
                m->acc_peak[r][j] = fmax(m->acc_peak[r][j], fabs(o->qd[r][j] - rig->prev_qd[r][j]) / dt);
        }
        if (rig->have_prev)
            m->flange_speed_peak[r] =
                fmax(m->flange_speed_peak[r], hil_v3_norm(hil_v3_sub(g->flange_L[r], rig->prev_flange[r])) / dt);
    }
    const hil_vec3_t pts[4] = {g->flange_L[0], g->flange_L[1], g->E_L, g->G_L};
    for (int i = 0; i < 4; i++)
        m->box_min = fmin(m->box_min, box_distance(&rig->cfg.sup, pts[i]));
    if (!g->in_corridor)
        m->clearance_min = fmin(m->clearance_min, g->clearance);
    if (o->state == RIG_SUP_TRACKING) {
        m->err_m_peak = fmax(m->err_m_peak, o->track_err_m);
        m->err_rad_peak = fmax(m->err_rad_peak, o->track_err_rad);
    }
    m->cycles++;
}

/* The run starts with both robots at the start pose (an operator jogs
 * them there before a real run), on the branches of home, and the
 * supervisor tracking from there: for the first targets E and G in L.
 * RIG_FAULT_IK (raised) when a robot cannot reach it, else RIG_FAULT_NONE. */
static int place(rig_t *rig, hil_xform_t T_LE, hil_xform_t T_LG)
{
    const rig_config_t *cfg = &rig->cfg;
    int raised = RIG_FAULT_NONE;
    hil_xform_t T_bF[2];
    double q0[2][RIG_NJ];
    rig_flange_targets(cfg, T_LE, T_LG, T_bF);
    int ok = 1;
    for (int r = 0; r < 2 && ok; r++)
        if (rig_ik_nearest(&cfg->robot[r], T_bF[r], cfg->home[r], q0[r]) != RIG_OK) {
            snprintf(rig->text, sizeof rig->text, "robot %c cannot reach the start pose", 'A' + r);
            rig_sup_fault(&rig->sup, RIG_FAULT_IK, r, rig->text);
            raised = RIG_FAULT_IK;
            ok = 0;
        }
    if (ok) {
        rig_sup_init(&rig->sup, q0);
        rig->sup.state = RIG_SUP_TRACKING;
        memcpy(rig->q0, q0, sizeof rig->q0);
        for (int r = 0; r < 2; r++)
            rig_servo_init(&rig->servo[r], &cfg->servo, &cfg->robot[r], q0[r]);
    }
    rig->placed = 1;
    return raised;
}

static int comp_fail(rig_t *rig, int r, int rc, const char *when)
{
    snprintf(rig->comp_text, sizeof rig->comp_text, "robot %c: flange target %s %s", 'A' + r, when,
             rc == RIG_EUNREACHABLE ? "out of reach" : "reachable only beyond the joint limits");
    rig->comp_robot = r;
    return 0;
}

/* The compensated commands c[2] (rig_comp_weights() over the joints of the
 * poses predicted to age + delay - i cycle) and the uncompensated joint
 * targets x[2] (T_LE, T_LG, this cycle's), each by IK from the last
 * command. 0 (comp_text, comp_robot filled) when one is out of reach or
 * reachable only beyond the limits: the IK fault. */
static int comp_targets(rig_t *rig, double age, hil_xform_t T_LE, hil_xform_t T_LG, double (*c)[RIG_NJ],
                        double (*x)[RIG_NJ])
{
    const rig_config_t *cfg = &rig->cfg;
    double w[RIG_COMP_NS];
    const int ns = rig_comp_weights(&cfg->servo, w), nd = rig_servo_ndelay(&cfg->servo);
    hil_xform_t T_bF[2];
    rig_flange_targets(cfg, T_LE, T_LG, T_bF);
    for (int r = 0; r < 2; r++) {
        int rc = rig_ik_nearest(&cfg->robot[r], T_bF[r], rig->sup.q[r], x[r]);
        if (rc != RIG_OK)
            return comp_fail(rig, r, rc, "at this cycle");
    }
    memset(c, 0, sizeof(double) * 2 * RIG_NJ);
    for (int i = 0; i < ns; i++) {
        hil_xform_t T_IE, T_IG, T_LEp, T_LGp;
        truth_poses_ahead(cfg, &rig->truth, &rig->acc, age + (nd - i) * cfg->servo.cycle, &T_IE, &T_IG);
        rig_map(cfg, &rig->anchor, T_IE, T_IG, &T_LEp, &T_LGp);
        rig_flange_targets(cfg, T_LEp, T_LGp, T_bF);
        for (int r = 0; r < 2; r++) {
            double q[RIG_NJ];
            int rc = rig_ik_nearest(&cfg->robot[r], T_bF[r], x[r], q);
            if (rc != RIG_OK)
                return comp_fail(rig, r, rc, "predicted over the delay");
            for (int j = 0; j < RIG_NJ; j++)
                c[r][j] += w[i] * q[j];
        }
    }
    return 1;
}

void rig_step(rig_t *rig, int64_t t_us, rig_out_t *out)
{
    const rig_config_t *cfg = &rig->cfg;
    memset(out, 0, sizeof *out);
    out->fault = RIG_FAULT_NONE;
    out->fault_robot = -1;
    out->fault_text = "";
    int raised = RIG_FAULT_NONE;
    double age = rig->have_truth ? (double)(t_us - rig->truth.utime) * 1e-6 : INFINITY;
    int have_target = rig->have_truth && age <= cfg->sup.truth_timeout;
    int active = rig->sup.state == RIG_SUP_TRACKING || rig->sup.state == RIG_SUP_ALIGNING;
    if (rig->pending_jump && active) {
        rig_sup_fault(&rig->sup, RIG_FAULT_JUMP, -1, rig->jump_text);
        raised = RIG_FAULT_JUMP;
    }
    rig->pending_jump = 0;
    if (active && !have_target && raised == RIG_FAULT_NONE) {
        snprintf(rig->text, sizeof rig->text, "PLANT_TRUTH silent for %.3f s (watchdog %.3f s)",
                 rig->have_truth ? age : 0.0, cfg->sup.truth_timeout);
        rig_sup_fault(&rig->sup, RIG_FAULT_INPUT_STALE, -1, rig->text);
        raised = RIG_FAULT_INPUT_STALE;
    }
    hil_xform_t T_IE = hil_xform_identity(), T_IG = hil_xform_identity(), T_LE = T_IE, T_LG = T_IE;
    if (have_target) {
        /* a truth stamped slightly ahead of this cycle (clocks of two hosts or
         * two clock sources) is taken back along its velocities too */
        truth_poses(cfg, &rig->truth, fmax(age, -cfg->sup.truth_timeout), &T_IE, &T_IG);
        if (!rig->anchored) {
            rig->anchor = rig_anchor_at(cfg, T_IG);
            rig->anchored = 1;
        }
        rig_map(cfg, &rig->anchor, T_IE, T_IG, &T_LE, &T_LG);
        if (!rig->placed && rig->sup.state == RIG_SUP_IDLE) {
            int rp = place(rig, T_LE, T_LG);
            if (rp != RIG_FAULT_NONE)
                raised = rp;
        }
    }
    int r2 = RIG_FAULT_NONE;
    const int active_now = rig->sup.state == RIG_SUP_TRACKING || rig->sup.state == RIG_SUP_ALIGNING;
    if (cfg->servo.compensate && active_now) {
        int ok = have_target && raised == RIG_FAULT_NONE;
        if (ok && !comp_targets(rig, fmax(age, -cfg->sup.truth_timeout), T_LE, T_LG, rig->cmd_c, rig->cmd_x)) {
            rig_sup_fault(&rig->sup, RIG_FAULT_IK, rig->comp_robot, rig->comp_text);
            raised = RIG_FAULT_IK;
        }
        r2 = rig_sup_step_joints(&rig->sup, cfg, have_target, (const double(*)[RIG_NJ])rig->cmd_c,
                                 (const double(*)[RIG_NJ])rig->cmd_x, out->q_cmd);
    } else
        r2 = rig_sup_step(&rig->sup, cfg, have_target, T_LE, T_LG, out->q_cmd);
    if (raised == RIG_FAULT_NONE)
        raised = r2;
    memcpy(out->qd_cmd, rig->sup.qd, sizeof out->qd_cmd);
    for (int r = 0; r < 2; r++) {
        rig_servo_step(&rig->servo[r], out->q_cmd[r]);
        memcpy(out->q[r], rig->have_act[r] ? rig->act_q[r] : rig->servo[r].q, sizeof out->q[r]);
        memcpy(out->qd[r], rig->have_act[r] ? rig->act_qd[r] : rig->servo[r].qd, sizeof out->qd[r]);
        rig->have_act[r] = 0;
        out->T_bF[r] = rig_fk(&cfg->robot[r], out->q[r]);
    }
    rig_geom_t g;
    rig_geom_eval(cfg, out->q, &g);
    out->T_LC = hil_xform_mul(g.T_LE, cfg->T_EC);
    out->T_LM = hil_xform_mul(g.T_LG, cfg->T_GM);
    if (have_target) {
        hil_xform_t rel_truth = hil_xform_mul(hil_xform_inverse(T_IE), T_IG);
        hil_xform_t rel_act = hil_xform_mul(hil_xform_inverse(g.T_LE), g.T_LG);
        out->track_err_m = hil_v3_norm(hil_v3_sub(rel_act.p, rel_truth.p));
        out->track_err_rad = rot_angle(rel_act.R, rel_truth.R);
    } else {
        out->track_err_m = out->track_err_rad = NAN;
    }
    out->state = rig->sup.state;
    if (raised != RIG_FAULT_NONE) {
        out->fault = raised;
        out->fault_robot = rig->sup.fault_robot;
        out->fault_text = rig->sup.fault_text;
    }
    if (rig->placed)
        margins_update(rig, out, &g);
    for (int r = 0; r < 2; r++) {
        memcpy(rig->prev_qd[r], out->qd[r], sizeof rig->prev_qd[r]);
        rig->prev_flange[r] = g.flange_L[r];
    }
    rig->have_prev = rig->placed;
}

void rig_set_actual(rig_t *rig, int r, const double q[RIG_NJ], const double qd[RIG_NJ])
{
    if (r < 0 || r > 1)
        return;
    memcpy(rig->act_q[r], q, sizeof rig->act_q[r]);
    memcpy(rig->act_qd[r], qd, sizeof rig->act_qd[r]);
    rig->have_act[r] = 1;
}

void rig_raise_fault(rig_t *rig, int code, int robot, const char *text) { rig_sup_fault(&rig->sup, code, robot, text); }

int rig_start_pose(const rig_t *rig, double (*q0)[RIG_NJ])
{
    if (!rig->placed || rig->sup.state == RIG_SUP_IDLE)
        return 0;
    memcpy(q0, rig->q0, sizeof rig->q0);
    return 1;
}

int rig_reset(rig_t *rig)
{
    if (rig_sup_reset(&rig->sup) != 0)
        return -1;
    rig->anchored = 0;
    rig->rebase = 1;
    rig->pending_jump = 0;
    return 0;
}

void rig_margins_print(const rig_t *rig, FILE *f)
{
    const rig_margins_t *m = &rig->m;
    const double d = 180.0 / M_PI;
    for (int r = 0; r < 2; r++) {
        const rig_robot_t *rb = &rig->cfg.robot[r];
        fprintf(f, "rig_margin robot %c joint_limit_deg", 'A' + r);
        for (int j = 0; j < RIG_NJ; j++)
            fprintf(f, " %.2f", m->joint_min[r][j] * d);
        fprintf(f, "\nrig_margin robot %c rate_use_pct", 'A' + r);
        for (int j = 0; j < RIG_NJ; j++)
            fprintf(f, " %.2f", 100.0 * m->rate_peak[r][j] / rb->qd_max[j]);
        fprintf(f, "\nrig_margin robot %c accel_use_pct", 'A' + r);
        for (int j = 0; j < RIG_NJ; j++)
            fprintf(f, " %.2f", 100.0 * m->acc_peak[r][j] / rb->qdd_max[j]);
        fprintf(f, "\nrig_margin robot %c flange_speed_peak_m_s %.4f of %.4f\n", 'A' + r, m->flange_speed_peak[r],
                rig->cfg.sup.flange_speed_max);
    }
    fprintf(f, "rig_margin cell_box_min_m %.4f\n", m->box_min);
    fprintf(f, "rig_margin clearance_min_m %.4f (limit %.4f)\n", m->clearance_min, rig->cfg.sup.clearance_min);
    fprintf(f, "rig_margin track_err_peak_mm %.4f deg %.4f over %lld cycles\n", m->err_m_peak * 1e3,
            m->err_rad_peak * d, (long long)m->cycles);
}

void rig_draw_frame_fill(const rig_config_t *cfg, double t, const double (*q)[RIG_NJ], rig_draw_frame_t *f)
{
    f->t = t;
    for (int r = 0; r < 2; r++) {
        hil_vec3_t pts[RIG_NPTS];
        rig_fk_points(&cfg->robot[r], q[r], pts);
        for (int i = 0; i < RIG_NPTS; i++)
            hil_v3_store(hil_xform_apply(cfg->T_Lb[r], pts[i]), f->arm[r][i]);
    }
    rig_geom_t g;
    rig_geom_eval(cfg, q, &g);
    hil_v3_store(g.E_L, f->arm[0][RIG_NPTS]);
    hil_v3_store(g.G_L, f->arm[1][RIG_NPTS]);
    hil_xform_t T_LC = hil_xform_mul(g.T_LE, cfg->T_EC), T_LM = hil_xform_mul(g.T_LG, cfg->T_GM);
    hil_v3_store(T_LC.p, f->cam[0]);
    hil_v3_store(hil_v3_axpy(T_LC.p, 0.25, hil_m3_col(T_LC.R, 2)), f->cam[1]);
    const double c[4][2] = {{-0.1, -0.1}, {0.1, -0.1}, {0.1, 0.1}, {-0.1, 0.1}};
    for (int i = 0; i < 4; i++)
        hil_v3_store(hil_xform_apply(T_LM, hil_v3(c[i][0], c[i][1], 0.0)), f->tag[i]);
}
