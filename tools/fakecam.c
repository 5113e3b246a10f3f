/* Test camera from truth (tools/fakecam.h). Written with quaternions, apart
 * from the controller's matrices, so that tests can cross-check the two. */
#include "tools/fakecam.h"

#include "common/hil_frames.h"
#include "common/hil_scenario.h"

int fakecam_geom_load(const char *frames_path, const char *scenario_path, fakecam_geom_t *g, GError **err)
{
    hil_frames_t f;
    if (hil_frames_load(frames_path, &f, err) != 0)
        return -1;
    g->p_EC = f.p_EC;
    g->q_EC = f.q_EC;
    g->p_GM = f.p_GM;
    g->q_GM = f.q_GM;
    hil_scenario_t s;
    if (hil_scenario_load(scenario_path, HIL_SCN_TARGET, &s, err) != 0)
        return -1;
    g->p_TG = s.target.p_TG;
    g->q_TG = s.target.q_TG;
    return 0;
}

int fakecam_pose(const fakecam_geom_t *g, hil_vec3_t p_IE, hil_quat_t q_IE, hil_vec3_t p_IT, hil_quat_t q_IT,
                 hil_vec3_t *p_CM, hil_quat_t *q_CM)
{
    hil_quat_t q_IC = hil_quat_mul(q_IE, g->q_EC);
    hil_vec3_t p_IC = hil_v3_add(p_IE, hil_quat_rotate(q_IE, g->p_EC));
    hil_quat_t q_IG = hil_quat_mul(q_IT, g->q_TG);
    hil_vec3_t p_IG = hil_v3_add(p_IT, hil_quat_rotate(q_IT, g->p_TG));
    hil_quat_t q_IM = hil_quat_mul(q_IG, g->q_GM);
    hil_vec3_t p_IM = hil_v3_add(p_IG, hil_quat_rotate(q_IG, g->p_GM));
    *q_CM = hil_quat_normalize(hil_quat_mul(hil_quat_conj(q_IC), q_IM));
    *p_CM = hil_quat_rotate(hil_quat_conj(q_IC), hil_v3_sub(p_IM, p_IC));
    return p_CM->z > 0.0;
}

void fakecam_noise(hil_rand_t *rng, double sigma_p, double sigma_phi, hil_vec3_t *p_CM, hil_quat_t *q_CM)
{
    double n[6];
    for (int i = 0; i < 6; i++)
        n[i] = hil_rand_normal(rng);
    *p_CM = hil_v3_add(*p_CM, hil_v3(sigma_p * n[0], sigma_p * n[1], sigma_p * n[2]));
    hil_vec3_t d = hil_v3(sigma_phi * n[3], sigma_phi * n[4], sigma_phi * n[5]);
    *q_CM = hil_quat_normalize(hil_quat_mul(hil_quat_exp(d), *q_CM));
}
