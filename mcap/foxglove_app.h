/* hil-foxglove's process (mcap/main_foxglove.c is its command line): a
 * running set's bus, every channel, through hil-mcap's converter (mcap.h:
 * the same JSON schemas and the same scene) into the Foxglove SDK's
 * WebSocket server (mcap/mcap_writer.py --live, a child process fed through
 * a pipe), for Foxglove to show live. A listener, not a lockstep
 * participant: it never slows the run, and it publishes nothing but its
 * HEARTBEAT; the server offers clients nothing to publish or call. */
#pragma once

#include "common/hil_proc.h"
#include "mcap/mcap.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct foxglove_app {
    gchar *run_dir; /* --run-dir: the set's run directory, for the scene's config files (NULL: none) */
    gchar *host;    /* --host (NULL: 127.0.0.1) */
    gint port;      /* --port (default 8765) */
    gchar *python;  /* --python */

    hil_proc_t *proc;
    mcap_scene_cfg_t scene;
    FILE *pipe;
    GPid pid;
    mcap_conv_t *conv;
    int64_t received;
    int failed;
} foxglove_app_t;

/* hil_proc_def_t callbacks; app is a foxglove_app_t. */
int foxglove_app_configure(hil_proc_t *p, void *app, GError **err);
int foxglove_app_connect(hil_proc_t *p, void *app, GError **err);
int foxglove_app_poll(hil_proc_t *p, void *app, int64_t now);
int foxglove_app_finish(hil_proc_t *p, void *app, int status);
void foxglove_app_destroy(void *app);

#ifdef __cplusplus
}
#endif
