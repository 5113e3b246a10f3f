/* hil-chainlink: a diagnostic lockstep participant, for tests of the clock
 * protocol only (docs/LOCKSTEP.md). Every --period-us it publishes on --out
 * a joint_cmd_t whose theta_dot_d is a deterministic mix of the last
 * message handled on --in and the time, so that any change in what was
 * handled before a step shows in the bytes published. */
#include <stdio.h>
#include <string.h>

#include "common/hil_cli.h"
#include "common/hil_clock.h"
#include "common/hil_node.h"
#include "hil/hil_heartbeat_t.h"
#include "hil/hil_joint_cmd_t.h"

typedef struct link_state {
    double in[6];
    int64_t n_in;
    int64_t in_utime;
} link_state_t;

static hil_reject_t on_in(const void *msg, int64_t recv_utime, void *user)
{
    (void)recv_utime;
    const hil_joint_cmd_t *m = msg;
    link_state_t *st = user;
    if (!hil_all_finite(m->theta_dot_d, 6))
        return HIL_REJECT_NONFINITE;
    memcpy(st->in, m->theta_dot_d, sizeof st->in);
    st->in_utime = m->utime;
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
}

int main(int argc, char **argv)
{
    g_autofree gchar *name = NULL;
    g_autofree gchar *in_ch = NULL;
    g_autofree gchar *out_ch = NULL;
    gint64 period_us = 1000;
    GOptionEntry entries[] = {
        {"name", 'n', 0, G_OPTION_ARG_STRING, &name, "Node and participant name (default hil-chainlink)", "NAME"},
        {"in", 'i', 0, G_OPTION_ARG_STRING, &in_ch, "Input channel (joint_cmd_t); none if absent", "CHANNEL"},
        {"out", 'o', 0, G_OPTION_ARG_STRING, &out_ch, "Output channel (joint_cmd_t), required", "CHANNEL"},
        {"period-us", 'p', 0, G_OPTION_ARG_INT64, &period_us, "Publish period in us (default 1000)", "US"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    /* --name stays its own entry: its help text differs and it is listed first. */
    g_auto(hil_cli_t) cli = {
        .prog = "hil-chainlink",
        .parameter = "- diagnostic lockstep participant (tests of the clock protocol)",
        .summary = "Publishes OUT every PERIOD: a deterministic function of the last IN and the "
                   "time. Not part of the rig. Exit: 0 on STOP or SIGINT/SIGTERM, 1 on ABORT.",
        .entries = entries,
        .options = HIL_CLI_LCM_URL | HIL_CLI_CLOCK,
        .clock_short = 'c',
        .clock_default = HIL_CLOCK_LOCKSTEP,
    };
    if (hil_cli_parse(&cli, &argc, &argv) != 0)
        return 1;
    if (!out_ch || period_us <= 0) {
        fprintf(stderr, "hil-chainlink: need --out, --period-us > 0, --clock lockstep|realtime (see --help)\n");
        return 1;
    }

    const char *node_name = name ? name : "hil-chainlink";
    g_autoptr(GError) err = NULL;
    hil_node_t *node = hil_node_create(node_name, cli.lcm_url, &err);
    if (!node) {
        fprintf(stderr, "hil-chainlink: %s\n", err->message);
        return 1;
    }
    link_state_t st = {0};
    if (in_ch && hil_node_subscribe(node, in_ch, HIL_MSG(hil_joint_cmd_t), on_in, &st) != 0) {
        fprintf(stderr, "%s: cannot subscribe %s\n", node_name, in_ch);
        hil_node_destroy(node);
        return 1;
    }
    hil_clock_t *clk = hil_clock_create(node, cli.clock, &err);
    if (!clk) {
        fprintf(stderr, "%s: %s\n", node_name, err->message);
        hil_node_destroy(node);
        return 1;
    }
    hil_node_set_state(node, HIL_HEARTBEAT_T_STATE_RUNNING, NULL);
    hil_node_heartbeat(node, hil_clock_now(clk), 1000000); /* "up, signals handled" */

    int64_t seq = 0;
    int64_t next = hil_clock_now(clk);
    int rc;
    while ((rc = hil_clock_wait(clk, next)) == HIL_CLOCK_OK) {
        int64_t now = hil_clock_now(clk);
        hil_joint_cmd_t out = {.utime = now, .seq = seq++, .mode = HIL_JOINT_CMD_T_MODE_RATE};
        mix(&st, now, out.theta_dot_d);
        if (HIL_PUBLISH(node, out_ch, hil_joint_cmd_t, &out) != 0) {
            fprintf(stderr, "%s: publish failed\n", node_name);
            rc = HIL_CLOCK_ABORT;
            break;
        }
        hil_node_heartbeat(node, now, 1000000);
        /* on the period grid (no drift in real time), skipping missed cycles */
        next += period_us;
        if (next <= now)
            next = now + period_us;
    }
    if (rc == HIL_CLOCK_ABORT)
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", node_name, (double)hil_clock_now(clk) * 1e-6);
    hil_clock_destroy(clk);
    hil_node_destroy(node);
    return rc == HIL_CLOCK_ABORT ? 1 : 0;
}
