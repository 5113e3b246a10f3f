/* config/frames.ini (common/hil_frames.h). */
#include "common/hil_frames.h"

#include <math.h>

#include "common/hil_config.h"

#define QUAT_EXPECTED "a unit quaternion w; x; y; z (|1 - |q|| <= " G_STRINGIFY(HIL_FRAMES_QUAT_TOL) ")"

static int get_p(hil_config_t *c, const char *g, const char *k, hil_vec3_t *p, GError **err)
{
    if (hil_config_get_vec3(c, g, k, p, err) != 0) /* three finite numbers, or an error */
        return -1;
    if (!(hil_v3_norm(*p) <= HIL_FRAMES_P_MAX))
        return hil_config_error_value(c, g, k, "x; y; z in m with |p| <= " G_STRINGIFY(HIL_FRAMES_P_MAX), err);
    return 0;
}

static int get_q(hil_config_t *c, const char *g, const char *k, hil_quat_t *q, GError **err)
{
    double a[4];
    if (hil_config_get_doubles(c, g, k, a, 4, err) != 0)
        return -1;
    hil_quat_t r = hil_quat_load(a);
    if (!(fabs(1.0 - hil_quat_norm(r)) <= HIL_FRAMES_QUAT_TOL))
        return hil_config_error_value(c, g, k, QUAT_EXPECTED, err);
    *q = hil_quat_normalize(r);
    return 0;
}

int hil_frames_load(const char *path, hil_frames_t *out, GError **err)
{
    g_return_val_if_fail(path && out, -1);
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    hil_frames_t f;
    int rc = get_p(c, "hand_eye", "p_EC", &f.p_EC, err) || get_q(c, "hand_eye", "q_EC", &f.q_EC, err) ||
                     get_p(c, "mockup", "p_GM", &f.p_GM, err) || get_q(c, "mockup", "q_GM", &f.q_GM, err) ||
                     hil_config_finish(c, err)
                 ? -1
                 : 0;
    hil_config_destroy(c);
    if (rc == 0)
        *out = f;
    return rc;
}
