/* Pairing camera, joint and gyro streams into estimator samples (estimator.h, est_asm_*). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "estimator/estimator.h"

#define ASM_HIST 256   /* joint (40 Hz) and gyro (100 Hz) messages kept: 2.56-6.4 s */
#define ASM_PENDING 16 /* camera measurements waiting for their bracketing messages */

typedef struct asm_joint {
    double t, theta[HIL_NJ], theta_dot[HIL_NJ];
} asm_joint_t;

typedef struct asm_gyro {
    double t;
    hil_quat_t q_IB;
    hil_vec3_t omega_B;
} asm_gyro_t;

typedef struct asm_cam {
    double t;
    hil_vec3_t p_CM;
    hil_quat_t q_CM;
    int overflow; /* dropped from a full queue: becomes an invalid sample */
} asm_cam_t;

struct est_asm {
    hil_robot_t robot;
    est_frames_t frames;
    double gap_max;
    asm_joint_t joint[ASM_HIST];
    int nj, hj; /* count, index of the oldest */
    asm_gyro_t gyro[ASM_HIST];
    int ng, hg;
    asm_cam_t cam[ASM_PENDING];
    int nc;
    /* invalid samples owed for dropped camera measurements: at most one, at
     * the latest drop (the gap is the same however many went; one owed per
     * drop made a flood a backlog that the controller's 8 samples per cycle
     * drained for minutes, starving the estimators: issue 20 item 3) */
    int n_overflow;
    double t_overflow;
};

int est_asm_config_load(hil_config_t *cfg, double *stream_gap_max_s, GError **err)
{
    return hil_config_get_double_in(cfg, "samples", "stream_gap_max_s", 1e-6, 10.0, stream_gap_max_s, err);
}

est_asm_t *est_asm_create(const hil_robot_t *robot, const est_frames_t *frames, double stream_gap_max_s)
{
    if (!robot || !frames || !(stream_gap_max_s > 0.0))
        return NULL;
    est_asm_t *a = calloc(1, sizeof *a);
    if (!a)
        return NULL;
    a->robot = *robot;
    a->frames = *frames;
    a->gap_max = stream_gap_max_s;
    return a;
}

void est_asm_destroy(est_asm_t *a) { free(a); }

static const asm_joint_t *joint_at(const est_asm_t *a, int i) { return &a->joint[(a->hj + i) % ASM_HIST]; }
static const asm_gyro_t *gyro_at(const est_asm_t *a, int i) { return &a->gyro[(a->hg + i) % ASM_HIST]; }

void est_asm_joint(est_asm_t *a, double t, const double *theta, const double *theta_dot)
{
    if (!isfinite(t) || (a->nj > 0 && !(t > joint_at(a, a->nj - 1)->t)))
        return;
    asm_joint_t j = {.t = t};
    for (int i = 0; i < a->robot.n; i++) {
        j.theta[i] = theta[i];
        j.theta_dot[i] = theta_dot[i];
    }
    if (a->nj == ASM_HIST) {
        a->hj = (a->hj + 1) % ASM_HIST;
        a->nj--;
    }
    a->joint[(a->hj + a->nj) % ASM_HIST] = j;
    a->nj++;
}

void est_asm_gyro(est_asm_t *a, double t, hil_quat_t q_IB, hil_vec3_t omega_B)
{
    if (!isfinite(t) || (a->ng > 0 && !(t > gyro_at(a, a->ng - 1)->t)))
        return;
    asm_gyro_t g = {.t = t, .q_IB = q_IB, .omega_B = omega_B};
    if (a->ng == ASM_HIST) {
        a->hg = (a->hg + 1) % ASM_HIST;
        a->ng--;
    }
    a->gyro[(a->hg + a->ng) % ASM_HIST] = g;
    a->ng++;
}

void est_asm_camera(est_asm_t *a, double t, hil_vec3_t p_CM, hil_quat_t q_CM)
{
    if (!isfinite(t) || (a->nc > 0 && !(t > a->cam[a->nc - 1].t)))
        return;
    if (a->nc == ASM_PENDING) { /* the oldest never found its partners */
        memmove(a->cam, a->cam + 1, (ASM_PENDING - 1) * sizeof a->cam[0]);
        a->nc--;
        a->n_overflow = 1;
        a->t_overflow = a->cam[0].t;
    }
    a->cam[a->nc++] = (asm_cam_t){.t = t, .p_CM = p_CM, .q_CM = q_CM};
}

/* Bracketing pair of a stream at t: 1 ready (i0, w: value = (1-w) x[i0] + w x[i0+1]),
 * 0 not yet (no message at or after t), -1 never (outside the history or a gap). */
static int bracket(int n, double (*time_of)(const est_asm_t *, int), const est_asm_t *a, double t, double gap_max,
                   int *i0, double *w)
{
    if (n == 0 || time_of(a, n - 1) < t)
        return 0;
    if (time_of(a, 0) > t)
        return -1;
    for (int i = 0; i < n; i++) {
        double ti = time_of(a, i);
        if (ti == t) {
            *i0 = i;
            *w = 0.0;
            return 1;
        }
        if (ti > t) {
            double tp = time_of(a, i - 1);
            if (ti - tp > gap_max)
                return -1;
            *i0 = i - 1;
            *w = (t - tp) / (ti - tp);
            return 1;
        }
    }
    return -1;
}

static double jt(const est_asm_t *a, int i) { return joint_at(a, i)->t; }
static double gt(const est_asm_t *a, int i) { return gyro_at(a, i)->t; }

int est_asm_next(est_asm_t *a, est_sample_t *out)
{
    if (!a || !out)
        return 0;
    if (a->n_overflow > 0) {
        memset(out, 0, sizeof *out);
        out->t = a->t_overflow;
        out->q_IB = hil_quat(1, 0, 0, 0);
        out->valid = 0;
        a->n_overflow--;
        return 1;
    }
    if (a->nc == 0)
        return 0;
    const asm_cam_t *c = &a->cam[0];
    int j0 = 0, g0 = 0;
    double wj = 0.0, wg = 0.0;
    int rj = bracket(a->nj, jt, a, c->t, a->gap_max, &j0, &wj);
    int rg = bracket(a->ng, gt, a, c->t, a->gap_max, &g0, &wg);
    if (rj == 0 || rg == 0) {
        if (rj >= 0 && rg >= 0)
            return 0; /* wait for the partners */
    }
    int ok = rj == 1 && rg == 1;
    memset(out, 0, sizeof *out);
    out->t = c->t;
    out->q_IB = hil_quat(1, 0, 0, 0);
    if (ok) {
        double theta[HIL_NJ], theta_dot[HIL_NJ];
        const asm_joint_t *A = joint_at(a, j0), *B = wj > 0.0 ? joint_at(a, j0 + 1) : A;
        for (int i = 0; i < a->robot.n; i++) {
            theta[i] = (1.0 - wj) * A->theta[i] + wj * B->theta[i];
            theta_dot[i] = (1.0 - wj) * A->theta_dot[i] + wj * B->theta_dot[i];
        }
        const asm_gyro_t *G = gyro_at(a, g0), *H = wg > 0.0 ? gyro_at(a, g0 + 1) : G;
        hil_quat_t q1 = H->q_IB;
        if (G->q_IB.w * q1.w + G->q_IB.x * q1.x + G->q_IB.y * q1.y + G->q_IB.z * q1.z < 0.0)
            q1 = hil_quat(-q1.w, -q1.x, -q1.y, -q1.z);
        hil_quat_t q = hil_quat((1.0 - wg) * G->q_IB.w + wg * q1.w, (1.0 - wg) * G->q_IB.x + wg * q1.x,
                                (1.0 - wg) * G->q_IB.y + wg * q1.y, (1.0 - wg) * G->q_IB.z + wg * q1.z);
        q = hil_quat_normalize(q);
        hil_vec3_t w = hil_v3_add(hil_v3_scale(G->omega_B, 1.0 - wg), hil_v3_scale(H->omega_B, wg));
        est_sample_from_measurements(&a->robot, &a->frames, c->t, theta, theta_dot, q, w, c->p_CM, c->q_CM, out);
    }
    memmove(a->cam, a->cam + 1, (size_t)(a->nc - 1) * sizeof a->cam[0]);
    a->nc--;
    return 1;
}
