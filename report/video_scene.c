/* hil-report --video's views (report/video.h): the run's configs they
 * draw beyond the log, each view's camera, and the space scene and the rig
 * as boxes whose faces are the camera's own rectangles (camera/render_gl.h)
 * through a pinhole camera outside the scene, into the current OSMesa
 * context (video.c makes it, with a depth buffer). */
#include "report/report_internal.h"
#include "report/video_scene.h"

#include <string.h>

#include "common/hil_config.h"
#include "common/hil_model.h"

#define VIEW_NEAR_M 0.05
#define VIEW_ELEVATION_RAD (25.0 * M_PI / 180.0)
#define VIEW_HFOV_RAD (50.0 * M_PI / 180.0)

/* ---- the run's configs: what the views draw beyond the log ---- */

static int cmp_names(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* The first .ini under dir (depth <= 2, names sorted) with both groups
 * (as hil-mcap finds the run's robot and rig.ini). */
static char *find_ini(const char *dir, int depth, const char *g1, const char *g2)
{
    g_autoptr(GDir) d = g_dir_open(dir, 0, NULL);
    if (!d)
        return NULL;
    g_autoptr(GPtrArray) names = g_ptr_array_new_with_free_func(g_free);
    for (const char *n; (n = g_dir_read_name(d)) != NULL;)
        g_ptr_array_add(names, g_strdup(n));
    g_ptr_array_sort(names, cmp_names);
    char *found = NULL;
    for (int pass = 0; pass < 2 && !found; pass++)
        for (guint i = 0; i < names->len && !found; i++) {
            g_autofree char *p = g_build_filename(dir, (const char *)names->pdata[i], NULL);
            if (pass == 0 && g_str_has_suffix(p, ".ini") && g_file_test(p, G_FILE_TEST_IS_REGULAR)) {
                g_autoptr(GKeyFile) kf = g_key_file_new();
                if (g_key_file_load_from_file(kf, p, G_KEY_FILE_NONE, NULL) && g_key_file_has_group(kf, g1) &&
                    g_key_file_has_group(kf, g2))
                    found = g_steal_pointer(&p);
            } else if (pass == 1 && depth > 0 && g_file_test(p, G_FILE_TEST_IS_DIR))
                found = find_ini(p, depth - 1, g1, g2);
        }
    return found;
}

/* The robot and rig.ini under run_dir (NULL: none), the target's G and the
 * bundle from the report's scene. 0, or -1 (said on stderr) for a file
 * that is there and wrong. */
int video_cfg_load(const report_t *r, const char *run_dir, video_cfg_t *c)
{
    memset(c, 0, sizeof *c);
    c->target_size = 1.0;
    if (r->scene.have_capture) {
        c->have_target = 1;
        c->T_TG = r->scene.T_TG;
        c->target_size = 2 * hil_v3_norm(r->scene.T_TG.p);
    }
    c->have_bundle = r->scene.have_bundle;
    c->bundle = r->scene.bundle;
    if (!run_dir)
        return 0;
    g_autoptr(GError) err = NULL;
    g_autofree char *robot = find_ini(run_dir, 2, "robot", "link1"), *rig = find_ini(run_dir, 2, "robot_a", "robot_b");
    if (robot) {
        if (hil_robot_load(robot, &c->robot, &err) != 0)
            goto fail;
        c->have_robot = 1;
    }
    if (rig) {
        hil_config_t *k = hil_config_load(rig, &err);
        hil_vec3_t pa, pb;
        hil_quat_t qa, qb;
        int bad = !k || hil_config_get_vec3(k, "robot_a", "p_Lb", &pa, &err) ||
                  hil_config_get_unit_quat(k, "robot_a", "q_Lb", &qa, &err) ||
                  hil_config_get_vec3(k, "robot_b", "p_Lb", &pb, &err) ||
                  hil_config_get_unit_quat(k, "robot_b", "q_Lb", &qb, &err);
        hil_config_destroy(k);
        if (bad)
            goto fail;
        c->have_rig = 1;
        c->T_LA = hil_xform(hil_quat_to_mat3(qa), pa);
        c->T_LB = hil_xform(hil_quat_to_mat3(qb), pb);
    }
    return 0;
fail:
    fprintf(stderr, "hil-report: --video: %s\n", err ? err->message : "config error");
    return -1;
}

/* ---- the views ---- */

/* The ball of radius rad about p into b. */
void video_bounds_add(video_bounds_t *b, hil_vec3_t p, double rad)
{
    if (!hil_v3_isfinite(p))
        return;
    hil_vec3_t lo = hil_v3(p.x - rad, p.y - rad, p.z - rad), hi = hil_v3(p.x + rad, p.y + rad, p.z + rad);
    if (!b->n++) {
        b->lo = lo, b->hi = hi;
        return;
    }
    b->lo = hil_v3(fmin(b->lo.x, lo.x), fmin(b->lo.y, lo.y), fmin(b->lo.z, lo.z));
    b->hi = hil_v3(fmax(b->hi.x, hi.x), fmax(b->hi.y, hi.y), fmax(b->hi.z, hi.z));
}

/* The view's camera: looking at the centre of b from across the line
 * `across` (its side, VIEW_ELEVATION_RAD above the plane normal to up), at
 * the distance where b's bounding sphere fits the narrower field of view. */
void video_view_fit(video_view_t *v, const video_bounds_t *b, hil_vec3_t across, hil_vec3_t up)
{
    double f = 0.5 * v->w / tan(0.5 * VIEW_HFOV_RAD);
    v->P = (camera_intrinsics_t){
        .width = v->w, .height = v->h, .fx = f, .fy = f, .cx = 0.5 * (v->w - 1), .cy = 0.5 * (v->h - 1)};
    hil_vec3_t c = b->n ? hil_v3_scale(hil_v3_add(b->lo, b->hi), 0.5) : hil_v3_zero();
    double rad = b->n ? fmax(0.5 * hil_v3_norm(hil_v3_sub(b->hi, b->lo)), 0.1) : 1.0;
    double dist = rad / sin(atan(0.5 * fmin(v->w, v->h) / f));
    hil_vec3_t side = hil_v3_cross(across, up);
    if (!(hil_v3_norm(side) > 1e-6 * hil_v3_norm(across)))
        side = hil_v3_cross(fabs(up.x) < 0.9 ? hil_v3(1, 0, 0) : hil_v3(0, 1, 0), up);
    side = hil_v3_normalize(side);
    hil_vec3_t eye = hil_v3_add(c, hil_v3_scale(hil_v3_add(hil_v3_scale(side, cos(VIEW_ELEVATION_RAD)),
                                                           hil_v3_scale(up, sin(VIEW_ELEVATION_RAD))),
                                                dist));
    /* OpenCV's camera axes: z_C to the centre, x_C right, y_C down */
    hil_vec3_t z = hil_v3_normalize(hil_v3_sub(c, eye)), x = hil_v3_normalize(hil_v3_cross(z, up));
    hil_vec3_t y = hil_v3_cross(z, x);
    v->T_WC = hil_xform(hil_m3_from_cols(x, y, z), eye);
    v->T_CW = hil_xform_inverse(v->T_WC);
    camera_gl_view_init(&v->gl, &v->P, VIEW_NEAR_M);
}

/* A box of edges size centred at c_B in frame B (T_WB), each face a
 * rectangle of the camera's (camera_gl_rect()), lit from above-left of the
 * view: a shade of rgb by the angle of its normal to the light. */
static void draw_box(video_view_t *v, hil_xform_t T_WB, hil_vec3_t c_B, hil_vec3_t size, const float rgb[3])
{
    static const hil_vec3_t e[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    const hil_vec3_t light_C = hil_v3_normalize(hil_v3(-0.35, -0.6, -1.0));
    hil_xform_t T_CB = hil_xform_mul(v->T_CW, T_WB);
    double h[3] = {0.5 * size.x, 0.5 * size.y, 0.5 * size.z};
    for (int a = 0; a < 3; a++)
        for (int s = -1; s <= 1; s += 2) {
            int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
            /* the face's frame F: x_F, y_F along the face, z_F its axis */
            hil_xform_t T_BF = hil_xform(hil_m3_from_cols(e[a1], e[a2], e[a]), c_B);
            hil_vec3_t n_C = hil_m3_mul_v(T_CB.R, hil_v3_scale(e[a], s));
            double lit = 0.4 + 0.6 * fmax(0.0, hil_v3_dot(n_C, light_C));
            glColor3f((GLfloat)(rgb[0] * lit), (GLfloat)(rgb[1] * lit), (GLfloat)(rgb[2] * lit));
            camera_gl_rect(&v->gl, hil_xform_mul(T_CB, T_BF), -h[a1], -h[a2], h[a1], h[a2], s * h[a], 1.0);
        }
}

/* A link from p0 to p1 (in W) as a box thick x thick across. */
static void draw_link(video_view_t *v, hil_vec3_t p0, hil_vec3_t p1, double thick, const float rgb[3])
{
    hil_vec3_t d = hil_v3_sub(p1, p0);
    double len = hil_v3_norm(d);
    if (!(len > 1e-6))
        return;
    hil_vec3_t x = hil_v3_scale(d, 1 / len);
    hil_vec3_t y = hil_v3_normalize(hil_v3_cross(x, fabs(x.z) < 0.9 ? hil_v3(0, 0, 1) : hil_v3(1, 0, 0)));
    hil_xform_t T_WK = hil_xform(hil_m3_from_cols(x, y, hil_v3_cross(x, y)), hil_v3_scale(hil_v3_add(p0, p1), 0.5));
    draw_box(v, T_WK, hil_v3_zero(), hil_v3(len, thick, thick), rgb);
}

/* Colours (linear 0..1): as hil-mcap's scene, the target green so that a
 * test can tell it from everything else. */
static const float kCarrier[3] = {0.80f, 0.62f, 0.20f}, kTarget[3] = {0.35f, 0.85f, 0.45f},
                   kTag[3] = {0.03f, 0.03f, 0.03f}, kWhite[3] = {0.92f, 0.92f, 0.92f}, kArm[3] = {0.20f, 0.45f, 0.90f},
                   kTool[3] = {0.90f, 0.30f, 0.20f}, kRobot[3] = {0.95f, 0.55f, 0.10f}, kCam[3] = {0.25f, 0.25f, 0.28f},
                   kFloor[3] = {0.30f, 0.31f, 0.33f};

hil_xform_t video_xform_of(const double q[4], const double p[3])
{
    return hil_xform(hil_quat_to_mat3(hil_quat_normalize(hil_quat_load(q))), hil_v3_load(p));
}

/* The carrier's box edges: the robot's, else 2 m (as hil-mcap's scene). */
hil_vec3_t video_carrier_size(const video_cfg_t *c) { return c->have_robot ? c->robot.size_B : hil_v3(2, 2, 2); }

void video_draw_space(video_view_t *v, const video_cfg_t *c, const hil_plant_truth_t *m)
{
    hil_xform_t T_IB = video_xform_of(m->q_IB, m->r0_I), T_IT = video_xform_of(m->q_IT, m->rt_I);
    draw_box(v, T_IB, hil_v3_zero(), video_carrier_size(c), kCarrier);
    double ts = c->target_size;
    draw_box(v, T_IT, hil_v3_zero(), hil_v3(ts, ts, ts), kTarget);
    if (c->have_target) /* the tag's face is the y-z plane of G, x_G out of the target */
        draw_box(v, hil_xform_mul(T_IT, c->T_TG), hil_v3(0.0025, 0, 0), hil_v3(0.005, 0.25, 0.25), kTag);
    draw_box(v, video_xform_of(m->q_IE, m->pe_I), hil_v3_zero(), hil_v3(0.08, 0.08, 0.08), kTool);
    hil_kin_t kin;
    if (c->have_robot && hil_kin_compute(&c->robot, T_IB.R, T_IB.p, m->theta, &kin) == 0)
        for (int i = 1; i <= kin.n; i++) /* joint 1 .. n, then the end-effector (Eq. 1) */
            draw_link(v, kin.p[i], kin.p[i + 1], 0.06, kArm);
}

void video_draw_rig(video_view_t *v, const video_cfg_t *c, const hil_rig_state_t *m, double floor_z,
                    const video_bounds_t *b)
{
    hil_vec3_t lo = b->lo, hi = b->hi;
    hil_vec3_t floor_c = hil_v3(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), floor_z - 0.01);
    draw_box(v, hil_xform_identity(), floor_c, hil_v3(1.2 * (hi.x - lo.x), 1.2 * (hi.y - lo.y), 0.02), kFloor);
    hil_xform_t T_LC = video_xform_of(m->q_LC, m->p_LC), T_LM = video_xform_of(m->q_LM, m->p_LM);
    if (c->have_rig) {
        /* each robot: its base, and a link from it to the flange's load
         * (RIG_STATE has the end poses, not the joints) */
        const hil_xform_t *base[2] = {&c->T_LA, &c->T_LB};
        hil_vec3_t end[2] = {T_LC.p, T_LM.p};
        for (int k = 0; k < 2; k++) {
            draw_box(v, *base[k], hil_v3(0, 0, 0.2), hil_v3(0.4, 0.4, 0.4), kRobot);
            draw_link(v, hil_xform_apply(*base[k], hil_v3(0, 0, 0.4)), end[k], 0.12, kRobot);
        }
    }
    draw_box(v, T_LC, hil_v3(0, 0, -0.05), hil_v3(0.06, 0.06, 0.10), kCam);
    /* the mockup: its plate behind the tag plane (+z_M), the tags' black squares on it */
    double pw = c->have_bundle ? c->bundle.plate_w : 0.3, ph = c->have_bundle ? c->bundle.plate_h : 0.3;
    draw_box(v, T_LM, hil_v3(0, 0, 0.005), hil_v3(pw, ph, 0.01), kWhite);
    for (int i = 0; c->have_bundle && i < c->bundle.n; i++) {
        const camera_tag_t *tg = &c->bundle.tag[i];
        draw_box(v, T_LM, hil_v3(tg->x, tg->y, -0.0005), hil_v3(tg->size, tg->size, 0.001), kTag);
    }
}
