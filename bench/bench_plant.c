/* Cost of the plant: one plant_step (us), the core's real-time factor at the
 * 1 ms step, the cost of plant_get_state (the truth projection), and, when
 * $HIL_BIN holds hil-clock and hil-plant, the real-time factor of the plant
 * process in lockstep with the clock master over 20 simulated seconds.
 * Prints "name value" lines (docs/PLANT.md). Run from the repository root
 * (make bench does). */
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>

#include "common/hil_robot.h"
#include "plant/plant.h"

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int bench_core(void)
{
    hil_robot_t robot;
    plant_scenario_t scn;
    GError *err = NULL;
    if (hil_robot_load("config/robot/table1.ini", &robot, &err) != 0 ||
        plant_scenario_load("config/scenario/paper.ini", &scn, &err) != 0) {
        fprintf(stderr, "bench_plant: %s\n", err->message);
        return 1;
    }
    hil_robot_set_base(&robot, scn.m0_true, scn.b0_true_B);
    plant_t *p = plant_create(&robot, &scn.init, 0.001, &err);
    if (!p) {
        fprintf(stderr, "bench_plant: %s\n", err->message);
        return 1;
    }
    /* 60 simulated s with every joint driven by a rate servo, torques updated
     * every 25 ms as the joint simulator does */
    const int steps = 60000;
    plant_state_t s;
    double t_state = 0.0;
    double t0 = wall_s();
    for (int k = 0; k < steps; k++) {
        if (k % 25 == 0) {
            double ts = wall_s();
            plant_get_state(p, &s);
            t_state += wall_s() - ts;
            double tau[HIL_NJ];
            for (int i = 0; i < HIL_NJ; i++)
                tau[i] = 20.0 * (0.05 * sin(2.0 * M_PI * k * 1e-3 / (20.0 + 7.0 * i)) - s.theta_dot[i]);
            plant_set_torques(p, tau);
        }
        plant_step(p);
    }
    double wall = wall_s() - t0 - t_state;
    printf("plant_step_us %.2f\n", wall / steps * 1e6);
    printf("plant_core_rtf %.1f\n", (steps * 1e-3) / wall);
    printf("plant_get_state_us %.2f\n", t_state / (steps / 25) * 1e6);
    plant_destroy(p);
    return 0;
}

/* hil-plant in lockstep under hil-clock, 20 simulated s; the real-time
 * factor is hil-clock's own (from the end of the join). With one_cpu both
 * processes are pinned to CPU 0 (taskset): a step is a strict hand-over
 * between processes, and on one CPU that costs no cross-CPU wake-up. */
static int bench_lockstep(int one_cpu)
{
    const char *bin = getenv("HIL_BIN");
    const char *label = one_cpu ? "plant_lockstep_rtf_one_cpu" : "plant_lockstep_rtf";
    if (!bin)
        return 0;
    char *clock_bin = g_build_filename(bin, "hil-clock", NULL), *plant_bin = g_build_filename(bin, "hil-plant", NULL);
    int rc = 0;
    if (!g_file_test(clock_bin, G_FILE_TEST_IS_EXECUTABLE) || !g_file_test(plant_bin, G_FILE_TEST_IS_EXECUTABLE)) {
        printf("%s skipped (no hil-clock or hil-plant in %s)\n", label, bin);
        goto out;
    }
    /* a bus of its own, away from a running rig */
    gchar **env = g_get_environ();
    env = g_environ_setenv(env, "LCM_DEFAULT_URL", "udpm://239.255.76.70:7670?ttl=0", TRUE);
    gchar *pargv[] = {"taskset", "-c", "0", plant_bin, "--clock", "lockstep", "--name", "hil-plant", NULL};
    gchar *cargv[] = {"taskset", "-c", "0", clock_bin, "--participants", "hil-plant", "--duration", "20", NULL};
    int skip = one_cpu ? 0 : 3; /* without taskset */
    GPid pid;
    GError *err = NULL;
    gchar *out = NULL;
    if (!g_spawn_async(NULL, pargv + skip, env, G_SPAWN_DO_NOT_REAP_CHILD | G_SPAWN_SEARCH_PATH, NULL, NULL, &pid,
                       &err)) {
        fprintf(stderr, "bench_plant: %s\n", err->message);
        rc = 1;
        goto out_env;
    }
    g_usleep(300000); /* the plant subscribes before the first tick */
    int cstatus = 0;
    gboolean ok = g_spawn_sync(NULL, cargv + skip, env, G_SPAWN_SEARCH_PATH, NULL, NULL, &out, NULL, &cstatus, &err);
    int pstatus = 0;
    waitpid(pid, &pstatus, 0);
    g_spawn_close_pid(pid);
    const char *f = out ? strstr(out, "real-time factor ") : NULL;
    if (!ok || !g_spawn_check_wait_status(cstatus, NULL) || !g_spawn_check_wait_status(pstatus, NULL) || !f) {
        fprintf(stderr, "bench_plant: lockstep run failed (clock %d, plant %d)\n", cstatus, pstatus);
        rc = 1;
        goto out_env;
    }
    printf("%s %.1f\n", label, g_ascii_strtod(f + strlen("real-time factor "), NULL));
out_env:
    g_free(out);
    g_clear_error(&err);
    g_strfreev(env);
out:
    g_free(clock_bin);
    g_free(plant_bin);
    return rc;
}

int main(void)
{
    if (plant_global_init() != PLANT_OK) {
        fprintf(stderr, "bench_plant: ODE initialisation failed\n");
        return 1;
    }
    int rc = bench_core();
    plant_global_close();
    if (rc == 0)
        rc = bench_lockstep(0);
    if (rc == 0)
        rc = bench_lockstep(1);
    return rc;
}
