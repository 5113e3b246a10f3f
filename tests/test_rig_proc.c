/* hil-rig as a process: bad config and command line (one line, exit 2),
 * --help, the offline --script run with its margins and picture, and live
 * on a bus of its own: tracking PLANT_TRUTH, bad truth counted in the
 * HEARTBEAT, the watchdog's RIG_FAULT, the RIG_RESET and a clean SIGTERM. */
#include <check.h>
#include <math.h>

#include "common/hil_node.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_fault_t.h"
#include "hil/hil_rig_state_t.h"
#include "hil/hil_robot_state_t.h"
#include "rig/rig.h"
#include "tests/testproc.h"

static char *copy_with(const char *dir, const char *rel, const char *from, const char *to)
{
    char *src = g_build_filename(tp_root(), rel, NULL), *text = NULL;
    ck_assert(g_file_get_contents(src, &text, NULL, NULL));
    char *at = strstr(text, from);
    ck_assert_ptr_nonnull(at);
    GString *s = g_string_new_len(text, at - text);
    g_string_append(s, to);
    g_string_append(s, at + strlen(from));
    char *dst = g_build_filename(dir, "rig.ini", NULL);
    ck_assert(g_file_set_contents(dst, s->str, -1, NULL));
    g_string_free(s, TRUE);
    g_free(text);
    g_free(src);
    return dst;
}

static void file_args(char out[4][600], const char *rig_ini)
{
    g_snprintf(out[0], 600, "--config=%s", rig_ini);
    g_snprintf(out[1], 600, "--robot=%s/config/rig/kr16.ini", tp_root());
    g_snprintf(out[2], 600, "--frames=%s/config/frames.ini", tp_root());
    g_snprintf(out[3], 600, "--scenario=%s/config/scenario/paper.ini", tp_root());
}

START_TEST(test_bad_config_and_cli)
{
    char *dir = tp_dir_new("hil-test-rig");
    char *ini = copy_with(dir, "config/rig/rig.ini", "q_FE = 0.809016994375; 0; 0.587785252292; 0",
                          "q_FE = 0.7; 0; 0.7; 0");
    char fa[4][600];
    file_args(fa, ini);
    const char *args[] = {fa[0], fa[1], fa[2], fa[3], "--script", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "bad", "hil-rig", args), 20000000, NULL), 2);
    char *err = tp_read(dir, "bad", "err");
    ck_assert_msg(strstr(err, "rig.ini:") && strstr(err, "[tool_a] q_FE: expected a unit quaternion"), "%s", err);
    ck_assert_int_eq((int)(strchr(err, '\n') - err), (int)strlen(err) - 1); /* one line */
    g_free(err);
    const char *bogus[] = {"--bogus", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "cli", "hil-rig", bogus), 20000000, NULL), 2);
    const char *times[] = {"--script", "--draw=x.png", "--draw-times=5,1", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "times", "hil-rig", times), 20000000, NULL), 2);
    const char *help[] = {"--help", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "help", "hil-rig", help), 20000000, NULL), 0);
    char *out = tp_read(dir, "help", "out");
    const char *must[] = {"--config", "--robot", "--frames", "--scenario", "--script", "--log", "--draw",
                          "--reset",  "--lcm-url", "--clock", "--name", "RIG_RESET", "Exit:"};
    for (size_t i = 0; i < sizeof must / sizeof must[0]; i++)
        ck_assert_msg(strstr(out, must[i]) != NULL, "--help lacks %s", must[i]);
    g_free(out);
    g_free(ini);
    tp_dir_remove(dir);
}
END_TEST

START_TEST(test_script_margins_and_picture)
{
    char *dir = tp_dir_new("hil-test-rig");
    char ini[600], fa[4][600], draw[700];
    g_snprintf(ini, sizeof ini, "%s/config/rig/rig.ini", tp_root());
    file_args(fa, ini);
    g_snprintf(draw, sizeof draw, "--draw=%s/rig.png", dir);
    const char *args[] = {fa[0], fa[1], fa[2], fa[3], "--script", draw, "--draw-times=0,45,90", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "script", "hil-rig", args), 120000000, NULL), 0);
    char *out = tp_read(dir, "script", "out");
    ck_assert_msg(strstr(out, "rig_margin robot A joint_limit_deg") && strstr(out, "rig_margin robot B rate_use_pct") &&
                      strstr(out, "rig_draw") && strstr(out, "frames 3"),
                  "%s", out);
    /* every joint keeps a margin of at least 10 deg to its limits */
    for (int r = 0; r < 2; r++) {
        char key[64];
        g_snprintf(key, sizeof key, "rig_margin robot %c joint_limit_deg", 'A' + r);
        const char *p = strstr(out, key) + strlen(key);
        for (int j = 0; j < 6; j++) {
            char *end;
            double m = g_ascii_strtod(p, &end);
            ck_assert_ptr_ne(end, p);
            ck_assert_double_ge(m, 10.0);
            p = end;
        }
    }
    g_free(out);
    char *png = g_build_filename(dir, "rig.png", NULL), *data = NULL;
    gsize len = 0;
    ck_assert(g_file_get_contents(png, &data, &len, NULL));
    ck_assert_int_gt((int)len, 10000);
    ck_assert(memcmp(data, "\x89PNG", 4) == 0);
    g_free(data);
    g_free(png);
    tp_dir_remove(dir);
}
END_TEST

typedef struct watch {
    int64_t n_state, n_tracking, n_state_a;
    int8_t last_state;
    double last_err_m;
    int codes[128];
    int64_t rejects[8];
} watch_t;

static void on_state(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    watch_t *w = u;
    hil_rig_state_t m;
    if (hil_rig_state_t_decode(rb->data, 0, (int)rb->data_size, &m) < 0)
        return;
    w->n_state++;
    w->last_state = m.state;
    w->last_err_m = m.track_err_m;
    w->n_tracking += m.state == HIL_RIG_STATE_T_STATE_TRACKING;
    hil_rig_state_t_decode_cleanup(&m);
}

static void on_robot(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    hil_robot_state_t m;
    if (hil_robot_state_t_decode(rb->data, 0, (int)rb->data_size, &m) >= 0) {
        ((watch_t *)u)->n_state_a++;
        hil_robot_state_t_decode_cleanup(&m);
    }
}

static void on_fault(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    hil_rig_fault_t m;
    if (hil_rig_fault_t_decode(rb->data, 0, (int)rb->data_size, &m) < 0)
        return;
    if (m.code >= 0 && m.code < 128)
        ((watch_t *)u)->codes[m.code]++;
    hil_rig_fault_t_decode_cleanup(&m);
}

static void on_hb(const lcm_recv_buf_t *rb, const char *ch, void *u)
{
    (void)ch;
    hil_heartbeat_t m;
    if (hil_heartbeat_t_decode(rb->data, 0, (int)rb->data_size, &m) < 0)
        return;
    if (strcmp(m.name, "hil-rig") == 0)
        memcpy(((watch_t *)u)->rejects, m.rejects, sizeof ((watch_t *)u)->rejects);
    hil_heartbeat_t_decode_cleanup(&m);
}

static void publish_truth(lcm_t *lcm, const rig_script_t *sc, int64_t t_us, int64_t seq, int nan)
{
    rig_truth_t tr;
    rig_script_truth(sc, t_us, &tr);
    hil_plant_truth_t m;
    memset(&m, 0, sizeof m);
    m.utime = hil_wall_utime();
    m.seq = seq;
    hil_v3_store(tr.pe_I, m.pe_I);
    hil_quat_store(tr.q_IE, m.q_IE);
    hil_v3_store(tr.ve_I, m.ve_I);
    hil_v3_store(tr.omegae_I, m.omegae_I);
    hil_v3_store(tr.rt_I, m.rt_I);
    hil_quat_store(tr.q_IT, m.q_IT);
    hil_v3_store(tr.vt_I, m.vt_I);
    hil_v3_store(tr.omegat_I, m.omegat_I);
    m.q_IB[0] = 1.0;
    if (nan)
        m.pe_I[1] = NAN;
    ck_assert_int_eq(hil_plant_truth_t_publish(lcm, "PLANT_TRUTH", &m), 0);
}

/* Publish truth at ~100 Hz (or not) for ms, handling the bus. */
static void run_for(lcm_t *lcm, const rig_script_t *sc, int64_t t0, int64_t *seq, int publish, int ms)
{
    int64_t end = tp_mono_us() + (int64_t)ms * 1000, next = tp_mono_us();
    while (tp_mono_us() < end) {
        if (publish && tp_mono_us() >= next) {
            publish_truth(lcm, sc, hil_wall_utime() - t0, (*seq)++, 0);
            next += 10000;
        }
        tp_pump(lcm, 2);
    }
}

START_TEST(test_live)
{
    char *dir = tp_dir_new("hil-test-rig");
    /* a watchdog a loaded test machine cannot trip by accident */
    char *ini = copy_with(dir, "config/rig/rig.ini", "truth_timeout = 0.1", "truth_timeout = 0.5");
    char fa[4][600], url_arg[128];
    file_args(fa, ini);
    char *url = tp_url(3);
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    watch_t w;
    memset(&w, 0, sizeof w);
    lcm_subscribe(lcm, "RIG_STATE", on_state, &w);
    lcm_subscribe(lcm, "ROBOT_A_STATE", on_robot, &w);
    lcm_subscribe(lcm, "RIG_FAULT", on_fault, &w);
    lcm_subscribe(lcm, "HEARTBEAT", on_hb, &w);
    lcm_handle_timeout(lcm, 0);
    const char *args[] = {fa[0], fa[1], fa[2], fa[3], url_arg, NULL};
    pid_t pid = tp_spawn(dir, "live", "hil-rig", args);
    rig_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.T_TG = hil_xform_identity();
    {
        char *fr = g_build_filename(tp_root(), "config/frames.ini", NULL),
             *sc = g_build_filename(tp_root(), "config/scenario/paper.ini", NULL),
             *ro = g_build_filename(tp_root(), "config/rig/kr16.ini", NULL);
        GError *err = NULL;
        ck_assert_int_eq(rig_config_load(ini, ro, fr, sc, &cfg, &err), 0);
        g_free(fr);
        g_free(sc);
        g_free(ro);
    }
    rig_script_t sc = rig_script_default(&cfg);
    int64_t seq = 0, t0 = hil_wall_utime();
    /* idle before truth: states flow */
    for (int k = 0; k < 300 && w.n_state < 10; k++) /* start-up may be slow on a loaded machine */
        run_for(lcm, &sc, t0, &seq, 0, 100);
    ck_assert_int_gt(w.n_state, 0);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_IDLE);
    run_for(lcm, &sc, t0, &seq, 1, 2000);
    ck_assert_int_gt(w.n_tracking, 50);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_TRACKING);
    ck_assert_double_le(w.last_err_m, 0.005);
    ck_assert_int_gt(w.n_state_a, 50);
    ck_assert_int_eq(w.codes[HIL_RIG_FAULT_T_CODE_INPUT_STALE], 0);
    /* bad truth: counted in the heartbeat, tracking goes on */
    publish_truth(lcm, &sc, hil_wall_utime() - t0, seq++, 1);
    run_for(lcm, &sc, t0, &seq, 1, 2000);
    ck_assert_int_ge(w.rejects[HIL_REJECT_NONFINITE], 1);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_TRACKING);
    /* silence: watchdog fault, robots stopped and latched */
    run_for(lcm, &sc, t0, &seq, 0, 2000);
    ck_assert_int_eq(w.codes[HIL_RIG_FAULT_T_CODE_INPUT_STALE], 1);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_SAFE);
    run_for(lcm, &sc, t0, &seq, 1, 1000);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_SAFE);
    /* the operator's reset (hil-rig --reset) clears it: aligning, then tracking */
    const char *rargs[] = {url_arg, "--reset", NULL};
    pid_t rp = tp_spawn(dir, "reset", "hil-rig", rargs);
    int st = -1;
    for (int k = 0; k < 400 && waitpid(rp, &st, WNOHANG) != rp; k++) /* truth keeps flowing meanwhile */
        run_for(lcm, &sc, t0, &seq, 1, 50);
    ck_assert(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    run_for(lcm, &sc, t0, &seq, 1, 6000);
    ck_assert_int_eq(w.codes[HIL_RIG_FAULT_T_CODE_RESET], 1);
    ck_assert_int_eq(w.last_state, HIL_RIG_STATE_T_STATE_TRACKING);
    kill(pid, SIGTERM);
    ck_assert_int_eq(tp_wait(pid, 10000000, lcm), 0);
    char *out = tp_read(dir, "live", "out");
    ck_assert_msg(strstr(out, "rig_margin robot A joint_limit_deg") && strstr(out, "rig_reject nonfinite 1"), "%s",
                  out);
    g_free(out);
    lcm_destroy(lcm);
    g_free(url);
    g_free(ini);
    tp_dir_remove(dir);
}
END_TEST

/* Lockstep with the plant: two runs give byte-identical RIG_STATE and robot
 * states, one every 4 ms of simulated time. */
static void run_lockstep(int port, long count[3], char digest[3][65])
{
    static const char *const ch[3] = {"RIG_STATE", "ROBOT_A_STATE", "ROBOT_B_STATE"};
    char *url = tp_url(port);
    char *dir = tp_dir_new("hil-test-rig");
    tp_recorder_t rec;
    tp_recorder_start(&rec, url, "RIG_STATE|ROBOT_._STATE");
    char url_arg[128], robot[600], scen[600], fa[4][600], ini[600];
    g_snprintf(url_arg, sizeof url_arg, "--lcm-url=%s", url);
    g_snprintf(robot, sizeof robot, "--robot=%s/config/robot/table1.ini", tp_root());
    g_snprintf(scen, sizeof scen, "--scenario=%s/config/scenario/paper.ini", tp_root());
    g_snprintf(ini, sizeof ini, "%s/config/rig/rig.ini", tp_root());
    file_args(fa, ini);
    const char *plant[] = {"--clock=lockstep", robot, scen, url_arg, NULL};
    const char *rig[] = {"--clock=lockstep", fa[0], fa[1], fa[2], fa[3], url_arg, NULL};
    const char *clk[] = {"--participants=hil-plant,hil-rig", "--duration=3", "--timeout=20", url_arg, NULL};
    pid_t pp = tp_spawn(dir, "plant", "hil-plant", plant), pr = tp_spawn(dir, "rig", "hil-rig", rig);
    pid_t master = tp_spawn(dir, "clock", "hil-clock", clk);
    ck_assert_int_eq(tp_wait(master, 120 * 1000000LL, rec.lcm), 0);
    ck_assert_int_eq(tp_wait(pp, 20 * 1000000LL, rec.lcm), 0);
    ck_assert_int_eq(tp_wait(pr, 20 * 1000000LL, rec.lcm), 0);
    char *out = tp_read(dir, "rig", "out");
    ck_assert_msg(strstr(out, "rig_margin robot A joint_limit_deg") != NULL, "%s", out);
    g_free(out);
    char *err = tp_read(dir, "rig", "err");
    ck_assert_msg(strstr(err, "fault") == NULL, "%s", err);
    g_free(err);
    tp_recorder_stop(&rec, 300);
    for (int i = 0; i < 3; i++)
        count[i] = tp_recorder_result(&rec, ch[i], digest[i]);
    tp_recorder_free(&rec);
    tp_dir_remove(dir);
    g_free(url);
}

START_TEST(test_lockstep_repeatable)
{
    long n1[3], n2[3];
    char d1[3][65], d2[3][65];
    run_lockstep(5, n1, d1);
    run_lockstep(6, n2, d2);
    for (int i = 0; i < 3; i++) {
        ck_assert_int_ge(n1[i], 740); /* 3 s / 4 ms */
        ck_assert_int_le(n1[i], 760);
        ck_assert_int_eq(n1[i], n2[i]);
        ck_assert_str_eq(d1[i], d2[i]);
    }
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rig_proc");
    TCase *tc = tcase_create("proc");
    tcase_set_timeout(tc, 240);
    tcase_add_test(tc, test_bad_config_and_cli);
    tcase_add_test(tc, test_script_margins_and_picture);
    tcase_add_test(tc, test_live);
    tcase_add_test(tc, test_lockstep_repeatable);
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
