/* Robot config file -> hil_robot_t (see hil_robot.h and config/robot/table1.ini). */
#include "common/hil_robot.h"

#include <math.h>

#include "common/hil_config.h"

/* Principal moments of a rigid body obey the triangle inequality; allow
 * rounding of the printed values. */
#define INERTIA_TRIANGLE_TOL 1e-9

static int get_positive(hil_config_t *cfg, const char *group, const char *key, const char *what, double *out,
                        GError **err)
{
    if (hil_config_get_double(cfg, group, key, out, err) < 0)
        return -1;
    if (!(*out > 0.0))
        return hil_config_error_value(cfg, group, key, what, err);
    return 0;
}

static int get_inertia(hil_config_t *cfg, const char *group, hil_mat3_t *I, GError **err)
{
    double d[3];
    if (hil_config_get_doubles(cfg, group, "inertia", d, 3, err) < 0)
        return -1;
    if (!(d[0] > 0.0 && d[1] > 0.0 && d[2] > 0.0))
        return hil_config_error_value(cfg, group, "inertia", "3 positive principal moments Ixx; Iyy; Izz in kg m^2",
                                      err);
    for (int i = 0; i < 3; i++) {
        double others = d[(i + 1) % 3] + d[(i + 2) % 3];
        if (d[i] > others * (1.0 + INERTIA_TRIANGLE_TOL))
            return hil_config_error_value(cfg, group, "inertia",
                                          "principal moments of a rigid body (each at most the sum of the other two)",
                                          err);
    }
    *I = hil_m3_diag(d[0], d[1], d[2]);
    return 0;
}

static int load_link(hil_config_t *cfg, int i, hil_robot_t *r, GError **err)
{
    char group[16];
    g_snprintf(group, sizeof group, "link%d", i);
    if (get_positive(cfg, group, "mass", "a positive mass in kg", &r->m[i], err) < 0 ||
        get_inertia(cfg, group, &r->I[i], err) < 0 || hil_config_get_vec3(cfg, group, "a", &r->a[i], err) < 0 ||
        hil_config_get_vec3(cfg, group, "b", &r->b[i], err) < 0 ||
        hil_config_get_vec3(cfg, group, "axis", &r->k[i], err) < 0)
        return -1;
    double n = hil_v3_norm(r->k[i]);
    if (!(n > 1e-9))
        return hil_config_error_value(cfg, group, "axis", "a non-zero joint axis x; y; z", err);
    r->k[i] = hil_v3_scale(r->k[i], 1.0 / n);

    int j = i - 1;
    if (hil_config_get_double(cfg, group, "theta_min", &r->theta_min[j], err) < 0 ||
        hil_config_get_double(cfg, group, "theta_max", &r->theta_max[j], err) < 0)
        return -1;
    if (!(r->theta_min[j] < r->theta_max[j])) {
        char what[96];
        g_snprintf(what, sizeof what, "a value above theta_min (%.17g rad)", r->theta_min[j]);
        return hil_config_error_value(cfg, group, "theta_max", what, err);
    }
    return get_positive(cfg, group, "theta_dot_max", "a positive joint rate limit in rad/s", &r->theta_dot_max[j], err);
}

static int load(hil_config_t *cfg, hil_robot_t *r, GError **err)
{
    const char *name;
    long joints;
    if (hil_config_get_string(cfg, "robot", "name", &name, err) < 0 ||
        hil_config_get_int_in(cfg, "robot", "joints", HIL_NJ, HIL_NJ, &joints, err) < 0)
        return -1;
    r->n = (int)joints;

    if (get_positive(cfg, "base", "mass", "a positive mass in kg", &r->m[0], err) < 0 ||
        get_inertia(cfg, "base", &r->I[0], err) < 0 || hil_config_get_vec3(cfg, "base", "b", &r->b[0], err) < 0 ||
        hil_config_get_vec3(cfg, "base", "size", &r->size_B, err) < 0)
        return -1;
    if (!(r->size_B.x > 0.0 && r->size_B.y > 0.0 && r->size_B.z > 0.0) || !hil_v3_isfinite(r->size_B))
        return hil_config_error_value(cfg, "base", "size", "three positive edge lengths in m", err);
    r->a[0] = hil_v3_zero();
    r->k[0] = hil_v3_zero();

    for (int i = 1; i <= r->n; i++)
        if (load_link(cfg, i, r, err) < 0)
            return -1;

    double q[4];
    if (hil_config_get_doubles(cfg, "end_effector", "q_6E", q, 4, err) < 0)
        return -1;
    hil_quat_t q_6E = hil_quat_load(q);
    if (!(fabs(hil_quat_norm(q_6E) - 1.0) < 1e-6))
        return hil_config_error_value(cfg, "end_effector", "q_6E", "a unit quaternion w; x; y; z", err);
    r->q_6E = hil_quat_normalize(q_6E);

    return hil_config_finish(cfg, err);
}

int hil_robot_load(const char *path, hil_robot_t *robot, GError **err)
{
    hil_config_t *cfg = hil_config_load(path, err);
    if (!cfg)
        return -1;
    hil_robot_t r = {0};
    int rc = load(cfg, &r, err);
    hil_config_destroy(cfg);
    if (rc == 0)
        *robot = r;
    return rc;
}

int hil_robot_b0_in_envelope(const hil_robot_t *robot, hil_vec3_t b0_B)
{
    return hil_v3_isfinite(b0_B) && fabs(b0_B.x) <= robot->size_B.x && fabs(b0_B.y) <= robot->size_B.y &&
           fabs(b0_B.z) <= robot->size_B.z;
}

void hil_robot_set_base(hil_robot_t *robot, double m0, hil_vec3_t b0_B)
{
    robot->m[0] = m0;
    robot->b[0] = b0_B;
}

void hil_robot_set_base_scaled(hil_robot_t *robot, double m0, hil_vec3_t b0_B)
{
    double k = m0 / robot->m[0];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            robot->I[0].m[r][c] *= k;
    hil_robot_set_base(robot, m0, b0_B);
}

double hil_robot_arm_mass(const hil_robot_t *robot)
{
    double M_m = 0.0;
    for (int i = 1; i <= robot->n; i++)
        M_m += robot->m[i];
    return M_m;
}

double hil_robot_total_mass(const hil_robot_t *robot) { return robot->m[0] + hil_robot_arm_mass(robot); }

double hil_robot_gamma(const hil_robot_t *robot) { return -1.0 / hil_robot_total_mass(robot); }
