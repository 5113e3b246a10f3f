/* hil-campaign's Slurm backend (campaign/campaign_run.h): one job array
 * whose task J is `hil-campaign --task=J DIR`, the campaign's job J (draw
 * J / arms under arm J % arms) run exactly as the local backend runs it:
 * the same scenario, seed and command line, in lockstep, on an LCM URL of
 * its own (hil-launch --lcm-url auto: a port claimed atomically on its
 * node, launch/launch_claim.h, so that two tasks sharing a node never share
 * a port), into DIR/run-K/ on the shared path, with DIR/run-K.status.ini.
 * A job is a (draw, arm) and not a draw with all its arms: tasks are
 * smaller and even, a failed arm is run again alone, and the task index is
 * the job index the local backend and the files already use. */
#include "campaign/campaign_run.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

/* Slurm's default MaxArraySize is 1001 (task ids 0..1000): a campaign of
 * more jobs is submitted in arrays of this many, task T of the array with
 * offset O running job O + T. */
static const long kArrayChunk = 1000;

#define JOBS_FILE "slurm-jobs.txt"
#define SCRIPT "campaign.sbatch"

/* Run argv, its stdout into *out (g_free()); its exit status, or -1 when it
 * could not start (*out: why). */
static int run_capture(char **argv, char **out)
{
    gchar *o = NULL, *e = NULL;
    gint status = 0;
    GError *err = NULL;
    if (!g_spawn_sync(NULL, argv, NULL, G_SPAWN_SEARCH_PATH, NULL, NULL, &o, &e, &status, &err)) {
        *out = g_strdup(err->message);
        g_error_free(err);
        return -1;
    }
    if (e && *e)
        fputs(e, stderr);
    g_free(e);
    *out = o;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

/* Slurm job ids of the earlier submissions (DIR/slurm-jobs.txt: "ID OFFSET TASKS"). */
static gchar **earlier_jobs(const char *dir)
{
    g_autofree char *path = g_build_filename(dir, JOBS_FILE, NULL);
    g_autofree char *text = NULL;
    GPtrArray *ids = g_ptr_array_new();
    if (g_file_get_contents(path, &text, NULL, NULL)) {
        gchar **lines = g_strsplit(text, "\n", -1);
        for (gchar **l = lines; *l; l++) {
            char id[64];
            if (**l != '#' && sscanf(*l, "%63s", id) == 1)
                g_ptr_array_add(ids, g_strdup(id));
        }
        g_strfreev(lines);
    }
    g_ptr_array_add(ids, NULL);
    return (gchar **)g_ptr_array_free(ids, FALSE);
}

/* Job id's tasks still queued or running (squeue), 0 when none or squeue
 * no longer knows the job. */
static long tasks_alive(const char *id)
{
    char *argv[] = {(char *)"squeue",
                    (char *)"-h",
                    (char *)"-r",
                    (char *)"-o",
                    (char *)"%i",
                    (char *)"-t",
                    (char *)"PD,R,CG,CF,S,RQ,RS,RH,SO,ST",
                    (char *)"-j",
                    (char *)id,
                    NULL};
    char *out = NULL;
    int rc = run_capture(argv, &out);
    long n = 0;
    for (const char *p = out; rc == 0 && p && *p; p++)
        n += *p == '\n';
    g_free(out);
    return n;
}

/* "0-3,7,9-12" of the sorted values v[0..n). */
static char *ranges(const long *v, long n)
{
    GString *s = g_string_new(NULL);
    for (long i = 0; i < n;) {
        long k = i;
        while (k + 1 < n && v[k + 1] == v[k] + 1)
            k++;
        g_string_append_printf(s, "%s%ld", s->len ? "," : "", v[i]);
        if (k > i)
            g_string_append_printf(s, "-%ld", v[k]);
        i = k + 1;
    }
    return g_string_free(s, FALSE);
}

/* sbatch's directives take no quoting: paths with white space are refused. */
static int plain_path(const char *what, const char *p, GError **err)
{
    if (!strpbrk(p, " \t\n\"'\\"))
        return 0;
    g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL, "%s '%s': the Slurm backend takes paths without white space",
                what, p);
    return -1;
}

/* DIR/campaign.sbatch: task T runs job T + $HIL_JOB_OFFSET. */
static int write_script(const campaign_t *c, const char *dir, const char *root, const char *bin, GError **err)
{
    g_autofree char *path = g_build_filename(dir, SCRIPT, NULL);
    g_autofree char *text =
        g_strdup_printf("#!/bin/sh\n"
                        "# The Slurm job array of the campaign %s, written by hil-campaign --backend=slurm\n"
                        "# (campaign/campaign_slurm.c). Task T runs the campaign's job T + HIL_JOB_OFFSET\n"
                        "# (draw J / arms under arm J %% arms) as the local backend runs it; the arrays\n"
                        "# submitted so far and their tasks are in %s. Submitted as\n"
                        "#   sbatch --array=TASKS --export=ALL,HIL_JOB_OFFSET=O %s/%s\n"
                        "#SBATCH --job-name=hil-campaign\n"
                        "#SBATCH --chdir=%s\n"
                        "#SBATCH --output=%s/slurm/%%A_%%a.out\n"
                        "#SBATCH --ntasks=1\n"
                        "#SBATCH --cpus-per-task=1\n"
                        "export HIL_BIN=%s\n"
                        "exec %s/hil-campaign --task=\"$((SLURM_ARRAY_TASK_ID + ${HIL_JOB_OFFSET:-0}))\" %s\n",
                        c->path, JOBS_FILE, dir, SCRIPT, root, dir, bin, bin, dir);
    return g_file_set_contents(path, text, -1, err) ? 0 : -1;
}

/* sbatch the tasks t[0..n) (job offset + t[i]); the job id into *id. */
static int submit(const campaign_slurm_opts_t *o, const char *dir, long offset, const long *t, long n, char **id)
{
    g_autofree char *tasks = ranges(t, n);
    GPtrArray *argv = g_ptr_array_new_with_free_func(g_free);
    g_ptr_array_add(argv, g_strdup("sbatch"));
    g_ptr_array_add(argv, g_strdup("--parsable"));
    if (o->throttle > 0)
        g_ptr_array_add(argv, g_strdup_printf("--array=%s%%%ld", tasks, o->throttle));
    else
        g_ptr_array_add(argv, g_strdup_printf("--array=%s", tasks));
    g_ptr_array_add(argv, g_strdup_printf("--export=ALL,HIL_JOB_OFFSET=%ld", offset));
    gchar **extra = NULL;
    if (o->sbatch_args && *o->sbatch_args && !g_shell_parse_argv(o->sbatch_args, NULL, &extra, NULL)) {
        fprintf(stderr, "hil-campaign: --sbatch-args '%s': not arguments a shell can split\n", o->sbatch_args);
        g_ptr_array_free(argv, TRUE);
        return CAMPAIGN_EXIT_USAGE;
    }
    for (gchar **e = extra; e && *e; e++)
        g_ptr_array_add(argv, g_strdup(*e));
    g_strfreev(extra);
    g_ptr_array_add(argv, g_build_filename(dir, SCRIPT, NULL));
    g_ptr_array_add(argv, NULL);
    char *out = NULL;
    int rc = run_capture((char **)argv->pdata, &out);
    g_ptr_array_free(argv, TRUE);
    if (rc != 0) {
        fprintf(stderr, "hil-campaign: sbatch %s (exit %d)\n", rc < 0 ? out : "refused the array", rc);
        g_free(out);
        return CAMPAIGN_EXIT_RUNTIME;
    }
    *id = g_strdup(g_strstrip(out));
    char *semi = strchr(*id, ';'); /* "ID;CLUSTER" */
    if (semi)
        *semi = 0;
    g_free(out);
    g_autofree char *path = g_build_filename(dir, JOBS_FILE, NULL);
    FILE *f = fopen(path, "a");
    if (f) {
        fprintf(f, "%s %ld %s\n", *id, offset, tasks);
        fclose(f);
    }
    printf("hil-campaign: Slurm array %s: %ld task(s) %s, job offset %ld\n", *id, n, tasks, offset);
    return CAMPAIGN_EXIT_OK;
}

int campaign_slurm_submit(campaign_t *c, const campaign_slurm_opts_t *o)
{
    g_autofree char *dir = g_canonicalize_filename(o->dir, NULL);
    g_autofree char *root = g_get_current_dir();
    g_autofree char *bin0 = campaign_bin_dir();
    g_autofree char *bin = g_canonicalize_filename(bin0, NULL);
    g_autofree char *logs = g_build_filename(dir, "slurm", NULL);
    GError *err = NULL;
    g_autofree char *sbatch = g_find_program_in_path("sbatch");
    if (!sbatch) {
        fprintf(stderr, "hil-campaign: --backend=slurm: no sbatch on PATH (Debian: slurm-client, in slurm-wlm)\n");
        return CAMPAIGN_EXIT_USAGE;
    }
    if (plain_path("campaign directory", dir, &err) || plain_path("current directory", root, &err) ||
        plain_path("executables' directory", bin, &err)) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        g_error_free(err);
        return CAMPAIGN_EXIT_USAGE;
    }
    if (g_mkdir_with_parents(logs, 0755) != 0) {
        fprintf(stderr, "hil-campaign: cannot create %s: %s\n", logs, g_strerror(errno));
        return CAMPAIGN_EXIT_RUNTIME;
    }
    /* a rerun fills in what is missing: never beside a task of the same job */
    gchar **ids = earlier_jobs(dir);
    for (gchar **id = ids; *id; id++) {
        long n = tasks_alive(*id);
        if (n > 0) {
            fprintf(stderr,
                    "hil-campaign: %s: Slurm job %s still has %ld task(s) queued or running (squeue -j %s): wait "
                    "for it or scancel it, then run again\n",
                    dir, *id, n, *id);
            g_strfreev(ids);
            return CAMPAIGN_EXIT_RUNTIME;
        }
    }
    g_strfreev(ids);
    if (campaign_dir_save(c, dir, "slurm", &err) != 0 || write_script(c, dir, root, bin, &err) != 0) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        g_error_free(err);
        return CAMPAIGN_EXIT_RUNTIME;
    }
    long jobs = c->runs * campaign_n_arms(c), todo = 0;
    long *t = g_new(long, jobs);
    GPtrArray *submitted = g_ptr_array_new_with_free_func(g_free);
    int rc = CAMPAIGN_EXIT_OK;
    for (long base = 0; base < jobs && rc == CAMPAIGN_EXIT_OK; base += kArrayChunk) {
        long n = 0;
        for (long j = base; j < jobs && j < base + kArrayChunk; j++) {
            campaign_result_t r = {0};
            char *job = campaign_job_name(c, j);
            if (campaign_status_read(dir, job, &r) != 1) /* missing or failed */
                t[n++] = j - base;
            g_free(job);
        }
        char *id = NULL;
        if (n && (rc = submit(o, dir, base, t, n, &id)) == CAMPAIGN_EXIT_OK)
            g_ptr_array_add(submitted, id);
        todo += n;
    }
    g_free(t);
    printf("hil-campaign: %ld of %ld job(s) of %s submitted (the others complete), into %s\n", todo, jobs, c->path,
           dir);
    if (rc == CAMPAIGN_EXIT_OK && !o->wait)
        printf("hil-campaign: when the array has ended: hil-campaign --report-only %s (the tables), "
               "hil-campaign --resume %s (what failed or is missing)\n",
               dir, dir);
    fflush(stdout);
    if (rc == CAMPAIGN_EXIT_OK && o->wait) {
        /* squeue each second at first (a short array's end seen soon),
         * then each 15 s (a cluster's controller spared) */
        long polls = 0;
        for (guint i = 0; i < submitted->len; i++)
            while (tasks_alive(g_ptr_array_index(submitted, i)) > 0)
                g_usleep((polls++ < 60 ? 1 : 15) * G_USEC_PER_SEC);
        rc = campaign_aggregate(c, dir);
    }
    g_ptr_array_free(submitted, TRUE);
    return rc;
}
