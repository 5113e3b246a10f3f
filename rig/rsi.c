/* RSI: the configuration (config/rig/rsi.ini) and the lab's rules on each
 * robot's link (rig/rsi.h, docs/RIG.md "RSI"). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "rig/rsi.h"

static int get_str(hil_config_t *c, const char *g, const char *k, char *dst, size_t cap, GError **err)
{
    const char *s;
    if (hil_config_get_string(c, g, k, &s, err) != 0)
        return -1;
    if (strlen(s) == 0 || strlen(s) >= cap)
        return hil_config_error_value(c, g, k, "a non-empty name", err);
    g_strlcpy(dst, s, cap);
    return 0;
}

/* The elements the robot sends (its <SEND><ELEMENTS>): AIPos and IPOC at
 * least (the rig needs the axes, and echoes the IPOC). */
static int get_send(hil_config_t *c, rig_rsi_config_t *cfg, GError **err)
{
    const char *s;
    if (hil_config_get_string(c, "rsi", "send", &s, err) != 0)
        return -1;
    static const char *const names[4] = {"RIst", "AIPos", "Delay", "IPOC"};
    static const unsigned bits[4] = {RIG_RSI_HAVE_RIST, RIG_RSI_HAVE_AIPOS, RIG_RSI_HAVE_DELAY, RIG_RSI_HAVE_IPOC};
    gchar **parts = g_strsplit(s, ";", -1);
    unsigned mask = 0;
    int bad = 0;
    for (int i = 0; parts[i]; i++) {
        const char *w = g_strstrip(parts[i]);
        int k = 0;
        while (k < 4 && strcmp(w, names[k]) != 0)
            k++;
        if (k == 4)
            bad = 1;
        else
            mask |= bits[k];
    }
    g_strfreev(parts);
    if (bad || !(mask & RIG_RSI_HAVE_AIPOS) || !(mask & RIG_RSI_HAVE_IPOC))
        return hil_config_error_value(c, "rsi", "send", "a ';' list of RIst, AIPos, Delay, IPOC with AIPos and IPOC",
                                      err);
    cfg->send = mask;
    const char *rcv;
    if (hil_config_get_string(c, "rsi", "receive", &rcv, err) != 0)
        return -1;
    if (strcmp(rcv, "AK") == 0)
        cfg->receive = RIG_RSI_HAVE_AK;
    else if (strcmp(rcv, "RKorr") == 0)
        cfg->receive = RIG_RSI_HAVE_RKORR;
    else
        return hil_config_error_value(
            c, "rsi", "receive", "AK (axis corrections AK.A1 .. AK.A6) or RKorr (Cartesian, RKorr.X .. RKorr.C)", err);
    return 0;
}

static int get6(hil_config_t *c, const char *g, const char *k, double lo, double hi, double v[6], GError **err)
{
    if (hil_config_get_doubles(c, g, k, v, 6, err) != 0)
        return -1;
    for (int j = 0; j < 6; j++)
        if (!(v[j] >= lo && v[j] <= hi)) {
            char what[80];
            g_snprintf(what, sizeof what, "six values within [%g, %g]", lo, hi);
            return hil_config_error_value(c, g, k, what, err);
        }
    return 0;
}

static int load(hil_config_t *c, const rig_robot_t *robot, rig_rsi_config_t *cfg, GError **err)
{
    long late, lost, prio;
    if (get_str(c, "rsi", "bind", cfg->bind, sizeof cfg->bind, err) != 0 ||
        get_str(c, "rsi", "sentype", cfg->sentype, sizeof cfg->sentype, err) != 0 ||
        hil_config_get_double_in(c, "rsi", "cycle", 0.001, 0.1, &cfg->cycle, err) != 0 ||
        hil_config_get_int_in(c, "rsi", "late_limit", 0, 10000, &late, err) != 0 ||
        hil_config_get_int_in(c, "rsi", "lost_cycles", 1, 10000, &lost, err) != 0 ||
        hil_config_get_double_in(c, "rsi", "connect_timeout", 0.1, 600.0, &cfg->connect_timeout, err) != 0 ||
        hil_config_get_double_in(c, "rsi", "start_tol_deg", 0.0, 10.0, &cfg->start_tol_deg, err) != 0 ||
        hil_config_get_bool(c, "rsi", "holdon", &cfg->holdon, err) != 0 || get_send(c, cfg, err) != 0 ||
        hil_config_get_int_in(c, "rsi", "rt_priority", 0, 99, &prio, err) != 0 ||
        get6(c, "envelope", "ak_max_deg", 0.0, 360.0, cfg->ak_max_deg, err) != 0)
        return -1;
    if (prio == 1)
        return hil_config_error_value(c, "rsi", "rt_priority", "0 (normal scheduling) or 2..99", err);
    cfg->rt_priority = (int)prio;
    double ms = cfg->cycle * 1e3;
    if (fabs(ms - round(ms)) > 1e-9)
        return hil_config_error_value(c, "rsi", "cycle", "a whole number of ms (the IPOC counts ms): 0.004 or 0.012",
                                      err);
    cfg->late_limit = (int)late;
    cfg->lost_cycles = (int)lost;
    /* per cycle: the axis can move no further at its speed limit */
    const double d = 180.0 / M_PI;
    for (int j = 0; j < 6; j++)
        cfg->ak_step_max_deg[j] = robot->qd_max[j] * cfg->cycle * d;
    static const char *const rg[2] = {"robot_a", "robot_b"};
    for (int r = 0; r < 2; r++) {
        rig_rsi_robot_config_t *rc = &cfg->robot[r];
        long port, rport;
        if (hil_config_get_int_in(c, rg[r], "port", 0, 65535, &port, err) != 0 ||
            get_str(c, rg[r], "host", rc->host, sizeof rc->host, err) != 0 ||
            hil_config_get_int_opt(c, rg[r], "robot_port", 0, &rport, err) != 0)
            return -1;
        if (rport < 0 || rport > 65535)
            return hil_config_error_value(c, rg[r], "robot_port", "a port 0..65535 (0: any)", err);
        rc->port = (int)port;
        rc->robot_port = (int)rport;
        GError *e2 = NULL;
        double v[6];
        if (hil_config_get_doubles(c, rg[r], "start_deg", v, 6, &e2) == 0) {
            memcpy(rc->start_deg, v, sizeof v);
            rc->have_start = 1;
        } else if (e2->code != HIL_CONFIG_ERROR_MISSING) {
            g_propagate_error(err, e2);
            return -1;
        } else {
            g_error_free(e2);
        }
    }
    if (cfg->robot[0].port != 0 && cfg->robot[0].port == cfg->robot[1].port)
        return hil_config_error_value(c, "robot_b", "port", "a port other than robot_a's", err);
    return 0;
}

int rig_rsi_config_load(const char *path, const rig_robot_t *robot, rig_rsi_config_t *cfg, GError **err)
{
    memset(cfg, 0, sizeof *cfg);
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = load(c, robot, cfg, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

/* ---- the link's rules ----------------------------------------------------------- */

void rig_rsi_link_init(rig_rsi_link_t *l, int64_t now_us)
{
    memset(l, 0, sizeof *l);
    l->state = RIG_RSI_WAITING;
    l->started_us = now_us;
}

void rig_rsi_link_reset(rig_rsi_link_t *l, int64_t now_us)
{
    if (l->state == RIG_RSI_HOLDING)
        l->state = l->have_ref ? RIG_RSI_RECHECK : RIG_RSI_WAITING;
    l->started_us = now_us;
}

void rig_rsi_correction(const rig_rsi_config_t *cfg, const rig_robot_t *robot, const rig_rsi_link_t *l,
                        const double ak[6], double corr[6])
{
    if (cfg->receive != RIG_RSI_HAVE_RKORR) {
        memcpy(corr, ak, sizeof(double) * 6);
        return;
    }
    memset(corr, 0, sizeof(double) * 6);
    if (!l->have_ref)
        return;
    double a[RIG_NJ], q0[RIG_NJ], q[RIG_NJ];
    for (int j = 0; j < RIG_NJ; j++)
        a[j] = l->ref_deg[j] + ak[j];
    rig_rsi_axes_to_q(l->ref_deg, q0);
    rig_rsi_axes_to_q(a, q);
    hil_xform_t T0 = rig_fk(robot, q0), T = rig_fk(robot, q);
    rig_rsi_xform_to_xyzabc(hil_xform(hil_m3_mul(T.R, hil_m3_transpose(T0.R)), hil_v3_sub(T.p, T0.p)), corr);
}

int rig_rsi_actual(const rig_rsi_status_t *st, double q[RIG_NJ], double qd[RIG_NJ])
{
    if (!st->connected)
        return -1;
    rig_rsi_axes_to_q(st->last.aipos, q);
    memset(qd, 0, sizeof(double) * RIG_NJ);
    if (st->packets > 1 && st->last.ipoc > st->ipoc_prev) {
        double qp[RIG_NJ], dt = (double)(st->last.ipoc - st->ipoc_prev) * 1e-3;
        rig_rsi_axes_to_q(st->aipos_prev, qp);
        for (int j = 0; j < RIG_NJ; j++)
            qd[j] = (q[j] - qp[j]) / dt;
    }
    return 0;
}

static int trip(rig_rsi_link_t *l, char *text, size_t len, const char *fmt, ...) G_GNUC_PRINTF(4, 5);
static int trip(rig_rsi_link_t *l, char *text, size_t len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, len, fmt, ap);
    va_end(ap);
    l->state = RIG_RSI_HOLDING;
    return RIG_FAULT_RSI;
}

int rig_rsi_link_step(rig_rsi_link_t *l, const rig_rsi_config_t *cfg, int r, const double q_cmd[RIG_NJ], int tracking,
                      const rig_rsi_status_t *st, int64_t now_us, double ak[RIG_NJ], char *text, size_t text_len)
{
    const char R = (char)('A' + r);
    int fault = RIG_FAULT_NONE;
    memcpy(ak, l->ak, sizeof l->ak);
    if (l->state == RIG_RSI_HOLDING) {
        l->held_cycles++;
        return RIG_FAULT_NONE;
    }
    if (!st->connected) {
        if (tracking && (double)(now_us - l->started_us) * 1e-6 > cfg->connect_timeout)
            fault = trip(l, text, text_len, "RSI robot %c sent no packet within %.1f s of the start", R,
                         cfg->connect_timeout);
        return fault;
    }
    if (!l->have_ref) {
        memcpy(l->ref_deg, st->first_aipos, sizeof l->ref_deg);
        l->have_ref = 1;
    }
    const double silent = (double)(now_us - st->last_rx_us) * 1e-6;
    if (silent > cfg->lost_cycles * cfg->cycle)
        return trip(l, text, text_len, "RSI robot %c lost: no packet for %.1f ms (limit %d cycles, %.1f ms)", R,
                    silent * 1e3, cfg->lost_cycles, cfg->lost_cycles * cfg->cycle * 1e3);
    if (st->late_run > cfg->late_limit)
        return trip(l, text, text_len, "RSI robot %c: %d answers late in a row (limit %d)", R, st->late_run,
                    cfg->late_limit);
    if (!tracking)
        return RIG_FAULT_NONE; /* idle: the robot holds its start pose (AK as it was) */
    double cmd[RIG_NJ];
    rig_rsi_q_to_axes(q_cmd, cmd);
    if (l->state == RIG_RSI_WAITING || l->state == RIG_RSI_RECHECK) {
        /* Before the first motion (and again after a reset): the robot stands
         * where the rig's command begins, to start_tol_deg on every axis. */
        int jw = 0;
        double dw = 0.0;
        for (int j = 0; j < RIG_NJ; j++)
            if (fabs(cmd[j] - st->last.aipos[j]) > dw) {
                dw = fabs(cmd[j] - st->last.aipos[j]);
                jw = j;
            }
        if (dw > cfg->start_tol_deg)
            return trip(l, text, text_len,
                        "RSI robot %c is %.2f deg off the rig's start pose on A%d (tolerance %.2f deg): jog it to "
                        "A1..A6 = %.3f, %.3f, %.3f, %.3f, %.3f, %.3f deg",
                        R, dw, jw + 1, cfg->start_tol_deg, cmd[0], cmd[1], cmd[2], cmd[3], cmd[4], cmd[5]);
        l->state = RIG_RSI_MOVING;
    }
    double want[RIG_NJ];
    for (int j = 0; j < RIG_NJ; j++) {
        want[j] = cmd[j] - l->ref_deg[j];
        if (!(fabs(want[j]) <= cfg->ak_max_deg[j]))
            return trip(l, text, text_len,
                        "RSI robot %c: command out of the envelope: A%d correction %.4f deg beyond %.4f deg", R, j + 1,
                        want[j], cfg->ak_max_deg[j]);
        if (!(fabs(want[j] - l->ak[j]) <= cfg->ak_step_max_deg[j]))
            return trip(l, text, text_len,
                        "RSI robot %c: command out of the envelope: A%d moves %.3f deg in one cycle, beyond %.3f "
                        "deg (its speed limit)",
                        R, j + 1, want[j] - l->ak[j], cfg->ak_step_max_deg[j]);
    }
    memcpy(l->ak, want, sizeof want);
    memcpy(ak, want, sizeof want);
    return RIG_FAULT_NONE;
}
