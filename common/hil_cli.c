/* The options every process shares, parsed with its own (hil_cli.h). */
#include "common/hil_cli.h"

#include <stdio.h>

int hil_cli_parse(hil_cli_t *cli, int *argc, char ***argv)
{
    cli->lcm_url = cli->clock_arg = cli->name_arg = NULL;
    cli->clock = cli->clock_default;
    cli->name = cli->prog;
    cli->seed = 1;
    cli->print_rates = FALSE;

    g_autofree gchar *name_help = g_strdup_printf("Node and lockstep participant name (default %s)", cli->prog);
    const char *clock_help =
        cli->clock_default == HIL_CLOCK_LOCKSTEP ? "lockstep (default) or realtime" : "realtime (default) or lockstep";
    const GOptionEntry all[] = {
        {"lcm-url", 'u', 0, G_OPTION_ARG_STRING, &cli->lcm_url,
         "LCM URL (default: $LCM_DEFAULT_URL or LCM's); with $HIL_LCM_LANES=on the busiest channels on ports of "
         "their own (docs/LOCKSTEP.md, Lanes)",
         "URL"},
        {"clock", cli->clock_short ? cli->clock_short : 'k', 0, G_OPTION_ARG_STRING, &cli->clock_arg, clock_help,
         "MODE"},
        {"seed", 's', 0, G_OPTION_ARG_INT64, &cli->seed, cli->seed_help, "N"},
        {"name", 'n', 0, G_OPTION_ARG_STRING, &cli->name_arg, name_help, "NAME"},
        {"print-rates", 0, 0, G_OPTION_ARG_NONE, &cli->print_rates,
         "Print the rate of each channel this process publishes (CHANNEL HZ per line, from its config) and end; "
         "hil-launch hands them to the set's receivers (docs/OPERATIONS.md, Floods)",
         NULL},
    };
    const unsigned bit[] = {HIL_CLI_LCM_URL, HIL_CLI_CLOCK, HIL_CLI_SEED, HIL_CLI_NAME, HIL_CLI_RATES};
    GOptionEntry common[G_N_ELEMENTS(all) + 1] = {{0}}; /* the offered ones, NULL-terminated */
    size_t n = 0;
    for (size_t i = 0; i < G_N_ELEMENTS(all); i++)
        if (cli->options & bit[i])
            common[n++] = all[i];

    g_autoptr(GError) err = NULL;
    g_autoptr(GOptionContext) ctx = g_option_context_new(cli->parameter);
    if (cli->summary)
        g_option_context_set_summary(ctx, cli->summary);
    if (cli->description)
        g_option_context_set_description(ctx, cli->description);
    if (cli->entries)
        g_option_context_add_main_entries(ctx, cli->entries, NULL);
    g_option_context_add_main_entries(ctx, common, NULL); /* appended: listed after the process's own */
    if (!g_option_context_parse(ctx, argc, argv, &err)) {
        fprintf(stderr, "%s: %s\n", cli->prog, err->message);
        return -1;
    }
    if (*argc - 1 > cli->max_positional) {
        /* silently ignored, a mistyped option ("-config x") would run with defaults */
        fprintf(stderr, "%s: unexpected argument '%s' (see --help)\n", cli->prog, (*argv)[1 + cli->max_positional]);
        return -1;
    }
    if (cli->name_arg)
        cli->name = cli->name_arg;
    if (cli->clock_arg && hil_clock_mode_parse(cli->clock_arg, &cli->clock) != 0) {
        fprintf(stderr, "%s: --clock: expected realtime or lockstep, got '%s'\n", cli->name, cli->clock_arg);
        return -1;
    }
    return 0;
}

void hil_cli_clear(hil_cli_t *cli)
{
    g_clear_pointer(&cli->lcm_url, g_free);
    g_clear_pointer(&cli->clock_arg, g_free);
    g_clear_pointer(&cli->name_arg, g_free);
    cli->name = cli->prog;
}
