/* A picture of the rig for an operator (docs/RIG.md, "Picture"): both
 * robots, A's tool and camera, B's mockup and tag bundle, and the cell, in
 * a side view (x-z) and a top view (x-y) of the lab, at chosen times of a
 * run, overlaid. Drawn with OpenCV (draw.cpp) behind this C header; the
 * geometry is computed in C (rig_draw_frame_fill() in rig.h) and handed
 * over as plain numbers. */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

#define RIG_DRAW_NARM 6 /* base, shoulder, elbow, wrist centre, flange, tool tip E (A) / G (B) */

typedef struct rig_draw_frame {
    double t;                        /* s, shown in the legend */
    double arm[2][RIG_DRAW_NARM][3]; /* m, in L */
    double cam[2][3];                /* m, camera C and C + 0.25 m along z_C */
    double tag[4][3];                /* m, corners of a 0.2 m square in the bundle plane */
} rig_draw_frame_t;

/* Write the PNG of n frames (1 to 8) with the cell box [box_min, box_max]
 * (m, L). 0, or -1 when n is out of range or OpenCV cannot write path. */
int rig_draw_png(const char *path, const double box_min[3], const double box_max[3], const rig_draw_frame_t *frames,
                 int n);

#ifdef __cplusplus
}
#endif
