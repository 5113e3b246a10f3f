/* The RSI sensor's UDP server (rig/rsi.h): one thread, both robots' ports,
 * each packet answered at once to its sender with the IPOC echoed and the
 * correction the rig set last (held until it sets another: the rig's loop
 * and the robots' cycles run on clocks of their own). The answer's
 * latency is measured from the packet's arrival (the kernel's receive
 * stamp, SO_TIMESTAMPNS) to the send; past the cycle it is late. Packets
 * from another sender than the robot's are refused and counted. */
#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/hil_time.h"
#include "rig/rsi.h"

typedef struct peer {
    int fd, port;
    struct in_addr host;
    int locked_port; /* the robot's source port (config, or the first packet's) */
    rig_rsi_status_t st;
    double ak[RIG_NJ];
    int64_t hist[RIG_RSI_HIST_BINS + 1];
} peer_t;

struct rig_rsi_server {
    rig_rsi_config_t cfg;
    peer_t peer[2];
    pthread_t thread;
    pthread_mutex_t mu;
    atomic_int stop;
    atomic_int realtime;
    int started;
};

int64_t rig_rsi_hist_percentile(const int64_t *hist, int64_t n, double frac)
{
    if (n <= 0)
        return -1;
    int64_t want = (int64_t)ceil(frac * (double)n), acc = 0;
    if (want < 1)
        want = 1;
    for (int b = 0; b <= RIG_RSI_HIST_BINS; b++) {
        acc += hist[b];
        if (acc >= want)
            return (int64_t)(b + 1) * RIG_RSI_HIST_US; /* the bin's upper edge */
    }
    return (int64_t)(RIG_RSI_HIST_BINS + 1) * RIG_RSI_HIST_US;
}

/* Monotonic time of a kernel receive stamp (CLOCK_REALTIME) taken now - age. */
static int64_t rx_time(struct msghdr *mh)
{
    int64_t now = hil_mono_us();
    for (struct cmsghdr *c = CMSG_FIRSTHDR(mh); c; c = CMSG_NXTHDR(mh, c))
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
            struct timespec ts, rt;
            memcpy(&ts, CMSG_DATA(c), sizeof ts);
            clock_gettime(CLOCK_REALTIME, &rt);
            int64_t age = ((int64_t)rt.tv_sec - ts.tv_sec) * 1000000 + (rt.tv_nsec - ts.tv_nsec) / 1000;
            if (age >= 0 && age < 1000000)
                return now - age;
        }
    return now;
}

static void serve(rig_rsi_server_t *s, peer_t *p)
{
    char buf[RIG_RSI_PACKET_MAX + 1], ctl[256];
    struct sockaddr_in from;
    struct iovec iov = {.iov_base = buf, .iov_len = sizeof buf - 1};
    struct msghdr mh = {.msg_name = &from,
                        .msg_namelen = sizeof from,
                        .msg_iov = &iov,
                        .msg_iovlen = 1,
                        .msg_control = ctl,
                        .msg_controllen = sizeof ctl};
    ssize_t n = recvmsg(p->fd, &mh, MSG_DONTWAIT);
    if (n < 0)
        return;
    const int64_t t_rx = rx_time(&mh);
    char who[64];
    snprintf(who, sizeof who, "%s:%d", inet_ntoa(from.sin_addr), ntohs(from.sin_port));
    pthread_mutex_lock(&s->mu);
    const int port = ntohs(from.sin_port);
    int foreign = from.sin_addr.s_addr != p->host.s_addr || (p->locked_port != 0 && port != p->locked_port);
    if (foreign) {
        p->st.foreign++;
        g_strlcpy(p->st.foreign_from, who, sizeof p->st.foreign_from);
        pthread_mutex_unlock(&s->mu);
        return;
    }
    rig_rsi_rob_t rob;
    char why[160];
    if ((size_t)n > RIG_RSI_PACKET_MAX || rig_rsi_parse_rob(buf, (size_t)n, &rob, why, sizeof why) != 0 ||
        !(rob.have & RIG_RSI_HAVE_AIPOS)) {
        p->st.bad++;
        pthread_mutex_unlock(&s->mu);
        return;
    }
    if (p->locked_port == 0)
        p->locked_port = port;
    if (!p->st.connected) {
        p->st.connected = 1;
        p->st.first_rx_us = t_rx;
        memcpy(p->st.first_aipos, rob.aipos, sizeof p->st.first_aipos);
    } else {
        memcpy(p->st.aipos_prev, p->st.last.aipos, sizeof p->st.aipos_prev);
        p->st.ipoc_prev = p->st.last.ipoc;
    }
    p->st.last = rob;
    p->st.last_rx_us = t_rx;
    p->st.packets++;
    rig_rsi_sen_t sen = {.ipoc = rob.ipoc, .have = s->cfg.receive | RIG_RSI_HAVE_IPOC};
    g_strlcpy(sen.type, s->cfg.sentype, sizeof sen.type);
    if (s->cfg.receive == RIG_RSI_HAVE_RKORR) {
        memcpy(sen.rkorr, p->ak, sizeof sen.rkorr); /* rig_rsi_server_set had rig_rsi_correction()'s */
        sen.rkorr_mask = 0x3fu;
    } else {
        memcpy(sen.ak, p->ak, sizeof sen.ak);
        sen.ak_mask = 0x3fu;
    }
    pthread_mutex_unlock(&s->mu);

    char out[RIG_RSI_PACKET_MAX];
    int len = rig_rsi_write_sen(&sen, out, sizeof out);
    if (len < 0 || sendto(p->fd, out, (size_t)len, 0, (struct sockaddr *)&from, sizeof from) != len)
        return;
    const int64_t lat = hil_mono_us() - t_rx;
    pthread_mutex_lock(&s->mu);
    p->st.answers++;
    int64_t b = lat / RIG_RSI_HIST_US;
    p->hist[b < 0 ? 0 : b > RIG_RSI_HIST_BINS ? RIG_RSI_HIST_BINS : b]++;
    if (lat > p->st.answer_us[2])
        p->st.answer_us[2] = lat;
    if ((double)lat * 1e-6 > s->cfg.cycle) {
        p->st.late++;
        p->st.late_run++;
    } else {
        p->st.late_run = 0;
    }
    pthread_mutex_unlock(&s->mu);
}

static void *loop(void *user)
{
    rig_rsi_server_t *s = user;
    if (s->cfg.rt_priority > 0 && rig_rsi_set_realtime(s->cfg.rt_priority) == 0)
        atomic_store(&s->realtime, 1);
    struct pollfd pf[2] = {{.fd = s->peer[0].fd, .events = POLLIN}, {.fd = s->peer[1].fd, .events = POLLIN}};
    while (!atomic_load(&s->stop)) {
        int n = poll(pf, 2, 20); /* the stop flag is seen within 20 ms */
        if (n <= 0)
            continue;
        for (int r = 0; r < 2; r++)
            if (pf[r].revents & POLLIN)
                serve(s, &s->peer[r]);
    }
    return NULL;
}

static int open_port(rig_rsi_server_t *s, int r, GError **err)
{
    peer_t *p = &s->peer[r];
    const rig_rsi_robot_config_t *rc = &s->cfg.robot[r];
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)rc->port)};
    if (inet_pton(AF_INET, s->cfg.bind, &a.sin_addr) != 1 || inet_pton(AF_INET, rc->host, &p->host) != 1) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "RSI: bind %s or robot %c's host %s is no IPv4 address", s->cfg.bind, 'A' + r, rc->host);
        return -1;
    }
    p->fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    int one = 1;
    if (p->fd < 0 || setsockopt(p->fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0 ||
        bind(p->fd, (struct sockaddr *)&a, sizeof a) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_FILE, "RSI: robot %c: cannot bind %s:%d: %s", 'A' + r,
                    s->cfg.bind, rc->port, g_strerror(errno));
        return -1;
    }
    socklen_t len = sizeof a;
    getsockname(p->fd, (struct sockaddr *)&a, &len);
    p->port = ntohs(a.sin_port);
    p->locked_port = rc->robot_port;
    return 0;
}

rig_rsi_server_t *rig_rsi_server_create(const rig_rsi_config_t *cfg, GError **err)
{
    rig_rsi_server_t *s = calloc(1, sizeof *s);
    if (!s) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "out of memory");
        return NULL;
    }
    s->cfg = *cfg;
    s->peer[0].fd = s->peer[1].fd = -1;
    /* priority inheritance: the cycle thread runs SCHED_FIFO ([rsi]
     * rt_priority); without it, a main thread preempted while it holds the
     * lock (by a camera render at the set's own priority) made answers tens
     * of ms late (priority inversion: 11 late in a row stopped a robot) */
    pthread_mutexattr_t ma;
    pthread_mutexattr_init(&ma);
    pthread_mutexattr_setprotocol(&ma, PTHREAD_PRIO_INHERIT);
    pthread_mutex_init(&s->mu, &ma);
    pthread_mutexattr_destroy(&ma);
    atomic_init(&s->stop, 0);
    atomic_init(&s->realtime, 0);
    if (open_port(s, 0, err) != 0 || open_port(s, 1, err) != 0) {
        rig_rsi_server_destroy(s);
        return NULL;
    }
    if (pthread_create(&s->thread, NULL, loop, s) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, 0, "RSI: cannot start the server thread");
        rig_rsi_server_destroy(s);
        return NULL;
    }
    s->started = 1;
    return s;
}

void rig_rsi_server_destroy(rig_rsi_server_t *s)
{
    if (!s)
        return;
    if (s->started) {
        atomic_store(&s->stop, 1);
        pthread_join(s->thread, NULL);
    }
    for (int r = 0; r < 2; r++)
        if (s->peer[r].fd >= 0)
            close(s->peer[r].fd);
    pthread_mutex_destroy(&s->mu);
    free(s);
}

int rig_rsi_server_port(const rig_rsi_server_t *s, int r) { return s->peer[r].port; }

int rig_rsi_server_realtime(rig_rsi_server_t *s) { return atomic_load(&s->realtime); }

int rig_rsi_set_realtime(int prio)
{
    struct sched_param sp = {.sched_priority = prio};
    int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc != 0)
        errno = rc;
    return rc == 0 ? 0 : -1;
}

void rig_rsi_server_set(rig_rsi_server_t *s, int r, const double ak[RIG_NJ])
{
    pthread_mutex_lock(&s->mu);
    memcpy(s->peer[r].ak, ak, sizeof s->peer[r].ak);
    pthread_mutex_unlock(&s->mu);
}

void rig_rsi_server_poll(rig_rsi_server_t *s, int r, rig_rsi_status_t *st)
{
    pthread_mutex_lock(&s->mu);
    peer_t *p = &s->peer[r];
    *st = p->st;
    st->answer_us[0] = rig_rsi_hist_percentile(p->hist, p->st.answers, 0.50);
    st->answer_us[1] = rig_rsi_hist_percentile(p->hist, p->st.answers, 0.99);
    pthread_mutex_unlock(&s->mu);
}
