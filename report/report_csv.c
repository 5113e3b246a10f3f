/* --csv (report_internal.h): a channel's messages as DIR/CHANNEL.csv, one
 * row per message, every field, through the writers generated from
 * lcmtypes/ by tools/gen-csv.sh (hil/hil_csv.h). */
#include "report/report_internal.h"

#include <errno.h>
#include <string.h>

#include "hil/hil_csv.h"

/* One open file per exported channel. */
typedef struct csv_out {
    char *channel;
    FILE *f;
    const hil_msg_type_t *type; /* of the channel's first message */
    long rows, skipped;
} csv_out_t;

struct report_csv {
    GPtrArray *outs; /* csv_out_t */
    char *dir;
};

static csv_out_t *csv_for(GPtrArray *outs, const char *channel)
{
    for (guint i = 0; i < outs->len; i++) {
        csv_out_t *o = g_ptr_array_index(outs, i);
        if (strcmp(o->channel, channel) == 0)
            return o;
    }
    return NULL;
}

static void csv_free(gpointer p)
{
    csv_out_t *o = p;
    if (o->f)
        fclose(o->f);
    g_free(o->channel);
    g_free(o);
}

report_csv_t *report_csv_create(char **channels, const char *dir)
{
    report_csv_t *c = g_new0(report_csv_t, 1);
    c->outs = g_ptr_array_new_with_free_func(csv_free);
    c->dir = g_strdup(dir);
    for (char **ch = channels; ch && *ch; ch++) {
        g_auto(GStrv) parts = g_strsplit(*ch, ",", -1);
        for (char **p = parts; *p; p++)
            if (**p && !csv_for(c->outs, *p)) {
                csv_out_t *o = g_new0(csv_out_t, 1);
                o->channel = g_strdup(*p);
                g_ptr_array_add(c->outs, o);
            }
    }
    return c;
}

void report_csv_destroy(report_csv_t *c)
{
    if (!c)
        return;
    g_ptr_array_free(c->outs, TRUE);
    g_free(c->dir);
    g_free(c);
}

void report_csv_add(report_csv_t *c, const char *channel, const hil_msg_type_t *type, const void *msg, int *rc)
{
    csv_out_t *o = csv_for(c->outs, channel);
    if (!o || *rc != REPORT_EXIT_OK)
        return;
    const hil_csv_type_t *w = hil_csv_find(type->name);
    if (!o->f && w) {
        o->type = type;
        char *file = g_strdup_printf("%s.csv", o->channel);
        char *path = g_build_filename(c->dir, file, NULL);
        o->f = fopen(path, "w");
        if (!o->f) {
            fprintf(stderr, "hil-report: cannot write %s: %s\n", path, strerror(errno));
            *rc = REPORT_EXIT_RUNTIME;
        } else {
            w->header(o->f);
        }
        g_free(path);
        g_free(file);
    }
    if (o->f && o->type == type) {
        w->row(o->f, msg);
        o->rows++;
    } else {
        o->skipped++;
    }
}

void report_csv_finish(report_csv_t *c, int *rc)
{
    for (guint i = 0; i < c->outs->len; i++) {
        csv_out_t *o = g_ptr_array_index(c->outs, i);
        if (!o->f && *rc != REPORT_EXIT_RUNTIME)
            fprintf(stderr, "hil-report: --csv %s: no decodable message on that channel\n", o->channel);
        else if (o->f && (ferror(o->f) || fclose(o->f) != 0)) {
            fprintf(stderr, "hil-report: cannot write %s.csv\n", o->channel);
            *rc = REPORT_EXIT_RUNTIME;
        }
        o->f = NULL;
    }
}
