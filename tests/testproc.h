/* Helpers for tests that run the testbed's executables as processes:
 * spawning with captured output, waiting with a time-out while handling
 * LCM, and recording every channel's payloads as SHA-256 digests.
 * The bodies are tests/lib/testproc.c (build/lib/libtesthelp.a, which every
 * test and benchmark links).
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

static inline int64_t tp_mono_us(void) { return hil_mono_us(); }

/* Path of an executable; the caller must g_free() it. */
char *tp_bin(const char *name);

/* Repository root: $HIL_ROOT, else the current directory. */
static inline const char *tp_root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

/* A scratch directory for process output; tp_dir_remove() deletes it. */
char *tp_dir_new(const char *prefix);

void tp_dir_remove(char *dir);
/* Delete path and, for a directory, everything under it (symlinks not followed). */
void tp_tree_remove(const char *path);

/* Start argv (NULL-terminated, argv[0] the executable's path), stdout and
 * stderr into dir/<tag>.out and dir/<tag>.err, in directory cwd (NULL: this
 * one), by the launcher's spawner (launch_child_spawn_plain(),
 * launch/launch_child.h); one that cannot be started fails the test. */
pid_t tp_spawn_argv(const char *dir, const char *tag, const char *const *argv, const char *cwd);

/* Start executable name (tp_bin()) with the NULL-terminated args (argv[0]
 * excluded), stdout and stderr into dir/<tag>.out and dir/<tag>.err. */
pid_t tp_spawn(const char *dir, const char *tag, const char *name, const char *const *args);

/* tp_spawn(), the executable by its absolute path, run in the project's
 * root (tp_root(): relative config paths such as config/sets/capture.ini
 * resolve there); hil-launch's tests start their sets this way. */
pid_t tp_spawn_in_root(const char *dir, const char *tag, const char *name, const char *const *args);

/* tp_spawn() with the arguments as a va_list of const char *, ended by NULL. */
pid_t tp_spawnv(const char *dir, const char *tag, const char *name, va_list ap);

/* tp_spawn() with the arguments in the call, ended by NULL. */
pid_t tp_spawnl(const char *dir, const char *tag, const char *name, ...);

/* g_checksum_update() with a message's identity bytes masked (run_id,
 * sender, mac: hil_msg_masked_spans(), common/hil_msg.h), which differ
 * between any two runs: what two runs' payload digests compare. */
void tp_checksum_masked(GChecksum *c, const void *data, size_t len);

/* Contents of dir/<tag>.<ext> ("" if absent); the caller must g_free() it. */
char *tp_read(const char *dir, const char *tag, const char *ext);

/* Drain what lcm has queued, waiting up to wait_ms for the first message. */
void tp_pump(lcm_t *lcm, int wait_ms);

/* Wait for pid up to timeout_us while handling lcm (may be NULL). Returns
 * its exit status (128 + signal if killed), or -1 on time-out, after which
 * the process is killed. */
int tp_wait(pid_t pid, int64_t timeout_us, lcm_t *lcm);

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

void tp_channel_free(gpointer p);

void tp_on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user);

/* Subscribe regex on url with a large socket buffer and queue: the recorder
 * is no lockstep participant and may fall behind a fast run. */
void tp_recorder_start(tp_recorder_t *r, const char *url, const char *regex);

static inline tp_channel_t *tp_recorder_channel(tp_recorder_t *r, const char *channel)
{
    return g_hash_table_lookup(r->channels, channel);
}

/* Messages seen on channel and, into digest, the SHA-256 of their payloads
 * ("" if none came); after tp_recorder_stop(). */
long tp_recorder_result(tp_recorder_t *r, const char *channel, char digest[65]);

/* Handle for ms more milliseconds (the tail of a run), then close. */
void tp_recorder_stop(tp_recorder_t *r, int drain_ms);

void tp_recorder_free(tp_recorder_t *r);

/* The first of the test's 16 multicast ports: one block per test process,
 * and per slot of tools/run-tests.sh (HIL_TEST_SLOT: two tests running at
 * once never share a block, whatever their pids). */
static inline int tp_port_base(void)
{
    const char *slot = getenv("HIL_TEST_SLOT");
    int s = slot ? atoi(slot) : 0;
    return 7800 + ((int)(getpid() % 100) * 2 + (s & 1)) * 16;
}

/* An LCM URL of the test's own (ttl=0 stays on this host): a multicast
 * port per test and per test process (offsets 0..15), so that runs never
 * hear each other, not even two test suites running at once. */
static inline char *tp_url(int port_offset)
{
    return g_strdup_printf("udpm://239.255.76.69:%d?ttl=0", tp_port_base() + port_offset);
}

/* tp_url()'s lane (common/hil_node.h, docs/LOCKSTEP.md "Lanes"): where a
 * plain LCM listener hears a lane's channels of a set run with lanes on
 * (hil-launch's default in lockstep). */
static inline char *tp_url_lane(int port_offset, int lane)
{
    return g_strdup_printf("udpm://239.255.76.69:%d?ttl=0", tp_port_base() + port_offset + lane * HIL_NODE_LANE_STRIDE);
}
