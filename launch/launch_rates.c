/* The set's rates, asked of its producers (launch/launch_rates.h). */
#include "launch/launch_rates.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/hil_node.h"
#include "common/hil_time.h"

int launch_rates_take_line(launch_rates_t *r, const char *line, const char *who)
{
    char **f = g_strsplit_set(line, " \t", -1);
    int rc = -1;
    if (g_strv_length(f) == 2 && *f[0] && !strpbrk(f[0], "=,")) {
        char *end = NULL;
        double hz = g_ascii_strtod(f[1], &end);
        if (end && end != f[1] && !*end && isfinite(hz) && hz > 0.0) {
            double *old = g_hash_table_lookup(r->hz, f[0]);
            if (!old) {
                double *v = g_new(double, 1);
                *v = hz;
                g_hash_table_insert(r->hz, g_strdup(f[0]), v);
                g_hash_table_insert(r->by, g_strdup(f[0]), (gpointer)who);
            } else if (hz > *old) {
                *old = hz;
            }
            rc = 0;
        }
    }
    g_strfreev(f);
    return rc;
}

typedef struct query {
    GPid pid;
    int fd[2]; /* stdout, stderr; -1 once at their end */
    GString *out[2];
    int status;
    int reaped;
} query_t;

static int in_dir(const char *path, const char *dir)
{
    if (!path || !dir)
        return 0;
    char *d = g_path_get_dirname(path);
    char *a = g_canonicalize_filename(d, NULL), *b = g_canonicalize_filename(dir, NULL);
    int same = strcmp(a, b) == 0;
    g_free(d);
    g_free(a);
    g_free(b);
    return same;
}

/* Read what the queries write until every one is at its end or deadline. */
static void read_all(query_t *q, int n, int64_t deadline_us)
{
    struct pollfd *pfd = g_new(struct pollfd, 2 * n + 1);
    int *who = g_new(int, 2 * n + 1);
    for (;;) {
        int k = 0;
        for (int i = 0; i < n; i++)
            for (int s = 0; s < 2; s++)
                if (q[i].fd[s] >= 0) {
                    pfd[k] = (struct pollfd){.fd = q[i].fd[s], .events = POLLIN};
                    who[k++] = 2 * i + s;
                }
        int64_t left = deadline_us - hil_mono_us();
        if (k == 0 || left <= 0)
            break;
        int r = poll(pfd, (nfds_t)k, (int)((left + 999) / 1000));
        if (r < 0 && errno != EINTR)
            break;
        for (int j = 0; r > 0 && j < k; j++) {
            if (!pfd[j].revents)
                continue;
            query_t *x = &q[who[j] / 2];
            int s = who[j] % 2;
            char buf[4096];
            ssize_t got = read(x->fd[s], buf, sizeof buf);
            if (got > 0 && x->out[s]->len < 65536) {
                g_string_append_len(x->out[s], buf, got);
            } else if (got == 0 || (got < 0 && errno != EINTR && errno != EAGAIN)) {
                close(x->fd[s]);
                x->fd[s] = -1;
            }
        }
    }
    g_free(pfd);
    g_free(who);
}

void launch_rates_collect(launch_rates_t *r, const launch_child_t *c, int n, const char *bin_dir, char ***warn)
{
    r->hz = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    r->by = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    r->handover = g_new0(int64_t, n > 0 ? n : 1);
    r->n = n;
    GPtrArray *w = g_ptr_array_new();
    query_t *q = g_new0(query_t, n > 0 ? n : 1);
    for (int i = 0; i < n; i++) {
        q[i].pid = 0;
        q[i].fd[0] = q[i].fd[1] = -1;
        q[i].out[0] = g_string_new(NULL);
        q[i].out[1] = g_string_new(NULL);
        if (!c[i].argv || !in_dir(c[i].argv[0], bin_dir))
            continue;
        guint argc = g_strv_length(c[i].argv);
        char **argv = g_new0(char *, argc + 2);
        memcpy(argv, c[i].argv, argc * sizeof *argv);
        argv[argc] = (char *)"--print-rates";
        GError *err = NULL;
        if (!g_spawn_async_with_pipes(NULL, argv, c[i].env, G_SPAWN_DO_NOT_REAP_CHILD, NULL, NULL, &q[i].pid, NULL,
                                      &q[i].fd[0], &q[i].fd[1], &err)) {
            g_ptr_array_add(w, g_strdup_printf("%s: its rates unknown (%s)", c[i].p->name, err->message));
            g_error_free(err);
            q[i].pid = 0;
        }
        g_free(argv);
    }
    read_all(q, n, hil_mono_us() + (int64_t)(LAUNCH_RATES_WAIT_S * 1e6));
    for (int i = 0; i < n; i++) {
        if (!q[i].pid)
            continue;
        for (int s = 0; s < 2; s++)
            if (q[i].fd[s] >= 0) { /* past the deadline */
                close(q[i].fd[s]);
                q[i].fd[s] = -1;
                kill(q[i].pid, SIGKILL);
            }
        int st = 0;
        while (waitpid(q[i].pid, &st, 0) < 0 && errno == EINTR)
            ;
        g_spawn_close_pid(q[i].pid);
        const char *name = c[i].p->name;
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
            /* not one of the skeleton's programs (hil-clock, hil-replay): no rates of its own to say */
            if (!strstr(q[i].out[1]->str, "--print-rates")) {
                char *first = g_strndup(q[i].out[1]->str, strcspn(q[i].out[1]->str, "\n"));
                g_ptr_array_add(w,
                                g_strdup_printf("%s: its rates unknown (--print-rates: %s%s%s); its channels are "
                                                "not rate-checked",
                                                name, WIFEXITED(st) ? "exit " : "killed", *first ? ": " : "", first));
                g_free(first);
            }
            continue;
        }
        char **lines = g_strsplit(q[i].out[0]->str, "\n", -1);
        GPtrArray *mine = g_ptr_array_new();
        for (char **l = lines; *l; l++) {
            if (!**l)
                continue;
            if (launch_rates_take_line(r, *l, name) != 0)
                g_ptr_array_add(w, g_strdup_printf("%s: --print-rates: not CHANNEL HZ: '%.80s'", name, *l));
            else
                g_ptr_array_add(mine, *l);
        }
        /* its channels' longest handover, at the rates the table settled on */
        for (guint k = 0; k < mine->len; k++) {
            char *ch = g_strndup(mine->pdata[k], strcspn(mine->pdata[k], " \t"));
            const double *hz = g_hash_table_lookup(r->hz, ch);
            int64_t h = hil_node_owner_handover_us(hz ? *hz : 0.0);
            if (h > r->handover[i])
                r->handover[i] = h;
            g_free(ch);
        }
        g_ptr_array_free(mine, TRUE);
        g_strfreev(lines);
    }
    for (int i = 0; i < n; i++) {
        g_string_free(q[i].out[0], TRUE);
        g_string_free(q[i].out[1], TRUE);
    }
    g_free(q);
    g_ptr_array_add(w, NULL);
    *warn = (char **)g_ptr_array_free(w, FALSE);
}

void launch_rates_clear(launch_rates_t *r)
{
    if (r->hz)
        g_hash_table_destroy(r->hz);
    if (r->by)
        g_hash_table_destroy(r->by);
    g_free(r->handover);
    *r = (launch_rates_t){0};
}

static gint by_name(gconstpointer a, gconstpointer b) { return strcmp(a, b); }

char *launch_rates_env(const launch_rates_t *r)
{
    GString *s = g_string_new(NULL);
    if (!r->hz)
        return g_string_free(s, FALSE);
    GList *keys = g_list_sort(g_hash_table_get_keys(r->hz), by_name);
    for (GList *l = keys; l; l = l->next) {
        char hz[G_ASCII_DTOSTR_BUF_SIZE];
        g_ascii_dtostr(hz, sizeof hz, *(const double *)g_hash_table_lookup(r->hz, l->data));
        g_string_append_printf(s, "%s%s=%s", l == keys ? "" : ",", (const char *)l->data, hz);
    }
    g_list_free(keys);
    return g_string_free(s, FALSE);
}
