/* The fault suite's process faults (issue 20 item 6, docs/OPERATIONS.md
 * "Faults"): every process of the capture rig (tests/data/sets/faults.ini:
 * capture.ini with the test camera) SIGKILLed in the middle of a lockstep
 * and of a real-time run, SIGSTOPped in the middle of a real-time run, and
 * SIGSTOPped for 5 s one after the other in one lockstep run. Each run asserts its
 * outcome: the named exit status and the process named in the manifest
 * and by hil-report (which claims no capture), the end within a bound of
 * the fault, the log whole up to the fault (no damage, no sequence gap on
 * PLANT_TRUTH), the controller stopped first (the set's safe_first), no
 * process left. A lockstep run waits for a stopped process, however long
 * below the clock's 30 s ack timeout, and captures identically (PLANT_TRUTH
 * message for message against an undisturbed run).
 * Runs go four at a time, each on a port of its own; every run is bounded
 * in wall time. */
#include "tests/testproc.h"

#include <errno.h>
#include <sys/stat.h>

#include "common/hil_log.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"
#include "launch/launch.h"
#include "tests/testscale.h"

#define N_PROCS 7
static const char *const kProcs[N_PROCS] = {"hil-record", "hil-plant",   "hil-joints",    "hil-gyro",
                                            "hil-rig",    "hil-fakecam", "hil-controller"};

static char *tmpdir;

static void setup(void) { tmpdir = tp_dir_new("hil-test-faultrun"); }

static void teardown(void)
{
    char *cmd = g_strdup_printf("rm -rf '%s'", tmpdir);
    ck_assert_int_eq(system(cmd), 0);
    g_free(cmd);
    g_free(tmpdir);
}

/* One run and its fault. */
typedef struct frun {
    const char *mode; /* "lockstep" or "realtime" */
    const char *proc; /* the process faulted; NULL: none (a reference run) */
    int sig;          /* SIGKILL or SIGSTOP */
    double stop_s;    /* SIGSTOP: how long */
    int port;         /* tp_url() offset */
    char tag[64], *rd;
    pid_t pid, target;
    int64_t t_up, t_fault, t_cont, t_end; /* monotonic us; 0: not yet */
    int64_t wall_fault;                   /* g_get_real_time() at the fault */
    int rc;
    lcm_t *lcm;       /* the run's URL: HEARTBEATs */
    unsigned beating; /* bit k: a HEARTBEAT from kProcs[k] was heard */
} frun_t;

static void on_heartbeat(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    frun_t *r = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    for (int k = 0; k < N_PROCS; k++)
        if (hb.name && strcmp(hb.name, kProcs[k]) == 0)
            r->beating |= 1u << k;
    hil_heartbeat_t_decode_cleanup(&hb);
}

/* Every process of the run has sent a heartbeat (is past its start: a
 * process stopped before its first one is the launcher's ready_timeout's,
 * another fault). */
static int all_beating(frun_t *r)
{
    while (lcm_handle_timeout(r->lcm, 0) > 0)
        ;
    return r->beating == (1u << N_PROCS) - 1;
}

static char *out_of(const frun_t *r) { return tp_read(tmpdir, r->tag, "out"); }

/* The pid the launcher gave name, 0 if not started yet. */
static pid_t started_pid(const char *out, const char *name)
{
    char *key = g_strdup_printf("hil-launch: %s: started (pid ", name);
    const char *p = strstr(out, key);
    pid_t pid = p ? (pid_t)atoi(p + strlen(key)) : 0;
    g_free(key);
    return pid;
}

static void start(frun_t *r, const char *const *extra)
{
    char *launcher = tp_bin("hil-launch");
    char *abs = g_canonicalize_filename(launcher, NULL);
    r->rd = g_strdup_printf("%s/%s-run", tmpdir, r->tag);
    char *rda = g_strdup_printf("--run-dir=%s", r->rd);
    char *u = tp_url(r->port);
    char *ua = g_strdup_printf("--lcm-url=%s", u);
    char *mode = g_strdup_printf("--%s", r->mode);
    const char *argv[16] = {abs,           "tests/data/sets/faults.ini", mode, rda, ua, "--probe=0", "--until=done",
                            "--timeout=60"};
    int argc = 8;
    for (int k = 0; extra && extra[k] && argc < 15; k++)
        argv[argc++] = extra[k];
    argv[argc] = NULL;
    r->lcm = lcm_create(u);
    ck_assert_ptr_nonnull(r->lcm);
    lcm_subscribe(r->lcm, "HEARTBEAT", on_heartbeat, r);
    r->pid = tp_spawn_argv(tmpdir, r->tag, argv, tp_root());
    r->rc = -1;
    g_free(mode);
    g_free(ua);
    g_free(u);
    g_free(rda);
    g_free(abs);
    g_free(launcher);
}

/* Run the n runs at once: each faulted at_s after its set is up (the
 * log growing), a SIGSTOP resumed after stop_s; all reaped. */
static void run_all(frun_t *r, int n, double at_s)
{
    for (int i = 0; i < n; i++)
        start(&r[i], NULL);
    int left = n;
    int64_t deadline = tp_mono_us() + 90000000;
    while (left > 0 && tp_mono_us() < deadline) {
        int64_t now = tp_mono_us();
        for (int i = 0; i < n; i++) {
            if (r[i].rc >= 0)
                continue;
            if (!r[i].t_up) {
                /* up: every process started and the log growing (the
                 * clock under way, in lockstep) */
                char *o = out_of(&r[i]);
                char *log = g_build_filename(r[i].rd, "run.lcmlog", NULL);
                struct stat sb;
                int flowing = stat(log, &sb) == 0 && sb.st_size >= 100000;
                if (flowing && started_pid(o, "hil-controller") && all_beating(&r[i])) {
                    r[i].target = r[i].proc ? started_pid(o, r[i].proc) : 0;
                    r[i].t_up = now;
                }
                g_free(log);
                g_free(o);
            } else if (r[i].proc && !r[i].t_fault && now - r[i].t_up >= (int64_t)(at_s * 1e6)) {
                ck_assert_int_gt(r[i].target, 1);
                r[i].wall_fault = g_get_real_time();
                ck_assert_int_eq(kill(r[i].target, r[i].sig), 0);
                r[i].t_fault = now;
            } else if (r[i].sig == SIGSTOP && r[i].t_fault && !r[i].t_cont &&
                       now - r[i].t_fault >= (int64_t)(r[i].stop_s * 1e6)) {
                kill(r[i].target, SIGCONT); /* gone already if the launcher killed it */
                r[i].t_cont = now;
            }
            int st;
            if (waitpid(r[i].pid, &st, WNOHANG) == r[i].pid) {
                r[i].rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
                r[i].t_end = tp_mono_us();
                left--;
            }
        }
        usleep(5000);
    }
    for (int i = 0; i < n; i++) {
        if (r[i].rc < 0) {
            r[i].rc = tp_wait(r[i].pid, 1000, NULL);
            r[i].t_end = tp_mono_us();
        }
        lcm_destroy(r[i].lcm);
        r[i].lcm = NULL;
    }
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

/* No process of any group the run had is left (pids from its manifest). */
static void assert_no_orphans(const frun_t *r)
{
    char *m = g_build_filename(r->rd, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    ck_assert_msg(g_key_file_load_from_file(kf, m, G_KEY_FILE_NONE, NULL), "%s: no manifest", r->tag);
    int checked = 0;
    for (int k = 0; k < N_PROCS; k++) {
        char *g = g_strconcat("process ", kProcs[k], NULL);
        char *pids = g_key_file_get_string(kf, g, "pids", NULL);
        char **p = g_strsplit(pids ? pids : "", ";", -1);
        for (int j = 0; p[j]; j++) {
            int pid = atoi(p[j]);
            if (pid <= 1)
                continue;
            int64_t end = tp_mono_us() + 2000000;
            while (kill(-pid, 0) == 0 && tp_mono_us() < end)
                usleep(10000);
            ck_assert_msg(kill(-pid, 0) != 0 && errno == ESRCH, "%s: %s's group %d still has a process", r->tag,
                          kProcs[k], pid);
            checked++;
        }
        g_strfreev(p);
        g_free(pids);
        g_free(g);
    }
    ck_assert_int_ge(checked, N_PROCS);
    g_key_file_free(kf);
    g_free(m);
}

/* What the log holds: PLANT_TRUTH decoded in order, its sequence gaps,
 * damaged stretches and whether the only damage is a cut last event. */
typedef struct logsum {
    GArray *truth; /* hil_plant_truth_t */
    long gaps, damaged, events;
    int tail_only;
    int64_t last_ts;
} logsum_t;

static void read_log(const char *rd, logsum_t *s)
{
    memset(s, 0, sizeof *s);
    s->truth = g_array_new(FALSE, FALSE, sizeof(hil_plant_truth_t));
    s->tail_only = 1;
    char *path = g_build_filename(rd, "run.lcmlog", NULL);
    GError *err = NULL;
    hil_log_t *log = hil_log_open(path, &err);
    ck_assert_msg(log != NULL, "%s: %s", path, err ? err->message : "?");
    hil_log_event_t ev;
    int rc;
    while ((rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (rc == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            s->damaged++;
            s->tail_only &= d->offset + d->length == hil_log_size(log);
            continue;
        }
        s->events++;
        s->last_ts = ev.timestamp;
        if (strcmp(ev.channel, "PLANT_TRUTH") != 0)
            continue;
        hil_plant_truth_t t;
        ck_assert_int_gt(hil_plant_truth_t_decode(ev.data, 0, ev.datalen, &t), 0);
        if (s->truth->len && t.seq != g_array_index(s->truth, hil_plant_truth_t, s->truth->len - 1).seq + 1)
            s->gaps++;
        g_array_append_val(s->truth, t);
    }
    hil_log_close(log);
    g_free(path);
}

/* The outcome every faulted run shares; want_rc and want_detail ("killed by
 * SIGKILL", "fell silent") for r->proc, ended within max_s of the fault. */
static void assert_fault_outcome(const frun_t *r, int want_rc, const char *want_reason, const char *want_detail,
                                 double max_s)
{
    char *out = out_of(r);
    ck_assert_msg(r->t_fault > 0, "%s: the fault was never applied: %s", r->tag, out);
    ck_assert_msg(r->rc == want_rc, "%s: exit %d, want %d: %s", r->tag, r->rc, want_rc, out);
    double after = (double)(r->t_end - r->t_fault) * 1e-6;
    ck_assert_msg(after <= max_s, "%s: ended %.2f s after the fault (bound %.1f s)", r->tag, after, max_s);
    char *reason = manifest_get(r->rd, "run", "exit_reason");
    char *detail = manifest_get(r->rd, "run", "exit_detail");
    char *want = g_strdup_printf("%s %s", r->proc, want_detail);
    ck_assert_msg(strcmp(reason, want_reason) == 0 && strstr(detail, want), "%s: manifest says %s: %s", r->tag, reason,
                  detail);
    /* the safe state first. Real time: the controller (or, when it is the
     * one faulted, the rig) is stopped before the plant's side. Lockstep:
     * the clock's STOP freezes simulated time, then each ends on it. */
    const char *first = strcmp(r->proc, "hil-controller") == 0 ? "hil-rig" : "hil-controller";
    char *k_first = g_strdup_printf("hil-launch: %s: stopped", first);
    if (strcmp(r->mode, "realtime") == 0) {
        const char *p_first = strstr(out, k_first);
        const char *p_gyro = strcmp(r->proc, "hil-gyro") ? strstr(out, "hil-launch: hil-gyro: stopped") : NULL;
        ck_assert_msg(p_first && (!p_gyro || p_first < p_gyro), "%s: %s not stopped first: %s", r->tag, first, out);
    } else {
        ck_assert_msg(strstr(out, "hil-clock | hil-clock: interrupted at step") && strstr(out, "): STOP"),
                      "%s: no STOP from the clock: %s", r->tag, out);
    }
    assert_no_orphans(r);
    /* the log whole up to the fault */
    logsum_t s;
    read_log(r->rd, &s);
    int rec = strcmp(r->proc, "hil-record") == 0;
    ck_assert_msg(s.damaged == 0 || (rec && s.damaged == 1 && s.tail_only), "%s: %ld damaged stretches", r->tag,
                  s.damaged);
    /* a stopped recorder's log has the hole of its stop: the run is named
     * silent for it, not claimed whole */
    ck_assert_msg(s.truth->len >= 10 && (s.gaps == 0 || (rec && r->sig == SIGSTOP)), "%s: %u PLANT_TRUTH, %ld gaps",
                  r->tag, s.truth->len, s.gaps);
    if (!rec && strcmp(r->mode, "realtime") == 0)
        ck_assert_msg(s.last_ts >= r->wall_fault, "%s: the log ends %.3f s before the fault", r->tag,
                      (double)(r->wall_fault - s.last_ts) * 1e-6);
    g_array_free(s.truth, TRUE);
    g_free(k_first);
    g_free(want);
    g_free(detail);
    g_free(reason);
    g_free(out);
}

/* hil-report claims nothing that did not happen: each run named as ended
 * on a fault, with its process, and no capture (the n reports at once). */
static void assert_reports_name_them(const frun_t *r, int n)
{
    pid_t pid[N_PROCS];
    char *tag[N_PROCS];
    for (int i = 0; i < n; i++) {
        tag[i] = g_strdup_printf("%s-report", r[i].tag);
        const char *args[] = {r[i].rd, NULL};
        pid[i] = tp_spawn(tmpdir, tag[i], "hil-report", args);
    }
    for (int i = 0; i < n; i++) {
        int rc = tp_wait(pid[i], 60000000, NULL);
        char *out = tp_read(tmpdir, tag[i], "out");
        ck_assert_msg(rc == 0, "%s: hil-report exit %d", r[i].tag, rc);
        ck_assert_msg(strstr(out, "run: ended ON A FAULT") && strstr(out, r[i].proc) && strstr(out, "captured: no"),
                      "%s: hil-report says: %s", r[i].tag, out);
        g_free(out);
        g_free(tag[i]);
    }
}

/* Under the sanitizers the runs are there for memory errors in the paths
 * they take, which two processes' faults reach as well as seven's; the
 * bounds in wall time doubled for the slower build. */
static int n_faulted(void) { return T_SANITIZED ? 2 : N_PROCS; }
static double slow(double s) { return T_SANITIZED ? 2 * s : s; }

/* SIGKILL of each process, in lockstep and in real time: exit 5 naming it
 * within 5 s of the kill (measured: 0.4-0.5 s in lockstep, 1.4 s in real time
 * with its 1 s drain; the rest is the margin of a loaded machine). */
static void kill_each(const char *mode, int port0)
{
    frun_t r[N_PROCS];
    int n = n_faulted();
    for (int b = 0; b < n; b += 4) {
        int m = n - b < 4 ? n - b : 4;
        for (int i = 0; i < m; i++) {
            r[b + i] = (frun_t){.mode = mode, .proc = kProcs[b + i], .sig = SIGKILL, .port = port0 + i};
            g_snprintf(r[b + i].tag, sizeof r[b + i].tag, "%s-kill-%s", mode, kProcs[b + i]);
        }
        run_all(r + b, m, 0.5);
    }
    for (int i = 0; i < n; i++)
        assert_fault_outcome(&r[i], launch_exit_status(LAUNCH_END_CRASHED), "crashed", "killed by SIGKILL", slow(5.0));
    assert_reports_name_them(r, n);
    for (int i = 0; i < n; i++)
        g_free(r[i].rd);
}

START_TEST(sigkill_each_process_lockstep) { kill_each("lockstep", 0); }
END_TEST

START_TEST(sigkill_each_process_realtime) { kill_each("realtime", 4); }
END_TEST

/* SIGSTOP of each process in real time, 5 s: its heartbeats stop, the
 * launcher names it silent after the set's 3 s (exit 6) and stops the set.
 * The outcome is decided at 3 s of silence; the 2 s beyond are the margin
 * for a launcher that was itself starved on a loaded machine (it counts
 * silence from when it runs again: test_launch launcher_stall_is_not_silence;
 * a 3.5 s stop under a load of 36 once let the run go on and capture).
 * The recorder too: its heartbeats are watched (silence = 3 in the sets;
 * with 0, a 5 s stop left a 4.7 s hole in a log of a run that "captured"). */
START_TEST(sigstop_each_process_realtime)
{
    frun_t r[N_PROCS];
    int n = 0;
    for (int k = 0; k < n_faulted(); k++) {
        r[n] = (frun_t){.mode = "realtime", .proc = kProcs[k], .sig = SIGSTOP, .stop_s = 5.0, .port = 8 + n % 4};
        g_snprintf(r[n].tag, sizeof r[n].tag, "realtime-stop-%s", kProcs[k]);
        n++;
    }
    for (int b = 0; b < n; b += 4)
        run_all(r + b, n - b < 4 ? n - b : 4, 0.5);
    for (int i = 0; i < n; i++) {
        assert_fault_outcome(&r[i], launch_exit_status(LAUNCH_END_SILENT), "silent", "fell silent", slow(11.0));
        g_free(r[i].rd);
    }
}
END_TEST

/* The truth both runs share, message for message: time, sequence and the
 * state of carrier, arm and target (not the identity fields a message may
 * carry). */
static int truth_equal(const hil_plant_truth_t *a, const hil_plant_truth_t *b)
{
    return a->utime == b->utime && a->seq == b->seq && !memcmp(a->r0_I, b->r0_I, sizeof a->r0_I) &&
           !memcmp(a->q_IB, b->q_IB, sizeof a->q_IB) && !memcmp(a->theta, b->theta, sizeof a->theta) &&
           !memcmp(a->theta_dot, b->theta_dot, sizeof a->theta_dot) && !memcmp(a->pe_I, b->pe_I, sizeof a->pe_I) &&
           !memcmp(a->rt_I, b->rt_I, sizeof a->rt_I) && !memcmp(a->q_IT, b->q_IT, sizeof a->q_IT);
}

/* Lockstep: each of the seven processes SIGSTOPped for 5 s in turn, in
 * one run: the clock waits for the stopped participant (its ack timeout is
 * 30 s; the launcher counts a lockstep process's silence in simulated
 * time, which stands still), and the run
 * captures exactly as an undisturbed one run beside it: the same verdict
 * at the same simulated time, PLANT_TRUTH identical message for message
 * up to it, no gap, no damage, no process left. */
#define LOCKSTEP_STOP_US 5000000 /* the fault suite's 5 s stop (issue: shared bus, item 6) */
START_TEST(sigstop_each_in_turn_lockstep_captures_identically)
{
    frun_t r[2] = {{.mode = "lockstep", .port = 11}, {.mode = "lockstep", .port = 12}};
    g_snprintf(r[0].tag, sizeof r[0].tag, "lockstep-reference");
    g_snprintf(r[1].tag, sizeof r[1].tag, "lockstep-stop-each");
    start(&r[0], NULL);
    start(&r[1], NULL);
    int64_t deadline = tp_mono_us() + 60000000;
    pid_t pids[N_PROCS] = {0};
    for (;;) {
        char *o = out_of(&r[1]);
        char *log = g_build_filename(r[1].rd, "run.lcmlog", NULL);
        struct stat sb;
        int up = stat(log, &sb) == 0 && sb.st_size >= 100000 && started_pid(o, "hil-controller") && all_beating(&r[1]);
        for (int k = 0; up && k < N_PROCS; k++)
            pids[k] = started_pid(o, kProcs[k]);
        g_free(log);
        g_free(o);
        if (up)
            break;
        ck_assert_msg(tp_mono_us() < deadline && waitpid(r[1].pid, NULL, WNOHANG) == 0, "the run never got going");
        usleep(10000);
    }
    r[1].t_fault = tp_mono_us();
    for (int k = 0; k < N_PROCS; k++) {
        ck_assert_int_gt(pids[k], 1);
        ck_assert_int_eq(kill(pids[k], SIGSTOP), 0);
        usleep(LOCKSTEP_STOP_US);
        ck_assert_int_eq(kill(pids[k], SIGCONT), 0);
        usleep(100000);
    }
    for (int i = 0; i < 2; i++) {
        r[i].rc = tp_wait(r[i].pid, 90000000, NULL);
        lcm_destroy(r[i].lcm);
    }
    logsum_t s[2];
    for (int i = 0; i < 2; i++) {
        char *out = out_of(&r[i]);
        ck_assert_msg(r[i].rc == 0, "%s: exit %d: %s", r[i].tag, r[i].rc, out);
        g_free(out);
        assert_no_orphans(&r[i]);
        read_log(r[i].rd, &s[i]);
        ck_assert_msg(s[i].damaged == 0 && s[i].gaps == 0, "%s: %ld damaged, %ld gaps", r[i].tag, s[i].damaged,
                      s[i].gaps);
    }
    char *d0 = manifest_get(r[0].rd, "run", "exit_detail");
    char *d1 = manifest_get(r[1].rd, "run", "exit_detail");
    ck_assert_msg(strstr(d0, "CAPTURED") && strcmp(d0, d1) == 0, "reference: %s; stopped: %s", d0, d1);
    guint n = MIN(s[0].truth->len, s[1].truth->len);
    ck_assert_uint_gt(n, 1000);
    const hil_plant_truth_t *last = &g_array_index(s[0].truth, hil_plant_truth_t, n - 1);
    const char *at = strstr(d0, "t=");
    ck_assert(at);
    ck_assert_msg((double)last->utime * 1e-6 >= g_ascii_strtod(at + 2, NULL),
                  "the common truth ends before the verdict");
    for (guint k = 0; k < n; k++)
        ck_assert_msg(truth_equal(&g_array_index(s[0].truth, hil_plant_truth_t, k),
                                  &g_array_index(s[1].truth, hil_plant_truth_t, k)),
                      "PLANT_TRUTH %u differs between the undisturbed and the stopped run", k);
    for (int i = 0; i < 2; i++) {
        g_array_free(s[i].truth, TRUE);
        g_free(r[i].rd);
    }
    g_free(d1);
    g_free(d0);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("faultrun");
    TCase *k = tcase_create("sigkill");
    tcase_add_checked_fixture(k, setup, teardown);
    tcase_set_timeout(k, 240);
    tcase_add_test(k, sigkill_each_process_lockstep);
    tcase_add_test(k, sigkill_each_process_realtime);
    suite_add_tcase(s, k);
    TCase *st = tcase_create("sigstop");
    tcase_add_checked_fixture(st, setup, teardown);
    tcase_set_timeout(st, 240);
    tcase_add_test(st, sigstop_each_process_realtime);
    if (!T_SANITIZED) /* a whole lockstep capture twice: its paths are the sigkill runs' */
        tcase_add_test(st, sigstop_each_in_turn_lockstep_captures_identically);
    suite_add_tcase(s, st);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
