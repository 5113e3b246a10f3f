/* hil-calibrate's work (calib/calib_tool.h). */
#include "calib/calib_tool.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "camera/calib_images.h"
#include "camera/camera_app.h"
#include "common/hil_config.h"
#include "common/hil_frames.h"
#include "common/hil_proc.h"
#include "rig/rig.h"

/* An image needs this many tags of the target to be used (16 corners: a
 * view's six pose parameters and a margin over them). */
#define MIN_TAGS 4
/* Passes of corner refinement and calibration: the refinement straightens
 * the tag edges with the distortion it is given, the nominal one first,
 * then the calibrated one (on one truth the second pass moved fx by 0.02 px,
 * the third by less than 0.01 px: docs/CAMERA.md). */
#define PASSES 3

G_DEFINE_QUARK(camera - calib - error - quark, camera_calib_error)

static const char *const kParam[CAMERA_CALIB_NPARAM] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"};

/* A hil-camera config, read as hil-camera reads it. */
typedef struct cam {
    camera_app_t app; /* K, sensor, scene, det_cfg, pose_cfg, [output] */
} cam_t;

static int read_camera(hil_config_t *c, void *out, GError **err)
{
    camera_app_t *a = out;
    return camera_config_load(c, &a->K, &a->sensor, &a->scene, &a->det_cfg, &a->pose_cfg, err) ||
                   camera_app_output_load(c, a, err) || camera_source_cfg_load(c, &a->source, err)
               ? -1
               : 0;
}

static int load_camera(const char *path, cam_t *c, GError **err)
{
    return hil_proc_read_config(path, read_camera, &c->app, err);
}

/* hil_config_check_text()'s loader for a written camera file. */
static int check_camera_file(const char *path, void *user, GError **err)
{
    (void)user;
    cam_t *c = g_new0(cam_t, 1);
    int rc = load_camera(path, c, err);
    g_free(c);
    return rc;
}

static int check_frames_file(const char *path, void *user, GError **err)
{
    (void)user;
    hil_frames_t f;
    return hil_frames_load(path, &f, err);
}

static int read_bundle(hil_config_t *c, void *out, GError **err) { return camera_bundle_load(c, out, err); }

/* E on robot A's flange ([tool_a] T_FE) from the rig config, through the
 * rig's own loader (rig_config_load(): the whole file checked as hil-rig
 * checks it, with the shipped robots and the paper scenario for the
 * placement it also validates). */
static int load_tool(const char *path, const char *frames, hil_xform_t *T_FE, GError **err)
{
    rig_config_t rc;
    if (rig_config_load(path, "config/rig/kr16.ini", frames, "config/scenario/paper.ini", &rc, err) != 0)
        return -1;
    *T_FE = rc.T_FE;
    return 0;
}

static camera_detector_cfg_t detector_cfg(const cam_t *c, double decimate)
{
    camera_detector_cfg_t dc = c->app.det_cfg;
    if (decimate > 0)
        dc.quad_decimate = decimate;
    dc.refine_corners = 1;
    dc.roi = 0;
    return dc;
}

/* Write text to path, after the file's own loader accepted it. */
static int write_checked(const char *path, const char *text, int (*check)(const char *, void *, GError **),
                         GError **err)
{
    if (hil_config_check_text(text, check, NULL, err) != 0)
        return -1;
    if (!g_file_set_contents(path, text, -1, err)) {
        g_prefix_error(err, "--out: ");
        return -1;
    }
    return 0;
}

/* ---- intrinsics ------------------------------------------------------------------- */

static const char *param_unit(int k) { return k < 4 ? " px" : ""; }

static int write_intrinsics(const camera_calib_opts_t *o, const camera_calib_result_t *r, const char *source,
                            GError **err)
{
    g_autofree gchar *text = NULL;
    if (!g_file_get_contents(o->camera, &text, NULL, err))
        return -1;
    char vals[CAMERA_CALIB_NPARAM][32], coms[CAMERA_CALIB_NPARAM][96];
    const char *v[CAMERA_CALIB_NPARAM], *c[CAMERA_CALIB_NPARAM];
    for (int k = 0; k < CAMERA_CALIB_NPARAM; k++) {
        g_ascii_formatd(vals[k], sizeof vals[k], k < 4 ? "%.9f" : "%.12g", r->param[k]);
        snprintf(coms[k], sizeof coms[k], "# hil-calibrate: 1 sigma %.3g%s", r->sigma[k], param_unit(k));
        v[k] = vals[k];
        c[k] = coms[k];
    }
    g_autofree gchar *head =
        g_strdup_printf("# hil-calibrate intrinsics: %d images (%s), %d corners, reprojection RMS %.4f px;\n"
                        "# hil-calibrate: fx..p2 below are cv::calibrateCamera's (k3 = 0), with its 1 sigma",
                        r->n_views, source, r->n_points, r->rms_px);
    g_autofree gchar *res = camera_calib_rewrite_ini(text, "camera", kParam, v, c, head, CAMERA_CALIB_NPARAM, err);
    return res ? write_checked(o->out, res, check_camera_file, err) : -1;
}

static int run_intrinsics(const camera_calib_opts_t *o, FILE *out, camera_calib_outcome_t *res, GError **err)
{
    cam_t *nom = g_new0(cam_t, 1), *truth = NULL;
    camera_bundle_t target;
    GPtrArray *shots = NULL;
    camera_calib_view_t *views = NULL;
    hil_xform_t *T = NULL;
    g_autofree gchar *source = NULL;
    int rc = -1;
    if (load_camera(o->camera, nom, err) || hil_proc_read_config(o->target, read_bundle, &target, err))
        goto done;
    if (o->images) {
        shots = camera_calib_read_dir(o->images, &nom->app.K, err);
        source = g_strdup_printf("from %s", o->images);
    } else {
        truth = g_new0(cam_t, 1);
        if (load_camera(o->truth ? o->truth : o->camera, truth, err))
            goto done;
        if (truth->app.K.width != nom->app.K.width || truth->app.K.height != nom->app.K.height) {
            g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL, "--truth %s: [camera] is %dx%d, --camera's %dx%d",
                        o->truth, truth->app.K.width, truth->app.K.height, nom->app.K.width, nom->app.K.height);
            goto done;
        }
        hil_rand_t rng;
        hil_rand_seed(&rng, (uint64_t)o->seed, hil_rand_hash("hil-calibrate views"));
        T = g_new0(hil_xform_t, o->views);
        if (camera_calib_draw_views(&truth->app.K, &target, &camera_calib_view_cfg_default, &rng, T, o->views) != 0) {
            g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL,
                        "%s: no view of this target holds %d whole tags at 0.30-0.55 m (a target too large or small "
                        "for the camera)",
                        o->target, camera_calib_view_cfg_default.min_tags);
            goto done;
        }
        shots = camera_calib_render(&truth->app.K, &truth->app.sensor, &truth->app.scene, &target, T, o->views, o->seed,
                                    err);
        source = g_strdup_printf("rendered, seed %ld", o->seed);
        if (shots && o->save_images && camera_calib_save(o->save_images, shots, &nom->app.K, 0, err))
            goto done;
    }
    if (!shots)
        goto done;
    const camera_detector_cfg_t dc = detector_cfg(nom, o->decimate);
    camera_calib_detect_all(shots, &dc, nom->app.K.width, nom->app.K.height);

    views = g_new0(camera_calib_view_t, shots->len);
    camera_calib_result_t r = {.K = nom->app.K};
    int nv = 0;
    for (int pass = 0; pass < PASSES; pass++) {
        nv = 0;
        for (guint i = 0; i < shots->len; i++) {
            shot_t *s = g_ptr_array_index(shots, i);
            if (camera_calib_view_from(&r.K, &target, s->img, s->raw, s->n_raw, &views[nv]) >= MIN_TAGS)
                nv++;
            else if (pass == 0)
                fprintf(out, "%s: fewer than %d tags of the target found: not used\n", s->name, MIN_TAGS);
        }
        int crc = nv < 3 ? -1 : camera_calib_intrinsics(views, nv, &r.K, &r, NULL);
        if (crc != 0) {
            g_set_error(err, CAMERA_CALIB_ERROR, CAMERA_CALIB_ERROR_SOLVE,
                        nv < 3 ? "%d of %u images hold %d tags of the target: at least 3 needed"
                               : "cv::calibrateCamera failed on %d of %u images",
                        nv, shots->len, MIN_TAGS);
            goto done;
        }
    }
    fprintf(out, "hil-calibrate intrinsics: %u images (%s), %d used, %d corners, reprojection RMS %.4f px\n",
            shots->len, source, nv, r.n_points, r.rms_px);
    const double tv[CAMERA_CALIB_NPARAM] = {truth ? truth->app.K.fx : 0, truth ? truth->app.K.fy : 0,
                                            truth ? truth->app.K.cx : 0, truth ? truth->app.K.cy : 0,
                                            truth ? truth->app.K.k1 : 0, truth ? truth->app.K.k2 : 0,
                                            truth ? truth->app.K.p1 : 0, truth ? truth->app.K.p2 : 0};
    fprintf(out, "%-4s %16s %12s%s\n", "", "value", "1 sigma",
            truth ? "             true        error  error/sigma" : "");
    for (int k = 0; k < CAMERA_CALIB_NPARAM; k++) {
        fprintf(out, "%-4s %16.8g %12.4g", kParam[k], r.param[k], r.sigma[k]);
        if (truth)
            fprintf(out, " %16.8g %12.4g %12.2f", tv[k], r.param[k] - tv[k], (r.param[k] - tv[k]) / r.sigma[k]);
        fprintf(out, "\n");
    }
    if (res) {
        res->n_images = (int)shots->len;
        res->n_used = nv;
        res->intr = r;
        res->have_truth = truth != NULL;
        if (truth)
            res->K_true = truth->app.K;
    }
    if (o->out && write_intrinsics(o, &r, source, err))
        goto done;
    if (o->out)
        fprintf(out, "written: %s ([camera] fx, fy, cx, cy, k1, k2, p1, p2)\n", o->out);
    rc = 0;
done:
    camera_calib_shots_free(shots);
    g_free(views);
    g_free(T);
    g_free(nom);
    g_free(truth);
    return rc;
}

/* ---- hand-eye ---------------------------------------------------------------------- */

/* The true target's place in robot A's base for rendered stations: 0.9 m
 * ahead of the base at flange height (any fixed place: the mount does not
 * depend on it). */
static hil_xform_t rendered_T_bM(void)
{
    /* M's z (the tags face -z_M) towards the base: the target faces the robot */
    return hil_xform(hil_quat_to_mat3(hil_quat_from_axis_angle(hil_v3(0, 1, 0), -M_PI / 2)), hil_v3(0.9, 0.1, 0.6));
}

static int write_hand_eye(const camera_calib_opts_t *o, hil_xform_t T_EC, int n, double spread_m, double spread_rad,
                          const char *source, GError **err)
{
    g_autofree gchar *text = NULL;
    if (!g_file_get_contents(o->frames, &text, NULL, err))
        return -1;
    hil_quat_t q = hil_mat3_to_quat(T_EC.R);
    char pv[128], qv[160];
    snprintf(pv, sizeof pv, "%.12g; %.12g; %.12g", T_EC.p.x, T_EC.p.y, T_EC.p.z);
    snprintf(qv, sizeof qv, "%.12g; %.12g; %.12g; %.12g", q.w, q.x, q.y, q.z);
    const char *keys[2] = {"p_EC", "q_EC"}, *vals[2] = {pv, qv};
    g_autofree gchar *head = g_strdup_printf(
        "# hil-calibrate hand-eye: %d stations (%s), cv::calibrateHandEye; the target's pose in the base\n"
        "# hil-calibrate: from each station spreads by %.4f mm and %.5f deg RMS about their mean",
        n, source, spread_m * 1e3, spread_rad * 180 / M_PI);
    g_autofree gchar *res = camera_calib_rewrite_ini(text, "hand_eye", keys, vals, NULL, head, 2, err);
    return res ? write_checked(o->out, res, check_frames_file, err) : -1;
}

static int run_hand_eye(const camera_calib_opts_t *o, FILE *out, camera_calib_outcome_t *res, GError **err)
{
    cam_t *cal = g_new0(cam_t, 1), *truth = NULL;
    camera_bundle_t target;
    hil_frames_t fr, fr_true;
    hil_xform_t T_FE, *T = NULL, *T_bF = NULL, *T_CM = NULL;
    GPtrArray *shots = NULL;
    g_autofree gchar *source = NULL;
    int rc = -1;
    double noise_m = 0, noise_rad = 0;
    if (o->flange_noise) {
        double v[2];
        char *end = NULL;
        g_auto(GStrv) f = g_strsplit(o->flange_noise, ",", -1);
        int ok = g_strv_length(f) == 2;
        for (int k = 0; ok && k < 2; k++) {
            v[k] = g_ascii_strtod(f[k], &end);
            ok = end != f[k] && *end == '\0' && v[k] >= 0 && v[k] <= 100;
        }
        if (!ok || o->images) {
            g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
                        "--flange-noise: expected MM,DEG (two numbers 0..100, rendered images only), got '%s'",
                        o->flange_noise);
            goto done;
        }
        noise_m = v[0] * 1e-3;
        noise_rad = v[1] * M_PI / 180;
    }
    if (load_camera(o->camera, cal, err) || hil_proc_read_config(o->target, read_bundle, &target, err) ||
        hil_frames_load(o->frames, &fr, err) || load_tool(o->rig, o->frames, &T_FE, err))
        goto done;
    if (o->images) {
        g_autofree gchar *pp = o->poses ? g_strdup(o->poses) : g_build_filename(o->images, "flange_poses.txt", NULL);
        shots = camera_calib_read_poses(pp, &cal->app.K, err);
        source = g_strdup_printf("from %s", pp);
    } else {
        truth = g_new0(cam_t, 1);
        if (load_camera(o->truth ? o->truth : o->camera, truth, err) ||
            hil_frames_load(o->truth_frames ? o->truth_frames : o->frames, &fr_true, err))
            goto done;
        hil_rand_t rng;
        hil_rand_seed(&rng, (uint64_t)o->seed, hil_rand_hash("hil-calibrate stations"));
        T = g_new0(hil_xform_t, o->views);
        if (camera_calib_draw_views(&truth->app.K, &target, &camera_calib_view_cfg_default, &rng, T, o->views) != 0) {
            g_set_error(err, G_FILE_ERROR, G_FILE_ERROR_INVAL, "%s: no view of this target holds %d whole tags",
                        o->target, camera_calib_view_cfg_default.min_tags);
            goto done;
        }
        shots = camera_calib_render(&truth->app.K, &truth->app.sensor, &truth->app.scene, &target, T, o->views, o->seed,
                                    err);
        /* the flange where it puts the camera at T_CM: T_bF = T_bM T_CM^-1 (T_FE T_EC)^-1 */
        const hil_xform_t T_FC = hil_xform_mul(T_FE, hil_frames_T_EC(&fr_true)), T_bM = rendered_T_bM();
        for (guint i = 0; shots && i < shots->len; i++)
            ((shot_t *)g_ptr_array_index(shots, i))->T_bF =
                hil_xform_mul(hil_xform_mul(T_bM, hil_xform_inverse(T[i])), hil_xform_inverse(T_FC));
        /* the robot reports its flange with its pose error: per axis N(0, sigma) in position and rotation */
        hil_rand_seed(&rng, (uint64_t)o->seed, hil_rand_hash("hil-calibrate flange noise"));
        for (guint i = 0; shots && i < shots->len && (noise_m > 0 || noise_rad > 0); i++) {
            shot_t *s = g_ptr_array_index(shots, i);
            hil_vec3_t dp = hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng));
            hil_vec3_t dr = hil_v3(hil_rand_normal(&rng), hil_rand_normal(&rng), hil_rand_normal(&rng));
            s->T_bF.p = hil_v3_add(s->T_bF.p, hil_v3_scale(dp, noise_m));
            s->T_bF.R = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(dr, noise_rad))), s->T_bF.R);
        }
        source = noise_m > 0 || noise_rad > 0 ? g_strdup_printf("rendered, seed %ld, flange noise %g mm %g deg",
                                                                o->seed, noise_m * 1e3, noise_rad * 180 / M_PI)
                                              : g_strdup_printf("rendered, seed %ld", o->seed);
        if (shots && o->save_images && camera_calib_save(o->save_images, shots, &cal->app.K, 1, err))
            goto done;
    }
    if (!shots)
        goto done;

    /* the target's pose in each image: hil-camera's pipeline with the target as the bundle */
    const camera_detector_cfg_t dc = detector_cfg(cal, o->decimate);
    camera_measurer_t m = {.K = &cal->app.K,
                           .bundle = &target,
                           .det_cfg = &dc,
                           .pose_cfg = &cal->app.pose_cfg,
                           .det = camera_detector_create(&dc),
                           .roi = 0};
    T_bF = g_new0(hil_xform_t, shots->len);
    T_CM = g_new0(hil_xform_t, shots->len);
    int n = 0;
    for (guint i = 0; i < shots->len; i++) {
        shot_t *s = g_ptr_array_index(shots, i);
        camera_detection_t det[CAMERA_MAX_DETECTIONS];
        camera_pose_t pose;
        int nd = 0;
        int st = camera_measure(&m, s->img, NULL, det, &nd, NULL, &pose);
        if (st != CAMERA_OK || pose.n_tags < MIN_TAGS) {
            fprintf(out, "%s: no pose of the target (status %d, %d tags): not used\n", s->name, st, pose.n_tags);
            continue;
        }
        T_bF[n] = s->T_bF;
        T_CM[n++] = pose.T_CM;
    }
    camera_detector_destroy(m.det);
    hil_xform_t T_FC;
    if (n < 3 || camera_calib_hand_eye(T_bF, T_CM, n, o->method, &T_FC) != 0) {
        g_set_error(err, CAMERA_CALIB_ERROR, CAMERA_CALIB_ERROR_SOLVE,
                    n < 3 ? "%d of %u images give a pose of the target: at least 3 needed"
                          : "cv::calibrateHandEye failed on %d of %u stations",
                    n, shots->len);
        goto done;
    }
    double sm, sr;
    camera_calib_hand_eye_spread(T_bF, T_CM, n, T_FC, &sm, &sr);
    const hil_xform_t T_EC = hil_xform_mul(hil_xform_inverse(T_FE), T_FC);
    const hil_quat_t q = hil_mat3_to_quat(T_EC.R);
    fprintf(out,
            "hil-calibrate hand-eye: %u images (%s), %d stations used; target in the base spreads by %.4f mm, "
            "%.5f deg RMS\n  camera C on the flange: p_FC %.6f %.6f %.6f m\n  [hand_eye] p_EC %.6f %.6f %.6f m, "
            "q_EC %.9f %.9f %.9f %.9f\n",
            shots->len, source, n, sm * 1e3, sr * 180 / M_PI, T_FC.p.x, T_FC.p.y, T_FC.p.z, T_EC.p.x, T_EC.p.y,
            T_EC.p.z, q.w, q.x, q.y, q.z);
    if (truth) {
        const hil_xform_t Tt = hil_frames_T_EC(&fr_true);
        fprintf(out, "  true p_EC %.6f %.6f %.6f m: error %.4f mm, %.5f deg\n", Tt.p.x, Tt.p.y, Tt.p.z,
                hil_v3_norm(hil_v3_sub(T_EC.p, Tt.p)) * 1e3,
                hil_quat_angle_between(q, hil_mat3_to_quat(Tt.R)) * 180 / M_PI);
    }
    if (res) {
        res->n_images = (int)shots->len;
        res->n_used = n;
        res->T_EC = T_EC;
        res->have_truth = truth != NULL;
        if (truth)
            res->T_EC_true = hil_frames_T_EC(&fr_true);
        res->spread_m = sm;
        res->spread_rad = sr;
    }
    if (o->out && write_hand_eye(o, T_EC, n, sm, sr, source, err))
        goto done;
    if (o->out)
        fprintf(out, "written: %s ([hand_eye] p_EC, q_EC)\n", o->out);
    rc = 0;
done:
    camera_calib_shots_free(shots);
    g_free(T);
    g_free(T_bF);
    g_free(T_CM);
    g_free(cal);
    g_free(truth);
    return rc;
}

int camera_calib_run(camera_calib_mode_t mode, const camera_calib_opts_t *opts, FILE *out, camera_calib_outcome_t *res,
                     GError **err)
{
    camera_calib_opts_t d = *opts, *o = &d;
    d.target = d.target ? d.target : "config/camera/calib_target.ini";
    d.frames = d.frames ? d.frames : "config/frames.ini";
    d.rig = d.rig ? d.rig : "config/rig/rig.ini";
    d.views = d.views ? d.views : mode == CAMERA_CALIB_HAND_EYE ? 16 : 24;
    if (!o->camera || (!o->images && !(o->views >= 3 && o->views <= 1000)) ||
        !(o->decimate == 0 || (o->decimate >= 1 && o->decimate <= 8)) || (o->images && (o->truth || o->save_images)) ||
        (int)o->method < 0 || o->method > CAMERA_HAND_EYE_DANIILIDIS) {
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
                    "expected --camera, --views 3..1000 (rendered), --decimate 1..8, --method 0..4, and --truth or "
                    "--save-images only without --images (see --help)");
        return -1;
    }
    if (res)
        memset(res, 0, sizeof *res);
    return mode == CAMERA_CALIB_INTRINSICS ? run_intrinsics(o, out, res, err) : run_hand_eye(o, out, res, err);
}
