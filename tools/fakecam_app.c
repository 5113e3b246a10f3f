/* The hil-fakecam process (tools/fakecam_app.h). */
#include "tools/fakecam_app.h"

#include <math.h>

#include "hil/hil_camera_pose_t.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_plant_truth_t.h"

hil_reject_t fakecam_app_on_truth(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_plant_truth_t *m = msg;
    fakecam_app_t *a = user;
    if (!hil_finite_n(m->pe_I, 3) || !hil_finite_n(m->q_IE, 4) || !hil_finite_n(m->rt_I, 3) ||
        !hil_finite_n(m->q_IT, 4))
        return HIL_REJECT_NONFINITE;
    a->have = 1;
    a->utime = m->utime;
    a->p_IE = hil_v3_load(m->pe_I);
    a->q_IE = hil_quat_normalize(hil_quat_load(m->q_IE));
    a->p_IT = hil_v3_load(m->rt_I);
    a->q_IT = hil_quat_normalize(hil_quat_load(m->q_IT));
    return HIL_ACCEPT;
}

int fakecam_app_parsed(hil_proc_t *p, void *app, GError **err)
{
    (void)p;
    fakecam_app_t *a = app;
    if (!(a->rate > 0.0 && a->rate <= 1000.0) || !(a->phase >= 0.0) || !(a->sigma_p >= 0.0) || !(a->sigma_deg >= 0.0) ||
        !(a->fov_deg > 0.0 && a->fov_deg < 90.0) || !(a->range > 0.0) || !(a->max_age > 0.0)) {
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
                    "--rate, --phase, --sigma-*, --fov-deg, --range, --max-age out of range");
        return HIL_EXIT_USAGE;
    }
    return HIL_PROC_CONTINUE;
}

int fakecam_app_configure(hil_proc_t *p, void *app, GError **err)
{
    fakecam_app_t *a = app;
    if (fakecam_geom_load(a->frames_path ? a->frames_path : "config/frames.ini",
                          a->scenario_path ? a->scenario_path : "config/scenario/paper.ini", &a->g, err) != 0)
        return HIL_EXIT_USAGE;
    hil_scenario_t scn;
    if (hil_scenario_load(a->scenario_path ? a->scenario_path : "config/scenario/paper.ini", HIL_SCN_BLACKOUT, &scn,
                          err) != 0)
        return HIL_EXIT_USAGE;
    a->blackout = scn.blackout;
    hil_rand_seed(&a->rng, (uint64_t)hil_proc_cli(p)->seed, hil_rand_hash("hil-fakecam"));
    a->period = (int64_t)llround(1e6 / a->rate);
    hil_proc_publishes(p, "CAMERA_POSE", a->rate);
    a->sigma_phi = a->sigma_deg * M_PI / 180.0;
    a->cos_fov = cos(a->fov_deg * M_PI / 180.0);
    return 0;
}

int64_t fakecam_app_step(hil_proc_t *p, void *app, int64_t now)
{
    fakecam_app_t *a = app;
    if (!a->started) {
        /* the first measurement at --phase after the start */
        a->started = 1;
        a->t_start = now;
        a->next = now + (int64_t)llround(a->phase * 1e6);
        return a->next;
    }
    hil_node_t *node = hil_proc_node(p);
    hil_camera_pose_t m = {.utime = now, .seq = a->seq, .frame_seq = a->seq};
    m.status = HIL_CAMERA_POSE_T_STATUS_NO_DETECTION;
    m.q_CM[0] = 1.0;
    if (a->have && (double)(now - a->utime) * 1e-6 <= a->max_age) {
        hil_vec3_t pc;
        hil_quat_t q;
        int front = fakecam_pose(&a->g, a->p_IE, a->q_IE, a->p_IT, a->q_IT, &pc, &q);
        double d = hil_v3_norm(pc);
        m.utime = a->utime;
        m.latency_s = (double)(now - a->utime) * 1e-6;
        int blackout = hil_scn_blackout_at(&a->blackout, (double)(a->utime - a->t_start) * 1e-6);
        if (front && d <= a->range && pc.z >= a->cos_fov * d && !blackout) {
            fakecam_noise(&a->rng, a->sigma_p, a->sigma_phi, &pc, &q);
            m.status = HIL_CAMERA_POSE_T_STATUS_OK;
            hil_v3_store(pc, m.p_CM);
            hil_quat_store(q, m.q_CM);
            m.ambiguity = 100.0;
            /* its own noise as the covariance (phi_C, p_CM), as hil-camera's
             * pose carries its own: the controller's jump bound adds it */
            for (int k = 0; k < 3; k++) {
                m.cov[k * 6 + k] = a->sigma_phi * a->sigma_phi;
                m.cov[(k + 3) * 6 + k + 3] = a->sigma_p * a->sigma_p;
            }
        }
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    } else {
        hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_SAFE, "no fresh PLANT_TRUTH");
    }
    if (HIL_PROC_PUBLISH(p, "CAMERA_POSE", hil_camera_pose_t, &m) != 0)
        return HIL_PROC_DONE; /* the skeleton ends the run with HIL_EXIT_FAILURE */
    a->seq++;
    a->next += a->period;
    if (a->next <= now)
        a->next = now + a->period;
    return a->next;
}
