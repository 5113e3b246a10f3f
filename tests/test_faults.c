/* The fault suite's launcher cases (issue 20 item 6, docs/OPERATIONS.md
 * "Faults"): two sets started at the same instant on one URL (exactly one
 * runs, the other is refused at once with exit 9), a set too large for the
 * launcher's descriptors (exit 2, nothing started), and a full disk under
 * the recorder (the manifest's end state and every process's log land),
 * and damaged logs fed to every tool that reads a log. The process faults
 * are tests/test_faultrun.c's; the other rows of the fault table are
 * other tests' (named there).
 * Over 600 lines: the launcher's four fault cases share the helpers that
 * start and read a launcher run; split, each file would repeat them. */
#include "tests/testproc.h"

#include <errno.h>
#include <fcntl.h>
#include <sys/resource.h>

#include "launch/launch.h"
#include "launch/launch_claim.h"
#include "launch/launch_sink.h"
#include "tests/testscale.h"

static char *tmpdir;

static void setup(void) { tmpdir = tp_dir_new("hil-test-faults"); }

static void teardown(void)
{
    char *cmd = g_strdup_printf("rm -rf '%s'", tmpdir);
    ck_assert_int_eq(system(cmd), 0);
    g_free(cmd);
    g_free(tmpdir);
}

static char *write_file(const char *name, const char *text)
{
    char *p = g_build_filename(tmpdir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

static pid_t launch(const char *tag, const char *const *args)
{
    return tp_spawn_in_root(tmpdir, tag, "hil-launch", args);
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

/* Exit status of a reaped wait status. */
static int status_of(int st) { return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st); }

/* ---- two sets on one URL ---------------------------------------------------- */

/* The claim's names: a udpm URL's port (every lane's with lanes on), the
 * group left out (a host hands a port's datagrams of every joined group to
 * every socket bound to it); a host's part apart from the whole set. */
START_TEST(claim_names_follow_the_port)
{
    char *n[LAUNCH_CLAIM_MAX], *m[LAUNCH_CLAIM_MAX];
    ck_assert_int_eq(launch_claim_names("udpm://239.255.76.67:7667?ttl=0", 0, NULL, n), 1);
    ck_assert_int_eq(launch_claim_names("udpm://239.255.76.69:7667?ttl=1", 0, NULL, m), 1);
    ck_assert_str_eq(n[0], m[0]);
    g_free(m[0]);
    ck_assert_int_eq(launch_claim_names("udpm://239.255.76.67:7667?ttl=0", 0, "a", m), 1);
    ck_assert_str_ne(n[0], m[0]);
    g_free(m[0]);
    ck_assert_int_eq(launch_claim_names("udpm://239.255.76.67:7667?ttl=0", 1, NULL, m), 7);
    ck_assert_str_eq(n[0], m[0]);
    for (int k = 1; k < 7; k++) {
        char *want = g_strdup_printf("hil-launch udpm port %d", 7667 + k * 3216);
        ck_assert_str_eq(m[k], want);
        g_free(want);
    }
    for (int k = 0; k < 7; k++)
        g_free(m[k]);
    g_free(n[0]);
    /* lanes past port 65535 are not claimed (hil_node_create() refuses them) */
    ck_assert_int_eq(launch_claim_names("udpm://239.255.76.67:60000?ttl=0", 1, NULL, m), 2);
    g_free(m[0]);
    g_free(m[1]);
    ck_assert_int_eq(launch_claim_names("memq://", 0, NULL, m), 1);
    g_free(m[0]);
}
END_TEST

/* Two launchers started together on one URL, 20 times at seeded offsets
 * within 0..50 ms, four pairs at once on four ports: in every pair exactly
 * one runs (exit 0, its run directory written), the other exits 9 while
 * the first still runs, having started nothing and created no run
 * directory. Today's 1.5 s listening window alone let both start (both
 * listen while the port is quiet); the probe here is 0.2 s, the same race. */
START_TEST(two_sets_started_together_one_runs)
{
    char *set =
        write_file("pair.ini", T_SANITIZED ? "[set]\nmode = realtime\n[process s]\nexec = /bin/sleep\nargs = 6\n"
                                             "ready = started\nsilence = 0\n"
                                           : "[set]\nmode = realtime\n[process s]\nexec = /bin/sleep\nargs = 1\n"
                                             "ready = started\nsilence = 0\n");
    GRand *r = g_rand_new_with_seed(20);
    /* under the sanitizers one round: a launcher takes seconds to start */
    const int rounds = T_SANITIZED ? 1 : 5, lanes = 4;
    const int64_t refused_us = T_SANITIZED ? 5000000 : 1000000;
    for (int round = 0; round < rounds; round++) {
        pid_t pid[4][2];
        int64_t t0[4][2], t_end[4][2];
        int rc[4][2];
        char *rd[4][2], *tag[4][2];
        for (int l = 0; l < lanes; l++) {
            char *u = tp_url(8 + l);
            char *ua = g_strdup_printf("--lcm-url=%s", u);
            int offset_us = g_rand_int_range(r, 0, 50001);
            for (int k = 0; k < 2; k++) {
                tag[l][k] = g_strdup_printf("pair-%d-%d-%d", round, l, k);
                rd[l][k] = g_strdup_printf("%s/%s-run", tmpdir, tag[l][k]);
                char *rda = g_strdup_printf("--run-dir=%s", rd[l][k]);
                const char *args[] = {set, rda, ua, "--probe=0.2", NULL};
                if (k == 1)
                    usleep((useconds_t)offset_us);
                t0[l][k] = tp_mono_us();
                pid[l][k] = launch(tag[l][k], args);
                rc[l][k] = -1;
                g_free(rda);
            }
            g_free(ua);
            g_free(u);
        }
        /* reap all eight, noting when each ended */
        int left = 2 * lanes;
        int64_t deadline = tp_mono_us() + 30000000;
        while (left > 0 && tp_mono_us() < deadline) {
            for (int l = 0; l < lanes; l++)
                for (int k = 0; k < 2; k++) {
                    int st;
                    if (rc[l][k] < 0 && waitpid(pid[l][k], &st, WNOHANG) == pid[l][k]) {
                        rc[l][k] = status_of(st);
                        t_end[l][k] = tp_mono_us();
                        left--;
                    }
                }
            usleep(2000);
        }
        for (int l = 0; l < lanes; l++)
            for (int k = 0; k < 2; k++)
                if (rc[l][k] < 0)
                    rc[l][k] = tp_wait(pid[l][k], 1000, NULL);
        for (int l = 0; l < lanes; l++) {
            int w = rc[l][0] == 0 ? 0 : 1, lo = 1 - w; /* winner, loser */
            ck_assert_msg((rc[l][w] == 0 && rc[l][lo] == launch_exit_status(LAUNCH_END_BUSY)),
                          "round %d pair %d: exits %d and %d (want one 0, one 9)", round, l, rc[l][0], rc[l][1]);
            /* refused at once: ended while the winner's set still ran */
            ck_assert_msg(t_end[l][lo] < t_end[l][w], "round %d pair %d: the refused launcher outlived the set", round,
                          l);
            ck_assert_msg(t_end[l][lo] - t0[l][lo] < refused_us, "round %d pair %d: refused after %.3f s", round, l,
                          (double)(t_end[l][lo] - t0[l][lo]) * 1e-6);
            char *err = tp_read(tmpdir, tag[l][lo], "err");
            char *out = tp_read(tmpdir, tag[l][lo], "out");
            ck_assert_msg(strstr(err, "in use by another set on this host (hil-launch pid") != NULL, "%s", err);
            ck_assert_msg(strstr(out, "started") == NULL, "the refused set started something: %s", out);
            ck_assert_msg(!g_file_test(rd[l][lo], G_FILE_TEST_EXISTS), "the refused set made %s", rd[l][lo]);
            char *reason = manifest_get(rd[l][w], "run", "exit_reason");
            ck_assert_str_eq(reason, "finished");
            g_free(reason);
            g_free(out);
            g_free(err);
            for (int k = 0; k < 2; k++) {
                g_free(rd[l][k]);
                g_free(tag[l][k]);
            }
        }
    }
    g_rand_free(r);
    g_free(set);
}
END_TEST

/* The claim goes with its launcher however it ends: after a kill -9 of a
 * running launcher, a new one on the same URL runs (no file left behind,
 * no wait). */
START_TEST(claim_released_by_kill_9)
{
    char *set = write_file("k.ini", "[set]\nmode = realtime\n"
                                    "[process s]\nexec = /bin/sleep\nargs = 30\nready = started\nsilence = 0\n");
    char *u = tp_url(12);
    char *ua = g_strdup_printf("--lcm-url=%s", u);
    char *rda = g_strdup_printf("--run-dir=%s/k1-run", tmpdir);
    char *rdb = g_strdup_printf("--run-dir=%s/k2-run", tmpdir);
    const char *a1[] = {set, rda, ua, "--probe=0", NULL};
    pid_t p1 = launch("k1", a1);
    int64_t end = tp_mono_us() + 20000000;
    char *o = NULL;
    for (; tp_mono_us() < end; usleep(20000)) {
        g_free(o);
        o = tp_read(tmpdir, "k1", "out");
        if (strstr(o, "s: started"))
            break;
    }
    ck_assert_msg(o && strstr(o, "s: started"), "%s", o);
    g_free(o);
    kill(p1, SIGKILL);
    ck_assert_int_eq(tp_wait(p1, 5000000, NULL), 128 + SIGKILL);
    const char *a2[] = {set, rdb, ua, "--probe=0", "--duration=0.3", "--timeout=0.3", NULL};
    int rc = tp_wait(launch("k2", a2), 20000000, NULL);
    char *err = tp_read(tmpdir, "k2", "err");
    ck_assert_msg(rc == launch_exit_status(LAUNCH_END_TIMEOUT), "exit %d: %s", rc, err);
    g_free(err);
    g_free(rdb);
    g_free(rda);
    g_free(ua);
    g_free(u);
    g_free(set);
}
END_TEST

/* ---- the set's size ------------------------------------------------------------ */

/* A set of n processes that each sleep 0.3 s. */
static char *many_set(const char *name, int n)
{
    GString *t = g_string_new("[set]\nmode = realtime\n");
    for (int i = 0; i < n; i++)
        g_string_append_printf(t, "[process p%d]\nexec = /bin/sleep\nargs = 0.3\nready = started\nsilence = 0\n", i);
    char *p = write_file(name, t->str);
    g_string_free(t, TRUE);
    return p;
}

/* hil-launch under ulimit -n nofile, through sh. */
static pid_t launch_limited(const char *tag, int nofile, const char *const *args)
{
    char *path = tp_bin("hil-launch");
    char *abs = g_canonicalize_filename(path, NULL);
    char *script = g_strdup_printf("ulimit -n %d && exec \"$0\" \"$@\"", nofile);
    const char *argv[40] = {"/bin/sh", "-c", script, abs};
    int argc = 4;
    for (int i = 0; args[i] && argc < 39; i++)
        argv[argc++] = args[i];
    argv[argc] = NULL;
    pid_t pid = tp_spawn_argv(tmpdir, tag, argv, tp_root());
    g_free(script);
    g_free(path);
    g_free(abs);
    return pid;
}

/* The limit is what the launcher needs, cross-checked both ways: with
 * ulimit -n exactly n * LAUNCH_FDS_PER_PROC + LAUNCH_FDS_BASE a set of n
 * runs to its end without one descriptor missing (lanes on: the most
 * sockets), with one fewer it is refused with exit 2 before anything
 * starts; for seeded n in 1..60. A 10,000-process set under ulimit -n
 * 20000 (today's main started 3,326 of one, then failed on "Too many open
 * files") is refused at once. */
START_TEST(set_size_limit_from_descriptors)
{
    GRand *r = g_rand_new_with_seed(7);
    for (int trial = 0; trial < 3; trial++) {
        int n = g_rand_int_range(r, 1, 61);
        char *name = g_strdup_printf("many-%d.ini", trial);
        char *set = many_set(name, n);
        int need = n * LAUNCH_FDS_PER_PROC + LAUNCH_FDS_BASE;
        for (int fewer = 0; fewer < 2; fewer++) {
            char *tag = g_strdup_printf("many-%d-%d", trial, fewer);
            char *rd = g_strdup_printf("%s/%s-run", tmpdir, tag);
            char *rda = g_strdup_printf("--run-dir=%s", rd);
            char *u = tp_url(13);
            char *ua = g_strdup_printf("--lcm-url=%s", u);
            const char *args[] = {set, rda, ua, "--probe=0", "--lanes=on", NULL};
            int rc = tp_wait(launch_limited(tag, need - fewer, args), 30000000, NULL);
            char *out = tp_read(tmpdir, tag, "out");
            char *err = tp_read(tmpdir, tag, "err");
            if (fewer) {
                ck_assert_msg(rc == 2, "n %d, ulimit -n %d: exit %d: %s", n, need - 1, rc, err);
                char *want = g_strdup_printf("a set of %d processes needs %d open files", n, need);
                ck_assert_msg(strstr(err, want) && strstr(err, "nothing started"), "%s", err);
                ck_assert_msg(!g_file_test(rd, G_FILE_TEST_EXISTS) && !strstr(out, "started"), "%s", out);
                g_free(want);
            } else {
                ck_assert_msg(rc == 0, "n %d, ulimit -n %d: exit %d: %s%s", n, need, rc, out, err);
                ck_assert_msg(!strstr(out, "Too many open files") && !strstr(err, "Too many open files"), "%s", out);
                char *reason = manifest_get(rd, "run", "exit_reason");
                ck_assert_str_eq(reason, "finished");
                g_free(reason);
            }
            g_free(err);
            g_free(out);
            g_free(ua);
            g_free(u);
            g_free(rda);
            g_free(rd);
            g_free(tag);
        }
        g_free(set);
        g_free(name);
    }
    g_rand_free(r);
    /* under the sanitizers 2,000 (loading 10,000 takes them minutes) */
    const int huge = T_SANITIZED ? 2000 : 10000;
    char *set = many_set("many-huge.ini", huge);
    char *rda = g_strdup_printf("--run-dir=%s/huge-run", tmpdir);
    const char *args[] = {set, rda, "--probe=0", NULL};
    int64_t t0 = tp_mono_us();
    int rc = tp_wait(launch_limited("huge", 2 * huge, args), 60000000, NULL);
    char *err = tp_read(tmpdir, "huge", "err");
    char *want = g_strdup_printf("a set of %d processes needs %d open files", huge,
                                 huge * LAUNCH_FDS_PER_PROC + LAUNCH_FDS_BASE);
    ck_assert_msg(rc == 2 && strstr(err, want), "exit %d: %s", rc, err);
    g_free(want);
    ck_assert_msg(tp_mono_us() - t0 < (T_SANITIZED ? 60000000 : 10000000), "refused after %.1f s",
                  (double)(tp_mono_us() - t0) * 1e-6);
    char *out = tp_read(tmpdir, "huge", "out");
    ck_assert_msg(!strstr(out, "started"), "%s", out);
    g_free(out);
    g_free(err);
    g_free(rda);
    g_free(set);
}
END_TEST

/* The task limit (RLIMIT_NPROC, not enforced for root) the same way, on
 * the pure check. */
START_TEST(set_size_limit_from_tasks)
{
    char *why = NULL;
    ck_assert_int_eq(launch_set_fits(100, 1000000, 116, 0, &why), 0);
    ck_assert_int_eq(launch_set_fits(101, 1000000, 116, 0, &why), -1);
    ck_assert_msg(strstr(why, "needs 117 tasks") && strstr(why, "at most 100 processes"), "%s", why);
    g_free(why);
    ck_assert_int_eq(launch_set_fits(101, 1000000, 116, 1, &why), 0);
    ck_assert_int_eq(launch_set_fits(10000, RLIM_INFINITY, RLIM_INFINITY, 0, &why), 0);
}
END_TEST

/* ---- a full disk under the recorder ------------------------------------------ */

/* The set on a 2 MiB tmpfs of a mount namespace of its own (unshare -m;
 * unshare -rm unprivileged): hil-record writes run.lcmlog, a filler fills
 * the disk 0.5 s in, a talker prints a line every 10 ms throughout. The
 * recorder's next write fails and it exits 1: the run ends as crashed
 * (exit 5) naming it, and although the disk stays full to the end,
 * manifest.ini has the end, logs/rec.log the recorder's message, and
 * logs/talker.log every line the launcher printed of it, in order, also
 * those after the disk was full (cross-checked against the launcher's
 * stdout, on another disk). Today's main left exit_reason=running and every
 * log empty. */
START_TEST(full_disk_under_the_recorder)
{
    char *mnt = g_build_filename(tmpdir, "disk", NULL);
    char *keep = g_build_filename(tmpdir, "kept", NULL);
    ck_assert_int_eq(g_mkdir(mnt, 0755), 0);
    char *rec = tp_bin("hil-record");
    char *rec_abs = g_canonicalize_filename(rec, NULL);
    char *cam = tp_bin("hil-fakecam"); /* traffic: 500 CAMERA_POSE/s (NO_DETECTION, no truth) */
    char *cam_abs = g_canonicalize_filename(cam, NULL);
    char *text =
        g_strdup_printf("[set]\nmode = realtime\ndrain = 0.2\n"
                        "[process rec]\nexec = %s\nrole = recorder\nready_delay = 0.3\nready = started\nsilence = 0\n"
                        "args = --out={run_dir}/run.lcmlog\n"
                        "[process talker]\nexec = /bin/sh\nready = started\nsilence = 0\nafter = rec\n"
                        "args = -c 'i=0; while [ $i -lt 3000 ]; do echo line $i; i=$((i+1)); sleep 0.01; done'\n"
                        "[process cam]\nexec = %s\nready = started\nsilence = 0\nafter = rec\nargs = --rate=500\n"
                        "[process filler]\nexec = /bin/sh\nready = started\nsilence = 0\nafter = rec\n"
                        "args = -c 'sleep 0.5; cat /dev/zero > {run_dir}/filler 2>/dev/null; echo filled; sleep 30'\n",
                        rec_abs, cam_abs);
    char *set = write_file("full.ini", text);
    char *launcher = tp_bin("hil-launch");
    char *l_abs = g_canonicalize_filename(launcher, NULL);
    char *u = tp_url(14);
    char *script = g_strdup_printf("mount -t tmpfs -o size=2m none '%s' || exit 77; "
                                   "'%s' '%s' --run-dir='%s/run' --lcm-url='%s' --probe=0 --timeout=20; rc=$?; "
                                   "df '%s' | tail -1 >&2; cp -r '%s/run' '%s'; exit $rc",
                                   mnt, l_abs, set, mnt, u, mnt, mnt, keep);
    int rc = -1;
    for (int unpriv = 0; unpriv < 2 && (rc < 0 || rc == 77 || rc == 1); unpriv++) {
        const char *argv[] = {"/usr/bin/unshare", unpriv ? "-rm" : "-m", "/bin/sh", "-c", script, NULL};
        rc = tp_wait(tp_spawn_argv(tmpdir, "full", argv, tp_root()), 40000000, NULL);
        if (rc == 5)
            break;
    }
    char *out = tp_read(tmpdir, "full", "out");
    char *err = tp_read(tmpdir, "full", "err");
    if (rc == 77 || !g_file_test(keep, G_FILE_TEST_IS_DIR)) {
        fprintf(stderr, "full_disk_under_the_recorder: no mount namespace here (exit %d: %s); not run\n", rc, err);
        ck_assert_msg(geteuid() != 0, "as root the tmpfs must be mountable: %s", err);
        goto done;
    }
    ck_assert_msg(rc == launch_exit_status(LAUNCH_END_CRASHED), "exit %d: %s%s", rc, out, err);
    /* the filler's cat ends only on ENOSPC; the disk stays full to the end
     * but for the reserve the launcher gave back (df's last line: in err) */
    char *reason = manifest_get(keep, "run", "exit_reason");
    char *detail = manifest_get(keep, "run", "exit_detail");
    char *status = manifest_get(keep, "run", "exit_status");
    ck_assert_str_eq(reason, "crashed");
    ck_assert_msg(strstr(detail, "rec exit status 1") != NULL, "%s", detail);
    ck_assert_str_eq(status, "5");
    char *p = g_build_filename(keep, "logs", "rec.log", NULL);
    char *rlog = NULL;
    ck_assert(g_file_get_contents(p, &rlog, NULL, NULL));
    ck_assert_msg(strstr(rlog, "No space left on device") != NULL, "rec.log: %s", rlog);
    g_free(p);
    /* talker.log against the launcher's stdout */
    GString *want = g_string_new(NULL);
    int after_full = 0, filled = 0;
    char **lines = g_strsplit(out, "\n", -1);
    for (char **l = lines; *l; l++) {
        if (g_str_has_prefix(*l, "filler | filled"))
            filled = 1;
        if (g_str_has_prefix(*l, "talker | ")) {
            g_string_append_printf(want, "%s\n", *l + 9);
            after_full += filled;
        }
    }
    g_strfreev(lines);
    ck_assert_msg(filled && after_full > 0, "no talker line after the disk was full: %s", out);
    p = g_build_filename(keep, "logs", "talker.log", NULL);
    char *tlog = NULL;
    ck_assert(g_file_get_contents(p, &tlog, NULL, NULL));
    ck_assert_msg(want->len > 0 && strcmp(tlog, want->str) == 0, "talker.log (%zu bytes) is not what it printed (%zu)",
                  strlen(tlog), want->len);
    g_free(p);
    p = g_build_filename(keep, "space.reserve", NULL);
    ck_assert_msg(!g_file_test(p, G_FILE_TEST_EXISTS), "the reserve was left");
    g_free(p);
    g_free(tlog);
    g_string_free(want, TRUE);
    g_free(rlog);
    g_free(status);
    g_free(detail);
    g_free(reason);
done:
    g_free(err);
    g_free(out);
    g_free(script);
    g_free(u);
    g_free(l_abs);
    g_free(launcher);
    g_free(set);
    g_free(text);
    g_free(rec_abs);
    g_free(rec);
    g_free(cam_abs);
    g_free(cam);
    g_free(keep);
    g_free(mnt);
}
END_TEST

/* A log's file refusing writes (/dev/full: ENOSPC at once) holds the first
 * LAUNCH_SINK_HELD_MAX bytes in order and counts the rest; when the file
 * takes writes again (here: a regular file put in its place) the held
 * bytes land, then one line naming how many were lost there, and later
 * writes follow in order. Seeded chunk sizes. */
START_TEST(sink_holds_what_a_full_disk_refuses)
{
    GRand *r = g_rand_new_with_seed(3);
    for (int trial = 0; trial < 20; trial++) {
        launch_sink_t *s = launch_sink_open("/dev/full");
        ck_assert_ptr_nonnull(s);
        GString *all = g_string_new(NULL);
        size_t total = (size_t)g_rand_int_range(r, 1, 3 * LAUNCH_SINK_HELD_MAX);
        while (all->len < total) {
            size_t n = (size_t)g_rand_int_range(r, 1, 2000);
            char *chunk = g_malloc(n);
            for (size_t k = 0; k < n; k++)
                chunk[k] = (char)('a' + (all->len + k) % 26);
            launch_sink_write(s, chunk, n);
            g_string_append_len(all, chunk, (gssize)n);
            g_free(chunk);
        }
        size_t held = all->len < LAUNCH_SINK_HELD_MAX ? all->len : LAUNCH_SINK_HELD_MAX;
        ck_assert_uint_eq(s->held->len, held);
        ck_assert_int_eq(s->lost, (int64_t)(all->len - held));
        ck_assert_int_eq(s->err, ENOSPC);
        ck_assert_int_eq(launch_sink_flush(s), -1);
        char *path = g_build_filename(tmpdir, "sink.log", NULL);
        int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ck_assert_int_ge(fd, 0);
        ck_assert_int_ge(dup2(fd, s->fd), 0);
        close(fd);
        launch_sink_write(s, "after\n", 6);
        launch_sink_close(s);
        char *got = NULL;
        gsize len = 0;
        ck_assert(g_file_get_contents(path, &got, &len, NULL));
        ck_assert_msg(len >= held && memcmp(got, all->str, held) == 0, "trial %d: the held bytes differ", trial);
        char *note = all->len > held ? g_strdup_printf("\nhil-launch: %zu bytes of this log lost here (No space left "
                                                       "on device)\nafter\n",
                                                       all->len - held)
                                     : g_strdup("after\n");
        ck_assert_msg(strcmp(got + held, note) == 0, "trial %d: after the held bytes: '%s'", trial, got + held);
        g_free(note);
        g_free(got);
        g_free(path);
        g_string_free(all, TRUE);
    }
    g_rand_free(r);
}
END_TEST

/* ---- damaged logs fed to every log reader -------------------------------------- */

/* Event offsets of a whole log in memory. */
static GArray *event_offsets(const guint8 *b, gsize len)
{
    GArray *o = g_array_new(FALSE, FALSE, sizeof(gsize));
    gsize off = 0;
    while (off + 28 <= len) {
        guint32 cl, dl;
        memcpy(&cl, b + off + 20, 4);
        memcpy(&dl, b + off + 24, 4);
        cl = GUINT32_FROM_BE(cl);
        dl = GUINT32_FROM_BE(dl);
        g_array_append_val(o, off);
        off += 28 + cl + dl;
    }
    return o;
}

/* Every tool that reads a recorded log, on a log damaged three ways at a
 * seeded event of its middle: a data length of 0x7fffffff in the header,
 * 64 garbage bytes over the header, the file cut inside the event. Each
 * reads to the damage, names its byte offset (hil-truthdiff: that a log
 * is damaged) and exits with its documented status for a damaged log,
 * never 0 and never a signal; bounded in wall time. The log: a 4 s
 * lockstep run of the fault suite's set (every channel of a capture).
 * hil-replay checks the damage as it plays, to live participants; it is
 * not run here. Today's main: hil-rig --log segfaulted on the first and
 * read the other two as whole logs (exit 0). */
START_TEST(damaged_logs_every_reader)
{
    char *rd = g_strdup_printf("%s/good-run", tmpdir);
    char *rda = g_strdup_printf("--run-dir=%s", rd);
    char *u = tp_url(15);
    char *ua = g_strdup_printf("--lcm-url=%s", u);
    const char *args[] = {"tests/data/sets/faults.ini", "--lockstep", "--duration=4", rda, ua, "--probe=0", NULL};
    ck_assert_int_eq(tp_wait(launch("good", args), 60000000, NULL), 0);
    char *good = g_build_filename(rd, "run.lcmlog", NULL);
    guint8 *b = NULL;
    gsize len = 0;
    ck_assert(g_file_get_contents(good, (gchar **)&b, &len, NULL));
    GArray *offs = event_offsets(b, len);
    ck_assert_uint_gt(offs->len, 100);
    GRand *r = g_rand_new_with_seed(11);
    const char *kinds[] = {"length", "garbage", "cut"};
    for (int kind = 0; kind < 3; kind++) {
        guint ev = (guint)g_rand_int_range(r, (gint32)offs->len / 4, (gint32)(3 * offs->len / 4));
        gsize at = g_array_index(offs, gsize, ev);
        guint8 *d = g_memdup2(b, len);
        gsize dlen = len;
        if (kind == 0) {
            guint32 big = GUINT32_TO_BE(0x7fffffffu);
            memcpy(d + at + 24, &big, 4);
        } else if (kind == 1) {
            for (int k = 0; k < 64; k++)
                d[at + 3 + k] = (guint8)g_rand_int(r);
        } else {
            dlen = at + 28 + (gsize)g_rand_int_range(r, 0, 8);
        }
        char *bad = g_strdup_printf("%s/bad-%s.lcmlog", tmpdir, kinds[kind]);
        ck_assert(g_file_set_contents(bad, (const gchar *)d, (gssize)dlen, NULL));
        g_free(d);
        char *logarg = g_strdup_printf("--log=%s", bad);
        struct {
            const char *bin; /* in the build's bin, or a tools/ script */
            const char *args[6];
            int want;
            int names_offset;
        } readers[] = {
            /* the Python readers (tools/hil_lcmlog.py): no hashes of a log read short */
            {"tools/channel-hashes.sh", {"--log", bad, NULL}, 3, 1},
            {"tools/channel-hashes.sh", {"--compare", good, bad, NULL}, 3, 1},
            /* refused before a tick is played: no participant needed */
            {"hil-replay", {bad, "--participants=hil-nobody", "--timeout=5", ua, NULL}, 2, 1},
            {"hil-report", {bad, NULL}, 3, 1},
            {"hil-estimate", {bad, NULL}, 2, 1},
            {"hil-truthdiff", {bad, good, NULL}, 3, 0},
            {"hil-chainnoise", {bad, NULL}, 3, 1},
            {"hil-rig",
             {logarg, "--config=config/rig/rig.ini", "--robot=config/rig/kr16.ini", "--frames=config/frames.ini", NULL},
             3,
             1},
        };
        enum { NR = sizeof readers / sizeof readers[0] };
        /* the scripts read the types of this build (plain or sanitizer) */
        char *rb = tp_bin("hil-report"), *bd = g_path_get_dirname(rb), *bb = g_path_get_dirname(bd);
        char *py = g_build_filename(bb, "gen", "python", NULL);
        char *pya = g_canonicalize_filename(py, NULL);
        g_setenv("HIL_HASHES_PY", pya, TRUE);
        g_free(pya);
        g_free(py);
        g_free(bb);
        g_free(bd);
        g_free(rb);
        pid_t pid[NR];
        char *tag[NR];
        for (int i = 0; i < NR; i++) {
            tag[i] = g_strdup_printf("r%d-%s", i, kinds[kind]);
            int script = g_str_has_prefix(readers[i].bin, "tools/");
            char *path = script ? g_build_filename(tp_root(), readers[i].bin, NULL) : tp_bin(readers[i].bin);
            char *abs = g_canonicalize_filename(path, NULL);
            const char *argv[8] = {abs};
            int argc = 1;
            for (int k = 0; readers[i].args[k]; k++)
                argv[argc++] = readers[i].args[k];
            argv[argc] = NULL;
            pid[i] = tp_spawn_argv(tmpdir, tag[i], argv, tp_root());
            g_free(abs);
            g_free(path);
        }
        char *where = g_strdup_printf("damaged at byte %" G_GSIZE_FORMAT, at);
        for (int i = 0; i < NR; i++) {
            int rc = tp_wait(pid[i], 60000000, NULL);
            char *o = tp_read(tmpdir, tag[i], "out");
            char *e = tp_read(tmpdir, tag[i], "err");
            char *both = g_strconcat(o, e, NULL);
            ck_assert_msg(rc == readers[i].want, "%s on a log with a damaged %s at byte %zu: exit %d, want %d: %s",
                          readers[i].bin, kinds[kind], at, rc, readers[i].want, both);
            ck_assert_msg(readers[i].names_offset ? strstr(both, where) != NULL : strstr(both, "damaged") != NULL,
                          "%s (%s): the damage at byte %zu not named: %s", readers[i].bin, kinds[kind], at, both);
            g_free(both);
            g_free(e);
            g_free(o);
            g_free(tag[i]);
        }
        g_free(where);
        g_free(logarg);
        g_free(bad);
    }
    g_rand_free(r);
    g_array_free(offs, TRUE);
    g_free(b);
    g_free(good);
    g_free(ua);
    g_free(u);
    g_free(rda);
    g_free(rd);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("faults");
    TCase *url = tcase_create("one_url");
    tcase_add_checked_fixture(url, setup, teardown);
    tcase_set_timeout(url, 120);
    tcase_add_test(url, claim_names_follow_the_port);
    tcase_add_test(url, two_sets_started_together_one_runs);
    tcase_add_test(url, claim_released_by_kill_9);
    suite_add_tcase(s, url);
    TCase *size = tcase_create("set_size");
    tcase_add_checked_fixture(size, setup, teardown);
    tcase_set_timeout(size, 120);
    tcase_add_test(size, set_size_limit_from_descriptors);
    tcase_add_test(size, set_size_limit_from_tasks);
    suite_add_tcase(s, size);
    TCase *disk = tcase_create("full_disk");
    tcase_add_checked_fixture(disk, setup, teardown);
    tcase_set_timeout(disk, 120);
    tcase_add_test(disk, sink_holds_what_a_full_disk_refuses);
    tcase_add_test(disk, full_disk_under_the_recorder);
    suite_add_tcase(s, disk);
    TCase *logs = tcase_create("damaged_logs");
    tcase_add_checked_fixture(logs, setup, teardown);
    tcase_set_timeout(logs, 180);
    tcase_add_test(logs, damaged_logs_every_reader);
    suite_add_tcase(s, logs);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
