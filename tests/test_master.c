/* The lockstep master's logic (common/hil_master.h) without processes:
 * over many seeded random runs, the next step's time against a
 * reference computed here from the protocol's rules (docs/LOCKSTEP.md),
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

/* The protocol's rule for t_{k+1}, written independently of the core. */
static int64_t reference_next(const int64_t *next, int n, int64_t t, int64_t seq, int64_t q, int64_t max_step)
{
    int64_t lo = next[0];
    for (int i = 1; i < n; i++)
        lo = lo < next[i] ? lo : next[i];
    if (max_step > 0 && lo - t > max_step)
        lo = t + max_step;
    int64_t r = lo % q == 0 ? lo : (lo / q + 1) * q; /* lo >= 0 here */
    if (seq > 0 && r <= t)
        r = t + q;
    return r;
}

static const char *const kChannels[] = {"A", "PLANT_TRUTH", "GYRO", "JOINT_CMD", "B2", "Z", "JOINT_STATE"};
#define N_CH ((int)(sizeof kChannels / sizeof kChannels[0]))

START_TEST(random_runs_match_the_reference)
{
    for (uint64_t seed = 1; seed <= 200; seed++) {
        rng_seed(seed);
        int n = (int)rnd_int(1, 5);
        char *names[5];
        for (int i = 0; i < n; i++)
            names[i] = g_strdup_printf("p%d", i);
        int64_t q = rnd_int(1, 4) * 250;
        int64_t max_step = rnd() > 0 ? 0 : rnd_int(1, 20) * 100;
        int64_t duration = rnd_int(1, 400) * q;
        hil_master_t *m = hil_master_create(names, n, q, max_step, duration);
        ck_assert_ptr_nonnull(m);
        ck_assert_int_eq(hil_master_seq(m), 0);
        ck_assert_int_eq(hil_master_utime(m), 0);
        int64_t deadline[5] = {0};
        int ended = 0;
        for (int step = 0; step < 2000 && !ended; step++) {
            int64_t seq = hil_master_seq(m), t = hil_master_utime(m);
            /* every participant acks, in a random order, some twice; a
             * monitor and a stale ack come in between */
            int order[5];
            for (int i = 0; i < n; i++)
                order[i] = i;
            for (int i = n - 1; i > 0; i--) {
                int j = (int)rnd_int(0, i);
                int tmp = order[i];
                order[i] = order[j];
                order[j] = tmp;
            }
            int64_t want_fence[N_CH];
            for (int c = 0; c < N_CH; c++)
                want_fence[c] = -1;
            for (int k = 0; k < n; k++) {
                int i = order[k];
                ck_assert(!hil_master_all_acked(m));
                if (deadline[i] <= t)
                    deadline[i] = t + rnd_int(seq == 0 ? 0 : 1, 3000);
                char *pub_ch[3];
                int64_t pub_seq[3];
                int n_pub = seq == 0 ? 0 : (int)rnd_int(0, 3);
                for (int p = 0; p < n_pub; p++) {
                    int c = (int)rnd_int(0, N_CH - 1);
                    pub_ch[p] = (char *)kChannels[c];
                    pub_seq[p] = rnd_int(0, 100000);
                    if (pub_seq[p] > want_fence[c])
                        want_fence[c] = pub_seq[p];
                }
                hil_master_ack_t a = {names[i], seq, t, deadline[i], n_pub, pub_ch, pub_seq};
                ck_assert_int_eq(hil_master_ack(m, &a), HIL_ACCEPT);
                ck_assert(hil_master_acked(m, i));
                if (rnd() > 0.5) { /* a repeat with other content changes nothing */
                    hil_master_ack_t again = {names[i], seq, t, deadline[i] + 7 * q, 0, NULL, NULL};
                    ck_assert_int_eq(hil_master_ack(m, &again), HIL_ACCEPT);
                }
                hil_master_ack_t monitor = {"monitor", seq, t, t + 1, 0, NULL, NULL};
                ck_assert_int_eq(hil_master_ack(m, &monitor), HIL_ACCEPT);
                hil_master_ack_t old = {names[(i + 1) % n], seq - 1, t, t + 1, 0, NULL, NULL};
                ck_assert_int_eq(hil_master_ack(m, &old), HIL_ACCEPT);
            }
            ck_assert(hil_master_all_acked(m));
            g_autofree char *missing = hil_master_missing(m);
            ck_assert_str_eq(missing, "");
            int64_t want_t = reference_next(deadline, n, t, seq, q, max_step);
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
        hil_master_destroy(m);
        for (int i = 0; i < n; i++)
            g_free(names[i]);
    }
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

int main(void)
{
    Suite *s = suite_create("master");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, random_runs_match_the_reference);
    tcase_add_test(tc, bad_acks_rejected_and_missing_named);
    tcase_add_test(tc, seqlist_keeps_max_sorted);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
