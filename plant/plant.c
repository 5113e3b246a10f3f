/* The plant core on ODE 0.16 (see plant.h and docs/PLANT.md). */
#include "plant/plant.h"

#include <math.h>
#include <ode/ode.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_chol.h"
#include "common/hil_config.h"
#include "common/hil_scenario.h"

#define NB (HIL_NJ + 1) /* robot bodies: carrier + links */

struct plant {
    hil_robot_t robot;
    dWorldID world;
    dBodyID body[NB]; /* 0 carrier, i link i */
    dJointID hinge[HIL_NJ];
    dBodyID target;
    double M; /* kg, robot total mass (Eq. 4) */
    int64_t t_us;
    int64_t dt_us;
    double tau[HIL_NJ];      /* torques in force */
    double tau_last[HIL_NJ]; /* torques of the last step taken */
    double theta[HIL_NJ];    /* unwrapped joint angles after the last step */
    plant_safety_t safety;
    int64_t torque_timeout_us;         /* 0: brakes off */
    int64_t t_torque_us;               /* plant time of the last plant_set_torques() */
    int braking;                       /* the last step was braked */
    hil_scn_mass_change_t mass_change; /* plant_set_mass_change() */
    double m0_start;                   /* kg, the carrier's mass when it was set */
    hil_mat3_t I0_start;               /* its inertia then */
};

GQuark plant_error_quark(void) { return g_quark_from_static_string("plant-error-quark"); }

int plant_global_init(void)
{
    if (!dInitODE2(0))
        return PLANT_EODE;
    if (!dAllocateODEDataForThread(dAllocateFlagBasicData)) {
        dCloseODE();
        return PLANT_EODE;
    }
    return PLANT_OK;
}

void plant_global_close(void) { dCloseODE(); }

/* ---- small conversions between ODE and hil_math ---------------------------- */

static hil_vec3_t v3_ode(const dReal *v) { return hil_v3(v[0], v[1], v[2]); }

static hil_mat3_t m3_ode(const dReal *R)
{
    /* ODE's dMatrix3 is 3 rows of 4 */
    hil_mat3_t M = {{{R[0], R[1], R[2]}, {R[4], R[5], R[6]}, {R[8], R[9], R[10]}}};
    return M;
}

static void body_set_pose(dBodyID b, hil_vec3_t r, hil_quat_t q)
{
    dQuaternion dq = {q.w, q.x, q.y, q.z};
    dBodySetPosition(b, r.x, r.y, r.z);
    dBodySetQuaternion(b, dq);
}

/* ---- forward kinematics of the robot model (frames as in hil_robot.h) ------- */

typedef struct pose_chain {
    hil_mat3_t R[NB];     /* R_I_i */
    hil_vec3_t r[NB];     /* centroid of link i in I (r[0] = r0) */
    hil_vec3_t joint[NB]; /* joint i in I (joint[0] unused) */
    hil_vec3_t omega[NB]; /* rad/s, in I */
    hil_vec3_t v[NB];     /* m/s, centroid velocity in I (carrier at rest) */
} pose_chain_t;

static void chain_compute(const hil_robot_t *rb, hil_vec3_t r0, hil_mat3_t R_IB, const double *theta,
                          hil_vec3_t omega0_I, const double *theta_dot, pose_chain_t *c)
{
    c->R[0] = R_IB;
    c->r[0] = r0;
    c->omega[0] = omega0_I;
    c->v[0] = hil_v3_zero();
    c->joint[0] = r0;
    for (int i = 1; i <= rb->n; i++) {
        hil_vec3_t b_prev = hil_m3_mul_v(c->R[i - 1], rb->b[i - 1]);
        c->joint[i] = hil_v3_add(c->r[i - 1], b_prev);
        hil_vec3_t v_joint = hil_v3_add(c->v[i - 1], hil_v3_cross(c->omega[i - 1], b_prev));
        hil_mat3_t Rk = hil_quat_to_mat3(hil_quat_from_axis_angle(rb->k[i], theta[i - 1]));
        c->R[i] = hil_m3_mul(c->R[i - 1], Rk);
        hil_vec3_t k_I = hil_m3_mul_v(c->R[i], rb->k[i]);
        c->omega[i] = hil_v3_axpy(c->omega[i - 1], theta_dot[i - 1], k_I); /* Eq. 14 */
        hil_vec3_t a_I = hil_m3_mul_v(c->R[i], rb->a[i]);
        c->r[i] = hil_v3_add(c->joint[i], a_I);
        c->v[i] = hil_v3_add(v_joint, hil_v3_cross(c->omega[i], a_I));
    }
}

/* ---- validation ----------------------------------------------------------------- */

static int mat_finite(hil_mat3_t A)
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            if (!isfinite(A.m[r][c]))
                return 0;
    return 1;
}

/* Principal minors of a symmetric 3x3 all >= -tol (positive semidefinite). */
static int sym_psd(hil_mat3_t A, double tol)
{
    for (int i = 0; i < 3; i++)
        if (A.m[i][i] < -tol)
            return 0;
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (A.m[i][i] * A.m[j][j] - A.m[i][j] * A.m[j][i] < -tol * tol)
                return 0;
    return hil_m3_det(A) >= -tol * tol * tol;
}

/* A rigid body's inertia about its centroid: symmetric, positive definite,
 * and its principal moments obey the triangle inequality, i.e. the second
 * moment S = tr(I)/2 E - I (= integral of r r^T dm) is positive
 * semidefinite. dMassCheck() does not test the last one. */
static int inertia_physical(hil_mat3_t I)
{
    double tr = I.m[0][0] + I.m[1][1] + I.m[2][2];
    if (!(tr > 0.0) || fabs(I.m[0][1] - I.m[1][0]) > 1e-12 * tr || fabs(I.m[0][2] - I.m[2][0]) > 1e-12 * tr ||
        fabs(I.m[1][2] - I.m[2][1]) > 1e-12 * tr)
        return 0;
    hil_mat3_t S = hil_m3_sub(hil_m3_scale(hil_m3_identity(), 0.5 * tr), I);
    return sym_psd(I, 0.0) && hil_m3_det(I) > 0.0 && sym_psd(S, 1e-12 * tr);
}

static int set_mass(dBodyID b, double m, hil_mat3_t I)
{
    dMass dm;
    if (!inertia_physical(I))
        return -1;
    /* ODE keeps the body origin at the centroid: cg = 0; I in the body frame. */
    dMassSetParameters(&dm, m, 0, 0, 0, I.m[0][0], I.m[1][1], I.m[2][2], I.m[0][1], I.m[0][2], I.m[1][2]);
    if (!dMassCheck(&dm))
        return -1;
    dBodySetMass(b, &dm);
    return 0;
}

static int check_inputs(const hil_robot_t *rb, const plant_init_t *in, double dt, GError **err)
{
    if (rb->n != HIL_NJ) {
        g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: robot has %d joints, expected %d", rb->n, HIL_NJ);
        return -1;
    }
    if (!(dt >= 1e-6 && dt <= 0.1) || fabs(dt * 1e6 - round(dt * 1e6)) > 1e-6) {
        g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: dt %g s is not a whole number of us in [1e-6, 0.1]", dt);
        return -1;
    }
    for (int i = 0; i <= HIL_NJ; i++) {
        if (!(rb->m[i] > 0.0) || !isfinite(rb->m[i]) || !mat_finite(rb->I[i]) || !hil_v3_isfinite(rb->a[i]) ||
            !hil_v3_isfinite(rb->b[i])) {
            g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: link %d has a non-positive mass or non-finite data", i);
            return -1;
        }
        if (i > 0 && fabs(hil_v3_norm(rb->k[i]) - 1.0) > 1e-9) {
            g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: joint axis k_%d is not a unit vector", i);
            return -1;
        }
    }
    for (int i = 0; i < HIL_NJ; i++) {
        if (!isfinite(in->theta[i]) || !isfinite(in->theta_dot[i])) {
            g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: initial theta/theta_dot of joint %d not finite", i + 1);
            return -1;
        }
        if (rb->theta_min[i] < rb->theta_max[i] &&
            (in->theta[i] < rb->theta_min[i] || in->theta[i] > rb->theta_max[i])) {
            g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: initial theta_%d = %g rad outside [%g, %g]", i + 1,
                        in->theta[i], rb->theta_min[i], rb->theta_max[i]);
            return -1;
        }
    }
    double qn = hil_quat_norm(in->q_IB), qtn = hil_quat_norm(in->q_IT);
    if (!hil_v3_isfinite(in->r0_I) || !hil_v3_isfinite(in->omega0_B) || !(qn > 0.5 && qn < 2.0) || !isfinite(qn)) {
        g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: initial carrier pose/rate not finite or q_IB not unit");
        return -1;
    }
    if (!(in->m_t > 0.0) || !isfinite(in->m_t) || !mat_finite(in->I_t_T) || !hil_v3_isfinite(in->rt_I) ||
        !hil_v3_isfinite(in->vt_I) || !hil_v3_isfinite(in->omegat_I) || !(qtn > 0.5 && qtn < 2.0) || !isfinite(qtn)) {
        g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: target mass/inertia/pose/velocity invalid");
        return -1;
    }
    return 0;
}

/* ---- create / destroy ------------------------------------------------------------ */

plant_t *plant_create(const hil_robot_t *robot, const plant_init_t *init, double dt, GError **err)
{
    if (check_inputs(robot, init, dt, err) != 0)
        return NULL;

    plant_t *p = calloc(1, sizeof(*p));
    if (!p) {
        g_set_error(err, PLANT_ERROR, PLANT_EINVAL, "plant: out of memory");
        return NULL;
    }
    p->robot = *robot;
    p->dt_us = (int64_t)llround(dt * 1e6);
    p->M = 0.0;
    for (int i = 0; i <= HIL_NJ; i++)
        p->M += robot->m[i];

    p->world = dWorldCreate();
    dWorldSetGravity(p->world, 0, 0, 0);
    dWorldSetAutoDisableFlag(p->world, 0);
    /* Hinges only, no contact: the constraints are exactly solvable, so no
     * softening (CFM 0). The joints drift apart by O(dt^2 omega v) a step
     * (semi-implicit Euler); ERP removes that share of it each step, and the
     * remaining error scales as 1/ERP: 0.8 gives 1.5e-10 m on r0 (Eq. 5)
     * over the 120 s test maneuver, against 6e-10 m at ODE's default 0.2. */
    dWorldSetCFM(p->world, 0.0);
    dWorldSetERP(p->world, 0.8);

    hil_quat_t q_IB = hil_quat_normalize(init->q_IB);
    hil_mat3_t R_IB = hil_quat_to_mat3(q_IB);

    /* 1. Bodies at theta = 0 and hinges attached there, so that ODE's hinge
     *    angle (relative to the attach-time orientation) is the model's theta. */
    double zero[HIL_NJ] = {0};
    pose_chain_t c0;
    chain_compute(robot, init->r0_I, R_IB, zero, hil_v3_zero(), zero, &c0);
    for (int i = 0; i < NB; i++) {
        p->body[i] = dBodyCreate(p->world);
        if (set_mass(p->body[i], robot->m[i], robot->I[i]) != 0) {
            g_set_error(err, PLANT_ERROR, PLANT_EODE,
                        "plant: inertia of link %d is not a rigid body's (symmetric, positive, triangle inequality)",
                        i);
            plant_destroy(p);
            return NULL;
        }
        dBodySetGyroscopicMode(p->body[i], 1);
        body_set_pose(p->body[i], c0.r[i], hil_mat3_to_quat(c0.R[i]));
    }
    for (int i = 1; i <= HIL_NJ; i++) {
        dJointID j = dJointCreateHinge(p->world, 0);
        /* body1 = link i, body2 = link i-1: ODE's angle and rate are then
         * those of link i relative to link i-1 about +k_i, and
         * dJointAddHingeTorque puts +tau on link i, -tau on link i-1. */
        dJointAttach(j, p->body[i], p->body[i - 1]);
        dJointSetHingeAnchor(j, c0.joint[i].x, c0.joint[i].y, c0.joint[i].z);
        hil_vec3_t k_I = hil_m3_mul_v(c0.R[i - 1], robot->k[i]);
        dJointSetHingeAxis(j, k_I.x, k_I.y, k_I.z);
        p->hinge[i - 1] = j;
    }

    /* 2. The initial pose and velocities; linear momentum zeroed. */
    pose_chain_t c;
    hil_vec3_t omega0_I = hil_m3_mul_v(R_IB, init->omega0_B);
    chain_compute(robot, init->r0_I, R_IB, init->theta, omega0_I, init->theta_dot, &c);
    hil_vec3_t p_lin = hil_v3_zero();
    for (int i = 0; i < NB; i++)
        p_lin = hil_v3_axpy(p_lin, robot->m[i], c.v[i]);
    hil_vec3_t v_g = hil_v3_scale(p_lin, 1.0 / p->M);
    for (int i = 0; i < NB; i++) {
        hil_vec3_t r = i == 0 ? init->r0_I : c.r[i];
        body_set_pose(p->body[i], r, hil_mat3_to_quat(c.R[i]));
        hil_vec3_t v = hil_v3_sub(c.v[i], v_g);
        dBodySetLinearVel(p->body[i], v.x, v.y, v.z);
        dBodySetAngularVel(p->body[i], c.omega[i].x, c.omega[i].y, c.omega[i].z);
    }
    for (int i = 0; i < HIL_NJ; i++)
        p->theta[i] = init->theta[i];

    /* 3. The target satellite. */
    p->target = dBodyCreate(p->world);
    if (set_mass(p->target, init->m_t, init->I_t_T) != 0) {
        g_set_error(err, PLANT_ERROR, PLANT_EODE,
                    "plant: target inertia is not a rigid body's (symmetric, positive, triangle inequality)");
        plant_destroy(p);
        return NULL;
    }
    dBodySetGyroscopicMode(p->target, 1);
    body_set_pose(p->target, init->rt_I, hil_quat_normalize(init->q_IT));
    dBodySetLinearVel(p->target, init->vt_I.x, init->vt_I.y, init->vt_I.z);
    dBodySetAngularVel(p->target, init->omegat_I.x, init->omegat_I.y, init->omegat_I.z);
    return p;
}

void plant_destroy(plant_t *plant)
{
    if (!plant)
        return;
    if (plant->world)
        dWorldDestroy(plant->world); /* destroys its bodies and joints */
    free(plant);
}

/* ---- stepping ----------------------------------------------------------------- */

int plant_set_torques(plant_t *plant, const double tau[HIL_NJ])
{
    for (int i = 0; i < HIL_NJ; i++)
        if (!isfinite(tau[i]))
            return PLANT_EINVAL;
    memcpy(plant->tau, tau, sizeof(plant->tau));
    plant->t_torque_us = plant->t_us;
    return PLANT_OK;
}

int plant_set_safety(plant_t *plant, const plant_safety_t *safety)
{
    if (!isfinite(safety->torque_timeout) || safety->torque_timeout < 0.0 || safety->torque_timeout > 1e6)
        return PLANT_EINVAL;
    for (int i = 0; i < HIL_NJ; i++)
        if (!isfinite(safety->brake_torque[i]) || safety->brake_torque[i] < 0.0)
            return PLANT_EINVAL;
    plant->safety = *safety;
    plant->torque_timeout_us = (int64_t)llround(safety->torque_timeout * 1e6);
    return PLANT_OK;
}

int plant_braking(const plant_t *plant) { return plant->braking; }

/* The brakes as ODE hinge motors: target rate 0, torque up to fmax (0
 * switches the motor off). */
static void set_brakes(plant_t *p, int on)
{
    for (int i = 0; i < HIL_NJ; i++) {
        dJointSetHingeParam(p->hinge[i], dParamVel, 0.0);
        dJointSetHingeParam(p->hinge[i], dParamFMax, on ? p->safety.brake_torque[i] : 0.0);
    }
}

/* The hinge angle from ODE is in (-pi, pi]; keep theta continuous. */
static void update_theta(plant_t *p)
{
    for (int i = 0; i < HIL_NJ; i++) {
        double a = dJointGetHingeAngle(p->hinge[i]);
        double turns = round((p->theta[i] - a) / (2.0 * M_PI));
        p->theta[i] = a + turns * 2.0 * M_PI;
    }
}

/* The carrier's mass for the step from t_us (plant_set_mass_change()). */
static void apply_mass_change(plant_t *p)
{
    double m0 = hil_scn_m0_at(p->m0_start, &p->mass_change, (double)p->t_us * 1e-6);
    if (m0 == p->robot.m[0])
        return;
    hil_mat3_t I0 = hil_m3_scale(p->I0_start, m0 / p->m0_start);
    if (set_mass(p->body[0], m0, I0) != 0)
        return; /* checked by plant_set_mass_change(): cannot happen */
    p->M += m0 - p->robot.m[0];
    p->robot.m[0] = m0;
    p->robot.I[0] = I0;
}

int plant_set_mass_change(plant_t *plant, const hil_scn_mass_change_t *mc)
{
    if (!(plant->robot.m[0] + mc->dm0 >= 1.0) || !(mc->start >= 0.0) || !(mc->duration >= 0.0))
        return PLANT_EINVAL;
    plant->mass_change = *mc;
    plant->m0_start = plant->robot.m[0];
    plant->I0_start = plant->robot.I[0];
    return PLANT_OK;
}

double plant_carrier_mass(const plant_t *plant) { return plant->robot.m[0]; }

static void step_us(plant_t *p, int64_t h_us)
{
    if (p->mass_change.dm0 != 0.0)
        apply_mass_change(p);
    int brake = p->torque_timeout_us > 0 && p->t_us - p->t_torque_us > p->torque_timeout_us;
    if (brake != p->braking)
        set_brakes(p, brake);
    p->braking = brake;
    if (brake) {
        memset(p->tau_last, 0, sizeof(p->tau_last)); /* no motor torque; the brake's is a constraint force */
    } else {
        for (int i = 0; i < HIL_NJ; i++)
            dJointAddHingeTorque(p->hinge[i], p->tau[i]);
        memcpy(p->tau_last, p->tau, sizeof(p->tau));
    }
    dWorldStep(p->world, (dReal)h_us * 1e-6);
    p->t_us += h_us;
    update_theta(p);
}

void plant_step(plant_t *plant) { step_us(plant, plant->dt_us); }

int plant_advance_to(plant_t *plant, int64_t t_us)
{
    if (t_us < plant->t_us)
        return PLANT_EINVAL;
    while (t_us - plant->t_us >= plant->dt_us)
        step_us(plant, plant->dt_us);
    if (t_us > plant->t_us)
        step_us(plant, t_us - plant->t_us);
    return PLANT_OK;
}

int64_t plant_time_us(const plant_t *plant) { return plant->t_us; }
int64_t plant_dt_us(const plant_t *plant) { return plant->dt_us; }
const hil_robot_t *plant_robot(const plant_t *plant) { return &plant->robot; }

/* ---- state ------------------------------------------------------------------------ */

static void body_get(dBodyID b, plant_body_t *out)
{
    const dReal *q = dBodyGetQuaternion(b);
    out->r_I = v3_ode(dBodyGetPosition(b));
    out->q_I = hil_quat_normalize(hil_quat(q[0], q[1], q[2], q[3]));
    out->v_I = v3_ode(dBodyGetLinearVel(b));
    out->omega_I = v3_ode(dBodyGetAngularVel(b));
}

#define NU (6 + HIL_NJ) /* generalized velocity u = (v0, omega0, theta_dot) */

/* The truth velocities. ODE's dWorldStep is semi-implicit Euler: the
 * velocities it leaves satisfy the joint constraints at the positions of
 * the step's start, and at the new positions they are off by O(dt omega v)
 * (about 5e-6 m/s at the end-effector in the 120 s test maneuver). The
 * bodies' velocities reported are therefore those of the generalized
 * velocity u nearest to ODE's in the kinetic-energy metric,
 * u = H^-1 Jq^T M v_ODE with H = Jq^T M Jq, Jq the bodies' twists per unit
 * u at the current positions: kinematically exact, and it keeps the
 * generalized momentum Jq^T M v, whose base rows are the total linear
 * momentum and the angular momentum, unchanged. ODE's own velocities are
 * left alone (the next step starts from them). */
static void bodies_truth(const plant_t *p, plant_body_t b[NB], double u_out[NU])
{
    const hil_robot_t *rb = &p->robot;
    hil_mat3_t R[NB], Iw[NB];
    hil_vec3_t jp[NB], jk[NB]; /* anchor and axis of joint i in I, from the parent body */
    for (int i = 0; i < NB; i++) {
        body_get(p->body[i], &b[i]);
        R[i] = m3_ode(dBodyGetRotation(p->body[i]));
        Iw[i] = hil_m3_mul(hil_m3_mul(R[i], rb->I[i]), hil_m3_transpose(R[i]));
    }
    for (int i = 1; i < NB; i++) {
        jp[i] = hil_v3_add(b[i - 1].r_I, hil_m3_mul_v(R[i - 1], rb->b[i - 1]));
        jk[i] = hil_m3_mul_v(R[i - 1], rb->k[i]);
    }
    /* Jq: columns c of u; per body a linear (Jv) and angular (Jw) part */
    hil_vec3_t Jv[NB][NU], Jw[NB][NU];
    static const hil_vec3_t E3[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int j = 0; j < NB; j++) {
        hil_vec3_t d0 = hil_v3_sub(b[j].r_I, b[0].r_I);
        for (int c = 0; c < 3; c++) {
            Jv[j][c] = E3[c];
            Jw[j][c] = hil_v3_zero();
            Jv[j][3 + c] = hil_v3_cross(E3[c], d0);
            Jw[j][3 + c] = E3[c];
        }
        for (int i = 1; i < NB; i++) {
            int c = 5 + i;
            if (j >= i) {
                Jv[j][c] = hil_v3_cross(jk[i], hil_v3_sub(b[j].r_I, jp[i]));
                Jw[j][c] = jk[i];
            } else {
                Jv[j][c] = hil_v3_zero();
                Jw[j][c] = hil_v3_zero();
            }
        }
    }
    double H[NU * NU], g[NU];
    for (int c = 0; c < NU; c++) {
        g[c] = 0.0;
        for (int j = 0; j < NB; j++)
            g[c] += rb->m[j] * hil_v3_dot(Jv[j][c], b[j].v_I) + hil_v3_dot(Jw[j][c], hil_m3_mul_v(Iw[j], b[j].omega_I));
        for (int d = 0; d <= c; d++) {
            double h = 0.0;
            for (int j = 0; j < NB; j++)
                h += rb->m[j] * hil_v3_dot(Jv[j][c], Jv[j][d]) + hil_v3_dot(Jw[j][c], hil_m3_mul_v(Iw[j], Jw[j][d]));
            H[c * NU + d] = H[d * NU + c] = h;
        }
    }
    if (hil_chol_factor(NU, H) != 0) /* cannot happen for positive masses; keep ODE's velocities */
        return;
    hil_chol_solve(NU, H, g);
    for (int j = 0; j < NB; j++) {
        hil_vec3_t v = hil_v3_zero(), w = hil_v3_zero();
        for (int c = 0; c < NU; c++) {
            v = hil_v3_axpy(v, g[c], Jv[j][c]);
            w = hil_v3_axpy(w, g[c], Jw[j][c]);
        }
        b[j].v_I = v;
        b[j].omega_I = w;
    }
    if (u_out)
        memcpy(u_out, g, sizeof(g));
}

void plant_get_body(const plant_t *plant, int i, plant_body_t *body)
{
    plant_body_t b[NB];
    if (i < 0 || i >= NB) {
        memset(body, 0, sizeof(*body));
        return;
    }
    bodies_truth(plant, b, NULL);
    *body = b[i];
}

void plant_get_body_ode(const plant_t *plant, int i, plant_body_t *body)
{
    if (i < 0 || i >= NB) {
        memset(body, 0, sizeof(*body));
        return;
    }
    body_get(plant->body[i], body);
}

void plant_get_state(const plant_t *plant, plant_state_t *s)
{
    const hil_robot_t *rb = &plant->robot;
    plant_body_t b[NB];
    double u[NU] = {0};
    hil_mat3_t R[NB];
    memset(s, 0, sizeof(*s));
    s->t_us = plant->t_us;

    for (int i = 0; i < HIL_NJ; i++)
        u[6 + i] = dJointGetHingeAngleRate(plant->hinge[i]);
    bodies_truth(plant, b, u);
    for (int i = 0; i < NB; i++)
        R[i] = hil_quat_to_mat3(b[i].q_I);
    s->r0_I = b[0].r_I;
    s->q_IB = b[0].q_I;
    s->v0_I = b[0].v_I;
    s->omega0_I = b[0].omega_I;
    s->omega0_B = hil_m3_tmul_v(R[0], b[0].omega_I);

    for (int i = 0; i < HIL_NJ; i++) {
        s->theta[i] = plant->theta[i];
        s->theta_dot[i] = u[6 + i];
        s->tau[i] = plant->tau_last[i];
    }

    /* E at the end of b_6 (Eq. 1), rigidly on link 6 */
    hil_vec3_t b6_I = hil_m3_mul_v(R[HIL_NJ], rb->b[HIL_NJ]);
    s->pe_I = hil_v3_add(b[HIL_NJ].r_I, b6_I);
    s->q_IE = hil_quat_normalize(hil_quat_mul(b[HIL_NJ].q_I, rb->q_6E));
    s->ve_I = hil_v3_add(b[HIL_NJ].v_I, hil_v3_cross(b[HIL_NJ].omega_I, b6_I));
    s->omegae_I = b[HIL_NJ].omega_I;

    plant_body_t t;
    body_get(plant->target, &t);
    s->rt_I = t.r_I;
    s->q_IT = t.q_I;
    s->vt_I = t.v_I;
    s->omegat_I = t.omega_I;

    /* robot-system sums over the bodies (Eq. 2 for the centroid) */
    hil_vec3_t mr = hil_v3_zero();
    for (int i = 0; i < NB; i++)
        mr = hil_v3_axpy(mr, rb->m[i], b[i].r_I);
    s->com_I = hil_v3_scale(mr, 1.0 / plant->M);
    double ke = 0.0;
    for (int i = 0; i < NB; i++) {
        hil_vec3_t p_i = hil_v3_scale(b[i].v_I, rb->m[i]);
        hil_vec3_t h_i = hil_m3_mul_v(R[i], hil_m3_mul_v(rb->I[i], hil_m3_tmul_v(R[i], b[i].omega_I)));
        s->p_lin_I = hil_v3_add(s->p_lin_I, p_i);
        s->h_ang_I = hil_v3_add(s->h_ang_I, hil_v3_add(hil_v3_cross(hil_v3_sub(b[i].r_I, s->com_I), p_i), h_i));
        ke += 0.5 * (rb->m[i] * hil_v3_dot(b[i].v_I, b[i].v_I) + hil_v3_dot(b[i].omega_I, h_i));
    }
    s->kinetic_energy = ke;
}
