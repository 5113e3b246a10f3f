/* hil-rsi-robot: an emulated KUKA robot controller on RSI (rig/rsi.h,
 * docs/RIG.md "RSI"), for tests and for labs without a robot at hand. It
 * plays one robot's side: every cycle (config/rig/rsi.ini, 4 ms) it sends
 * its packet to the sensor (hil-rig --rsi), takes the answer that echoes
 * the IPOC within the cycle, and moves the KR16's joints to its start pose
 * plus the axis corrections (AK) within the axis, speed and acceleration
 * limits (config/rig/kr16.ini, the servo model of config/rig/rig.ini).
 * It counts late answers and stops as a robot does past the late limit or
 * on a correction beyond the envelope. Exit: 0 on SIGINT/SIGTERM, --seconds
 * or --cycles; 1 when it stopped or the socket failed; 2 on a bad command
 * line or config. */
#include "common/hil_cli.h"
#include "rig/rsi.h"

int main(int argc, char **argv)
{
    rig_rsi_robot_opts_t o = {0};
    GOptionEntry entries[] = {
        {"rsi", 'c', 0, G_OPTION_ARG_FILENAME, &o.rsi_path, "RSI config (default config/rig/rsi.ini)", "FILE"},
        {"robot-name", 'R', 0, G_OPTION_ARG_STRING, &o.robot_name, "Which robot of the config: A or B (default A)",
         "A|B"},
        {"robot", 'r', 0, G_OPTION_ARG_FILENAME, &o.robot_path,
         "Robot geometry and limits (default config/rig/kr16.ini)", "FILE"},
        {"rig", 0, 0, G_OPTION_ARG_FILENAME, &o.rig_path,
         "The servo model, its [servo] group (default config/rig/rig.ini)", "FILE"},
        {"start", 0, 0, G_OPTION_ARG_STRING, &o.start,
         "Start pose A1..A6 in deg, where the operator jogged the robot (default: [robot_x] start_deg)",
         "A1,A2,A3,A4,A5,A6"},
        {"sensor", 0, 0, G_OPTION_ARG_STRING, &o.sensor, "The sensor's address (default: bind and port of the config)",
         "HOST:PORT"},
        {"seconds", 0, 0, G_OPTION_ARG_DOUBLE, &o.seconds, "Stop after this many seconds (default: until a signal)",
         "S"},
        {"cycles", 0, 0, G_OPTION_ARG_INT64, &o.cycles, "Stop after this many cycles (default: until a signal)", "N"},
        {"wait", 0, 0, G_OPTION_ARG_DOUBLE, &o.wait, "Give up when the sensor has not answered within S (default 30)",
         "S"},
        {"stats", 0, 0, G_OPTION_ARG_FILENAME, &o.stats_path,
         "Write the figures (cycles, late, answer latency p50/p99/max) as key=value lines", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_auto(hil_cli_t) cli = {
        .prog = "hil-rsi-robot",
        .parameter = "- an emulated KUKA robot controller on RSI (one robot)",
        .summary = "Sends the robot's RSI packet (RIst, AIPos, Delay, IPOC) every cycle, integrates the sensor's axis "
                   "corrections (AK, from the start pose; or with [rsi] receive = RKorr the flange's Cartesian ones, "
                   "through the inverse kinematics) with the KR16's limits, counts late answers (no answer "
                   "echoing the IPOC within the cycle; from the sensor's first answer on) and stops past the late "
                   "limit. At the end it prints its figures: cycles, late answers, answer latency p50, p99, max.\n"
                   "Exit: 0 on SIGINT/SIGTERM, --seconds or --cycles; 1 stopped (late limit, envelope), no sensor "
                   "within --wait, or a socket error; 2 a bad command line or config.",
        .entries = entries,
    };
    int rc = hil_cli_parse(&cli, &argc, &argv) != 0 ? 2 : rig_rsi_robot_main(&o, cli.prog);
    g_free(o.rsi_path);
    g_free(o.robot_name);
    g_free(o.robot_path);
    g_free(o.rig_path);
    g_free(o.start);
    g_free(o.sensor);
    g_free(o.stats_path);
    return rc;
}
