/* hil-launch's pure core (launch/launch.h). */
#include "launch/launch.h"

#include <errno.h>
#include <math.h>
#include <string.h>
#include <sys/stat.h>

#include "hil/hil_controller_status_t.h"

static const struct {
    const char *name;
    int status;
    const char *what;
} kEnds[LAUNCH_END_N] = {
    [LAUNCH_END_NONE] = {"running", 1, "(not an end)"},
    [LAUNCH_END_DONE] = {"captured", 0, "--until done: the controller reported CAPTURED"},
    [LAUNCH_END_DURATION] = {"duration", 0, "the duration ran out (lockstep: the clock's STOP)"},
    [LAUNCH_END_FINISHED] = {"finished", 0, "every process ended by itself with status 0"},
    [LAUNCH_END_FAILURE] = {"failure", 1, "hil-launch failed (LCM, run directory, spawn)"},
    [LAUNCH_END_ABORT] = {"abort", 3, "--until done: the controller reported ABORT"},
    [LAUNCH_END_TIMEOUT] = {"timeout", 4, "--timeout passed, or the duration ran out before --until done"},
    [LAUNCH_END_CRASHED] = {"crashed", 5, "a process died (non-zero exit or signal; restarts used up)"},
    [LAUNCH_END_SILENT] = {"silent", 6, "a process's heartbeats stopped for longer than its silence"},
    [LAUNCH_END_NEVER_READY] = {"never-ready", 7, "a process sent no heartbeat within its ready_timeout"},
    [LAUNCH_END_LOCKSTEP] = {"lockstep", 8, "the lockstep master aborted (a participant missed its ack)"},
    [LAUNCH_END_BUSY] = {"busy", 9, "another set is on the LCM URL (named): nothing started"},
    [LAUNCH_END_SECOND_PUBLISHER] = {"second-publisher", 10,
                                     "a second publisher on a command channel (sender named): its receiver went "
                                     "safe"},
    [LAUNCH_END_INTERRUPTED] = {"interrupted", 130,
                                "SIGINT/SIGTERM (or the clock stopped early): the run is truncated"},
};

int launch_exit_status(launch_end_t end) { return end >= 0 && end < LAUNCH_END_N ? kEnds[end].status : 1; }

const char *launch_end_name(launch_end_t end) { return end >= 0 && end < LAUNCH_END_N ? kEnds[end].name : "?"; }

char *launch_exit_table(void)
{
    GString *s = g_string_new("  0    captured, duration, finished\n");
    g_string_append_printf(s, "  %-4d %s: %s\n", kEnds[LAUNCH_END_FAILURE].status, kEnds[LAUNCH_END_FAILURE].name,
                           kEnds[LAUNCH_END_FAILURE].what);
    g_string_append(
        s, "  2    bad command line, set file or scenario (one line names file, group, key): nothing started\n");
    for (int e = LAUNCH_END_ABORT; e < LAUNCH_END_FAILURE; e++)
        g_string_append_printf(s, "  %-4d %s: %s\n", kEnds[e].status, kEnds[e].name, kEnds[e].what);
    return g_string_free(s, FALSE);
}

launch_end_t launch_until_done(int mode)
{
    if (mode == LAUNCH_MODE_CAPTURED)
        return LAUNCH_END_DONE;
    if (mode == LAUNCH_MODE_ABORT)
        return LAUNCH_END_ABORT;
    return LAUNCH_END_NONE;
}

launch_health_t launch_health(const hil_set_proc_t *p, const launch_watch_t *w, int64_t now_us)
{
    if (!w->running)
        return LAUNCH_HEALTH_EXITED;
    int watched = p->ready == HIL_SET_READY_HEARTBEAT || p->silence_s > 0;
    if (w->first_hb_us == 0) {
        if (p->ready != HIL_SET_READY_HEARTBEAT)
            return watched ? LAUNCH_HEALTH_STARTING : LAUNCH_HEALTH_UNWATCHED;
        return now_us - w->started_us > (int64_t)(p->ready_timeout_s * 1e6) ? LAUNCH_HEALTH_NEVER_READY
                                                                            : LAUNCH_HEALTH_STARTING;
    }
    if (p->silence_s > 0 && now_us - w->last_hb_us > (int64_t)(p->silence_s * 1e6) &&
        (!w->sim_paced || w->sim_now_s - w->sim_last_hb_s > p->silence_s))
        return LAUNCH_HEALTH_SILENT;
    return LAUNCH_HEALTH_OK;
}

const char *launch_health_name(launch_health_t h)
{
    static const char *const names[] = {"starting", "ok", "never-ready", "silent", "exited", "up"};
    return h >= 0 && h <= LAUNCH_HEALTH_UNWATCHED ? names[h] : "?";
}

int launch_stop_order(const hil_set_t *set, int *order)
{
    int n = 0;
    int *taken = g_new0(int, set->n ? set->n : 1);
    for (int i = 0; i < set->n; i++)
        if (set->procs[i].selected && set->procs[i].role == HIL_SET_ROLE_CLOCK && !taken[i])
            order[n++] = i, taken[i] = 1;
    for (int k = 0; set->safe_first && set->safe_first[k]; k++)
        for (int i = 0; i < set->n; i++)
            if (set->procs[i].selected && !taken[i] && strcmp(set->procs[i].name, set->safe_first[k]) == 0)
                order[n++] = i, taken[i] = 1;
    for (int i = set->n - 1; i >= 0; i--)
        if (set->procs[i].selected && !taken[i] && set->procs[i].role != HIL_SET_ROLE_RECORDER)
            order[n++] = i, taken[i] = 1;
    for (int i = set->n - 1; i >= 0; i--)
        if (set->procs[i].selected && !taken[i])
            order[n++] = i, taken[i] = 1;
    g_free(taken);
    return n;
}

void launch_stopper_init(launch_stopper_t *s, const hil_set_t *set)
{
    *s = (launch_stopper_t){.set = set, .order = g_new0(int, set->n ? set->n : 1)};
    s->n = launch_stop_order(set, s->order);
}

void launch_stopper_clear(launch_stopper_t *s)
{
    g_free(s->order);
    s->order = NULL;
}

enum { PH_NEXT, PH_DRAIN, PH_GRACE, PH_KILLED, PH_SETTLE };

static int any_running(const launch_stopper_t *s, const int *running)
{
    for (int i = 0; i < s->set->n; i++)
        if (running[i])
            return 1;
    return 0;
}

launch_stop_do_t launch_stopper_next(launch_stopper_t *s, const int *running, int64_t now_us, int *who)
{
    while (s->k < s->n) {
        int i = s->order[s->k];
        const hil_set_proc_t *p = &s->set->procs[i];
        *who = i;
        switch (s->phase) {
        case PH_NEXT:
            if (!running[i]) {
                s->k++;
                continue;
            }
            if (p->role == HIL_SET_ROLE_RECORDER && s->set->drain_s > 0) {
                s->phase = PH_DRAIN;
                s->until = now_us + (int64_t)(s->set->drain_s * 1e6);
                continue;
            }
            s->phase = PH_GRACE;
            s->until = now_us + (int64_t)(p->stop_grace_s * 1e6);
            return LAUNCH_STOP_SIGNAL;
        case PH_DRAIN: /* it may end by itself meanwhile */
            if (!running[i]) {
                s->phase = PH_NEXT;
                s->k++;
                continue;
            }
            if (now_us < s->until)
                return LAUNCH_STOP_WAIT;
            s->phase = PH_GRACE;
            s->until = now_us + (int64_t)(p->stop_grace_s * 1e6);
            return LAUNCH_STOP_SIGNAL;
        case PH_GRACE:
            if (!running[i]) {
                s->k++;
                if (p->role == HIL_SET_ROLE_CLOCK) {
                    s->phase = PH_SETTLE;
                    s->until = now_us + (int64_t)(fmax(s->set->drain_s, 1.0) * 1e6);
                } else {
                    s->phase = PH_NEXT;
                }
                continue;
            }
            if (now_us < s->until)
                return LAUNCH_STOP_WAIT;
            s->phase = PH_KILLED;
            s->until = now_us + LAUNCH_KILL_WAIT_US;
            return LAUNCH_STOP_KILL;
        case PH_KILLED:
            if (running[i] && now_us < s->until)
                return LAUNCH_STOP_WAIT;
            s->phase = PH_NEXT;
            s->k++;
            continue;
        case PH_SETTLE: /* after the clock: participants end on its STOP */
            if (any_running(s, running) && now_us < s->until)
                return LAUNCH_STOP_WAIT;
            s->phase = PH_NEXT;
            continue;
        }
    }
    return LAUNCH_STOP_DONE;
}

char *launch_detail(const char *set_name, const char *host, const char *run_dir)
{
    return g_strdup_printf("set %s host %s run %s", set_name, host ? host : "all", run_dir);
}

int launch_heartbeat_same_set(const hil_set_t *set, const char *host, const char *name, const char *detail)
{
    if (!host || !name)
        return 0;
    if (strcmp(name, "hil-launch") == 0) {
        size_t n = strlen(set->name);
        return detail && g_str_has_prefix(detail, "set ") && strncmp(detail + 4, set->name, n) == 0 &&
               detail[4 + n] == ' ';
    }
    const hil_set_proc_t *p = hil_set_find(set, name);
    return p && !p->selected;
}

char *launch_run_dir_create(const char *parent, GDateTime *when, GError **err)
{
    if (g_mkdir_with_parents(parent, 0755) != 0) {
        int e = errno;
        g_set_error(err, G_FILE_ERROR, g_file_error_from_errno(e), "cannot create %s: %s", parent, g_strerror(e));
        return NULL;
    }
    char *stamp = g_date_time_format(when, "%Y%m%d-%H%M%S");
    for (int k = 1; k < 1000; k++) {
        char *leaf = k == 1 ? g_strdup(stamp) : g_strdup_printf("%s-%d", stamp, k);
        char *path = g_build_filename(parent, leaf, NULL);
        g_free(leaf);
        if (mkdir(path, 0755) == 0) {
            g_free(stamp);
            return path;
        }
        int e = errno;
        if (e != EEXIST) {
            g_set_error(err, G_FILE_ERROR, g_file_error_from_errno(e), "cannot create %s: %s", path, g_strerror(e));
            g_free(path);
            g_free(stamp);
            return NULL;
        }
        g_free(path);
    }
    g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_EXIST, "%s: 999 runs in one second", parent);
    g_free(stamp);
    return NULL;
}

int launch_copy_file(const char *run_dir, const char *src, GError **err)
{
    const char *r = g_str_has_prefix(src, "/") ? src + 1 : g_str_has_prefix(src, "config/") ? src + 7 : src;
    char *rel = g_strdup(r);
    for (char *q; (q = strstr(rel, "../")) != NULL;)
        memcpy(q, "up/", 3);
    char *dst = g_build_filename(run_dir, "config", rel, NULL);
    char *dir = g_path_get_dirname(dst);
    char *text = NULL;
    gsize len = 0;
    int rc = 0;
    if (!g_file_test(dst, G_FILE_TEST_EXISTS)) {
        rc = 1;
        if (g_mkdir_with_parents(dir, 0755) != 0) {
            int e = errno;
            g_set_error(err, G_FILE_ERROR, g_file_error_from_errno(e), "cannot create %s: %s", dir, g_strerror(e));
            rc = -1;
        } else if (!g_file_get_contents(src, &text, &len, err) || !g_file_set_contents(dst, text, (gssize)len, err)) {
            rc = -1;
        }
    }
    g_free(text);
    g_free(dir);
    g_free(dst);
    g_free(rel);
    return rc;
}

int launch_copy_configs(const char *run_dir, char *const *args, GError **err)
{
    int n = 0;
    for (int k = 0; args[k]; k++) {
        const char *a = args[k];
        const char *eq = g_str_has_prefix(a, "--") ? strchr(a, '=') : NULL;
        const char *path = eq ? eq + 1 : a;
        if (!*path || g_str_has_prefix(path, run_dir) || !g_file_test(path, G_FILE_TEST_IS_REGULAR) ||
            g_file_test(path, G_FILE_TEST_IS_EXECUTABLE))
            continue;
        int rc = launch_copy_file(run_dir, path, err);
        if (rc < 0)
            return -1;
        n += rc;
    }
    return n;
}

double launch_status_dP(int mode, const double dP_I[3])
{
    if (mode != HIL_CONTROLLER_STATUS_T_MODE_APPROACH && mode != HIL_CONTROLLER_STATUS_T_MODE_CAPTURED)
        return NAN;
    return sqrt(dP_I[0] * dP_I[0] + dP_I[1] * dP_I[1] + dP_I[2] * dP_I[2]);
}

char *launch_status_format(const launch_status_t *s)
{
    GString *g = g_string_new(NULL);
    if (isfinite(s->sim_s))
        g_string_append_printf(g, "t %.1f s", s->sim_s);
    else
        g_string_append(g, "t -");
    if (isfinite(s->rtf))
        g_string_append_printf(g, "  RTF %.1f", s->rtf);
    else
        g_string_append(g, "  RTF -");
    if (isfinite(s->dP_m))
        g_string_append_printf(g, "  |dP| %.4f m", s->dP_m);
    else
        g_string_append(g, "  |dP| -");
    if (isfinite(s->m0_kg))
        g_string_append_printf(g, "  m0 %.1f kg", s->m0_kg);
    else
        g_string_append(g, "  m0 -");
    g_string_append(g, " |");
    for (int i = 0; i < s->n; i++) {
        const char *nm = s->names[i];
        if (g_str_has_prefix(nm, "hil-"))
            nm += 4;
        g_string_append_printf(g, " %s:%s", nm, launch_health_name(s->health[i]));
    }
    return g_string_free(g, FALSE);
}

int launch_manifest_line(const char *line, char **group, char **key, char **value)
{
    const char *prefix = "manifest: [";
    if (!g_str_has_prefix(line, prefix))
        return 0;
    const char *g = line + strlen(prefix), *ge = strchr(g, ']');
    if (!ge || ge == g || ge[1] != ' ')
        return 0;
    const char *k = ge + 2, *eq = strstr(k, " = ");
    if (!eq || eq == k)
        return 0;
    char *gs = g_strndup(g, (gsize)(ge - g)), *ks = g_strndup(k, (gsize)(eq - k));
    int ok =
        strcmp(gs, "run") != 0 && !g_str_has_prefix(gs, "process ") && !strpbrk(gs, "[]\n") && !strpbrk(ks, "=[] \t");
    if (!ok) {
        g_free(gs);
        g_free(ks);
        return 0;
    }
    *group = gs;
    *key = ks;
    *value = g_strdup(eq + 3);
    return 1;
}
