/* hil-rig: the two-robot kinematic-equivalence rig (rig/rig.h, docs/RIG.md).
 *
 * Live: PLANT_TRUTH in; every 4 ms ROBOT_A_CMD, ROBOT_B_CMD,
 * ROBOT_A_STATE, ROBOT_B_STATE and RIG_STATE out, RIG_FAULT on a fault and
 * on a reset; RIG_RESET (rig_fault_t, code CODE_RESET) in. Offline, without
 * a bus: --script (the scripted capture approach) or --log FILE (the
 * PLANT_TRUTH of a recorded run), printing the margins and drawing the rig
 * with --draw. --reset sends one RIG_RESET and exits.
 *
 * Exit: 0 on SIGINT/SIGTERM or the clock's STOP (or an offline run within
 * the limits); 2 on a bad command line or config; 1 when LCM fails, on a
 * clock ABORT, or when an offline run faults. */
#include <glib.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_node.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_fault_t.h"
#include "hil/hil_rig_state_t.h"
#include "hil/hil_robot_cmd_t.h"
#include "hil/hil_robot_state_t.h"
#include "rig/draw.h"
#include "rig/rig.h"

typedef struct app {
    rig_t *rig;
    int reset_requested;
} app_t;

static void truth_from_msg(const hil_plant_truth_t *m, rig_truth_t *tr)
{
    tr->utime = m->utime;
    tr->pe_I = hil_v3_load(m->pe_I);
    tr->ve_I = hil_v3_load(m->ve_I);
    tr->omegae_I = hil_v3_load(m->omegae_I);
    tr->q_IE = hil_quat_load(m->q_IE);
    tr->rt_I = hil_v3_load(m->rt_I);
    tr->vt_I = hil_v3_load(m->vt_I);
    tr->omegat_I = hil_v3_load(m->omegat_I);
    tr->q_IT = hil_quat_load(m->q_IT);
}

static hil_reject_t on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    app_t *a = user;
    rig_truth_t tr;
    truth_from_msg(msg, &tr);
    switch (rig_set_truth(a->rig, &tr)) {
    case RIG_TRUTH_OK:
        return HIL_ACCEPT;
    case RIG_TRUTH_NONFINITE:
        return HIL_REJECT_NONFINITE;
    case RIG_TRUTH_REORDER:
        return HIL_REJECT_REORDER;
    default: /* non-unit quaternions, jumps (counted by the core under their own names too) */
        return HIL_REJECT_RANGE;
    }
}

static hil_reject_t on_reset(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_rig_fault_t *m = msg;
    if (m->code != HIL_RIG_FAULT_T_CODE_RESET)
        return HIL_REJECT_RANGE;
    ((app_t *)user)->reset_requested = 1;
    return HIL_ACCEPT;
}

static int publish_cycle(hil_node_t *node, const rig_config_t *cfg, int64_t now, int64_t seq, const rig_out_t *o,
                         int latched_fault, int latched_robot)
{
    static const char *const cmd_ch[2] = {"ROBOT_A_CMD", "ROBOT_B_CMD"};
    static const char *const st_ch[2] = {"ROBOT_A_STATE", "ROBOT_B_STATE"};
    int rc = 0;
    for (int r = 0; r < 2; r++) {
        hil_robot_cmd_t c = {.utime = now, .seq = seq, .robot = (int8_t)r};
        memcpy(c.q, o->q_cmd[r], sizeof c.q);
        memcpy(c.qd, o->qd_cmd[r], sizeof c.qd);
        rc |= HIL_PUBLISH(node, cmd_ch[r], hil_robot_cmd_t, &c);
        hil_robot_state_t s = {.utime = now, .seq = seq, .robot = (int8_t)r};
        memcpy(s.q, o->q[r], sizeof s.q);
        memcpy(s.qd, o->qd[r], sizeof s.qd);
        hil_v3_store(o->T_bF[r].p, s.p_flange);
        hil_quat_store(hil_mat3_to_quat(o->T_bF[r].R), s.q_flange);
        s.fault_flags = latched_fault > 0 && latched_fault < 31 && (latched_robot == r || latched_robot < 0)
                            ? (int32_t)(1u << latched_fault)
                            : 0;
        rc |= HIL_PUBLISH(node, st_ch[r], hil_robot_state_t, &s);
    }
    hil_rig_state_t rs = {.utime = now, .seq = seq, .state = (int8_t)o->state};
    hil_v3_store(o->T_LC.p, rs.p_LC);
    hil_quat_store(hil_mat3_to_quat(o->T_LC.R), rs.q_LC);
    hil_v3_store(o->T_LM.p, rs.p_LM);
    hil_quat_store(hil_mat3_to_quat(o->T_LM.R), rs.q_LM);
    rs.track_err_m = isfinite(o->track_err_m) ? o->track_err_m : -1.0;
    rs.track_err_rad = isfinite(o->track_err_rad) ? o->track_err_rad : -1.0;
    rc |= HIL_PUBLISH(node, "RIG_STATE", hil_rig_state_t, &rs);
    (void)cfg;
    return rc;
}

static int publish_fault(hil_node_t *node, int64_t now, int64_t *seq, int robot, int code, const char *text)
{
    hil_rig_fault_t f = {.utime = now, .seq = (*seq)++, .robot = (int8_t)robot, .code = code, .text = (char *)text};
    return HIL_PUBLISH(node, "RIG_FAULT", hil_rig_fault_t, &f);
}

static int send_reset(const char *name, const char *url)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create(name, url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        g_error_free(err);
        return 1;
    }
    hil_rig_fault_t f = {.utime = hil_wall_utime(), .seq = 0, .robot = -1, .code = HIL_RIG_FAULT_T_CODE_RESET,
                         .text = (char *)"operator reset"};
    int rc = HIL_PUBLISH(node, "RIG_RESET", hil_rig_fault_t, &f);
    hil_node_destroy(node);
    if (rc != 0)
        fprintf(stderr, "%s: publish failed\n", name);
    return rc != 0 ? 1 : 0;
}

/* ---- offline runs ---------------------------------------------------------------- */

typedef struct offline {
    rig_t *rig;
    int64_t t, cyc, end;
    double draw_at[8];
    int ndraw, drawn;
    rig_draw_frame_t frames[8];
    int faults;
} offline_t;

static void offline_step_to(offline_t *o, int64_t until)
{
    while (o->t <= until) {
        rig_out_t out;
        rig_step(o->rig, o->t, &out);
        if (out.fault != RIG_FAULT_NONE) {
            printf("rig_fault t %.3f s %s: %s\n", (double)o->t * 1e-6, rig_fault_name(out.fault), out.fault_text);
            o->faults++;
        }
        while (o->drawn < o->ndraw && (double)o->t * 1e-6 >= o->draw_at[o->drawn])
            rig_draw_frame_fill(rig_config(o->rig), (double)o->t * 1e-6, (const double(*)[RIG_NJ])out.q,
                                &o->frames[o->drawn++]);
        o->t += o->cyc;
    }
}

/* The PLANT_TRUTH of a log, by its own utime. 0, or -1 (unreadable). */
static int offline_log(offline_t *o, const char *path, const char *name)
{
    struct stat sb;
    if (stat(path, &sb) != 0) {
        fprintf(stderr, "%s: %s: cannot read the log\n", name, path);
        return -1;
    }
    lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
    if (!log) {
        fprintf(stderr, "%s: %s: cannot read the log\n", name, path);
        return -1;
    }
    int64_t n = 0, rejected = 0, first = -1;
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        if (ev->datalen >= 0 && (int64_t)ev->datalen <= (int64_t)sb.st_size &&
            strcmp(ev->channel, "PLANT_TRUTH") == 0) {
            hil_plant_truth_t m;
            if (hil_plant_truth_t_decode(ev->data, 0, (int)ev->datalen, &m) >= 0) {
                rig_truth_t tr;
                truth_from_msg(&m, &tr);
                if (first < 0) {
                    first = m.utime;
                    o->t = m.utime;
                    for (int i = 0; i < o->ndraw; i++)
                        o->draw_at[i] += (double)first * 1e-6;
                }
                offline_step_to(o, m.utime - 1);
                if (rig_set_truth(o->rig, &tr) == RIG_TRUTH_OK)
                    n++;
                else
                    rejected++;
                hil_plant_truth_t_decode_cleanup(&m);
            } else {
                rejected++;
            }
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    if (n > 0)
        offline_step_to(o, o->t); /* the last truth's cycle */
    printf("rig_log truth %lld rejected %lld span %.3f s\n", (long long)n, (long long)rejected,
           first < 0 ? 0.0 : (double)(o->t - first) * 1e-6);
    return n > 0 ? 0 : -1;
}

static int parse_times(const char *s, double *out, int max)
{
    int n = 0;
    gchar **parts = g_strsplit(s, ",", -1);
    for (int i = 0; parts[i]; i++) {
        char *end;
        double v = g_ascii_strtod(parts[i], &end);
        if (end == parts[i] || *end != '\0' || !isfinite(v) || v < 0.0 || n >= max || (n > 0 && v < out[n - 1])) {
            n = -1;
            break;
        }
        out[n++] = v;
    }
    g_strfreev(parts);
    return n;
}

int main(int argc, char **argv)
{
    g_autofree gchar *rig_path = NULL, *robot_path = NULL, *frames_path = NULL, *scenario_path = NULL;
    g_autofree gchar *log_path = NULL, *draw_path = NULL, *draw_times = NULL;
    gboolean script = FALSE, reset = FALSE;
    gdouble script_s = 0.0;
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &rig_path, "Rig config (default config/rig/rig.ini)", "FILE"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &robot_path,
         "Robot geometry and limits, both robots (default config/rig/kr16.ini)", "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames_path,
         "Hand-eye and mockup transforms (default config/frames.ini)", "FILE"},
        {"scenario", 'S', 0, G_OPTION_ARG_FILENAME, &scenario_path,
         "Scenario; only [target] p_TG, q_TG are read (default config/scenario/paper.ini)", "FILE"},
        {"script", 0, 0, G_OPTION_ARG_NONE, &script,
         "Offline: run the scripted capture approach (no bus), print the margins", NULL},
        {"script-seconds", 0, 0, G_OPTION_ARG_DOUBLE, &script_s,
         "Length of the --script run (default: approach + 10 s)", "S"},
        {"log", 'l', 0, G_OPTION_ARG_FILENAME, &log_path,
         "Offline: run over the PLANT_TRUTH of an lcm log, print the margins", "LOG"},
        {"draw", 'd', 0, G_OPTION_ARG_FILENAME, &draw_path, "Offline: draw the rig at --draw-times into this PNG",
         "FILE.png"},
        {"draw-times", 0, 0, G_OPTION_ARG_STRING, &draw_times,
         "Times (s from the start, ascending, up to 8) to draw (default 0,40,80)", "T1,T2,..."},
        {"reset", 0, 0, G_OPTION_ARG_NONE, &reset, "Send one RIG_RESET request to a running hil-rig and exit", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-rig",
        .parameter = "- two-robot kinematic-equivalence rig (robot A: tool + camera, robot B: mockup)",
        .summary = "Live: PLANT_TRUTH in; ROBOT_A_CMD, ROBOT_B_CMD, ROBOT_A_STATE, ROBOT_B_STATE and RIG_STATE every "
                   "4 ms; RIG_FAULT on a fault (latched: both robots brake and hold) and on a reset. A reset is "
                   "a RIG_RESET message (rig_fault_t, code CODE_RESET; `hil-rig --reset`) or a restart. The "
                   "margins to the robots' limits are printed at exit (docs/RIG.md).\n"
                   "Offline (no bus): --script or --log LOG, with --draw FILE.png.\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP, or an offline run without a fault; 2 on a "
                   "bad command line or config; 1 when LCM fails, on a clock ABORT, or an offline run faulted.",
        .entries = entries,
        .options = HIL_CLI_NODE,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *name = cli.name;
    if (argc > 1) {
        fprintf(stderr, "%s: unexpected argument '%s'\n", name, argv[1]);
        return 2;
    }
    if (reset)
        return send_reset(name, cli.lcm_url);
    if ((script && log_path) || (draw_path && !script && !log_path) || (script_s != 0.0 && !script) ||
        !(script_s >= 0.0 && script_s <= 1e5)) {
        fprintf(stderr, "%s: --draw and --script-seconds need --script or --log (one of them), seconds within 1e5\n",
                name);
        return 2;
    }
    double times[8] = {0, 40, 80};
    int ntimes = 3;
    if (draw_times && (ntimes = parse_times(draw_times, times, 8)) < 1) {
        fprintf(stderr, "%s: --draw-times: expected up to 8 ascending times >= 0 s, got '%s'\n", name, draw_times);
        return 2;
    }

    rig_config_t cfg;
    g_autoptr(GError) err = NULL;
    if (rig_config_load(rig_path ? rig_path : "config/rig/rig.ini", robot_path ? robot_path : "config/rig/kr16.ini",
                        frames_path ? frames_path : "config/frames.ini",
                        scenario_path ? scenario_path : "config/scenario/paper.ini", &cfg, &err) != 0) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        return 2;
    }
    rig_t *rig = rig_create(&cfg);
    if (!rig) {
        fprintf(stderr, "%s: out of memory\n", name);
        return 1;
    }
    const int64_t cyc = llround(cfg.servo.cycle * 1e6);

    if (script || log_path) {
        offline_t o = {.rig = rig, .cyc = cyc, .ndraw = draw_path ? ntimes : 0};
        memcpy(o.draw_at, times, sizeof times);
        int rc = 0;
        if (script) {
            rig_script_t sc = rig_script_default(&cfg);
            int64_t end = llround((script_s > 0.0 ? script_s : sc.duration + 10.0) * 1e6);
            for (int64_t tt = 0; tt <= end; tt += 10000) {
                rig_truth_t tr;
                rig_script_truth(&sc, tt, &tr);
                offline_step_to(&o, tt - 1);
                rig_set_truth(rig, &tr);
            }
            offline_step_to(&o, end);
        } else if (offline_log(&o, log_path, name) != 0) {
            fprintf(stderr, "%s: %s: no usable PLANT_TRUTH in the log\n", name, log_path);
            rc = 1;
        }
        rig_margins_print(rig, stdout);
        for (int k = RIG_TRUTH_NONFINITE; k < RIG_TRUTH_NREJ; k++)
            if (rig_truth_rejects(rig, k))
                printf("rig_reject %s %lld\n", rig_truth_reject_name(k), (long long)rig_truth_rejects(rig, k));
        if (draw_path) {
            double lo[3], hi[3];
            hil_v3_store(cfg.sup.box_min, lo);
            hil_v3_store(cfg.sup.box_max, hi);
            if (o.drawn == 0 || rig_draw_png(draw_path, lo, hi, o.frames, o.drawn) != 0) {
                fprintf(stderr, "%s: %s: cannot draw (%d frames in the run's span)\n", name, draw_path, o.drawn);
                rc = 1;
            } else {
                printf("rig_draw %s frames %d\n", draw_path, o.drawn);
            }
        }
        rig_destroy(rig);
        return rc != 0 || o.faults ? 1 : 0;
    }

    /* ---- live ---- */
    app_t a = {.rig = rig};
    hil_node_t *node = hil_node_create(name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        rig_destroy(rig);
        return 1;
    }
    hil_clock_t *clk = hil_clock_create(node, cli.clock, &err);
    if (!clk || hil_node_subscribe(node, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), on_truth, &a) != 0 ||
        hil_node_subscribe_flags(node, "RIG_RESET", HIL_MSG(hil_rig_fault_t), HIL_SUB_NO_SEQ_CHECK, on_reset, &a) !=
            0) {
        fprintf(stderr, "%s: %s\n", name, err ? err->message : "cannot subscribe");
        if (clk)
            hil_clock_destroy(clk);
        hil_node_destroy(node);
        rig_destroy(rig);
        return 1;
    }
    int64_t seq = 0, fault_seq = 0;
    int latched = RIG_FAULT_NONE, latched_robot = -1, rc;
    int64_t next = hil_clock_now(clk);
    while ((rc = hil_clock_wait(clk, next)) == HIL_CLOCK_OK) {
        /* The cycle is computed for its grid time, not the (possibly late)
         * wake-up time: the RSI cycle is nominal, and late wake-ups in real
         * time catch up cycle by cycle instead of jerking the robots. */
        const int64_t wake = hil_clock_now(clk), now = next;
        int pub = 0;
        if (a.reset_requested) {
            a.reset_requested = 0;
            if (rig_reset(rig) == 0) {
                pub |= publish_fault(node, now, &fault_seq, -1, HIL_RIG_FAULT_T_CODE_RESET,
                                     "reset: latched fault cleared, aligning to the targets");
                latched = RIG_FAULT_NONE;
                latched_robot = -1;
            } else {
                fprintf(stderr, "%s: reset refused (no fault latched, or still braking)\n", name);
            }
        }
        rig_out_t o;
        rig_step(rig, now, &o);
        if (o.fault != RIG_FAULT_NONE) {
            latched = o.fault;
            latched_robot = o.fault_robot;
            fprintf(stderr, "%s: t=%.3f s fault %s: %s\n", name, (double)now * 1e-6, rig_fault_name(o.fault),
                    o.fault_text);
            pub |= publish_fault(node, now, &fault_seq, o.fault_robot, o.fault, o.fault_text);
        }
        pub |= publish_cycle(node, &cfg, now, seq++, &o, latched, latched_robot);
        if (pub != 0) {
            fprintf(stderr, "%s: publish failed\n", name);
            rc = HIL_CLOCK_ABORT;
            break;
        }
        if (o.state == RIG_SUP_SAFE)
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, rig_fault_name(latched));
        else
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING,
                               o.state == RIG_SUP_IDLE ? "waiting for PLANT_TRUTH"
                                                       : (o.state == RIG_SUP_ALIGNING ? "aligning" : NULL));
        hil_node_heartbeat(node, now, 1000000);
        next += cyc;
        if (cli.clock == HIL_CLOCK_REALTIME && next < wake - 100 * cyc)
            next = wake; /* far behind (suspended): skip; the supervisor will see the jump */
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", name, (double)hil_clock_now(clk) * 1e-6);
    rig_margins_print(rig, stdout);
    for (int k = RIG_TRUTH_NONFINITE; k < RIG_TRUTH_NREJ; k++)
        printf("rig_reject %s %lld\n", rig_truth_reject_name(k), (long long)rig_truth_rejects(rig, k));
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_STOPPING, NULL);
    hil_node_heartbeat(node, hil_clock_now(clk), 0);
    hil_clock_destroy(clk);
    hil_node_destroy(node);
    rig_destroy(rig);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
