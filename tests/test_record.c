/* Logs written and read robustly (issue 7): the recorder's write-and-verify
 * writer (tools/recorder.h) against the robust reader (common/hil_log.h),
 * over seeded random events; a full disk (RLIMIT_FSIZE at a random size,
 * and /dev/full) is known at the first failed event and the file keeps
 * exactly the whole events reported; damaged logs (the repro's datalen
 * 0x7fffffff, random bytes, cuts) are read without a crash, with the
 * damage located; and hil-record itself on a full disk stops the run
 * (defect 9): real time exits 1 with an ERROR heartbeat, lockstep makes
 * the master abort naming it. */
#include <check.h>
#include <errno.h>
#include <glib.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/hil_log.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "tests/testproc.h"
#include "tools/recorder.h"

static char *tmpdir;

static void setup(void) { tmpdir = tp_dir_new("test_record"); }

static void teardown(void) { tp_dir_remove(tmpdir); }

static uint64_t tr_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ULL;
}

typedef struct rev {
    int64_t t;
    char ch[16];
    uint8_t data[300];
    uint32_t len;
} rev_t;

static void random_event(uint64_t *rng, rev_t *e)
{
    e->t = (int64_t)(tr_next(rng) >> 1);
    int cl = 1 + (int)(tr_next(rng) % 12);
    for (int i = 0; i < cl; i++)
        e->ch[i] = (char)('A' + tr_next(rng) % 26);
    e->ch[cl] = 0;
    e->len = (uint32_t)(tr_next(rng) % sizeof e->data);
    for (uint32_t i = 0; i < e->len; i++)
        e->data[i] = (uint8_t)tr_next(rng);
}

static void assert_same(const hil_log_event_t *ev, const rev_t *e, int64_t num)
{
    ck_assert_int_eq(ev->eventnum, num);
    ck_assert_int_eq(ev->timestamp, e->t);
    ck_assert_str_eq(ev->channel, e->ch);
    ck_assert_int_eq(ev->datalen, (int32_t)e->len);
    ck_assert(memcmp(ev->data, e->data, e->len) == 0);
}

START_TEST(write_read_roundtrip)
{
    char *path = g_build_filename(tmpdir, "rt.lcmlog", NULL);
    for (uint64_t seed = 1; seed <= 40; seed++) {
        uint64_t rng = seed * 104729;
        int n = (int)(tr_next(&rng) % 200);
        rev_t *evs = g_new(rev_t, n > 0 ? n : 1);
        GError *err = NULL;
        rec_log_t *w = rec_log_open(path, &err);
        ck_assert_ptr_nonnull(w);
        int64_t bytes = 0;
        for (int i = 0; i < n; i++) {
            random_event(&rng, &evs[i]);
            ck_assert_int_eq(rec_log_write(w, evs[i].t, evs[i].ch, evs[i].data, evs[i].len), 0);
            bytes += HIL_LOG_HEADER_SIZE + (int64_t)strlen(evs[i].ch) + evs[i].len;
        }
        ck_assert_int_eq(rec_log_events(w), n);
        ck_assert_int_eq(rec_log_bytes(w), bytes);
        ck_assert_int_eq(rec_log_close(w, &err), 0);
        hil_log_t *log = hil_log_open(path, &err);
        ck_assert_ptr_nonnull(log);
        ck_assert_int_eq(hil_log_size(log), bytes);
        hil_log_event_t ev;
        for (int i = 0; i < n; i++) {
            ck_assert_int_eq(hil_log_next(log, &ev), HIL_LOG_EVENT);
            assert_same(&ev, &evs[i], i);
        }
        ck_assert_int_eq(hil_log_next(log, &ev), HIL_LOG_END);
        ck_assert_int_eq(hil_log_damaged_count(log), 0);
        hil_log_close(log);
        g_free(evs);
    }
    g_free(path);
}
END_TEST

/* A disk that fills at a random size: the writer fails at the first event
 * that does not fit, later writes fail too, and the file holds exactly the
 * events reported, readable without damage. (In a child: RLIMIT_FSIZE is
 * per process.) */
START_TEST(full_disk_at_random_size)
{
    char *path = g_build_filename(tmpdir, "full.lcmlog", NULL);
    for (uint64_t seed = 1; seed <= 25; seed++) {
        uint64_t rng = seed * 7777;
        rlim_t limit = 1 + tr_next(&rng) % 20000;
        int fds[2];
        ck_assert_int_eq(pipe(fds), 0);
        pid_t pid = fork();
        ck_assert_int_ge(pid, 0);
        if (pid == 0) {
            signal(SIGXFSZ, SIG_IGN);
            struct rlimit rl = {limit, limit};
            setrlimit(RLIMIT_FSIZE, &rl);
            rec_log_t *w = rec_log_open(path, NULL);
            int64_t res[3] = {-1, 0, 0};
            if (w) {
                uint64_t r2 = seed;
                rev_t e;
                int rc = 0;
                for (int i = 0; i < 1000 && rc == 0; i++) {
                    random_event(&r2, &e);
                    rc = rec_log_write(w, e.t, e.ch, e.data, e.len);
                }
                res[0] = rc;
                res[1] = rec_log_events(w);
                random_event(&r2, &e);
                res[2] = rec_log_write(w, e.t, e.ch, e.data, e.len); /* after a failure */
                rec_log_close(w, NULL);
            }
            ssize_t wr = write(fds[1], res, sizeof res);
            _exit(wr == (ssize_t)sizeof res ? 0 : 3);
        }
        close(fds[1]);
        int64_t res[3];
        ck_assert_int_eq(read(fds[0], res, sizeof res), (ssize_t)sizeof res);
        close(fds[0]);
        int st;
        waitpid(pid, &st, 0);
        ck_assert(WIFEXITED(st) && WEXITSTATUS(st) == 0);
        ck_assert_int_eq(res[0], -EFBIG);
        ck_assert_int_eq(res[2], -EFBIG);
        /* the file: exactly the reported events, the same as written */
        GError *err = NULL;
        hil_log_t *log = hil_log_open(path, &err);
        ck_assert_ptr_nonnull(log);
        ck_assert_int_le(hil_log_size(log), (int64_t)limit);
        uint64_t r2 = seed;
        hil_log_event_t ev;
        for (int64_t i = 0; i < res[1]; i++) {
            rev_t e;
            random_event(&r2, &e);
            ck_assert_int_eq(hil_log_next(log, &ev), HIL_LOG_EVENT);
            assert_same(&ev, &e, i);
        }
        ck_assert_int_eq(hil_log_next(log, &ev), HIL_LOG_END);
        ck_assert_int_eq(hil_log_damaged_count(log), 0);
        hil_log_close(log);
    }
    g_free(path);
}
END_TEST

START_TEST(dev_full_fails_at_once)
{
    GError *err = NULL;
    rec_log_t *w = rec_log_open("/dev/full", &err);
    ck_assert_ptr_nonnull(w);
    uint8_t d[10] = {0};
    ck_assert_int_eq(rec_log_write(w, 1, "X", d, sizeof d), -ENOSPC);
    ck_assert_int_eq(rec_log_events(w), 0);
    ck_assert_ptr_nonnull(strstr(rec_log_error(w), "No space left"));
    ck_assert_int_eq(rec_log_close(w, &err), -1);
    ck_assert_ptr_nonnull(err);
    g_error_free(err);
}
END_TEST

/* A log built in memory from random events, for the damage tests. */
static GByteArray *build_log(uint64_t *rng, int n, GArray *offsets)
{
    GByteArray *b = g_byte_array_new();
    for (int i = 0; i < n; i++) {
        rev_t e;
        random_event(rng, &e);
        uint8_t h[HIL_LOG_HEADER_SIZE];
        uint64_t f[5] = {HIL_LOG_MAGIC, (uint64_t)i, (uint64_t)e.t, strlen(e.ch), e.len};
        int w[5] = {4, 8, 8, 4, 4}, p = 0;
        for (int k = 0; k < 5; k++)
            for (int j = 0; j < w[k]; j++)
                h[p++] = (uint8_t)(f[k] >> (8 * (w[k] - 1 - j)));
        int64_t off = b->len;
        g_array_append_val(offsets, off);
        g_byte_array_append(b, h, sizeof h);
        g_byte_array_append(b, (const guint8 *)e.ch, (guint)strlen(e.ch));
        g_byte_array_append(b, e.data, e.len);
    }
    return b;
}

/* report_segv.py: one header mid-file says datalen 0x7fffffff. LCM's reader
 * allocated that and crashed; this one reports the damage at that header
 * and reads every event after it. */
START_TEST(huge_datalen_located)
{
    for (uint64_t seed = 1; seed <= 50; seed++) {
        uint64_t rng = seed;
        GArray *offs = g_array_new(FALSE, FALSE, sizeof(int64_t));
        int n = 3 + (int)(tr_next(&rng) % 50);
        GByteArray *b = build_log(&rng, n, offs);
        int bad = (int)(tr_next(&rng) % (uint64_t)n);
        int64_t at = g_array_index(offs, int64_t, bad);
        b->data[at + 24] = 0x7f;
        b->data[at + 25] = b->data[at + 26] = b->data[at + 27] = 0xff;
        hil_log_t *log = hil_log_open_mem(b->data, b->len);
        hil_log_event_t ev;
        int got = 0, damaged = 0, rc;
        while ((rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
            if (rc == HIL_LOG_DAMAGED) {
                damaged++;
                ck_assert_int_eq(hil_log_damage(log)->offset, at);
                ck_assert_str_eq(hil_log_damage(log)->reason, "data beyond end of file");
                /* resynchronised at the next whole event (or a look-alike inside the damaged one) */
                ck_assert_int_le(hil_log_damage(log)->offset + hil_log_damage(log)->length,
                                 bad + 1 < n ? g_array_index(offs, int64_t, bad + 1) : (int64_t)b->len);
            } else {
                got++;
            }
        }
        ck_assert_int_eq(damaged, 1);
        ck_assert_int_ge(got, n - 1);
        hil_log_close(log);
        g_byte_array_free(b, TRUE);
        g_array_free(offs, TRUE);
    }
}
END_TEST

/* Random damage (byte changes, cuts, random files): never a crash, every
 * event returned lies inside the file, damaged stretches and events tile
 * the file exactly. */
START_TEST(random_damage_tiles_file)
{
    for (uint64_t seed = 1; seed <= 300; seed++) {
        uint64_t rng = seed * 31;
        GArray *offs = g_array_new(FALSE, FALSE, sizeof(int64_t));
        GByteArray *b = build_log(&rng, (int)(tr_next(&rng) % 30), offs);
        int mode = (int)(seed % 3);
        if (mode == 0 && b->len > 0) {
            for (int k = 0; k < 5; k++)
                b->data[tr_next(&rng) % b->len] = (uint8_t)tr_next(&rng);
        } else if (mode == 1 && b->len > 0) {
            g_byte_array_set_size(b, (guint)(tr_next(&rng) % b->len));
        } else {
            g_byte_array_set_size(b, (guint)(tr_next(&rng) % 4000));
            for (guint i = 0; i < b->len; i++)
                b->data[i] = (uint8_t)tr_next(&rng);
        }
        hil_log_t *log = hil_log_open_mem(b->data, b->len);
        hil_log_event_t ev;
        int64_t covered = 0;
        int rc;
        while ((rc = hil_log_next(log, &ev)) != HIL_LOG_END) {
            if (rc == HIL_LOG_DAMAGED) {
                ck_assert_int_eq(hil_log_damage(log)->offset, covered);
                ck_assert_int_gt(hil_log_damage(log)->length, 0);
                covered += hil_log_damage(log)->length;
            } else {
                ck_assert_int_eq(ev.offset, covered);
                covered += HIL_LOG_HEADER_SIZE + ev.channellen + ev.datalen;
            }
            ck_assert_int_le(covered, (int64_t)b->len);
        }
        ck_assert_int_eq(covered, (int64_t)b->len);
        hil_log_close(log);
        g_byte_array_free(b, TRUE);
        g_array_free(offs, TRUE);
    }
}
END_TEST

/* ---- hil-record on a full disk (defect 9) ----------------------------------- */

typedef struct hbw {
    int error_seen;
    char detail[256];
} hbw_t;

static void on_hb(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hbw_t *w = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    if (strcmp(hb.name, "hil-record") == 0 && hb.state == HIL_HEARTBEAT_T_STATE_ERROR) {
        w->error_seen++;
        g_strlcpy(w->detail, hb.detail, sizeof w->detail);
    }
    hil_heartbeat_t_decode_cleanup(&hb);
}

START_TEST(record_full_disk_realtime)
{
    char *url = tp_url(0);
    char *url_arg = g_strdup_printf("--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    hbw_t w = {0};
    lcm_subscribe(lcm, "HEARTBEAT", on_hb, &w);
    pid_t rec = tp_spawnl(tmpdir, "rec", "hil-record", "--out=/dev/full", "--channels=DATA", url_arg, NULL);
    /* publish until it has started and tried to write */
    int rc = -1;
    int64_t end = tp_mono_us() + 20000000;
    for (int64_t s = 1; tp_mono_us() < end; s++) {
        hil_joint_cmd_t m = {.utime = s, .seq = s};
        hil_joint_cmd_t_publish(lcm, "DATA", &m);
        tp_pump(lcm, 20);
        int st;
        if (waitpid(rec, &st, WNOHANG) == rec) {
            rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
            break;
        }
    }
    if (rc < 0) {
        kill(rec, SIGKILL);
        waitpid(rec, NULL, 0);
    }
    tp_pump(lcm, 200);
    ck_assert_int_eq(rc, 1); /* it stopped by itself, with a failure */
    ck_assert_int_ge(w.error_seen, 1);
    ck_assert_ptr_nonnull(strstr(w.detail, "No space left"));
    char *err = tp_read(tmpdir, "rec", "err");
    ck_assert_msg(strstr(err, "write failed") && strstr(err, "after 0 events"), "hil-record said: %s", err);
    g_free(err);
    lcm_destroy(lcm);
    g_free(url_arg);
    g_free(url);
}
END_TEST

typedef struct hbn {
    int running;   /* hil-record's RUNNING heartbeats */
    int64_t first; /* their stamps, us */
    int64_t last;
} hbn_t;

static void on_hb_count(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    hbn_t *w = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    if (strcmp(hb.name, "hil-record") == 0 && hb.state == HIL_HEARTBEAT_T_STATE_RUNNING) {
        if (!w->running++)
            w->first = hb.utime;
        w->last = hb.utime;
    }
    hil_heartbeat_t_decode_cleanup(&hb);
}

/* In real time a recorder only waits (it has no steps of its own); it must
 * still say it is alive about once a second, or nothing can watch it
 * (a set's silence check, hil-launch's health line, its own log). */
START_TEST(record_realtime_heartbeats_while_waiting)
{
    char *url = tp_url(2);
    char *url_arg = g_strdup_printf("--lcm-url=%s", url);
    char *out = g_strdup_printf("--out=%s/hb.lcmlog", tmpdir);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    hbn_t w = {0};
    lcm_subscribe(lcm, "HEARTBEAT", on_hb_count, &w);
    lcm_handle_timeout(lcm, 0);
    pid_t rec = tp_spawnl(tmpdir, "rech", "hil-record", out, url_arg, NULL);
    int64_t end = tp_mono_us() + 3500000;
    while (tp_mono_us() < end)
        tp_pump(lcm, 20);
    kill(rec, SIGTERM);
    ck_assert_int_eq(tp_wait(rec, 10000000, lcm), 0);
    /* 3.5 s: its first heartbeat and then one a second */
    ck_assert_msg(w.running >= 3, "%d RUNNING heartbeats of hil-record in 3.5 s", w.running);
    ck_assert_int_ge(w.last - w.first, 1500000);
    lcm_destroy(lcm);
    g_free(out);
    g_free(url_arg);
    g_free(url);
}
END_TEST

START_TEST(record_full_disk_lockstep_aborts)
{
    char *url = tp_url(1);
    char *url_arg = g_strdup_printf("--lcm-url=%s", url);
    pid_t a = tp_spawnl(tmpdir, "a", "hil-chainlink", "--name=link_a", "--out=CHAIN_A", url_arg, NULL);
    pid_t rec = tp_spawnl(tmpdir, "rec", "hil-record", "--clock=lockstep", "--out=/dev/full", url_arg, NULL);
    pid_t m = tp_spawnl(tmpdir, "master", "hil-clock", "--participants=link_a,hil-record", "--timeout=2",
                        "--duration=1000", url_arg, NULL);
    int rrc = tp_wait(rec, 30000000, NULL);
    int mrc = tp_wait(m, 10000000, NULL);
    int arc = tp_wait(a, 5000000, NULL);
    char *merr = tp_read(tmpdir, "master", "err");
    char *rerr = tp_read(tmpdir, "rec", "err");
    ck_assert_msg(rrc == 1, "hil-record exit %d: %s", rrc, rerr);
    ck_assert_msg(strstr(rerr, "No space left"), "hil-record said: %s", rerr);
    ck_assert_msg(mrc == 1 && strstr(merr, "ABORT") && strstr(merr, "from: hil-record"), "master %d said: %s", mrc,
                  merr);
    ck_assert_int_eq(arc, 1); /* the participant got the ABORT */
    g_free(merr);
    g_free(rerr);
    g_free(url_arg);
    g_free(url);
}
END_TEST

static Suite *record_suite(void)
{
    Suite *s = suite_create("record");
    TCase *tc = tcase_create("log");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, write_read_roundtrip);
    tcase_add_test(tc, full_disk_at_random_size);
    tcase_add_test(tc, dev_full_fails_at_once);
    tcase_add_test(tc, huge_datalen_located);
    tcase_add_test(tc, random_damage_tiles_file);
    suite_add_tcase(s, tc);
    TCase *tp = tcase_create("process");
    tcase_add_checked_fixture(tp, setup, teardown);
    tcase_set_timeout(tp, 120);
    tcase_add_test(tp, record_full_disk_realtime);
    tcase_add_test(tp, record_realtime_heartbeats_while_waiting);
    tcase_add_test(tp, record_full_disk_lockstep_aborts);
    suite_add_tcase(s, tp);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(record_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
