/* Inside the converter (mcap/convert.c, mcap/scene.c): the emitter the
 * scene writes through and its JSON helpers. Not a public header. */
#pragma once

#include <glib.h>

#include "hil/hil_camera_image_t.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_state_t.h"
#include "mcap/mcap.h"

/* Write json (a whole message) on topic with Foxglove schema schema_name
 * (registered and announced on first use). 0, or -1 (the sink refused). */
int mcap_emit_foxglove(mcap_conv_t *c, const char *topic, const char *schema_name, const GString *json, int64_t log_ns,
                       int64_t publish_ns, uint32_t seq);

const mcap_scene_cfg_t *mcap_conv_cfg(const mcap_conv_t *c);

/* The scene's messages of one decoded message (mcap/scene.c). 0, or -1. */
int mcap_scene_truth(mcap_conv_t *c, const hil_plant_truth_t *m, int64_t log_ns);
int mcap_scene_rig(mcap_conv_t *c, const hil_rig_state_t *m, int64_t log_ns);
int mcap_scene_image(mcap_conv_t *c, const hil_camera_image_t *m, int64_t log_ns);
