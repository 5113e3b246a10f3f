/* The hil-chainlink process (tools/chainlink_app.h). */
#include "tools/chainlink_app.h"

#include <string.h>

#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"

typedef chainlink_app_t link_state_t;

static hil_reject_t on_in(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_cmd_t *m = msg;
    link_state_t *st = user;
    if (!hil_finite_n(m->theta_dot_d, 6))
        return HIL_REJECT_NONFINITE;
    memcpy(st->in, m->theta_dot_d, sizeof st->in);
    st->in_utime = m->utime;
    st->in_heard = hil_proc_now(st->proc);
    st->n_in++;
    return HIL_ACCEPT;
}

/* value_out = f(value_in, t): bounded arithmetic, no libm, so identical on
 * every run of the same binary. */
static void mix(const link_state_t *st, int64_t t_us, double out[6])
{
    for (int i = 0; i < 6; i++)
        out[i] = 0.5 * st->in[(i + 1) % 6] - 0.25 * st->in[i] + 1e-6 * (double)(t_us % 1000003) * (double)(i + 1);
    out[0] += (double)st->n_in;            /* how many inputs were handled */
    out[5] += 1e-6 * (double)st->in_utime; /* and the newest one's time */
    if (st->mix_heard)
        out[4] += 1e-6 * (double)st->in_heard; /* when it was handled: depends on the schedule */
}

int chainlink_app_configure(hil_proc_t *p, void *app, GError **err)
{
    link_state_t *st = app;
    if (!st->out_ch || st->period_us <= 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE,
                    "need --out, --period-us > 0, --clock lockstep|realtime (see --help)");
        return HIL_EXIT_USAGE;
    }
    hil_proc_publishes(p, st->out_ch, 1e6 / (double)st->period_us);
    return 0;
}

int chainlink_app_connect(hil_proc_t *p, void *app, GError **err)
{
    link_state_t *st = app;
    st->proc = p;
    if (st->in_ch && hil_node_subscribe(hil_proc_node(p), st->in_ch, HIL_MSG(hil_joint_cmd_t), on_in, st) != 0) {
        g_set_error(err, HIL_CONFIG_ERROR, HIL_CONFIG_ERROR_VALUE, "cannot subscribe %s", st->in_ch);
        return HIL_EXIT_FAILURE;
    }
    hil_node_set_state(hil_proc_node(p), HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    return 0;
}

int64_t chainlink_app_step(hil_proc_t *p, void *app, int64_t now)
{
    link_state_t *st = app;
    if (!st->started) {
        st->started = 1;
        st->next = now;
    }
    hil_joint_cmd_t out = {.utime = now, .seq = st->seq++, .mode = HIL_JOINT_CMD_T_MODE_RATE};
    mix(st, now, out.theta_dot_d);
    HIL_PROC_PUBLISH(p, st->out_ch, hil_joint_cmd_t, &out);
    /* on the period grid (no drift in real time), skipping missed cycles */
    st->next += st->period_us;
    if (st->next <= now)
        st->next = now + st->period_us;
    return st->next;
}
