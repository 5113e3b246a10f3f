/* The run directory hil-launch writes (launch/launch_rundir.h). */
#include "launch/launch_rundir.h"

#include <errno.h>
#include <fcntl.h>
#include <glib/gstdio.h>
#include <string.h>
#include <unistd.h>

char *launch_rundir_open(const char *given, GError **err)
{
    if (!given) {
        GDateTime *now = g_date_time_new_now_utc();
        char *dir = launch_run_dir_create("runs", now, err);
        g_date_time_unref(now);
        return dir;
    }
    if (g_mkdir_with_parents(given, 0755) != 0 || g_file_test(given, G_FILE_TEST_IS_DIR) == 0) {
        g_set_error(err, HIL_SET_ERROR, 0, "--run-dir %s: cannot create it", given);
        return NULL;
    }
    char *m = g_build_filename(given, "manifest.ini", NULL);
    int used = g_file_test(m, G_FILE_TEST_EXISTS);
    g_free(m);
    if (used) {
        g_set_error(err, HIL_SET_ERROR, 0, "--run-dir %s: holds a run already (manifest.ini)", given);
        return NULL;
    }
    return g_strdup(given);
}

launch_sink_t *launch_rundir_open_logs(const char *run_dir, launch_child_t *c, int n)
{
    char *logs = g_build_filename(run_dir, "logs", NULL);
    g_mkdir_with_parents(logs, 0755);
    char *cl = g_build_filename(run_dir, "launch.log", NULL);
    launch_sink_t *console = launch_sink_open(cl);
    g_free(cl);
    for (int i = 0; i < n; i++) {
        if (!c[i].p->selected)
            continue;
        char *lp = g_strdup_printf("%s/%s.log", logs, c[i].p->name);
        c[i].log = launch_sink_open(lp);
        g_free(lp);
    }
    g_free(logs);
    return console;
}

int launch_rundir_reserve(const char *run_dir, int n_logs, GError **err)
{
    char *path = g_build_filename(run_dir, "space.reserve", NULL);
    off_t size = (off_t)LAUNCH_MANIFEST_ROOM + (off_t)(n_logs + 1) * (LAUNCH_SINK_HELD_MAX + 256);
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    int rc = fd < 0 ? errno : posix_fallocate(fd, 0, size);
    if (fd >= 0)
        close(fd);
    if (rc != 0) {
        g_unlink(path);
        g_set_error(err, HIL_SET_ERROR, 0, "%s: cannot take %ld KiB for the end of the run: %s", run_dir,
                    (long)(size / 1024), g_strerror(rc));
    }
    g_free(path);
    return rc ? -1 : 0;
}

void launch_rundir_unreserve(const char *run_dir)
{
    char *path = g_build_filename(run_dir, "space.reserve", NULL);
    g_unlink(path);
    g_free(path);
}

char **launch_rundir_copy_configs(const char *run_dir, const hil_set_t *set, const launch_child_t *c, int n)
{
    GPtrArray *warn = g_ptr_array_new();
    GError *e = NULL;
    if (launch_copy_file(run_dir, set->path, &e) < 0) {
        g_ptr_array_add(warn, g_strdup(e->message));
        g_clear_error(&e);
    }
    for (int i = 0; i < n; i++)
        if (c[i].p->selected && launch_copy_configs(run_dir, c[i].argv + 1, &e) < 0) {
            g_ptr_array_add(warn, g_strdup(e->message));
            g_clear_error(&e);
        }
    g_ptr_array_add(warn, NULL);
    return (char **)g_ptr_array_free(warn, FALSE);
}

/* cmd's stdout, stripped, or "unknown" if it fails. */
static char *run_cmd(const char *cmd)
{
    char *out = NULL;
    int st = 0;
    if (!g_spawn_command_line_sync(cmd, &out, NULL, &st, NULL) || !g_spawn_check_wait_status(st, NULL)) {
        g_free(out);
        return g_strdup("unknown");
    }
    return g_strstrip(out);
}

static void manifest_process(GKeyFile *kf, const launch_child_t *c)
{
    char *g = g_strconcat("process ", c->p->name, NULL);
    char *cmd = g_strjoinv(" ", c->argv);
    g_key_file_set_string(kf, g, "argv", cmd);
    g_key_file_set_string_list(kf, g, "env", (const char *const *)c->p->env, g_strv_length(c->p->env));
    GString *pids = g_string_new(NULL);
    for (guint k = 0; k < c->pids->len; k++)
        g_string_append_printf(pids, "%s%d", k ? ";" : "", (int)g_array_index(c->pids, GPid, k));
    g_key_file_set_string(kf, g, "pids", pids->str);
    g_key_file_set_integer(kf, g, "restarts", c->restarts);
    const char *st = c->state == LAUNCH_CHILD_SKIPPED   ? "not started"
                     : c->state == LAUNCH_CHILD_PENDING ? "not started"
                                                        : NULL;
    char *how = st                                 ? g_strdup(st)
                : c->state == LAUNCH_CHILD_RUNNING ? g_strdup("running")
                                                   : launch_child_describe_status(c->status);
    g_key_file_set_string(kf, g, "status", how);
    if (c->w.first_hb_us) {
        g_key_file_set_double(kf, g, "first_heartbeat_s", (double)(c->w.first_hb_us - c->w.started_us) * 1e-6);
        g_key_file_set_int64(kf, g, "rejects", c->rejects);
        g_key_file_set_int64(kf, g, "msgs_in", c->msgs_in);
        g_key_file_set_int64(kf, g, "msgs_out", c->msgs_out);
    }
    if (c->rss_first_kib) {
        g_key_file_set_int64(kf, g, "rss_first_kib", c->rss_first_kib);
        g_key_file_set_int64(kf, g, "rss_warm_kib", c->rss_warm_kib);
        g_key_file_set_int64(kf, g, "rss_last_kib", c->rss_last_kib);
        g_key_file_set_int64(kf, g, "rss_max_kib", c->rss_max_kib);
    }
    g_free(how);
    g_string_free(pids, TRUE);
    g_free(cmd);
    g_free(g);
}

int launch_rundir_write_manifest(const char *run_dir, const launch_manifest_t *m, GError **err)
{
    GKeyFile *kf = g_key_file_new();
    char *git = run_cmd("git rev-parse HEAD");
    char *dirty = run_cmd("git status --porcelain --untracked-files=no");
    char *pkgs = run_cmd("dpkg-query -W -f=${Package}=${Version}; liblcm-dev liblcm-bin libode-dev libopencv-dev "
                         "libapriltag-dev libosmesa6-dev libeigen3-dev libglib2.0-dev check");
    g_key_file_set_string(kf, "run", "set", m->set->name);
    g_key_file_set_string(kf, "run", "set_file", m->set->path);
    g_key_file_set_string(kf, "run", "description", m->set->description);
    g_key_file_set_string(kf, "run", "mode", m->vars->clock);
    g_key_file_set_int64(kf, "run", "seed", m->seed);
    g_key_file_set_string(kf, "run", "scenario", m->vars->scenario);
    g_key_file_set_string(kf, "run", "duration", m->duration_arg);
    g_key_file_set_string(kf, "run", "until", m->until ? m->until : "duration");
    g_key_file_set_string(kf, "run", "lcm_url", m->url);
    g_key_file_set_string(kf, "run", "lanes", m->lanes ? "on" : "off");
    g_key_file_set_string(kf, "run", "auth", m->auth ? "on" : "off");
    if (m->auth)
        g_key_file_set_string(kf, "run", "key_file", m->key_file);
    char run_hex[17];
    g_snprintf(run_hex, sizeof run_hex, "%016" G_GINT64_MODIFIER "x", m->run_id);
    g_key_file_set_string(kf, "run", "run_id", m->run_id ? run_hex : "none");
    g_key_file_set_string(kf, "run", "host", g_get_host_name());
    g_key_file_set_string(kf, "run", "host_tag", m->host ? m->host : "(all)");
    g_key_file_set_string(kf, "run", "only", m->only ? m->only : "(all)");
    g_key_file_set_string(kf, "run", "git_commit", git);
    g_key_file_set_boolean(kf, "run", "git_dirty", strcmp(dirty, "") != 0 && strcmp(dirty, "unknown") != 0);
    g_key_file_set_string(kf, "run", "packages", pkgs);
    g_key_file_set_string(kf, "run", "start_time", m->start_iso);
    g_key_file_set_string(kf, "run", "end_time", m->end_iso ? m->end_iso : "");
    g_key_file_set_string(kf, "run", "exit_reason", m->end_iso ? launch_end_name(m->end) : "running");
    g_key_file_set_string(kf, "run", "exit_detail", m->end_detail ? m->end_detail : "");
    g_key_file_set_integer(kf, "run", "exit_status", m->end_iso ? launch_exit_status(m->end) : -1);
    for (int i = 0; i < m->n; i++)
        if (m->c[i].p->selected)
            manifest_process(kf, &m->c[i]);
    if (m->reported) {
        gsize ng = 0;
        char **groups = g_key_file_get_groups(m->reported, &ng);
        for (gsize i = 0; i < ng; i++) {
            char **keys = g_key_file_get_keys(m->reported, groups[i], NULL, NULL);
            for (char **k = keys; k && *k; k++) {
                char *v = g_key_file_get_value(m->reported, groups[i], *k, NULL);
                g_key_file_set_value(kf, groups[i], *k, v);
                g_free(v);
            }
            g_strfreev(keys);
        }
        g_strfreev(groups);
    }
    char *path = g_build_filename(run_dir, "manifest.ini", NULL);
    int rc = 0;
    if (!g_key_file_save_to_file(kf, path, NULL)) {
        g_set_error(err, HIL_SET_ERROR, 0, "cannot write %s", path);
        rc = -1;
    }
    g_free(path);
    g_free(git);
    g_free(dirty);
    g_free(pkgs);
    g_key_file_free(kf);
    return rc;
}
