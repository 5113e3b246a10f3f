/* hil-report (report_run, report.h): a run directory or log in, the
 * summary, its files, the figures and the --csv exports out. Reads the log
 * with common/hil_log.h (lengths checked against the file, damage located
 * and skipped, report_log.c). Deterministic: the same log gives the same
 * report. */
#include "report/report_internal.h"

#include <errno.h>
#include <glib/gstdio.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_frames.h"
#include "common/hil_scenario.h"
#include "launch/run_dir.h"

/* The scenario's [truth] m0, b0, [mass_change] and [target] p_TG, q_TG
 * (hil_scenario_load() of those groups). */
static int load_scenario(const char *path, report_scene_t *s)
{
    GError *err = NULL;
    hil_scenario_t f;
    if (hil_scenario_load(path, HIL_SCN_TRUTH | HIL_SCN_TARGET | HIL_SCN_MASS_CHANGE, &f, &err) != 0) {
        fprintf(stderr, "hil-report: %s\n", err->message);
        g_error_free(err);
        return -1;
    }
    s->m0 = f.truth.m0;
    s->mass_change = f.mass_change;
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

/* The camera's calibration error draw (manifest.ini [calibration_error],
 * written by hil-launch from hil-camera's lines) and tag bundle (its copy in
 * config/), for the error budget. A malformed draw or bundle is an error; a
 * run without either has no calibration share. */
static int load_calerr(const char *dir, report_scene_t *s)
{
    GError *err = NULL;
    char *man = g_build_filename(dir, "manifest.ini", NULL);
    GKeyFile *kf = g_key_file_new();
    int rc = 0;
    if (g_key_file_load_from_file(kf, man, G_KEY_FILE_NONE, NULL)) {
        rc = camera_calerr_from_manifest(kf, man, &s->calerr, &err);
        s->have_calerr = rc == 1;
    }
    g_key_file_free(kf);
    g_free(man);
    char *bundle = rc >= 0 ? run_dir_find_bundle(dir) : NULL;
    if (bundle) {
        hil_config_t *c = hil_config_load(bundle, &err);
        rc = c && camera_bundle_load(c, &s->bundle, &err) == 0 ? 0 : -1;
        s->have_bundle = rc == 0;
        hil_config_destroy(c);
        g_free(bundle);
    }
    if (rc < 0) {
        fprintf(stderr, "hil-report: %s\n", err->message);
        g_error_free(err);
        return -1;
    }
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

static gint by_name(gconstpointer a, gconstpointer b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* Floods: every receiver's inflow lines in the run directory's logs/NAME.log
 * (hil_node_inflow_print(), at each process's end), sorted by file name. */
static void run_floods(report_t *r, const char *dir)
{
    g_autofree char *logs = g_build_filename(dir, "logs", NULL);
    GDir *d = g_dir_open(logs, 0, NULL);
    if (!d)
        return;
    GPtrArray *names = g_ptr_array_new_with_free_func(g_free);
    const char *n;
    while ((n = g_dir_read_name(d)) != NULL)
        if (g_str_has_suffix(n, ".log"))
            g_ptr_array_add(names, g_strdup(n));
    g_dir_close(d);
    g_ptr_array_sort(names, by_name);
    for (guint i = 0; i < names->len; i++) {
        g_autofree char *p = g_build_filename(logs, g_ptr_array_index(names, i), NULL);
        gchar *text = NULL;
        if (!g_file_get_contents(p, &text, NULL, NULL))
            continue;
        for (char *line = text; line && *line;) {
            char *nl = strchr(line, '\n');
            if (nl)
                *nl = '\0';
            report_flood_t f;
            if (strstr(line, ": inflow ") && report_flood_parse(line, &f) == 0)
                report_add_flood(r, &f);
            line = nl ? nl + 1 : NULL;
        }
        g_free(text);
    }
    g_ptr_array_free(names, TRUE);
}

/* How the run ended, from RUN_DIR/manifest.ini's [run] (none without one,
 * or while the launcher still runs: exit_reason "running"). */
static void run_end(report_t *r, const char *dir)
{
    g_autofree char *p = g_build_filename(dir, "manifest.ini", NULL);
    g_autoptr(GKeyFile) kf = g_key_file_new();
    if (!g_key_file_load_from_file(kf, p, G_KEY_FILE_NONE, NULL))
        return;
    g_autofree char *reason = g_key_file_get_string(kf, "run", "exit_reason", NULL);
    g_autofree char *detail = g_key_file_get_string(kf, "run", "exit_detail", NULL);
    GError *e = NULL;
    int status = g_key_file_get_integer(kf, "run", "exit_status", &e);
    if (!reason || e) {
        g_clear_error(&e);
        return;
    }
    report_set_run_end(r, reason, status, detail);
    if (report_run_failed(r))
        fprintf(stderr, "hil-report: %s: the run ended on a fault: %s (launcher exit %d)%s%s\n", dir, reason, status,
                detail && *detail ? ": " : "", detail ? detail : "");
}

/* --at T1,T2,...: up to 8 times into times; their number, or -1 (said on stderr). */
static int parse_times(const char *at, double times[8])
{
    int n_times = 0;
    g_auto(GStrv) parts = g_strsplit(at, ",", -1);
    for (char **p = parts; *p; p++) {
        char *e = NULL;
        double v = g_ascii_strtod(*p, &e);
        if (n_times == 8 || !e || e == *p || *e || !isfinite(v)) {
            fprintf(stderr, "hil-report: --at: expected up to 8 comma-separated times in s, got '%s'\n", at);
            return -1;
        }
        times[n_times++] = v;
    }
    return n_times;
}

/* summary.txt and summary.json into out_dir. */
static int write_summaries(const report_t *r, const char *out_dir, const char *log_path, int64_t events)
{
    int rc = 0;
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
            rc = -1;
        }
        g_free(path);
    }
    return rc;
}

int report_run(const report_args_t *a)
{
    g_autofree char *out_dir = g_strdup(a->out_dir);
    g_autofree char *scenario = g_strdup(a->scenario);
    g_autofree char *frames = g_strdup(a->frames);
    g_autofree char *log_path = NULL;
    g_autofree char *run_dir = NULL;
    if (g_file_test(a->input, G_FILE_TEST_IS_DIR)) {
        run_dir = g_strdup(a->input);
        log_path = run_dir_find_log(a->input);
        if (!log_path) {
            fprintf(stderr, "hil-report: %s: no *.lcmlog in this run directory\n", a->input);
            return REPORT_EXIT_USAGE;
        }
        if (!scenario)
            scenario = run_dir_find_scenario(a->input);
        if (!frames)
            frames = run_dir_find_frames(a->input);
        if (!out_dir)
            out_dir = g_build_filename(a->input, "report", NULL);
    } else {
        log_path = g_strdup(a->input);
    }

    double times[8];
    int n_times = a->at ? parse_times(a->at, times) : 0;
    if (n_times < 0)
        return REPORT_EXIT_USAGE;
    /* the configs before the log, as every process reads its configs first */
    report_scene_t scene = {0};
    if ((scenario && load_scenario(scenario, &scene) != 0) || (frames && load_frames(frames, &scene) != 0) ||
        (run_dir && load_calerr(run_dir, &scene) != 0))
        return REPORT_EXIT_USAGE;
    g_autoptr(GError) err = NULL;
    hil_log_t *log = hil_log_open(log_path, &err);
    if (!log) {
        fprintf(stderr, "hil-report: cannot open log %s: %s\n", log_path, err->message);
        return REPORT_EXIT_USAGE;
    }
    report_t *r = report_create();
    report_set_scene(r, &scene);
    report_set_sample_times(r, times, n_times);
    if (run_dir) {
        report_set_rtf(r, run_rtf(run_dir));
        run_end(r, run_dir);
        run_floods(r, run_dir);
    }

    int rc = REPORT_EXIT_OK;
    if (out_dir && g_mkdir_with_parents(out_dir, 0755) != 0) {
        fprintf(stderr, "hil-report: cannot create %s: %s\n", out_dir, strerror(errno));
        rc = REPORT_EXIT_RUNTIME;
    }
    report_csv_t *csv = report_csv_create(a->csv_channels, out_dir ? out_dir : ".");
    report_read_log(r, log, log_path, csv, &rc);
    int64_t events = hil_log_events(log);
    int64_t damaged = hil_log_damaged_count(log);
    if (events == 0) {
        fprintf(stderr, "hil-report: %s %s\n", log_path,
                damaged ? "is not an lcm-logger log (no event could be read)" : "is empty: no events");
        hil_log_close(log);
        report_destroy(r);
        report_csv_destroy(csv);
        return REPORT_EXIT_USAGE;
    }
    if (damaged) {
        fprintf(stderr,
                "hil-report: %s: %" G_GINT64_FORMAT " damaged stretch(es), %" G_GINT64_FORMAT
                " bytes skipped; the report covers the %" G_GINT64_FORMAT " events that could be read\n",
                log_path, damaged, hil_log_damaged_bytes(log), events);
        if (rc == REPORT_EXIT_OK)
            rc = REPORT_EXIT_DAMAGED;
    }
    hil_log_close(log);
    report_csv_finish(csv, &rc);
    report_csv_destroy(csv);

    if (a->json) {
        report_write_json(r, stdout);
    } else if (a->brief) {
        printf("run: %s\n", run_dir ? run_dir : log_path);
        report_print_brief(r, stdout);
    } else {
        printf("log: %s (%" G_GINT64_FORMAT " events)\n", log_path, events);
        if (scenario)
            printf("scenario: %s\n", scenario);
        report_print_summary(r, stdout);
    }
    if (out_dir && rc != REPORT_EXIT_RUNTIME) {
        if (write_summaries(r, out_dir, log_path, events) != 0)
            rc = REPORT_EXIT_RUNTIME;
        if (!a->no_figures) {
            int n = report_write_figures(r, out_dir);
            if (n < 0)
                rc = REPORT_EXIT_RUNTIME;
            else if (!a->json)
                printf("figures: %d (PNG + PDF + CSV + gnuplot script each) in %s\n", n, out_dir);
            if (!a->json && a->brief && n > 0)
                printf("  Figure 7: %s/fig7_closed_loop.png\n  Figure 8: %s/fig8_estimation.png\n", out_dir, out_dir);
        }
    }
    if (a->video && a->video->enabled && rc != REPORT_EXIT_RUNTIME && rc != REPORT_EXIT_USAGE) {
        int vrc = out_dir ? report_video_write(r, run_dir, log_path, out_dir, a->video) : REPORT_EXIT_USAGE;
        if (!out_dir)
            fprintf(stderr, "hil-report: --video needs an output directory (--out DIR, or a run directory)\n");
        if (vrc != REPORT_EXIT_OK)
            rc = vrc;
    }
    report_destroy(r);
    return rc;
}
