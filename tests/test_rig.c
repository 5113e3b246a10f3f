/* The rig's core (rig/rig.h) without LCM: config and its one-line errors,
 * the mapping's invariant, the RSI servo emulation, the equivalence error
 * of the whole rig on a scripted capture approach, truth validation, the
 * watchdog, the latch and the reset. The supervisor's million-target test
 * is tests/test_rig_sup.c. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig/rig.h"
#include "tests/testrand.h"

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

static char *path_of(const char *rel) { return g_build_filename(root(), rel, NULL); }

static int load_files(const char *rig_ini, const char *robot_ini, rig_config_t *cfg, GError **err)
{
    char *fr = path_of("config/frames.ini"), *sc = path_of("config/scenario/paper.ini");
    int rc = rig_config_load(rig_ini, robot_ini, fr, sc, cfg, err);
    g_free(fr);
    g_free(sc);
    return rc;
}

static void load_default(rig_config_t *cfg)
{
    char *ri = path_of("config/rig/rig.ini"), *ro = path_of("config/rig/kr16.ini");
    GError *err = NULL;
    int rc = load_files(ri, ro, cfg, &err);
    ck_assert_msg(rc == 0, "%s", err ? err->message : "?");
    g_free(ri);
    g_free(ro);
}

static double pose_err_m(hil_xform_t A, hil_xform_t B) { return hil_v3_norm(hil_v3_sub(A.p, B.p)); }

static hil_xform_t random_xform(double scale)
{
    hil_quat_t q = hil_quat_normalize(hil_quat(rnd(), rnd(), rnd(), rnd()));
    return hil_xform(hil_quat_to_mat3(q), hil_v3(scale * rnd(), scale * rnd(), scale * rnd()));
}

/* ---- config ------------------------------------------------------------------- */

START_TEST(test_config_default)
{
    rig_config_t cfg;
    load_default(&cfg);
    ck_assert_double_eq_tol(cfg.servo.cycle, 0.004, 1e-12);
    ck_assert_int_eq(cfg.servo.compensate, 1);
    ck_assert_int_eq(cfg.mode, RIG_MODE_HOLD);
    /* placement (docs/RIG.md, "Placement"): the tool's axis -x_E is bent
     * 18 deg off z_F about y_F, its tip 0.35 m out along it; G's x axis
     * along +z_F of B */
    hil_vec3_t tool = hil_v3_scale(hil_m3_col(cfg.T_FE.R, 0), -1.0);
    ck_assert_double_eq_tol(acos(tool.z), 18.0 * M_PI / 180.0, 1e-9);
    ck_assert_double_eq_tol(tool.y, 0.0, 1e-12);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(cfg.T_FE.p, hil_v3_scale(tool, 0.35))), 1e-9);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(hil_m3_col(cfg.T_FG.R, 0), hil_v3(0, 0, 1))), 1e-12);
}
END_TEST

/* Copy of the default rig.ini with one line replaced; returns the error. */
static char *bad_config(const char *file, const char *from, const char *to)
{
    char *src = path_of(file), *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    char *at = strstr(text, from);
    ck_assert_msg(at != NULL, "'%s' not in %s", from, file);
    GString *s = g_string_new_len(text, at - text);
    g_string_append(s, to);
    g_string_append(s, at + strlen(from));
    char *tmp = g_build_filename(g_get_tmp_dir(), "test_rig_bad.ini", NULL);
    ck_assert(g_file_set_contents(tmp, s->str, -1, NULL));
    rig_config_t cfg;
    GError *err = NULL;
    char *ri = path_of("config/rig/rig.ini"), *ro = path_of("config/rig/kr16.ini");
    int is_robot = strstr(file, "kr16") != NULL;
    int rc = load_files(is_robot ? ri : tmp, is_robot ? tmp : ro, &cfg, &err);
    ck_assert_msg(rc == -1, "'%s' -> '%s' accepted", from, to);
    ck_assert_ptr_nonnull(err);
    char *msg = g_strdup(err->message);
    g_error_free(err);
    g_unlink(tmp);
    g_free(tmp);
    g_free(ri);
    g_free(ro);
    g_free(src);
    g_free(text);
    g_string_free(s, TRUE);
    return msg;
}

START_TEST(test_config_errors)
{
    struct {
        const char *file, *from, *to, *expect;
    } cases[] = {
        {"config/rig/rig.ini", "q_FE = 0.809016994375; 0; 0.587785252292; 0", "q_FE = 1; 0; 1; 0",
         "[tool_a] q_FE: expected a unit quaternion"},
        {"config/rig/rig.ini", "p_FG = 0; 0; 0.30", "p_FG = 0; 0; 3.5", "[mockup_b] p_FG: expected a mounting"},
        {"config/rig/rig.ini", "p_LG0 = 1.65; 0; 1.18", "p_LG0 = 1.65; 0; 4.18", "[tool_a] p_FE: expected a mounting"},
        {"config/rig/rig.ini", "mode = hold", "mode = hover", "[scene] mode: expected hold or follow"},
        {"config/rig/rig.ini", "delay = 0.012", "delay = 0.013", "[servo] delay: expected a whole number"},
        {"config/rig/rig.ini", "robot_every = 5", "robot_every = 0", "[servo] robot_every: expected a whole number"},
        {"config/rig/rig.ini", "compensate = true", "compensate = maybe", "[servo] compensate: expected true or false"},
        {"config/rig/rig.ini", "compensate = true\n", "", "[servo] compensate"},
        {"config/rig/rig.ini", "robot_every = 5", "robot_every = 2.5", "[servo] robot_every: expected an integer"},
        {"config/rig/rig.ini", "box_max = 4.0; 1.6; 2.4", "box_max = 4.0; -1.7; 2.4", "[supervisor] box_max"},
        {"config/rig/rig.ini", "align_frac = 0.2", "align_frac = 0.2\nbogus = 1", "bogus"},
        {"config/rig/kr16.ini", "c2 = 0.680", "c2 = -0.680", "[geometry] c2"},
        {"config/rig/kr16.ini", "q_max =  3.2289;", "q_max =  -3.3;", "[limits] q_max"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *msg = bad_config(cases[i].file, cases[i].from, cases[i].to);
        ck_assert_msg(strstr(msg, cases[i].expect) != NULL, "case %zu: '%s' lacks '%s'", i, msg, cases[i].expect);
        ck_assert_msg(strchr(msg, '\n') == NULL, "case %zu: more than one line", i);
        /* FILE:LINE: */
        ck_assert_msg(strstr(msg, "test_rig_bad.ini:") == msg || strstr(msg, "test_rig_bad.ini:") != NULL,
                      "case %zu: '%s' does not name the file", i, msg);
        g_free(msg);
    }
}
END_TEST

/* ---- mapping ------------------------------------------------------------------- */

START_TEST(test_map_invariant)
{
    rig_config_t cfg;
    load_default(&cfg);
    rng_seed(21);
    for (int mode = 0; mode < 2; mode++) {
        cfg.mode = (rig_mode_t)mode;
        for (int i = 0; i < 20000; i++) {
            hil_xform_t T_IE = random_xform(5.0), T_IG = random_xform(5.0), T_IG0 = random_xform(5.0);
            rig_anchor_t a = rig_anchor_at(&cfg, T_IG0);
            hil_xform_t T_LE, T_LG;
            rig_map(&cfg, &a, T_IE, T_IG, &T_LE, &T_LG);
            hil_xform_t rel_space = hil_xform_mul(hil_xform_inverse(T_IE), T_IG);
            hil_xform_t rel_lab = hil_xform_mul(hil_xform_inverse(T_LE), T_LG);
            ck_assert_double_le(pose_err_m(rel_space, rel_lab), 1e-12);
            ck_assert_double_le(hil_m3_norm(hil_m3_sub(rel_space.R, rel_lab.R)), 1e-12);
            if (mode == RIG_MODE_HOLD)
                ck_assert_double_le(pose_err_m(T_LG, cfg.T_LG0), 0.0);
            /* FOLLOW: at the anchoring pose G sits at T_LG0 */
            rig_map(&cfg, &a, T_IE, T_IG0, &T_LE, &T_LG);
            ck_assert_double_le(pose_err_m(T_LG, cfg.T_LG0), 1e-12);
            /* flange targets put E and G back where they were asked */
            hil_xform_t T_bF[2];
            rig_flange_targets(&cfg, T_LE, T_LG, T_bF);
            hil_xform_t E2 = hil_xform_mul(hil_xform_mul(cfg.T_Lb[0], T_bF[0]), cfg.T_FE);
            hil_xform_t G2 = hil_xform_mul(hil_xform_mul(cfg.T_Lb[1], T_bF[1]), cfg.T_FG);
            ck_assert_double_le(pose_err_m(E2, T_LE) + pose_err_m(G2, T_LG), 1e-12);
        }
    }
}
END_TEST

/* ---- servo ------------------------------------------------------------------- */

static rig_robot_t test_robot(void)
{
    rig_robot_t r;
    memset(&r, 0, sizeof r);
    for (int j = 0; j < RIG_NJ; j++) {
        r.q_min[j] = -3;
        r.q_max[j] = 3;
        r.qd_max[j] = 1.0 + 0.5 * j;
        r.qdd_max[j] = 4.0 + j;
    }
    return r;
}

START_TEST(test_servo_delay_exact)
{
    /* no lag, a command within the limits: the joints are the command
     * delayed by exactly ndelay cycles */
    rig_robot_t r = test_robot();
    rng_seed(22);
    for (int nd = 0; nd < 12; nd += 3) {
        rig_servo_config_t c = {.cycle = 0.004, .delay = 0.004 * nd, .order = 0};
        double q0[6] = {0}, hist[400][6];
        rig_servo_t s;
        rig_servo_init(&s, &c, &r, q0);
        double ph[6], w[6];
        for (int j = 0; j < 6; j++) {
            ph[j] = M_PI * rnd();
            w[j] = 0.5 + 0.4 * rnd();
        }
        for (int k = 0; k < 400; k++) {
            double t = k * c.cycle;
            for (int j = 0; j < 6; j++) /* from rest; rate 0.1 w, acceleration 0.1 w^2: within limits */
                hist[k][j] = 0.1 * (1.0 - cos(w[j] * t)) * (ph[j] > 0 ? 1 : -1);
            rig_servo_step(&s, hist[k]);
            for (int j = 0; j < 6; j++) {
                double expect = k >= nd ? hist[k - nd][j] : 0.0;
                ck_assert_double_le(fabs(s.q[j] - expect), 1e-12);
            }
        }
    }
}
END_TEST

START_TEST(test_servo_first_order)
{
    rig_robot_t r = test_robot();
    for (int j = 0; j < 6; j++) {
        r.qd_max[j] = 100;
        r.qdd_max[j] = 1e5;
    }
    rig_servo_config_t c = {.cycle = 0.004, .delay = 0.008, .order = 1, .tau = 0.02};
    double q0[6] = {0}, step[6] = {0.01, -0.01, 0.02, 0, 0.005, -0.003};
    rig_servo_t s;
    rig_servo_init(&s, &c, &r, q0);
    for (int k = 1; k <= 100; k++) {
        rig_servo_step(&s, step);
        double t = (k - 2) * c.cycle; /* two cycles of delay */
        for (int j = 0; j < 6; j++) {
            double expect = t <= 0.0 ? 0.0 : step[j] * (1.0 - exp(-t / c.tau));
            ck_assert_double_le(fabs(s.q[j] - expect), 1e-12);
        }
    }
}
END_TEST

START_TEST(test_servo_limits)
{
    rig_robot_t r = test_robot();
    rng_seed(23);
    for (int order = 0; order <= 2; order++) {
        rig_servo_config_t c = {
            .cycle = 0.004, .delay = 0.004, .order = order, .tau = 0.01, .omega_n = 60, .zeta = 0.7};
        double q0[6] = {0};
        rig_servo_t s;
        rig_servo_init(&s, &c, &r, q0);
        double prev[6] = {0};
        for (int k = 0; k < 50000; k++) {
            double cmd[6];
            for (int j = 0; j < 6; j++)
                cmd[j] = k % 500 < 250 ? 2.0 * rnd() : (k % 1000 < 500 ? 1.5 : -1.5);
            rig_servo_step(&s, cmd);
            for (int j = 0; j < 6; j++) {
                ck_assert_double_le(fabs(s.qd[j]), r.qd_max[j] * (1 + 1e-12));
                ck_assert_double_le(fabs(s.qd[j] - prev[j]), r.qdd_max[j] * c.cycle * (1 + 1e-9));
                prev[j] = s.qd[j];
            }
        }
    }
    /* second order settles on a constant command */
    rig_servo_config_t c2 = {.cycle = 0.004, .delay = 0.0, .order = 2, .omega_n = 60, .zeta = 0.8};
    double q0[6] = {0}, cmd[6] = {0.05, 0.04, 0.03, 0.02, 0.01, 0.0};
    rig_servo_t s;
    rig_servo_init(&s, &c2, &r, q0);
    for (int k = 0; k < 500; k++)
        rig_servo_step(&s, cmd);
    for (int j = 0; j < 6; j++)
        ck_assert_double_le(fabs(s.q[j] - cmd[j]), 1e-9);
}
END_TEST

/* ---- the whole rig on the scripted approach ------------------------------------------ */

typedef struct run_result {
    double err_m_moving, err_rad_moving; /* peaks during the approach */
    double err_m_steady, err_rad_steady; /* peaks over the last 5 s */
    int faults;
    int state_end;
} run_result_t;

static run_result_t run_script(rig_config_t *cfg, double end_s)
{
    rig_script_t sc = rig_script_default(cfg);
    rig_t *rig = rig_create(cfg);
    ck_assert_ptr_nonnull(rig);
    run_result_t res = {0};
    const int64_t cyc = llround(cfg->servo.cycle * 1e6), truth_period = 10000;
    int64_t next_truth = 0;
    for (int64_t t = 0; t <= (int64_t)(end_s * 1e6); t += cyc) {
        while (next_truth <= t) {
            rig_truth_t tr;
            rig_script_truth(&sc, next_truth, &tr);
            ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_OK);
            next_truth += truth_period;
        }
        rig_out_t o;
        rig_step(rig, t, &o);
        if (o.fault != RIG_FAULT_NONE) {
            fprintf(stderr, "fault at %.3f s: %s\n", t * 1e-6, o.fault_text);
            res.faults++;
        }
        double ts = t * 1e-6;
        if (ts > 0.5 && ts < sc.duration) {
            res.err_m_moving = fmax(res.err_m_moving, o.track_err_m);
            res.err_rad_moving = fmax(res.err_rad_moving, o.track_err_rad);
        }
        if (ts > end_s - 5.0) {
            res.err_m_steady = fmax(res.err_m_steady, o.track_err_m);
            res.err_rad_steady = fmax(res.err_rad_steady, o.track_err_rad);
        }
        res.state_end = o.state;
    }
    rig_destroy(rig);
    return res;
}

START_TEST(test_equivalence_zero_delay)
{
    rig_config_t cfg;
    load_default(&cfg);
    cfg.servo.delay = 0.0;
    cfg.servo.compensate = 0; /* the lag itself (compensated: tests/test_rig_comp.c) */
    for (int mode = 0; mode < 2; mode++) {
        cfg.mode = (rig_mode_t)mode;
        run_result_t r = run_script(&cfg, 95.0);
        printf("rig_equiv mode %s delay 0: moving %.4f mm %.5f deg, steady %.6f mm %.6f deg\n",
               mode ? "follow" : "hold", r.err_m_moving * 1e3, r.err_rad_moving * 180 / M_PI, r.err_m_steady * 1e3,
               r.err_rad_steady * 180 / M_PI);
        ck_assert_int_eq(r.faults, 0);
        ck_assert_int_eq(r.state_end, RIG_SUP_TRACKING);
        ck_assert_double_le(r.err_m_steady, 1e-4);
        ck_assert_double_le(r.err_rad_steady, 0.01 * M_PI / 180.0);
        /* it did follow a motion: the lag shows while moving, but stays small */
        ck_assert_double_gt(r.err_m_moving, r.err_m_steady);
        ck_assert_double_le(r.err_m_moving, 1e-3);
    }
}
END_TEST

START_TEST(test_error_grows_with_delay)
{
    rig_config_t cfg;
    load_default(&cfg);
    cfg.servo.compensate = 0;
    double prev = 0.0;
    for (int nd = 0; nd <= 30; nd += 10) {
        cfg.servo.delay = nd * cfg.servo.cycle;
        run_result_t r = run_script(&cfg, 45.0);
        printf("rig_equiv delay %3.0f ms: moving %.4f mm %.5f deg\n", cfg.servo.delay * 1e3, r.err_m_moving * 1e3,
               r.err_rad_moving * 180 / M_PI);
        ck_assert_int_eq(r.faults, 0);
        ck_assert_double_gt(r.err_m_moving, prev);
        prev = r.err_m_moving;
    }
}
END_TEST

/* ---- truth validation, watchdog, latch, reset ------------------------------------------ */

START_TEST(test_truth_rejects_and_watchdog)
{
    rig_config_t cfg;
    load_default(&cfg);
    rig_script_t sc = rig_script_default(&cfg);
    rig_t *rig = rig_create(&cfg);
    rig_truth_t tr;
    rig_out_t o;
    int64_t t = 0;
    for (; t < 1000000; t += 4000) {
        if (t % 10000 == 0) {
            rig_script_truth(&sc, t, &tr);
            ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_OK);
        }
        rig_step(rig, t, &o);
        ck_assert_int_eq(o.fault, RIG_FAULT_NONE);
    }
    ck_assert_int_eq(o.state, RIG_SUP_TRACKING);
    /* bad samples: refused and counted, tracking goes on */
    rig_script_truth(&sc, t, &tr);
    rig_truth_t bad = tr;
    bad.pe_I.y = NAN;
    ck_assert_int_eq(rig_set_truth(rig, &bad), RIG_TRUTH_NONFINITE);
    bad = tr;
    bad.q_IT.w *= 1.01;
    ck_assert_int_eq(rig_set_truth(rig, &bad), RIG_TRUTH_NONUNIT);
    ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_OK);
    ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_REORDER);
    ck_assert_int_eq(rig_truth_rejects(rig, RIG_TRUTH_NONFINITE), 1);
    ck_assert_int_eq(rig_truth_rejects(rig, RIG_TRUTH_NONUNIT), 1);
    ck_assert_int_eq(rig_truth_rejects(rig, RIG_TRUTH_REORDER), 1);
    rig_step(rig, t, &o);
    ck_assert_int_eq(o.state, RIG_SUP_TRACKING);
    /* silence: the watchdog stops the rig after truth_timeout */
    int64_t t_fault = -1;
    for (t += 4000; t < 3000000; t += 4000) {
        rig_step(rig, t, &o);
        if (o.fault != RIG_FAULT_NONE) {
            ck_assert_int_eq(o.fault, RIG_FAULT_INPUT_STALE);
            t_fault = t;
        }
    }
    ck_assert_int_ge(t_fault, 0);
    ck_assert_double_le((double)(t_fault - 1000000) * 1e-6, cfg.sup.truth_timeout + 0.005);
    ck_assert_int_eq(o.state, RIG_SUP_SAFE);
    /* latched: fresh truth does not move anything */
    double q_hold[2][6];
    memcpy(q_hold, o.q_cmd, sizeof q_hold);
    for (int k = 0; k < 100; k++, t += 4000) {
        if (t % 10000 == 0) {
            rig_script_truth(&sc, t, &tr);
            rig_set_truth(rig, &tr);
        }
        rig_step(rig, t, &o);
        ck_assert_int_eq(o.state, RIG_SUP_SAFE);
        ck_assert(memcmp(q_hold, o.q_cmd, sizeof q_hold) == 0);
    }
    /* reset: aligns back (in HOLD, E returns to its place relative to G) and tracks */
    ck_assert_int_eq(rig_reset(rig), 0);
    int tracking_again = 0;
    for (int k = 0; k < 5000 && !tracking_again; k++, t += 4000) {
        if (t % 10000 == 0) {
            rig_script_truth(&sc, t, &tr);
            ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_OK);
        }
        rig_step(rig, t, &o);
        ck_assert_int_eq(o.fault, RIG_FAULT_NONE);
        tracking_again = o.state == RIG_SUP_TRACKING;
    }
    ck_assert(tracking_again);
    ck_assert_double_le(o.track_err_m, 1e-3);
    rig_destroy(rig);
}
END_TEST

START_TEST(test_jump_faults)
{
    rig_config_t cfg;
    load_default(&cfg);
    rig_script_t sc = rig_script_default(&cfg);
    rig_t *rig = rig_create(&cfg);
    rig_truth_t tr;
    rig_out_t o;
    int64_t t = 0;
    for (; t < 200000; t += 4000) {
        if (t % 10000 == 0) {
            rig_script_truth(&sc, t, &tr);
            rig_set_truth(rig, &tr);
        }
        rig_step(rig, t, &o);
    }
    rig_script_truth(&sc, t, &tr);
    tr.rt_I.z += 0.05;
    ck_assert_int_eq(rig_set_truth(rig, &tr), RIG_TRUTH_JUMP);
    rig_step(rig, t, &o);
    ck_assert_int_eq(o.fault, RIG_FAULT_JUMP);
    ck_assert_int_eq(o.state, RIG_SUP_SAFE);
    ck_assert_int_eq(rig_truth_rejects(rig, RIG_TRUTH_JUMP), 1);
    rig_destroy(rig);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rig");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_config_default);
    tcase_add_test(tc, test_config_errors);
    tcase_add_test(tc, test_map_invariant);
    tcase_add_test(tc, test_servo_delay_exact);
    tcase_add_test(tc, test_servo_first_order);
    tcase_add_test(tc, test_servo_limits);
    tcase_add_test(tc, test_equivalence_zero_delay);
    tcase_add_test(tc, test_error_grows_with_delay);
    tcase_add_test(tc, test_truth_rejects_and_watchdog);
    tcase_add_test(tc, test_jump_faults);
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
