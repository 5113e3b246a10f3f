/* hil-report --video's views (report/video_scene.c), for its frame loop
 * (report/video.c). Private to report/. */
#pragma once

#include "camera/render_gl.h"
#include "common/hil_robot.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_state_t.h"

typedef struct video_cfg {
    int have_robot; /* the arm's links from theta, the carrier's box */
    hil_robot_t robot;
    int have_target; /* the tag's frame G in T */
    hil_xform_t T_TG;
    double target_size; /* m, edge of the target's box: 2 |p_TG|, 1 m without a scenario (as hil-mcap's scene) */
    int have_rig;       /* robots A and B in L */
    hil_xform_t T_LA, T_LB;
    int have_bundle;
    camera_bundle_t bundle;
} video_cfg_t;

typedef struct bounds {
    hil_vec3_t lo, hi;
    int n;
} video_bounds_t;

typedef struct video_view {
    const char *name, *frame; /* "space" in I, "rig" in L */
    int x0, y0, w, h;         /* px, the view's rectangle in the video frame (row 0 on top) */
    camera_intrinsics_t P;    /* a pinhole */
    hil_xform_t T_WC, T_CW;   /* the view's camera in its world frame W (I or L) */
    camera_gl_view_t gl;
    float bg[3];
} video_view_t;

struct report;
/* The robot and rig.ini under run_dir (NULL: none; found as hil-mcap finds
 * them, by their groups), the target's G and the bundle from the report's
 * scene. 0, or -1 (said on stderr) for a file that is there and wrong. */
int video_cfg_load(const struct report *r, const char *run_dir, video_cfg_t *c);
/* The ball of radius rad (m) about p into b. */
void video_bounds_add(video_bounds_t *b, hil_vec3_t p, double rad);
/* The view's camera: looking at the centre of b from the side of the line
 * across, 25 deg above the plane normal to up, at the distance where b's
 * bounding sphere fits the narrower field of view (50 deg across). Then
 * v->gl is the camera's; the caller must camera_gl_view_free() it. */
void video_view_fit(video_view_t *v, const video_bounds_t *b, hil_vec3_t across, hil_vec3_t up);
/* The pose of attitude q (w,x,y,z) at p. */
hil_xform_t video_xform_of(const double q[4], const double p[3]);
/* The carrier's box edges: the robot's, else 2 m (as hil-mcap's scene). */
hil_vec3_t video_carrier_size(const video_cfg_t *c);
/* The space scene of one PLANT_TRUTH, in I. */
void video_draw_space(video_view_t *v, const video_cfg_t *c, const hil_plant_truth_t *m);
/* The rig of one RIG_STATE, in L, on a floor at floor_z under b. */
void video_draw_rig(video_view_t *v, const video_cfg_t *c, const hil_rig_state_t *m, double floor_z,
                    const video_bounds_t *b);
