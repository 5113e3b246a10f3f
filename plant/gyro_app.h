/* The hil-gyro process around the gyro core (plant/gyro.h): PLANT_TRUTH
 * in, GYRO out at the configured rate, one sample per new truth and stamped
 * with that truth's sample time; GYRO invalid while truth is missing or
 * stale. Used by plant/main_gyro.c through the skeleton (common/hil_proc.h). */
#pragma once

#include "common/hil_math.h"
#include "common/hil_proc.h"
#include "plant/gyro.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gyro_app {
    gchar *cfg_path; /* --config, NULL: config/gyro.ini */

    hil_proc_t *proc;
    gyro_config_t cfg;
    gyro_t *gyro;
    int have_truth;
    int64_t truth_recv;  /* us, receipt time (clock now) */
    int64_t truth_utime; /* us, its sample time */
    hil_vec3_t omega_B;
    hil_quat_t q_IB;
    int64_t period_us;
    int64_t seq, last_sampled;
} gyro_app_t;

/* hil_proc_def_t callbacks and the PLANT_TRUTH handler; app is a gyro_app_t. */
int gyro_app_configure(hil_proc_t *p, void *app, GError **err);
hil_reject_t gyro_app_on_truth(const void *msg, int64_t recv_utime, void *app);
int64_t gyro_app_step(hil_proc_t *p, void *app, int64_t now);
void gyro_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
