/* hil-rig as a process: bad config and command line (one line, exit 2),
 * --help, the offline --script run with its margins and picture, and live
 * on a bus of its own: tracking PLANT_TRUTH, bad truth counted in the
 * HEARTBEAT, the watchdog's RIG_FAULT, the RIG_RESET and a clean SIGTERM.
 * In lockstep: the batched waking (one wake per truth period) publishes the
 * payloads of the per-cycle waking (--per-cycle), with hil-plant and with a
 * seeded adversarial truth feed (gaps, NaN, jumps, resets, off-grid phases,
 * truth periods the rig was not told), in fewer steps. */
#include <check.h>
#include <math.h>

#include "common/hil_clock.h"
#include "common/hil_node.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_fault_t.h"
#include "hil/hil_rig_state_t.h"
#include "hil/hil_robot_state_t.h"
#include "rig/rig.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

static char *copy_as(const char *dir, const char *name, const char *rel, const char *from, const char *to)
{
    char *src = g_build_filename(tp_root(), rel, NULL), *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    char *at = strstr(text, from);
    ck_assert_ptr_nonnull(at);
    GString *s = g_string_new_len(text, at - text);
    g_string_append(s, to);
    g_string_append(s, at + strlen(from));
    char *dst = g_build_filename(dir, name, NULL);
    ck_assert(g_file_set_contents(dst, s->str, -1, NULL));
    g_string_free(s, TRUE);
    g_free(text);
    g_free(src);
    return dst;
}

static char *copy_with(const char *dir, const char *rel, const char *from, const char *to)
{
    return copy_as(dir, "rig.ini", rel, from, to);
}

static void file_args(char out[4][600], const char *rig_ini)
{
    g_snprintf(out[0], 600, "--config=%s", rig_ini);
    g_snprintf(out[1], 600, "--robot=%s/config/rig/kr16.ini", tp_root());
    g_snprintf(out[2], 600, "--frames=%s/config/frames.ini", tp_root());
    g_snprintf(out[3], 600, "--scenario=%s/config/scenario/paper.ini", tp_root());
}

START_TEST(test_bad_config_and_cli)
{
    char *dir = tp_dir_new("hil-test-rig");
    char *ini =
        copy_with(dir, "config/rig/rig.ini", "q_FE = 0.809016994375; 0; 0.587785252292; 0", "q_FE = 0.7; 0; 0.7; 0");
    char fa[4][600];
    file_args(fa, ini);
    const char *args[] = {fa[0], fa[1], fa[2], fa[3], "--script", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "bad", "hil-rig", args), 20000000, NULL), 2);
    char *err = tp_read(dir, "bad", "err");
    ck_assert_msg(strstr(err, "rig.ini:") && strstr(err, "[tool_a] q_FE: expected a unit quaternion"), "%s", err);
    ck_assert_int_eq((int)(strchr(err, '\n') - err), (int)strlen(err) - 1); /* one line */
    g_free(err);
    const char *bogus[] = {"--bogus", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "cli", "hil-rig", bogus), 20000000, NULL), 2);
    const char *times[] = {"--script", "--draw=x.png", "--draw-times=5,1", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "times", "hil-rig", times), 20000000, NULL), 2);
    const char *help[] = {"--help", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "help", "hil-rig", help), 20000000, NULL), 0);
    char *out = tp_read(dir, "help", "out");
    const char *must[] = {"--config", "--robot",   "--frames", "--scenario",  "--script",
                          "--log",    "--draw",    "--reset",  "--lcm-url",   "--clock",
                          "--name",   "RIG_RESET", "Exit:",    "--per-cycle", "truth_rate_hz"};
    for (size_t i = 0; i < sizeof must / sizeof must[0]; i++)
        ck_assert_msg(strstr(out, must[i]) != NULL, "--help lacks %s", must[i]);
    g_free(out);
    g_free(ini);
    tp_dir_remove(dir);
}
END_TEST

START_TEST(test_script_margins_and_picture)
{
    char *dir = tp_dir_new("hil-test-rig");
    char ini[600], fa[4][600], draw[700];
    g_snprintf(ini, sizeof ini, "%s/config/rig/rig.ini", tp_root());
    file_args(fa, ini);
    g_snprintf(draw, sizeof draw, "--draw=%s/rig.png", dir);
    const char *args[] = {fa[0], fa[1], fa[2], fa[3], "--script", draw, "--draw-times=0,45,90", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "script", "hil-rig", args), 120000000, NULL), 0);
    char *out = tp_read(dir, "script", "out");
    ck_assert_msg(strstr(out, "rig_margin robot A joint_limit_deg") && strstr(out, "rig_margin robot B rate_use_pct") &&
                      strstr(out, "rig_draw") && strstr(out, "frames 3"),
                  "%s", out);
    /* every joint keeps a margin of at least 10 deg to its limits */
    for (int r = 0; r < 2; r++) {
        char key[64];
        g_snprintf(key, sizeof key, "rig_margin robot %c joint_limit_deg", 'A' + r);
        const char *p = strstr(out, key) + strlen(key);
        for (int j = 0; j < 6; j++) {
            char *end;
            double m = g_ascii_strtod(p, &end);
            ck_assert_ptr_ne(end, p);
            ck_assert_double_ge(m, 10.0);
            p = end;
        }
    }
    g_free(out);
    char *png = g_build_filename(dir, "rig.png", NULL), *data = NULL;
    gsize len = 0;
    ck_assert(g_file_get_contents(png, &data, &len, NULL));
    ck_assert_int_gt((int)len, 10000);
    ck_assert(memcmp(data, "\x89PNG", 4) == 0);
    g_free(data);
    g_free(png);
    tp_dir_remove(dir);
}
END_TEST

typedef struct watch {
    int64_t n_state, n_tracking, n_state_a;
    int8_t last_state;
    double last_err_m;
    int codes[128];
    int64_t rejects[8];
} watch_t;

static void on_state(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    watch_t *w = u;
    hil_rig_state_t m;
    if (hil_rig_state_t_decode(rb->data, 0, (int)rb->data_size, &m) < 0)
        return;
    w->n_state++;
    w->last_state = m.state;
    w->last_err_m = m.track_err_m;
    w->n_tracking += m.state == HIL_RIG_STATE_T_STATE_TRACKING;
    hil_rig_state_t_decode_cleanup(&m);
}

static void on_robot(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    hil_robot_state_t m;
    if (hil_robot_state_t_decode(rb->data, 0, (int)rb->data_size, &m) >= 0) {
        ((watch_t *)u)->n_state_a++;
        hil_robot_state_t_decode_cleanup(&m);
    }
}

static void on_fault(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    hil_rig_fault_t m;
    if (hil_rig_fault_t_decode(rb->data, 0, (int)rb->data_size, &m) < 0)
        return;
    if (m.code >= 0 && m.code < 128)
        ((watch_t *)u)->codes[m.code]++;
    hil_rig_fault_t_decode_cleanup(&m);
}

static void on_hb(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    hil_heartbeat_t m;
    if (hil_heartbeat_t_decode(rb->data, 0, (int)rb->data_size, &m) < 0)
        return;
    if (strcmp(m.name, "hil-rig") == 0)
        memcpy(((watch_t *)u)->rejects, m.rejects, sizeof((watch_t *)u)->rejects);
    hil_heartbeat_t_decode_cleanup(&m);
}

static void publish_truth(lcm_t *lcm, const rig_script_t *sc, int64_t t_us, int64_t seq, int nan)
{
    rig_truth_t tr;
    rig_script_truth(sc, t_us, &tr);
    hil_plant_truth_t m;
    memset(&m, 0, sizeof m);
    m.utime = hil_wall_utime();
    m.seq = seq;
    hil_v3_store(tr.pe_I, m.pe_I);
    hil_quat_store(tr.q_IE, m.q_IE);
    hil_v3_store(tr.ve_I, m.ve_I);
    hil_v3_store(tr.omegae_I, m.omegae_I);
    hil_v3_store(tr.rt_I, m.rt_I);
    hil_quat_store(tr.q_IT, m.q_IT);
    hil_v3_store(tr.vt_I, m.vt_I);
    hil_v3_store(tr.omegat_I, m.omegat_I);
    m.q_IB[0] = 1.0;
    if (nan)
        m.pe_I[1] = NAN;
    ck_assert_int_eq(hil_plant_truth_t_publish(lcm, "PLANT_TRUTH", &m), 0);
}

/* Publish truth at ~100 Hz (or not) for ms, handling the bus. */
static void run_for(lcm_t *lcm, const rig_script_t *sc, int64_t t0, int64_t *seq, int publish, int ms)
{
    int64_t end = tp_mono_us() + (int64_t)ms * 1000, next = tp_mono_us();
    while (tp_mono_us() < end) {
        if (publish && tp_mono_us() >= next) {
            publish_truth(lcm, sc, hil_wall_utime() - t0, (*seq)++, 0);
            next += 10000;
        }
        tp_pump(lcm, 2);
    }
}

START_TEST(test_live)
{
    char *dir = tp_dir_new("hil-test-rig");
    /* a watchdog a loaded test machine cannot trip by accident */
    char *ini = copy_with(dir, "config/rig/rig.ini", "truth_timeout = 0.1", "truth_timeout = 0.5");
    char fa[4][600], url_arg[128];
    file_args(fa, ini);
    char *url = tp_url(3);
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    watch_t w;
    memset(&w, 0, sizeof w);
    lcm_subscribe(lcm, "RIG_STATE", on_state, &w);
    lcm_subscribe(lcm, "ROBOT_A_STATE", on_robot, &w);
    lcm_subscribe(lcm, "RIG_FAULT", on_fault, &w);
    lcm_subscribe(lcm, "HEARTBEAT", on_hb, &w);
    lcm_handle_timeout(lcm, 0);
    const char *args[] = {fa[0], fa[1], fa[2], fa[3], url_arg, NULL};
    pid_t pid = tp_spawn(dir, "live", "hil-rig", args);
    rig_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.T_TG = hil_xform_identity();
    {
        char *fr = g_build_filename(tp_root(), "config/frames.ini", NULL),
             *sc = g_build_filename(tp_root(), "config/scenario/paper.ini", NULL),
             *ro = g_build_filename(tp_root(), "config/rig/kr16.ini", NULL);
        GError *err = NULL;
        ck_assert_int_eq(rig_config_load(ini, ro, fr, sc, &cfg, &err), 0);
        g_free(fr);
        g_free(sc);
        g_free(ro);
    }
    rig_script_t sc = rig_script_default(&cfg);
    int64_t seq = 0, t0 = hil_wall_utime();
    /* idle before truth: states flow */
    for (int k = 0; k < 300 && w.n_state < 10; k++) /* start-up may be slow on a loaded machine */
        run_for(lcm, &sc, t0, &seq, 0, 100);
    ck_assert_int_gt(w.n_state, 0);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_IDLE);
    run_for(lcm, &sc, t0, &seq, 1, 2000);
    ck_assert_int_gt(w.n_tracking, 50);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_TRACKING);
    ck_assert_double_le(w.last_err_m, 0.005);
    ck_assert_int_gt(w.n_state_a, 50);
    ck_assert_int_eq(w.codes[HIL_RIG_FAULT_T_CODE_INPUT_STALE], 0);
    /* bad truth: counted in the heartbeat, tracking goes on */
    publish_truth(lcm, &sc, hil_wall_utime() - t0, seq++, 1);
    run_for(lcm, &sc, t0, &seq, 1, 2000);
    ck_assert_int_ge(w.rejects[HIL_REJECT_NONFINITE], 1);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_TRACKING);
    /* silence: watchdog fault, robots stopped and latched */
    run_for(lcm, &sc, t0, &seq, 0, 2000);
    ck_assert_int_eq(w.codes[HIL_RIG_FAULT_T_CODE_INPUT_STALE], 1);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_SAFE);
    run_for(lcm, &sc, t0, &seq, 1, 1000);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_SAFE);
    /* the operator's reset (hil-rig --reset) clears it: aligning, then tracking */
    const char *rargs[] = {url_arg, "--reset", NULL};
    pid_t rp = tp_spawn(dir, "reset", "hil-rig", rargs);
    int st = -1;
    for (int k = 0; k < 400 && waitpid(rp, &st, WNOHANG) != rp; k++) /* truth keeps flowing meanwhile */
        run_for(lcm, &sc, t0, &seq, 1, 50);
    ck_assert(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    run_for(lcm, &sc, t0, &seq, 1, 6000);
    ck_assert_int_eq(w.codes[HIL_RIG_FAULT_T_CODE_RESET], 1);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_TRACKING);
    kill(pid, SIGTERM);
    ck_assert_int_eq(tp_wait(pid, 10000000, lcm), 0);
    char *out = tp_read(dir, "live", "out");
    ck_assert_msg(strstr(out, "rig_margin robot A joint_limit_deg") && strstr(out, "rig_reject nonfinite 1"), "%s",
                  out);
    g_free(out);
    lcm_destroy(lcm);
    g_free(url);
    g_free(ini);
    tp_dir_remove(dir);
}
END_TEST

/* Lockstep with the plant: a batched and a per-cycle run give
 * byte-identical RIG_STATE and robot states, one every 4 ms of simulated
 * time; the batched one in fewer steps (from hil-clock's summary line). */
static void run_lockstep(int port, int per_cycle, long count[3], char digest[3][65], long *steps)
{
    static const char *const ch[3] = {"RIG_STATE", "ROBOT_A_STATE", "ROBOT_B_STATE"};
    char *url = tp_url(port);
    char *dir = tp_dir_new("hil-test-rig");
    tp_recorder_t rec;
    tp_recorder_start(&rec, url, "RIG_STATE|ROBOT_._STATE");
    char url_arg[128], robot[600], scen[600], fa[4][600], ini[600];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(robot, sizeof robot, "--robot=%s/config/robot/table1.ini", tp_root());
    g_snprintf(scen, sizeof scen, "--scenario=%s/config/scenario/paper.ini", tp_root());
    /* every cycle's ROBOT_* too (the shipped robot_every decimates them) */
    char *ini1 = copy_with(dir, "config/rig/rig.ini", "robot_every = 5", "robot_every = 1");
    g_strlcpy(ini, ini1, sizeof ini);
    g_free(ini1);
    file_args(fa, ini);
    const char *plant[] = {"--clock=lockstep", robot, scen, url_arg, NULL};
    const char *rig[] = {
        "--clock=lockstep", fa[0], fa[1], fa[2], fa[3], url_arg, per_cycle ? "--per-cycle" : NULL, NULL};
    const char *clk[] = {"--participants=hil-plant,hil-rig", "--duration=3", "--timeout=20", url_arg, NULL};
    pid_t pp = tp_spawn(dir, "plant", "hil-plant", plant), pr = tp_spawn(dir, "rig", "hil-rig", rig);
    pid_t master = tp_spawn(dir, "clock", "hil-clock", clk);
    ck_assert_int_eq(tp_wait(master, 120 * 1000000LL, rec.lcm), 0);
    ck_assert_int_eq(tp_wait(pp, 20 * 1000000LL, rec.lcm), 0);
    ck_assert_int_eq(tp_wait(pr, 20 * 1000000LL, rec.lcm), 0);
    char *out = tp_read(dir, "rig", "out");
    ck_assert_msg(strstr(out, "rig_margin robot A joint_limit_deg") != NULL, "%s", out);
    g_free(out);
    char *err = tp_read(dir, "rig", "err");
    ck_assert_msg(strstr(err, "fault") == NULL, "%s", err);
    g_free(err);
    char *sum = tp_read(dir, "clock", "out");
    const char *at = strstr(sum, "hil-clock: ");
    ck_assert_msg(at && sscanf(at, "hil-clock: %ld steps", steps) == 1, "%s", sum);
    g_free(sum);
    tp_recorder_stop(&rec, 300);
    for (int i = 0; i < 3; i++)
        count[i] = tp_recorder_result(&rec, ch[i], digest[i]);
    tp_recorder_free(&rec);
    tp_dir_remove(dir);
    g_free(url);
}

START_TEST(test_lockstep_batched_as_per_cycle)
{
    long n1[3], n2[3], steps1, steps2;
    char d1[3][65], d2[3][65];
    run_lockstep(5, 0, n1, d1, &steps1);
    run_lockstep(6, 1, n2, d2, &steps2);
    printf("rig lockstep with the plant, 3 s: %ld steps batched, %ld per cycle\n", steps1, steps2);
    for (int i = 0; i < 3; i++) {
        ck_assert_int_eq(n1[i], 751); /* 0 .. 3 s every 4 ms */
        ck_assert_int_eq(n1[i], n2[i]);
        ck_assert_str_eq(d1[i], d2[i]);
    }
    /* the plant's 100 Hz and the rig's 250 Hz: 301 + 751 - 151 shared instants,
     * against the truth grid alone (the rig's wakes fall on it) */
    ck_assert_int_eq(steps2, 301 + 751 - 151);
    ck_assert_int_eq(steps1, 301);
}
END_TEST

/* ---- an adversarial truth feed in lockstep ---------------------------------------- */

#define FEED_CYC 4000       /* us, the rig's cycle (config/rig/rig.ini) */
#define FEED_TIMEOUT 100000 /* us, [supervisor] truth_timeout */
#define FEED_DUR 3600000    /* us, a multiple of every wake period below */

/* One case: the feed publishes PLANT_TRUTH (the scripted approach) at
 * phase + k period, stamped with its step as hil-plant does, with a gap
 * (the watchdog), a NaN sample, a jumped sample, and RIG_RESETs at steps
 * where the batched rig wakes; the rig is told the truth period wake_T
 * (its scenario's truth_rate_hz), which need not be the feed's. */
typedef struct feed {
    int64_t period, phase, quantum, wake_T;
    int64_t gap_at, gap_len, nan_at, jump_at;
    int64_t resets[4];
    int nreset;
    /* the rig's outputs as the feed saw them (it is a participant: all of them) */
    tp_recorder_t rec;
    int64_t stale_at, n_reset_ok;
    /* the valid truth stamps published */
    GArray *valid;
} feed_t;

static void feed_on_raw(const lcm_recv_buf_t *rb, const char *channel, void *u)
{
    feed_t *f = u;
    tp_on_message(rb, channel, &f->rec);
    if (strcmp(channel, "RIG_FAULT") != 0)
        return;
    hil_rig_fault_t m;
    ck_assert_int_ge(hil_rig_fault_t_decode(rb->data, 0, (int)rb->data_size, &m), 0);
    if (m.code == HIL_RIG_FAULT_T_CODE_INPUT_STALE && f->stale_at < 0)
        f->stale_at = m.utime;
    f->n_reset_ok += m.code == HIL_RIG_FAULT_T_CODE_RESET;
    hil_rig_fault_t_decode_cleanup(&m);
}

/* Case seed: 1, 2 the rig is told the feed's period (when it divides the
 * run), 3..9 each of the other wake periods (40 ms: more
 * cycles than RIG_APP_BATCH_MAX), 10 a quantum that
 * is no divisor of the wake period (the master rounds the wakes up; no
 * resets then, their steps being the master's choice). */
static void feed_draw(feed_t *f, uint64_t seed)
{
    static const int64_t periods[] = {10000, 5000, 20000, 7000, 3000};
    static const int64_t wakes[] = {10000, 6000, 20000, 3000, 5000, 8000, 40000};
    memset(f, 0, sizeof *f);
    rng_seed(seed * 7919);
    f->quantum = seed % 2 ? 500 : 1000;
    f->period = periods[(int)((rnd() + 1.0) * 2.5) % 5];
    if (seed <= 2)
        f->wake_T = FEED_DUR % f->period == 0 ? f->period : wakes[0];
    else if (seed <= 9)
        f->wake_T = wakes[seed - 3];
    else {
        f->quantum = 4000;
        f->period = 20000;
        f->wake_T = 10000;
    }
    f->phase = (int64_t)((rnd() + 1.0) * 0.5 * (double)(f->period / f->quantum)) * f->quantum;
    f->gap_at = 300000 + (int64_t)((rnd() + 1.0) * 150000.0);
    f->gap_len = 150000 + (int64_t)((rnd() + 1.0) * 75000.0);
    int64_t g = f->wake_T > FEED_CYC ? f->wake_T : FEED_CYC; /* the batched rig's wakes */
    int64_t t = f->gap_at + f->gap_len;
    for (int i = 0; i < 4; i++) {
        t += 150000 + (int64_t)((rnd() + 1.0) * 100000.0);
        f->resets[f->nreset++] = (t + g - 1) / g * g;
        if (i == 1) {
            f->nan_at = t + 40000;
            f->jump_at = t + 80000 + (int64_t)((rnd() + 1.0) * 20000.0);
        }
    }
    if (g % f->quantum != 0)
        f->nreset = 0;
    f->stale_at = -1;
}

/* One lockstep run of hil-clock, hil-rig and the feed (in this process). */
static void feed_run(feed_t *f, int port, int per_cycle, long *steps)
{
    char *url = tp_url(port);
    char *dir = tp_dir_new("hil-test-rig");
    char rate[64];
    if (f->wake_T > 0)
        g_snprintf(rate, sizeof rate, "truth_rate_hz = %.17g", 1e6 / (double)f->wake_T);
    else
        g_strlcpy(rate, "# no truth rate", sizeof rate);
    char *scn = copy_as(dir, "scenario.ini", "config/scenario/paper.ini", "truth_rate_hz = 100", rate);
    char url_arg[128], fa[4][600], ini[600], scen_arg[700], q_arg[64];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    char *ini1 = copy_with(dir, "config/rig/rig.ini", "robot_every = 5", "robot_every = 1");
    g_strlcpy(ini, ini1, sizeof ini);
    g_free(ini1);
    file_args(fa, ini);
    g_snprintf(scen_arg, sizeof scen_arg, "--scenario=%s", scn);
    g_snprintf(q_arg, sizeof q_arg, "--step-us=%lld", (long long)f->quantum);
    const char *rig[] = {
        "--clock=lockstep", fa[0], fa[1], fa[2], scen_arg, url_arg, per_cycle ? "--per-cycle" : NULL, NULL};
    const char *clk[] = {"--participants=hil-rig,test-feed", "--duration=3.6", "--timeout=20", q_arg, url_arg, NULL};

    GError *err = NULL;
    /* a large socket buffer and queue: on a loaded machine this process may
     * not be scheduled for a while (LCM drops beyond a subscription's queue) */
    char *big = g_strdup_printf("%s&recv_buf_size=8388608", url);
    hil_node_t *node = hil_node_create("test-feed", big, &err);
    g_free(big);
    ck_assert_ptr_nonnull(node);
    f->rec.channels = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, tp_channel_free);
    f->valid = g_array_new(FALSE, FALSE, sizeof(int64_t));
    ck_assert_int_eq(hil_node_subscribe_raw(node, "RIG_STATE|RIG_FAULT|ROBOT_._CMD|ROBOT_._STATE", feed_on_raw, f), 0);
    hil_node_set_queue_capacity(node, 100000);
    hil_clock_t *clk_p = hil_clock_create(node, HIL_CLOCK_LOCKSTEP, &err);
    ck_assert_ptr_nonnull(clk_p);
    pid_t pr = tp_spawn(dir, "rig", "hil-rig", rig);
    pid_t master = tp_spawn(dir, "clock", "hil-clock", clk);

    rig_config_t cfg;
    char *fr = g_build_filename(tp_root(), "config/frames.ini", NULL),
         *ro = g_build_filename(tp_root(), "config/rig/kr16.ini", NULL);
    ck_assert_int_eq(rig_config_load(ini, ro, fr, scn, &cfg, &err), 0);
    ck_assert_int_eq(cfg.truth_period_us, f->wake_T);
    g_free(fr);
    g_free(ro);
    rig_script_t sc = rig_script_default(&cfg);
    int64_t next_truth = f->phase, seq = 0, rseq = 0, next = 0;
    int ir = 0, rc;
    while ((rc = hil_clock_wait(clk_p, next)) == HIL_CLOCK_OK) {
        const int64_t now = hil_clock_now(clk_p);
        if (now >= next_truth) {
            int in_gap = now >= f->gap_at && now < f->gap_at + f->gap_len;
            if (!in_gap) {
                rig_truth_t tr;
                rig_script_truth(&sc, now, &tr);
                hil_plant_truth_t m;
                memset(&m, 0, sizeof m);
                m.utime = now;
                m.seq = seq++;
                hil_v3_store(tr.pe_I, m.pe_I);
                hil_quat_store(tr.q_IE, m.q_IE);
                hil_v3_store(tr.ve_I, m.ve_I);
                hil_v3_store(tr.omegae_I, m.omegae_I);
                hil_v3_store(tr.rt_I, m.rt_I);
                hil_quat_store(tr.q_IT, m.q_IT);
                hil_v3_store(tr.vt_I, m.vt_I);
                hil_v3_store(tr.omegat_I, m.omegat_I);
                m.q_IB[0] = 1.0;
                int bad = 0;
                if (f->nan_at >= 0 && now >= f->nan_at) {
                    m.pe_I[1] = NAN;
                    f->nan_at = -1;
                    bad = 1;
                } else if (f->jump_at >= 0 && now >= f->jump_at) {
                    m.pe_I[0] += 0.03; /* > jump_m */
                    f->jump_at = -1;
                    bad = 1;
                }
                ck_assert_int_eq(HIL_PUBLISH(node, "PLANT_TRUTH", hil_plant_truth_t, &m), 0);
                if (!bad)
                    g_array_append_val(f->valid, now);
            }
            while (next_truth <= now)
                next_truth += f->period;
        }
        if (ir < f->nreset && now >= f->resets[ir]) {
            ck_assert_int_eq(now, f->resets[ir]); /* on the rig's wake grid */
            hil_rig_fault_t r = {.utime = now,
                                 .seq = rseq++,
                                 .robot = -1,
                                 .code = HIL_RIG_FAULT_T_CODE_RESET,
                                 .text = (char *)"test reset"};
            ck_assert_int_eq(HIL_PUBLISH(node, "RIG_RESET", hil_rig_fault_t, &r), 0);
            ir++;
        }
        next = ir < f->nreset && f->resets[ir] < next_truth ? f->resets[ir] : next_truth;
    }
    ck_assert_int_eq(rc, HIL_CLOCK_STOP);
    hil_clock_destroy(clk_p);
    hil_node_destroy(node);
    ck_assert_int_eq(tp_wait(master, 60 * 1000000LL, NULL), 0);
    ck_assert_int_eq(tp_wait(pr, 20 * 1000000LL, NULL), 0);
    char *sum = tp_read(dir, "clock", "out");
    const char *at = strstr(sum, "hil-clock: ");
    ck_assert_msg(at && sscanf(at, "hil-clock: %ld steps", steps) == 1, "%s", sum);
    g_free(sum);
    char *out = tp_read(dir, "rig", "out");
    ck_assert_msg(strstr(out, "rig_reject nonfinite 1") && strstr(out, "rig_reject jump 1"), "%s", out);
    g_free(out);
    g_free(scn);
    tp_dir_remove(dir);
    g_free(url);
}

static void feed_free(feed_t *f)
{
    tp_recorder_free(&f->rec);
    g_array_free(f->valid, TRUE);
}

/* Property over seeds: batched and per-cycle waking publish the same
 * payloads on every output channel; the watchdog's fault is at the cycle
 * the truth's stamps say (computed here, independently of the rig), and
 * the resets are taken. */
START_TEST(test_lockstep_feed_property)
{
    static const char *const ch[] = {"RIG_STATE",   "RIG_FAULT",     "ROBOT_A_CMD",
                                     "ROBOT_B_CMD", "ROBOT_A_STATE", "ROBOT_B_STATE"};
    for (uint64_t seed = 1; seed <= 10; seed++) {
        feed_t fb, fp;
        long sb, sp;
        feed_draw(&fb, seed);
        feed_draw(&fp, seed);
        feed_run(&fb, 7, 0, &sb);
        feed_run(&fp, 8, 1, &sp);
        printf("rig feed seed %llu: truth every %lld us from %lld, rig told %lld, quantum %lld: %ld steps batched, "
               "%ld per cycle; stale fault at %.3f s, %lld resets taken\n",
               (unsigned long long)seed, (long long)fb.period, (long long)fb.phase, (long long)fb.wake_T,
               (long long)fb.quantum, sb, sp, (double)fb.stale_at * 1e-6, (long long)fb.n_reset_ok);
        for (size_t i = 0; i < G_N_ELEMENTS(ch); i++) {
            char db[65], dp[65];
            long nb = tp_recorder_result(&fb.rec, ch[i], db), np = tp_recorder_result(&fp.rec, ch[i], dp);
            ck_assert_msg(nb == np && strcmp(db, dp) == 0, "seed %llu %s: %ld %s batched, %ld %s per cycle",
                          (unsigned long long)seed, ch[i], nb, db, np, dp);
            if (i != 1)
                ck_assert_int_eq(nb, FEED_DUR / FEED_CYC + 1);
        }
        ck_assert_int_le(sb, sp);
        /* the first fault is the watchdog's, at the first cycle more than
         * truth_timeout after the last valid stamp before the gap */
        ck_assert_int_ge(fb.stale_at, 0);
        ck_assert_int_eq(fb.stale_at, fp.stale_at);
        int64_t last = -1;
        for (guint k = 0; k < fb.valid->len; k++)
            if (g_array_index(fb.valid, int64_t, k) < fb.stale_at)
                last = g_array_index(fb.valid, int64_t, k);
        ck_assert_int_ge(last, 0);
        ck_assert_int_eq(fb.stale_at % FEED_CYC, 0);
        ck_assert_int_ge(fb.stale_at - last, FEED_TIMEOUT);
        ck_assert_int_le(fb.stale_at - FEED_CYC - last, FEED_TIMEOUT);
        if (fb.nreset > 0)
            ck_assert_int_ge(fb.n_reset_ok, 1);
        ck_assert_int_eq(fb.n_reset_ok, fp.n_reset_ok);
        feed_free(&fb);
        feed_free(&fp);
    }
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rig_proc");
    TCase *tc = tcase_create("proc");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, test_bad_config_and_cli);
    tcase_add_test(tc, test_script_margins_and_picture);
    tcase_add_test(tc, test_live);
    tcase_add_test(tc, test_lockstep_batched_as_per_cycle);
    tcase_add_test(tc, test_lockstep_feed_property);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf == 0 ? 0 : 1;
}
