/* Forward and closed-form inverse kinematics of a 6-axis arm with an
 * ortho-parallel shoulder and a spherical wrist (docs/RIG.md, "Robot").
 *
 * FK:  p_w = Rz(q1) [ (a1, 0, c1) + Ry(q2) (0, 0, c2) + Ry(q2 + q3) (a2, 0, c3) ]
 *      R   = Rz(q1) Ry(q2 + q3) Rz(q4) Ry(q5) Rz(q6),   p_F = p_w + c4 R z
 * IK:  wrist centre p_w = p_F - c4 R z; q1 from its azimuth (front or back),
 *      q3 from the distance shoulder-wrist (law of cosines, two elbows),
 *      q2 from the planar angles, then Z-Y-Z Euler angles of the wrist
 *      (two flips). */
#include <float.h>
#include <math.h>
#include <string.h>

#include "rig/rig.h"

static hil_mat3_t rot_z(double t)
{
    double c = cos(t), s = sin(t);
    hil_mat3_t R = {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
    return R;
}

static hil_mat3_t rot_y(double t)
{
    double c = cos(t), s = sin(t);
    hil_mat3_t R = {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
    return R;
}

/* Ry(t) (x, 0, z) as the planar pair */
static void rot_y_xz(double t, double x, double z, double *ox, double *oz)
{
    *ox = cos(t) * x + sin(t) * z;
    *oz = -sin(t) * x + cos(t) * z;
}

void rig_fk_points(const rig_robot_t *r, const double q[RIG_NJ], hil_vec3_t pts[RIG_NPTS])
{
    hil_mat3_t R1 = rot_z(q[0]);
    double ex, ez, fx, fz;
    rot_y_xz(q[1], 0.0, r->c2, &ex, &ez);
    rot_y_xz(q[1] + q[2], r->a2, r->c3, &fx, &fz);
    pts[0] = hil_v3_zero();
    pts[1] = hil_m3_mul_v(R1, hil_v3(r->a1, 0.0, r->c1));
    pts[2] = hil_m3_mul_v(R1, hil_v3(r->a1 + ex, 0.0, r->c1 + ez));
    pts[3] = hil_m3_mul_v(R1, hil_v3(r->a1 + ex + fx, 0.0, r->c1 + ez + fz));
    hil_mat3_t R =
        hil_m3_mul(hil_m3_mul(R1, rot_y(q[1] + q[2])), hil_m3_mul(hil_m3_mul(rot_z(q[3]), rot_y(q[4])), rot_z(q[5])));
    pts[4] = hil_v3_axpy(pts[3], r->c4, hil_m3_col(R, 2));
}

hil_xform_t rig_fk(const rig_robot_t *r, const double q[RIG_NJ])
{
    hil_vec3_t pts[RIG_NPTS];
    rig_fk_points(r, q, pts);
    hil_mat3_t R = hil_m3_mul(hil_m3_mul(rot_z(q[0]), rot_y(q[1] + q[2])),
                              hil_m3_mul(hil_m3_mul(rot_z(q[3]), rot_y(q[4])), rot_z(q[5])));
    return hil_xform(R, pts[4]);
}

/* a moved by whole turns to lie nearest ref */
static double nearest_turn(double a, double ref) { return a + 2.0 * M_PI * round((ref - a) / (2.0 * M_PI)); }

int rig_ik_all(const rig_robot_t *r, hil_xform_t T, const double q_ref[RIG_NJ], double sol[RIG_NSOL][RIG_NJ])
{
    hil_vec3_t zF = hil_m3_col(T.R, 2);
    hil_vec3_t w = hil_v3_axpy(T.p, -r->c4, zF);
    double rho = hypot(w.x, w.y);
    double k = hypot(r->a2, r->c3);
    double psi = atan2(r->a2, r->c3);
    int n = 0;
    for (int front = 0; front < 2; front++) {
        /* On axis 1 the azimuth is free: keep q1 of the reference. */
        double q1 = rho < 1e-12 ? q_ref[0] : atan2(w.y, w.x);
        double radial = rho < 1e-12 ? 0.0 : rho;
        if (front == 1) {
            q1 += M_PI;
            radial = -radial;
        }
        double ux = radial - r->a1, uz = w.z - r->c1;
        double d2 = ux * ux + uz * uz;
        double s = (d2 - r->c2 * r->c2 - k * k) / (2.0 * r->c2 * k);
        if (s > 1.0 + 1e-12 || s < -1.0 - 1e-12)
            continue;
        s = s > 1.0 ? 1.0 : (s < -1.0 ? -1.0 : s);
        for (int elbow = 0; elbow < 2; elbow++) {
            double q3 = (elbow == 0 ? acos(s) : -acos(s)) - psi;
            double vx, vz;
            rot_y_xz(q3, r->a2, r->c3, &vx, &vz);
            vz += r->c2;
            double q2 = atan2(ux, uz) - atan2(vx, vz);
            /* wrist: M = (Rz(q1) Ry(q2 + q3))^T R = Rz(q4) Ry(q5) Rz(q6) */
            hil_mat3_t M = hil_m3_mul(hil_m3_transpose(hil_m3_mul(rot_z(q1), rot_y(q2 + q3))), T.R);
            double s5 = hypot(M.m[0][2], M.m[1][2]);
            for (int flip = 0; flip < 2; flip++) {
                double q4, q5, q6;
                if (s5 < 1e-10) {
                    /* q5 = 0 (or pi): only q4 + q6 (q4 - q6) is fixed; keep q4. */
                    q4 = q_ref[3];
                    if (M.m[2][2] > 0.0) {
                        q5 = 0.0;
                        q6 = atan2(M.m[1][0], M.m[0][0]) - q4;
                    } else {
                        q5 = M_PI;
                        q6 = q4 - atan2(-M.m[1][0], -M.m[0][0]);
                    }
                    if (flip == 1)
                        break; /* one solution family only */
                } else {
                    double sg = flip == 0 ? 1.0 : -1.0;
                    q5 = atan2(sg * s5, M.m[2][2]);
                    q4 = atan2(sg * M.m[1][2], sg * M.m[0][2]);
                    q6 = atan2(sg * M.m[2][1], -sg * M.m[2][0]);
                }
                double *o = sol[n++];
                o[0] = q1;
                o[1] = q2;
                o[2] = q3;
                o[3] = q4;
                o[4] = q5;
                o[5] = q6;
                for (int j = 0; j < RIG_NJ; j++)
                    o[j] = nearest_turn(o[j], q_ref[j]);
            }
        }
    }
    return n;
}

int rig_within_limits(const rig_robot_t *r, const double q[RIG_NJ], double margin)
{
    for (int j = 0; j < RIG_NJ; j++)
        if (!(q[j] >= r->q_min[j] + margin && q[j] <= r->q_max[j] - margin))
            return 0;
    return 1;
}

/* Move each angle by whole turns towards the range when that fits it
 * (joints of more than one turn keep the solution nearest q_ref). */
static void into_range(const rig_robot_t *r, double q[RIG_NJ])
{
    for (int j = 0; j < RIG_NJ; j++) {
        while (q[j] > r->q_max[j] && q[j] - 2.0 * M_PI >= r->q_min[j])
            q[j] -= 2.0 * M_PI;
        while (q[j] < r->q_min[j] && q[j] + 2.0 * M_PI <= r->q_max[j])
            q[j] += 2.0 * M_PI;
    }
}

int rig_ik_nearest(const rig_robot_t *r, hil_xform_t T, const double q_ref[RIG_NJ], double q_out[RIG_NJ])
{
    double sol[RIG_NSOL][RIG_NJ];
    int n = rig_ik_all(r, T, q_ref, sol);
    if (n == 0)
        return RIG_EUNREACHABLE;
    int best = -1;
    double best_d = DBL_MAX;
    for (int i = 0; i < n; i++) {
        into_range(r, sol[i]);
        if (!rig_within_limits(r, sol[i], 0.0))
            continue;
        double d = 0.0;
        for (int j = 0; j < RIG_NJ; j++)
            d += (sol[i][j] - q_ref[j]) * (sol[i][j] - q_ref[j]);
        if (d < best_d) {
            best_d = d;
            best = i;
        }
    }
    if (best < 0)
        return RIG_ELIMITS;
    memcpy(q_out, sol[best], sizeof(double) * RIG_NJ);
    return RIG_OK;
}
