/* The modes (controller.h, "the controller"): wait / approach / captured /
 * safe / abort, the input and abort rules, the identification manoeuvre's
 * phase and the capture dwell window; ctl_cycle(), which commands through
 * the motion law of ctl_motion.c. */
#include "controller/ctl_internal.h"

#include <math.h>
#include <string.h>

const char *ctl_mode_name(int mode)
{
    static const char *const names[] = {"wait", "approach", "captured", "safe", "abort"};
    return mode >= 0 && mode <= 4 ? names[mode] : "?";
}

const char *ctl_why_name(int why)
{
    static const char *const names[] = {"",
                                        "no fresh JOINT_STATE",
                                        "no fresh GYRO",
                                        "no fresh CAMERA_POSE",
                                        "target lost",
                                        "joints or gyro lost",
                                        "estimate implausible",
                                        "non-finite command",
                                        "joint near its limit",
                                        "dead reckoning (no fresh CAMERA_POSE)"};
    return why >= 0 && why <= 9 ? names[why] : "?";
}

/* Mean of the dwell window: 1 when the camera covered the whole window
 * without a gap longer than camera_timeout. */
static int window_mean(const ctl_t *ctl, int64_t now_us, double *dP, double *dPhi)
{
    int64_t from = now_us - (int64_t)llround(ctl->c.dwell * 1e6);
    hil_vec3_t sp = hil_v3_zero(), sa = hil_v3_zero();
    int n = 0, covered = 0;
    int64_t newer = now_us, gap_max = (int64_t)llround(ctl->c.camera_timeout * 1e6);
    for (int k = 0; k < ctl->win_count; k++) {
        const win_sample_t *w = &ctl->win[(ctl->win_head - 1 - k + WIN_N) % WIN_N];
        if (newer - w->utime > gap_max)
            return 0;
        if (w->utime < from) {
            covered = 1;
            break;
        }
        sp = hil_v3_add(sp, w->dP_E);
        sa = hil_v3_add(sa, w->dPhi_E);
        n++;
        newer = w->utime;
    }
    if (!covered || n < 2)
        return 0;
    *dP = hil_v3_norm(hil_v3_scale(sp, 1.0 / n));
    *dPhi = hil_v3_norm(hil_v3_scale(sa, 1.0 / n));
    return 1;
}

static void hold(ctl_t *ctl, ctl_output_t *out, int mode, int why)
{
    ctl->mode = mode;
    ctl->why = why;
    out->mode = mode;
    out->why = why;
    out->hold = 1;
    memset(out->theta_dot_d, 0, sizeof out->theta_dot_d);
    memset(ctl->td_prev, 0, sizeof ctl->td_prev);
    out->v_d_I = out->omega_d_I = hil_v3_zero();
}

int ctl_cycle(ctl_t *ctl, int64_t now_us, ctl_output_t *out)
{
    const ctl_config_t *c = &ctl->c;
    memset(out, 0, sizeof *out);
    ctl_mass_in_use(ctl, &out->gamma, &out->b0_B);
    out->ik.scale = 1.0;
    if (!ctl->started) {
        ctl->started = 1;
        ctl->t_first = ctl->t_inputs_ok = now_us;
    }
    if (ctl->m.have_camera) {
        out->have_pose = 1;
        out->camera_age_us = now_us - ctl->m.camera_utime;
    }
    if (ctl->mode == CTL_MODE_ABORT) {
        hold(ctl, out, CTL_MODE_ABORT, ctl->why);
        return 0;
    }
    int fresh_j = ctl->m.have_joints && (double)(now_us - ctl->m.joints_utime) * US <= c->joint_timeout;
    int fresh_g = ctl->m.have_gyro && (double)(now_us - ctl->m.gyro_utime) * US <= c->gyro_timeout;
    int fresh_c = ctl->m.have_camera && (double)(now_us - ctl->m.camera_utime) * US <= c->camera_timeout;
    int idle = !ctl->m.have_joints || !ctl->m.have_gyro || !ctl->m.have_camera ? CTL_MODE_WAIT : CTL_MODE_SAFE;
    if (fresh_j && fresh_g)
        ctl->t_inputs_ok = now_us;
    if (!fresh_j || !fresh_g) {
        if ((double)(now_us - ctl->t_inputs_ok) * US > c->input_lost)
            hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_INPUT_LOST);
        else
            hold(ctl, out, idle, !fresh_j ? CTL_WHY_NO_JOINTS : CTL_WHY_NO_GYRO);
        return 0;
    }
    /* A stale camera: dead reckoning for up to dead_reckon s past
     * camera_timeout on the approach (never in the manoeuvre, whose error
     * is to a moving pose), else holding; aborted when lost for long. */
    int dr = 0;
    if (!fresh_c) {
        /* lost since the last measurement, or since start-up if none came */
        double since = (double)(now_us - (ctl->m.have_camera ? ctl->m.camera_utime : ctl->t_first)) * US;
        int in_man = c->man_enabled && !ctl->man_done;
        dr = ctl->dr_have && !in_man && !ctl->captured && since <= c->camera_timeout + c->dead_reckon;
        if (since > (ctl->m.have_camera ? c->target_lost : c->input_lost)) {
            hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_TARGET_LOST);
            return 0;
        }
        if (!dr) {
            hold(ctl, out, idle, CTL_WHY_NO_CAMERA);
            return 0;
        }
    }
    for (int i = 0; i < HIL_NJ; i++)
        if (ctl->m.theta[i] < c->theta_min[i] + c->joint_margin ||
            ctl->m.theta[i] > c->theta_max[i] - c->joint_margin) {
            hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_JOINT_LIMIT);
            return 0;
        }

    hil_kin_t kin;
    hil_mat3_t R_IB;
    if (ctl_kinematics(ctl, &kin, &R_IB, out) != 0 || (dr && ctl_dead_reckon(ctl, &kin, now_us, out) != 0)) {
        hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_NONFINITE);
        return 0;
    }
    if (!dr)
        ctl_dead_reckon_ref(ctl, &kin, now_us, out);

    /* The identification manoeuvre (identification mode): from the first
     * commanding cycle for man_duration s the motion law tracks its D(t)
     * instead of G; at its end the integral action starts afresh and the
     * approach to capture follows. */
    int man = 0;
    double tm = 0.0;
    if (c->man_enabled && !ctl->man_done) {
        if (!ctl->man_started) {
            ctl->man_started = 1;
            ctl->man_t0 = now_us;
        }
        tm = (double)(now_us - ctl->man_t0) * US;
        if (tm >= c->man_duration) {
            ctl->man_done = 1;
            ctl->v_i_I = ctl->omega_i_I = hil_v3_zero();
        } else {
            man = 1;
        }
    }
    out->manoeuvre = man;

    if (ctl_command(ctl, &kin, R_IB, man, tm, out) != 0) {
        hold(ctl, out, CTL_MODE_ABORT, CTL_WHY_NONFINITE);
        return 0;
    }

    /* Capture: the dwell window's mean within the tolerance, never while
     * the manoeuvre runs; latched. */
    if (window_mean(ctl, now_us, &out->dP_mean, &out->dPhi_mean) && !man && out->dP_mean <= c->tol_position &&
        out->dPhi_mean <= c->tol_attitude)
        ctl->captured = 1;
    ctl->mode = out->mode = ctl->captured ? CTL_MODE_CAPTURED : CTL_MODE_APPROACH;
    ctl->why = out->why = dr ? CTL_WHY_DEAD_RECKONING : CTL_WHY_NONE;
    out->hold = 0;
    return 0;
}
