/* One testbed process on the LCM bus (common/hil_node.h). Over 600 lines:
 * the lanes (one LCM instance per port) wrap every subscription, publication
 * and receive path, which cannot be split from them. */
#include "common/hil_node.h"
#include "common/hil_auth.h"
#include "common/hil_fence.h"
#include "common/hil_inflow.h"
#include "common/hil_time.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>

#include "common/hil_msg.h"
#include "common/hil_seqtrack.h"
#include "hil/hil_heartbeat_t.h"

/* Set by the signal handler; one per process, as signals are. */
static volatile sig_atomic_t g_stop_signal;

static void on_signal(int sig)
{
    (void)sig;
    g_stop_signal = 1;
}

typedef struct hil_sub {
    hil_node_t *node;
    char *channel;
    const hil_msg_type_t *type; /* NULL: a raw subscription */
    lcm_msg_handler_t raw_handler;
    GRegex *regex; /* raw subscriptions: the channel pattern, anchored */
    unsigned flags;
    hil_handler_t handler;
    void *user;
    void *msg;          /* decode target, type->size bytes */
    hil_seqtrack_t seq; /* per sender (common/hil_seqtrack.h) */
    /* authentication on: sender -> the highest seq of it that passed (int64
     * keys and values, owned), so that no sender's old message is taken
     * again (docs/OPERATIONS.md, "Authenticated buses") */
    GHashTable *marks;
    lcm_subscription_t *lsub[HIL_NODE_LANES]; /* one per lane it listens on */
    hil_inflow_t *inflow;                     /* the channel's declared rate: rate check and queue (NULL: none) */
} hil_sub_t;

struct hil_node {
    char *name;
    /* identity (docs/ARCHITECTURE.md, "Identity"): written into every
     * message this node publishes */
    int64_t run_id;       /* $HIL_RUN_ID; 0: outside any run */
    int64_t sender;       /* FNV-1a-32 of name << 32 | 32 random bits of this start */
    hil_auth_key_t *auth; /* $HIL_AUTH_KEY_FILE's key; NULL: authentication off */
    int run_check;        /* reject messages of other runs (run_id != 0 and not hil_node_set_run_id(.., 0)) */
    /* command channels: the owner latched per channel (channel -> owner_t) */
    GHashTable *owners;
    char *intr_channel; /* the first second publisher seen: channel (NULL: none) */
    int64_t intr_sender, intr_owner;
    /* who is who, from the HEARTBEATs heard (nodes with a command channel) */
    lcm_subscription_t *hb_lsub;
    struct {
        int64_t sender;
        int32_t pid;
        char name[48];
    } who[32];
    unsigned who_next;
    lcm_t *lcm; /* lane 0: the URL as given */
    /* lanes (docs/LOCKSTEP.md, "Lanes"): lane[i] on port + i * stride,
     * created when first used; recv: receiving set up */
    int lanes_on;
    char *lane_host, *lane_opts;
    int lane_port;
    lcm_t *lane[HIL_NODE_LANES];
    int lane_fd[HIL_NODE_LANES]; /* receiving: its notify fd, else -1 */
    int lane_failed[HIL_NODE_LANES];
    GPtrArray *subs; /* of hil_sub_t *, owned */
    int stop_requested;
    int break_dispatch;

    int64_t msgs_in;
    int64_t msgs_out;
    int64_t rejects[HIL_REJECT_N];

    int8_t state;
    char *detail;
    int hb_published;
    int8_t hb_state;
    char *hb_detail;
    int64_t hb_last_utime;
    int64_t hb_last_mono;
    int64_t hb_seq;

    /* Lockstep fence (docs/LOCKSTEP.md, "Fence"). */
    int fence_on;
    GHashTable *allowed;   /* channel -> int64 seq: delivered up to here */
    GHashTable *seen;      /* channel -> int64 seq: last delivered */
    GHashTable *published; /* channel -> int64 seq: published since the last take */
    GQueue *deferred;      /* of deferred_t *, in arrival order */
    GPtrArray *take_names; /* what the last take returned */
    GArray *take_seqs;
    int64_t held_bytes;
    int64_t hold_max_msgs, hold_max_bytes;
    int overflow_said;
    int64_t heard_tick; /* the last tick the clock has heard (-1: none) */

    /* channels this node publishes, listened to for other publishers */
    GHashTable *pubchk; /* channel -> pubchk_t, owned */
    int pubchk_pending; /* some still to subscribe (outside dispatch) */
    int64_t foreign_msgs;

    /* the local clock, for the future-stamp check */
    int64_t (*now)(void *user);
    void *now_user;
    int64_t future_tol_us;

    /* floods (common/hil_inflow.h): channel -> declared Hz (double *), and
     * the receive queue of the subscriptions that have one */
    GHashTable *rates;
    GHashTable *set_rates; /* $HIL_RATES (the producers' own): over rates */
    hil_inq_t *inq;
};

/* A message held back by the fence: a copy, delivered when a tick allows it. */
typedef struct deferred {
    hil_sub_t *sub;
    char *channel;
    void *data;
    uint32_t size;
    int64_t recv_utime;
    int64_t since_tick; /* the first tick that may allow it (see hil_node_fence_allow()) */
    int64_t held_mono;  /* when it was held back (monotonic us) */
} deferred_t;

static void deferred_free(gpointer p)
{
    deferred_t *d = p;
    g_free(d->channel);
    g_free(d->data);
    g_free(d);
}

static void sub_free(hil_node_t *node, hil_sub_t *s);

/* A channel this node publishes: the digests of what it published lately,
 * so that its own messages, heard back, are told from another process's. */
#define PUBCHK_RING 256
typedef struct pubchk {
    hil_node_t *node;
    char *channel;
    uint64_t ring[PUBCHK_RING];
    unsigned head;
    int lane;
    lcm_subscription_t *lsub;
    int warned;
} pubchk_t;

static void pubchk_free(gpointer p)
{
    pubchk_t *pc = p;
    if (pc->lsub)
        lcm_unsubscribe(pc->node->lane[pc->lane], pc->lsub);
    g_free(pc->channel);
    g_free(pc);
}

static uint64_t digest(const void *data, size_t n)
{
    const uint8_t *b = data;
    uint64_t h = 1469598103934665603ULL; /* FNV-1a */
    for (size_t i = 0; i < n; i++)
        h = (h ^ b[i]) * 1099511628211ULL;
    return h | 1; /* never 0: 0 marks a free ring slot */
}

const char *hil_reject_name(hil_reject_t r)
{
    switch (r) {
    case HIL_ACCEPT: return "accept";
    case HIL_REJECT_DECODE: return "decode";
    case HIL_REJECT_FINGERPRINT: return "fingerprint";
    case HIL_REJECT_NONFINITE: return "nonfinite";
    case HIL_REJECT_RANGE: return "range";
    case HIL_REJECT_SIZE: return "size";
    case HIL_REJECT_DUPLICATE: return "duplicate";
    case HIL_REJECT_REORDER: return "reorder";
    case HIL_REJECT_STALE: return "stale";
    case HIL_REJECT_FUTURE: return "future";
    case HIL_REJECT_SEQ_JUMP: return "seq_jump";
    case HIL_REJECT_OVERFLOW: return "overflow";
    case HIL_REJECT_FOREIGN_RUN: return "foreign_run";
    case HIL_REJECT_SECOND_PUBLISHER: return "second_publisher";
    case HIL_REJECT_TAG_ID: return "tag_id";
    case HIL_REJECT_JUMP: return "jump";
    case HIL_REJECT_RATE: return "rate";
    case HIL_REJECT_QUEUE: return "queue";
    case HIL_REJECT_BAD_MAC: return "bad_mac";
    case HIL_REJECT_COV_FLOOR: return "cov_floor";
    case HIL_REJECT_N: break;
    }
    return "unknown";
}

int64_t hil_wall_utime(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* LCM's receive thread must not take SIGINT/SIGTERM: a signal delivered
 * there would not interrupt the main thread's wait. Threads inherit the
 * mask, so block the signals around every call that may start one. */
static void block_stop_signals(sigset_t *old)
{
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, old);
}

static void restore_signals(const sigset_t *old) { pthread_sigmask(SIG_SETMASK, old, NULL); }

static GQuark hil_node_error_quark(void) { return g_quark_from_static_string("hil-node-error"); }

/* ---- lanes (docs/LOCKSTEP.md, "Lanes") ------------------------------------ */

/* A held message is judged to be from outside the set (stale) only after
 * this much wall time as well, with lanes on (hil_node_fence_allow()). */
#define HIL_NODE_LANE_STALE_US 2000000

/* The channels that leave lane 0 when lanes are on, and their lanes. A lane
 * is a UDP port of its own on the URL's multicast group; a socket receives
 * only its port's packets, so a process wakes only for the lanes it listens
 * on (LCM drops a packet without handlers in its receive thread, but only
 * after that thread woke for it). */
static const struct {
    const char *channel;
    int lane;
} kLaneChannels[] = {
    {"CLOCK", 1},       {"CLOCK_ACK", 2},     {"PLANT_TRUTH", 3},  {"RIG_STATE", 4},
    {"ROBOT_A_CMD", 5}, {"ROBOT_A_STATE", 5}, {"ROBOT_B_CMD", 5},  {"ROBOT_B_STATE", 5},
    {"GYRO", 6},        {"JOINT_STATE", 6},   {"JOINT_TORQUE", 6},
};

int hil_node_lane_of(const char *channel)
{
    for (size_t i = 0; i < G_N_ELEMENTS(kLaneChannels); i++)
        if (strcmp(kLaneChannels[i].channel, channel) == 0)
            return kLaneChannels[i].lane;
    return 0;
}

int hil_node_lanes_env(void)
{
    const char *v = g_getenv("HIL_LCM_LANES");
    if (!v || !*v || strcmp(v, "0") == 0 || strcmp(v, "off") == 0)
        return 0;
    if (strcmp(v, "1") == 0 || strcmp(v, "on") == 0)
        return 1;
    return -1;
}

static int lane_of(const hil_node_t *node, const char *channel)
{
    return node->lanes_on ? hil_node_lane_of(channel) : 0;
}

const char *hil_node_default_url(void)
{
    const char *u = g_getenv("LCM_DEFAULT_URL");
    return u && *u ? u : HIL_LCM_DEFAULT_URL;
}

/* Lanes of url (udpm only: other providers, e.g. memq, keep one lane). */
static int lanes_parse(hil_node_t *node, const char *url, GError **err)
{
    static const char prefix[] = "udpm://";
    if (!url || !*url)
        url = hil_node_default_url();
    if (!g_str_has_prefix(url, prefix))
        return 0;
    const char *hp = url + strlen(prefix);
    const char *q = strchr(hp, '?');
    char *host = q ? g_strndup(hp, (gsize)(q - hp)) : g_strdup(hp);
    char *colon = strrchr(host, ':');
    long port = 7667; /* LCM's default port */
    if (colon) {
        char *end = NULL;
        errno = 0;
        port = strtol(colon + 1, &end, 10);
        if (errno || end == colon + 1 || *end || port < 1)
            port = -1;
        *colon = '\0';
    }
    long top = port + (long)(HIL_NODE_LANES - 1) * HIL_NODE_LANE_STRIDE;
    if (port < 1 || top > 65535) {
        g_set_error(err, hil_node_error_quark(), HIL_NODE_ERROR_CONFIG,
                    "HIL_LCM_LANES=on: the lanes of %s need ports %ld..%ld (port + lane * %d), within 1..65535", url,
                    port, top, HIL_NODE_LANE_STRIDE);
        g_free(host);
        return -1;
    }
    node->lanes_on = 1;
    node->lane_host = host;
    node->lane_opts = g_strdup(q ? q : "");
    node->lane_port = (int)port;
    return 0;
}

char *hil_node_lane_url(const hil_node_t *node, int lane)
{
    if (!node->lanes_on || lane < 0 || lane >= HIL_NODE_LANES)
        return NULL;
    return g_strdup_printf("udpm://%s:%d%s", node->lane_host, node->lane_port + lane * HIL_NODE_LANE_STRIDE,
                           node->lane_opts);
}

/* Lane i's LCM, created when first used; recv: with its receiving set up
 * (the receive thread, the multicast join). NULL on failure (said once). */
static lcm_t *lane_get(hil_node_t *node, int i, int recv)
{
    if (!node->lane[i] && !node->lane_failed[i]) {
        char *url = hil_node_lane_url(node, i);
        sigset_t old;
        block_stop_signals(&old);
        node->lane[i] = lcm_create(url);
        restore_signals(&old);
        if (!node->lane[i]) {
            node->lane_failed[i] = 1;
            fprintf(stderr, "%s: cannot create LCM on %s (lane %d)\n", node->name, url, i);
        }
        g_free(url);
    }
    if (!node->lane[i])
        return NULL;
    if (recv && node->lane_fd[i] < 0 && !node->lane_failed[i]) {
        sigset_t old;
        block_stop_signals(&old);
        int fd = lcm_get_fileno(node->lane[i]);
        restore_signals(&old);
        if (fd < 0) {
            node->lane_failed[i] = 1;
            char *url = hil_node_lane_url(node, i);
            fprintf(stderr, "%s: cannot receive on %s (lane %d; multicast self test failed?)\n", node->name, url, i);
            g_free(url);
        }
        node->lane_fd[i] = fd;
    }
    return recv && node->lane_fd[i] < 0 ? NULL : node->lane[i];
}

int hil_node_fds(const hil_node_t *node, int *fds, int max)
{
    int n = 0;
    for (int i = 0; i < HIL_NODE_LANES; i++)
        if (node->lane_fd[i] >= 0) {
            if (n < max)
                fds[n] = node->lane_fd[i];
            n++;
        }
    return n;
}

int hil_node_lanes_on(const hil_node_t *node) { return node->lanes_on; }

int hil_node_error_exit(const GError *err)
{
    return err && err->domain == hil_node_error_quark() && err->code == HIL_NODE_ERROR_CONFIG ? 2 : 1;
}

/* ---- identity (docs/ARCHITECTURE.md, "Identity") -------------------------- */

int hil_run_id_parse(const char *text, int64_t *run_id)
{
    if (!text || strlen(text) != 16)
        return -1;
    uint64_t v = 0;
    for (int i = 0; i < 16; i++) {
        int d = g_ascii_xdigit_value(text[i]);
        if (d < 0)
            return -1;
        v = v << 4 | (uint64_t)d;
    }
    *run_id = (int64_t)v;
    return 0;
}

int hil_node_run_id_env(int64_t *run_id)
{
    const char *v = g_getenv("HIL_RUN_ID");
    *run_id = 0;
    if (!v || !*v)
        return 0;
    return hil_run_id_parse(v, run_id);
}

int64_t hil_node_sender_make(const char *name, uint32_t low)
{
    uint32_t h = 2166136261u; /* FNV-1a-32 */
    for (const unsigned char *p = (const unsigned char *)(name ? name : ""); *p; p++)
        h = (h ^ *p) * 16777619u;
    return (int64_t)((uint64_t)h << 32 | (low ? low : 1u));
}

/* 32 bits from the kernel's generator, never 0 (a per-start draw: a
 * restarted process is a new sender). */
static uint32_t draw_u32(void)
{
    uint32_t v = 0;
    for (int tries = 0; tries < 8 && v == 0; tries++)
        if (getrandom(&v, sizeof v, 0) != (ssize_t)sizeof v)
            v = 0;
    if (v == 0) /* no getrandom (cannot happen on Linux >= 3.17): time and pid */
        v = (uint32_t)(hil_mono_us() ^ ((uint64_t)getpid() << 16)) | 1u;
    return v;
}

int64_t hil_node_run_id(const hil_node_t *node) { return node->run_id; }
int64_t hil_node_sender(const hil_node_t *node) { return node->sender; }

/* The message's MAC (common/hil_auth.h): buf[0..len) is the encoding
 * with run_id and sender written; the mac bytes are set here, all zero
 * with authentication off. */
static void node_seal(hil_node_t *node, const char *channel, uint8_t *buf, int len)
{
    if (len < HIL_MSG_HEADER_BYTES)
        return;
    if (node->auth)
        hil_auth_seal(node->auth, channel, buf, (size_t)len);
    else
        memset(buf + HIL_MSG_OFF_MAC, 0, HIL_MSG_MAC_BYTES);
}

int hil_node_auth_on(const hil_node_t *node) { return node->auth != NULL; }

hil_node_t *hil_node_create(const char *name, const char *url, GError **err)
{
    if (!url || !*url)
        url = g_getenv("LCM_DEFAULT_URL");
    int lanes = hil_node_lanes_env();
    if (lanes < 0) {
        g_set_error(err, hil_node_error_quark(), HIL_NODE_ERROR_CONFIG,
                    "HIL_LCM_LANES: expected on or off (1 or 0), got '%s'", g_getenv("HIL_LCM_LANES"));
        return NULL;
    }
    int64_t run_id = 0;
    if (hil_node_run_id_env(&run_id) != 0) {
        g_set_error(err, hil_node_error_quark(), HIL_NODE_ERROR_CONFIG,
                    "HIL_RUN_ID: expected 16 hex digits (the run's id, as hil-launch draws it), got '%s'",
                    g_getenv("HIL_RUN_ID"));
        return NULL;
    }
    GHashTable *set_rates = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    char *bad = NULL;
    if (hil_node_rates_parse(g_getenv(HIL_NODE_RATES_ENV), set_rates, &bad) != 0) {
        g_set_error(err, hil_node_error_quark(), HIL_NODE_ERROR_CONFIG,
                    HIL_NODE_RATES_ENV ": expected CHANNEL=HZ,... with each rate finite and > 0 (as hil-launch "
                                       "sets it), got '%.80s'",
                    bad);
        g_free(bad);
        g_hash_table_destroy(set_rates);
        return NULL;
    }
    hil_auth_key_t *auth = NULL;
    const char *key_file = g_getenv(HIL_AUTH_ENV);
    if (key_file && *key_file) {
        GError *e = NULL;
        if (!(auth = hil_auth_key_load(key_file, &e))) {
            g_set_error(err, hil_node_error_quark(), HIL_NODE_ERROR_CONFIG, HIL_AUTH_ENV ": %s", e->message);
            g_error_free(e);
            g_hash_table_destroy(set_rates);
            return NULL;
        }
    }
    hil_node_t probe = {0};
    if (lanes && lanes_parse(&probe, url, err) != 0) {
        hil_auth_key_destroy(auth);
        g_hash_table_destroy(set_rates);
        return NULL;
    }
    sigset_t old;
    block_stop_signals(&old);
    lcm_t *lcm = lcm_create(url);
    /* Getting the file descriptor sets up receiving now (udpm: its thread
     * and the multicast self test), so that failures show here. */
    int fd = lcm ? lcm_get_fileno(lcm) : -1;
    restore_signals(&old);
    if (!lcm || fd < 0) {
        /* no name prefix: the caller prints "name: message" */
        g_set_error(err, hil_node_error_quark(), HIL_NODE_ERROR_LCM, "cannot %s LCM on %s%s",
                    lcm ? "receive on" : "create", url ? url : "LCM's default URL",
                    lcm ? " (multicast self test failed? ip route add 224.0.0.0/4 dev lo)" : "");
        if (lcm)
            lcm_destroy(lcm);
        hil_auth_key_destroy(auth);
        g_hash_table_destroy(set_rates);
        g_free(probe.lane_host);
        g_free(probe.lane_opts);
        return NULL;
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0; /* no SA_RESTART: blocking waits return with EINTR */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    hil_node_t *node = g_new0(hil_node_t, 1);
    node->name = g_strdup(name);
    node->run_id = run_id;
    node->run_check = run_id != 0;
    node->owners = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    node->sender = hil_node_sender_make(name, draw_u32());
    node->auth = auth;
    node->lcm = lcm;
    node->lanes_on = probe.lanes_on;
    node->lane_host = probe.lane_host;
    node->lane_opts = probe.lane_opts;
    node->lane_port = probe.lane_port;
    for (int i = 0; i < HIL_NODE_LANES; i++)
        node->lane_fd[i] = -1;
    node->lane[0] = lcm;
    node->lane_fd[0] = fd;
    node->subs = g_ptr_array_new();
    node->state = HIL_HEARTBEAT_T_STATE_STARTING;
    node->detail = g_strdup("");
    node->allowed = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    node->seen = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    node->published = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    node->deferred = g_queue_new();
    node->take_names = g_ptr_array_new_with_free_func(g_free);
    node->take_seqs = g_array_new(FALSE, FALSE, sizeof(int64_t));
    node->hold_max_msgs = HIL_NODE_HOLD_MAX_MSGS;
    node->heard_tick = -1;
    node->hold_max_bytes = HIL_NODE_HOLD_MAX_BYTES;
    node->future_tol_us = HIL_NODE_FUTURE_TOLERANCE_US;
    node->pubchk = g_hash_table_new_full(g_str_hash, g_str_equal, NULL, pubchk_free);
    node->rates = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    node->set_rates = set_rates;
    node->inq = hil_inq_new();
    return node;
}

void hil_node_destroy(hil_node_t *node)
{
    if (!node)
        return;
    if (node->hb_published) {
        /* a process that failed says so to the end */
        if (node->state != HIL_HEARTBEAT_T_STATE_ERROR)
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_STOPPING, node->detail);
        hil_node_heartbeat(node, node->hb_last_utime, INT64_MAX);
    }
    hil_node_inflow_print(node, stderr);
    for (guint i = 0; i < node->subs->len; i++)
        sub_free(node, g_ptr_array_index(node->subs, i));
    g_ptr_array_free(node->subs, TRUE);
    hil_inq_free(node->inq);
    g_hash_table_destroy(node->rates);
    g_hash_table_destroy(node->set_rates);
    if (node->hb_lsub)
        lcm_unsubscribe(node->lcm, node->hb_lsub);
    g_hash_table_destroy(node->owners);
    g_free(node->intr_channel);
    g_hash_table_destroy(node->pubchk);
    g_queue_free_full(node->deferred, deferred_free);
    g_hash_table_destroy(node->allowed);
    g_hash_table_destroy(node->seen);
    g_hash_table_destroy(node->published);
    g_ptr_array_free(node->take_names, TRUE);
    g_array_free(node->take_seqs, TRUE);
    for (int i = 1; i < HIL_NODE_LANES; i++)
        if (node->lane[i])
            lcm_destroy(node->lane[i]);
    lcm_destroy(node->lcm);
    hil_auth_key_destroy(node->auth);
    g_free(node->lane_host);
    g_free(node->lane_opts);
    g_free(node->detail);
    g_free(node->hb_detail);
    g_free(node->name);
    g_free(node);
}

lcm_t *hil_node_lcm(hil_node_t *node) { return node->lcm; }
const char *hil_node_name(const hil_node_t *node) { return node->name; }

static int64_t read_i64(const void *p)
{
    int64_t v;
    memcpy(&v, p, sizeof v);
    return v;
}

/* seq of a message of one of the project's types (hil_msg_peek()); 0 if
 * the buffer is not one of them. */
static int raw_seq(const lcm_recv_buf_t *rbuf, int64_t *seq)
{
    hil_msg_peek_t pk;
    if (hil_msg_peek(rbuf->data, rbuf->data_size, &pk) != 0)
        return 0;
    *seq = pk.seq;
    return 1;
}

/* The clock's own channels are the protocol, not data, and HEARTBEAT is
 * status that no participant acts on (it is published while waiting, at
 * wall-clock times, outside any step): never held back. */
static int fence_exempt(const char *channel)
{
    return strcmp(channel, "CLOCK") == 0 || strcmp(channel, "CLOCK_ACK") == 0 || strcmp(channel, "HEARTBEAT") == 0;
}

static int64_t *map_get(GHashTable *h, const char *channel) { return g_hash_table_lookup(h, channel); }

static void map_set_max(GHashTable *h, const char *channel, int64_t v)
{
    int64_t *p = map_get(h, channel);
    if (p) {
        if (v > *p)
            *p = v;
        return;
    }
    p = g_new(int64_t, 1);
    *p = v;
    g_hash_table_insert(h, g_strdup(channel), p);
}

static void deliver(hil_sub_t *s, const lcm_recv_buf_t *rbuf, const char *channel);

/* Upper bound on messages dispatched per call, so that a flood on the bus
 * cannot keep the caller from its own work forever. */
#define HIL_NODE_DRAIN_MAX 1000

/* ---- floods (common/hil_inflow.h) --------------------------------------------- */

static int64_t node_now(hil_node_t *node) { return node->now ? node->now(node->now_user) : hil_wall_utime(); }

/* The rate check of a message of s's channel; counts a drop. 1: admitted. */
static int inflow_admit(hil_sub_t *s, const lcm_recv_buf_t *rbuf, const char *channel, uint64_t *source)
{
    hil_node_t *node = s->node;
    *source = hil_inflow_sender(rbuf->data, rbuf->data_size);
    if (hil_inflow_admit(s->inflow, *source, node_now(node)))
        return 1;
    hil_node_count_reject(node, HIL_REJECT_RATE);
    if (hil_inflow_source(s->inflow, *source)->rate_drops == 1)
        fprintf(stderr,
                "%s: %s: source %016" G_GINT64_MODIFIER "x above the declared %.4g Hz (x%.0f, burst %d): dropping "
                "its excess (counted as rate)\n",
                node->name, channel, (guint64)*source, s->inflow->rate_hz, HIL_INFLOW_RATE_TOL, s->inflow->burst);
    return 0;
}

/* A message of a channel with a declared rate: rate check, then the
 * channel's bounded queue (delivered before hil_node_handle() returns). */
static void inflow_take(hil_sub_t *s, const lcm_recv_buf_t *rbuf, const char *channel)
{
    uint64_t source;
    if (!inflow_admit(s, rbuf, channel, &source))
        return;
    if (hil_inq_push(s->node->inq, s, s->inflow, source, channel, rbuf->data, rbuf->data_size, rbuf->recv_utime))
        hil_node_count_reject(s->node, HIL_REJECT_QUEUE);
}

static void inflow_flush(hil_node_t *node)
{
    hil_inq_item_t *it;
    while ((it = hil_inq_pop(node->inq)) != NULL) {
        lcm_recv_buf_t rb = {.data = it->data, .data_size = it->size, .recv_utime = it->recv_utime, .lcm = node->lcm};
        deliver(it->key, &rb, it->channel);
        hil_inq_item_free(it);
    }
}

/* The lockstep protocol's channels and HEARTBEAT: no producer's rate */
static int rate_exempt(const char *channel) { return fence_exempt(channel); }

double hil_node_declared_rate(const hil_node_t *node, const char *channel)
{
    if (rate_exempt(channel))
        return 0.0;
    const double *hz = g_hash_table_lookup(node->set_rates, channel);
    if (!hz)
        hz = g_hash_table_lookup(node->rates, channel);
    return hz ? *hz : 0.0;
}

int hil_node_rates_parse(const char *text, GHashTable *table, char **why)
{
    *why = NULL;
    if (!text || !*text)
        return 0;
    char **items = g_strsplit(text, ",", -1);
    int rc = 0;
    for (char **it = items; *it && rc == 0; it++) {
        const char *eq = strchr(*it, '=');
        char *end = NULL;
        double hz = eq ? g_ascii_strtod(eq + 1, &end) : NAN;
        if (!eq || eq == *it || !end || end == eq + 1 || *end || !isfinite(hz) || !(hz > 0.0)) {
            *why = g_strdup(*it);
            rc = -1;
            break;
        }
        double *v = g_new(double, 1);
        *v = hz;
        g_hash_table_insert(table, g_strndup(*it, (gsize)(eq - *it)), v);
    }
    g_strfreev(items);
    return rc;
}

static void inflow_attach(hil_node_t *node, hil_sub_t *s)
{
    double hz = s->type ? hil_node_declared_rate(node, s->channel) : 0.0;
    if (!(hz > 0.0))
        return;
    if (!s->inflow)
        s->inflow = g_new0(hil_inflow_t, 1);
    hil_inflow_init(s->inflow, hz);
    /* LCM's own queue (newest dropped, uncounted) holds what one
     * hil_node_handle() drains, so that the counted rule above decides */
    for (int i = 0; i < HIL_NODE_LANES; i++)
        if (s->lsub[i])
            lcm_subscription_set_queue_capacity(s->lsub[i], HIL_NODE_DRAIN_MAX);
}

int hil_node_declare_rate(hil_node_t *node, const char *channel, double rate_hz)
{
    if (!isfinite(rate_hz) || !(rate_hz > 0.0))
        return -1;
    double *hz = g_new(double, 1);
    *hz = rate_hz;
    g_hash_table_insert(node->rates, g_strdup(channel), hz);
    if (g_hash_table_lookup(node->set_rates, channel))
        return 0; /* the set's (the producer's own) rate holds */
    for (guint i = 0; i < node->subs->len; i++) {
        hil_sub_t *s = g_ptr_array_index(node->subs, i);
        if (s->type && strcmp(s->channel, channel) == 0)
            inflow_attach(node, s);
    }
    return 0;
}

int64_t hil_node_inflow_drops(const hil_node_t *node)
{
    int64_t n = 0;
    for (guint i = 0; i < node->subs->len; i++) {
        const hil_sub_t *s = g_ptr_array_index(node->subs, i);
        if (s->inflow)
            n += hil_inflow_drops(s->inflow);
    }
    return n;
}

void hil_node_inflow_print(const hil_node_t *node, FILE *f)
{
    for (guint i = 0; i < node->subs->len; i++) {
        const hil_sub_t *s = g_ptr_array_index(node->subs, i);
        if (!s->inflow || hil_inflow_drops(s->inflow) == 0)
            continue;
        for (int k = 0; k <= HIL_INFLOW_SOURCES; k++) {
            const hil_inflow_source_t *src = &s->inflow->src[k];
            if (k < s->inflow->n_sources || (k == HIL_INFLOW_SOURCES && src->accepted + src->rate_drops > 0))
                fprintf(f,
                        "%s: inflow %s declared %.4g Hz burst %d source %016" G_GINT64_MODIFIER
                        "x accepted %" G_GINT64_FORMAT " rate %" G_GINT64_FORMAT " queue %" G_GINT64_FORMAT "\n",
                        node->name, s->channel, s->inflow->rate_hz, s->inflow->burst, (guint64)src->id, src->accepted,
                        src->rate_drops, src->queue_drops);
        }
    }
}

/* Stamps that are the clock's own, or may be wall time in lockstep. */
static int future_exempt(const char *channel) { return fence_exempt(channel) || strcmp(channel, "HEARTBEAT") == 0; }

/* ---- identity on receive (docs/ARCHITECTURE.md, "Identity") --------------- */

int hil_node_is_command_channel(const char *channel)
{
    static const char *const k[] = {"JOINT_CMD", "JOINT_TORQUE", "ROBOT_A_CMD", "ROBOT_B_CMD", "CLOCK"};
    for (size_t i = 0; i < G_N_ELEMENTS(k); i++)
        if (strcmp(k[i], channel) == 0)
            return 1;
    return 0;
}

/* A channel's owner: its sender, and when it was last heard (monotonic us);
 * named: a second sender on this data channel was reported on stderr. */
typedef struct owner {
    int64_t sender;
    int64_t last_us;
    int named;
} owner_t;

int64_t hil_node_owner_handover_us(double rate_hz)
{
    int64_t floor_us = HIL_NODE_OWNER_HANDOVER_US;
    if (!(rate_hz > 0.0) || !isfinite(rate_hz))
        return floor_us;
    double us = HIL_NODE_OWNER_PERIODS * 1e6 / rate_hz;
    return us > (double)floor_us ? (int64_t)ceil(us) : floor_us;
}

/* A HEARTBEAT heard: note who its sender is (name, pid), for naming a
 * second publisher. */
static void on_hb_note(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    hil_node_t *node = user;
    hil_msg_peek_t pk;
    if (rbuf->data_size > INT32_MAX || hil_msg_peek(rbuf->data, rbuf->data_size, &pk) != 0 || pk.sender == 0)
        return;
    /* a name is believed only from the set's keyholders (authentication
     * on), and only of this run: else a forger could pin its deed on a
     * process of the set, or hide behind another name */
    if (node->auth && hil_auth_verify(node->auth, channel, rbuf->data, rbuf->data_size) != 0) {
        hil_node_count_reject(node, HIL_REJECT_BAD_MAC);
        return;
    }
    if (node->run_check && pk.run_id != node->run_id)
        return;
    unsigned slot = node->who_next % G_N_ELEMENTS(node->who);
    for (unsigned i = 0; i < G_N_ELEMENTS(node->who); i++)
        if (node->who[i].sender == pk.sender)
            slot = i;
    hil_heartbeat_t hb;
    if (hil_msg_decode(HIL_MSG(hil_heartbeat_t), rbuf->data, (int)rbuf->data_size, &hb) != HIL_MSG_OK)
        return;
    if (node->who[slot].sender != pk.sender)
        node->who_next++;
    node->who[slot].sender = pk.sender;
    node->who[slot].pid = hb.pid;
    g_strlcpy(node->who[slot].name, hb.name ? hb.name : "?", sizeof node->who[slot].name);
    HIL_MSG(hil_heartbeat_t)->decode_cleanup(&hb);
}

/* "0x... (NAME pid N)" or "0x... (no heartbeat heard from it)"; g_free(). */
static char *describe_sender(const hil_node_t *node, int64_t sender)
{
    for (unsigned i = 0; i < G_N_ELEMENTS(node->who); i++)
        if (node->who[i].sender == sender && sender != 0)
            return g_strdup_printf("0x%016" G_GINT64_MODIFIER "x (%s pid %d)", sender, node->who[i].name,
                                   (int)node->who[i].pid);
    return g_strdup_printf("0x%016" G_GINT64_MODIFIER "x (no heartbeat heard from it)", sender);
}

char *hil_node_second_publisher_describe(const hil_node_t *node)
{
    if (!node->intr_channel)
        return NULL;
    char *a = describe_sender(node, node->intr_sender), *b = describe_sender(node, node->intr_owner);
    char *d = g_strdup_printf("second publisher on %s: sender %s; its owner %s", node->intr_channel, a, b);
    g_free(a);
    g_free(b);
    return d;
}

const char *hil_node_second_publisher(const hil_node_t *node, int64_t *sender)
{
    if (sender)
        *sender = node->intr_channel ? node->intr_sender : 0;
    return node->intr_channel;
}

void hil_node_set_run_id(hil_node_t *node, int64_t run_id, int check)
{
    node->run_id = run_id;
    node->run_check = check && run_id != 0;
}

/* Identity before anything else (before the fence): HIL_ACCEPT, or why
 * not. A message of a project type from another run is foreign (when this
 * node is in a run). On a command channel (typed subscriptions, in a run)
 * the first well-formed message's sender becomes the channel's owner (a
 * new sender takes over from an owner silent for the channel's handover
 * time, hil_node_owner_handover_us(): a restarted producer); a well-formed
 * message from any other sender is a
 * second publisher: named
 * once on stderr, and from then on the channel is closed (every message on
 * it rejected), so that the process falls to its safe state as for a
 * silent producer (hil_proc ends it with HIL_EXIT_SECOND_PUBLISHER). A
 * data channel of a sequence-checked subscription has an owner the same
 * way; another sender's messages are rejected as second_publisher (named
 * once on stderr) and the owner's stream goes on. */
static hil_reject_t identity_verdict(hil_sub_t *s, const lcm_recv_buf_t *rbuf, const char *channel)
{
    hil_node_t *node = s->node;
    if (!node->run_check)
        return HIL_ACCEPT;
    hil_msg_peek_t pk;
    if (hil_msg_peek(rbuf->data, rbuf->data_size, &pk) != 0)
        return HIL_ACCEPT; /* not a project type: a typed subscription rejects it on its own */
    if (pk.run_id != node->run_id)
        return HIL_REJECT_FOREIGN_RUN;
    int command = hil_node_is_command_channel(channel);
    /* a data channel several processes share by design (HIL_SUB_NO_SEQ_CHECK:
     * HEARTBEAT, CLOCK_ACK, RIG_RESET) has no owner */
    if (!s->type || (!command && (s->flags & HIL_SUB_NO_SEQ_CHECK)))
        return HIL_ACCEPT;
    if (command && node->intr_channel && strcmp(node->intr_channel, channel) == 0)
        return HIL_REJECT_SECOND_PUBLISHER;
    if (rbuf->data_size > INT32_MAX || hil_msg_check(s->type, rbuf->data, (int)rbuf->data_size) != HIL_MSG_OK)
        return HIL_ACCEPT; /* counted as damage by deliver() */
    owner_t *owner = g_hash_table_lookup(node->owners, channel);
    int64_t now = hil_mono_us();
    if (!owner) {
        owner = g_new(owner_t, 1);
        *owner = (owner_t){.sender = pk.sender, .last_us = now};
        g_hash_table_insert(node->owners, g_strdup(channel), owner);
        return HIL_ACCEPT;
    }
    if (pk.sender == owner->sender) {
        owner->last_us = now;
        return HIL_ACCEPT;
    }
    if (now - owner->last_us >= hil_node_owner_handover_us(hil_node_declared_rate(node, channel))) {
        /* the owner fell silent long enough ago to be gone: a restarted producer (a new sender) */
        char *a = describe_sender(node, pk.sender), *b = describe_sender(node, owner->sender);
        fprintf(stderr, "%s: %s now from %s (its owner %s silent %.2f s: a restarted producer)\n", node->name, channel,
                a, b, (double)(now - owner->last_us) * 1e-6);
        g_free(a);
        g_free(b);
        *owner = (owner_t){.sender = pk.sender, .last_us = now};
        return HIL_ACCEPT;
    }
    if (!command) {
        /* a data channel (CAMERA_POSE, PLANT_TRUTH, ...): the owner's stream
         * is kept, the other sender's messages are rejected and counted; the
         * process goes on (nothing it does is driven by the intruder) */
        if (!owner->named) {
            owner->named = 1;
            char *a = describe_sender(node, pk.sender), *b = describe_sender(node, owner->sender);
            fprintf(stderr, "%s: %s from a second sender %s (its owner %s): rejected, the owner's stream kept\n",
                    node->name, channel, a, b);
            g_free(a);
            g_free(b);
        }
        return HIL_REJECT_SECOND_PUBLISHER;
    }
    if (!node->intr_channel) {
        node->intr_channel = g_strdup(channel);
        node->intr_sender = pk.sender;
        node->intr_owner = owner->sender;
        char *d = hil_node_second_publisher_describe(node);
        fprintf(stderr, "%s: %s (its seq %" G_GINT64_FORMAT "): %s closed, going safe\n", node->name, d, pk.seq,
                channel);
        g_free(d);
        if (strcmp(channel, "CLOCK") == 0)
            node->stop_requested = 1; /* a lockstep participant: no tick is to be trusted; nothing moves without */
    }
    return HIL_REJECT_SECOND_PUBLISHER;
}

/* Authentication on: the MAC covers seq and sender, so an old seq of a
 * sender is a captured packet sent again, never a restart (a restarted
 * process is a new sender, its low 32 bits drawn anew). Refused: a seq at
 * or below the highest this subscription took of that sender (at: allowed
 * where repeats are the protocol, HIL_SUB_NO_SEQ_CHECK: CLOCK resends, a
 * repeated CLOCK_ACK). Unlike the sequence tracking (common/hil_seqtrack.h)
 * this also holds on HIL_SUB_NO_SEQ_CHECK subscriptions, forgets no sender
 * (only the set's keyholders make one), and replay_note() moves the mark
 * before the handler runs, so a message the handler refused is not taken
 * later either. */
static hil_reject_t replay_verdict(const hil_sub_t *s, int64_t sender, int64_t seq)
{
    const int64_t *mark = s->marks ? g_hash_table_lookup(s->marks, &sender) : NULL;
    if (!mark)
        return HIL_ACCEPT;
    int repeat_ok = (s->flags & HIL_SUB_NO_SEQ_CHECK) != 0;
    if (seq < *mark || (seq == *mark && !repeat_ok))
        return seq == *mark ? HIL_REJECT_DUPLICATE : HIL_REJECT_REORDER;
    return HIL_ACCEPT;
}

static void replay_note(hil_sub_t *s, int64_t sender, int64_t seq)
{
    if (!s->marks)
        s->marks = g_hash_table_new_full(g_int64_hash, g_int64_equal, g_free, g_free);
    int64_t *mark = g_hash_table_lookup(s->marks, &sender);
    if (mark) {
        if (seq > *mark)
            *mark = seq;
        return;
    }
    int64_t *k = g_new(int64_t, 1), *v = g_new(int64_t, 1);
    *k = sender;
    *v = seq;
    g_hash_table_insert(s->marks, k, v);
}

static void on_raw(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    hil_sub_t *s = user;
    hil_node_t *node = s->node;
    /* authentication first: nothing of a message that fails it is looked
     * at (the fence's bookkeeping, the hold-back's memory, the counters of
     * the checks below); a raw subscription (a recorder) takes it as is */
    if (node->auth && s->type && hil_auth_verify(node->auth, channel, rbuf->data, rbuf->data_size) != 0) {
        hil_node_count_reject(node, HIL_REJECT_BAD_MAC);
        return;
    }
    hil_reject_t idr = identity_verdict(s, rbuf, channel);
    if (idr != HIL_ACCEPT) {
        hil_node_count_reject(node, idr);
        return;
    }
    int64_t seq;
    if (node->fence_on && !fence_exempt(channel) && raw_seq(rbuf, &seq)) {
        int64_t *allowed = map_get(node->allowed, channel);
        if (!allowed || seq > *allowed) {
            if ((int64_t)node->deferred->length >= node->hold_max_msgs ||
                node->held_bytes + (int64_t)rbuf->data_size > node->hold_max_bytes) {
                /* bounded: a waiting participant must not grow without end */
                hil_node_count_reject(node, HIL_REJECT_OVERFLOW);
                if (!node->overflow_said) {
                    node->overflow_said = 1;
                    fprintf(stderr,
                            "%s: lockstep hold-back full (%u messages, %" G_GINT64_FORMAT
                            " bytes): dropping what arrives (counted as overflow)\n",
                            node->name, node->deferred->length, node->held_bytes);
                }
                return;
            }
            node->held_bytes += (int64_t)rbuf->data_size;
            deferred_t *d = g_new0(deferred_t, 1);
            d->sub = s;
            d->channel = g_strdup(channel);
            d->data = g_memdup2(rbuf->data, rbuf->data_size);
            d->size = rbuf->data_size;
            d->recv_utime = rbuf->recv_utime;
            /* An output of step j arrives after tick j-1 was heard (tick j-1
             * went out a whole round of acks before tick j, which its
             * producer waited for), so tick j+1 <= heard + 2 allows it.
             * Without a heard tick: the next hil_node_fence_allow(). */
            d->since_tick = node->heard_tick >= 0 ? node->heard_tick + 1 : -1;
            d->held_mono = hil_mono_us();
            g_queue_push_tail(node->deferred, d);
            return;
        }
        map_set_max(node->seen, channel, seq);
    }
    if (s->inflow) {
        inflow_take(s, rbuf, channel);
        return;
    }
    deliver(s, rbuf, channel);
}

static void deliver(hil_sub_t *s, const lcm_recv_buf_t *rbuf, const char *channel)
{
    hil_node_t *node = s->node;
    const hil_msg_type_t *t = s->type;
    if (!t) {
        s->raw_handler(rbuf, channel, s->user);
        node->msgs_in++;
        return;
    }

    if (rbuf->data_size > INT32_MAX) {
        hil_node_count_reject(node, HIL_REJECT_DECODE);
        return;
    }
    /* validated before lcm-gen's decoder runs: it copies a negative string
     * length as a huge count */
    int rc = hil_msg_decode(t, rbuf->data, (int)rbuf->data_size, s->msg);
    if (rc != HIL_MSG_OK) {
        hil_node_count_reject(node, rc == HIL_MSG_ERR_FINGERPRINT ? HIL_REJECT_FINGERPRINT : HIL_REJECT_DECODE);
        return;
    }

    if (node->now && !future_exempt(channel)) {
        int64_t utime = read_i64((const char *)s->msg + t->utime_offset);
        int64_t now = node->now(node->now_user);
        if (utime > now && utime - now > node->future_tol_us) {
            t->decode_cleanup(s->msg);
            hil_node_count_reject(node, HIL_REJECT_FUTURE);
            return;
        }
    }

    int64_t seq = read_i64((const char *)s->msg + t->seq_offset);
    int64_t sender = read_i64((const char *)s->msg + t->seq_offset + 2 * sizeof(int64_t));
    if (node->auth) {
        hil_reject_t r = replay_verdict(s, sender, seq);
        if (r != HIL_ACCEPT) {
            t->decode_cleanup(s->msg);
            hil_node_count_reject(node, r);
            return;
        }
    }
    if (!(s->flags & HIL_SUB_NO_SEQ_CHECK)) {
        hil_reject_t r = hil_seqtrack_verdict(&s->seq, sender, seq, rbuf->recv_utime);
        if (r != HIL_ACCEPT) {
            t->decode_cleanup(s->msg);
            hil_node_count_reject(node, r);
            return;
        }
    }

    if (node->auth)
        replay_note(s, sender, seq);
    hil_reject_t r = s->handler(s->msg, rbuf->recv_utime, s->user);
    t->decode_cleanup(s->msg);
    if (r == HIL_ACCEPT) {
        node->msgs_in++;
        hil_seqtrack_accepted(&s->seq, sender, seq, rbuf->recv_utime);
    } else {
        hil_node_count_reject(node, r);
    }
}

int hil_node_subscribe_flags(hil_node_t *node, const char *channel, const hil_msg_type_t *type, unsigned flags,
                             hil_handler_t handler, void *user)
{
    hil_sub_t *s = g_new0(hil_sub_t, 1);
    s->node = node;
    s->channel = g_strdup(channel);
    s->type = type;
    s->flags = flags;
    s->handler = handler;
    s->user = user;
    s->msg = g_malloc0(type->size);
    if (node->run_check && !node->hb_lsub) {
        /* to name a second publisher by its heartbeat (HEARTBEAT is on lane 0) */
        sigset_t o;
        block_stop_signals(&o);
        node->hb_lsub = lcm_subscribe(node->lcm, "HEARTBEAT", on_hb_note, node);
        restore_signals(&o);
    }
    int lane = lane_of(node, channel);
    lcm_t *lcm = lane_get(node, lane, 1);
    sigset_t old;
    block_stop_signals(&old);
    s->lsub[lane] = lcm ? lcm_subscribe(lcm, channel, on_raw, s) : NULL;
    restore_signals(&old);
    if (!s->lsub[lane]) {
        g_free(s->msg);
        g_free(s->channel);
        g_free(s);
        return -1;
    }
    g_ptr_array_add(node->subs, s);
    inflow_attach(node, s);
    return 0;
}

int hil_node_subscribe(hil_node_t *node, const char *channel, const hil_msg_type_t *type, hil_handler_t handler,
                       void *user)
{
    return hil_node_subscribe_flags(node, channel, type, 0, handler, user);
}

int hil_node_subscribe_raw(hil_node_t *node, const char *regex, lcm_msg_handler_t handler, void *user)
{
    char *anchored = g_strdup_printf("^(?:%s)$", regex);
    GRegex *re = g_regex_new(anchored, G_REGEX_OPTIMIZE, 0, NULL);
    g_free(anchored);
    if (!re)
        return -1;
    hil_sub_t *s = g_new0(hil_sub_t, 1);
    s->node = node;
    s->channel = g_strdup(regex);
    s->raw_handler = handler;
    s->user = user;
    s->regex = re;
    /* lane 0, and every lane with a channel the pattern matches */
    int ok = 1;
    for (int i = 0; ok && i < HIL_NODE_LANES; i++) {
        int wanted = i == 0;
        for (size_t k = 0; !wanted && node->lanes_on && k < G_N_ELEMENTS(kLaneChannels); k++)
            wanted = kLaneChannels[k].lane == i && g_regex_match(re, kLaneChannels[k].channel, 0, NULL);
        if (!wanted)
            continue;
        lcm_t *lcm = lane_get(node, i, 1);
        sigset_t old;
        block_stop_signals(&old);
        s->lsub[i] = lcm ? lcm_subscribe(lcm, regex, on_raw, s) : NULL;
        restore_signals(&old);
        ok = s->lsub[i] != NULL;
    }
    if (!ok) {
        for (int i = 0; i < HIL_NODE_LANES; i++)
            if (s->lsub[i])
                lcm_unsubscribe(node->lane[i], s->lsub[i]);
        g_regex_unref(re);
        g_free(s->channel);
        g_free(s);
        return -1;
    }
    g_ptr_array_add(node->subs, s);
    return 0;
}

static void sub_free(hil_node_t *node, hil_sub_t *s)
{
    /* messages held back for this subscription go with it */
    for (GList *l = node->deferred->head; l;) {
        GList *next = l->next;
        deferred_t *d = l->data;
        if (d->sub == s) {
            node->held_bytes -= d->size;
            deferred_free(d);
            g_queue_delete_link(node->deferred, l);
        }
        l = next;
    }
    hil_inq_forget(node->inq, s);
    g_free(s->inflow);
    for (int i = 0; i < HIL_NODE_LANES; i++)
        if (s->lsub[i])
            lcm_unsubscribe(node->lane[i], s->lsub[i]);
    if (s->regex)
        g_regex_unref(s->regex);
    if (s->marks)
        g_hash_table_destroy(s->marks);
    g_free(s->msg);
    g_free(s->channel);
    g_free(s);
}

int hil_node_unsubscribe(hil_node_t *node, const char *channel)
{
    int n = 0;
    for (guint i = node->subs->len; i-- > 0;) {
        hil_sub_t *s = g_ptr_array_index(node->subs, i);
        if (strcmp(s->channel, channel) == 0) {
            sub_free(node, s);
            g_ptr_array_remove_index(node->subs, i);
            n++;
        }
    }
    return n;
}

void hil_node_break(hil_node_t *node) { node->break_dispatch = 1; }

/* Channels every process publishes by design. */
static int pubchk_exempt(const char *channel)
{
    return strcmp(channel, "HEARTBEAT") == 0 || strcmp(channel, "CLOCK_ACK") == 0;
}

static void on_echo(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    pubchk_t *pc = user;
    uint64_t h = digest(rbuf->data, rbuf->data_size);
    for (unsigned i = 0; i < PUBCHK_RING; i++)
        if (pc->ring[i] == h) {
            pc->ring[i] = 0; /* our own, heard back */
            return;
        }
    pc->node->foreign_msgs++;
    if (!pc->warned) {
        pc->warned = 1;
        hil_msg_peek_t pk;
        int known = hil_msg_peek(rbuf->data, rbuf->data_size, &pk) == 0;
        fprintf(stderr,
                "%s: another process publishes %s, which this process publishes (a second set on the same LCM "
                "URL?)%s%" G_GINT64_FORMAT "%s\n",
                pc->node->name, channel, known ? " (its seq " : "", known ? pk.seq : (int64_t)0, known ? ")" : "");
    }
}

static void pubchk_note(hil_node_t *node, const char *channel, const void *buf, int n)
{
    if (pubchk_exempt(channel))
        return;
    pubchk_t *pc = g_hash_table_lookup(node->pubchk, channel);
    if (!pc) {
        pc = g_new0(pubchk_t, 1);
        pc->node = node;
        pc->channel = g_strdup(channel);
        g_hash_table_insert(node->pubchk, pc->channel, pc);
        node->pubchk_pending = 1; /* subscribed by the next hil_node_handle(), outside dispatch */
    }
    pc->ring[pc->head++ % PUBCHK_RING] = digest(buf, (size_t)n);
}

static void pubchk_subscribe(hil_node_t *node)
{
    node->pubchk_pending = 0;
    GHashTableIter it;
    gpointer k, v;
    g_hash_table_iter_init(&it, node->pubchk);
    sigset_t old;
    block_stop_signals(&old);
    while (g_hash_table_iter_next(&it, &k, &v)) {
        pubchk_t *pc = v;
        if (!pc->lsub) {
            pc->lane = lane_of(node, pc->channel);
            lcm_t *lcm = lane_get(node, pc->lane, 1);
            pc->lsub = lcm ? lcm_subscribe(lcm, pc->channel, on_echo, pc) : NULL;
            /* a few suffice to notice another publisher; more would only
             * hold copies of our own (large) messages */
            if (pc->lsub)
                lcm_subscription_set_queue_capacity(pc->lsub, 8);
        }
    }
    restore_signals(&old);
}

int64_t hil_node_foreign_msgs(const hil_node_t *node) { return node->foreign_msgs; }

int hil_node_publish(hil_node_t *node, const char *channel, const hil_msg_type_t *type, const void *msg)
{
    int size = type->encoded_size(msg);
    if (size <= 0)
        return -1;
    uint8_t stackbuf[4096];
    uint8_t *buf = size <= (int)sizeof stackbuf ? stackbuf : g_malloc((gsize)size);
    int n = type->encode(buf, 0, size, msg);
    if (n == size && n >= HIL_MSG_HEADER_BYTES) {
        /* the publisher's code never sets these: the node does */
        hil_msg_put_identity(buf, node->run_id, node->sender);
        node_seal(node, channel, buf, n);
    }
    int rc = -1;
    lcm_t *lcm = lane_get(node, lane_of(node, channel), 0);
    if (n == size && lcm && lcm_publish(lcm, channel, buf, (unsigned int)n) == 0) {
        node->msgs_out++;
        rc = 0;
        pubchk_note(node, channel, buf, n);
        if (!fence_exempt(channel))
            map_set_max(node->published, channel, read_i64((const char *)msg + type->seq_offset));
    }
    if (buf != stackbuf)
        g_free(buf);
    return rc;
}

int hil_node_publish_raw(hil_node_t *node, const char *channel, const void *data, unsigned int size)
{
    lcm_t *lcm = lane_get(node, lane_of(node, channel), 0);
    return lcm && lcm_publish(lcm, channel, data, size) == 0 ? 0 : -1;
}

static int handle_lanes(hil_node_t *node, int timeout_ms);

int hil_node_handle(hil_node_t *node, int timeout_ms)
{
    int n = handle_lanes(node, timeout_ms);
    inflow_flush(node); /* what the channels with a declared rate admitted */
    return n;
}

static int handle_lanes(hil_node_t *node, int timeout_ms)
{
    int handled = 0;
    node->break_dispatch = 0;
    if (node->pubchk_pending)
        pubchk_subscribe(node);
    int64_t deadline = hil_mono_us() + (int64_t)(timeout_ms > 0 ? timeout_ms : 0) * 1000;
    for (;;) {
        int64_t left_us = deadline - hil_mono_us();
        int wait_ms = handled > 0 || left_us <= 0 ? 0 : (int)((left_us + 999) / 1000);
        /* every lane that receives; one message from each ready one per
         * round, so that a busy lane does not starve the others */
        struct pollfd pfd[HIL_NODE_LANES];
        lcm_t *lane[HIL_NODE_LANES];
        int n = 0;
        for (int i = 0; i < HIL_NODE_LANES; i++)
            if (node->lane_fd[i] >= 0) {
                pfd[n] = (struct pollfd){.fd = node->lane_fd[i], .events = POLLIN};
                lane[n++] = node->lane[i];
            }
        int r = poll(pfd, (nfds_t)n, wait_ms);
        if (r < 0) {
            if (errno == EINTR) {
                if (hil_node_should_stop(node))
                    return handled;
                continue; /* another signal: go round again */
            }
            return -1;
        }
        if (r == 0) /* nothing within the wait */
            return handled;
        for (int k = 0; k < n; k++) {
            if (!(pfd[k].revents & POLLIN)) {
                if (pfd[k].revents & (POLLERR | POLLHUP | POLLNVAL))
                    return -1;
                continue;
            }
            /* the fd is LCM's notify pipe: readable, so this does not block */
            if (lcm_handle(lane[k]) != 0)
                return -1;
            handled++;
            if (node->break_dispatch || handled >= HIL_NODE_DRAIN_MAX)
                return handled;
        }
    }
}

int hil_node_should_stop(const hil_node_t *node) { return g_stop_signal || node->stop_requested; }
void hil_node_request_stop(hil_node_t *node) { node->stop_requested = 1; }

void hil_node_count_reject(hil_node_t *node, hil_reject_t reason)
{
    if ((int)reason >= 0 && reason < HIL_REJECT_N)
        node->rejects[reason]++;
}

int64_t hil_node_rejects(const hil_node_t *node, hil_reject_t reason)
{
    if ((int)reason < 0 || reason >= HIL_REJECT_N)
        return 0;
    return node->rejects[reason];
}

int64_t hil_node_msgs_in(const hil_node_t *node) { return node->msgs_in; }
int64_t hil_node_msgs_out(const hil_node_t *node) { return node->msgs_out; }

int8_t hil_node_state(const hil_node_t *node) { return node->state; }

void hil_node_set_state(hil_node_t *node, int8_t state, const char *detail)
{
    char *d = g_strdup(detail ? detail : "");
    g_free(node->detail);
    node->detail = d;
    node->state = state;
}

static void publish_heartbeat(hil_node_t *node, int64_t utime);

void hil_node_heartbeat(hil_node_t *node, int64_t utime, int64_t period_us)
{
    int changed = !node->hb_published || node->hb_state != node->state || strcmp(node->hb_detail, node->detail) != 0;
    if (!changed && utime - node->hb_last_utime < period_us)
        return;
    publish_heartbeat(node, utime);
}

static void publish_heartbeat(hil_node_t *node, int64_t utime)
{
    hil_heartbeat_t hb;
    memset(&hb, 0, sizeof hb);
    hb.utime = utime;
    hb.seq = node->hb_seq;
    hb.name = node->name;
    hb.pid = (int32_t)getpid();
    hb.state = node->state;
    hb.msgs_in = node->msgs_in;
    /* count this heartbeat in the msgs_out it reports */
    hb.msgs_out = node->msgs_out + 1;
    /* every reason travels: heartbeat_t has one slot per hil_reject_t (its REJECT_* constants) */
    G_STATIC_ASSERT(G_N_ELEMENTS(hb.rejects) == HIL_REJECT_N);
    for (int i = 0; i < HIL_REJECT_N; i++)
        hb.rejects[i] = node->rejects[i];
    hb.detail = node->detail;
    if (HIL_PUBLISH(node, "HEARTBEAT", hil_heartbeat_t, &hb) != 0)
        return;
    node->hb_seq++;
    node->hb_published = 1;
    node->hb_state = node->state;
    g_free(node->hb_detail);
    node->hb_detail = g_strdup(node->detail);
    node->hb_last_utime = utime;
    node->hb_last_mono = hil_mono_us();
}

void hil_node_heartbeat_idle(hil_node_t *node, int64_t utime, int64_t wall_period_us)
{
    if (node->hb_published && hil_mono_us() - node->hb_last_mono < wall_period_us)
        return;
    publish_heartbeat(node, utime);
}

/* ---- lockstep fence (docs/LOCKSTEP.md, "Fence") ---------------------------- */

void hil_node_fence_enable(hil_node_t *node) { node->fence_on = 1; }

void hil_node_fence_heard(hil_node_t *node, int64_t tick_seq)
{
    if (tick_seq > node->heard_tick)
        node->heard_tick = tick_seq;
}

int hil_node_fence_n_published(const hil_node_t *node) { return (int)g_hash_table_size(node->published); }

static gint by_name(gconstpointer a, gconstpointer b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

int hil_node_fence_take_published(hil_node_t *node, char ***channels, int64_t **seqs)
{
    g_ptr_array_set_size(node->take_names, 0);
    g_array_set_size(node->take_seqs, 0);
    GHashTableIter it;
    gpointer k, v;
    g_hash_table_iter_init(&it, node->published);
    while (g_hash_table_iter_next(&it, &k, &v))
        g_ptr_array_add(node->take_names, g_strdup(k));
    /* sorted, so that an ack's payload does not depend on hashing */
    g_ptr_array_sort(node->take_names, by_name);
    for (guint i = 0; i < node->take_names->len; i++)
        g_array_append_val(node->take_seqs, *map_get(node->published, g_ptr_array_index(node->take_names, i)));
    g_hash_table_remove_all(node->published);
    *channels = (char **)node->take_names->pdata;
    *seqs = (int64_t *)(void *)node->take_seqs->data;
    return (int)node->take_names->len;
}

/* Does some subscription of node receive channel? */
static int receives(const hil_node_t *node, const char *channel)
{
    for (guint i = 0; i < node->subs->len; i++) {
        const hil_sub_t *s = g_ptr_array_index(node->subs, i);
        if (s->regex ? g_regex_match(s->regex, channel, 0, NULL) : strcmp(s->channel, channel) == 0)
            return 1;
    }
    return 0;
}

void hil_node_fence_allow(hil_node_t *node, int n, char *const *channels, const int64_t *seqs, int64_t tick_seq)
{
    /* what the flood-checked channels queued arrived before what is held
     * back: delivered first, so that each channel stays in order */
    inflow_flush(node);
    for (int i = 0; i < n; i++)
        map_set_max(node->allowed, channels[i], seqs[i]);
    for (GList *l = node->deferred->head; l;) {
        GList *next = l->next;
        deferred_t *d = l->data;
        if (d->since_tick < 0)
            d->since_tick = tick_seq;
        lcm_recv_buf_t rb = {.data = d->data, .data_size = d->size, .recv_utime = d->recv_utime, .lcm = node->lcm};
        int64_t seq = 0;
        raw_seq(&rb, &seq);
        const int64_t *allowed = map_get(node->allowed, d->channel);
        if (allowed && seq <= *allowed) {
            g_queue_unlink(node->deferred, l);
            g_list_free_1(l);
            node->held_bytes -= d->size;
            map_set_max(node->seen, d->channel, seq);
            uint64_t source;
            if (!d->sub->inflow || inflow_admit(d->sub, &rb, d->channel, &source))
                deliver(d->sub, &rb, d->channel);
            deferred_free(d);
        } else if (tick_seq - d->since_tick >= 2 &&
                   (!node->lanes_on || hil_mono_us() - d->held_mono >= HIL_NODE_LANE_STALE_US)) {
            /* A participant's output of step k is in the fence of tick k+1;
             * held two ticks past the first that could allow it, it is from
             * outside the lockstep set. since_tick counts from the ticks
             * heard, not applied: a participant that is not due may apply
             * ticks later than it hears them (docs/LOCKSTEP.md, "Fence").
             * With lanes the ticks come on a socket of their own, and a
             * process's receive threads may run in any order: an output can
             * be handled before ticks sent ahead of it, so the tick count
             * alone proves nothing; held that long in wall time as well, it
             * is no output of a step the set is at. */
            g_queue_unlink(node->deferred, l);
            g_list_free_1(l);
            node->held_bytes -= d->size;
            hil_node_count_reject(node, HIL_REJECT_STALE);
            deferred_free(d);
        }
        l = next;
    }
}

int hil_node_fence_satisfied(const hil_node_t *node, int n, char *const *channels, const int64_t *seqs,
                             const char **missing)
{
    for (int i = 0; i < n; i++) {
        if (fence_exempt(channels[i]) || !receives(node, channels[i]))
            continue;
        const int64_t *seen = g_hash_table_lookup(node->seen, channels[i]);
        if (!seen || *seen < seqs[i]) {
            if (missing)
                *missing = channels[i];
            return 0;
        }
    }
    return 1;
}

void hil_node_set_clock(hil_node_t *node, int64_t (*now)(void *user), void *user)
{
    node->now = now;
    node->now_user = user;
}

void hil_node_set_future_tolerance(hil_node_t *node, int64_t tolerance_us)
{
    node->future_tol_us = tolerance_us < 0 ? 0 : tolerance_us;
}

void hil_node_set_hold_limit(hil_node_t *node, int64_t max_msgs, int64_t max_bytes)
{
    node->hold_max_msgs = max_msgs;
    node->hold_max_bytes = max_bytes;
}

int64_t hil_node_held_msgs(const hil_node_t *node) { return (int64_t)node->deferred->length; }

int64_t hil_node_held_bytes(const hil_node_t *node) { return node->held_bytes; }

int hil_node_set_queue_capacity(hil_node_t *node, int capacity)
{
    if (node->subs->len == 0)
        return -1;
    const hil_sub_t *s = g_ptr_array_index(node->subs, node->subs->len - 1);
    for (int i = 0; i < HIL_NODE_LANES; i++)
        if (s->lsub[i])
            lcm_subscription_set_queue_capacity(s->lsub[i], capacity);
    return 0;
}
