/* The hil-identdesign tool (controller/ctl_identdesign.h). */
#include "controller/ctl_identdesign.h"

#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/hil_config.h"
#include "common/hil_robot.h"
#include "common/hil_scenario.h"
#include "controller/controller.h"
#include "controller/ctl_design.h"
#include "estimator/estimator.h"
#include "plant/joints.h"
#include "rig/rig.h"

#define PROG "hil-identdesign"
#define DEG (M_PI / 180.0)

const char ctl_identdesign_summary[] =
    "Runs the controller's pre-run check (the controller on the model) with each candidate [manoeuvre], feeds "
    "the run's samples to the position-level estimator and takes its Cramer-Rao bound on m0 and b0 "
    "(docs/CONTROLLER.md, \"Designing the manoeuvre for the carrier at hand\"). The objective is the worst "
    "of sigma m0 / (want-m0 m0) and sigma b0_i / want-b0 over every scenario, carrier mass and centroid, "
    "with the rig model also of the bias the rig's servo lag puts on the estimate (1.5 of its bound scores "
    "1); every case must pass the check and the rig model (rig/rig.h: both robots, the supervisor, the "
    "servo, fed the model's end-effector at 100 Hz) with margins. Deterministic for a seed.\n"
    "Exit: 0 a feasible manoeuvre; 1 none found (--evaluate: the given one is refused); 2 bad command "
    "line or config.";

static void print_case(const ctl_design_spec_t *sp, const ctl_design_case_t *c)
{
    const ctl_check_t *k = &c->check;
    printf("  %-14s m0 %6.0f kg (x%.2f), b0 %+.2f; %+.2f; %+.2f m off: ", sp->scn_name[c->scn], c->m0, c->factor,
           c->b0_off_B.x, c->b0_off_B.y, c->b0_off_B.z);
    if (k->captured)
        printf("capture %.1f s, joint margin %.1f deg (joint %d), sigma_min %.3f, view %.2f..%.2f m %.1f deg; ",
               k->t_captured, k->min_margin / DEG, k->min_margin_joint, k->min_sigma, k->view_min, k->view_max,
               k->view_angle / DEG);
    else
        printf("no capture; ");
    if (c->crb_m0 > 0.0)
        printf("bound m0 %.2f kg (%.2f %%), b0 %.2f; %.2f; %.2f mm (%.3f of the wanted); score %.3f", c->crb_m0,
               100.0 * c->crb_m0 / c->m0, c->crb_b0_B[0] * 1e3, c->crb_b0_B[1] * 1e3, c->crb_b0_B[2] * 1e3,
               c->score_precision, c->score);
    else
        printf("no bound");
    if (c->rig_run) {
        printf("; rig: %d faults, clearance %.3f m, accel %.0f %%, joint margin %.1f deg, q5 %.1f deg", c->rig_faults,
               c->rig_clearance, 100.0 * c->rig_accel_share, c->rig_limit_min / DEG, c->rig_q5_min / DEG);
        if (c->rig_faults)
            printf(" (fault at %.2f s: %s)", c->rig_t_fault, c->rig_fault);
        else if (isfinite(c->rig_bias_z))
            printf("; rig camera's bias m0 %+.2f kg, b0 %+.2f; %+.2f; %+.2f mm (%.2f bound)", c->rig_bias_m0,
                   c->rig_bias_b0_B[0] * 1e3, c->rig_bias_b0_B[1] * 1e3, c->rig_bias_b0_B[2] * 1e3, c->rig_bias_z);
    }
    printf("%s%s\n", c->ok ? "" : "; REFUSED: ", c->ok ? "" : c->why);
    if (c->crb_m0_man > 0.0)
        printf("  %-14s                    at the end of the manoeuvre: m0 %.2f kg (%.2f %%), b0 %.2f; %.2f; %.2f mm\n",
               "", c->crb_m0_man, 100.0 * c->crb_m0_man / c->m0, c->crb_b0_man_B[0] * 1e3, c->crb_b0_man_B[1] * 1e3,
               c->crb_b0_man_B[2] * 1e3);
}

static void print_eval(const char *title, const ctl_design_spec_t *sp, const ctl_design_eval_t *ev)
{
    printf("%s: worst score %.3f (%s)%s%s\n", title, ev->score,
           ev->score <= 1.0 ? "the wanted precision is reached" : "the wanted precision is NOT reached",
           ev->ok ? "" : "; not feasible: ", ev->ok ? "" : ev->why);
    for (int i = 0; i < ev->n; i++)
        print_case(sp, &ev->c[i]);
}

/* The bound with the scenario's [truth] carrier in the model (--truth). */
static int print_truth(const ctl_design_spec_t *sp, const ctl_config_t *cfg, const char *const *scns, int with_rig)
{
    for (int i = 0; i < sp->n_scn; i++) {
        GError *err = NULL;
        hil_scenario_t s;
        if (hil_scenario_load(scns[i], HIL_SCN_TRUTH, &s, &err) != 0) {
            fprintf(stderr, PROG ": %s\n", err->message);
            g_error_free(err);
            return -1;
        }
        const hil_vec3_t b0 = s.truth.b0_B;
        ctl_design_case_t c;
        if (ctl_design_evaluate_case(sp, cfg, i, s.truth.m0, b0, with_rig, &c) != 0)
            return -1;
        printf("  with the [truth] carrier (b0 %.3f; %.3f; %.3f m), not part of the design:\n", b0.x, b0.y, b0.z);
        print_case(sp, &c);
    }
    return 0;
}

static void progress(void *user, int it, const ctl_config_t *cand, const ctl_design_eval_t *ev, int accepted)
{
    (void)cand;
    const ctl_identdesign_opts_t *o = user;
    if (o->verbose || accepted)
        fprintf(stderr, PROG ": iteration %d: %s score %.4f%s%s%s\n", it, ev->complete ? "" : "stopped early,",
                ev->score, ev->ok ? "" : ", not feasible: ", ev->ok ? "" : ev->why,
                accepted ? "; the best so far" : "");
}

static char *name_of(const char *path)
{
    char *b = g_path_get_basename(path);
    char *dot = strrchr(b, '.');
    if (dot)
        *dot = '\0';
    return b;
}

static int parse_offsets(const char *s, ctl_design_spec_t *sp)
{
    gchar **v = g_strsplit(s, ";", -1);
    int n = 0, rc = 0;
    for (int i = 0; v[i] && rc == 0; i++) {
        if (!g_strstrip(v[i])[0])
            continue;
        gchar **a = g_strsplit(v[i], ",", -1);
        double x[3];
        int k = 0;
        for (; a[k] && k < 3; k++) {
            char *e = NULL;
            x[k] = g_ascii_strtod(g_strstrip(a[k]), &e);
            if (!e || *e || !a[k][0] || !isfinite(x[k]))
                rc = -1;
        }
        if (k != 3 || a[k] || n == CTL_DESIGN_NB0_MAX)
            rc = -1;
        else
            sp->b0_off_B[n++] = hil_v3(x[0], x[1], x[2]);
        g_strfreev(a);
    }
    g_strfreev(v);
    sp->n_b0 = n;
    return rc == 0 && n > 0 ? 0 : -1;
}

static int parse_factors(const char *s, ctl_design_spec_t *sp)
{
    gchar **v = g_strsplit_set(s, ",;", -1);
    int n = 0, rc = 0;
    for (int i = 0; v[i]; i++) {
        char *e = NULL;
        double f = g_ascii_strtod(g_strstrip(v[i]), &e);
        if (!v[i][0])
            continue;
        if (!e || *e || !(f > 0.0) || n == CTL_DESIGN_NFACTOR_MAX) {
            rc = -1;
            break;
        }
        sp->factor[n++] = f;
    }
    g_strfreev(v);
    sp->n_factor = n;
    return rc == 0 && n > 0 ? 0 : -1;
}

/* What the design works from: the spec and what it points to. */
typedef struct design {
    ctl_design_spec_t sp;
    hil_robot_t robot;
    ctl_config_t cfg;
    ctl_frames_t fr;
    char *names[CTL_DESIGN_NSCN_MAX];
    const char *cfg_path;
    const char *const *scns;
} design_t;

/* The option values, then the robot, controller config, frames, joint
 * servo, estimator settings, scenarios and rigs. 0, or CTL_IDENTDESIGN_EXIT_USAGE (said on
 * stderr). */
static int design_load(design_t *d, const ctl_identdesign_opts_t *o)
{
    d->cfg_path = o->config ? o->config : "config/controller_ident.ini";
    const char *frames_path = o->frames ? o->frames : "config/frames.ini";
    static const char *const kDefaultScn[] = {"config/scenario/paper.ini", NULL};
    d->scns = o->scenarios ? (const char *const *)o->scenarios : kDefaultScn;

    ctl_design_spec_t *sp = &d->sp;
    ctl_design_spec_default(sp);
    if (o->factors && parse_factors(o->factors, sp) != 0) {
        fprintf(stderr, PROG ": --mass-factors: up to %d positive numbers separated by ','\n", CTL_DESIGN_NFACTOR_MAX);
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    if (o->b0_offsets && parse_offsets(o->b0_offsets, sp) != 0) {
        fprintf(stderr, PROG ": --b0-offsets: up to %d offsets x,y,z in m separated by ';'\n", CTL_DESIGN_NB0_MAX);
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    if (!(o->want_m0_pct > 0.0) || !(o->want_b0_mm > 0.0) || o->iterations < 0) {
        fprintf(stderr, PROG ": --want-m0, --want-b0 must be positive, --iterations not negative\n");
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    sp->want_m0_rel = o->want_m0_pct / 100.0;
    sp->want_b0 = o->want_b0_mm * 1e-3;

    static ctl_scenario_t scn[CTL_DESIGN_NSCN_MAX];
    static rig_config_t rig[CTL_DESIGN_NSCN_MAX];
    g_autoptr(GError) err = NULL;
    int rc = hil_robot_load(o->robot ? o->robot : "config/robot/table1.ini", &d->robot, &err);
    if (rc == 0)
        rc = ctl_config_read(d->cfg_path, &d->robot, &d->cfg, &err);
    if (rc == 0)
        rc = ctl_frames_load(frames_path, &d->fr, &err); /* hil_frames_load: the one reader of the file */
    joints_config_t jc; /* the joint simulator's own loader: [servo] dt, accel_max are the slew modelled */
    if (rc == 0 && (rc = joints_config_read(o->joints ? o->joints : "config/joints.ini", &jc, &err)) == 0) {
        sp->servo_dt = jc.dt;
        sp->servo_accel_max = jc.accel_max;
    }
    /* [integral] is the one used; est_file_load() checks the whole file */
    est_file_t ef;
    if (rc == 0 && (rc = est_file_load(o->estimator ? o->estimator : "config/estimator.ini", &ef, &err)) == 0)
        sp->est = ef.cfg[EST_METHOD_INTEGRAL];
    if (rc != 0) {
        fprintf(stderr, PROG ": %s\n", err ? err->message : "cannot load the configs");
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    sp->robot = &d->robot;
    sp->fr = &d->fr;
    for (int i = 0; d->scns[i]; i++) {
        if (i == CTL_DESIGN_NSCN_MAX) {
            fprintf(stderr, PROG ": at most %d scenarios\n", CTL_DESIGN_NSCN_MAX);
            return CTL_IDENTDESIGN_EXIT_USAGE;
        }
        if (ctl_scenario_load(d->scns[i], &scn[i], &err) != 0 ||
            (!o->no_rig && rig_config_load(o->rig ? o->rig : "config/rig/rig.ini",
                                           o->rig_robot ? o->rig_robot : "config/rig/kr16.ini", frames_path, d->scns[i],
                                           &rig[i], &err) != 0)) {
            fprintf(stderr, PROG ": %s\n", err ? err->message : d->scns[i]);
            return CTL_IDENTDESIGN_EXIT_USAGE;
        }
        sp->scn[i] = &scn[i];
        sp->rig[i] = o->no_rig ? NULL : &rig[i];
        sp->scn_name[i] = d->names[i] = name_of(d->scns[i]);
        sp->n_scn = i + 1;
    }
    return 0;
}

static void print_setup(const design_t *d, const ctl_identdesign_opts_t *o)
{
    const ctl_design_spec_t *sp = &d->sp;
    printf(PROG ": %d scenario%s (", sp->n_scn, sp->n_scn > 1 ? "s" : "");
    for (int i = 0; i < sp->n_scn; i++)
        printf("%s%s nominal m0 %.0f kg", i ? ", " : "", sp->scn_name[i], sp->scn[i]->m0_nom);
    printf("); carrier mass x");
    for (int j = 0; j < sp->n_factor; j++)
        printf("%s%.2f", j ? ", " : " ", sp->factor[j]);
    printf(" of nominal; wanted sigma m0 %.1f %% of m0, b0 %.1f mm; camera %.2f mm%s; %s\n", o->want_m0_pct,
           o->want_b0_mm, sp->est.sigma_camera_m * 1e3, sp->est.tau_camera_s > 0.0 ? " Gauss-Markov" : " white",
           o->no_rig ? "no rig model" : "rig model on");
}

/* --evaluate: the bound of the config's manoeuvre. */
static int evaluate(const design_t *d, const ctl_identdesign_opts_t *o)
{
    ctl_design_eval_t *ev = g_new0(ctl_design_eval_t, 1);
    int status = CTL_IDENTDESIGN_EXIT_USAGE;
    if (ctl_design_evaluate(&d->sp, &d->cfg, !o->no_rig, ev) != 0)
        fprintf(stderr, PROG ": the evaluation failed\n");
    else {
        print_eval(d->cfg_path, &d->sp, ev);
        if (!o->truth || print_truth(&d->sp, &d->cfg, d->scns, !o->no_rig) == 0)
            status = ev->ok ? CTL_IDENTDESIGN_EXIT_OK : CTL_IDENTDESIGN_EXIT_NONE;
    }
    ctl_design_eval_clear(ev);
    g_free(ev);
    return status;
}

/* The controller's one loader on a file (hil_config_check_text()). */
static int check_controller_file(const char *path, void *robot, GError **err)
{
    ctl_config_t c;
    return ctl_config_read(path, robot, &c, err);
}

/* --write: the config with the designed [manoeuvre], under a header that
 * says how it was designed. 0, or CTL_IDENTDESIGN_EXIT_USAGE (said on stderr). */
static int write_config(const design_t *d, const ctl_identdesign_opts_t *o, const ctl_config_t *best,
                        const ctl_design_eval_t *after)
{
    g_autoptr(GError) err = NULL;
    g_autofree gchar *text = NULL;
    if (!g_file_get_contents(d->cfg_path, &text, NULL, &err)) {
        fprintf(stderr, PROG ": %s\n", err->message);
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    g_autofree char *out = ctl_design_apply_text(text, best);
    if (!out) {
        fprintf(stderr, PROG ": %s: a [manoeuvre] key is missing\n", d->cfg_path);
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    g_autoptr(GString) hdr = g_string_new(NULL);
    g_string_append_printf(hdr,
                           "# [manoeuvre] designed by " PROG " (docs/CONTROLLER.md, \"Designing the "
                           "manoeuvre\") from %s for",
                           d->cfg_path);
    for (int i = 0; i < d->sp.n_scn; i++)
        g_string_append_printf(hdr, " %s", d->scns[i]);
    g_string_append_printf(hdr, ",\n# carrier mass x");
    for (int j = 0; j < d->sp.n_factor; j++)
        g_string_append_printf(hdr, "%s%g", j ? ", " : " ", d->sp.factor[j]);
    g_string_append_printf(hdr,
                           " of nominal, --seed %d --iterations %d%s: worst bound %.3f of the wanted "
                           "(sigma m0 %g %% of m0, b0 %g mm).\n",
                           o->seed, o->iterations, o->no_rig ? " --no-rig" : "", after->score, o->want_m0_pct,
                           o->want_b0_mm);
    g_string_append(hdr, out);
    /* the controller's own loader must take what is written */
    if (hil_config_check_text(hdr->str, check_controller_file, (void *)&d->robot, &err) != 0) {
        fprintf(stderr, PROG ": --write %s: %s\n", o->write, err->message);
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    if (!g_file_set_contents(o->write, hdr->str, (gssize)hdr->len, &err)) {
        fprintf(stderr, PROG ": %s\n", err->message);
        return CTL_IDENTDESIGN_EXIT_USAGE;
    }
    printf(PROG ": wrote %s\n", o->write);
    return 0;
}

/* The search from the config's manoeuvre: the bound before and after, the
 * designed section, and --write. */
static int design(const design_t *d, const ctl_identdesign_opts_t *o)
{
    const ctl_design_spec_t *sp = &d->sp;
    ctl_design_search_t se;
    ctl_design_search_default(&se);
    se.seed = (guint32)o->seed;
    se.iterations = o->iterations;
    ctl_config_t best;
    ctl_design_eval_t *before = g_new0(ctl_design_eval_t, 1), *after = g_new0(ctl_design_eval_t, 1);
    int status = CTL_IDENTDESIGN_EXIT_USAGE, n = -1;
    if (ctl_design_evaluate(sp, &d->cfg, !o->no_rig, before) != 0)
        fprintf(stderr, PROG ": the evaluation failed\n");
    else if ((n = ctl_design_run(sp, &d->cfg, &se, progress, (void *)o, &best, after)) < 0)
        fprintf(stderr, PROG ": the search failed\n");
    if (n < 0)
        goto out;
    print_eval("before (the config's manoeuvre)", sp, before);
    if (o->truth && print_truth(sp, &d->cfg, d->scns, !o->no_rig) != 0)
        goto out;
    print_eval("after (designed)", sp, after);
    if (o->truth && print_truth(sp, &best, d->scns, !o->no_rig) != 0)
        goto out;
    GString *sec = g_string_new(NULL);
    ctl_design_format_section(&best, sec);
    printf("# designed by " PROG " --seed %d --iterations %d (%d improvements); worst score %.3f\n%s", o->seed,
           o->iterations, n, after->score, sec->str);
    g_string_free(sec, TRUE);
    status = after->ok ? CTL_IDENTDESIGN_EXIT_OK : CTL_IDENTDESIGN_EXIT_NONE;
    if (o->write && after->ok && write_config(d, o, &best, after) != 0)
        status = CTL_IDENTDESIGN_EXIT_USAGE;
out:
    ctl_design_eval_clear(before);
    ctl_design_eval_clear(after);
    g_free(before);
    g_free(after);
    return status;
}

int ctl_identdesign_run(const ctl_identdesign_opts_t *o)
{
    design_t *d = g_new0(design_t, 1);
    int status = design_load(d, o);
    if (status == 0) {
        print_setup(d, o);
        status = o->evaluate ? evaluate(d, o) : design(d, o);
    }
    for (int i = 0; i < CTL_DESIGN_NSCN_MAX; i++)
        g_free(d->names[i]);
    g_free(d);
    return status;
}
