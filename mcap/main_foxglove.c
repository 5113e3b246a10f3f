/* hil-foxglove: a running set shown live in Foxglove over its WebSocket
 * protocol (the Foxglove SDK's server), with hil-mcap's schemas and scene;
 * run by the process skeleton (common/hil_proc.h) around
 * mcap/foxglove_app.h. */
#include "mcap/foxglove_app.h"

int main(int argc, char **argv)
{
    foxglove_app_t a = {.port = 8765};
    GOptionEntry entries[] = {
        {"run-dir", 'd', 0, G_OPTION_ARG_FILENAME, &a.run_dir,
         "the set's run directory (hil-launch --run-dir): the scene's scenario, robot, rig and camera files, and "
         "from manifest.ini the set's LCM URL (unless --lcm-url), lanes and run id (unless set in the environment)",
         "DIR"},
        {"host", 0, 0, G_OPTION_ARG_STRING, &a.host, "address to serve on (default 127.0.0.1: this host only)", "ADDR"},
        {"port", 'p', 0, G_OPTION_ARG_INT, &a.port, "TCP port (default 8765, Foxglove's; 0: any free one)", "N"},
        {"python", 0, 0, G_OPTION_ARG_FILENAME, &a.python,
         "the Python with the foxglove-sdk package (default: env HIL_MCAP_PYTHON, else the build's venv)", "PATH"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-foxglove",
                .parameter = "- serve the bus to Foxglove live (WebSocket)",
                .summary = "Every channel of the bus as hil-mcap writes it (JSON, schema hil.<type>) and its scene\n"
                           "(/tf, /scene/space, /scene/rig, /camera/image, /camera/calibration, /fig7), served\n"
                           "by the Foxglove SDK's WebSocket server at ws://ADDR:N: in Foxglove, Open connection,\n"
                           "Foxglove WebSocket, then the layout docs/foxglove-layout.json. Read-only: clients\n"
                           "cannot publish, call services or set parameters. A listener: it never slows a\n"
                           "lockstep run. Log time: the arrival time.\n"
                           "Exit: 0 on SIGINT/SIGTERM; 1 LCM failed or the server ended; 2 bad command line or\n"
                           "config.",
                .entries = entries,
                .options = HIL_CLI_LCM_URL | HIL_CLI_NAME,
            },
        .configure = foxglove_app_configure,
        .connect = foxglove_app_connect,
        .poll = foxglove_app_poll,
        .finish = foxglove_app_finish,
        .destroy = foxglove_app_destroy,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
