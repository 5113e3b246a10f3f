/* Authenticated buses (docs/OPERATIONS.md, "Authenticated buses"): a keyed
 * MAC in every message's wire header, so that a process without the set's
 * key cannot publish into it, and nothing can be changed on the way.
 *
 * Every project type begins with the same header (every lcmtypes/ file; wire
 * offsets in bytes): fingerprint 0..8, utime 8..16, seq 16..24, run_id
 * 24..32, sender 32..40, mac 40..72. The MAC is libsodium's crypto_auth
 * (HMAC-SHA512-256) under a 32-byte key, over
 *
 *     channel name, one NUL byte, the whole encoding with mac[] zeroed
 *
 * so the channel, the sequence number and the run are inside it: a message
 * cannot be moved to another channel, and a captured packet sent again is
 * an old seq of its sender (refused by the receivers' sequence tracking,
 * common/hil_node.h) or of another run (run_id). With authentication off
 * the mac bytes are all zero.
 *
 * Key file: 64 hexadecimal digits (the 32 key bytes), optionally followed
 * by one newline, nothing else; a regular file that neither group nor
 * others may read, write or execute (mode 0600 or 0400). hil-keygen PATH
 * makes one.
 *
 *   GError *err = NULL;
 *   hil_auth_key_t *key = hil_auth_key_load(path, &err);   // NULL: err names the path
 *   hil_auth_seal(key, "JOINT_CMD", buf, len);              // before lcm_publish
 *   if (hil_auth_verify(key, channel, rbuf->data, rbuf->data_size) != 0) ...reject as bad_mac
 *   hil_auth_key_destroy(key);
 */
#pragma once

#include <glib.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_AUTH_KEY_BYTES 32
#define HIL_AUTH_MAC_BYTES 32
/* Where the MAC sits in an encoded message, and the header's length. */
#define HIL_AUTH_MAC_OFFSET 40
#define HIL_AUTH_HEADER_BYTES (HIL_AUTH_MAC_OFFSET + HIL_AUTH_MAC_BYTES)

/* The environment variable naming the key file of a set's processes
 * (hil-launch sets it when the set's authentication is on). */
#define HIL_AUTH_ENV "HIL_AUTH_KEY_FILE"

#define HIL_AUTH_ERROR (hil_auth_error_quark())
GQuark hil_auth_error_quark(void);

/* GError codes in HIL_AUTH_ERROR. */
typedef enum hil_auth_error_code {
    HIL_AUTH_ERROR_FILE = 1, /* missing, unreadable, not a regular file, cannot be written */
    HIL_AUTH_ERROR_MODE,     /* group or others have access */
    HIL_AUTH_ERROR_FORMAT,   /* not 64 hex digits (and one optional newline) */
    HIL_AUTH_ERROR_SODIUM,   /* libsodium cannot start (no entropy source) */
} hil_auth_error_code_t;

/* A loaded key, ready to seal and verify (the HMAC's keyed state, in
 * memory libsodium guards and locks). Opaque. */
typedef struct hil_auth_key hil_auth_key_t;

/* Read and check the key file path (format above). NULL with *err set, its
 * message naming the path and what is wrong. The caller must call
 * hil_auth_key_destroy(). */
hil_auth_key_t *hil_auth_key_load(const char *path, GError **err);
/* A key from its 32 bytes (tests, benchmarks). NULL only if libsodium
 * cannot start. */
hil_auth_key_t *hil_auth_key_from_bytes(const uint8_t bytes[HIL_AUTH_KEY_BYTES]);
/* Wipes and frees (NULL: nothing). */
void hil_auth_key_destroy(hil_auth_key_t *key);

/* Write the MAC of (channel, buf) into buf[HIL_AUTH_MAC_OFFSET ..
 * HIL_AUTH_HEADER_BYTES). 0, or -1 if len < HIL_AUTH_HEADER_BYTES. */
int hil_auth_seal(const hil_auth_key_t *key, const char *channel, void *buf, size_t len);
/* 0 if buf carries the MAC of (channel, buf) under key, -1 if not (or len
 * < HIL_AUTH_HEADER_BYTES). The comparison takes the same time wherever
 * the MACs differ. buf is not changed. */
int hil_auth_verify(const hil_auth_key_t *key, const char *channel, const void *buf, size_t len);

/* Make a new key file at path: 32 bytes from libsodium's randombytes, in
 * the format above, mode 0600. Refuses a path that exists (a set's key is
 * not replaced by mistake). 0, or -1 with *err. */
int hil_auth_keygen(const char *path, GError **err);

/* Does the URL's traffic leave the host? udpm with ttl > 0 (LCM's ttl
 * option; absent: 0). Other providers (memq, file, tcpq): no. */
int hil_auth_url_crosses_hosts(const char *url);

#ifdef __cplusplus
}
#endif
