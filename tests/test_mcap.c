/* hil-mcap (mcap/): the converter's records in order through a memory sink,
 * and the round trip: seeded random logs (PLANT_TRUTH, RIG_STATE,
 * CAMERA_IMAGE, GYRO, foreign bytes) in a run directory with the project's
 * config files, converted by hil-mcap (the Foxglove SDK's writer), read back
 * by the MCAP project's own Python reader (tests/mcap_check.py, build/venv):
 * every message, counts equal to hil-report's channel table, PLANT_TRUTH's
 * fields exactly, each scene message as the SDK's own type, the
 * scene's transforms recomputed from PLANT_TRUTH and RIG_STATE, the arm's
 * links against the robot file; a damaged log: exit 3 naming the byte;
 * hil-foxglove's live scene through a WebSocket client. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "common/hil_math.h"
#include "hil/hil_camera_image_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_json.h"
#include "hil/hil_mass_estimate_t.h"
#include "hil/hil_rig_state_t.h"
#include "mcap/mcap.h"
#include "testlog.h"
#include "testproc.h"
#include "testrand.h"

/* ---- random messages ---- */

static void rnd_vec(double *v, int n, double scale)
{
    for (int i = 0; i < n; i++)
        v[i] = scale * rnd();
}

static void rnd_quat(double *q)
{
    hil_quat_t u = hil_quat_normalize((hil_quat_t){rnd(), rnd(), rnd(), rnd()});
    q[0] = u.w, q[1] = u.x, q[2] = u.y, q[3] = u.z;
}

static hil_plant_truth_t rnd_truth(int64_t utime, int64_t seq)
{
    hil_plant_truth_t m;
    memset(&m, 0, sizeof m);
    m.utime = utime;
    m.seq = seq;
    rnd_vec(m.r0_I, 3, 2.0);
    rnd_quat(m.q_IB);
    rnd_vec(m.theta, 6, M_PI);
    rnd_vec(m.pe_I, 3, 3.0);
    rnd_quat(m.q_IE);
    rnd_vec(m.rt_I, 3, 4.0);
    rnd_quat(m.q_IT);
    rnd_vec(m.omega0_B, 3, 0.1);
    m.kinetic_energy = 10 * rnd();
    return m;
}

static hil_rig_state_t rnd_rig(int64_t utime, int64_t seq)
{
    hil_rig_state_t m;
    memset(&m, 0, sizeof m);
    m.utime = utime;
    m.seq = seq;
    rnd_vec(m.p_LC, 3, 2.0);
    rnd_quat(m.q_LC);
    rnd_vec(m.p_LM, 3, 2.0);
    rnd_quat(m.q_LM);
    m.state = HIL_RIG_STATE_T_STATE_TRACKING;
    return m;
}

static void json_arr(GString *o, const char *key, const double *v, int n)
{
    g_string_append_printf(o, "\"%s\":[", key);
    for (int i = 0; i < n; i++)
        g_string_append_printf(o, "%s%.17g", i ? "," : "", v[i]);
    g_string_append(o, "],");
}

static void copy_config(const char *dir, const char *rel)
{
    g_autofree char *src = g_build_filename(tp_root(), "config", rel, NULL);
    g_autofree char *dst = g_build_filename(dir, "config", rel, NULL);
    g_autofree char *d = g_path_get_dirname(dst);
    ck_assert_int_eq(g_mkdir_with_parents(d, 0755), 0);
    g_autofree gchar *text = NULL;
    gsize len = 0;
    ck_assert_msg(g_file_get_contents(src, &text, &len, NULL), "%s", src);
    ck_assert(g_file_set_contents(dst, text, (gssize)len, NULL));
}

/* A run directory under dir: config/ with the project's scenario, robot, rig
 * and camera files, and run.lcmlog of seeded random messages; ref.json says
 * what was written (tests/mcap_check.py). *damage_at: the byte offset of
 * the n_damage-th PLANT_TRUTH event (0: none asked). Returns the number of
 * events written. */
static int write_run(const char *dir, uint64_t seed, int n_damage, long *damage_at)
{
    static const char *const kConfigs[] = {"scenario/paper.ini", "robot/table1.ini", "rig/rig.ini",
                                           "camera/camera.ini"};
    for (size_t i = 0; i < G_N_ELEMENTS(kConfigs); i++)
        copy_config(dir, kConfigs[i]);
    rng_seed(seed);
    g_autofree char *path = g_build_filename(dir, "run.lcmlog", NULL);
    lcm_eventlog_t *log = lcm_eventlog_create(path, "w");
    ck_assert_ptr_nonnull(log);
    GString *truths = g_string_new(""), *rigs = g_string_new(""), *images = g_string_new(""), *raw = g_string_new("");
    int n_truth = 0, n_rig = 0, n_img = 0, n_gyro = 0, n_raw = 0, n_est = 0, n_ctl = 0, events = 0;
    int n_steps = 60 + (int)(20 * (rnd() + 1));
    for (int k = 0; k < n_steps; k++) {
        int64_t t = 10000 * (int64_t)k; /* us: a 100 Hz truth, the rig twice per truth */
        if (n_damage && n_truth == n_damage - 1)
            *damage_at = ftell(log->f);
        hil_plant_truth_t m = rnd_truth(t, k);
        testlog_msg(log, "PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), &m, t + 1000);
        g_string_append_printf(truths, "%s{\"log_us\":%" G_GINT64_FORMAT ",\"utime\":%" G_GINT64_FORMAT ",\"seq\":%d,",
                               n_truth ? "," : "", t + 1000, t, k);
        json_arr(truths, "r0_I", m.r0_I, 3);
        json_arr(truths, "q_IB", m.q_IB, 4);
        json_arr(truths, "pe_I", m.pe_I, 3);
        json_arr(truths, "q_IE", m.q_IE, 4);
        json_arr(truths, "rt_I", m.rt_I, 3);
        json_arr(truths, "q_IT", m.q_IT, 4);
        json_arr(truths, "theta", m.theta, 6);
        g_string_truncate(truths, truths->len - 1);
        g_string_append_c(truths, '}');
        n_truth++;
        events++;
        for (int j = 0; j < 2; j++) {
            hil_rig_state_t r = rnd_rig(t + 5000 * j, 2 * k + j);
            testlog_msg(log, "RIG_STATE", HIL_MSG(hil_rig_state_t), &r, t + 5000 * j + 1000);
            g_string_append_printf(rigs, "%s{\"utime\":%" G_GINT64_FORMAT ",", n_rig ? "," : "", r.utime);
            json_arr(rigs, "p_LC", r.p_LC, 3);
            json_arr(rigs, "q_LC", r.q_LC, 4);
            json_arr(rigs, "p_LM", r.p_LM, 3);
            json_arr(rigs, "q_LM", r.q_LM, 4);
            g_string_truncate(rigs, rigs->len - 1);
            g_string_append_c(rigs, '}');
            n_rig++;
            events++;
        }
        if (k % 3 == 0) {
            hil_gyro_t g;
            memset(&g, 0, sizeof g);
            g.utime = t;
            g.seq = n_gyro++;
            rnd_vec(g.omega_B, 3, 0.01);
            testlog_msg(log, "GYRO", HIL_MSG(hil_gyro_t), &g, t + 2000);
            events++;
        }
        if (k % 10 == 0) {
            /* the estimates of Figure 8, one per method, and the controller's */
            for (int meth = 0; meth < 3; meth++) {
                hil_mass_estimate_t e;
                memset(&e, 0, sizeof e);
                e.utime = t;
                e.seq = n_est++;
                e.method = (int8_t)meth;
                e.in_use = meth == 0;
                e.m0 = 648 + 100 * rnd();
                rnd_vec(e.b0_B, 3, 0.5);
                testlog_msg(log, "MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), &e, t + 2500);
                events++;
            }
            hil_controller_status_t cs;
            memset(&cs, 0, sizeof cs);
            cs.utime = t;
            cs.seq = n_ctl++;
            cs.m0 = 648;
            testlog_msg(log, "CONTROLLER_STATUS", HIL_MSG(hil_controller_status_t), &cs, t + 2600);
            events++;
        }
        if (k % 25 == 0) {
            /* an image of odd size with row padding, stamped before 0 the first time */
            hil_camera_image_t im;
            memset(&im, 0, sizeof im);
            im.utime = k == 0 ? -2000 : t - 2000;
            im.seq = n_img;
            im.width = 9 + (int)(8 * (rnd() + 1));
            im.height = 5 + (int)(6 * (rnd() + 1));
            im.stride = im.width + (int)(2 * (rnd() + 1));
            im.size = im.stride * im.height;
            int s = (int)(100 * (rnd() + 1));
            uint8_t *px = g_malloc((size_t)im.size);
            for (int y = 0; y < im.height; y++)
                for (int x = 0; x < im.stride; x++)
                    px[y * im.stride + x] = (uint8_t)((x * 7 + y * 13 + s) & 0xff);
            im.data = px;
            testlog_msg(log, "CAMERA_IMAGE", HIL_MSG(hil_camera_image_t), &im, t + 3000);
            g_free(px);
            g_string_append_printf(images, "%s{\"width\":%d,\"height\":%d,\"stride\":%d,\"seed\":%d}", n_img ? "," : "",
                                   im.width, im.height, im.stride, s);
            n_img++;
            events++;
        }
        if (k % 30 == 7) {
            /* not a project message: kept as its bytes */
            uint8_t b[13];
            for (size_t i = 0; i < sizeof b; i++)
                b[i] = (uint8_t)(255 * (rnd() + 1) / 2);
            testlog_event(log, "FOREIGN", b, (int)sizeof b, t + 4000);
            g_string_append_printf(raw, "%s{\"hex\":\"", n_raw ? "," : "");
            for (size_t i = 0; i < sizeof b; i++)
                g_string_append_printf(raw, "%02x", b[i]);
            g_string_append(raw, "\"}");
            n_raw++;
            events++;
        }
    }
    lcm_eventlog_destroy(log);
    g_autofree char *ref_path = g_build_filename(dir, "ref.json", NULL);
    g_autofree char *cfg = g_build_filename(dir, "config", NULL);
    g_autofree char *ref = g_strdup_printf(
        "{\"config\":\"%s\",\"counts\":{\"PLANT_TRUTH\":%d,\"RIG_STATE\":%d,\"GYRO\":%d,\"CAMERA_IMAGE\":%d,"
        "\"FOREIGN\":%d,\"MASS_ESTIMATE\":%d,\"CONTROLLER_STATUS\":%d,\"/scene/space\":%d,\"/scene/rig\":%d,\"/"
        "tf\":%d,\"/camera/image\":%d,\"/fig7\":%d},"
        "\"truth\":[%s],\"rig\":[%s],\"images\":[%s],\"raw\":[%s]}",
        cfg, n_truth, n_rig, n_gyro, n_img, n_raw, n_est, n_ctl, n_truth, n_rig, n_truth + n_rig, n_img, n_truth,
        truths->str, rigs->str, images->str, raw->str);
    ck_assert(g_file_set_contents(ref_path, ref, -1, NULL));
    g_string_free(truths, TRUE);
    g_string_free(rigs, TRUE);
    g_string_free(images, TRUE);
    g_string_free(raw, TRUE);
    return events;
}

/* ---- processes ---- */

static char *venv_python(void) { return g_build_filename(tp_root(), "build", "venv", "bin", "python3", NULL); }

static int run_mcap(const char *dir, const char *tag, const char *in, const char *out)
{
    const char *args[] = {in, "-o", out, NULL};
    return tp_wait(tp_spawn(dir, tag, "hil-mcap", args), 60 * 1000000LL, NULL);
}

static int run_check(const char *dir, const char *tag, const char *a1, const char *a2)
{
    g_autofree char *py = venv_python();
    g_autofree char *script = g_build_filename(tp_root(), "tests", "mcap_check.py", NULL);
    const char *argv[] = {py, script, a1, a2, NULL};
    return tp_wait(tp_spawn_argv(dir, tag, argv, NULL), 60 * 1000000LL, NULL);
}

/* hil-report's channel table ("  NAME   N msgs ...") as {"NAME": N} JSON-ish pairs in a table. */
static GHashTable *report_counts(const char *text)
{
    GHashTable *h = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    const char *p = strstr(text, "channels (rates in message time):");
    ck_assert_ptr_nonnull(p);
    g_auto(GStrv) lines = g_strsplit(p, "\n", -1);
    for (int i = 1; lines[i] && g_str_has_prefix(lines[i], "  "); i++) {
        char name[128];
        long n;
        if (sscanf(lines[i], " %127s %ld msgs", name, &n) == 2)
            g_hash_table_insert(h, g_strdup(name), GINT_TO_POINTER((int)n));
    }
    return h;
}

START_TEST(round_trip_seeded_runs)
{
    g_autofree char *py = venv_python();
    ck_assert_msg(g_file_test(py, G_FILE_TEST_IS_EXECUTABLE), "%s: `make all` makes build/venv", py);
    for (uint64_t seed = 1; seed <= 3; seed++) {
        char *dir = tp_dir_new("hil-mcap");
        write_run(dir, seed, 0, NULL);
        g_autofree char *out = g_build_filename(dir, "run.mcap", NULL);
        g_autofree char *ref = g_build_filename(dir, "ref.json", NULL);
        int rc = run_mcap(dir, "mcap", dir, out);
        g_autofree char *err = tp_read(dir, "mcap", "err");
        ck_assert_msg(rc == 0, "seed %d: hil-mcap exit %d: %s", (int)seed, rc, err);
        ck_assert_msg(strstr(err, "not found") == NULL, "configs not found: %s", err);
        rc = run_check(dir, "check", out, ref);
        g_autofree char *cerr = tp_read(dir, "check", "err");
        ck_assert_msg(rc == 0, "seed %d: mcap_check exit %d: %s", (int)seed, rc, cerr);

        /* the counts of the LCM channels equal hil-report's channel table */
        g_autofree char *log = g_build_filename(dir, "run.lcmlog", NULL);
        g_autofree char *rep = g_build_filename(dir, "report", NULL);
        const char *ra[] = {log, "--out", rep, NULL};
        tp_wait(tp_spawn(dir, "report", "hil-report", ra), 60 * 1000000LL, NULL);
        g_autofree char *rout = tp_read(dir, "report", "out");
        GHashTable *table = report_counts(rout);
        ck_assert_int_eq(run_check(dir, "counts", "--counts", out), 0);
        g_autofree char *counts = tp_read(dir, "counts", "out");
        GHashTableIter it;
        gpointer k, v;
        g_hash_table_iter_init(&it, table);
        int n = 0;
        while (g_hash_table_iter_next(&it, &k, &v)) {
            g_autofree char *want = g_strdup_printf("\"%s\": %d", (const char *)k, GPOINTER_TO_INT(v));
            ck_assert_msg(strstr(counts, want), "%s not in %s", want, counts);
            n++;
        }
        ck_assert_int_eq(n, 7); /* PLANT_TRUTH RIG_STATE GYRO CAMERA_IMAGE FOREIGN MASS_ESTIMATE CONTROLLER_STATUS */
        /* docs/foxglove-layout.json shows and plots what the file holds */
        g_autofree char *layout = g_build_filename(tp_root(), "docs", "foxglove-layout.json", NULL);
        const char *largs[] = {"--layout", out, layout};
        g_autofree char *py2 = venv_python();
        g_autofree char *script = g_build_filename(tp_root(), "tests", "mcap_check.py", NULL);
        const char *argv[] = {py2, script, largs[0], largs[1], largs[2], NULL};
        rc = tp_wait(tp_spawn_argv(dir, "layout", argv, NULL), 60 * 1000000LL, NULL);
        g_autofree char *lerr = tp_read(dir, "layout", "err");
        ck_assert_msg(rc == 0, "layout check: %s", lerr);
        g_hash_table_destroy(table);
        tp_tree_remove(dir);
        g_free(dir);
    }
}
END_TEST

START_TEST(damaged_log_names_offset)
{
    char *dir = tp_dir_new("hil-mcap-damage");
    long at = -1;
    int events = write_run(dir, 7, 5, &at);
    ck_assert_int_gt(at, 0);
    g_autofree char *log = g_build_filename(dir, "run.lcmlog", NULL);
    FILE *f = fopen(log, "r+b");
    ck_assert_ptr_nonnull(f);
    ck_assert_int_eq(fseek(f, at, SEEK_SET), 0);
    fputc(0x00, f); /* the event's magic */
    fclose(f);
    g_autofree char *out = g_build_filename(dir, "run.mcap", NULL);
    ck_assert_int_eq(run_mcap(dir, "mcap", log, out), 3);
    g_autofree char *err = tp_read(dir, "mcap", "err");
    g_autofree char *want = g_strdup_printf("damaged at byte %ld ", at);
    ck_assert_msg(strstr(err, want), "expected '%s' in: %s", want, err);
    /* the file holds everything but the damaged event */
    ck_assert_int_eq(run_check(dir, "counts", "--counts", out), 0);
    g_autofree char *counts = tp_read(dir, "counts", "out");
    int total = 0;
    for (const char *p = counts; (p = strstr(p, "\": ")) != NULL; p += 3) {
        const char *q = p;
        while (q > counts && q[-1] != '"')
            q--;
        if (*q != '/')
            total += atoi(p + 3);
    }
    ck_assert_int_eq(total, events - 1);
    tp_tree_remove(dir);
    g_free(dir);
}
END_TEST

/* ---- the converter alone, through a memory sink ---- */

typedef struct mem {
    int schemas, channels, messages, refuse_after;
    int channel_schema[64];
    int64_t last_log_ns;
    int order_ok;
} mem_t;

static int mem_schema(void *u, int id, const char *name, const char *enc, const void *data, size_t len)
{
    mem_t *m = u;
    m->order_ok &= id == m->schemas + 1 && strcmp(enc, "jsonschema") == 0 && len > 0 && data && name[0];
    m->schemas = id;
    return 0;
}

static int mem_channel(void *u, int id, int sid, const char *topic, const char *enc)
{
    mem_t *m = u;
    m->order_ok &= id == m->channels + 1 && sid <= m->schemas && id < 64 && topic[0];
    m->order_ok &= sid > 0 ? strcmp(enc, "json") == 0 : strcmp(enc, "lcm") == 0;
    m->channels = id;
    m->channel_schema[id] = sid;
    return 0;
}

static int mem_message(void *u, int cid, uint32_t seq, int64_t log_ns, int64_t pub_ns, const void *d, size_t len)
{
    mem_t *m = u;
    (void)seq, (void)d, (void)len;
    m->order_ok &= cid >= 1 && cid <= m->channels && log_ns >= m->last_log_ns && pub_ns >= 0;
    m->last_log_ns = log_ns;
    return ++m->messages > m->refuse_after ? -1 : 0;
}

START_TEST(converter_announces_before_use)
{
    for (int with_cfg = 0; with_cfg < 2; with_cfg++) {
        mem_t m = {.order_ok = 1, .refuse_after = 1 << 30};
        mcap_sink_t sink = {mem_schema, mem_channel, mem_message, &m};
        mcap_scene_cfg_t cfg = {.target_size = 1, .have_camera = with_cfg, .fx = 1000, .fy = 1000, .image_scale = 4};
        mcap_conv_t *c = mcap_conv_create(&cfg, &sink);
        rng_seed(11);
        uint8_t buf[4096];
        int n_truth = 0, n_img = 0;
        for (int k = 0; k < 50; k++) {
            hil_plant_truth_t t = rnd_truth(k * 10000, k);
            int len = HIL_MSG(hil_plant_truth_t)->encode(buf, 0, sizeof buf, &t);
            ck_assert_int_gt(len, 0);
            ck_assert_int_eq(mcap_conv_event(c, "PLANT_TRUTH", buf, len, k * 10000), 0);
            n_truth++;
            if (k % 10 == 0) {
                uint8_t px[12] = {0};
                hil_camera_image_t im = {.utime = k * 10000, .width = 4, .height = 3, .stride = 4, .size = 12};
                im.data = px;
                len = HIL_MSG(hil_camera_image_t)->encode(buf, 0, sizeof buf, &im);
                ck_assert_int_eq(mcap_conv_event(c, "CAMERA_IMAGE", buf, len, k * 10000 + 1), 0);
                n_img++;
            }
            /* damaged bytes of a project type: kept raw */
            ck_assert_int_eq(mcap_conv_event(c, "PLANT_TRUTH", buf, 40, k * 10000 + 2), 0);
        }
        mcap_conv_stats_t st;
        mcap_conv_stats(c, &st);
        ck_assert(m.order_ok);
        ck_assert_int_eq(st.messages, 2 * n_truth + n_img);
        ck_assert_int_eq(st.raw, n_truth);
        /* a truth: /tf and /scene/space; an image: /camera/image, and its calibration with a camera */
        ck_assert_int_eq(st.scene, 2 * n_truth + n_img * (1 + with_cfg));
        ck_assert_int_eq(m.messages, st.messages + st.scene);
        mcap_conv_destroy(c);
    }
    /* a sink that refuses stops the conversion */
    mem_t m = {.order_ok = 1, .refuse_after = 3};
    mcap_sink_t sink = {mem_schema, mem_channel, mem_message, &m};
    mcap_scene_cfg_t cfg = {.target_size = 1};
    mcap_conv_t *c = mcap_conv_create(&cfg, &sink);
    uint8_t buf[4096];
    hil_plant_truth_t t = rnd_truth(0, 0);
    int len = HIL_MSG(hil_plant_truth_t)->encode(buf, 0, sizeof buf, &t);
    ck_assert_int_eq(mcap_conv_event(c, "PLANT_TRUTH", buf, len, 0), 0);
    ck_assert_int_eq(mcap_conv_event(c, "PLANT_TRUTH", buf, len, 1), -1);
    ck_assert_int_eq(mcap_conv_event(c, "PLANT_TRUTH", buf, len, 2), -1);
    mcap_conv_destroy(c);
}
END_TEST

START_TEST(every_type_has_a_schema)
{
    int n = 0;
    const hil_json_type_t *t = hil_json_types(&n);
    ck_assert_int_eq(n, hil_msgtypes_count);
    for (int i = 0; i < n; i++) {
        ck_assert_ptr_nonnull(hil_json_find(t[i].name));
        ck_assert(g_str_has_prefix(t[i].schema, "{\"$schema\""));
    }
    static const char *const kFox[] = {"foxglove.SceneUpdate", "foxglove.FrameTransforms", "foxglove.RawImage",
                                       "foxglove.CameraCalibration"};
    for (size_t i = 0; i < G_N_ELEMENTS(kFox); i++)
        ck_assert_ptr_nonnull(mcap_foxglove_schema(kFox[i]));
}
END_TEST

START_TEST(help_and_bad_arguments)
{
    char *dir = tp_dir_new("hil-mcap-cli");
    const char *h[] = {"--help", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "help", "hil-mcap", h), 20 * 1000000LL, NULL), 0);
    g_autofree char *o = tp_read(dir, "help", "out");
    ck_assert_ptr_nonnull(strstr(o, "RUN_DIR_OR_LOG"));
    const char *none[] = {dir, NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "noout", "hil-mcap", none), 20 * 1000000LL, NULL), 2);
    const char *nolog[] = {dir, "-o", "/dev/null", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "nolog", "hil-mcap", nolog), 20 * 1000000LL, NULL), 2);
    /* an input that is not there: said so, and nothing about run directories */
    g_autofree char *gone = g_build_filename(dir, "no-such-run", NULL);
    const char *missing[] = {gone, "-o", "/dev/null", NULL};
    ck_assert_int_eq(tp_wait(tp_spawn(dir, "missing", "hil-mcap", missing), 20 * 1000000LL, NULL), 2);
    g_autofree char *merr = tp_read(dir, "missing", "err");
    ck_assert_msg(strstr(merr, "no-such-run: no such file or directory") && !strstr(merr, "run directory"), "%s", merr);
    /* a log outside a run directory: converted, its scene without configs */
    g_autofree char *empty = g_build_filename(dir, "empty.lcmlog", NULL);
    ck_assert(g_file_set_contents(empty, "", 0, NULL));
    g_autofree char *out = g_build_filename(dir, "empty.mcap", NULL);
    ck_assert_int_eq(run_mcap(dir, "empty", empty, out), 0);
    g_autofree char *err = tp_read(dir, "empty", "err");
    ck_assert_ptr_nonnull(strstr(err, "not in a run directory"));
    ck_assert_int_eq(run_check(dir, "ecounts", "--counts", out), 0);
    g_autofree char *counts = tp_read(dir, "ecounts", "out");
    ck_assert_str_eq(g_strstrip(counts), "{}");
    tp_tree_remove(dir);
    g_free(dir);
}
END_TEST

/* hil-foxglove: PLANT_TRUTH published on the test's own bus reaches a
 * WebSocket client (tests/foxglove_client.py, Foxglove's protocol) as /tf
 * and /scene/space; /tf's I->T is exactly the rt_I of the truth of its
 * timestamp. Bounded: at most 20 s of 50 Hz truths. */
START_TEST(live_scene_over_websocket)
{
    char *dir = tp_dir_new("hil-foxglove");
    static const char *const kConfigs[] = {"scenario/paper.ini", "robot/table1.ini", "rig/rig.ini",
                                           "camera/camera.ini"};
    for (size_t i = 0; i < G_N_ELEMENTS(kConfigs); i++)
        copy_config(dir, kConfigs[i]);
    g_autofree char *url = tp_url(0);
    const char *args[] = {"--lcm-url", url, "--port", "0", "--run-dir", dir, NULL};
    pid_t fg = tp_spawn(dir, "fg", "hil-foxglove", args);
    int port = 0;
    for (int64_t t0 = tp_mono_us(); !port && tp_mono_us() - t0 < 20 * 1000000LL; g_usleep(20000)) {
        g_autofree char *e = tp_read(dir, "fg", "err");
        const char *p = strstr(e, "serving ws://127.0.0.1:");
        port = p ? atoi(p + strlen("serving ws://127.0.0.1:")) : 0;
    }
    ck_assert_int_gt(port, 0); /* bound to 127.0.0.1 by default */
    g_autofree char *py = venv_python(), *ports = g_strdup_printf("%d", port);
    g_autofree char *script = g_build_filename(tp_root(), "tests", "foxglove_client.py", NULL);
    const char *cargv[] = {py, script, ports, "20", NULL};
    pid_t client = tp_spawn_argv(dir, "client", cargv, NULL);
    lcm_t *lcm = lcm_create(url);
    ck_assert_ptr_nonnull(lcm);
    enum { kMax = 1000 };
    static hil_plant_truth_t sent[kMax];
    rng_seed(23);
    int k = 0, status = -1;
    for (; k < kMax && status < 0; k++) {
        sent[k] = rnd_truth(10000 * (int64_t)k, k);
        ck_assert_int_eq(hil_plant_truth_t_publish(lcm, "PLANT_TRUTH", &sent[k]), 0);
        g_usleep(20000);
        int st;
        if (waitpid(client, &st, WNOHANG) == client)
            status = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
    }
    if (status < 0)
        status = tp_wait(client, 1000000, NULL);
    lcm_destroy(lcm);
    g_autofree char *cout = tp_read(dir, "client", "out"), *cerr = tp_read(dir, "client", "err");
    ck_assert_msg(status == 0, "client exit %d after %d truths: %s", status, k, cerr);
    ck_assert_ptr_nonnull(strstr(cout, "\"/tf\": \"foxglove.FrameTransforms\""));
    ck_assert_ptr_nonnull(strstr(cout, "\"/scene/space\": \"foxglove.SceneUpdate\""));
    for (const char *const *id = (const char *const[]){"carrier", "arm", "target", "tag", NULL}; *id; id++) {
        g_autofree char *want = g_strdup_printf("\"id\": \"%s\"", *id);
        ck_assert_msg(strstr(cout, want), "/scene/space has no entity %s", *id);
    }
    const char *it = strstr(cout, "\nIT ");
    ck_assert_ptr_nonnull(it);
    long long sec, nsec;
    double p[3];
    ck_assert_int_eq(sscanf(it, " IT %lld %lld %lf %lf %lf", &sec, &nsec, &p[0], &p[1], &p[2]), 5);
    int64_t utime = sec * 1000000 + nsec / 1000;
    ck_assert(utime % 10000 == 0 && utime / 10000 < k);
    const hil_plant_truth_t *t = &sent[utime / 10000];
    for (int i = 0; i < 3; i++)
        ck_assert_msg(p[i] == t->rt_I[i], "I->T %d: %.17g, published %.17g", i, p[i], t->rt_I[i]);
    kill(fg, SIGINT);
    ck_assert_int_eq(tp_wait(fg, 10 * 1000000LL, NULL), 0);
    g_autofree char *ferr = tp_read(dir, "fg", "err");
    ck_assert_msg(strstr(ferr, "messages received"), "%s", ferr);
    tp_tree_remove(dir);
    g_free(dir);
}
END_TEST

static Suite *mcap_suite(void)
{
    Suite *s = suite_create("mcap");
    TCase *tc = tcase_create("mcap");
    tcase_set_timeout(tc, 240);
    tcase_add_test(tc, every_type_has_a_schema);
    tcase_add_test(tc, converter_announces_before_use);
    tcase_add_test(tc, help_and_bad_arguments);
    tcase_add_test(tc, round_trip_seeded_runs);
    tcase_add_test(tc, damaged_log_names_offset);
    tcase_add_test(tc, live_scene_over_websocket);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(mcap_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
