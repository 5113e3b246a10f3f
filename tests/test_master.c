/* The lockstep master's logic (common/hil_master.h) without processes:
 * over many seeded random runs, the schedule (each step's time and who is
 * due) against a brute-force reference from the protocol's rules
 * (docs/LOCKSTEP.md),
 * the fence against a brute-force merge of what the acks listed, the
 * set's bookkeeping (repeats, monitors, old acks, bad acks) and the end
 * at the duration. Also the sorted (channel, seq) list on its own. */
#include <check.h>
#include <glib.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_master.h"
#include "common/hil_seqlist.h"
#include "tests/testrand.h"

static int64_t rnd_int(int64_t lo, int64_t hi) /* uniform in [lo, hi] */
{
    return lo + (int64_t)((rnd() + 1.0) * 0.5 * (double)(hi - lo + 1)) % (hi - lo + 1);
}

/* The next step's time by brute force: the first multiple of the quantum
 * from t + q on (from 0 after the join) at which some participant has work,
 * or the first at or past the cap t + max_step (or past the duration). */
static int64_t brute_next(const int64_t *next, int n, int64_t t, int64_t seq, int64_t q, int64_t max_step,
                          int64_t duration)
{
    for (int64_t c = seq == 0 ? 0 : t + q;; c += q) {
        if (c > duration)
            return c; /* past the end: the STOP */
        for (int i = 0; i < n; i++)
            if (next[i] <= c)
                return c;
        if (max_step > 0 && c >= t + max_step)
            return c;
    }
}

static const char *const kChannels[] = {"A", "PLANT_TRUTH", "GYRO", "JOINT_CMD", "B2", "Z", "JOINT_STATE"};
#define N_CH ((int)(sizeof kChannels / sizeof kChannels[0]))
#define MAX_P 6

static void shuffle(int *order, int n)
{
    for (int i = 0; i < n; i++)
        order[i] = i;
    for (int i = n - 1; i > 0; i--) {
        int j = (int)rnd_int(0, i);
        int tmp = order[i];
        order[i] = order[j];
        order[j] = tmp;
    }
}

/* Over random sets (periodic participants of random periods and phases,
 * some with irregular deadlines, some followers with no work of their own)
 * the master's schedule, (t_k, who is due) step by step, equals a reference
 * computed here by brute force from the rules of docs/LOCKSTEP.md; only the
 * due participants ack (in random order, with repeats, a monitor, old acks
 * and acks of participants not due in between, which change nothing); the
 * missing list names exactly the due participants that have not acked; the
 * fence is the merge of what the due acks listed. */
START_TEST(random_runs_match_the_reference)
{
    for (uint64_t seed = 1; seed <= 300; seed++) {
        rng_seed(seed);
        int n = (int)rnd_int(1, MAX_P);
        char *names[MAX_P];
        int follower[MAX_P];
        int64_t period[MAX_P];
        for (int i = 0; i < n; i++) {
            names[i] = g_strdup_printf("p%d", i);
            follower[i] = n > 1 && rnd() > 0.6;
            period[i] = rnd() > 0.7 ? 0 : rnd_int(1, 300) * 50; /* 0: irregular */
        }
        int64_t q = rnd_int(1, 4) * 250;
        int64_t max_step = rnd() > 0.3 ? 0 : rnd_int(1, 20) * 100;
        int64_t duration = rnd_int(1, 600) * q;
        hil_master_t *m = hil_master_create(names, n, q, max_step, duration);
        ck_assert_ptr_nonnull(m);
        ck_assert_int_eq(hil_master_seq(m), 0);
        ck_assert_int_eq(hil_master_utime(m), 0);
        /* the reference's view of each participant: its last ack */
        int64_t next[MAX_P], last_ack[MAX_P];
        for (int i = 0; i < n; i++)
            last_ack[i] = -1, next[i] = 0;
        int fence_nonempty = 0;
        int ended = 0, skipped = 0;
        for (int step = 0; step < 3000 && !ended; step++) {
            int64_t seq = hil_master_seq(m), t = hil_master_utime(m);
            /* who is due, by the rules */
            int due[MAX_P], n_due = 0;
            for (int i = 0; i < n; i++) {
                int work = seq > 0 && next[i] <= t;
                due[i] =
                    seq == 0 || work || (follower[i] && fence_nonempty) || seq - last_ack[i] >= HIL_MASTER_ACK_WINDOW;
                n_due += due[i];
                skipped += !due[i];
                ck_assert_int_eq(hil_master_is_due(m, i), due[i]);
                ck_assert_int_eq(hil_master_due(seq, t, next[i], last_ack[i], fence_nonempty), due[i]);
            }
            ck_assert_int_eq(hil_master_n_due(m), n_due);
            int order[MAX_P];
            shuffle(order, n);
            int64_t want_fence[N_CH];
            for (int c = 0; c < N_CH; c++)
                want_fence[c] = -1;
            int n_acked = 0;
            for (int k = 0; k < n; k++) {
                int i = order[k];
                hil_master_ack_t monitor = {"monitor", seq, t, t + 1, 0, NULL, NULL};
                ck_assert_int_eq(hil_master_ack(m, &monitor), HIL_ACCEPT);
                if (!due[i]) {
                    /* an ack it need not send is ignored, publications and all */
                    if (rnd() > 0.5) {
                        char *ch = (char *)kChannels[0];
                        int64_t sq = 999999;
                        hil_master_ack_t extra = {names[i], seq, t, next[i] + q, 1, &ch, &sq};
                        ck_assert_int_eq(hil_master_ack(m, &extra), HIL_ACCEPT);
                        ck_assert(!hil_master_acked(m, i));
                    }
                    continue;
                }
                ck_assert(!hil_master_all_acked(m));
                /* the missing list: exactly the due participants not yet heard */
                g_autofree char *missing = hil_master_missing(m);
                GString *want_missing = g_string_new(NULL);
                for (int j = 0; j < n; j++) {
                    int heard = 0;
                    for (int kk = 0; kk < k; kk++)
                        heard |= order[kk] == j;
                    if (due[j] && !heard)
                        g_string_append_printf(want_missing, "%s%s", want_missing->len ? ", " : "", names[j]);
                }
                ck_assert_str_eq(missing, want_missing->str);
                g_string_free(want_missing, TRUE);
                int work = seq > 0 && next[i] <= t;
                if (follower[i])
                    next[i] = HIL_MASTER_NEVER;
                else if (seq == 0)
                    next[i] = period[i] ? rnd_int(0, 3) * period[i] : rnd_int(0, 3000);
                else if (work)
                    next[i] = period[i] ? (t / period[i] + 1) * period[i] : t + rnd_int(1, 3000);
                /* else: due for the window only, the same deadline */
                last_ack[i] = seq;
                char *pub_ch[3];
                int64_t pub_seq[3];
                int n_pub = seq == 0 || !work ? 0 : (int)rnd_int(0, 3);
                for (int p = 0; p < n_pub; p++) {
                    int c = (int)rnd_int(0, N_CH - 1);
                    pub_ch[p] = (char *)kChannels[c];
                    pub_seq[p] = rnd_int(0, 100000);
                    if (pub_seq[p] > want_fence[c])
                        want_fence[c] = pub_seq[p];
                }
                hil_master_ack_t a = {names[i], seq, t, next[i], n_pub, pub_ch, pub_seq};
                ck_assert_int_eq(hil_master_ack(m, &a), HIL_ACCEPT);
                ck_assert(hil_master_acked(m, i));
                n_acked++;
                if (rnd() > 0.5) { /* a repeat with other content changes nothing */
                    hil_master_ack_t again = {names[i], seq, t, next[i] + 7 * q, 0, NULL, NULL};
                    ck_assert_int_eq(hil_master_ack(m, &again), HIL_ACCEPT);
                }
                hil_master_ack_t old = {names[(i + 1) % n], seq - 1, t, t + 1, 0, NULL, NULL};
                ck_assert_int_eq(hil_master_ack(m, &old), HIL_ACCEPT);
            }
            ck_assert_int_eq(n_acked, n_due);
            ck_assert(hil_master_all_acked(m));
            g_autofree char *missing = hil_master_missing(m);
            ck_assert_str_eq(missing, "");
            int64_t want_t = brute_next(next, n, t, seq, q, max_step, duration);
            int run = hil_master_advance(m);
            ck_assert_int_eq(hil_master_seq(m), seq + 1);
            if (want_t > duration) {
                ck_assert_int_eq(run, 0);
                ck_assert_int_eq(hil_master_utime(m), duration);
                ended = 1;
            } else {
                ck_assert_int_eq(run, 1);
                ck_assert_int_eq(hil_master_utime(m), want_t);
                ck_assert_int_eq(want_t % q, 0);
            }
            /* the fence: per channel the largest listed seq, sorted by name */
            char *const *fch;
            const int64_t *fseq;
            int nf = hil_master_fence(m, &fch, &fseq);
            int want_n = 0;
            for (int c = 0; c < N_CH; c++)
                want_n += want_fence[c] >= 0;
            ck_assert_int_eq(nf, want_n);
            fence_nonempty = want_n > 0;
            for (int f = 0; f < nf; f++) {
                if (f > 0)
                    ck_assert_int_lt(strcmp(fch[f - 1], fch[f]), 0);
                int c = 0;
                while (c < N_CH && strcmp(kChannels[c], fch[f]) != 0)
                    c++;
                ck_assert_int_lt(c, N_CH);
                ck_assert_int_eq(fseq[f], want_fence[c]);
            }
        }
        ck_assert_msg(ended, "seed %llu: no end", (unsigned long long)seed);
        /* with several participants of different periods, some steps skip someone */
        if (n >= 3 && hil_master_seq(m) > 50)
            ck_assert_int_gt(skipped, 0);
        hil_master_destroy(m);
        for (int i = 0; i < n; i++)
            g_free(names[i]);
    }
}
END_TEST

/* A rig at 4 ms and a controller at 250 ms: the controller's silence holds
 * nothing up at the steps it is not due at; at the window's step it is due
 * and named when it does not ack. */
START_TEST(silence_of_a_participant_not_due)
{
    char *names[] = {"rig", "controller"};
    hil_master_t *m = hil_master_create(names, 2, 1000, 0, 10000000);
    hil_master_ack_t j1 = {"rig", 0, 0, 4000, 0, NULL, NULL}, j2 = {"controller", 0, 0, 250000, 0, NULL, NULL};
    hil_master_ack(m, &j1);
    ck_assert(!hil_master_all_acked(m));
    hil_master_ack(m, &j2);
    ck_assert(hil_master_all_acked(m));
    int64_t t = 4000;
    for (int k = 1; k < HIL_MASTER_ACK_WINDOW; k++) {
        ck_assert_int_eq(hil_master_advance(m), 1);
        ck_assert_int_eq(hil_master_utime(m), t);
        ck_assert(hil_master_is_due(m, 0));
        ck_assert(!hil_master_is_due(m, 1));
        ck_assert(!hil_master_all_acked(m));
        g_autofree char *missing = hil_master_missing(m);
        ck_assert_str_eq(missing, "rig");
        t += 4000;
        hil_master_ack_t a = {"rig", k, t - 4000, t, 0, NULL, NULL};
        ck_assert_int_eq(hil_master_ack(m, &a), HIL_ACCEPT);
        ck_assert(hil_master_all_acked(m)); /* the controller's silence stalls nothing */
    }
    /* step HIL_MASTER_ACK_WINDOW: the controller is due (the window) */
    ck_assert_int_eq(hil_master_advance(m), 1);
    ck_assert(hil_master_is_due(m, 1));
    hil_master_ack_t a = {"rig", HIL_MASTER_ACK_WINDOW, t, t + 4000, 0, NULL, NULL};
    hil_master_ack(m, &a);
    ck_assert(!hil_master_all_acked(m));
    g_autofree char *missing = hil_master_missing(m);
    ck_assert_str_eq(missing, "controller");
    hil_master_destroy(m);
}
END_TEST

/* A follower (next_utime HIL_MASTER_NEVER, a recorder) is due exactly at
 * the steps whose tick carries outputs, and never holds time back. */
START_TEST(follower_due_when_fence_nonempty)
{
    char *names[] = {"plant", "rec"};
    hil_master_t *m = hil_master_create(names, 2, 1000, 0, 1000000);
    hil_master_ack_t j1 = {"plant", 0, 0, 10000, 0, NULL, NULL}, j2 = {"rec", 0, 0, HIL_MASTER_NEVER, 0, NULL, NULL};
    hil_master_ack(m, &j1);
    hil_master_ack(m, &j2);
    ck_assert_int_eq(hil_master_advance(m), 1);
    ck_assert_int_eq(hil_master_utime(m), 10000);
    ck_assert(!hil_master_is_due(m, 1)); /* the join published nothing */
    char *ch = "PLANT_TRUTH";
    int64_t sq = 0;
    hil_master_ack_t a = {"plant", 1, 10000, 20000, 1, &ch, &sq};
    hil_master_ack(m, &a);
    ck_assert_int_eq(hil_master_advance(m), 1);
    ck_assert(hil_master_is_due(m, 1));
    g_autofree char *missing = hil_master_missing(m);
    ck_assert_str_eq(missing, "plant, rec");
    hil_master_ack_t b = {"plant", 2, 20000, 30000, 0, NULL, NULL};
    hil_master_ack_t r = {"rec", 2, 20000, HIL_MASTER_NEVER, 0, NULL, NULL};
    hil_master_ack(m, &b);
    ck_assert(!hil_master_all_acked(m));
    hil_master_ack(m, &r);
    ck_assert(hil_master_all_acked(m));
    ck_assert_int_eq(hil_master_advance(m), 1);
    ck_assert_int_eq(hil_master_utime(m), 30000);
    ck_assert(!hil_master_is_due(m, 1)); /* step 2 published nothing */
    hil_master_destroy(m);
}
END_TEST

START_TEST(bad_acks_rejected_and_missing_named)
{
    char *names[] = {"plant", "joints", "gyro"};
    hil_master_t *m = hil_master_create(names, 3, 1000, 0, 10000);
    hil_master_ack_t join = {"joints", 0, 0, 0, 0, NULL, NULL}; /* work due at 0: allowed at the join */
    ck_assert_int_eq(hil_master_ack(m, &join), HIL_ACCEPT);
    g_autofree char *missing = hil_master_missing(m);
    ck_assert_str_eq(missing, "plant, gyro");
    hil_master_ack_t wrong_t = {"plant", 0, 5, 1000, 0, NULL, NULL};
    ck_assert_int_eq(hil_master_ack(m, &wrong_t), HIL_REJECT_RANGE);
    hil_master_ack_t back = {"plant", 0, 0, -1, 0, NULL, NULL};
    ck_assert_int_eq(hil_master_ack(m, &back), HIL_REJECT_RANGE);
    hil_master_ack_t noname = {NULL, 0, 0, 10, 0, NULL, NULL};
    ck_assert_int_eq(hil_master_ack(m, &noname), HIL_REJECT_DECODE);
    hil_master_ack_t negpub = {"plant", 0, 0, 10, -1, NULL, NULL};
    ck_assert_int_eq(hil_master_ack(m, &negpub), HIL_REJECT_DECODE);
    ck_assert(!hil_master_acked(m, 0));
    hil_master_ack_t p = {"plant", 0, 0, 0, 0, NULL, NULL}, g = {"gyro", 0, 0, 2500, 0, NULL, NULL};
    hil_master_ack(m, &p);
    hil_master_ack(m, &g);
    ck_assert(hil_master_all_acked(m));
    ck_assert_int_eq(hil_master_advance(m), 1);
    ck_assert_int_eq(hil_master_utime(m), 0); /* t_1 may be 0 */
    /* after the join next_utime == utime is an error */
    hil_master_ack_t same = {"plant", 1, 0, 0, 0, NULL, NULL};
    ck_assert_int_eq(hil_master_ack(m, &same), HIL_REJECT_RANGE);
    hil_master_destroy(m);
    /* a set that cannot run */
    ck_assert_ptr_null(hil_master_create(names, 0, 1000, 0, 1000));
    ck_assert_ptr_null(hil_master_create(names, 3, 0, 0, 1000));
    char *empty[] = {"a", ""};
    ck_assert_ptr_null(hil_master_create(empty, 2, 1000, 0, 1000));
}
END_TEST

START_TEST(seqlist_keeps_max_sorted)
{
    for (uint64_t seed = 1; seed <= 100; seed++) {
        rng_seed(seed);
        hil_seqlist_t *l = hil_seqlist_create();
        for (int round = 0; round < 3; round++) {
            int64_t want[N_CH];
            for (int c = 0; c < N_CH; c++)
                want[c] = INT64_MIN;
            int adds = (int)rnd_int(0, 30);
            for (int a = 0; a < adds; a++) {
                int c = (int)rnd_int(0, N_CH - 1);
                int64_t s = rnd_int(-5, 1000);
                hil_seqlist_add(l, kChannels[c], s);
                want[c] = s > want[c] ? s : want[c];
            }
            int want_n = 0;
            for (int c = 0; c < N_CH; c++)
                want_n += want[c] != INT64_MIN;
            ck_assert_int_eq(hil_seqlist_len(l), want_n);
            char *const *ch;
            const int64_t *seq;
            int n = hil_seqlist_take(l, &ch, &seq);
            ck_assert_int_eq(n, want_n);
            ck_assert_int_eq(hil_seqlist_len(l), 0); /* empty again */
            for (int i = 0; i < n; i++) {
                if (i > 0)
                    ck_assert_int_lt(strcmp(ch[i - 1], ch[i]), 0);
                int c = 0;
                while (strcmp(kChannels[c], ch[i]) != 0)
                    c++;
                ck_assert_int_eq(seq[i], want[c]);
            }
        }
        hil_seqlist_destroy(l);
    }
}
END_TEST

/* Steps given from outside (hil-replay: a log's ticks): who is due follows
 * hil_master_due() with the given fence's length, the acks' lists are
 * dropped (no fence of the master's own). */
START_TEST(given_steps_follow_the_due_rule)
{
    char *names[] = {"worker", "follower"};
    hil_master_t *m = hil_master_create(names, 2, 1, 0, INT64_MAX);
    ck_assert_ptr_nonnull(m);
    char *ch[] = {"X"};
    int64_t sq[] = {3};
    hil_master_set_step(m, 0, 0, 0);
    ck_assert_int_eq(hil_master_n_due(m), 2);
    hil_master_ack_t w = {
        .name = "worker", .seq = 0, .utime = 0, .next_utime = 5000, .n_pub = 1, .pub_channel = ch, .pub_seq = sq};
    hil_master_ack_t f = {.name = "follower", .seq = 0, .utime = 0, .next_utime = HIL_MASTER_NEVER};
    ck_assert_int_eq(hil_master_ack(m, &w), HIL_ACCEPT);
    ck_assert_int_eq(hil_master_ack(m, &f), HIL_ACCEPT);
    ck_assert(hil_master_all_acked(m));
    /* at 4000, no fence: nobody due; at 5000 with a fence: both */
    hil_master_set_step(m, 1, 4000, 0);
    ck_assert_int_eq(hil_master_seq(m), 1);
    ck_assert_int_eq(hil_master_utime(m), 4000);
    ck_assert_int_eq(hil_master_n_due(m), 0);
    ck_assert(hil_master_all_acked(m));
    char *const *fc;
    const int64_t *fs;
    ck_assert_int_eq(hil_master_fence(m, &fc, &fs), 0);
    hil_master_set_step(m, 2, 5000, 1);
    ck_assert_int_eq(hil_master_n_due(m), 2);
    ck_assert(!hil_master_all_acked(m));
    w.seq = 2;
    w.utime = 5000;
    w.next_utime = 6000;
    ck_assert_int_eq(hil_master_ack(m, &w), HIL_ACCEPT);
    g_autofree char *missing = hil_master_missing(m);
    ck_assert_str_eq(missing, "follower");
    hil_master_destroy(m);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("master");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, random_runs_match_the_reference);
    tcase_add_test(tc, silence_of_a_participant_not_due);
    tcase_add_test(tc, follower_due_when_fence_nonempty);
    tcase_add_test(tc, bad_acks_rejected_and_missing_named);
    tcase_add_test(tc, seqlist_keeps_max_sorted);
    tcase_add_test(tc, given_steps_follow_the_due_rule);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
