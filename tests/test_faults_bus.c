/* The fault suite's bus cases on the capture set (issue 20 items 1 and 6,
 * docs/OPERATIONS.md "Faults"), in real time on tests/data/sets/faults.ini
 * (the capture rig with the test camera):
 *  - an intruding JOINT_CMD publisher (hil-jog) started next to the live
 *    hil-controller: hil-joints closes JOINT_CMD, its watchdog brings the
 *    joints to rest, it exits 10, and the set stops with exit 10 naming
 *    the intruder (process, pid and the set's process of it);
 *  - that run's log played with Debian's lcm-logplayer onto a second live
 *    run's URL (the literal case: an old run replayed into a live
 *    one): every played message of a project type is rejected as
 *    foreign_run, the old run's two JOINT_CMD publishers close nothing, the
 *    second run ends at its duration (exit 0), and its controller's
 *    estimates are made of its own inputs alone (every MASS_ESTIMATE of
 *    its run stamped within the run, none of the old one's stamps).
 * Traffic on the test's own loopback ports (ttl=0), bounded in time. */
#include "tests/testproc.h"

#include <math.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "common/hil_proc.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_mass_estimate_t.h"
#include "launch/launch.h"

static char *tmpdir;

static void setup(void) { tmpdir = tp_dir_new("hil-test-faults-bus"); }

static void teardown(void)
{
    tp_tree_remove(tmpdir);
    g_free(tmpdir);
}

static pid_t launch_start(const char *tag, const char *const *args)
{
    return tp_spawn_in_root(tmpdir, tag, "hil-launch", args);
}

static int launch_wait(const char *tag, const char *const *args, int64_t timeout_us)
{
    return tp_wait(launch_start(tag, args), timeout_us, NULL);
}

static char *manifest_get(const char *run_dir, const char *group, const char *key)
{
    char *m = g_build_filename(run_dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    char *v = NULL;
    if (g_key_file_load_from_file(kf, m, G_KEY_FILE_NONE, NULL))
        v = g_key_file_get_string(kf, group, key, NULL);
    g_key_file_free(kf);
    g_free(m);
    return v ? v : g_strdup("");
}

/* What a run's log says, of its own run (run_id) and of others. */
typedef struct logsum {
    int64_t run_id;
    int js, js_after; /* JOINT_STATE of the run; of them, after the intruder's first JOINT_CMD */
    hil_joint_state_t last_js;
    double sp_prev; /* max |setpoint| of the previous JOINT_STATE after the intrusion */
    int sp_rises;   /* after the intrusion: JOINT_STATE whose setpoint grew (driven, not ramping down) */
    int64_t intruder, first_intr_utime; /* the intruding sender, the utime of its first JOINT_CMD */
    int64_t owner;                      /* JOINT_CMD's first sender */
    int me;                             /* MASS_ESTIMATE of the run */
    int64_t me_min;                     /* the earliest MASS_ESTIMATE stamp (INT64_MAX: none) */
    int64_t t0, t1;                     /* PLANT_TRUTH stamps of the run: first, last */
    int foreign;                        /* messages of another run in the log (hil-record keeps none) */
    int64_t ctl_foreign;                /* hil-controller's foreign_run count, its last heartbeat */
    int64_t joints_foreign;
} logsum_t;

static void read_log(const char *rd, int64_t run_id, logsum_t *s)
{
    memset(s, 0, sizeof *s);
    s->run_id = run_id;
    s->first_intr_utime = INT64_MAX;
    s->t0 = INT64_MAX;
    s->me_min = INT64_MAX;
    s->t1 = INT64_MIN;
    char *path = g_build_filename(rd, "run.lcmlog", NULL);
    hil_log_t *log = hil_log_open(path, NULL);
    ck_assert_ptr_nonnull(log);
    hil_log_event_t ev;
    GPtrArray *me = g_ptr_array_new_with_free_func(g_free);
    while (hil_log_next(log, &ev) == HIL_LOG_EVENT) {
        hil_msg_peek_t pk;
        if (hil_msg_peek(ev.data, (size_t)ev.datalen, &pk) != 0)
            continue;
        if (pk.run_id != run_id) {
            s->foreign++;
            continue;
        }
        if (strcmp(ev.channel, "JOINT_CMD") == 0) {
            if (!s->owner)
                s->owner = pk.sender;
            else if (pk.sender != s->owner && !s->intruder) {
                s->intruder = pk.sender;
                s->first_intr_utime = pk.utime;
            }
        } else if (strcmp(ev.channel, "JOINT_STATE") == 0) {
            ck_assert_int_eq(hil_msg_decode(HIL_MSG(hil_joint_state_t), ev.data, ev.datalen, &s->last_js), 0);
            s->js++;
            if (s->intruder) {
                double sp = 0.0;
                for (int j = 0; j < 6; j++)
                    sp = fmax(sp, fabs(s->last_js.theta_dot_cmd[j]));
                s->sp_rises += s->js_after > 0 && sp > s->sp_prev + 1e-12;
                s->sp_prev = sp;
                s->js_after++;
            }
        } else if (strcmp(ev.channel, "PLANT_TRUTH") == 0) {
            s->t0 = MIN(s->t0, pk.utime);
            s->t1 = MAX(s->t1, pk.utime);
        } else if (strcmp(ev.channel, "MASS_ESTIMATE") == 0) {
            int64_t *u = g_new(int64_t, 1);
            *u = pk.utime;
            g_ptr_array_add(me, u);
        } else if (strcmp(ev.channel, "HEARTBEAT") == 0) {
            hil_heartbeat_t hb;
            ck_assert_int_eq(hil_msg_decode(HIL_MSG(hil_heartbeat_t), ev.data, ev.datalen, &hb), 0);
            if (hb.name && strcmp(hb.name, "hil-controller") == 0)
                s->ctl_foreign = hb.rejects[HIL_REJECT_FOREIGN_RUN];
            if (hb.name && strcmp(hb.name, "hil-joints") == 0)
                s->joints_foreign = hb.rejects[HIL_REJECT_FOREIGN_RUN];
            HIL_MSG(hil_heartbeat_t)->decode_cleanup(&hb);
        }
    }
    for (guint i = 0; i < me->len; i++) {
        int64_t u = *(int64_t *)me->pdata[i];
        s->me++;
        s->me_min = MIN(s->me_min, u);
    }
    g_ptr_array_free(me, TRUE);
    hil_log_close(log);
    g_free(path);
}

START_TEST(intruder_beside_the_controller_then_its_log_replayed)
{
    /* 1. the intruder: hil-jog's JOINT_CMD 1.5 s after the controller's start */
    char *base = NULL;
    ck_assert(g_file_get_contents("tests/data/sets/faults.ini", &base, NULL, NULL));
    char *jog = tp_bin("hil-jog");
    char *jog_abs = g_canonicalize_filename(jog, NULL);
    char *text = g_strdup_printf("%s\n[process intruder]\nexec = sh\n"
                                 "args = -c \"sleep 1.5; exec %s --clock=realtime --lcm-url={lcm_url} "
                                 "--robot=config/robot/table1.ini --config=config/jog/step.ini\"\n"
                                 "after = hil-controller\nready = started\nsilence = 0\n",
                                 base, jog_abs);
    char *set = g_build_filename(tmpdir, "intruder.ini", NULL);
    ck_assert(g_file_set_contents(set, text, -1, NULL));
    char *rd = g_build_filename(tmpdir, "intruded", NULL);
    char *rd_arg = g_strdup_printf("--run-dir=%s", rd);
    char *url = tp_url(0);
    char *u = g_strdup_printf("--lcm-url=%s", url);
    const char *args[] = {set, "--realtime", rd_arg, u, "--probe=0", "--duration=15", NULL};
    int rc = launch_wait("intruded", args, 60000000);
    char *out = tp_read(tmpdir, "intruded", "out");
    ck_assert_msg(rc == HIL_EXIT_SECOND_PUBLISHER && rc == launch_exit_status(LAUNCH_END_SECOND_PUBLISHER),
                  "exit %d\n%s", rc, out);
    char *reason = manifest_get(rd, "run", "exit_reason"), *detail = manifest_get(rd, "run", "exit_detail");
    ck_assert_str_eq(reason, "second-publisher");
    ck_assert_msg(strstr(detail, "second publisher on JOINT_CMD: sender 0x") && strstr(detail, "(hil-jog pid ") &&
                      strstr(detail, "seen by hil-joints") && strstr(detail, "is [process intruder]") &&
                      strstr(detail, "is [process hil-controller]"),
                  "%s", detail);
    char *jlog = g_build_filename(rd, "logs", "hil-joints.log", NULL), *jt = NULL;
    ck_assert(g_file_get_contents(jlog, &jt, NULL, NULL));
    ck_assert_msg(strstr(jt, "JOINT_CMD closed, going safe") && strstr(jt, "safe, exiting 10"), "%s", jt);
    /* the joints hold: from the intrusion on, no command is followed (the
     * joints' setpoint only ramps down, the watchdog on at the end; then
     * the plant's brakes hold, hil-joints gone) */
    char *hex = manifest_get(rd, "run", "run_id");
    int64_t run1 = 0;
    ck_assert_int_eq(hil_run_id_parse(hex, &run1), 0);
    logsum_t s1;
    read_log(rd, run1, &s1);
    ck_assert_msg(s1.intruder != 0 && s1.js_after > 0, "no intruding JOINT_CMD in the log");
    ck_assert_int_ne(s1.last_js.watchdog, 0);
    ck_assert_msg(s1.sp_rises == 0, "%d of %d JOINT_STATE after the intrusion with a rising setpoint", s1.sp_rises,
                  s1.js_after);
    ck_assert_int_eq(s1.foreign, 0);

    /* the set's rates (HIL_RATES, the manifest's [rates]): each the one its
     * producer says of itself, asked here directly; every query answered */
    ck_assert_msg(!strstr(out, "rates unknown"), "%s", out);
    static const struct {
        const char *bin, *args[4], *channel;
    } producers[] = {
        {"hil-gyro", {"--config=config/gyro.ini", NULL}, "GYRO"},
        {"hil-joints", {"--config=config/joints.ini", "--robot=config/robot/table1.ini", NULL}, "JOINT_STATE"},
        {"hil-plant", {"--robot=config/robot/table1.ini", "--scenario=config/scenario/paper.ini", NULL}, "PLANT_TRUTH"},
    };
    for (size_t i = 0; i < G_N_ELEMENTS(producers); i++) {
        const char *a[6] = {0};
        int n = 0;
        for (; producers[i].args[n]; n++)
            a[n] = producers[i].args[n];
        a[n] = "--print-rates";
        char *tag = g_strdup_printf("rates-%zu", i);
        ck_assert_int_eq(tp_wait(tp_spawn(tmpdir, tag, producers[i].bin, a), 20000000, NULL), 0);
        char *said = tp_read(tmpdir, tag, "out");
        char *want = g_strdup_printf("%s ", producers[i].channel);
        const char *line = strstr(said, want);
        ck_assert_msg(line != NULL, "%s --print-rates: %s", producers[i].bin, said);
        double hz = g_ascii_strtod(line + strlen(want), NULL);
        char *m = manifest_get(rd, "rates", producers[i].channel);
        char *m_want = g_strdup_printf(" (%s)", producers[i].bin);
        ck_assert_msg(hz > 0.0 && g_ascii_strtod(m, NULL) == hz && g_str_has_suffix(m, m_want),
                      "%s: said %g, [rates] %s", producers[i].channel, hz, m);
        g_free(m_want);
        g_free(m);
        g_free(want);
        g_free(said);
        g_free(tag);
    }

    /* 2. that log played onto a second live run's URL, twice as fast as it
     * was recorded, once the run is up (its log growing) */
    char *rd2 = g_build_filename(tmpdir, "replayed-into", NULL);
    char *rd2_arg = g_strdup_printf("--run-dir=%s", rd2);
    char *log1 = g_build_filename(rd, "run.lcmlog", NULL);
    char *player_out = g_build_filename(tmpdir, "player.out", NULL);
    char *play = g_strdup_printf("exec lcm-logplayer --speed=2 --lcm-url='%s' '%s' >'%s' 2>&1", url, log1, player_out);
    const char *args2[] = {"tests/data/sets/faults.ini", "--realtime", rd2_arg, u, "--probe=0", "--duration=8", NULL};
    pid_t live = launch_start("replayed-into", args2);
    char *log2 = g_build_filename(rd2, "run.lcmlog", NULL);
    int64_t until = tp_mono_us() + 40000000;
    struct stat sb;
    while (tp_mono_us() < until && !(stat(log2, &sb) == 0 && sb.st_size >= 200000))
        usleep(20000);
    const char *sh[] = {"/bin/sh", "-c", play, NULL};
    pid_t player = tp_spawn_argv(tmpdir, "player", sh, tp_root());
    int prc = tp_wait(player, 30000000, NULL);
    int rc2 = tp_wait(live, 60000000, NULL);
    char *out2 = tp_read(tmpdir, "replayed-into", "out");
    ck_assert_msg(rc2 == 0, "the live run under the old log: exit %d\n%s", rc2, out2);
    ck_assert_int_eq(prc, 0);
    char *hex2 = manifest_get(rd2, "run", "run_id");
    int64_t run2 = 0;
    ck_assert_int_eq(hil_run_id_parse(hex2, &run2), 0);
    ck_assert(run2 != run1);
    logsum_t s2;
    read_log(rd2, run2, &s2);
    /* the recorder kept none of the old run's; the receivers rejected them */
    ck_assert_int_eq(s2.foreign, 0);
    ck_assert_msg(s2.ctl_foreign > 100 && s2.joints_foreign > 10, "foreign_run: controller %lld, joints %lld",
                  (long long)s2.ctl_foreign, (long long)s2.joints_foreign);
    ck_assert_int_eq(s2.intruder, 0); /* one JOINT_CMD publisher in the live run */
    ck_assert_int_gt(s2.me, 0);
    /* An estimate is of the samples up to its stamp. The old run's stamps
     * all lie before its last truth, and the second run started after the
     * first had ended: an estimate of the live run stamped that early was
     * made of the replayed samples. (The live run's own truth span is no
     * bound: on a loaded host its recorder may miss the first truths, and
     * the estimator publishes past the plant's last one at the stop.) */
    ck_assert_msg(s2.me_min > s1.t1, "a MASS_ESTIMATE of the live run stamped %.3f s, before the old run's end %.3f s",
                  (double)s2.me_min * 1e-6, (double)s1.t1 * 1e-6);

    g_free(log2);
    g_free(hex2);
    g_free(out2);
    g_free(play);
    g_free(player_out);
    g_free(log1);
    g_free(rd2_arg);
    g_free(rd2);
    g_free(hex);
    g_free(jt);
    g_free(jlog);
    g_free(reason);
    g_free(detail);
    g_free(out);
    g_free(u);
    g_free(url);
    g_free(rd_arg);
    g_free(rd);
    g_free(set);
    g_free(text);
    g_free(jog_abs);
    g_free(jog);
    g_free(base);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("faults_bus");
    TCase *tc = tcase_create("capture_set");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 150);
    tcase_add_test(tc, intruder_beside_the_controller_then_its_log_replayed);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
