/* The hil-plant process around the dynamics core (plant/plant.h): reads
 * the robot and scenario files, takes JOINT_TORQUE, steps the core to each
 * clock time and publishes PLANT_TRUTH. Used by plant/main_plant.c through
 * the skeleton (common/hil_proc.h).
 *
 * Torques are a zero-order hold: a JOINT_TORQUE stamped t applies from
 * plant time t on (queued until the plant gets there; one stamped in the
 * past applies from the plant's present). In lockstep the plant wakes only
 * at its truth publications (its CLOCK_ACK's next_utime) and on the way
 * switches torques exactly at their stamps. */
#pragma once

#include "common/hil_proc.h"
#include "plant/plant.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PLANT_APP_QUEUE_MAX 64 /* pending torque messages (the joints send one per 25 ms) */

typedef struct plant_app_pending {
    int64_t utime;
    double tau[HIL_NJ];
} plant_app_pending_t;

typedef struct plant_app {
    gchar *robot_path; /* --robot, NULL: config/robot/table1.ini */
    gchar *scn_path;   /* --scenario, NULL: config/scenario/paper.ini */

    plant_t *plant;
    int ode_up; /* plant_global_init() done */
    double tau_abs_max;
    int started;
    int64_t t0; /* us, clock time of plant time 0 */
    plant_app_pending_t q[PLANT_APP_QUEUE_MAX];
    int nq;
    int64_t period_us, seq, next_pub;
} plant_app_t;

/* hil_proc_def_t callbacks and the JOINT_TORQUE handler; app is a plant_app_t. */
int plant_app_configure(hil_proc_t *p, void *app, GError **err);
hil_reject_t plant_app_on_torque(const void *msg, int64_t recv_utime, void *app);
int64_t plant_app_step(hil_proc_t *p, void *app, int64_t now);
void plant_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
