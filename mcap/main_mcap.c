/* hil-mcap: a run as an MCAP file for Foxglove (mcap/README.md).
 *
 *   hil-mcap RUN_DIR_OR_LOG -o run.mcap [--compression=zstd|lz4|none]
 *
 * Every channel of the log as JSON with its type's schema (field names,
 * units from lcmtypes/), log time and message time kept, and a 3D scene in
 * Foxglove's schemas (/tf, /scene/space, /scene/rig, /camera/image,
 * /camera/calibration). docs/OPERATIONS.md says how to open it with
 * docs/foxglove-layout.json. This is its command line; the conversion is
 * mcap/mcap.h's, the process mcap/mcap_app.h's.
 */
#include <glib.h>
#include <signal.h>
#include <stdio.h>

#include "mcap/mcap_app.h"

int main(int argc, char **argv)
{
    g_autofree char *out = NULL, *comp = NULL, *python = NULL;
    GOptionEntry entries[] = {
        {"output", 'o', 0, G_OPTION_ARG_FILENAME, &out, "write the MCAP file FILE (required)", "FILE"},
        {"compression", 'c', 0, G_OPTION_ARG_STRING, &comp, "chunk compression: zstd (default), lz4 or none", "C"},
        {"python", 0, 0, G_OPTION_ARG_FILENAME, &python,
         "the Python with the foxglove-sdk package (default: env HIL_MCAP_PYTHON, else the build's venv)", "PATH"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("RUN_DIR_OR_LOG - a run's LCM log as MCAP for Foxglove");
    g_option_context_set_description(
        ctx, "RUN_DIR_OR_LOG: a hil-launch run directory (its log; the scene's frames, robot and camera from its\n"
             "config/) or an .lcmlog (configs looked for beside it). Topics: each LCM channel by its name\n"
             "(JSON, schema hil.<type>; undecodable messages as encoding lcm), /tf (foxglove.FrameTransforms:\n"
             "I->B, E, T, T->G; L->C, M, robot_A, robot_B), /scene/space and /scene/rig (foxglove.SceneUpdate),\n"
             "/camera/image (foxglove.RawImage), /camera/calibration (foxglove.CameraCalibration).\n"
             "Log time and publish time: the recorder's timestamp (the message's utime is in its JSON).\n"
             "Exit: 0; 1 the writer failed; 2 bad command line, unreadable input or config; 3 the log is damaged\n"
             "(each damaged byte offset on stderr; the file holds what could be read).\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2 || !out) {
        fprintf(stderr, "hil-mcap: %s\n", err ? err->message : "expected RUN_DIR_OR_LOG -o FILE (see --help)");
        return MCAP_EXIT_USAGE;
    }
    /* a writer that dies shows as a failed write, not as SIGPIPE */
    signal(SIGPIPE, SIG_IGN);
    mcap_app_opts_t o = {.input = argv[1], .output = out, .compression = comp, .python = python};
    return mcap_app_run(&o);
}
