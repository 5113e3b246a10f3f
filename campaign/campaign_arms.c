/* A campaign's arms (campaign/campaign.h, [arm NAME]): their sections read
 * and checked, and their scenario overrides drawn. */
#include "campaign/campaign_internal.h"

#include <string.h>

#include "launch/hil_set.h"

#define ARM_PREFIX "arm "
#define ARGS_PREFIX "args."

void campaign_arms_destroy(campaign_t *c)
{
    for (int a = 0; a < c->n_arms; a++) {
        campaign_arm_t *arm = &c->arms[a];
        g_free(arm->name);
        g_strfreev(arm->append);
        for (int o = 0; o < arm->n_over; o++)
            campaign_var_clear(&arm->over[o]);
        g_free(arm->over);
    }
    g_free(c->arms);
    c->arms = NULL;
    c->n_arms = 0;
}

const char *campaign_arm_name(const campaign_t *c, int a)
{
    return c->n_arms > 0 && a < c->n_arms ? c->arms[a].name : "";
}

/* One arm's keys; 0, or -1 with *err. */
static int load_arm(campaign_t *c, hil_config_t *cfg, GKeyFile *kf, hil_config_t *base, const hil_set_t *set,
                    const char *group, campaign_arm_t *arm, GError **err)
{
    gchar **keys = g_key_file_get_keys(kf, group, NULL, NULL);
    GPtrArray *append = g_ptr_array_new();
    int rc = 0;
    for (gchar **k = keys; rc == 0 && k && *k; k++) {
        if (g_str_has_prefix(*k, ARGS_PREFIX)) {
            const char *proc = *k + strlen(ARGS_PREFIX), *val = NULL;
            if (hil_config_get_string(cfg, group, *k, &val, err) != 0) {
                rc = -1;
            } else if (!hil_set_find(set, proc)) {
                GString *want = g_string_new("args.PROCESS of a process of ");
                g_string_append_printf(want, "%s (", c->set);
                for (int i = 0; i < set->n; i++)
                    g_string_append_printf(want, "%s%s", i ? ", " : "", set->procs[i].name);
                g_string_append(want, ")");
                hil_config_error_value(cfg, group, *k, want->str, err);
                g_string_free(want, TRUE);
                rc = -1;
            } else {
                gchar **split = NULL;
                if (*val && !g_shell_parse_argv(val, NULL, &split, NULL)) {
                    hil_config_error_value(cfg, group, *k, "arguments a shell can split", err);
                    rc = -1;
                } else {
                    g_ptr_array_add(append, g_strdup_printf("%s:%s", proc, val));
                }
                g_strfreev(split);
            }
        } else {
            campaign_var_t v = {0};
            if (campaign_parse_var(c, cfg, base, group, *k, NULL, &v, err) != 0) {
                rc = -1;
            } else {
                arm->over = g_renew(campaign_var_t, arm->over, arm->n_over + 1);
                arm->over[arm->n_over++] = v;
            }
        }
    }
    g_ptr_array_add(append, NULL);
    arm->append = (char **)g_ptr_array_free(append, FALSE);
    g_strfreev(keys);
    return rc;
}

int campaign_load_arms(campaign_t *c, hil_config_t *cfg, GKeyFile *kf, hil_config_t *base, GError **err)
{
    gchar **groups = g_key_file_get_groups(kf, NULL);
    int rc = 0;
    hil_set_t *set = NULL;
    for (gchar **g = groups; rc == 0 && g && *g; g++) {
        if (!g_str_has_prefix(*g, ARM_PREFIX))
            continue;
        const char *name = *g + strlen(ARM_PREFIX);
        int good =
            *name && strspn(name, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") == strlen(name);
        for (int a = 0; good && a < c->n_arms; a++)
            good = strcmp(c->arms[a].name, name) != 0;
        if (!good) {
            g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                        "%s: [%s]: expected an arm name of letters, digits, '_' and '-', given once", c->path, *g);
            rc = -1;
            break;
        }
        if (!set && !(set = hil_set_load(c->set, NULL, err))) { /* the processes args.PROCESS may name */
            rc = -1;
            break;
        }
        c->arms = g_renew(campaign_arm_t, c->arms, c->n_arms + 1);
        campaign_arm_t *arm = &c->arms[c->n_arms++];
        *arm = (campaign_arm_t){.name = g_strdup(name)};
        rc = load_arm(c, cfg, kf, base, set, *g, arm, err);
    }
    g_strfreev(groups);
    hil_set_destroy(set);
    if (rc != 0)
        return -1;
    c->baseline = 0;
    if (g_key_file_has_key(kf, "campaign", "baseline", NULL)) {
        const char *b = NULL;
        if (hil_config_get_string(cfg, "campaign", "baseline", &b, err) != 0)
            return -1;
        int found = -1;
        for (int a = 0; a < c->n_arms; a++)
            if (strcmp(c->arms[a].name, b) == 0)
                found = a;
        if (found < 0) {
            hil_config_error_value(cfg, "campaign", "baseline", "the name of one of the file's [arm NAME] sections",
                                   err);
            return -1;
        }
        c->baseline = found;
    }
    return 0;
}

void campaign_draw_arm(const campaign_t *c, long k, int a, double out[][CAMPAIGN_MAX_COMPONENTS])
{
    if (c->n_arms <= 0 || a < 0 || a >= c->n_arms || !c->arms[a].n_over)
        return;
    double(*drawn)[CAMPAIGN_MAX_COMPONENTS] =
        g_malloc0(sizeof(double[CAMPAIGN_MAX_COMPONENTS]) * (gsize)(c->n_vars ? c->n_vars : 1));
    campaign_draw(c, k, drawn);
    /* a stream of the arm's own: its random overrides do not move the draw's */
    hil_rand_t rng;
    hil_rand_seed(&rng, c->seed ^ ((uint64_t)g_str_hash(c->arms[a].name) << 32 | 0x5eedu), (uint64_t)k);
    campaign_draw_vars(c->arms[a].over, c->arms[a].n_over, &rng, drawn, out);
    g_free(drawn);
}
