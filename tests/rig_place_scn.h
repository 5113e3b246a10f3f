/* E in G at a shipped scenario's start (the plant's arm at [initial] theta,
 * the target at [target] r, q_IT, G at p_TG, q_TG) and along the controller's
 * identification manoeuvre D(t) (config/controller_ident.ini), for
 * tests/rig_place.h. The bodies: tests/lib/rig_place_scn.c. */
#pragma once

#include <glib.h>

#include "common/hil_model.h"
#include "common/hil_robot.h"
#include "controller/controller.h"

/* T_GE at t = 0 of scenario_path (robot_path: config/robot/table1.ini).
 * 0 or -1 with *err. */
int place_scenario_T_GE(const char *robot_path, const char *scenario_path, hil_xform_t *T_GE, GError **err);

/* The manoeuvre's desired E in G, D(t) = T_GD, at n instants over its duration. */
int place_manoeuvre_poses(const char *robot_path, const char *ctl_path, int n, hil_xform_t *T_GD, GError **err);
