/* INI config files on GKeyFile, with one-line errors that name file and line.
 *
 * GKeyFile parses and holds the values but reports no line numbers, so the
 * file text is also scanned here once: that scan finds the line of every
 * group header and key, and rejects what GKeyFile would silently accept or
 * report without a line (stray text, a key before any group, a key or a
 * group given twice).
 */
#include "common/hil_config.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

G_DEFINE_QUARK(hil - config - error - quark, hil_config_error)

struct hil_config {
    char *path;
    GKeyFile *kf;
    GHashTable *lines;   /* "group" or "group\x1fkey" -> line number (GINT_TO_POINTER) */
    GHashTable *used;    /* "group\x1fkey" of every key a getter asked for */
    GHashTable *touched; /* "group" of every group a getter asked about */
    GPtrArray *strings;  /* values handed out by hil_config_get_string() */
};

/* Keys of the line and usage tables. */
static char *entry_id(const char *group, const char *key)
{
    return key ? g_strconcat(group, "\x1f", key, NULL) : g_strdup(group);
}

static int entry_line(const hil_config_t *cfg, const char *group, const char *key)
{
    char *id = entry_id(group, key);
    int line = GPOINTER_TO_INT(g_hash_table_lookup(cfg->lines, id));
    g_free(id);
    return line;
}

/* Line of `key =` in [group]; else of the [group] header; 0 if the group is absent. */
static int key_line(const hil_config_t *cfg, const char *group, const char *key)
{
    int line = entry_line(cfg, group, key);
    return line ? line : entry_line(cfg, group, NULL);
}

static void mark_used(hil_config_t *cfg, const char *group, const char *key)
{
    g_hash_table_add(cfg->touched, g_strdup(group));
    g_hash_table_add(cfg->used, entry_id(group, key));
}

/* "FILE:LINE: [group] key: <message>" */
static int fail(const hil_config_t *cfg, const char *group, const char *key, int code, GError **err, const char *fmt,
                ...) G_GNUC_PRINTF(6, 7);
static int fail(const hil_config_t *cfg, const char *group, const char *key, int code, GError **err, const char *fmt,
                ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *msg = g_strdup_vprintf(fmt, ap);
    va_end(ap);
    if (key)
        g_set_error(err, HIL_CONFIG_ERROR, code, "%s:%d: [%.80s] %.80s: %s", cfg->path, key_line(cfg, group, key),
                    group, key, msg);
    else
        g_set_error(err, HIL_CONFIG_ERROR, code, "%s:%d: [%.80s]: %s", cfg->path, entry_line(cfg, group, NULL), group,
                    msg);
    g_free(msg);
    return -1;
}

/* ---- loading ----------------------------------------------------------------- */

static gboolean is_blank_or_comment(const char *s) { return *s == '\0' || *s == '#'; }

/* Group and key names: GKeyFile refuses brackets and control characters
 * (and reads "key[locale]" as a translation, which no config here uses). */
static gboolean valid_name(const char *s, const char *end)
{
    for (; s < end; s++)
        if (*s == '[' || *s == ']' || g_ascii_iscntrl(*s))
            return FALSE;
    return TRUE;
}

/* The scan described at the top. Returns FALSE with *err set on the first bad line. */
static gboolean scan_lines(hil_config_t *cfg, const char *text, GError **err)
{
    char **lines = g_strsplit(text, "\n", -1);
    char *group = NULL;
    gboolean ok = TRUE;
    for (int i = 0; ok && lines[i]; i++) {
        int lineno = i + 1;
        char *s = g_strstrip(lines[i]); /* also drops a '\r' of CRLF files */
        if (is_blank_or_comment(s))
            continue;
        char *id = NULL;
        if (*s == '[') {
            char *end = strrchr(s, ']');
            if (!end || end[1] != '\0' || end == s + 1 || !valid_name(s + 1, end)) {
                g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_SYNTAX,
                            "%s:%d: syntax error: expected a group header '[name]', got '%.80s'", cfg->path, lineno, s);
                ok = FALSE;
                break;
            }
            g_free(group);
            group = g_strndup(s + 1, (gsize)(end - s - 1));
            id = entry_id(group, NULL);
        } else {
            char *eq = strchr(s, '=');
            if (!eq || eq == s) {
                g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_SYNTAX,
                            "%s:%d: syntax error: expected '[group]', 'key = value' or a '#' comment, got '%.80s'",
                            cfg->path, lineno, s);
                ok = FALSE;
                break;
            }
            char *key = g_strstrip(g_strndup(s, (gsize)(eq - s)));
            if (!group) {
                g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_SYNTAX,
                            "%s:%d: syntax error: key '%.80s' before the first [group]", cfg->path, lineno, key);
                g_free(key);
                ok = FALSE;
                break;
            }
            if (!valid_name(key, key + strlen(key))) {
                g_set_error(
                    err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_SYNTAX,
                    "%s:%d: syntax error: expected a key name without '[', ']' or control characters, got '%.80s'",
                    cfg->path, lineno, key);
                g_free(key);
                ok = FALSE;
                break;
            }
            id = entry_id(group, key);
            g_free(key);
        }
        int first = GPOINTER_TO_INT(g_hash_table_lookup(cfg->lines, id));
        if (first) {
            /* id is "group" or "group\x1fkey": print it as the reader wrote it */
            char *sep = strchr(id, '\x1f');
            if (sep)
                *sep = '\0';
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_SYNTAX,
                        "%s:%d: [%.80s]%s%.80s: given twice (first at line %d)", cfg->path, lineno, id, sep ? " " : "",
                        sep ? sep + 1 : "", first);
            g_free(id);
            ok = FALSE;
            break;
        }
        g_hash_table_insert(cfg->lines, id, GINT_TO_POINTER(lineno));
    }
    g_free(group);
    g_strfreev(lines);
    return ok;
}

static gboolean read_file(const char *path, char **text, GError **err)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        int e = errno;
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_FILE, "%s:0: cannot open: %s", path, g_strerror(e));
        return FALSE;
    }
    GString *s = g_string_new(NULL);
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0)
        g_string_append_len(s, buf, (gssize)n);
    int bad = ferror(f);
    int e = errno;
    fclose(f);
    if (bad) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_FILE, "%s:0: cannot read: %s", path, g_strerror(e));
        g_string_free(s, TRUE);
        return FALSE;
    }
    if (memchr(s->str, '\0', s->len)) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_SYNTAX, "%s:0: syntax error: not a text file (NUL byte)",
                    path);
        g_string_free(s, TRUE);
        return FALSE;
    }
    *text = g_string_free(s, FALSE);
    return TRUE;
}

hil_config_t *hil_config_load(const char *path, GError **err)
{
    g_return_val_if_fail(path != NULL, NULL);
    char *text = NULL;
    if (!read_file(path, &text, err))
        return NULL;

    hil_config_t *cfg = g_new0(hil_config_t, 1);
    cfg->path = g_strdup(path);
    cfg->kf = g_key_file_new();
    cfg->lines = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    cfg->used = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    cfg->touched = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    cfg->strings = g_ptr_array_new_with_free_func(g_free);

    GError *kerr = NULL;
    if (!scan_lines(cfg, text, err)) {
        hil_config_destroy(cfg);
        cfg = NULL;
    } else if (!g_key_file_load_from_data(cfg->kf, text, (gsize)-1, G_KEY_FILE_NONE, &kerr)) {
        /* What the scan let through (e.g. invalid UTF-8): GKeyFile's own words. */
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_SYNTAX, "%s:0: syntax error: %s", path, kerr->message);
        g_error_free(kerr);
        hil_config_destroy(cfg);
        cfg = NULL;
    }
    g_free(text);
    return cfg;
}

void hil_config_destroy(hil_config_t *cfg)
{
    if (!cfg)
        return;
    g_key_file_free(cfg->kf);
    g_hash_table_destroy(cfg->lines);
    g_hash_table_destroy(cfg->used);
    g_hash_table_destroy(cfg->touched);
    g_ptr_array_free(cfg->strings, TRUE);
    g_free(cfg->path);
    g_free(cfg);
}

const char *hil_config_path(const hil_config_t *cfg) { return cfg->path; }

int hil_config_has_group(const hil_config_t *cfg, const char *group) { return g_key_file_has_group(cfg->kf, group); }

/* ---- value parsing ------------------------------------------------------------- */

/* The raw text of a key (newly allocated, stripped), marking it used; NULL if
 * absent. With required set, an absent key or group is an error. */
static char *raw_value(hil_config_t *cfg, const char *group, const char *key, const char *expected, gboolean required,
                       GError **err)
{
    mark_used(cfg, group, key);
    char *v = g_key_file_get_value(cfg->kf, group, key, NULL);
    if (v)
        return g_strstrip(v);
    if (!required)
        return NULL;
    if (!g_key_file_has_group(cfg->kf, group))
        fail(cfg, group, key, HIL_CONFIG_ERROR_MISSING, err, "expected %s, but the group [%s] is missing", expected,
             group);
    else
        fail(cfg, group, key, HIL_CONFIG_ERROR_MISSING, err, "expected %s, but the key is missing", expected);
    return NULL;
}

typedef enum { NUM_OK, NUM_BAD, NUM_NONFINITE } num_status_t;

/* A whole (stripped) string as a decimal number: no trailing junk, no hex. */
static num_status_t parse_double(const char *s, double *out)
{
    if (*s == '\0')
        return NUM_BAD;
    char *end = NULL;
    errno = 0;
    double v = g_ascii_strtod(s, &end);
    if (end == s)
        return NUM_BAD;
    while (g_ascii_isspace(*end))
        end++;
    if (*end != '\0')
        return NUM_BAD;
    if (!isfinite(v))
        return NUM_NONFINITE;
    for (const char *p = s; p < end; p++)
        if (!(g_ascii_isdigit(*p) || strchr("+-.eE \t", *p)))
            return NUM_BAD;
    *out = v;
    return NUM_OK;
}

static int get_double(hil_config_t *cfg, const char *group, const char *key, gboolean required, double dflt,
                      double *out, GError **err)
{
    char *v = raw_value(cfg, group, key, "a number", required, err);
    if (!v) {
        if (required)
            return -1;
        *out = dflt;
        return 0;
    }
    double d = 0.0;
    num_status_t st = parse_double(v, &d);
    int rc = 0;
    if (st == NUM_NONFINITE)
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected a finite number, got '%.80s'", v);
    else if (st == NUM_BAD)
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected a number, got '%.80s'", v);
    else
        *out = d;
    g_free(v);
    return rc;
}

int hil_config_get_double(hil_config_t *cfg, const char *group, const char *key, double *out, GError **err)
{
    return get_double(cfg, group, key, TRUE, 0.0, out, err);
}

int hil_config_get_double_opt(hil_config_t *cfg, const char *group, const char *key, double dflt, double *out,
                              GError **err)
{
    return get_double(cfg, group, key, FALSE, dflt, out, err);
}

int hil_config_get_double_in(hil_config_t *cfg, const char *group, const char *key, double lo, double hi, double *out,
                             GError **err)
{
    double d;
    if (hil_config_get_double(cfg, group, key, &d, err) < 0)
        return -1;
    if (!(d >= lo && d <= hi)) {
        char *v = g_key_file_get_value(cfg->kf, group, key, NULL);
        fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected a number in [%.17g, %.17g], got '%.80s'", lo, hi,
             g_strstrip(v));
        g_free(v);
        return -1;
    }
    *out = d;
    return 0;
}

int hil_config_get_doubles(hil_config_t *cfg, const char *group, const char *key, double *out, int n, GError **err)
{
    g_return_val_if_fail(n > 0, -1);
    char *expected = g_strdup_printf("%d numbers separated by ';'", n);
    char *v = raw_value(cfg, group, key, expected, TRUE, err);
    if (!v) {
        g_free(expected);
        return -1;
    }
    char **items = g_strsplit(v, ";", -1);
    int count = (int)g_strv_length(items);
    /* GKeyFile's own lists may end in ';': allow one empty last item. */
    if (count > 1 && *g_strstrip(items[count - 1]) == '\0')
        count--;
    int rc = 0;
    double *tmp = g_new(double, n); /* *out stays untouched on error */
    if (count != n) {
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected %s (found %d), got '%.80s'", expected, count,
                  v);
    } else {
        for (int i = 0; rc == 0 && i < n; i++) {
            num_status_t st = parse_double(g_strstrip(items[i]), &tmp[i]);
            if (st != NUM_OK)
                rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err,
                          "expected %s (item %d is not a %snumber), got '%.80s'", expected, i + 1,
                          st == NUM_NONFINITE ? "finite " : "", v);
        }
    }
    if (rc == 0)
        memcpy(out, tmp, sizeof(double) * (size_t)n);
    g_free(tmp);
    g_strfreev(items);
    g_free(v);
    g_free(expected);
    return rc;
}

static int get_int(hil_config_t *cfg, const char *group, const char *key, gboolean required, long dflt, long *out,
                   GError **err)
{
    char *v = raw_value(cfg, group, key, "an integer", required, err);
    if (!v) {
        if (required)
            return -1;
        *out = dflt;
        return 0;
    }
    char *end = NULL;
    errno = 0;
    gint64 i = g_ascii_strtoll(v, &end, 10);
    int rc = 0;
    if (*v == '\0' || end == v || *end != '\0')
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected an integer, got '%.80s'", v);
    else if (errno == ERANGE || i < LONG_MIN || i > LONG_MAX)
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected an integer in [%ld, %ld], got '%.80s'",
                  LONG_MIN, LONG_MAX, v);
    else
        *out = (long)i;
    g_free(v);
    return rc;
}

int hil_config_get_int(hil_config_t *cfg, const char *group, const char *key, long *out, GError **err)
{
    return get_int(cfg, group, key, TRUE, 0, out, err);
}

int hil_config_get_int_opt(hil_config_t *cfg, const char *group, const char *key, long dflt, long *out, GError **err)
{
    return get_int(cfg, group, key, FALSE, dflt, out, err);
}

int hil_config_get_int_in(hil_config_t *cfg, const char *group, const char *key, long lo, long hi, long *out,
                          GError **err)
{
    long i;
    if (hil_config_get_int(cfg, group, key, &i, err) < 0)
        return -1;
    if (i < lo || i > hi) {
        char *v = g_key_file_get_value(cfg->kf, group, key, NULL);
        fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected an integer in [%ld, %ld], got '%.80s'", lo, hi,
             g_strstrip(v));
        g_free(v);
        return -1;
    }
    *out = i;
    return 0;
}

int hil_config_get_bool(hil_config_t *cfg, const char *group, const char *key, int *out, GError **err)
{
    char *v = raw_value(cfg, group, key, "true or false", TRUE, err);
    if (!v)
        return -1;
    int rc = 0;
    if (strcmp(v, "true") == 0 || strcmp(v, "1") == 0)
        *out = 1;
    else if (strcmp(v, "false") == 0 || strcmp(v, "0") == 0)
        *out = 0;
    else
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected true or false, got '%.80s'", v);
    g_free(v);
    return rc;
}

int hil_config_get_string(hil_config_t *cfg, const char *group, const char *key, const char **out, GError **err)
{
    char *v = raw_value(cfg, group, key, "a string", TRUE, err);
    if (!v)
        return -1;
    int rc = 0;
    GError *kerr = NULL;
    /* GKeyFile returns a string even with a bad escape, and says so in kerr. */
    char *s = g_key_file_get_string(cfg->kf, group, key, &kerr); /* unescaped */
    if (kerr || !s)
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err,
                  "expected a UTF-8 string with valid escapes, got '%.80s'", v);
    else if (*g_strstrip(s) == '\0')
        rc = fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected a non-empty string, got '%.80s'", v);
    if (rc == 0) {
        g_ptr_array_add(cfg->strings, s);
        *out = s;
    } else {
        g_free(s);
    }
    g_clear_error(&kerr);
    g_free(v);
    return rc;
}

int hil_config_error_value(const hil_config_t *cfg, const char *group, const char *key, const char *expected,
                           GError **err)
{
    char *v = g_key_file_get_value(cfg->kf, group, key, NULL);
    if (v)
        fail(cfg, group, key, HIL_CONFIG_ERROR_VALUE, err, "expected %s, got '%.80s'", expected, g_strstrip(v));
    else
        fail(cfg, group, key, HIL_CONFIG_ERROR_MISSING, err, "expected %s, but the key is missing", expected);
    g_free(v);
    return -1;
}

int hil_config_finish(hil_config_t *cfg, GError **err)
{
    int rc = 0;
    char **groups = g_key_file_get_groups(cfg->kf, NULL);
    for (int g = 0; rc == 0 && groups[g]; g++) {
        if (!g_hash_table_contains(cfg->touched, groups[g])) {
            rc = fail(cfg, groups[g], NULL, HIL_CONFIG_ERROR_UNKNOWN, err, "unknown group (nothing reads it)");
            break;
        }
        char **keys = g_key_file_get_keys(cfg->kf, groups[g], NULL, NULL);
        for (int k = 0; keys && keys[k]; k++) {
            char *id = entry_id(groups[g], keys[k]);
            gboolean used = g_hash_table_contains(cfg->used, id);
            g_free(id);
            if (!used) {
                rc = fail(cfg, groups[g], keys[k], HIL_CONFIG_ERROR_UNKNOWN, err, "unknown key (nothing reads it)");
                break;
            }
        }
        g_strfreev(keys);
    }
    g_strfreev(groups);
    return rc;
}

static int in_list(const char *const *list, const char *s)
{
    for (; list && *list; list++)
        if (strcmp(*list, s) == 0)
            return 1;
    return 0;
}

int hil_config_finish_groups(hil_config_t *cfg, const char *const *known, const char *const *owned, GError **err)
{
    int rc = 0;
    char **groups = g_key_file_get_groups(cfg->kf, NULL);
    for (int g = 0; rc == 0 && groups[g]; g++) {
        if (!in_list(known, groups[g])) {
            rc = fail(cfg, groups[g], NULL, HIL_CONFIG_ERROR_UNKNOWN, err, "unknown group (nothing reads it)");
            break;
        }
        if (!in_list(owned, groups[g]))
            continue;
        char **keys = g_key_file_get_keys(cfg->kf, groups[g], NULL, NULL);
        for (int k = 0; keys && keys[k]; k++) {
            char *id = entry_id(groups[g], keys[k]);
            gboolean used = g_hash_table_contains(cfg->used, id);
            g_free(id);
            if (!used) {
                rc = fail(cfg, groups[g], keys[k], HIL_CONFIG_ERROR_UNKNOWN, err, "unknown key (nothing reads it)");
                break;
            }
        }
        g_strfreev(keys);
    }
    g_strfreev(groups);
    return rc;
}

int hil_config_get_vec3(hil_config_t *cfg, const char *group, const char *key, hil_vec3_t *out, GError **err)
{
    double d[3];
    if (hil_config_get_doubles(cfg, group, key, d, 3, err) != 0)
        return -1;
    *out = hil_v3_load(d);
    return 0;
}

int hil_config_get_unit_quat(hil_config_t *cfg, const char *group, const char *key, hil_quat_t *out, GError **err)
{
    double d[4];
    if (hil_config_get_doubles(cfg, group, key, d, 4, err) != 0)
        return -1;
    hil_quat_t u = hil_quat_load(d);
    if (!(fabs(hil_quat_norm(u) - 1.0) < 1e-6))
        return hil_config_error_value(cfg, group, key, "a unit quaternion w;x;y;z (norm 1 to 1e-6)", err);
    *out = hil_quat_normalize(u);
    return 0;
}

int hil_config_check_text(const char *text, int (*load)(const char *path, void *user, GError **err), void *user,
                          GError **err)
{
    char *path = NULL;
    int fd = g_file_open_tmp("hil-config-XXXXXX.ini", &path, err);
    if (fd < 0)
        return -1;
    close(fd);
    int rc = -1;
    GError *e = NULL;
    if (!g_file_set_contents(path, text, -1, &e) || load(path, user, &e) != 0) {
        /* the scratch file's name means nothing to the user: "result" */
        const char *m = e ? e->message : "?";
        size_t n = strlen(path);
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "the result would be refused: %s%s",
                    strncmp(m, path, n) == 0 ? "result" : "", strncmp(m, path, n) == 0 ? m + n : m);
        g_clear_error(&e);
    } else {
        rc = 0;
    }
    g_unlink(path);
    g_free(path);
    return rc;
}
