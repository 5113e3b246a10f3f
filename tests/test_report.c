/* Run report: the core against independent computations on synthetic runs
 * (invariants, relative pose from truth, camera error, estimates per method,
 * JSON), and hil-report end to end on good, damaged
 * and hostile logs (figures are PNG and PDF; exit codes). */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/hil_math.h"
#include "common/hil_rand.h"
#include "report/report.h"
#include "testlog.h"
#include "testproc.h"
#include "campaign/campaign.h"

static hil_plant_truth_t truth_at(double t)
{
    hil_plant_truth_t m;
    memset(&m, 0, sizeof m);
    m.utime = (int64_t)llround(t * 1e6);
    /* centroid drifts along x by 1e-6 t^2, angular momentum along z by 1e-3 t */
    m.com_I[0] = 1.0 + 1e-6 * t * t;
    m.com_I[1] = -2.0;
    m.h_ang_I[2] = 0.5 + 1e-3 * t;
    m.p_lin_I[1] = 1e-8 * sin(t);
    m.q_IB[0] = m.q_IE[0] = m.q_IT[0] = 1.0;
    return m;
}

/* Not inlined: GCC 12 then sees open_memstream's buffer as dangling.
 * json: 0 the summary, 1 the JSON, 2 the brief. */
__attribute__((noinline)) static char *summary_of(const report_t *r, int json)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (json == 2)
        report_print_brief(r, f);
    else if (json)
        report_write_json(r, f);
    else
        report_print_summary(r, f);
    fclose(f);
    return buf;
}

START_TEST(invariants_from_truth)
{
    report_t *r = report_create();
    ck_assert(isnan(report_com_drift(r)));
    double pmax = 0.0;
    for (int k = 0; k <= 1000; k++) {
        double t = 0.01 * k;
        hil_plant_truth_t m = truth_at(t);
        report_count(r, "PLANT_TRUTH", m.utime, 1);
        report_add_truth(r, &m);
        pmax = fmax(pmax, fabs(m.p_lin_I[1]));
    }
    ck_assert_double_eq_tol(report_com_drift(r), 1e-6 * 100.0, 1e-15);
    ck_assert_double_eq_tol(report_angular_momentum_drift(r), 1e-3 * 10.0, 1e-12);
    ck_assert_double_eq_tol(report_max_linear_momentum(r), pmax, 1e-20);
    char *s = summary_of(r, 0);
    ck_assert_ptr_nonnull(strstr(s, "1001 msgs"));
    ck_assert_ptr_nonnull(strstr(s, "100.0 Hz"));
    ck_assert_ptr_nonnull(strstr(s, "com_drift_m: 1.000e-04"));
    free(s);
    report_destroy(r);
}
END_TEST

/* Regression (issue 7, defect 6): all-NaN truth printed com_drift_m: -1. */
START_TEST(all_nan_truth_is_not_a_number)
{
    report_t *r = report_create();
    for (int k = 0; k < 20; k++) {
        hil_plant_truth_t m = truth_at(0.01 * k);
        m.com_I[0] = m.h_ang_I[2] = m.p_lin_I[1] = NAN;
        report_add_truth(r, &m);
    }
    ck_assert(isnan(report_com_drift(r)));
    ck_assert(isnan(report_angular_momentum_drift(r)));
    char *s = summary_of(r, 0);
    ck_assert_ptr_null(strstr(s, "-1"));
    ck_assert_ptr_nonnull(strstr(s, "com_drift_m: n/a"));
    free(s);
    s = summary_of(r, 1);
    ck_assert_ptr_nonnull(strstr(s, "\"com_drift_m\": null"));
    free(s);
    report_destroy(r);
}
END_TEST

static hil_quat_t rand_quat(hil_rand_t *st)
{
    hil_quat_t q = {hil_rand_normal(st), hil_rand_normal(st), hil_rand_normal(st), hil_rand_normal(st)};
    return hil_quat_normalize(q);
}
static hil_vec3_t rand_v3(hil_rand_t *st, double scale)
{
    return hil_v3(scale * hil_rand_normal(st), scale * hil_rand_normal(st), scale * hil_rand_normal(st));
}
static hil_xform_t rand_xform(hil_rand_t *st, double scale)
{
    hil_xform_t T = {hil_quat_to_mat3(rand_quat(st)),
                     hil_v3(scale * hil_rand_normal(st), scale * hil_rand_normal(st), scale * hil_rand_normal(st))};
    return T;
}

/* Fig. 7's truth: G relative to E from E's pose, the target's pose and the
 * scenario's T_TG, against T_EG built first and composed the other way. */
START_TEST(relative_pose_from_truth_matches_composition)
{
    hil_rand_t st;
    hil_rand_seed(&st, 0x5eed0001, 0);
    for (int trial = 0; trial < 500; trial++) {
        report_scene_t sc = {0};
        sc.have_capture = 1;
        sc.T_TG = rand_xform(&st, 0.5);
        hil_xform_t T_IE = rand_xform(&st, 2.0);
        /* A relative pose of up to ~0.5 m and any angle below pi. */
        hil_vec3_t axis = hil_v3_normalize(hil_v3(hil_rand_normal(&st), hil_rand_normal(&st), hil_rand_normal(&st)));
        double chi = 3.0 * hil_rand_uniform(&st);
        hil_xform_t T_EG = {hil_quat_to_mat3(hil_quat_from_axis_angle(axis, chi)),
                            hil_v3(0.3 * hil_rand_normal(&st), 0.3 * hil_rand_normal(&st), 0.3 * hil_rand_normal(&st))};
        hil_xform_t T_IG = hil_xform_mul(T_IE, T_EG);
        hil_xform_t T_IT = hil_xform_mul(T_IG, hil_xform_inverse(sc.T_TG));
        hil_plant_truth_t m = truth_at(1.0);
        hil_v3_store(T_IE.p, m.pe_I);
        hil_quat_store(hil_mat3_to_quat(T_IE.R), m.q_IE);
        hil_v3_store(T_IT.p, m.rt_I);
        hil_quat_store(hil_mat3_to_quat(T_IT.R), m.q_IT);
        report_t *r = report_create();
        report_set_scene(r, &sc);
        report_add_truth(r, &m);
        ck_assert_double_eq_tol(report_final_dP(r), hil_v3_norm(T_EG.p), 1e-12);
        ck_assert_double_eq_tol(report_final_dPhi(r), chi, 1e-9);
        report_destroy(r);
    }
}
END_TEST

/* Camera error: a measurement off the rig's pose by a known offset is
 * reported with that offset, and against space truth through the frames. */
/* The camera renders the rig at mid-exposure, between two 4 ms RIG_STATE
 * samples: its error is taken against the rig interpolated at the stamp.
 * The mockup moves at 0.1 m/s and turns at 0.5 rad/s about a fixed axis
 * (linear and great-arc interpolation are exact for that): the error is
 * the offset alone, where the sample before the stamp would add 0.2 mm. */
START_TEST(camera_error_at_the_stamp_between_rig_samples)
{
    hil_rand_t st;
    hil_rand_seed(&st, 0x5eed0003, 0);
    for (int trial = 0; trial < 10; trial++) {
        report_t *r = report_create();
        hil_xform_t T_LC = rand_xform(&st, 1.0), T_LM0 = rand_xform(&st, 1.0);
        hil_vec3_t v = hil_v3_scale(hil_v3_normalize(rand_v3(&st, 1.0)), 0.1);
        hil_vec3_t w = hil_v3_scale(hil_v3_normalize(rand_v3(&st, 1.0)), 0.5);
        hil_vec3_t off = rand_v3(&st, 0.002);
        int64_t next_cam = 2000;
        for (int64_t t = 0; t <= 2000000; t += 4000) {
            double ts = (double)t * 1e-6;
            hil_xform_t T_LM = hil_xform(hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(w, ts))), T_LM0.R),
                                         hil_v3_add(T_LM0.p, hil_v3_scale(v, ts)));
            hil_rig_state_t rs;
            memset(&rs, 0, sizeof rs);
            rs.utime = t;
            hil_v3_store(T_LC.p, rs.p_LC);
            hil_quat_store(hil_mat3_to_quat(T_LC.R), rs.q_LC);
            hil_v3_store(T_LM.p, rs.p_LM);
            hil_quat_store(hil_mat3_to_quat(T_LM.R), rs.q_LM);
            report_add_rig_state(r, &rs);
            for (; next_cam < t; next_cam += 250000) { /* stamps 2 ms after a sample, once the next one is in */
                double tc = (double)next_cam * 1e-6;
                hil_xform_t T_LMc = hil_xform(hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(w, tc))), T_LM0.R),
                                              hil_v3_add(T_LM0.p, hil_v3_scale(v, tc)));
                hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(T_LC), T_LMc);
                hil_camera_pose_t c;
                memset(&c, 0, sizeof c);
                c.utime = next_cam;
                c.status = HIL_CAMERA_POSE_T_STATUS_OK;
                hil_v3_store(hil_v3_add(T_CM.p, off), c.p_CM);
                hil_quat_store(hil_mat3_to_quat(T_CM.R), c.q_CM);
                report_add_camera(r, &c);
            }
        }
        char *s = summary_of(r, 0);
        const char *p = strstr(s, "pos_err_rms_mm (vs rig): ");
        ck_assert_ptr_nonnull(p);
        double rms = atof(p + strlen("pos_err_rms_mm (vs rig): "));
        ck_assert_double_eq_tol(rms, hil_v3_norm(off) * 1e3, 2e-3);
        free(s);
        report_destroy(r);
    }
}
END_TEST

START_TEST(camera_error_against_rig_and_truth)
{
    hil_rand_t st;
    hil_rand_seed(&st, 0x5eed0002, 0);
    report_scene_t sc = {0};
    sc.have_capture = sc.have_frames = 1;
    sc.T_TG = rand_xform(&st, 0.5);
    sc.T_EC = rand_xform(&st, 0.2);
    sc.T_GM = rand_xform(&st, 0.1);
    report_t *r = report_create();
    report_set_scene(r, &sc);
    hil_vec3_t off = hil_v3(0.001, -0.002, 0.0005);
    for (int k = 0; k < 50; k++) {
        double t = 0.25 * k;
        hil_xform_t T_LC = rand_xform(&st, 1.0), T_LM = rand_xform(&st, 1.0);
        hil_rig_state_t rs;
        memset(&rs, 0, sizeof rs);
        rs.utime = (int64_t)llround((t - 0.004) * 1e6);
        hil_v3_store(T_LC.p, rs.p_LC);
        hil_quat_store(hil_mat3_to_quat(T_LC.R), rs.q_LC);
        hil_v3_store(T_LM.p, rs.p_LM);
        hil_quat_store(hil_mat3_to_quat(T_LM.R), rs.q_LM);
        report_add_rig_state(r, &rs);
        /* Space truth with the same relative pose as the rig's. */
        hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(T_LC), T_LM);
        hil_xform_t T_IE = rand_xform(&st, 2.0);
        hil_xform_t T_IG = hil_xform_mul(hil_xform_mul(hil_xform_mul(T_IE, sc.T_EC), T_CM), hil_xform_inverse(sc.T_GM));
        hil_xform_t T_IT = hil_xform_mul(T_IG, hil_xform_inverse(sc.T_TG));
        hil_plant_truth_t m = truth_at(t - 0.002);
        hil_v3_store(T_IE.p, m.pe_I);
        hil_quat_store(hil_mat3_to_quat(T_IE.R), m.q_IE);
        hil_v3_store(T_IT.p, m.rt_I);
        hil_quat_store(hil_mat3_to_quat(T_IT.R), m.q_IT);
        report_add_truth(r, &m);
        hil_camera_pose_t c;
        memset(&c, 0, sizeof c);
        c.utime = (int64_t)llround(t * 1e6);
        c.status = HIL_CAMERA_POSE_T_STATUS_OK;
        hil_v3_store(hil_v3_add(T_CM.p, off), c.p_CM);
        hil_quat_store(hil_mat3_to_quat(T_CM.R), c.q_CM);
        report_add_camera(r, &c);
    }
    char *s = summary_of(r, 0);
    double rms = NAN, e2e = NAN, bx = NAN;
    const char *p = strstr(s, "pos_err_rms_mm (vs rig): ");
    ck_assert_ptr_nonnull(p);
    rms = atof(p + strlen("pos_err_rms_mm (vs rig): "));
    p = strstr(s, "pos_err_rms_mm (vs space truth): ");
    ck_assert_ptr_nonnull(p);
    e2e = atof(p + strlen("pos_err_rms_mm (vs space truth): "));
    p = strstr(s, "pos_bias_mm x: ");
    ck_assert_ptr_nonnull(p);
    bx = atof(p + strlen("pos_bias_mm x: "));
    ck_assert_double_eq_tol(rms, hil_v3_norm(off) * 1e3, 2e-3);
    ck_assert_double_eq_tol(e2e, hil_v3_norm(off) * 1e3, 2e-3);
    ck_assert_double_eq_tol(bx, 1.0, 2e-3);
    free(s);
    report_destroy(r);
}
END_TEST

/* Estimates of two methods: final values, errors per method, capture time
 * and the JSON keys scripts read. */
START_TEST(estimates_per_method_and_json)
{
    report_t *r = report_create();
    const double b0[3] = {0.539, 0.005, 0.813};
    report_set_truth(r, 648.0, b0);
    for (int k = 0; k <= 100; k++) {
        for (int method = 0; method < 2; method++) {
            hil_mass_estimate_t e;
            memset(&e, 0, sizeof e);
            e.utime = (int64_t)k * 250000;
            e.method = (int8_t)method;
            e.in_use = method == 1;
            e.m0 = 648.0 + (method ? 2.0 : 32.0) * exp(-0.1 * k);
            e.b0_B[0] = b0[0] + 0.001 * method;
            e.b0_B[1] = b0[1];
            e.b0_B[2] = b0[2] - 0.002;
            e.sigma_m0 = 5.0;
            report_add_estimate(r, &e);
        }
        hil_controller_status_t c;
        memset(&c, 0, sizeof c);
        c.utime = (int64_t)k * 250000;
        c.mode = k >= 80 ? HIL_CONTROLLER_STATUS_T_MODE_CAPTURED : HIL_CONTROLLER_STATUS_T_MODE_APPROACH;
        report_add_controller(r, &c);
    }
    /* the headline is the estimate at the CAPTURED decision (k = 80), not the log's last */
    ck_assert_double_eq_tol(report_headline_time(r), 20.0, 1e-9);
    ck_assert_double_eq_tol(report_final_m0(r, 0), 648.0 + 32.0 * exp(-8.0), 1e-9);
    ck_assert_double_eq_tol(report_final_m0(r, 1), 648.0 + 2.0 * exp(-8.0), 1e-9);
    ck_assert(isnan(report_final_m0(r, 2)));
    ck_assert(report_captured(r));
    ck_assert_double_eq_tol(report_capture_time(r), 20.0, 1e-9);
    char *j = summary_of(r, 1);
    const char *keys[] = {"\"captured\": true",
                          "\"capture_time_s\": 20",
                          "\"final_dP_m\": null",
                          "\"m0_true_kg\": 648",
                          "\"m0_est_kg\": {\"paper\": ",
                          "\"rls\": ",
                          "\"b0_err_m\": {",
                          "\"sim_s\": 25",
                          "\"rtf\": null",
                          "\"rejects\": 0",
                          "\"faults\": 0",
                          "\"method_in_use\": \"rls\""};
    for (size_t i = 0; i < G_N_ELEMENTS(keys); i++)
        ck_assert_msg(strstr(j, keys[i]), "JSON lacks %s:\n%s", keys[i], j);
    /* b0 error of rls: +1 mm, 0, -2 mm, in metres */
    const char *b = strstr(j, "\"b0_err_m\": {");
    ck_assert_ptr_nonnull(b);
    const char *rb = strstr(b, "\"rls\": [");
    ck_assert_ptr_nonnull(rb);
    double x, y, z;
    ck_assert_int_eq(sscanf(rb + strlen("\"rls\": ["), "%lf, %lf, %lf", &x, &y, &z), 3);
    ck_assert_double_eq_tol(x, 0.001, 1e-9);
    ck_assert_double_eq_tol(y, 0.0, 1e-9);
    ck_assert_double_eq_tol(z, -0.002, 1e-9);
    free(j);
    report_destroy(r);
}
END_TEST

/* "key": {"sub": "value"} of the JSON summary into out; 0, or -1. */
static int json_method_string(const char *json, const char *key, const char *sub, char *out, size_t n)
{
    char *pat = g_strdup_printf("\"%s\": {", key);
    const char *p = strstr(json, pat);
    g_free(pat);
    const char *end = p ? strchr(p, '}') : NULL;
    if (!end)
        return -1;
    char *obj = g_strndup(p, (gsize)(end - p));
    char *spat = g_strdup_printf("\"%s\": \"", sub);
    const char *q = strstr(obj, spat);
    int rc = -1;
    if (q) {
        q += strlen(spat);
        const char *e = strchr(q, '"');
        if (e) {
            g_strlcpy(out, q, MIN(n, (size_t)(e - q + 1)));
            rc = 0;
        }
    }
    g_free(spat);
    g_free(obj);
    return rc;
}

/* The line of text that starts with prefix (after leading blanks), or NULL;
 * g_free() it. */
static char *line_starting(const char *text, const char *prefix)
{
    char **lines = g_strsplit(text, "\n", -1);
    char *found = NULL;
    for (int i = 0; lines[i] && !found; i++)
        if (g_str_has_prefix(g_strchug(lines[i]), prefix))
            found = g_strdup(lines[i]);
    g_strfreev(lines);
    return found;
}

static int count_of(const char *text, const char *needle)
{
    int n = 0;
    for (const char *p = strstr(text, needle); p; p = strstr(p + 1, needle))
        n++;
    return n;
}

/* Expected |v - want| within the JSON's 9 significant digits; NaN = none. */
static void check_value(double got, double want, const char *what, const char *method)
{
    if (isnan(want))
        ck_assert_msg(isnan(got), "%s of %s: %g, expected none", what, method, got);
    else
        ck_assert_msg(fabs(got - want) <= 1e-7 * fabs(want) + 1e-12, "%s of %s: %.12g, expected %.12g", what, method,
                      got, want);
}

/* The final estimate of each method against its own sigma: errors of a
 * drawn number of sigmas (below 3 or above 3, and sometimes no sigma at
 * all), sigma / CRB for a drawn efficiency or no bound; z, efficiency and
 * the verdict against the same computed here, and the figure CSV carries
 * the sigmas and bounds given. */
#define M_M 109.0 /* kg, the arm's mass the messages' gamma assume */
START_TEST(estimates_against_their_own_sigma)
{
    static const char *const names[] = {"paper", "rls", "integral"};
    hil_rand_t st;
    hil_rand_seed(&st, 0x5eed0008, 0);
    int seen_inconsistent = 0, seen_consistent = 0, seen_none = 0;
    for (int trial = 0; trial < 40; trial++) {
        report_t *r = report_create();
        double m0 = 300.0 + 600.0 * hil_rand_uniform(&st);
        double b0[3] = {0.5 * hil_rand_normal(&st), 0.5 * hil_rand_normal(&st), 0.5 * hil_rand_normal(&st)};
        report_set_truth(r, m0, b0);
        /* per method and component (m0 kg, b0 x, y, z m): what the last message says */
        double est[3][4], sig[3][4], crb[3][4];
        double want_z[3][4], want_eff[3][4], want_sig_csv[3][4], want_crb_csv[3][4], sig_gamma[3] = {0.0, 0.0, 0.0};
        const char *want_verdict[3];
        int n_inconsistent = 0;
        for (int k = 0; k < 3; k++) {
            int bad = 0, missing = 0;
            for (int i = 0; i < 4; i++) {
                double truth = i ? b0[i - 1] : m0;
                double u = hil_rand_uniform(&st);
                sig[k][i] = (i ? 1e-3 : 1.0) * (1.0 + 40.0 * hil_rand_uniform(&st));
                if (u < 0.15)
                    sig[k][i] = u < 0.05 ? 0.0 : -1.0; /* none (yet) */
                /* |error| of 0..2.9 sigma or 3.1..8 sigma, either sign */
                double nz =
                    hil_rand_uniform(&st) < 0.7 ? 2.9 * hil_rand_uniform(&st) : 3.1 + 4.9 * hil_rand_uniform(&st);
                double s = sig[k][i] > 0 ? sig[k][i] : (i ? 1e-2 : 10.0);
                est[k][i] = truth + (hil_rand_uniform(&st) < 0.5 ? -nz : nz) * s;
                double v = hil_rand_uniform(&st);
                crb[k][i] = v < 0.3 ? (v < 0.15 ? 0.0 : -1.0) : s / (1.0 + 3.0 * hil_rand_uniform(&st));
                double err = est[k][i] - truth;
                int has = sig[k][i] > 0;
                want_z[k][i] = has ? err / sig[k][i] : NAN;
                if (!i && has && k != 0) {
                    /* m0's z is in gamma = -1/(m0 + M_m) (the paper method's
                     * message below carries no sigma_gamma: err / sigma) */
                    double g = -1.0 / (est[k][0] + M_M), g_true = -1.0 / (truth + M_M);
                    sig_gamma[k] = sig[k][0] * g * g;
                    want_z[k][0] = (g - g_true) / sig_gamma[k];
                }
                want_eff[k][i] = has && crb[k][i] > 0 ? sig[k][i] / crb[k][i] : NAN;
                want_sig_csv[k][i] = has ? sig[k][i] * (i ? 1e3 : 1.0) : NAN;
                want_crb_csv[k][i] = crb[k][i] > 0 ? crb[k][i] * (i ? 1e3 : 1.0) : NAN;
                bad |= has && fabs(want_z[k][i]) > 3.0;
                missing |= !has;
            }
            want_verdict[k] = bad ? "INCONSISTENT" : (missing ? "no sigma" : "consistent");
            n_inconsistent += bad;
            seen_inconsistent += bad;
            seen_consistent += !bad && !missing;
            seen_none += !bad && missing;
        }
        /* Earlier messages of other values first: only the last one counts. */
        for (int step = 0; step <= 6; step++) {
            for (int k = 0; k < 3; k++) {
                hil_mass_estimate_t e;
                memset(&e, 0, sizeof e);
                e.utime = (int64_t)step * 250000;
                e.method = (int8_t)k;
                e.in_use = k == 2;
                int last = step == 6;
                e.m0 = last ? est[k][0] : m0 + 100.0 * hil_rand_normal(&st);
                e.sigma_m0 = last ? sig[k][0] : (step < 2 ? -1.0 : 3.0);
                e.gamma = -1.0 / (e.m0 + M_M);
                e.sigma_gamma =
                    last && sig_gamma[k] > 0.0 ? sig_gamma[k] : (step < 2 || k == 0 ? -1.0 : 3.0 * e.gamma * e.gamma);
                e.crb_m0 = last ? crb[k][0] : 0.5;
                for (int a = 0; a < 3; a++) {
                    e.b0_B[a] = last ? est[k][1 + a] : b0[a] + 0.1 * hil_rand_normal(&st);
                    e.sigma_b0_B[a] = last ? sig[k][1 + a] : (step < 2 ? -1.0 : 1e-3);
                    e.crb_b0_B[a] = last ? crb[k][1 + a] : 1e-4;
                }
                report_add_estimate(r, &e);
            }
        }

        char *j = summary_of(r, 1);
        char *brief = summary_of(r, 2);
        char *text = summary_of(r, 0);
        for (int k = 0; k < 3; k++) {
            check_value(campaign_json_number(j, "z_m0", names[k], -1), want_z[k][0], "z_m0", names[k]);
            check_value(campaign_json_number(j, "efficiency_m0", names[k], -1), want_eff[k][0], "efficiency_m0",
                        names[k]);
            check_value(campaign_json_number(j, "crb_m0_kg", names[k], -1), crb[k][0] > 0 ? crb[k][0] : NAN,
                        "crb_m0_kg", names[k]);
            check_value(campaign_json_number(j, "sigma_m0_kg", names[k], -1), sig[k][0] > 0 ? sig[k][0] : NAN,
                        "sigma_m0_kg", names[k]);
            for (int a = 0; a < 3; a++) {
                check_value(campaign_json_number(j, "z_b0", names[k], a), want_z[k][1 + a], "z_b0", names[k]);
                check_value(campaign_json_number(j, "efficiency_b0", names[k], a), want_eff[k][1 + a], "efficiency_b0",
                            names[k]);
                check_value(campaign_json_number(j, "crb_b0_m", names[k], a), crb[k][1 + a] > 0 ? crb[k][1 + a] : NAN,
                            "crb_b0_m", names[k]);
                check_value(campaign_json_number(j, "b0_err_m", names[k], a), est[k][1 + a] - b0[a], "b0_err_m",
                            names[k]);
            }
            char verdict[32];
            ck_assert_int_eq(json_method_string(j, "consistency", names[k], verdict, sizeof verdict), 0);
            ck_assert_str_eq(verdict, want_verdict[k]);
            /* the brief's line of the method and the summary's table row */
            char *key = g_strdup_printf("consistency %s ", names[k]);
            char *line = line_starting(brief, key);
            ck_assert_msg(line, "brief lacks \"%s\":\n%s", key, brief);
            ck_assert_msg(strstr(line, want_verdict[k]), "%s, expected %s", line, want_verdict[k]);
            g_free(line);
            g_free(key);
            key = g_strdup_printf("%s ", names[k]);
            line = NULL;
            const char *tab = strstr(text, "estimates against their own sigma");
            ck_assert_ptr_nonnull(tab);
            line = line_starting(tab, key);
            ck_assert_ptr_nonnull(line);
            ck_assert_msg(g_str_has_suffix(line, want_verdict[k]), "%s, expected %s", line, want_verdict[k]);
            g_free(line);
            g_free(key);
        }
        ck_assert_int_eq(count_of(brief, "INCONSISTENT"), n_inconsistent);
        ck_assert_int_eq(count_of(text, "  INCONSISTENT\n"), n_inconsistent);
        ck_assert_int_eq(count_of(j, "\"INCONSISTENT\""), n_inconsistent);
        free(j);
        free(brief);
        free(text);

        /* The figure's CSV carries the sigmas and bounds of the last message. */
        if (trial < 3) {
            char *dir = tp_dir_new("hil-report-fig8");
            ck_assert_int_eq(report_write_figures(r, dir), 1);
            for (int k = 0; k < 3; k++) {
                char *csv = g_strdup_printf("%s/fig8_estimation_%s.csv", dir, names[k]);
                gchar *all = NULL;
                ck_assert(g_file_get_contents(csv, &all, NULL, NULL));
                char **lines = g_strsplit(g_strstrip(all), "\n", -1);
                guint nl = g_strv_length(lines);
                ck_assert_uint_eq(nl, 1 + 7);
                char **head = g_strsplit(lines[0], ",", -1), **last = g_strsplit(lines[nl - 1], ",", -1);
                ck_assert_uint_eq(g_strv_length(head), g_strv_length(last));
                static const char *const sig_cols[] = {"sigma_m0_kg", "sigma_b0x_mm", "sigma_b0y_mm", "sigma_b0z_mm"};
                static const char *const crb_cols[] = {"crb_m0_kg", "crb_b0x_mm", "crb_b0y_mm", "crb_b0z_mm"};
                static const char *const err_cols[] = {"dm0_kg", "db0x_mm", "db0y_mm", "db0z_mm"};
                for (int i = 0; i < 4; i++) {
                    int cs = -1, cc = -1, ce = -1;
                    for (int c = 0; head[c]; c++) {
                        cs = strcmp(head[c], sig_cols[i]) ? cs : c;
                        cc = strcmp(head[c], crb_cols[i]) ? cc : c;
                        ce = strcmp(head[c], err_cols[i]) ? ce : c;
                    }
                    ck_assert_msg(cs >= 0 && cc >= 0 && ce >= 0, "%s lacks %s, %s or %s", csv, sig_cols[i], crb_cols[i],
                                  err_cols[i]);
                    check_value(g_ascii_strtod(last[cs], NULL), want_sig_csv[k][i], sig_cols[i], names[k]);
                    check_value(g_ascii_strtod(last[cc], NULL), want_crb_csv[k][i], crb_cols[i], names[k]);
                    double truth = i ? b0[i - 1] : m0;
                    check_value(g_ascii_strtod(last[ce], NULL), (est[k][i] - truth) * (i ? 1e3 : 1.0), err_cols[i],
                                names[k]);
                }
                /* m0's lower side: a third of m0 - m0(gamma - 3 sigma_gamma), computed here */
                int cb = -1;
                for (int c = 0; head[c]; c++)
                    cb = strcmp(head[c], "sigma_m0_below_kg") ? cb : c;
                ck_assert_int_eq(cb, 16);
                double g = -1.0 / (est[k][0] + M_M), sg = sig_gamma[k];
                double want_below =
                    sg > 0.0 && sig[k][0] > 0.0 ? (est[k][0] - (-1.0 / (g - 3.0 * sg) - M_M)) / 3.0 : NAN;
                check_value(g_ascii_strtod(last[cb], NULL), want_below, "sigma_m0_below_kg", names[k]);
                g_strfreev(head);
                g_strfreev(last);
                g_strfreev(lines);
                g_free(all);
                g_free(csv);
            }
            /* the script draws each band from those columns */
            char *gp = NULL;
            char *gpath = g_build_filename(dir, "fig8_estimation.gp", NULL);
            ck_assert(g_file_get_contents(gpath, &gp, NULL, NULL));
            /* m0's band is wider above: its lower side from sigma_m0_below_kg (column 17) */
            ck_assert_msg(strstr(gp, "using 1:($2-3*$17):($2+3*$6) with filledcurves"), "%s", gp);
            ck_assert_msg(strstr(gp, "using 1:($5-3*$9):($5+3*$9) with filledcurves"), "%s", gp);
            g_free(gp);
            g_free(gpath);
            tp_dir_remove(dir);
        }
        report_destroy(r);
    }
    /* the draws covered every verdict */
    ck_assert_int_gt(seen_inconsistent, 0);
    ck_assert_int_gt(seen_consistent, 0);
    ck_assert_int_gt(seen_none, 0);
}
END_TEST

static int file_starts_with(const char *dir, const char *name, const void *sig, size_t n)
{
    char *p = g_build_filename(dir, name, NULL);
    unsigned char b[16];
    FILE *f = fopen(p, "rb");
    g_free(p);
    if (!f)
        return 0;
    size_t got = fread(b, 1, n, f);
    fclose(f);
    return got == n && memcmp(b, sig, n) == 0;
}

START_TEST(figures_are_png_pdf_csv_gp_and_only_for_present_data)
{
    char *dir = tp_dir_new("hil-report-fig");
    report_t *r = report_create();
    const double b0[3] = {0.539, 0.005, 0.813};
    report_set_truth(r, 648.0, b0);
    for (int k = 0; k < 50; k++) {
        hil_plant_truth_t m = truth_at(0.1 * k);
        report_add_truth(r, &m);
        hil_mass_estimate_t e;
        memset(&e, 0, sizeof e);
        e.utime = m.utime;
        e.m0 = 680.0 - 0.5 * k;
        e.b0_B[0] = 0.5;
        e.b0_B[2] = 0.8;
        report_add_estimate(r, &e);
    }
    int n = report_write_figures(r, dir);
    /* truth gives carrier_rate and invariants; the estimates fig8 */
    ck_assert_int_eq(n, 3);
    static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    const char *figs[] = {"carrier_rate", "invariants", "fig8_estimation"};
    for (size_t i = 0; i < G_N_ELEMENTS(figs); i++) {
        char *f = g_strdup_printf("%s.png", figs[i]);
        ck_assert_msg(file_starts_with(dir, f, png, 8), "%s is not a PNG", f);
        g_free(f);
        f = g_strdup_printf("%s.pdf", figs[i]);
        ck_assert_msg(file_starts_with(dir, f, "%PDF", 4), "%s is not a PDF", f);
        g_free(f);
        f = g_strdup_printf("%s.gp", figs[i]);
        ck_assert_msg(file_starts_with(dir, f, "# ", 2), "%s is not a script", f);
        g_free(f);
    }
    ck_assert(file_starts_with(dir, "fig8_estimation_paper.csv", "t_s,dm0_kg", 10));
    char *absent = g_build_filename(dir, "fig7_closed_loop.png", NULL);
    ck_assert(!g_file_test(absent, G_FILE_TEST_EXISTS));
    g_free(absent);
    ck_assert_int_eq(report_write_figures(r, "/nonexistent-dir"), -1);
    report_destroy(r);
    tp_dir_remove(dir);
}
END_TEST

/* ---- hil-report end to end -------------------------------------------------------- */

/* Run hil-report with args in dir; its exit status (-1: killed after 60 s). */
static int run_report(const char *dir, const char *tag, const char *const *args)
{
    pid_t pid = tp_spawn(dir, tag, "hil-report", args);
    return tp_wait(pid, 60 * 1000000LL, NULL);
}

START_TEST(report_process_exit_codes)
{
    char *dir = tp_dir_new("hil-report-e2e");
    char *good = g_build_filename(dir, "good.lcmlog", NULL);
    lcm_eventlog_t *log = lcm_eventlog_create(good, "w");
    for (int k = 0; k < 300; k++) {
        hil_plant_truth_t m = truth_at(0.01 * k);
        m.seq = k;
        testlog_truth(log, &m);
    }
    lcm_eventlog_destroy(log);
    char *out = g_build_filename(dir, "out", NULL);
    const char *a1[] = {good, "--out", out, NULL};
    ck_assert_int_eq(run_report(dir, "good", a1), 0);
    char *png = g_build_filename(out, "invariants.png", NULL);
    ck_assert(g_file_test(png, G_FILE_TEST_EXISTS));
    g_free(png);

    /* Truncated mid-event: exit 3, the summary names the damage. */
    gchar *all = NULL;
    gsize len = 0;
    ck_assert(g_file_get_contents(good, &all, &len, NULL));
    char *cut = g_build_filename(dir, "cut.lcmlog", NULL);
    ck_assert(g_file_set_contents(cut, all, (gssize)(len * 2 / 3 + 7), NULL));
    const char *a2[] = {cut, NULL};
    ck_assert_int_eq(run_report(dir, "cut", a2), 3);
    char *o = tp_read(dir, "cut", "out");
    ck_assert_ptr_nonnull(strstr(o, "DAMAGED at byte"));
    g_free(o);

    /* Not a log, and an empty file: exit 2. */
    char *junk = g_build_filename(dir, "junk.lcmlog", NULL);
    ck_assert(g_file_set_contents(junk, "this is not an lcm log at all, just some text\n", -1, NULL));
    const char *a3[] = {junk, NULL};
    ck_assert_int_eq(run_report(dir, "junk", a3), 2);
    ck_assert(g_file_set_contents(junk, "", 0, NULL));
    ck_assert_int_eq(run_report(dir, "empty", a3), 2);

    /* Regression (issue 7, defect 6): finite +-1e308 values once hung the
     * report; it must end, figures drawn or a clear gnuplot failure. */
    char *huge = g_build_filename(dir, "huge.lcmlog", NULL);
    log = lcm_eventlog_create(huge, "w");
    for (int k = 0; k < 2; k++) {
        hil_plant_truth_t m = truth_at(0.01 * k);
        m.omega0_B[0] = k ? -1e308 : 1e308;
        testlog_truth(log, &m);
    }
    lcm_eventlog_destroy(log);
    const char *a4[] = {huge, "--out", out, NULL};
    int rc = run_report(dir, "huge", a4);
    ck_assert_msg(rc == 0 || rc == 1, "exit %d", rc);

    /* Regression: a header with datalen 0x7fffffff once crashed the report;
     * now that event is skipped as damage and the rest is read (exit 3). */
    gchar *copy = g_memdup2(all, len);
    uint8_t *h = (uint8_t *)copy; /* first event's header */
    h[24] = 0x7f;
    h[25] = h[26] = h[27] = 0xff;
    ck_assert(g_file_set_contents(cut, copy, (gssize)len, NULL));
    ck_assert_int_eq(run_report(dir, "segv", a2), 3);
    o = tp_read(dir, "segv", "out");
    ck_assert_ptr_nonnull(strstr(o, "299 msgs"));
    g_free(o);
    g_free(copy);

    /* A run directory whose manifest says the run crashed: the report says so
     * (text, brief, JSON); one that captured is no fault. */
    const struct {
        const char *reason, *detail;
        int status, failed;
    } ends[] = {{"crashed", "hil-camera: killed by signal 9", 5, 1}, {"captured", "CAPTURED at t=24.000 s", 0, 0}};
    for (size_t k = 0; k < G_N_ELEMENTS(ends); k++) {
        char *rd = g_build_filename(dir, ends[k].reason, NULL);
        ck_assert_int_eq(g_mkdir_with_parents(rd, 0755), 0);
        char *lp = g_build_filename(rd, "run.lcmlog", NULL);
        ck_assert(g_file_set_contents(lp, all, (gssize)len, NULL));
        char *mp = g_build_filename(rd, "manifest.ini", NULL);
        char *mtext = g_strdup_printf("[run]\nexit_reason=%s\nexit_detail=%s\nexit_status=%d\n", ends[k].reason,
                                      ends[k].detail, ends[k].status);
        ck_assert(g_file_set_contents(mp, mtext, -1, NULL));
        const char *ab[] = {rd, "--brief", "--no-figures", NULL};
        ck_assert_int_eq(run_report(dir, ends[k].reason, ab), 0);
        o = tp_read(dir, ends[k].reason, "out");
        ck_assert_msg(strstr(o, ends[k].failed ? "RUN ENDED ON A FAULT" : "run ended") && strstr(o, ends[k].detail),
                      "%s", o);
        g_free(o);
        char *jp = g_build_filename(rd, "report", "summary.json", NULL);
        gchar *j = NULL;
        ck_assert(g_file_get_contents(jp, &j, NULL, NULL));
        ck_assert_msg(strstr(j, ends[k].failed ? "\"failed\": true" : "\"failed\": false"), "%s", j);
        g_free(j);
        g_free(jp);
        g_free(mtext);
        g_free(mp);
        g_free(lp);
        g_free(rd);
    }

    const char *a5[] = {"--bogus", NULL};
    ck_assert_int_eq(run_report(dir, "usage", a5), 2);
    g_free(all);
    g_free(huge);
    g_free(junk);
    g_free(cut);
    g_free(out);
    g_free(good);
    tp_dir_remove(dir);
}
END_TEST

/* hil-truthdiff: two logs whose truth differs by known amounts. */
START_TEST(truthdiff_finds_known_differences)
{
    char *dir = tp_dir_new("hil-truthdiff");
    char *pa = g_build_filename(dir, "a.lcmlog", NULL), *pb = g_build_filename(dir, "b.lcmlog", NULL);
    lcm_eventlog_t *la = lcm_eventlog_create(pa, "w"), *lb = lcm_eventlog_create(pb, "w");
    for (int k = 0; k < 100; k++) {
        hil_plant_truth_t m = truth_at(0.01 * k);
        m.theta[2] = 0.1 * k;
        m.pe_I[0] = 1.0;
        testlog_truth(la, &m);
        /* B: joint 3 off by 1e-4 k rad, end-effector by 2e-5 k m; every other sample */
        m.theta[2] += 1e-4 * k;
        m.pe_I[1] += 2e-5 * k;
        if (k % 2 == 0)
            testlog_truth(lb, &m);
    }
    lcm_eventlog_destroy(la);
    lcm_eventlog_destroy(lb);
    const char *args[] = {pa, pb, NULL};
    pid_t pid = tp_spawn(dir, "diff", "hil-truthdiff", args);
    ck_assert_int_eq(tp_wait(pid, 30 * 1000000LL, NULL), 0);
    char *o = tp_read(dir, "diff", "out");
    ck_assert_msg(strstr(o, "common samples: 50"), "%s", o);
    ck_assert_msg(strstr(o, "9.800e-03 rad at t = 0.98 s"), "%s", o);
    ck_assert_msg(strstr(o, "1.960e-03 m at t = 0.98 s"), "%s", o);
    g_free(o);
    const char *bad[] = {pa, NULL};
    pid = tp_spawn(dir, "bad", "hil-truthdiff", bad);
    ck_assert_int_eq(tp_wait(pid, 30 * 1000000LL, NULL), 2);
    /* a damaged log: the figures over what was read, and exit 3, never 0 */
    gchar *text = NULL;
    gsize len = 0;
    ck_assert(g_file_get_contents(pb, &text, &len, NULL));
    /* an event header past a third of the file: its data length beyond the file */
    gsize k = len / 3;
    while (k + 28 < len && !((guchar)text[k] == 0xED && (guchar)text[k + 1] == 0xA1 && (guchar)text[k + 2] == 0xDA &&
                             (guchar)text[k + 3] == 0x01))
        k++;
    ck_assert(k + 28 < len);
    memset(text + k + 24, 0x7f, 4);
    ck_assert(g_file_set_contents(pb, text, (gssize)len, NULL));
    g_free(text);
    pid = tp_spawn(dir, "damaged", "hil-truthdiff", args);
    ck_assert_int_eq(tp_wait(pid, 30 * 1000000LL, NULL), 3);
    o = tp_read(dir, "damaged", "out");
    ck_assert_msg(strstr(o, "common samples: ") && strstr(o, "a log is damaged"), "%s", o);
    g_free(o);
    g_free(pa);
    g_free(pb);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("report");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, invariants_from_truth);
    tcase_add_test(tc, all_nan_truth_is_not_a_number);
    tcase_add_test(tc, relative_pose_from_truth_matches_composition);
    tcase_add_test(tc, camera_error_against_rig_and_truth);
    tcase_add_test(tc, camera_error_at_the_stamp_between_rig_samples);
    tcase_add_test(tc, estimates_per_method_and_json);
    tcase_add_test(tc, estimates_against_their_own_sigma);
    tcase_add_test(tc, figures_are_png_pdf_csv_gp_and_only_for_present_data);
    suite_add_tcase(s, tc);
    TCase *te = tcase_create("process");
    tcase_set_timeout(te, 300);
    tcase_add_test(te, report_process_exit_codes);
    tcase_add_test(te, truthdiff_finds_known_differences);
    suite_add_tcase(s, te);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
