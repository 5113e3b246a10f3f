/* hil_config (INI getters and their one-line errors) and hil_robot_load
 * (Table 1 of the paper). */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_robot.h"

/* ---- helpers ------------------------------------------------------------------- */

static char *repo_path(const char *rel)
{
    const char *root = getenv("HIL_ROOT");
    return g_build_filename(root && *root ? root : ".", rel, NULL);
}

static char *tmpdir;

static void tmp_setup(void)
{
    GError *e = NULL;
    tmpdir = g_dir_make_tmp("hil-test-config-XXXXXX", &e);
    ck_assert_msg(tmpdir != NULL, "g_dir_make_tmp: %s", e ? e->message : "?");
}

static void tmp_teardown(void)
{
    GDir *d = g_dir_open(tmpdir, 0, NULL);
    const char *name;
    while (d && (name = g_dir_read_name(d))) {
        char *p = g_build_filename(tmpdir, name, NULL);
        g_unlink(p);
        g_free(p);
    }
    if (d)
        g_dir_close(d);
    g_rmdir(tmpdir);
    g_free(tmpdir);
    tmpdir = NULL;
}

/* Writes text to a file in the test's temp dir; returns its path (g_free it). */
static char *write_tmp(const char *name, const char *text)
{
    char *p = g_build_filename(tmpdir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

/* The error is ours, one line, starts "FILE:LINE: [group] key: " (or
 * "FILE:LINE: " when group is NULL) and contains needle. */
static void check_error(const GError *e, int code, const char *file, int line, const char *group, const char *key,
                        const char *needle)
{
    ck_assert_msg(e != NULL, "expected an error");
    ck_assert_msg(e->domain == HIL_CONFIG_ERROR, "domain %s", g_quark_to_string(e->domain));
    ck_assert_msg(e->code == code, "code %d, want %d: %s", e->code, code, e->message);
    char *prefix;
    if (!group)
        prefix = g_strdup_printf("%s:%d: ", file, line);
    else if (!key)
        prefix = g_strdup_printf("%s:%d: [%s]: ", file, line, group);
    else
        prefix = g_strdup_printf("%s:%d: [%s] %s: ", file, line, group, key);
    ck_assert_msg(g_str_has_prefix(e->message, prefix), "message '%s' does not start '%s'", e->message, prefix);
    ck_assert_msg(strchr(e->message, '\n') == NULL, "message is not one line: '%s'", e->message);
    ck_assert_msg(strstr(e->message, needle) != NULL, "message '%s' lacks '%s'", e->message, needle);
    g_free(prefix);
}

/* Loads text as a config, runs one getter and checks the error. */
typedef int (*getter_fn)(hil_config_t *cfg, GError **err);

static void expect_get_error(const char *text, getter_fn get, int code, int line, const char *group, const char *key,
                             const char *needle)
{
    char *p = write_tmp("t.ini", text);
    GError *e = NULL;
    hil_config_t *cfg = hil_config_load(p, &e);
    ck_assert_msg(cfg != NULL, "load: %s", e ? e->message : "?");
    ck_assert_int_eq(get(cfg, &e), -1);
    check_error(e, code, p, line, group, key, needle);
    g_error_free(e);
    hil_config_destroy(cfg);
    g_free(p);
}

/* ---- Table 1 --------------------------------------------------------------------- */

/* Table 1 of the paper, converted by hand (mm -> m); index 0 is the base. */
static const double T1_m[7] = {648, 1.5, 9.6, 1.5, 9.0, 1.5, 10.5};
static const double T1_a[7][3] = {{0, 0, 0},          {0, 0, 0.120}, {-0.4935, 0.056, 0}, {0, -0.123, 0},
                                  {0.289, -0.123, 0}, {0, 0.127, 0}, {-0.112, 0, 0}};
static const double T1_b[7][3] = {{0.539, 0.005, 0.813}, {0, 0.189, 0},  {-0.4935, -0.056, 0}, {0.123, 0, 0},
                                  {0.333, 0.012, 0},     {-0.123, 0, 0}, {-0.123, 0, 0}};
static const double T1_I[7][3] = {
    {198, 198, 198},    {3.12e-3, 3.12e-3, 3.12e-3}, {3.71e-2, 1.92, 1.92}, {3.47e-3, 3.47e-3, 3.47e-3},
    {0.82, 0.64, 0.67}, {3.42e-3, 3.42e-3, 3.42e-3}, {0.91, 0.91, 0.11}};

static void load_table1(hil_robot_t *r)
{
    char *p = repo_path("config/robot/table1.ini");
    GError *e = NULL;
    int rc = hil_robot_load(p, r, &e);
    ck_assert_msg(rc == 0, "%s", e ? e->message : "?");
    ck_assert_ptr_null(e);
    g_free(p);
}

START_TEST(table1_exact)
{
    hil_robot_t r;
    load_table1(&r);
    ck_assert_int_eq(r.n, 6);
    for (int i = 0; i <= 6; i++) {
        /* Written as the same decimal text, so parsing must give the same double. */
        ck_assert_msg(r.m[i] == T1_m[i], "m[%d] = %.17g", i, r.m[i]);
        ck_assert_msg(r.a[i].x == T1_a[i][0] && r.a[i].y == T1_a[i][1] && r.a[i].z == T1_a[i][2], "a[%d]", i);
        ck_assert_msg(r.b[i].x == T1_b[i][0] && r.b[i].y == T1_b[i][1] && r.b[i].z == T1_b[i][2], "b[%d]", i);
        for (int row = 0; row < 3; row++)
            for (int c = 0; c < 3; c++)
                ck_assert_msg(r.I[i].m[row][c] == (row == c ? T1_I[i][row] : 0.0), "I[%d](%d,%d)", i, row, c);
    }
}
END_TEST

START_TEST(table1_axes_limits)
{
    hil_robot_t r;
    load_table1(&r);
    /* z, y, y, x, y, x (the documented assumption) */
    const int axis[6] = {2, 1, 1, 0, 1, 0};
    for (int i = 1; i <= 6; i++) {
        ck_assert_double_eq_tol(hil_v3_norm(r.k[i]), 1.0, 1e-15);
        for (int c = 0; c < 3; c++)
            ck_assert_double_eq(hil_v3_get(r.k[i], c), c == axis[i - 1] ? 1.0 : 0.0);
        ck_assert_double_eq_tol(r.theta_min[i - 1], -170.0 * G_PI / 180.0, 1e-9);
        ck_assert_double_eq_tol(r.theta_max[i - 1], 170.0 * G_PI / 180.0, 1e-9);
        ck_assert_double_eq_tol(r.theta_dot_max[i - 1], 5.0 * G_PI / 180.0, 1e-10);
    }
    ck_assert(r.q_6E.w == 1.0 && r.q_6E.x == 0.0 && r.q_6E.y == 0.0 && r.q_6E.z == 0.0);
}
END_TEST

START_TEST(mass_helpers)
{
    hil_robot_t r;
    load_table1(&r);
    double M_m = 0.0;
    for (int i = 1; i <= 6; i++)
        M_m += T1_m[i];
    ck_assert_double_eq_tol(hil_robot_arm_mass(&r), M_m, 1e-12);
    ck_assert_double_eq_tol(hil_robot_arm_mass(&r), 33.6, 1e-12);
    ck_assert_double_eq_tol(hil_robot_total_mass(&r), 648.0 + M_m, 1e-12);
    ck_assert_double_eq_tol(hil_robot_gamma(&r), -1.0 / (648.0 + M_m), 1e-18);
    /* Eq. 59 inverts Eqs. 4 and 7: m0 = -1/gamma - M_m */
    ck_assert_double_eq_tol(-1.0 / hil_robot_gamma(&r) - hil_robot_arm_mass(&r), 648.0, 1e-9);

    /* Eq. 58's nominal carrier */
    hil_robot_set_base(&r, 680.0, hil_v3(0.5, 0.0, 0.8));
    ck_assert_double_eq(r.m[0], 680.0);
    ck_assert(r.b[0].x == 0.5 && r.b[0].y == 0.0 && r.b[0].z == 0.8);
    ck_assert_double_eq_tol(hil_robot_total_mass(&r), 680.0 + M_m, 1e-12);
    ck_assert_double_eq_tol(-1.0 / hil_robot_gamma(&r) - hil_robot_arm_mass(&r), 680.0, 1e-9);
    ck_assert_double_eq_tol(hil_robot_arm_mass(&r), M_m, 1e-12); /* the arm is untouched */
}
END_TEST

/* ---- hil_robot_load on mutated copies of table1.ini ------------------------------- */

/* Replaces the first `old` after the header `[group]` by `new_text` in
 * table1.ini, writes the result to the temp dir and loads it. Returns the
 * line of the replacement (counted here, not by the code under test). */
static int load_mutated(const char *group, const char *old, const char *new_text, char **path, hil_robot_t *r,
                        GError **e)
{
    char *src = repo_path("config/robot/table1.ini");
    char *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    char *hdr = g_strdup_printf("\n[%s]\n", group);
    char *g = strstr(text, hdr);
    ck_assert_msg(g != NULL, "no [%s] in table1.ini", group);
    char *at = strstr(g + 1, old);
    ck_assert_msg(at != NULL, "no '%s' in [%s]", old, group);
    int line = 1;
    for (char *c = text; c < at; c++)
        line += *c == '\n';
    GString *s = g_string_new_len(text, at - text);
    g_string_append(s, new_text);
    g_string_append(s, at + strlen(old));
    *path = write_tmp("robot.ini", s->str);
    int rc = hil_robot_load(*path, r, e);
    ck_assert_int_eq(rc, -1);
    g_string_free(s, TRUE);
    g_free(hdr);
    g_free(text);
    g_free(src);
    return line;
}

static void expect_robot_error(const char *group, const char *old, const char *new_text, int code, const char *key,
                               const char *needle)
{
    hil_robot_t r, before;
    memset(&r, 0x5a, sizeof r);
    before = r;
    char *p = NULL;
    GError *e = NULL;
    int line = load_mutated(group, old, new_text, &p, &r, &e);
    check_error(e, code, p, line, group, key, needle);
    ck_assert_msg(memcmp(&r, &before, sizeof r) == 0, "robot written on error");
    g_error_free(e);
    g_free(p);
}

START_TEST(robot_bad_values)
{
    expect_robot_error("link2", "mass = 9.6", "mass = 0", HIL_CONFIG_ERROR_VALUE, "mass", "positive mass");
    expect_robot_error("link2", "mass = 9.6", "mass = -9.6", HIL_CONFIG_ERROR_VALUE, "mass", "got '-9.6'");
    expect_robot_error("base", "mass = 648", "mass = 648 kg", HIL_CONFIG_ERROR_VALUE, "mass", "got '648 kg'");
    expect_robot_error("link4", "axis = 1; 0; 0", "axis = 0; 0; 0", HIL_CONFIG_ERROR_VALUE, "axis", "non-zero");
    expect_robot_error("link5", "inertia = 3.42e-3; 3.42e-3; 3.42e-3", "inertia = 3.42e-3; 0; 3.42e-3",
                       HIL_CONFIG_ERROR_VALUE, "inertia", "positive");
    expect_robot_error("link6", "inertia = 0.91; 0.91; 0.11", "inertia = 0.91; 0.11; 1.5", HIL_CONFIG_ERROR_VALUE,
                       "inertia", "sum of the other two");
    expect_robot_error("link3", "theta_max = 2.9670597284", "theta_max = -2.9670597284", HIL_CONFIG_ERROR_VALUE,
                       "theta_max", "theta_min");
    expect_robot_error("link1", "theta_dot_max = 0.0872664626", "theta_dot_max = 0", HIL_CONFIG_ERROR_VALUE,
                       "theta_dot_max", "positive");
    expect_robot_error("robot", "joints = 6", "joints = 7", HIL_CONFIG_ERROR_VALUE, "joints", "[6, 6]");
    expect_robot_error("base", "b = 0.539; 0.005; 0.813", "b = 0.539; 0.005", HIL_CONFIG_ERROR_VALUE, "b", "3 numbers");
    expect_robot_error("end_effector", "q_6E = 1; 0; 0; 0", "q_6E = 2; 0; 0; 0", HIL_CONFIG_ERROR_VALUE, "q_6E",
                       "unit quaternion");
    expect_robot_error("link2", "a = -0.4935; 0.056; 0", "a = -0.4935; nan; 0", HIL_CONFIG_ERROR_VALUE, "a", "finite");
}
END_TEST

START_TEST(robot_unknown_and_missing)
{
    /* a typo beside the real keys */
    hil_robot_t r;
    char *p = NULL;
    GError *e = NULL;
    int line = load_mutated("link1", "axis = 0; 0; 1", "axis = 0; 0; 1\nmasss = 1.5", &p, &r, &e);
    check_error(e, HIL_CONFIG_ERROR_UNKNOWN, p, line + 1, "link1", "masss", "unknown key");
    g_clear_error(&e);
    g_free(p);

    /* a group nothing reads */
    line = load_mutated("end_effector", "q_6E = 1; 0; 0; 0", "q_6E = 1; 0; 0; 0\n[link7]\nmass = 1", &p, &r, &e);
    check_error(e, HIL_CONFIG_ERROR_UNKNOWN, p, line + 1, "link7", NULL, "unknown group");
    g_clear_error(&e);
    g_free(p);

    /* a missing key is reported at its group's header */
    line = load_mutated("link6", "[link6]\nmass = 10.5\n", "[link6]\n", &p, &r, &e);
    check_error(e, HIL_CONFIG_ERROR_MISSING, p, line, "link6", "mass", "missing");
    g_clear_error(&e);
    g_free(p);

    /* a missing group at line 0 */
    load_mutated("end_effector", "[end_effector]\nq_6E = 1; 0; 0; 0\n", "", &p, &r, &e);
    check_error(e, HIL_CONFIG_ERROR_MISSING, p, 0, "end_effector", "q_6E", "group [end_effector] is missing");
    g_clear_error(&e);
    g_free(p);
}
END_TEST

/* ---- config API: good values ------------------------------------------------------ */

START_TEST(getters_ok)
{
    char *p = write_tmp("ok.ini", "# comment\n"
                                  "[g]\n"
                                  "  d = -1.25e-3  \n"
                                  "v=1;2 ;  3\n"
                                  "v4 = 0.5; -0.5; 1e3; 7;\n"
                                  "i = -42\n"
                                  "t = true\n"
                                  "f = 0\n"
                                  "s = hello world\n"
                                  "r = 0.5\n"
                                  "\n"
                                  "[h]\n"
                                  "od = 2.5\n"
                                  "oi = 9\n");
    GError *e = NULL;
    hil_config_t *cfg = hil_config_load(p, &e);
    ck_assert_msg(cfg != NULL, "%s", e ? e->message : "?");
    ck_assert_str_eq(hil_config_path(cfg), p);
    ck_assert(hil_config_has_group(cfg, "g"));
    ck_assert(hil_config_has_group(cfg, "h"));
    ck_assert(!hil_config_has_group(cfg, "x"));

    double d = 0, v[3] = {0}, v4[4] = {0}, r = 0, od = 0, dflt = 0;
    long i = 0, oi = 0, idflt = 0;
    int t = 0, f = 1;
    const char *s = NULL;
    ck_assert_int_eq(hil_config_get_double(cfg, "g", "d", &d, &e), 0);
    ck_assert_double_eq(d, -1.25e-3);
    ck_assert_int_eq(hil_config_get_doubles(cfg, "g", "v", v, 3, &e), 0);
    ck_assert(v[0] == 1 && v[1] == 2 && v[2] == 3);
    ck_assert_int_eq(hil_config_get_doubles(cfg, "g", "v4", v4, 4, &e), 0);
    ck_assert(v4[0] == 0.5 && v4[1] == -0.5 && v4[2] == 1000 && v4[3] == 7);
    ck_assert_int_eq(hil_config_get_int(cfg, "g", "i", &i, &e), 0);
    ck_assert_int_eq(i, -42);
    ck_assert_int_eq(hil_config_get_bool(cfg, "g", "t", &t, &e), 0);
    ck_assert_int_eq(hil_config_get_bool(cfg, "g", "f", &f, &e), 0);
    ck_assert(t == 1 && f == 0);
    ck_assert_int_eq(hil_config_get_string(cfg, "g", "s", &s, &e), 0);
    ck_assert_str_eq(s, "hello world");
    ck_assert_int_eq(hil_config_get_double_in(cfg, "g", "r", 0.5, 1.0, &r, &e), 0); /* closed interval */
    ck_assert_double_eq(r, 0.5);
    ck_assert_int_eq(hil_config_get_double_opt(cfg, "h", "od", -1.0, &od, &e), 0);
    ck_assert_double_eq(od, 2.5);
    ck_assert_int_eq(hil_config_get_int_opt(cfg, "h", "oi", -1, &oi, &e), 0);
    ck_assert_int_eq(oi, 9);
    /* absent key, absent group: the default */
    ck_assert_int_eq(hil_config_get_double_opt(cfg, "h", "nope", 3.5, &dflt, &e), 0);
    ck_assert_double_eq(dflt, 3.5);
    ck_assert_int_eq(hil_config_get_int_opt(cfg, "nogroup", "nope", 17, &idflt, &e), 0);
    ck_assert_int_eq(idflt, 17);
    ck_assert_ptr_null(e);
    ck_assert_int_eq(hil_config_finish(cfg, &e), 0);
    ck_assert_ptr_null(e);
    ck_assert_str_eq(s, "hello world"); /* still alive until destroy */
    hil_config_destroy(cfg);
    g_free(p);
}
END_TEST

/* ---- config API: every error path ---------------------------------------------- */

static double got_d;
static int get_x_double(hil_config_t *cfg, GError **err) { return hil_config_get_double(cfg, "g", "x", &got_d, err); }
static int get_x_vec3(hil_config_t *cfg, GError **err)
{
    double v[3];
    return hil_config_get_doubles(cfg, "g", "x", v, 3, err);
}
static int get_x_in(hil_config_t *cfg, GError **err)
{
    return hil_config_get_double_in(cfg, "g", "x", 0.0, 1.0, &got_d, err);
}
static int get_x_int(hil_config_t *cfg, GError **err)
{
    long i;
    return hil_config_get_int(cfg, "g", "x", &i, err);
}
static int get_x_int_in(hil_config_t *cfg, GError **err)
{
    long i;
    return hil_config_get_int_in(cfg, "g", "x", 1, 5, &i, err);
}
static int get_x_bool(hil_config_t *cfg, GError **err)
{
    int b;
    return hil_config_get_bool(cfg, "g", "x", &b, err);
}
static int get_x_string(hil_config_t *cfg, GError **err)
{
    const char *s;
    return hil_config_get_string(cfg, "g", "x", &s, err);
}
static int get_x_double_opt(hil_config_t *cfg, GError **err)
{
    return hil_config_get_double_opt(cfg, "g", "x", 1.0, &got_d, err);
}
static int get_x_int_opt(hil_config_t *cfg, GError **err)
{
    long i;
    return hil_config_get_int_opt(cfg, "g", "x", 1, &i, err);
}

#define G3(x_line) "# c\n[g]\n" x_line "\n"

START_TEST(bad_numbers)
{
    expect_get_error(G3("x = abc"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "expected a number, got 'abc'");
    expect_get_error(G3("x = 1.5kg"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got '1.5kg'");
    expect_get_error(G3("x = 1.5 # kg"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got '1.5 # kg'");
    expect_get_error(G3("x = 1.5 2"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got '1.5 2'");
    expect_get_error(G3("x ="), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got ''");
    expect_get_error(G3("x = 0x10"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got '0x10'");
    expect_get_error(G3("x = nan"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "finite number, got 'nan'");
    expect_get_error(G3("x = NaN"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "finite");
    expect_get_error(G3("x = -inf"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "finite");
    expect_get_error(G3("x = 1e999"), get_x_double, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "finite");
    expect_get_error(G3("x = 1.5kg"), get_x_double_opt, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got '1.5kg'");
    /* the key's own line, not the first line of the group */
    expect_get_error("[g]\na = 1\n\n# x is here\nx = bad\n", get_x_double, HIL_CONFIG_ERROR_VALUE, 5, "g", "x", "bad");
    /* and in the right group when two groups share the key */
    expect_get_error("[h]\nx = 1\n[g]\nx = bad\n", get_x_double, HIL_CONFIG_ERROR_VALUE, 4, "g", "x", "bad");
}
END_TEST

/* A 10 MB value, key or group line: the error is one bounded line (issue
 * 20: such a line was once echoed in full, 31 MB of output), naming the
 * file and line. */
START_TEST(huge_lines_give_bounded_errors)
{
    const size_t big = 10u << 20;
    char *junk = g_malloc(big + 1);
    memset(junk, 'x', big);
    junk[big] = '\0';
    char *texts[] = {g_strdup_printf("[g]\nx = %s\n", junk), g_strdup_printf("[g]\n%s\n", junk),
                     g_strdup_printf("[%s\n", junk), g_strdup_printf("[g]\n%s = 1\n", junk)};
    for (size_t k = 0; k < G_N_ELEMENTS(texts); k++) {
        char *p = write_tmp("huge.ini", texts[k]);
        GError *e = NULL;
        hil_config_t *cfg = hil_config_load(p, &e);
        if (cfg) {
            int rc = k == 0 ? get_x_double(cfg, &e) : hil_config_finish(cfg, &e);
            ck_assert_int_eq(rc, -1);
            hil_config_destroy(cfg);
        }
        ck_assert_ptr_nonnull(e);
        ck_assert_msg(strlen(e->message) < 512 + strlen(p), "case %zu: %zu bytes of error", k, strlen(e->message));
        ck_assert_msg(g_str_has_prefix(e->message, p) && !strchr(e->message, '\n'), "case %zu: %.200s", k, e->message);
        g_error_free(e);
        g_free(p);
        g_free(texts[k]);
    }
    g_free(junk);
}
END_TEST

START_TEST(bad_lists)
{
    expect_get_error(G3("x = 1; 2"), get_x_vec3, HIL_CONFIG_ERROR_VALUE, 3, "g", "x",
                     "expected 3 numbers separated by ';' (found 2), got '1; 2'");
    expect_get_error(G3("x = 1; 2; 3; 4"), get_x_vec3, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "(found 4)");
    expect_get_error(G3("x = 1, 2, 3"), get_x_vec3, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "(found 1)");
    expect_get_error(G3("x = 1;; 3"), get_x_vec3, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "item 2");
    expect_get_error(G3("x = 1; 2m; 3"), get_x_vec3, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "item 2");
    expect_get_error(G3("x = 1; 2; inf"), get_x_vec3, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "item 3 is not a finite");
}
END_TEST

START_TEST(bad_other_types)
{
    expect_get_error(G3("x = 1.5"), get_x_in, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "in [0, 1], got '1.5'");
    expect_get_error(G3("x = -0.001"), get_x_in, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got '-0.001'");
    expect_get_error(G3("x = 6.0"), get_x_int, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "expected an integer, got '6.0'");
    expect_get_error(G3("x = 99999999999999999999"), get_x_int, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "integer in");
    expect_get_error(G3("x = 6"), get_x_int_in, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "in [1, 5], got '6'");
    expect_get_error(G3("x = 2x"), get_x_int_opt, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got '2x'");
    expect_get_error(G3("x = yes"), get_x_bool, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "true or false, got 'yes'");
    expect_get_error(G3("x = \xff\xfe"), get_x_string, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "UTF-8");
    expect_get_error(G3("x = a\\qb"), get_x_string, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "got 'a\\qb'");
    expect_get_error(G3("x =   "), get_x_string, HIL_CONFIG_ERROR_VALUE, 3, "g", "x", "non-empty");
}
END_TEST

START_TEST(missing_key_and_group)
{
    /* missing key: the line of [g] */
    expect_get_error("# c\n\n[g]\ny = 1\n", get_x_double, HIL_CONFIG_ERROR_MISSING, 3, "g", "x", "missing");
    expect_get_error("[h]\nx = 1\n[g]\ny = 1\n", get_x_vec3, HIL_CONFIG_ERROR_MISSING, 3, "g", "x",
                     "expected 3 numbers");
    expect_get_error("[g]\n", get_x_string, HIL_CONFIG_ERROR_MISSING, 1, "g", "x", "missing");
    /* missing group: line 0 */
    expect_get_error("[h]\nx = 1\n", get_x_int, HIL_CONFIG_ERROR_MISSING, 0, "g", "x", "group [g] is missing");
    expect_get_error("[h]\nx = 1\n", get_x_bool, HIL_CONFIG_ERROR_MISSING, 0, "g", "x", "group [g] is missing");
}
END_TEST

START_TEST(error_leaves_output)
{
    char *p = write_tmp("t.ini", "[g]\nx = 1; 2; bad\ny = bad\n");
    GError *e = NULL;
    hil_config_t *cfg = hil_config_load(p, &e);
    ck_assert_ptr_nonnull(cfg);
    double v[3] = {7, 7, 7}, y = 7;
    ck_assert_int_eq(hil_config_get_doubles(cfg, "g", "x", v, 3, &e), -1);
    g_clear_error(&e);
    ck_assert(v[0] == 7 && v[1] == 7 && v[2] == 7);
    ck_assert_int_eq(hil_config_get_double_opt(cfg, "g", "y", 1.0, &y, &e), -1);
    ck_assert_double_eq(y, 7);
    g_clear_error(&e);
    hil_config_destroy(cfg);
    g_free(p);
}
END_TEST

START_TEST(unknown_keys)
{
    char *p = write_tmp("t.ini", "[g]\n"
                                 "a = 1\n"
                                 "typo = 2\n"
                                 "b = 3\n"
                                 "typo2 = 4\n"
                                 "[empty]\n");
    GError *e = NULL;
    hil_config_t *cfg = hil_config_load(p, &e);
    ck_assert_ptr_nonnull(cfg);
    double a, b;
    ck_assert_int_eq(hil_config_get_double(cfg, "g", "a", &a, &e), 0);
    ck_assert_int_eq(hil_config_get_double(cfg, "g", "b", &b, &e), 0);
    ck_assert_int_eq(hil_config_finish(cfg, &e), -1);
    check_error(e, HIL_CONFIG_ERROR_UNKNOWN, p, 3, "g", "typo", "unknown key"); /* the first in file order */
    g_clear_error(&e);
    double t;
    ck_assert_int_eq(hil_config_get_double(cfg, "g", "typo", &t, &e), 0);
    ck_assert_int_eq(hil_config_finish(cfg, &e), -1);
    check_error(e, HIL_CONFIG_ERROR_UNKNOWN, p, 5, "g", "typo2", "unknown key");
    g_clear_error(&e);
    ck_assert_int_eq(hil_config_get_double(cfg, "g", "typo2", &t, &e), 0);
    ck_assert_int_eq(hil_config_finish(cfg, &e), -1); /* an empty group nobody asked about */
    check_error(e, HIL_CONFIG_ERROR_UNKNOWN, p, 6, "empty", NULL, "unknown group");
    g_clear_error(&e);
    ck_assert_int_eq(hil_config_get_double_opt(cfg, "empty", "z", 0.0, &t, &e), 0);
    ck_assert_int_eq(hil_config_finish(cfg, &e), 0);
    hil_config_destroy(cfg);
    g_free(p);
}
END_TEST

static void expect_load_error(const char *text, int code, int line, const char *group, const char *key,
                              const char *needle)
{
    char *p = write_tmp("t.ini", text);
    GError *e = NULL;
    ck_assert_ptr_null(hil_config_load(p, &e));
    check_error(e, code, p, line, group, key, needle);
    g_error_free(e);
    g_free(p);
}

START_TEST(syntax_errors)
{
    expect_load_error("[g]\nx = 1\nthis is not ini\n", HIL_CONFIG_ERROR_SYNTAX, 3, NULL, NULL,
                      "syntax error: expected '[group]', 'key = value' or a '#' comment, got 'this is not ini'");
    expect_load_error("x = 1\n[g]\n", HIL_CONFIG_ERROR_SYNTAX, 1, NULL, NULL, "before the first [group]");
    expect_load_error("# c\n[g\nx = 1\n", HIL_CONFIG_ERROR_SYNTAX, 2, NULL, NULL, "group header");
    expect_load_error("[g] trailing\n", HIL_CONFIG_ERROR_SYNTAX, 1, NULL, NULL, "group header");
    expect_load_error("[]\n", HIL_CONFIG_ERROR_SYNTAX, 1, NULL, NULL, "group header");
    expect_load_error("[g]\n= 1\n", HIL_CONFIG_ERROR_SYNTAX, 2, NULL, NULL, "got '= 1'");
    expect_load_error("[g]\nx = 1\n\nx = 2\n", HIL_CONFIG_ERROR_SYNTAX, 4, "g", "x", "given twice (first at line 2)");
    expect_load_error("[g]\nx = 1\n[h]\n[g]\n", HIL_CONFIG_ERROR_SYNTAX, 4, "g", NULL, "given twice (first at line 1)");
    expect_load_error("[a]b]\n", HIL_CONFIG_ERROR_SYNTAX, 1, NULL, NULL, "group header");
    expect_load_error("[g]\n\nx[de] = 1\n", HIL_CONFIG_ERROR_SYNTAX, 3, NULL, NULL, "key name");
}
END_TEST

START_TEST(crlf_ok)
{
    char *p = write_tmp("t.ini", "[g]\r\nx = 2.5\r\n");
    GError *e = NULL;
    hil_config_t *cfg = hil_config_load(p, &e);
    ck_assert_ptr_nonnull(cfg);
    double x = 0;
    ck_assert_int_eq(hil_config_get_double(cfg, "g", "x", &x, &e), 0);
    ck_assert_double_eq(x, 2.5);
    hil_config_destroy(cfg);
    g_free(p);
}
END_TEST

START_TEST(missing_file)
{
    char *p = g_build_filename(tmpdir, "does-not-exist.ini", NULL);
    GError *e = NULL;
    ck_assert_ptr_null(hil_config_load(p, &e));
    check_error(e, HIL_CONFIG_ERROR_FILE, p, 0, NULL, NULL, "cannot open");
    g_clear_error(&e);
    hil_robot_t r;
    ck_assert_int_eq(hil_robot_load(p, &r, &e), -1);
    check_error(e, HIL_CONFIG_ERROR_FILE, p, 0, NULL, NULL, "No such file");
    g_clear_error(&e);
    g_free(p);
}
END_TEST

/* The shipped bad fixtures, as an operator would meet them. */
START_TEST(fixtures)
{
    GError *e = NULL;
    char *p = repo_path("tests/data/config/syntax_error.ini");
    ck_assert_ptr_null(hil_config_load(p, &e));
    check_error(e, HIL_CONFIG_ERROR_SYNTAX, p, 4, NULL, NULL, "got 'joints 6'");
    g_clear_error(&e);
    g_free(p);

    p = repo_path("tests/data/config/trailing_junk.ini");
    hil_config_t *cfg = hil_config_load(p, &e);
    ck_assert_ptr_nonnull(cfg);
    double m;
    ck_assert_int_eq(hil_config_get_double(cfg, "base", "mass", &m, &e), -1);
    check_error(e, HIL_CONFIG_ERROR_VALUE, p, 4, "base", "mass", "expected a number, got '648kg'");
    g_clear_error(&e);
    hil_config_destroy(cfg);
    g_free(p);

    p = repo_path("tests/data/config/unknown_key.ini");
    cfg = hil_config_load(p, &e);
    ck_assert_ptr_nonnull(cfg);
    ck_assert_int_eq(hil_config_get_double(cfg, "link1", "mass", &m, &e), 0);
    ck_assert_int_eq(hil_config_finish(cfg, &e), -1);
    check_error(e, HIL_CONFIG_ERROR_UNKNOWN, p, 5, "link1", "mas", "unknown key");
    g_clear_error(&e);
    hil_config_destroy(cfg);
    g_free(p);
}
END_TEST

/* hil_config_check_text(): a writer's text through a loader (here: one
 * double [g] x in (0, 10), nothing else) before it is written; the
 * loader's message names the line, the scratch file's name does not show. */
static int load_g_x(const char *path, void *user, GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    double x;
    int rc = !c || hil_config_get_double_in(c, "g", "x", 0.0, 10.0, &x, err) != 0 || hil_config_finish(c, err) != 0;
    if (!rc)
        *(double *)user = x;
    hil_config_destroy(c);
    return rc ? -1 : 0;
}

START_TEST(writer_text_checked_by_its_loader)
{
    double x = -1.0;
    GError *err = NULL;
    ck_assert_int_eq(hil_config_check_text("[g]\nx = 2.5\n", load_g_x, &x, &err), 0);
    ck_assert_double_eq(x, 2.5);
    static const char *const bad[] = {"[g]\nx = 12\n", "[g]\nx = 1\ny = 2\n", "# c\n[g]\n\nx = nan\n", "[h]\nx = 1\n"};
    static const int line[] = {2, 3, 4, 0}; /* a missing group: line 0 */
    for (size_t k = 0; k < G_N_ELEMENTS(bad); k++) {
        ck_assert_int_eq(hil_config_check_text(bad[k], load_g_x, &x, &err), -1);
        ck_assert_ptr_nonnull(err);
        char *want = g_strdup_printf("the result would be refused: result:%d:", line[k]);
        ck_assert_msg(g_str_has_prefix(err->message, want), "case %zu: %s (want %s...)", k, err->message, want);
        ck_assert_ptr_null(strstr(err->message, "hil-config-"));
        g_free(want);
        g_clear_error(&err);
    }
}
END_TEST

static Suite *config_suite(void)
{
    Suite *s = suite_create("config");
    TCase *tc = tcase_create("table1");
    tcase_add_test(tc, table1_exact);
    tcase_add_test(tc, table1_axes_limits);
    tcase_add_test(tc, mass_helpers);
    suite_add_tcase(s, tc);

    tc = tcase_create("robot_errors");
    tcase_add_checked_fixture(tc, tmp_setup, tmp_teardown);
    tcase_add_test(tc, robot_bad_values);
    tcase_add_test(tc, robot_unknown_and_missing);
    suite_add_tcase(s, tc);

    tc = tcase_create("api");
    tcase_add_checked_fixture(tc, tmp_setup, tmp_teardown);
    tcase_add_test(tc, getters_ok);
    tcase_add_test(tc, bad_numbers);
    tcase_add_test(tc, huge_lines_give_bounded_errors);
    tcase_add_test(tc, bad_lists);
    tcase_add_test(tc, bad_other_types);
    tcase_add_test(tc, missing_key_and_group);
    tcase_add_test(tc, error_leaves_output);
    tcase_add_test(tc, unknown_keys);
    tcase_add_test(tc, syntax_errors);
    tcase_add_test(tc, crlf_ok);
    tcase_add_test(tc, missing_file);
    tcase_add_test(tc, fixtures);
    tcase_add_test(tc, writer_text_checked_by_its_loader);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(config_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
