/* The URL's claim (launch/launch_claim.h). */
#include "launch/launch_claim.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "common/hil_node.h"

int launch_claim_names(const char *url, int lanes, const char *host, char **names)
{
    char *suffix = host ? g_strdup_printf(" host %s", host) : g_strdup("");
    int n = 0, port = 0;
    const char *p = g_str_has_prefix(url, "udpm://") ? url + 7 : NULL;
    const char *colon = p ? strchr(p, ':') : NULL;
    if (colon && sscanf(colon + 1, "%d", &port) == 1 && port > 0 && port <= 65535) {
        for (int k = 0; k < (lanes ? HIL_NODE_LANES : 1) && n < LAUNCH_CLAIM_MAX; k++)
            if (port + k * HIL_NODE_LANE_STRIDE <= 65535)
                names[n++] = g_strdup_printf("hil-launch udpm port %d%s", port + k * HIL_NODE_LANE_STRIDE, suffix);
    } else {
        names[n++] = g_strdup_printf("hil-launch %.80s%s", url, suffix);
    }
    g_free(suffix);
    return n;
}

static socklen_t abstract_addr(struct sockaddr_un *a, const char *name)
{
    memset(a, 0, sizeof *a);
    a->sun_family = AF_UNIX;
    size_t len = strlen(name);
    if (len > sizeof a->sun_path - 1)
        len = sizeof a->sun_path - 1;
    memcpy(a->sun_path + 1, name, len); /* sun_path[0] = '\0': the abstract namespace */
    return (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + len);
}

/* The pid of the process listening on name, 0 if unknown. */
static pid_t holder_of(const char *name)
{
    struct sockaddr_un a;
    socklen_t len = abstract_addr(&a, name);
    int s = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0); /* a full backlog: no wait */
    pid_t pid = 0;
    if (s >= 0 && connect(s, (struct sockaddr *)&a, len) == 0) {
        struct ucred cr;
        socklen_t cl = sizeof cr;
        if (getsockopt(s, SOL_SOCKET, SO_PEERCRED, &cr, &cl) == 0)
            pid = cr.pid;
    }
    if (s >= 0)
        close(s);
    return pid;
}

int launch_claim(char *const *names, int n, int *fds, pid_t *holder_pid, int *held)
{
    for (int k = 0; k < n; k++) {
        struct sockaddr_un a;
        socklen_t len = abstract_addr(&a, names[k]);
        int s = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (s >= 0 && bind(s, (struct sockaddr *)&a, len) == 0 && listen(s, 4) == 0) {
            fds[k] = s;
            continue;
        }
        int e = errno;
        if (s >= 0)
            close(s);
        launch_claim_release(fds, k);
        if (e != EADDRINUSE) {
            errno = e;
            return -2;
        }
        *held = k;
        *holder_pid = holder_of(names[k]);
        return -1;
    }
    return n;
}

void launch_claim_release(int *fds, int n)
{
    for (int k = 0; k < n; k++)
        if (fds[k] >= 0) {
            close(fds[k]);
            fds[k] = -1;
        }
}

char *launch_claim_holder(pid_t pid)
{
    char *path = g_strdup_printf("/proc/%d/cmdline", (int)pid);
    char *raw = NULL;
    gsize len = 0;
    if (pid <= 0 || !g_file_get_contents(path, &raw, &len, NULL)) {
        g_free(path);
        return pid > 0 ? g_strdup_printf("hil-launch pid %d", (int)pid) : g_strdup("a launcher on this host");
    }
    for (gsize k = 0; k < len; k++)
        if (!raw[k])
            raw[k] = ' ';
    g_strstrip(raw);
    if (strlen(raw) > 80)
        strcpy(raw + 77, "...");
    char *out = g_strdup_printf("hil-launch pid %d: %s", (int)pid, raw);
    g_free(raw);
    g_free(path);
    return out;
}
