/* Replay of a recorded lockstep run (docs/OPERATIONS.md, "Replay").
 *
 * One short live run, recorded: hil-clock + hil-plant + hil-joints +
 * hil-gyro + hil-fakecam (the test camera) + hil-controller + hil-record,
 * in lockstep. Then, from its log:
 *
 *  - estimator: the log played with Debian's lcm-logplayer (four times
 *    faster than the run would go in real time) into a live
 *    `hil-estimate --live`, and `hil-estimate LOG` offline: both CSV
 *    histories are byte-identical, both reproduce the controller's
 *    MASS_ESTIMATE stream byte for byte (--compare), and the test's own
 *    reading of the log's MASS_ESTIMATE agrees with the CSV row by row;
 *  - controller: the log's CLOCK, JOINT_STATE, GYRO and CAMERA_POSE played
 *    by hil-replay into a live hil-controller: its JOINT_CMD,
 *    CONTROLLER_STATUS and MASS_ESTIMATE are the recorded ones byte for
 *    byte (hil-replay --compare, and the SHA-256 of the JOINT_CMD the test
 *    hears against the SHA-256 of the log's); a changed controller config
 *    (v_max) is caught as different; tools/replay-controller.sh does the
 *    same from a run directory's manifest. */
#include "tests/testproc.h"

#include <math.h>
#include <sys/stat.h>

#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_mass_estimate_t.h"

#define RUN_S "10"

static char *s_dir;     /* the live run's directory */
static char *s_log;     /* its log */
static char s_why[512]; /* why the live run failed ("" if it did not) */
static char s_ctl_cfg[600], s_robot[600], s_scen[600], s_frames[600], s_est[600];
static char *s_key; /* the live run's bus key: it ran authenticated (docs/OPERATIONS.md, "Authenticated buses") */

/* The controller's command line, live and replayed (cfg: --config=...). */
static void ctl_args(const char **a, const char *cfg, const char *url_arg)
{
    int n = 0;
    a[n++] = "--clock=lockstep";
    a[n++] = s_robot;
    a[n++] = cfg;
    a[n++] = s_frames;
    a[n++] = s_scen;
    a[n++] = s_est;
    a[n++] = url_arg;
    a[n++] = "--no-check"; /* the pre-run check only costs start-up time here */
    a[n] = NULL;
}

/* The live run, once for both tests (Check's unchecked fixture runs in the
 * parent): nothing is asserted here, the tests assert s_why is empty. */
static void record_live_run(void)
{
    s_dir = tp_dir_new("hil-test-replay");
    s_log = g_build_filename(s_dir, "run.lcmlog", NULL);
    /* every message of the run sealed: the replays below play MACs that a
     * participant with the key verifies, and one without ignores */
    s_key = g_build_filename(s_dir, "bus.key", NULL);
    if (!g_file_set_contents(s_key, "3f1e9c0d5a7b2e4f6081a3c5e7f90b1d2c4e6a8b0d2f4a6c8e0b2d4f6a8c0e2f\n", -1, NULL) ||
        chmod(s_key, 0600) != 0)
        g_snprintf(s_why, sizeof s_why, "cannot write the key file %s", s_key);
    g_setenv("HIL_AUTH_KEY_FILE", s_key, TRUE);
    char *url = tp_url(0);
    char url_arg[160], out_arg[600];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(out_arg, sizeof out_arg, "--out=%s", s_log);
    g_snprintf(s_robot, sizeof s_robot, "--robot=%s/config/robot/table1.ini", tp_root());
    g_snprintf(s_scen, sizeof s_scen, "--scenario=%s/config/scenario/paper.ini", tp_root());
    g_snprintf(s_frames, sizeof s_frames, "--frames=%s/config/frames.ini", tp_root());
    g_snprintf(s_est, sizeof s_est, "--estimator=%s/config/estimator.ini", tp_root());
    g_snprintf(s_ctl_cfg, sizeof s_ctl_cfg, "--config=%s/config/controller.ini", tp_root());
    char jcfg[600], gcfg[600];
    g_snprintf(jcfg, sizeof jcfg, "--config=%s/config/joints.ini", tp_root());
    g_snprintf(gcfg, sizeof gcfg, "--config=%s/config/gyro.ini", tp_root());
    const char *plant[] = {"--clock=lockstep", s_robot, s_scen, url_arg, NULL};
    const char *joints[] = {"--clock=lockstep", s_robot, jcfg, "--seed=3", url_arg, NULL};
    const char *gyro[] = {"--clock=lockstep", gcfg, "--seed=4", url_arg, NULL};
    const char *cam[] = {"--clock=lockstep", s_frames, s_scen, "--seed=5", url_arg, NULL};
    const char *ctl[12];
    ctl_args(ctl, s_ctl_cfg, url_arg);
    const char *clk[] = {"--participants=hil-record,hil-plant,hil-joints,hil-gyro,hil-fakecam,hil-controller",
                         "--duration=" RUN_S, "--timeout=30", url_arg, NULL};
    pid_t pid[6] = {tp_spawnl(s_dir, "record", "hil-record", "--clock=lockstep", out_arg, url_arg, NULL),
                    tp_spawn(s_dir, "plant", "hil-plant", plant),
                    tp_spawn(s_dir, "joints", "hil-joints", joints),
                    tp_spawn(s_dir, "gyro", "hil-gyro", gyro),
                    tp_spawn(s_dir, "cam", "hil-fakecam", cam),
                    tp_spawn(s_dir, "ctl", "hil-controller", ctl)};
    int rc = tp_wait(tp_spawn(s_dir, "clock", "hil-clock", clk), 300 * 1000000LL, NULL);
    if (rc != 0)
        g_snprintf(s_why, sizeof s_why, "live run: hil-clock exited %d", rc);
    for (int i = 0; i < 6; i++) {
        int r = tp_wait(pid[i], 30 * 1000000LL, NULL);
        if (r != 0 && !s_why[0])
            g_snprintf(s_why, sizeof s_why, "live run: participant %d exited %d", i, r);
    }
    g_unsetenv("HIL_AUTH_KEY_FILE");
    g_free(url);
}

static void remove_live_run(void)
{
    g_unlink(s_log);
    g_free(s_log);
    g_unlink(s_key);
    g_free(s_key);
    tp_dir_remove(s_dir);
}

/* The payloads of one channel of the log, in order (GBytes). */
static GPtrArray *log_channel(const char *path, const char *channel)
{
    GError *err = NULL;
    hil_log_t *log = hil_log_open(path, &err);
    ck_assert_msg(log, "%s", err ? err->message : "?");
    GPtrArray *a = g_ptr_array_new_with_free_func((GDestroyNotify)g_bytes_unref);
    hil_log_event_t ev;
    int rc;
    while ((rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
        ck_assert_int_eq(rc, HIL_LOG_EVENT); /* hil-record's log is whole */
        if (strcmp(ev.channel, channel) == 0)
            g_ptr_array_add(a, g_bytes_new(ev.data, (gsize)ev.datalen));
    }
    hil_log_close(log);
    return a;
}

static void sha256_of(GPtrArray *a, char digest[65])
{
    GChecksum *c = g_checksum_new(G_CHECKSUM_SHA256);
    for (guint i = 0; i < a->len; i++) {
        gsize n;
        const guchar *d = g_bytes_get_data(g_ptr_array_index(a, i), &n);
        tp_checksum_masked(c, d, n);
    }
    g_strlcpy(digest, g_checksum_get_string(c), 65);
    g_checksum_free(c);
}

/* Until a HEARTBEAT of name is heard on lcm (the process is subscribed). */
typedef struct hb_wait {
    const char *name;
    int seen;
} hb_wait_t;

static void on_heartbeat(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hb_wait_t *w = user;
    hil_heartbeat_t hb;
    if (hil_msg_decode(HIL_MSG(hil_heartbeat_t), rbuf->data, (int)rbuf->data_size, &hb) != HIL_MSG_OK)
        return;
    if (strcmp(hb.name, w->name) == 0)
        w->seen = 1;
    HIL_MSG(hil_heartbeat_t)->decode_cleanup(&hb);
}

static void wait_heartbeat(lcm_t *lcm, const char *name, pid_t pid)
{
    hb_wait_t w = {.name = name};
    lcm_subscription_t *s = lcm_subscribe(lcm, "HEARTBEAT", on_heartbeat, &w);
    int64_t end = tp_mono_us() + 60 * 1000000LL;
    while (!w.seen && tp_mono_us() < end) {
        int st;
        ck_assert_msg(waitpid(pid, &st, WNOHANG) == 0, "%s ended before it was up", name);
        tp_pump(lcm, 20);
    }
    lcm_unsubscribe(lcm, s);
    ck_assert_msg(w.seen, "no HEARTBEAT from %s", name);
}

static char *csv_of(const char *dir, const char *name)
{
    char *p = g_build_filename(dir, name, NULL);
    char *text = NULL;
    ck_assert_msg(g_file_get_contents(p, &text, NULL, NULL), "no %s", p);
    g_free(p);
    return text;
}

START_TEST(estimator_replay_equals_live)
{
    ck_assert_msg(!s_why[0], "%s", s_why);
    char *dir = tp_dir_new("hil-test-replay-est");
    char est_cfg[600], out_off[600], out_live[600], url_arg[160];
    g_snprintf(est_cfg, sizeof est_cfg, "--config=%s/config/estimator.ini", tp_root());
    g_snprintf(out_off, sizeof out_off, "--out=%s/offline.csv", dir);
    g_snprintf(out_live, sizeof out_live, "--out=%s/live.csv", dir);

    /* offline over the log */
    const char *off[] = {s_log, "--compare", out_off, est_cfg, s_frames, s_robot, s_scen, NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "offline", "hil-estimate", off), 120 * 1000000LL, NULL), 0);
    char *o = tp_read(dir, "offline", "out");
    ck_assert_msg(strstr(o, " 0 not reproduced, 0 differ"), "%s", o);
    g_free(o);

    /* live, fed by lcm-logplayer */
    char *url = tp_url(1);
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    const char *live[] = {"--live", "--compare", out_live, est_cfg, s_frames, s_robot, s_scen, url_arg, NULL};
    pid_t est = tp_spawn(dir, "live", "hil-estimate", live);
    wait_heartbeat(lcm, "hil-estimate", est);
    const char *player =
        g_file_test("/usr/bin/lcm-logplayer", G_FILE_TEST_IS_EXECUTABLE) ? "/usr/bin/lcm-logplayer" : "lcm-logplayer";
    const char *play[] = {player, "-s", "4",   "-e", "^(CLOCK|JOINT_STATE|GYRO|CAMERA_POSE|MASS_ESTIMATE)$",
                          "-l",   url,  s_log, NULL};
    ck_assert_int_eq(tp_wait(tp_spawn_argv(dir, "player", play, NULL), 120 * 1000000LL, NULL), 0);
    int rc = tp_wait(est, 60 * 1000000LL, NULL);
    o = tp_read(dir, "live", "out");
    ck_assert_msg(rc == 0, "hil-estimate --live exited %d: %s", rc, o);
    ck_assert_msg(strstr(o, " 0 missed (seq gaps); ended by the CLOCK's STOP"), "%s", o);
    ck_assert_msg(strstr(o, " 0 not reproduced, 0 differ"), "%s", o);
    printf("replay hil-estimate --live: %s", strstr(o, "compare:"));
    g_free(o);
    lcm_destroy(lcm);

    /* the two histories are the same bytes */
    char *a = csv_of(dir, "offline.csv"), *b = csv_of(dir, "live.csv");
    ck_assert_str_eq(a, b);
    fflush(stdout);

    /* and the test's own reading of the live run's MASS_ESTIMATE agrees
     * with them row by row (the controller publishes every method of every
     * sample, in the CSV's order) */
    GPtrArray *logged = log_channel(s_log, "MASS_ESTIMATE");
    gchar **rows = g_strsplit(a, "\n", -1);
    guint nrows = g_strv_length(rows) - 2; /* header, trailing newline */
    ck_assert_uint_gt(logged->len, 30);    /* 10 s at 4 Hz, three methods, first samples after 0.5 s */
    ck_assert_uint_ge(nrows, logged->len);
    int solved = 0;
    for (guint i = 0; i < logged->len; i++) {
        gsize n;
        const void *d = g_bytes_get_data(g_ptr_array_index(logged, i), &n);
        hil_mass_estimate_t me;
        ck_assert_int_eq(hil_msg_decode(HIL_MSG(hil_mass_estimate_t), d, (int)n, &me), HIL_MSG_OK);
        gchar **f = g_strsplit(rows[i + 1], ",", -1);
        ck_assert_int_eq(llround(g_ascii_strtod(f[0], NULL) * 1e6), me.utime);
        ck_assert_int_eq(atoi(f[4]), me.in_use);
        ck_assert(g_ascii_strtod(f[6], NULL) == me.m0); /* %.17g round-trips */
        ck_assert(g_ascii_strtod(f[7], NULL) == me.b0_B[0]);
        ck_assert(g_ascii_strtod(f[11], NULL) == me.sigma_m0);
        ck_assert_int_eq(atoi(f[21]), me.n_samples);
        solved += me.status != HIL_MASS_ESTIMATE_T_STATUS_NOMINAL && me.status != HIL_MASS_ESTIMATE_T_STATUS_HELD;
        g_strfreev(f);
        HIL_MSG(hil_mass_estimate_t)->decode_cleanup(&me);
    }
    ck_assert_int_gt(solved, 0); /* the history holds solves, not only the nominal values */
    g_strfreev(rows);
    g_ptr_array_free(logged, TRUE);
    g_free(a);
    g_free(b);
    g_free(url);
    tp_dir_remove(dir);
}
END_TEST

/* hil-replay LOG into a live hil-controller started with cfg_arg; its
 * stdout into *out. Returns hil-replay's exit status; the controller's in *ctl_rc. */
static int replay_controller(const char *dir, const char *url, const char *cfg_arg, tp_recorder_t *rec, char **out,
                             int *ctl_rc)
{
    char url_arg[160];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    tp_recorder_start(rec, url, "JOINT_CMD");
    const char *ctl[12];
    ctl_args(ctl, cfg_arg, url_arg);
    pid_t c = tp_spawn(dir, "ctl", "hil-controller", ctl);
    const char *rp[] = {s_log,
                        "--participants=hil-controller",
                        "--compare=JOINT_CMD|CONTROLLER_STATUS|MASS_ESTIMATE",
                        "--timeout=60",
                        url_arg,
                        NULL};
    int rc = tp_wait(tp_spawn(dir, "replay", "hil-replay", rp), 300 * 1000000LL, rec->lcm);
    *ctl_rc = tp_wait(c, 30 * 1000000LL, rec->lcm);
    tp_recorder_stop(rec, 200);
    *out = tp_read(dir, "replay", "out");
    return rc;
}

START_TEST(controller_replay_equals_live)
{
    ck_assert_msg(!s_why[0], "%s", s_why);
    char *dir = tp_dir_new("hil-test-replay-ctl");
    char *url = tp_url(2);
    GPtrArray *cmd = log_channel(s_log, "JOINT_CMD");
    GPtrArray *st = log_channel(s_log, "CONTROLLER_STATUS");
    GPtrArray *me = log_channel(s_log, "MASS_ESTIMATE");
    ck_assert_uint_ge(cmd->len, 40); /* 10 s at 4 Hz */
    char want[65], got[65];
    sha256_of(cmd, want);

    /* the same controller: the same commands, byte for byte */
    tp_recorder_t rec = {0};
    char *out;
    int ctl_rc;
    int rc = replay_controller(dir, url, s_ctl_cfg, &rec, &out, &ctl_rc);
    char *err = tp_read(dir, "replay", "err");
    ck_assert_msg(rc == 0, "hil-replay exited %d: %s%s", rc, out, err);
    ck_assert_int_eq(ctl_rc, 0);
    g_free(err);
    char line[160];
    g_snprintf(line, sizeof line, "compare JOINT_CMD: %u recorded, %u replayed, %u identical\n", cmd->len, cmd->len,
               cmd->len);
    ck_assert_msg(strstr(out, line), "%s", out);
    g_snprintf(line, sizeof line, "compare CONTROLLER_STATUS: %u recorded, %u replayed, %u identical\n", st->len,
               st->len, st->len);
    ck_assert_msg(strstr(out, line), "%s", out);
    g_snprintf(line, sizeof line, "compare MASS_ESTIMATE: %u recorded, %u replayed, %u identical\n", me->len, me->len,
               me->len);
    ck_assert_msg(strstr(out, line), "%s", out);
    printf("replay hil-controller: %s", out);
    g_free(out);
    /* what this test heard itself */
    ck_assert_int_eq(tp_recorder_result(&rec, "JOINT_CMD", got), (long)cmd->len);
    ck_assert_str_eq(got, want);
    tp_recorder_free(&rec);

    /* a changed controller (v_max 0.03 -> 0.029 m/s) is caught */
    char *src = g_build_filename(tp_root(), "config/controller.ini", NULL);
    char *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    ck_assert_ptr_nonnull(strstr(text, "\nv_max = 0.03\n"));
    GString *changed = g_string_new(text);
    g_string_replace(changed, "\nv_max = 0.03\n", "\nv_max = 0.029\n", 1);
    char *cfg = g_build_filename(dir, "controller.ini", NULL);
    ck_assert(g_file_set_contents(cfg, changed->str, -1, NULL));
    char cfg_arg[600];
    g_snprintf(cfg_arg, sizeof cfg_arg, "--config=%s", cfg);
    tp_recorder_t rec2 = {0};
    rc = replay_controller(dir, url, cfg_arg, &rec2, &out, &ctl_rc);
    ck_assert_msg(rc == 1, "hil-replay exited %d: %s", rc, out);
    ck_assert_int_eq(ctl_rc, 0);
    ck_assert_msg(strstr(out, "compare JOINT_CMD: ") && strstr(strstr(out, "compare JOINT_CMD: "), "DIFFERENT"), "%s",
                  out);
    ck_assert_int_eq(tp_recorder_result(&rec2, "JOINT_CMD", got), (long)cmd->len);
    ck_assert_str_ne(got, want);
    printf("replay hil-controller, v_max changed: %s", out);
    tp_recorder_free(&rec2);
    g_free(out);

    g_unlink(cfg);
    g_free(cfg);
    g_string_free(changed, TRUE);
    g_free(text);
    g_free(src);
    g_ptr_array_free(cmd, TRUE);
    g_ptr_array_free(st, TRUE);
    g_ptr_array_free(me, TRUE);
    g_free(url);
    tp_dir_remove(dir);
    fflush(stdout);
}
END_TEST

/* hil-replay with authentication on (the key of the run, $HIL_AUTH_KEY_FILE
 * for hil-replay and the controller): the log's messages keep their
 * senders' MACs, hil-replay seals its own ticks, the controller verifies
 * every one and replays the run byte for byte, refusing none. */
START_TEST(controller_replay_authenticated)
{
    ck_assert_msg(!s_why[0], "%s", s_why);
    /* the log is sealed: every project message carries a MAC (nonzero) */
    GPtrArray *cmd = log_channel(s_log, "JOINT_CMD");
    ck_assert_uint_ge(cmd->len, 40);
    for (guint i = 0; i < cmd->len; i++) {
        gsize n;
        const uint8_t *b = g_bytes_get_data(cmd->pdata[i], &n);
        int zero = 1;
        for (int k = 0; k < HIL_MSG_MAC_BYTES && n >= HIL_MSG_HEADER_BYTES; k++)
            zero &= b[HIL_MSG_OFF_MAC + k] == 0;
        ck_assert_msg(!zero, "JOINT_CMD %u without a MAC", i);
    }
    char *dir = tp_dir_new("hil-test-replay-auth");
    char *url = tp_url(4);
    g_setenv("HIL_AUTH_KEY_FILE", s_key, TRUE);
    tp_recorder_t rec = {0};
    char *out;
    int ctl_rc;
    int rc = replay_controller(dir, url, s_ctl_cfg, &rec, &out, &ctl_rc);
    g_unsetenv("HIL_AUTH_KEY_FILE");
    char *err = tp_read(dir, "replay", "err"), *cerr = tp_read(dir, "ctl", "err");
    ck_assert_msg(rc == 0, "hil-replay exited %d: %s%s\ncontroller: %s", rc, out, err, cerr);
    ck_assert_int_eq(ctl_rc, 0);
    char line[160];
    g_snprintf(line, sizeof line, "compare JOINT_CMD: %u recorded, %u replayed, %u identical\n", cmd->len, cmd->len,
               cmd->len);
    ck_assert_msg(strstr(out, line), "%s", out);
    ck_assert_ptr_null(strstr(out, "DIFFERENT"));
    g_free(cerr);
    g_free(err);
    g_free(out);
    g_ptr_array_free(cmd, TRUE);
    tp_dir_remove(dir);
    g_free(url);
}
END_TEST

/* tools/replay-controller.sh on a run directory (manifest.ini + run.lcmlog,
 * as hil-launch leaves them): the controller's command line from the
 * manifest, the verdict from hil-replay. */
START_TEST(replay_script_on_a_run_directory)
{
    ck_assert_msg(!s_why[0], "%s", s_why);
    char *url = tp_url(3);
    char url_arg[160];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    const char *ctl[12];
    ctl_args(ctl, s_ctl_cfg, "--lcm-url=udpm://239.255.76.67:7667?ttl=0"); /* the run's URL, replaced */
    char *argv_line = g_strjoinv(" ", (char **)ctl);
    char *manifest = g_strdup_printf("[run]\nset=test\n[process hil-controller]\nargv=/nowhere/hil-controller %s\n"
                                     "pids=1\n[process hil-clock]\nargv=/nowhere/hil-clock --duration=10\n",
                                     argv_line);
    char *mp = g_build_filename(s_dir, "manifest.ini", NULL);
    ck_assert(g_file_set_contents(mp, manifest, -1, NULL));
    char *script = g_build_filename(tp_root(), "tools", "replay-controller.sh", NULL);
    char *bin = tp_bin("");
    char bin_arg[600];
    g_snprintf(bin_arg, sizeof bin_arg, "--bin=%s", bin);
    const char *args[] = {script, bin_arg, url_arg, s_dir, NULL};
    char *dir = tp_dir_new("hil-test-replay-sh");
    int rc = tp_wait(tp_spawn_argv(dir, "script", args, NULL), 300 * 1000000LL, NULL);
    char *out = tp_read(dir, "script", "out"), *err = tp_read(dir, "script", "err");
    ck_assert_msg(rc == 0, "replay-controller.sh exited %d: %s%s", rc, out, err);
    ck_assert_ptr_nonnull(strstr(out, "compare JOINT_CMD: "));
    ck_assert_ptr_null(strstr(out, "DIFFERENT"));
    /* a run without a controller is refused */
    ck_assert(g_file_set_contents(mp, "[run]\nset=test\n", -1, NULL));
    ck_assert_int_eq(tp_wait(tp_spawn_argv(dir, "script2", args, NULL), 60 * 1000000LL, NULL), 2);
    g_unlink(mp);
    g_free(out);
    g_free(err);
    tp_dir_remove(dir);
    g_free(bin);
    g_free(script);
    g_free(mp);
    g_free(manifest);
    g_free(argv_line);
    g_free(url);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("replay");
    TCase *tc = tcase_create("replay");
    tcase_add_unchecked_fixture(tc, record_live_run, remove_live_run);
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, estimator_replay_equals_live);
    tcase_add_test(tc, controller_replay_equals_live);
    tcase_add_test(tc, controller_replay_authenticated);
    tcase_add_test(tc, replay_script_on_a_run_directory);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
