/* hil-campaign's campaign directory and Slurm backend without a cluster
 * (campaign/campaign_run.h; the backend on a real one-node cluster, the
 * runs and tables against the local backend's: make check-slurm,
 * tools/check-slurm.sh): the record read back from another directory with
 * the same draws, another campaign refused in a used directory, the job
 * status round trip over random texts, and the submission of exactly the
 * jobs not complete, over random campaigns and random states, through
 * stand-in sbatch and squeue commands that record what they are asked. */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "campaign/campaign_run.h"
#include "testproc.h"
#include "testrand.h"

static char *write_file(const char *dir, const char *name, const char *text)
{
    char *p = g_build_filename(dir, name, NULL);
    ck_assert(g_file_set_contents(p, text, -1, NULL));
    return p;
}

/* A campaign of runs draws under arms arms of the capture set (its hil-controller takes --fixed-nominal). */
static char *campaign_text(long runs, int arms, uint64_t seed)
{
    GString *s = g_string_new(NULL);
    g_string_append_printf(s,
                           "[campaign]\nscenario = config/scenario/paper.ini\nset = capture\nruns = %ld\n"
                           "parallel = 2\nseed = %" G_GUINT64_FORMAT "\ntimes = 10\n[vary]\n"
                           "truth.m0 = uniform 560 740\nnominal.m0 = truth.m0 * uniform 0.8 1.2\n",
                           runs, seed);
    for (int a = 0; a < arms; a++)
        g_string_append_printf(s, "[arm a%d]\nargs.hil-controller = --fixed-nominal\n", a);
    return g_string_free(s, FALSE);
}

START_TEST(record_reads_back_from_anywhere_with_the_same_draws)
{
    char *root = g_get_current_dir();
    char *dir = tp_dir_new("hil-slurm-rec");
    char *text = campaign_text(7, 0, 5);
    char *path = write_file(dir, "c.ini", text);
    GError *err = NULL;
    campaign_t *c = campaign_load(path, &err);
    ck_assert_msg(c, "%s", err ? err->message : "");
    c->runs = 9; /* --runs given */
    char *cdir = g_build_filename(dir, "camp", NULL);
    ck_assert_int_eq(g_mkdir(cdir, 0755), 0);
    ck_assert_int_eq(campaign_dir_save(c, cdir, "slurm", &err), 0);
    /* from elsewhere, by a relative name: back in the root, the file's name as given */
    ck_assert_int_eq(chdir(dir), 0);
    char *abs = NULL, *backend = NULL;
    campaign_t *d = campaign_dir_load("camp", &abs, &backend, &err);
    ck_assert_msg(d, "%s", err ? err->message : "");
    char *now = g_get_current_dir();
    ck_assert_str_eq(now, root);
    ck_assert_str_eq(abs, cdir);
    ck_assert_str_eq(backend, "slurm");
    ck_assert_str_eq(d->path, path);
    ck_assert_int_eq(d->runs, 9);
    ck_assert_int_eq(d->parallel, 2);
    for (long k = 0; k < 9; k++) {
        double a[CAMPAIGN_MAX_COMPONENTS][CAMPAIGN_MAX_COMPONENTS], b[CAMPAIGN_MAX_COMPONENTS][CAMPAIGN_MAX_COMPONENTS];
        campaign_draw(c, k, a);
        campaign_draw(d, k, b);
        ck_assert(a[0][0] == b[0][0] && a[1][0] == b[1][0]);
    }
    /* the same text again (a rerun, more runs): taken; another campaign's: refused, naming the directory */
    c->runs = 12;
    ck_assert_int_eq(campaign_dir_save(c, cdir, "slurm", &err), 0);
    char *other = campaign_text(7, 0, 6);
    char *opath = write_file(dir, "other.ini", other);
    campaign_t *o = campaign_load(opath, &err);
    ck_assert_msg(o, "%s", err ? err->message : "");
    ck_assert_int_eq(campaign_dir_save(o, cdir, "slurm", &err), -1);
    ck_assert_msg(err && strstr(err->message, "holds another campaign") && strstr(err->message, cdir), "%s",
                  err ? err->message : "no error");
    g_clear_error(&err);
    /* no record: the directory named */
    ck_assert_ptr_null(campaign_dir_load(dir, NULL, NULL, &err));
    ck_assert_msg(err && strstr(err->message, "not a campaign directory"), "%s", err ? err->message : "");
    g_clear_error(&err);
    campaign_destroy(c);
    campaign_destroy(d);
    campaign_destroy(o);
    g_free(now);
    g_free(abs);
    g_free(backend);
    g_free(other);
    g_free(opath);
    g_free(text);
    g_free(path);
    g_free(cdir);
    g_free(root);
    tp_tree_remove(dir);
    g_free(dir);
}
END_TEST

/* Property: whatever a job's check, sentence (quotes, '=', newlines,
 * brackets, UTF-8), launcher exit and completeness, its status file reads
 * back the same; no file reads as never ended. */
START_TEST(status_round_trip)
{
    char *dir = tp_dir_new("hil-slurm-status");
    static const char alphabet[] = "ab =;#[]\"'\\\n\tx\xc3\xa9z0";
    rng_seed(21);
    for (int i = 0; i < 300; i++) {
        campaign_result_t r = {0}, back = {0};
        r.check = (campaign_check_t)(int)((rnd() + 1) * 2) % 4;
        int n = (int)((rnd() + 1) * 40);
        for (int k = 0; k < n; k++) {
            char ch = alphabet[(int)((rnd() + 1) / 2 * (sizeof alphabet - 1)) % (int)(sizeof alphabet - 1)];
            r.why[k] = ch;
        }
        r.why[n] = 0;
        if (!g_utf8_validate(r.why, -1, NULL)) /* a cut two-byte character: drop the text */
            r.why[0] = 0;
        r.exit_code = (int)(rnd() * 200);
        int complete = rnd() > 0;
        campaign_status_write(dir, "run-0007", &r, complete);
        ck_assert_int_eq(campaign_status_read(dir, "run-0007", &back), complete);
        ck_assert_int_eq(back.check, r.check);
        ck_assert_str_eq(back.why, r.why);
        ck_assert_int_eq(back.exit_code, r.exit_code);
    }
    campaign_result_t none = {0};
    ck_assert_int_eq(campaign_status_read(dir, "run-0008", &none), -1);
    tp_dir_remove(dir);
}
END_TEST

/* Stand-ins for sbatch (each call's arguments as a line into CALLS, a job
 * id out) and squeue (ALIVE's lines out: a job's live tasks). */
static void fake_slurm(const char *bin, const char *calls, const char *alive)
{
    g_autofree char *sb =
        g_strdup_printf("#!/bin/sh\necho \"$*\" >>%s\nn=$(wc -l <%s)\necho $((100 + n))\n", calls, calls);
    g_autofree char *sq = g_strdup_printf("#!/bin/sh\ncat %s 2>/dev/null\n", alive);
    g_autofree char *p1 = write_file(bin, "sbatch", sb);
    g_autofree char *p2 = write_file(bin, "squeue", sq);
    ck_assert_int_eq(g_chmod(p1, 0755), 0);
    ck_assert_int_eq(g_chmod(p2, 0755), 0);
}

/* Each --array=LIST[%N] with its HIL_JOB_OFFSET in calls: the jobs they
 * name counted into seen[0..jobs). The task ids stay within Slurm's
 * default MaxArraySize (0..1000); with throttle each array has %throttle;
 * extra (--sbatch-args) is in each call. */
static void count_submitted(const char *calls, long jobs, long throttle, const char *extra, int *seen)
{
    g_autofree char *text = NULL;
    ck_assert(g_file_get_contents(calls, &text, NULL, NULL));
    gchar **lines = g_strsplit(text, "\n", -1);
    for (gchar **l = lines; *l && **l; l++) {
        const char *arr = strstr(*l, "--array="), *off = strstr(*l, "HIL_JOB_OFFSET=");
        ck_assert_msg(arr && off && strstr(*l, "--parsable") && strstr(*l, "campaign.sbatch"), "%s", *l);
        ck_assert_msg(!extra || strstr(*l, extra), "%s: without --sbatch-args' %s", *l, extra);
        long offset = atol(off + strlen("HIL_JOB_OFFSET="));
        g_autofree char *list = g_strndup(arr + 8, strcspn(arr + 8, " %"));
        const char *pct = arr + 8 + strlen(list);
        if (throttle > 0)
            ck_assert_int_eq(atol(pct + 1), throttle);
        else
            ck_assert_int_ne(*pct, '%');
        gchar **parts = g_strsplit(list, ",", -1);
        for (gchar **p = parts; *p; p++) {
            long a = 0, b = 0;
            if (sscanf(*p, "%ld-%ld", &a, &b) != 2)
                b = a = atol(*p);
            ck_assert(a <= b && a >= 0 && b <= 1000);
            for (long t = a; t <= b; t++) {
                ck_assert_int_lt(offset + t, jobs);
                seen[offset + t]++;
            }
        }
        g_strfreev(parts);
    }
    g_strfreev(lines);
}

/* Property: over random campaigns (1 to 60 draws and 0 to 3 arms, and
 * 340 draws under 3 arms: 1020 jobs, two arrays) with random jobs complete, failed or never
 * run, the submission asks for each job not complete exactly once and for
 * no complete one; a rerun after all are complete asks for nothing; a job
 * still alive in Slurm stops the submission. */
START_TEST(submits_exactly_the_jobs_not_complete)
{
    char *dir = tp_dir_new("hil-slurm-submit");
    char *bin = g_build_filename(dir, "bin", NULL);
    ck_assert_int_eq(g_mkdir(bin, 0755), 0);
    char *calls = g_build_filename(dir, "calls", NULL), *alive = g_build_filename(dir, "alive", NULL);
    fake_slurm(bin, calls, alive);
    char *path_env = g_strdup_printf("%s:%s", bin, g_getenv("PATH"));
    g_setenv("PATH", path_env, TRUE);
    rng_seed(4);
    for (int trial = 0; trial < 8; trial++) {
        long runs = trial == 0 ? 1 : trial == 1 ? 340 : 1 + (long)((rnd() + 1) / 2 * 60);
        int arms = trial == 1 ? 3 : (int)((rnd() + 1) * 1.5) % 4;
        long throttle = trial % 3 == 2 ? 1 + (long)((rnd() + 1) * 5) : 0;
        char *name = g_strdup_printf("c%d.ini", trial);
        char *text = campaign_text(runs, arms, (uint64_t)trial + 1);
        char *path = write_file(dir, name, text);
        GError *err = NULL;
        campaign_t *c = campaign_load(path, &err);
        ck_assert_msg(c, "%s", err ? err->message : "");
        long jobs = runs * campaign_n_arms(c);
        char *cdir = g_strdup_printf("%s/camp%d", dir, trial);
        ck_assert_int_eq(g_mkdir(cdir, 0755), 0);
        int *state = g_new0(int, jobs); /* 0 never ran, 1 complete, 2 failed */
        for (long j = 0; j < jobs; j++) {
            double u = rnd();
            state[j] = trial == 0 ? 0 : u < -0.2 ? 1 : u < 0.4 ? 0 : 2;
            if (state[j]) {
                campaign_result_t r = {.check = CAMPAIGN_CHECK_OK, .exit_code = 0};
                char *job = campaign_job_name(c, j);
                campaign_status_write(cdir, job, &r, state[j] == 1);
                g_free(job);
            }
        }
        g_unlink(calls);
        const char *extra = trial % 2 ? "--partition=sim --time=5" : NULL;
        campaign_slurm_opts_t o = {.dir = cdir, .throttle = throttle, .sbatch_args = extra};
        ck_assert_int_eq(campaign_slurm_submit(c, &o), CAMPAIGN_EXIT_OK);
        int *seen = g_new0(int, jobs);
        long want = 0;
        for (long j = 0; j < jobs; j++)
            want += state[j] != 1;
        if (want)
            count_submitted(calls, jobs, throttle, extra, seen);
        else
            ck_assert(!g_file_test(calls, G_FILE_TEST_EXISTS));
        for (long j = 0; j < jobs; j++)
            ck_assert_msg(seen[j] == (state[j] != 1), "trial %d job %ld (state %d) submitted %d times", trial, j,
                          state[j], seen[j]);
        /* the script names the directory and runs the task's job */
        char *script = g_build_filename(cdir, "campaign.sbatch", NULL);
        char *st = NULL;
        ck_assert(g_file_get_contents(script, &st, NULL, NULL));
        ck_assert(strstr(st, "--task=\"$((SLURM_ARRAY_TASK_ID + ${HIL_JOB_OFFSET:-0}))\""));
        ck_assert(strstr(st, cdir));
        /* every job complete now: nothing submitted */
        for (long j = 0; j < jobs; j++) {
            campaign_result_t r = {.check = CAMPAIGN_CHECK_OK};
            char *job = campaign_job_name(c, j);
            campaign_status_write(cdir, job, &r, 1);
            g_free(job);
        }
        g_unlink(calls);
        ck_assert_int_eq(campaign_slurm_submit(c, &o), CAMPAIGN_EXIT_OK);
        ck_assert(!g_file_test(calls, G_FILE_TEST_EXISTS));
        /* an earlier array with a live task: refused before sbatch */
        if (want) {
            char *one = write_file(dir, "alive", "101_3\n");
            g_unlink(calls);
            ck_assert_int_eq(campaign_slurm_submit(c, &o), CAMPAIGN_EXIT_RUNTIME);
            ck_assert(!g_file_test(calls, G_FILE_TEST_EXISTS));
            g_unlink(one);
            g_free(one);
        }
        g_free(st);
        g_free(script);
        g_free(seen);
        g_free(state);
        g_free(cdir);
        campaign_destroy(c);
        g_free(path);
        g_free(text);
        g_free(name);
    }
    g_free(path_env);
    g_free(calls);
    g_free(alive);
    g_free(bin);
    tp_tree_remove(dir);
    g_free(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("slurm");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, record_reads_back_from_anywhere_with_the_same_draws);
    tcase_add_test(tc, status_round_trip);
    tcase_add_test(tc, submits_exactly_the_jobs_not_complete);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
