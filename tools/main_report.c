/* hil-report: summary and figures of a recorded run (an lcm-logger log).
 *
 *   hil-report LOG [--out DIR] [--scenario FILE]
 *
 * Reads the log with LCM's eventlog API (its own timestamps, no bus), so the
 * report of a log is the same every time it is made.
 */
#include <errno.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <lcm/eventlog.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_node.h"
#include "tools/report.h"

/* Decode ev with type and hand it to add(); 1 if it decoded. */
static int feed(report_t *r, const lcm_eventlog_event_t *ev, const hil_msg_type_t *type,
                void (*add)(report_t *, const void *))
{
    void *msg = g_malloc0(type->size);
    int ok = type->decode(ev->data, 0, (int)ev->datalen, msg) >= 0;
    if (ok) {
        add(r, msg);
        type->decode_cleanup(msg);
    }
    g_free(msg);
    return ok;
}

/* Typed adders behind one signature. */
#define ADDER(fn, T)                                                                                                   \
    static void fn##_v(report_t *r, const void *m)                                                                     \
    {                                                                                                                  \
        fn(r, (const T *)m);                                                                                           \
    }
ADDER(report_add_truth, hil_plant_truth_t)
ADDER(report_add_joint_state, hil_joint_state_t)
ADDER(report_add_joint_cmd, hil_joint_cmd_t)
ADDER(report_add_gyro, hil_gyro_t)
ADDER(report_add_heartbeat, hil_heartbeat_t)
ADDER(report_add_controller, hil_controller_status_t)
ADDER(report_add_estimate, hil_mass_estimate_t)

static const struct {
    const char *channel;
    const hil_msg_type_t *type;
    void (*add)(report_t *, const void *);
} kChannels[] = {
    {"PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), report_add_truth_v},
    {"JOINT_STATE", HIL_MSG(hil_joint_state_t), report_add_joint_state_v},
    {"JOINT_CMD", HIL_MSG(hil_joint_cmd_t), report_add_joint_cmd_v},
    {"GYRO", HIL_MSG(hil_gyro_t), report_add_gyro_v},
    {"HEARTBEAT", HIL_MSG(hil_heartbeat_t), report_add_heartbeat_v},
    {"CONTROLLER_STATUS", HIL_MSG(hil_controller_status_t), report_add_controller_v},
    {"MASS_ESTIMATE", HIL_MSG(hil_mass_estimate_t), report_add_estimate_v},
};

/* The message's own utime (simulated time in lockstep), when the event is one
 * of the project's types: every type starts with int64_t utime, encoded
 * big-endian right after the 8-byte fingerprint. Else the log's time stamp. */
static int64_t event_utime(const lcm_eventlog_event_t *ev)
{
    if (ev->datalen < 16)
        return ev->timestamp;
    const uint8_t *b = ev->data;
    uint64_t hash = 0, t = 0;
    for (int i = 0; i < 8; i++) {
        hash = hash << 8 | b[i];
        t = t << 8 | b[8 + i];
    }
    for (int i = 0; i < hil_msgtypes_count; i++)
        if ((uint64_t)hil_msgtypes_all[i]->get_hash() == hash)
            return (int64_t)t;
    return ev->timestamp;
}

static int load_truth(report_t *r, const char *path)
{
    GError *err = NULL;
    hil_config_t *cfg = hil_config_load(path, &err);
    double m0, b0[3];
    if (!cfg || hil_config_get_double(cfg, "truth", "m0", &m0, &err) ||
        hil_config_get_doubles(cfg, "truth", "b0", b0, 3, &err)) {
        fprintf(stderr, "hil-report: %s\n", err->message);
        g_error_free(err);
        hil_config_destroy(cfg);
        return -1;
    }
    /* Only [truth] is read here: the rest of the scenario is the plant's. */
    report_set_truth(r, m0, b0);
    hil_config_destroy(cfg);
    return 0;
}

int main(int argc, char **argv)
{
    g_autofree char *out_dir = NULL;
    g_autofree char *scenario = NULL;
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out_dir, "write summary.txt and PNG figures into DIR", "DIR"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &scenario,
         "scenario file whose [truth] gives m0 and b0 for the estimation errors (Eq. 60)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("LOG - summary and figures of a recorded run");
    g_option_context_set_description(ctx, "LOG is an lcm-logger file. Prints the summary; with --out also writes\n"
                                          "DIR/summary.txt and the figures (joint rates, tracking, base rate,\n"
                                          "invariants, and the paper's Figures 7 and 8 when present).\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2) {
        fprintf(stderr, "hil-report: %s\n", err ? err->message : "expected exactly one LOG argument (see --help)");
        return 2;
    }

    lcm_eventlog_t *log = lcm_eventlog_create(argv[1], "r");
    if (!log) {
        fprintf(stderr, "hil-report: cannot open log %s: %s\n", argv[1], strerror(errno));
        return 2;
    }
    report_t *r = report_create();
    if (scenario && load_truth(r, scenario) != 0) {
        report_destroy(r);
        lcm_eventlog_destroy(log);
        return 2;
    }
    lcm_eventlog_event_t *ev;
    long events = 0;
    while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
        int decoded = 1;
        for (size_t i = 0; i < G_N_ELEMENTS(kChannels); i++)
            if (strcmp(ev->channel, kChannels[i].channel) == 0)
                decoded = feed(r, ev, kChannels[i].type, kChannels[i].add);
        report_count(r, ev->channel, event_utime(ev), decoded);
        lcm_eventlog_free_event(ev);
        events++;
    }
    lcm_eventlog_destroy(log);

    int rc = 0;
    printf("log: %s (%ld events)\n", argv[1], events);
    report_print_summary(r, stdout);
    if (out_dir) {
        if (g_mkdir_with_parents(out_dir, 0755) != 0) {
            fprintf(stderr, "hil-report: cannot create %s: %s\n", out_dir, strerror(errno));
            rc = 2;
        } else {
            char *path = g_build_filename(out_dir, "summary.txt", NULL);
            FILE *f = fopen(path, "w");
            if (f) {
                fprintf(f, "log: %s (%ld events)\n", argv[1], events);
                report_print_summary(r, f);
                fclose(f);
            } else {
                fprintf(stderr, "hil-report: cannot write %s: %s\n", path, strerror(errno));
                rc = 2;
            }
            g_free(path);
            int n = report_write_figures(r, out_dir);
            if (n < 0) {
                fprintf(stderr, "hil-report: cannot write figures into %s\n", out_dir);
                rc = 2;
            } else {
                printf("figures: %d PNG files in %s\n", n, out_dir);
            }
        }
    }
    report_destroy(r);
    return rc;
}
