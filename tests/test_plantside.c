/* The plant side of the rig as processes on one bus (issue: plant side):
 * hil-clock + hil-plant + hil-joints + hil-gyro + hil-jog in lockstep.
 *  - the same run twice, once under the sparse schedule (a tick only when
 *    a participant has work) and once with a tick every 1 ms quantum,
 *    gives byte-identical payloads on every channel, and another noise
 *    seed changes the telemetry (so identity is not vacuous);
 *  - the run's physics holds across processes (centroid, momentum);
 *  - hil-record, a participant, logs exactly what was on the bus;
 *  - bad input to hil-joints and hil-plant is counted by reason in their
 *    heartbeats while they keep running, and SIGTERM ends them with 0;
 *  - a bad config value stops start-up with one line naming file and line. */
#include "tests/testproc.h"

#include <lcm/eventlog.h>
#include <math.h>

#include "common/hil_math.h"
#include "common/hil_node.h"
#include "launch/hil_set.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_torque_t.h"
#include "hil/hil_plant_truth_t.h"

/* simulated seconds of each run (a dense one has 1000 steps a second) */
#define RUN_SECONDS 3
#define STR_(x) #x
#define STR(x) STR_(x)
#define RUN_S STR(RUN_SECONDS)

/* CLOCK is left out: how often the master resends tick 0 while the others
 * join depends on start-up timing (docs/LOCKSTEP.md). */
static const char *const kChannels[] = {"PLANT_TRUTH", "JOINT_TORQUE", "JOINT_STATE", "GYRO", "JOINT_CMD"};
#define N_CH (sizeof kChannels / sizeof kChannels[0])

typedef struct run {
    char digest[N_CH][65];
    long count[N_CH];
    char log_digest[N_CH][65]; /* the same, from hil-record's log */
    long log_count[N_CH];
    int rc_clock, rc[4], rc_record;
    long long steps; /* hil-clock's summary line */
    /* physics seen on PLANT_TRUTH */
    double com_drift, p_lin_max;
    int have_com0;
    hil_vec3_t com0;
} run_t;

static void on_truth(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    run_t *r = user;
    hil_plant_truth_t m;
    if (hil_plant_truth_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    hil_vec3_t com = hil_v3_load(m.com_I);
    if (!r->have_com0) {
        r->com0 = com;
        r->have_com0 = 1;
    }
    r->com_drift = fmax(r->com_drift, hil_v3_norm(hil_v3_sub(com, r->com0)));
    r->p_lin_max = fmax(r->p_lin_max, hil_v3_norm(hil_v3_load(m.p_lin_I)));
    hil_plant_truth_t_decode_cleanup(&m);
}

/* Per-channel digests of a log file, as the live recorder makes them. */
static void read_log(const char *path, run_t *res)
{
    lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
    if (!log)
        return;
    GChecksum *sum[N_CH];
    for (size_t c = 0; c < N_CH; c++)
        sum[c] = g_checksum_new(G_CHECKSUM_SHA256);
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        for (size_t c = 0; c < N_CH; c++)
            if (strcmp(ev->channel, kChannels[c]) == 0) {
                tp_checksum_masked(sum[c], ev->data, ev->datalen);
                res->log_count[c]++;
            }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    for (size_t c = 0; c < N_CH; c++) {
        g_strlcpy(res->log_digest[c], g_checksum_get_string(sum[c]), sizeof res->log_digest[c]);
        g_checksum_free(sum[c]);
    }
}

/* The plant-side set as config/sets/plant-side.ini names it (processes,
 * arguments, the clock's participants), on the test's own URL and seed;
 * max_step_us (NULL: the set's) is appended to the clock's arguments as
 * --max-step-us (docs/LOCKSTEP.md, "Schedule"). */
static void run_plantside(int port, const char *joint_seed, const char *max_step_us, run_t *res)
{
    memset(res, 0, sizeof *res);
    char *url = tp_url(port);
    char *dir = tp_dir_new("hil-test-plantside");
    tp_recorder_t rec;
    tp_recorder_start(&rec, url, "PLANT_TRUTH|JOINT_.*|GYRO|CLOCK");
    lcm_subscription_t *ts = lcm_subscribe(rec.lcm, "PLANT_TRUTH", on_truth, res);
    lcm_subscription_set_queue_capacity(ts, 1000000);

    char *set_path = g_build_filename(tp_root(), "config", "sets", "plant-side.ini", NULL);
    char *rel_bin = tp_bin("");
    char *bin = g_canonicalize_filename(rel_bin, NULL);
    g_free(rel_bin);
    GError *err = NULL;
    hil_set_t *set = hil_set_load(set_path, bin, &err);
    ck_assert_msg(set != NULL, "%s", err ? err->message : "");
    ck_assert_int_eq(hil_set_select(set, HIL_SET_LOCKSTEP, NULL, NULL, &err), 6);
    char *participants = hil_set_participants(set, HIL_SET_LOCKSTEP, 1);
    char *scenario = g_build_filename(tp_root(), "config", "scenario", "paper.ini", NULL);
    hil_set_vars_t v = {.clock = "lockstep",
                        .lcm_url = url,
                        .run_dir = dir,
                        .scenario = scenario,
                        .duration = RUN_S,
                        .participants = participants,
                        .seed = g_ascii_strtoll(joint_seed, NULL, 10)};
    /* participants in the set's start order, the master last (its --timeout covers the join) */
    pid_t pid[4] = {0}, rec_pid = 0, master = 0;
    const char *const order[4] = {"hil-plant", "hil-joints", "hil-gyro", "hil-jog"};
    for (int i = 0; i < set->n; i++) {
        const hil_set_proc_t *p = &set->procs[i];
        char **argv = hil_set_argv(set, p, &v, &err);
        ck_assert_msg(argv != NULL, "%s", err ? err->message : "");
        if (p->role == HIL_SET_ROLE_CLOCK && max_step_us) {
            guint n = g_strv_length(argv);
            argv = g_renew(char *, argv, n + 2);
            argv[n] = g_strdup_printf("--max-step-us=%s", max_step_us);
            argv[n + 1] = NULL;
        }
        pid_t child = tp_spawn_argv(dir, p->name, (const char *const *)argv, tp_root()); /* in the repository root */
        if (p->role == HIL_SET_ROLE_CLOCK)
            master = child;
        else if (p->role == HIL_SET_ROLE_RECORDER)
            rec_pid = child;
        for (int k = 0; k < 4; k++)
            if (strcmp(p->name, order[k]) == 0)
                pid[k] = child;
        g_strfreev(argv);
    }
    for (int k = 0; k < 4; k++)
        ck_assert_msg(pid[k] > 0, "the plant-side set lacks %s", order[k]);
    ck_assert(master > 0 && rec_pid > 0);
    char *log = g_build_filename(dir, "run.lcmlog", NULL);
    res->rc_clock = tp_wait(master, 120 * 1000000LL, rec.lcm);
    for (int i = 0; i < 4; i++)
        res->rc[i] = tp_wait(pid[i], 10 * 1000000LL, rec.lcm);
    res->rc_record = tp_wait(rec_pid, 10 * 1000000LL, rec.lcm);
    hil_set_destroy(set);
    g_free(scenario);
    g_free(participants);
    g_free(bin);
    g_free(set_path);
    read_log(log, res);
    g_free(log);
    char *out = tp_read(dir, "hil-clock", "out");
    const char *line = strstr(out, "hil-clock: ");
    if (!line || sscanf(line, "hil-clock: %lld steps", &res->steps) != 1)
        res->steps = -1;
    g_free(out);
    if (res->rc_clock != 0) {
        char *e = tp_read(dir, "hil-clock", "err");
        fprintf(stderr, "hil-clock failed (%d): %s\n", res->rc_clock, e);
        g_free(e);
    }
    lcm_unsubscribe(rec.lcm, ts);
    tp_recorder_stop(&rec, 300);
    for (size_t c = 0; c < N_CH; c++) {
        tp_channel_t *ch = tp_recorder_channel(&rec, kChannels[c]);
        res->count[c] = ch ? ch->count : 0;
        g_strlcpy(res->digest[c], ch ? g_checksum_get_string(ch->sum) : "", sizeof res->digest[c]);
    }
    tp_recorder_free(&rec);
    tp_dir_remove(dir);
    g_free(url);
}

START_TEST(lockstep_runs_are_byte_identical)
{
    run_t a, b, c;
    run_plantside(1, "11", NULL, &a);
    run_plantside(2, "11", "1000", &b); /* a tick every 1 ms quantum: the same log as the sparse schedule */
    run_plantside(3, "12", NULL, &c);
    const run_t *runs[] = {&a, &b, &c};
    for (int k = 0; k < 3; k++) {
        ck_assert_int_eq(runs[k]->rc_clock, 0);
        for (int i = 0; i < 4; i++)
            ck_assert_msg(runs[k]->rc[i] == 0, "run %d: participant %d exited %d", k, i, runs[k]->rc[i]);
    }
    /* the schedules: sparse (truth, gyro, joints and jog on their grids:
     * 100 + 40 - 20 a second, jog's on the others) and a tick every 1 ms */
    ck_assert_int_eq(b.steps, 1000 * RUN_SECONDS + 1);
    ck_assert_msg(a.steps > 0 && a.steps < b.steps / 4, "sparse schedule: %lld steps", a.steps);
    /* truth and gyro at 100 Hz, joints at 40 Hz, jog at 4 Hz */
    ck_assert_int_ge(a.count[0], 100 * RUN_SECONDS);
    ck_assert_int_ge(a.count[1], 40 * RUN_SECONDS);
    ck_assert_int_ge(a.count[2], 40 * RUN_SECONDS);
    ck_assert_int_ge(a.count[3], 100 * RUN_SECONDS - 10);
    ck_assert_int_ge(a.count[4], 4 * RUN_SECONDS);
    for (size_t ch = 0; ch < N_CH; ch++) {
        ck_assert_msg(a.count[ch] == b.count[ch], "%s: %ld vs %ld messages", kChannels[ch], a.count[ch], b.count[ch]);
        ck_assert_msg(strcmp(a.digest[ch], b.digest[ch]) == 0,
                      "%s payloads differ between the same run under the sparse and the dense schedule", kChannels[ch]);
    }
    /* hil-record wrote exactly what was on the bus */
    for (int k = 0; k < 3; k++) {
        ck_assert_int_eq(runs[k]->rc_record, 0);
        for (size_t ch = 0; ch < N_CH; ch++) {
            ck_assert_msg(runs[k]->log_count[ch] == runs[k]->count[ch], "run %d %s: log %ld vs bus %ld", k,
                          kChannels[ch], runs[k]->log_count[ch], runs[k]->count[ch]);
            ck_assert_str_eq(runs[k]->log_digest[ch], runs[k]->digest[ch]);
        }
    }
    /* another joint-noise seed changes the telemetry */
    ck_assert_str_ne(a.digest[2], c.digest[2]);
    /* free floating across processes: no external force on the robot */
    ck_assert_msg(a.com_drift < 1e-9, "centroid drift %g m", a.com_drift);
    ck_assert_msg(a.p_lin_max < 1e-9, "linear momentum %g N s", a.p_lin_max);
}
END_TEST

/* ---- bad input, process level ------------------------------------------------ */

typedef struct hb_watch {
    const char *name;
    int64_t rejects[8];
    int8_t state;
    int seen;
} hb_watch_t;

static void on_hb(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hb_watch_t *w = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    if (strcmp(hb.name, w->name) == 0) {
        memcpy(w->rejects, hb.rejects, sizeof w->rejects);
        w->state = hb.state;
        w->seen++;
    }
    hil_heartbeat_t_decode_cleanup(&hb);
}

/* Handle until the heartbeat of w->name shows at least want[r] rejects for
 * every reason r; 0 on time-out. */
static int wait_rejects(lcm_t *lcm, hb_watch_t *w, const int64_t want[8], int64_t timeout_us)
{
    int64_t end = tp_mono_us() + timeout_us;
    for (;;) {
        int ok = w->seen > 0;
        for (int r = 0; r < 8 && ok; r++)
            ok = w->rejects[r] >= want[r];
        if (ok)
            return 1;
        if (tp_mono_us() > end)
            return 0;
        tp_pump(lcm, 20);
    }
}

static void publish_raw(lcm_t *lcm, const char *ch, const void *buf, int len)
{
    ck_assert_int_eq(lcm_publish(lcm, ch, buf, len), 0);
}

/* One process under bad input: its own URL and scratch directory, a bus
 * connection that watches its heartbeat, and the process itself, started
 * with --robot, <opt>=<root>/<cfg> (its config or scenario) and --lcm-url. */
typedef struct bad_input {
    char *url, *dir;
    lcm_t *lcm;
    hb_watch_t w;
    pid_t pid;
} bad_input_t;

/* Start it and wait for its first heartbeat. */
static void bad_input_start(bad_input_t *b, int port_offset, const char *name, const char *tag, const char *opt,
                            const char *cfg)
{
    b->url = tp_url(port_offset);
    b->dir = tp_dir_new("hil-test-badin");
    b->lcm = lcm_create(b->url);
    ck_assert_ptr_nonnull(b->lcm);
    b->w = (hb_watch_t){.name = name};
    lcm_subscribe(b->lcm, "HEARTBEAT", on_hb, &b->w);
    char url_arg[128], robot[512], cfg_arg[512];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", b->url);
    g_snprintf(robot, sizeof robot, "--robot=%s/config/robot/table1.ini", tp_root());
    g_snprintf(cfg_arg, sizeof cfg_arg, "%s=%s/%s", opt, tp_root(), cfg);
    const char *args[] = {robot, cfg_arg, url_arg, NULL};
    b->pid = tp_spawn(b->dir, tag, name, args);
    int64_t none[8] = {0};
    ck_assert_msg(wait_rejects(b->lcm, &b->w, none, 10000000), "no heartbeat from %s", name);
}

/* It is still running; SIGTERM ends it with 0. */
static void bad_input_stop(bad_input_t *b)
{
    ck_assert_int_eq(waitpid(b->pid, NULL, WNOHANG), 0); /* still running */
    kill(b->pid, SIGTERM);
    ck_assert_int_eq(tp_wait(b->pid, 5000000, b->lcm), 0);
    lcm_destroy(b->lcm);
    tp_dir_remove(b->dir);
    g_free(b->url);
}

START_TEST(joints_count_bad_commands_and_keep_running)
{
    bad_input_t b;
    bad_input_start(&b, 10, "hil-joints", "joints", "--config", "config/joints.ini");
    lcm_t *lcm = b.lcm;

    uint8_t buf[4096];
    hil_joint_cmd_t cmd;
    memset(&cmd, 0, sizeof cmd);
    cmd.utime = hil_wall_utime(); /* real time: a command must be current */
    cmd.seq = 5;
    int n = hil_joint_cmd_t_encode(buf, 0, sizeof buf, &cmd);
    ck_assert_int_gt(n, 0);
    publish_raw(lcm, "JOINT_CMD", buf, n - 9); /* truncated */
    hil_joint_torque_t tq;
    memset(&tq, 0, sizeof tq);
    int nt = hil_joint_torque_t_encode(buf, 0, sizeof buf, &tq);
    publish_raw(lcm, "JOINT_CMD", buf, nt); /* wrong type on the channel */
    cmd.seq = 6;
    cmd.theta_dot_d[2] = NAN;
    n = hil_joint_cmd_t_encode(buf, 0, sizeof buf, &cmd);
    publish_raw(lcm, "JOINT_CMD", buf, n); /* NaN */
    cmd.seq = 7;
    cmd.theta_dot_d[2] = 0.01;
    n = hil_joint_cmd_t_encode(buf, 0, sizeof buf, &cmd);
    publish_raw(lcm, "JOINT_CMD", buf, n); /* good */
    publish_raw(lcm, "JOINT_CMD", buf, n); /* duplicate */
    cmd.seq = 3;
    n = hil_joint_cmd_t_encode(buf, 0, sizeof buf, &cmd);
    publish_raw(lcm, "JOINT_CMD", buf, n); /* reordered */

    int64_t want[8] = {0};
    want[HIL_REJECT_DECODE] = 1;
    want[HIL_REJECT_FINGERPRINT] = 1;
    want[HIL_REJECT_NONFINITE] = 1;
    want[HIL_REJECT_DUPLICATE] = 1;
    want[HIL_REJECT_REORDER] = 1;
    ck_assert_msg(wait_rejects(lcm, &b.w, want, 10000000),
                  "rejects not counted: decode %ld fp %ld nan %ld dup %ld ro %ld", (long)b.w.rejects[0],
                  (long)b.w.rejects[1], (long)b.w.rejects[2], (long)b.w.rejects[5], (long)b.w.rejects[6]);
    bad_input_stop(&b);
}
END_TEST

START_TEST(plant_counts_bad_torques_and_keeps_running)
{
    bad_input_t b;
    bad_input_start(&b, 11, "hil-plant", "plant", "--scenario", "config/scenario/paper.ini");
    lcm_t *lcm = b.lcm;

    uint8_t buf[4096];
    hil_joint_torque_t tq;
    memset(&tq, 0, sizeof tq);
    tq.utime = hil_wall_utime();
    tq.seq = 1;
    tq.tau[0] = INFINITY;
    int n = hil_joint_torque_t_encode(buf, 0, sizeof buf, &tq);
    publish_raw(lcm, "JOINT_TORQUE", buf, n); /* Inf */
    tq.seq = 2;
    tq.tau[0] = 1e9;
    n = hil_joint_torque_t_encode(buf, 0, sizeof buf, &tq);
    publish_raw(lcm, "JOINT_TORQUE", buf, n); /* out of range */
    publish_raw(lcm, "JOINT_TORQUE", "garbage!garbage!", 16);

    int64_t want[8] = {0};
    want[HIL_REJECT_NONFINITE] = 1;
    want[HIL_REJECT_RANGE] = 1;
    want[HIL_REJECT_FINGERPRINT] = 1; /* 16 bytes of text: no type's fingerprint */
    ck_assert_msg(wait_rejects(lcm, &b.w, want, 10000000), "rejects not counted: nan %ld range %ld fp %ld",
                  (long)b.w.rejects[2], (long)b.w.rejects[3], (long)b.w.rejects[1]);
    bad_input_stop(&b);
}
END_TEST

START_TEST(bad_config_value_is_one_line_with_file_and_line)
{
    char *dir = tp_dir_new("hil-test-badcfg");
    char *src = g_build_filename(tp_root(), "config", "joints.ini", NULL);
    char *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    /* append an unknown key to the last group: a typo an operator makes */
    char *bad_text = g_strdup_printf("%s\nbandwith = 3\n", text);
    char *bad = g_build_filename(dir, "joints-bad.ini", NULL);
    ck_assert(g_file_set_contents(bad, bad_text, -1, NULL));
    char cfg[600], robot[512];
    g_snprintf(cfg, sizeof cfg, "--config=%s", bad);
    g_snprintf(robot, sizeof robot, "--robot=%s/config/robot/table1.ini", tp_root());
    const char *args[] = {robot, cfg, NULL};
    pid_t pid = tp_spawn(dir, "joints", "hil-joints", args);
    ck_assert_int_eq(tp_wait(pid, 10000000, NULL), 2);
    char *err = tp_read(dir, "joints", "err");
    ck_assert_msg(strstr(err, "joints-bad.ini:") != NULL, "error does not name the file: %s", err);
    ck_assert_msg(strstr(err, "bandwith") != NULL, "error does not name the key: %s", err);
    /* one line */
    size_t len = strlen(err);
    ck_assert_msg(len > 0 && err[len - 1] == '\n' && memchr(err, '\n', len - 1) == NULL, "not one line: %s", err);
    g_free(err);
    g_free(bad);
    g_free(bad_text);
    g_free(text);
    g_free(src);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("plantside");
    TCase *run = tcase_create("lockstep");
    tcase_set_timeout(run, 600);
    tcase_add_test(run, lockstep_runs_are_byte_identical);
    suite_add_tcase(s, run);
    TCase *bad = tcase_create("bad_input");
    tcase_set_timeout(bad, 60);
    tcase_add_test(bad, joints_count_bad_commands_and_keep_running);
    tcase_add_test(bad, plant_counts_bad_torques_and_keeps_running);
    tcase_add_test(bad, bad_config_value_is_one_line_with_file_and_line);
    suite_add_tcase(s, bad);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
