/* The hil-chainlink process, a diagnostic lockstep participant for tests
 * of the clock protocol (docs/LOCKSTEP.md): every period it publishes on
 * OUT a joint_cmd_t whose theta_dot_d is a deterministic mix of the last
 * message handled on IN and the time, so that any change in what was
 * handled before a step shows in the bytes published. With --mix-heard it
 * also mixes in the simulated time at which it handled its newest input
 * (the tick that delivered it): a deliberately wrong participant, whose
 * output depends on the clock's schedule and not only on its inputs, for
 * the test that the dense and the sparse schedule give the same log
 * (tests/test_lockstep.c; docs/LOCKSTEP.md, "Schedule"). Used by
 * tools/main_chainlink.c through the skeleton (common/hil_proc.h). */
#pragma once

#include "common/hil_proc.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct chainlink_app {
    gchar *in_ch;  /* --in, NULL: no input */
    gchar *out_ch; /* --out, required */
    gint64 period_us;
    gboolean mix_heard; /* --mix-heard */
    hil_proc_t *proc;

    double in[6];
    int64_t n_in;
    int64_t in_utime;
    int64_t in_heard; /* hil_proc_now() when the newest input was handled */
    int64_t seq, next;
    int started;
} chainlink_app_t;

/* hil_proc_def_t callbacks; app is a chainlink_app_t. */
int chainlink_app_configure(hil_proc_t *p, void *app, GError **err);
int chainlink_app_connect(hil_proc_t *p, void *app, GError **err);
int64_t chainlink_app_step(hil_proc_t *p, void *app, int64_t now);

#ifdef __cplusplus
}
#endif
