/* Message MACs (common/hil_auth.h): the key file's rules (missing, mode,
 * length, format; hil_auth_keygen's file passes them), and seal/verify over
 * many seeded random buffers and channels: the MAC is libsodium's
 * crypto_auth of (channel, NUL, buffer with the mac bytes zero), computed
 * here the plain way as a cross-check; any single bit flipped in the
 * buffer or the channel, another key, a cut or a longer buffer fail.
 * On a bus (UDP loopback, ttl=0; nodes of this process): with
 * HIL_AUTH_KEY_FILE a node seals, and refuses a node without the key or
 * with another (bad_mac), a captured packet sent again, altered or not, and
 * an old sender's packet after its restart; a recorder's raw subscription
 * takes everything. hil-launch --dry-run: [set] auth and key_file checked
 * before anything starts, each error naming file and line.
 * Over 600 lines: the module, the bus and the launcher's checks share the
 * key-file helpers and fixtures; split, each part would repeat them. */
#include <check.h>
#include <errno.h>
#include <fcntl.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/hil_auth.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "common/hil_time.h"
#include "hil/hil_joint_cmd_t.h"
#include "tests/testproc.h"
#include "tests/testrand.h"

static char *tmpdir;

static void setup(void) { tmpdir = g_dir_make_tmp("test_auth-XXXXXX", NULL); }

static void teardown(void)
{
    char *cmd = g_strdup_printf("rm -rf '%s'", tmpdir);
    ck_assert_int_eq(system(cmd), 0);
    g_free(cmd);
    g_free(tmpdir);
}

/* Write n bytes of text to a new file in tmpdir with mode; its path (g_free). */
static char *key_file(const char *name, const void *text, size_t n, mode_t mode)
{
    char *path = g_build_filename(tmpdir, name, NULL);
    ck_assert(g_file_set_contents(path, text, (gssize)n, NULL));
    ck_assert_int_eq(chmod(path, mode), 0);
    return path;
}

static const char kHex[] = "00112233445566778899aabbccddeeff0123456789ABCDEFfedcba9876543210";

/* Load path: NULL expected with code, the message naming the path. */
static void refused(const char *path, int code)
{
    GError *err = NULL;
    hil_auth_key_t *k = hil_auth_key_load(path, &err);
    ck_assert_ptr_null(k);
    ck_assert_ptr_nonnull(err);
    ck_assert_int_eq(err->domain, HIL_AUTH_ERROR);
    ck_assert_msg(err->code == code, "%s: code %d, want %d (%s)", path, err->code, code, err->message);
    ck_assert_msg(strstr(err->message, path) != NULL, "message does not name the path: %s", err->message);
    g_error_free(err);
}

static hil_auth_key_t *loaded(const char *path)
{
    GError *err = NULL;
    hil_auth_key_t *k = hil_auth_key_load(path, &err);
    ck_assert_msg(k != NULL, "%s: %s", path, err ? err->message : "?");
    return k;
}

/* Encode a random message of len bytes and a random channel name. */
static void random_msg(uint8_t *buf, size_t len, char *channel, size_t chmax)
{
    for (size_t i = 0; i < len; i++)
        buf[i] = (uint8_t)(rnd() * 128.0 + 128.0);
    static const char alpha[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZ_0123456789";
    size_t n = 1 + (size_t)((rnd() + 1.0) * 0.5 * (double)(chmax - 2));
    for (size_t i = 0; i < n; i++)
        channel[i] = alpha[(size_t)((rnd() + 1.0) * 0.5 * (sizeof alpha - 1)) % (sizeof alpha - 1)];
    channel[n] = '\0';
}

/* The MAC the plain way: crypto_auth over one contiguous copy. */
static void plain_mac(const uint8_t key[32], const char *channel, const uint8_t *buf, size_t len, uint8_t mac[32])
{
    size_t cl = strlen(channel) + 1;
    uint8_t *all = g_malloc(cl + len);
    memcpy(all, channel, cl);
    memcpy(all + cl, buf, len);
    memset(all + cl + HIL_AUTH_MAC_OFFSET, 0, HIL_AUTH_MAC_BYTES);
    crypto_auth(mac, all, cl + len, key);
    /* crypto_auth_verify agrees with itself on the same bytes */
    ck_assert_int_eq(crypto_auth_verify(mac, all, cl + len, key), 0);
    g_free(all);
}

START_TEST(key_file_rules)
{
    /* the good ones: hex with and without the newline, mode 0600 and 0400 */
    char text[80];
    g_snprintf(text, sizeof text, "%s\n", kHex);
    char *p = key_file("good", text, 65, 0600);
    hil_auth_key_t *a = loaded(p);
    g_free(p);
    p = key_file("good-nonl", kHex, 64, 0400);
    hil_auth_key_t *b = loaded(p);
    g_free(p);
    /* the same key: the same MAC */
    uint8_t m1[200] = {0}, m2[200] = {0};
    ck_assert_int_eq(hil_auth_seal(a, "X", m1, sizeof m1), 0);
    ck_assert_int_eq(hil_auth_seal(b, "X", m2, sizeof m2), 0);
    ck_assert_mem_eq(m1, m2, sizeof m1);
    hil_auth_key_destroy(a);
    hil_auth_key_destroy(b);

    /* missing; a directory */
    char *missing = g_build_filename(tmpdir, "missing", NULL);
    refused(missing, HIL_AUTH_ERROR_FILE);
    g_free(missing);
    refused(tmpdir, HIL_AUTH_ERROR_FILE);

    /* every group and other permission bit alone refuses it */
    static const mode_t open_bits[] = {0040, 0020, 0010, 0004, 0002, 0001, 0644, 0666};
    for (size_t i = 0; i < G_N_ELEMENTS(open_bits); i++) {
        char name[32];
        g_snprintf(name, sizeof name, "mode%04o", (unsigned)open_bits[i]);
        p = key_file(name, text, 65, 0600 | open_bits[i]);
        refused(p, HIL_AUTH_ERROR_MODE);
        g_free(p);
    }

    /* wrong lengths and formats, at mode 0600 */
    uint8_t raw[32];
    for (int i = 0; i < 32; i++)
        raw[i] = (uint8_t)(i * 37 + 11);
    struct {
        const char *name;
        const char *text;
        size_t n;
    } bad[] = {
        {"empty", "", 0},
        {"63", kHex, 63},
        {"65", "00112233445566778899aabbccddeeff0123456789ABCDEFfedcba98765432100", 65},
        {"two-newlines", "00112233445566778899aabbccddeeff0123456789ABCDEFfedcba9876543210\n\n", 66},
        {"crlf", "00112233445566778899aabbccddeeff0123456789ABCDEFfedcba9876543210\r\n", 66},
        {"leading-space", " 00112233445566778899aabbccddeeff0123456789ABCDEFfedcba9876543210", 65},
        {"non-hex", "00112233445566778899aabbccddeeff0123456789ABCDEFfedcba987654321g", 64},
        {"raw32", (const char *)raw, 32},
        {"long",
         "00112233445566778899aabbccddeeff0123456789ABCDEFfedcba9876543210"
         "00112233445566778899aabbccddeeff0123456789ABCDEFfedcba9876543210",
         128},
    };
    for (size_t i = 0; i < G_N_ELEMENTS(bad); i++) {
        p = key_file(bad[i].name, bad[i].text, bad[i].n, 0600);
        refused(p, HIL_AUTH_ERROR_FORMAT);
        g_free(p);
    }
}
END_TEST

/* hil_auth_keygen: a file the loader takes, mode 0600 whatever the umask,
 * never overwritten, a different key each time. */
START_TEST(keygen_file)
{
    mode_t old = umask(0);
    char *p1 = g_build_filename(tmpdir, "k1", NULL), *p2 = g_build_filename(tmpdir, "k2", NULL);
    GError *err = NULL;
    ck_assert_int_eq(hil_auth_keygen(p1, &err), 0);
    ck_assert_int_eq(hil_auth_keygen(p2, &err), 0);
    umask(old);
    struct stat st;
    ck_assert_int_eq(stat(p1, &st), 0);
    ck_assert_int_eq(st.st_mode & 07777, 0600);
    ck_assert_int_eq(st.st_size, 65);
    char *before = NULL;
    ck_assert(g_file_get_contents(p1, &before, NULL, NULL));
    ck_assert_int_eq(hil_auth_keygen(p1, &err), -1);
    ck_assert_int_eq(err->code, HIL_AUTH_ERROR_FILE);
    ck_assert_ptr_nonnull(strstr(err->message, p1));
    g_clear_error(&err);
    char *after = NULL;
    ck_assert(g_file_get_contents(p1, &after, NULL, NULL));
    ck_assert_str_eq(before, after);
    hil_auth_key_t *k1 = loaded(p1), *k2 = loaded(p2);
    uint8_t m1[100] = {0}, m2[100] = {0};
    hil_auth_seal(k1, "CH", m1, sizeof m1);
    hil_auth_seal(k2, "CH", m2, sizeof m2);
    ck_assert(memcmp(m1 + HIL_AUTH_MAC_OFFSET, m2 + HIL_AUTH_MAC_OFFSET, HIL_AUTH_MAC_BYTES) != 0);
    ck_assert_int_eq(hil_auth_verify(k1, "CH", m2, sizeof m2), -1);
    hil_auth_key_destroy(k1);
    hil_auth_key_destroy(k2);
    g_free(before);
    g_free(after);
    g_free(p1);
    g_free(p2);
}
END_TEST

static void flip(uint8_t *p, size_t bit) { p[bit / 8] ^= (uint8_t)(1u << (bit % 8)); }

/* Over 200 seeded random messages (72 .. 3000 bytes, the project's types
 * span 93 .. 700 but for the camera's images) and channels: the seal is
 * crypto_auth's plain MAC; it verifies; it does not depend on what the mac
 * bytes held before; each bit flipped alone fails: every bit of the header
 * of the first 10 messages, 64 random bits of the header and 64 of the
 * payload of each, every bit of each channel; so do another key (one bit of
 * it flipped, or random), a cut and a longer buffer. */
START_TEST(seal_verify_property)
{
    rng_seed(20);
    enum { N = 200, MAXLEN = 3000, HEADER_ALL = 10 };
    uint8_t *buf = g_malloc(MAXLEN + 1), *copy = g_malloc(MAXLEN + 1);
    long flips = 0;
    for (int t = 0; t < N; t++) {
        uint8_t kb[32];
        for (int i = 0; i < 32; i++)
            kb[i] = (uint8_t)(rnd() * 128.0 + 128.0);
        hil_auth_key_t *key = hil_auth_key_from_bytes(kb);
        ck_assert_ptr_nonnull(key);
        size_t len = HIL_AUTH_HEADER_BYTES + (size_t)((rnd() + 1.0) * 0.5 * (MAXLEN - HIL_AUTH_HEADER_BYTES));
        char channel[40];
        random_msg(buf, len, channel, sizeof channel);
        ck_assert_int_eq(hil_auth_seal(key, channel, buf, len), 0);
        uint8_t want[32];
        plain_mac(kb, channel, buf, len, want);
        ck_assert_mem_eq(buf + HIL_AUTH_MAC_OFFSET, want, 32);
        ck_assert_int_eq(hil_auth_verify(key, channel, buf, len), 0);
        /* sealing again gives the same bytes: the old MAC is not in it */
        memcpy(copy, buf, len);
        ck_assert_int_eq(hil_auth_seal(key, channel, copy, len), 0);
        ck_assert_mem_eq(copy, buf, len);

        for (size_t k = 0; k < (t < HEADER_ALL ? 8 * HIL_AUTH_HEADER_BYTES : 64); k++, flips++) {
            size_t bit = t < HEADER_ALL
                             ? k
                             : (size_t)((rnd() + 1.0) * 0.5 * 8 * HIL_AUTH_HEADER_BYTES) % (8 * HIL_AUTH_HEADER_BYTES);
            flip(buf, bit);
            ck_assert_msg(hil_auth_verify(key, channel, buf, len) == -1, "message %d: header bit %zu", t, bit);
            flip(buf, bit);
        }
        for (int k = 0; k < 64 && len > HIL_AUTH_HEADER_BYTES; k++, flips++) {
            size_t bit = 8 * HIL_AUTH_HEADER_BYTES +
                         (size_t)((rnd() + 1.0) * 0.5 * (double)(8 * (len - HIL_AUTH_HEADER_BYTES))) %
                             (8 * (len - HIL_AUTH_HEADER_BYTES));
            flip(buf, bit);
            ck_assert_msg(hil_auth_verify(key, channel, buf, len) == -1, "message %d: bit %zu of %zu", t, bit, len);
            flip(buf, bit);
        }
        for (size_t bit = 0; bit < 8 * strlen(channel); bit++, flips++) {
            flip((uint8_t *)channel, bit);
            ck_assert_msg(hil_auth_verify(key, channel, buf, len) == -1, "message %d: channel bit %zu", t, bit);
            flip((uint8_t *)channel, bit);
        }
        /* the channel's NUL is authenticated: a longer name fails */
        char longer[48];
        g_snprintf(longer, sizeof longer, "%sX", channel);
        ck_assert_int_eq(hil_auth_verify(key, longer, buf, len), -1);
        /* cut by one byte, or one byte longer */
        ck_assert_int_eq(hil_auth_verify(key, channel, buf, len - 1), -1);
        buf[len] = 0;
        ck_assert_int_eq(hil_auth_verify(key, channel, buf, len + 1), -1);
        /* a key one bit away, and an unrelated one */
        uint8_t kb2[32];
        memcpy(kb2, kb, 32);
        flip(kb2, (size_t)((rnd() + 1.0) * 128.0) % 256);
        hil_auth_key_t *other = hil_auth_key_from_bytes(kb2);
        ck_assert_int_eq(hil_auth_verify(other, channel, buf, len), -1);
        hil_auth_key_destroy(other);
        for (int i = 0; i < 32; i++)
            kb2[i] = (uint8_t)(rnd() * 128.0 + 128.0);
        other = hil_auth_key_from_bytes(kb2);
        ck_assert_int_eq(hil_auth_verify(other, channel, buf, len), -1);
        hil_auth_key_destroy(other);
        /* an unsealed message (authentication off: mac all zero) fails */
        memset(buf + HIL_AUTH_MAC_OFFSET, 0, HIL_AUTH_MAC_BYTES);
        ck_assert_int_eq(hil_auth_verify(key, channel, buf, len), -1);
        hil_auth_key_destroy(key);
    }
    ck_assert_int_gt(flips, HEADER_ALL * 8 * HIL_AUTH_HEADER_BYTES + N * 128);
    /* shorter than the header: neither sealed nor verified */
    uint8_t kb[32] = {1};
    hil_auth_key_t *key = hil_auth_key_from_bytes(kb);
    ck_assert_int_eq(hil_auth_seal(key, "C", buf, HIL_AUTH_HEADER_BYTES - 1), -1);
    ck_assert_int_eq(hil_auth_verify(key, "C", buf, HIL_AUTH_HEADER_BYTES - 1), -1);
    ck_assert_int_eq(hil_auth_seal(key, "C", buf, HIL_AUTH_HEADER_BYTES), 0);
    ck_assert_int_eq(hil_auth_verify(key, "C", buf, HIL_AUTH_HEADER_BYTES), 0);
    hil_auth_key_destroy(key);
    g_free(buf);
    g_free(copy);
}
END_TEST

START_TEST(url_ttl)
{
    ck_assert_int_eq(hil_auth_url_crosses_hosts("udpm://239.255.76.67:7667?ttl=0"), 0);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("udpm://239.255.76.67:7667?ttl=1"), 1);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("udpm://239.255.76.67:7667?recv_buf_size=2097152&ttl=2"), 1);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("udpm://239.255.76.67:7667?recv_buf_size=2097152&ttl=0"), 0);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("udpm://239.255.76.67:7667"), 0);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("udpm://239.255.76.67:7667?xttl=1"), 0);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("memq://"), 0);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("file:///tmp/x.lcmlog?mode=r"), 0);
    ck_assert_int_eq(hil_auth_url_crosses_hosts("tcpq://10.0.0.2:7700"), 1);
    ck_assert_int_eq(hil_auth_url_crosses_hosts(""), 0);
    ck_assert_int_eq(hil_auth_url_crosses_hosts(NULL), 0);
}
END_TEST

/* ---- on a bus ------------------------------------------------------------------ */

typedef struct bus_rec {
    int calls; /* accepted by the typed handler */
    int64_t seqs[64];
    int raw;        /* the raw (recorder's) subscription */
    GPtrArray *cap; /* captured packets (GBytes), when capturing */
} bus_rec_t;

static hil_reject_t on_cmd(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    bus_rec_t *r = user;
    if (r->calls < 64)
        r->seqs[r->calls] = ((const hil_joint_cmd_t *)msg)->seq;
    r->calls++;
    return HIL_ACCEPT;
}

static void on_raw_rec(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    bus_rec_t *r = user;
    r->raw++;
    if (r->cap)
        g_ptr_array_add(r->cap, g_bytes_new(rbuf->data, rbuf->data_size));
}

/* A node named name with key file key (NULL: none) in its environment. */
static hil_node_t *node_with(const char *name, const char *key)
{
    if (key)
        g_setenv(HIL_AUTH_ENV, key, TRUE);
    else
        g_unsetenv(HIL_AUTH_ENV);
    GError *err = NULL;
    hil_node_t *n = hil_node_create(name, hil_node_default_url(), &err);
    g_unsetenv(HIL_AUTH_ENV);
    ck_assert_msg(n != NULL, "%s: %s", name, err ? err->message : "?");
    return n;
}

static void publish_cmd(hil_node_t *n, int64_t seq)
{
    hil_joint_cmd_t m = {0};
    m.utime = 1000 + seq;
    m.seq = seq;
    ck_assert_int_eq(HIL_PUBLISH(n, "JOINT_CMD", hil_joint_cmd_t, &m), 0);
}

static int64_t rejects_all(const hil_node_t *n)
{
    int64_t t = 0;
    for (int r = 0; r < HIL_REJECT_N; r++)
        t += hil_node_rejects(n, (hil_reject_t)r);
    return t;
}

/* Handle rx and cap until rx's raw subscription has seen raw_want messages
 * and cap's cap_want (2 s at most: UDP is asynchronous). */
/* an LCM int64 (big-endian) at p */
static int64_t be64_at(const uint8_t *p)
{
    uint64_t v = 0;
    for (int i = 0; i < 8; i++)
        v = v << 8 | p[i];
    return (int64_t)v;
}

static void pump(hil_node_t *rx, const bus_rec_t *r, int raw_want, hil_node_t *cap, const bus_rec_t *c, int cap_want)
{
    int64_t end = hil_mono_us() + 2000000;
    while ((r->raw < raw_want || (cap && c->raw < cap_want)) && hil_mono_us() < end) {
        ck_assert_int_ge(hil_node_handle(rx, 5), 0);
        if (cap)
            ck_assert_int_ge(hil_node_handle(cap, 0), 0);
    }
    ck_assert_int_ge(r->raw, raw_want);
    if (cap)
        ck_assert_int_ge(c->raw, cap_want);
    /* what else is on the way is not expected: let it show */
    hil_node_handle(rx, 20);
}

START_TEST(bus_refuses_unkeyed_and_replayed)
{
    char text[80];
    g_snprintf(text, sizeof text, "%s\n", kHex);
    char *key = key_file("set.key", text, 65, 0600);
    char *other = g_build_filename(tmpdir, "other.key", NULL);
    GError *err = NULL;
    ck_assert_int_eq(hil_auth_keygen(other, &err), 0);

    hil_node_t *rx = node_with("rx", key), *pub = node_with("hil-controller", key);
    hil_node_t *nokey = node_with("intruder", NULL), *wrongkey = node_with("intruder2", other);
    hil_node_t *cap = node_with("capture", NULL);
    ck_assert(hil_node_auth_on(rx) && hil_node_auth_on(pub) && hil_node_auth_on(wrongkey));
    ck_assert(!hil_node_auth_on(nokey) && !hil_node_auth_on(cap));
    bus_rec_t r = {0}, c = {.cap = g_ptr_array_new_with_free_func((GDestroyNotify)g_bytes_unref)};
    ck_assert_int_eq(hil_node_subscribe(rx, "JOINT_CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &r), 0);
    ck_assert_int_eq(hil_node_subscribe_raw(rx, "JOINT_CMD", on_raw_rec, &r), 0);
    ck_assert_int_eq(hil_node_subscribe_raw(cap, "JOINT_CMD", on_raw_rec, &c), 0);

    /* the set's own: taken, and sealed (the MAC checks out here too) */
    for (int64_t q = 0; q < 10; q++)
        publish_cmd(pub, q);
    pump(rx, &r, 10, cap, &c, 10);
    ck_assert_int_eq(r.calls, 10);
    ck_assert_int_eq(rejects_all(rx), 0);
    for (guint i = 0; i < c.cap->len; i++) {
        gsize n;
        const void *d = g_bytes_get_data(g_ptr_array_index(c.cap, i), &n);
        hil_auth_key_t *k = loaded(key);
        ck_assert_int_eq(hil_auth_verify(k, "JOINT_CMD", d, n), 0);
        hil_auth_key_destroy(k);
    }

    /* without the key, or with another: refused as bad_mac, never handled,
     * though a recorder takes them */
    for (int64_t q = 10; q < 15; q++) {
        publish_cmd(nokey, q);
        publish_cmd(wrongkey, q);
    }
    pump(rx, &r, 20, NULL, NULL, 0);
    ck_assert_int_eq(r.calls, 10);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_BAD_MAC), 10);
    ck_assert_int_eq(rejects_all(rx), 10);

    /* the captured packets sent again (ten in a row: more than the
     * HIL_NODE_SEQ_CONFIRM a restart takes without authentication) */
    for (guint i = 0; i < 10; i++) {
        gsize n;
        const void *d = g_bytes_get_data(g_ptr_array_index(c.cap, i), &n);
        ck_assert_int_eq(hil_node_publish_raw(cap, "JOINT_CMD", d, (unsigned)n), 0);
    }
    pump(rx, &r, 30, NULL, NULL, 0);
    ck_assert_int_eq(r.calls, 10);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_REORDER), 9);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_DUPLICATE), 1);
    /* one of them with its seq moved ahead: the MAC no longer fits */
    gsize n5;
    const void *p5 = g_bytes_get_data(g_ptr_array_index(c.cap, 5), &n5);
    uint8_t *alt = g_memdup2(p5, n5);
    alt[HIL_MSG_OFF_SEQ + 7] = 100;
    ck_assert_int_eq(hil_node_publish_raw(cap, "JOINT_CMD", alt, (unsigned)n5), 0);
    g_free(alt);
    pump(rx, &r, 31, NULL, NULL, 0);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_BAD_MAC), 11);
    ck_assert_int_eq(r.calls, 10);

    /* the genuine stream goes on */
    for (int64_t q = 10; q < 13; q++)
        publish_cmd(pub, q);
    pump(rx, &r, 34, cap, &c, 10 + 10 + 1 + 3);
    ck_assert_int_eq(r.calls, 13);
    ck_assert_int_eq(r.seqs[12], 12);

    /* the publisher restarts: a new sender, taken from seq 0; the old
     * one's last packet sent again after it is refused */
    int64_t old_sender = hil_node_sender(pub);
    hil_node_destroy(pub);
    pub = node_with("hil-controller", key);
    ck_assert(hil_node_sender(pub) != old_sender);
    for (int64_t q = 0; q < 3; q++)
        publish_cmd(pub, q);
    pump(rx, &r, 37, NULL, NULL, 0);
    ck_assert_int_eq(r.calls, 16);
    /* the old sender's last genuine packet (seq 12) as captured: the
     * capture may still be hearing it, and packets it heard after it (its
     * own altered one) are not it */
    gsize nl = 0;
    const void *last = NULL;
    for (int64_t end = hil_mono_us() + 2000000; !last && hil_mono_us() < end;) {
        for (guint i = c.cap->len; i-- > 0 && !last;) {
            gsize n;
            const uint8_t *d = g_bytes_get_data(g_ptr_array_index(c.cap, i), &n);
            if (n > HIL_MSG_OFF_MAC && be64_at(d + HIL_MSG_OFF_SENDER) == old_sender &&
                be64_at(d + HIL_MSG_OFF_SEQ) == 12) {
                last = d;
                nl = n;
            }
        }
        if (!last)
            ck_assert_int_ge(hil_node_handle(cap, 5), 0);
    }
    ck_assert_ptr_nonnull(last);
    ck_assert_int_eq(hil_node_publish_raw(cap, "JOINT_CMD", last, (unsigned)nl), 0);
    pump(rx, &r, 38, NULL, NULL, 0);
    ck_assert_int_eq(r.calls, 16);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_DUPLICATE), 2);
    ck_assert_str_eq(hil_reject_name(HIL_REJECT_BAD_MAC), "bad_mac");

    g_ptr_array_free(c.cap, TRUE);
    hil_node_destroy(cap);
    hil_node_destroy(wrongkey);
    hil_node_destroy(nokey);
    hil_node_destroy(pub);
    hil_node_destroy(rx);
    g_free(key);
    g_free(other);
}
END_TEST

/* In a run (HIL_RUN_ID; the command channels latch one owner): a forged
 * JOINT_CMD of a process without the key, with the run's id copied, is a
 * bad_mac and nothing else: it neither drives nor closes the channel (the
 * MAC is checked before the owner is). */
START_TEST(bus_forged_command_in_run)
{
    char text[80];
    g_snprintf(text, sizeof text, "%s\n", kHex);
    char *key = key_file("set.key", text, 65, 0600);
    g_setenv("HIL_RUN_ID", "00000000c0ffee20", TRUE);
    hil_node_t *rx = node_with("hil-joints", key), *pub = node_with("hil-controller", key);
    hil_node_t *nokey = node_with("intruder", NULL);
    g_unsetenv("HIL_RUN_ID");
    bus_rec_t r = {0};
    ck_assert_int_eq(hil_node_subscribe(rx, "JOINT_CMD", HIL_MSG(hil_joint_cmd_t), on_cmd, &r), 0);
    ck_assert_int_eq(hil_node_subscribe_raw(rx, "JOINT_CMD", on_raw_rec, &r), 0);
    for (int64_t q = 0; q < 3; q++)
        publish_cmd(pub, q);
    pump(rx, &r, 3, NULL, NULL, 0);
    for (int64_t q = 3; q < 8; q++)
        publish_cmd(nokey, q);
    pump(rx, &r, 8, NULL, NULL, 0);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_BAD_MAC), 5);
    ck_assert_int_eq(hil_node_rejects(rx, HIL_REJECT_SECOND_PUBLISHER), 0);
    ck_assert_ptr_null(hil_node_second_publisher(rx, NULL));
    for (int64_t q = 3; q < 5; q++)
        publish_cmd(pub, q);
    pump(rx, &r, 10, NULL, NULL, 0);
    ck_assert_int_eq(r.calls, 5);
    ck_assert_int_eq(r.seqs[4], 4);
    ck_assert_int_eq(rejects_all(rx), 5);
    hil_node_destroy(nokey);
    hil_node_destroy(pub);
    hil_node_destroy(rx);
    g_free(key);
}
END_TEST

/* A bad $HIL_AUTH_KEY_FILE stops the node at its creation: a usage error
 * (exit 2) naming the variable and the file. */
START_TEST(bus_bad_key_env)
{
    char text[80];
    g_snprintf(text, sizeof text, "%s\n", kHex);
    char *key = key_file("open.key", text, 65, 0644);
    g_setenv(HIL_AUTH_ENV, key, TRUE);
    GError *err = NULL;
    hil_node_t *n = hil_node_create("x", hil_node_default_url(), &err);
    g_unsetenv(HIL_AUTH_ENV);
    ck_assert_ptr_null(n);
    ck_assert_int_eq(hil_node_error_exit(err), 2);
    ck_assert_ptr_nonnull(strstr(err->message, HIL_AUTH_ENV));
    ck_assert_ptr_nonnull(strstr(err->message, key));
    g_error_free(err);
    g_free(key);
}
END_TEST

/* ---- hil-launch's [set] auth and key_file (--dry-run: nothing starts) -------------- */

/* hil-launch --dry-run on set text (written to tmpdir/tag.ini) with extra
 * (NULL-terminated); the exit status, its stderr in *errout (g_free). */
static int dry(const char *tag, const char *set_text, const char *const *extra, char **errout)
{
    char *name = g_strdup_printf("%s.ini", tag);
    char *set = g_build_filename(tmpdir, name, NULL);
    ck_assert(g_file_set_contents(set, set_text, -1, NULL));
    const char *args[16];
    int n = 0;
    args[n++] = set;
    args[n++] = "--dry-run";
    for (int i = 0; extra && extra[i] && n < 15; i++)
        args[n++] = extra[i];
    args[n] = NULL;
    char *bin = tp_bin("hil-launch");
    char *abs = g_canonicalize_filename(bin, NULL);
    g_free(bin);
    const char *argv[18] = {abs};
    for (int i = 0; i <= n; i++)
        argv[i + 1] = args[i];
    int st = tp_wait(tp_spawn_argv(tmpdir, tag, argv, tp_root()), 20000000, NULL);
    *errout = tp_read(tmpdir, tag, "err");
    g_free(abs);
    g_free(set);
    g_free(name);
    return st;
}

#define SET_HEAD "[set]\ndescription = auth test\nmode = realtime\n"
#define SET_PROC "[process a]\nexec = hil-keygen\nargs = --help\nready = started\n"

START_TEST(launch_auth_config)
{
    char text[80];
    g_snprintf(text, sizeof text, "%s\n", kHex);
    g_free(key_file("k.key", text, 65, 0600));
    g_free(key_file("open.key", text, 65, 0644));
    char *e = NULL;
    const char *ttl1[] = {"--lcm-url=udpm://239.255.76.68:7990?ttl=1", NULL};

    /* on without a key: the file and the line of auth */
    ck_assert_int_eq(dry("on-nokey", SET_HEAD "# a comment\nauth = on\n" SET_PROC, NULL, &e), 2);
    ck_assert_msg(strstr(e, "on-nokey.ini:5: [set] auth: on, but the set names no key file") != NULL, "%s", e);
    g_free(e);
    /* auto on a URL that leaves the host (ttl=1): the same, at the [set] line when auth is not written */
    ck_assert_int_eq(dry("auto-nokey", SET_HEAD SET_PROC, ttl1, &e), 2);
    ck_assert_msg(strstr(e, "auto-nokey.ini:1: [set] auth: auto is on") != NULL, "%s", e);
    g_free(e);
    /* auto on this host (the default URL, ttl=0): off, no key needed */
    ck_assert_int_eq(dry("auto-local", SET_HEAD SET_PROC, NULL, &e), 0);
    g_free(e);
    /* a bad value */
    ck_assert_int_eq(dry("bogus", SET_HEAD "auth = yes\n" SET_PROC, NULL, &e), 2);
    ck_assert_msg(strstr(e, "bogus.ini:4: [set] auth: expected on, off or auto, got 'yes'") != NULL, "%s", e);
    g_free(e);
    ck_assert_int_eq(dry("empty-key", SET_HEAD "key_file =\n" SET_PROC, NULL, &e), 2);
    ck_assert_msg(strstr(e, "empty-key.ini:4: [set] key_file: expected a path") != NULL, "%s", e);
    g_free(e);
    /* key_file relative to the set file's directory (hil-launch runs in the repository) */
    ck_assert_int_eq(dry("rel-key", SET_HEAD "auth = on\nkey_file = k.key\n" SET_PROC, NULL, &e), 0);
    g_free(e);
    ck_assert_int_eq(dry("auto-key", SET_HEAD "key_file = k.key\n" SET_PROC, ttl1, &e), 0);
    g_free(e);
    /* a key file others may read: refused with the key_file line and the path */
    ck_assert_int_eq(dry("open-key", SET_HEAD "auth = on\nkey_file = open.key\n" SET_PROC, NULL, &e), 2);
    ck_assert_msg(strstr(e, "open-key.ini:5: [set] key_file: ") != NULL &&
                      strstr(e, "open.key: the key file's mode is 0644"),
                  "%s", e);
    g_free(e);
    /* a missing one */
    ck_assert_int_eq(dry("missing-key", SET_HEAD "auth = on\nkey_file = nowhere.key\n" SET_PROC, NULL, &e), 2);
    ck_assert_msg(strstr(e, "nowhere.key: cannot open the key file") != NULL, "%s", e);
    g_free(e);
    /* the command line over the set: --auth=off needs none, --key-file gives one */
    const char *off[] = {"--auth=off", NULL};
    ck_assert_int_eq(dry("cl-off", SET_HEAD "auth = on\n" SET_PROC, off, &e), 0);
    g_free(e);
    char *kf = g_strdup_printf("--key-file=%s/k.key", tmpdir);
    const char *given[] = {kf, NULL};
    ck_assert_int_eq(dry("cl-key", SET_HEAD "auth = on\n" SET_PROC, given, &e), 0);
    g_free(e);
    g_free(kf);
    const char *bad[] = {"--auth=maybe", NULL};
    ck_assert_int_eq(dry("cl-bad", SET_HEAD SET_PROC, bad, &e), 2);
    ck_assert_msg(strstr(e, "--auth: expected on, off or auto, got 'maybe'") != NULL, "%s", e);
    g_free(e);
}
END_TEST

static Suite *auth_suite(void)
{
    Suite *s = suite_create("auth");
    TCase *tc = tcase_create("module");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, key_file_rules);
    tcase_add_test(tc, keygen_file);
    tcase_add_test(tc, seal_verify_property);
    tcase_add_test(tc, url_ttl);
    tcase_set_timeout(tc, 60);
    suite_add_tcase(s, tc);
    tc = tcase_create("bus");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, bus_refuses_unkeyed_and_replayed);
    tcase_add_test(tc, bus_forged_command_in_run);
    tcase_add_test(tc, bus_bad_key_env);
    tcase_add_test(tc, launch_auth_config);
    tcase_set_timeout(tc, 60);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(auth_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
