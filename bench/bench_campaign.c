/* The campaign's throughput (issue 21 item 3, docs/PERFORMANCE.md): runs per
 * hour of a small local campaign, the first N draws of
 * config/campaign/paper.ini (the capture set in lockstep, --until done,
 * each on its own --lcm-url auto; the pre-run check, the run and its
 * hil-report --json, then the campaign's tables), one run at a time
 * (--parallel 1) and two (--parallel 2), in the order p1 p2 p2 p1 so that
 * a drift of the shared machine's load weighs on both alike.
 *
 * Prints "name value" lines:
 *   campaign_runs                  N, the draws of each campaign (default 2:
 *       at --parallel 2 the two runs at once the question is about)
 *   campaign_pP_S_{wall_s,cpu_s,runs_per_hour}  each campaign (S = a, b: its
 *       place in the order), wall from the start of hil-campaign to its exit,
 *       cpu the user + sys of every process it started (getrusage
 *       RUSAGE_CHILDREN around it: check, launcher, the set, report)
 *   campaign_cpu_s_per_run_pP      CPU seconds of one run at parallelism P
 *   campaign_wall_s_per_run_p1     the wall time of one run alone: its
 *       serial critical path on this machine
 *   campaign_runs_per_hour_p1, _p2 3600 * runs / wall over both campaigns
 *   campaign_runs_per_hour_ratio_p2_vs_p1  (the "twice today's"
 *       is >= 2 against one run at a time, MET or NOT_MET after the value)
 *   campaign_model_ratio_p2_vs_p1  the most p1 alone predicts on 2 free
 *       CPUs: min(2, 2 * wall_per_run_p1 / cpu_per_run_p1) (a run at a time
 *       leaves the CPU its critical path does not use; two runs at once
 *       are bound by the CPU of both; docs/PERFORMANCE.md has the lower
 *       estimate, for runs whose idle phases coincide): met by the measured
 *       ratio only where the other work leaves the CPUs idle
 *   campaign_pP_S_others_cpu_share the share of the machine's CPUs busy with
 *       other work during that campaign (/proc/stat's busy time less the
 *       campaign's own CPU, over CPUs x wall): the noise of the pair
 *   campaign_loadavg_{start,end}   the machine's 1-minute load average
 * BENCH_QUICK=1: p1 then p2 once (half the time: about 40 s on an idle
 * machine, 3 min at load 30).
 * HIL_BENCH_CAMPAIGN_RUNS=N: N draws. Needs $HIL_BIN (make bench sets it);
 * run from the repository root. Exit 1 if a campaign fails or a run of it
 * is not complete. */
#include <errno.h>
#include <glib.h>
#include <glib/gstdio.h>
#include "launch/launch_child.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

typedef struct camp_out {
    double wall_s, cpu_s, others_share;
} camp_out_t;

/* The machine's busy CPU seconds so far (all CPUs, /proc/stat: user, nice,
 * system, irq, softirq, steal), -1 if unreadable. */
static double busy_cpu_s(void)
{
    FILE *f = fopen("/proc/stat", "r");
    unsigned long long v[8] = {0};
    int n = f ? fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5],
                       &v[6], &v[7])
              : 0;
    if (f)
        fclose(f);
    if (n != 8)
        return -1.0;
    return (double)(v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / (double)sysconf(_SC_CLK_TCK);
}

static double tv_s(struct timeval tv) { return (double)tv.tv_sec + 1e-6 * (double)tv.tv_usec; }

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double loadavg1(void)
{
    double l[1] = {-1};
    return getloadavg(l, 1) == 1 ? l[0] : -1.0;
}

/* Every run of DIR reported and complete (DIR/run-K.status.ini). */
static int runs_complete(const char *dir, int runs)
{
    for (int k = 0; k < runs; k++) {
        gchar *path = g_strdup_printf("%s/run-%04d.status.ini", dir, k);
        gchar *text = NULL;
        int ok = g_file_get_contents(path, &text, NULL, NULL) && strstr(text, "complete=1") != NULL;
        if (!ok)
            fprintf(stderr, "bench_campaign: %s: missing or not complete\n", path);
        g_free(text);
        g_free(path);
        if (!ok)
            return 0;
    }
    return 1;
}

static int run_campaign(const char *bin, int runs, int parallel, camp_out_t *o)
{
    char tmpl[] = "/tmp/bench-campaign.XXXXXX";
    if (!g_mkdtemp(tmpl)) {
        fprintf(stderr, "bench_campaign: mkdtemp: %s\n", strerror(errno));
        return 1;
    }
    gchar *dir = g_build_filename(tmpl, "c", NULL);
    gchar *log = g_build_filename(tmpl, "campaign.out", NULL);
    gchar *camp = g_build_filename(bin, "hil-campaign", NULL);
    gchar *runs_arg = g_strdup_printf("--runs=%d", runs);
    gchar *par_arg = g_strdup_printf("--parallel=%d", parallel);
    gchar *out_arg = g_strdup_printf("--out=%s", dir);
    gchar *timeout = g_find_program_in_path("timeout");
    /* bounded: a campaign of a few capture runs takes seconds to a minute or two */
    const char *argv[] = {
        timeout ? timeout : "timeout", "600", camp, "config/campaign/paper.ini", runs_arg, par_arg, out_arg, NULL};
    struct rusage before, after;
    getrusage(RUSAGE_CHILDREN, &before);
    double t0 = now_s(), busy0 = busy_cpu_s();
    GError *err = NULL;
    int rc = 1;
    pid_t pid = timeout ? launch_child_spawn_plain(argv, log, NULL, NULL, 0, &err) : -1;
    if (pid < 0) {
        fprintf(stderr, "bench_campaign: cannot start %s: %s\n", camp, err ? err->message : "no timeout on PATH");
        g_clear_error(&err);
        goto out;
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
        ;
    o->wall_s = now_s() - t0;
    getrusage(RUSAGE_CHILDREN, &after);
    o->cpu_s = tv_s(after.ru_utime) - tv_s(before.ru_utime) + tv_s(after.ru_stime) - tv_s(before.ru_stime);
    double busy1 = busy_cpu_s(), ncpu = (double)sysconf(_SC_NPROCESSORS_ONLN);
    o->others_share = busy0 >= 0 && busy1 >= 0 && o->wall_s > 0 ? (busy1 - busy0 - o->cpu_s) / (ncpu * o->wall_s) : -1;
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        fprintf(stderr, "bench_campaign: hil-campaign --parallel=%d exit status %d (see %s)\n", parallel,
                WIFEXITED(status) ? WEXITSTATUS(status) : -1, log);
        goto out;
    }
    if (!runs_complete(dir, runs))
        goto out;
    rc = 0;
out:
    if (rc == 0) { /* keep a failed campaign for a look */
        gchar *rm[] = {"rm", "-rf", tmpl, NULL};
        g_spawn_sync(NULL, rm, NULL, G_SPAWN_SEARCH_PATH, NULL, NULL, NULL, NULL, NULL, NULL);
    }
    g_free(dir);
    g_free(log);
    g_free(camp);
    g_free(runs_arg);
    g_free(par_arg);
    g_free(out_arg);
    g_free(timeout);
    return rc;
}

int main(void)
{
    const char *bin = getenv("HIL_BIN");
    if (!bin) {
        fprintf(stderr, "bench_campaign: needs HIL_BIN (the directory of hil-campaign; make bench sets it)\n");
        return 1;
    }
    const char *quick = getenv("BENCH_QUICK");
    int is_quick = quick && *quick && strcmp(quick, "0") != 0;
    int runs = 2;
    const char *env_runs = getenv("HIL_BENCH_CAMPAIGN_RUNS");
    if (env_runs && *env_runs) {
        char *end = NULL;
        long v = strtol(env_runs, &end, 10);
        if (*end || v < 1 || v > 100) {
            fprintf(stderr, "bench_campaign: HIL_BENCH_CAMPAIGN_RUNS=%s: a count from 1 to 100\n", env_runs);
            return 1;
        }
        runs = (int)v;
    }
    const int order[] = {1, 2, 2, 1};
    int n_order = is_quick ? 2 : 4;
    printf("campaign_runs %d\n", runs);
    printf("campaign_loadavg_start %.2f\n", loadavg1());
    fflush(stdout);
    camp_out_t sum[3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    int seen[3] = {0, 0, 0};
    for (int i = 0; i < n_order; i++) {
        int p = order[i];
        camp_out_t o = {0, 0, 0};
        if (run_campaign(bin, runs, p, &o) != 0)
            return 1;
        const char *slot = seen[p]++ ? "b" : "a";
        printf("campaign_p%d_%s_wall_s %.2f\n", p, slot, o.wall_s);
        printf("campaign_p%d_%s_cpu_s %.2f\n", p, slot, o.cpu_s);
        printf("campaign_p%d_%s_runs_per_hour %.0f\n", p, slot, 3600.0 * runs / o.wall_s);
        printf("campaign_p%d_%s_others_cpu_share %.2f\n", p, slot, o.others_share);
        fflush(stdout);
        sum[p].wall_s += o.wall_s;
        sum[p].cpu_s += o.cpu_s;
    }
    double n1 = (double)runs * seen[1], n2 = (double)runs * seen[2];
    double rph1 = 3600.0 * n1 / sum[1].wall_s, rph2 = 3600.0 * n2 / sum[2].wall_s;
    double wall1 = sum[1].wall_s / n1, cpu1 = sum[1].cpu_s / n1;
    printf("campaign_wall_s_per_run_p1 %.2f\n", wall1);
    printf("campaign_cpu_s_per_run_p1 %.2f\n", cpu1);
    printf("campaign_cpu_s_per_run_p2 %.2f\n", sum[2].cpu_s / n2);
    printf("campaign_runs_per_hour_p1 %.0f\n", rph1);
    printf("campaign_runs_per_hour_p2 %.0f\n", rph2);
    double ratio = rph2 / rph1;
    printf("campaign_runs_per_hour_ratio_p2_vs_p1 %.3f target>=2 %s\n", ratio, ratio >= 2.0 ? "MET" : "NOT_MET");
    double model = 2.0 * wall1 / cpu1;
    printf("campaign_model_ratio_p2_vs_p1 %.3f\n", model < 2.0 ? model : 2.0);
    printf("campaign_loadavg_end %.2f\n", loadavg1());
    return 0;
}
