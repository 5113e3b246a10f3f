/* A run's LCM log as MCAP records for Foxglove (hil-mcap, mcap/README.md):
 * every LCM channel as JSON with the schema tools/gen-json.sh generated
 * for its type, and a 3D scene in Foxglove's own schemas (foxglove.
 * FrameTransforms, SceneUpdate, RawImage, CameraCalibration) made from
 * PLANT_TRUTH, RIG_STATE and CAMERA_IMAGE.
 *
 * The core is pure: mcap_conv_event() takes one log event and hands the
 * records it makes to a sink (schemas and channels once, before their
 * first message); the file itself is written by the Foxglove SDK's MCAP
 * writer behind the sink (mcap_app.h: its Python package, fed
 * through a pipe). No LCM handle, no clock, no globals.
 *
 *   mcap_conv_t *c = mcap_conv_create(&scene, &sink);
 *   for each event: mcap_conv_event(c, ev.channel, ev.data, ev.datalen, ev.timestamp);
 *   mcap_conv_destroy(c);
 */
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "common/hil_math.h"
#include "common/hil_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Where the records go. Ids start at 1 and each is announced once, before
 * it is used. Each function returns 0, or -1 to stop the conversion. */
typedef struct mcap_sink {
    int (*schema)(void *user, int id, const char *name, const char *encoding, const void *data, size_t len);
    int (*channel)(void *user, int id, int schema_id, const char *topic, const char *encoding);
    /* log_ns: when the recorder took it (the log's timestamp); publish_ns:
     * the message's own utime; seq: the message's seq (low 32 bits) */
    int (*message)(void *user, int channel_id, uint32_t seq, int64_t log_ns, int64_t publish_ns, const void *data,
                   size_t len);
    void *user;
} mcap_sink_t;

/* What the scene needs beyond the log, from the run's config files
 * (mcap_app.c finds them); a part whose have_ flag is 0 is left out. */
typedef struct mcap_scene_cfg {
    int have_robot; /* the arm's links (joint positions from theta) and the carrier's box */
    hil_robot_t robot;
    int have_target; /* frame G in T (scenario [target] p_TG, q_TG) */
    hil_xform_t T_TG;
    int have_rig; /* robots A and B in the lab frame L (rig.ini [robot_a], [robot_b] p_Lb, q_Lb) */
    hil_xform_t T_LA, T_LB;
    int have_camera;                       /* CAMERA_IMAGE's calibration: the camera's intrinsics over image_scale */
    double fx, fy, cx, cy, k1, k2, p1, p2; /* px, of the full-size camera */
    int image_scale;                       /* CAMERA_IMAGE is the image averaged over scale x scale blocks */
    double target_size;                    /* m, edge of the target's box (2 |p_TG|, 1 m without a target) */
} mcap_scene_cfg_t;

/* Counts of a conversion. */
typedef struct mcap_conv_stats {
    int64_t messages;   /* LCM messages written (decoded as JSON or kept raw) */
    int64_t raw;        /* of them, not of a known type or not decodable: written as encoding "lcm" */
    int64_t scene;      /* Foxglove messages made for the scene */
    int channels;       /* MCAP channels */
    int64_t json_bytes; /* bytes of JSON handed to the sink */
} mcap_conv_stats_t;

typedef struct mcap_conv mcap_conv_t;

/* A converter writing into sink (copied; sink->user must outlive the
 * converter). cfg is copied. The caller must call mcap_conv_destroy(). */
mcap_conv_t *mcap_conv_create(const mcap_scene_cfg_t *cfg, const mcap_sink_t *sink);
void mcap_conv_destroy(mcap_conv_t *c);

/* One log event (channel, its data, the log's timestamp in us): its LCM
 * message on the channel's topic and, for PLANT_TRUTH, RIG_STATE and
 * CAMERA_IMAGE, the scene's messages. 0, or -1 when the sink refused. */
int mcap_conv_event(mcap_conv_t *c, const char *channel, const void *data, int32_t len, int64_t log_us);

void mcap_conv_stats(const mcap_conv_t *c, mcap_conv_stats_t *out);

/* The scene's topics. */
#define MCAP_TOPIC_TF "/tf"
#define MCAP_TOPIC_SPACE "/scene/space"
#define MCAP_TOPIC_RIG "/scene/rig"
#define MCAP_TOPIC_IMAGE "/camera/image"
#define MCAP_TOPIC_CALIB "/camera/calibration"
/* Figure 7's |Delta P|, |Delta Phi| from PLANT_TRUTH and the scenario's G (schema hil.fig7) */
#define MCAP_TOPIC_FIG7 "/fig7"

/* Foxglove's JSON Schema of one of its message types ("foxglove.SceneUpdate",
 * "foxglove.FrameTransforms", "foxglove.RawImage", "foxglove.CameraCalibration"),
 * or of the scene's "hil.fig7"; NULL for any other name (mcap_foxglove.c). */
const char *mcap_foxglove_schema(const char *name);

#ifdef __cplusplus
}
#endif
