/* One process of a hil-launch set (launch/launch_child.h). */
#include "launch/launch_child.h"

#include <errno.h>
#include <fcntl.h>
#include <glib-unix.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

int64_t launch_mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

void launch_child_init(launch_child_t *c, const hil_set_proc_t *p, launch_child_line_fn on_line,
                       launch_child_exit_fn on_exit, void *user)
{
    *c = (launch_child_t){.p = p,
                          .state = p->selected ? LAUNCH_CHILD_PENDING : LAUNCH_CHILD_SKIPPED,
                          .pids = g_array_new(FALSE, FALSE, sizeof(GPid)),
                          .fd = {-1, -1},
                          .partial = {g_string_new(NULL), g_string_new(NULL)},
                          .on_line = on_line,
                          .on_exit = on_exit,
                          .user = user};
}

void launch_child_clear(launch_child_t *c)
{
    for (guint k = 0; c->pids && k < c->pids->len; k++)
        kill(-g_array_index(c->pids, GPid, k), SIGKILL); /* no orphans, whatever happened */
    if (c->log)
        fclose(c->log);
    g_strfreev(c->argv);
    g_strfreev(c->env);
    g_free(c->intr_detail);
    if (c->pids)
        g_array_free(c->pids, TRUE);
    for (int k = 0; k < 2; k++)
        if (c->partial[k])
            g_string_free(c->partial[k], TRUE);
}

int launch_child_prepare(launch_child_t *c, const hil_set_t *set, const hil_set_vars_t *vars, const char *url,
                         GError **err)
{
    c->argv = hil_set_argv(set, c->p, vars, err);
    char **env = c->argv ? hil_set_env(set, c->p, vars, err) : NULL;
    if (!c->argv || !env) {
        g_strfreev(env);
        return -1;
    }
    c->env = g_get_environ();
    c->env = g_environ_setenv(c->env, "LCM_DEFAULT_URL", url, TRUE);
    for (int k = 0; env[k]; k++) {
        char *eq = strchr(env[k], '=');
        *eq = '\0';
        c->env = g_environ_setenv(c->env, env[k], eq + 1, TRUE);
    }
    g_strfreev(env);
    return 0;
}

static void child_setup(gpointer user)
{
    pid_t parent = (pid_t)GPOINTER_TO_INT(user);
    setpgid(0, 0); /* its own group: Ctrl-C reaches the launcher only, which stops the set in order */
    prctl(PR_SET_PDEATHSIG, SIGKILL); /* no orphans, even if the launcher is killed */
    if (getppid() != parent)
        _exit(127);
}

/* Which of a child's two pipes a source reads. */
typedef struct fdref {
    launch_child_t *c;
    int which;
} fdref_t;

static void flush_partial(launch_child_t *c, int k)
{
    if (c->partial[k]->len) {
        c->on_line(c->user, c, c->partial[k]->str);
        g_string_truncate(c->partial[k], 0);
    }
}

static gboolean on_output(gint fd, GIOCondition cond, gpointer user)
{
    (void)cond;
    fdref_t *r = user;
    launch_child_t *c = r->c;
    char buf[8192];
    for (;;) {
        ssize_t n = read(fd, buf, sizeof buf);
        if (n > 0) {
            if (c->log)
                fwrite(buf, 1, (size_t)n, c->log); /* kept whole */
            for (ssize_t k = 0; k < n; k++) {
                if (buf[k] == '\n') {
                    c->on_line(c->user, c, c->partial[r->which]->str);
                    g_string_truncate(c->partial[r->which], 0);
                } else {
                    g_string_append_c(c->partial[r->which], buf[k]);
                }
            }
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EINTR))
            return G_SOURCE_CONTINUE;
        /* end of file: the process closed it (exited) */
        flush_partial(c, r->which);
        if (c->log)
            fflush(c->log);
        close(fd);
        c->fd[r->which] = -1;
        c->fd_src[r->which] = 0;
        return G_SOURCE_REMOVE;
    }
}

static void on_reaped(GPid pid, gint status, gpointer user)
{
    launch_child_t *c = user;
    g_spawn_close_pid(pid);
    kill(-pid, SIGKILL); /* whatever it left behind in its group */
    c->status = status;
    c->state = LAUNCH_CHILD_EXITED;
    c->w.running = 0;
    c->on_exit(c->user, c);
}

int launch_child_spawn(launch_child_t *c, int sim_paced, GError **err)
{
    int out = -1, errfd = -1;
    GPid pid;
    if (!g_spawn_async_with_pipes(NULL, c->argv, c->env, G_SPAWN_DO_NOT_REAP_CHILD | G_SPAWN_STDIN_FROM_DEV_NULL,
                                  child_setup, GINT_TO_POINTER(getpid()), &pid, NULL, &out, &errfd, err))
        return -1;
    setpgid(pid, pid); /* also from here: no race with the first kill */
    c->pid = pid;
    g_array_append_val(c->pids, pid);
    c->state = LAUNCH_CHILD_RUNNING;
    c->w = (launch_watch_t){.started_us = launch_mono_us(), .running = 1, .sim_paced = sim_paced};
    c->ready = 0; /* the launcher's: ready = started after ready_delay, or at the first heartbeat */
    int fds[2] = {out, errfd};
    for (int k = 0; k < 2; k++) {
        fcntl(fds[k], F_SETFL, fcntl(fds[k], F_GETFL) | O_NONBLOCK);
        c->fd[k] = fds[k];
        fdref_t *r = g_new(fdref_t, 1);
        *r = (fdref_t){c, k};
        c->fd_src[k] =
            g_unix_fd_add_full(G_PRIORITY_DEFAULT, fds[k], G_IO_IN | G_IO_HUP | G_IO_ERR, on_output, r, g_free);
    }
    g_child_watch_add_full(G_PRIORITY_DEFAULT, pid, on_reaped, c, NULL);
    return 0;
}

static void plain_setup(gpointer user)
{
    if (GPOINTER_TO_INT(user))
        setpgid(0, 0);
}

static int open_out(const char *path, GError **err)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0)
        g_set_error(err, G_FILE_ERROR, g_file_error_from_errno(errno), "cannot write %s: %s", path, strerror(errno));
    return fd;
}

GPid launch_child_spawn_plain(const char *const *argv, const char *out_path, const char *err_path, const char *cwd,
                              int own_group, GError **err)
{
    int out = out_path ? open_out(out_path, err) : -1;
    if (out_path && out < 0)
        return -1;
    int errfd = !err_path ? -1 : out_path && strcmp(err_path, out_path) == 0 ? out : open_out(err_path, err);
    if (err_path && errfd < 0) {
        if (out >= 0)
            close(out);
        return -1;
    }
    GPid pid = -1;
    if (!g_spawn_async_with_fds(cwd, (gchar **)argv, NULL, G_SPAWN_DO_NOT_REAP_CHILD, plain_setup,
                                GINT_TO_POINTER(own_group), &pid, -1, out, errfd, err))
        pid = -1;
    else if (own_group)
        setpgid(pid, pid); /* also from here: no race with the first kill */
    if (errfd >= 0 && errfd != out)
        close(errfd);
    if (out >= 0)
        close(out);
    return pid;
}

void launch_child_signal(launch_child_t *c, int sig)
{
    if (kill(-c->pid, sig) != 0)
        kill(c->pid, sig);
}

void launch_child_drain(launch_child_t *c)
{
    for (int k = 0; k < 2; k++)
        if (c->fd[k] >= 0) {
            g_source_remove(c->fd_src[k]);
            fdref_t r = {c, k};
            fcntl(c->fd[k], F_SETFL, fcntl(c->fd[k], F_GETFL) & ~O_NONBLOCK);
            while (on_output(c->fd[k], G_IO_IN, &r) == G_SOURCE_CONTINUE)
                ;
        }
}

/* Resident memory of pid in KiB (VmRSS), or -1. */
static long rss_kib(GPid pid)
{
    char path[64], *text = NULL;
    g_snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    long kib = -1;
    if (g_file_get_contents(path, &text, NULL, NULL)) {
        const char *l = strstr(text, "VmRSS:");
        if (l)
            kib = strtol(l + 6, NULL, 10);
    }
    g_free(text);
    return kib;
}

void launch_child_sample_rss(launch_child_t *c, int n, int64_t now_us, int64_t *last_us, double warmup_s)
{
    if (now_us - *last_us < 1000000)
        return;
    *last_us = now_us;
    for (int i = 0; i < n; i++) {
        if (c[i].state != LAUNCH_CHILD_RUNNING)
            continue;
        long k = rss_kib(c[i].pid);
        if (k < 0)
            continue;
        if (!c[i].rss_first_kib)
            c[i].rss_first_kib = k;
        if (!c[i].rss_warm_kib && now_us - c[i].w.started_us >= (int64_t)(warmup_s * 1e6))
            c[i].rss_warm_kib = k;
        c[i].rss_last_kib = k;
        if (k > c[i].rss_max_kib)
            c[i].rss_max_kib = k;
    }
}

char *launch_child_describe_status(int status)
{
    if (WIFEXITED(status))
        return g_strdup_printf("exit status %d", WEXITSTATUS(status));
    if (WIFSIGNALED(status))
        return g_strdup_printf("killed by SIG%s", hil_set_signal_name(WTERMSIG(status)));
    return g_strdup_printf("wait status %d", status);
}
