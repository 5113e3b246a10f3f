/* hil-rsi-robot's process (rig/rsi.h, rig/main_rsi_robot.c): one emulated
 * robot controller on UDP, cycle by cycle on the monotonic clock. At the
 * end it prints (and with --stats writes) its figures: cycles, late
 * answers, the answer latency p50, p99 and max, so that a lab can repeat
 * the measurement of docs/RIG.md ("RSI timing"). */
#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "common/hil_time.h"
#include "rig/rsi.h"

static volatile sig_atomic_t quit;
static void on_signal(int sig)
{
    (void)sig;
    quit = 1;
}

static int load_all(const rig_rsi_robot_opts_t *o, rig_robot_t *robot, rig_servo_config_t *servo, rig_rsi_config_t *cfg,
                    GError **err)
{
    hil_config_t *c = hil_config_load(o->robot_path ? o->robot_path : "config/rig/kr16.ini", err);
    if (!c)
        return -1;
    int rc = rig_robot_load(c, robot, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    if (rc != 0)
        return -1;
    /* the servo model only: the rest of rig.ini is hil-rig's */
    if (!(c = hil_config_load(o->rig_path ? o->rig_path : "config/rig/rig.ini", err)))
        return -1;
    static const char *const known[] = {"robot_a", "robot_b", "tool_a",     "mockup_b",
                                        "scene",   "servo",   "supervisor", NULL};
    static const char *const owned[] = {"servo", NULL};
    int every;
    rc = rig_servo_config_read(c, servo, &every, err) != 0 || hil_config_finish_groups(c, known, owned, err) != 0;
    hil_config_destroy(c);
    if (rc != 0)
        return -1;
    if (rig_rsi_config_load(o->rsi_path ? o->rsi_path : "config/rig/rsi.ini", robot, cfg, err) != 0)
        return -1;
    servo->cycle = cfg->cycle; /* the robot's servo runs on the RSI cycle */
    double nd = servo->delay / servo->cycle;
    if (fabs(nd - round(nd)) > 1e-6) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "[servo] delay %.4f s is no whole number of RSI cycles", servo->delay);
        return -1;
    }
    return 0;
}

static int parse_list6(const char *s, double v[6])
{
    gchar **p = g_strsplit_set(s, ",;", -1);
    int n = 0, ok = 1;
    for (; p[n] && ok; n++) {
        char *end;
        if (n >= 6 || !isfinite(v[n] = g_ascii_strtod(p[n], &end)) || end == p[n] || *end != '\0')
            ok = 0;
    }
    g_strfreev(p);
    return ok && n == 6 ? 0 : -1;
}

static void report(const rig_rsi_robot_t *e, const char *prog, const char *stats_path)
{
    char line[512];
    snprintf(line, sizeof line,
             "cycles %lld late %lld late_before_stop %lld late_run_max %d wrong_ipoc %lld bad %lld answers %lld "
             "answer_p50_us %lld answer_p99_us %lld answer_max_us %lld stopped %d",
             (long long)e->cycles, (long long)e->late, (long long)(e->late - (e->stopped_late ? e->late_run : 0)),
             e->late_run_max, (long long)e->wrong_ipoc, (long long)e->bad, (long long)e->lat_n,
             (long long)rig_rsi_robot_latency(e, 0.50), (long long)rig_rsi_robot_latency(e, 0.99),
             (long long)rig_rsi_robot_latency(e, 1.0), e->stopped);
    printf("%s: robot %c rsi %s\n", prog, 'A' + e->r, line);
    if (e->stopped)
        printf("%s: robot %c %s\n", prog, 'A' + e->r, e->stop_text);
    fflush(stdout);
    if (stats_path) {
        FILE *f = fopen(stats_path, "w");
        if (!f) {
            fprintf(stderr, "%s: --stats %s: %s\n", prog, stats_path, g_strerror(errno));
            return;
        }
        gchar **kv = g_strsplit(line, " ", -1);
        fprintf(f, "robot=%c\n", 'A' + e->r);
        for (int i = 0; kv[i] && kv[i + 1]; i += 2)
            fprintf(f, "%s=%s\n", kv[i], kv[i + 1]);
        g_strfreev(kv);
        fclose(f);
    }
}

/* The socket to the sensor: connected (the kernel then drops datagrams of
 * any other sender), from the config's robot_port when it names one. */
static int open_socket(const rig_rsi_config_t *cfg, int r, const char *sensor, GError **err)
{
    struct sockaddr_in to = {.sin_family = AF_INET}, me = {.sin_family = AF_INET};
    char host[64];
    int port = cfg->robot[r].port;
    g_strlcpy(host, cfg->bind, sizeof host);
    if (sensor) {
        const char *colon = strrchr(sensor, ':');
        if (!colon || colon == sensor || (size_t)(colon - sensor) >= sizeof host || (port = atoi(colon + 1)) <= 0) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "--sensor: expected HOST:PORT, got '%s'",
                        sensor);
            return -1;
        }
        memcpy(host, sensor, (size_t)(colon - sensor));
        host[colon - sensor] = '\0';
    }
    to.sin_port = htons((uint16_t)port);
    me.sin_port = htons((uint16_t)cfg->robot[r].robot_port);
    int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (port <= 0 || inet_pton(AF_INET, host, &to.sin_addr) != 1 ||
        inet_pton(AF_INET, cfg->robot[r].host, &me.sin_addr) != 1 || fd < 0 ||
        bind(fd, (struct sockaddr *)&me, sizeof me) != 0 || connect(fd, (struct sockaddr *)&to, sizeof to) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_FILE, "cannot reach the sensor %s:%d from %s:%d: %s", host,
                    port, cfg->robot[r].host, cfg->robot[r].robot_port, g_strerror(errno));
        if (fd >= 0)
            close(fd);
        return -1;
    }
    return fd;
}

static int64_t ts_us(const struct timespec *t) { return (int64_t)t->tv_sec * 1000000 + t->tv_nsec / 1000; }

/* One cycle from its start t0: the packet, the answer until t0 + cycle. 0, or -1 on a socket error. */
static int cycle(rig_rsi_robot_t *e, int fd, int64_t t0, int64_t cyc)
{
    char buf[RIG_RSI_PACKET_MAX + 1];
    int n = rig_rsi_robot_packet(e, buf, sizeof buf);
    if (n < 0 || send(fd, buf, (size_t)n, 0) != n)
        return errno == ECONNREFUSED ? 0 : -1; /* no sensor yet: the cycle goes unanswered */
    const int64_t sent = hil_mono_us();
    for (;;) {
        int64_t left = t0 + cyc - hil_mono_us();
        struct pollfd pf = {.fd = fd, .events = POLLIN};
        int pr = poll(&pf, 1, left > 0 ? (int)((left + 999) / 1000) : 0);
        if (pr <= 0 || quit)
            return pr < 0 && errno != EINTR ? -1 : 0;
        ssize_t m = recv(fd, buf, sizeof buf - 1, MSG_DONTWAIT);
        if (m < 0)
            continue; /* ECONNREFUSED of an earlier send: the sensor is not up */
        rig_rsi_robot_answer(e, buf, (size_t)m, hil_mono_us() - sent);
        if (e->answered || hil_mono_us() >= t0 + cyc)
            return 0;
    }
}

int rig_rsi_robot_main(const rig_rsi_robot_opts_t *o, const char *prog)
{
    rig_robot_t robot;
    rig_servo_config_t servo;
    static rig_rsi_config_t cfg;
    g_autoptr(GError) err = NULL;
    if (load_all(o, &robot, &servo, &cfg, &err) != 0) {
        fprintf(stderr, "%s: %s\n", prog, err->message);
        return 2;
    }
    const char *nm = o->robot_name ? o->robot_name : "A";
    int r = g_ascii_strcasecmp(nm, "A") == 0 ? 0 : g_ascii_strcasecmp(nm, "B") == 0 ? 1 : -1;
    double start[6];
    if (r < 0 || (o->start && parse_list6(o->start, start) != 0) || (!o->start && !cfg.robot[r].have_start) ||
        !(o->seconds >= 0.0) || o->cycles < 0) {
        fprintf(stderr,
                "%s: --robot-name A or B; --start A1,..,A6 (deg) or [robot_x] start_deg; seconds, cycles >= 0\n", prog);
        return 2;
    }
    if (!o->start)
        memcpy(start, cfg.robot[r].start_deg, sizeof start);
    int fd = open_socket(&cfg, r, o->sensor, &err);
    if (fd < 0) {
        fprintf(stderr, "%s: %s\n", prog, err->message);
        return 1;
    }
    static rig_rsi_robot_t e; /* its latency histogram is large */
    rig_rsi_robot_init(&e, &cfg, r, &servo, &robot, start, 0);
    struct sigaction sa = {.sa_handler = on_signal};
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    if (cfg.rt_priority > 0 && rig_rsi_set_realtime(cfg.rt_priority) != 0)
        fprintf(stderr, "%s: rt_priority %d refused (%s): normal scheduling, late answers more likely\n", prog,
                cfg.rt_priority, g_strerror(errno));
    const int64_t cyc = llround(cfg.cycle * 1e6);
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    const int64_t t_start = ts_us(&next), wait_us = llround((o->wait > 0.0 ? o->wait : 30.0) * 1e6);
    int rc = 0;
    printf("%s: robot %c to the sensor every %.0f ms from A1..A6 = %.3f, %.3f, %.3f, %.3f, %.3f, %.3f deg\n", prog,
           'A' + r, cfg.cycle * 1e3, start[0], start[1], start[2], start[3], start[4], start[5]);
    fflush(stdout);
    while (!quit) {
        if (cycle(&e, fd, ts_us(&next), cyc) != 0) {
            fprintf(stderr, "%s: socket: %s\n", prog, g_strerror(errno));
            rc = 1;
            break;
        }
        if (!rig_rsi_robot_cycle_end(&e)) {
            rc = 1;
            break;
        }
        if (!e.sensor_seen && ts_us(&next) - t_start > wait_us) {
            fprintf(stderr, "%s: no answer from the sensor within %.1f s\n", prog, (double)wait_us * 1e-6);
            rc = 1;
            break;
        }
        if ((o->cycles > 0 && e.cycles >= o->cycles) ||
            (o->seconds > 0.0 && (double)(ts_us(&next) - t_start) * 1e-6 >= o->seconds))
            break;
        next.tv_nsec += (long)(cyc * 1000);
        while (next.tv_nsec >= 1000000000L) {
            next.tv_nsec -= 1000000000L;
            next.tv_sec++;
        }
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR && !quit) {
        }
    }
    close(fd);
    report(&e, prog, o->stats_path);
    return rc;
}
