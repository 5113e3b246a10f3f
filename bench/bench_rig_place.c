/* The search behind config/rig/rig.ini's placement (docs/RIG.md,
 * "Placement"): a small family of placements, each scored over the
 * envelope of tests/rig_place.h (seeded draws), the shipped scenarios'
 * start poses and the identification manoeuvre's D(t):
 *
 *   gamma  azimuth of x_G from the direction to A, deg;
 *   beta   elevation of the approach axis x_G above the horizontal (the tool
 *          then points down at G by beta), deg;
 *   psi    roll of G about x_G, deg;
 *   alpha  bend of the tool on A's flange (the tool's axis alpha off z_F,
 *          about y_F; the tip 0.35 m out along it), deg;
 *   X, Z   G's distance from A's base axis and its height, m;
 *   DB     robot B's base DB m behind G horizontally, facing G, m;
 *   and robot A's IK branch at the capture pose (any within the limits).
 * A grid (see main) and BENCH_PLACE_RANDOM seeded draws (wide ranges; with
 * BENCH_PLACE_LOCAL near the previous placement, BENCH_PLACE_REFINE around
 * gamma 10..35, psi -35..0, alpha -25..0 deg), or one placement
 * BENCH_PLACE_FIXED=gamma,beta,psi,alpha,X,Z,DB (prints its numbers).
 *
 * Feasible: every pose reachable on the capture branch without crossing
 * q5 = 0, inside the cell and clear; robot B holds G with |q5| and its
 * joint margins >= 15 deg (it stands still in hold mode); along D(t) |q5|
 * and the joint margins >= BENCH_PLACE_MAN_Q5, _MAN_LIM deg (12, 8; not
 * checked with BENCH_PLACE_NOMAN); at the starts |q5| >= BENCH_PLACE_START_Q5
 * (0). Score: the smallest of robot A's |q5| and joint-limit margin over
 * the envelope and the starts (BENCH_PLACE_SCORE_STARTS: the starts' |q5|).
 * The envelope: BENCH_PLACE_D_MAX, _ATT_DEG, _LAT_PER_M override
 * tests/rig_place.h's. Prints the shipped placement's numbers, the best
 * BENCH_PLACE_TOP (10) and the best one's rig.ini values. BENCH_PLACE_N
 * sets the draws per placement (300). Run from the repository root. */
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rig/rig.h"
#include "tests/rig_place.h"
#include "tests/rig_place_scn.h"

#define DEG (M_PI / 180.0)
#define NMAN 241

static const char *const SCN[] = {"paper", "offnominal", "heavy_drift", "light_crosswise", "turned_carrier"};
#define NSCN 5

typedef struct cand {
    double gamma, beta, psi, alpha, X, Z, DB;
    int branch;
    double score;
    place_eval_t env, extra;
    double q_cap[RIG_NJ], qB[RIG_NJ];
    double start_q5;
} cand_t;

static hil_mat3_t rot_y(double t) { return hil_quat_to_mat3(hil_quat_from_axis_angle(hil_v3(0, 1, 0), t)); }
static hil_mat3_t rot_x(double t) { return hil_quat_to_mat3(hil_quat_from_axis_angle(hil_v3(1, 0, 0), t)); }
static hil_mat3_t rot_z(double t) { return hil_quat_to_mat3(hil_quat_from_axis_angle(hil_v3(0, 0, 1), t)); }

/* The placement's transforms into cfg (robot B's base, tool mount, scene). */
static void place(rig_config_t *cfg, double gamma, double beta, double psi, double alpha, double X, double Z, double DB)
{
    /* G: x_G = Rz(gamma) (-cos beta, 0, sin beta) (towards A turned by
     * gamma about the vertical, tilted up by beta), rolled by psi */
    hil_mat3_t R_LG = hil_m3_mul(hil_m3_mul(rot_z(M_PI + gamma), rot_y(-beta)), rot_x(psi));
    cfg->T_LG0 = hil_xform(R_LG, hil_v3(X, 0.0, Z));
    /* tool: the shipped one is R_FE = Ry(90 deg) (x_E = -z_F); bent by alpha about y_F */
    hil_mat3_t R_FE = hil_m3_mul(rot_y(alpha), rot_y(M_PI / 2));
    hil_vec3_t tool_dir = hil_m3_mul_v(R_FE, hil_v3(-1, 0, 0));
    cfg->T_FE = hil_xform(R_FE, hil_v3_scale(tool_dir, 0.35));
    /* robot B: DB m behind G horizontally (against x_G), facing G */
    double az = M_PI + gamma;
    hil_vec3_t h = hil_v3(cos(az), sin(az), 0.0);
    cfg->T_Lb[1] = hil_xform(rot_z(az), hil_v3(X - DB * h.x, -DB * h.y, 0.0));
}

static void eval_extra(const rig_config_t *cfg, place_eval_t *ev, const hil_xform_t *poses, int n)
{
    for (int k = 0; k < n; k++)
        place_eval_pose(cfg, ev, poses[k], NULL);
}

static int ok(const place_eval_t *e)
{
    return e->unreachable == 0 && e->flipped == 0 && e->box_out == 0 && e->clear_out == 0;
}

static double score_of(const place_eval_t *env, const place_eval_t *man)
{
    if (!ok(env) || (!getenv("BENCH_PLACE_NOMAN") && !ok(man)) || !env->B_ok || env->B_q5 < 15 * DEG ||
        env->B_limit < 15 * DEG)
        return -1.0;
    /* the manoeuvre's tilts (up to 52 deg about each axis) exceed the envelope */
    /* the manoeuvre (tilts up to 52 deg about each axis, beyond the
     * envelope): at least as much room as the previous placement left it */
    double mq = getenv("BENCH_PLACE_MAN_Q5") ? atof(getenv("BENCH_PLACE_MAN_Q5")) : 12.0;
    double ml = getenv("BENCH_PLACE_MAN_LIM") ? atof(getenv("BENCH_PLACE_MAN_LIM")) : 8.0;
    if (!getenv("BENCH_PLACE_NOMAN") && (man->q5_min < mq * DEG || man->limit_min < ml * DEG))
        return -1.0;
    return fmin(env->q5_min, env->limit_min);
}

static int cmp_cand(const void *a, const void *b)
{
    double sa = ((const cand_t *)a)->score, sb = ((const cand_t *)b)->score;
    return sa < sb ? 1 : sa > sb ? -1 : 0;
}

static void print_eval(const char *what, const place_eval_t *e)
{
    printf("bench_rig_place %s n %d unreach %d flipped %d box_out %d clear_out %d q5_min %.1f deg limit_min %.1f deg "
           "(joint %d) sigma_min %.3f B_q5 %.1f B_limit %.1f deg\n",
           what, e->n, e->unreachable, e->flipped, e->box_out, e->clear_out, e->q5_min / DEG, e->limit_min / DEG,
           e->limit_joint + 1, e->sigma_min, e->B_q5 / DEG, e->B_limit / DEG);
}

int main(void)
{
    GError *err = NULL;
    rig_config_t base;
    if (rig_config_load("config/rig/rig.ini", "config/rig/kr16.ini", "config/frames.ini", "config/scenario/paper.ini",
                        &base, &err) != 0) {
        fprintf(stderr, "%s\n", err->message);
        return 1;
    }
    hil_xform_t extra[NSCN + NMAN];
    for (int s = 0; s < NSCN; s++) {
        char *p = g_strdup_printf("config/scenario/%s.ini", SCN[s]);
        if (place_scenario_T_GE("config/robot/table1.ini", p, &extra[s], &err) != 0) {
            fprintf(stderr, "%s\n", err->message);
            return 1;
        }
        hil_vec3_t rv = hil_quat_log(hil_mat3_to_quat(extra[s].R));
        printf("bench_rig_place start %s p_GE %.3f %.3f %.3f m rot %.1f deg (%.1f %.1f %.1f)\n", SCN[s], extra[s].p.x,
               extra[s].p.y, extra[s].p.z, hil_v3_norm(rv) / DEG, rv.x / DEG, rv.y / DEG, rv.z / DEG);
        g_free(p);
    }
    if (place_manoeuvre_poses("config/robot/table1.ini", "config/controller_ident.ini", NMAN, extra + NSCN, &err) !=
        0) {
        fprintf(stderr, "%s\n", err->message);
        return 1;
    }
    double mx = 0, lat = 0, dmin = 1e9, dmax = 0;
    for (int k = 0; k < NMAN; k++) {
        hil_xform_t D = extra[NSCN + k];
        mx = fmax(mx, hil_v3_norm(hil_quat_log(hil_mat3_to_quat(D.R))));
        lat = fmax(lat, hypot(D.p.y, D.p.z));
        dmin = fmin(dmin, D.p.x);
        dmax = fmax(dmax, D.p.x);
    }
    printf("bench_rig_place manoeuvre x_G %.3f..%.3f m lateral <= %.3f m rotation <= %.1f deg\n", dmin, dmax, lat,
           mx / DEG);
    const char *ns = getenv("BENCH_PLACE_N"), *nt = getenv("BENCH_PLACE_TOP");
    int N = ns ? atoi(ns) : 300, TOP = nt ? atoi(nt) : 10;
    place_env_t env = PLACE_ENV;
    if (getenv("BENCH_PLACE_ATT_DEG"))
        env.att_max = atof(getenv("BENCH_PLACE_ATT_DEG")) * DEG;
    if (getenv("BENCH_PLACE_D_MAX"))
        env.d_max = atof(getenv("BENCH_PLACE_D_MAX"));
    if (getenv("BENCH_PLACE_LAT_PER_M"))
        env.lat_per_m = atof(getenv("BENCH_PLACE_LAT_PER_M"));
    {
        place_eval_t e, x;
        place_eval_env(&base, &env, N, 1, &e);
        x = e;
        x.n = x.unreachable = x.flipped = x.box_out = x.clear_out = 0;
        x.q5_min = x.limit_min = x.sigma_min = INFINITY;
        eval_extra(&base, &x, extra, NSCN);
        print_eval("shipped envelope", &e);
        print_eval("shipped starts", &x);
        place_eval_init(&base, &x);
        eval_extra(&base, &x, extra + NSCN, NMAN);
        print_eval("shipped manoeuvre", &x);
    }
    static const double gammas[] = {-30, 0, 30}, betas[] = {-15, 0, 15, 30}, psis[] = {0, 90, 180, 270},
                        alphas[] = {-60, -45, -30, -15, 0, 15, 30, 45, 60}, Xs[] = {1.4, 1.6, 1.8},
                        Zs[] = {0.9, 1.1, 1.3}, DBs[] = {1.3};
    size_t ncap = 8 * G_N_ELEMENTS(gammas) * G_N_ELEMENTS(betas) * G_N_ELEMENTS(psis) * G_N_ELEMENTS(alphas) *
                  G_N_ELEMENTS(Xs) * G_N_ELEMENTS(Zs) * G_N_ELEMENTS(DBs);
    cand_t *c = g_new0(cand_t, ncap);
    size_t nc = 0;
    long rej[5] = {0};
    /* the grid, then (BENCH_PLACE_RANDOM draws) seeded random placements over the same ranges */
    const char *nr = getenv("BENCH_PLACE_RANDOM");
    long nrand = nr ? atol(nr) : 0;
    size_t ngrid = ncap / 8;
    double fixed[7];
    int have_fixed =
        getenv("BENCH_PLACE_FIXED") && sscanf(getenv("BENCH_PLACE_FIXED"), "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &fixed[0],
                                              &fixed[1], &fixed[2], &fixed[3], &fixed[4], &fixed[5], &fixed[6]) == 7;
    if (have_fixed) /* one placement: gamma,beta,psi,alpha,X,Z,DB */
        ngrid = 0, nrand = 1;
    c = g_renew(cand_t, c, 8 * (ngrid + (size_t)nrand));
    uint64_t rs = 12345;
    for (size_t it = 0; it < ngrid + (size_t)nrand; it++) {
        double pg, pb, pp, pa, px, pz, pd;
        if (it < ngrid) {
            size_t r = it;
            pd = DBs[r % G_N_ELEMENTS(DBs)], r /= G_N_ELEMENTS(DBs);
            pz = Zs[r % G_N_ELEMENTS(Zs)], r /= G_N_ELEMENTS(Zs);
            px = Xs[r % G_N_ELEMENTS(Xs)], r /= G_N_ELEMENTS(Xs);
            pa = alphas[r % G_N_ELEMENTS(alphas)], r /= G_N_ELEMENTS(alphas);
            pp = psis[r % G_N_ELEMENTS(psis)], r /= G_N_ELEMENTS(psis);
            pb = betas[r % G_N_ELEMENTS(betas)], r /= G_N_ELEMENTS(betas);
            pg = gammas[r % G_N_ELEMENTS(gammas)];
        } else if (have_fixed) {
            pg = fixed[0], pb = fixed[1], pp = fixed[2], pa = fixed[3], px = fixed[4], pz = fixed[5], pd = fixed[6];
        } else {
            uint64_t keep = rng_state;
            rng_seed(rs);
            double u[7];
            for (int i = 0; i < 7; i++)
                u[i] = 0.5 * (rnd() + 1.0);
            rs = rng_state;
            rng_state = keep;
            if (getenv("BENCH_PLACE_REFINE")) /* around the best region of the wide search */
                pg = 10 + 25 * u[0], pb = -5 + 15 * u[1], pp = -35 + 35 * u[2], pa = -25 + 25 * u[3],
                px = 1.45 + 0.25 * u[4], pz = 1.0 + 0.25 * u[5], pd = 1.2 + 0.2 * u[6];
            else if (getenv("BENCH_PLACE_LOCAL")) /* near the previous placement */
                pg = -20 + 40 * u[0], pb = -15 + 30 * u[1], pp = -30 + 60 * u[2], pa = -20 + 40 * u[3],
                px = 1.45 + 0.3 * u[4], pz = 0.95 + 0.3 * u[5], pd = 1.2 + 0.3 * u[6];
            else
                pg = -45 + 90 * u[0], pb = -20 + 60 * u[1], pp = 360 * u[2], pa = -75 + 150 * u[3],
                px = 1.3 + 0.6 * u[4], pz = 0.9 + 0.5 * u[5], pd = 1.2 + 0.4 * u[6];
        }
        rig_config_t cfg = base;
        place(&cfg, pg * DEG, pb * DEG, pp * DEG, pa * DEG, px, pz, pd);
        hil_xform_t T_bF[2];
        rig_flange_targets(&cfg, cfg.T_LG0, cfg.T_LG0, T_bF);
        double sol[RIG_NSOL][RIG_NJ], qB[RIG_NJ];
        if (rig_ik_nearest(&cfg.robot[1], T_bF[1], cfg.home[1], qB) != RIG_OK)
            continue;
        int ns_ = rig_ik_all(&cfg.robot[0], T_bF[0], cfg.home[0], sol);
        for (int b = 0; b < ns_; b++) {
            if (!rig_within_limits(&cfg.robot[0], sol[b], 10 * DEG) || fabs(sol[b][4]) < 20 * DEG)
                continue;
            memcpy(cfg.home[0], sol[b], sizeof sol[b]);
            memcpy(cfg.home[1], qB, sizeof qB);
            cand_t *k = &c[nc];
            /* the manoeuvre first (cheap rejection), then the envelope and the starts */
            place_eval_init(&cfg, &k->extra);
            for (int m = 0; m < NMAN; m += 4)
                place_eval_pose(&cfg, &k->extra, extra[NSCN + m], NULL);
            if (getenv("BENCH_PLACE_DEBUG") && pg == 0 && pb == 0 && pp == 0 && px == 1.6 && pz == 1.1)
                printf("debug alpha %.0f b %d: ", pa, b), print_eval("man", &k->extra);
            if (!getenv("BENCH_PLACE_NOMAN") && !ok(&k->extra)) {
                rej[0] += k->extra.unreachable > 0, rej[1] += k->extra.flipped > 0;
                rej[2] += k->extra.box_out > 0, rej[3] += k->extra.clear_out > 0;
                continue;
            }
            /* the starts alone: |q5| there sets how much the wrist amplifies
             * the first command steps (BENCH_PLACE_START_Q5 deg, default 0) */
            place_eval_t st;
            place_eval_init(&cfg, &st);
            eval_extra(&cfg, &st, extra, NSCN);
            double sq = getenv("BENCH_PLACE_START_Q5") ? atof(getenv("BENCH_PLACE_START_Q5")) : 0.0;
            if (st.q5_min < sq * DEG) {
                rej[4]++;
                continue;
            }
            place_eval_env(&cfg, &env, N, 1, &k->env);
            eval_extra(&cfg, &k->env, extra, NSCN);
            k->score = score_of(&k->env, &k->extra);
            if (have_fixed) {
                printf("bench_rig_place fixed branch %d q_cap %.2f %.2f %.2f %.2f %.2f %.2f\n", b, sol[b][0], sol[b][1],
                       sol[b][2], sol[b][3], sol[b][4], sol[b][5]);
                print_eval("fixed envelope+starts", &k->env);
                print_eval("fixed manoeuvre", &k->extra);
            }
            if (k->score < 0) {
                rej[4]++;
                continue;
            }
            k->start_q5 = st.q5_min;
            if (getenv("BENCH_PLACE_SCORE_STARTS")) /* the starts' |q5|, the envelope only as a constraint */
                k->score = k->env.q5_min >= 5 * DEG && k->env.limit_min >= 5 * DEG ? st.q5_min : -1.0;
            if (k->score < 0)
                continue;
            k->gamma = pg, k->beta = pb, k->psi = pp, k->alpha = pa, k->X = px, k->Z = pz, k->DB = pd, k->branch = b;
            memcpy(k->q_cap, sol[b], sizeof sol[b]);
            memcpy(k->qB, qB, sizeof qB);
            nc++;
        }
    }
    qsort(c, nc, sizeof *c, cmp_cand);
    printf("bench_rig_place feasible %zu (manoeuvre: unreachable %ld flipped %ld box %ld clearance %ld; envelope, "
           "starts or robot B %ld)\n",
           nc, rej[0], rej[1], rej[2], rej[3], rej[4]);
    for (size_t k = 0; k < nc && (int)k < TOP; k++) {
        cand_t *p = &c[k];
        printf("bench_rig_place top %zu score %.1f deg gamma %.1f beta %.1f psi %.1f alpha %.1f X %.3f Z %.3f "
               "DB %.3f | env q5 %.1f lim %.1f (j%d) sig %.3f starts q5 %.1f | man q5 %.1f lim %.1f (j%d) "
               "unr %d flip %d box %d | B q5 %.1f lim %.1f | q_cap %.2f %.2f %.2f %.2f %.2f %.2f\n",
               k, p->score / DEG, p->gamma, p->beta, p->psi, p->alpha, p->X, p->Z, p->DB, p->env.q5_min / DEG,
               p->env.limit_min / DEG, p->env.limit_joint + 1, p->env.sigma_min, p->start_q5 / DEG,
               p->extra.q5_min / DEG, p->extra.limit_min / DEG, p->extra.limit_joint + 1, p->extra.unreachable,
               p->extra.flipped, p->extra.box_out, p->env.B_q5 / DEG, p->env.B_limit / DEG, p->q_cap[0], p->q_cap[1],
               p->q_cap[2], p->q_cap[3], p->q_cap[4], p->q_cap[5]);
    }
    if (nc) {
        rig_config_t cfg = base;
        place(&cfg, c[0].gamma * DEG, c[0].beta * DEG, c[0].psi * DEG, c[0].alpha * DEG, c[0].X, c[0].Z, c[0].DB);
        hil_quat_t qFE = hil_mat3_to_quat(cfg.T_FE.R), qLG = hil_mat3_to_quat(cfg.T_LG0.R),
                   qLb = hil_mat3_to_quat(cfg.T_Lb[1].R);
        printf("bench_rig_place best p_FE %.17g; %.17g; %.17g q_FE %.17g; %.17g; %.17g; %.17g\n", cfg.T_FE.p.x,
               cfg.T_FE.p.y, cfg.T_FE.p.z, qFE.w, qFE.x, qFE.y, qFE.z);
        printf("bench_rig_place best p_LG0 %.17g; %.17g; %.17g q_LG0 %.17g; %.17g; %.17g; %.17g\n", cfg.T_LG0.p.x,
               cfg.T_LG0.p.y, cfg.T_LG0.p.z, qLG.w, qLG.x, qLG.y, qLG.z);
        printf("bench_rig_place best home_a %.2f; %.2f; %.2f; %.2f; %.2f; %.2f "
               "home_b %.2f; %.2f; %.2f; %.2f; %.2f; %.2f\n",
               c[0].q_cap[0], c[0].q_cap[1], c[0].q_cap[2], c[0].q_cap[3], c[0].q_cap[4], c[0].q_cap[5], c[0].qB[0],
               c[0].qB[1], c[0].qB[2], c[0].qB[3], c[0].qB[4], c[0].qB[5]);
        printf("bench_rig_place best B p_Lb %.17g; %.17g; %.17g q_Lb %.17g; %.17g; %.17g; %.17g\n", cfg.T_Lb[1].p.x,
               cfg.T_Lb[1].p.y, cfg.T_Lb[1].p.z, qLb.w, qLb.x, qLb.y, qLb.z);
    }
    g_free(c);
    return 0;
}
