/* Monte Carlo campaign core (campaign/campaign.h; the consistency tables: campaign_consistency.c; the
 * summary parser: campaign_summary.c; the arms: campaign_arms.c, their statistics: campaign_stats.c). */
#include "campaign/campaign.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "campaign/campaign_internal.h"
#include "common/hil_config.h"
#include "launch/hil_set.h"

void campaign_var_clear(campaign_var_t *v)
{
    g_free(v->group);
    g_free(v->key);
}

void campaign_destroy(campaign_t *c)
{
    if (!c)
        return;
    for (int i = 0; i < c->n_vars; i++)
        campaign_var_clear(&c->vars[i]);
    g_free(c->vars);
    campaign_arms_destroy(c);
    g_free(c->path);
    g_free(c->scenario);
    g_free(c->set);
    g_free(c);
}

/* "uniform LO HI", "loguniform LO HI", "normal MEAN SD" or "fixed VALUE". */
static int parse_dist(const char *text, campaign_dist_t *d, double *a, double *b)
{
    char name[16];
    double x, y;
    char extra;
    int n = sscanf(text, " %15s %lf %lf %c", name, &x, &y, &extra);
    if (n == 3 && strcmp(name, "uniform") == 0 && isfinite(x) && isfinite(y) && x <= y) {
        *d = CAMPAIGN_UNIFORM;
    } else if (n == 3 && strcmp(name, "loguniform") == 0 && isfinite(x) && isfinite(y) && x > 0 && x <= y) {
        *d = CAMPAIGN_LOGUNIFORM;
    } else if (n == 3 && strcmp(name, "normal") == 0 && isfinite(x) && isfinite(y) && y >= 0) {
        *d = CAMPAIGN_NORMAL;
    } else if (n == 2 && strcmp(name, "fixed") == 0 && isfinite(x)) {
        *d = CAMPAIGN_FIXED;
        y = 0;
    } else {
        return -1;
    }
    *a = x;
    *b = y;
    return 0;
}

/* One component, "[GROUP.KEY +|*] DIST": the reference (g_free()d by the
 * caller, NULL when none) and its op, then the distribution. */
static int parse_component(const char *text, char **ref, campaign_op_t *op, campaign_dist_t *d, double *a, double *b)
{
    *ref = NULL;
    *op = CAMPAIGN_OP_NONE;
    char name[128], sym[4];
    int used = 0;
    if (sscanf(text, " %127s %3s %n", name, sym, &used) == 2 && strchr(name, '.') &&
        (strcmp(sym, "+") == 0 || strcmp(sym, "*") == 0)) {
        *ref = g_strdup(name);
        *op = sym[0] == '+' ? CAMPAIGN_OP_ADD : CAMPAIGN_OP_MUL;
        text += used;
    }
    if (parse_dist(text, d, a, b) != 0) {
        g_clear_pointer(ref, g_free);
        return -1;
    }
    return 0;
}

/* Resolve component i's reference name of v: a var drawn above (c->vars),
 * else the base scenario's value (also for v's own key). below: the [vary]
 * keys after v's. NULL, or what is wrong with it. */
static const char *resolve_ref(const campaign_t *c, hil_config_t *base, gchar **below, campaign_var_t *v, int i,
                               const char *name)
{
    const char *dot = strchr(name, '.');
    if (dot == name || !dot[1])
        return "a reference named GROUP.KEY";
    /* the key itself is not among the vars drawn above: its base value */
    for (int r = 0; r < c->n_vars; r++) {
        const campaign_var_t *w = &c->vars[r];
        if (strlen(w->group) == (size_t)(dot - name) && strncmp(w->group, name, (size_t)(dot - name)) == 0 &&
            strcmp(w->key, dot + 1) == 0) {
            if (w->n != v->n && w->n != 1)
                return "a reference with as many components, or one";
            v->ref_var[i] = r;
            v->ref_comp[i] = w->n == 1 ? 0 : i;
            return NULL;
        }
    }
    for (gchar **k = below; k && *k; k++)
        if (strcmp(*k, name) == 0)
            return "a reference drawn above this key, or not varied";
    char *group = g_strndup(name, (gsize)(dot - name));
    double probe[CAMPAIGN_MAX_COMPONENTS];
    const char *bad = NULL;
    v->ref_var[i] = -1;
    if (hil_config_get_doubles(base, group, dot + 1, probe, v->n, NULL) == 0)
        v->ref_base[i] = probe[i];
    else if (hil_config_get_doubles(base, group, dot + 1, probe, 1, NULL) == 0)
        v->ref_base[i] = probe[0];
    else
        bad = "a reference to a key of the base scenario with as many components, or one";
    g_free(group);
    return bad;
}

int campaign_parse_var(campaign_t *c, hil_config_t *cfg, hil_config_t *base, const char *group, const char *k,
                       gchar **below, campaign_var_t *out, GError **err)
{
    const char *val = NULL;
    if (hil_config_get_string(cfg, group, k, &val, err))
        return -1;
    const char *dot = strchr(k, '.');
    if (!dot || dot == k || !dot[1]) {
        hil_config_error_value(cfg, group, k, "a key named GROUP.KEY of the scenario", err);
        return -1;
    }
    campaign_var_t v = {0};
    v.group = g_strndup(k, (gsize)(dot - k));
    v.key = g_strdup(dot + 1);
    gchar **parts = g_strsplit(val, ";", -1);
    v.n = (int)g_strv_length(parts);
    int bad = v.n < 1 || v.n > CAMPAIGN_MAX_COMPONENTS;
    char *refs[CAMPAIGN_MAX_COMPONENTS] = {NULL};
    for (int i = 0; !bad && i < v.n; i++)
        bad = parse_component(parts[i], &refs[i], &v.op[i], &v.dist[i], &v.a[i], &v.b[i]) != 0;
    g_strfreev(parts);
    double probe[CAMPAIGN_MAX_COMPONENTS];
    if (bad) {
        hil_config_error_value(cfg, group, k,
                               "one '[GROUP.KEY +|*] DIST' per component, DIST 'uniform LO HI', 'loguniform LO "
                               "HI' (0 < LO), 'normal MEAN SD' or 'fixed VALUE'",
                               err);
    } else if (hil_config_get_doubles(base, v.group, v.key, probe, v.n, NULL) != 0) {
        char *want = g_strdup_printf("a key of %s with %d component(s)", c->scenario, v.n);
        hil_config_error_value(cfg, group, k, want, err);
        g_free(want);
        bad = 1;
    }
    for (int i = 0; !bad && i < v.n; i++) {
        const char *why = refs[i] ? resolve_ref(c, base, below, &v, i, refs[i]) : NULL;
        if (why) {
            hil_config_error_value(cfg, group, k, why, err);
            bad = 1;
        }
    }
    for (int i = 0; i < CAMPAIGN_MAX_COMPONENTS; i++)
        g_free(refs[i]);
    if (bad) {
        campaign_var_clear(&v);
        return -1;
    }
    *out = v;
    return 0;
}

campaign_t *campaign_load(const char *path, GError **err)
{
    hil_config_t *cfg = hil_config_load(path, err);
    if (!cfg)
        return NULL;
    campaign_t *c = g_new0(campaign_t, 1);
    c->path = g_strdup(path);
    const char *s = NULL, *set = NULL;
    long seed = 1;
    if (hil_config_get_string(cfg, "campaign", "scenario", &s, err) ||
        hil_config_get_string(cfg, "campaign", "set", &set, err) ||
        hil_config_get_int_in(cfg, "campaign", "runs", 1, 100000, &c->runs, err) ||
        hil_config_get_int_in(cfg, "campaign", "parallel", 1, 64, &c->parallel, err) ||
        hil_config_get_int_in(cfg, "campaign", "seed", 0, G_MAXINT64, &seed, err))
        goto fail;
    c->scenario = g_strdup(s);
    /* a bare name is a set of config/sets/ */
    c->set =
        strchr(set, '/') || g_str_has_suffix(set, ".ini") ? g_strdup(set) : g_strdup_printf("config/sets/%s.ini", set);
    c->seed = (uint64_t)seed;
    /* times: up to CAMPAIGN_MAX_TIMES values, ';'-separated */
    const char *ts = NULL;
    if (hil_config_get_string(cfg, "campaign", "times", &ts, err))
        goto fail;
    gchar **tparts = g_strsplit(ts, ";", -1);
    int tbad = g_strv_length(tparts) > CAMPAIGN_MAX_TIMES;
    for (gchar **t = tparts; !tbad && *t; t++) {
        char *e = NULL;
        double v = g_ascii_strtod(*t, &e);
        tbad = !e || e == *t || *g_strstrip(e) || !isfinite(v) || v < 0;
        c->times[c->n_times++] = v;
    }
    g_strfreev(tparts);
    if (tbad) {
        hil_config_error_value(cfg, "campaign", "times", "up to 8 times (s, >= 0), ';'-separated", err);
        goto fail;
    }

    /* The keys of [vary], in file order. */
    GKeyFile *kf = g_key_file_new();
    gchar **keys = NULL;
    if (g_key_file_load_from_file(kf, path, G_KEY_FILE_NONE, NULL))
        keys = g_key_file_get_keys(kf, "vary", NULL, NULL);

    /* [vary]: every key is GROUP.KEY with a distribution per component. */
    hil_config_t *base = hil_config_load(c->scenario, err);
    if (!base) {
        g_strfreev(keys);
        g_key_file_free(kf);
        goto fail;
    }
    for (gchar **k = keys; k && *k; k++) {
        campaign_var_t v = {0};
        if (campaign_parse_var(c, cfg, base, "vary", *k, k + 1, &v, err) != 0)
            break;
        c->vars = g_renew(campaign_var_t, c->vars, c->n_vars + 1);
        c->vars[c->n_vars++] = v;
    }
    int incomplete = keys && (int)g_strv_length(keys) != c->n_vars;
    /* [arm NAME] sections (campaign_arms.c) */
    if (!incomplete && campaign_load_arms(c, cfg, kf, base, err) != 0)
        incomplete = 1;
    g_strfreev(keys);
    g_key_file_free(kf);
    hil_config_destroy(base);
    if (incomplete || hil_config_finish(cfg, err) != 0)
        goto fail;
    hil_config_destroy(cfg);
    return c;
fail:
    hil_config_destroy(cfg);
    campaign_destroy(c);
    return NULL;
}

void campaign_draw_vars(const campaign_var_t *vars, int n, hil_rand_t *rng, double drawn[][CAMPAIGN_MAX_COMPONENTS],
                        double out[][CAMPAIGN_MAX_COMPONENTS])
{
    for (int v = 0; v < n; v++)
        for (int i = 0; i < vars[v].n; i++) {
            const campaign_var_t *var = &vars[v];
            double x;
            switch (var->dist[i]) {
            case CAMPAIGN_UNIFORM: x = var->a[i] + (var->b[i] - var->a[i]) * hil_rand_uniform(rng); break;
            case CAMPAIGN_LOGUNIFORM:
                x = exp(log(var->a[i]) + (log(var->b[i]) - log(var->a[i])) * hil_rand_uniform(rng));
                x = fmin(fmax(x, var->a[i]), var->b[i]); /* exp(log(a)) may miss a by an ulp */
                break;
            case CAMPAIGN_NORMAL: x = var->a[i] + var->b[i] * hil_rand_normal(rng); break;
            default: x = var->a[i];
            }
            if (var->op[i] != CAMPAIGN_OP_NONE) {
                /* a var of the draw: its value of this run is already in drawn */
                double ref = var->ref_var[i] >= 0 ? drawn[var->ref_var[i]][var->ref_comp[i]] : var->ref_base[i];
                x = var->op[i] == CAMPAIGN_OP_ADD ? ref + x : ref * x;
            }
            out[v][i] = x;
        }
}

void campaign_draw(const campaign_t *c, long k, double out[][CAMPAIGN_MAX_COMPONENTS])
{
    /* One stream per run: run k's values do not depend on the other runs. */
    hil_rand_t rng;
    hil_rand_seed(&rng, c->seed, (uint64_t)k);
    campaign_draw_vars(c->vars, c->n_vars, &rng, out, out);
}

/* Set var's values (%.17g: the drawn value, exactly) in kf. */
static void set_values(GKeyFile *kf, const campaign_var_t *var, const double *vals)
{
    GString *s = g_string_new(NULL);
    for (int i = 0; i < var->n; i++)
        g_string_append_printf(s, "%s%.17g", i ? "; " : "", vals[i]);
    g_key_file_set_value(kf, var->group, var->key, s->str);
    g_string_free(s, TRUE);
}

int campaign_write_scenario(const campaign_t *c, long k, int a, const char *path, GError **err)
{
    GKeyFile *kf = g_key_file_new();
    g_key_file_set_list_separator(kf, ';');
    int rc = -1;
    if (g_key_file_load_from_file(kf, c->scenario, G_KEY_FILE_KEEP_COMMENTS, err)) {
        double(*vals)[CAMPAIGN_MAX_COMPONENTS] =
            g_malloc0(sizeof(double[CAMPAIGN_MAX_COMPONENTS]) * (gsize)(c->n_vars ? c->n_vars : 1));
        campaign_draw(c, k, vals);
        for (int v = 0; v < c->n_vars; v++)
            set_values(kf, &c->vars[v], vals[v]);
        g_free(vals);
        const campaign_arm_t *arm = c->n_arms > 0 && a >= 0 && a < c->n_arms ? &c->arms[a] : NULL;
        if (arm && arm->n_over) {
            double(*ov)[CAMPAIGN_MAX_COMPONENTS] =
                g_malloc0(sizeof(double[CAMPAIGN_MAX_COMPONENTS]) * (gsize)arm->n_over);
            campaign_draw_arm(c, k, a, ov);
            for (int o = 0; o < arm->n_over; o++)
                set_values(kf, &arm->over[o], ov[o]);
            g_free(ov);
        }
        char *comment =
            arm ? g_strdup_printf(" Drawn by hil-campaign from %s: run %ld, arm %s, seed %" G_GUINT64_FORMAT, c->path,
                                  k, arm->name, c->seed)
                : g_strdup_printf(" Drawn by hil-campaign from %s: run %ld, seed %" G_GUINT64_FORMAT, c->path, k,
                                  c->seed);
        g_key_file_set_comment(kf, NULL, NULL, comment, NULL);
        g_free(comment);
        rc = g_key_file_save_to_file(kf, path, err) ? 0 : -1;
    }
    g_key_file_free(kf);
    return rc;
}

char **campaign_check_argv(const campaign_t *c, const char *scenario, const char *bin_dir, GError **err)
{
    return campaign_check_argv_arm(c, -1, scenario, bin_dir, err);
}

char **campaign_check_argv_arm(const campaign_t *c, int arm, const char *scenario, const char *bin_dir, GError **err)
{
    hil_set_t *set = hil_set_load(c->set, bin_dir, err);
    if (!set)
        return NULL;
    /* the arm's args, as hil-launch --append-args gives them */
    for (char **p = c->n_arms > 0 && arm >= 0 && arm < c->n_arms ? c->arms[arm].append : NULL; p && *p; p++)
        if (hil_set_append_args(set, *p, err) != 0) {
            hil_set_destroy(set);
            return NULL;
        }
    char **argv = NULL;
    const hil_set_proc_t *ctl = hil_set_find(set, "hil-controller");
    if (ctl) {
        /* --check-scenario runs no bus and no clock: the rest only has to expand */
        hil_set_vars_t vars = {.clock = "lockstep",
                               .lcm_url = "udpm://239.255.76.67:7667?ttl=0",
                               .run_dir = ".",
                               .scenario = scenario,
                               .duration = "0",
                               .participants = "",
                               .seed = (int64_t)c->seed};
        char **a = hil_set_argv(set, ctl, &vars, err);
        if (a) {
            guint n = g_strv_length(a);
            argv = g_new0(char *, n + 2);
            memcpy(argv, a, sizeof(char *) * n);
            argv[n] = g_strdup_printf("--check-scenario=%s", scenario);
            g_free(a); /* its strings now belong to argv */
        }
    }
    hil_set_destroy(set);
    return argv;
}

campaign_check_t campaign_check_verdict(int exit_code, const char *output, char *why, size_t n)
{
    if (n)
        why[0] = 0;
    static const char kRefused[] = "scenario refused: ";
    const char *r = output ? strstr(output, kRefused) : NULL;
    if (exit_code == 0 && !r)
        return CAMPAIGN_CHECK_OK;
    if (r) {
        r += strlen(kRefused);
        size_t len = strcspn(r, "\n");
        g_strlcpy(why, r, MIN(n, len + 1));
        return CAMPAIGN_CHECK_REFUSED;
    }
    /* the last non-empty line says what went wrong */
    gchar **lines = g_strsplit(output ? output : "", "\n", -1);
    const char *last = NULL;
    for (gchar **l = lines; *l; l++)
        if (**l)
            last = *l;
    if (last)
        g_snprintf(why, n, "exit %d: %s", exit_code, last);
    else
        g_snprintf(why, n, "exit %d, no output", exit_code);
    g_strfreev(lines);
    return CAMPAIGN_CHECK_ERROR;
}

const char *campaign_check_name(campaign_check_t v)
{
    switch (v) {
    case CAMPAIGN_CHECK_OK: return "ok";
    case CAMPAIGN_CHECK_REFUSED: return "refused";
    case CAMPAIGN_CHECK_ERROR: return "error";
    default: return "none";
    }
}

const char *const campaign_method_names[CAMPAIGN_N_METHODS] = {"paper", "rls", "integral"};
const char *const campaign_comp_names[CAMPAIGN_N_COMPS] = {"m0", "b0x", "b0y", "b0z"};

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double campaign_quantile(const double *v, long n, double p)
{
    double *s = g_new(double, n > 0 ? n : 1);
    long m = 0;
    for (long i = 0; i < n; i++)
        if (isfinite(v[i]))
            s[m++] = v[i];
    double q = NAN;
    if (m) {
        qsort(s, (size_t)m, sizeof s[0], cmp_double);
        double pos = fmin(fmax(p, 0.0), 1.0) * (double)(m - 1);
        long lo = (long)floor(pos);
        long hi = lo + 1 < m ? lo + 1 : lo;
        q = s[lo] + (pos - (double)lo) * (s[hi] - s[lo]);
    }
    g_free(s);
    return q;
}

/* One table row: median, p95 and max of |x| over the runs. */
static void row(FILE *out, const char *name, const double *x, long n, double scale)
{
    double *a = g_new(double, n > 0 ? n : 1);
    for (long i = 0; i < n; i++)
        a[i] = fabs(x[i]) * scale;
    fprintf(out, "  %-28s", name);
    const double ps[] = {0.5, 0.95, 1.0};
    for (int i = 0; i < 3; i++) {
        double q = campaign_quantile(a, n, ps[i]);
        if (isfinite(q))
            fprintf(out, " %10.3f", q);
        else
            fprintf(out, " %10s", "n/a");
    }
    fputc('\n', out);
    g_free(a);
}

static void print_table_one(const campaign_t *c, const campaign_result_t *res, long n, FILE *out);

void campaign_print_table(const campaign_t *c, const campaign_result_t *res, long n, FILE *out)
{
    if (c->n_arms <= 0) {
        print_table_one(c, res, n, out);
        return;
    }
    /* per arm: its jobs are every campaign_n_arms(c)-th from its index */
    int na = c->n_arms;
    campaign_result_t *sub = g_new(campaign_result_t, n / na + 1);
    for (int a = 0; a < na; a++) {
        long m = 0;
        for (long j = a; j < n; j += na)
            sub[m++] = res[j];
        fprintf(out, "arm %s:\n", c->arms[a].name);
        print_table_one(c, sub, m, out);
    }
    g_free(sub);
}

static void print_table_one(const campaign_t *c, const campaign_result_t *res, long n, FILE *out)
{
    long ok = 0, captured = 0;
    double tcap = 0;
    double *dp = g_new(double, n), *dphi = g_new(double, n), *dm = g_new(double, n), *db = g_new(double, n);
    double *ct = g_new(double, n);
    for (long i = 0; i < n; i++) {
        ok += res[i].ok;
        captured += res[i].captured;
        if (res[i].captured)
            tcap += res[i].capture_time_s;
        dp[i] = res[i].final_dP_m;
        dphi[i] = res[i].final_dPhi_deg;
        dm[i] = res[i].m0_err_kg;
        db[i] = sqrt(res[i].b0_err_m[0] * res[i].b0_err_m[0] + res[i].b0_err_m[1] * res[i].b0_err_m[1] +
                     res[i].b0_err_m[2] * res[i].b0_err_m[2]);
        ct[i] = res[i].captured ? res[i].capture_time_s : NAN;
    }
    fprintf(out, "campaign: %s (%ld runs, seed %" G_GUINT64_FORMAT ")\n", c->path, n, c->seed);
    fprintf(out, "  runs with a summary: %ld, captured: %ld (%.1f %%)\n", ok, captured,
            n ? 100.0 * (double)captured / (double)n : 0.0);
    long nchk[4] = {0};
    for (long i = 0; i < n; i++)
        nchk[res[i].check]++;
    if (nchk[CAMPAIGN_CHECK_NONE] == n)
        fprintf(out, "  pre-run check: none (the set has no hil-controller)\n");
    else
        fprintf(out,
                "  pre-run check: %ld passed, %ld not capturable by the model (not launched), %ld could not be "
                "checked; captured %.1f %% of those launched\n",
                nchk[CAMPAIGN_CHECK_OK], nchk[CAMPAIGN_CHECK_REFUSED], nchk[CAMPAIGN_CHECK_ERROR],
                nchk[CAMPAIGN_CHECK_OK] ? 100.0 * (double)captured / (double)nchk[CAMPAIGN_CHECK_OK] : 0.0);
    fprintf(out, "  %-28s %10s %10s %10s\n", "quantity (|x| over runs)", "median", "p95", "max");
    row(out, "final |Delta P| (mm)", dp, n, 1e3);
    row(out, "final |Delta Phi| (deg)", dphi, n, 1.0);
    row(out, "time to capture (s)", ct, n, 1.0);
    row(out, "final m0 error (kg)", dm, n, 1.0);
    row(out, "final |b0 error| (mm)", db, n, 1e3);
    for (int t = 0; t < c->n_times; t++) {
        for (long i = 0; i < n; i++)
            dm[i] = res[i].m0_err_at[t];
        char name[48];
        g_snprintf(name, sizeof name, "m0 error at %.0f s (kg)", c->times[t]);
        row(out, name, dm, n, 1.0);
    }
    if (captured)
        fprintf(out, "  mean time to capture: %.2f s\n", tcap / (double)captured);
    for (long i = 0; i < n; i++)
        if (res[i].check == CAMPAIGN_CHECK_REFUSED || res[i].check == CAMPAIGN_CHECK_ERROR)
            fprintf(out, "  run %ld: %s: %s\n", i,
                    res[i].check == CAMPAIGN_CHECK_REFUSED ? "not capturable by the model" : "not checked", res[i].why);
    g_free(dp);
    g_free(dphi);
    g_free(dm);
    g_free(db);
    g_free(ct);
}

double campaign_est_z(const campaign_est_t *e, int comp)
{
    if (comp == 0 && e->have_z_m0)
        return e->z_m0;
    return e->sigma[comp] > 0 ? e->err[comp] / e->sigma[comp] : NAN;
}
