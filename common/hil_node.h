/* One testbed process on the LCM bus: the LCM handle, SIGINT/SIGTERM,
 * typed subscriptions that decode, validate and count rejects by reason,
 * publishing with counters, and the HEARTBEAT message.
 *
 * Typical process shell (see plant/main_plant.c):
 *
 *   hil_node_t *node = hil_node_create("hil-plant", lcm_url, &err);
 *   hil_node_subscribe(node, "JOINT_TORQUE", HIL_MSG(hil_joint_torque_t), on_torque, &st);
 *   hil_clock_t *clk = hil_clock_create(node, lockstep, &err);
 *   while (!hil_node_should_stop(node)) { ...; hil_clock_wait(clk, next); }
 *   hil_clock_destroy(clk); hil_node_destroy(node);
 */
#pragma once

#include <glib.h>
#include <lcm/lcm.h>
#include <stddef.h>
#include <stdio.h>
#include <stdint.h>

#include "common/hil_valid.h"
/* the types layer: hil_msg_type_t and the descriptors hil_msgtype_<T> */
#include "hil/hil_msgtypes.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Reject reasons: hil_reject_t, HIL_ACCEPT, HIL_REJECT_* (common/hil_valid.h). */

const char *hil_reject_name(hil_reject_t r);

/* An lcm-gen C type's descriptor, generated per type (hil_msg_type_t:
 * lcmtypes/hil_msgtype.h). */
#define HIL_MSG(T) (&hil_msgtype_##T)

/* A validated message handler. msg points to the decoded struct (valid only
 * during the call). Return HIL_ACCEPT to count it in, or the reason it is
 * rejected (it is then counted under that reason and otherwise ignored). */
typedef hil_reject_t (*hil_handler_t)(const void *msg, int64_t recv_utime, void *user);

typedef struct hil_node hil_node_t;

/* LCM 1.3.1's own default URL, when neither a URL nor $LCM_DEFAULT_URL is
 * given (ttl=0: the host only). */
#define HIL_LCM_DEFAULT_URL "udpm://239.255.76.67:7667?ttl=0"

/* The URL a process uses when given none: $LCM_DEFAULT_URL if set and not
 * empty, else HIL_LCM_DEFAULT_URL (the string is not to be freed). */
const char *hil_node_default_url(void);

/* Create the node: LCM on url (NULL: $LCM_DEFAULT_URL, else LCM's default),
 * SIGINT/SIGTERM handlers installed. Returns NULL with *err set:
 * err->code HIL_NODE_ERROR_CONFIG for a bad $HIL_LCM_LANES or lanes beyond
 * port 65535 (a usage error: exit 2), HIL_NODE_ERROR_LCM if LCM cannot be
 * created or cannot receive (exit 1); hil_node_error_exit() maps it. The
 * caller must call hil_node_destroy(). */
enum { HIL_NODE_ERROR_LCM = 1, HIL_NODE_ERROR_CONFIG = 2 };
hil_node_t *hil_node_create(const char *name, const char *url, GError **err);
/* The exit status for a hil_node_create() failure: 2 (config), else 1. */
int hil_node_error_exit(const GError *err);
void hil_node_destroy(hil_node_t *node);

/* LCM of lane 0 (with lanes off: the only one). */
lcm_t *hil_node_lcm(hil_node_t *node);

/* Lanes (docs/LOCKSTEP.md, "Lanes"): with HIL_LCM_LANES=on in the
 * environment at hil_node_create() and a udpm URL, the busiest channels
 * (hil_node_lane_of()) go on ports of their own, port + lane *
 * HIL_NODE_LANE_STRIDE on the URL's group, so that a process wakes only for
 * the packets of the lanes it listens on. Every process of a set must
 * agree (hil-launch sets it from the set's [set] lanes). Subscriptions,
 * publications and hil_node_handle() follow the lanes by themselves; a
 * raw (regex) subscription listens on lane 0 and on every lane with a
 * channel it matches. Other providers (memq, file) keep one lane. */
#define HIL_NODE_LANES 7
#define HIL_NODE_LANE_STRIDE 3216
/* The lane a channel takes when lanes are on (0: the URL's own port). */
int hil_node_lane_of(const char *channel);
/* $HIL_LCM_LANES: 1 (on, 1), 0 (unset, empty, off, 0), -1 (anything else:
 * hil_node_create() fails naming it). */
int hil_node_lanes_env(void);
int hil_node_lanes_on(const hil_node_t *node);
/* URL of a lane (g_free()), NULL with lanes off. */
char *hil_node_lane_url(const hil_node_t *node, int lane);
/* The file descriptors to wait on (one per receiving lane) for an outside
 * main loop (readable: call hil_node_handle(node, 0)). Writes at most max,
 * returns how many there are. */
int hil_node_fds(const hil_node_t *node, int *fds, int max);
const char *hil_node_name(const hil_node_t *node);

/* Subscribe channel with type; handler gets only messages that are of
 * this run (hil_node_run_id(): a node in a run rejects other runs' as
 * HIL_REJECT_FOREIGN_RUN), on a command channel (hil_node_is_command_channel())
 * from its owner (else HIL_REJECT_SECOND_PUBLISHER), pass hil_msg_check()
 * (common/hil_msg.h: fingerprint, counts, string lengths) before they are
 * decoded, are not stamped too far ahead of the local clock
 * (hil_node_set_clock()), and carry a sequence number its sender's stream
 * takes (common/hil_seqtrack.h: per subscription and sender; a restarted
 * producer is a new sender).
 * Returns 0, or -1 on LCM failure. The subscription lives until
 * hil_node_destroy(). A handler must not call hil_node_handle(). */
int hil_node_subscribe(hil_node_t *node, const char *channel, const hil_msg_type_t *type, hil_handler_t handler,
                       void *user);

/* hil_node_subscribe() flags. */
#define HIL_SUB_NO_SEQ_CHECK                                                                                           \
    0x1 /* no duplicate/reorder check: several producers share the channel, or the                                     \
           handler wants repeats (CLOCK resends, CLOCK_ACK) */
int hil_node_subscribe_flags(hil_node_t *node, const char *channel, const hil_msg_type_t *type, unsigned flags,
                             hil_handler_t handler, void *user);

/* Floods (common/hil_inflow.h, docs/OPERATIONS.md "Floods"): declare the
 * rate at which each source publishes channel (from the set's own config,
 * e.g. the camera's rate). Every typed subscription of this node on channel,
 * made before or after, then rate-checks each source (beyond
 * HIL_INFLOW_RATE_TOL x rate_hz sustained, or a burst of
 * hil_inflow_burst(rate_hz): dropped, counted as HIL_REJECT_RATE) and
 * queues what passes, at most that burst, the oldest dropped first
 * (HIL_REJECT_QUEUE); the queue is delivered to the handler before
 * hil_node_handle() returns, in arrival order. 0, or -1 for a rate that is
 * not finite and > 0. */
int hil_node_declare_rate(hil_node_t *node, const char *channel, double rate_hz);
/* The set's rates (docs/OPERATIONS.md, "Floods"): hil-launch asks each
 * producer of the set for the rate of every channel it publishes, from its
 * own config (hil-X --print-rates, common/hil_proc.h), and hands the table
 * to every process as $HIL_RATES, "CHANNEL=HZ,CHANNEL=HZ,...". At
 * hil_node_create() each entry is declared as by hil_node_declare_rate(),
 * and wins over a process's own hil_node_declare_rate() of that channel
 * (the producer's configured rate, not the receiver's idea of it). The
 * lockstep protocol's channels (CLOCK, CLOCK_ACK) and HEARTBEAT are never
 * rate-checked: their rate is the set's stepping, not a producer's config.
 * Malformed: hil_node_create() fails (HIL_NODE_ERROR_CONFIG). */
#define HIL_NODE_RATES_ENV "HIL_RATES"
/* Parse text (the $HIL_RATES format) into table (channel -> double *, both
 * g_free()d by the table); NULL or empty: nothing. 0, or -1 with *why (the
 * bad entry; g_free()). */
int hil_node_rates_parse(const char *text, GHashTable *table, char **why);
/* The rate declared for channel (Hz; 0: none). */
double hil_node_declared_rate(const hil_node_t *node, const char *channel);
/* Messages the rate checks and queue bounds dropped, every channel. */
int64_t hil_node_inflow_drops(const hil_node_t *node);
/* One line per source of a channel that dropped any ("NAME: inflow CHANNEL
 * declared R Hz burst B source ID accepted N rate N queue N"), as
 * hil_node_destroy() prints them on stderr at the end. */
void hil_node_inflow_print(const hil_node_t *node, FILE *f);

/* Remove every subscription of this node on channel (made by this node's
 * subscribe functions). Never from inside a handler (LCM 1.3.1 overruns its
 * handler array). Returns the number removed. */
int hil_node_unsubscribe(hil_node_t *node, const char *channel);

/* Called from a handler: hil_node_handle() returns after this message
 * instead of dispatching what else is queued (the lockstep clock stops at a
 * tick so that messages sent after it wait for the next step). */
void hil_node_break(hil_node_t *node);

/* Encode msg (a const T *) and publish it on channel; counts msgs_out. The
 * caller sets msg's utime and seq. Returns 0 or -1. HIL_PUBLISH checks at
 * compile time that msg points to a T. */
#define HIL_PUBLISH(node, channel, T, msg) hil_node_publish((node), (channel), HIL_MSG(T), (1 ? (msg) : (const T *)0))
int hil_node_publish(hil_node_t *node, const char *channel, const hil_msg_type_t *type, const void *msg);
/* Publish an encoded message as it is, on channel's lane (replaying a log):
 * no counters, no fence bookkeeping. 0 or -1. */
int hil_node_publish_raw(hil_node_t *node, const char *channel, const void *data, unsigned int size);

/* Wait up to timeout_ms (0: do not wait) for a message, then dispatch it
 * and whatever else is queued (until a handler calls hil_node_break()).
 * Returns the number handled (>= 0); a signal (EINTR) ends the wait early
 * and is not an error. -1 on an LCM failure. */
int hil_node_handle(hil_node_t *node, int timeout_ms);

/* Nonzero once SIGINT or SIGTERM arrived (or hil_node_request_stop()). */
int hil_node_should_stop(const hil_node_t *node);
void hil_node_request_stop(hil_node_t *node);

/* Counters. msgs_in counts accepted messages; a handler that rejects
 * counts under its reason via its return value (count_reject() is for
 * rejects found outside handlers, e.g. staleness). */
void hil_node_count_reject(hil_node_t *node, hil_reject_t reason);
int64_t hil_node_rejects(const hil_node_t *node, hil_reject_t reason);
int64_t hil_node_msgs_in(const hil_node_t *node);
int64_t hil_node_msgs_out(const hil_node_t *node);

/* Heartbeat state (heartbeat_t.STATE_*, initially STARTING; ERROR is kept
 * by hil_node_destroy()'s last heartbeat, any other becomes STOPPING) and detail
 * text shown in it (copied; NULL: empty). */
void hil_node_set_state(hil_node_t *node, int8_t state, const char *detail);
int8_t hil_node_state(const hil_node_t *node);
/* Publish HEARTBEAT if none was published yet, at least period_us passed
 * since the last one, or the state or detail changed. utime is the
 * process's clock "now". hil_node_destroy() publishes a last one with
 * STATE_STOPPING. */
void hil_node_heartbeat(hil_node_t *node, int64_t utime, int64_t period_us);
/* For a process that is waiting (a lockstep participant between ticks, or
 * before its master starts): publish HEARTBEAT, stamped utime, when none was
 * published for wall_period_us of wall (monotonic) time. */
void hil_node_heartbeat_idle(hil_node_t *node, int64_t utime, int64_t wall_period_us);

/* Subscribe every channel matching regex (LCM's anchored POSIX-style
 * pattern) without decoding: handler gets LCM's raw buffer. For recorders.
 * In lockstep its messages pass the fence like any other. 0 or -1. */
int hil_node_subscribe_raw(hil_node_t *node, const char *regex, lcm_msg_handler_t handler, void *user);

/* LCM's queue capacity (messages received, not yet dispatched, beyond
 * which LCM drops) of the node's most recent subscription, on every lane it
 * listens on. 0, or -1 if there is no subscription. */
int hil_node_set_queue_capacity(hil_node_t *node, int capacity);

/* Sequence tracking of hil_node_subscribe() (common/hil_seqtrack.h): a
 * forward gap larger than this is not believed from one message (SEQ_JUMP
 * reject); of a sender 0 (raw encodings) a new sequence (restart) is
 * adopted after this many consecutive messages of it. */
#define HIL_NODE_SEQ_JUMP_MAX (INT64_C(1) << 20)
#define HIL_NODE_SEQ_CONFIRM 3

/* The local clock for the future-stamp check: now(user) in us, the time
 * base of the messages' utime (hil_clock_create() sets it: wall time in
 * real time, the tick's time in lockstep). A typed message stamped more
 * than tolerance_us after now is rejected as HIL_REJECT_FUTURE (CLOCK,
 * CLOCK_ACK and HEARTBEAT, whose stamps are the clock's own or may be wall
 * time, are exempt). now NULL: no check. */
void hil_node_set_clock(hil_node_t *node, int64_t (*now)(void *user), void *user);
#define HIL_NODE_FUTURE_TOLERANCE_US 1000000
void hil_node_set_future_tolerance(hil_node_t *node, int64_t tolerance_us);

/* Bound on what the lockstep fence holds back (messages, bytes); beyond it
 * an arriving message is dropped and counted as HIL_REJECT_OVERFLOW. */
#define HIL_NODE_HOLD_MAX_MSGS 100000
#define HIL_NODE_HOLD_MAX_BYTES (64 * 1024 * 1024)
void hil_node_set_hold_limit(hil_node_t *node, int64_t max_msgs, int64_t max_bytes);
/* What the fence holds back now. */
int64_t hil_node_held_msgs(const hil_node_t *node);
int64_t hil_node_held_bytes(const hil_node_t *node);

/* Messages heard on a channel this node publishes that it did not publish
 * (another process publishes it too: a second set on the same URL, a
 * second master). The node listens to every channel it publishes
 * (HEARTBEAT and CLOCK_ACK excepted: everyone publishes those), from its
 * next hil_node_handle() on, and names the channel on stderr once. */
int64_t hil_node_foreign_msgs(const hil_node_t *node);

/* Identity (docs/ARCHITECTURE.md, "Identity"). Every message the node
 * publishes (hil_node_publish(); not _raw, which keeps a log's bytes)
 * carries the node's run_id and sender in its header (common/hil_msg.h),
 * whatever the caller's struct holds there. run_id comes from $HIL_RUN_ID
 * (16 hex digits; malformed: hil_node_create() fails, HIL_NODE_ERROR_CONFIG;
 * unset or empty: 0, outside any run). sender: FNV-1a-32 of the node's name
 * in the high 32 bits, 32 random bits drawn at hil_node_create() (never 0)
 * in the low. */
int64_t hil_node_run_id(const hil_node_t *node);
int64_t hil_node_sender(const hil_node_t *node);
/* $HIL_RUN_ID into *run_id (0 when unset or empty): 0, or -1 if malformed. */
int hil_node_run_id_env(int64_t *run_id);
/* text: exactly 16 hex digits -> *run_id. 0 or -1. */
int hil_run_id_parse(const char *text, int64_t *run_id);
/* The sender id of a process named name whose per-start draw is low (0 is
 * taken as 1). */
int64_t hil_node_sender_make(const char *name, uint32_t low);

/* Authenticated bus (common/hil_auth.h, docs/OPERATIONS.md "Authenticated
 * buses"): with $HIL_AUTH_KEY_FILE set (hil-launch sets it when the set's
 * authentication is on) hil_node_create() loads that key (a bad file: it
 * fails, HIL_NODE_ERROR_CONFIG, the message naming the file), every
 * hil_node_publish() seals its message, and every message of a typed
 * subscription is verified before anything else: a missing or wrong MAC is
 * counted as HIL_REJECT_BAD_MAC and goes no further. A sender's seq at or
 * below the highest one a subscription took of it is refused (REORDER or
 * DUPLICATE; at it allowed with HIL_SUB_NO_SEQ_CHECK), so a captured packet
 * sent again is not taken. Raw subscriptions (recorders) receive every
 * message as it is; hil_node_publish_raw() sends its bytes unchanged. */
int hil_node_auth_on(const hil_node_t *node);

/* Instead of $HIL_RUN_ID: publish run_id from now on; check nonzero (and
 * run_id != 0): also reject other runs' messages and own the command
 * channels (a participant); 0: accept any run (hil-launch, which watches
 * the bus for other sets). */
void hil_node_set_run_id(hil_node_t *node, int64_t run_id, int check);

/* The command channels: one owner each (JOINT_CMD, JOINT_TORQUE,
 * ROBOT_A_CMD, ROBOT_B_CMD, CLOCK): the first sender heard. A message from
 * another sender while the owner is alive (heard within the channel's
 * handover time, hil_node_owner_handover_us()) is a second publisher; after
 * that long a new sender takes over (a producer restarted by hil-launch).
 *
 * The handover time of a channel declared at r Hz is
 * max(HIL_NODE_OWNER_HANDOVER_US, HIL_NODE_OWNER_PERIODS / r)
 * (docs/ARCHITECTURE.md, "Identity"): a live owner is never silent for two
 * periods (its own message and the next, the one late), so a sender heard
 * within that is an intruder, whatever the rate; and never less than the
 * floor, the longest stall a live process on a loaded host shows (92 ms
 * between PLANT_TRUTH stamps measured under load, issue 20; a fivefold
 * margin), which is also the launcher's restart delay (it waits at least
 * the restarted process's longest handover, launch/launch_rates.h), so
 * that a restarted producer is never taken for an intruder. A channel
 * without a declared rate has the floor. */
#define HIL_NODE_OWNER_HANDOVER_US 500000
#define HIL_NODE_OWNER_PERIODS 2.0
/* The handover time of a channel declared at rate_hz (0 or less: none). */
int64_t hil_node_owner_handover_us(double rate_hz);
int hil_node_is_command_channel(const char *channel);
/* The channel on which a second publisher was seen (its sender in
 * *sender, may be NULL), or NULL. Once seen, the node rejects every
 * message on that channel (a CLOCK: hil_node_should_stop() too). */
const char *hil_node_second_publisher(const hil_node_t *node, int64_t *sender);
/* "second publisher on CH: sender 0x... (NAME pid N); its owner 0x...
 * (...)", names from the HEARTBEATs heard; NULL if none. g_free(). */
char *hil_node_second_publisher_describe(const hil_node_t *node);

/* Wall clock, us since the Unix epoch (CLOCK_REALTIME). */
int64_t hil_wall_utime(void);

#ifdef __cplusplus
}
#endif
