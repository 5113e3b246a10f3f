/* libFuzzer target: the config loader (common/hil_config.c) and the
 * loaders built on it (robot, joints, gyro), on arbitrary file contents.
 * The input becomes a memfd, read through /proc/self/fd like any file.
 * Every key found is asked for as each kind of value; then finish()
 * (unknown keys). Errors are expected; crashes, leaks and UB are not. */
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "common/hil_config.h"
#include "common/hil_robot.h"
#include "plant/gyro.h"
#include "plant/joints.h"

static void ask_all(const char *path, const uint8_t *data, size_t size)
{
    GError *err = NULL;
    hil_config_t *cfg = hil_config_load(path, &err);
    g_clear_error(&err);
    if (!cfg)
        return;
    GKeyFile *kf = g_key_file_new();
    if (g_key_file_load_from_data(kf, (const char *)data, size, G_KEY_FILE_NONE, NULL)) {
        gchar **groups = g_key_file_get_groups(kf, NULL);
        int asked = 0; /* bounded: an error names its line, found by a scan */
        for (int g = 0; groups && groups[g]; g++) {
            gchar **keys = g_key_file_get_keys(kf, groups[g], NULL, NULL);
            for (int k = 0; keys && keys[k] && asked < 64; k++, asked++) {
                double d, v3[3];
                long l;
                int b;
                const char *s;
                hil_config_get_double(cfg, groups[g], keys[k], &d, &err);
                g_clear_error(&err);
                hil_config_get_doubles(cfg, groups[g], keys[k], v3, 3, &err);
                g_clear_error(&err);
                hil_config_get_int_in(cfg, groups[g], keys[k], -5, 5, &l, &err);
                g_clear_error(&err);
                hil_config_get_bool(cfg, groups[g], keys[k], &b, &err);
                g_clear_error(&err);
                hil_config_get_string(cfg, groups[g], keys[k], &s, &err);
                g_clear_error(&err);
                hil_config_get_double_in(cfg, groups[g], keys[k], 0.0, 1.0, &d, &err);
                g_clear_error(&err);
            }
            g_strfreev(keys);
        }
        g_strfreev(groups);
    }
    g_key_file_free(kf);
    hil_config_finish(cfg, &err);
    g_clear_error(&err);
    hil_config_destroy(cfg);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int fd = memfd_create("fuzz-config", MFD_CLOEXEC);
    if (fd < 0)
        return 0;
    if (write(fd, data, size) != (ssize_t)size) {
        close(fd);
        return 0;
    }
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    ask_all(path, data, size);

    GError *err = NULL;
    hil_robot_t robot;
    hil_robot_load(path, &robot, &err);
    g_clear_error(&err);
    hil_config_t *cfg = hil_config_load(path, &err);
    g_clear_error(&err);
    if (cfg) {
        joints_config_t jc;
        joints_config_load(cfg, &jc, &err);
        g_clear_error(&err);
        hil_config_destroy(cfg);
    }
    cfg = hil_config_load(path, &err);
    g_clear_error(&err);
    if (cfg) {
        gyro_config_t gc;
        gyro_config_load(cfg, &gc, &err);
        g_clear_error(&err);
        hil_config_destroy(cfg);
    }
    close(fd);
    return 0;
}
