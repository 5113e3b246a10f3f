/* Speed and protocol overhead of whole lockstep sets (docs/LOCKSTEP.md,
 * "Cost"): the capture set (config/sets/capture.ini --until done, the
 * camera at 4 Hz) and the plant-side set (config/sets/plant-side.ini, its
 * duration), each started by hil-launch, unpinned and pinned to one CPU
 * (taskset -c 0, which every child inherits).
 *
 * Per run it prints "name value" lines, prefixed lockstep_<set>[_one_cpu]_:
 *   sim_s, wall_s, rtf, steps, steps_per_s, acks_per_step  from hil-clock's
 *       summary line (wall: from the end of the join to the STOP);
 *   work_cpu_s   the sum over participants of the CPU time of their own
 *       computing threads: the waiting thread's outside hil_clock_wait()
 *       plus the worker threads' (hil-camera's frames, reported through
 *       hil_clock_add_work_cpu()), written by common/hil_clock.c at exit
 *       (HIL_CLOCK_STATS);
 *   wait_cpu_s   the waiting thread's CPU inside hil_clock_wait() (ticks,
 *       fences, acks, input handlers); LCM's receive threads are in
 *       neither (the lines' other_cpu_us), but in cpu_s, the user + sys
 *       time of every process of the run (hil-launch and hil-clock
 *       included), from getrusage(RUSAGE_CHILDREN) around the run;
 *   overhead     wall_s / work_cpu_s - 1: the wall time of the run against
 *       the sum of the processes' compute (0: the run took exactly as long
 *       as its work done one after another; negative when work of
 *       different processes overlapped on two CPUs);
 *   protocol_cpu_share  1 - work_cpu_s / cpu_s: the part of all the CPU
 *       time of the run not spent in the processes' own work (the
 *       protocol, the launcher, LCM's receive threads); unlike overhead it
 *       does not depend on what else the machine runs;
 *   max_work_process, max_work_cpu_s  the participant with the most work;
 *   rtf_bound_work  sim_s / max(max_work_cpu_s, work_cpu_s / 2): the
 *       real-time factor no protocol could beat on 2 CPUs, as that process
 *       runs on one CPU and all the work needs both;
 *   rtf_vs_goal_20, overhead_vs_goal_0.15  the figures against issue 9's
 *       goals (>= 1 and <= 1 meet them).
 * After the unpinned capture and plant-side runs, issue 21 item 3's
 * targets from those two runs, "lockstep_target_NAME VALUE target>=G
 * MET|NOT_MET": capture_rtf_vs_plant_side (>= 0.8), capture_rtf_vs_bound_work
 * (the capture's rtf / its rtf_bound_work, >= 0.8), capture_rtf,
 * plant_side_rtf and capture_rtf_bound_work against 25 (docs/PERFORMANCE.md;
 * the campaign's runs per hour are bench_campaign's).
 * capture_whole_frames: the capture set with $HIL_CAMERA_WHOLE_FRAMES=1
 * (hil-camera's frames whole, as before the region of issue 21 item 2),
 * then lockstep_capture_camera_work_ratio_whole_vs_region (hil-camera's
 * work, whole / region), _rtf_bound_work_ratio_region_vs_whole and
 * _rtf_ratio_region_vs_whole (unpinned runs).
 * The sets run with hil-launch's default lanes (on in lockstep); the
 * *_lanes_off runs (unpinned) are the same sets on one port
 * (docs/LOCKSTEP.md, "Lanes").
 * Needs $HIL_BIN (make bench sets it); $HIL_BENCH_LCM_URL overrides the
 * bus. Run from the repository root. */
#include <errno.h>
#include <glib.h>
#include <glib/gstdio.h>
#include "launch/launch_child.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

typedef struct stats {
    double work_s, wait_s, total_s;
    double max_work_s;    /* the largest one process's work (the camera's in a capture) */
    double camera_work_s; /* hil-camera's */
    char max_name[128];
    int n;
} stats_t;

/* Sum the lines HIL_CLOCK_STATS collected. */
static int read_stats(const char *path, stats_t *st)
{
    gchar *text = NULL;
    if (!g_file_get_contents(path, &text, NULL, NULL))
        return -1;
    memset(st, 0, sizeof *st);
    gchar **lines = g_strsplit(text, "\n", -1);
    for (int i = 0; lines[i]; i++) {
        char name[128], mode[16];
        long long work, wait, total, steps, acks;
        if (sscanf(lines[i], "%127s mode %15s work_cpu_us %lld wait_cpu_us %lld total_cpu_us %lld steps %lld acks %lld",
                   name, mode, &work, &wait, &total, &steps, &acks) == 7 &&
            strcmp(mode, "lockstep") == 0) {
            st->work_s += (double)work * 1e-6;
            if ((double)work * 1e-6 > st->max_work_s) {
                st->max_work_s = (double)work * 1e-6;
                g_strlcpy(st->max_name, name, sizeof st->max_name);
            }
            if (g_str_has_prefix(name, "hil-camera"))
                st->camera_work_s += (double)work * 1e-6;
            st->wait_s += (double)wait * 1e-6;
            st->total_s += (double)total * 1e-6;
            st->n++;
        }
    }
    g_strfreev(lines);
    g_free(text);
    return 0;
}

static double tv_s(struct timeval tv) { return (double)tv.tv_sec + 1e-6 * (double)tv.tv_usec; }

/* What run_set() measured, for the before/after ratios. */
typedef struct run_out {
    double sim_s, rtf, max_work_s, bound_rtf, frames_work_s;
} run_out_t;

static int run_set(const char *bin, const char *label, const char *set, int until_done, int one_cpu, const char *lanes,
                   const char *url, run_out_t *res)
{
    char tmpl[] = "/tmp/bench-lockstep.XXXXXX";
    if (!g_mkdtemp(tmpl)) {
        fprintf(stderr, "bench_lockstep: mkdtemp: %s\n", strerror(errno));
        return 1;
    }
    gchar *run_dir = g_build_filename(tmpl, "run", NULL);
    gchar *stats_path = g_build_filename(tmpl, "stats", NULL);
    gchar *launch = g_build_filename(bin, "hil-launch", NULL);
    gchar *url_arg = g_strdup_printf("--lcm-url=%s", url);
    gchar *dir_arg = g_strdup_printf("--run-dir=%s", run_dir);
    const char *argv[16];
    int a = 0;
    if (one_cpu) {
        argv[a++] = "taskset";
        argv[a++] = "-c";
        argv[a++] = "0";
    }
    argv[a++] = launch;
    argv[a++] = set;
    argv[a++] = "--lockstep";
    if (until_done)
        argv[a++] = "--until=done";
    argv[a++] = dir_arg;
    argv[a++] = url_arg;
    argv[a++] = "--probe=0";
    gchar *lanes_arg = g_strdup_printf("--lanes=%s", lanes);
    argv[a++] = lanes_arg;
    argv[a++] = "--timeout=300";
    argv[a] = NULL;

    struct rusage before, after;
    getrusage(RUSAGE_CHILDREN, &before);
    int rc = 1;
    /* the set's stats file: the launcher passes its environment to hil-clock */
    setenv("HIL_CLOCK_STATS", stats_path, 1);
    gchar *argv0 = g_find_program_in_path(argv[0]);
    GError *err = NULL;
    pid_t pid = -1;
    if (argv0) {
        argv[0] = argv0;
        pid = launch_child_spawn_plain(argv, "/dev/null", NULL, NULL, 0, &err);
    }
    unsetenv("HIL_CLOCK_STATS");
    if (pid < 0) {
        fprintf(stderr, "bench_lockstep: cannot start %s: %s\n", launch, err ? err->message : "not found");
        g_clear_error(&err);
        g_free(argv0);
        goto out;
    }
    g_free(argv0);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
        ;
    getrusage(RUSAGE_CHILDREN, &after);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        fprintf(stderr, "bench_lockstep: %s: hil-launch exit status %d (run directory %s)\n", label,
                WIFEXITED(status) ? WEXITSTATUS(status) : -1, run_dir);
        goto out;
    }
    gchar *clock_log_path = g_build_filename(run_dir, "logs", "hil-clock.log", NULL);
    gchar *clock_log = NULL;
    g_file_get_contents(clock_log_path, &clock_log, NULL, NULL);
    g_free(clock_log_path);
    gchar **lines = g_strsplit(clock_log ? clock_log : "", "\n", -1);
    const char *line = NULL;
    for (int i = 0; lines[i]; i++)
        if (g_str_has_prefix(lines[i], "hil-clock: ") && strstr(lines[i], " steps, sim "))
            line = lines[i];
    stats_t st;
    if (!line || read_stats(stats_path, &st) != 0 || st.n == 0) {
        fprintf(stderr, "bench_lockstep: %s: no summary of hil-clock or no HIL_CLOCK_STATS lines (%s)\n", label,
                run_dir);
        g_free(clock_log);
        g_strfreev(lines);
        goto out;
    }
    double steps = -1, sim = -1, wall = -1, rtf = -1, sps = -1, resends = -1, acks = -1;
    if (sscanf(line, "hil-clock: %lf steps, sim %lf s, wall %lf s, real-time factor %lf, %lf steps/s, %lf resends, %lf",
               &steps, &sim, &wall, &rtf, &sps, &resends, &acks) < 6) {
        fprintf(stderr, "bench_lockstep: %s: cannot read hil-clock's summary: %s\n", label, line);
        g_free(clock_log);
        g_strfreev(lines);
        goto out;
    }
    double cpu = tv_s(after.ru_utime) - tv_s(before.ru_utime) + tv_s(after.ru_stime) - tv_s(before.ru_stime);
    const char *suffix = one_cpu ? "_one_cpu" : "";
    printf("lockstep_%s%s_sim_s %.3f\n", label, suffix, sim);
    printf("lockstep_%s%s_wall_s %.3f\n", label, suffix, wall);
    printf("lockstep_%s%s_rtf %.2f\n", label, suffix, rtf);
    printf("lockstep_%s%s_steps %.0f\n", label, suffix, steps);
    printf("lockstep_%s%s_steps_per_s %.0f\n", label, suffix, sps);
    printf("lockstep_%s%s_acks_per_step %.2f\n", label, suffix, acks);
    printf("lockstep_%s%s_resends %.0f\n", label, suffix, resends);
    printf("lockstep_%s%s_participants %d\n", label, suffix, st.n);
    printf("lockstep_%s%s_work_cpu_s %.3f\n", label, suffix, st.work_s);
    printf("lockstep_%s%s_wait_cpu_s %.3f\n", label, suffix, st.wait_s);
    printf("lockstep_%s%s_cpu_s %.3f\n", label, suffix, cpu);
    printf("lockstep_%s%s_overhead %.3f\n", label, suffix, st.work_s > 0 ? wall / st.work_s - 1.0 : -1.0);
    printf("lockstep_%s%s_protocol_cpu_share %.3f\n", label, suffix, cpu > 0 ? 1.0 - st.work_s / cpu : -1.0);
    /* what bounds the real-time factor on this machine's 2 CPUs, whatever
     * the protocol: the largest process's work on one CPU, and all the
     * work spread over both */
    printf("lockstep_%s%s_max_work_process %s\n", label, suffix, st.max_name);
    printf("lockstep_%s%s_max_work_cpu_s %.3f\n", label, suffix, st.max_work_s);
    double bound = st.max_work_s > st.work_s / 2 ? st.max_work_s : st.work_s / 2;
    printf("lockstep_%s%s_rtf_bound_work %.2f\n", label, suffix, bound > 0 ? sim / bound : -1.0);
    if (res)
        *res = (run_out_t){sim, rtf, st.max_work_s, bound > 0 ? sim / bound : -1.0, st.camera_work_s};
    printf("lockstep_%s%s_rtf_vs_goal_20 %.3f\n", label, suffix, rtf / 20.0);
    printf("lockstep_%s%s_overhead_vs_goal_0.15 %.2f\n", label, suffix,
           st.work_s > 0 ? (wall / st.work_s - 1.0) / 0.15 : -1.0);
    fflush(stdout);
    g_free(clock_log);
    g_strfreev(lines);
    rc = 0;
out:
    if (rc == 0) { /* keep a failed run for a look */
        gchar *rm[] = {"rm", "-rf", tmpl, NULL};
        g_spawn_sync(NULL, rm, NULL, G_SPAWN_SEARCH_PATH, NULL, NULL, NULL, NULL, NULL, NULL);
    }
    g_free(run_dir);
    g_free(stats_path);
    g_free(launch);
    g_free(url_arg);
    g_free(dir_arg);
    g_free(lanes_arg);
    return rc;
}

/* One target of issue 21 item 3: the value, what it is held to, met or not. */
static void target(const char *name, double value, double goal)
{
    printf("lockstep_target_%s %.3f target>=%g %s\n", name, value, goal, value >= goal ? "MET" : "NOT_MET");
}

/* Issue 21 item 3's targets, from the unpinned capture and plant-side runs
 * just made (docs/PERFORMANCE.md): the full set against the plant side
 * alone and against the bound of its own serial work, and each RTF
 * against 25x real time. */
static void print_targets(const run_out_t *capture, const run_out_t *plant)
{
    target("capture_rtf_vs_plant_side", plant->rtf > 0 ? capture->rtf / plant->rtf : -1.0, 0.8);
    target("capture_rtf_vs_bound_work", capture->bound_rtf > 0 ? capture->rtf / capture->bound_rtf : -1.0, 0.8);
    target("capture_rtf", capture->rtf, 25);
    target("plant_side_rtf", plant->rtf, 25);
    target("capture_rtf_bound_work", capture->bound_rtf, 25);
    fflush(stdout);
}

int main(void)
{
    const char *bin = getenv("HIL_BIN");
    if (!bin) {
        fprintf(stderr, "bench_lockstep: needs HIL_BIN (the directory of hil-launch; make bench sets it)\n");
        return 1;
    }
    const char *url = getenv("HIL_BENCH_LCM_URL");
    if (!url || !*url)
        url = "udpm://239.255.76.71:7671?ttl=0"; /* a bus of its own, away from a running rig */
    int rc = 0;
    run_out_t crop = {0}, whole = {0}, plant = {0};
    for (int one_cpu = 0; one_cpu <= 1 && rc == 0; one_cpu++) {
        rc = run_set(bin, "capture", "config/sets/capture.ini", 1, one_cpu, "auto", url, one_cpu ? NULL : &crop);
        if (rc == 0)
            rc = run_set(bin, "plant_side", "config/sets/plant-side.ini", 0, one_cpu, "auto", url,
                         one_cpu ? NULL : &plant);
        if (rc == 0 && !one_cpu)
            print_targets(&crop, &plant);
    }
    /* the camera as before issue 21 item 2: every frame rendered, noised
     * and kept whole (HIL_CAMERA_WHOLE_FRAMES, which hil-launch passes on),
     * against the capture above: the same log, less camera work */
    if (rc == 0) {
        setenv("HIL_CAMERA_WHOLE_FRAMES", "1", 1);
        rc = run_set(bin, "capture_whole_frames", "config/sets/capture.ini", 1, 0, "auto", url, &whole);
        unsetenv("HIL_CAMERA_WHOLE_FRAMES");
    }
    if (rc == 0 && crop.frames_work_s > 0) {
        printf("lockstep_capture_camera_work_ratio_whole_vs_region %.2f\n", whole.frames_work_s / crop.frames_work_s);
        printf("lockstep_capture_rtf_bound_work_ratio_region_vs_whole %.2f\n",
               whole.bound_rtf > 0 ? crop.bound_rtf / whole.bound_rtf : -1.0);
        printf("lockstep_capture_rtf_ratio_region_vs_whole %.2f\n", whole.rtf > 0 ? crop.rtf / whole.rtf : -1.0);
    }
    /* the same without lanes (docs/LOCKSTEP.md, "Lanes"), unpinned */
    if (rc == 0)
        rc = run_set(bin, "capture_lanes_off", "config/sets/capture.ini", 1, 0, "off", url, NULL);
    if (rc == 0)
        rc = run_set(bin, "plant_side_lanes_off", "config/sets/plant-side.ini", 0, 0, "off", url, NULL);
    return rc;
}
