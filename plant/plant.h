/* The plant: free-floating dynamics of the space robot (carrier satellite +
 * 6-joint arm) and of the target satellite, on ODE 0.16 (docs/PLANT.md).
 *
 * A plain C core: no LCM, no clock, no globals. Time is the plant's own
 * simulated time in integer microseconds since plant_create(), so that
 * plant_advance_to() lands exactly on a requested time and a run is
 * bit-for-bit repeatable.
 *
 * Frames (docs/NOTATION.md, common/hil_robot.h): I inertial, B carrier body
 * at its centroid, link i at joint i (parallel to B at theta = 0,
 * R_I_i = R_I_(i-1) Rot(k_i, theta_i)), E at the end of b_6, T target body at
 * its centroid.
 *
 * Typical use:
 *
 *   plant_global_init();                       // once per process
 *   plant_t *p = plant_create(&robot_true, &init, 0.001, &err);
 *   plant_set_torques(p, tau);                 // held until changed
 *   plant_advance_to(p, 2000000);              // to t = 2 s
 *   plant_get_state(p, &s);
 *   plant_destroy(p);
 *   plant_global_close();                      // once, at exit
 */
#pragma once

#include <glib.h>
#include <stdint.h>

#include "common/hil_math.h"
#include "common/hil_robot.h"
#include "common/hil_scenario.h"
#include "common/hil_valid.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes (negative, as the project's convention). */
#define PLANT_OK 0
#define PLANT_EINVAL (-1) /* bad argument: non-finite, out of range, bad robot */
#define PLANT_EODE (-2)   /* ODE refused (initialisation, mass check) */

#define PLANT_ERROR (plant_error_quark())
GQuark plant_error_quark(void);

/* Initial state of the plant. The arm's initial joint rates and the
 * carrier's rate set the link velocities; the carrier's linear velocity is
 * then chosen so that the robot's total linear momentum is zero (the
 * system centroid stays where it starts, as the paper's Eq. 5 assumes). */
typedef struct plant_init {
    double theta[HIL_NJ];     /* rad, joint angles */
    double theta_dot[HIL_NJ]; /* rad/s, joint rates */
    hil_vec3_t r0_I;          /* m, carrier centroid position in I */
    hil_quat_t q_IB;          /* carrier attitude (normalised by plant_create) */
    hil_vec3_t omega0_B;      /* rad/s, carrier angular velocity in B */

    /* target satellite, a separate free body (no contact with the robot) */
    double m_t;          /* kg, target mass */
    hil_mat3_t I_t_T;    /* kg m^2, target inertia about its centroid, in T */
    hil_vec3_t rt_I;     /* m, target centroid position in I */
    hil_quat_t q_IT;     /* target attitude */
    hil_vec3_t vt_I;     /* m/s, target centroid velocity in I */
    hil_vec3_t omegat_I; /* rad/s, target angular velocity in I */
} plant_init_t;

/* Everything of lcmtypes/plant_truth_t.lcm, as plain C (same names).
 * Velocities are kinematically exact at the reported positions: ODE's
 * semi-implicit step leaves velocities that fit the joints at the step's
 * start, so the state carries their momentum-preserving projection onto
 * the joints at its end (docs/PLANT.md, "Truth velocities"). */
typedef struct plant_state {
    int64_t t_us; /* us, plant time since plant_create() */

    hil_vec3_t r0_I;     /* m, carrier centroid in I */
    hil_quat_t q_IB;     /* carrier attitude */
    hil_vec3_t v0_I;     /* m/s, carrier centroid velocity in I */
    hil_vec3_t omega0_I; /* rad/s, carrier angular velocity in I */
    hil_vec3_t omega0_B; /* rad/s, carrier angular velocity in B */

    double theta[HIL_NJ];     /* rad, joint angles (continuous, not wrapped) */
    double theta_dot[HIL_NJ]; /* rad/s, joint rates */
    double tau[HIL_NJ];       /* N m, joint torques applied during the last step */

    hil_vec3_t pe_I;     /* m, end-effector position in I (Eq. 1) */
    hil_quat_t q_IE;     /* end-effector attitude */
    hil_vec3_t ve_I;     /* m/s, end-effector linear velocity in I */
    hil_vec3_t omegae_I; /* rad/s, end-effector angular velocity in I */

    hil_vec3_t rt_I;     /* m, target centroid in I */
    hil_quat_t q_IT;     /* target attitude */
    hil_vec3_t vt_I;     /* m/s, target centroid velocity in I */
    hil_vec3_t omegat_I; /* rad/s, target angular velocity in I */

    /* robot system (carrier + arm, without the target), summed over ODE's bodies */
    hil_vec3_t com_I;      /* m, system centroid r_g (Eq. 2) */
    hil_vec3_t p_lin_I;    /* N s, total linear momentum */
    hil_vec3_t h_ang_I;    /* N m s, total angular momentum about com_I */
    double kinetic_energy; /* J */
} plant_state_t;

/* Pose and velocity of one body of the robot as ODE has it (link 0 is the
 * carrier): centroid position, attitude R_I_i, and velocities, all in I. */
typedef struct plant_body {
    hil_vec3_t r_I;
    hil_quat_t q_I;
    hil_vec3_t v_I;
    hil_vec3_t omega_I;
} plant_body_t;

typedef struct plant plant_t;

/* ODE's library initialisation (dInitODE2 + thread data) and its closing
 * (dCloseODE). Call plant_global_init() once per process before the first
 * plant_create() and plant_global_close() once after the last
 * plant_destroy(). Returns PLANT_OK or PLANT_EODE. */
int plant_global_init(void);
void plant_global_close(void);

/* Build the ODE world for robot (the true mass properties) from init, with
 * internal step dt (s; a whole number of microseconds, 1 us .. 0.1 s).
 * robot and init are copied. Returns NULL with *err set (PLANT_ERROR
 * domain, code PLANT_EINVAL or PLANT_EODE) on bad input. The caller must
 * call plant_destroy(). */
plant_t *plant_create(const hil_robot_t *robot, const plant_init_t *init, double dt, GError **err);
void plant_destroy(plant_t *plant);

/* The joint torques (N m, about k_i on link i, reaction on link i-1), held
 * from now until changed. PLANT_EINVAL (and no change) if any is non-finite. */
int plant_set_torques(plant_t *plant, const double tau[HIL_NJ]);

/* Joint brakes (a fail-safe holding brake in every joint). When no
 * torques have been set for longer than torque_timeout (plant time; the
 * joint simulator fell silent, or stopped commanding torque because it
 * lost its truth), the plant stops applying the last torques and brakes
 * every joint: a velocity constraint of zero relative rate whose torque is
 * limited to brake_torque (ODE's hinge motor, solved with the step), so
 * the arm comes to rest within the brake's torque and is then held. The
 * next plant_set_torques() releases the brakes. Off until configured. */
typedef struct plant_safety {
    double torque_timeout;       /* s, > 0; 0 disables the brakes */
    double brake_torque[HIL_NJ]; /* N m, >= 0, holding torque of each joint's brake */
} plant_safety_t;

/* Configure the brakes; PLANT_EINVAL (and no change) on a negative or
 * non-finite value. The timeout counts from the last plant_set_torques(),
 * or from plant_create() if there was none. */
int plant_set_safety(plant_t *plant, const plant_safety_t *safety);

/* 1 while the brakes hold (the last step was braked), else 0. */
int plant_braking(const plant_t *plant);

/* One internal step of dt (dWorldStep). */
void plant_step(plant_t *plant);

/* Step until the plant time is exactly t_us: whole steps of dt, then one
 * shorter step for any remainder. A time in the past is PLANT_EINVAL. */
int plant_advance_to(plant_t *plant, int64_t t_us);

/* Plant time, us since plant_create(), and the step, us. */
int64_t plant_time_us(const plant_t *plant);
int64_t plant_dt_us(const plant_t *plant);

void plant_get_state(const plant_t *plant, plant_state_t *state);

/* Body i (0 = carrier, 1..6 = links) with the truth velocities of
 * plant_get_state(). */
void plant_get_body(const plant_t *plant, int i, plant_body_t *body);

/* Body i with ODE's own velocities (before the projection), for diagnosis. */
void plant_get_body_ode(const plant_t *plant, int i, plant_body_t *body);

/* The robot the plant was built from (its true mass properties). */
const hil_robot_t *plant_robot(const plant_t *plant);

/* Validate a JOINT_TORQUE before it is queued: finite (else
 * HIL_REJECT_NONFINITE), |tau_i| <= tau_abs_max and utime >= 0 (else
 * HIL_REJECT_RANGE); HIL_ACCEPT. */
/* The carrier's true mass from now on follows hil_scn_m0_at() of its mass
 * at this call and mc, in plant time (s since plant_create()): before each
 * step its mass is set to that value and its inertia scaled with it
 * (b0 unchanged; the bodies keep their velocities). PLANT_OK, or
 * PLANT_EINVAL for a change that would leave less than 1 kg. */
int plant_set_mass_change(plant_t *plant, const hil_scn_mass_change_t *mc);
/* The carrier's true mass now, kg. */
double plant_carrier_mass(const plant_t *plant);

hil_reject_t plant_check_torque(const double tau[HIL_NJ], int64_t utime, double tau_abs_max);

/* ---- scenario file (config/scenario/paper.ini, docs/PLANT.md) ----------- */

typedef struct plant_scenario {
    double m0_true;                    /* kg, [truth] m0: true carrier mass */
    hil_vec3_t b0_true_B;              /* m, [truth] b0: true carrier centroid to joint 1, in B */
    hil_mat3_t I0_true_B;              /* kg m^2, [truth] inertia: true carrier inertia about its centroid, in B */
    double m0_nom;                     /* kg, [nominal] m0 (Eq. 58; for the controller) */
    hil_vec3_t b0_nom_B;               /* m, [nominal] b0 */
    plant_init_t init;                 /* [initial] and [target] */
    hil_vec3_t p_TG;                   /* m, [target] capture point G in T */
    hil_quat_t q_TG;                   /* [target] capture frame G relative to T */
    double dt;                         /* s, [plant] internal step */
    double truth_rate_hz;              /* Hz, [plant] PLANT_TRUTH publication rate */
    double tau_abs_max;                /* N m, [plant] JOINT_TORQUE sanity bound on |tau_i| */
    plant_safety_t safety;             /* [plant] torque_timeout, brake_torque */
    hil_scn_mass_change_t mass_change; /* [mass_change] (none without the group) */
} plant_scenario_t;

/* Load a scenario file: every key of the groups [truth], [nominal],
 * [initial], [target] and [plant]; unknown keys are errors. Returns 0, or -1
 * with *err set to one line "FILE:LINE: [group] key: ...". */
int plant_scenario_load(const char *path, plant_scenario_t *scn, GError **err);

/* The true carrier of scn into robot (loaded from the robot file): its mass,
 * b0 and inertia replace the robot file's [base] ones; the links stay. */
void plant_scenario_set_carrier(const plant_scenario_t *scn, hil_robot_t *robot);

#ifdef __cplusplus
}
#endif
