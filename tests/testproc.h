/* Helpers for tests that run the testbed's executables as processes:
 * spawning with captured output, waiting with a time-out while handling
 * LCM, and recording every channel's payloads as SHA-256 digests.
 * Header-only (static) so that each test binary stays one file.
 * Executables come from $HIL_BIN (tools/run-tests.sh), else build/bin. */
#pragma once

#include <check.h>
#include <fcntl.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <lcm/lcm.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "common/hil_node.h"
#include "common/hil_time.h"

static inline int64_t tp_mono_us(void)
{
    return hil_mono_us();
}

/* Path of an executable; the caller must g_free() it. */
static inline char *tp_bin(const char *name)
{
    const char *dir = getenv("HIL_BIN");
    return g_build_filename(dir && *dir ? dir : "build/bin", name, NULL);
}

/* Repository root: $HIL_ROOT, else the current directory. */
static inline const char *tp_root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

/* A scratch directory for process output; tp_dir_remove() deletes it. */
static inline char *tp_dir_new(const char *prefix)
{
    char *tmpl = g_strdup_printf("%s-XXXXXX", prefix);
    char *dir = g_dir_make_tmp(tmpl, NULL);
    g_free(tmpl);
    ck_assert_ptr_nonnull(dir);
    return dir;
}

static inline void tp_dir_remove(char *dir)
{
    GDir *d = g_dir_open(dir, 0, NULL);
    const char *f;
    while (d && (f = g_dir_read_name(d))) {
        char *p = g_build_filename(dir, f, NULL);
        g_unlink(p);
        g_free(p);
    }
    if (d)
        g_dir_close(d);
    g_rmdir(dir);
    g_free(dir);
}

/* Start argv (NULL-terminated, argv[0] the executable's path), stdout and
 * stderr into dir/<tag>.out and dir/<tag>.err, in directory cwd (NULL: this
 * one). */
static inline pid_t tp_spawn_argv(const char *dir, const char *tag, const char *const *argv, const char *cwd)
{
    char *out = g_strdup_printf("%s/%s.out", dir, tag);
    char *err = g_strdup_printf("%s/%s.err", dir, tag);
    pid_t pid = fork();
    ck_assert_int_ge(pid, 0);
    if (pid == 0) {
        int fo = open(out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        int fe = open(err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fo < 0 || fe < 0 || (cwd && chdir(cwd) != 0))
            _exit(126);
        dup2(fo, 1);
        dup2(fe, 2);
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    g_free(out);
    g_free(err);
    return pid;
}

/* Start executable name (tp_bin()) with the NULL-terminated args (argv[0]
 * excluded), stdout and stderr into dir/<tag>.out and dir/<tag>.err. */
static inline pid_t tp_spawn(const char *dir, const char *tag, const char *name, const char *const *args)
{
    const char *argv[40];
    char *path = tp_bin(name);
    int argc = 0;
    argv[argc++] = path;
    for (int i = 0; args && args[i] && argc < 39; i++)
        argv[argc++] = args[i];
    argv[argc] = NULL;
    pid_t pid = tp_spawn_argv(dir, tag, argv, NULL);
    g_free(path);
    return pid;
}

/* tp_spawn() with the arguments as a va_list of const char *, ended by NULL. */
static inline pid_t tp_spawnv(const char *dir, const char *tag, const char *name, va_list ap)
{
    const char *args[40];
    int n = 0;
    const char *a;
    while (n < 39 && (a = va_arg(ap, const char *)) != NULL)
        args[n++] = a;
    args[n] = NULL;
    return tp_spawn(dir, tag, name, args);
}

/* tp_spawn() with the arguments in the call, ended by NULL. */
static inline pid_t tp_spawnl(const char *dir, const char *tag, const char *name, ...)
{
    va_list ap;
    va_start(ap, name);
    pid_t pid = tp_spawnv(dir, tag, name, ap);
    va_end(ap);
    return pid;
}

/* Contents of dir/<tag>.<ext> ("" if absent); the caller must g_free() it. */
static inline char *tp_read(const char *dir, const char *tag, const char *ext)
{
    char *p = g_strdup_printf("%s/%s.%s", dir, tag, ext);
    char *text = NULL;
    /* the fallback is chosen at the return: assigned to text, GCC 12 warns at
     * inlined callers that the result may point to text (-Wdangling-pointer) */
    gboolean ok = g_file_get_contents(p, &text, NULL, NULL);
    g_free(p);
    return ok ? text : g_strdup("");
}

/* Drain what lcm has queued, waiting up to wait_ms for the first message. */
static inline void tp_pump(lcm_t *lcm, int wait_ms)
{
    if (lcm_handle_timeout(lcm, wait_ms) > 0)
        while (lcm_handle_timeout(lcm, 0) > 0)
            ;
}

/* Wait for pid up to timeout_us while handling lcm (may be NULL). Returns
 * its exit status (128 + signal if killed), or -1 on time-out, after which
 * the process is killed. */
static inline int tp_wait(pid_t pid, int64_t timeout_us, lcm_t *lcm)
{
    int64_t end = tp_mono_us() + timeout_us;
    for (;;) {
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid)
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        if (tp_mono_us() > end) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            return -1;
        }
        if (lcm)
            tp_pump(lcm, 5);
        else
            usleep(5000);
    }
}

/* Records every channel matching a regex: message count, bytes and the
 * SHA-256 of the payloads in arrival order. Per channel there is one
 * producer, so the order is that producer's order. */
typedef struct tp_recorder {
    lcm_t *lcm;
    lcm_subscription_t *sub;
    GHashTable *channels; /* name -> tp_channel_t */
} tp_recorder_t;

typedef struct tp_channel {
    GChecksum *sum;
    long count;
    long bytes;
} tp_channel_t;

static inline void tp_channel_free(gpointer p)
{
    tp_channel_t *c = p;
    g_checksum_free(c->sum);
    g_free(c);
}

static inline void tp_on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    tp_recorder_t *r = user;
    tp_channel_t *c = g_hash_table_lookup(r->channels, channel);
    if (!c) {
        c = g_new0(tp_channel_t, 1);
        c->sum = g_checksum_new(G_CHECKSUM_SHA256);
        g_hash_table_insert(r->channels, g_strdup(channel), c);
    }
    g_checksum_update(c->sum, rbuf->data, rbuf->data_size);
    c->count++;
    c->bytes += (long)rbuf->data_size;
}

/* Subscribe regex on url with a large socket buffer and queue: the recorder
 * is no lockstep participant and may fall behind a fast run. */
static inline void tp_recorder_start(tp_recorder_t *r, const char *url, const char *regex)
{
    char *u = g_strdup_printf("%s&recv_buf_size=8388608", url);
    r->lcm = lcm_create(u);
    g_free(u);
    ck_assert_ptr_nonnull(r->lcm);
    r->channels = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, tp_channel_free);
    r->sub = lcm_subscribe(r->lcm, regex, tp_on_message, r);
    lcm_subscription_set_queue_capacity(r->sub, 1000000);
    lcm_handle_timeout(r->lcm, 0); /* join the group before anyone publishes */
}

static inline tp_channel_t *tp_recorder_channel(tp_recorder_t *r, const char *channel)
{
    return g_hash_table_lookup(r->channels, channel);
}

/* Messages seen on channel and, into digest, the SHA-256 of their payloads
 * ("" if none came); after tp_recorder_stop(). */
static inline long tp_recorder_result(tp_recorder_t *r, const char *channel, char digest[65])
{
    tp_channel_t *c = tp_recorder_channel(r, channel);
    g_strlcpy(digest, c ? g_checksum_get_string(c->sum) : "", 65);
    return c ? c->count : 0;
}

/* Handle for ms more milliseconds (the tail of a run), then close. */
static inline void tp_recorder_stop(tp_recorder_t *r, int drain_ms)
{
    int64_t end = tp_mono_us() + (int64_t)drain_ms * 1000;
    while (tp_mono_us() < end)
        lcm_handle_timeout(r->lcm, 10);
    lcm_unsubscribe(r->lcm, r->sub);
    lcm_destroy(r->lcm);
    r->lcm = NULL;
}

static inline void tp_recorder_free(tp_recorder_t *r)
{
    g_hash_table_destroy(r->channels);
}

/* An LCM URL of the test's own (ttl=0 stays on this host): a multicast
 * port per test and per test process (offsets 0..15), so that runs never
 * hear each other, not even two test suites running at once. */
static inline char *tp_url(int port_offset)
{
    return g_strdup_printf("udpm://239.255.76.69:%d?ttl=0", 7800 + (int)(getpid() % 200) * 16 + port_offset);
}

/* tp_url()'s lane (common/hil_node.h, docs/LOCKSTEP.md "Lanes"): where a
 * plain LCM listener hears a lane's channels of a set run with lanes on
 * (hil-launch's default in lockstep). */
static inline char *tp_url_lane(int port_offset, int lane)
{
    return g_strdup_printf("udpm://239.255.76.69:%d?ttl=0",
                           7800 + (int)(getpid() % 200) * 16 + port_offset + lane * HIL_NODE_LANE_STRIDE);
}
