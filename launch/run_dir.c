/* Files of a run directory (launch/run_dir.h). */
#include "launch/run_dir.h"

#include <string.h>

/* The first file under dir (depth <= 2, names sorted) for which pred holds. */
static char *find_file(const char *dir, int depth, gboolean (*pred)(const char *path))
{
    GDir *d = g_dir_open(dir, 0, NULL);
    if (!d)
        return NULL;
    GPtrArray *names = g_ptr_array_new_with_free_func(g_free);
    const char *n;
    while ((n = g_dir_read_name(d)) != NULL)
        g_ptr_array_add(names, g_strdup(n));
    g_dir_close(d);
    g_ptr_array_sort(names, (GCompareFunc)g_strcmp0);
    char *found = NULL;
    for (guint pass = 0; pass < 2 && !found; pass++)
        for (guint i = 0; i < names->len && !found; i++) {
            char *p = g_build_filename(dir, (char *)g_ptr_array_index(names, i), NULL);
            gboolean is_dir = g_file_test(p, G_FILE_TEST_IS_DIR);
            if (pass == 0 && !is_dir && pred(p))
                found = g_strdup(p);
            else if (pass == 1 && is_dir && depth > 0)
                found = find_file(p, depth - 1, pred);
            g_free(p);
        }
    g_ptr_array_free(names, TRUE);
    return found;
}

static gboolean ini_with_group(const char *path, const char *group)
{
    if (!g_str_has_suffix(path, ".ini"))
        return FALSE;
    GKeyFile *kf = g_key_file_new();
    gboolean ok = g_key_file_load_from_file(kf, path, G_KEY_FILE_NONE, NULL) && g_key_file_has_group(kf, group);
    g_key_file_free(kf);
    return ok;
}
static gboolean is_scenario(const char *path)
{
    return ini_with_group(path, "truth") && ini_with_group(path, "target");
}
static gboolean is_frames(const char *path) { return ini_with_group(path, "hand_eye"); }
static gboolean is_bundle(const char *path) { return ini_with_group(path, "bundle"); }
static gboolean is_log(const char *path) { return g_str_has_suffix(path, ".lcmlog"); }
static gboolean is_robot(const char *path) { return ini_with_group(path, "robot") && ini_with_group(path, "link1"); }
static gboolean is_rig(const char *path) { return ini_with_group(path, "robot_a") && ini_with_group(path, "robot_b"); }
static gboolean is_camera(const char *path) { return ini_with_group(path, "camera") && ini_with_group(path, "output"); }

char *run_dir_find_log(const char *dir) { return find_file(dir, 1, is_log); }

char *run_dir_find_scenario(const char *dir)
{
    char *found = NULL;
    /* the launcher's manifest names the scenario; its copy is under config/ */
    char *man = g_build_filename(dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    if (g_key_file_load_from_file(kf, man, G_KEY_FILE_NONE, NULL)) {
        char *rel = g_key_file_get_string(kf, "run", "scenario", NULL);
        char *copy = rel ? g_build_filename(dir, "config", rel, NULL) : NULL;
        if (copy && is_scenario(copy))
            found = g_strdup(copy);
        g_free(copy);
        g_free(rel);
    }
    g_key_file_free(kf);
    g_free(man);
    return found ? found : find_file(dir, 2, is_scenario);
}

char *run_dir_find_frames(const char *dir) { return find_file(dir, 2, is_frames); }

char *run_dir_find_bundle(const char *dir) { return find_file(dir, 2, is_bundle); }

char *run_dir_find_robot(const char *dir) { return find_file(dir, 2, is_robot); }

char *run_dir_find_rig(const char *dir) { return find_file(dir, 2, is_rig); }

char *run_dir_find_camera(const char *dir) { return find_file(dir, 2, is_camera); }
