/* The config writer of hil-calibrate (calib/calib_tool.h:
 * camera_calib_rewrite_ini()): the file's own lines kept, the calibrated
 * values put in place of the old ones. */
#include <string.h>

#include "calib/calib_tool.h"
#include "common/hil_config.h"

char *camera_calib_rewrite_ini(const char *text, const char *group, const char *const *keys, const char *const *values,
                               const char *const *comments, const char *head, int n, GError **err)
{
    if (n > 64) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "at most 64 keys to write, got %d", n);
        return NULL;
    }
    g_auto(GStrv) lines = g_strsplit(text, "\n", -1);
    GString *o = g_string_new(NULL);
    g_autofree gchar *hdr = g_strdup_printf("[%s]", group);
    int in = 0, seen = 0, done[64] = {0};
    for (int i = 0; lines[i]; i++) {
        const char *l = lines[i];
        g_autofree gchar *s = g_strstrip(g_strdup(l));
        if (s[0] == '[') {
            in = strcmp(s, hdr) == 0;
            seen = seen || in;
        }
        if (in && g_str_has_prefix(s, "# hil-calibrate"))
            continue;
        int k = -1;
        if (in && s[0] != '#' && s[0] != '[') {
            const char *eq = strchr(s, '=');
            g_autofree gchar *key = eq ? g_strstrip(g_strndup(s, (gsize)(eq - s))) : NULL;
            for (int j = 0; key && j < n; j++)
                if (strcmp(key, keys[j]) == 0)
                    k = j;
        }
        if (k >= 0) {
            if (comments && comments[k])
                g_string_append_printf(o, "%s\n", comments[k]);
            g_string_append_printf(o, "%s = %s", keys[k], values[k]);
            done[k] = 1;
        } else {
            g_string_append(o, l);
        }
        if (lines[i + 1])
            g_string_append_c(o, '\n');
        if (in && s[0] == '[' && head)
            g_string_append_printf(o, "%s\n", head);
    }
    for (int j = 0; j < n; j++)
        if (!seen || !done[j]) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_MISSING, "no [%s] %s to write into", group,
                        seen ? keys[j] : "group");
            g_string_free(o, TRUE);
            return NULL;
        }
    return g_string_free(o, FALSE);
}
