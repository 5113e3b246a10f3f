/* hil-calibrate's images of the target (camera/calib_images.h). */
#include "camera/calib_images.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void camera_calib_shots_free(GPtrArray *shots)
{
    for (guint i = 0; shots && i < shots->len; i++) {
        shot_t *s = g_ptr_array_index(shots, i);
        g_free(s->name);
        g_free(s->img);
        g_free(s);
    }
    if (shots)
        g_ptr_array_free(shots, TRUE);
}

static int has_image_ext(const char *name)
{
    g_autofree gchar *l = g_ascii_strdown(name, -1);
    return g_str_has_suffix(l, ".png") || g_str_has_suffix(l, ".jpg") || g_str_has_suffix(l, ".jpeg");
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* Read one image, which must be K's size. */
static shot_t *read_shot(const char *path, const char *name, const camera_intrinsics_t *K, GError **err)
{
    shot_t *s = g_new0(shot_t, 1);
    int w = 0, h = 0;
    if (camera_image_read(path, &s->img, &w, &h) != 0 || w != K->width || h != K->height) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED,
                    s->img ? "%s: the image is %dx%d, the camera's [camera] %dx%d" : "%s: cannot read the image", path,
                    w, h, K->width, K->height);
        g_free(s->img);
        g_free(s);
        return NULL;
    }
    s->name = g_strdup(name);
    return s;
}

/* Every PNG/JPEG of dir, by name. */
GPtrArray *camera_calib_read_dir(const char *dir, const camera_intrinsics_t *K, GError **err)
{
    GDir *d = g_dir_open(dir, 0, err);
    if (!d)
        return NULL;
    GPtrArray *names = g_ptr_array_new_with_free_func(g_free);
    const char *e;
    while ((e = g_dir_read_name(d)))
        if (has_image_ext(e))
            g_ptr_array_add(names, g_strdup(e));
    g_dir_close(d);
    if (names->len > 1)
        qsort(names->pdata, names->len, sizeof(char *), cmp_str);
    GPtrArray *shots = g_ptr_array_new();
    for (guint i = 0; i < names->len; i++) {
        g_autofree gchar *path = g_build_filename(dir, (char *)names->pdata[i], NULL);
        shot_t *s = read_shot(path, names->pdata[i], K, err);
        if (!s) {
            camera_calib_shots_free(shots);
            shots = NULL;
            break;
        }
        g_ptr_array_add(shots, s);
    }
    if (shots && shots->len == 0) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_NOENT, "%s: no PNG or JPEG image in this directory", dir);
        camera_calib_shots_free(shots);
        shots = NULL;
    }
    g_ptr_array_free(names, TRUE);
    return shots;
}

/* The flange poses file: "IMAGE px py pz qw qx qy qz" a line (robot A's
 * flange in its base, m; the image relative to the file's directory), '#'
 * comments and blank lines skipped. The images are read. */
GPtrArray *camera_calib_read_poses(const char *path, const camera_intrinsics_t *K, GError **err)
{
    g_autofree gchar *text = NULL;
    if (!g_file_get_contents(path, &text, NULL, err))
        return NULL;
    g_autofree gchar *dir = g_path_get_dirname(path);
    g_auto(GStrv) lines = g_strsplit(text, "\n", -1);
    GPtrArray *shots = g_ptr_array_new();
    for (int ln = 0; lines[ln]; ln++) {
        g_strstrip(lines[ln]);
        if (!lines[ln][0] || lines[ln][0] == '#')
            continue;
        g_auto(GStrv) f = g_regex_split_simple("\\s+", lines[ln], 0, 0);
        double v[7];
        int ok = g_strv_length(f) == 8;
        for (int k = 0; ok && k < 7; k++) {
            char *end;
            v[k] = g_ascii_strtod(f[k + 1], &end);
            ok = *end == '\0' && end != f[k + 1] && isfinite(v[k]);
        }
        double qn = ok ? sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]) : 0;
        if (!ok || fabs(qn - 1) > 1e-6) {
            g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL,
                        "%s:%d: expected IMAGE px py pz qw qx qy qz (the flange in robot A's base: m, a unit "
                        "quaternion), got '%s'",
                        path, ln + 1, lines[ln]);
            camera_calib_shots_free(shots);
            return NULL;
        }
        g_autofree gchar *img = g_path_is_absolute(f[0]) ? g_strdup(f[0]) : g_build_filename(dir, f[0], NULL);
        shot_t *s = read_shot(img, f[0], K, err);
        if (!s) {
            g_prefix_error(err, "%s:%d: ", path, ln + 1);
            camera_calib_shots_free(shots);
            return NULL;
        }
        s->T_bF =
            hil_xform(hil_quat_to_mat3(hil_quat(v[3] / qn, v[4] / qn, v[5] / qn, v[6] / qn)), hil_v3(v[0], v[1], v[2]));
        g_ptr_array_add(shots, s);
    }
    if (shots->len == 0) {
        g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL, "%s: no pose line", path);
        camera_calib_shots_free(shots);
        return NULL;
    }
    return shots;
}

/* The target rendered by the camera truth at T_CM[0..n), with its sensor's
 * noise (seeded). */
GPtrArray *camera_calib_render(const camera_intrinsics_t *K, const camera_sensor_t *sensor, const camera_scene_t *scene,
                               const camera_bundle_t *target, const hil_xform_t *T_CM, int n, long seed, GError **err)
{
    camera_sim_t *sim = camera_sim_create(K, target, scene, err);
    if (!sim)
        return NULL;
    hil_rand_t rng;
    hil_rand_seed(&rng, (uint64_t)seed, hil_rand_hash("hil-calibrate noise"));
    GPtrArray *shots = g_ptr_array_new();
    const int np = K->width * K->height;
    for (int i = 0; i < n; i++) {
        shot_t *s = g_new0(shot_t, 1);
        s->name = g_strdup_printf("view_%03d.png", i);
        s->img = g_malloc((size_t)np);
        g_ptr_array_add(shots, s);
        if (camera_sim_image(sim, T_CM[i], s->img) != 0) {
            g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED, "rendering view %d failed", i);
            camera_calib_shots_free(shots);
            shots = NULL;
            break;
        }
        camera_noise_apply(sensor, s->img, np, &rng);
    }
    camera_sim_destroy(sim);
    return shots;
}

int camera_calib_save(const char *dir, GPtrArray *shots, const camera_intrinsics_t *K, int poses, GError **err)
{
    if (g_mkdir_with_parents(dir, 0755) != 0) {
        g_set_error(err, G_FILE_ERROR, g_file_error_from_errno(errno), "--save-images %s: %s", dir, strerror(errno));
        return -1;
    }
    GString *txt = g_string_new("# hil-calibrate hand-eye: robot A's flange F in its base for each image:\n"
                                "# IMAGE px py pz (m) qw qx qy qz\n");
    int rc = 0;
    for (guint i = 0; i < shots->len && !rc; i++) {
        shot_t *s = g_ptr_array_index(shots, i);
        g_autofree gchar *path = g_build_filename(dir, s->name, NULL);
        if (camera_image_write(path, s->img, K->width, K->height) != 0) {
            g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_FAILED, "cannot write %s", path);
            rc = -1;
        }
        hil_quat_t q = hil_mat3_to_quat(s->T_bF.R);
        g_string_append_printf(txt, "%s %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", s->name, s->T_bF.p.x, s->T_bF.p.y,
                               s->T_bF.p.z, q.w, q.x, q.y, q.z);
    }
    g_autofree gchar *pp = g_build_filename(dir, "flange_poses.txt", NULL);
    if (!rc && poses && !g_file_set_contents(pp, txt->str, -1, err))
        rc = -1;
    g_string_free(txt, TRUE);
    return rc;
}

/* AprilTag on every image, once (the refinement is redone per pass). */
void camera_calib_detect_all(GPtrArray *shots, const camera_detector_cfg_t *dc, int width, int height)
{
    camera_detector_t *d = camera_detector_create(dc);
    for (guint i = 0; i < shots->len; i++) {
        shot_t *s = g_ptr_array_index(shots, i);
        s->n_raw = camera_detect(d, s->img, width, height, width, s->raw, CAMERA_MAX_DETECTIONS, NULL);
    }
    camera_detector_destroy(d);
}
