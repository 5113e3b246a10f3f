/* The identification manoeuvre designed for information (ctl_design.h).
 * Over 600 lines: one case's run (the check, the estimator, the rig model)
 * and the search over candidates share the case's context and scoring. */
#include "controller/ctl_design.h"

#include <math.h>
#include <string.h>

#define DEG (M_PI / 180.0)
#define TRUTH_US 10000 /* the rig model's truth period: PLANT_TRUTH's 100 Hz */

void ctl_design_spec_default(ctl_design_spec_t *spec)
{
    memset(spec, 0, sizeof *spec);
    spec->n_factor = 3;
    spec->factor[0] = 0.5;
    spec->factor[1] = 1.0;
    spec->factor[2] = 1.5;
    spec->n_b0 = 7; /* none, and 0.25 m either way along each axis of B */
    for (int k = 0; k < 6; k++) {
        double a[3] = {0.0, 0.0, 0.0};
        a[k / 2] = k % 2 ? -0.25 : 0.25;
        spec->b0_off_B[1 + k] = hil_v3_load(a);
    }
    spec->want_m0_rel = 0.05;
    spec->want_b0 = 0.005;
    spec->rig_clearance_extra = 0.03;
    spec->rig_accel_share = 0.5;
    spec->rig_limit_margin = 4.0 * DEG;
    spec->rig_q5_min = 10.0 * DEG;
    spec->robust_joint_margin = 5.0 * DEG;
    spec->rig_bias_z_max = 1.5;
    spec->servo_dt = 0.025;
    spec->servo_accel_max = 0.35;
    est_config_default(&spec->est);
    spec->est.method = EST_METHOD_INTEGRAL;
}

void ctl_design_search_default(ctl_design_search_t *s)
{
    memset(s, 0, sizeof *s);
    s->seed = 1;
    s->iterations = 60;
    s->duration_min = 40.0;
    s->duration_max = 180.0;
    s->standoff_min = 0.3;
    s->standoff_max = 0.6;
    s->amp_position_max[0] = 0.15;
    s->amp_position_max[1] = s->amp_position_max[2] = 0.4;
    for (int i = 0; i < 3; i++)
        s->amp_attitude_max[i] = 1.0;
    s->offset_attitude_max = 0.6;
    s->period_min = 8.0;
    s->period_max = 90.0;
    s->accel_min = 0.005;
    s->accel_max = 0.03;
    s->rate_fraction_min = 0.5;
    s->rate_fraction_max = 0.85;
    s->step0 = 0.15;
    s->screen = 1;
}

void ctl_design_plant(const hil_robot_t *robot, double m0, hil_vec3_t b0_B, hil_robot_t *plant)
{
    *plant = *robot;
    hil_robot_set_base_scaled(plant, m0, b0_B);
}

/* ---- one run: the check, the estimator on its samples, the rig model -------- */

typedef struct run_ctx {
    const ctl_design_spec_t *spec;
    const hil_robot_t *nom; /* the controller's robot (nominal carrier): R_IE of the samples */
    est_frames_t efr;
    est_t *est;
    ctl_design_case_t *cs;
    est_estimate_t last;
    int have_last, est_done, in_man, seen_first;
    est_t *est_rig; /* the same on the rig's camera (feed_rig_sample) */
    est_estimate_t last_rig;
    int have_last_rig;
    /* rig model */
    rig_t *rig;
    double period;     /* s, the controller's cycle */
    int64_t t_rig;     /* us, the rig's next cycle */
    int64_t rig_cycle; /* us */
    hil_xform_t T_GT;
    ctl_sim_t rsim; /* the rig-side plant (rig_plant_step) */
    int rsim_init;
    double sp[HIL_NJ], w[HIL_NJ], acc[HIL_NJ]; /* its servo: set point, joint rate, ramp */
} run_ctx_t;

static void take_bound(const est_estimate_t *e, double *m0, double *b0)
{
    *m0 = e->crb_m0;
    for (int i = 0; i < 3; i++)
        b0[i] = e->crb_b0_B[i];
}

/* The rig-side plant: the model stepped from the controller's commands
 * through the joint servo's set-point slew (config/joints.ini [servo]: the
 * set point moves at most accel_max dt per servo cycle and the joint rate
 * ramps to it within the cycle), so that a rate step reaches the rig as the
 * ramp the plant side makes of it. SUB_US substeps, each with the mean rate
 * of its ramp. */
#define SUB_US 5000
static void rig_plant_step(run_ctx_t *x, int64_t t_us, const double *cmd)
{
    const ctl_design_spec_t *sp = x->spec;
    const double h = SUB_US * 1e-6;
    for (int j = 0; j < HIL_NJ; j++) {
        if (!(sp->servo_dt > 0.0)) { /* no servo model: the command as it comes */
            x->sp[j] = x->w[j] = cmd[j];
            x->acc[j] = 0.0;
        } else if (t_us % llround(sp->servo_dt * 1e6) == 0) {
            double d = cmd[j] - x->sp[j], m = sp->servo_accel_max * sp->servo_dt;
            x->sp[j] += fmax(-m, fmin(m, d));
            x->acc[j] = (x->sp[j] - x->w[j]) / sp->servo_dt;
        }
    }
    double mean[HIL_NJ];
    for (int j = 0; j < HIL_NJ; j++) {
        double wn = x->w[j] + x->acc[j] * h;
        if ((x->acc[j] > 0.0 && wn > x->sp[j]) || (x->acc[j] < 0.0 && wn < x->sp[j]))
            wn = x->sp[j];
        mean[j] = 0.5 * (x->w[j] + wn);
        x->w[j] = wn;
    }
    ctl_sim_step(&x->rsim, mean, h);
}

/* The estimator on what the rendered camera would measure on the rig: the
 * rig-side plant's joints and attitude with M in C from the rig's actual
 * robots (servo lag, IK), noise-free. Against the ideal samples' estimate
 * its estimate is the bias the rig's equivalence error puts on it. */
static void feed_rig_sample(run_ctx_t *x, double t, const ctl_sim_t *sim, const double *w, hil_xform_t T_LC,
                            hil_xform_t T_LM)
{
    hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(T_LC), T_LM);
    hil_vec3_t w0_I;
    if (ctl_sim_base_rate(sim, w, &w0_I) != 0)
        return;
    hil_vec3_t omega_B = hil_m3_tmul_v(hil_quat_to_mat3(sim->q_IB), w0_I);
    est_sample_t s;
    if (est_sample_from_measurements(x->nom, &x->efr, t, sim->theta, w, sim->q_IB, omega_B, T_CM.p,
                                     hil_mat3_to_quat(T_CM.R), &s) != 0)
        return;
    est_estimate_t e;
    est_update(x->est_rig, &s, &e);
    if (e.ever_updated) {
        x->last_rig = e;
        x->have_last_rig = 1;
    }
}

/* The rig core fed the rig-side plant's end-effector and target at 100 Hz
 * over the step that follows this cycle (with the rates the controller
 * just commanded), each truth sample with the velocities that carry it to
 * the next; the rig steps at its own cycle in between. */
static void rig_advance(run_ctx_t *x, const ctl_check_cycle_t *cyc, int feed)
{
    ctl_design_case_t *cs = x->cs;
    if (!x->rsim_init) {
        x->rsim = *cyc->sim;
        x->rsim_init = 1;
    }
    /* the rig-side plant at this camera time, and what the camera would
     * see of the rig's actual robots then */
    const ctl_sim_t at0 = x->rsim;
    double w0[HIL_NJ];
    memcpy(w0, x->w, sizeof w0);
    int have_cam = 0;
    hil_xform_t T_LC = {0}, T_LM = {0};
    const int n = (int)llround(x->period * 1e6 / TRUTH_US);
    const double h = TRUTH_US * 1e-6;
    const int64_t t0 = llround(cyc->t * 1e6);
    hil_xform_t E0, E1;
    ctl_sim_ee(&x->rsim, &E0);
    for (int k = 0; k < n && cs->rig_faults == 0; k++) {
        hil_xform_t G0 = x->rsim.T_IG;
        int64_t tk = t0 + (int64_t)k * TRUTH_US;
        for (int64_t ts = tk; ts < tk + TRUTH_US; ts += SUB_US)
            rig_plant_step(x, ts, cyc->out->theta_dot_d);
        ctl_sim_ee(&x->rsim, &E1);
        for (; x->t_rig <= tk && cs->rig_faults == 0; x->t_rig += x->rig_cycle) {
            rig_out_t o;
            rig_step(x->rig, x->t_rig, &o);
            if (o.fault != RIG_FAULT_NONE) {
                cs->rig_faults++;
                cs->rig_t_fault = (double)x->t_rig * 1e-6;
                g_strlcpy(cs->rig_fault, o.fault_text ? o.fault_text : rig_fault_name(o.fault), sizeof cs->rig_fault);
            }
            if (o.state == RIG_SUP_TRACKING)
                cs->rig_q5_min = fmin(cs->rig_q5_min, fabs(o.q[0][4]));
            if (x->t_rig == t0 && o.state == RIG_SUP_TRACKING && o.track_err_m < 0.01) {
                T_LC = o.T_LC;
                T_LM = o.T_LM;
                have_cam = 1;
            }
        }
        if (k == 0 && have_cam && feed && x->est_rig)
            feed_rig_sample(x, cyc->t, &at0, w0, T_LC, T_LM);
        rig_truth_t tr = {.utime = tk + 1, .pe_I = E0.p, .q_IE = hil_mat3_to_quat(E0.R)};
        tr.ve_I = hil_v3_scale(hil_v3_sub(E1.p, E0.p), 1.0 / h);
        tr.omegae_I = hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(E1.R, hil_m3_transpose(E0.R)))), 1.0 / h);
        hil_xform_t T_IT = hil_xform_mul(G0, x->T_GT);
        tr.rt_I = T_IT.p;
        tr.q_IT = hil_mat3_to_quat(T_IT.R);
        tr.vt_I = x->rsim.v_t_I;
        tr.omegat_I = x->rsim.omega_t_I;
        if (rig_set_truth(x->rig, &tr) != RIG_TRUTH_OK && cs->rig_faults == 0) {
            cs->rig_faults++;
            cs->rig_t_fault = cyc->t;
            g_strlcpy(cs->rig_fault, "a truth sample the rig refuses (jump)", sizeof cs->rig_fault);
        }
        E0 = E1;
    }
}

static void observe(void *user, const ctl_check_cycle_t *cyc)
{
    run_ctx_t *x = user;
    ctl_design_case_t *cs = x->cs;
    if (!x->seen_first) { /* where the bundle starts in the camera's view */
        double d = hil_v3_norm(cyc->p_CM);
        cs->view0_dist = d;
        cs->view0_angle = acos(fmin(1.0, fmax(-1.0, cyc->p_CM.z / d)));
        x->seen_first = 1;
    }
    const int feed = !x->est_done;
    if (!x->est_done) {
        est_sample_t s;
        hil_vec3_t omega_B = hil_m3_tmul_v(hil_quat_to_mat3(cyc->sim->q_IB), cyc->omega0_I);
        if (est_sample_from_measurements(x->nom, &x->efr, cyc->t, cyc->sim->theta, cyc->theta_dot, cyc->sim->q_IB,
                                         omega_B, cyc->p_CM, cyc->q_CM, &s) == 0) {
            est_estimate_t e;
            est_update(x->est, &s, &e);
            if (e.status != EST_STATUS_SKIPPED) {
                cs->n_samples++;
                if (cs->samples)
                    g_array_append_val(cs->samples, s);
            }
            if (e.ever_updated) {
                x->last = e;
                x->have_last = 1;
            }
        }
        if (cyc->out->manoeuvre)
            x->in_man = 1;
        else if (x->in_man) { /* the first cycle after the manoeuvre */
            x->in_man = 0;
            if (x->have_last)
                take_bound(&x->last, &cs->crb_m0_man, cs->crb_b0_man_B);
        }
        cs->t_bound = cyc->t;
        if (cyc->out->mode == CTL_MODE_CAPTURED || cyc->out->mode == CTL_MODE_ABORT)
            x->est_done = 1; /* a run ends at capture (hil-launch --until done) */
    }
    if (x->rig)
        rig_advance(x, cyc, feed);
}

/* Shortfall of v below lo as a share of lo (0 when met). */
static double short_of(double v, double lo) { return v >= lo ? 0.0 : (lo - v) / fmax(fabs(lo), 1e-12); }

/* How far a case is from feasible (0: feasible), and its first failure. */
static double case_violation(const ctl_design_spec_t *spec, const ctl_config_t *c, ctl_design_case_t *cs)
{
    const ctl_check_t *k = &cs->check;
    double v = 0.0;
    cs->why[0] = '\0';
    if (!k->captured) {
        v += 2.0;
        g_strlcpy(cs->why, k->why[0] ? k->why : "the model-only run does not capture", sizeof cs->why);
    }
    /* the nominal case is the pre-run check exactly (hil-controller refuses
     * the run otherwise); another carrier is a run that must not abort
     * (its joint_margin), with room: spec->robust_joint_margin */
    int nominal = cs->factor == 1.0 && hil_v3_norm(cs->b0_off_B) == 0.0;
    double margin = nominal ? c->check_margin : fmin(c->check_margin, spec->robust_joint_margin);
    double t = short_of(k->min_margin, margin) + short_of(k->min_sigma, c->check_sigma_min);
    if (t > 0.0 && !cs->why[0] && !nominal && k->min_margin < margin)
        g_snprintf(cs->why, sizeof cs->why, "joint %d comes within %.1f deg of its limit (required %.1f deg)",
                   k->min_margin_joint, k->min_margin / DEG, margin / DEG);
    if (c->man_enabled) {
        /* a carrier other than the nominal one starts the bundle where its
         * scenario puts it: the view the manoeuvre is judged by is the
         * check's, or that start if it lies outside (the manoeuvre cannot
         * change it) */
        double vmin = nominal ? c->man_view_min : fmin(c->man_view_min, cs->view0_dist);
        double vmax = nominal ? c->man_view_max : fmax(c->man_view_max, cs->view0_dist);
        double vang = nominal ? c->man_view_angle : fmax(c->man_view_angle, cs->view0_angle);
        t += short_of(k->view_min, vmin) + short_of(-k->view_max, -vmax) + short_of(-k->view_angle, -vang);
    }
    if (t > 0.0 && !cs->why[0])
        g_strlcpy(cs->why, k->why[0] ? k->why : "the pre-run check refuses it", sizeof cs->why);
    v += t;
    if (!(cs->crb_m0 > 0.0)) {
        v += 2.0;
        if (!cs->why[0])
            g_strlcpy(cs->why, "the estimator has no bound from the run's samples", sizeof cs->why);
    }
    if (cs->rig_run) {
        const rig_config_t *rc = spec->rig[cs->scn];
        double r = cs->rig_faults ? 1.0 : 0.0;
        double cl = rc->sup.clearance_min + rc->sup.margin_m + spec->rig_clearance_extra;
        double rc_cl = short_of(cs->rig_clearance, cl);
        double rc_acc = short_of(-cs->rig_accel_share, -spec->rig_accel_share);
        double rc_lim = short_of(cs->rig_limit_min, spec->rig_limit_margin);
        double rc_q5 = short_of(cs->rig_q5_min, spec->rig_q5_min);
        double rc_bias = isfinite(cs->rig_bias_z) ? 0.0 : 1.0; /* its size is in the score */
        r += rc_cl + rc_acc + rc_lim + rc_q5 + rc_bias;
        if (r > 0.0 && !cs->why[0]) {
            if (cs->rig_faults)
                g_snprintf(cs->why, sizeof cs->why, "the rig model faults at %.2f s: %s", cs->rig_t_fault,
                           cs->rig_fault);
            else if (rc_cl > 0.0)
                g_snprintf(cs->why, sizeof cs->why, "the rig model's tool-mockup clearance %.3f m is below %.3f m",
                           cs->rig_clearance, cl);
            else if (rc_acc > 0.0)
                g_snprintf(cs->why, sizeof cs->why,
                           "robot A's joints reach %.0f %% of their acceleration limits "
                           "(allowed %.0f %%)",
                           cs->rig_accel_share * 100.0, spec->rig_accel_share * 100.0);
            else if (rc_lim > 0.0)
                g_snprintf(cs->why, sizeof cs->why, "a rig joint comes within %.1f deg of its limit (required %.1f)",
                           cs->rig_limit_min / DEG, spec->rig_limit_margin / DEG);
            else if (rc_q5 > 0.0)
                g_snprintf(cs->why, sizeof cs->why, "robot A's wrist comes within %.1f deg of q5 = 0 (required %.1f)",
                           cs->rig_q5_min / DEG, spec->rig_q5_min / DEG);
            else
                g_strlcpy(cs->why, "no estimate from the rig camera's samples", sizeof cs->why);
        }
        v += r;
    }
    cs->ok = v == 0.0;
    return v;
}

static int run_case(const ctl_design_spec_t *spec, const ctl_config_t *cfg, int i, double m0, hil_vec3_t b0_B,
                    int with_rig, ctl_design_case_t *cs)
{
    const ctl_scenario_t *scn = spec->scn[i];
    memset(cs, 0, sizeof *cs);
    cs->scn = i;
    cs->factor = m0 / scn->m0_nom;
    cs->m0 = m0;
    cs->b0_B = b0_B;
    cs->b0_off_B = hil_v3_sub(b0_B, scn->b0_nom_B);
    cs->crb_m0 = cs->crb_m0_man = -1.0;
    for (int a = 0; a < 3; a++)
        cs->crb_b0_B[a] = cs->crb_b0_man_B[a] = -1.0;
    cs->score = INFINITY;
    cs->rig_clearance = cs->rig_limit_min = cs->rig_q5_min = INFINITY;
    if (spec->keep_samples)
        cs->samples = g_array_new(FALSE, FALSE, sizeof(est_sample_t));

    hil_robot_t nom = *spec->robot, plant;
    hil_robot_set_base(&nom, scn->m0_nom, scn->b0_nom_B);
    ctl_design_plant(spec->robot, cs->m0, b0_B, &plant);
    est_config_t ec = spec->est;
    ec.method = EST_METHOD_INTEGRAL;
    ec.v_t_I = cfg->v_t_from_scenario ? scn->v_t_I : cfg->v_t_I; /* one v_t, as hil-controller */
    run_ctx_t x = {.spec = spec, .nom = &nom, .cs = cs, .period = cfg->period};
    x.efr.T_EC = spec->fr->T_EC;
    x.efr.T_GM = spec->fr->T_GM;
    x.est = est_create(&ec, &nom, scn->m0_nom, scn->b0_nom_B);
    if (!x.est)
        return CTL_EINVAL;
    if (with_rig && spec->rig[i]) {
        x.rig = rig_create(spec->rig[i]);
        if (!x.rig) {
            est_destroy(x.est);
            return CTL_EINVAL;
        }
        x.rig_cycle = llround(spec->rig[i]->servo.cycle * 1e6);
        x.est_rig = est_create(&ec, &nom, scn->m0_nom, scn->b0_nom_B);
        x.T_GT = hil_xform_inverse(hil_xform(hil_quat_to_mat3(scn->q_TG), scn->p_TG));
        cs->rig_run = 1;
    }
    ctl_check_opts_t opts = {.plant = &plant, .observe = observe, .user = &x};
    int rc = ctl_check_run(spec->robot, cfg, spec->fr, scn, &opts, &cs->check);
    if (x.have_last) {
        take_bound(&x.last, &cs->crb_m0, cs->crb_b0_B);
        cs->m0_est = x.last.m0;
        cs->b0_est_B = x.last.b0_B;
        if (cs->crb_m0 > 0.0) {
            cs->score = cs->crb_m0 / (spec->want_m0_rel * cs->m0);
            for (int a = 0; a < 3; a++)
                cs->score = fmax(cs->score, cs->crb_b0_B[a] / spec->want_b0);
        }
        cs->score_precision = cs->score;
    }
    if (cs->crb_m0_man < 0.0 && x.have_last) /* the manoeuvre did not end before the run: the whole run's */
        take_bound(&x.last, &cs->crb_m0_man, cs->crb_b0_man_B);
    if (x.rig) {
        const rig_margins_t *m = rig_margins(x.rig);
        const rig_config_t *r = spec->rig[i];
        cs->rig_clearance = m->clearance_min;
        for (int k = 0; k < RIG_NJ; k++) {
            cs->rig_accel_share = fmax(cs->rig_accel_share, m->acc_peak[0][k] / r->robot[0].qdd_max[k]);
            cs->rig_limit_min = fmin(cs->rig_limit_min, fmin(m->joint_min[0][k], m->joint_min[1][k]));
        }
        rig_destroy(x.rig);
        if (x.have_last_rig && x.have_last) {
            cs->rig_bias_m0 = x.last_rig.m0 - x.last.m0;
            cs->rig_bias_z = cs->crb_m0 > 0.0 ? fabs(cs->rig_bias_m0) / cs->crb_m0 : INFINITY;
            for (int a = 0; a < 3; a++) {
                cs->rig_bias_b0_B[a] = hil_v3_get(x.last_rig.b0_B, a) - hil_v3_get(x.last.b0_B, a);
                cs->rig_bias_z = fmax(cs->rig_bias_z, fabs(cs->rig_bias_b0_B[a]) / cs->crb_b0_B[a]);
            }
            /* consistency on the rig: the bias within rig_bias_z_max bounds
             * (then an estimate within 3 sigma is likely) scores <= 1 */
            cs->score_precision = cs->score;
            cs->score = fmax(cs->score, (cs->rig_bias_z + 3.0 - spec->rig_bias_z_max) / 3.0);
        } else {
            cs->rig_bias_z = INFINITY;
        }
    }
    est_destroy(x.est);
    est_destroy(x.est_rig);
    return rc;
}

/* Evaluate into res (case k at res->c[k]), starting with case `first`;
 * the total violation in *viol. Stops early, res->complete = 0, once the
 * candidate cannot beat (vb, sb) any more (better() below; INFINITY: never). */
static int evaluate(const ctl_design_spec_t *spec, const ctl_config_t *cfg, int with_rig, int first, double vb,
                    double sb, ctl_design_eval_t *res, double *viol)
{
    memset(res, 0, sizeof *res);
    if (!spec || !cfg || !spec->robot || !spec->fr || spec->n_scn < 1 || spec->n_scn > CTL_DESIGN_NSCN_MAX ||
        spec->n_factor < 1 || spec->n_factor > CTL_DESIGN_NFACTOR_MAX || spec->n_b0 < 1 ||
        spec->n_b0 > CTL_DESIGN_NB0_MAX || !(spec->want_m0_rel > 0.0) || !(spec->want_b0 > 0.0))
        return CTL_EINVAL;
    for (int i = 0; i < spec->n_scn; i++)
        if (!spec->scn[i])
            return CTL_EINVAL;
    for (int j = 0; j < spec->n_factor; j++)
        if (!(spec->factor[j] > 0.0))
            return CTL_EINVAL;
    const int per = spec->n_factor * spec->n_b0, n = spec->n_scn * per;
    double v = 0.0;
    res->n = n;
    res->score = -INFINITY;
    res->ok = res->complete = 1;
    for (int m = 0; m < n; m++) {
        int idx = (first + m) % n, i = idx / per, j = idx % per / spec->n_b0, k = idx % spec->n_b0;
        ctl_design_case_t *cs = &res->c[idx];
        if (run_case(spec, cfg, i, spec->factor[j] * spec->scn[i]->m0_nom,
                     hil_v3_add(spec->scn[i]->b0_nom_B, spec->b0_off_B[k]), with_rig, cs) != 0) {
            ctl_design_eval_clear(res);
            return CTL_EINVAL;
        }
        v += case_violation(spec, cfg, cs);
        if (!cs->ok && res->ok) {
            res->ok = 0;
            g_snprintf(res->why, sizeof res->why, "%s, m0 %.0f kg, b0 %+.2f; %+.2f; %+.2f m off: %s",
                       spec->scn_name[i] ? spec->scn_name[i] : "scenario", cs->m0, cs->b0_off_B.x, cs->b0_off_B.y,
                       cs->b0_off_B.z, cs->why);
        }
        if (cs->score > res->score) {
            res->score = cs->score;
            res->worst = idx;
        }
        if (m + 1 < n && (v > vb || (vb == 0.0 && res->score >= sb))) {
            res->complete = 0;
            break;
        }
    }
    *viol = res->violation = v;
    return 0;
}

int ctl_design_evaluate(const ctl_design_spec_t *spec, const ctl_config_t *cfg, int with_rig, ctl_design_eval_t *res)
{
    double v;
    return evaluate(spec, cfg, with_rig, 0, INFINITY, INFINITY, res, &v);
}

int ctl_design_evaluate_case(const ctl_design_spec_t *spec, const ctl_config_t *cfg, int scn, double m0,
                             hil_vec3_t b0_B, int with_rig, ctl_design_case_t *out)
{
    if (!spec || !cfg || !out || scn < 0 || scn >= spec->n_scn || !spec->scn[scn] || !(m0 > 0.0))
        return CTL_EINVAL;
    int rc = run_case(spec, cfg, scn, m0, b0_B, with_rig, out);
    case_violation(spec, cfg, out);
    return rc;
}

void ctl_design_eval_clear(ctl_design_eval_t *res)
{
    for (int i = 0; i < res->n && i < CTL_DESIGN_NCASE_MAX; i++)
        if (res->c[i].samples) {
            g_array_free(res->c[i].samples, TRUE);
            res->c[i].samples = NULL;
        }
}

/* ---- the search --------------------------------------------------------------- */

/* amp_position 3, period_position 3, amp_attitude 3, period_attitude 3,
 * offset 3, standoff, duration, accel_max, rate_fraction */
#define NPAR 19

static void cfg_to_x(const ctl_config_t *c, double *x)
{
    for (int i = 0; i < 3; i++) {
        x[i] = c->man_amp_position[i];
        x[3 + i] = c->man_period_position[i];
        x[6 + i] = c->man_amp_attitude[i];
        x[9 + i] = c->man_period_attitude[i];
        x[12 + i] = c->man_offset_attitude[i];
    }
    x[15] = c->man_standoff;
    x[16] = c->man_duration;
    x[17] = c->man_accel_max;
    x[18] = c->man_rate_fraction;
}

static double quant(double v, double q) { return round(v / q) * q; }

/* Quantised to what the config file says (mm and mrad, 0.1 s, 1 s), so
 * that the written section is exactly what was evaluated. */
static void x_to_cfg(const double *x, ctl_config_t *c)
{
    for (int i = 0; i < 3; i++) {
        c->man_amp_position[i] = quant(x[i], 0.001);
        c->man_period_position[i] = quant(x[3 + i], 0.1);
        c->man_amp_attitude[i] = quant(x[6 + i], 0.001);
        c->man_period_attitude[i] = quant(x[9 + i], 0.1);
        c->man_offset_attitude[i] = quant(x[12 + i], 0.001);
    }
    c->man_standoff = quant(x[15], 0.001);
    c->man_duration = quant(x[16], 1.0);
    c->man_accel_max = quant(x[17], 0.0005);
    double f = quant(x[18], 0.01);
    for (int j = 0; j < HIL_NJ; j++) /* the limits the config loader derives from the fraction */
        c->man_theta_dot_max[j] *= f / c->man_rate_fraction;
    c->man_rate_fraction = f;
    c->man_enabled = 1;
}

static void bounds(const ctl_design_search_t *s, double *lo, double *hi)
{
    for (int i = 0; i < 3; i++) {
        lo[i] = -s->amp_position_max[i];
        hi[i] = s->amp_position_max[i];
        lo[3 + i] = lo[9 + i] = s->period_min;
        hi[3 + i] = hi[9 + i] = s->period_max;
        lo[6 + i] = -s->amp_attitude_max[i];
        hi[6 + i] = s->amp_attitude_max[i];
        lo[12 + i] = -s->offset_attitude_max;
        hi[12 + i] = s->offset_attitude_max;
    }
    lo[15] = s->standoff_min;
    hi[15] = s->standoff_max;
    lo[16] = s->duration_min;
    hi[16] = s->duration_max;
    lo[17] = s->accel_min;
    hi[17] = s->accel_max;
    lo[18] = s->rate_fraction_min;
    hi[18] = s->rate_fraction_max;
}

/* (violation, score) ordered: feasible beats infeasible, then the lower. */
static int better(double va, double sa, double vb, double sb)
{
    if (va != vb)
        return va < vb;
    return sa < sb;
}

int ctl_design_run(const ctl_design_spec_t *spec, const ctl_config_t *start, const ctl_design_search_t *s,
                   ctl_design_progress_fn progress, void *user, ctl_config_t *best, ctl_design_eval_t *best_ev)
{
    if (!spec || !start || !s || !best || !best_ev || s->iterations < 0)
        return CTL_EINVAL;
    int with_rig = 0;
    for (int i = 0; i < spec->n_scn; i++)
        with_rig |= spec->rig[i] != NULL;
    ctl_design_spec_t sp = *spec;
    sp.keep_samples = 0;
    double lo[NPAR], hi[NPAR], xb[NPAR], xc[NPAR];
    bounds(s, lo, hi);
    *best = *start;
    best->man_enabled = 1;
    double vb;
    if (evaluate(&sp, best, with_rig, 0, INFINITY, INFINITY, best_ev, &vb) != 0)
        return CTL_EINVAL;
    if (progress)
        progress(user, 0, best, best_ev, 1);
    double sb = best_ev->score, step = s->step0;
    cfg_to_x(best, xb);
    GRand *rng = g_rand_new_with_seed(s->seed);
    ctl_design_eval_t *ev = g_new0(ctl_design_eval_t, 1);
    int accepted = 0;
    /* the screen: the start's shape shorter (the target drifts out of the
     * arm's reach on a long manoeuvre), periods kept or scaled with it */
    static const double kScreen[][2] = {{0.75, 0}, {0.75, 1}, {0.5, 0}, {0.5, 1}, {0.35, 0}, {0.35, 1}};
    const int n_screen = s->screen ? (int)(sizeof kScreen / sizeof kScreen[0]) : 0;
    double x0[NPAR];
    cfg_to_x(start, x0);
    for (int it = 1; it <= s->iterations; it++) {
        if (it <= n_screen) {
            memcpy(xc, x0, sizeof xc);
            double f = kScreen[it - 1][0];
            xc[16] = fmax(lo[16], f * x0[16]);
            if (kScreen[it - 1][1] > 0.0)
                for (int k = 0; k < 3; k++) {
                    xc[3 + k] = fmax(lo[3 + k], f * x0[3 + k]);
                    xc[9 + k] = fmax(lo[9 + k], f * x0[9 + k]);
                }
        } else {
            int moved = 0;
            memcpy(xc, xb, sizeof xc);
            while (!moved)
                for (int k = 0; k < NPAR; k++)
                    if (g_rand_double(rng) < 0.25) {
                        xc[k] += step * (hi[k] - lo[k]) * g_rand_double_range(rng, -1.0, 1.0);
                        xc[k] = fmin(hi[k], fmax(lo[k], xc[k]));
                        moved = 1;
                    }
        }
        ctl_config_t cand = *best;
        x_to_cfg(xc, &cand);
        double vc;
        /* the incumbent's first failing (else worst) case first: a
         * candidate that cannot beat it stops there */
        int first = best_ev->worst;
        for (int k = 0; k < best_ev->n; k++)
            if (!best_ev->c[k].ok) {
                first = k;
                break;
            }
        if (evaluate(&sp, &cand, 0, first, vb, sb, ev, &vc) != 0)
            break;
        int acc = 0;
        /* the rig model only adds violations: a candidate that does not
         * beat the best without it cannot with it */
        if (ev->complete && better(vc, ev->score, vb, sb)) {
            if (with_rig && evaluate(&sp, &cand, 1, first, vb, sb, ev, &vc) != 0)
                break;
            acc = ev->complete && better(vc, ev->score, vb, sb);
        }
        if (progress)
            progress(user, it, &cand, ev, acc);
        if (acc) {
            *best = cand;
            *best_ev = *ev;
            vb = vc;
            sb = ev->score;
            cfg_to_x(&cand, xb);
            accepted++;
            if (it > n_screen)
                step = fmin(0.5, step * 1.5);
        } else if (it > n_screen) {
            step = fmax(0.02, step * 0.9);
        }
    }
    g_rand_free(rng);
    g_free(ev);
    return accepted;
}

/* ---- the config section ----------------------------------------------------- */

static void put3(GString *o, const char *key, const double *v)
{
    g_string_append_printf(o, "%s = %.6g; %.6g; %.6g\n", key, v[0], v[1], v[2]);
}

/* The value text of each [manoeuvre] key, in the file's order. */
#define NKEYS 13
static const char *const kKeys[NKEYS] = {
    "enabled",         "duration",  "standoff", "amp_position", "period_position", "amp_attitude", "period_attitude",
    "offset_attitude", "accel_max", "view_min", "view_max",     "view_angle",      "rate_fraction"};

static void key_line(const ctl_config_t *c, int k, GString *o)
{
    switch (k) {
    case 0: g_string_append_printf(o, "enabled = %s\n", c->man_enabled ? "true" : "false"); break;
    case 1: g_string_append_printf(o, "duration = %.6g\n", c->man_duration); break;
    case 2: g_string_append_printf(o, "standoff = %.6g\n", c->man_standoff); break;
    case 3: put3(o, "amp_position", c->man_amp_position); break;
    case 4: put3(o, "period_position", c->man_period_position); break;
    case 5: put3(o, "amp_attitude", c->man_amp_attitude); break;
    case 6: put3(o, "period_attitude", c->man_period_attitude); break;
    case 7: put3(o, "offset_attitude", c->man_offset_attitude); break;
    case 8: g_string_append_printf(o, "accel_max = %.6g\n", c->man_accel_max); break;
    case 9: g_string_append_printf(o, "view_min = %.6g\n", c->man_view_min); break;
    case 10: g_string_append_printf(o, "view_max = %.6g\n", c->man_view_max); break;
    case 11: g_string_append_printf(o, "view_angle = %.6g\n", c->man_view_angle / DEG); break;
    default: g_string_append_printf(o, "rate_fraction = %.6g\n", c->man_rate_fraction); break;
    }
}

void ctl_design_format_section(const ctl_config_t *cfg, GString *out)
{
    g_string_append(out, "[manoeuvre]\n");
    for (int k = 0; k < NKEYS; k++)
        key_line(cfg, k, out);
}

char *ctl_design_apply_text(const char *text, const ctl_config_t *cfg)
{
    ctl_config_t c = *cfg;
    c.man_enabled = 1;
    gchar **lines = g_strsplit(text, "\n", -1);
    GString *o = g_string_new(NULL);
    int in_man = 0, seen[NKEYS] = {0};
    for (int i = 0; lines[i]; i++) {
        const char *l = lines[i], *p = l;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '[') {
            in_man = g_str_has_prefix(p, "[manoeuvre]");
        } else if (in_man && *p != '#') {
            for (int k = 0; k < NKEYS; k++) {
                size_t n = strlen(kKeys[k]);
                if (strncmp(p, kKeys[k], n) != 0) /* first: a shorter line ends before p + n */
                    continue;
                const char *q = p + n;
                while (*q == ' ' || *q == '\t')
                    q++;
                if (*q == '=') {
                    key_line(&c, k, o);
                    seen[k] = 1;
                    goto next;
                }
            }
        }
        g_string_append(o, l);
        if (lines[i + 1])
            g_string_append_c(o, '\n');
        continue;
    next:
        if (!lines[i + 1]) /* the key line was the text's last: no newline after it */
            g_string_truncate(o, o->len - 1);
    }
    g_strfreev(lines);
    for (int k = 0; k < NKEYS; k++)
        if (!seen[k]) {
            g_string_free(o, TRUE);
            return NULL;
        }
    return g_string_free(o, FALSE);
}
