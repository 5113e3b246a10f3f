/* hil-flood (tools/flood.h). */
#include "tools/flood.h"

#include <glib.h>
#include <lcm/lcm.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "common/hil_node.h"
#include "common/hil_time.h"
#include "hil/hil_camera_pose_t.h"

#define OWN_RING 256

typedef struct flood_state {
    hil_camera_pose_t last; /* the latest genuine pose (tag_ids kept in tags) */
    int32_t tags[64];
    int have;
    int64_t last_mono; /* when it was heard */
    int64_t genuine;
    uint64_t own[OWN_RING]; /* digests of what we published: our own, heard back */
    unsigned own_head;
} flood_state_t;

static uint64_t digest(const void *data, size_t n)
{
    const uint8_t *b = data;
    uint64_t h = 1469598103934665603ULL; /* FNV-1a */
    for (size_t i = 0; i < n; i++)
        h = (h ^ b[i]) * 1099511628211ULL;
    return h | 1;
}

static void on_pose(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    flood_state_t *st = user;
    uint64_t h = digest(rbuf->data, rbuf->data_size);
    for (unsigned i = 0; i < OWN_RING; i++)
        if (st->own[i] == h)
            return;
    hil_camera_pose_t m;
    if (hil_camera_pose_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    if (m.status == HIL_CAMERA_POSE_T_STATUS_OK && m.n_tags >= 0 && m.n_tags <= 64) {
        st->last = m;
        memcpy(st->tags, m.tag_ids, (size_t)m.n_tags * sizeof m.tag_ids[0]);
        st->last.tag_ids = st->tags;
        st->have = 1;
        st->last_mono = hil_mono_us();
    }
    st->genuine++;
    hil_camera_pose_t_decode_cleanup(&m);
}

int flood_url_is_local(const char *url)
{
    if (!url || !*url)
        url = hil_node_default_url();
    if (strncmp(url, "memq://", 7) == 0)
        return 1;
    if (strncmp(url, "udpm://", 7) != 0)
        return 0;
    const char *t = strstr(url, "ttl=");
    return !t || (t[4] == '0' && (t[5] == '\0' || t[5] == '&'));
}

static void sleep_until_mono(int64_t t_us)
{
    int64_t now = hil_mono_us();
    if (t_us <= now)
        return;
    struct timespec ts = {(time_t)((t_us - now) / 1000000), (long)((t_us - now) % 1000000) * 1000};
    nanosleep(&ts, NULL);
}

int flood_run(const flood_opts_t *o, flood_result_t *r)
{
    memset(r, 0, sizeof *r);
    lcm_t *lcm = lcm_create(o->lcm_url && *o->lcm_url ? o->lcm_url : hil_node_default_url());
    if (!lcm)
        return 1;
    flood_state_t st;
    memset(&st, 0, sizeof st);
    lcm_subscribe(lcm, "CAMERA_POSE", on_pose, &st);
    int64_t t0 = hil_mono_us();
    while (!st.have) {
        if (hil_mono_us() - t0 > (int64_t)(o->wait * 1e6)) {
            lcm_destroy(lcm);
            return 3;
        }
        lcm_handle_timeout(lcm, 100);
    }
    int64_t first = hil_mono_us();
    sleep_until_mono(first + (int64_t)(o->start_after * 1e6));
    int64_t start = hil_mono_us(), end = start + (int64_t)(o->duration * 1e6);
    double period_us = 1e6 / o->rate;
    uint8_t buf[65536];
    int64_t seq = 0;
    int64_t sender = hil_node_sender_make("hil-flood", (uint32_t)g_random_int());
    while (r->sent < o->count) {
        int64_t due = start + (int64_t)((double)r->sent * period_us);
        if (due >= end)
            break;
        sleep_until_mono(due);
        while (lcm_handle_timeout(lcm, 0) > 0) {
        }
        /* the genuine pose, as if it were this instant's: the camera's own
         * stamp moved on by the time since it was heard */
        hil_camera_pose_t m = st.last;
        m.utime = st.last.utime + (hil_mono_us() - st.last_mono);
        m.seq = seq++;
        /* the camera's run (a process of the set gone wrong), but a sender
         * of its own: a flooder is another process, not a forger */
        m.sender = sender;
        int n = hil_camera_pose_t_encode(buf, 0, (int)sizeof buf, &m);
        if (n <= 0 || lcm_publish(lcm, "CAMERA_POSE", buf, (unsigned)n) != 0)
            break;
        st.own[st.own_head++ % OWN_RING] = digest(buf, (size_t)n);
        r->sent++;
    }
    r->seconds = (double)(hil_mono_us() - start) * 1e-6;
    r->genuine = st.genuine;
    lcm_destroy(lcm);
    return 0;
}
