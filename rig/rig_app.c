/* The hil-rig process (rig/rig_app.h). Over 600 lines: its configure now
 * also starts the RSI outputs (rig/rsi.h) and declares its channels' rates;
 * the cycle, the outputs and the faults share the app's state. */
#include "rig/rig_app.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_log.h"
#include "common/hil_time.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_fault_t.h"
#include "hil/hil_rig_state_t.h"
#include "hil/hil_robot_cmd_t.h"
#include "hil/hil_robot_state_t.h"
#include "rig/draw.h"

typedef rig_app_t app_t;

const char rig_app_summary[] =
    "Live: PLANT_TRUTH in; RIG_STATE every 4 ms, ROBOT_A_CMD, ROBOT_B_CMD, ROBOT_A_STATE and "
    "ROBOT_B_STATE every [servo] robot_every cycles (config); RIG_FAULT on a fault (latched: both "
    "robots brake and hold) and on a reset. A reset is a RIG_RESET message (rig_fault_t, code "
    "CODE_RESET; `hil-rig --reset`) or a restart. The "
    "margins to the robots' limits are printed at exit (docs/RIG.md).\n"
    "Lockstep: hil-rig wakes only at the multiples of the truth period T (the scenario's [plant] "
    "truth_rate_hz; at most 8 cycles apart; every cycle if the key is absent) and runs every cycle "
    "due by then, each stamped with its own cycle time and given the PLANT_TRUTH stamped before it: "
    "the payloads are those of --per-cycle. A RIG_RESET is taken at the first cycle of the next wake.\n"
    "Offline (no bus): --script or --log LOG, with --draw FILE.png.\n"
    "Exit: 0 on SIGINT/SIGTERM or the clock's STOP, or an offline run without a fault; 2 on a "
    "bad command line or config; 1 when LCM fails, on a clock ABORT, or an offline run faulted; "
    "3 --log: the log is damaged (the margins cover the events that could be read).\n"
    "--rsi FILE (config/rig/rsi.ini, docs/RIG.md \"RSI\"): the robots' axes are their actual joints, "
    "the commands go out as axis corrections; a lost, late or out-of-envelope robot is a fault.";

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

hil_reject_t rig_app_check_truth(rig_truth_reject_t r)
{
    switch (r) {
    case RIG_TRUTH_OK: return HIL_ACCEPT;
    case RIG_TRUTH_NONFINITE: return HIL_REJECT_NONFINITE;
    case RIG_TRUTH_REORDER: return HIL_REJECT_REORDER;
    default: /* non-unit quaternions, jumps (counted by the core under their own names too) */ return HIL_REJECT_RANGE;
    }
}

hil_reject_t rig_app_check_reset(int32_t code)
{
    return code == HIL_RIG_FAULT_T_CODE_RESET ? HIL_ACCEPT : HIL_REJECT_RANGE;
}

hil_reject_t rig_app_on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    app_t *a = user;
    rig_truth_t tr;
    truth_from_msg(msg, &tr);
    if (!a->batched)
        return rig_app_check_truth(rig_set_truth(a->rig, &tr));
    /* Batched: the core gets it just before the first cycle after its
     * stamp (apply_truths()), so that the cycles run later in one wake see
     * the inputs a rig woken at every cycle would. A message delivered at
     * step now was published before now: a stamp not older than that is
     * taken as now - 1. */
    if (a->queue->len >= RIG_APP_QUEUE_MAX) {
        if (a->queue_full++ == 0)
            fprintf(stderr,
                    "%s: PLANT_TRUTH queue full (%d samples between two wakes: hil-plant runs faster than "
                    "this scenario's truth_rate_hz?): dropping, counted as overflow\n",
                    hil_proc_name(a->proc), RIG_APP_QUEUE_MAX);
        return HIL_REJECT_OVERFLOW;
    }
    const int64_t now = hil_proc_now(a->proc);
    rig_app_truth_t q = {.at = tr.utime < now ? tr.utime : now - 1, .tr = tr};
    g_array_append_val(a->queue, q);
    return HIL_ACCEPT;
}

/* Batched: give the core, in arrival order, the queued truths stamped
 * before cycle c; a refused one is counted in the node (it was accepted
 * into the queue). */
static void apply_truths(app_t *a, int64_t c)
{
    guint n = 0;
    while (n < a->queue->len && g_array_index(a->queue, rig_app_truth_t, n).at < c) {
        rig_truth_reject_t r = rig_set_truth(a->rig, &g_array_index(a->queue, rig_app_truth_t, n).tr);
        if (r != RIG_TRUTH_OK)
            hil_node_count_reject(hil_proc_node(a->proc), rig_app_check_truth(r));
        n++;
    }
    if (n > 0)
        g_array_remove_range(a->queue, 0, n);
}

hil_reject_t rig_app_on_reset(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_rig_fault_t *m = msg;
    hil_reject_t r = rig_app_check_reset(m->code);
    if (r == HIL_ACCEPT)
        ((app_t *)user)->reset_requested = 1;
    return r;
}

/* One cycle's RIG_STATE (seq: the cycle), and the robots' ROBOT_*_CMD and
 * ROBOT_*_STATE when robot_seq >= 0 (their own count: every robot_every
 * cycles, the RSI telemetry decimated for the bus). */
static void publish_cycle(hil_proc_t *p, int64_t now, int64_t seq, int64_t robot_seq, const rig_out_t *o,
                          int latched_fault, int latched_robot)
{
    static const char *const cmd_ch[2] = {"ROBOT_A_CMD", "ROBOT_B_CMD"};
    static const char *const st_ch[2] = {"ROBOT_A_STATE", "ROBOT_B_STATE"};
    for (int r = 0; r < 2 && robot_seq >= 0; r++) {
        hil_robot_cmd_t c = {.utime = now, .seq = robot_seq, .robot = (int8_t)r};
        memcpy(c.q, o->q_cmd[r], sizeof c.q);
        memcpy(c.qd, o->qd_cmd[r], sizeof c.qd);
        HIL_PROC_PUBLISH(p, cmd_ch[r], hil_robot_cmd_t, &c);
        hil_robot_state_t s = {.utime = now, .seq = robot_seq, .robot = (int8_t)r};
        memcpy(s.q, o->q[r], sizeof s.q);
        memcpy(s.qd, o->qd[r], sizeof s.qd);
        hil_v3_store(o->T_bF[r].p, s.p_flange);
        hil_quat_store(hil_mat3_to_quat(o->T_bF[r].R), s.q_flange);
        s.fault_flags = latched_fault > 0 && latched_fault < 31 && (latched_robot == r || latched_robot < 0)
                            ? (int32_t)(1u << latched_fault)
                            : 0;
        HIL_PROC_PUBLISH(p, st_ch[r], hil_robot_state_t, &s);
    }
    hil_rig_state_t rs = {.utime = now, .seq = seq, .state = (int8_t)o->state};
    hil_v3_store(o->T_LC.p, rs.p_LC);
    hil_quat_store(hil_mat3_to_quat(o->T_LC.R), rs.q_LC);
    hil_v3_store(o->T_LM.p, rs.p_LM);
    hil_quat_store(hil_mat3_to_quat(o->T_LM.R), rs.q_LM);
    rs.track_err_m = isfinite(o->track_err_m) ? o->track_err_m : -1.0;
    rs.track_err_rad = isfinite(o->track_err_rad) ? o->track_err_rad : -1.0;
    HIL_PROC_PUBLISH(p, "RIG_STATE", hil_rig_state_t, &rs);
}

static void publish_fault(hil_proc_t *p, int64_t now, int64_t *seq, int robot, int code, const char *text)
{
    hil_rig_fault_t f = {.utime = now, .seq = (*seq)++, .robot = (int8_t)robot, .code = code, .text = (char *)text};
    HIL_PROC_PUBLISH(p, "RIG_FAULT", hil_rig_fault_t, &f);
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

/* The options' checks, the config and the core, live and offline: 0 or an
 * exit status with *err set. */
static int setup(app_t *a, GError **err)
{
    if ((a->script && a->log_path) || (a->draw_path && !a->script && !a->log_path) ||
        (a->script_s != 0.0 && !a->script) || !(a->script_s >= 0.0 && a->script_s <= 1e5)) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "--draw and --script-seconds need --script or --log (one of them), seconds within 1e5");
        return HIL_EXIT_USAGE;
    }
    const double def_times[3] = {0, 40, 80};
    memcpy(a->times, def_times, sizeof def_times);
    a->ntimes = 3;
    if (a->draw_times && (a->ntimes = parse_times(a->draw_times, a->times, 8)) < 1) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "--draw-times: expected up to 8 ascending times >= 0 s, got '%s'", a->draw_times);
        return HIL_EXIT_USAGE;
    }
    if (rig_config_load(a->rig_path ? a->rig_path : "config/rig/rig.ini",
                        a->robot_path ? a->robot_path : "config/rig/kr16.ini",
                        a->frames_path ? a->frames_path : "config/frames.ini",
                        a->scenario_path ? a->scenario_path : "config/scenario/paper.ini", &a->cfg, err) != 0)
        return HIL_EXIT_USAGE;
    a->rig = rig_create(&a->cfg);
    if (!a->rig) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "out of memory");
        return HIL_EXIT_FAILURE;
    }
    a->cyc = llround(a->cfg.servo.cycle * 1e6);
    return 0;
}

/* ---- live ------------------------------------------------------------------------ */

int rig_app_configure(hil_proc_t *p, void *app, GError **err)
{
    app_t *a = app;
    a->proc = p;
    a->latched = RIG_FAULT_NONE;
    a->latched_robot = -1;
    int st = setup(a, err);
    if (st != 0)
        return st;
    if (a->rsi_path) {
        if (hil_proc_cli(p)->clock != HIL_CLOCK_REALTIME) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                        "--rsi: the robots keep the RSI cycle on their own clock: real time only (--clock=realtime)");
            return HIL_EXIT_USAGE;
        }
        if (rig_rsi_config_load(a->rsi_path, &a->cfg.robot[0], &a->rsi, err) != 0)
            return HIL_EXIT_USAGE;
        /* The rig's cycle c sets a correction; the robot takes it with its
         * next packet k (d1 later, up to an RSI cycle), moves with it over
         * its cycle and reports the axes it reached with packet k + 1, one
         * RSI cycle on; the rig reads them at its first cycle after that
         * (d2 later, up to a rig cycle). The emulated servo shows the same
         * motion at cycle c itself, so the RSI rig sees its robots later by
         * T_rsi + d1 + d2, on average T_rsi + (T_rsi + T_rig) / 2: two
         * cycles when they are equal (then exactly: d1 + d2 = T for a
         * constant phase). The compensation predicts over that too
         * (docs/RIG.md, "RSI"), in whole rig cycles. */
        rig_destroy(a->rig);
        const double extra = a->rsi.cycle + 0.5 * (a->rsi.cycle + a->cfg.servo.cycle);
        a->cfg.servo.delay += (double)lround(extra / a->cfg.servo.cycle) * a->cfg.servo.cycle;
        if (!(a->rig = rig_create(&a->cfg))) {
            g_set_error(err, HIL_CONFIG_ERROR, 0, "out of memory");
            return HIL_EXIT_FAILURE;
        }
        if (!(a->rsi_srv = rig_rsi_server_create(&a->rsi, err)))
            return HIL_EXIT_FAILURE;
        const int64_t t = hil_mono_us();
        for (int r = 0; r < 2; r++)
            rig_rsi_link_init(&a->rsi_link[r], t);
        g_usleep(20000); /* the thread has set its priority */
        /* the cycle's commands too: one late by more than a cycle is served
         * stale (held) and shows in the equivalence error */
        if (a->rsi.rt_priority > 0 &&
            (!rig_rsi_server_realtime(a->rsi_srv) || rig_rsi_set_realtime(a->rsi.rt_priority - 1) != 0))
            fprintf(stderr, "%s: RSI rt_priority %d refused (no CAP_SYS_NICE?): normal scheduling\n", hil_proc_name(p),
                    a->rsi.rt_priority);
        fprintf(stderr, "%s: RSI sensor '%s' on %s ports %d (robot A from %s) and %d (robot B from %s)\n",
                hil_proc_name(p), a->rsi.sentype, a->rsi.bind, rig_rsi_server_port(a->rsi_srv, 0), a->rsi.robot[0].host,
                rig_rsi_server_port(a->rsi_srv, 1), a->rsi.robot[1].host);
    }
    a->batched = hil_proc_cli(p)->clock == HIL_CLOCK_LOCKSTEP && !a->per_cycle;
    /* the rates the set's receivers hold its channels to: RIG_STATE every
     * cycle, the robots' every robot_every cycles (publish_cycle()) */
    static const char *const robot_ch[] = {"ROBOT_A_CMD", "ROBOT_B_CMD", "ROBOT_A_STATE", "ROBOT_B_STATE"};
    hil_proc_publishes(p, "RIG_STATE", 1e6 / (double)a->cyc);
    for (size_t i = 0; i < G_N_ELEMENTS(robot_ch); i++)
        hil_proc_publishes(p, robot_ch[i], 1e6 / ((double)a->cyc * (a->cfg.robot_every > 1 ? a->cfg.robot_every : 1)));
    if (a->batched) {
        /* Without a known truth period the batched rig wakes every cycle
         * (still queueing the truth by stamp, which keeps it exact). */
        a->wake_period = a->cfg.truth_period_us > a->cyc ? a->cfg.truth_period_us : 0;
        a->queue = g_array_new(FALSE, FALSE, sizeof(rig_app_truth_t));
        if (a->cfg.truth_period_us == 0)
            fprintf(stderr, "%s: no usable [plant] truth_rate_hz in %s: waking every cycle\n", hil_proc_name(p),
                    a->scenario_path ? a->scenario_path : "config/scenario/paper.ini");
    }
    return 0;
}

/* RSI, before the core's cycle: each robot's reported axes are its actual joints. */
static void rsi_actuals(app_t *a)
{
    for (int r = 0; r < 2 && a->rsi_srv; r++) {
        rig_rsi_status_t st;
        double q[RIG_NJ], qd[RIG_NJ];
        rig_rsi_server_poll(a->rsi_srv, r, &st);
        if (rig_rsi_actual(&st, q, qd) == 0)
            rig_set_actual(a->rig, r, q, qd);
    }
}

/* RSI, after it: the lab's rules on each link, the corrections served; a
 * broken rule latches the rig's fault (safe state) and says why. */
static void rsi_serve(hil_proc_t *p, app_t *a, int64_t now, const rig_out_t *o)
{
    const int64_t t = hil_mono_us();
    /* the links follow once the rig has placed its robots (tracking, aligning, or braking from there); a fault
     * before the placement (a robot lost while the rig waits for its first truth) leaves the others waiting, AK 0 */
    double q0[2][RIG_NJ];
    const int placed = rig_start_pose(a->rig, q0);
    for (int r = 0; r < 2 && a->rsi_srv; r++) {
        rig_rsi_status_t st;
        rig_rsi_server_poll(a->rsi_srv, r, &st);
        double ak[RIG_NJ];
        char text[256];
        int f = rig_rsi_link_step(&a->rsi_link[r], &a->rsi, r, o->q_cmd[r], placed, &st, t, ak, text, sizeof text);
        double corr[RIG_NJ];
        rig_rsi_correction(&a->rsi, &a->cfg.robot[r], &a->rsi_link[r], ak, corr);
        rig_rsi_server_set(a->rsi_srv, r, corr);
        if (f != RIG_FAULT_NONE) {
            fprintf(stderr, "%s: t=%.3f s fault %s: %s\n", hil_proc_name(p), (double)now * 1e-6, rig_fault_name(f),
                    text);
            rig_raise_fault(a->rig, f, r, text);
            if (a->latched == RIG_FAULT_NONE) {
                a->latched = f;
                a->latched_robot = r;
                publish_fault(p, now, &a->fault_seq, r, f, text);
            }
        }
        if (st.foreign > a->rsi_foreign_told[r]) {
            fprintf(stderr, "%s: RSI robot %c: refused %lld packet(s) from %s (not the robot's address), %lld in all\n",
                    hil_proc_name(p), 'A' + r, (long long)(st.foreign - a->rsi_foreign_told[r]), st.foreign_from,
                    (long long)st.foreign);
            a->rsi_foreign_told[r] = st.foreign;
        }
    }
}

/* One RSI cycle at its grid time now: the pending reset, the core, the
 * outputs stamped now. */
static void run_cycle(hil_proc_t *p, app_t *a, int64_t now)
{
    const char *name = hil_proc_name(p);
    hil_node_t *node = hil_proc_node(p);
    if (a->reset_requested) {
        a->reset_requested = 0;
        if (rig_reset(a->rig) == 0) {
            publish_fault(p, now, &a->fault_seq, -1, HIL_RIG_FAULT_T_CODE_RESET,
                          "reset: latched fault cleared, aligning to the targets");
            a->latched = RIG_FAULT_NONE;
            a->latched_robot = -1;
            for (int r = 0; r < 2 && a->rsi_srv; r++)
                rig_rsi_link_reset(&a->rsi_link[r], hil_mono_us());
        } else {
            fprintf(stderr, "%s: reset refused (no fault latched, or still braking)\n", name);
        }
    }
    rig_out_t o;
    rsi_actuals(a);
    rig_step(a->rig, now, &o);
    rsi_serve(p, a, now, &o);
    if (o.fault != RIG_FAULT_NONE) {
        a->latched = o.fault;
        a->latched_robot = o.fault_robot;
        fprintf(stderr, "%s: t=%.3f s fault %s: %s\n", name, (double)now * 1e-6, rig_fault_name(o.fault), o.fault_text);
        publish_fault(p, now, &a->fault_seq, o.fault_robot, o.fault, o.fault_text);
    }
    const int every = a->cfg.robot_every > 1 ? a->cfg.robot_every : 1;
    const int64_t robot_seq = a->seq % every == 0 ? a->robot_seq++ : -1;
    publish_cycle(p, now, a->seq++, robot_seq, &o, a->latched, a->latched_robot);
    if (o.state == RIG_SUP_SAFE)
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, rig_fault_name(a->latched));
    else
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING,
                           o.state == RIG_SUP_IDLE ? "waiting for PLANT_TRUTH"
                                                   : (o.state == RIG_SUP_ALIGNING ? "aligning" : NULL));
}

int64_t rig_app_step(hil_proc_t *p, void *app, int64_t wake)
{
    app_t *a = app;
    if (!a->started) {
        a->started = 1;
        a->next = wake;
    }
    if (a->batched) {
        /* Every cycle due by this step, in order. Each sees the truths
         * stamped before it; all of them were published before this step
         * (stamp < cycle <= wake), so they have been delivered. A reset
         * is taken at the first cycle of the wake after it arrived. */
        while (a->next <= wake) {
            apply_truths(a, a->next);
            run_cycle(p, a, a->next);
            a->next += a->cyc;
        }
        if (a->wake_period == 0)
            return a->next;
        /* The first multiple of T at or after the next cycle: the truths
         * come at multiples of T (hil-plant's grid from its first step, 0
         * in lockstep), so no input arrives between a wake and the cycles
         * it runs, and the truth of step kT is in time for the cycles after kT.
         * A wake the master rounds up to its quantum only makes the batch
         * longer; a long T is cut into batches of RIG_APP_BATCH_MAX cycles. */
        int64_t w = (a->next + a->wake_period - 1) / a->wake_period * a->wake_period;
        return w < a->next + (RIG_APP_BATCH_MAX - 1) * a->cyc ? w : a->next + (RIG_APP_BATCH_MAX - 1) * a->cyc;
    }
    /* The cycle is computed for its grid time, not the (possibly late)
     * wake-up time: the RSI cycle is nominal, and late wake-ups in real
     * time catch up cycle by cycle instead of jerking the robots. */
    run_cycle(p, a, a->next);
    a->next += a->cyc;
    if (hil_proc_cli(p)->clock == HIL_CLOCK_REALTIME && a->next < wake - 100 * a->cyc)
        a->next = wake; /* far behind (suspended): skip; the supervisor will see the jump */
    return a->next;
}

/* Where the robots were placed (the start pose an operator jogs them to,
 * hil-rsi-robot --start), in KUKA's axes. */
static void print_start(const rig_t *rig)
{
    double q0[2][RIG_NJ], a[RIG_NJ];
    if (!rig_start_pose(rig, q0))
        return;
    for (int r = 0; r < 2; r++) {
        rig_rsi_q_to_axes(q0[r], a);
        printf("rig_start robot %c A1..A6 deg %.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", 'A' + r, a[0], a[1], a[2], a[3], a[4],
               a[5]);
    }
}

/* The margins and the truth rejects, on every end of a live run. */
int rig_app_finish(hil_proc_t *p, void *app, int status)
{
    (void)p;
    app_t *a = app;
    rig_margins_print(a->rig, stdout);
    for (int k = RIG_TRUTH_NONFINITE; k < RIG_TRUTH_NREJ; k++)
        printf("rig_reject %s %lld\n", rig_truth_reject_name(k), (long long)rig_truth_rejects(a->rig, k));
    if (a->rsi_srv) {
        print_start(a->rig);
        for (int r = 0; r < 2; r++) {
            rig_rsi_status_t st;
            rig_rsi_server_poll(a->rsi_srv, r, &st);
            printf("rig_rsi robot %c packets %lld answers %lld late %lld bad %lld foreign %lld%s%s answer_p50_us %lld "
                   "answer_p99_us %lld answer_max_us %lld robot_delay %ld\n",
                   'A' + r, (long long)st.packets, (long long)st.answers, (long long)st.late, (long long)st.bad,
                   (long long)st.foreign, st.foreign ? " last_foreign " : "", st.foreign ? st.foreign_from : "",
                   (long long)st.answer_us[0], (long long)st.answer_us[1], (long long)st.answer_us[2], st.last.delay);
        }
    }
    return status;
}

void rig_app_destroy(void *app)
{
    app_t *a = app;
    rig_rsi_server_destroy(a->rsi_srv);
    a->rsi_srv = NULL;
    rig_destroy(a->rig);
    a->rig = NULL;
    if (a->queue)
        g_array_free(a->queue, TRUE);
    a->queue = NULL;
}

/* ---- one-shot tools ------------------------------------------------------------ */

static int send_reset(const char *name, const char *url)
{
    GError *err = NULL;
    hil_node_t *node = hil_node_create(name, url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        g_error_free(err);
        return HIL_EXIT_FAILURE;
    }
    hil_rig_fault_t f = {.utime = hil_wall_utime(),
                         .seq = 0,
                         .robot = -1,
                         .code = HIL_RIG_FAULT_T_CODE_RESET,
                         .text = (char *)"operator reset"};
    int rc = HIL_PUBLISH(node, "RIG_RESET", hil_rig_fault_t, &f);
    hil_node_destroy(node);
    if (rc != 0)
        fprintf(stderr, "%s: publish failed\n", name);
    return rc != 0 ? HIL_EXIT_FAILURE : HIL_EXIT_OK;
}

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

/* The PLANT_TRUTH of a log, by its own utime, read with common/hil_log.h
 * (lengths checked against the file: a damaged header is damage named
 * with its offset, never an allocation or a read past it; LCM's own
 * reader crashed on a data length of 0x7fffffff). 0, -1 (unreadable or no
 * usable truth), or 1: damaged, the margins cover what was read. */
static int offline_log(offline_t *o, const char *path, const char *name)
{
    GError *err = NULL;
    hil_log_t *log = hil_log_open(path, &err);
    if (!log) {
        fprintf(stderr, "%s: %s: cannot read the log: %s\n", name, path, err->message);
        g_error_free(err);
        return -1;
    }
    int64_t n = 0, rejected = 0, first = -1;
    hil_log_event_t ev;
    int rc;
    while ((rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (rc == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            fprintf(stderr, "%s: %s: damaged at byte %" G_GINT64_FORMAT " (%" G_GINT64_FORMAT " bytes: %s)\n", name,
                    path, d->offset, d->length, d->reason);
            continue;
        }
        if (strcmp(ev.channel, "PLANT_TRUTH") != 0)
            continue;
        hil_plant_truth_t m;
        if (hil_plant_truth_t_decode(ev.data, 0, ev.datalen, &m) >= 0) {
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
    int64_t damaged = hil_log_damaged_count(log);
    if (damaged)
        fprintf(stderr,
                "%s: %s: %" G_GINT64_FORMAT " damaged stretch(es), %" G_GINT64_FORMAT
                " bytes: the margins cover the events that could be read\n",
                name, path, damaged, hil_log_damaged_bytes(log));
    hil_log_close(log);
    if (n > 0)
        offline_step_to(o, o->t); /* the last truth's cycle */
    printf("rig_log truth %lld rejected %lld span %.3f s\n", (long long)n, (long long)rejected,
           first < 0 ? 0.0 : (double)(o->t - first) * 1e-6);
    return n == 0 ? -1 : damaged ? 1 : 0;
}

/* --script or --log, with --draw: the exit status. */
static int offline(app_t *a, const char *name)
{
    g_autoptr(GError) err = NULL;
    int st = setup(a, &err);
    if (st != 0) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        return st;
    }
    rig_t *rig = a->rig;
    offline_t o = {.rig = rig, .cyc = a->cyc, .ndraw = a->draw_path ? a->ntimes : 0};
    memcpy(o.draw_at, a->times, sizeof a->times);
    int rc = 0, damaged = 0;
    if (a->script) {
        rig_script_t sc = rig_script_default(&a->cfg);
        int64_t end = llround((a->script_s > 0.0 ? a->script_s : sc.duration + 10.0) * 1e6);
        for (int64_t tt = 0; tt <= end; tt += 10000) {
            rig_truth_t tr;
            rig_script_truth(&sc, tt, &tr);
            offline_step_to(&o, tt - 1);
            rig_set_truth(rig, &tr);
        }
        offline_step_to(&o, end);
    } else if ((damaged = offline_log(&o, a->log_path, name)) < 0) {
        fprintf(stderr, "%s: %s: no usable PLANT_TRUTH in the log\n", name, a->log_path);
        rc = 1;
    }
    rig_margins_print(rig, stdout);
    print_start(rig);
    for (int k = RIG_TRUTH_NONFINITE; k < RIG_TRUTH_NREJ; k++)
        if (rig_truth_rejects(rig, k))
            printf("rig_reject %s %lld\n", rig_truth_reject_name(k), (long long)rig_truth_rejects(rig, k));
    if (a->draw_path) {
        double lo[3], hi[3];
        hil_v3_store(a->cfg.sup.box_min, lo);
        hil_v3_store(a->cfg.sup.box_max, hi);
        if (o.drawn == 0 || rig_draw_png(a->draw_path, lo, hi, o.frames, o.drawn) != 0) {
            fprintf(stderr, "%s: %s: cannot draw (%d frames in the run's span)\n", name, a->draw_path, o.drawn);
            rc = 1;
        } else {
            printf("rig_draw %s frames %d\n", a->draw_path, o.drawn);
        }
    }
    return rc != 0 || o.faults ? HIL_EXIT_FAILURE : damaged > 0 ? RIG_EXIT_DAMAGED : HIL_EXIT_OK;
}

int rig_app_parsed(hil_proc_t *p, void *app, GError **err)
{
    (void)err;
    app_t *a = app;
    const hil_cli_t *cli = hil_proc_cli(p);
    if (a->reset)
        return send_reset(cli->name, cli->lcm_url);
    if (a->script || a->log_path)
        return offline(a, cli->name);
    return HIL_PROC_CONTINUE;
}
