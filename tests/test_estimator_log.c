/* Tests of the sample pairing (est_asm_*) and of hil-estimate over a
 * recorded log: a synthetic run (estimator/est_synth.h) is turned into
 * JOINT_STATE (40 Hz), GYRO (100 Hz) and CAMERA_POSE (4 Hz, built from the
 * true geometry with config/frames.ini) messages, written with the LCM
 * eventlog API, and hil-estimate's CSV and --compare are checked against
 * the same library run in this process. */
#include "tests/test_estimator_common.h"

#include <lcm/eventlog.h>
#include <unistd.h>

#include "common/hil_config.h"
#include "common/hil_model.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "estimator/est_msg.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_joint_state_t.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

#define CAM_LATENCY_S 0.06 /* the camera publishes this long after mid-exposure */

typedef enum { M_JOINT, M_GYRO, M_CAM } mkind_t;

typedef struct msg {
    mkind_t kind;
    double t;      /* the message's own time (mid-exposure for the camera) */
    double t_recv; /* when it is delivered / logged */
    const est_synth_pt_t *p;
    hil_vec3_t p_CM;
    hil_quat_t q_CM;
} msg_t;

static hil_quat_t q_IG_fixed(void) { return hil_quat_normalize(hil_quat(0.9, 0.1, -0.2, 0.3)); }

static void load_frames(est_frames_t *fr)
{
    char *p = t_repo_path("config/frames.ini");
    GError *e = NULL;
    ck_assert_int_eq(est_frames_load(p, fr, &e), 0);
    g_free(p);
}

/* The camera's M in C for the truth at point p: T_CM = (T_IE T_EC)^-1 T_IG T_GM. */
static void camera_from_truth(const hil_robot_t *rb, const est_frames_t *fr, const est_synth_pt_t *p, hil_vec3_t *p_CM,
                              hil_quat_t *q_CM)
{
    hil_kin_t kin;
    ck_assert_int_eq(hil_kin_compute(rb, hil_quat_to_mat3(p->q_IB), hil_v3_zero(), p->theta, &kin), 0);
    hil_xform_t T_IE = hil_xform(kin.R_IE, p->P_e_I);
    hil_xform_t T_IG = hil_xform(hil_quat_to_mat3(q_IG_fixed()), p->P_G_I);
    hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(hil_xform_mul(T_IE, fr->T_EC)), hil_xform_mul(T_IG, fr->T_GM));
    *p_CM = T_CM.p;
    *q_CM = hil_mat3_to_quat(T_CM.R);
}

static int by_recv(const void *a, const void *b)
{
    const msg_t *x = a, *y = b;
    if (x->t_recv != y->t_recv)
        return x->t_recv < y->t_recv ? -1 : 1;
    return (int)x->kind - (int)y->kind;
}

/* A 200 Hz synthetic manoeuvre sliced into the three streams; camera at
 * cam_offset_s after each 4 Hz tick (between joint messages when not 0). */
static msg_t *make_messages(const hil_robot_t *rb, const est_frames_t *fr, est_synth_pt_t **pts_out, double duration,
                            int cam_every, int *nmsg)
{
    est_synth_cfg_t c;
    t_synth_manoeuvre(&c, duration);
    c.dt_cam_s = 0.005;
    int n;
    est_synth_pt_t *pts = g_new0(est_synth_pt_t, 20001);
    ck_assert_int_eq(est_synth_run(rb, &c, pts, 20001, &n), 0);
    msg_t *m = g_new0(msg_t, 3 * n);
    int k = 0;
    for (int i = 0; i < n; i++) {
        if (i % 5 == 0) /* 40 Hz */
            m[k++] = (msg_t){.kind = M_JOINT, .t = pts[i].t, .t_recv = pts[i].t + 0.001, .p = &pts[i]};
        if (i % 2 == 0) /* 100 Hz */
            m[k++] = (msg_t){.kind = M_GYRO, .t = pts[i].t, .t_recv = pts[i].t + 0.002, .p = &pts[i]};
        if (i % cam_every == 0 && i > 0) {
            msg_t cm = {.kind = M_CAM, .t = pts[i].t, .t_recv = pts[i].t + CAM_LATENCY_S, .p = &pts[i]};
            camera_from_truth(rb, fr, &pts[i], &cm.p_CM, &cm.q_CM);
            m[k++] = cm;
        }
    }
    qsort(m, (size_t)k, sizeof *m, by_recv);
    *nmsg = k;
    *pts_out = pts;
    return m;
}

static void deliver(est_asm_t *a, const msg_t *m)
{
    switch (m->kind) {
    case M_JOINT: est_asm_joint(a, m->t, m->p->theta, m->p->theta_dot); break;
    case M_GYRO: {
        hil_vec3_t w_B = hil_m3_tmul_v(hil_quat_to_mat3(m->p->q_IB), m->p->omega0_I);
        est_asm_gyro(a, m->t, m->p->q_IB, w_B);
        break;
    }
    case M_CAM: est_asm_camera(a, m->t, m->p_CM, m->q_CM); break;
    }
}

static int same_sample(const est_sample_t *a, const est_sample_t *b)
{
    int same = a->t == b->t && a->valid == b->valid && a->q_IB.w == b->q_IB.w && a->q_IB.x == b->q_IB.x &&
               a->dP_I.x == b->dP_I.x && a->dP_I.y == b->dP_I.y && a->dP_I.z == b->dP_I.z &&
               a->omega0_I.x == b->omega0_I.x && a->omega0_I.z == b->omega0_I.z;
    for (int i = 0; i < 6; i++)
        same = same && a->theta[i] == b->theta[i] && a->theta_dot[i] == b->theta_dot[i];
    return same;
}

/* The same messages delivered in two different cross-stream orders (the
 * receive order, and every camera pose held back by 0.4 s more) give the
 * same samples bit for bit; each sample matches the truth at its time. */
START_TEST(pairing_is_order_independent)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_frames_t fr;
    load_frames(&fr);
    est_synth_pt_t *pts;
    int nm;
    /* camera every 50 points (4 Hz, on the joint ticks) and every 53 (between them) */
    for (int every = 50; every <= 53; every += 3) {
        msg_t *m = make_messages(&rb, &fr, &pts, 10.0, every, &nm);
        est_sample_t s1[200], s2[200];
        int n1 = 0, n2 = 0;
        est_asm_t *a = est_asm_create(&rb, &fr, 0.2);
        for (int i = 0; i < nm; i++) {
            deliver(a, &m[i]);
            while (n1 < 200 && est_asm_next(a, &s1[n1]))
                n1++;
        }
        est_asm_destroy(a);
        for (int i = 0; i < nm; i++)
            if (m[i].kind == M_CAM)
                m[i].t_recv += 0.4;
        qsort(m, (size_t)nm, sizeof *m, by_recv);
        a = est_asm_create(&rb, &fr, 0.2);
        for (int i = 0; i < nm; i++) {
            deliver(a, &m[i]);
            while (n2 < 200 && est_asm_next(a, &s2[n2]))
                n2++;
        }
        est_asm_destroy(a);
        ck_assert_int_gt(n1, 30);
        ck_assert_int_eq(n1, n2);
        for (int k = 0; k < n1; k++) {
            ck_assert_msg(same_sample(&s1[k], &s2[k]), "sample %d differs", k);
            ck_assert_int_eq(s1[k].valid, 1);
            int i = (int)lround(s1[k].t / 0.005);
            ck_assert_double_eq_tol(s1[k].t, pts[i].t, 1e-12);
            double tol = every == 50 ? 1e-12 : 2e-5; /* linear interpolation between 40 Hz messages */
            ck_assert_double_le(hil_v3_norm(hil_v3_sub(s1[k].dP_I, pts[i].dP_I)), tol);
            ck_assert_double_le(fabs(s1[k].theta[0] - pts[i].theta[0]), tol);
            ck_assert_double_le(hil_v3_norm(hil_v3_sub(s1[k].omega0_I, pts[i].omega0_I)), 1e-3 * 1e-3 + tol);
        }
        g_free(m);
        g_free(pts);
    }
}
END_TEST

/* A stream that falls silent: the waiting camera poses come out as invalid
 * samples once the queue overflows, and never as made-up data. */
START_TEST(silent_stream_gives_invalid_samples)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_frames_t fr;
    load_frames(&fr);
    est_asm_t *a = est_asm_create(&rb, &fr, 0.2);
    double th[6] = {0}, thd[6] = {0};
    est_asm_joint(a, 0.0, th, thd);
    est_asm_gyro(a, 0.0, hil_quat(1, 0, 0, 0), hil_v3_zero());
    est_sample_t s;
    int got = 0, invalid = 0;
    for (int k = 1; k <= 40; k++) { /* no more joint or gyro data */
        est_asm_camera(a, 0.25 * k, hil_v3(0, 0, 0.5), hil_quat(1, 0, 0, 0));
        while (est_asm_next(a, &s)) {
            got++;
            invalid += !s.valid;
        }
    }
    ck_assert_int_gt(got, 0);
    ck_assert_int_eq(invalid, got);
    est_asm_destroy(a);
}
END_TEST

/* A flood of camera poses without partners (issue 20 item 3) costs the
 * stream no more than its pending queue: once joint and gyro data resume,
 * a genuine pose comes out valid within a bounded number of samples,
 * however many poses the flood brought (on main one invalid sample was owed
 * per dropped pose, drained 8 per controller cycle: minutes). */
START_TEST(flood_backlog_is_bounded)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_frames_t fr;
    load_frames(&fr);
    rng_seed(311);
    for (int draw = 0; draw < 20; draw++) {
        est_asm_t *a = est_asm_create(&rb, &fr, 0.2);
        double th[6] = {0}, thd[6] = {0};
        est_asm_joint(a, 0.0, th, thd);
        est_asm_gyro(a, 0.0, hil_quat(1, 0, 0, 0), hil_v3_zero());
        int n = 50 + (int)(5000.0 * 0.5 * (rnd() + 1.0));
        for (int k = 1; k <= n; k++) /* 4000 Hz for n / 4000 s, nothing drained */
            est_asm_camera(a, 1e-3 + 2.5e-4 * k, hil_v3(0, 0, 0.5), hil_quat(1, 0, 0, 0));
        double t1 = 1e-3 + 2.5e-4 * n;
        for (int k = 1; k <= 40; k++) { /* the streams resume at 100 Hz */
            est_asm_joint(a, t1 + 0.01 * k, th, thd);
            est_asm_gyro(a, t1 + 0.01 * k, hil_quat(1, 0, 0, 0), hil_v3_zero());
        }
        est_asm_camera(a, t1 + 0.2, hil_v3(0, 0, 0.5), hil_quat(1, 0, 0, 0));
        est_sample_t s;
        int out = 0, valid_at = -1;
        while (est_asm_next(a, &s) && out < 100000) {
            out++;
            if (s.valid && valid_at < 0)
                valid_at = out;
        }
        ck_assert_msg(valid_at > 0 && valid_at <= 2 + 16 + 1,
                      "draw %d: flood of %d: the genuine pose came out as "
                      "sample %d of %d",
                      draw, n, valid_at, out);
        est_asm_destroy(a);
    }
}
END_TEST

/* ---- hil-estimate over a log --------------------------------------------------------- */

/* One event; sender 0 is a buffer no node encoded (the header's identity
 * zero), another is written into the header as a node would. */
static void write_event_as(lcm_eventlog_t *log, const char *channel, const hil_msg_type_t *type, const void *msg,
                           double t_recv, int64_t sender)
{
    int len = type->encoded_size(msg);
    void *buf = g_malloc(len);
    ck_assert_int_eq(type->encode(buf, 0, len, msg), len);
    if (sender)
        hil_msg_put_identity(buf, 0, sender);
    lcm_eventlog_event_t ev = {.timestamp = (int64_t)llround(t_recv * 1e6),
                               .channellen = (int32_t)strlen(channel),
                               .datalen = len,
                               .channel = (char *)channel,
                               .data = buf};
    ck_assert_int_eq(lcm_eventlog_write_event(log, &ev), 0);
    g_free(buf);
}

static void write_event(lcm_eventlog_t *log, const char *channel, const hil_msg_type_t *type, const void *msg,
                        double t_recv)
{
    write_event_as(log, channel, type, msg, t_recv, 0);
}

/* Bad camera poses injected after a genuine one (write_log()'s inject): a
 * forged tag id, a 0.5 m jump, a NaN position, a covariance far below the
 * camera's floor, a pose behind the camera, a plausible pose (1 cm off)
 * from a second sender of the run; each 1 cm or more off the genuine pose
 * (taken, it would change the estimates). */
enum { BAD_TAG_ID, BAD_JUMP, BAD_NAN, BAD_COV, BAD_BEHIND, BAD_SENDER, BAD_KINDS };
static const char *const bad_reason[BAD_KINDS] = {"tag_id", "jump", "nonfinite", "cov_floor", "range", "CAMERA_POSE"};

/* A genuine pose's covariance (phi_C, p_CM): 0.01 rad and 1 mm per axis,
 * well above the camera's floor at these distances. */
static void genuine_cov(double *cov)
{
    memset(cov, 0, 36 * sizeof *cov);
    for (int k = 0; k < 3; k++) {
        cov[k * 6 + k] = 1e-4;
        cov[(k + 3) * 6 + k + 3] = 1e-6;
    }
}

static void write_bad(lcm_eventlog_t *log, const hil_camera_pose_t *genuine, int kind, double t_recv)
{
    hil_camera_pose_t c = *genuine;
    int32_t forged_id = 9999;
    c.utime += 1000 + kind;
    c.p_CM[0] += 0.01;
    switch (kind) {
    case BAD_TAG_ID:
        c.n_tags = 1;
        c.tag_ids = &forged_id;
        break;
    case BAD_JUMP: c.p_CM[0] += 0.5; break;
    case BAD_NAN: c.p_CM[1] = NAN; break;
    case BAD_COV:
        for (int k = 0; k < 6; k++)
            c.cov[k * 6 + k] = 1e-14;
        break;
    case BAD_BEHIND: c.p_CM[2] = -fabs(c.p_CM[2]); break;
    }
    write_event_as(log, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), &c, t_recv,
                   kind == BAD_SENDER ? (int64_t)0x464f524745440001 : 0);
}

static void write_log_inject(const char *path, const msg_t *m, int nm, const hil_mass_estimate_t *est, int nest,
                             int inject, int *n_bad)
{
    lcm_eventlog_t *log = lcm_eventlog_create(path, "w");
    ck_assert_ptr_nonnull(log);
    int ke = 0, ncam = 0;
    for (int i = 0; i < nm; i++) {
        const est_synth_pt_t *p = m[i].p;
        int64_t ut = (int64_t)llround(m[i].t * 1e6);
        if (m[i].kind == M_JOINT) {
            hil_joint_state_t js;
            memset(&js, 0, sizeof js);
            js.utime = ut;
            memcpy(js.theta, p->theta, sizeof js.theta);
            memcpy(js.theta_dot, p->theta_dot, sizeof js.theta_dot);
            write_event(log, "JOINT_STATE", HIL_MSG(hil_joint_state_t), &js, m[i].t_recv);
        } else if (m[i].kind == M_GYRO) {
            hil_gyro_t g;
            memset(&g, 0, sizeof g);
            g.utime = ut;
            hil_quat_store(p->q_IB, g.q_IB);
            hil_v3_store(hil_m3_tmul_v(hil_quat_to_mat3(p->q_IB), p->omega0_I), g.omega_B);
            g.valid = 1;
            write_event(log, "GYRO", HIL_MSG(hil_gyro_t), &g, m[i].t_recv);
        } else {
            hil_camera_pose_t c;
            memset(&c, 0, sizeof c);
            c.utime = ut;
            c.status = HIL_CAMERA_POSE_T_STATUS_OK;
            c.exposure_s = 0.004;
            genuine_cov(c.cov);
            hil_v3_store(m[i].p_CM, c.p_CM);
            hil_quat_store(m[i].q_CM, c.q_CM);
            write_event(log, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), &c, m[i].t_recv);
            if (inject) { /* every bad kind in turn, one after each genuine pose */
                int kind = ncam++ % BAD_KINDS;
                write_bad(log, &c, kind, m[i].t_recv + 5e-5);
                n_bad[kind]++;
            }
            /* a rejected pose in between: must be ignored */
            c.status = HIL_CAMERA_POSE_T_STATUS_AMBIGUOUS;
            c.utime += 1000;
            c.p_CM[0] += 0.5;
            write_event(log, "CAMERA_POSE", HIL_MSG(hil_camera_pose_t), &c, m[i].t_recv + 1e-4);
            /* the "live" estimates of this camera time, as a controller would publish them */
            while (ke < nest && est[ke].utime <= ut) {
                write_event(log, "MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), &est[ke], m[i].t_recv + 2e-4);
                ke++;
            }
        }
    }
    ck_assert_int_eq(ke, nest);
    lcm_eventlog_destroy(log);
}

static void write_log(const char *path, const msg_t *m, int nm, const hil_mass_estimate_t *est, int nest)
{
    write_log_inject(path, m, nm, est, nest, 0, NULL);
}

static int run_tool(const char *const *args, char **out)
{
    char *bin = tp_bin("hil-estimate");
    GPtrArray *argv = g_ptr_array_new();
    g_ptr_array_add(argv, bin);
    for (int i = 0; args[i]; i++)
        g_ptr_array_add(argv, (gpointer)args[i]);
    g_ptr_array_add(argv, NULL);
    int status = -1;
    GError *err = NULL;
    char *err_out = NULL;
    gboolean ok =
        g_spawn_sync(tp_root(), (char **)argv->pdata, NULL, G_SPAWN_DEFAULT, NULL, NULL, out, &err_out, &status, &err);
    ck_assert_msg(ok, "spawn %s: %s", bin, err ? err->message : "?");
    g_free(err_out);
    g_ptr_array_free(argv, TRUE);
    g_free(bin);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

START_TEST(hil_estimate_reproduces_the_library)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_frames_t fr;
    load_frames(&fr);
    est_synth_pt_t *pts;
    int nm;
    msg_t *m = make_messages(&rb, &fr, &pts, 40.0, 50, &nm);

    /* the library run, as the controller would do it live (config/estimator.ini) */
    char *cp = t_repo_path("config/estimator.ini");
    GError *e = NULL;
    hil_config_t *cfg = hil_config_load(cp, &e);
    ck_assert_ptr_nonnull(cfg);
    est_method_t in_use;
    ck_assert_int_eq(est_config_method_in_use(cfg, &in_use, &e), 0);
    est_t *est[EST_NMETHODS];
    for (int k = 0; k < EST_NMETHODS; k++) {
        est_config_t c;
        ck_assert_int_eq(est_config_load(cfg, (est_method_t)k, &c, &e), 0);
        est[k] = est_create(&c, &rb, T_M0_NOM, t_b0_nom());
    }
    double gap;
    ck_assert_int_eq(est_asm_config_load(cfg, &gap, &e), 0);
    hil_config_destroy(cfg);
    g_free(cp);
    hil_robot_t arm = rb;
    hil_robot_set_base(&arm, T_M0_NOM, t_b0_nom()); /* the controller does not know the truth */
    est_asm_t *a = est_asm_create(&arm, &fr, gap);
    hil_mass_estimate_t *live = g_new0(hil_mass_estimate_t, 3 * nm);
    int nlive = 0;
    est_estimate_t last[EST_NMETHODS];
    for (int i = 0; i < nm; i++) {
        deliver(a, &m[i]);
        est_sample_t s;
        while (est_asm_next(a, &s))
            for (int k = 0; k < EST_NMETHODS; k++) {
                est_update(est[k], &s, &last[k]);
                est_to_mass_estimate(&last[k], k == (int)in_use, nlive, &live[nlive]);
                nlive++;
            }
    }
    est_asm_destroy(a);
    ck_assert_double_eq_tol(last[EST_METHOD_INTEGRAL].m0, 648.0, 1e-6);

    char *dir = tp_dir_new("hil-test-estimate");
    char *logp = g_build_filename(dir, "run.lcmlog", NULL);
    char *csvp = g_build_filename(dir, "est.csv", NULL);
    write_log(logp, m, nm, live, nlive);

    /* the CSV: one row per method per sample, the last rows equal to the library's */
    char *out = NULL;
    const char *args1[] = {logp, "--out", csvp, NULL};
    ck_assert_int_eq(run_tool(args1, &out), 0);
    ck_assert_ptr_nonnull(strstr(out, "integral*"));
    g_free(out);
    gchar *csv = NULL;
    ck_assert(g_file_get_contents(csvp, &csv, NULL, NULL));
    gchar **lines = g_strsplit(csv, "\n", -1);
    int nl = (int)g_strv_length(lines) - 1; /* trailing newline */
    ck_assert_int_eq(nl, 1 + nlive);
    for (int k = 0; k < EST_NMETHODS; k++) {
        gchar **f = g_strsplit(lines[nl - EST_NMETHODS + k], ",", -1);
        ck_assert_str_eq(f[1], est_method_name(k));
        ck_assert(g_ascii_strtod(f[6], NULL) == last[k].m0); /* %.17g round-trips */
        ck_assert(g_ascii_strtod(f[7], NULL) == last[k].b0_B.x);
        ck_assert_int_eq(atoi(f[4]), k == (int)in_use);
        g_strfreev(f);
    }
    g_strfreev(lines);
    g_free(csv);

    /* --compare: the "live" stream is reproduced exactly; a tampered one is not */
    const char *args2[] = {logp, "--compare", "--method", "all", "--out", csvp, NULL};
    ck_assert_int_eq(run_tool(args2, &out), 0);
    ck_assert_ptr_nonnull(strstr(out, " 0 not reproduced, 0 differ"));
    g_free(out);
    /* a log without MASS_ESTIMATE: nothing to compare is no agreement */
    write_log(logp, m, nm, live, 0);
    ck_assert_int_eq(run_tool(args2, &out), 1);
    ck_assert_msg(strstr(out, "nothing to compare"), "%s", out);
    g_free(out);
    write_log(logp, m, nm, live, nlive);
    const double m0_kept = live[nlive / 2].m0;
    live[nlive / 2].m0 += 1e-9;
    write_log(logp, m, nm, live, nlive);
    ck_assert_int_eq(run_tool(args2, &out), 1);
    ck_assert_ptr_nonnull(strstr(out, "1 differ"));
    g_free(out);

    /* --fixed-nominal: no estimate in use (as the controller publishes them then), so the
     * "live" stream above, which had one in use, differs in every in_use byte */
    live[nlive / 2].m0 = m0_kept;
    write_log(logp, m, nm, live, nlive);
    const char *args7[] = {logp, "--compare", "--fixed-nominal", "--out", csvp, NULL};
    ck_assert_int_eq(run_tool(args7, &out), 1);
    char diff_line[64];
    g_snprintf(diff_line, sizeof diff_line, " %d differ", nlive / EST_NMETHODS);
    ck_assert_msg(strstr(out, diff_line), "%s", out);
    g_free(out);
    ck_assert(g_file_get_contents(csvp, &csv, NULL, NULL));
    lines = g_strsplit(csv, "\n", -1);
    for (int k = 1; lines[k] && lines[k][0]; k++) {
        gchar **f = g_strsplit(lines[k], ",", -1);
        ck_assert_int_eq(atoi(f[4]), 0);
        g_strfreev(f);
    }
    g_strfreev(lines);
    g_free(csv);

    /* one method only; a bad --method; a config error is one line and exit 2 */
    const char *args3[] = {logp, "--method", "paper", "--out", csvp, NULL};
    ck_assert_int_eq(run_tool(args3, &out), 0);
    g_free(out);
    ck_assert(g_file_get_contents(csvp, &csv, NULL, NULL));
    ck_assert_ptr_null(strstr(csv, ",integral,"));
    ck_assert_ptr_nonnull(strstr(csv, ",paper,"));
    g_free(csv);
    const char *args4[] = {logp, "--method", "kalman", NULL};
    ck_assert_int_eq(run_tool(args4, &out), 2);
    g_free(out);
    char *badcfg = g_build_filename(dir, "bad.ini", NULL);
    ck_assert(g_file_set_contents(badcfg, "[estimator]\nmethod = integral\n", -1, NULL));
    const char *args5[] = {logp, "--config", badcfg, NULL};
    ck_assert_int_eq(run_tool(args5, &out), 2);
    g_free(out);
    const char *args6[] = {"--help", NULL};
    ck_assert_int_eq(run_tool(args6, &out), 0);
    ck_assert_ptr_nonnull(strstr(out, "--compare"));
    g_free(out);

    for (int k = 0; k < EST_NMETHODS; k++)
        est_destroy(est[k]);
    g_free(badcfg);
    g_free(live);
    g_free(logp);
    g_free(csvp);
    tp_dir_remove(dir);
    g_free(m);
    g_free(pts);
}
END_TEST

/* A log with forged and damaged camera poses among the genuine ones (a
 * controller refused them live, so its MASS_ESTIMATE are those of the
 * genuine poses alone): hil-estimate refuses the same poses, counts each
 * under its reason (a second sender's under the channel's owner rule), and
 * reproduces the live estimates byte for byte. */
START_TEST(hil_estimate_refuses_what_the_controller_refuses)
{
    hil_robot_t rb;
    t_robot(&rb);
    est_frames_t fr;
    load_frames(&fr);
    est_synth_pt_t *pts;
    int nm;
    msg_t *m = make_messages(&rb, &fr, &pts, 20.0, 50, &nm);
    char *cp = t_repo_path("config/estimator.ini");
    GError *e = NULL;
    hil_config_t *cfg = hil_config_load(cp, &e);
    ck_assert_ptr_nonnull(cfg);
    est_method_t in_use;
    ck_assert_int_eq(est_config_method_in_use(cfg, &in_use, &e), 0);
    est_t *est[EST_NMETHODS];
    for (int k = 0; k < EST_NMETHODS; k++) {
        est_config_t c;
        ck_assert_int_eq(est_config_load(cfg, (est_method_t)k, &c, &e), 0);
        est[k] = est_create(&c, &rb, T_M0_NOM, t_b0_nom());
    }
    double gap;
    ck_assert_int_eq(est_asm_config_load(cfg, &gap, &e), 0);
    hil_config_destroy(cfg);
    g_free(cp);
    hil_robot_t arm = rb;
    hil_robot_set_base(&arm, T_M0_NOM, t_b0_nom());
    est_asm_t *a = est_asm_create(&arm, &fr, gap);
    hil_mass_estimate_t *live = g_new0(hil_mass_estimate_t, 3 * nm);
    int nlive = 0;
    for (int i = 0; i < nm; i++) {
        deliver(a, &m[i]);
        est_sample_t s;
        est_estimate_t last;
        while (est_asm_next(a, &s))
            for (int k = 0; k < EST_NMETHODS; k++) {
                est_update(est[k], &s, &last);
                est_to_mass_estimate(&last, k == (int)in_use, nlive, &live[nlive]);
                nlive++;
            }
    }
    est_asm_destroy(a);
    for (int k = 0; k < EST_NMETHODS; k++)
        est_destroy(est[k]);

    char *dir = tp_dir_new("hil-test-estimate-bad");
    char *logp = g_build_filename(dir, "run.lcmlog", NULL);
    char *csvp = g_build_filename(dir, "est.csv", NULL);
    int n_bad[BAD_KINDS] = {0};
    write_log_inject(logp, m, nm, live, nlive, 1, n_bad);
    char *out = NULL;
    const char *args[] = {logp, "--compare", "--method", "all", "--out", csvp, NULL};
    int rc = run_tool(args, &out);
    ck_assert_msg(rc == 0 && strstr(out, " 0 not reproduced, 0 differ"), "exit %d: %s", rc, out);
    long total = 0;
    for (int k = 0; k < BAD_KINDS; k++) {
        char want[64];
        g_snprintf(want, sizeof want, "%s %d", bad_reason[k], n_bad[k]);
        ck_assert_int_gt(n_bad[k], 0);
        ck_assert_msg(strstr(out, want), "want '%s' in: %s", want, out);
        total += k == BAD_SENDER ? 0 : n_bad[k];
    }
    char want[64];
    g_snprintf(want, sizeof want, "camera poses refused: %ld (", total);
    ck_assert_msg(strstr(out, want), "want '%s' in: %s", want, out);
    g_free(out);
    /* the case: --compare on an empty log (0 bytes) is no agreement either */
    ck_assert(g_file_set_contents(logp, "", 0, NULL));
    ck_assert_int_eq(run_tool(args, &out), 1);
    ck_assert_msg(strstr(out, "0 events") && strstr(out, "nothing to compare"), "%s", out);
    g_free(out);
    g_free(live);
    g_free(logp);
    g_free(csvp);
    tp_dir_remove(dir);
    g_free(m);
    g_free(pts);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("estimator_log");
    TCase *tc = tcase_create("log");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, pairing_is_order_independent);
    tcase_add_test(tc, silent_stream_gives_invalid_samples);
    tcase_add_test(tc, flood_backlog_is_bounded);
    tcase_add_test(tc, hil_estimate_reproduces_the_library);
    tcase_add_test(tc, hil_estimate_refuses_what_the_controller_refuses);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
