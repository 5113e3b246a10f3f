/* The hil-rigfeed process (camera/rigfeed_app.h). */
#include "camera/rigfeed_app.h"

#include <math.h>

#include "common/hil_math.h"
#include "hil/hil_rig_state_t.h"

int rigfeed_app_parsed(hil_proc_t *p, void *app, GError **err)
{
    (void)p;
    rigfeed_app_t *a = app;
    if (!(a->rate > 0 && a->rate <= 10000 && a->from > 0.05 && a->to > 0.05 && a->approach > 0 && a->batch >= 0 &&
          a->batch <= 1)) {
        g_set_error(err, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
                    "expected --rate in (0, 10000], --from, --to > 0.05 m, --approach > 0, --batch in [0, 1] s");
        return HIL_EXIT_USAGE;
    }
    a->period = (int64_t)llround(1e6 / a->rate);
    hil_proc_publishes(p, "RIG_STATE", a->rate); /* its batches: within the burst of a second */
    a->batch_us = (int64_t)llround(a->batch * 1e6);
    a->t0 = -1;
    return HIL_PROC_CONTINUE;
}

int64_t rigfeed_app_step(hil_proc_t *p, void *app, int64_t now)
{
    rigfeed_app_t *a = app;
    if (a->t0 < 0)
        a->t0 = a->cycle = now;
    for (; a->cycle <= now; a->cycle += a->period) {
        double t = (double)(a->cycle - a->t0) * 1e-6, s = fmin(1.0, t / a->approach);
        double d = a->from + (a->to - a->from) * s;
        hil_rig_state_t m = {
            .utime = a->cycle, .seq = a->seq++, .q_LC = {1, 0, 0, 0}, .state = HIL_RIG_STATE_T_STATE_TRACKING};
        m.p_LM[0] = 0.02 * sin(0.7 * t) + (t >= a->lost_from && t < a->lost_to ? 1.0 : 0.0);
        m.p_LM[1] = 0.01 * cos(0.5 * t);
        m.p_LM[2] = d;
        hil_quat_store(hil_quat_exp(hil_v3(0.17 * sin(0.3 * t), 0.17 * sin(0.4 * t), 0.05 * sin(0.2 * t))), m.q_LM);
        if (HIL_PROC_PUBLISH(p, "RIG_STATE", hil_rig_state_t, &m) != 0)
            return HIL_PROC_DONE; /* the skeleton ends the run with HIL_EXIT_FAILURE */
    }
    /* the next cycle's time, or the first wake of the batch grid at or after it */
    return a->batch_us > 0 ? (a->cycle - a->t0 + a->batch_us - 1) / a->batch_us * a->batch_us + a->t0 : a->cycle;
}
