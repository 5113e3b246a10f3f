/* Joint-rate profile evaluation for hil-jog (jog.h). */
#include "tools/jog.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static double joint_rate(const jog_joint_t *j, double t)
{
    switch (j->kind) {
    case JOG_SEGMENTS: {
        double r = 0.0;
        for (int k = 0; k < j->nseg && j->seg_t[k] <= t; k++)
            r = j->seg_rate[k];
        return r;
    }
    case JOG_SINE: return j->offset + j->amplitude * sin(2.0 * M_PI * j->frequency * t + j->phase);
    case JOG_ZERO:
    default: return 0.0;
    }
}

double jog_joint_max_rate(const jog_joint_t *j)
{
    double m = 0.0;
    if (j->kind == JOG_SEGMENTS)
        for (int k = 0; k < j->nseg; k++)
            m = fmax(m, fabs(j->seg_rate[k]));
    else if (j->kind == JOG_SINE)
        m = fabs(j->offset) + fabs(j->amplitude);
    return m;
}

int jog_eval(const jog_profile_t *p, double t, double theta_dot_d[HIL_NJ])
{
    int active = t >= 0.0 && t < p->duration;
    for (int i = 0; i < HIL_NJ; i++)
        theta_dot_d[i] = active ? joint_rate(&p->joint[i], t) : 0.0;
    return active;
}

static int load_joint(hil_config_t *cfg, const char *g, jog_joint_t *j, GError **err)
{
    const char *kind;
    if (hil_config_get_string(cfg, g, "type", &kind, err) != 0)
        return -1;
    if (strcmp(kind, "zero") == 0) {
        j->kind = JOG_ZERO;
    } else if (strcmp(kind, "segments") == 0) {
        j->kind = JOG_SEGMENTS;
        long n;
        if (hil_config_get_int_in(cfg, g, "segments", 1, JOG_MAX_SEGMENTS, &n, err) != 0)
            return -1;
        j->nseg = (int)n;
        for (int k = 0; k < j->nseg; k++) {
            char key[16];
            double v[2];
            snprintf(key, sizeof key, "seg%d", k + 1);
            if (hil_config_get_doubles(cfg, g, key, v, 2, err) != 0)
                return -1;
            if (!(v[0] >= 0.0) || (k > 0 && !(v[0] > j->seg_t[k - 1])) || !isfinite(v[0]) || !isfinite(v[1]))
                return hil_config_error_value(
                    cfg, g, key, "'start; rate' (s; rad/s), start >= 0 and after the previous segment's", err);
            j->seg_t[k] = v[0];
            j->seg_rate[k] = v[1];
        }
    } else if (strcmp(kind, "sine") == 0) {
        j->kind = JOG_SINE;
        if (hil_config_get_double_in(cfg, g, "amplitude", -10.0, 10.0, &j->amplitude, err) != 0 ||
            hil_config_get_double_in(cfg, g, "frequency", 0.0, 100.0, &j->frequency, err) != 0 ||
            hil_config_get_double_opt(cfg, g, "phase", 0.0, &j->phase, err) != 0 ||
            hil_config_get_double_opt(cfg, g, "offset", 0.0, &j->offset, err) != 0)
            return -1;
        if (!isfinite(j->phase) || !isfinite(j->offset))
            return hil_config_error_value(cfg, g, isfinite(j->phase) ? "offset" : "phase", "a finite number", err);
    } else {
        return hil_config_error_value(cfg, g, "type", "zero, segments or sine", err);
    }
    return 0;
}

int jog_profile_load(hil_config_t *cfg, const hil_robot_t *robot, jog_profile_t *out, GError **err)
{
    memset(out, 0, sizeof(*out));
    if (hil_config_get_double_in(cfg, "profile", "duration", 1e-3, 1e6, &out->duration, err) != 0 ||
        hil_config_get_double_in(cfg, "profile", "rate", 0.1, 1000.0, &out->rate_hz, err) != 0)
        return -1;
    for (int i = 0; i < HIL_NJ; i++) {
        char g[24]; // "joint" and any int
        snprintf(g, sizeof g, "joint%d", i + 1);
        if (!hil_config_has_group(cfg, g))
            continue;
        if (load_joint(cfg, g, &out->joint[i], err) != 0)
            return -1;
        if (robot && jog_joint_max_rate(&out->joint[i]) > robot->theta_dot_max[i]) {
            const jog_joint_t *j = &out->joint[i];
            char what[96], key[16] = "amplitude";
            for (int k = 0; j->kind == JOG_SEGMENTS && k < j->nseg; k++)
                if (fabs(j->seg_rate[k]) > robot->theta_dot_max[i]) {
                    snprintf(key, sizeof key, "seg%d", k + 1);
                    break;
                }
            snprintf(what, sizeof what, "rates within the robot's theta_dot_max = %.6g rad/s", robot->theta_dot_max[i]);
            return hil_config_error_value(cfg, g, key, what, err);
        }
    }
    return 0;
}
