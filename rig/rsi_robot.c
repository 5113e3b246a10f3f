/* The robot side of RSI for one robot (rig/rsi.h): what hil-rsi-robot
 * plays. Each cycle it sends its packet (its axes, its flange, its late
 * count, the IPOC), takes the sensor's answer if it echoes the IPOC
 * within the cycle, and moves its joints - the KR16's servo model
 * (rig_servo_step(): config/rig/rig.ini [servo], kr16.ini's rate and
 * acceleration limits) - to the start pose plus the corrections, within
 * the axis limits. A cycle without a taken answer is late; past the late
 * limit in a row, or on a correction beyond the robot side's limits, the
 * robot stops as a KUKA controller does (the motion ends, no more
 * packets). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig/rsi.h"

void rig_rsi_robot_init(rig_rsi_robot_t *e, const rig_rsi_config_t *cfg, int r, const rig_servo_config_t *servo,
                        const rig_robot_t *robot, const double start_deg[6], uint64_t ipoc0)
{
    memset(e, 0, sizeof *e);
    e->cfg = cfg;
    e->r = r;
    memcpy(e->start_deg, start_deg, sizeof e->start_deg);
    double q0[RIG_NJ];
    rig_rsi_axes_to_q(start_deg, q0);
    rig_servo_init(&e->servo, servo, robot, q0);
    e->ipoc = ipoc0;
}

int rig_rsi_robot_packet(rig_rsi_robot_t *e, char *buf, size_t cap)
{
    rig_rsi_rob_t p = {.have = e->cfg->send | RIG_RSI_HAVE_IPOC, .ipoc = e->ipoc, .delay = (long)e->late};
    g_strlcpy(p.type, "KUKA", sizeof p.type);
    rig_rsi_q_to_axes(e->servo.q, p.aipos);
    rig_rsi_xform_to_xyzabc(rig_fk(e->servo.robot, e->servo.q), p.rist);
    e->answered = 0;
    return rig_rsi_write_rob(&p, buf, cap);
}

static void stop(rig_rsi_robot_t *e, const char *text)
{
    if (!e->stopped)
        g_strlcpy(e->stop_text, text, sizeof e->stop_text);
    e->stopped = 1;
}

int rig_rsi_robot_answer(rig_rsi_robot_t *e, const char *buf, size_t len, int64_t latency_us)
{
    rig_rsi_sen_t s;
    char why[160];
    if (e->stopped)
        return 0;
    if (rig_rsi_parse_sen(buf, len, &s, why, sizeof why) != 0 || strcmp(s.type, e->cfg->sentype) != 0) {
        e->bad++;
        return 0;
    }
    if (s.ipoc != e->ipoc || e->answered) {
        e->wrong_ipoc++; /* an answer to another cycle (a late one) is no answer to this one */
        return 0;
    }
    int64_t b = latency_us / RIG_RSI_HIST_US;
    e->hist[b < 0 ? 0 : b > RIG_RSI_HIST_BINS ? RIG_RSI_HIST_BINS : b]++;
    e->lat_n++;
    if (latency_us > e->lat_max_us)
        e->lat_max_us = latency_us;
    if ((double)latency_us * 1e-6 > e->cfg->cycle)
        return 0; /* counted late at the cycle's end */
    double ak[6], rk[6] = {0};
    if (e->cfg->receive == RIG_RSI_HAVE_RKORR) {
        /* the flange at the start pose's moved by RKorr, through the inverse kinematics nearest to the joints */
        for (int j = 0; j < 6; j++)
            rk[j] = (s.rkorr_mask & (1u << j)) ? s.rkorr[j] : e->cfg->holdon ? e->rkorr[j] : 0.0;
        double q0[RIG_NJ], q[RIG_NJ], a[RIG_NJ];
        rig_rsi_axes_to_q(e->start_deg, q0);
        hil_xform_t T0 = rig_fk(e->servo.robot, q0), C = rig_rsi_xyzabc_to_xform(rk);
        hil_xform_t T = hil_xform(hil_m3_mul(C.R, T0.R), hil_v3_add(T0.p, C.p));
        if (rig_ik_nearest(e->servo.robot, T, e->servo.q, q) != 0) {
            char t[200];
            snprintf(t, sizeof t, "RSI stop: RKorr %.3f, %.3f, %.3f mm, %.3f, %.3f, %.3f deg out of reach", rk[0],
                     rk[1], rk[2], rk[3], rk[4], rk[5]);
            e->envelope++;
            stop(e, t);
            return 0;
        }
        rig_rsi_q_to_axes(q, a);
        for (int j = 0; j < 6; j++)
            s.ak[j] = a[j] - e->start_deg[j];
        s.ak_mask = 0x3fu;
    }
    for (int j = 0; j < 6; j++) {
        ak[j] = (s.ak_mask & (1u << j)) ? s.ak[j] : e->cfg->holdon ? e->ak[j] : 0.0;
        char t[160];
        if (fabs(ak[j]) > e->cfg->ak_max_deg[j]) {
            snprintf(t, sizeof t, "RSI stop: A%d correction %.3f deg beyond the limit %.3f deg", j + 1, ak[j],
                     e->cfg->ak_max_deg[j]);
            e->envelope++;
            stop(e, t);
            return 0;
        }
    }
    memcpy(e->ak, ak, sizeof ak);
    if (e->cfg->receive == RIG_RSI_HAVE_RKORR)
        memcpy(e->rkorr, rk, sizeof rk);
    e->answered = 1;
    e->sensor_seen = 1;
    return 1;
}

int rig_rsi_robot_cycle_end(rig_rsi_robot_t *e)
{
    if (e->stopped)
        return 0;
    e->cycles++;
    if (e->answered) {
        e->late_run = 0;
    } else if (e->sensor_seen) {
        e->late++;
        if (++e->late_run > e->late_run_max)
            e->late_run_max = e->late_run;
        if (e->late_run > e->cfg->late_limit) {
            char t[160];
            snprintf(t, sizeof t, "RSI stop: %d late answers in a row (limit %d), %lld late in %lld cycles",
                     e->late_run, e->cfg->late_limit, (long long)e->late, (long long)e->cycles);
            stop(e, t);
            e->stopped_late = 1;
            return 0;
        }
    }
    double a[RIG_NJ], q[RIG_NJ];
    for (int j = 0; j < RIG_NJ; j++)
        a[j] = e->start_deg[j] + e->ak[j];
    rig_rsi_axes_to_q(a, q);
    const rig_robot_t *rb = e->servo.robot;
    for (int j = 0; j < RIG_NJ; j++)
        q[j] = fmin(fmax(q[j], rb->q_min[j]), rb->q_max[j]);
    rig_servo_step(&e->servo, q);
    e->ipoc += (uint64_t)llround(e->cfg->cycle * 1e3);
    return 1;
}

int64_t rig_rsi_robot_latency(const rig_rsi_robot_t *e, double frac)
{
    if (frac >= 1.0)
        return e->lat_n > 0 ? e->lat_max_us : -1;
    return rig_rsi_hist_percentile(e->hist, e->lat_n, frac);
}
