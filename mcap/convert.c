/* The converter (mcap.h): each log event's LCM message as JSON on its
 * channel's topic, schemas and channels announced on first use, and the
 * scene's messages (mcap/scene.c) of the types it is made from. */
#include <stdlib.h>
#include <string.h>

#include "common/hil_msg.h"
#include "hil/hil_json.h"
#include "hil/hil_msgtypes.h"
#include "mcap/mcap_internal.h"

struct mcap_conv {
    mcap_scene_cfg_t cfg;
    mcap_sink_t sink;
    GHashTable *schemas;  /* schema name -> id */
    GHashTable *channels; /* "topic\nschema id\nencoding" -> id */
    int n_schemas, n_channels;
    GString *json;
    void *msg;
    size_t msg_cap;
    mcap_conv_stats_t st;
    int failed; /* the sink refused: nothing more is written */
};

mcap_conv_t *mcap_conv_create(const mcap_scene_cfg_t *cfg, const mcap_sink_t *sink)
{
    mcap_conv_t *c = g_new0(mcap_conv_t, 1);
    c->cfg = *cfg;
    c->sink = *sink;
    c->schemas = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    c->channels = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    c->json = g_string_sized_new(4096);
    return c;
}

void mcap_conv_destroy(mcap_conv_t *c)
{
    if (!c)
        return;
    g_hash_table_destroy(c->schemas);
    g_hash_table_destroy(c->channels);
    g_string_free(c->json, TRUE);
    g_free(c->msg);
    g_free(c);
}

const mcap_scene_cfg_t *mcap_conv_cfg(const mcap_conv_t *c) { return &c->cfg; }

void mcap_conv_stats(const mcap_conv_t *c, mcap_conv_stats_t *out)
{
    *out = c->st;
    out->channels = c->n_channels;
}

/* The id of schema name (0: none), announced to the sink on first use. */
static int schema_id(mcap_conv_t *c, const char *name, const char *schema)
{
    if (!name)
        return 0;
    gpointer v = g_hash_table_lookup(c->schemas, name);
    if (v)
        return GPOINTER_TO_INT(v);
    int id = ++c->n_schemas;
    if (c->sink.schema(c->sink.user, id, name, "jsonschema", schema, strlen(schema)) != 0)
        return -1;
    g_hash_table_insert(c->schemas, g_strdup(name), GINT_TO_POINTER(id));
    return id;
}

static int channel_id(mcap_conv_t *c, const char *topic, int sid, const char *encoding)
{
    g_autofree char *key = g_strdup_printf("%s\n%d\n%s", topic, sid, encoding);
    gpointer v = g_hash_table_lookup(c->channels, key);
    if (v)
        return GPOINTER_TO_INT(v);
    int id = ++c->n_channels;
    if (c->sink.channel(c->sink.user, id, sid, topic, encoding) != 0)
        return -1;
    g_hash_table_insert(c->channels, g_steal_pointer(&key), GINT_TO_POINTER(id));
    return id;
}

static int emit(mcap_conv_t *c, const char *topic, const char *schema_name, const char *schema, const char *encoding,
                const void *data, size_t len, int64_t log_ns, int64_t publish_ns, uint32_t seq)
{
    if (c->failed)
        return -1;
    int sid = schema_id(c, schema_name, schema);
    int cid = sid < 0 ? -1 : channel_id(c, topic, sid, encoding);
    if (cid < 0 || c->sink.message(c->sink.user, cid, seq, log_ns, publish_ns, data, len) != 0) {
        c->failed = 1;
        return -1;
    }
    return 0;
}

int mcap_emit_foxglove(mcap_conv_t *c, const char *topic, const char *schema_name, const GString *json, int64_t log_ns,
                       int64_t publish_ns, uint32_t seq)
{
    const char *schema = mcap_foxglove_schema(schema_name);
    if (!schema)
        return -1;
    c->st.scene++;
    c->st.json_bytes += (int64_t)json->len;
    return emit(c, topic, schema_name, schema, "json", json->str, json->len, log_ns, publish_ns, seq);
}

int mcap_conv_event(mcap_conv_t *c, const char *channel, const void *data, int32_t len, int64_t log_us)
{
    int64_t log_ns = log_us > 0 ? log_us * 1000 : 0;
    hil_msg_peek_t pk;
    const hil_json_type_t *jt = NULL;
    int decoded = 0;
    if (len >= 0 && hil_msg_peek(data, (size_t)len, &pk) == 0 && (jt = hil_json_find(pk.type->name)) != NULL) {
        if (pk.type->size > c->msg_cap) {
            c->msg_cap = pk.type->size;
            c->msg = g_realloc(c->msg, c->msg_cap);
        }
        decoded = hil_msg_decode(pk.type, data, len, c->msg) == 0;
    }
    c->st.messages++;
    if (!decoded) {
        /* not a project type, or damaged: kept as its LCM bytes */
        c->st.raw++;
        return emit(c, channel, NULL, NULL, "lcm", data, len > 0 ? (size_t)len : 0, log_ns, log_ns, 0);
    }
    /* MCAP's times are unsigned: a stamp before 0 (a camera frame whose
     * mid-exposure precedes the run's start) is 0 there, kept in the JSON */
    int64_t pub_ns = pk.utime > 0 ? pk.utime * 1000 : 0;
    uint32_t seq = (uint32_t)pk.seq;
    g_string_truncate(c->json, 0);
    jt->write(c->json, c->msg);
    c->st.json_bytes += (int64_t)c->json->len;
    int rc = emit(c, channel, jt->schema_name, jt->schema, "json", c->json->str, c->json->len, log_ns, pub_ns, seq);
    if (rc == 0 && pk.type == &hil_msgtype_hil_plant_truth_t)
        rc = mcap_scene_truth(c, c->msg, log_ns);
    else if (rc == 0 && pk.type == &hil_msgtype_hil_rig_state_t)
        rc = mcap_scene_rig(c, c->msg, log_ns);
    else if (rc == 0 && pk.type == &hil_msgtype_hil_camera_image_t)
        rc = mcap_scene_image(c, c->msg, log_ns);
    pk.type->decode_cleanup(c->msg);
    return rc;
}
