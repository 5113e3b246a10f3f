/* Shared helpers of the estimator tests (tests/test_estimator_common.h). */
#include "tests/test_estimator_common.h"

char *t_repo_path(const char *rel)
{
    const char *root = getenv("HIL_ROOT");
    return g_build_filename(root && *root ? root : ".", rel, NULL);
}

void t_robot(hil_robot_t *r)
{
    char *p = t_repo_path("config/robot/table1.ini");
    GError *e = NULL;
    int rc = hil_robot_load(p, r, &e);
    ck_assert_msg(rc == 0, "%s: %s", p, e ? e->message : "?");
    g_free(p);
}

void t_synth_base(est_synth_cfg_t *c, double duration)
{
    static const double th0[6] = {2.6, 0.9, -2.0, 0.5, 1.0, 0.3};
    memset(c, 0, sizeof *c);
    c->duration_s = duration;
    c->dt_cam_s = 0.25; /* the paper's 4 Hz camera */
    c->dt_int_s = 0.005;
    for (int i = 0; i < 6; i++)
        c->theta0[i] = th0[i];
    c->q_IB0 = hil_quat(1, 0, 0, 0);
    c->v_t_I = hil_v3(0.002, -0.001, 0.0005);
}

void t_synth_manoeuvre(est_synth_cfg_t *c, double duration)
{
    t_synth_base(c, duration);
    c->excite.enabled = 1;
    c->excite.t_start_s = 0.0;
    c->excite.duration_s = duration;
    const double per[6] = {60, 30, 20, 20, 20, 20};
    const double amp[6] = {-1, 1, 1, 0, 0, 0}; /* joint 1 starts at 2.6 rad, near its +2.97 limit */
    for (int i = 0; i < 6; i++) {
        c->excite.amp_frac[i] = amp[i];
        c->excite.period_s[i] = per[i];
    }
    c->excite.sharpness = 4.0;
}

void t_synth_approach(est_synth_cfg_t *c, double duration, int with_manoeuvre)
{
    if (with_manoeuvre)
        t_synth_manoeuvre(c, duration);
    else
        t_synth_base(c, duration);
    c->goal_offset_I = hil_v3_scale(hil_v3_normalize(hil_v3(-0.35, -0.2, -0.2)), 0.45);
    c->k_approach = 0.08;
}

void t_synth_closed_loop(est_synth_cfg_t *c, double duration, double sigma_p, uint64_t seed)
{
    t_synth_manoeuvre(c, duration);
    c->k_approach = 0.3;
    c->cmd_period_s = 0.25;
    c->dt_int_s = 0.01;
    c->cam_sigma_m = sigma_p;
    c->cam_seed = seed;
}

void t_est_config(est_config_t *c, est_method_t m, double sigma_p, double sigma_w)
{
    est_config_default(c);
    c->method = m;
    c->window_s = m == EST_METHOD_PAPER ? 30.0 : 0.0;
    c->forgetting = 1.0;
    c->cond_max = 1e6;
    c->min_samples = 20;
    c->sigma_camera_m = sigma_p;
    c->sigma_gyro_rad_s = sigma_w;
    c->v_t_I = hil_v3(0.002, -0.001, 0.0005);
    c->dP_max = 3.0;
    c->omega0_max = 0.2;
    c->gap_max_s = 0.6;
}

void t_run_jr(const est_config_t *cfg, const hil_robot_t *robot, const est_synth_pt_t *pts, int n, uint64_t seed,
              double sigma_p, double sigma_w, double sigma_jr, int give_v_e, est_estimate_t *out)
{
    est_t *est = est_create(cfg, robot, T_M0_NOM, t_b0_nom());
    ck_assert_ptr_nonnull(est);
    hil_rand_t r, rj;
    hil_rand_seed(&r, seed, 11);
    hil_rand_seed(&rj, seed, 12);
    for (int k = 0; k < n; k++) {
        hil_vec3_t np =
            hil_v3(sigma_p * hil_rand_normal(&r), sigma_p * hil_rand_normal(&r), sigma_p * hil_rand_normal(&r));
        hil_vec3_t nw =
            hil_v3(sigma_w * hil_rand_normal(&r), sigma_w * hil_rand_normal(&r), sigma_w * hil_rand_normal(&r));
        est_sample_t s;
        est_synth_sample(&pts[k], np, nw, give_v_e, &s);
        for (int i = 0; sigma_jr > 0.0 && i < HIL_NJ; i++)
            s.theta_dot[i] += sigma_jr * hil_rand_normal(&rj);
        ck_assert_int_eq(est_update(est, &s, out), 0);
    }
    est_destroy(est);
}

void t_run(const est_config_t *cfg, const hil_robot_t *robot, const est_synth_pt_t *pts, int n, uint64_t seed,
           double sigma_p, double sigma_w, int give_v_e, est_estimate_t *out)
{
    t_run_jr(cfg, robot, pts, n, seed, sigma_p, sigma_w, 0.0, give_v_e, out);
}

est_synth_pt_t *t_make_run(const hil_robot_t *truth, const est_synth_cfg_t *c, int *n)
{
    est_synth_pt_t *pts = g_new0(est_synth_pt_t, T_MAXPTS);
    ck_assert_int_eq(est_synth_run(truth, c, pts, T_MAXPTS, n), 0);
    ck_assert_int_gt(*n, 10);
    return pts;
}
