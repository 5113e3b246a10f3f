/* Foxglove's JSON Schemas of the scene's message types, written from
 * Foxglove's public schema definitions (docs.foxglove.dev, "Message
 * schemas"; the same definitions are published as JSON Schema files):
 * timestamps {sec, nsec}, quaternions {x, y, z, w}, bytes base64. Foxglove
 * recognises a channel by the schema's name ("foxglove.SceneUpdate"); the
 * schema text names the fields for its message-path editor. SceneEntity's
 * triangle and model primitives, which the scene does not use, are given
 * as arrays of objects. */
#include <string.h>

#include "mcap/mcap.h"

#define TIME_                                                                                                          \
    "{\"type\":\"object\",\"title\":\"time\",\"properties\":{\"sec\":{\"type\":\"integer\",\"minimum\":0},"            \
    "\"nsec\":{\"type\":\"integer\",\"minimum\":0,\"maximum\":999999999}}}"
#define DURATION_                                                                                                      \
    "{\"type\":\"object\",\"title\":\"duration\",\"properties\":{\"sec\":{\"type\":\"integer\"},"                      \
    "\"nsec\":{\"type\":\"integer\",\"minimum\":0,\"maximum\":999999999}}}"
#define NUM_ "{\"type\":\"number\"}"
#define VEC3_                                                                                                          \
    "{\"title\":\"foxglove.Vector3\",\"type\":\"object\",\"properties\":{\"x\":" NUM_ ",\"y\":" NUM_ ",\"z\":" NUM_ "}}"
#define POINT3_                                                                                                        \
    "{\"title\":\"foxglove.Point3\",\"type\":\"object\",\"properties\":{\"x\":" NUM_ ",\"y\":" NUM_ ",\"z\":" NUM_ "}" \
    "}"
#define QUAT_                                                                                                          \
    "{\"title\":\"foxglove.Quaternion\",\"type\":\"object\",\"properties\":{\"x\":" NUM_ ",\"y\":" NUM_ ",\"z\":" NUM_ \
    ",\"w\":" NUM_ "}}"
#define COLOR_                                                                                                         \
    "{\"title\":\"foxglove.Color\",\"type\":\"object\",\"properties\":{\"r\":" NUM_ ",\"g\":" NUM_ ",\"b\":" NUM_      \
    ",\"a\":" NUM_ "}}"
#define POSE_                                                                                                          \
    "{\"title\":\"foxglove.Pose\",\"type\":\"object\",\"properties\":{\"position\":" VEC3_ ",\"orientation\":" QUAT_   \
    "}}"
#define STR_ "{\"type\":\"string\"}"
#define BOOL_ "{\"type\":\"boolean\"}"
#define ARR_(x) "{\"type\":\"array\",\"items\":" x "}"

#define FRAME_TRANSFORM_                                                                                               \
    "{\"title\":\"foxglove.FrameTransform\",\"type\":\"object\",\"properties\":{\"timestamp\":" TIME_                  \
    ",\"parent_frame_id\":" STR_ ",\"child_frame_id\":" STR_ ",\"translation\":" VEC3_ ",\"rotation\":" QUAT_ "}}"

#define ARROW_                                                                                                         \
    "{\"title\":\"foxglove.ArrowPrimitive\",\"type\":\"object\",\"properties\":{\"pose\":" POSE_                       \
    ",\"shaft_length\":" NUM_ ",\"shaft_diameter\":" NUM_ ",\"head_length\":" NUM_ ",\"head_diameter\":" NUM_          \
    ",\"color\":" COLOR_ "}}"
#define CUBE_                                                                                                          \
    "{\"title\":\"foxglove.CubePrimitive\",\"type\":\"object\",\"properties\":{\"pose\":" POSE_ ",\"size\":" VEC3_     \
    ",\"color\":" COLOR_ "}}"
#define SPHERE_                                                                                                        \
    "{\"title\":\"foxglove.SpherePrimitive\",\"type\":\"object\",\"properties\":{\"pose\":" POSE_ ",\"size\":" VEC3_   \
    ",\"color\":" COLOR_ "}}"
#define CYLINDER_                                                                                                      \
    "{\"title\":\"foxglove.CylinderPrimitive\",\"type\":\"object\",\"properties\":{\"pose\":" POSE_ ",\"size\":" VEC3_ \
    ",\"bottom_scale\":" NUM_ ",\"top_scale\":" NUM_ ",\"color\":" COLOR_ "}}"
#define LINE_                                                                                                          \
    "{\"title\":\"foxglove.LinePrimitive\",\"type\":\"object\",\"properties\":{\"type\":{\"title\":"                   \
    "\"foxglove.LineType\",\"oneOf\":[{\"title\":\"LINE_STRIP\",\"const\":0},{\"title\":\"LINE_LOOP\",\"const\":1},"   \
    "{\"title\":\"LINE_LIST\",\"const\":2}]},\"pose\":" POSE_ ",\"thickness\":" NUM_ ",\"scale_invariant\":" BOOL_     \
    ",\"points\":" ARR_(POINT3_) ",\"color\":" COLOR_ ",\"colors\":" ARR_(COLOR_) ",\"indices\":" ARR_(                \
        "{\"type\":\"integer\",\"minimum\":0}") "}}"
#define TEXT_                                                                                                          \
    "{\"title\":\"foxglove.TextPrimitive\",\"type\":\"object\",\"properties\":{\"pose\":" POSE_                        \
    ",\"billboard\":" BOOL_ ",\"font_size\":" NUM_ ",\"scale_invariant\":" BOOL_ ",\"color\":" COLOR_                  \
    ",\"text\":" STR_ "}}"
#define KV_                                                                                                            \
    "{\"title\":\"foxglove.KeyValuePair\",\"type\":\"object\",\"properties\":{\"key\":" STR_ ",\"value\":" STR_ "}}"
#define ENTITY_                                                                                                                                                  \
    "{\"title\":\"foxglove.SceneEntity\",\"type\":\"object\",\"properties\":{\"timestamp\":" TIME_                                                               \
    ",\"frame_id\":" STR_ ",\"id\":" STR_ ",\"lifetime\":" DURATION_ ",\"frame_locked\":" BOOL_                                                                  \
    ",\"metadata\":" ARR_(KV_) ",\"arrows\":" ARR_(ARROW_) ",\"cubes\":" ARR_(CUBE_) ",\"spheres\":" ARR_(                                                       \
        SPHERE_) ",\"cylinders\":" ARR_(CYLINDER_) ",\"lines\":" ARR_(LINE_) ",\"triangles\":" ARR_("{\"type\":"                                                 \
                                                                                                    "\"object\"}") ","                                           \
                                                                                                                   "\"texts\":" ARR_(TEXT_) ",\"models\":" ARR_( \
                                                                                                                       "{\"type\":\"object\"}") "}}"
#define DELETION_                                                                                                      \
    "{\"title\":\"foxglove.SceneEntityDeletion\",\"type\":\"object\",\"properties\":{\"timestamp\":" TIME_             \
    ",\"type\":{\"title\":\"foxglove.SceneEntityDeletionType\",\"oneOf\":[{\"title\":\"MATCHING_ID\",\"const\":0},"    \
    "{\"title\":\"ALL\",\"const\":1}]},\"id\":" STR_ "}}"

static const struct {
    const char *name, *schema;
} kSchemas[] = {
    {"foxglove.FrameTransforms",
     "{\"title\":\"foxglove.FrameTransforms\",\"description\":\"An array of "
     "FrameTransform messages\",\"type\":\"object\",\"properties\":{\"transforms\":" ARR_(FRAME_TRANSFORM_) "}}"},
    {"foxglove.SceneUpdate", "{\"title\":\"foxglove.SceneUpdate\",\"description\":\"An update to the entities "
                             "displayed in a 3D scene\",\"type\":\"object\",\"properties\":{\"deletions\":" ARR_(
                                 DELETION_) ",\"entities\":" ARR_(ENTITY_) "}}"},
    {"foxglove.RawImage",
     "{\"title\":\"foxglove.RawImage\",\"description\":\"A raw image\",\"type\":\"object\",\"properties\":{"
     "\"timestamp\":" TIME_ ",\"frame_id\":" STR_ ",\"width\":{\"type\":\"integer\",\"minimum\":0},\"height\":{"
     "\"type\":\"integer\",\"minimum\":0},\"encoding\":" STR_ ",\"step\":{\"type\":\"integer\",\"minimum\":0},"
     "\"data\":{\"type\":\"string\",\"contentEncoding\":\"base64\"}}}"},
    {"foxglove.CameraCalibration",
     "{\"title\":\"foxglove.CameraCalibration\",\"description\":\"Camera calibration parameters\",\"type\":"
     "\"object\",\"properties\":{\"timestamp\":" TIME_ ",\"frame_id\":" STR_ ",\"width\":{\"type\":\"integer\","
     "\"minimum\":0},\"height\":{\"type\":\"integer\",\"minimum\":0},\"distortion_model\":" STR_ ",\"D\":" ARR_(
         NUM_) ",\"K\":{\"type\":\"array\",\"items\":" NUM_ ",\"minItems\":9,\"maxItems\":9},\"R\":{\"type\":"
               "\"array\",\"items\":" NUM_ ",\"minItems\":9,\"maxItems\":9},\"P\":{\"type\":\"array\",\"items\":" NUM_
               ",\"minItems\":12,\"maxItems\":12}}}"},
    /* not Foxglove's: the scene's one derived series, Figure 7's errors from the truth */
    {"hil.fig7", "{\"title\":\"hil.fig7\",\"description\":\"Figure 7: G relative to E in I from PLANT_TRUTH "
                 "(Eq. 28, 29)\",\"type\":\"object\",\"properties\":{\"t_s\":{\"type\":\"number\",\"unit\":"
                 "\"s\"},\"dP_mm\":{\"type\":\"array\",\"items\":" NUM_ ",\"unit\":\"mm\"},\"dPhi_deg\":{"
                 "\"type\":\"array\",\"items\":" NUM_ ",\"unit\":\"deg\"},\"dP_norm_mm\":{\"type\":"
                 "\"number\",\"unit\":\"mm\"},\"dPhi_norm_deg\":{\"type\":\"number\",\"unit\":\"deg\"}}}"},
};

const char *mcap_foxglove_schema(const char *name)
{
    for (size_t i = 0; i < sizeof kSchemas / sizeof kSchemas[0]; i++)
        if (strcmp(kSchemas[i].name, name) == 0)
            return kSchemas[i].schema;
    return NULL;
}
