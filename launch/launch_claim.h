/* One set per LCM URL on a host: hil-launch claims the URL's ports before
 * it listens on them or starts anything (docs/OPERATIONS.md, "Two sets on
 * one URL"). A claim is an abstract-namespace unix socket named after the
 * port: bind() either succeeds or fails with EADDRINUSE, atomically, and
 * the kernel releases it when the launcher's last descriptor goes, however
 * it ends (kill -9 included); nothing is left on a file system.
 *
 * Scope: one network namespace (abstract sockets live in the namespace,
 * as loopback multicast with ttl=0 does), in practice one host. Across
 * hosts the listening check (--probe) stays; the run identity on every
 * message covers sets that mix anyway. */
#pragma once

#include <glib.h>
#include <sys/types.h>

#ifdef __cplusplus
extern "C" {
#endif

#define LAUNCH_CLAIM_MAX 8 /* names one URL can need: its port and its lanes' (HIL_NODE_LANES) */

/* The claim names of url (a udpm URL: its port, and with lanes on every
 * lane's port, since a host delivers a port's datagrams of every joined
 * group to every socket bound to that port; any other URL: the URL
 * itself) for a launch of the whole set (host NULL) or of one host's part
 * (host: the part's tag, so that the parts of one distributed set may share
 * a host). Writes up to LAUNCH_CLAIM_MAX names (g_free() each) into names;
 * returns the count. Pure: no socket. */
int launch_claim_names(const char *url, int lanes, const char *host, char **names);

/* Claim every name: the descriptors (close-on-exec) in fds, the count
 * returned. -1 when one is held already: *holder_pid its launcher's pid
 * (0 if unknown), *held the name, and none kept; -2 with errno on another
 * failure. */
int launch_claim(char *const *names, int n, int *fds, pid_t *holder_pid, int *held);
void launch_claim_release(int *fds, int n);

/* A holder's command line from /proc for a message, at most 80
 * characters ("..." after); g_free(). */
char *launch_claim_holder(pid_t pid);

#ifdef __cplusplus
}
#endif
