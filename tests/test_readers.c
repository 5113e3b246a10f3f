/* One reader per config file (issue 24): every process and tool that reads
 * a file kind refuses the same defect the same way. For each kind, a table
 * of bad cases (a bad value, an unknown key or group, a missing required
 * key, a bad quaternion...), each a shipped file with one line changed,
 * is fed to every binary that reads that kind; each must refuse at
 * configure time (no bus) with exit status 2 and one stderr line
 * "NAME: FILE:LINE: [group] key: ...", the text after "NAME: " the same
 * for all of them. A scenario defect goes to the readers of its group
 * (hil_scenario_load(): the controller never reads [truth]); an unknown
 * group to all of them. Under the sanitizers the first case of each kind
 * only: every binary still runs. */
#include <check.h>
#include <glib.h>
#include <string.h>

#include "common/hil_scenario.h"
#include "tests/testproc.h"
#include "tests/testscale.h"

/* A binary reading the kind: its option for the file, other arguments
 * (a log that is never reached), and for a scenario the groups it reads. */
typedef struct reader {
    const char *bin, *opt;
    const char *extra[3];
    unsigned groups;
} reader_t;

/* A defect: the shipped file with the first `find` replaced by `repl`
 * (repl NULL: the line removed); `where` is in the message; `groups`: of
 * a scenario, the group the defect is in (0: every reader). */
typedef struct bad_case {
    const char *find, *repl, *where;
    unsigned groups;
} bad_case_t;

typedef struct kind {
    const char *name, *file;
    const reader_t *readers;
    const bad_case_t *cases;
} kind_t;

#define NOLOG "/nonexistent/readers.lcmlog"
#define ALLG 0u

static const reader_t kScenarioReaders[] = {
    {"hil-plant", "--scenario", {NULL}, HIL_SCN_ALL},
    {"hil-controller", "--scenario", {NULL}, HIL_SCN_NOMINAL | HIL_SCN_INITIAL | HIL_SCN_TARGET},
    {"hil-controller", "--check-scenario", {NULL}, HIL_SCN_NOMINAL | HIL_SCN_INITIAL | HIL_SCN_TARGET},
    {"hil-estimate", "--scenario", {NOLOG, NULL}, HIL_SCN_NOMINAL | HIL_SCN_TARGET},
    {"hil-fakecam", "--scenario", {NULL}, HIL_SCN_TARGET | HIL_SCN_BLACKOUT},
    {"hil-camera", "--scenario", {NULL}, HIL_SCN_BLACKOUT},
    {"hil-report", "--scenario", {NOLOG, NULL}, HIL_SCN_TRUTH | HIL_SCN_TARGET | HIL_SCN_MASS_CHANGE},
    {"hil-chainnoise", "--scenario", {NOLOG, NULL}, HIL_SCN_TARGET},
    {"hil-identdesign", "--scenario", {NULL}, HIL_SCN_NOMINAL | HIL_SCN_INITIAL | HIL_SCN_TARGET | HIL_SCN_PLANT},
    {"hil-rig", "--scenario", {NULL}, HIL_SCN_TARGET | HIL_SCN_PLANT},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kScenarioCases[] = {
    {"q_TG = 0; 0; 0; 1", "q_TG = 0; 0; 0; 1.01", "[target] q_TG", HIL_SCN_TARGET},
    {"[plant]\n", "[plants]\ndt = 0.001\n[plant]\n", "[plants]", ALLG},
    {"p_TG = -0.6; 0; 0", "p_TG = -0.6; 0; 0\np_GT = 0; 0; 0", "[target] p_GT", HIL_SCN_TARGET},
    {"p_TG = -0.6; 0; 0", NULL, "[target] p_TG", HIL_SCN_TARGET},
    {"m0 = 680", "m0 = 0.5", "[nominal] m0", HIL_SCN_NOMINAL},
    {"q_IB = 1; 0; 0; 0", "q_IB = 1; 0; 0", "[initial] q_IB", HIL_SCN_INITIAL},
    {"inertia = 198; 198; 198", "inertia = 198; 198; 500", "[truth] inertia", HIL_SCN_TRUTH},
    {"truth_rate_hz = 100", "truth_rate_hz = 300", "[plant] truth_rate_hz", HIL_SCN_PLANT},
    {"p_TG = -0.6; 0; 0", "p_TG = -600; 0; 0", "[target] p_TG", HIL_SCN_TARGET},
    {"[plant]\n", "[blackout]\nstart = 10\nduration = -2\n[plant]\n", "[blackout] duration", HIL_SCN_BLACKOUT},
    {"[plant]\n", "[blackout]\nstart = 10\n[plant]\n", "[blackout] duration", HIL_SCN_BLACKOUT},
    {"[plant]\n", "[mass_change]\nstart = 10\nduration = 0\ndm0 = -700\n[plant]\n", "[mass_change] dm0",
     HIL_SCN_MASS_CHANGE},
    {"[plant]\n", "[mass_change]\nstart = 10\ndm0 = 50\n[plant]\n", "[mass_change] duration", HIL_SCN_MASS_CHANGE},
    {NULL, NULL, NULL, 0},
};

static const reader_t kFramesReaders[] = {
    {"hil-controller", "--frames", {NULL}, 0},
    {"hil-estimate", "--frames", {NOLOG, NULL}, 0},
    {"hil-fakecam", "--frames", {NULL}, 0},
    {"hil-report", "--frames", {NOLOG, NULL}, 0},
    {"hil-chainnoise", "--frames", {NOLOG, NULL}, 0},
    {"hil-identdesign", "--frames", {NULL}, 0},
    {"hil-rig", "--frames", {NULL}, 0},
    {"hil-calibrate", "--frames", {"hand-eye", "--camera=config/camera/camera.ini", NULL}, 0},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kFramesCases[] = {
    {"q_EC = 0.5; -0.5; -0.5; 0.5", "q_EC = 0.5; -0.5; -0.5; 0.5000001", "[hand_eye] q_EC", 0},
    {"p_GM = 0; 0; 0", "p_GM = 0; 0; 0\np_MG = 0; 0; 0", "[mockup] p_MG", 0},
    {"p_GM = 0; 0; 0", NULL, "[mockup] p_GM", 0},
    {"p_EC = 0.30; 0; 0.05", "p_EC = 300; 0; 0.05", "[hand_eye] p_EC", 0},
    {"[mockup]", "[mock_up]", "the group [mockup] is missing", 0},
    {NULL, NULL, NULL, 0},
};

static const reader_t kEstimatorReaders[] = {
    {"hil-controller", "--estimator", {NULL}, 0},
    {"hil-estimate", "--config", {NOLOG, NULL}, 0},
    {"hil-identdesign", "--estimator", {NULL}, 0},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kEstimatorCases[] = {
    {"method = integral", "method = integrals", "[estimator] method", 0},
    {"sigma_camera = 0.001", "sigma_camera = 0.001\nsigma_kamera = 0.001", "[estimator] sigma_kamera", 0},
    {"[samples]", "[sample]", "the group [samples] is missing", 0},
    {"sigma_gyro = 3e-5", NULL, "[estimator] sigma_gyro", 0},
    {NULL, NULL, NULL, 0},
};

static const reader_t kRobotReaders[] = {
    {"hil-plant", "--robot", {NULL}, 0},
    {"hil-joints", "--robot", {NULL}, 0},
    {"hil-jog", "--robot", {NULL}, 0},
    {"hil-controller", "--robot", {NULL}, 0},
    {"hil-estimate", "--robot", {NOLOG, NULL}, 0},
    {"hil-identdesign", "--robot", {NULL}, 0},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kRobotCases[] = {
    {"mass = 648", "mass = -648", "[base] mass", 0},
    {"size = 1.8; 1.8; 1.8", "size = 1.8; 1.8; 1.8\nsise = 1", "[base] sise", 0},
    {NULL, NULL, NULL, 0},
};

static const reader_t kControllerReaders[] = {
    {"hil-controller", "--config", {NULL}, 0},
    {"hil-identdesign", "--config", {NULL}, 0},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kControllerCases[] = {
    {"period = 0.25", "period = -0.25", "[controller] period", 0},
    {"period = 0.25", "period = 0.25\nperiode = 1", "[controller] periode", 0},
    {NULL, NULL, NULL, 0},
};

static const reader_t kRigReaders[] = {
    {"hil-rig", "--config", {NULL}, 0},
    {"hil-identdesign", "--rig", {NULL}, 0},
    {"hil-calibrate", "--rig", {"hand-eye", "--camera=config/camera/camera.ini", NULL}, 0},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kRigCases[] = {
    {"q_Lb = 1; 0; 0; 0", "q_Lb = 1; 0; 0; 0.1", "[robot_a] q_Lb", 0},
    {"p_Lb = 0; 0; 0", "p_Lb = 0; 0; 0\np_bL = 0; 0; 0", "[robot_a] p_bL", 0},
    {NULL, NULL, NULL, 0},
};

static const reader_t kRigRobotReaders[] = {
    {"hil-rig", "--robot", {NULL}, 0},
    {"hil-identdesign", "--rig-robot", {NULL}, 0},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kRigRobotCases[] = {
    {"a1 = 0.260", "a1 = 2.6e1", "[geometry] a1", 0},
    {"c4 = 0.115", NULL, "[geometry] c4", 0},
    {NULL, NULL, NULL, 0},
};

/* Kinds with one reader (hil-calibrate reads the camera and bundle files as
 * hil-camera does): still exit 2 and a located one-line message. */
static const reader_t kCameraReaders[] = {{"hil-camera", "--config", {NULL}, 0},
                                          {"hil-calibrate", "--camera", {"intrinsics", NULL}, 0},
                                          {NULL, NULL, {NULL}, 0}};
static const bad_case_t kCameraCases[] = {{"fx = 1000", "fx = -1000", "[camera] fx", 0},
                                          {"kind = render", "kind = firewire", "[source] kind", 0},
                                          {NULL, NULL, NULL, 0}};
static const reader_t kBundleReaders[] = {
    {"hil-camera", "--bundle", {NULL}, 0},
    {"hil-calibrate", "--target", {"intrinsics", "--camera=config/camera/camera.ini", NULL}, 0},
    {NULL, NULL, {NULL}, 0}};
static const bad_case_t kBundleCases[] = {{"plate_w = 0.30", "plate_w = 0.30\nplate_v = 1", "[bundle] plate_v", 0},
                                          {NULL, NULL, NULL, 0}};
static const reader_t kJointsReaders[] = {
    {"hil-joints", "--config", {NULL}, 0},
    {"hil-identdesign", "--joints", {NULL}, 0},
    {NULL, NULL, {NULL}, 0},
};
static const bad_case_t kJointsCases[] = {
    {"accel_max = 0.35", "accel_max = -0.35", "[servo] accel_max", 0},
    {"alpha = 0.4", "alpha = 0.4\nalfa = 0.4", "[servo] alfa", 0},
    {NULL, NULL, NULL, 0},
};
static const reader_t kGyroReaders[] = {{"hil-gyro", "--config", {NULL}, 0}, {NULL, NULL, {NULL}, 0}};
static const bad_case_t kGyroCases[] = {{"rate = 100", "rate = 100\nrat = 1", "[gyro] rat", 0}, {NULL, NULL, NULL, 0}};
static const reader_t kSetReaders[] = {{"hil-launch", NULL, {"--dry-run", NULL}, 0}, {NULL, NULL, {NULL}, 0}};
static const bad_case_t kSetCases[] = {{"mode = lockstep", "mode = lockstop", "[set] mode", 0}, {NULL, NULL, NULL, 0}};
static const reader_t kCampaignReaders[] = {{"hil-campaign", NULL, {"--check-only", NULL}, 0}, {NULL, NULL, {NULL}, 0}};
static const bad_case_t kCampaignCases[] = {{"runs = 50", "runs = 0", "[campaign] runs", 0}, {NULL, NULL, NULL, 0}};

static const kind_t kKinds[] = {
    {"scenario", "config/scenario/paper.ini", kScenarioReaders, kScenarioCases},
    {"frames", "config/frames.ini", kFramesReaders, kFramesCases},
    {"estimator", "config/estimator.ini", kEstimatorReaders, kEstimatorCases},
    {"robot", "config/robot/table1.ini", kRobotReaders, kRobotCases},
    {"controller", "config/controller.ini", kControllerReaders, kControllerCases},
    {"rig", "config/rig/rig.ini", kRigReaders, kRigCases},
    {"rig robot", "config/rig/kr16.ini", kRigRobotReaders, kRigRobotCases},
    {"camera", "config/camera/camera.ini", kCameraReaders, kCameraCases},
    {"bundle", "config/camera/bundle.ini", kBundleReaders, kBundleCases},
    {"joints", "config/joints.ini", kJointsReaders, kJointsCases},
    {"gyro", "config/gyro.ini", kGyroReaders, kGyroCases},
    {"set", "config/sets/plant-side.ini", kSetReaders, kSetCases},
    {"campaign", "config/campaign/paper.ini", kCampaignReaders, kCampaignCases},
};

/* The shipped file with the case applied, written into dir. */
static char *write_case(const char *dir, const kind_t *k, int ci)
{
    const bad_case_t *c = &k->cases[ci];
    char *src = g_build_filename(tp_root(), k->file, NULL), *text = NULL;
    ck_assert_msg(g_file_get_contents(src, &text, NULL, NULL), "%s", src);
    char *at = strstr(text, c->find);
    ck_assert_msg(at != NULL, "%s: no '%s'", k->file, c->find);
    GString *s = g_string_new_len(text, at - text);
    if (c->repl)
        g_string_append(s, c->repl);
    const char *rest = at + strlen(c->find);
    if (!c->repl && *rest == '\n')
        rest++;
    g_string_append(s, rest);
    char *name = g_strdup_printf("%s-%d.ini", k->name, ci), *path = g_build_filename(dir, name, NULL);
    for (char *p = strrchr(path, '/'); p && *p; p++)
        if (*p == ' ')
            *p = '_';
    ck_assert(g_file_set_contents(path, s->str, -1, NULL));
    g_string_free(s, TRUE);
    g_free(name);
    g_free(text);
    g_free(src);
    return path;
}

static int reads_case(const reader_t *r, const bad_case_t *c)
{
    return c->groups == ALLG || r->groups == 0 || (r->groups & c->groups) != 0;
}

/* Feed case ci of kind k to each of its readers at once; check them. */
static void check_case(const char *dir, const kind_t *k, int ci)
{
    const bad_case_t *c = &k->cases[ci];
    char *path = write_case(dir, k, ci);
    pid_t pid[16];
    int n = 0;
    char *bins[16], *args[16];
    for (const reader_t *r = k->readers; r->bin; r++, n++) {
        if (!reads_case(r, c)) {
            pid[n] = 0;
            continue;
        }
        char *rel = tp_bin(r->bin);
        bins[n] = g_canonicalize_filename(rel, NULL);
        g_free(rel);
        args[n] = r->opt ? g_strdup_printf("%s=%s", r->opt, path) : g_strdup(path);
        const char *argv[8] = {bins[n], args[n]};
        int a = 2;
        for (int e = 0; e < 3 && r->extra[e]; e++)
            argv[a++] = r->extra[e];
        argv[a] = NULL;
        char tag[32];
        g_snprintf(tag, sizeof tag, "r%d", n);
        pid[n] = tp_spawn_argv(dir, tag, argv, tp_root());
    }
    char *first = NULL;
    const char *first_bin = NULL;
    for (int i = 0; i < n; i++) {
        if (!pid[i])
            continue;
        const reader_t *r = &k->readers[i];
        int st = tp_wait(pid[i], 20000000, NULL);
        char tag[32];
        g_snprintf(tag, sizeof tag, "r%d", i);
        char *err = tp_read(dir, tag, "err");
        ck_assert_msg(st == 2, "%s case %d (%s): %s %s: exit %d, stderr: %s", k->name, ci, c->where, r->bin,
                      r->opt ? r->opt : "", st, err);
        /* the first line: "NAME: FILE:LINE: [group] key: ..." */
        char *nl = strchr(err, '\n');
        if (nl)
            *nl = '\0';
        char *prefix = g_strdup_printf("%s: ", r->bin);
        ck_assert_msg(g_str_has_prefix(err, prefix), "%s case %d: %s: '%s'", k->name, ci, r->bin, err);
        const char *msg = err + strlen(prefix);
        char *loc = g_strdup_printf("%s:", path);
        ck_assert_msg(g_str_has_prefix(msg, loc) && g_ascii_isdigit(msg[strlen(loc)]),
                      "%s case %d: %s names no FILE:LINE: '%s'", k->name, ci, r->bin, msg);
        ck_assert_msg(strstr(msg, c->where) != NULL, "%s case %d: %s: no '%s' in '%s'", k->name, ci, r->bin, c->where,
                      msg);
        if (!first) {
            first = g_strdup(msg);
            first_bin = r->bin;
        } else {
            ck_assert_msg(strcmp(first, msg) == 0, "%s case %d: %s and %s differ:\n  %s\n  %s", k->name, ci, first_bin,
                          r->bin, first, msg);
        }
        g_free(loc);
        g_free(prefix);
        g_free(err);
        g_free(bins[i]);
        g_free(args[i]);
    }
    ck_assert_msg(first != NULL, "%s case %d: no reader", k->name, ci);
    g_free(first);
    g_free(path);
}

START_TEST(every_reader_refuses_identically)
{
    const kind_t *k = &kKinds[_i];
    char *dir = tp_dir_new("hil-test-readers");
    int n = 0;
    while (k->cases[n].find)
        n++;
    if (T_SANITIZED)
        n = 1; /* fewer cases, never fewer binaries */
    for (int ci = 0; ci < n; ci++)
        check_case(dir, k, ci);
    tp_dir_remove(dir);
}
END_TEST

/* The scenario loader is the one of every group: a reader that asks for
 * fewer groups gets the same values of the ones it asked for. */
START_TEST(scenario_load_keeps_only_the_groups_asked_for)
{
    char *path = g_build_filename(tp_root(), "config/scenario/paper.ini", NULL);
    hil_scenario_t all, tg;
    GError *err = NULL;
    ck_assert_msg(hil_scenario_load(path, HIL_SCN_ALL, &all, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_msg(hil_scenario_load(path, HIL_SCN_TARGET, &tg, &err) == 0, "%s", err ? err->message : "?");
    ck_assert_int_eq(memcmp(&all.target, &tg.target, sizeof tg.target), 0);
    ck_assert(tg.truth.m0 == 0.0 && tg.nominal.m0 == 0.0 && tg.plant.dt == 0.0);
    ck_assert(all.truth.m0 == 648.0);
    g_free(path);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("readers");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_loop_test(tc, every_reader_refuses_identically, 0, (int)G_N_ELEMENTS(kKinds));
    tcase_add_test(tc, scenario_load_keeps_only_the_groups_asked_for);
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
