/* The command line of the testbed's processes: the options every node
 * shares (--lcm-url, --clock, --name, and --seed where a process has noise)
 * with one text and one meaning everywhere, parsed together with the
 * process's own entries.
 *
 *   GOptionEntry entries[] = {{"config", 'c', ...}, {NULL, 0, 0, 0, NULL, NULL, NULL}};
 *   g_auto(hil_cli_t) cli = {.prog = "hil-gyro", .parameter = "- gyro emulator",
 *                            .entries = entries, .options = HIL_CLI_NODE | HIL_CLI_SEED,
 *                            .seed_help = "Seed of the gyro noise (default 1)"};
 *   if (hil_cli_parse(&cli, &argc, &argv) != 0)
 *       return 2;
 *   hil_node_t *node = hil_node_create(cli.name, cli.lcm_url, &err);
 *
 * A hil_cli_t is a value on main's stack; g_auto() (or hil_cli_clear())
 * frees the strings it owns. */
#pragma once

#include <glib.h>

#include "common/hil_clock.h"

#ifdef __cplusplus
extern "C" {
#endif

/* hil_cli_t.options: the common options offered, listed in --help after the
 * process's own entries in this order. */
#define HIL_CLI_LCM_URL 0x1u /* -u, --lcm-url=URL */
#define HIL_CLI_CLOCK 0x2u   /* -k (or clock_short), --clock=MODE */
#define HIL_CLI_SEED 0x4u    /* -s, --seed=N (default 1) */
#define HIL_CLI_NAME 0x8u    /* -n, --name=NAME (default prog) */
#define HIL_CLI_NODE (HIL_CLI_LCM_URL | HIL_CLI_CLOCK | HIL_CLI_NAME)
/* --print-rates: print the rate of every channel the process publishes, from
 * its config, and end (hil_proc.h; hil-launch asks each producer) */
#define HIL_CLI_RATES 0x10u

typedef struct hil_cli {
    /* Set by the caller (the strings are not copied and must outlive the parse). */
    const char *prog;            /* "hil-joints": default --name, prefix of messages */
    const char *parameter;       /* g_option_context_new()'s text: "- joint electronic simulator" */
    const char *summary;         /* --help's summary, or NULL */
    const char *description;     /* --help's text after the options, or NULL */
    const GOptionEntry *entries; /* the process's own, NULL-terminated, or NULL */
    unsigned options;            /* HIL_CLI_* bits */
    char clock_short;            /* --clock's short letter; 0: 'k' */
    hil_clock_mode_t clock_default;
    const char *seed_help; /* --seed's help text (says what the seed draws) */
    int max_positional;    /* arguments allowed after the options (0: none; more is an error) */

    /* Filled by hil_cli_parse(). */
    gchar *lcm_url; /* NULL: $LCM_DEFAULT_URL or LCM's default */
    hil_clock_mode_t clock;
    const char *name; /* --name, or prog */
    gint64 seed;
    gboolean print_rates; /* --print-rates given (HIL_CLI_RATES) */

    gchar *clock_arg, *name_arg; /* private: the option strings */
} hil_cli_t;

/* Parse argv (GLib removes what it consumed) against cli->entries and the
 * common options, then --clock. 0, or -1 after printing one line to stderr
 * ("prog: Unknown option --bogus", "NAME: --clock: expected realtime or
 * lockstep, got 'x'", "prog: unexpected argument 'x'"): the caller exits
 * with its bad-command-line status. Arguments left after the options (in
 * argv[1..]) are an error beyond cli->max_positional.
 * --help prints and exits 0 inside GLib, as before. Call hil_cli_clear()
 * (g_auto does) on every path. */
int hil_cli_parse(hil_cli_t *cli, int *argc, char ***argv);

/* Free the strings cli owns (cli->lcm_url becomes NULL, cli->name prog).
 * Safe to call twice. */
void hil_cli_clear(hil_cli_t *cli);

G_DEFINE_AUTO_CLEANUP_CLEAR_FUNC(hil_cli_t, hil_cli_clear)

#ifdef __cplusplus
}
#endif
