/* Cost of the plant: one plant_step (us), the core's real-time factor at the
 * 1 ms step, the cost of plant_get_state (the truth projection), and, when
 * $HIL_BIN is set, the real-time factor of the plant process in lockstep
 * with the clock master over 20 simulated seconds, both started as the
 * plant-side set (config/sets/plant-side.ini) names them.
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
#include "launch/hil_set.h"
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
    plant_scenario_set_carrier(&scn, &robot);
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

/* argv of one process of the plant-side set (config/sets/plant-side.ini),
 * prefixed with taskset -c 0 when one_cpu; g_strfreev() it. */
static char **set_argv(const hil_set_t *set, const char *name, const hil_set_vars_t *v, int one_cpu)
{
    GError *err = NULL;
    char **a = hil_set_argv(set, hil_set_find(set, name), v, &err);
    if (!a) {
        fprintf(stderr, "bench_plant: %s\n", err->message);
        g_error_free(err);
        return NULL;
    }
    if (!one_cpu)
        return a;
    GStrvBuilder *b = g_strv_builder_new();
    g_strv_builder_add_many(b, "taskset", "-c", "0", NULL);
    g_strv_builder_addv(b, (const char **)a);
    g_strfreev(a);
    char **out = g_strv_builder_end(b);
    g_strv_builder_unref(b);
    return out;
}

/* hil-plant in lockstep under hil-clock, 20 simulated s, both as the
 * plant-side set names them (--only hil-plant,hil-clock: the clock waits
 * for the plant alone); the real-time factor is hil-clock's own (from the
 * end of the join). With one_cpu both processes are pinned to CPU 0
 * (taskset): a step is a strict hand-over between processes, and on one
 * CPU that costs no cross-CPU wake-up. */
static int bench_lockstep(int one_cpu)
{
    const char *bin = getenv("HIL_BIN");
    const char *label = one_cpu ? "plant_lockstep_rtf_one_cpu" : "plant_lockstep_rtf";
    if (!bin)
        return 0;
    GError *err = NULL;
    hil_set_t *set = hil_set_load("config/sets/plant-side.ini", bin, &err);
    if (!set || hil_set_select(set, HIL_SET_LOCKSTEP, "hil-plant,hil-clock", NULL, &err) != 2) {
        fprintf(stderr, "bench_plant: %s\n", err ? err->message : "plant-side set: no hil-plant and hil-clock");
        g_clear_error(&err);
        hil_set_destroy(set);
        return 1;
    }
    /* a bus of its own, away from a running rig */
    const char *url = "udpm://239.255.76.70:7670?ttl=0";
    char *participants = hil_set_participants(set, HIL_SET_LOCKSTEP, 0);
    hil_set_vars_t v = {.clock = "lockstep",
                        .lcm_url = url,
                        .run_dir = "/tmp",
                        .scenario = "config/scenario/paper.ini",
                        .duration = "20",
                        .participants = participants,
                        .seed = 1};
    char **pargv = set_argv(set, "hil-plant", &v, one_cpu), **cargv = set_argv(set, "hil-clock", &v, one_cpu);
    int rc = 0;
    gchar **env = g_get_environ();
    env = g_environ_setenv(env, "LCM_DEFAULT_URL", url, TRUE);
    GPid pid;
    gchar *out = NULL;
    if (!pargv || !cargv) {
        rc = 1;
        goto out;
    }
    if (!g_spawn_async(NULL, pargv, env, G_SPAWN_DO_NOT_REAP_CHILD | G_SPAWN_SEARCH_PATH, NULL, NULL, &pid, &err)) {
        fprintf(stderr, "bench_plant: %s\n", err->message);
        rc = 1;
        goto out;
    }
    g_usleep(300000); /* the plant subscribes before the first tick */
    int cstatus = 0;
    gboolean ok = g_spawn_sync(NULL, cargv, env, G_SPAWN_SEARCH_PATH, NULL, NULL, &out, NULL, &cstatus, &err);
    int pstatus = 0;
    waitpid(pid, &pstatus, 0);
    g_spawn_close_pid(pid);
    const char *f = out ? strstr(out, "real-time factor ") : NULL;
    if (!ok || !g_spawn_check_wait_status(cstatus, NULL) || !g_spawn_check_wait_status(pstatus, NULL) || !f) {
        fprintf(stderr, "bench_plant: lockstep run failed (clock %d, plant %d)\n", cstatus, pstatus);
        rc = 1;
        goto out;
    }
    printf("%s %.1f\n", label, g_ascii_strtod(f + strlen("real-time factor "), NULL));
out:
    g_free(out);
    g_clear_error(&err);
    g_strfreev(env);
    g_strfreev(pargv);
    g_strfreev(cargv);
    g_free(participants);
    hil_set_destroy(set);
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
