/* hil-camera: the eye-in-hand camera (camera/camera.h, docs/CAMERA.md).
 * RIG_STATE in (camera C and bundle M in the lab L; never PLANT_TRUTH);
 * one frame per camera period: rendered from the latest RIG_STATE at or
 * before mid-exposure, distorted, noised, detected, posed; CAMERA_POSE out
 * stamped with the mid-exposure time, and a decimated CAMERA_IMAGE.
 * Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line
 * or config; 1 when LCM or OSMesa fails or on a clock ABORT. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/lsan_mesa.h"
#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_config.h"
#include "common/hil_node.h"
#include "hil/hil_camera_image_t.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_rig_state_t.h"

#define RIG_RING 256 /* > 1 s of RIG_STATE at 250 Hz */

typedef struct rig_sample {
    int64_t utime;
    hil_xform_t T_LC, T_LM;
    int8_t state; /* rig_state_t.STATE_* */
} rig_sample_t;

typedef struct app {
    camera_intrinsics_t K;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t det_cfg;
    camera_pose_cfg_t pose_cfg;
    camera_bundle_t bundle;
    double rate_hz, rig_timeout;
    long image_every, image_scale;
    rig_sample_t ring[RIG_RING];
    int n_ring, head; /* head: next slot */
} app_t;

static int unit_quat(const double q[4])
{
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    return fabs(n - 1.0) <= 1e-6;
}

static hil_reject_t on_rig(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_rig_state_t *m = msg;
    app_t *a = user;
    if (!hil_all_finite(m->p_LC, 3) || !hil_all_finite(m->q_LC, 4) || !hil_all_finite(m->p_LM, 3) ||
        !hil_all_finite(m->q_LM, 4))
        return HIL_REJECT_NONFINITE;
    if (!unit_quat(m->q_LC) || !unit_quat(m->q_LM) || fabs(m->p_LC[0]) > 100 || fabs(m->p_LC[1]) > 100 ||
        fabs(m->p_LC[2]) > 100 || fabs(m->p_LM[0]) > 100 || fabs(m->p_LM[1]) > 100 || fabs(m->p_LM[2]) > 100)
        return HIL_REJECT_RANGE;
    if (a->n_ring > 0 && m->utime <= a->ring[(a->head + RIG_RING - 1) % RIG_RING].utime)
        return HIL_REJECT_REORDER;
    rig_sample_t *s = &a->ring[a->head];
    s->utime = m->utime;
    s->T_LC = hil_xform(hil_quat_to_mat3(hil_quat_load(m->q_LC)), hil_v3_load(m->p_LC));
    s->T_LM = hil_xform(hil_quat_to_mat3(hil_quat_load(m->q_LM)), hil_v3_load(m->p_LM));
    s->state = m->state;
    a->head = (a->head + 1) % RIG_RING;
    if (a->n_ring < RIG_RING)
        a->n_ring++;
    return HIL_ACCEPT;
}

/* The latest sample at or before t, or NULL. */
static const rig_sample_t *rig_at(const app_t *a, int64_t t)
{
    for (int k = 1; k <= a->n_ring; k++) {
        const rig_sample_t *s = &a->ring[(a->head + RIG_RING - k) % RIG_RING];
        if (s->utime <= t)
            return s;
    }
    return NULL;
}

static int load(const char *cam_path, const char *bundle_path, app_t *a, GError **err)
{
    hil_config_t *c = hil_config_load(cam_path, err);
    if (!c)
        return -1;
    int rc = camera_config_load(c, &a->K, &a->sensor, &a->scene, &a->det_cfg, &a->pose_cfg, err) ||
                     hil_config_get_double_in(c, "output", "rate", 0.1, 200, &a->rate_hz, err) ||
                     hil_config_get_double_in(c, "output", "rig_timeout", 1e-3, 10, &a->rig_timeout, err) ||
                     hil_config_get_int_in(c, "output", "image_every", 0, 1000000, &a->image_every, err) ||
                     hil_config_get_int_in(c, "output", "image_scale", 1, 16, &a->image_scale, err) ||
                     hil_config_finish(c, err)
                 ? -1
                 : 0;
    hil_config_destroy(c);
    if (rc)
        return -1;
    c = hil_config_load(bundle_path, err);
    if (!c)
        return -1;
    rc = camera_bundle_load(c, &a->bundle, err) || hil_config_finish(c, err) ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

static int publish_image(hil_node_t *node, const app_t *a, const uint8_t *img, int64_t utime, int64_t seq,
                         int64_t frame_seq)
{
    int s = (int)a->image_scale, w = a->K.width / s, h = a->K.height / s;
    uint8_t *small = g_malloc((size_t)w * (size_t)h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            unsigned sum = 0;
            for (int dy = 0; dy < s; dy++)
                for (int dx = 0; dx < s; dx++)
                    sum += img[(size_t)(y * s + dy) * (size_t)a->K.width + (size_t)(x * s + dx)];
            small[y * w + x] = (uint8_t)(sum / (unsigned)(s * s));
        }
    hil_camera_image_t m = {.utime = utime, .seq = seq, .frame_seq = frame_seq, .width = w, .height = h,
                            .stride = w, .size = w * h, .data = small};
    int rc = HIL_PUBLISH(node, "CAMERA_IMAGE", hil_camera_image_t, &m);
    g_free(small);
    return rc;
}

int main(int argc, char **argv)
{
    g_autofree gchar *cfg_path = NULL, *bundle_path = NULL, *save_dir = NULL;
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &cfg_path, "Camera config (default config/camera/camera.ini)",
         "FILE"},
        {"bundle", 'b', 0, G_OPTION_ARG_FILENAME, &bundle_path, "Tag bundle (default config/camera/bundle.ini)",
         "FILE"},
        {"save-frames", 'f', 0, G_OPTION_ARG_FILENAME, &save_dir,
         "Write every frame as DIR/frame_NNNNNN.png (the directory must exist)", "DIR"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-camera",
        .parameter = "- eye-in-hand camera: OSMesa render, AprilTag detection, OpenCV pose",
        .summary = "RIG_STATE in (camera and tag bundle in the lab frame); CAMERA_POSE (bundle M in camera C, "
                   "stamped at mid-exposure, with status, reprojection RMS, covariance and latency) out at "
                   "[output] rate, and CAMERA_IMAGE (grey, downscaled) every [output] image_every frames "
                   "(docs/CAMERA.md). Sets LP_NUM_THREADS=1 unless given.\n"
                   "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config; 1 when "
                   "LCM or OSMesa fails or on a clock ABORT.",
        .entries = entries,
        .options = HIL_CLI_NODE | HIL_CLI_SEED,
        .seed_help = "Seed of the sensor noise (default 1)",
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 2;
    const char *name = cli.name;
    if (argc > 1) {
        fprintf(stderr, "%s: unexpected argument '%s'\n", name, argv[1]);
        return 2;
    }
    g_autoptr(GError) err = NULL;
    app_t *a = g_new0(app_t, 1);
    if (load(cfg_path ? cfg_path : "config/camera/camera.ini", bundle_path ? bundle_path : "config/camera/bundle.ini",
             a, &err) != 0) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        g_free(a);
        return 2;
    }
    if (save_dir && !g_file_test(save_dir, G_FILE_TEST_IS_DIR)) {
        fprintf(stderr, "%s: --save-frames: '%s' is not a directory\n", name, save_dir);
        g_free(a);
        return 2;
    }
    /* llvmpipe's threads: one (2 cores shared by the whole set; and one
     * thread keeps the image bit-identical run to run). */
    setenv("LP_NUM_THREADS", "1", 0);
    camera_sim_t *sim = camera_sim_create(&a->K, &a->bundle, &a->scene, &err);
    if (!sim) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        g_free(a);
        return 1;
    }
    camera_measurer_t meas = {&a->K, &a->bundle, &a->det_cfg, &a->pose_cfg, camera_detector_create(&a->det_cfg),
                             a->det_cfg.roi};
    uint8_t *img = g_malloc((size_t)a->K.width * (size_t)a->K.height);
    camera_detection_t *det = g_new0(camera_detection_t, CAMERA_MAX_DETECTIONS);
    camera_pose_t *pose = g_new0(camera_pose_t, 1);
    hil_rand_t rng;
    hil_rand_seed(&rng, (uint64_t)cli.seed, hil_rand_hash("hil-camera"));

    int rc = HIL_CLOCK_ABORT;
    hil_clock_t *clk = NULL;
    hil_node_t *node = hil_node_create(name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        goto out;
    }
    clk = hil_clock_create(node, cli.clock, &err);
    if (!clk || hil_node_subscribe(node, "RIG_STATE", HIL_MSG(hil_rig_state_t), on_rig, a) != 0) {
        fprintf(stderr, "%s: %s\n", name, err ? err->message : "cannot subscribe");
        goto out;
    }
    lcm_subscription_set_queue_capacity(hil_node_last_lcm_subscription(node), 1000);

    const int64_t period = (int64_t)llround(1e6 / a->rate_hz);
    const int64_t half_exp = (int64_t)llround(0.5e6 * a->sensor.exposure_s);
    int64_t seq = 0, frame_seq = 0, img_seq = 0, last_ok = INT64_MIN;
    hil_xform_t last_T = hil_xform_identity();
    int64_t now0 = hil_clock_now(clk);
    int64_t next = (now0 + period - 1) / period * period;
    while ((rc = hil_clock_wait(clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(clk);
        int64_t t_mid = now - half_exp; /* the exposure ends now */
        const rig_sample_t *rs = rig_at(a, t_mid);
        hil_camera_pose_t m = {.utime = t_mid, .seq = seq++, .frame_seq = -1, .q_CM = {1, 0, 0, 0},
                               .exposure_s = a->sensor.exposure_s};
        int32_t ids[CAMERA_MAX_DETECTIONS];
        m.tag_ids = ids;
        if (!rs || (double)(t_mid - rs->utime) * 1e-6 > a->rig_timeout) {
            m.status = HIL_CAMERA_POSE_T_STATUS_STALE_INPUT;
            if (a->n_ring > 0)
                hil_node_count_reject(node, HIL_REJECT_STALE);
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no fresh RIG_STATE: CAMERA_POSE stale input");
        } else if (rs->state != HIL_RIG_STATE_T_STATE_TRACKING) {
            /* A rig that does not track (aligning, or stopped by its
             * supervisor) no longer shows the space scene: what the camera
             * sees then is no measurement of it. */
            m.status = HIL_CAMERA_POSE_T_STATUS_STALE_INPUT;
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE,
                               "rig not tracking (aligning or stopped): CAMERA_POSE stale input");
        } else {
            hil_xform_t T_CM = hil_xform_mul(hil_xform_inverse(rs->T_LC), rs->T_LM);
            if (camera_sim_image(sim, T_CM, img) != 0) {
                fprintf(stderr, "%s: render failed\n", name);
                rc = HIL_CLOCK_ABORT;
                break;
            }
            camera_noise_apply(&a->sensor, img, a->K.width * a->K.height, &rng);
            m.frame_seq = frame_seq++;
            int n_det, n_drop;
            const hil_xform_t *prior = last_ok != INT64_MIN && t_mid - last_ok <= 1000000 ? &last_T : NULL;
            int st = camera_measure(&meas, img, prior, det, &n_det, &n_drop, pose);
            m.status = (int8_t)st;
            m.n_tags = (int16_t)pose->n_tags;
            for (int i = 0; i < pose->n_tags; i++)
                ids[i] = pose->tag_ids[i];
            m.n_corners = (int16_t)pose->n_corners;
            if (st != CAMERA_NO_DETECTION) {
                hil_v3_store(pose->T_CM.p, m.p_CM);
                hil_quat_store(hil_mat3_to_quat(pose->T_CM.R), m.q_CM);
                m.reproj_rms_px = pose->reproj_rms_px;
                m.ambiguity = pose->ambiguity;
                memcpy(m.cov, pose->cov, sizeof m.cov);
            }
            if (st == CAMERA_OK) {
                last_ok = t_mid;
                last_T = pose->T_CM;
            }
            hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING,
                               st == CAMERA_OK ? NULL : st == CAMERA_NO_DETECTION ? "bundle lost" : "pose not valid");
            if (save_dir) {
                char *p = g_strdup_printf("%s/frame_%06lld.png", save_dir, (long long)m.frame_seq);
                if (camera_image_write(p, img, a->K.width, a->K.height) != 0)
                    fprintf(stderr, "%s: cannot write %s\n", name, p);
                g_free(p);
            }
            if (a->image_every > 0 && m.frame_seq % a->image_every == 0 &&
                publish_image(node, a, img, t_mid, img_seq++, m.frame_seq) != 0) {
                fprintf(stderr, "%s: publish failed\n", name);
                rc = HIL_CLOCK_ABORT;
                break;
            }
        }
        /* In lockstep the publication is at the frame's step (now); in
         * real time it is the wall clock after the processing. */
        int64_t pub_t = hil_clock_mode(clk) == HIL_CLOCK_LOCKSTEP ? now : hil_wall_utime();
        m.latency_s = (double)(pub_t - t_mid) * 1e-6;
        if (HIL_PUBLISH(node, "CAMERA_POSE", hil_camera_pose_t, &m) != 0) {
            fprintf(stderr, "%s: publish failed\n", name);
            rc = HIL_CLOCK_ABORT;
            break;
        }
        hil_node_heartbeat(node, now, 1000000);
        next += period;
        if (next <= now && hil_clock_mode(clk) == HIL_CLOCK_REALTIME)
            next = (now / period + 1) * period; /* fell behind: skip frames, stay on the grid */
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", name, (double)hil_clock_now(clk) * 1e-6);
out:
    if (node) {
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_STOPPING, NULL);
        hil_node_heartbeat(node, clk ? hil_clock_now(clk) : 0, 0);
    }
    if (clk)
        hil_clock_destroy(clk);
    if (node)
        hil_node_destroy(node);
    camera_detector_destroy(meas.det);
    camera_sim_destroy(sim);
    g_free(img);
    g_free(det);
    g_free(pose);
    g_free(a);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
