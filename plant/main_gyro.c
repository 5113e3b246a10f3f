/* hil-gyro: the carrier's gyro and attitude solution (plant/gyro.h), run by
 * the process skeleton (common/hil_proc.h) around plant/gyro_app.h.
 * PLANT_TRUTH in, GYRO out at the configured rate. Exit: 0 on
 * SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or config; 1
 * when LCM fails or on a clock ABORT. */
#include "common/hil_proc.h"
#include "hil/hil_plant_truth_t.h"
#include "plant/gyro_app.h"

static const hil_proc_sub_t subs[] = {
    {"PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), gyro_app_on_truth, 0},
    {NULL, NULL, NULL, 0},
};

int main(int argc, char **argv)
{
    gyro_app_t a = {0};
    GOptionEntry entries[] = {
        {"config", 'c', 0, G_OPTION_ARG_FILENAME, &a.cfg_path, "Gyro config (default config/gyro.ini)", "FILE"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    const hil_proc_def_t def = {
        .cli =
            {
                .prog = "hil-gyro",
                .parameter = "- gyro emulator of the carrier satellite",
                .summary = "PLANT_TRUTH in; GYRO (rate with ARW, bias, bias random walk, scale "
                           "factor, quantisation; attitude solution with noise) out "
                           "(docs/JOINTS_GYRO.md).\n"
                           "Exit: 0 on SIGINT/SIGTERM or the clock's STOP; 2 on a bad command line or "
                           "config; 1 when LCM fails or on a clock ABORT.",
                .entries = entries,
                .options = HIL_CLI_NODE | HIL_CLI_SEED,
                .seed_help = "Seed of the gyro and attitude noise (default 1)",
            },
        .subs = subs,
        .configure = gyro_app_configure,
        .step = gyro_app_step,
        .destroy = gyro_app_destroy,
    };
    return hil_proc_main(&def, &a, argc, argv);
}
