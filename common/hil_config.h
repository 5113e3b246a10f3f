/* Operator-edited INI config files, on GLib's GKeyFile, with errors that
 * name the file and line.
 *
 * Every getter marks its key as used; hil_config_finish() then reports any
 * key nobody asked for (a typo, a key of another version) as an error.
 * Required keys have no defaults in code; the _opt getters take an explicit
 * default that the caller documents beside the key in the shipped config.
 *
 * Every error is one line: "FILE:LINE: [group] key: what was expected".
 */
#pragma once

#include <glib.h>

#include "common/hil_math.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hil_config hil_config_t;

#define HIL_CONFIG_ERROR (hil_config_error_quark())
GQuark hil_config_error_quark(void);

/* GError codes in HIL_CONFIG_ERROR. */
typedef enum hil_config_error_code {
    HIL_CONFIG_ERROR_FILE = 1, /* the file cannot be read */
    HIL_CONFIG_ERROR_SYNTAX,   /* not INI, or a group or key given twice */
    HIL_CONFIG_ERROR_MISSING,  /* a required key or its group is absent */
    HIL_CONFIG_ERROR_VALUE,    /* present but malformed, non-finite or out of range */
    HIL_CONFIG_ERROR_UNKNOWN,  /* hil_config_finish(): a key or group nobody read */
} hil_config_error_code_t;

/* Parse path. Returns NULL with *err set on a missing file or a syntax error.
 * The caller must call hil_config_destroy(). */
hil_config_t *hil_config_load(const char *path, GError **err);
void hil_config_destroy(hil_config_t *cfg);
const char *hil_config_path(const hil_config_t *cfg);
int hil_config_has_group(const hil_config_t *cfg, const char *group);

/* Required values: 0 on success, -1 with *err set. */
int hil_config_get_double(hil_config_t *cfg, const char *group, const char *key, double *out, GError **err);
/* A list of exactly n numbers separated by ';' (e.g. a 3-vector). */
int hil_config_get_doubles(hil_config_t *cfg, const char *group, const char *key, double *out, int n, GError **err);
int hil_config_get_int(hil_config_t *cfg, const char *group, const char *key, long *out, GError **err);
int hil_config_get_bool(hil_config_t *cfg, const char *group, const char *key, int *out, GError **err);
/* *out is owned by the config object and lives until hil_config_destroy(). */
int hil_config_get_string(hil_config_t *cfg, const char *group, const char *key, const char **out, GError **err);

/* Range-checked variant: the error names the interval. */
int hil_config_get_double_in(hil_config_t *cfg, const char *group, const char *key, double lo, double hi, double *out,
                             GError **err);

/* Range-checked integer: lo <= *out <= hi. */
int hil_config_get_int_in(hil_config_t *cfg, const char *group, const char *key, long lo, long hi, long *out,
                          GError **err);

/* For checks the getters cannot make (a zero axis, min >= max): sets *err to
 * "FILE:LINE: [group] key: expected <expected>, got '<value as written>'"
 * and returns -1. */
int hil_config_error_value(const hil_config_t *cfg, const char *group, const char *key, const char *expected,
                           GError **err);

/* Optional values: *out = dflt when the key is absent; a present but bad value is an error. */
int hil_config_get_double_opt(hil_config_t *cfg, const char *group, const char *key, double dflt, double *out,
                              GError **err);
int hil_config_get_int_opt(hil_config_t *cfg, const char *group, const char *key, long dflt, long *out, GError **err);

/* After all getters: -1 with *err naming the first key (in file order) that
 * no getter asked for, or the first group none of whose keys were read. */
int hil_config_finish(hil_config_t *cfg, GError **err);

/* A config file's text checked by its loader before a tool writes it (the
 * file writers: hil-chainnoise --apply, hil-identdesign --write,
 * hil-campaign's drawn scenarios): text is written to a scratch file and
 * load(scratch_path, user, err) is called on it. 0 when the loader accepts
 * it; -1 with *err "the result would be refused: " and the loader's
 * message (its line numbers are those of text). */
int hil_config_check_text(const char *text, int (*load)(const char *path, void *user, GError **err), void *user,
                          GError **err);

/* hil_config_finish() for a reader that owns only some of a file's groups
 * (the controller reads [nominal] of a scenario, never [truth]): a group
 * not in known (NULL-terminated) is an error (a typo'd group name), a key
 * of a group in owned that no getter asked for is an error (a typo'd key);
 * the keys of known groups the caller does not own are not checked (their
 * owner does). */
int hil_config_finish_groups(hil_config_t *cfg, const char *const *known, const char *const *owned, GError **err);

/* A 3-vector "x; y; z" (hil_config_get_doubles() with n = 3). */
int hil_config_get_vec3(hil_config_t *cfg, const char *group, const char *key, hil_vec3_t *out, GError **err);
/* A unit quaternion "w; x; y; z": its norm must be 1 to 1e-6 (else a value
 * error); *out is normalised. */
int hil_config_get_unit_quat(hil_config_t *cfg, const char *group, const char *key, hil_quat_t *out, GError **err);

#ifdef __cplusplus
}
#endif
