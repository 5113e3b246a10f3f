/* The safety supervisor between the mapping and the robots (rig.h,
 * "supervisor"; docs/RIG.md, "Safety supervisor"): the cell's geometry for a
 * command, the checks, braking and the fault latch. The mapping is
 * rig_map.c, the servos rig_servo.c, the whole rig's step rig.c. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig/rig.h"

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* ---- geometry ------------------------------------------------------------------ */

/* Distance between segments p1-q1 and p2-q2 (closest points by the
 * clamped normal equations). */
static double seg_dist(hil_vec3_t p1, hil_vec3_t q1, hil_vec3_t p2, hil_vec3_t q2)
{
    hil_vec3_t d1 = hil_v3_sub(q1, p1), d2 = hil_v3_sub(q2, p2), r = hil_v3_sub(p1, p2);
    double a = hil_v3_dot(d1, d1), e = hil_v3_dot(d2, d2), f = hil_v3_dot(d2, r);
    double s, t;
    const double eps = 1e-18;
    if (a <= eps && e <= eps)
        return hil_v3_norm(r);
    if (a <= eps) {
        s = 0.0;
        t = clamp(f / e, 0.0, 1.0);
    } else {
        double c = hil_v3_dot(d1, r);
        if (e <= eps) {
            t = 0.0;
            s = clamp(-c / a, 0.0, 1.0);
        } else {
            double b = hil_v3_dot(d1, d2), den = a * e - b * b;
            s = den > eps ? clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
            t = (b * s + f) / e;
            if (t < 0.0) {
                t = 0.0;
                s = clamp(-c / a, 0.0, 1.0);
            } else if (t > 1.0) {
                t = 1.0;
                s = clamp((b - c) / a, 0.0, 1.0);
            }
        }
    }
    hil_vec3_t c1 = hil_v3_axpy(p1, s, d1), c2 = hil_v3_axpy(p2, t, d2);
    return hil_v3_norm(hil_v3_sub(c1, c2));
}

void rig_geom_eval(const rig_config_t *cfg, const double (*q)[RIG_NJ], rig_geom_t *g)
{
    hil_xform_t T_LF[2];
    for (int r = 0; r < 2; r++) {
        T_LF[r] = hil_xform_mul(cfg->T_Lb[r], rig_fk(&cfg->robot[r], q[r]));
        g->flange_L[r] = T_LF[r].p;
    }
    g->T_LE = hil_xform_mul(T_LF[0], cfg->T_FE);
    g->T_LG = hil_xform_mul(T_LF[1], cfg->T_FG);
    g->E_L = g->T_LE.p;
    g->G_L = g->T_LG.p;
    const rig_sup_config_t *sc = &cfg->sup;
    hil_vec3_t xG = hil_m3_col(g->T_LG.R, 0);
    hil_vec3_t d = hil_v3_sub(g->E_L, g->G_L);
    double ax = hil_v3_dot(d, xG);
    double rad = hil_v3_norm(hil_v3_axpy(d, -ax, xG));
    g->in_corridor = ax >= -sc->corridor_depth && ax <= sc->corridor_length && rad <= sc->corridor_radius;
    g->clearance = g->in_corridor
                       ? INFINITY
                       : seg_dist(g->flange_L[0], g->E_L, g->flange_L[1], g->G_L) - sc->tool_radius - sc->mockup_radius;
}

static int in_box(const rig_sup_config_t *sc, hil_vec3_t p, double m)
{
    return p.x >= sc->box_min.x + m && p.y >= sc->box_min.y + m && p.z >= sc->box_min.z + m &&
           p.x <= sc->box_max.x - m && p.y <= sc->box_max.y - m && p.z <= sc->box_max.z - m;
}

/* ---- supervisor ------------------------------------------------------------------ */

const char *rig_fault_name(int code)
{
    static const char *const names[] = {"none", "input_stale",  "ik",        "joint_limit", "rate",  "workspace",
                                        "jump", "flange_speed", "clearance", "accel",       "input", "rsi"};
    return code >= 0 && code <= RIG_FAULT_RSI ? names[code] : "?";
}

void rig_sup_init(rig_sup_t *s, const double (*q0)[RIG_NJ])
{
    memset(s, 0, sizeof *s);
    s->state = RIG_SUP_IDLE;
    s->fault_robot = -1;
    memcpy(s->q, q0, sizeof s->q);
    memcpy(s->ref_q, q0, sizeof s->ref_q);
    s->ref_n = 2; /* at rest at q0 */
}

void rig_sup_fault(rig_sup_t *s, int code, int robot, const char *text)
{
    if (s->fault != RIG_FAULT_NONE)
        return; /* the first fault is the one latched */
    s->fault = code;
    s->fault_robot = robot;
    snprintf(s->fault_text, sizeof s->fault_text, "%s", text ? text : rig_fault_name(code));
    s->state = RIG_SUP_SAFE;
}

int rig_sup_reset(rig_sup_t *s)
{
    if (s->state != RIG_SUP_SAFE)
        return -1;
    for (int r = 0; r < 2; r++)
        for (int j = 0; j < RIG_NJ; j++)
            if (s->qd[r][j] != 0.0)
                return -1;
    s->fault = RIG_FAULT_NONE;
    s->fault_robot = -1;
    s->fault_text[0] = '\0';
    s->have_tgt = 0;
    s->ref_n = 0;
    s->state = RIG_SUP_ALIGNING;
    return 0;
}

/* Braking: every joint of both robots towards rest at its acceleration limit. */
static void brake(rig_sup_t *s, const rig_config_t *cfg)
{
    const double dt = cfg->servo.cycle;
    for (int r = 0; r < 2; r++)
        for (int j = 0; j < RIG_NJ; j++) {
            double v = s->qd[r][j], dv = cfg->robot[r].qdd_max[j] * dt;
            v = fabs(v) <= dv ? 0.0 : v - copysign(dv, v);
            s->qd[r][j] = v;
            s->q[r][j] += v * dt;
        }
}

/* Where the joints come to rest if braking starts after moving to q at qd. */
static void brake_point(const rig_config_t *cfg, int r, const double q[RIG_NJ], const double qd[RIG_NJ],
                        double qs[RIG_NJ])
{
    const double dt = cfg->servo.cycle;
    for (int j = 0; j < RIG_NJ; j++) {
        double v = fabs(qd[j]);
        qs[j] = q[j] + copysign(v * v / (2.0 * cfg->robot[r].qdd_max[j]) + v * dt, qd[j]);
    }
}

/* Check a candidate command c (rates cd) against everything; 0 or a fault
 * code with *robot and text filled. */
static int check(const rig_sup_t *s, const rig_config_t *cfg, const double (*c)[RIG_NJ], const double (*cd)[RIG_NJ],
                 int *robot, char *text, size_t ntext)
{
    const rig_sup_config_t *sc = &cfg->sup;
    const double dt = cfg->servo.cycle;
    double stop[2][RIG_NJ];
    for (int r = 0; r < 2; r++) {
        const rig_robot_t *rb = &cfg->robot[r];
        *robot = r;
        for (int j = 0; j < RIG_NJ; j++) {
            if (!isfinite(c[r][j]) || !isfinite(cd[r][j])) {
                snprintf(text, ntext, "robot %c joint %d: non-finite command", 'A' + r, j + 1);
                return RIG_FAULT_INPUT;
            }
            if (fabs(cd[r][j]) > sc->rate_frac * rb->qd_max[j]) {
                snprintf(text, ntext, "robot %c joint %d: rate %.3f rad/s beyond %.3f", 'A' + r, j + 1, cd[r][j],
                         sc->rate_frac * rb->qd_max[j]);
                return RIG_FAULT_RATE;
            }
            if (fabs(cd[r][j] - s->qd[r][j]) > rb->qdd_max[j] * dt) {
                snprintf(text, ntext, "robot %c joint %d: acceleration %.2f rad/s^2 beyond %.2f", 'A' + r, j + 1,
                         (cd[r][j] - s->qd[r][j]) / dt, rb->qdd_max[j]);
                return RIG_FAULT_ACCEL;
            }
        }
        brake_point(cfg, r, c[r], cd[r], stop[r]);
        for (int j = 0; j < RIG_NJ; j++) {
            double lo = rb->q_min[j] + sc->limit_margin, hi = rb->q_max[j] - sc->limit_margin;
            if (!(c[r][j] >= lo && c[r][j] <= hi && stop[r][j] >= lo && stop[r][j] <= hi)) {
                snprintf(text, ntext, "robot %c joint %d: %.4f rad (stopping at %.4f) outside [%.4f, %.4f]", 'A' + r,
                         j + 1, c[r][j], stop[r][j], lo, hi);
                return RIG_FAULT_JOINT_LIMIT;
            }
        }
    }
    rig_geom_t gc, gs, gp;
    rig_geom_eval(cfg, c, &gc);
    rig_geom_eval(cfg, stop, &gs);
    rig_geom_eval(cfg, s->q, &gp);
    const rig_geom_t *gg[2] = {&gc, &gs};
    for (int k = 0; k < 2; k++) {
        const rig_geom_t *g = gg[k];
        const hil_vec3_t pts[4] = {g->flange_L[0], g->flange_L[1], g->E_L, g->G_L};
        static const char *const pname[4] = {"flange A", "flange B", "tool tip E", "capture point G"};
        for (int i = 0; i < 4; i++)
            if (!in_box(sc, pts[i], sc->margin_m)) {
                *robot = i == 0 || i == 2 ? 0 : 1;
                snprintf(text, ntext, "%s at %.3f; %.3f; %.3f m outside the cell%s", pname[i], pts[i].x, pts[i].y,
                         pts[i].z, k ? " (braking path)" : "");
                return RIG_FAULT_WORKSPACE;
            }
        if (!(g->clearance >= sc->clearance_min + sc->margin_m)) {
            *robot = 0;
            snprintf(text, ntext, "tool-mockup clearance %.3f m below %.3f m outside the capture corridor%s",
                     g->clearance, sc->clearance_min + sc->margin_m, k ? " (braking path)" : "");
            return RIG_FAULT_CLEARANCE;
        }
    }
    for (int r = 0; r < 2; r++) {
        double v = hil_v3_norm(hil_v3_sub(gc.flange_L[r], gp.flange_L[r])) / dt;
        if (v > sc->flange_speed_max) {
            *robot = r;
            snprintf(text, ntext, "robot %c flange speed %.3f m/s beyond %.3f", 'A' + r, v, sc->flange_speed_max);
            return RIG_FAULT_FLANGE_SPEED;
        }
    }
    return RIG_FAULT_NONE;
}

/* Braking-point bound: the largest rate v (upper: stop <= hi) or the
 * smallest (lower: stop >= lo) with which the braking point of q + v dt
 * stays within the bound b (brake_point(): q + 2 v dt + v |v| / (2 A)). */
static double stop_rate_bound(double q, double b, double A, double dt, int upper)
{
    double e = upper ? b - q : q - b, v;
    if (e >= 0.0)
        v = A * (-2.0 * dt + sqrt(4.0 * dt * dt + 2.0 * e / A));
    else
        v = A * (2.0 * dt - sqrt(4.0 * dt * dt - 2.0 * e / A));
    return upper ? v : -v;
}

void rig_sup_joint_bounds(const rig_sup_t *s, const rig_config_t *cfg, int r, int j, double *lo, double *hi)
{
    const double dt = cfg->servo.cycle;
    const rig_robot_t *rb = &cfg->robot[r];
    const rig_sup_config_t *sc = &cfg->sup;
    const double q = s->q[r][j], qd = s->qd[r][j], A = rb->qdd_max[j];
    const double R = sc->rate_frac * rb->qd_max[j];
    const double ql = rb->q_min[j] + sc->limit_margin, qh = rb->q_max[j] - sc->limit_margin;
    double vlo = fmax(fmax(-R, qd - A * dt), fmax((ql - q) / dt, stop_rate_bound(q, ql, A, dt, 0)));
    double vhi = fmin(fmin(R, qd + A * dt), fmin((qh - q) / dt, stop_rate_bound(q, qh, A, dt, 1)));
    /* rounding: the bounds are kept by check()'s own arithmetic */
    const double eps = 1e-9 * (1.0 + fabs(q));
    *lo = q + vlo * dt + eps;
    *hi = q + vhi * dt - eps;
}

/* The cycle from the joint targets c[2] on (code: a fault already found
 * for them, with robot and text): the commands (tracking: c, limited to
 * rig_sup_joint_bounds() when limit; aligning: towards c), the checks, the
 * latch. */
static int sup_joints(rig_sup_t *s, const rig_config_t *cfg, int code, int robot, char *text, size_t ntext,
                      double (*c)[RIG_NJ], int limit)
{
    const double dt = cfg->servo.cycle;
    double cd[2][RIG_NJ];
    if (code == RIG_FAULT_NONE) {
        int done = 1;
        for (int r = 0; r < 2; r++)
            for (int j = 0; j < RIG_NJ; j++) {
                if (s->state == RIG_SUP_TRACKING) {
                    if (limit) {
                        double lo, hi;
                        rig_sup_joint_bounds(s, cfg, r, j, &lo, &hi);
                        if (lo <= hi)
                            c[r][j] = clamp(c[r][j], lo, hi);
                    }
                    cd[r][j] = (c[r][j] - s->q[r][j]) / dt;
                    continue;
                }
                /* aligning: towards the target at align_frac of the limits */
                double f = cfg->sup.align_frac, vm = f * cfg->sup.rate_frac * cfg->robot[r].qd_max[j];
                double am = f * cfg->robot[r].qdd_max[j], e = c[r][j] - s->q[r][j];
                /* the target's own rate fed forward, plus a braking-distance law on the error */
                double v_ff = s->have_tgt ? clamp((c[r][j] - s->tgt[r][j]) / dt, -vm, vm) : 0.0;
                double v = v_ff + copysign(sqrt(2.0 * am * fabs(e)), e);
                if ((e >= 0.0 && v * dt > e) || (e < 0.0 && v * dt < e))
                    v = e / dt; /* land on it */
                v = clamp(clamp(v, -vm, vm), s->qd[r][j] - am * dt, s->qd[r][j] + am * dt);
                cd[r][j] = v;
                double target = c[r][j];
                s->tgt[r][j] = target;
                c[r][j] = s->q[r][j] + v * dt;
                /* tracking may take over once the next step needs little acceleration */
                if (fabs(target - c[r][j]) > 0.25 * cfg->robot[r].qdd_max[j] * dt * dt ||
                    fabs(v - v_ff) > 0.25 * cfg->robot[r].qdd_max[j] * dt)
                    done = 0;
            }
        code = check(s, cfg, (const double(*)[RIG_NJ])c, (const double(*)[RIG_NJ])cd, &robot, text, ntext);
        if (code == RIG_FAULT_NONE) {
            memcpy(s->q, c, sizeof s->q);
            memcpy(s->qd, cd, sizeof s->qd);
            if (s->state == RIG_SUP_ALIGNING && done)
                s->state = RIG_SUP_TRACKING;
            s->have_tgt = s->state == RIG_SUP_ALIGNING;
        }
    }
    if (code != RIG_FAULT_NONE) {
        rig_sup_fault(s, code, robot, text);
        s->n_refused++;
        brake(s, cfg);
    } else {
        s->n_forwarded++;
    }
    return code;
}

int rig_sup_step(rig_sup_t *s, const rig_config_t *cfg, int have_target, hil_xform_t T_LE, hil_xform_t T_LG,
                 double (*q_out)[RIG_NJ])
{
    int raised = RIG_FAULT_NONE;
    if (s->state == RIG_SUP_TRACKING || s->state == RIG_SUP_ALIGNING) {
        char text[160];
        int robot = -1, code = RIG_FAULT_NONE;
        double c[2][RIG_NJ];
        if (!have_target) {
            code = RIG_FAULT_INPUT_STALE;
            snprintf(text, sizeof text, "no target while %s", s->state == RIG_SUP_TRACKING ? "tracking" : "aligning");
        }
        hil_xform_t T_bF[2];
        if (code == RIG_FAULT_NONE) {
            const double *chk[4] = {&T_LE.p.x, &T_LG.p.x, &T_LE.R.m[0][0], &T_LG.R.m[0][0]};
            const int nchk[4] = {3, 3, 9, 9};
            for (int i = 0; i < 4 && code == RIG_FAULT_NONE; i++)
                for (int k = 0; k < nchk[i]; k++)
                    if (!isfinite(chk[i][k])) {
                        code = RIG_FAULT_INPUT;
                        snprintf(text, sizeof text, "non-finite target");
                        break;
                    }
            rig_flange_targets(cfg, T_LE, T_LG, T_bF);
        }
        for (int r = 0; r < 2 && code == RIG_FAULT_NONE; r++) {
            int rc = rig_ik_nearest(&cfg->robot[r], T_bF[r], s->q[r], c[r]);
            if (rc != RIG_OK) {
                code = RIG_FAULT_IK;
                robot = r;
                snprintf(text, sizeof text, "robot %c: flange target %s", 'A' + r,
                         rc == RIG_EUNREACHABLE ? "out of reach" : "reachable only beyond the joint limits");
            }
        }
        raised = sup_joints(s, cfg, code, robot, text, sizeof text, c, 0);
    } else if (s->state == RIG_SUP_SAFE) {
        brake(s, cfg);
    }
    memcpy(q_out, s->q, sizeof s->q);
    return raised;
}

int rig_sup_step_joints(rig_sup_t *s, const rig_config_t *cfg, int have_target, const double (*c)[RIG_NJ],
                        const double (*x)[RIG_NJ], double (*q_out)[RIG_NJ])
{
    int raised = RIG_FAULT_NONE;
    if (s->state == RIG_SUP_TRACKING || s->state == RIG_SUP_ALIGNING) {
        char text[160];
        int robot = -1, code = RIG_FAULT_NONE;
        double cc[2][RIG_NJ];
        memcpy(cc, c, sizeof cc);
        if (!have_target) {
            code = RIG_FAULT_INPUT_STALE;
            snprintf(text, sizeof text, "no target while %s", s->state == RIG_SUP_TRACKING ? "tracking" : "aligning");
        }
        for (int r = 0; r < 2 && code == RIG_FAULT_NONE; r++)
            for (int j = 0; j < RIG_NJ; j++)
                if (!isfinite(cc[r][j]) || !isfinite(x[r][j])) {
                    code = RIG_FAULT_INPUT;
                    robot = r;
                    snprintf(text, sizeof text, "non-finite target");
                    break;
                }
        /* the reference as the uncompensated supervisor would check it, from its own previous values */
        const double dt = cfg->servo.cycle;
        if (code == RIG_FAULT_NONE && s->state == RIG_SUP_TRACKING && s->ref_n >= 2) {
            rig_sup_t ref = *s;
            double xd[2][RIG_NJ];
            memcpy(ref.q, s->ref_q, sizeof ref.q);
            memcpy(ref.qd, s->ref_qd, sizeof ref.qd);
            for (int r = 0; r < 2; r++)
                for (int j = 0; j < RIG_NJ; j++)
                    xd[r][j] = (x[r][j] - s->ref_q[r][j]) / dt;
            char rtext[128];
            code = check(&ref, cfg, x, (const double(*)[RIG_NJ])xd, &robot, rtext, sizeof rtext);
            if (code != RIG_FAULT_NONE)
                snprintf(text, sizeof text, "reference: %s", rtext);
        }
        if (code == RIG_FAULT_NONE) {
            for (int r = 0; r < 2; r++)
                for (int j = 0; j < RIG_NJ; j++) {
                    if (s->ref_n >= 1)
                        s->ref_qd[r][j] = (x[r][j] - s->ref_q[r][j]) / dt;
                    s->ref_q[r][j] = x[r][j];
                }
            s->ref_n = s->ref_n < 2 ? s->ref_n + 1 : 2;
        }
        raised = sup_joints(s, cfg, code, robot, text, sizeof text, cc, 1);
    } else if (s->state == RIG_SUP_SAFE) {
        brake(s, cfg);
    }
    memcpy(q_out, s->q, sizeof s->q);
    return raised;
}
