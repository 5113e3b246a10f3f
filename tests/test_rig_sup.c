/* The rig's safety supervisor (rig_sup_step) against 1,000,000 targets:
 * 10,000 seeded streams of 100 cycles, smooth ones and adversarial ones
 * (NaN, jumps, out of the cell, out of reach, collisions with the mockup,
 * too fast, random poses, resets after a fault). Every command it forwards
 * is checked by an independent oracle: joint limits, joint rate and
 * acceleration limits, the cell box, the flange speed, and the clearance
 * between A's tool and B's mockup outside the capture corridor (sampled
 * capsule distance, a lower bound). Zero unsafe commands allowed. No LCM. */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig/rig.h"
#include "tests/testrand.h"

#include "tests/test_rig_sup.h"

START_TEST(test_million_targets)
{
    rig_config_t cfg;
    sup_load_default(&cfg);
    sup_stats_t st;
    sup_run_streams(&cfg, 10000, 100, 31, &st);
    sup_print_stats("rig_sup", &st);
    ck_assert_int_eq(st.targets, 1000000);
    ck_assert_int_eq(st.unsafe, 0);
    /* the adversarial kinds did reach the supervisor and were stopped */
    for (int k = SUP_NAN; k < SUP_NKIND; k++)
        if (k != SUP_RESET)
            ck_assert_msg(st.faulted[k] > st.streams[k] / 2, "kind %s: %ld of %ld streams faulted", sup_kind_name(k),
                          st.faulted[k], st.streams[k]);
    /* smooth streams pass untouched */
    ck_assert_msg(st.faulted[SUP_SMOOTH] * 20 < st.streams[SUP_SMOOTH], "%ld of %ld smooth streams faulted",
                  st.faulted[SUP_SMOOTH], st.streams[SUP_SMOOTH]);
    ck_assert_int_gt(st.realigned, st.streams[SUP_RESET] / 2);
    ck_assert_int_gt(st.forwarded, 400000);
}
END_TEST

START_TEST(test_oracle_catches)
{
    /* the oracle itself: commands that break each rule are counted unsafe */
    rig_config_t cfg;
    sup_load_default(&cfg);
    double q0[2][RIG_NJ], qd0[2][RIG_NJ] = {{0}};
    ck_assert(
        sup_place(&cfg, cfg.T_LG0, hil_xform_mul(cfg.T_LG0, hil_xform(hil_m3_identity(), hil_v3(0.3, 0, 0))), q0));
    ck_assert_int_eq(sup_oracle(&cfg, q0, qd0, q0, NULL), 0);
    double q[2][RIG_NJ];
    memcpy(q, q0, sizeof q);
    q[0][2] += 0.02; /* 5 rad/s in one cycle */
    ck_assert_int_gt(sup_oracle(&cfg, q0, qd0, q, NULL), 0);
    memcpy(q, q0, sizeof q);
    q[1][4] = cfg.robot[1].q_max[4] + 1e-3;
    double qd_big[2][RIG_NJ] = {{0}};
    ck_assert_int_gt(sup_oracle(&cfg, q, qd_big, q, NULL), 0);
    /* the tool moved beside the mockup, off the corridor */
    hil_xform_t E_side = hil_xform_mul(cfg.T_LG0, hil_xform(hil_m3_identity(), hil_v3(-0.1, 0.2, 0.0)));
    double qs[2][RIG_NJ];
    if (sup_place(&cfg, cfg.T_LG0, E_side, qs))
        ck_assert_int_gt(sup_oracle(&cfg, qs, qd0, qs, NULL), 0);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rig_sup");
    TCase *tc = tcase_create("sup");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, test_oracle_catches);
    tcase_add_test(tc, test_million_targets);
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
