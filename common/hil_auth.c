/* Message MACs of authenticated buses (common/hil_auth.h). */
#include "common/hil_auth.h"

#include <errno.h>
#include <fcntl.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

G_DEFINE_QUARK(hil - auth - error - quark, hil_auth_error)

struct hil_auth_key {
    /* HMAC-SHA512-256 keyed once: its inner and outer hash states after the
     * key's blocks. Each message copies it, so a MAC costs the message's
     * blocks and the outer hash's one, not the key's two. */
    crypto_auth_hmacsha512256_state keyed;
};

/* crypto_auth is HMAC-SHA512-256 in libsodium 1.0.18, and the streaming
 * calls below are its parts: the test suite checks the two against each other. */
G_STATIC_ASSERT(crypto_auth_BYTES == HIL_AUTH_MAC_BYTES);
G_STATIC_ASSERT(crypto_auth_KEYBYTES == HIL_AUTH_KEY_BYTES);
G_STATIC_ASSERT(crypto_auth_hmacsha512256_BYTES == HIL_AUTH_MAC_BYTES);

static int sodium_ready(void)
{
    static gsize done;
    static int ok;
    if (g_once_init_enter(&done)) {
        ok = sodium_init() >= 0; /* 1: already initialised, also fine */
        g_once_init_leave(&done, 1);
    }
    return ok;
}

hil_auth_key_t *hil_auth_key_from_bytes(const uint8_t bytes[HIL_AUTH_KEY_BYTES])
{
    if (!sodium_ready())
        return NULL;
    hil_auth_key_t *key = sodium_malloc(sizeof *key);
    if (!key)
        return NULL;
    crypto_auth_hmacsha512256_init(&key->keyed, bytes, HIL_AUTH_KEY_BYTES);
    return key;
}

void hil_auth_key_destroy(hil_auth_key_t *key)
{
    if (key)
        sodium_free(key); /* wipes it */
}

/* The key file's text: 64 hex digits, then at most one '\n'. */
static int parse_hex(const char *path, const char *text, size_t n, uint8_t out[HIL_AUTH_KEY_BYTES], GError **err)
{
    size_t digits = n > 0 && text[n - 1] == '\n' ? n - 1 : n;
    int bad = digits != 2 * HIL_AUTH_KEY_BYTES;
    for (size_t i = 0; !bad && i < digits; i++)
        bad = !g_ascii_isxdigit(text[i]);
    if (bad) {
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_FORMAT,
                    "%s: not a key file: expected %d hexadecimal digits (and one optional newline), got %zu bytes%s "
                    "(make one with hil-keygen)",
                    path, 2 * HIL_AUTH_KEY_BYTES, n,
                    digits == 2 * HIL_AUTH_KEY_BYTES ? " with a non-hex character" : "");
        return -1;
    }
    for (size_t i = 0; i < HIL_AUTH_KEY_BYTES; i++)
        out[i] = (uint8_t)(g_ascii_xdigit_value(text[2 * i]) << 4 | g_ascii_xdigit_value(text[2 * i + 1]));
    return 0;
}

hil_auth_key_t *hil_auth_key_load(const char *path, GError **err)
{
    if (!sodium_ready()) {
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_SODIUM, "libsodium cannot start (sodium_init failed)");
        return NULL;
    }
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_FILE, "%s: cannot open the key file: %s", path,
                    strerror(errno));
        return NULL;
    }
    /* checked on the file opened, not on the name (no race with a rename) */
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_FILE, "%s: the key file is not a regular file", path);
        close(fd);
        return NULL;
    }
    if (st.st_mode & (S_IRWXG | S_IRWXO)) {
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_MODE,
                    "%s: the key file's mode is %04o: group or others may access it (chmod 600 %s)", path,
                    (unsigned)(st.st_mode & 07777), path);
        close(fd);
        return NULL;
    }
    /* one byte more than a valid file may hold, to tell a longer one */
    char text[2 * HIL_AUTH_KEY_BYTES + 2];
    size_t n = 0;
    while (n < sizeof text) {
        ssize_t r = read(fd, text + n, sizeof text - n);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0) {
            g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_FILE, "%s: cannot read the key file: %s", path,
                        strerror(errno));
            close(fd);
            sodium_memzero(text, sizeof text);
            return NULL;
        }
        if (r == 0)
            break;
        n += (size_t)r;
    }
    close(fd);
    uint8_t bytes[HIL_AUTH_KEY_BYTES];
    hil_auth_key_t *key = NULL;
    if (n == sizeof text)
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_FORMAT,
                    "%s: not a key file: longer than %d hexadecimal digits and a newline (make one with hil-keygen)",
                    path, 2 * HIL_AUTH_KEY_BYTES);
    else if (parse_hex(path, text, n, bytes, err) == 0 && !(key = hil_auth_key_from_bytes(bytes)))
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_SODIUM, "%s: cannot hold the key (sodium_malloc)", path);
    sodium_memzero(text, sizeof text);
    sodium_memzero(bytes, sizeof bytes);
    return key;
}

/* The MAC of (channel, buf), len >= HIL_AUTH_HEADER_BYTES. */
static void auth_mac(const hil_auth_key_t *key, const char *channel, const void *buf, size_t len,
                     uint8_t mac[HIL_AUTH_MAC_BYTES])
{
    static const uint8_t zero[HIL_AUTH_MAC_BYTES];
    const uint8_t *b = buf;
    crypto_auth_hmacsha512256_state st = key->keyed;
    /* the channel's NUL is part of what is authenticated */
    crypto_auth_hmacsha512256_update(&st, (const uint8_t *)channel, strlen(channel) + 1);
    crypto_auth_hmacsha512256_update(&st, b, HIL_AUTH_MAC_OFFSET);
    crypto_auth_hmacsha512256_update(&st, zero, sizeof zero);
    crypto_auth_hmacsha512256_update(&st, b + HIL_AUTH_HEADER_BYTES, len - HIL_AUTH_HEADER_BYTES);
    crypto_auth_hmacsha512256_final(&st, mac);
    sodium_memzero(&st, sizeof st);
}

int hil_auth_seal(const hil_auth_key_t *key, const char *channel, void *buf, size_t len)
{
    if (len < HIL_AUTH_HEADER_BYTES)
        return -1;
    uint8_t mac[HIL_AUTH_MAC_BYTES];
    auth_mac(key, channel, buf, len, mac);
    memcpy((uint8_t *)buf + HIL_AUTH_MAC_OFFSET, mac, sizeof mac);
    return 0;
}

int hil_auth_verify(const hil_auth_key_t *key, const char *channel, const void *buf, size_t len)
{
    if (len < HIL_AUTH_HEADER_BYTES)
        return -1;
    uint8_t mac[HIL_AUTH_MAC_BYTES];
    auth_mac(key, channel, buf, len, mac);
    /* constant time, as crypto_auth_verify compares */
    return crypto_verify_32(mac, (const uint8_t *)buf + HIL_AUTH_MAC_OFFSET) == 0 ? 0 : -1;
}

int hil_auth_keygen(const char *path, GError **err)
{
    if (!sodium_ready()) {
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_SODIUM, "libsodium cannot start (sodium_init failed)");
        return -1;
    }
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_FILE, "%s: cannot create the key file: %s%s", path,
                    strerror(errno), errno == EEXIST ? " (a key is never overwritten: remove it first)" : "");
        return -1;
    }
    uint8_t bytes[HIL_AUTH_KEY_BYTES];
    char text[2 * HIL_AUTH_KEY_BYTES + 2];
    randombytes_buf(bytes, sizeof bytes);
    sodium_bin2hex(text, sizeof text, bytes, sizeof bytes);
    text[2 * HIL_AUTH_KEY_BYTES] = '\n';
    size_t n = 2 * HIL_AUTH_KEY_BYTES + 1;
    /* 0600 whatever the umask left of it */
    int ok = fchmod(fd, 0600) == 0 && write(fd, text, n) == (ssize_t)n && fsync(fd) == 0;
    int e = errno;
    ok = close(fd) == 0 && ok;
    sodium_memzero(bytes, sizeof bytes);
    sodium_memzero(text, sizeof text);
    if (!ok) {
        unlink(path);
        g_set_error(err, HIL_AUTH_ERROR, HIL_AUTH_ERROR_FILE, "%s: cannot write the key file: %s", path, strerror(e));
        return -1;
    }
    return 0;
}

int hil_auth_url_crosses_hosts(const char *url)
{
    if (!url || g_str_has_prefix(url, "memq://") || g_str_has_prefix(url, "file://"))
        return 0;
    if (g_str_has_prefix(url, "tcpq://"))
        return 1; /* the TCP server may be on another host */
    /* udpm (LCM's default provider when the URL is empty): its ttl option */
    const char *q = strchr(url, '?');
    for (const char *p = q; p && *p; p = strchr(p + 1, '&')) {
        const char *opt = p + 1;
        if (g_str_has_prefix(opt, "ttl="))
            return strtol(opt + 4, NULL, 10) > 0;
    }
    return 0;
}
