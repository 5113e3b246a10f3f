/* The rig's placement against the relative poses capture runs ask for
 * (docs/RIG.md, "Placement"): robot A's wrist (|q5|, the KR16's spherical
 * wrist is singular at q5 = 0), its joint-limit margins and Jacobian,
 * robot B's hold pose, the cell box and the tool-mockup clearance, over an
 * envelope of E-in-G poses (hold mode: G stays at T_LG0, E at
 * T_LG0 T_GE). Shared by tests/test_rig_place.c and bench/bench_rig_place.c.
 * Declarations; the bodies are tests/lib/rig_place.c (build/lib/libtesthelp.a,
 * linked by every test and benchmark). Uses tests/testrand.h's generator. */
#pragma once

#include <math.h>
#include <string.h>

#include "rig/rig.h"
#include "tests/testrand.h"

/* The envelope of E in G: E stands d in [0, d_max] m out along the approach
 * axis +x_G, off it laterally (y_G, z_G each) by up to lat0 + lat_per_m d,
 * turned against G by a rotation vector of length up to att_max rad in a
 * uniform direction. */
typedef struct place_env {
    double d_max, lat0, lat_per_m, att_max;
} place_env_t;

/* The envelope the shipped placement is designed for (docs/RIG.md,
 * "Placement"): the shipped scenarios start at d = 0.41..0.49 m, lateral
 * <= 0.14 m, turned 15 deg; the approach closes all three proportionally.
 * Up to 0.6 m, lateral 0.05 + 0.3 d (0.23 m at 0.6 m), 20 deg. */
extern const place_env_t PLACE_ENV;

/* What one placement gives for a set of E-in-G poses. Angles in rad. */
typedef struct place_eval {
    int n, unreachable;   /* poses evaluated; robot A cannot reach (within limits) */
    int flipped;          /* robot A's wrist on the other side of q5 = 0 than at capture */
    int box_out;          /* a flange, E or G outside the cell box shrunk by margin */
    int clear_out;        /* tool-mockup clearance below clearance_min + margin outside the corridor */
    double q5_min;        /* robot A: smallest |q5| */
    double limit_min;     /* robot A: smallest distance of a joint to its limit */
    int limit_joint;      /* which joint (0-based) */
    double sigma_min;     /* robot A: smallest singular value of the 6x6 Jacobian (flange twist, m and rad) */
    double q_cap[RIG_NJ]; /* robot A at the capture pose (E = G = T_LG0) */
    double qB[RIG_NJ];    /* robot B holding G at T_LG0 */
    double B_q5, B_limit; /* robot B: |q5| and the smallest joint margin there */
    int B_ok;             /* robot B reaches T_LG0 within its limits */
} place_eval_t;

/* Smallest singular value of the flange's geometric Jacobian (linear
 * velocity of the flange in m/s and angular velocity in rad/s per rad/s of
 * each joint, central differences), by Jacobi rotations on J^T J. */
double place_sigma_min(const rig_robot_t *r, const double q[RIG_NJ]);

void place_eval_init(const rig_config_t *cfg, place_eval_t *ev);

/* Robot A for E at T_LG0 T_GE (G at T_LG0, robot B at qB), on the branch of
 * the capture pose (the rig tracks continuously from the start pose). q_out
 * may be NULL. Returns 0 or -1 (not reachable within the limits). */
int place_eval_pose(const rig_config_t *cfg, place_eval_t *ev, hil_xform_t T_GE, double *q_out);

/* n seeded draws from the envelope, and the capture pose itself. */
void place_eval_env(const rig_config_t *cfg, const place_env_t *e, int n, uint64_t seed, place_eval_t *ev);

/* The placement before the shipped one (config/rig/rig.ini until
 * 2026-12): G 1.6 m in front of A at 1.1 m height facing it (x_G = -x_L),
 * robot B 2.9 m from A facing it, the tool straight out of A's flange, both
 * homes 0; 0.3; 1.3; 0; 0; 0. Its wrist is near q5 = 0 in the capture
 * geometry (docs/RIG.md, "Placement"). */
void place_previous(rig_config_t *cfg);
