/* Process-set files (launch/hil_set.h, config/sets/README.md).
 * Over 600 lines: the line-numbered scan, the validation and the
 * command-line expansion of one file format, each using the others' tables.
 *
 * GKeyFile holds the values but merges a group given twice (two processes
 * of one name) and reports no line numbers, so the text is scanned here
 * first: the scan finds every group's and key's line and rejects a group or
 * key given twice. Then every group and key is checked against what the
 * format knows, the executables are looked up, the dependencies ordered,
 * and every template expanded once with dummy values, so that a bad file
 * stops before anything is started. */
#include "launch/hil_set.h"

#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

G_DEFINE_QUARK(hil - set - error - quark, hil_set_error)

#define PROC_PREFIX "process "

typedef struct loader {
    const char *path;
    GKeyFile *kf;
    GHashTable *lines; /* "group" or "group\x1fkey" -> line */
} loader_t;

static int line_of(const loader_t *ld, const char *group, const char *key)
{
    char *id = key ? g_strconcat(group, "\x1f", key, NULL) : g_strdup(group);
    int line = GPOINTER_TO_INT(g_hash_table_lookup(ld->lines, id));
    g_free(id);
    if (!line && key)
        return line_of(ld, group, NULL);
    return line;
}

static void fail(const loader_t *ld, const char *group, const char *key, int code, GError **err, const char *fmt, ...)
    G_GNUC_PRINTF(6, 7);
static void fail(const loader_t *ld, const char *group, const char *key, int code, GError **err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *msg = g_strdup_vprintf(fmt, ap);
    va_end(ap);
    if (key)
        g_set_error(err, HIL_SET_ERROR, code, "%s:%d: [%s] %s: %s", ld->path, line_of(ld, group, key), group, key, msg);
    else
        g_set_error(err, HIL_SET_ERROR, code, "%s:%d: [%s]: %s", ld->path, line_of(ld, group, NULL), group, msg);
    g_free(msg);
}

/* Lines of groups and keys; a group or key given twice is an error. */
static int scan(loader_t *ld, const char *text, GError **err)
{
    char **lines = g_strsplit(text, "\n", -1);
    char *group = NULL;
    int rc = 0;
    for (int i = 0; lines[i] && rc == 0; i++) {
        char *s = g_strstrip(lines[i]);
        int ln = i + 1;
        if (*s == '\0' || *s == '#')
            continue;
        if (*s == '[') {
            char *end = strchr(s, ']');
            if (!end)
                break; /* GKeyFile reports the syntax error */
            g_free(group);
            group = g_strndup(s + 1, (gsize)(end - s - 1));
            if (g_hash_table_contains(ld->lines, group)) {
                g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SYNTAX,
                            "%s:%d: [%s]: given twice (line %d): names must be unique", ld->path, ln, group,
                            GPOINTER_TO_INT(g_hash_table_lookup(ld->lines, group)));
                rc = -1;
            } else {
                g_hash_table_insert(ld->lines, g_strdup(group), GINT_TO_POINTER(ln));
            }
            continue;
        }
        char *eq = strchr(s, '=');
        if (!eq || !group)
            continue; /* GKeyFile reports it */
        char *key = g_strstrip(g_strndup(s, (gsize)(eq - s)));
        char *id = g_strconcat(group, "\x1f", key, NULL);
        if (g_hash_table_contains(ld->lines, id)) {
            g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SYNTAX, "%s:%d: [%s] %s: given twice (line %d)", ld->path, ln,
                        group, key, GPOINTER_TO_INT(g_hash_table_lookup(ld->lines, id)));
            rc = -1;
            g_free(id);
        } else {
            g_hash_table_insert(ld->lines, id, GINT_TO_POINTER(ln));
        }
        g_free(key);
    }
    g_free(group);
    g_strfreev(lines);
    return rc;
}

static int key_known(const char *key, const char *const *known)
{
    for (int i = 0; known[i]; i++)
        if (strcmp(key, known[i]) == 0)
            return 1;
    return 0;
}

static int check_keys(const loader_t *ld, const char *group, const char *const *known, GError **err)
{
    gsize n = 0;
    char **keys = g_key_file_get_keys(ld->kf, group, &n, NULL);
    int rc = 0;
    int first_line = 0;
    const char *first = NULL;
    /* report the first unknown key in file order */
    for (gsize i = 0; keys && i < n; i++)
        if (!key_known(keys[i], known)) {
            int ln = line_of(ld, group, keys[i]);
            if (!first || ln < first_line) {
                first = keys[i];
                first_line = ln;
            }
        }
    if (first) {
        fail(ld, group, first, HIL_SET_ERROR_KEY, err, "unknown key (nothing reads it)");
        rc = -1;
    }
    g_strfreev(keys);
    return rc;
}

static int has(const loader_t *ld, const char *group, const char *key)
{
    return g_key_file_has_key(ld->kf, group, key, NULL);
}

/* String value (trimmed), or dflt (copied; may be NULL) when absent. */
static char *get_str(const loader_t *ld, const char *group, const char *key, const char *dflt)
{
    if (!has(ld, group, key))
        return g_strdup(dflt);
    char *v = g_key_file_get_string(ld->kf, group, key, NULL);
    return v ? g_strstrip(v) : g_strdup(dflt);
}

/* Names separated by ';' or ',' (spaces trimmed, empty entries dropped). */
static char **get_list(const loader_t *ld, const char *group, const char *key)
{
    char *v = get_str(ld, group, key, "");
    char **parts = g_strsplit_set(v, ";,", -1);
    GPtrArray *a = g_ptr_array_new();
    for (int i = 0; parts[i]; i++) {
        char *p = g_strstrip(parts[i]);
        if (*p)
            g_ptr_array_add(a, g_strdup(p));
    }
    g_ptr_array_add(a, NULL);
    g_strfreev(parts);
    g_free(v);
    return (char **)g_ptr_array_free(a, FALSE);
}

static int get_seconds(const loader_t *ld, const char *group, const char *key, double dflt, double lo, double hi,
                       double *out, GError **err)
{
    *out = dflt;
    if (!has(ld, group, key))
        return 0;
    char *v = get_str(ld, group, key, "");
    char *end = NULL;
    double d = g_ascii_strtod(v, &end);
    int ok = *v && end && *end == '\0' && d >= lo && d <= hi;
    if (!ok)
        fail(ld, group, key, HIL_SET_ERROR_VALUE, err, "expected seconds in [%g, %g], got '%s'", lo, hi, v);
    else
        *out = d;
    g_free(v);
    return ok ? 0 : -1;
}

static int get_int(const loader_t *ld, const char *group, const char *key, int dflt, int lo, int hi, int *out,
                   GError **err)
{
    *out = dflt;
    if (!has(ld, group, key))
        return 0;
    char *v = get_str(ld, group, key, "");
    char *end = NULL;
    gint64 n = g_ascii_strtoll(v, &end, 10);
    int ok = *v && end && *end == '\0' && n >= lo && n <= hi;
    if (!ok)
        fail(ld, group, key, HIL_SET_ERROR_VALUE, err, "expected an integer in [%d, %d], got '%s'", lo, hi, v);
    else
        *out = (int)n;
    g_free(v);
    return ok ? 0 : -1;
}

static int get_bool(const loader_t *ld, const char *group, const char *key, int dflt, int *out, GError **err)
{
    *out = dflt;
    if (!has(ld, group, key))
        return 0;
    char *v = get_str(ld, group, key, "");
    int ok = 1;
    if (strcmp(v, "true") == 0)
        *out = 1;
    else if (strcmp(v, "false") == 0)
        *out = 0;
    else
        ok = 0;
    if (!ok)
        fail(ld, group, key, HIL_SET_ERROR_VALUE, err, "expected true or false, got '%s'", v);
    g_free(v);
    return ok ? 0 : -1;
}

/* One of names[] (its index into *out), or dflt when absent. */
static int get_choice(const loader_t *ld, const char *group, const char *key, const char *const *names, int dflt,
                      int *out, GError **err)
{
    *out = dflt;
    if (!has(ld, group, key))
        return 0;
    char *v = get_str(ld, group, key, "");
    int found = -1;
    for (int i = 0; names[i]; i++)
        if (strcmp(v, names[i]) == 0)
            found = i;
    if (found < 0) {
        char *all = g_strjoinv(" or ", (char **)names);
        fail(ld, group, key, HIL_SET_ERROR_VALUE, err, "expected %s, got '%s'", all, v);
        g_free(all);
    } else {
        *out = found;
    }
    g_free(v);
    return found < 0 ? -1 : 0;
}

static int get_modes(const loader_t *ld, const char *group, const char *key, unsigned dflt, int single, unsigned *out,
                     GError **err)
{
    *out = dflt;
    if (!has(ld, group, key))
        return 0;
    char **l = get_list(ld, group, key);
    unsigned m = 0;
    int ok = l[0] != NULL && (!single || l[1] == NULL);
    for (int i = 0; l[i] && ok; i++) {
        if (strcmp(l[i], "realtime") == 0)
            m |= HIL_SET_REALTIME;
        else if (strcmp(l[i], "lockstep") == 0)
            m |= HIL_SET_LOCKSTEP;
        else
            ok = 0;
    }
    g_strfreev(l);
    if (!ok) {
        char *v = get_str(ld, group, key, "");
        fail(ld, group, key, HIL_SET_ERROR_VALUE, err,
             single ? "expected realtime or lockstep, got '%s'" : "expected realtime and/or lockstep (';'), got '%s'",
             v);
        g_free(v);
        return -1;
    }
    *out = m;
    return 0;
}

static const struct {
    const char *name;
    int sig;
} kSignals[] = {{"TERM", SIGTERM}, {"INT", SIGINT},   {"HUP", SIGHUP},  {"QUIT", SIGQUIT},
                {"USR1", SIGUSR1}, {"USR2", SIGUSR2}, {"KILL", SIGKILL}};

const char *hil_set_signal_name(int sig)
{
    for (size_t i = 0; i < G_N_ELEMENTS(kSignals); i++)
        if (kSignals[i].sig == sig)
            return kSignals[i].name;
    return "?";
}

int hil_set_signal_parse(const char *name)
{
    if (g_str_has_prefix(name, "SIG"))
        name += 3;
    for (size_t i = 0; i < G_N_ELEMENTS(kSignals); i++)
        if (strcmp(kSignals[i].name, name) == 0)
            return kSignals[i].sig;
    return -1;
}

/* ---- placeholders ------------------------------------------------------------- */

char *hil_set_expand(const char *tmpl, const char *name, const hil_set_vars_t *v, const char *where, GError **err)
{
    GString *out = g_string_new(NULL);
    const char *p = tmpl;
    while (*p) {
        if (*p != '{') {
            g_string_append_c(out, *p++);
            continue;
        }
        const char *end = strchr(p, '}');
        if (!end) {
            g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE, "%s: '{' without '}' in '%s'", where, tmpl);
            return g_string_free(out, TRUE), NULL;
        }
        char *ph = g_strndup(p + 1, (gsize)(end - p - 1));
        const char *val = NULL;
        char num[32];
        int known = 1;
        if (strcmp(ph, "name") == 0)
            val = name;
        else if (strcmp(ph, "clock") == 0)
            val = v->clock;
        else if (strcmp(ph, "lcm_url") == 0)
            val = v->lcm_url;
        else if (strcmp(ph, "run_dir") == 0)
            val = v->run_dir;
        else if (strcmp(ph, "scenario") == 0)
            val = v->scenario;
        else if (strcmp(ph, "duration") == 0)
            val = v->duration;
        else if (strcmp(ph, "participants") == 0)
            val = v->participants;
        else if (strcmp(ph, "seed") == 0 || g_str_has_prefix(ph, "seed+")) {
            gint64 off = 0;
            if (ph[4] == '+') {
                char *e = NULL;
                off = g_ascii_strtoll(ph + 5, &e, 10);
                known = ph[5] && e && *e == '\0' && off >= 0 && off <= 999;
            }
            g_snprintf(num, sizeof num, "%" G_GINT64_FORMAT, (gint64)(v->seed + off));
            val = num;
        } else {
            known = 0;
        }
        if (!known || !val) {
            g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE,
                        known ? "%s: {%s} has no value here" : "%s: unknown placeholder {%s}", where, ph);
            g_free(ph);
            return g_string_free(out, TRUE), NULL;
        }
        g_string_append(out, val);
        g_free(ph);
        p = end + 1;
    }
    return g_string_free(out, FALSE);
}

static char *where_of(const hil_set_t *set, const hil_set_proc_t *proc, const char *key)
{
    return g_strdup_printf("%s:%d: [process %s] %s", set->path, proc->line, proc->name, key);
}

char **hil_set_argv(const hil_set_t *set, const hil_set_proc_t *proc, const hil_set_vars_t *v, GError **err)
{
    char **args = NULL;
    int argc = 0;
    char *where = where_of(set, proc, "args");
    if (*proc->args) {
        GError *e = NULL;
        if (!g_shell_parse_argv(proc->args, &argc, &args, &e)) {
            g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE, "%s: %s", where, e->message);
            g_error_free(e);
            g_free(where);
            return NULL;
        }
    }
    GPtrArray *a = g_ptr_array_new_with_free_func(g_free);
    g_ptr_array_add(a, g_strdup(proc->exec_path ? proc->exec_path : proc->exec));
    for (int i = 0; i < argc; i++) {
        char *x = hil_set_expand(args[i], proc->name, v, where, err);
        if (!x) {
            g_strfreev(args);
            g_ptr_array_free(a, TRUE);
            g_free(where);
            return NULL;
        }
        g_ptr_array_add(a, x);
    }
    g_strfreev(args);
    g_free(where);
    g_ptr_array_set_free_func(a, NULL);
    g_ptr_array_add(a, NULL);
    return (char **)g_ptr_array_free(a, FALSE);
}

char **hil_set_env(const hil_set_t *set, const hil_set_proc_t *proc, const hil_set_vars_t *v, GError **err)
{
    char *where = where_of(set, proc, "env");
    GPtrArray *a = g_ptr_array_new_with_free_func(g_free);
    for (int i = 0; proc->env[i]; i++) {
        char *x = hil_set_expand(proc->env[i], proc->name, v, where, err);
        if (!x) {
            g_ptr_array_free(a, TRUE);
            g_free(where);
            return NULL;
        }
        g_ptr_array_add(a, x);
    }
    g_free(where);
    g_ptr_array_set_free_func(a, NULL);
    g_ptr_array_add(a, NULL);
    return (char **)g_ptr_array_free(a, FALSE);
}

/* ---- loading ------------------------------------------------------------------- */

static const char *const kSetKeys[] = {"description", "mode", "duration", "drain", "safe_first",
                                       "lanes",       "auth", "key_file", NULL};
static const char *const kProcKeys[] = {
    "exec",          "args",     "env",     "after",         "ready",       "ready_delay",
    "ready_timeout", "silence",  "restart", "restart_limit", "stop_signal", "stop_grace",
    "host",          "lockstep", "role",    "modes",         NULL};
static const char *const kReady[] = {"heartbeat", "started", NULL};
static const char *const kRestart[] = {"never", "on-failure", NULL};
static const char *const kRole[] = {"process", "clock", "recorder", NULL};

static void proc_clear(hil_set_proc_t *p)
{
    g_free(p->name);
    g_free(p->exec);
    g_free(p->exec_path);
    g_free(p->args);
    g_strfreev(p->env);
    g_strfreev(p->after);
    g_free(p->host);
}

void hil_set_destroy(hil_set_t *set)
{
    if (!set)
        return;
    for (int i = 0; i < set->n; i++)
        proc_clear(&set->procs[i]);
    g_free(set->procs);
    g_free(set->path);
    g_free(set->name);
    g_free(set->description);
    g_strfreev(set->safe_first);
    g_free(set->key_file);
    g_free(set->auth_where);
    g_free(set->key_file_where);
    g_free(set);
}

static int valid_name(const char *s)
{
    if (!*s)
        return 0;
    for (; *s; s++)
        if (!g_ascii_isalnum(*s) && *s != '-' && *s != '_' && *s != '.')
            return 0;
    return 1;
}

static char *find_exec(const char *exec, const char *bin_dir)
{
    if (strchr(exec, '/'))
        return g_file_test(exec, G_FILE_TEST_IS_EXECUTABLE) && !g_file_test(exec, G_FILE_TEST_IS_DIR) ? g_strdup(exec)
                                                                                                      : NULL;
    if (bin_dir) {
        char *p = g_build_filename(bin_dir, exec, NULL);
        if (g_file_test(p, G_FILE_TEST_IS_EXECUTABLE) && !g_file_test(p, G_FILE_TEST_IS_DIR))
            return p;
        g_free(p);
    }
    return g_find_program_in_path(exec);
}

static int read_proc(loader_t *ld, const char *group, const char *bin_dir, hil_set_proc_t *p, GError **err)
{
    p->name = g_strdup(group + strlen(PROC_PREFIX));
    p->line = line_of(ld, group, NULL);
    if (!valid_name(p->name)) {
        fail(ld, group, NULL, HIL_SET_ERROR_SYNTAX, err, "a process name is letters, digits, '-', '_' or '.'");
        return -1;
    }
    if (check_keys(ld, group, kProcKeys, err) != 0)
        return -1;
    p->exec = get_str(ld, group, "exec", NULL);
    if (!p->exec || !*p->exec) {
        fail(ld, group, "exec", HIL_SET_ERROR_VALUE, err, "required: the executable to run");
        return -1;
    }
    if (bin_dir) {
        p->exec_path = find_exec(p->exec, bin_dir);
        if (!p->exec_path) {
            fail(ld, group, "exec", HIL_SET_ERROR_EXEC, err, "no executable '%s' (looked in %s and PATH)", p->exec,
                 bin_dir);
            return -1;
        }
    }
    p->args = get_str(ld, group, "args", "");
    p->env = get_list(ld, group, "env");
    for (int i = 0; p->env[i]; i++) {
        const char *eq = strchr(p->env[i], '=');
        if (!eq || eq == p->env[i]) {
            fail(ld, group, "env", HIL_SET_ERROR_VALUE, err, "expected KEY=VALUE entries separated by ';', got '%s'",
                 p->env[i]);
            return -1;
        }
    }
    p->after = get_list(ld, group, "after");
    int ready = 0, restart = 0, role = 0;
    char *sig = get_str(ld, group, "stop_signal", "TERM");
    p->stop_signal = hil_set_signal_parse(sig);
    if (p->stop_signal < 0) {
        fail(ld, group, "stop_signal", HIL_SET_ERROR_VALUE, err,
             "expected TERM, INT, HUP, QUIT, USR1, USR2 or KILL, got '%s'", sig);
        g_free(sig);
        return -1;
    }
    g_free(sig);
    p->host = get_str(ld, group, "host", "main");
    if (!valid_name(p->host)) {
        fail(ld, group, "host", HIL_SET_ERROR_VALUE, err, "a host tag is letters, digits, '-', '_' or '.'");
        return -1;
    }
    if (get_choice(ld, group, "ready", kReady, 0, &ready, err) ||
        get_choice(ld, group, "restart", kRestart, 0, &restart, err) ||
        get_choice(ld, group, "role", kRole, 0, &role, err) ||
        get_seconds(ld, group, "ready_delay", 0.0, 0.0, 60.0, &p->ready_delay_s, err) ||
        get_seconds(ld, group, "ready_timeout", 10.0, 0.1, 3600.0, &p->ready_timeout_s, err) ||
        get_seconds(ld, group, "silence", 3.0, 0.0, 3600.0, &p->silence_s, err) ||
        get_int(ld, group, "restart_limit", 3, 0, 1000, &p->restart_limit, err) ||
        get_seconds(ld, group, "stop_grace", 3.0, 0.0, 600.0, &p->stop_grace_s, err) ||
        get_bool(ld, group, "lockstep", 0, &p->lockstep, err) ||
        get_modes(ld, group, "modes",
                  role == HIL_SET_ROLE_CLOCK ? HIL_SET_LOCKSTEP : HIL_SET_REALTIME | HIL_SET_LOCKSTEP, 0, &p->modes,
                  err))
        return -1;
    p->ready = (hil_set_ready_t)ready;
    p->restart = (hil_set_restart_t)restart;
    p->role = (hil_set_role_t)role;
    if (p->role == HIL_SET_ROLE_CLOCK && p->lockstep) {
        fail(ld, group, "lockstep", HIL_SET_ERROR_VALUE, err, "the clock master is not one of its participants");
        return -1;
    }
    return 0;
}

/* Kahn's algorithm, stable in file order: each round starts the first
 * process (in file order) whose dependencies have all been started. */
static int order(loader_t *ld, hil_set_t *set, GError **err)
{
    int n = set->n;
    int *done = g_new0(int, n);
    hil_set_proc_t *sorted = g_new0(hil_set_proc_t, n);
    int rc = 0;
    for (int i = 0; i < n; i++)
        for (int k = 0; set->procs[i].after[k]; k++) {
            const char *dep = set->procs[i].after[k];
            int found = 0;
            for (int j = 0; j < n; j++)
                found |= strcmp(set->procs[j].name, dep) == 0;
            char *group = g_strconcat(PROC_PREFIX, set->procs[i].name, NULL);
            if (!found || strcmp(dep, set->procs[i].name) == 0) {
                fail(ld, group, "after", HIL_SET_ERROR_DEPEND, err,
                     found ? "'%s' cannot wait for itself" : "no process '%s' in this set", dep);
                rc = -1;
            }
            g_free(group);
            if (rc)
                goto out;
        }
    for (int k = 0; k < n; k++) {
        int pick = -1;
        for (int i = 0; i < n && pick < 0; i++) {
            if (done[i])
                continue;
            int ready = 1;
            for (int d = 0; set->procs[i].after[d] && ready; d++)
                for (int j = 0; j < n; j++)
                    if (strcmp(set->procs[j].name, set->procs[i].after[d]) == 0 && !done[j])
                        ready = 0;
            if (ready)
                pick = i;
        }
        if (pick < 0) {
            /* every process left waits for another one left: name the first of a cycle */
            int first = -1;
            GString *chain = g_string_new(NULL);
            for (int i = 0; i < n && first < 0; i++)
                if (!done[i])
                    first = i;
            int cur = first;
            int *seen = g_new0(int, n);
            while (!seen[cur]) {
                seen[cur] = 1;
                g_string_append_printf(chain, "%s -> ", set->procs[cur].name);
                int next = -1;
                for (int d = 0; set->procs[cur].after[d] && next < 0; d++)
                    for (int j = 0; j < n; j++)
                        if (!done[j] && strcmp(set->procs[j].name, set->procs[cur].after[d]) == 0)
                            next = j;
                cur = next;
            }
            g_string_append(chain, set->procs[cur].name);
            char *group = g_strconcat(PROC_PREFIX, set->procs[cur].name, NULL);
            fail(ld, group, "after", HIL_SET_ERROR_DEPEND, err, "dependency cycle: %s", chain->str);
            g_free(group);
            g_free(seen);
            g_string_free(chain, TRUE);
            rc = -1;
            goto out;
        }
        done[pick] = 1;
        sorted[k] = set->procs[pick];
    }
    g_free(set->procs);
    set->procs = sorted;
    sorted = NULL;
out:
    g_free(sorted);
    g_free(done);
    return rc;
}

/* Expand every template with stand-in values: an unknown placeholder or a
 * quoting error is found now, not when the process is due to start. */
static int check_templates(const hil_set_t *set, GError **err)
{
    hil_set_vars_t v = {.clock = "lockstep",
                        .lcm_url = "udpm://",
                        .run_dir = "runs/x",
                        .scenario = "s.ini",
                        .duration = "1",
                        .participants = "a",
                        .seed = 1};
    for (int i = 0; i < set->n; i++) {
        char **a = hil_set_argv(set, &set->procs[i], &v, err);
        if (!a)
            return -1;
        g_strfreev(a);
        char **e = hil_set_env(set, &set->procs[i], &v, err);
        if (!e)
            return -1;
        g_strfreev(e);
    }
    return 0;
}

/* [set] auth and key_file. Whether auth = on (or auto on a URL that leaves
 * the host) has its key is the launcher's to say, as hil-launch --key-file
 * may give it. */
static int read_auth(const loader_t *ld, const char *g, hil_set_t *set, GError **err)
{
    set->auth_where = g_strdup_printf("%s:%d: [%s] auth", ld->path, line_of(ld, g, "auth"), g);
    set->key_file_where = g_strdup_printf("%s:%d: [%s] key_file", ld->path, line_of(ld, g, "key_file"), g);
    char *auth = get_str(ld, g, "auth", "auto");
    set->auth = strcmp(auth, "on") == 0     ? HIL_SET_AUTH_ON
                : strcmp(auth, "off") == 0  ? HIL_SET_AUTH_OFF
                : strcmp(auth, "auto") == 0 ? HIL_SET_AUTH_AUTO
                                            : -1;
    int rc = 0;
    if (set->auth < 0) {
        fail(ld, g, "auth", HIL_SET_ERROR_VALUE, err, "expected on, off or auto, got '%s'", auth);
        rc = -1;
    }
    g_free(auth);
    if (rc == 0 && has(ld, g, "key_file")) {
        char *kf = get_str(ld, g, "key_file", "");
        if (!*kf) {
            fail(ld, g, "key_file", HIL_SET_ERROR_VALUE, err, "expected a path (the set's key: hil-keygen PATH)");
            rc = -1;
        } else if (g_path_is_absolute(kf)) {
            set->key_file = g_strdup(kf);
        } else {
            char *dir = g_path_get_dirname(ld->path);
            set->key_file = g_build_filename(dir, kf, NULL);
            g_free(dir);
        }
        g_free(kf);
    }
    return rc;
}

hil_set_t *hil_set_load(const char *path, const char *bin_dir, GError **err)
{
    char *text = NULL;
    GError *e = NULL;
    if (!g_file_get_contents(path, &text, NULL, &e)) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_FILE, "%s: %s", path, e->message);
        g_error_free(e);
        return NULL;
    }
    loader_t ld = {
        .path = path, .kf = g_key_file_new(), .lines = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL)};
    hil_set_t *set = g_new0(hil_set_t, 1);
    set->path = g_strdup(path);
    char *base = g_path_get_basename(path);
    set->name = g_str_has_suffix(base, ".ini") ? g_strndup(base, strlen(base) - 4) : g_strdup(base);
    g_free(base);
    int rc = scan(&ld, text, err);
    if (rc == 0 && !g_key_file_load_from_data(ld.kf, text, (gsize)-1, G_KEY_FILE_NONE, &e)) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SYNTAX, "%s: %s", path, e->message);
        g_error_free(e);
        rc = -1;
    }
    gsize ng = 0;
    char **groups = rc == 0 ? g_key_file_get_groups(ld.kf, &ng) : NULL;
    GArray *procs = g_array_new(FALSE, TRUE, sizeof(hil_set_proc_t));
    if (rc == 0 && !g_key_file_has_group(ld.kf, "set")) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SYNTAX, "%s:1: [set]: required group missing", path);
        rc = -1;
    }
    for (gsize i = 0; rc == 0 && i < ng; i++) {
        const char *g = groups[i];
        if (strcmp(g, "set") == 0) {
            set->description = get_str(&ld, g, "description", "");
            char **safe = NULL;
            rc = check_keys(&ld, g, kSetKeys, err);
            if (rc == 0)
                rc = get_modes(&ld, g, "mode", HIL_SET_LOCKSTEP, 1, &set->mode, err);
            if (rc == 0)
                rc = get_seconds(&ld, g, "duration", 0.0, 0.0, 1e7, &set->duration_s, err);
            if (rc == 0)
                rc = get_seconds(&ld, g, "drain", 1.0, 0.0, 60.0, &set->drain_s, err);
            if (rc == 0)
                safe = get_list(&ld, g, "safe_first");
            set->safe_first = safe;
            if (rc == 0) {
                char *lanes = get_str(&ld, g, "lanes", "auto");
                set->lanes = strcmp(lanes, "on") == 0     ? HIL_SET_LANES_ON
                             : strcmp(lanes, "off") == 0  ? HIL_SET_LANES_OFF
                             : strcmp(lanes, "auto") == 0 ? HIL_SET_LANES_AUTO
                                                          : -1;
                if (set->lanes < 0) {
                    fail(&ld, g, "lanes", HIL_SET_ERROR_VALUE, err, "expected on, off or auto, got '%s'", lanes);
                    rc = -1;
                }
                g_free(lanes);
            }
            if (rc == 0)
                rc = read_auth(&ld, g, set, err);
        } else if (g_str_has_prefix(g, PROC_PREFIX)) {
            hil_set_proc_t p = {0};
            rc = read_proc(&ld, g, bin_dir, &p, err);
            g_array_append_val(procs, p);
        } else {
            fail(&ld, g, NULL, HIL_SET_ERROR_SYNTAX, err, "unknown group (expected [set] or [process NAME])");
            rc = -1;
        }
    }
    set->n = (int)procs->len;
    set->procs = (hil_set_proc_t *)(void *)g_array_free(procs, FALSE);
    if (rc == 0 && set->n == 0) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SYNTAX, "%s:1: [set]: no [process NAME] group", path);
        rc = -1;
    }
    for (int k = 0; rc == 0 && set->safe_first && set->safe_first[k]; k++)
        if (!hil_set_find(set, set->safe_first[k])) {
            fail(&ld, "set", "safe_first", HIL_SET_ERROR_DEPEND, err, "no process '%s' in this set",
                 set->safe_first[k]);
            rc = -1;
        }
    int clocks = 0;
    for (int k = 0; rc == 0 && k < set->n; k++)
        if (set->procs[k].role == HIL_SET_ROLE_CLOCK && ++clocks > 1) {
            char *group = g_strconcat(PROC_PREFIX, set->procs[k].name, NULL);
            fail(&ld, group, "role", HIL_SET_ERROR_VALUE, err, "a set has at most one clock");
            g_free(group);
            rc = -1;
        }
    if (rc == 0)
        rc = order(&ld, set, err);
    if (rc == 0)
        rc = check_templates(set, err);
    g_strfreev(groups);
    g_key_file_free(ld.kf);
    g_hash_table_destroy(ld.lines);
    g_free(text);
    if (rc != 0) {
        hil_set_destroy(set);
        return NULL;
    }
    return set;
}

const hil_set_proc_t *hil_set_find(const hil_set_t *set, const char *name)
{
    for (int i = 0; i < set->n; i++)
        if (strcmp(set->procs[i].name, name) == 0)
            return &set->procs[i];
    return NULL;
}

int hil_set_append_args(hil_set_t *set, const char *spec, GError **err)
{
    const char *colon = spec ? strchr(spec, ':') : NULL;
    if (!colon || colon == spec) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE, "--append-args: expected PROCESS:ARGS, got '%s'",
                    spec ? spec : "");
        return -1;
    }
    char *name = g_strndup(spec, (gsize)(colon - spec));
    hil_set_proc_t *p = (hil_set_proc_t *)hil_set_find(set, name);
    int rc = -1;
    gchar **split = NULL;
    GError *perr = NULL;
    if (!p) {
        GString *names = g_string_new(NULL);
        for (int i = 0; i < set->n; i++)
            g_string_append_printf(names, "%s%s", i ? ", " : "", set->procs[i].name);
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SELECT, "--append-args: %s has no process '%s' (it has %s)",
                    set->path, name, names->str);
        g_string_free(names, TRUE);
    } else if (colon[1] && !g_shell_parse_argv(colon + 1, NULL, &split, &perr)) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE, "--append-args: %s: '%s': %s", name, colon + 1,
                    perr->message);
        g_error_free(perr);
    } else {
        char *args = *p->args ? g_strdup_printf("%s %s", p->args, colon + 1) : g_strdup(colon + 1);
        g_free(p->args);
        p->args = args;
        rc = 0;
    }
    g_strfreev(split);
    g_free(name);
    return rc;
}

int hil_set_select(hil_set_t *set, unsigned mode, const char *only, const char *host, GError **err)
{
    char **names = only ? g_strsplit(only, ",", -1) : NULL;
    for (int k = 0; names && names[k]; k++) {
        g_strstrip(names[k]);
        if (*names[k] && !hil_set_find(set, names[k])) {
            g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SELECT, "--only: no process '%s' in %s", names[k], set->path);
            g_strfreev(names);
            return -1;
        }
    }
    int n = 0;
    for (int i = 0; i < set->n; i++) {
        hil_set_proc_t *p = &set->procs[i];
        p->selected = (p->modes & mode) != 0 && (!names || g_strv_contains((const char *const *)names, p->name)) &&
                      (!host || strcmp(p->host, host) == 0);
        n += p->selected;
    }
    g_strfreev(names);
    if (n == 0) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_SELECT, "%s: no process selected (mode %s%s%s%s%s)", set->path,
                    mode == HIL_SET_LOCKSTEP ? "lockstep" : "realtime", only ? ", --only " : "", only ? only : "",
                    host ? ", --host " : "", host ? host : "");
        return -1;
    }
    return n;
}

char *hil_set_participants(const hil_set_t *set, unsigned mode, int all_hosts)
{
    GString *s = g_string_new(NULL);
    for (int i = 0; i < set->n; i++) {
        const hil_set_proc_t *p = &set->procs[i];
        if (p->lockstep && p->role != HIL_SET_ROLE_CLOCK && (p->modes & mode) && (all_hosts || p->selected))
            g_string_append_printf(s, "%s%s", s->len ? "," : "", p->name);
    }
    return g_string_free(s, FALSE);
}
