/* A run's summary read back (campaign/campaign.h): the few JSON values of
 * hil-report --json the campaign needs, and campaign_parse_summary(). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "campaign/campaign.h"

/* Where the value of "key" starts (after the colon), or NULL. */
static const char *json_value(const char *json, const char *key)
{
    char *pat = g_strdup_printf("\"%s\":", key);
    const char *p = json ? strstr(json, pat) : NULL;
    if (p)
        p += strlen(pat);
    g_free(pat);
    while (p && (*p == ' ' || *p == '\n' || *p == '\t'))
        p++;
    return p;
}

double campaign_json_number(const char *json, const char *key, const char *sub, int idx)
{
    const char *p = json_value(json, key);
    if (p && sub) {
        if (*p != '{')
            return NAN;
        const char *end = strchr(p, '}');
        char *obj = end ? g_strndup(p, (gsize)(end - p + 1)) : NULL;
        const char *q = obj ? json_value(obj, sub) : NULL;
        double v = NAN;
        if (q) {
            char *inner = g_strdup_printf("{\"x\": %s", q);
            v = campaign_json_number(inner, "x", NULL, idx);
            g_free(inner);
        }
        g_free(obj);
        return v;
    }
    if (p && idx >= 0) {
        if (*p != '[')
            return NAN;
        p++;
        for (int i = 0; i < idx && p; i++) {
            p = strpbrk(p, ",]");
            if (!p || *p == ']')
                return NAN;
            p++;
        }
        while (p && *p == ' ')
            p++;
    }
    if (!p || strncmp(p, "null", 4) == 0)
        return NAN;
    char *e = NULL;
    double v = g_ascii_strtod(p, &e);
    return e && e != p ? v : NAN;
}

int campaign_json_string(const char *json, const char *key, char *out, size_t n)
{
    const char *p = json_value(json, key);
    if (!p || *p != '"')
        return -1;
    const char *e = strchr(p + 1, '"');
    if (!e)
        return -1;
    g_strlcpy(out, p + 1, MIN(n, (size_t)(e - p)));
    return 0;
}

void campaign_parse_summary(const char *json, campaign_result_t *r)
{
    int code = r->exit_code;
    campaign_check_t check = r->check;
    char why[sizeof r->why];
    g_strlcpy(why, r->why, sizeof why);
    memset(r, 0, sizeof *r);
    r->exit_code = code;
    r->check = check;
    g_strlcpy(r->why, why, sizeof r->why);
    r->capture_time_s = r->final_dP_m = r->final_dPhi_deg = r->m0_true_kg = r->m0_err_kg = NAN;
    for (int i = 0; i < 3; i++)
        r->b0_err_m[i] = NAN;
    for (int i = 0; i < CAMPAIGN_MAX_TIMES; i++)
        r->m0_err_at[i] = NAN;
    for (int k = 0; k < CAMPAIGN_N_METHODS; k++)
        for (int i = 0; i < CAMPAIGN_N_COMPS; i++)
            r->est[k].err[i] = r->est[k].sigma[i] = r->est[k].crb[i] = NAN;
    r->peak_dP_m = r->carrier_peak_deg = r->carrier_final_deg = r->effort_rate_rad = r->effort_tau_Nms = NAN;
    r->cost_dP_m_s = r->cost_dPhi_rad_s = r->faults = NAN;
    for (int i = 0; i < CAMPAIGN_MAX_TIMES; i++)
        r->b0_err_at[i][0] = r->b0_err_at[i][1] = r->b0_err_at[i][2] = NAN;
    const char *cap = json_value(json, "captured");
    if (!cap)
        return;
    /* the arms' metrics (report/report_metrics.c) */
    r->peak_dP_m = campaign_json_number(json, "peak_dP_after_1s_m", NULL, -1);
    r->carrier_peak_deg = campaign_json_number(json, "carrier_angle_peak_deg", NULL, -1);
    r->carrier_final_deg = campaign_json_number(json, "carrier_angle_final_deg", NULL, -1);
    r->effort_rate_rad = campaign_json_number(json, "effort_theta_dot_rad", NULL, -1);
    r->effort_tau_Nms = campaign_json_number(json, "effort_tau_Nms", NULL, -1);
    r->cost_dP_m_s = campaign_json_number(json, "capture_cost_dP_m_s", NULL, -1);
    r->cost_dPhi_rad_s = campaign_json_number(json, "capture_cost_dPhi_rad_s", NULL, -1);
    r->faults = campaign_json_number(json, "faults", NULL, -1);
    r->ok = 1;
    r->captured = strncmp(cap, "true", 4) == 0;
    r->capture_time_s = campaign_json_number(json, "capture_time_s", NULL, -1);
    r->final_dP_m = campaign_json_number(json, "final_dP_m", NULL, -1);
    r->final_dPhi_deg = campaign_json_number(json, "final_dPhi_deg", NULL, -1);
    r->m0_true_kg = campaign_json_number(json, "m0_true_kg", NULL, -1);
    if (campaign_json_string(json, "method_in_use", r->method, sizeof r->method) == 0) {
        r->m0_err_kg = campaign_json_number(json, "m0_est_kg", r->method, -1) - r->m0_true_kg;
        for (int i = 0; i < 3; i++)
            r->b0_err_m[i] = campaign_json_number(json, "b0_err_m", r->method, i);
        for (int i = 0; i < CAMPAIGN_MAX_TIMES; i++) {
            r->m0_err_at[i] = campaign_json_number(json, "m0_err_at_kg", r->method, i);
            for (int a = 0; a < 3; a++)
                r->b0_err_at[i][a] = campaign_json_number(json, "b0_err_at_m", r->method, 3 * i + a);
        }
    }
    for (int k = 0; k < CAMPAIGN_N_METHODS; k++) {
        campaign_est_t *e = &r->est[k];
        const char *m = campaign_method_names[k];
        double m0 = campaign_json_number(json, "m0_est_kg", m, -1);
        e->present = isfinite(m0); /* hil-report writes every method it has estimates of */
        if (!e->present)
            continue;
        e->err[0] = m0 - r->m0_true_kg;
        e->sigma[0] = campaign_json_number(json, "sigma_m0_kg", m, -1);
        e->crb[0] = campaign_json_number(json, "crb_m0_kg", m, -1);
        e->z_m0 = campaign_json_number(json, "z_m0", m, -1);
        e->have_z_m0 = isfinite(e->z_m0);
        for (int i = 0; i < 3; i++) {
            e->err[1 + i] = campaign_json_number(json, "b0_err_m", m, i);
            e->sigma[1 + i] = campaign_json_number(json, "sigma_b0_m", m, i);
            e->crb[1 + i] = campaign_json_number(json, "crb_b0_m", m, i);
        }
    }
}
