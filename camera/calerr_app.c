/* hil-camera's calibration error (camera_app_calerr_setup(), camera_app.h):
 * the config group read, the run's draw and its manifest lines. */
#include "camera/camera_app.h"

static int read_calerr(hil_config_t *c, void *out, GError **err) { return camera_calerr_cfg_load(c, out, err); }

/* --told-camera: [camera] alone of a camera config (hil-calibrate's output,
 * or a whole camera.ini: camera_intrinsics_read()). */
int camera_app_calerr_setup(camera_app_t *a, GError **err)
{
    camera_calerr_cfg_t cfg = {0};
    if (a->calerr_path && hil_proc_read_config(a->calerr_path, read_calerr, &cfg, err) != 0)
        return -1;
    const char *what = NULL;
    if (camera_calerr_draw(&cfg, &a->K, (uint64_t)hil_proc_cli(a->proc)->seed, &a->calerr, &what) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "%s: [" CAMERA_CALERR_GROUP "]: the drawn true intrinsics are no camera (%s): sigmas too large",
                    a->calerr_path, what);
        return -1;
    }
    if (a->told_path) {
        camera_intrinsics_t told;
        if (camera_intrinsics_read(a->told_path, &told, err) != 0)
            return -1;
        if (told.width != a->K.width || told.height != a->K.height) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                        "%s: [camera] width, height: expected the camera's %d x %d, got %d x %d", a->told_path,
                        a->K.width, a->K.height, told.width, told.height);
            return -1;
        }
        a->calerr.K_told = a->K = told;
    }
    if (a->calerr_path || a->told_path) {
        camera_calerr_print_manifest(&a->calerr, stdout);
        fflush(stdout);
    }
    return 0;
}
