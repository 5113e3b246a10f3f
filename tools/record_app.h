/* The hil-record process: every message on the channels into an LCM log
 * (lcm-logger's format). In lockstep a participant, stamping events with
 * simulated time; in real time a plain recorder. Used by
 * tools/main_record.c through the skeleton (common/hil_proc.h). */
#pragma once

#include "common/hil_proc.h"
#include "tools/recorder.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct record_app {
    gchar *out;   /* --out, required */
    gchar *regex; /* --channels, NULL: .* */

    hil_proc_t *proc;
    rec_log_t *log; /* write-and-verify writer (tools/recorder.h) */
} record_app_t;

/* hil_proc_def_t callbacks; app is a record_app_t. */
int record_app_configure(hil_proc_t *p, void *app, GError **err);
int record_app_connect(hil_proc_t *p, void *app, GError **err);
int record_app_finish(hil_proc_t *p, void *app, int status);
void record_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
