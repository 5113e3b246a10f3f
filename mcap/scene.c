/* The 3D scene in Foxglove's schemas (mcap.h): from PLANT_TRUTH the space
 * frames I -> B, E, T (and T -> G) with the carrier, the arm's links, the
 * target and its tag; from RIG_STATE the lab frame L -> robots A and B,
 * camera C and tag bundle M with the mockup and the camera; from
 * CAMERA_IMAGE the camera's image and its calibration. Frames and names
 * as docs/NOTATION.md and docs/RIG.md; quaternions (w,x,y,z) here, written
 * in Foxglove's order {x, y, z, w}. */
#include <math.h>

#include "common/hil_model.h"
#include "mcap/mcap_internal.h"

/* ---- JSON pieces ---- */

static void j_num(GString *o, double v)
{
    if (isfinite(v))
        g_string_append_printf(o, "%.17g", v);
    else
        g_string_append(o, "0");
}

static void j_time(GString *o, const char *key, int64_t us)
{
    /* Foxglove's times are unsigned, as MCAP's (convert.c) */
    us = us > 0 ? us : 0;
    int64_t sec = us / 1000000, nsec = us % 1000000 * 1000;
    g_string_append_printf(o, "\"%s\":{\"sec\":%" G_GINT64_FORMAT ",\"nsec\":%" G_GINT64_FORMAT "}", key, sec, nsec);
}

static void j_xyz(GString *o, const char *key, double x, double y, double z)
{
    g_string_append_printf(o, "\"%s\":{\"x\":", key);
    j_num(o, x);
    g_string_append(o, ",\"y\":");
    j_num(o, y);
    g_string_append(o, ",\"z\":");
    j_num(o, z);
    g_string_append_c(o, '}');
}

static void j_vec(GString *o, const char *key, hil_vec3_t v) { j_xyz(o, key, v.x, v.y, v.z); }

static void j_quat(GString *o, const char *key, hil_quat_t q)
{
    g_string_append_printf(o, "\"%s\":{\"x\":", key);
    j_num(o, q.x);
    g_string_append(o, ",\"y\":");
    j_num(o, q.y);
    g_string_append(o, ",\"z\":");
    j_num(o, q.z);
    g_string_append(o, ",\"w\":");
    j_num(o, q.w);
    g_string_append_c(o, '}');
}

static hil_quat_t quat_of(const double *q) { return (hil_quat_t){q[0], q[1], q[2], q[3]}; }
static hil_vec3_t vec_of(const double *v) { return (hil_vec3_t){v[0], v[1], v[2]}; }

/* A pose at p with attitude q, its color and a size: "pose":{..},"size":{..},"color":{..} */
static void j_shape(GString *o, hil_vec3_t p, hil_quat_t q, hil_vec3_t size, const double rgba[4])
{
    g_string_append(o, "\"pose\":{");
    j_vec(o, "position", p);
    g_string_append_c(o, ',');
    j_quat(o, "orientation", q);
    g_string_append(o, "},");
    j_vec(o, "size", size);
    g_string_append_printf(o, ",\"color\":{\"r\":%.3f,\"g\":%.3f,\"b\":%.3f,\"a\":%.3f}", rgba[0], rgba[1], rgba[2],
                           rgba[3]);
}

/* One FrameTransform, after a comma unless first. */
static void j_tf(GString *o, int first, int64_t us, const char *parent, const char *child, hil_vec3_t p, hil_quat_t q)
{
    g_string_append(o, first ? "{" : ",{");
    j_time(o, "timestamp", us);
    g_string_append_printf(o, ",\"parent_frame_id\":\"%s\",\"child_frame_id\":\"%s\",", parent, child);
    j_vec(o, "translation", p);
    g_string_append_c(o, ',');
    j_quat(o, "rotation", q);
    g_string_append_c(o, '}');
}

/* The start of a SceneEntity id in frame (frame-locked, no lifetime), up to
 * its primitive arrays. */
static void j_entity(GString *o, int first, int64_t us, const char *frame, const char *id)
{
    g_string_append(o, first ? "{" : ",{");
    j_time(o, "timestamp", us);
    g_string_append_printf(o,
                           ",\"frame_id\":\"%s\",\"id\":\"%s\",\"lifetime\":{\"sec\":0,\"nsec\":0},"
                           "\"frame_locked\":true,\"metadata\":[],",
                           frame, id);
}

/* A SceneEntity of one cube or one cylinder at the origin of frame. */
static void j_solid(GString *o, int first, int64_t us, const char *frame, const char *id, const char *kind,
                    hil_vec3_t offset, hil_vec3_t size, const double rgba[4])
{
    j_entity(o, first, us, frame, id);
    g_string_append_printf(o, "\"%s\":[{", kind);
    j_shape(o, offset, (hil_quat_t){1, 0, 0, 0}, size, rgba);
    if (kind[1] == 'y') /* cylinders */
        g_string_append(o, ",\"bottom_scale\":1,\"top_scale\":1");
    g_string_append(o, "}]}");
}

static const double kCarrier[4] = {0.80, 0.62, 0.20, 0.85}, kTarget[4] = {0.70, 0.72, 0.78, 0.85},
                    kTag[4] = {0.05, 0.05, 0.05, 1}, kArm[4] = {0.20, 0.45, 0.90, 1}, kTool[4] = {0.90, 0.30, 0.20, 1},
                    kRobot[4] = {0.95, 0.55, 0.10, 1}, kCam[4] = {0.15, 0.15, 0.15, 1};

static hil_quat_t quat_of_mat(hil_mat3_t R) { return hil_mat3_to_quat(R); }

int mcap_scene_truth(mcap_conv_t *c, const hil_plant_truth_t *m, int64_t log_ns)
{
    const mcap_scene_cfg_t *cfg = mcap_conv_cfg(c);
    int64_t us = m->utime;
    uint32_t seq = (uint32_t)m->seq;
    g_autoptr(GString) o = g_string_sized_new(2048);
    g_string_append(o, "{\"transforms\":[");
    j_tf(o, 1, us, "I", "B", vec_of(m->r0_I), quat_of(m->q_IB));
    j_tf(o, 0, us, "I", "E", vec_of(m->pe_I), quat_of(m->q_IE));
    j_tf(o, 0, us, "I", "T", vec_of(m->rt_I), quat_of(m->q_IT));
    if (cfg->have_target)
        j_tf(o, 0, us, "T", "G", cfg->T_TG.p, quat_of_mat(cfg->T_TG.R));
    g_string_append(o, "]}");
    if (mcap_emit_foxglove(c, MCAP_TOPIC_TF, "foxglove.FrameTransforms", o, log_ns, us > 0 ? us * 1000 : 0, seq) != 0)
        return -1;

    if (cfg->have_target) {
        /* Figure 7's errors (Eq. 28, 29), as hil-report computes them from the truth */
        hil_xform_t T_IE = hil_xform(hil_quat_to_mat3(hil_quat_normalize(quat_of(m->q_IE))), vec_of(m->pe_I));
        hil_xform_t T_IG = hil_xform_mul(
            hil_xform(hil_quat_to_mat3(hil_quat_normalize(quat_of(m->q_IT))), vec_of(m->rt_I)), cfg->T_TG);
        hil_vec3_t dP = hil_v3_scale(hil_v3_sub(T_IG.p, T_IE.p), 1e3);
        hil_vec3_t dPhi =
            hil_v3_scale(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(T_IG.R, hil_m3_transpose(T_IE.R)))), 180.0 / M_PI);
        g_string_truncate(o, 0);
        g_string_append_printf(o,
                               "{\"t_s\":%.6f,\"dP_mm\":[%.17g,%.17g,%.17g],\"dPhi_deg\":[%.17g,%.17g,%.17g],"
                               "\"dP_norm_mm\":%.17g,\"dPhi_norm_deg\":%.17g}",
                               (double)us * 1e-6, dP.x, dP.y, dP.z, dPhi.x, dPhi.y, dPhi.z, hil_v3_norm(dP),
                               hil_v3_norm(dPhi));
        if (mcap_emit_foxglove(c, MCAP_TOPIC_FIG7, "hil.fig7", o, log_ns, us > 0 ? us * 1000 : 0, seq) != 0)
            return -1;
    }

    g_string_truncate(o, 0);
    g_string_append(o, "{\"deletions\":[],\"entities\":[");
    hil_vec3_t size_B = cfg->have_robot ? cfg->robot.size_B : (hil_vec3_t){2, 2, 2};
    double ts = cfg->target_size;
    j_solid(o, 1, us, "B", "carrier", "cubes", hil_v3_zero(), size_B, kCarrier);
    j_solid(o, 0, us, "T", "target", "cubes", hil_v3_zero(), (hil_vec3_t){ts, ts, ts}, kTarget);
    if (cfg->have_target) /* the tag's face is the y-z plane of G, x_G out of the target */
        j_solid(o, 0, us, "G", "tag", "cubes", (hil_vec3_t){0.0025, 0, 0}, (hil_vec3_t){0.005, 0.25, 0.25}, kTag);
    j_solid(o, 0, us, "E", "end_effector", "cubes", hil_v3_zero(), (hil_vec3_t){0.08, 0.08, 0.08}, kTool);
    hil_kin_t kin;
    if (cfg->have_robot && hil_kin_compute(&cfg->robot, hil_quat_to_mat3(hil_quat_normalize(quat_of(m->q_IB))),
                                           vec_of(m->r0_I), m->theta, &kin) == 0) {
        /* the links: carrier centroid, joints 1..n, end-effector (Eq. 1) */
        j_entity(o, 0, us, "I", "arm");
        g_string_append(o, "\"lines\":[{\"type\":0,\"pose\":{");
        j_vec(o, "position", hil_v3_zero());
        g_string_append_c(o, ',');
        j_quat(o, "orientation", (hil_quat_t){1, 0, 0, 0});
        g_string_append(o, "},\"thickness\":0.06,\"scale_invariant\":false,\"points\":[");
        for (int i = 0; i <= kin.n + 1; i++) {
            g_string_append(o, i ? ",{\"x\":" : "{\"x\":");
            j_num(o, kin.p[i].x);
            g_string_append(o, ",\"y\":");
            j_num(o, kin.p[i].y);
            g_string_append(o, ",\"z\":");
            j_num(o, kin.p[i].z);
            g_string_append_c(o, '}');
        }
        g_string_append_printf(o,
                               "],\"color\":{\"r\":%.3f,\"g\":%.3f,\"b\":%.3f,\"a\":%.3f},\"colors\":[],"
                               "\"indices\":[]}]}",
                               kArm[0], kArm[1], kArm[2], kArm[3]);
    }
    g_string_append(o, "]}");
    return mcap_emit_foxglove(c, MCAP_TOPIC_SPACE, "foxglove.SceneUpdate", o, log_ns, us > 0 ? us * 1000 : 0, seq);
}

int mcap_scene_rig(mcap_conv_t *c, const hil_rig_state_t *m, int64_t log_ns)
{
    const mcap_scene_cfg_t *cfg = mcap_conv_cfg(c);
    int64_t us = m->utime;
    uint32_t seq = (uint32_t)m->seq;
    g_autoptr(GString) o = g_string_sized_new(2048);
    g_string_append(o, "{\"transforms\":[");
    j_tf(o, 1, us, "L", "C", vec_of(m->p_LC), quat_of(m->q_LC));
    j_tf(o, 0, us, "L", "M", vec_of(m->p_LM), quat_of(m->q_LM));
    if (cfg->have_rig) {
        j_tf(o, 0, us, "L", "robot_A", cfg->T_LA.p, quat_of_mat(cfg->T_LA.R));
        j_tf(o, 0, us, "L", "robot_B", cfg->T_LB.p, quat_of_mat(cfg->T_LB.R));
    }
    g_string_append(o, "]}");
    if (mcap_emit_foxglove(c, MCAP_TOPIC_TF, "foxglove.FrameTransforms", o, log_ns, us > 0 ? us * 1000 : 0, seq) != 0)
        return -1;
    g_string_truncate(o, 0);
    g_string_append(o, "{\"deletions\":[],\"entities\":[");
    /* the bundle's plate in the x-y plane of M (the tags' plane) */
    j_solid(o, 1, us, "M", "mockup", "cubes", (hil_vec3_t){0, 0, -0.005}, (hil_vec3_t){0.3, 0.3, 0.01}, kTag);
    /* the camera body behind C, optical axis z_C */
    j_solid(o, 0, us, "C", "camera", "cubes", (hil_vec3_t){0, 0, -0.05}, (hil_vec3_t){0.06, 0.06, 0.10}, kCam);
    if (cfg->have_rig) {
        j_solid(o, 0, us, "robot_A", "robot_A_base", "cylinders", (hil_vec3_t){0, 0, 0.2}, (hil_vec3_t){0.4, 0.4, 0.4},
                kRobot);
        j_solid(o, 0, us, "robot_B", "robot_B_base", "cylinders", (hil_vec3_t){0, 0, 0.2}, (hil_vec3_t){0.4, 0.4, 0.4},
                kRobot);
    }
    g_string_append(o, "]}");
    return mcap_emit_foxglove(c, MCAP_TOPIC_RIG, "foxglove.SceneUpdate", o, log_ns, us > 0 ? us * 1000 : 0, seq);
}

int mcap_scene_image(mcap_conv_t *c, const hil_camera_image_t *m, int64_t log_ns)
{
    const mcap_scene_cfg_t *cfg = mcap_conv_cfg(c);
    if (m->width <= 0 || m->height <= 0 || m->stride < m->width || (int64_t)m->stride * m->height != m->size)
        return 0; /* not an image Foxglove could show; its JSON is on CAMERA_IMAGE */
    int64_t us = m->utime;
    uint32_t seq = (uint32_t)m->seq;
    g_autoptr(GString) o = g_string_sized_new((gsize)m->size * 4 / 3 + 256);
    g_string_append_c(o, '{');
    j_time(o, "timestamp", us);
    g_string_append_printf(o,
                           ",\"frame_id\":\"C\",\"width\":%d,\"height\":%d,\"encoding\":\"mono8\",\"step\":%d,"
                           "\"data\":\"",
                           m->width, m->height, m->stride);
    g_autofree gchar *b64 = g_base64_encode(m->data, (gsize)m->size);
    g_string_append(o, b64);
    g_string_append(o, "\"}");
    if (mcap_emit_foxglove(c, MCAP_TOPIC_IMAGE, "foxglove.RawImage", o, log_ns, us > 0 ? us * 1000 : 0, seq) != 0)
        return -1;
    if (!cfg->have_camera)
        return 0;
    /* block averaging over s x s pixels: pixel x of the small image is the
     * mean of full pixels s x .. s x + s - 1, centred at s x + (s - 1) / 2 */
    double s = cfg->image_scale, fx = cfg->fx / s, fy = cfg->fy / s;
    double cx = (cfg->cx - (s - 1) / 2) / s, cy = (cfg->cy - (s - 1) / 2) / s;
    g_string_truncate(o, 0);
    g_string_append_c(o, '{');
    j_time(o, "timestamp", us);
    g_string_append_printf(o,
                           ",\"frame_id\":\"C\",\"width\":%d,\"height\":%d,\"distortion_model\":\"plumb_bob\","
                           "\"D\":[%.17g,%.17g,%.17g,%.17g,0],\"K\":[%.17g,0,%.17g,0,%.17g,%.17g,0,0,1],"
                           "\"R\":[1,0,0,0,1,0,0,0,1],\"P\":[%.17g,0,%.17g,0,0,%.17g,%.17g,0,0,0,1,0]}",
                           m->width, m->height, cfg->k1, cfg->k2, cfg->p1, cfg->p2, fx, cx, fy, cy, fx, cx, fy, cy);
    return mcap_emit_foxglove(c, MCAP_TOPIC_CALIB, "foxglove.CameraCalibration", o, log_ns, us > 0 ? us * 1000 : 0,
                              seq);
}
