/* Camera core (camera/camera.h), no LCM:
 *  - the distortion model against OpenCV (cv::projectPoints and
 *    cv::undistortPoints), over seeded random points;
 *  - the distortion rendered in the geometry against the distortion applied
 *    to a pinhole render by resampling (two independent image chains);
 *  - projection consistency: on noise-free renders over the envelope the
 *    detected corners match cv::projectPoints of the same 3-D corners to
 *    <= 0.1 px RMS, and AprilTag's raw corners after the 0.5 px correction
 *    have no offset left (proving the correction);
 *  - the accuracy table with noise and distortion (docs/CAMERA.md): bounds
 *    asserted; the table printed, and written to $HIL_CAMERA_TABLE if set;
 *  - tags cut by the image border are not used (camera_gate_border): their
 *    corners are pixels off, the remaining tags' are not, and the pose from
 *    what remains meets the bounds or the frame says why not;
 *  - loss handling: the bundle leaves the view and comes back;
 *  - motion blur: blurred, and located at mid-exposure;
 *  - sensor noise statistics and seeding; config errors are one line. */
#include <check.h>
#include <unistd.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera/camera.h"
#include "camera/lsan_mesa.h"
#include "tests/testrand.h"

typedef struct rig {
    camera_intrinsics_t K;
    camera_sensor_t sensor;
    camera_scene_t scene;
    camera_detector_cfg_t det_cfg;
    camera_pose_cfg_t pose_cfg;
    camera_bundle_t bundle;
    camera_sim_t *sim;
    camera_measurer_t m;
    uint8_t *img;
} rig_t;

static const char *root(void)
{
    const char *r = getenv("HIL_ROOT");
    return r && *r ? r : ".";
}

static void rig_open(rig_t *r, int with_sim)
{
    memset(r, 0, sizeof *r);
    GError *err = NULL;
    char *p = g_build_filename(root(), "config/camera/camera.ini", NULL);
    hil_config_t *c = hil_config_load(p, &err);
    ck_assert_msg(c != NULL, "%s", err ? err->message : "");
    ck_assert_int_eq(camera_config_load(c, &r->K, &r->sensor, &r->scene, &r->det_cfg, &r->pose_cfg, &err), 0);
    /* no hil_config_finish(): [output] is hil-camera's (test_camera_proc loads it all) */
    hil_config_destroy(c);
    g_free(p);
    p = g_build_filename(root(), "config/camera/bundle.ini", NULL);
    c = hil_config_load(p, &err);
    ck_assert_ptr_nonnull(c);
    ck_assert_int_eq(camera_bundle_load(c, &r->bundle, &err), 0);
    ck_assert_int_eq(hil_config_finish(c, &err), 0);
    hil_config_destroy(c);
    g_free(p);
    if (with_sim) {
        r->sim = camera_sim_create(&r->K, &r->bundle, &r->scene, &err);
        ck_assert_msg(r->sim != NULL, "%s", err ? err->message : "");
        r->img = malloc((size_t)r->K.width * (size_t)r->K.height);
        r->m =
            (camera_measurer_t){&r->K, &r->bundle, &r->det_cfg, &r->pose_cfg, camera_detector_create(&r->det_cfg), 0};
    }
}

static void rig_close(rig_t *r)
{
    camera_sim_destroy(r->sim);
    camera_detector_destroy(r->m.det);
    free(r->img);
}

/* Camera at distance d from M's origin, view angle a (rad) off the tag
 * normal about an in-plane axis at azimuth phi, rolled by roll, aimed at
 * M's origin shifted by (ox, oy) in M. Returns T_CM. */
static hil_xform_t view(double d, double a, double phi, double roll, double ox, double oy)
{
    hil_mat3_t Ra = hil_quat_to_mat3(hil_quat_exp(hil_v3(a * cos(phi), a * sin(phi), 0)));
    hil_mat3_t R_MC = hil_m3_mul(Ra, hil_quat_to_mat3(hil_quat_exp(hil_v3(0, 0, roll))));
    hil_vec3_t aim = hil_v3(ox, oy, 0);
    hil_vec3_t c_M = hil_v3_add(aim, hil_m3_mul_v(R_MC, hil_v3(0, 0, -d)));
    return hil_xform_inverse(hil_xform(R_MC, c_M));
}

/* Rotation error vector (rad, in C) and position error (m) of est. */
static void pose_error(hil_xform_t est, hil_xform_t truth, hil_vec3_t *phi, hil_vec3_t *dp)
{
    *phi = hil_quat_log(hil_mat3_to_quat(hil_m3_mul(est.R, hil_m3_transpose(truth.R))));
    *dp = hil_v3_sub(est.p, truth.p);
}

START_TEST(test_distortion_matches_opencv)
{
    rig_t r;
    rig_open(&r, 0);
    rng_seed(12);
    double worst_proj = 0, worst_undist = 0, worst_round = 0;
    for (int k = 0; k < 500; k++) {
        hil_vec3_t X = hil_v3(0.6 * rnd(), 0.45 * rnd(), 1.0);
        double u, v, uv[2];
        ck_assert_int_eq(camera_project(&r.K, X, &u, &v), 0);
        camera_project_points_cv(&r.K, hil_xform_identity(), &X, 1, uv);
        worst_proj = fmax(worst_proj, hypot(u - uv[0], v - uv[1]));
        /* our Newton inverse vs cv::undistortPoints, and the round trip */
        double x, y, resid;
        camera_undistort_normalized(&r.K, (u - r.K.cx) / r.K.fx, (v - r.K.cy) / r.K.fy, &x, &y, &resid);
        worst_round = fmax(worst_round, hypot(x - X.x, y - X.y));
        camera_detection_t d = {0};
        for (int j = 0; j < 4; j++) {
            d.c[j][0] = u;
            d.c[j][1] = v;
        }
        camera_undistort_detections(&r.K, &d, 1);
        worst_undist = fmax(worst_undist, hypot(d.u[0][0] - (r.K.fx * x + r.K.cx), d.u[0][1] - (r.K.fy * y + r.K.cy)));
    }
    ck_assert_double_lt(worst_proj, 1e-9);
    ck_assert_double_lt(worst_round, 1e-12);
    ck_assert_double_lt(worst_undist, 1e-6);
    /* distortion is on: the same points without it land elsewhere */
    camera_intrinsics_t K0 = r.K;
    K0.k1 = K0.k2 = K0.p1 = K0.p2 = 0;
    double u0, v0, u1, v1;
    camera_project(&K0, hil_v3(0.6, 0.45, 1), &u0, &v0);
    camera_project(&r.K, hil_v3(0.6, 0.45, 1), &u1, &v1);
    ck_assert_double_gt(hypot(u1 - u0, v1 - v0), 5.0);
    rig_close(&r);
}
END_TEST

/* Corner residuals of the detections against cv::projectPoints under T. */
static void corner_stats(const rig_t *r, hil_xform_t T, const camera_detection_t *det, int n, double *sse,
                         double *sum_dx, double *sum_dy, int *count)
{
    for (int i = 0; i < n; i++) {
        int t = camera_bundle_find(&r->bundle, det[i].id);
        ck_assert_int_ge(t, 0);
        hil_vec3_t X[4];
        for (int j = 0; j < 4; j++)
            X[j] = camera_tag_corner_M(&r->bundle.tag[t], j);
        double uv[8];
        camera_project_points_cv(&r->K, T, X, 4, uv);
        for (int j = 0; j < 4; j++) {
            double dx = det[i].c[j][0] - uv[2 * j], dy = det[i].c[j][1] - uv[2 * j + 1];
            *sse += dx * dx + dy * dy;
            *sum_dx += dx;
            *sum_dy += dy;
            (*count)++;
        }
    }
}

START_TEST(test_projection_consistency)
{
    rig_t r;
    rig_open(&r, 1);
    rng_seed(7);
    camera_detector_t *raw = camera_detector_create(&r.det_cfg);
    double sse = 0, sx = 0, sy = 0, rsse = 0, rsx = 0, rsy = 0;
    int cnt = 0, rcnt = 0, frames = 0;
    const double dist[] = {0.2, 0.3, 0.5, 0.8, 1.1, 1.5};
    for (int di = 0; di < 6; di++)
        for (int k = 0; k < 4; k++) {
            double a = (k / 3.0) * 40.0 * M_PI / 180;
            hil_xform_t T = view(dist[di], a, M_PI * rnd(), 0.3 * rnd(), 0.01 * rnd(), 0.01 * rnd());
            ck_assert_int_eq(camera_sim_image(r.sim, T, r.img), 0);
            camera_detection_t det[CAMERA_MAX_DETECTIONS];
            int n, dropped;
            camera_pose_t pose;
            camera_measure(&r.m, r.img, NULL, det, &n, &dropped, &pose);
            /* at 0.2 m, rolled, the bundle's corners leave the image: two tags
             * or more wholly in it, white border included (camera_gate_border) */
            ck_assert_int_ge(n, 2);
            double s1 = 0, x1 = 0, y1 = 0;
            int c1 = 0;
            corner_stats(&r, T, det, n, &s1, &x1, &y1, &c1);
            /* small tags far off at a slant are the worst case, under 0.2 px */
            ck_assert_msg(sqrt(s1 / c1) <= 0.2, "d %.2f a %.0f deg: corner RMS %.3f px", dist[di], a * 180 / M_PI,
                          sqrt(s1 / c1));
            sse += s1;
            sx += x1;
            sy += y1;
            cnt += c1;
            /* AprilTag's own corners, corrected by CAMERA_APRILTAG_CORNER_OFFSET only */
            n = camera_detect(raw, r.img, r.K.width, r.K.height, r.K.width, det, CAMERA_MAX_DETECTIONS, NULL);
            corner_stats(&r, T, det, n, &rsse, &rsx, &rsy, &rcnt);
            frames++;
        }
    double rms = sqrt(sse / cnt), raw_rms = sqrt(rsse / rcnt);
    printf("projection consistency over %d frames: refined corners %.4f px RMS (mean %+.4f, %+.4f); "
           "AprilTag corners -0.5: %.4f px RMS (mean %+.4f, %+.4f)\n",
           frames, rms, sx / cnt, sy / cnt, raw_rms, rsx / rcnt, rsy / rcnt);
    ck_assert_double_le(rms, 0.1);
    /* Without the correction the raw mean would sit at +0.5 px in both axes. */
    ck_assert_double_lt(fabs(rsx / rcnt), 0.1);
    ck_assert_double_lt(fabs(rsy / rcnt), 0.1);
    ck_assert_double_lt(raw_rms, 0.4);
    camera_detector_destroy(raw);
    rig_close(&r);
}
END_TEST

/* The distortion rendered in the geometry (CAMERA_SIM_DIRECT: tessellated,
 * every vertex through OpenCV's model) against the distortion applied to
 * the image (CAMERA_SIM_WARP: a pinhole canvas resampled by the map of
 * Newton inverses), two independent computations of the same camera image.
 * Seeded random views at 0.25-1.2 m, aimed so that tags reach the image
 * corners where the distortion is largest (9 px): the refined corners of
 * both agree with cv::projectPoints and with each other, and the images
 * differ only along edges (the warp's resampling blur). */
START_TEST(test_direct_render_matches_warp)
{
    rig_t r;
    rig_open(&r, 1);
    GError *err = NULL;
    camera_sim_t *warp = camera_sim_create_mode(&r.K, &r.bundle, &r.scene, CAMERA_SIM_WARP, &err);
    ck_assert_msg(warp != NULL, "%s", err ? err->message : "");
    uint8_t *img2 = malloc((size_t)r.K.width * (size_t)r.K.height);
    rng_seed(31);
    double sse_d = 0, sse_w = 0, sse_dw = 0, far_px = 0;
    int cnt = 0, corner_tags = 0;
    const size_t np = (size_t)r.K.width * (size_t)r.K.height;
    for (int k = 0; k < 12; k++) {
        double d = 0.25 + 0.95 * fabs(rnd());
        /* odd frames: a corner tag near an image corner (at 80 % of the
         * half width and height); even ones: aimed anywhere near the bundle */
        const camera_tag_t *tg = &r.bundle.tag[k % 4];
        double sx = tg->x > 0 ? 1 : -1, sy = tg->y > 0 ? 1 : -1;
        double ox = k % 2 ? tg->x - d * sx * 0.8 * r.K.cx / r.K.fx : 0.3 * d * rnd();
        double oy = k % 2 ? tg->y - d * sy * 0.8 * r.K.cy / r.K.fy : 0.22 * d * rnd();
        hil_xform_t T = k % 2 ? view(d, 0.1 * fabs(rnd()), M_PI * rnd(), 0, ox, oy)
                              : view(d, 0.6 * fabs(rnd()), M_PI * rnd(), 0.3 * rnd(), ox, oy);
        ck_assert_int_eq(camera_sim_image(r.sim, T, r.img), 0);
        ck_assert_int_eq(camera_sim_image(warp, T, img2), 0);
        long diff = 0, big = 0;
        for (size_t i = 0; i < np; i++) {
            int e = abs((int)r.img[i] - (int)img2[i]);
            diff += e;
            big += e > 24;
        }
        /* same scene, same place: a mean difference of a fraction of a DN,
         * large ones only on the edges' few percent of the pixels */
        ck_assert_msg((double)diff / (double)np < 1.0, "frame %d: mean |direct - warp| %.2f DN", k,
                      (double)diff / (double)np);
        ck_assert_msg((double)big / (double)np < 0.02, "frame %d: %.3f of the pixels differ by > 24 DN", k,
                      (double)big / (double)np);
        camera_detection_t dd[CAMERA_MAX_DETECTIONS], dw[CAMERA_MAX_DETECTIONS];
        int nd, nw;
        camera_pose_t pd, pw;
        camera_measure(&r.m, r.img, NULL, dd, &nd, NULL, &pd);
        camera_measure(&r.m, img2, NULL, dw, &nw, NULL, &pw);
        for (int i = 0; i < nd; i++) {
            int t = camera_bundle_find(&r.bundle, dd[i].id);
            int w = -1;
            for (int j = 0; j < nw; j++)
                if (dw[j].id == dd[i].id)
                    w = j;
            if (t < 0 || w < 0)
                continue;
            hil_vec3_t X[4];
            for (int j = 0; j < 4; j++)
                X[j] = camera_tag_corner_M(&r.bundle.tag[t], j);
            double uv[8];
            camera_project_points_cv(&r.K, T, X, 4, uv);
            /* every tag the pipeline keeps: those cut by the border (a corner
             * off by pixels in both images alike) are gone (camera_gate_border) */
            for (int j = 0; j < 4; j++) {
                sse_d += pow(dd[i].c[j][0] - uv[2 * j], 2) + pow(dd[i].c[j][1] - uv[2 * j + 1], 2);
                sse_w += pow(dw[w].c[j][0] - uv[2 * j], 2) + pow(dw[w].c[j][1] - uv[2 * j + 1], 2);
                sse_dw += pow(dd[i].c[j][0] - dw[w].c[j][0], 2) + pow(dd[i].c[j][1] - dw[w].c[j][1], 2);
                cnt++;
                double ru = (uv[2 * j] - r.K.cx) / r.K.fx, rv = (uv[2 * j + 1] - r.K.cy) / r.K.fy;
                far_px = fmax(far_px, hypot(ru, rv) * r.K.fx);
            }
            double u0 = (uv[0] - r.K.cx) / r.K.cx, v0 = (uv[1] - r.K.cy) / r.K.cy;
            corner_tags += fabs(u0) > 0.6 && fabs(v0) > 0.6;
        }
    }
    double rd = sqrt(sse_d / cnt), rw = sqrt(sse_w / cnt), rdw = sqrt(sse_dw / cnt);
    printf("direct vs warp over 12 frames, %d corners (out to %.0f px from the centre, %d tags near an image "
           "corner): direct %.4f px RMS, warp %.4f px RMS against cv::projectPoints, direct - warp %.4f px RMS\n",
           cnt, far_px, corner_tags, rd, rw, rdw);
    ck_assert_int_ge(cnt, 150);
    ck_assert_int_ge(corner_tags, 2);
    ck_assert_double_le(rd, 0.06);
    ck_assert_double_le(rw, 0.1);
    ck_assert_double_le(rdw, 0.1);
    free(img2);
    camera_sim_destroy(warp);
    rig_close(&r);
}
END_TEST

typedef struct cell {
    double max_dp, max_dphi;     /* m, rad: worst single-frame error */
    double bias_p, bias_phi;     /* worst per-geometry mean error */
    double spread_p, spread_phi; /* RMS about the per-geometry means */
    double range_scale;          /* mean (|p| - |p_true|) / |p_true| */
    double rms_px;
    int n_ok, n;
} cell_t;

START_TEST(test_accuracy_table)
{
    rig_t r;
    rig_open(&r, 1);
    ck_assert_int_eq(r.sensor.noise, 1);
    rng_seed(2016);
    hil_rand_t noise;
    hil_rand_seed(&noise, 99, 12);
    const double dist[] = {0.2, 0.3, 0.5, 0.8, 1.1, 1.5};
    const double ang[] = {0, 10, 20, 30, 40};
    enum { ND = 6, NA = 5, NG = 2, NS = 2 };
    cell_t cells[ND][NA];
    memset(cells, 0, sizeof cells);
    for (int di = 0; di < ND; di++)
        for (int ai = 0; ai < NA; ai++) {
            cell_t *c = &cells[di][ai];
            double ss_p = 0, ss_phi = 0, rs = 0, px = 0;
            int nss = 0;
            for (int g = 0; g < NG; g++) {
                hil_xform_t T =
                    view(dist[di], ang[ai] * M_PI / 180, M_PI * rnd(), 0.3 * rnd(), 0.01 * rnd(), 0.01 * rnd());
                ck_assert_int_eq(camera_sim_render(r.sim, T), 0);
                hil_vec3_t e_p[NS], e_phi[NS], m_p = hil_v3_zero(), m_phi = hil_v3_zero();
                for (int s = 0; s < NS; s++) {
                    camera_sim_distort(r.sim, r.img);
                    camera_noise_apply(&r.sensor, r.img, r.K.width * r.K.height, &noise);
                    camera_detection_t det[CAMERA_MAX_DETECTIONS];
                    int n, dropped;
                    camera_pose_t pose;
                    int st = camera_measure(&r.m, r.img, NULL, det, &n, &dropped, &pose);
                    c->n++;
                    ck_assert_msg(st == CAMERA_OK, "d %.2f a %.0f: status %d (%d tags)", dist[di], ang[ai], st,
                                  pose.n_tags);
                    c->n_ok++;
                    pose_error(pose.T_CM, T, &e_phi[s], &e_p[s]);
                    m_p = hil_v3_add(m_p, hil_v3_scale(e_p[s], 1.0 / NS));
                    m_phi = hil_v3_add(m_phi, hil_v3_scale(e_phi[s], 1.0 / NS));
                    c->max_dp = fmax(c->max_dp, hil_v3_norm(e_p[s]));
                    c->max_dphi = fmax(c->max_dphi, hil_v3_norm(e_phi[s]));
                    rs += (hil_v3_norm(pose.T_CM.p) - hil_v3_norm(T.p)) / hil_v3_norm(T.p);
                    px += pose.reproj_rms_px;
                }
                c->bias_p = fmax(c->bias_p, hil_v3_norm(m_p));
                c->bias_phi = fmax(c->bias_phi, hil_v3_norm(m_phi));
                for (int s = 0; s < NS; s++) {
                    ss_p += pow(hil_v3_norm(hil_v3_sub(e_p[s], m_p)), 2);
                    ss_phi += pow(hil_v3_norm(hil_v3_sub(e_phi[s], m_phi)), 2);
                    nss++;
                }
            }
            c->spread_p = sqrt(ss_p / (nss - NG));
            c->spread_phi = sqrt(ss_phi / (nss - NG));
            c->range_scale = rs / c->n;
            c->rms_px = px / c->n;
        }

    GString *t = g_string_new("");
    g_string_append_printf(t,
                           "| distance m | view deg | max pos err mm | max att err deg | pos bias mm | pos spread mm "
                           "| att bias deg | att spread deg | range scale %% | reproj px |\n");
    g_string_append(t, "|---|---|---|---|---|---|---|---|---|---|\n");
    for (int di = 0; di < ND; di++)
        for (int ai = 0; ai < NA; ai++) {
            const cell_t *c = &cells[di][ai];
            g_string_append_printf(t, "| %.1f | %.0f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %+.3f | %.3f |\n",
                                   dist[di], ang[ai], c->max_dp * 1e3, c->max_dphi * 180 / M_PI, c->bias_p * 1e3,
                                   c->spread_p * 1e3, c->bias_phi * 180 / M_PI, c->spread_phi * 180 / M_PI,
                                   c->range_scale * 100, c->rms_px);
        }
    printf("%s", t->str);
    const char *out = getenv("HIL_CAMERA_TABLE");
    if (out && *out)
        g_file_set_contents(out, t->str, -1, NULL);
    g_string_free(t, TRUE);

    for (int di = 0; di < ND; di++)
        for (int ai = 0; ai < NA; ai++) {
            const cell_t *c = &cells[di][ai];
            double lim_p = dist[di] <= 0.5 ? 0.3e-3 : 1e-3, lim_phi = (dist[di] <= 0.5 ? 0.1 : 1.0) * M_PI / 180;
            ck_assert_msg(c->max_dp <= lim_p, "d %.1f a %.0f: position error %.3f mm", dist[di], ang[ai],
                          c->max_dp * 1e3);
            ck_assert_msg(c->max_dphi <= lim_phi, "d %.1f a %.0f: attitude error %.3f deg", dist[di], ang[ai],
                          c->max_dphi * 180 / M_PI);
        }
    rig_close(&r);
}
END_TEST

/* The border gate's rule on made-up detections: an axis-aligned 80 px tag
 * (cell 10 px: margin sqrt(2) 10 + 1 = 15.1 px) kept exactly at its margin
 * from each side of a box, dropped 0.1 px nearer, outside, or with a NaN
 * corner; the kept ones compacted in order and the dropped ones counted. */
START_TEST(test_border_gate_rule)
{
    const double L = 80, m = M_SQRT2 * L / 8 + 1;
    const int x0 = 100, y0 = 50, x1 = 400, y1 = 300;
    /* top-left corner of the tag's square at (u, v); corners in camera_tag_corner_M()'s order */
    const struct {
        double u, v;
        int keep;
    } c[] = {
        {x0 + m, y0 + m, 1},
        {x1 - 1 - m - L, y1 - 1 - m - L, 1},
        {x0 + m - 0.1, 200, 0},
        {200, y0 + m - 0.1, 0},
        {x1 - 1 - m - L + 0.1, 200, 0},
        {200, y1 - 1 - m - L + 0.1, 0},
        {x0 - 30, 200, 0},
        {200, 200, 1},
        {NAN, 200, 0},
    };
    const int n = (int)(sizeof c / sizeof c[0]);
    camera_detection_t det[16];
    for (int i = 0; i < n; i++) {
        det[i] = (camera_detection_t){.id = i};
        const double du[4] = {0, L, L, 0}, dv[4] = {L, L, 0, 0};
        for (int j = 0; j < 4; j++) {
            det[i].c[j][0] = c[i].u + du[j];
            det[i].c[j][1] = c[i].v + dv[j];
        }
        if (!isnan(c[i].u))
            ck_assert_double_eq_tol(camera_border_margin_px(&det[i], 0), m, 1e-9);
    }
    int rejected = 2, kept = camera_gate_border(x0, y0, x1, y1, det, n, &rejected);
    int want = 0;
    for (int i = 0; i < n; i++)
        if (c[i].keep)
            ck_assert_int_eq(det[want++].id, i);
    ck_assert_int_eq(kept, want);
    ck_assert_int_eq(rejected, 2 + n - want);
    /* the profile stays inside the white cell: it never sets the margin */
    for (double e = 8; e < 400; e *= 1.3)
        ck_assert_double_lt(camera_refine_profile_px(e), M_SQRT2 * e / 8);
}
END_TEST

/* Tags cut by the image border (camera_gate_border). Seeded random views at
 * 0.3-1.0 m, 0-30 deg, the camera turned so that the bundle's centre lands
 * near an image edge or corner: part of the bundle out of the view. On the
 * noise-free image (1) every accepted tag's white border, projected from
 * the truth, is inside the image, (2) its corners agree with
 * cv::projectPoints to 0.3 px, while the same detections without the gate
 * include corners several px off (the defect the gate removes), and (3) on
 * the noisy image a pose from two or more tags is OK within 1 mm / 1 deg,
 * one tag is OK within the same bounds or AMBIGUOUS, none is NO_DETECTION. */
START_TEST(test_border_cut_tags_not_used)
{
    rig_t r;
    rig_open(&r, 1);
    hil_rand_t noise;
    hil_rand_seed(&noise, 29, 12);
    rng_seed(2026);
    camera_detector_t *raw = camera_detector_create(&r.det_cfg);
    camera_measurer_t roi = r.m;
    roi.roi = 1;
    const int W = r.K.width, H = r.K.height;
    double worst_gated = 0, worst_ungated = 0, worst_dp = 0, worst_dphi = 0;
    int cut_frames = 0, n_rejected = 0, n_accepted = 0, by_tags[6] = {0}, lost_cut = 0;
    const int N = 48;
    for (int k = 0; k < N; k++) {
        double d = 0.3 + 0.7 * fabs(rnd());
        /* one tag's centre at (u0, v0), between 0.2 and 1.0 of its size in
         * px inside an image edge (k % 4) or corner (k % 8 >= 4): from its
         * black square cut to wholly in. An outer tag on the side of that
         * edge, so that the rest of the bundle is in the view; every sixth
         * view the centre tag (its neighbours partly out), every sixth one on
         * the far side (the rest out: one tag or none). */
        int side = k % 4, at_corner = k % 8 >= 4;
        double sx = side == 0 ? 1 : side == 2 ? -1 : 0, sy = side == 1 ? 1 : side == 3 ? -1 : 0;
        if (at_corner) {
            sx = side < 2 ? 1 : -1;
            sy = side % 2 ? 1 : -1;
        }
        int cand[CAMERA_MAX_TAGS], nc = 0, centre = 0, flip = k % 6 == 2 ? -1 : 1;
        for (int t = 0; t < r.bundle.n; t++) {
            const camera_tag_t *c = &r.bundle.tag[t];
            if (c->x == 0 && c->y == 0)
                centre = t;
            else if ((sx == 0 || c->x * sx * flip > 0) && (sy == 0 || c->y * sy * flip > 0))
                cand[nc++] = t;
        }
        ck_assert_int_gt(nc, 0);
        const camera_tag_t *tg = &r.bundle.tag[k % 6 == 5 ? centre : cand[(int)(nc * fabs(rnd())) % nc]];
        hil_xform_t T = view(d, 30 * M_PI / 180 * fabs(rnd()), M_PI * rnd(), 0.3 * rnd(), tg->x, tg->y);
        double s_px = tg->size * r.K.fx / d;
        double u0 = sx > 0   ? W - 1 - s_px * (0.6 + 0.4 * rnd())
                    : sx < 0 ? s_px * (0.6 + 0.4 * rnd())
                             : r.K.cx + 0.3 * r.K.cx * rnd();
        double v0 = sy > 0   ? H - 1 - s_px * (0.6 + 0.4 * rnd())
                    : sy < 0 ? s_px * (0.6 + 0.4 * rnd())
                             : r.K.cy + 0.3 * r.K.cy * rnd();
        /* turn the camera so that the tag's centre, on the optical axis, is seen along (u0, v0) */
        hil_vec3_t ray = hil_v3_normalize(hil_v3((u0 - r.K.cx) / r.K.fx, (v0 - r.K.cy) / r.K.fy, 1));
        hil_vec3_t axis = hil_v3_normalize(hil_v3(-ray.y, ray.x, 0));
        hil_mat3_t Rt = hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(axis, acos(ray.z))));
        T = hil_xform(hil_m3_mul(Rt, T.R), hil_m3_mul_v(Rt, T.p));
        ck_assert_int_eq(camera_sim_image(r.sim, T, r.img), 0);

        /* the pipeline's detections: gated */
        camera_detection_t det[CAMERA_MAX_DETECTIONS];
        int n, dropped;
        camera_pose_t pose;
        camera_measure(&r.m, r.img, NULL, det, &n, &dropped, &pose);
        for (int i = 0; i < n; i++) {
            int t = camera_bundle_find(&r.bundle, det[i].id);
            ck_assert_int_ge(t, 0);
            camera_tag_t white = r.bundle.tag[t];
            white.size *= 10.0 / 8.0;
            hil_vec3_t X[4];
            for (int j = 0; j < 4; j++) {
                double u, v;
                ck_assert_int_eq(camera_project(&r.K, hil_xform_apply(T, camera_tag_corner_M(&white, j)), &u, &v), 0);
                /* (1) the tag's white border is in the image */
                ck_assert_msg(u >= 0 && v >= 0 && u <= W - 1 && v <= H - 1,
                              "view %d: tag %d accepted, its white border's corner %d at (%.1f, %.1f) px", k, det[i].id,
                              j, u, v);
                X[j] = camera_tag_corner_M(&r.bundle.tag[t], j);
            }
            double uv[8];
            camera_project_points_cv(&r.K, T, X, 4, uv);
            for (int j = 0; j < 4; j++)
                worst_gated = fmax(worst_gated, hypot(det[i].c[j][0] - uv[2 * j], det[i].c[j][1] - uv[2 * j + 1]));
        }
        n_accepted += n;
        /* with the region of interest from the true pose, as hil-camera runs:
         * the same tags (a tag cut by the region is no more used than one cut
         * by the image) */
        camera_detection_t det_roi[CAMERA_MAX_DETECTIONS];
        int n_roi;
        camera_measure(&roi, r.img, &T, det_roi, &n_roi, NULL, &pose);
        ck_assert_msg(n_roi == n, "view %d: %d tags in the region, %d in the image", k, n_roi, n);
        for (int i = 0; i < n; i++)
            ck_assert_int_eq(det_roi[i].id, det[i].id);

        /* the same detections without the gate */
        camera_detection_t all[CAMERA_MAX_DETECTIONS];
        int na = camera_detect(raw, r.img, W, H, W, all, CAMERA_MAX_DETECTIONS, NULL);
        camera_refine_corners(&r.K, r.img, W, all, na, 1.5);
        int cut = 0;
        for (int i = 0; i < na; i++) {
            int t = camera_bundle_find(&r.bundle, all[i].id);
            if (t < 0)
                continue;
            hil_vec3_t X[4];
            for (int j = 0; j < 4; j++)
                X[j] = camera_tag_corner_M(&r.bundle.tag[t], j);
            double uv[8];
            camera_project_points_cv(&r.K, T, X, 4, uv);
            for (int j = 0; j < 4; j++)
                worst_ungated = fmax(worst_ungated, hypot(all[i].c[j][0] - uv[2 * j], all[i].c[j][1] - uv[2 * j + 1]));
        }
        cut = na - camera_gate_border(0, 0, W, H, all, na, NULL);
        cut_frames += cut > 0;
        n_rejected += cut;
        ck_assert_int_ge(dropped, cut);

        /* (3) the pose from what remains, with noise */
        camera_noise_apply(&r.sensor, r.img, W * H, &noise);
        int st = camera_measure(&r.m, r.img, NULL, det, &n, NULL, &pose);
        by_tags[pose.n_tags <= 5 ? pose.n_tags : 5]++;
        if (pose.n_tags == 0) {
            ck_assert_int_eq(st, CAMERA_NO_DETECTION);
            lost_cut += cut > 0;
        } else if (pose.n_tags == 1)
            ck_assert_msg(st == CAMERA_OK || st == CAMERA_AMBIGUOUS, "view %d: one tag, status %d", k, st);
        else
            ck_assert_msg(st == CAMERA_OK, "view %d: %d tags, status %d", k, pose.n_tags, st);
        if (st == CAMERA_OK) {
            hil_vec3_t phi, dp;
            pose_error(pose.T_CM, T, &phi, &dp);
            ck_assert_msg(hil_v3_norm(dp) <= 1e-3 && hil_v3_norm(phi) <= M_PI / 180,
                          "view %d at %.2f m, %d tags: %.3f mm, %.3f deg", k, d, pose.n_tags, hil_v3_norm(dp) * 1e3,
                          hil_v3_norm(phi) * 180 / M_PI);
            worst_dp = fmax(worst_dp, hil_v3_norm(dp));
            worst_dphi = fmax(worst_dphi, hil_v3_norm(phi));
        }
    }
    printf("border-cut views: %d of %d with tags rejected (%d rejected, %d accepted); worst corner against "
           "cv::projectPoints: accepted %.3f px, without the gate %.3f px; poses from 0..5 tags: %d %d %d %d %d %d, "
           "worst OK pose %.3f mm, %.3f deg; %d views NO_DETECTION with only cut tags found\n",
           cut_frames, N, n_rejected, n_accepted, worst_gated, worst_ungated, by_tags[0], by_tags[1], by_tags[2],
           by_tags[3], by_tags[4], by_tags[5], worst_dp * 1e3, worst_dphi * 180 / M_PI, lost_cut);
    /* (2) */
    ck_assert_double_le(worst_gated, 0.3);
    /* the views do cut tags, and the cut ones would have been wrong */
    ck_assert_int_ge(cut_frames, N / 4);
    ck_assert_double_ge(worst_ungated, 3.0);
    /* partial bundles are posed, not only whole ones or none */
    ck_assert_int_ge(by_tags[2] + by_tags[3] + by_tags[4], N / 8);
    /* and frames whose only tags were cut are lost, not posed from them */
    ck_assert_int_ge(lost_cut, 1);
    camera_detector_destroy(raw);
    rig_close(&r);
}
END_TEST

START_TEST(test_loss_and_recovery)
{
    rig_t r;
    rig_open(&r, 1);
    hil_rand_t noise;
    hil_rand_seed(&noise, 5, 12);
    /* Slide the bundle sideways out of the view at 0.5 m and back, with
     * the region of interest from the last OK pose, as hil-camera runs. */
    r.m.roi = 1;
    hil_xform_t last;
    int have_last = 0;
    int seen_lost = 0, ok_after = 0, ok_before = 0;
    for (int k = 0; k <= 40; k++) {
        double x = 0.6 * (k <= 20 ? k / 20.0 : (40 - k) / 20.0);
        hil_xform_t T = hil_xform(hil_m3_identity(), hil_v3(x, 0.02, 0.5));
        ck_assert_int_eq(camera_sim_image(r.sim, T, r.img), 0);
        camera_noise_apply(&r.sensor, r.img, r.K.width * r.K.height, &noise);
        camera_detection_t det[CAMERA_MAX_DETECTIONS];
        int n, dropped;
        camera_pose_t pose;
        int st = camera_measure(&r.m, r.img, have_last ? &last : NULL, det, &n, &dropped, &pose);
        if (st == CAMERA_OK) {
            last = pose.T_CM;
            have_last = 1;
        }
        if (x >= 0.55)
            ck_assert_int_eq(st, CAMERA_NO_DETECTION);
        if (st == CAMERA_NO_DETECTION) {
            seen_lost = 1;
            ck_assert_int_eq(pose.n_tags, 0);
        }
        if (st == CAMERA_OK) {
            hil_vec3_t phi, dp;
            pose_error(pose.T_CM, T, &phi, &dp);
            /* no bogus pose: every OK one is within the paper's bound */
            ck_assert_double_le(hil_v3_norm(dp), 1e-3);
            ck_assert_double_le(hil_v3_norm(phi), M_PI / 180);
            if (seen_lost)
                ok_after++;
            else
                ok_before++;
        }
    }
    ck_assert(seen_lost);
    ck_assert_int_ge(ok_before, 5);
    ck_assert_int_ge(ok_after, 5);
    /* an empty (all background) image: lost */
    memset(r.img, 60, (size_t)r.K.width * (size_t)r.K.height);
    camera_detection_t det[CAMERA_MAX_DETECTIONS];
    int n;
    camera_pose_t pose;
    ck_assert_int_eq(camera_measure(&r.m, r.img, NULL, det, &n, NULL, &pose), CAMERA_NO_DETECTION);
    rig_close(&r);
}
END_TEST

/* Motion blur (camera_sim_image_blur): seeded random lateral motions of
 * 4-8 px over the exposure at 0.4-0.9 m, with a little rotation. One slice
 * is the still image at mid-exposure, byte for byte; 16 slices smear the
 * edges (at least twice the still image's pixels away from the scene's levels)
 * and still give an OK pose at the mid-exposure pose, within 1 mm / 1 deg
 * and nearer it than a quarter of the travel. */
START_TEST(test_motion_blur_located_at_mid_exposure)
{
    rig_t r;
    rig_open(&r, 1);
    hil_rand_t noise;
    hil_rand_seed(&noise, 17, 12);
    rng_seed(1383);
    uint8_t *still = malloc((size_t)r.K.width * (size_t)r.K.height);
    const size_t np = (size_t)r.K.width * (size_t)r.K.height;
    /* a pixel "on an edge": more than 12 DN from each of the scene's three levels */
    const int lv[3] = {(int)lround(r.scene.black * 255), (int)lround(r.scene.background * 255),
                       (int)lround(r.scene.white * 255)};
    for (int k = 0; k < 4; k++) {
        double d = 0.4 + 0.5 * fabs(rnd()), travel_px = 6 + 2 * rnd(), dir = M_PI * rnd();
        double dx = travel_px * d / r.K.fx;
        hil_xform_t mid = view(d, 0.4 * fabs(rnd()), M_PI * rnd(), 0.3 * rnd(), 0.01 * rnd(), 0.01 * rnd());
        hil_vec3_t half = hil_v3(0.5 * dx * cos(dir), 0.5 * dx * sin(dir), 0.1 * dx * rnd());
        hil_xform_t t0 = {mid.R, hil_v3_sub(mid.p, half)}, t1 = {mid.R, hil_v3_add(mid.p, half)};
        /* one slice: the still image at mid-exposure (pure translation, so
         * the mid pose is the mean of the two) */
        ck_assert_int_eq(camera_sim_image(r.sim, mid, still), 0);
        ck_assert_int_eq(camera_sim_image_blur(r.sim, t0, t1, 1, r.img), 0);
        ck_assert_int_eq(memcmp(still, r.img, np), 0);
        /* now with a rotation as well: 0.5 deg about a random axis over the exposure */
        hil_vec3_t w = hil_v3_scale(hil_v3(rnd(), rnd(), rnd()), 0.25 * M_PI / 180);
        t0.R = hil_m3_mul(mid.R, hil_quat_to_mat3(hil_quat_exp(hil_v3_scale(w, -1))));
        t1.R = hil_m3_mul(mid.R, hil_quat_to_mat3(hil_quat_exp(w)));
        ck_assert_int_eq(camera_sim_image_blur(r.sim, t0, t1, 16, r.img), 0);
        long n_still = 0, n_blur = 0;
        for (size_t i = 0; i < np; i++) {
            int es = 1, eb = 1;
            for (int j = 0; j < 3; j++) {
                es = es && abs(still[i] - lv[j]) > 12;
                eb = eb && abs(r.img[i] - lv[j]) > 12;
            }
            n_still += es;
            n_blur += eb;
        }
        ck_assert_msg(n_blur >= 2 * n_still, "motion %d: %ld edge pixels blurred, %ld still", k, n_blur, n_still);
        camera_noise_apply(&r.sensor, r.img, (int)np, &noise);
        camera_detection_t det[CAMERA_MAX_DETECTIONS];
        int n;
        camera_pose_t pose;
        ck_assert_int_eq(camera_measure(&r.m, r.img, NULL, det, &n, NULL, &pose), CAMERA_OK);
        ck_assert_int_eq(pose.n_tags, r.bundle.n);
        hil_vec3_t phi, dp;
        pose_error(pose.T_CM, mid, &phi, &dp);
        printf("motion blur %d: %.1f px at %.2f m, %.2f mm travel: pose %.3f mm, %.3f deg from mid-exposure\n", k,
               travel_px, d, 2 * hil_v3_norm(half) * 1e3, hil_v3_norm(dp) * 1e3, hil_v3_norm(phi) * 180 / M_PI);
        ck_assert_double_le(hil_v3_norm(dp), 1e-3);
        ck_assert_double_le(hil_v3_norm(phi), M_PI / 180);
        ck_assert_double_lt(hil_v3_norm(dp), 0.25 * 2 * hil_v3_norm(half));
    }
    ck_assert_int_eq(camera_sim_image_blur(r.sim, hil_xform_identity(), hil_xform_identity(), 0, r.img), -1);
    free(still);
    rig_close(&r);
}
END_TEST

START_TEST(test_single_tag_ambiguity_and_continuity)
{
    rig_t s;
    rig_open(&s, 0);
    /* One small tag: IPPE_SQUARE gives two solutions. With the threshold
     * above any ratio every view is ambiguous; a prior near the truth must
     * pick the right solution, a prior far from both must not pick any. */
    s.bundle =
        (camera_bundle_t){.n = 1, .tag = {{.id = 4, .size = 0.04, .x = 0, .y = 0}}, .plate_w = 0.1, .plate_h = 0.1};
    s.pose_cfg.min_ambiguity = 1e4;
    GError *err = NULL;
    s.sim = camera_sim_create(&s.K, &s.bundle, &s.scene, &err);
    ck_assert_ptr_nonnull(s.sim);
    s.img = malloc((size_t)s.K.width * (size_t)s.K.height);
    s.m = (camera_measurer_t){&s.K, &s.bundle, &s.det_cfg, &s.pose_cfg, camera_detector_create(&s.det_cfg), 0};
    hil_rand_t noise;
    hil_rand_seed(&noise, 3, 12);
    rng_seed(44);
    for (int k = 0; k < 6; k++) {
        hil_xform_t T = view(0.6 + 0.15 * k, (10 + 5 * k) * M_PI / 180, M_PI * rnd(), 0, 0, 0);
        ck_assert_int_eq(camera_sim_image(s.sim, T, s.img), 0);
        camera_noise_apply(&s.sensor, s.img, s.K.width * s.K.height, &noise);
        camera_detection_t det[CAMERA_MAX_DETECTIONS];
        int n;
        camera_pose_t pose;
        ck_assert_int_eq(camera_measure(&s.m, s.img, NULL, det, &n, NULL, &pose), CAMERA_AMBIGUOUS);
        ck_assert_int_eq(pose.n_tags, 1);
        ck_assert_int_eq(pose.n_tag_poses, 1);
        ck_assert_double_ge(pose.ambiguity, 1.0);
        /* the two solutions differ: the flip about the line of sight */
        ck_assert_double_gt(hil_v3_norm(hil_quat_log(hil_mat3_to_quat(
                                hil_m3_mul(pose.tag_pose[0].T_CT[0].R, hil_m3_transpose(pose.tag_pose[0].T_CT[1].R))))),
                            0.02);
        hil_xform_t prior = T;
        prior.R = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3(0.01, -0.01, 0))), T.R);
        ck_assert_int_eq(camera_measure(&s.m, s.img, &prior, det, &n, NULL, &pose), CAMERA_OK);
        hil_vec3_t phi, dp;
        pose_error(pose.T_CM, T, &phi, &dp);
        ck_assert_double_lt(hil_v3_norm(phi), 2 * M_PI / 180);
        hil_xform_t far = T;
        far.R = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3(0, 0, M_PI / 2))), T.R);
        ck_assert_int_eq(camera_measure(&s.m, s.img, &far, det, &n, NULL, &pose), CAMERA_AMBIGUOUS);
    }
    rig_close(&s);
}
END_TEST

START_TEST(test_noise_statistics_and_seed)
{
    rig_t r;
    rig_open(&r, 0);
    const int n = 200000;
    uint8_t *a = malloc((size_t)n), *b = malloc((size_t)n);
    const int level = 200;
    hil_rand_t r1, r2;
    hil_rand_seed(&r1, 1, 12);
    hil_rand_seed(&r2, 1, 12);
    memset(a, level, (size_t)n);
    memset(b, level, (size_t)n);
    camera_noise_apply(&r.sensor, a, n, &r1);
    camera_noise_apply(&r.sensor, b, n, &r2);
    ck_assert_int_eq(memcmp(a, b, (size_t)n), 0);
    hil_rand_seed(&r2, 2, 12);
    memset(b, level, (size_t)n);
    camera_noise_apply(&r.sensor, b, n, &r2);
    ck_assert_int_ne(memcmp(a, b, (size_t)n), 0);
    /* mean and spread at seeded random levels against the sensor model
     * (shot + read noise, plus 1/12 DN^2 of quantisation), away from the
     * clipping at 0 and 255 */
    rng_seed(5);
    for (int t = 0; t < 8; t++) {
        const int lv = t == 0 ? level : 40 + (int)(90 * (1 + rnd()));
        memset(a, lv, (size_t)n);
        camera_noise_apply(&r.sensor, a, n, &r1);
        double s = 0, ss = 0;
        for (int k = 0; k < n; k++) {
            s += a[k];
            ss += (double)a[k] * a[k];
        }
        double mean = s / n, sd = sqrt(ss / n - mean * mean);
        double e = lv * r.sensor.full_well_e / 255.0;
        double want = sqrt(e + r.sensor.read_noise_e * r.sensor.read_noise_e) * 255.0 / r.sensor.full_well_e;
        want = sqrt(want * want + 1.0 / 12.0); /* + quantisation */
        ck_assert_msg(fabs(mean - lv) < 0.05, "level %d: mean %.3f", lv, mean);
        ck_assert_msg(fabs(sd / want - 1) < 0.02, "level %d: sd %.3f, model %.3f", lv, sd, want);
    }
    free(a);
    free(b);
    rig_close(&r);
}
END_TEST

/* Load text as a config of the given kind; returns the error message (g_free) or NULL. */
static char *load_error(const char *text, int bundle)
{
    char *path = NULL;
    int fd = g_file_open_tmp("camcfg-XXXXXX.ini", &path, NULL);
    ck_assert_int_ge(fd, 0);
    ck_assert(g_file_set_contents(path, text, -1, NULL));
    close(fd);
    GError *err = NULL;
    hil_config_t *c = hil_config_load(path, &err);
    ck_assert_ptr_nonnull(c);
    int rc;
    if (bundle) {
        camera_bundle_t b;
        rc = camera_bundle_load(c, &b, &err);
    } else {
        camera_intrinsics_t K;
        rc = camera_intrinsics_load(c, &K, &err);
    }
    char *msg = rc ? g_strdup(err->message) : NULL;
    g_clear_error(&err);
    hil_config_destroy(c);
    g_unlink(path);
    g_free(path);
    return msg;
}

START_TEST(test_config_errors_are_one_line)
{
    const char *good_cam = "[camera]\nwidth = 1280\nheight = 960\nfx = 1000\nfy = 1000\ncx = 639.5\ncy = 479.5\n"
                           "k1 = -0.05\nk2 = 0.01\np1 = 0\np2 = 0\n";
    char *m = load_error(good_cam, 0);
    ck_assert_ptr_null(m);
    const struct {
        const char *text;
        int bundle;
        const char *want;
    } bad[] = {
        {"[camera]\nwidth = 1280\nheight = 960\nfx = -3\nfy = 1000\ncx = 639.5\ncy = 479.5\nk1 = 0\nk2 = 0\np1 = 0\np2 "
         "= 0\n",
         0, ":4: [camera] fx:"},
        {"[camera]\nwidth = 1280\nheight = 960\nfx = 1000\nfy = 1000\ncx = 2000\ncy = 479.5\nk1 = 0\nk2 = 0\np1 = "
         "0\np2 = 0\n",
         0, ":6: [camera] cx:"},
        {"[camera]\nwidth = 1280\nheight = 960\nfx = 1000\nfy = 1000\ncx = 639.5\ncy = 479.5\nk1 = -0.9\nk2 = 0\np1 = "
         "0\np2 = 0\n",
         0, ":8: [camera] k1: expected distortion"},
        {"[bundle]\nplate_w = 0.3\nplate_h = 0.3\n", 1, ":1: [tag0]: expected at least one tag"},
        {"[bundle]\nplate_w = 0.3\nplate_h = 0.3\n[tag0]\nid = 1\nsize = 0.05\ncenter = 0; 0\n[tag1]\nid = 2\nsize = "
         "0.05\n"
         "center = 0.06; 0\n",
         1, ":11: [tag1] center: expected a tag that does not overlap"},
        {"[bundle]\nplate_w = 0.3\nplate_h = 0.3\n[tag0]\nid = 1\nsize = 0.05\ncenter = 0; 0\n[tag1]\nid = 1\nsize = "
         "0.05\n"
         "center = 0.1; 0\n",
         1, ":9: [tag1] id: expected an id no other tag"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        m = load_error(bad[i].text, bad[i].bundle);
        ck_assert_msg(m != NULL, "case %zu accepted", i);
        ck_assert_msg(strstr(m, bad[i].want) != NULL, "case %zu: '%s' lacks '%s'", i, m, bad[i].want);
        ck_assert_ptr_null(strchr(m, '\n'));
        g_free(m);
    }
}
END_TEST

START_TEST(test_roi_matches_full_frame)
{
    rig_t r;
    rig_open(&r, 1);
    hil_rand_t noise;
    hil_rand_seed(&noise, 21, 12);
    rng_seed(77);
    camera_measurer_t roi = r.m;
    roi.roi = 1;
    for (int k = 0; k < 8; k++) {
        double d = 0.3 + 1.2 * k / 7.0;
        hil_xform_t T = view(d, 0.5 * fabs(rnd()), M_PI * rnd(), 0.3 * rnd(), 0.02 * rnd(), 0.02 * rnd());
        ck_assert_int_eq(camera_sim_image(r.sim, T, r.img), 0);
        camera_noise_apply(&r.sensor, r.img, r.K.width * r.K.height, &noise);
        /* a prior as old as a frame: 1 cm and 2 deg off */
        hil_xform_t prior = T;
        prior.p = hil_v3_add(T.p, hil_v3(0.01 * rnd(), 0.01 * rnd(), 0.01 * rnd()));
        prior.R = hil_m3_mul(hil_quat_to_mat3(hil_quat_exp(hil_v3(0.035 * rnd(), 0.035 * rnd(), 0.035 * rnd()))), T.R);
        camera_detection_t det[CAMERA_MAX_DETECTIONS];
        int n1, n2;
        camera_pose_t full, part;
        ck_assert_int_eq(camera_measure(&r.m, r.img, &prior, det, &n1, NULL, &full), CAMERA_OK);
        ck_assert_int_eq(camera_measure(&roi, r.img, &prior, det, &n2, NULL, &part), CAMERA_OK);
        ck_assert_int_eq(part.n_tags, full.n_tags);
        /* AprilTag seeds the refinement a little differently in the region: the
         * same pose within the noise (spread 0.001-0.05 mm) */
        ck_assert_double_lt(hil_v3_norm(hil_v3_sub(part.T_CM.p, full.T_CM.p)), 1e-4);
        /* a prior far off: the region misses, the whole image is searched */
        hil_xform_t off = T;
        off.p = hil_v3_add(T.p, hil_v3(0.15, 0.1, 0));
        ck_assert_int_eq(camera_measure(&roi, r.img, &off, det, &n2, NULL, &part), CAMERA_OK);
        ck_assert_int_eq(part.n_tags, full.n_tags);
    }
    rig_close(&r);
}
END_TEST

int main(void)
{
    setenv("LP_NUM_THREADS", "1", 0);
    Suite *s = suite_create("camera");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, test_distortion_matches_opencv);
    tcase_add_test(tc, test_projection_consistency);
    tcase_add_test(tc, test_direct_render_matches_warp);
    tcase_add_test(tc, test_accuracy_table);
    tcase_add_test(tc, test_border_gate_rule);
    tcase_add_test(tc, test_border_cut_tags_not_used);
    tcase_add_test(tc, test_loss_and_recovery);
    tcase_add_test(tc, test_roi_matches_full_frame);
    tcase_add_test(tc, test_motion_blur_located_at_mid_exposure);
    tcase_add_test(tc, test_single_tag_ambiguity_and_continuity);
    tcase_add_test(tc, test_noise_statistics_and_seed);
    tcase_add_test(tc, test_config_errors_are_one_line);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
