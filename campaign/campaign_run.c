/* A campaign's processes (campaign/campaign_run.h): each run's check,
 * launch and report, P at a time, then the aggregate files. */
#include "campaign/campaign_run.h"

#include "common/hil_scenario.h"

#include <errno.h>
#include <fcntl.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "launch/launch_child.h"

/* hil-launch's own --lcm-url auto range, shared out among the slots */
static const long kAutoLo = 7700, kAutoHi = 7899;

static volatile sig_atomic_t g_stop;
static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* Start argv with stdout and stderr into log_path, in a process group of
 * its own (a stop reaches the whole set); the pid, or -1. */
static pid_t start(char **argv, const char *log_path)
{
    GError *err = NULL;
    GPid pid = launch_child_spawn_plain((const char *const *)argv, log_path, log_path, NULL, 1, &err);
    if (pid < 0) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        g_error_free(err);
    }
    return pid;
}

static int wait_status(int st) { return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st); }

/* Run argv to completion (output into log_path); its exit status. */
static int run_sync(char **argv, const char *log_path)
{
    pid_t pid = start(argv, log_path);
    if (pid < 0)
        return -1;
    int st;
    while (waitpid(pid, &st, 0) < 0)
        if (errno != EINTR)
            return -1;
    return wait_status(st);
}

/* [run] exit_status of RUN_DIR/manifest.ini, or -1. */
static int manifest_exit_status(const char *run_dir)
{
    char *man = g_build_filename(run_dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    int v = -1;
    GError *e = NULL;
    if (g_key_file_load_from_file(kf, man, G_KEY_FILE_NONE, NULL)) {
        v = g_key_file_get_integer(kf, "run", "exit_status", &e);
        if (e) {
            v = -1;
            g_error_free(e);
        }
    }
    g_key_file_free(kf);
    g_free(man);
    return v;
}

/* The pre-run check of run k's scenario scen (the set's hil-controller
 * --check-scenario, output into DIR/run-K.check.log) into r->check and
 * r->why; 1 when the run is to be launched. */
static int check_run(const campaign_t *c, const char *job, int arm, const char *scen, const char *bin, const char *out,
                     campaign_result_t *r)
{
    GError *err = NULL;
    char **argv = campaign_check_argv_arm(c, arm, scen, bin, &err);
    if (!argv) {
        r->check = CAMPAIGN_CHECK_ERROR;
        g_strlcpy(r->why, err ? err->message : "the set has no hil-controller", sizeof r->why);
        g_clear_error(&err);
    } else {
        char *log = g_strdup_printf("%s/%s.check.log", out, job);
        int st = run_sync(argv, log);
        gchar *text = NULL;
        g_file_get_contents(log, &text, NULL, NULL);
        r->check = campaign_check_verdict(st, text, r->why, sizeof r->why);
        g_free(text);
        g_free(log);
        g_strfreev(argv);
    }
    if (r->check == CAMPAIGN_CHECK_OK)
        return 1;
    printf("%s: %s (not launched): %s\n", job,
           r->check == CAMPAIGN_CHECK_REFUSED ? "not capturable by the model" : "could not be checked", r->why);
    fflush(stdout);
    return 0;
}

typedef struct slot {
    pid_t pid;
    long run;
} slot_t;

/* gnuplot DIR/NAME.gp in DIR (it writes NAME.png); a failure is said, not fatal. */
static void draw(const char *dir, const char *name)
{
    char *gp = g_strdup_printf("%s.gp", name);
    gchar *argv[] = {(gchar *)"gnuplot", gp, NULL};
    gint status = 0;
    gchar *err_out = NULL;
    if (!g_spawn_sync(dir, argv, NULL, G_SPAWN_SEARCH_PATH | G_SPAWN_STDOUT_TO_DEV_NULL, NULL, NULL, NULL, &err_out,
                      &status, NULL) ||
        !g_spawn_check_wait_status(status, NULL))
        fprintf(stderr, "hil-campaign: gnuplot could not draw %s/%s.png (no finite values?)\n", dir, name);
    g_free(err_out);
    g_free(gp);
}

static void histogram(const char *dir, const char *name, const char *title, int col, const char *xlabel)
{
    char *path = g_strdup_printf("%s/%s.gp", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) {
        g_free(path);
        return;
    }
    fprintf(f,
            "# %s: histogram over the campaign's runs, from results.csv column %d.\n"
            "# Remake %s.png: gnuplot %s.gp\n"
            "set datafile separator ','\n"
            "stats 'results.csv' skip 1 using %d nooutput\n"
            "w = (STATS_max > STATS_min) ? (STATS_max - STATS_min) / 20.0 : 1.0\n"
            "bin(x) = w * floor(x / w) + w / 2\n"
            "set terminal pngcairo size 800,480 font ',11'\n"
            "set output '%s.png'\n"
            "set title '%s'\nset xlabel '%s'\nset ylabel 'runs'\nset grid\nset style fill solid 0.6\n"
            "set boxwidth w\n"
            "plot 'results.csv' skip 1 using (bin($%d)):(1.0) smooth freq with boxes lc rgb '#1f77b4' notitle\n",
            title, col, name, name, col, name, title, xlabel, col);
    fclose(f);
    draw(dir, name);
    g_free(path);
}

/* What one campaign's loop holds. */
typedef struct run_ctx {
    campaign_t *c;
    const campaign_run_opts_t *o;
    const char *out, *scen_dir, *bin, *launch, *report, *at;
    int checked; /* the set has a hil-controller: every draw is checked before launch */
    campaign_result_t *res;
    slot_t *slots;
    long jobs; /* c->runs draws x campaign_n_arms(c) arms: job j is draw j / arms under arm j % arms */
    long next, done;
    int rc;
} run_ctx_t;

/* Job j ended (complete: its summary read, or its draw refused by the
 * check): its status file for --report-only DIR and --resume
 * (campaign_status_write()); none for --check-only, which launches nothing. */
static void job_status(const run_ctx_t *x, long j, int complete)
{
    if (x->o->check_only)
        return;
    char *job = campaign_job_name(x->c, j);
    campaign_status_write(x->out, job, &x->res[j], complete);
    g_free(job);
}

/* Fill slot s: a draw the check refuses frees it again for the next one. */
static void fill_slot(run_ctx_t *x, long s)
{
    campaign_t *c = x->c;
    GError *err = NULL;
    int na = campaign_n_arms(c);
    while (x->slots[s].pid <= 0 && x->next < x->jobs && !g_stop) {
        long j = x->next++, k = j / na;
        int arm = c->n_arms > 0 ? (int)(j % na) : -1;
        char *job = campaign_job_name(c, j);
        campaign_result_t earlier = {0};
        if (x->o->resume && campaign_status_read(x->out, job, &earlier) == 1) { /* complete: kept */
            g_free(job);
            x->done++;
            continue;
        }
        char *scen = g_strdup_printf("%s/%s.ini", x->scen_dir, job);
        hil_scenario_t drawn; /* written, and taken by the plant's own loader: else never launched */
        if (campaign_write_scenario(c, k, arm, scen, &err) != 0 ||
            hil_scenario_load(scen, HIL_SCN_ALL, &drawn, &err) != 0) {
            fprintf(stderr, "hil-campaign: %s: %s\n", job, err->message);
            g_strlcpy(x->res[j].why, err->message, sizeof x->res[j].why);
            g_clear_error(&err);
            job_status(x, j, 0);
            g_free(scen);
            g_free(job);
            x->rc = CAMPAIGN_EXIT_RUNTIME;
            x->done++;
            continue;
        }
        if (x->checked && !check_run(c, job, arm, scen, x->bin, x->out, &x->res[j])) {
            if (x->res[j].check == CAMPAIGN_CHECK_ERROR)
                x->rc = CAMPAIGN_EXIT_RUNTIME;
            job_status(x, j, x->res[j].check == CAMPAIGN_CHECK_REFUSED);
            g_free(scen);
            g_free(job);
            x->done++;
            continue;
        }
        if (x->o->check_only) {
            printf("%s: %s\n", job, x->checked ? "passed the pre-run check" : "not checked");
            g_free(scen);
            g_free(job);
            x->done++;
            continue;
        }
        char *run_dir = g_strdup_printf("%s/%s", x->out, job);
        /* the same seed for every arm of a draw: common random numbers */
        char *seed = g_strdup_printf("%" G_GUINT64_FORMAT, campaign_job_seed(c, j));
        /* A port of its own per run: hil-launch --lcm-url auto takes one that
         * is quiet (other builders' sets and tests), each slot from a share
         * of the range of its own so that two runs of this campaign
         * starting together cannot take the same one. */
        long span = (kAutoHi - kAutoLo + 1) / c->parallel;
        char *ports = g_strdup_printf("--auto-ports=%ld-%ld", kAutoLo + s * span, kAutoLo + (s + 1) * span - 1);
        char *log = g_strdup_printf("%s/%s.launch.log", x->out, job);
        if ((x->o->task || x->o->resume) && g_file_test(run_dir, G_FILE_TEST_EXISTS)) {
            /* a failed or cut attempt of this job: kept aside, not mixed into the new run */
            char *aside = g_strdup_printf("%s.attempt-%" G_GINT64_FORMAT, run_dir, g_get_real_time() / G_USEC_PER_SEC);
            if (g_rename(run_dir, aside) == 0)
                printf("%s: an earlier attempt's run directory moved to %s\n", job, aside);
            g_free(aside);
        }
        if (x->o->report_only) {
            /* a stand-in child that exits at once with the launcher's recorded status 0 */
            char *args0[] = {(char *)"/bin/true", NULL};
            x->slots[s].pid = start(args0, "/dev/null");
            x->slots[s].run = j;
        } else {
            GPtrArray *args = g_ptr_array_new_with_free_func(g_free);
            const char *fixed[] = {x->launch,   c->set,  "--scenario", scen, "--lockstep",     "--until", "done",
                                   "--run-dir", run_dir, "--seed",     seed, "--lcm-url=auto", ports};
            for (size_t i = 0; i < G_N_ELEMENTS(fixed); i++)
                g_ptr_array_add(args, g_strdup(fixed[i]));
            for (char **p = arm >= 0 ? c->arms[arm].append : NULL; p && *p; p++)
                g_ptr_array_add(args, g_strdup_printf("--append-args=%s", *p));
            g_ptr_array_add(args, NULL);
            x->slots[s].pid = start((char **)args->pdata, log);
            x->slots[s].run = j;
            g_ptr_array_free(args, TRUE);
            if (x->slots[s].pid < 0) {
                x->rc = CAMPAIGN_EXIT_RUNTIME;
                x->done++;
                x->slots[s].pid = 0;
                job_status(x, j, 0);
            }
        }
        g_free(scen);
        g_free(job);
        g_free(run_dir);
        g_free(seed);
        g_free(ports);
        g_free(log);
    }
}

/* pid ended with wait status st: if it is a slot's run, its summary
 * (hil-report --json) into x->res. */
static void reap(run_ctx_t *x, pid_t pid, int st)
{
    for (long s = 0; s < x->c->parallel; s++) {
        if (x->slots[s].pid != pid)
            continue;
        long k = x->slots[s].run; /* the job */
        campaign_result_t *r = &x->res[k];
        x->slots[s].pid = 0;
        r->exit_code = wait_status(st);
        char *job = campaign_job_name(x->c, k);
        char *run_dir = g_strdup_printf("%s/%s", x->out, job);
        if (x->o->report_only) /* the launcher's status as its manifest recorded it */
            r->exit_code = manifest_exit_status(run_dir);
        char *json = g_strdup_printf("%s/%s.json", x->out, job);
        char *rargs[] = {(char *)x->report,
                         run_dir,
                         (char *)"--json",
                         (char *)"--no-figures",
                         (char *)"--at",
                         *x->at ? (char *)x->at : (char *)"0",
                         NULL};
        int rrc = run_sync(rargs, json);
        gchar *text = NULL;
        if (g_file_get_contents(json, &text, NULL, NULL))
            campaign_parse_summary(text, r);
        int complete = r->ok && (rrc == 0 || rrc == 3);
        if (!complete) {
            fprintf(stderr, "hil-campaign: %s: no summary (launcher exit %d, report exit %d; see %s)\n", job,
                    r->exit_code, rrc, json);
            x->rc = CAMPAIGN_EXIT_RUNTIME;
        }
        job_status(x, k, complete);
        printf("%s: launcher exit %d, %s, |dP| %.3f mm, m0 error %.2f kg\n", job, r->exit_code,
               r->captured ? "captured" : "not captured", r->final_dP_m * 1e3, r->m0_err_kg);
        fflush(stdout);
        g_free(job);
        g_free(text);
        g_free(json);
        g_free(run_dir);
        x->done++;
    }
}

/* Every run launched (P at a time) and reaped, or stopped by a signal. */
static void run_all(run_ctx_t *x)
{
    campaign_t *c = x->c;
    while (x->done < x->jobs) {
        for (long s = 0; s < c->parallel; s++)
            fill_slot(x, s);
        if (g_stop && x->next < x->jobs) {
            /* launch no more: the last draw's arms not launched stay without a summary */
            x->jobs = x->next;
            c->runs = (x->next + campaign_n_arms(c) - 1) / campaign_n_arms(c);
            x->rc = CAMPAIGN_EXIT_RUNTIME;
            for (long s = 0; s < c->parallel; s++)
                if (x->slots[s].pid > 0)
                    kill(-x->slots[s].pid, SIGTERM);
        }
        int st;
        pid_t pid = waitpid(-1, &st, 0);
        if (pid < 0) {
            if (errno == EINTR)
                continue;
            break;
        }
        reap(x, pid, st);
    }
}

/* results.csv: one row per run (per draw and arm with arms: then an arm
 * column after the run's), the draws then the outcome; and the histograms
 * drawn from it. 0, or -1 when it cannot be written. */
static int write_results(const campaign_t *c, const campaign_result_t *res, const char *out)
{
    char *csv = g_build_filename(out, "results.csv", NULL);
    FILE *f = fopen(csv, "w");
    if (!f) {
        fprintf(stderr, "hil-campaign: cannot write %s\n", csv);
        g_free(csv);
        return -1;
    }
    int na = campaign_n_arms(c), arms = c->n_arms > 0;
    fprintf(f, "run%s", arms ? ",arm" : "");
    for (int v = 0; v < c->n_vars; v++)
        for (int i = 0; i < c->vars[v].n; i++)
            fprintf(f, ",%s.%s_%d", c->vars[v].group, c->vars[v].key, i);
    fprintf(f, ",exit,captured,capture_time_s,final_dP_mm,final_dPhi_deg,m0_err_kg,b0_err_mm,check,why\n");
    double(*vals)[CAMPAIGN_MAX_COMPONENTS] =
        g_malloc0(sizeof(double[CAMPAIGN_MAX_COMPONENTS]) * (gsize)(c->n_vars ? c->n_vars : 1));
    for (long j = 0; j < c->runs * na; j++) {
        long k = j / na;
        campaign_draw(c, k, vals);
        fprintf(f, "%ld", k);
        if (arms)
            fprintf(f, ",%s", c->arms[j % na].name);
        for (int v = 0; v < c->n_vars; v++)
            for (int i = 0; i < c->vars[v].n; i++)
                fprintf(f, ",%.9g", vals[v][i]);
        const campaign_result_t *r = &res[j];
        double b =
            sqrt(r->b0_err_m[0] * r->b0_err_m[0] + r->b0_err_m[1] * r->b0_err_m[1] + r->b0_err_m[2] * r->b0_err_m[2]);
        fprintf(f, ",%d,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%s,\"", r->exit_code, r->captured, r->capture_time_s,
                r->final_dP_m * 1e3, r->final_dPhi_deg, r->m0_err_kg, b * 1e3, campaign_check_name(r->check));
        for (const char *w = r->why; *w; w++) { /* a CSV field: quotes doubled */
            if (*w == '"')
                fputc('"', f);
            fputc(*w, f);
        }
        fputs("\"\n", f);
    }
    g_free(vals);
    fclose(f);
    g_free(csv);
    int col0 = 1 + arms; /* results.csv column of the last draw */
    for (int v = 0; v < c->n_vars; v++)
        col0 += c->vars[v].n;
    histogram(out, "hist_final_dP", "Final |Delta P| over the runs", col0 + 4, "mm");
    histogram(out, "hist_m0_err", "Final m0 estimation error over the runs", col0 + 6, "kg");
    histogram(out, "hist_capture_time", "Time to capture over the runs", col0 + 3, "s");
    return 0;
}

/* A box plot per arm of arms.csv's metric m (campaign_stats.c), as the
 * histograms: NAME.gp, drawn by gnuplot into NAME.png. */
static void boxplot(const char *dir, int m, const char *title, const char *ylabel)
{
    const int col = 6 + m; /* arms.csv: run, arm, seed, exit, check, then the metrics */
    char *name = g_strdup_printf("box_%s", campaign_metric_name(m));
    char *path = g_strdup_printf("%s/%s.gp", dir, name);
    FILE *f = fopen(path, "w");
    if (f) {
        fprintf(f,
                "# %s: a box plot per arm over the draws, from arms.csv column %d (the box: quartiles, the\n"
                "# whiskers 1.5 interquartile ranges, the points beyond them). Remake %s.png: gnuplot %s.gp\n"
                "set datafile separator ','\n"
                "set terminal pngcairo size 800,480 font ',11'\n"
                "set output '%s.png'\n"
                "set title '%s'\nset ylabel '%s'\nset grid ytics\nset style fill solid 0.4\n"
                "set style data boxplot\nset xtics nomirror\n"
                "plot 'arms.csv' skip 1 using (1.0):%d:(0.5):2 lc rgb '#1f77b4' notitle\n",
                title, col, name, name, name, title, ylabel, col);
        fclose(f);
        draw(dir, name);
    }
    g_free(path);
    g_free(name);
}

/* campaign.txt (also printed: the table, per arm with arms, then the arms'
 * comparison, then the consistency table over every run), the consistency
 * table as CSV and Markdown, every run's estimates, and with arms arms.csv,
 * pairs.csv and the box plots. 0, or -1 when a file cannot be written. */
static int write_tables(const campaign_t *c, const campaign_result_t *res, const char *out)
{
    int rc = 0;
    long jobs = c->runs * campaign_n_arms(c);
    char *table = g_build_filename(out, "campaign.txt", NULL);
    FILE *t = fopen(table, "w");
    FILE *outs[2] = {stdout, t};
    for (int i = 0; i < 2; i++) {
        if (!outs[i])
            continue;
        campaign_print_table(c, res, jobs, outs[i]);
        campaign_print_arms(c, res, outs[i]);
        campaign_print_consistency(res, jobs, 0, outs[i]);
    }
    if (t)
        fclose(t);
    g_free(table);
    static const char *const names[] = {"estimator_consistency.csv", "estimator_consistency.md", "estimates.csv",
                                        "arms.csv", "pairs.csv"};
    for (int i = 0; i < (c->n_arms > 0 ? 5 : 3); i++) {
        char *path = g_build_filename(out, names[i], NULL);
        FILE *g = fopen(path, "w");
        if (!g) {
            fprintf(stderr, "hil-campaign: cannot write %s\n", path);
            rc = -1;
        } else {
            if (i == 0)
                campaign_write_consistency_csv(res, jobs, g);
            else if (i == 1)
                campaign_print_consistency(res, jobs, 1, g);
            else if (i == 2)
                campaign_write_estimates_csv(res, jobs, g);
            else if (i == 3)
                campaign_write_arms_csv(c, res, g);
            else
                campaign_write_pairs_csv(c, res, g);
            fclose(g);
        }
        g_free(path);
    }
    long with_summary = 0;
    for (long j = 0; j < jobs; j++)
        with_summary += res[j].ok;
    if (c->n_arms > 0 && with_summary) { /* --check-only: nothing to draw */
        boxplot(out, CAMPAIGN_M_TCAP, "Time to capture per arm", "s");
        boxplot(out, CAMPAIGN_M_FINAL_DP, "Final |Delta P| per arm", "mm");
        boxplot(out, CAMPAIGN_M_COST_DP, "Capture cost: integral of |Delta P| dt per arm", "mm s");
        boxplot(out, CAMPAIGN_M_CARRIER_PEAK, "Carrier rotation, peak, per arm", "deg");
        boxplot(out, CAMPAIGN_M_EFFORT_TAU, "Joint effort: integral of sum |tau| dt per arm", "N m s");
    }
    return rc;
}

int campaign_write_outputs(const campaign_t *c, const campaign_result_t *res, const char *out)
{
    int rc = write_results(c, res, out);
    if (write_tables(c, res, out) != 0)
        rc = -1;
    return rc;
}

int campaign_run(campaign_t *c, const campaign_run_opts_t *o)
{
    char *out = NULL;
    if (o->out) {
        out = g_strdup(o->out);
    } else {
        g_autoptr(GDateTime) now = g_date_time_new_now_utc();
        g_autofree char *stamp = g_date_time_format(now, "%Y%m%d-%H%M%S");
        out = g_strdup_printf("campaigns/%s-%d", stamp, (int)getpid());
    }
    char *scen_dir = g_build_filename(out, "scenarios", NULL);
    if (g_mkdir_with_parents(scen_dir, 0755) != 0) {
        fprintf(stderr, "hil-campaign: cannot create %s: %s\n", scen_dir, strerror(errno));
        g_free(scen_dir);
        g_free(out);
        return CAMPAIGN_EXIT_RUNTIME;
    }
    long jobs = c->runs * campaign_n_arms(c);
    if (o->task && (o->task_job < 0 || o->task_job >= jobs)) {
        fprintf(stderr, "hil-campaign: --task %ld: the campaign in %s has jobs 0..%ld\n", o->task_job, out, jobs - 1);
        g_free(scen_dir);
        g_free(out);
        return CAMPAIGN_EXIT_USAGE;
    }
    GError *err = NULL;
    /* the record of a campaign that launches (--report-only DIR and --resume read it) */
    if (!o->task && !o->resume && !o->report_only && !o->check_only && campaign_dir_save(c, out, "local", &err) != 0) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        g_error_free(err);
        g_free(scen_dir);
        g_free(out);
        return CAMPAIGN_EXIT_RUNTIME;
    }
    if (o->task) /* one job, alone in its Slurm task */
        c->parallel = 1;
    struct sigaction sa = {0};
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    char *bin = campaign_bin_dir();
    /* The pre-run check needs the set's hil-controller: without one, runs go unchecked. */
    char **probe = campaign_check_argv(c, c->scenario, bin, &err);
    int checked = probe != NULL;
    g_strfreev(probe);
    if (!checked && err) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        g_error_free(err);
        g_free(bin);
        g_free(scen_dir);
        g_free(out);
        return CAMPAIGN_EXIT_USAGE;
    }
    if (!checked)
        printf("hil-campaign: %s has no hil-controller: the runs' scenarios are not checked before launch\n", c->set);
    char *launch = g_build_filename(bin, "hil-launch", NULL);
    char *report = g_build_filename(bin, "hil-report", NULL);
    GString *at = g_string_new(NULL);
    for (int i = 0; i < c->n_times; i++)
        g_string_append_printf(at, "%s%g", i ? "," : "", c->times[i]);
    campaign_result_t *res = g_new0(campaign_result_t, jobs);
    for (long k = 0; k < jobs; k++) { /* not launched (yet): no exit status, no values */
        res[k].exit_code = -1;
        campaign_parse_summary(NULL, &res[k]);
    }
    run_ctx_t x = {.c = c,
                   .o = o,
                   .out = out,
                   .scen_dir = scen_dir,
                   .bin = bin,
                   .launch = launch,
                   .report = report,
                   .at = at->str,
                   .checked = checked,
                   .res = res,
                   .slots = g_new0(slot_t, c->parallel),
                   .jobs = jobs,
                   .rc = CAMPAIGN_EXIT_OK};
    if (o->task) {
        x.next = x.done = o->task_job;
        x.jobs = o->task_job + 1;
        char *job = campaign_job_name(c, o->task_job);
        printf("hil-campaign: job %ld (%s) of %s, into %s\n", o->task_job, job, c->path, out);
        g_free(job);
    } else {
        printf("hil-campaign: %ld runs of %s (set %s) x %d arm(s), %ld at a time, into %s\n", c->runs, c->scenario,
               c->set, campaign_n_arms(c), c->parallel, out);
    }
    fflush(stdout);
    run_all(&x);

    /* a task leaves its run and status: --report-only DIR aggregates them all, as a resumed campaign does */
    if (o->resume) {
        int arc = campaign_aggregate(c, out);
        if (arc != CAMPAIGN_EXIT_OK)
            x.rc = arc;
    } else if (!o->task) {
        if (campaign_write_outputs(c, res, out) != 0)
            x.rc = CAMPAIGN_EXIT_RUNTIME;
        printf("campaign: %s\n", out);
    }
    g_string_free(at, TRUE);
    g_free(res);
    g_free(x.slots);
    g_free(launch);
    g_free(report);
    g_free(bin);
    g_free(scen_dir);
    g_free(out);
    return x.rc;
}
