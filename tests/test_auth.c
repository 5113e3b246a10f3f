/* Message MACs (common/hil_auth.h): the key file's rules (missing, mode,
 * length, format; hil_auth_keygen's file passes them), and seal/verify over
 * many seeded random buffers and channels: the MAC is libsodium's
 * crypto_auth of (channel, NUL, buffer with the mac bytes zero), computed
 * here the plain way as a cross-check; any single bit flipped in the
 * buffer or the channel, another key, a cut or a longer buffer fail. */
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

/* Over 300 seeded random messages (72 .. 3000 bytes, the project's types
 * span 100 .. 2000) and channels: the seal is crypto_auth's plain MAC; it
 * verifies; it does not depend on what the mac bytes held before; every
 * bit of the header, of the channel and 64 random bits of the payload,
 * flipped alone, fail; so do another key (one bit of it flipped, or
 * random), a cut and a longer buffer. */
START_TEST(seal_verify_property)
{
    rng_seed(20);
    enum { N = 300, MAXLEN = 3000 };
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

        for (size_t bit = 0; bit < 8 * HIL_AUTH_HEADER_BYTES; bit++, flips++) {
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
    ck_assert_int_gt(flips, N * 600);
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
