/* The layout docs/ARCHITECTURE.md promises, checked on the tree:
 *  - every process and tool main (<module>/main_*.c) is argument handling
 *    and a call: at most 80 lines;
 *  - no project source file (outside tests/, bench/, fuzz/) over 600 lines
 *    without its reason ("Over 600 lines: ...") in its header comment;
 *  - the layers link without tricks: no --start-group in the Makefile, and
 *    the generated types (build/gen/c) include nothing from common/. */
#include "tests/testproc.h"

#include <string.h>

static const char *const kModules[] = {"common",     "plant",  "camera", "estimator", "rig",
                                       "controller", "launch", "tools",  "report",    "campaign"};

static int count_lines(const char *text)
{
    int n = 0;
    for (const char *p = text; *p; p++)
        n += *p == '\n';
    return n;
}

/* Each .c/.cpp/.h file of dir (relative to the root): fn(path, text, user). */
static int each_source(const char *rel, void (*fn)(const char *, const char *, void *), void *user)
{
    char *dir = g_build_filename(tp_root(), rel, NULL);
    GDir *d = g_dir_open(dir, 0, NULL);
    ck_assert_msg(d != NULL, "no directory %s", dir);
    int n = 0;
    const char *name;
    while ((name = g_dir_read_name(d))) {
        if (!g_str_has_suffix(name, ".c") && !g_str_has_suffix(name, ".cpp") && !g_str_has_suffix(name, ".h"))
            continue;
        char *path = g_build_filename(dir, name, NULL), *text = NULL;
        ck_assert(g_file_get_contents(path, &text, NULL, NULL));
        char *shown = g_build_filename(rel, name, NULL);
        fn(shown, text, user);
        n++;
        g_free(shown);
        g_free(text);
        g_free(path);
    }
    g_dir_close(d);
    g_free(dir);
    return n;
}

static void check_main(const char *path, const char *text, void *user)
{
    const char *base = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
    if (!g_str_has_prefix(base, "main_"))
        return;
    ++*(int *)user;
    ck_assert_msg(count_lines(text) <= 80, "%s: %d lines (a main is argument handling and a call: <= 80)", path,
                  count_lines(text));
}

START_TEST(mains_are_short)
{
    int mains = 0;
    for (size_t m = 0; m < G_N_ELEMENTS(kModules); m++)
        each_source(kModules[m], check_main, &mains);
    ck_assert_int_ge(mains, 20);
}
END_TEST

static void check_size(const char *path, const char *text, void *user)
{
    (void)user;
    if (count_lines(text) <= 600)
        return;
    /* the reason sits in the file's first comment */
    const char *end = strstr(text, "*/");
    ck_assert_msg(end && g_strstr_len(text, end - text, "Over 600 lines"),
                  "%s: %d lines with no reason (\"Over 600 lines: ...\") in its header comment", path,
                  count_lines(text));
}

START_TEST(long_files_say_why)
{
    int n = 0;
    for (size_t m = 0; m < G_N_ELEMENTS(kModules); m++)
        n += each_source(kModules[m], check_size, NULL);
    ck_assert_int_ge(n, 100);
}
END_TEST

static void check_gen(const char *path, const char *text, void *user)
{
    (void)user;
    ck_assert_msg(!strstr(text, "\"common/"), "%s includes common/: the generated types are below common", path);
}

START_TEST(layers_link_without_tricks)
{
    char *mk = g_build_filename(tp_root(), "Makefile", NULL), *text = NULL;
    ck_assert(g_file_get_contents(mk, &text, NULL, NULL));
    ck_assert_msg(!strstr(text, "-Wl,--start-group"), "the Makefile links with --start-group");
    g_free(text);
    g_free(mk);
    /* the generated C next to the test binaries (HIL_BIN is BUILD/bin) */
    const char *bin = getenv("HIL_BIN");
    ck_assert_msg(bin != NULL, "HIL_BIN not set (make check sets it)");
    char *gen = g_build_filename(bin, "..", "gen", "c", NULL);
    char *rel = g_path_is_absolute(gen) ? NULL : gen;
    char *abs = rel ? g_build_filename(tp_root(), gen, NULL) : g_strdup(gen);
    GDir *d = g_dir_open(abs, 0, NULL);
    ck_assert_msg(d != NULL, "no generated code in %s", abs);
    g_dir_close(d);
    /* each_source() takes a path relative to the root: the generated tree is in it */
    char *root_rel = g_str_has_prefix(abs, tp_root()) ? g_strdup(abs + strlen(tp_root()) + 1) : g_strdup(abs);
    int n = each_source(root_rel, check_gen, NULL);
    char *hdr = g_build_filename(root_rel, "hil", NULL);
    n += each_source(hdr, check_gen, NULL);
    ck_assert_int_ge(n, 20);
    g_free(hdr);
    g_free(root_rel);
    g_free(abs);
    g_free(gen);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("layout");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, mains_are_short);
    tcase_add_test(tc, long_files_say_why);
    tcase_add_test(tc, layers_link_without_tricks);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
