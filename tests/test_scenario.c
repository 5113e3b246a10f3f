/* The scenario module (common/hil_scenario.h): per-group readers against
 * the raw getters on the shipped config/scenario/paper.ini; a finish that
 * checks only the owned groups yet still catches a typo'd key in them and
 * a typo'd group anywhere (over every key of the file and random sets of
 * owned groups); the range checks; and the new config getters. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_scenario.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

static const char *const kGroups[] = {"truth", "nominal", "initial", "target", "plant"};
static const unsigned kBits[] = {HIL_SCN_TRUTH, HIL_SCN_NOMINAL, HIL_SCN_INITIAL, HIL_SCN_TARGET, HIL_SCN_PLANT};
#define N_GROUPS 5

static char *paper_path(void)
{
    const char *root = getenv("HIL_ROOT");
    return g_build_filename(root && *root ? root : ".", "config/scenario/paper.ini", NULL);
}

static char *g_dir;

static void setup(void) { g_dir = tp_dir_new("hil-test-scenario"); }

static void teardown(void) { tp_dir_remove(g_dir); }

static char *write_file(const char *name, const char *text)
{
    char *p = g_build_filename(g_dir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

/* Read the owned groups of path and finish; 0 or -1 with *err. */
static int read_owned(const char *path, unsigned owned, GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    hil_scn_truth_t t;
    hil_scn_nominal_t n;
    hil_scn_initial_t i;
    hil_scn_target_t g;
    hil_scn_plant_t p;
    int rc = ((owned & HIL_SCN_TRUTH) && hil_scenario_read_truth(c, &t, err) != 0) ||
                     ((owned & HIL_SCN_NOMINAL) && hil_scenario_read_nominal(c, &n, err) != 0) ||
                     ((owned & HIL_SCN_INITIAL) && hil_scenario_read_initial(c, &i, err) != 0) ||
                     ((owned & HIL_SCN_TARGET) && hil_scenario_read_target(c, &g, err) != 0) ||
                     ((owned & HIL_SCN_PLANT) && hil_scenario_read_plant(c, &p, err) != 0) ||
                     hil_scenario_finish(c, owned, err) != 0
                 ? -1
                 : 0;
    hil_config_destroy(c);
    return rc;
}

/* The readers give what the raw getters read from the same keys. */
START_TEST(readers_match_raw_getters)
{
    g_autofree char *path = paper_path();
    GError *err = NULL;
    hil_config_t *c = hil_config_load(path, &err);
    ck_assert_ptr_nonnull(c);
    hil_scn_truth_t t;
    hil_scn_nominal_t n;
    hil_scn_initial_t i;
    hil_scn_target_t g;
    hil_scn_plant_t p;
    ck_assert_int_eq(hil_scenario_read_truth(c, &t, &err), 0);
    ck_assert_int_eq(hil_scenario_read_nominal(c, &n, &err), 0);
    ck_assert_int_eq(hil_scenario_read_initial(c, &i, &err), 0);
    ck_assert_int_eq(hil_scenario_read_target(c, &g, &err), 0);
    ck_assert_int_eq(hil_scenario_read_plant(c, &p, &err), 0);
    ck_assert_int_eq(hil_scenario_finish(c, HIL_SCN_ALL, &err), 0);
    double v[6];
    ck_assert_int_eq(hil_config_get_double(c, "truth", "m0", &v[0], &err), 0);
    ck_assert(v[0] == t.m0);
    /* Ixx; Iyy; Izz onto the diagonal (Table 1's 198 kg m^2 in paper.ini) */
    ck_assert_int_eq(hil_config_get_doubles(c, "truth", "inertia", v, 3, &err), 0);
    ck_assert(t.I0_B.m[0][0] == v[0] && t.I0_B.m[1][1] == v[1] && t.I0_B.m[2][2] == v[2] && v[0] == 198.0);
    ck_assert(t.I0_B.m[0][1] == 0.0 && t.I0_B.m[1][0] == 0.0 && t.I0_B.m[0][2] == 0.0 && t.I0_B.m[2][1] == 0.0);
    ck_assert_int_eq(hil_config_get_doubles(c, "nominal", "b0", v, 3, &err), 0);
    ck_assert(v[0] == n.b0_B.x && v[1] == n.b0_B.y && v[2] == n.b0_B.z);
    ck_assert_int_eq(hil_config_get_doubles(c, "initial", "theta", v, 6, &err), 0);
    ck_assert_mem_eq(v, i.theta, sizeof i.theta);
    ck_assert_int_eq(hil_config_get_doubles(c, "target", "I", v, 6, &err), 0);
    /* Ixx; Iyy; Izz; Ixy; Ixz; Iyz into a symmetric matrix */
    ck_assert(g.I_T.m[0][0] == v[0] && g.I_T.m[1][1] == v[1] && g.I_T.m[2][2] == v[2]);
    ck_assert(g.I_T.m[0][1] == v[3] && g.I_T.m[1][0] == v[3] && g.I_T.m[0][2] == v[4] && g.I_T.m[2][1] == v[5]);
    double q[4];
    ck_assert_int_eq(hil_config_get_doubles(c, "target", "q_TG", q, 4, &err), 0);
    ck_assert_double_eq_tol(g.q_TG.w, q[0], 1e-6);
    ck_assert_double_eq_tol(hil_quat_norm(g.q_TG), 1.0, 1e-15);
    ck_assert_int_eq(hil_config_get_double(c, "plant", "dt", &v[0], &err), 0);
    ck_assert(v[0] == p.dt);
    ck_assert_ptr_null(err);
    hil_config_destroy(c);
}
END_TEST

/* Over every key of the file, renamed (a typo) or doubled with a typo'd
 * twin, and random sets of owned groups: the read fails exactly when the
 * key's group is owned, naming the file, the line and the key. */
START_TEST(finish_checks_owned_groups_and_catches_typos)
{
    g_autofree char *path = paper_path();
    g_autofree gchar *text = NULL;
    ck_assert(g_file_get_contents(path, &text, NULL, NULL));
    g_auto(GStrv) lines = g_strsplit(text, "\n", -1);
    int nl = (int)g_strv_length(lines);
    int tried = 0;
    for (uint64_t seed = 1; seed <= 6; seed++) {
        rng_seed(seed);
        const char *group = NULL;
        for (int l = 0; l < nl; l++) {
            const char *s = lines[l];
            if (s[0] == '[') {
                group = s;
                continue;
            }
            const char *eq = strchr(s, '=');
            if (s[0] == '#' || !eq || !group)
                continue;
            int gi = -1;
            for (int k = 0; k < N_GROUPS; k++)
                if (strncmp(group + 1, kGroups[k], strlen(kGroups[k])) == 0 && group[1 + strlen(kGroups[k])] == ']')
                    gi = k;
            ck_assert_int_ge(gi, 0);
            unsigned owned = (unsigned)((rnd() + 1.0) * 16.0) & HIL_SCN_ALL;
            g_autofree gchar *key = g_strstrip(g_strndup(s, (gsize)(eq - s)));
            int twin = seed % 2 == 0;
            /* the typo'd key: a renamed key, or a twin of it after the line */
            GString *out = g_string_new(NULL);
            for (int m = 0; m < nl; m++) {
                if (m == l && !twin)
                    g_string_append_printf(out, "%sx%s\n", key, eq);
                else
                    g_string_append_printf(out, "%s\n", lines[m]);
                if (m == l && twin)
                    g_string_append_printf(out, "%sx = 1\n", key);
            }
            g_autofree char *f = write_file("typo.ini", out->str);
            g_string_free(out, TRUE);
            GError *err = NULL;
            int rc = read_owned(f, owned, &err);
            int want_fail = (owned & kBits[gi]) != 0;
            ck_assert_msg(rc == (want_fail ? -1 : 0), "key %s in [%s], owned 0x%x: rc %d (%s)", key, kGroups[gi], owned,
                          rc, err ? err->message : "");
            if (want_fail) {
                /* renamed: the reader names the missing key's group; twin:
                 * the finish names the twin and its line */
                g_autofree gchar *want = twin ? g_strdup_printf("%s:%d: [%s] %sx", f, l + 2, kGroups[gi], key)
                                              : g_strdup_printf("[%s]", kGroups[gi]);
                ck_assert_msg(strstr(err->message, want), "want '%s' in: %s", want, err->message);
            }
            g_clear_error(&err);
            tried++;
        }
    }
    ck_assert_int_ge(tried, 6 * 20); /* every key of the file, each seed */
    /* a typo'd group is caught whatever the caller owns */
    GString *bad = g_string_new(text);
    g_string_append(bad, "\n[nominla]\nm0 = 680\n");
    g_autofree char *f = write_file("group.ini", bad->str);
    g_string_free(bad, TRUE);
    for (int k = 0; k < N_GROUPS; k++) {
        GError *err = NULL;
        ck_assert_int_eq(read_owned(f, kBits[k], &err), -1);
        ck_assert_ptr_nonnull(strstr(err->message, "[nominla]"));
        g_clear_error(&err);
    }
}
END_TEST

/* A controller-like reader holds [nominal] without reading [truth]. */
START_TEST(nominal_alone)
{
    g_autofree char *path = paper_path();
    GError *err = NULL;
    hil_config_t *c = hil_config_load(path, &err);
    hil_scn_nominal_t n;
    ck_assert_int_eq(hil_scenario_read_nominal(c, &n, &err), 0);
    ck_assert_int_eq(hil_scenario_finish(c, HIL_SCN_NOMINAL, &err), 0);
    ck_assert(n.m0 >= 1.0 && n.m0 <= 1e6);
    /* the plain finish would call the unread groups unknown */
    ck_assert_int_eq(hil_config_finish(c, &err), -1);
    g_clear_error(&err);
    hil_config_destroy(c);
}
END_TEST

/* [blackout]: optional as a group (none without it), both keys required
 * in it, and the window is [start, start + duration) over seeded times. */
START_TEST(blackout_group_optional_keys_required)
{
    g_autofree char *path = paper_path();
    hil_scenario_t s;
    GError *err = NULL;
    ck_assert_int_eq(hil_scenario_load(path, HIL_SCN_ALL, &s, &err), 0);
    ck_assert(s.blackout.duration == 0.0 && !hil_scn_blackout_at(&s.blackout, 0.0));
    g_autofree char *bo = g_build_filename(getenv("HIL_ROOT") && *getenv("HIL_ROOT") ? getenv("HIL_ROOT") : ".",
                                           "config/scenario/blackout.ini", NULL);
    ck_assert_msg(hil_scenario_load(bo, HIL_SCN_BLACKOUT, &s, &err) == 0, "%s", err ? err->message : "");
    ck_assert(s.blackout.duration > 0.0);
    rng_seed(9);
    for (int k = 0; k < 1000; k++) {
        hil_scn_blackout_t b = {.start = 50.0 * (rnd() + 1.0), .duration = 5.0 * (rnd() + 1.0)};
        double t = 60.0 * (rnd() + 1.0);
        ck_assert_int_eq(hil_scn_blackout_at(&b, t), t >= b.start && t - b.start < b.duration);
        ck_assert(hil_scn_blackout_at(&b, b.start) && !hil_scn_blackout_at(&b, b.start + b.duration));
    }
    const char *cases[][2] = {
        {"[blackout]\nstart = 3\n", "[blackout] duration"},
        {"[blackout]\nduration = 3\n", "[blackout] start"},
        {"[blackout]\nstart = -1\nduration = 3\n", "[blackout] start"},
        {"[blackout]\nstart = 1\nduration = 3\nend = 4\n", "[blackout] end"},
    };
    for (size_t k = 0; k < G_N_ELEMENTS(cases); k++) {
        g_autofree char *f = write_file("bo.ini", cases[k][0]);
        ck_assert_int_eq(hil_scenario_load(f, HIL_SCN_BLACKOUT, &s, &err), -1);
        ck_assert_msg(strstr(err->message, cases[k][1]), "case %zu: %s", k, err->message);
        g_clear_error(&err);
    }
}
END_TEST

START_TEST(bad_values_are_one_line_errors)
{
    const char *cases[][2] = {
        {"[target]\nm = 1\nI = 1;1;1;0;0;0\nr = 0;0;0\nq_IT = 1;0;0;0.1\nv = 0;0;0\nomega = 0;0;0\np_TG = 0;0;0\n"
         "q_TG = 1;0;0;0\n",
         "[target] q_IT"},
        {"[plant]\ndt = 0.0000015\ntruth_rate_hz = 100\ntau_abs_max = 1\n", "[plant] dt"},
        {"[plant]\ndt = 0.001\ntruth_rate_hz = 300\ntau_abs_max = 1\n", "[plant] truth_rate_hz"},
        {"[plant]\ndt = 0.001\ntruth_rate_hz = 100\ntau_abs_max = 1\ntorque_timeout = 0.2\n"
         "brake_torque = 64; 64; -1; 12; 12; 12\n",
         "[plant] brake_torque"},
        {"[truth]\nm0 = 0.5\nb0 = 0;0;0\ninertia = 198; 198; 198\n", "[truth] m0"},
        {"[nominal]\nm0 = 680\nb0 = 0;0\n", "[nominal] b0"},
    };
    for (size_t k = 0; k < G_N_ELEMENTS(cases); k++) {
        g_autofree char *f = write_file("bad.ini", cases[k][0]);
        GError *err = NULL;
        unsigned owned = k == 0 ? HIL_SCN_TARGET : k < 4 ? HIL_SCN_PLANT : k == 4 ? HIL_SCN_TRUTH : HIL_SCN_NOMINAL;
        ck_assert_int_eq(read_owned(f, owned, &err), -1);
        ck_assert_msg(strstr(err->message, cases[k][1]) && g_str_has_prefix(err->message, f), "case %zu: %s", k,
                      err->message);
        ck_assert_ptr_null(strchr(err->message, '\n'));
        g_clear_error(&err);
    }
}
END_TEST

/* [truth] inertia: seeded rigid-body moments are taken onto the diagonal,
 * and seeded bad ones (a moment not positive, not finite, one above the
 * sum of the other two, a wrong count, the key missing) are refused with
 * one line naming the file, the key's line and what was expected. */
START_TEST(truth_inertia_refused_unless_a_rigid_body)
{
    enum { K_GOOD, K_NONPOS, K_NONFINITE, K_TRIANGLE, K_COUNT, K_MISSING, N_KINDS };
    static const char *const want[N_KINDS] = {
        NULL,
        ":4: [truth] inertia: expected 3 positive principal moments Ixx; Iyy; Izz in kg m^2, got",
        ":4: [truth] inertia: expected 3 numbers separated by ';' (item",
        ":4: [truth] inertia: expected principal moments of a rigid body (each at most the sum of the other two), got",
        ":4: [truth] inertia: expected 3 numbers separated by ';' (found",
        "[truth] inertia",
    };
    int tried[N_KINDS] = {0};
    for (uint64_t seed = 1; seed <= 60; seed++) {
        rng_seed(seed);
        int kind = (int)(seed % N_KINDS), j = (int)((rnd() + 1.0) * 1.5); /* the axis to spoil, 0..2 */
        /* a rigid body's moments: 1..2000 kg m^2 each, the largest then
         * capped at the sum of the other two (on it: a flat body) */
        double d[3];
        for (int i = 0; i < 3; i++)
            d[i] = exp((rnd() + 1.0) * 0.5 * log(2000.0));
        for (int i = 0; i < 3; i++)
            d[i] = fmin(d[i], d[(i + 1) % 3] + d[(i + 2) % 3]);
        GString *v = g_string_new(NULL);
        switch (kind) {
        case K_NONPOS: d[j] = seed % 2 ? 0.0 : -d[j]; break;
        case K_TRIANGLE: d[j] = (d[(j + 1) % 3] + d[(j + 2) % 3]) * (1.0 + 1e-6 + (rnd() + 1.0)); break;
        default: break;
        }
        for (int i = 0; i < 3; i++) {
            if (kind == K_NONFINITE && i == j)
                g_string_append(v, seed % 2 ? "inf" : "nan");
            else
                g_string_append_printf(v, "%.17g", d[i]);
            g_string_append(v, i < 2 ? "; " : "");
        }
        if (kind == K_COUNT)
            g_string_append(v, seed % 2 ? "; 1" : "");
        if (kind == K_COUNT && seed % 2 == 0)
            g_string_truncate(v, (gsize)(strrchr(v->str, ';') - v->str));
        g_autofree gchar *text =
            kind == K_MISSING ? g_strdup("[truth]\nm0 = 648\nb0 = 0.539; 0.005; 0.813\n")
                              : g_strdup_printf("[truth]\nm0 = 648\nb0 = 0.539; 0.005; 0.813\ninertia = %s\n", v->str);
        g_string_free(v, TRUE);
        g_autofree char *f = write_file("inertia.ini", text);
        GError *err = NULL;
        hil_config_t *c = hil_config_load(f, &err);
        ck_assert_ptr_nonnull(c);
        hil_scn_truth_t t;
        int rc = hil_scenario_read_truth(c, &t, &err);
        if (rc == 0)
            rc = hil_scenario_finish(c, HIL_SCN_TRUTH, &err);
        hil_config_destroy(c);
        if (kind == K_GOOD) {
            ck_assert_msg(rc == 0, "seed %llu: %s", (unsigned long long)seed, err ? err->message : "");
            for (int i = 0; i < 3; i++)
                ck_assert(t.I0_B.m[i][i] == d[i] && t.I0_B.m[i][(i + 1) % 3] == 0.0);
        } else {
            ck_assert_msg(rc == -1, "seed %llu kind %d: %s accepted", (unsigned long long)seed, kind, text);
            ck_assert_msg(g_str_has_prefix(err->message, f) && strstr(err->message, want[kind]),
                          "seed %llu kind %d: want '%s' in: %s", (unsigned long long)seed, kind, want[kind],
                          err->message);
            ck_assert_ptr_null(strchr(err->message, '\n'));
            g_clear_error(&err);
        }
        tried[kind]++;
    }
    for (int k = 0; k < N_KINDS; k++)
        ck_assert_int_ge(tried[k], 10);
}
END_TEST

/* The vector and quaternion getters against the list getter, random values. */
START_TEST(vec3_and_quat_getters)
{
    for (uint64_t seed = 1; seed <= 50; seed++) {
        rng_seed(seed);
        double a[3] = {rnd() * 10, rnd() * 10, rnd() * 10};
        hil_quat_t q0 = hil_quat_normalize((hil_quat_t){rnd(), rnd(), rnd(), rnd() + 2.0});
        g_autofree gchar *text = g_strdup_printf("[g]\nv = %.17g; %.17g; %.17g\nq = %.17g; %.17g; %.17g; %.17g\n"
                                                 "nq = 1; 0; 0; %.3g\n",
                                                 a[0], a[1], a[2], q0.w, q0.x, q0.y, q0.z, 0.01 + fabs(rnd()));
        g_autofree char *f = write_file("v.ini", text);
        GError *err = NULL;
        hil_config_t *c = hil_config_load(f, &err);
        hil_vec3_t v;
        hil_quat_t q, nq;
        ck_assert_int_eq(hil_config_get_vec3(c, "g", "v", &v, &err), 0);
        ck_assert(v.x == a[0] && v.y == a[1] && v.z == a[2]);
        ck_assert_int_eq(hil_config_get_unit_quat(c, "g", "q", &q, &err), 0);
        ck_assert_double_eq_tol(q.w, q0.w, 1e-15);
        ck_assert_double_eq_tol(q.z, q0.z, 1e-15);
        ck_assert_int_eq(hil_config_get_unit_quat(c, "g", "nq", &nq, &err), -1);
        ck_assert_ptr_nonnull(strstr(err->message, ":4: [g] nq"));
        g_clear_error(&err);
        hil_config_destroy(c);
    }
}
END_TEST

int main(void)
{
    Suite *s = suite_create("scenario");
    TCase *tc = tcase_create("core");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, readers_match_raw_getters);
    tcase_add_test(tc, finish_checks_owned_groups_and_catches_typos);
    tcase_add_test(tc, nominal_alone);
    tcase_add_test(tc, bad_values_are_one_line_errors);
    tcase_add_test(tc, blackout_group_optional_keys_required);
    tcase_add_test(tc, truth_inertia_refused_unless_a_rigid_body);
    tcase_add_test(tc, vec3_and_quat_getters);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
