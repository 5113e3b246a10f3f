/* The campaign directory (campaign/campaign_run.h): the record of a
 * launched campaign, each job's status file, and the aggregate of what the
 * jobs left (--report-only DIR), whichever backend ran them. */
#include "campaign/campaign_run.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#define RECORD "campaign-record.ini"
#define COPY "campaign.ini"

char *campaign_bin_dir(void)
{
    const char *env = g_getenv("HIL_BIN");
    if (env && *env)
        return g_strdup(env);
    char *exe = g_file_read_link("/proc/self/exe", NULL);
    char *dir = exe ? g_path_get_dirname(exe) : g_strdup(".");
    g_free(exe);
    return dir;
}

char *campaign_job_name(const campaign_t *c, long j)
{
    int na = campaign_n_arms(c);
    if (c->n_arms <= 0)
        return g_strdup_printf("run-%04ld", j);
    return g_strdup_printf("run-%04ld-%s", j / na, c->arms[j % na].name);
}

int campaign_dir_save(const campaign_t *c, const char *dir, const char *backend, GError **err)
{
    g_autofree char *text = NULL;
    gsize len = 0;
    if (!g_file_get_contents(c->path, &text, &len, err))
        return -1;
    g_autofree char *copy = g_build_filename(dir, COPY, NULL);
    g_autofree char *old = NULL;
    gsize old_len = 0;
    if (g_file_get_contents(copy, &old, &old_len, NULL) && (old_len != len || memcmp(old, text, len) != 0)) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_EXIST,
                    "%s holds another campaign (its %s differs from %s): give a new directory", dir, COPY, c->path);
        return -1;
    }
    if (!old && !g_file_set_contents(copy, text, (gssize)len, err))
        return -1;
    g_autofree char *cwd = g_get_current_dir();
    GKeyFile *kf = g_key_file_new();
    g_key_file_set_comment(kf, NULL, NULL,
                           " hil-campaign's record of this campaign (campaign/campaign_run.h): hil-campaign\n"
                           " --report-only DIR and --resume DIR read it; campaign.ini is the file as launched",
                           NULL);
    g_key_file_set_string(kf, "record", "file", c->path);
    g_key_file_set_string(kf, "record", "root", cwd);
    g_key_file_set_int64(kf, "record", "runs", c->runs);
    g_key_file_set_int64(kf, "record", "parallel", c->parallel);
    g_key_file_set_string(kf, "record", "backend", backend);
    g_autofree char *rec = g_build_filename(dir, RECORD, NULL);
    int rc = g_key_file_save_to_file(kf, rec, err) ? 0 : -1;
    g_key_file_free(kf);
    return rc;
}

campaign_t *campaign_dir_load(const char *dir, char **abs_dir, char **backend, GError **err)
{
    g_autofree char *abs = g_canonicalize_filename(dir, NULL);
    g_autofree char *rec = g_build_filename(abs, RECORD, NULL);
    GKeyFile *kf = g_key_file_new();
    campaign_t *c = NULL;
    if (!g_key_file_load_from_file(kf, rec, G_KEY_FILE_NONE, err)) {
        g_prefix_error(err, "%s: not a campaign directory (no readable %s): ", dir, RECORD);
        g_key_file_free(kf);
        return NULL;
    }
    GError *e = NULL;
    g_autofree char *file = g_key_file_get_string(kf, "record", "file", &e);
    g_autofree char *root = e ? NULL : g_key_file_get_string(kf, "record", "root", &e);
    g_autofree char *be = e ? NULL : g_key_file_get_string(kf, "record", "backend", &e);
    gint64 runs = e ? 0 : g_key_file_get_int64(kf, "record", "runs", &e);
    gint64 parallel = e ? 0 : g_key_file_get_int64(kf, "record", "parallel", &e);
    g_key_file_free(kf);
    if (e) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL, "%s: %s", rec, e->message);
        g_error_free(e);
        return NULL;
    }
    if (runs < 1 || parallel < 1 || parallel > 64) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL, "%s: [record] runs >= 1 and parallel 1..64 expected", rec);
        return NULL;
    }
    if (chdir(root) != 0) {
        g_set_error(err, G_FILE_ERROR, g_file_error_from_errno(errno), "%s: [record] root %s: %s", rec, root,
                    g_strerror(errno));
        return NULL;
    }
    g_autofree char *copy = g_build_filename(abs, COPY, NULL);
    c = campaign_load(copy, err);
    if (!c)
        return NULL;
    /* its name as launched: the tables say the same whoever aggregates */
    g_free(c->path);
    c->path = g_steal_pointer(&file);
    c->runs = runs;
    c->parallel = parallel;
    if (abs_dir)
        *abs_dir = g_steal_pointer(&abs);
    if (backend)
        *backend = g_steal_pointer(&be);
    return c;
}

void campaign_status_write(const char *dir, const char *job, const campaign_result_t *r, int complete)
{
    GKeyFile *kf = g_key_file_new();
    g_key_file_set_string(kf, "job", "check", campaign_check_name(r->check));
    g_key_file_set_string(kf, "job", "why", r->why);
    g_key_file_set_integer(kf, "job", "launcher_exit", r->exit_code);
    g_key_file_set_integer(kf, "job", "complete", complete);
    g_autofree char *path = g_strdup_printf("%s/%s.status.ini", dir, job);
    GError *err = NULL;
    gsize len = 0;
    g_autofree char *text = g_key_file_to_data(kf, &len, NULL);
    /* atomic (a reader sees the old one or this: a file of its own, renamed), not synced (a job whose
     * status a crash lost is run again; no fsync per job on a shared file system) */
    g_autofree char *tmp = g_strdup_printf("%s.%d.tmp", path, (int)getpid());
    if (!g_file_set_contents_full(tmp, text, (gssize)len, G_FILE_SET_CONTENTS_NONE, 0644, &err)) {
        fprintf(stderr, "hil-campaign: %s\n", err->message);
        g_error_free(err);
    } else if (g_rename(tmp, path) != 0) {
        fprintf(stderr, "hil-campaign: cannot rename %s to %s: %s\n", tmp, path, g_strerror(errno));
        g_unlink(tmp);
    }
    g_key_file_free(kf);
}

int campaign_status_read(const char *dir, const char *job, campaign_result_t *r)
{
    g_autofree char *path = g_strdup_printf("%s/%s.status.ini", dir, job);
    GKeyFile *kf = g_key_file_new();
    int rc = -1;
    if (g_key_file_load_from_file(kf, path, G_KEY_FILE_NONE, NULL)) {
        g_autofree char *check = g_key_file_get_string(kf, "job", "check", NULL);
        g_autofree char *why = g_key_file_get_string(kf, "job", "why", NULL);
        r->check = CAMPAIGN_CHECK_NONE;
        for (int v = CAMPAIGN_CHECK_NONE; v <= CAMPAIGN_CHECK_ERROR; v++)
            if (check && strcmp(check, campaign_check_name((campaign_check_t)v)) == 0)
                r->check = (campaign_check_t)v;
        g_strlcpy(r->why, why ? why : "", sizeof r->why);
        r->exit_code = g_key_file_get_integer(kf, "job", "launcher_exit", NULL);
        rc = g_key_file_get_integer(kf, "job", "complete", NULL) == 1;
    }
    g_key_file_free(kf);
    return rc;
}

int campaign_aggregate(campaign_t *c, const char *dir)
{
    long jobs = c->runs * campaign_n_arms(c), missing = 0, failed = 0;
    campaign_result_t *res = g_new0(campaign_result_t, jobs);
    GString *todo = g_string_new(NULL);
    for (long j = 0; j < jobs; j++) {
        campaign_result_t *r = &res[j];
        r->exit_code = -1;
        campaign_parse_summary(NULL, r);
        char *job = campaign_job_name(c, j);
        int st = campaign_status_read(dir, job, r);
        /* a launched job's summary, as the launching campaign reads it */
        g_autofree char *json = g_strdup_printf("%s/%s.json", dir, job);
        g_autofree char *text = NULL;
        if (st >= 0 && (r->check == CAMPAIGN_CHECK_OK || r->check == CAMPAIGN_CHECK_NONE) &&
            g_file_get_contents(json, &text, NULL, NULL))
            campaign_parse_summary(text, r);
        if (st != 1) {
            missing += st < 0;
            failed += st == 0;
            g_string_append_printf(todo, " %s", job);
        }
        g_free(job);
    }
    int rc = CAMPAIGN_EXIT_OK;
    if (missing || failed) {
        fprintf(stderr,
                "hil-campaign: %s: %ld of %ld jobs without a result (%ld never ended, %ld failed):%s\n"
                "hil-campaign: the tables below lack them; hil-campaign --resume %s runs them again\n",
                dir, missing + failed, jobs, missing, failed, todo->str, dir);
        rc = CAMPAIGN_EXIT_RUNTIME;
    }
    if (campaign_write_outputs(c, res, dir) != 0)
        rc = CAMPAIGN_EXIT_RUNTIME;
    printf("campaign: %s\n", dir);
    g_string_free(todo, TRUE);
    g_free(res);
    return rc;
}
