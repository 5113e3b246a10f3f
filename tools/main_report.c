/* hil-report: the summary and the paper's figures of a recorded run.
 *
 *   hil-report RUN_DIR_OR_LOG [--out DIR] [--scenario FILE] [--frames FILE]
 *              [--json] [--csv CHANNEL[,CHANNEL...]] [--no-figures]
 *
 * Reads the log with common/hil_log.h (lengths checked against the file,
 * damage located and skipped), decodes every message through
 * hil_msg_decode() (validated before lcm-gen's decoder runs), and feeds the
 * report core (tools/report.h). Deterministic: the same log gives the same
 * report.
 */
#include <errno.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_frames.h"
#include "common/hil_scenario.h"
#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "common/hil_node.h"
#include "hil/hil_csv.h"
#include "tools/report.h"
#include "tools/run_dir.h"

/* Exit status (docs/OPERATIONS.md). */
enum { EXIT_OK = 0, EXIT_RUNTIME = 1, EXIT_USAGE = 2, EXIT_DAMAGED = 3 };

/* Typed adders behind one signature, dispatched on the message's type. */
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
ADDER(report_add_camera, hil_camera_pose_t)
ADDER(report_add_rig_state, hil_rig_state_t)
ADDER(report_add_rig_fault, hil_rig_fault_t)

static const struct {
    const hil_msg_type_t *type;
    void (*add)(report_t *, const void *);
} kAdders[] = {
    {HIL_MSG(hil_plant_truth_t), report_add_truth_v},
    {HIL_MSG(hil_joint_state_t), report_add_joint_state_v},
    {HIL_MSG(hil_joint_cmd_t), report_add_joint_cmd_v},
    {HIL_MSG(hil_gyro_t), report_add_gyro_v},
    {HIL_MSG(hil_heartbeat_t), report_add_heartbeat_v},
    {HIL_MSG(hil_controller_status_t), report_add_controller_v},
    {HIL_MSG(hil_mass_estimate_t), report_add_estimate_v},
    {HIL_MSG(hil_camera_pose_t), report_add_camera_v},
    {HIL_MSG(hil_rig_state_t), report_add_rig_state_v},
    {HIL_MSG(hil_rig_fault_t), report_add_rig_fault_v},
};

/* --csv: one open file per exported channel. */
typedef struct csv_out {
    char *channel;
    FILE *f;
    const hil_msg_type_t *type; /* of the channel's first message */
    long rows, skipped;
} csv_out_t;

/* The scenario's [truth] m0, b0 and [target] p_TG, q_TG (hil_scenario_load()
 * of [truth] and [target]). */
static int load_scenario(const char *path, report_scene_t *s)
{
    GError *err = NULL;
    hil_scenario_t f;
    if (hil_scenario_load(path, HIL_SCN_TRUTH | HIL_SCN_TARGET, &f, &err) != 0) {
        fprintf(stderr, "hil-report: %s\n", err->message);
        g_error_free(err);
        return -1;
    }
    s->m0 = f.truth.m0;
    hil_v3_store(f.truth.b0_B, s->b0_B);
    s->T_TG = hil_xform(hil_quat_to_mat3(f.target.q_TG), f.target.p_TG);
    s->have_mass = s->have_capture = 1;
    return 0;
}

static int load_frames(const char *path, report_scene_t *s)
{
    GError *err = NULL;
    hil_frames_t f;
    if (hil_frames_load(path, &f, &err) != 0) {
        fprintf(stderr, "hil-report: %s\n", err->message);
        g_error_free(err);
        return -1;
    }
    s->T_EC = hil_frames_T_EC(&f);
    s->T_GM = hil_frames_T_GM(&f);
    s->have_frames = 1;
    return 0;
}

/* The run's real-time factor: hil-clock's closing line in the run
 * directory's logs/hil-clock.log ("... real-time factor X, ..."). NaN when
 * absent (a real-time run, or a run without its clock's log). */
static double run_rtf(const char *dir)
{
    char *p = g_build_filename(dir, "logs", "hil-clock.log", NULL);
    gchar *text = NULL;
    double v = NAN;
    if (g_file_get_contents(p, &text, NULL, NULL)) {
        const char *key = "real-time factor ";
        for (const char *q = strstr(text, key); q; q = strstr(q + 1, key)) {
            char *e = NULL;
            double x = g_ascii_strtod(q + strlen(key), &e);
            if (e && e != q + strlen(key) && isfinite(x))
                v = x; /* the last one: the run's summary */
        }
    }
    g_free(text);
    g_free(p);
    return v;
}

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

int main(int argc, char **argv)
{
    g_autofree char *out_dir = NULL;
    g_autofree char *scenario = NULL;
    g_autofree char *frames = NULL;
    gboolean json = FALSE, no_figures = FALSE, brief = FALSE;
    g_autofree char *at = NULL;
    g_auto(GStrv) csv_channels = NULL;
    GOptionEntry entries[] = {
        {"out", 'o', 0, G_OPTION_ARG_FILENAME, &out_dir,
         "write summary.txt, summary.json, the figures and --csv exports into DIR (default for a run directory: "
         "RUN_DIR/report)",
         "DIR"},
        {"scenario", 's', 0, G_OPTION_ARG_FILENAME, &scenario,
         "scenario file: [truth] m0, b0 and [target] p_TG, q_TG, for the errors against truth (default: the one "
         "copied into the run directory)",
         "FILE"},
        {"frames", 'f', 0, G_OPTION_ARG_FILENAME, &frames,
         "mounting transforms (config/frames.ini) for the camera's error against space truth (default: the run "
         "directory's copy)",
         "FILE"},
        {"json", 'j', 0, G_OPTION_ARG_NONE, &json, "print the summary as JSON instead of text", NULL},
        {"brief", 'b', 0, G_OPTION_ARG_NONE, &brief,
         "print only the headline table of a capture run (the files written are the same)", NULL},
        {"csv", 'c', 0, G_OPTION_ARG_STRING_ARRAY, &csv_channels,
         "export CHANNEL (repeatable, or comma-separated) as DIR/CHANNEL.csv, one row per message, every field",
         "CHANNEL"},
        {"no-figures", 0, 0, G_OPTION_ARG_NONE, &no_figures, "do not draw figures", NULL},
        {"at", 0, 0, G_OPTION_ARG_STRING, &at,
         "sample each method's m0 error at these times (s, comma-separated, at most 8) into the JSON summary",
         "T1,T2"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("RUN_DIR_OR_LOG - summary and figures of a recorded run");
    g_option_context_set_description(
        ctx, "RUN_DIR_OR_LOG is a run directory of hil-launch (its log, scenario and frames are found in it) or an\n"
             "lcm-logger file. Prints the summary; with an output directory also writes summary.txt,\n"
             "summary.json and the figures, each as NAME.csv + NAME.gp (gnuplot script) -> NAME.png + NAME.pdf:\n"
             "  fig7_closed_loop   Fig. 7: (a) position errors, (b) angle errors, from PLANT_TRUTH + scenario\n"
             "  fig8_estimation    Fig. 8: (a) delta m0, (b)-(d) delta b0 per axis, a column per estimator\n"
             "                     method, each with the method's own +-3 sigma band about the estimate\n"
             "  camera_error       CAMERA_POSE against the rig's actual poses and against space truth\n"
             "  rig_equivalence    RIG_STATE equivalence error\n"
             "  joints, carrier_rate, invariants   plant-side checks\n"
             "Truth for every error comes from PLANT_TRUTH and the scenario, never from the controller.\n"
             "A damaged or truncated log is read around the damage, which the summary names.\n"
             "Exit: 0 done; 1 a file could not be written or gnuplot failed; 2 bad command line, unreadable\n"
             "file or not an lcm-logger log; 3 the log is damaged (the report covers the events that could be read).\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2) {
        fprintf(stderr, "hil-report: %s\n", err ? err->message : "expected exactly one RUN_DIR_OR_LOG (see --help)");
        return EXIT_USAGE;
    }

    const char *arg = argv[1];
    g_autofree char *log_path = NULL;
    g_autofree char *run_dir = NULL;
    if (g_file_test(arg, G_FILE_TEST_IS_DIR)) {
        run_dir = g_strdup(arg);
        log_path = run_dir_find_log(arg);
        if (!log_path) {
            fprintf(stderr, "hil-report: %s: no *.lcmlog in this run directory\n", arg);
            return EXIT_USAGE;
        }
        if (!scenario)
            scenario = run_dir_find_scenario(arg);
        if (!frames)
            frames = run_dir_find_frames(arg);
        if (!out_dir)
            out_dir = g_build_filename(arg, "report", NULL);
    } else {
        log_path = g_strdup(arg);
    }

    double times[8];
    int n_times = 0;
    if (at) {
        g_auto(GStrv) parts = g_strsplit(at, ",", -1);
        for (char **p = parts; *p; p++) {
            char *e = NULL;
            double v = g_ascii_strtod(*p, &e);
            if (n_times == 8 || !e || e == *p || *e || !isfinite(v)) {
                fprintf(stderr, "hil-report: --at: expected up to 8 comma-separated times in s, got '%s'\n", at);
                return EXIT_USAGE;
            }
            times[n_times++] = v;
        }
    }
    /* the configs before the log, as every process reads its configs first */
    report_scene_t scene = {0};
    if ((scenario && load_scenario(scenario, &scene) != 0) || (frames && load_frames(frames, &scene) != 0))
        return EXIT_USAGE;
    hil_log_t *log = hil_log_open(log_path, &err);
    if (!log) {
        fprintf(stderr, "hil-report: cannot open log %s: %s\n", log_path, err->message);
        return EXIT_USAGE;
    }
    report_t *r = report_create();
    report_set_scene(r, &scene);
    report_set_sample_times(r, times, n_times);
    if (run_dir)
        report_set_rtf(r, run_rtf(run_dir));

    int rc = EXIT_OK;
    if (out_dir && g_mkdir_with_parents(out_dir, 0755) != 0) {
        fprintf(stderr, "hil-report: cannot create %s: %s\n", out_dir, strerror(errno));
        rc = EXIT_RUNTIME;
    }
    GPtrArray *csvs = g_ptr_array_new_with_free_func(csv_free);
    for (char **c = csv_channels; c && *c; c++) {
        g_auto(GStrv) parts = g_strsplit(*c, ",", -1);
        for (char **p = parts; *p; p++)
            if (**p && !csv_for(csvs, *p)) {
                csv_out_t *o = g_new0(csv_out_t, 1);
                o->channel = g_strdup(*p);
                g_ptr_array_add(csvs, o);
            }
    }

    hil_log_event_t ev;
    int st;
    void *msg = NULL;
    size_t msg_cap = 0;
    while ((st = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (st == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            fprintf(stderr, "hil-report: %s: damaged at byte %" G_GINT64_FORMAT " (%" G_GINT64_FORMAT " bytes: %s)\n",
                    log_path, d->offset, d->length, d->reason);
            if (hil_log_damaged_count(log) == 1)
                report_set_damage(r, d->offset, d->reason);
            continue;
        }
        hil_msg_peek_t pk;
        int64_t utime = ev.timestamp;
        int decoded = 0;
        if (hil_msg_peek(ev.data, (size_t)ev.datalen, &pk) == 0) {
            utime = pk.utime;
            if (pk.type->size > msg_cap) {
                msg_cap = pk.type->size;
                msg = g_realloc(msg, msg_cap);
            }
            if (hil_msg_decode(pk.type, ev.data, ev.datalen, msg) == 0) {
                decoded = 1;
                for (size_t i = 0; i < G_N_ELEMENTS(kAdders); i++)
                    if (kAdders[i].type == pk.type)
                        kAdders[i].add(r, msg);
                csv_out_t *o = csv_for(csvs, ev.channel);
                if (o && rc == EXIT_OK) {
                    const hil_csv_type_t *w = hil_csv_find(pk.type->name);
                    if (!o->f && w) {
                        o->type = pk.type;
                        char *file = g_strdup_printf("%s.csv", o->channel);
                        char *path = g_build_filename(out_dir ? out_dir : ".", file, NULL);
                        o->f = fopen(path, "w");
                        if (!o->f) {
                            fprintf(stderr, "hil-report: cannot write %s: %s\n", path, strerror(errno));
                            rc = EXIT_RUNTIME;
                        } else {
                            w->header(o->f);
                        }
                        g_free(path);
                        g_free(file);
                    }
                    if (o->f && o->type == pk.type) {
                        w->row(o->f, msg);
                        o->rows++;
                    } else {
                        o->skipped++;
                    }
                }
                pk.type->decode_cleanup(msg);
            }
        }
        report_count(r, ev.channel, utime, decoded);
    }
    g_free(msg);
    int64_t events = hil_log_events(log);
    int64_t damaged = hil_log_damaged_count(log);
    if (events == 0) {
        fprintf(stderr, "hil-report: %s %s\n", log_path,
                damaged ? "is not an lcm-logger log (no event could be read)" : "is empty: no events");
        hil_log_close(log);
        report_destroy(r);
        g_ptr_array_free(csvs, TRUE);
        return EXIT_USAGE;
    }
    if (damaged) {
        fprintf(stderr, "hil-report: %s: %" G_GINT64_FORMAT " damaged stretch(es), %" G_GINT64_FORMAT
                        " bytes skipped; the report covers the %" G_GINT64_FORMAT " events that could be read\n",
                log_path, damaged, hil_log_damaged_bytes(log), events);
        if (rc == EXIT_OK)
            rc = EXIT_DAMAGED;
    }
    hil_log_close(log);

    for (guint i = 0; i < csvs->len; i++) {
        csv_out_t *o = g_ptr_array_index(csvs, i);
        if (!o->f && rc != EXIT_RUNTIME)
            fprintf(stderr, "hil-report: --csv %s: no decodable message on that channel\n", o->channel);
        else if (o->f && (ferror(o->f) || fclose(o->f) != 0)) {
            fprintf(stderr, "hil-report: cannot write %s.csv\n", o->channel);
            rc = EXIT_RUNTIME;
        }
        o->f = NULL;
    }
    g_ptr_array_free(csvs, TRUE);

    if (json) {
        report_write_json(r, stdout);
    } else if (brief) {
        printf("run: %s\n", run_dir ? run_dir : log_path);
        report_print_brief(r, stdout);
    } else {
        printf("log: %s (%" G_GINT64_FORMAT " events)\n", log_path, events);
        if (scenario)
            printf("scenario: %s\n", scenario);
        report_print_summary(r, stdout);
    }
    if (out_dir && rc != EXIT_RUNTIME) {
        const char *names[] = {"summary.txt", "summary.json"};
        for (int k = 0; k < 2; k++) {
            char *path = g_build_filename(out_dir, names[k], NULL);
            FILE *f = fopen(path, "w");
            if (f) {
                if (k == 0) {
                    fprintf(f, "log: %s (%" G_GINT64_FORMAT " events)\n", log_path, events);
                    report_print_summary(r, f);
                } else {
                    report_write_json(r, f);
                }
            }
            if (!f || ferror(f) || fclose(f) != 0) {
                fprintf(stderr, "hil-report: cannot write %s\n", path);
                rc = EXIT_RUNTIME;
            }
            g_free(path);
        }
        if (!no_figures) {
            int n = report_write_figures(r, out_dir);
            if (n < 0)
                rc = EXIT_RUNTIME;
            else if (!json)
                printf("figures: %d (PNG + PDF + CSV + gnuplot script each) in %s\n", n, out_dir);
            if (!json && brief && n > 0)
                printf("  Figure 7: %s/fig7_closed_loop.png\n  Figure 8: %s/fig8_estimation.png\n", out_dir, out_dir);
        }
    }
    report_destroy(r);
    return rc;
}
