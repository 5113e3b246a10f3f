/* Calibration error (camera/calerr.h): the config group, the seeded draw,
 * the true pose of the nominal one, the manifest lines and the noise-free
 * pose the estimator computes with the told intrinsics. */
#include "camera/calerr.h"

#include <math.h>
#include <string.h>

#include "common/hil_rand.h"

int camera_calerr_cfg_load(hil_config_t *cfg, camera_calerr_cfg_t *c, GError **err)
{
    const char *g = CAMERA_CALERR_GROUP;
    /* Upper bounds: far beyond a calibration (10 %, 50 px, 0.1 m, 0.5 rad),
     * low enough that the draw stays a camera (camera_intrinsics_check()). */
    return hil_config_get_bool(cfg, g, "enabled", &c->enabled, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_f_rel", 0, 0.1, &c->sigma_f_rel, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_c_px", 0, 50, &c->sigma_c_px, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_k1", 0, 0.1, &c->sigma_k1, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_k2", 0, 0.1, &c->sigma_k2, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_p1", 0, 0.01, &c->sigma_p1, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_p2", 0, 0.01, &c->sigma_p2, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_hand_eye_m", 0, 0.1, &c->sigma_hand_eye_m, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_hand_eye_rad", 0, 0.5, &c->sigma_hand_eye_rad, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_mockup_m", 0, 0.1, &c->sigma_mockup_m, err) ||
                   hil_config_get_double_in(cfg, g, "sigma_mockup_rad", 0, 0.5, &c->sigma_mockup_rad, err)
               ? -1
               : 0;
}

static hil_vec3_t draw_v3(hil_rand_t *r, double sigma)
{
    double x = hil_rand_normal(r), y = hil_rand_normal(r), z = hil_rand_normal(r);
    return hil_v3(sigma * x, sigma * y, sigma * z);
}

int camera_calerr_draw(const camera_calerr_cfg_t *c, const camera_intrinsics_t *K_told, uint64_t seed,
                       camera_calerr_t *out, const char **what)
{
    *out = (camera_calerr_t){.seed = seed, .K_told = *K_told, .K_true = *K_told};
    if (!c || !c->enabled)
        return 0;
    out->enabled = 1;
    hil_rand_t r;
    hil_rand_seed(&r, seed, hil_rand_hash("hil-camera calibration_error"));
    camera_intrinsics_t *K = &out->K_true;
    double n[8];
    for (int i = 0; i < 8; i++)
        n[i] = hil_rand_normal(&r);
    K->fx *= 1.0 + c->sigma_f_rel * n[0];
    K->fy *= 1.0 + c->sigma_f_rel * n[1];
    K->cx += c->sigma_c_px * n[2];
    K->cy += c->sigma_c_px * n[3];
    K->k1 += c->sigma_k1 * n[4];
    K->k2 += c->sigma_k2 * n[5];
    K->p1 += c->sigma_p1 * n[6];
    K->p2 += c->sigma_p2 * n[7];
    out->dp_C = draw_v3(&r, c->sigma_hand_eye_m);
    out->dphi_C = draw_v3(&r, c->sigma_hand_eye_rad);
    out->dp_M = draw_v3(&r, c->sigma_mockup_m);
    out->dphi_M = draw_v3(&r, c->sigma_mockup_rad);
    return camera_intrinsics_check(K, what);
}

static hil_xform_t xform_rv(hil_vec3_t phi, hil_vec3_t p) { return hil_xform(hil_quat_to_mat3(hil_quat_exp(phi)), p); }

hil_xform_t camera_calerr_D_C(const camera_calerr_t *e) { return xform_rv(e->dphi_C, e->dp_C); }
hil_xform_t camera_calerr_D_M(const camera_calerr_t *e) { return xform_rv(e->dphi_M, e->dp_M); }

hil_xform_t camera_calerr_true_T_CM(const camera_calerr_t *e, hil_xform_t T_CM)
{
    if (!e->enabled)
        return T_CM;
    return hil_xform_mul(hil_xform_inverse(camera_calerr_D_C(e)), hil_xform_mul(T_CM, camera_calerr_D_M(e)));
}

/* ---- the manifest ------------------------------------------------------------ */

static void print_list(FILE *out, const char *key, const double *v, int n)
{
    fprintf(out, "manifest: [" CAMERA_CALERR_GROUP "] %s = ", key);
    for (int i = 0; i < n; i++)
        fprintf(out, "%s%.17g", i ? "; " : "", v[i]);
    fputc('\n', out);
}

static void k_list(const camera_intrinsics_t *K, double v[8])
{
    const double k[8] = {K->fx, K->fy, K->cx, K->cy, K->k1, K->k2, K->p1, K->p2};
    memcpy(v, k, sizeof k);
}

void camera_calerr_print_manifest(const camera_calerr_t *e, FILE *out)
{
    fprintf(out, "manifest: [" CAMERA_CALERR_GROUP "] enabled = %s\n", e->enabled ? "true" : "false");
    fprintf(out, "manifest: [" CAMERA_CALERR_GROUP "] seed = %" G_GUINT64_FORMAT "\n", (guint64)e->seed);
    const double wh[2] = {e->K_told.width, e->K_told.height};
    double v[8];
    print_list(out, "image_px", wh, 2);
    k_list(&e->K_told, v);
    print_list(out, "intrinsics_told", v, 8);
    k_list(&e->K_true, v);
    print_list(out, "intrinsics_true", v, 8);
    const hil_vec3_t *m[4] = {&e->dp_C, &e->dphi_C, &e->dp_M, &e->dphi_M};
    const char *keys[4] = {"hand_eye_dp_C_m", "hand_eye_dphi_C_rad", "mockup_dp_M_m", "mockup_dphi_M_rad"};
    for (int i = 0; i < 4; i++) {
        const double x[3] = {m[i]->x, m[i]->y, m[i]->z};
        print_list(out, keys[i], x, 3);
    }
}

static int get_list(GKeyFile *kf, const char *path, const char *key, double *v, int n, GError **err)
{
    gsize len = 0;
    GError *e = NULL;
    double *d = g_key_file_get_double_list(kf, CAMERA_CALERR_GROUP, key, &len, &e);
    int ok = d && (int)len == n;
    for (int i = 0; ok && i < n; i++)
        ok = isfinite(d[i]);
    if (ok)
        memcpy(v, d, sizeof *v * (size_t)n);
    else
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "%s: [" CAMERA_CALERR_GROUP "] %s: expected %d numbers", path, key, n);
    g_clear_error(&e);
    g_free(d);
    return ok ? 0 : -1;
}

static void k_set(camera_intrinsics_t *K, const double wh[2], const double v[8])
{
    *K = (camera_intrinsics_t){(int)wh[0], (int)wh[1], v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]};
}

int camera_calerr_from_manifest(GKeyFile *kf, const char *path, camera_calerr_t *out, GError **err)
{
    if (!g_key_file_has_group(kf, CAMERA_CALERR_GROUP))
        return 0;
    camera_calerr_t e = {0};
    GError *ge = NULL;
    e.enabled = g_key_file_get_boolean(kf, CAMERA_CALERR_GROUP, "enabled", &ge);
    if (!ge)
        e.seed = g_key_file_get_uint64(kf, CAMERA_CALERR_GROUP, "seed", &ge);
    if (ge) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: [" CAMERA_CALERR_GROUP "]: %s", path,
                    ge->message);
        g_error_free(ge);
        return -1;
    }
    double wh[2], told[8], truth[8], m[4][3];
    const char *keys[4] = {"hand_eye_dp_C_m", "hand_eye_dphi_C_rad", "mockup_dp_M_m", "mockup_dphi_M_rad"};
    if (get_list(kf, path, "image_px", wh, 2, err) || get_list(kf, path, "intrinsics_told", told, 8, err) ||
        get_list(kf, path, "intrinsics_true", truth, 8, err))
        return -1;
    for (int i = 0; i < 4; i++)
        if (get_list(kf, path, keys[i], m[i], 3, err))
            return -1;
    k_set(&e.K_told, wh, told);
    k_set(&e.K_true, wh, truth);
    e.dp_C = hil_v3_load(m[0]);
    e.dphi_C = hil_v3_load(m[1]);
    e.dp_M = hil_v3_load(m[2]);
    e.dphi_M = hil_v3_load(m[3]);
    const char *what;
    if (camera_intrinsics_check(&e.K_told, &what) || camera_intrinsics_check(&e.K_true, &what)) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "%s: [" CAMERA_CALERR_GROUP "]: intrinsics: %s",
                    path, what);
        return -1;
    }
    *out = e;
    return 1;
}

/* ---- the noise-free pose --------------------------------------------------- */

int camera_calerr_noise_free_pose(const camera_calerr_t *e, const camera_bundle_t *b, hil_xform_t T_CM, const int *ids,
                                  int n_ids, hil_xform_t *out)
{
    hil_xform_t T_true = camera_calerr_true_T_CM(e, T_CM);
    camera_detection_t det[CAMERA_MAX_TAGS];
    int n = 0;
    for (int t = 0; t < b->n; t++) {
        int used = n_ids == 0;
        for (int i = 0; i < n_ids && !used; i++)
            used = ids[i] == b->tag[t].id;
        if (!used)
            continue;
        camera_detection_t *d = &det[n];
        *d = (camera_detection_t){.id = b->tag[t].id, .margin = 100};
        int ok = 1;
        for (int j = 0; j < 4 && ok; j++)
            ok = camera_project(&e->K_true, hil_xform_apply(T_true, camera_tag_corner_M(&b->tag[t], j)), &d->c[j][0],
                                &d->c[j][1]) == 0;
        n += ok;
    }
    if (!n)
        return CAMERA_NO_DETECTION;
    camera_undistort_detections(&e->K_told, det, n);
    /* no gates: the pose the estimator would compute, whatever it is */
    const camera_pose_cfg_t cfg = {.max_reproj_px = 1e9, .min_ambiguity = 1.0, .prior_max_angle = M_PI};
    camera_pose_t *pose = g_new0(camera_pose_t, 1);
    int st = camera_pose_estimate(&e->K_told, b, &cfg, det, n, &T_true, pose);
    *out = pose->T_CM;
    g_free(pose);
    return st;
}
