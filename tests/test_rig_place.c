/* The rig's placement (config/rig/rig.ini, docs/RIG.md "Placement") against
 * the relative poses capture runs ask for: over seeded draws from the
 * envelope of tests/rig_place.h, the shipped scenarios' start poses and the
 * identification manoeuvre's D(t), robot A keeps its wrist away from
 * q5 = 0, its joints away from their limits, reaches every pose on the
 * capture pose's branch, stays in the cell and clear of the mockup; robot B
 * holds G comfortably. The previous placement fails the same check (the
 * check can fail). */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>

#include "rig/rig.h"
#include "tests/rig_place.h"
#include "tests/rig_place_scn.h"

#define DEG (M_PI / 180.0)

/* asserted margins (the shipped placement measures more: docs/RIG.md):
 * over the envelope, at the scenarios' start and capture poses, along the
 * manoeuvre; robot B (it stands still in hold mode) at its hold pose */
#define Q5_MARGIN (12.0 * DEG)
#define LIMIT_MARGIN (10.0 * DEG)
#define START_Q5_MARGIN (28.0 * DEG)
#define START_LIMIT_MARGIN (20.0 * DEG)
#define MAN_Q5_MARGIN (20.0 * DEG)
#define SIGMA_MIN 0.02
#define B_MARGIN (15.0 * DEG)

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

static char *path_of(const char *rel) { return g_build_filename(root(), rel, NULL); }

static void load_shipped(rig_config_t *cfg)
{
    char *ri = path_of("config/rig/rig.ini"), *ro = path_of("config/rig/kr16.ini"), *fr = path_of("config/frames.ini"),
         *sc = path_of("config/scenario/paper.ini");
    GError *err = NULL;
    ck_assert_msg(rig_config_load(ri, ro, fr, sc, cfg, &err) == 0, "%s", err ? err->message : "?");
    g_free(ri);
    g_free(ro);
    g_free(fr);
    g_free(sc);
}

static void print_eval(const char *what, const place_eval_t *e)
{
    printf("rig_place %s: n %d unreachable %d flipped %d box_out %d clear_out %d q5_min %.1f deg limit_min %.1f deg "
           "(joint %d) sigma_min %.3f; B q5 %.1f deg limit %.1f deg\n",
           what, e->n, e->unreachable, e->flipped, e->box_out, e->clear_out, e->q5_min / DEG, e->limit_min / DEG,
           e->limit_joint + 1, e->sigma_min, e->B_q5 / DEG, e->B_limit / DEG);
}

static int eval_ok(const place_eval_t *e, double q5_margin, double limit_margin)
{
    return e->unreachable == 0 && e->flipped == 0 && e->box_out == 0 && e->clear_out == 0 && e->q5_min >= q5_margin &&
           e->limit_min >= limit_margin && e->sigma_min >= SIGMA_MIN && e->B_ok && e->B_q5 >= B_MARGIN &&
           e->B_limit >= B_MARGIN;
}

static void assert_eval(const char *what, const place_eval_t *e, double q5_margin, double limit_margin)
{
    print_eval(what, e);
    ck_assert_int_eq(e->unreachable, 0);
    ck_assert_int_eq(e->flipped, 0);
    ck_assert_int_eq(e->box_out, 0);
    ck_assert_int_eq(e->clear_out, 0);
    ck_assert_double_ge(e->q5_min, q5_margin);
    ck_assert_double_ge(e->limit_min, limit_margin);
    ck_assert_double_ge(e->sigma_min, SIGMA_MIN);
    ck_assert(e->B_ok);
    ck_assert_double_ge(e->B_q5, B_MARGIN);
    ck_assert_double_ge(e->B_limit, B_MARGIN);
}

/* Robot A and B over 4 x 1000 seeded draws from the envelope (and the
 * capture pose). */
START_TEST(envelope_keeps_the_wrist_and_the_limits)
{
    rig_config_t cfg;
    load_shipped(&cfg);
    for (uint64_t seed = 1; seed <= 4; seed++) {
        place_eval_t e;
        place_eval_env(&cfg, &PLACE_ENV, 1000, seed, &e);
        char what[64];
        g_snprintf(what, sizeof what, "envelope seed %d", (int)seed);
        assert_eval(what, &e, Q5_MARGIN, LIMIT_MARGIN);
        ck_assert_int_eq(e.n, 1001);
    }
}
END_TEST

/* Each shipped scenario's start pose lies inside the envelope and the rig
 * takes it with the margins; so does the identification manoeuvre's D(t). */
START_TEST(scenarios_and_manoeuvre_are_inside)
{
    rig_config_t cfg;
    load_shipped(&cfg);
    static const char *const scn[] = {"paper", "offnominal", "heavy_drift", "light_crosswise", "turned_carrier"};
    char *rp = path_of("config/robot/table1.ini");
    GError *err = NULL;
    for (size_t s = 0; s < G_N_ELEMENTS(scn); s++) {
        char *rel = g_strdup_printf("config/scenario/%s.ini", scn[s]), *sp = path_of(rel);
        hil_xform_t T_GE;
        ck_assert_msg(place_scenario_T_GE(rp, sp, &T_GE, &err) == 0, "%s", err ? err->message : "?");
        double d = T_GE.p.x, lat = fmax(fabs(T_GE.p.y), fabs(T_GE.p.z));
        double ang = hil_v3_norm(hil_quat_log(hil_mat3_to_quat(T_GE.R)));
        printf("rig_place start %s: d %.3f m lateral %.3f m (allowed %.3f) rotation %.1f deg\n", scn[s], d, lat,
               PLACE_ENV.lat0 + PLACE_ENV.lat_per_m * d, ang / DEG);
        ck_assert_double_ge(d, 0.0);
        ck_assert_double_le(d, PLACE_ENV.d_max);
        ck_assert_double_le(lat, PLACE_ENV.lat0 + PLACE_ENV.lat_per_m * d);
        ck_assert_double_le(ang, PLACE_ENV.att_max);
        place_eval_t e;
        place_eval_init(&cfg, &e);
        ck_assert_int_eq(place_eval_pose(&cfg, &e, T_GE, NULL), 0);
        ck_assert_int_eq(place_eval_pose(&cfg, &e, hil_xform_identity(), NULL), 0); /* capture */
        assert_eval(scn[s], &e, START_Q5_MARGIN, START_LIMIT_MARGIN);
        g_free(rel);
        g_free(sp);
    }
    /* the manoeuvre's desired poses D(t): its tilts (up to 0.9 rad about
     * each axis, 87 deg in all) go far beyond the envelope, and a few of the
     * extreme ones are beyond robot A's limits; under the controller's rate
     * scaling E stays behind D there, and the closed loop on the rig is
     * checked by tests/test_controller.c manoeuvre_stays_within_the_rig.
     * Here: most of D(t) within reach, the wrist never near q5 = 0 where it
     * is. */
    enum { NMAN = 481 };
    static hil_xform_t D[NMAN];
    char *cp = path_of("config/controller_ident.ini");
    ck_assert_msg(place_manoeuvre_poses(rp, cp, NMAN, D, &err) == 0, "%s", err ? err->message : "?");
    place_eval_t e;
    place_eval_init(&cfg, &e);
    for (int k = 0; k < NMAN; k++)
        place_eval_pose(&cfg, &e, D[k], NULL);
    print_eval("manoeuvre D(t)", &e);
    ck_assert_int_le(e.unreachable, NMAN / 10);
    ck_assert_double_ge(e.q5_min, MAN_Q5_MARGIN);
    g_free(cp);
    g_free(rp);
}
END_TEST

/* The placement before this one (G 1.6 m in front of A at 1.1 m facing it,
 * the tool straight out of the flange; docs/RIG.md) fails the check: its
 * wrist comes within a few deg of q5 = 0 in the envelope and crosses it. */
START_TEST(previous_placement_fails)
{
    rig_config_t cfg;
    load_shipped(&cfg);
    place_previous(&cfg);
    place_eval_t e;
    place_eval_env(&cfg, &PLACE_ENV, 1000, 1, &e);
    print_eval("previous placement", &e);
    ck_assert(!eval_ok(&e, Q5_MARGIN, LIMIT_MARGIN));
    ck_assert_int_gt(e.flipped, 0);
    ck_assert_double_lt(e.q5_min, Q5_MARGIN);
}
END_TEST

/* The Jacobian's smallest singular value is 0 at the wrist singularity and
 * positive away from it (the measure can tell). */
START_TEST(sigma_min_sees_the_wrist)
{
    rig_config_t cfg;
    load_shipped(&cfg);
    const double q0[RIG_NJ] = {0.2, 0.5, 1.0, 0.3, 0.0, 0.1}, q1[RIG_NJ] = {0.2, 0.5, 1.0, 0.3, 1.0, 0.1};
    double s0 = place_sigma_min(&cfg.robot[0], q0), s1 = place_sigma_min(&cfg.robot[0], q1);
    printf("rig_place sigma_min q5 = 0: %.2e, q5 = 1 rad: %.3f\n", s0, s1);
    ck_assert_double_lt(s0, 1e-6);
    ck_assert_double_gt(s1, 0.05);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rig_place");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, envelope_keeps_the_wrist_and_the_limits);
    tcase_add_test(tc, scenarios_and_manoeuvre_are_inside);
    tcase_add_test(tc, previous_placement_fails);
    tcase_add_test(tc, sigma_min_sees_the_wrist);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
