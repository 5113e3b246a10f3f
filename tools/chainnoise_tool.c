/* The hil-chainnoise tool (tools/chainnoise_tool.h). */
#include "tools/chainnoise_tool.h"

#include <errno.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "common/hil_config.h"
#include "common/hil_frames.h"
#include "common/hil_scenario.h"
#include "common/hil_log.h"
#include "common/hil_msg.h"
#include "tools/chainnoise.h"
#include "estimator/estimator.h"
#include "launch/run_dir.h"

#define PROG "hil-chainnoise"

static const char *const kAxis[CHAINNOISE_NAXES] = {"C.x", "C.y", "C.z", "I.x", "I.y", "I.z"};

/* One input: its log and mounting. */
typedef struct input {
    char *arg, *log, *scenario, *frames;
    chainnoise_frames_t fr;
    GArray *pairs;
    chainnoise_counts_t counts;
} input_t;

static int load_frames(input_t *in)
{
    GError *err = NULL;
    /* [target] of the scenario, for p_TG and q_TG (hil_scenario_load()) */
    hil_scenario_t s;
    hil_frames_t f;
    int rc =
        hil_scenario_load(in->scenario, HIL_SCN_TARGET, &s, &err) == 0 && hil_frames_load(in->frames, &f, &err) == 0
            ? 0
            : -1;
    if (rc) {
        fprintf(stderr, PROG ": %s\n", err->message);
    } else {
        in->fr.T_TG = hil_xform(hil_quat_to_mat3(s.target.q_TG), s.target.p_TG);
        in->fr.T_EC = hil_frames_T_EC(&f);
        in->fr.T_GM = hil_frames_T_GM(&f);
    }
    g_clear_error(&err);
    return rc;
}

/* The input's log, scenario and frames: a run directory's own, or the
 * options', or the repository's defaults. */
static int locate(input_t *in, const char *scenario, const char *frames)
{
    if (g_file_test(in->arg, G_FILE_TEST_IS_DIR)) {
        in->log = run_dir_find_log(in->arg);
        if (!in->log) {
            fprintf(stderr, PROG ": %s: no *.lcmlog in this run directory\n", in->arg);
            return -1;
        }
        in->scenario = scenario ? g_strdup(scenario) : run_dir_find_scenario(in->arg);
        in->frames = frames ? g_strdup(frames) : run_dir_find_frames(in->arg);
        if (!in->scenario || !in->frames) {
            fprintf(stderr, PROG ": %s: no %s in this run directory (give --%s)\n", in->arg,
                    in->scenario ? "frames file ([hand_eye])" : "scenario ([truth], [target])",
                    in->scenario ? "frames" : "scenario");
            return -1;
        }
    } else {
        in->log = g_strdup(in->arg);
        in->scenario = g_strdup(scenario ? scenario : "config/scenario/paper.ini");
        in->frames = g_strdup(frames ? frames : "config/frames.ini");
    }
    return load_frames(in);
}

/* Read in's log into its pairs. CHAINNOISE_EXIT_OK, CHAINNOISE_EXIT_DAMAGED (read around the
 * damage) or CHAINNOISE_EXIT_USAGE (unreadable, empty, not a log). */
static int read_log(input_t *in, double from, double to)
{
    GError *err = NULL;
    hil_log_t *log = hil_log_open(in->log, &err);
    if (!log) {
        fprintf(stderr, PROG ": cannot open log %s: %s\n", in->log, err->message);
        g_error_free(err);
        return CHAINNOISE_EXIT_USAGE;
    }
    chainnoise_run_t *run = chainnoise_run_create(&in->fr);
    hil_log_event_t ev;
    int st;
    while ((st = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (st == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            fprintf(stderr, PROG ": %s: damaged at byte %" G_GINT64_FORMAT " (%" G_GINT64_FORMAT " bytes: %s)\n",
                    in->log, d->offset, d->length, d->reason);
            continue;
        }
        hil_msg_peek_t pk;
        if (hil_msg_peek(ev.data, (size_t)ev.datalen, &pk) != 0)
            continue;
        if (pk.type == HIL_MSG(hil_plant_truth_t)) {
            hil_plant_truth_t m;
            if (hil_msg_decode(pk.type, ev.data, ev.datalen, &m) == 0) {
                chainnoise_run_add_truth(run, &m);
                pk.type->decode_cleanup(&m);
            }
        } else if (pk.type == HIL_MSG(hil_camera_pose_t)) {
            hil_camera_pose_t m;
            if (hil_msg_decode(pk.type, ev.data, ev.datalen, &m) == 0) {
                chainnoise_run_add_camera(run, &m);
                pk.type->decode_cleanup(&m);
            }
        }
    }
    int rc = CHAINNOISE_EXIT_OK;
    int64_t events = hil_log_events(log), damaged = hil_log_damaged_count(log);
    if (!events) {
        fprintf(stderr, PROG ": %s %s\n", in->log,
                damaged ? "is not an lcm-logger log (no event could be read)" : "is empty: no events");
        rc = CHAINNOISE_EXIT_USAGE;
    } else if (damaged) {
        fprintf(stderr,
                PROG ": %s: %" G_GINT64_FORMAT " damaged stretch(es), %" G_GINT64_FORMAT
                     " bytes skipped; the statistics cover the %" G_GINT64_FORMAT " events that could be read\n",
                in->log, damaged, hil_log_damaged_bytes(log), events);
        rc = CHAINNOISE_EXIT_DAMAGED;
    }
    hil_log_close(log);
    in->pairs = chainnoise_run_pairs(run, from, to, &in->counts);
    chainnoise_run_destroy(run);
    return rc;
}

static void print_axis(const char *name, const chainnoise_axis_t *x, int with_bias)
{
    char tau95[64];
    g_snprintf(tau95, sizeof tau95, "%.2f..%.2f", x->tau_lo_s, x->tau_hi_s);
    if (with_bias)
        printf("%-6s %6ld %6ld %+8.4f %7.4f", name, x->n, x->n_lag, x->bias * 1e3, x->se_bias * 1e3);
    else
        printf("%-6s %6ld %6ld %8s %7s", name, x->n, x->n_lag, "-", "-");
    printf(" %7.4f %7.4f %7.4f %7.4f %7.2f %7.2f %-13s %7.1f %+7.3f %6.3f\n", x->std * 1e3, x->se_std * 1e3, x->rho,
           x->se_rho, x->tau_s, x->se_tau, tau95, x->n_eff, x->white_rho,
           x->n_white > 0 ? 1.96 / sqrt((double)x->n_white) : NAN);
}

static void print_stats(const chainnoise_stats_t *s)
{
    printf("%-6s %6s %6s %8s %7s %7s %7s %7s %7s %7s %7s %-13s %7s %7s %6s\n", "axis", "n", "n_lag", "bias_mm", "se_mm",
           "std_mm", "se_mm", "rho1", "se", "tau_s", "se_s", "tau_95%_s", "n_eff", "white", "bound");
    for (int a = 0; a < CHAINNOISE_NAXES; a++)
        print_axis(kAxis[a], &s->axis[a], 1);
    print_axis("I.iso", &s->iso, 0);
}

/* The estimator's one loader on a file (hil_config_check_text()). */
static int check_estimator_file(const char *path, void *user, GError **err)
{
    (void)user;
    est_file_t ef;
    return est_file_load(path, &ef, err);
}

/* Write text to path (a symbolic link: to its target) atomically, keeping
 * the file's mode. 0, or -1 with a line on stderr. */
static int write_in_place(const char *path, const char *text)
{
    char *real = realpath(path, NULL);
    struct stat st;
    if (!real || stat(real, &st) != 0) {
        fprintf(stderr, PROG ": --apply %s: %s\n", path, strerror(errno));
        free(real);
        return -1;
    }
    GError *err = NULL;
    int rc = g_file_set_contents_full(real, text, -1, G_FILE_SET_CONTENTS_CONSISTENT, (int)(st.st_mode & 07777), &err)
                 ? 0
                 : -1;
    if (rc) {
        fprintf(stderr, PROG ": --apply: %s\n", err->message);
        g_error_free(err);
    }
    free(real);
    return rc;
}

/* The --apply file's text, checked before the logs are read: 0, or -1
 * (said on stderr). */
static int apply_probe(const char *apply, gchar **text)
{
    GError *err = NULL;
    char *probe = NULL;
    if (!g_file_get_contents(apply, text, NULL, &err) ||
        !(probe = chainnoise_apply_ini(*text, 1e-3, 0.0, NULL, &err))) {
        fprintf(stderr, PROG ": --apply %s: %s\n", apply, err->message);
        g_error_free(err);
        return -1;
    }
    g_free(probe);
    return 0;
}

/* Per run: its counts, span and (of several) its own model; the runs with
 * pairs into runs[*n_runs]. CHAINNOISE_EXIT_OK, or CHAINNOISE_EXIT_NO_PAIRS for a run without. */
static int print_runs(const input_t *in, int n_in, const chainnoise_tool_opts_t *o, GArray **runs, int *n_runs)
{
    int rc = CHAINNOISE_EXIT_OK;
    printf("camera chain error = measured - true (true E pose at mid-exposure, from PLANT_TRUTH)\n");
    for (int i = 0; i < n_in; i++) {
        const chainnoise_counts_t *c = &in[i].counts;
        GArray *p = in[i].pairs;
        printf("run %d: %s: %ld pairs (camera OK %ld, not OK %ld, without truth %ld, outside --from/--to %ld)", i + 1,
               in[i].log, c->pairs, c->cam_ok, c->cam_not_ok, c->no_truth, c->outside);
        if (!p->len) {
            printf("\n");
            fprintf(stderr, PROG ": %s: no CAMERA_POSE of status OK with PLANT_TRUTH around it%s\n", in[i].log,
                    isfinite(o->from_s) || isfinite(o->to_s) ? " in --from/--to" : "");
            rc = CHAINNOISE_EXIT_NO_PAIRS;
            continue;
        }
        const chainnoise_pair_t *a = &g_array_index(p, chainnoise_pair_t, 0);
        const chainnoise_pair_t *b = &g_array_index(p, chainnoise_pair_t, p->len - 1);
        printf(", t %.3f..%.3f s, true |Delta P| %.1f..%.1f mm\n", a->t_s, b->t_s,
               hil_v3_norm(hil_v3_load(a->dP_I)) * 1e3, hil_v3_norm(hil_v3_load(b->dP_I)) * 1e3);
        chainnoise_stats_t one;
        if (n_in > 1 && chainnoise_stats(&p, 1, &one) == 0) {
            const chainnoise_axis_t *x = one.axis;
            /* a bias that differs between runs is variance, and correlation, of the pool */
            printf("  bias in C %+.4f %+.4f %+.4f mm, in I %+.4f %+.4f %+.4f mm; isotropic in I: sigma %.4f mm, "
                   "rho1 %.4f, tau %.2f s (se %.2f)\n",
                   x[0].bias * 1e3, x[1].bias * 1e3, x[2].bias * 1e3, x[3].bias * 1e3, x[4].bias * 1e3, x[5].bias * 1e3,
                   one.iso.std * 1e3, one.iso.rho, one.iso.tau_s, one.iso.se_tau);
        }
        runs[(*n_runs)++] = p;
    }
    return rc;
}

/* Every pair of every run into path: 0, or -1 (said on stderr). */
static int write_csv(const char *path, const input_t *in, int n_in)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, PROG ": cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    fprintf(f, "run,t_s,eCx_m,eCy_m,eCz_m,eIx_m,eIy_m,eIz_m,dPx_m,dPy_m,dPz_m\n");
    for (int i = 0; i < n_in; i++)
        for (guint j = 0; j < in[i].pairs->len; j++) {
            const chainnoise_pair_t *p = &g_array_index(in[i].pairs, chainnoise_pair_t, j);
            fprintf(f, "%d,%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", i + 1, p->t_s, p->e_C[0], p->e_C[1],
                    p->e_C[2], p->e_I[0], p->e_I[1], p->e_I[2], p->dP_I[0], p->dP_I[1], p->dP_I[2]);
        }
    if (ferror(f) || fclose(f) != 0) {
        fprintf(stderr, PROG ": cannot write %s\n", path);
        return -1;
    }
    return 0;
}

/* The pooled statistics and the [estimator] snippet, and with --apply the
 * model into that file. rc: the status so far; returns the final one. */
static int print_model(GArray **runs, int n_runs, const char *apply, const gchar *apply_text, int rc)
{
    chainnoise_stats_t s;
    if (chainnoise_stats(runs, n_runs, &s) != 0) {
        fprintf(stderr, PROG ": too few pairs for statistics (at least 3, two of them one camera period apart)\n");
        return CHAINNOISE_EXIT_NO_PAIRS;
    }
    printf("pooled: %d run%s, %ld samples, camera period %.3f s (median)\n\n", n_runs, n_runs == 1 ? "" : "s", s.n,
           s.dt_s);
    print_stats(&s);
    printf("\nse: standard errors for an AR(1) error (n_eff = n (1 - rho1) / (1 + rho1) independent samples);\n"
           "tau_95%%: tau at rho1 -/+ 1.96 se. white: lag-1 autocorrelation of e_k - rho1 e_(k-1), within\n"
           "+-bound if the first-order Gauss-Markov model fits. I.iso: the pooled isotropic model in I.\n\n");
    char vs[G_ASCII_DTOSTR_BUF_SIZE], vt[G_ASCII_DTOSTR_BUF_SIZE];
    double tau = s.iso.tau_s;
    printf("[estimator]\nsigma_camera = %s\ntau_camera = %s\n", chainnoise_format(vs, s.iso.std),
           chainnoise_format(vt, tau));
    if (!apply)
        return rc;
    if (rc == CHAINNOISE_EXIT_NO_PAIRS || !isfinite(tau) || !(s.iso.std > 0.0)) {
        fprintf(stderr, PROG ": --apply %s: not applied (%s)\n", apply,
                rc == CHAINNOISE_EXIT_NO_PAIRS ? "a log without pairs" : "no finite model: rho1 >= 1 or sigma 0");
        return CHAINNOISE_EXIT_NO_PAIRS;
    }
    g_autoptr(GError) err = NULL;
    int inserted = 0;
    char *text = chainnoise_apply_ini(apply_text, s.iso.std, tau, &inserted, &err);
    if (text && hil_config_check_text(text, check_estimator_file, NULL, &err) != 0) {
        g_free(text); /* the estimator's own loader refuses it: the file is left as it was */
        text = NULL;
    }
    if (!text || write_in_place(apply, text) != 0) {
        if (!text)
            fprintf(stderr, PROG ": --apply %s: %s\n", apply, err->message);
        rc = CHAINNOISE_EXIT_USAGE;
    } else {
        printf("applied to %s: sigma_camera = %s, tau_camera = %s%s\n", apply, vs, vt, inserted ? " (inserted)" : "");
    }
    g_free(text);
    return rc;
}

int chainnoise_tool_run(const chainnoise_tool_opts_t *o, char *const *inputs, int n_in)
{
    gchar *apply_text = NULL;
    if (o->apply && apply_probe(o->apply, &apply_text) != 0) {
        g_free(apply_text);
        return CHAINNOISE_EXIT_USAGE;
    }
    int rc = CHAINNOISE_EXIT_OK;
    input_t *in = g_new0(input_t, n_in);
    GArray **runs = g_new0(GArray *, n_in);
    int n_runs = 0;
    for (int i = 0; i < n_in && rc != CHAINNOISE_EXIT_USAGE; i++) {
        in[i].arg = inputs[i];
        int r =
            locate(&in[i], o->scenario, o->frames) != 0 ? CHAINNOISE_EXIT_USAGE : read_log(&in[i], o->from_s, o->to_s);
        if (r == CHAINNOISE_EXIT_USAGE)
            rc = CHAINNOISE_EXIT_USAGE;
        else if (r == CHAINNOISE_EXIT_DAMAGED && rc == CHAINNOISE_EXIT_OK)
            rc = CHAINNOISE_EXIT_DAMAGED;
    }
    if (rc != CHAINNOISE_EXIT_USAGE) {
        int r = print_runs(in, n_in, o, runs, &n_runs);
        if (r != CHAINNOISE_EXIT_OK)
            rc = r;
        if (o->csv_path && write_csv(o->csv_path, in, n_in) != 0)
            rc = CHAINNOISE_EXIT_USAGE;
        else
            rc = print_model(runs, n_runs, o->apply, apply_text, rc);
    }
    for (int i = 0; i < n_in; i++) {
        g_free(in[i].log);
        g_free(in[i].scenario);
        g_free(in[i].frames);
        if (in[i].pairs)
            g_array_unref(in[i].pairs);
    }
    g_free(in);
    g_free(runs);
    g_free(apply_text);
    return rc;
}
