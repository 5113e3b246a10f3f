/* Inflow control of one receiving channel (common/hil_inflow.h). */
#include "common/hil_inflow.h"
#include "common/hil_msg.h"

#include <glib.h>
#include <math.h>
#include <string.h>

uint64_t hil_inflow_sender(const void *data, uint32_t size)
{
    /* the header's sender (common/hil_msg.h); 0 for a buffer that is not
     * one of the project's types */
    hil_msg_peek_t pk;
    return hil_msg_peek(data, size, &pk) == 0 ? (uint64_t)pk.sender : 0;
}

int hil_inflow_burst(double rate_hz)
{
    double b = ceil(rate_hz * HIL_INFLOW_BURST_S) + 1.0;
    return b < 2.0 ? 2 : b > 1e6 ? 1000000 : (int)b;
}

int hil_inflow_init(hil_inflow_t *f, double rate_hz)
{
    if (!f || !isfinite(rate_hz) || !(rate_hz > 0.0))
        return -1;
    memset(f, 0, sizeof *f);
    f->rate_hz = rate_hz;
    f->burst = hil_inflow_burst(rate_hz);
    f->src[HIL_INFLOW_SOURCES].id = HIL_INFLOW_OTHER;
    f->src[HIL_INFLOW_SOURCES].tokens = f->burst;
    f->src[HIL_INFLOW_SOURCES].last_us = INT64_MIN;
    return 0;
}

hil_inflow_source_t *hil_inflow_source(hil_inflow_t *f, uint64_t id)
{
    for (int i = 0; i < f->n_sources; i++)
        if (f->src[i].id == id)
            return &f->src[i];
    if (f->n_sources == HIL_INFLOW_SOURCES || id == HIL_INFLOW_OTHER)
        return &f->src[HIL_INFLOW_SOURCES];
    hil_inflow_source_t *s = &f->src[f->n_sources++];
    memset(s, 0, sizeof *s);
    s->id = id;
    s->tokens = f->burst; /* a new source starts with a full bucket */
    s->last_us = INT64_MIN;
    return s;
}

int hil_inflow_admit(hil_inflow_t *f, uint64_t id, int64_t now_us)
{
    hil_inflow_source_t *s = hil_inflow_source(f, id);
    if (s->last_us != INT64_MIN && now_us > s->last_us) {
        double dt = (double)(now_us - s->last_us) * 1e-6;
        s->tokens += dt * f->rate_hz * HIL_INFLOW_RATE_TOL;
        if (s->tokens > f->burst)
            s->tokens = f->burst;
    }
    /* a clock that steps back (another time base) refills nothing */
    if (s->last_us == INT64_MIN || now_us > s->last_us)
        s->last_us = now_us;
    /* a flooding source is heard again once its bucket is full: it kept
     * within its allowance for a whole burst's worth of time */
    if (s->flooding && s->tokens >= f->burst)
        s->flooding = 0;
    int ok = s->tokens >= 1.0;
    if (ok)
        s->tokens -= 1.0;
    if (ok && !s->flooding) {
        s->accepted++;
        return 1;
    }
    s->flooding = 1;
    s->rate_drops++;
    return 0;
}

void hil_inflow_queue_drop(hil_inflow_t *f, uint64_t id)
{
    hil_inflow_source_t *s = hil_inflow_source(f, id);
    s->queue_drops++;
    if (s->accepted > 0)
        s->accepted--;
}

int64_t hil_inflow_drops(const hil_inflow_t *f)
{
    int64_t n = 0;
    for (int i = 0; i <= HIL_INFLOW_SOURCES; i++)
        n += f->src[i].rate_drops + f->src[i].queue_drops;
    return n;
}

/* ---- the receive queue -------------------------------------------------- */

struct hil_inq {
    GQueue items;       /* of hil_inq_item_t *, arrival order */
    GHashTable *counts; /* key -> queued count (GINT_TO_POINTER) */
};

hil_inq_t *hil_inq_new(void)
{
    hil_inq_t *q = g_new0(hil_inq_t, 1);
    g_queue_init(&q->items);
    q->counts = g_hash_table_new(g_direct_hash, g_direct_equal);
    return q;
}

void hil_inq_item_free(hil_inq_item_t *it)
{
    if (!it)
        return;
    g_free(it->channel);
    g_free(it->data);
    g_free(it);
}

static void item_free(gpointer p) { hil_inq_item_free(p); }

void hil_inq_free(hil_inq_t *q)
{
    if (!q)
        return;
    g_queue_clear_full(&q->items, item_free);
    g_hash_table_destroy(q->counts);
    g_free(q);
}

static int count_of(const hil_inq_t *q, void *key) { return GPOINTER_TO_INT(g_hash_table_lookup(q->counts, key)); }

static void count_add(hil_inq_t *q, void *key, int d)
{
    int n = count_of(q, key) + d;
    if (n > 0)
        g_hash_table_insert(q->counts, key, GINT_TO_POINTER(n));
    else
        g_hash_table_remove(q->counts, key);
}

int hil_inq_push(hil_inq_t *q, void *key, hil_inflow_t *f, uint64_t source, const char *channel, const void *data,
                 uint32_t size, int64_t recv_utime)
{
    int dropped = 0;
    if (count_of(q, key) >= f->burst) {
        for (GList *l = q->items.head; l; l = l->next) {
            hil_inq_item_t *old = l->data;
            if (old->key == key) {
                hil_inflow_queue_drop(old->f, old->source);
                g_queue_delete_link(&q->items, l);
                hil_inq_item_free(old);
                count_add(q, key, -1);
                dropped = 1;
                break;
            }
        }
    }
    hil_inq_item_t *it = g_new0(hil_inq_item_t, 1);
    it->key = key;
    it->f = f;
    it->source = source;
    it->channel = g_strdup(channel);
    it->data = g_memdup2(data, size);
    it->size = size;
    it->recv_utime = recv_utime;
    g_queue_push_tail(&q->items, it);
    count_add(q, key, 1);
    return dropped;
}

hil_inq_item_t *hil_inq_pop(hil_inq_t *q)
{
    hil_inq_item_t *it = g_queue_pop_head(&q->items);
    if (it)
        count_add(q, it->key, -1);
    return it;
}

void hil_inq_forget(hil_inq_t *q, void *key)
{
    for (GList *l = q->items.head; l;) {
        GList *next = l->next;
        hil_inq_item_t *it = l->data;
        if (it->key == key) {
            g_queue_delete_link(&q->items, l);
            hil_inq_item_free(it);
        }
        l = next;
    }
    g_hash_table_remove(q->counts, key);
}

int hil_inq_length(const hil_inq_t *q) { return (int)q->items.length; }
