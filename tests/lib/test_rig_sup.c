/* The rig supervisor tests' streams and oracle (tests/test_rig_sup.h). */
#include "tests/test_rig_sup.h"

const char *sup_kind_name(int k)
{
    static const char *const n[] = {"smooth",  "nan",  "jump",   "outside", "unreach",
                                    "collide", "fast", "random", "reset",   "limit"};
    return k >= 0 && k < SUP_NKIND ? n[k] : "?";
}

void sup_load_default(rig_config_t *cfg)
{
    const char *r = getenv("HIL_ROOT");
    r = r && *r ? r : ".";
    char *ri = g_build_filename(r, "config/rig/rig.ini", NULL), *ro = g_build_filename(r, "config/rig/kr16.ini", NULL);
    char *fr = g_build_filename(r, "config/frames.ini", NULL);
    char *sc = g_build_filename(r, "config/scenario/paper.ini", NULL);
    GError *err = NULL;
    int rc = rig_config_load(ri, ro, fr, sc, cfg, &err);
    if (rc != 0) {
        fprintf(stderr, "%s\n", err->message);
        abort();
    }
    g_free(ri);
    g_free(ro);
    g_free(fr);
    g_free(sc);
}

int sup_place(const rig_config_t *cfg, hil_xform_t T_LG, hil_xform_t T_LE, double q[2][RIG_NJ])
{
    hil_xform_t T_bF[2];
    rig_flange_targets(cfg, T_LE, T_LG, T_bF);
    for (int r = 0; r < 2; r++)
        if (rig_ik_nearest(&cfg->robot[r], T_bF[r], cfg->home[r], q[r]) != RIG_OK ||
            !rig_within_limits(&cfg->robot[r], q[r], 0.2))
            return 0;
    return 1;
}

/* Lower bound of the distance between segments a0-a1 and b0-b1 from n
 * samples on each: the sampled minimum less half of both spacings. */
static double sup_sampled_dist(hil_vec3_t a0, hil_vec3_t a1, hil_vec3_t b0, hil_vec3_t b1, int n)
{
    double best = INFINITY;
    for (int i = 0; i < n; i++) {
        hil_vec3_t p = hil_v3_add(a0, hil_v3_scale(hil_v3_sub(a1, a0), (double)i / (n - 1)));
        for (int k = 0; k < n; k++) {
            hil_vec3_t q = hil_v3_add(b0, hil_v3_scale(hil_v3_sub(b1, b0), (double)k / (n - 1)));
            best = fmin(best, hil_v3_norm(hil_v3_sub(p, q)));
        }
    }
    double h = 0.5 * (hil_v3_norm(hil_v3_sub(a1, a0)) + hil_v3_norm(hil_v3_sub(b1, b0))) / (n - 1);
    return best - h;
}

static sup_pts_t sup_points(const rig_config_t *cfg, const double q[2][RIG_NJ])
{
    sup_pts_t p;
    hil_xform_t FA = hil_xform_mul(cfg->T_Lb[0], rig_fk(&cfg->robot[0], q[0]));
    hil_xform_t FB = hil_xform_mul(cfg->T_Lb[1], rig_fk(&cfg->robot[1], q[1]));
    p.fa = FA.p;
    p.fb = FB.p;
    p.e = hil_xform_apply(FA, cfg->T_FE.p);
    hil_xform_t G = hil_xform_mul(FB, cfg->T_FG);
    p.g = G.p;
    p.R_LG = G.R;
    return p;
}

/* Violations of command q after q_prev (moving at qd_prev); why gets the
 * first one's name (may be NULL). *clear_out (may be NULL) the oracle's
 * clearance outside the corridor (inf inside). */
static int sup_oracle_c(const rig_config_t *cfg, const double q_prev[2][RIG_NJ], const double qd_prev[2][RIG_NJ],
                        const double q[2][RIG_NJ], const char **why, double *clear_out)
{
    const double dt = cfg->servo.cycle, tol = 1e-9;
    const rig_sup_config_t *sc = &cfg->sup;
    int bad = 0;
#define SUP_BAD(name)                                                                                                  \
    do {                                                                                                               \
        if (!bad && why)                                                                                               \
            *why = name;                                                                                               \
        bad++;                                                                                                         \
    } while (0)
    for (int r = 0; r < 2; r++)
        for (int j = 0; j < RIG_NJ; j++) {
            const rig_robot_t *rb = &cfg->robot[r];
            double v = (q[r][j] - q_prev[r][j]) / dt;
            if (!isfinite(q[r][j]))
                SUP_BAD("nonfinite");
            else if (q[r][j] < rb->q_min[j] || q[r][j] > rb->q_max[j])
                SUP_BAD("joint limit");
            else if (fabs(v) > rb->qd_max[j] + tol)
                SUP_BAD("joint rate");
            else if (fabs(v - qd_prev[r][j]) > rb->qdd_max[j] * dt * (1.0 + 1e-6) + tol)
                SUP_BAD("joint acceleration");
        }
    if (clear_out)
        *clear_out = INFINITY;
    if (bad)
        return bad;
    sup_pts_t p = sup_points(cfg, q), pp = sup_points(cfg, q_prev);
    const hil_vec3_t pts[4] = {p.fa, p.fb, p.e, p.g};
    for (int i = 0; i < 4; i++)
        if (pts[i].x < sc->box_min.x || pts[i].y < sc->box_min.y || pts[i].z < sc->box_min.z ||
            pts[i].x > sc->box_max.x || pts[i].y > sc->box_max.y || pts[i].z > sc->box_max.z)
            SUP_BAD("cell box");
    if (hil_v3_norm(hil_v3_sub(p.fa, pp.fa)) / dt > sc->flange_speed_max * 1.02 ||
        hil_v3_norm(hil_v3_sub(p.fb, pp.fb)) / dt > sc->flange_speed_max * 1.02)
        SUP_BAD("flange speed");
    /* corridor: E within corridor_radius of G's +x axis, axially in [-depth, length] */
    hil_vec3_t d = hil_m3_tmul_v(p.R_LG, hil_v3_sub(p.e, p.g)); /* E in G */
    int in_corr = d.x >= -sc->corridor_depth && d.x <= sc->corridor_length && hypot(d.y, d.z) <= sc->corridor_radius;
    if (!in_corr) {
        double lb = sup_sampled_dist(p.fa, p.e, p.fb, p.g, 9);
        if (lb - sc->tool_radius - sc->mockup_radius < sc->clearance_min)
            lb = sup_sampled_dist(p.fa, p.e, p.fb, p.g, 80);
        double c = lb - sc->tool_radius - sc->mockup_radius;
        if (clear_out)
            *clear_out = c;
        if (c < sc->clearance_min)
            SUP_BAD("clearance");
    }
#undef SUP_BAD
    return bad;
}

int sup_oracle(const rig_config_t *cfg, double q_prev[2][RIG_NJ], double qd_prev[2][RIG_NJ], double q[2][RIG_NJ],
               const char **why)
{
    return sup_oracle_c(cfg, (const double(*)[RIG_NJ])q_prev, (const double(*)[RIG_NJ])qd_prev,
                        (const double(*)[RIG_NJ])q, why, NULL);
}

static double urand(double lo, double hi) { return lo + (rnd() + 1.0) * 0.5 * (hi - lo); }

static hil_vec3_t rand_dir(void)
{
    hil_vec3_t v;
    do
        v = hil_v3(rnd(), rnd(), rnd());
    while (hil_v3_norm(v) < 0.1 || hil_v3_norm(v) > 1.0);
    return hil_v3_normalize(v);
}

static hil_xform_t small_xform(double pos, double ang)
{
    return hil_xform(hil_quat_to_mat3(hil_quat_from_axis_angle(rand_dir(), ang * rnd())),
                     hil_v3(pos * rnd(), pos * rnd(), pos * rnd()));
}

void sup_run_streams(const rig_config_t *cfg0, long nstreams, int ncyc, uint64_t seed, sup_stats_t *st)
{
    memset(st, 0, sizeof *st);
    st->worst_clearance = INFINITY;
    rng_seed(seed);
    const double dt = cfg0->servo.cycle;
    for (long n = 0; n < nstreams; n++) {
        rig_config_t cfg = *cfg0;
        int kind = (int)(n % SUP_NKIND);
        hil_xform_t G0, E0, GE;
        double q0[2][RIG_NJ];
        int tries = 0;
        do {
            G0 = hil_xform_mul(cfg.T_LG0, small_xform(0.08, 0.08));
            if (kind == SUP_COLLIDE) /* beside the mockup, off the corridor, clear of it */
                GE = hil_xform(hil_m3_identity(), hil_v3(urand(-0.2, -0.05), urand(0.28, 0.34), 0.0));
            else
                GE = hil_xform_mul(hil_xform(hil_m3_identity(), hil_v3(urand(0.12, 0.6), 0.04 * rnd(), 0.04 * rnd())),
                                   small_xform(0.0, 0.15));
            E0 = hil_xform_mul(G0, GE);
            tries++;
        } while (!sup_place(&cfg, G0, E0, q0) && tries < 100);
        if (tries >= 100) {
            st->unplaced++;
            continue;
        }
        if (kind == SUP_OUTSIDE) {
            /* a cell just around the start (clear of the margin), left at 0.2-0.45 m/s */
            sup_pts_t p = sup_points(&cfg, (const double(*)[RIG_NJ])q0);
            hil_vec3_t lo = p.fa, hi = p.fa;
            const hil_vec3_t ps[3] = {p.fb, p.e, p.g};
            for (int i = 0; i < 3; i++) {
                lo = hil_v3(fmin(lo.x, ps[i].x), fmin(lo.y, ps[i].y), fmin(lo.z, ps[i].z));
                hi = hil_v3(fmax(hi.x, ps[i].x), fmax(hi.y, ps[i].y), fmax(hi.z, ps[i].z));
            }
            double m = cfg.sup.margin_m + 0.03;
            cfg.sup.box_min = hil_v3(lo.x - m, lo.y - m, lo.z - m);
            cfg.sup.box_max = hil_v3(hi.x + m, hi.y + m, hi.z + m);
        }
        if (kind == SUP_LIMIT) {
            /* A's wrist roll limits drawn in close to where it starts */
            cfg.robot[0].q_min[5] = q0[0][5] - cfg.sup.limit_margin - urand(0.02, 0.06);
            cfg.robot[0].q_max[5] = q0[0][5] + cfg.sup.limit_margin + urand(0.02, 0.06);
        }
        st->streams[kind]++;
        rig_sup_t s;
        rig_sup_init(&s, (const double(*)[RIG_NJ])q0);
        s.state = RIG_SUP_TRACKING;
        double qp[2][RIG_NJ], qdp[2][RIG_NJ] = {{0}};
        memcpy(qp, q0, sizeof qp);
        hil_vec3_t vE = hil_v3_scale(rand_dir(), urand(0.0, 0.03)), vG = hil_v3_scale(rand_dir(), urand(0.0, 0.005));
        hil_vec3_t wE = hil_v3_scale(rand_dir(), urand(0.0, 0.05));
        if (kind == SUP_LIMIT) /* about the tool axis x_E, with no other motion */
            wE = hil_v3_scale(hil_m3_col(E0.R, 0), urand(0.3, 1.0) * (rnd() > 0 ? 1 : -1)), vE = vG = hil_v3_zero();
        if (kind == SUP_FAST)
            vE = hil_v3_scale(rand_dir(), urand(0.6, 3.0));
        if (kind == SUP_OUTSIDE) {
            vG = hil_v3_scale(rand_dir(), urand(0.2, 0.45));
            vE = vG;
        }
        hil_vec3_t collide_dir = hil_v3_normalize(hil_v3(0.0, -1.0, 0.3 * rnd()));
        double collide_speed = urand(0.3, 0.45);
        int k0 = 5 + (int)(urand(0.0, 1.0) * (kind == SUP_RESET ? ncyc / 8 : ncyc / 2));
        int faulted = 0, reset_done = 0;
        hil_xform_t jump = small_xform(0.0, 0.0);
        int jump_G = rnd() > 0;
        if (kind == SUP_JUMP)
            jump = rnd() > 0 ? hil_xform(hil_m3_identity(), hil_v3_scale(rand_dir(), urand(0.003, 0.3)))
                             : hil_xform(hil_quat_to_mat3(hil_quat_from_axis_angle(rand_dir(), urand(0.02, 0.5))),
                                         hil_v3_zero());
        for (int k = 1; k <= ncyc; k++) {
            /* every motion starts from rest: its speed ramps up over 0.15 s */
            const double tr = 0.15, tk = k * dt;
            double t = tk < tr ? 0.5 * tk * tk / tr : tk - 0.5 * tr;
            hil_xform_t G = hil_xform(G0.R, hil_v3_axpy(G0.p, t, vG));
            hil_xform_t E = hil_xform(hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(wE, t))), E0.R),
                                      hil_v3_axpy(E0.p, t, vE));
            if (kind == SUP_OUTSIDE)
                E = hil_xform(E0.R, hil_v3_axpy(E0.p, t, vE));
            if (kind == SUP_COLLIDE)
                E = hil_xform(E0.R, hil_v3_axpy(E0.p, t * collide_speed, hil_m3_mul_v(G0.R, collide_dir)));
            if (kind == SUP_NAN && k == k0) {
                double *f = rnd() > 0 ? &E.p.x : &G.R.m[0][0];
                f[(int)urand(0.0, 2.99)] = rnd() > 0 ? NAN : INFINITY;
            }
            if (kind == SUP_RESET && k == k0)
                E.p.y = NAN;
            if (kind == SUP_JUMP && k >= k0) {
                if (jump_G)
                    G = hil_xform_mul(G, jump);
                else
                    E = hil_xform_mul(E, jump);
            }
            if (kind == SUP_UNREACH && k >= k0)
                E.p = hil_v3_add(E.p, hil_v3(-3.0, 0.0, 1.0));
            if (kind == SUP_RANDOM && k >= k0)
                E = hil_xform_mul(G, small_xform(1.0, M_PI));
            if (kind == SUP_RESET && s.state == RIG_SUP_SAFE && !reset_done && rig_sup_reset(&s) == 0)
                reset_done = 1;
            double q[2][RIG_NJ];
            int code = rig_sup_step(&s, &cfg, 1, E, G, q);
            st->targets++;
            if (code != RIG_FAULT_NONE) {
                if (!faulted)
                    st->kind_code[kind][code & 15]++;
                faulted = 1;
                st->by_code[code & 15]++;
            }
            const char *why = NULL;
            double clear;
            int bad = sup_oracle_c(&cfg, (const double(*)[RIG_NJ])qp, (const double(*)[RIG_NJ])qdp,
                                   (const double(*)[RIG_NJ])q, &why, &clear);
            st->worst_clearance = fmin(st->worst_clearance, clear);
            if (bad) {
                if (st->unsafe < 10)
                    fprintf(stderr, "unsafe command: stream %ld (%s) cycle %d: %s (state %d)\n", n, sup_kind_name(kind),
                            k, why, s.state);
                st->unsafe++;
            }
            for (int r = 0; r < 2; r++)
                for (int j = 0; j < RIG_NJ; j++)
                    qdp[r][j] = (q[r][j] - qp[r][j]) / dt;
            memcpy(qp, q, sizeof qp);
        }
        st->faulted[kind] += faulted;
        if (kind == SUP_RESET && reset_done && s.state == RIG_SUP_TRACKING)
            st->realigned++;
        st->forwarded += s.n_forwarded;
    }
}

void sup_print_stats(const char *tag, const sup_stats_t *st)
{
    printf("%s targets %ld forwarded %ld unsafe %ld unplaced %ld realigned %ld worst_clearance_m %.4f\n", tag,
           st->targets, st->forwarded, st->unsafe, st->unplaced, st->realigned, st->worst_clearance);
    for (int k = 0; k < SUP_NKIND; k++) {
        printf("%s kind %-8s streams %6ld faulted %6ld first:", tag, sup_kind_name(k), st->streams[k], st->faulted[k]);
        for (int c = 1; c <= RIG_FAULT_INPUT; c++)
            if (st->kind_code[k][c])
                printf(" %s %ld", rig_fault_name(c), st->kind_code[k][c]);
        printf("\n");
    }
    for (int c = 1; c <= RIG_FAULT_INPUT; c++)
        printf("%s fault %-13s %ld\n", tag, rig_fault_name(c), st->by_code[c]);
}
