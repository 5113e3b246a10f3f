/* config/frames.ini has one reader, hil_frames_load() (common/hil_frames.h):
 * the loader and every process that takes --frames refuse the same bad
 * files, each with the loader's one-line message on stderr and exit 2, and
 * accept the shipped file. The refusals come at start-up, before any bus
 * (the bus processes get memq://); the acceptance runs the bus processes
 * on a bus of the test's own until their first HEARTBEAT, then SIGTERM. */
#include <check.h>
#include <lcm/eventlog.h>
#include <math.h>

#include "common/hil_config.h"
#include "common/hil_frames.h"
#include "hil/hil_heartbeat_t.h"
#include "tests/testproc.h"

/* The shipped file's values, without its comments: the bad files are edits
 * of it (a test of its own text, so that a change of the shipped values
 * does not move the cases). */
static const char kGood[] = "[hand_eye]\n"
                            "p_EC = 0.30; 0; 0.05\n"
                            "q_EC = 0.5; -0.5; -0.5; 0.5\n"
                            "\n"
                            "[mockup]\n"
                            "p_GM = 0; 0; 0\n"
                            "q_GM = 0.5; -0.5; -0.5; 0.5\n";

/* A bad file: kGood with `from` replaced by `to` (from NULL: to appended;
 * to NULL: everything from `from` on cut), and the start of its message
 * after "FILE:": the line is that of the last line starting with at_line
 * (NULL: line 0). */
typedef struct bad_case {
    const char *name;
    const char *from, *to;
    const char *at_line;
    const char *expect; /* the message after "FILE:LINE: " starts with this */
} bad_case_t;

static const bad_case_t kBad[] = {
    {"q_norm_1.01", "q_EC = 0.5; -0.5; -0.5; 0.5", "q_EC = 0.505; -0.505; -0.505; 0.505", "q_EC",
     "[hand_eye] q_EC: expected a unit quaternion w; x; y; z (|1 - |q|| <= 1e-9), got '0.505; -0.505; -0.505; "
     "0.505'"},
    {"q_norm_0.9999", "q_GM = 0.5; -0.5; -0.5; 0.5", "q_GM = 0.49995; -0.49995; -0.49995; 0.49995", "q_GM",
     "[mockup] q_GM: expected a unit quaternion"},
    {"q_norm_1e-7_off", "q_EC = 0.5; -0.5; -0.5; 0.5", "q_EC = 0.50000005; -0.50000005; -0.50000005; 0.50000005",
     "q_EC", "[hand_eye] q_EC: expected a unit quaternion"},
    {"q_zero", "q_GM = 0.5; -0.5; -0.5; 0.5", "q_GM = 0; 0; 0; 0", "q_GM", "[mockup] q_GM: expected a unit quaternion"},
    {"p_nan", "p_EC = 0.30; 0; 0.05", "p_EC = 0.30; nan; 0.05", "p_EC",
     "[hand_eye] p_EC: expected 3 numbers separated by ';' (item 2 is not a finite number)"},
    {"q_nan", "q_GM = 0.5; -0.5; -0.5; 0.5", "q_GM = NaN; -0.5; -0.5; 0.5", "q_GM",
     "[mockup] q_GM: expected 4 numbers separated by ';' (item 1 is not a finite number)"},
    {"p_inf", "p_GM = 0; 0; 0", "p_GM = 0; inf; 0", "p_GM",
     "[mockup] p_GM: expected 3 numbers separated by ';' (item 2 is not a finite number)"},
    {"p_beyond_100m", "p_GM = 0; 0; 0", "p_GM = 0; 0; 100.5", "p_GM",
     "[mockup] p_GM: expected x; y; z in m with |p| <= 100.0, got '0; 0; 100.5'"},
    {"missing_key", "p_GM = 0; 0; 0\n", "", "[mockup]",
     "[mockup] p_GM: expected 3 numbers separated by ';', but the key is missing"},
    {"unknown_key", "q_EC = 0.5; -0.5; -0.5; 0.5\n", "q_EC = 0.5; -0.5; -0.5; 0.5\nq_CE = 0.5; 0.5; 0.5; -0.5\n",
     "q_CE", "[hand_eye] q_CE: unknown key (nothing reads it)"},
    {"wrong_count", "q_GM = 0.5; -0.5; -0.5; 0.5", "q_GM = 0.5; -0.5; -0.5", "q_GM",
     "[mockup] q_GM: expected 4 numbers separated by ';' (found 3)"},
    {"trailing_junk_value", "p_EC = 0.30; 0; 0.05", "p_EC = 0.30; 0; 0.05 m", "p_EC",
     "[hand_eye] p_EC: expected 3 numbers separated by ';' (item 3 is not a number)"},
    {"trailing_junk_line", NULL, "end\n", "end", "syntax error: expected '[group]', 'key = value' or a '#' comment"},
    {"missing_group", "\n[mockup]", NULL, NULL,
     "[mockup] p_GM: expected 3 numbers separated by ';', but the group [mockup] is missing"},
    {"unknown_group", NULL, "\n[camera]\nfx = 600\n", "[camera]", "[camera]: unknown group (nothing reads it)"},
    {"key_twice", NULL, "p_GM = 0; 0; 0\n", "p_GM", "[mockup] p_GM: given twice (first at line 6)"},
    {"no_such_file", "", "", NULL, "cannot open"},
};

/* 1-based line of the last line of text starting with prefix; 0 if none. */
static int line_of(const char *text, const char *prefix)
{
    int line = 0, n = 1;
    for (const char *s = text; *s; n++) {
        if (g_str_has_prefix(s, prefix))
            line = n;
        const char *nl = strchr(s, '\n');
        if (!nl)
            break;
        s = nl + 1;
    }
    return line;
}

/* The text of c, or NULL for "no file". */
static char *bad_text(const bad_case_t *c)
{
    if (c->from && !*c->from && c->to && !*c->to)
        return NULL;
    if (!c->from)
        return g_strconcat(kGood, c->to, NULL);
    const char *at = strstr(kGood, c->from);
    ck_assert_msg(at != NULL, "%s: '%s' not in the base text", c->name, c->from);
    GString *s = g_string_new_len(kGood, at - kGood);
    if (c->to) {
        g_string_append(s, c->to);
        g_string_append(s, at + strlen(c->from));
    }
    return g_string_free(s, FALSE);
}

/* ---- the loader ------------------------------------------------------------------ */

START_TEST(test_loader_accepts_shipped)
{
    char *p = g_build_filename(tp_root(), "config/frames.ini", NULL);
    GError *err = NULL;
    hil_frames_t f;
    ck_assert_msg(hil_frames_load(p, &f, &err) == 0, "%s", err ? err->message : "?");
    /* [hand_eye]: z_C = -x_E, C 0.30 m behind the tool tip; [mockup]: M at G */
    hil_vec3_t zC_E = hil_m3_col(hil_frames_T_EC(&f).R, 2);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(zC_E, hil_v3(-1, 0, 0))), 1e-12);
    ck_assert_double_le(hil_v3_norm(hil_v3_sub(f.p_EC, hil_v3(0.30, 0, 0.05))), 1e-15);
    ck_assert_double_le(fabs(hil_quat_norm(f.q_GM) - 1.0), 1e-15);
    ck_assert_double_eq(hil_v3_norm(f.p_GM), 0.0);
    g_free(p);
}
END_TEST

/* The tolerance: 1e-10 off is in, 2e-9 off is not. */
START_TEST(test_loader_tolerance)
{
    char *dir = tp_dir_new("hil-test-frames");
    const double off[] = {1e-10, -1e-10, 2e-9, -2e-9};
    for (int i = 0; i < 4; i++) {
        double h = 0.5 * (1.0 + off[i]);
        char q[160];
        g_snprintf(q, sizeof q, "q_EC = %.17g; %.17g; %.17g; %.17g", h, -h, -h, h);
        bad_case_t c = {"tol", "q_EC = 0.5; -0.5; -0.5; 0.5", q, NULL, NULL};
        char *text = bad_text(&c), *p = g_build_filename(dir, "frames.ini", NULL);
        ck_assert(g_file_set_contents(p, text, -1, NULL));
        GError *err = NULL;
        hil_frames_t f = {.p_EC = {7, 7, 7}};
        int rc = hil_frames_load(p, &f, &err);
        if (fabs(off[i]) < 1e-9) {
            ck_assert_msg(rc == 0, "%g off: %s", off[i], err ? err->message : "?");
            ck_assert_double_le(fabs(hil_quat_norm(f.q_EC) - 1.0), 1e-15); /* normalised */
        } else {
            ck_assert_msg(rc == -1 && err && strstr(err->message, "[hand_eye] q_EC: expected a unit quaternion"),
                          "%g off: %s", off[i], err ? err->message : "accepted");
            ck_assert_double_eq(f.p_EC.x, 7.0); /* untouched */
        }
        g_clear_error(&err);
        g_unlink(p);
        g_free(p);
        g_free(text);
    }
    tp_dir_remove(dir);
}
END_TEST

/* ---- every reader ---------------------------------------------------------------- */

/* A process that reads the frames file: its arguments, "@F" for --frames'
 * file, "@L" for a log, "@U" for --lcm-url. bus: a node (accepted: runs
 * until SIGTERM); else the exit status on the shipped file. */
typedef struct proc {
    const char *tag, *bin;
    const char *args[6];
    int bus, ok_exit;
} proc_t;

static const proc_t kProcs[] = {
    {"controller", "hil-controller", {"@U", "@F", NULL}, 1, 0},
    {"controller-check", "hil-controller", {"--check-scenario=config/scenario/paper.ini", "@F", NULL}, 0, 0},
    {"rig", "hil-rig", {"@U", "@F", NULL}, 1, 0},
    {"fakecam", "hil-fakecam", {"@U", "@F", NULL}, 1, 0},
    {"estimate", "hil-estimate", {"@F", "@L", NULL}, 0, 0},
    {"report", "hil-report", {"@F", "--no-figures", "@L", NULL}, 0, 0},
    {"chainnoise", "hil-chainnoise", {"@F", "@L", NULL}, 0, 1}, /* 1: the log has no camera pair */
};
#define NPROCS ((int)G_N_ELEMENTS(kProcs))

/* A log of one event nobody decodes: past the config, each tool reads it and ends. */
static char *write_log(const char *dir)
{
    char *p = g_build_filename(dir, "one.lcmlog", NULL);
    lcm_eventlog_t *l = lcm_eventlog_create(p, "w");
    ck_assert_ptr_nonnull(l);
    char data[4] = {1, 2, 3, 4};
    lcm_eventlog_event_t ev = {.timestamp = 1000, .channellen = 7, .channel = "NOTHING", .datalen = 4, .data = data};
    ck_assert_int_eq(lcm_eventlog_write_event(l, &ev), 0);
    lcm_eventlog_destroy(l);
    return p;
}

/* Start proc in the repository root (its other configs at their defaults). */
static pid_t spawn_proc(const char *dir, const char *tag, const proc_t *pr, const char *frames, const char *log,
                        const char *url)
{
    char *rel = tp_bin(pr->bin), *bin = g_canonicalize_filename(rel, NULL);
    char *fa = g_strdup_printf("--frames=%s", frames), *ua = g_strdup_printf("--lcm-url=%s", url);
    const char *argv[8];
    int n = 0;
    argv[n++] = bin;
    for (int i = 0; pr->args[i]; i++) {
        const char *a = pr->args[i];
        argv[n++] = strcmp(a, "@F") == 0 ? fa : strcmp(a, "@L") == 0 ? log : strcmp(a, "@U") == 0 ? ua : a;
    }
    argv[n] = NULL;
    pid_t pid = tp_spawn_argv(dir, tag, argv, tp_root());
    g_free(ua);
    g_free(fa);
    g_free(bin);
    g_free(rel);
    return pid;
}

/* "hil-x: MSG" is a whole line of err. */
static int has_line(const char *err, const char *prog, const char *msg)
{
    char *line = g_strdup_printf("%s: %s\n", prog, msg);
    const char *at = strstr(err, line);
    int ok = at && (at == err || at[-1] == '\n');
    g_free(line);
    return ok;
}

/* Every bad file: the loader's message is one line "FILE:LINE: ..." as the
 * case expects, and every process prints exactly it and exits 2. */
START_TEST(test_every_reader_refuses_every_bad_file)
{
    char *dir = tp_dir_new("hil-test-frames");
    char *log = write_log(dir);
    int n_bad = (int)G_N_ELEMENTS(kBad), refused = 0;
    GString *matrix = g_string_new(NULL);
    for (int c = 0; c < n_bad; c++) {
        const bad_case_t *bc = &kBad[c];
        char *name = g_strdup_printf("%s.ini", bc->name), *path = g_build_filename(dir, name, NULL);
        char *text = bad_text(bc);
        if (text)
            ck_assert(g_file_set_contents(path, text, -1, NULL));
        int line = bc->at_line ? line_of(text, bc->at_line) : 0;
        ck_assert_msg(!bc->at_line || line > 0, "%s: no line '%s'", bc->name, bc->at_line);

        GError *err = NULL;
        hil_frames_t f;
        ck_assert_msg(hil_frames_load(path, &f, &err) == -1 && err, "%s: the loader accepts it", bc->name);
        ck_assert(err->domain == HIL_CONFIG_ERROR);
        char *want = g_strdup_printf("%s:%d: %s", path, line, bc->expect);
        ck_assert_msg(g_str_has_prefix(err->message, want), "%s: '%s', expected it to start '%s'", bc->name,
                      err->message, want);
        ck_assert_msg(!strchr(err->message, '\n'), "%s: not one line: '%s'", bc->name, err->message);

        pid_t pid[NPROCS];
        char tag[NPROCS][96];
        for (int p = 0; p < NPROCS; p++) {
            g_snprintf(tag[p], sizeof tag[p], "%s-%s", kProcs[p].tag, bc->name);
            pid[p] = spawn_proc(dir, tag[p], &kProcs[p], path, log, "memq://");
        }
        g_string_append_printf(matrix, "%-20s", bc->name);
        for (int p = 0; p < NPROCS; p++) {
            int st = tp_wait(pid[p], 30000000, NULL);
            char *e = tp_read(dir, tag[p], "err");
            ck_assert_msg(st == 2, "%s on %s: exit %d, stderr '%s'", kProcs[p].tag, bc->name, st, e);
            ck_assert_msg(has_line(e, kProcs[p].bin, err->message), "%s on %s: stderr '%s' lacks the line '%s: %s'",
                          kProcs[p].tag, bc->name, e, kProcs[p].bin, err->message);
            g_string_append_printf(matrix, " %s:%d", kProcs[p].tag, st);
            refused++;
            g_free(e);
        }
        g_string_append_c(matrix, '\n');
        g_free(want);
        g_error_free(err);
        g_free(text);
        g_unlink(path);
        g_free(path);
        g_free(name);
    }
    printf("frames refusals (exit status per process):\n%s", matrix->str);
    ck_assert_int_eq(refused, n_bad * NPROCS);
    g_string_free(matrix, TRUE);
    g_unlink(log);
    g_free(log);
    tp_dir_remove(dir);
}
END_TEST

/* HEARTBEATs seen, by pid. */
static void on_heartbeat(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    GHashTable *seen = user;
    hil_heartbeat_t hb;
    if (hil_heartbeat_t_decode(rbuf->data, 0, (int)rbuf->data_size, &hb) < 0)
        return;
    g_hash_table_add(seen, GINT_TO_POINTER(hb.pid));
    hil_heartbeat_t_decode_cleanup(&hb);
}

/* The shipped file: the tools end with their usual status, the bus
 * processes come up (a HEARTBEAT) and end with 0 on SIGTERM; no stderr
 * line names the file. */
START_TEST(test_every_reader_accepts_shipped)
{
    char *dir = tp_dir_new("hil-test-frames");
    char *log = write_log(dir), *path = g_build_filename(tp_root(), "config/frames.ini", NULL);
    char *url = tp_url(0);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    GHashTable *seen = g_hash_table_new(g_direct_hash, g_direct_equal);
    lcm_subscribe(lcm, "HEARTBEAT", on_heartbeat, seen);
    pid_t pid[NPROCS];
    for (int p = 0; p < NPROCS; p++)
        pid[p] = spawn_proc(dir, kProcs[p].tag, &kProcs[p], path, log, url);
    for (int p = 0; p < NPROCS; p++) {
        int st;
        if (kProcs[p].bus) {
            int64_t end = tp_mono_us() + 30000000;
            while (!g_hash_table_contains(seen, GINT_TO_POINTER(pid[p])) && tp_mono_us() < end &&
                   waitpid(pid[p], &st, WNOHANG) == 0)
                tp_pump(lcm, 20);
            int up = g_hash_table_contains(seen, GINT_TO_POINTER(pid[p]));
            kill(pid[p], SIGTERM);
            st = tp_wait(pid[p], 30000000, lcm);
            char *e = tp_read(dir, kProcs[p].tag, "err");
            ck_assert_msg(up, "%s: no HEARTBEAT (exit %d), stderr '%s'", kProcs[p].tag, st, e);
            g_free(e);
        } else {
            st = tp_wait(pid[p], 30000000, lcm);
        }
        char *e = tp_read(dir, kProcs[p].tag, "err");
        ck_assert_msg(st == kProcs[p].ok_exit, "%s: exit %d, expected %d; stderr '%s'", kProcs[p].tag, st,
                      kProcs[p].ok_exit, e);
        ck_assert_msg(!strstr(e, path) && !strstr(e, "frames.ini"), "%s: stderr names the frames file: '%s'",
                      kProcs[p].tag, e);
        g_free(e);
    }
    g_hash_table_destroy(seen);
    lcm_destroy(lcm);
    g_free(url);
    g_free(path);
    g_unlink(log);
    g_free(log);
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("frames");
    TCase *tc = tcase_create("loader");
    tcase_add_test(tc, test_loader_accepts_shipped);
    tcase_add_test(tc, test_loader_tolerance);
    suite_add_tcase(s, tc);
    tc = tcase_create("readers");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, test_every_reader_refuses_every_bad_file);
    tcase_add_test(tc, test_every_reader_accepts_shipped);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
