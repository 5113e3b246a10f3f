/* hil-launch: run a process set (a config/sets/ file, launch/hil_set.h) as
 * one run of the testbed: start it in dependency order, watch every
 * process's heartbeats, end the run by itself (--until done, a duration, a
 * timeout, a failure), stop the set in order (clock and producers first,
 * the recorder last after a drain) and leave a run directory with the
 * log, the configs used, every process's output and a manifest.
 * This is its command line; the run is launch/launch_run.h's. */
#include <stdio.h>

#include "launch/launch_run.h"

int main(int argc, char **argv)
{
    launch_opts_t opts, *o = &opts;
    launch_opts_init(o);
    GOptionEntry entries[] = {
        {"scenario", 0, 0, G_OPTION_ARG_FILENAME, &o->scenario,
         "Scenario file for {scenario} (default config/scenario/paper.ini)", "FILE"},
        {"lockstep", 0, 0, G_OPTION_ARG_NONE, &o->lockstep, "Run in lockstep (default: the set's mode)", NULL},
        {"realtime", 0, 0, G_OPTION_ARG_NONE, &o->realtime, "Run in real time (default: the set's mode)", NULL},
        {"until", 0, 0, G_OPTION_ARG_STRING, &o->until,
         "done: end at the controller's CAPTURED (exit 0) or ABORT (exit 3)", "done"},
        {"duration", 'd', 0, G_OPTION_ARG_DOUBLE, &o->duration,
         "Seconds to run (lockstep: simulated; default: the set's duration; 0 and none: until stopped)", "S"},
        {"timeout", 't', 0, G_OPTION_ARG_DOUBLE, &o->timeout,
         "Wall seconds after which the run ends as timeout (exit 4)", "S"},
        {"only", 0, 0, G_OPTION_ARG_STRING, &o->only, "Start only these processes (comma-separated names)", "NAMES"},
        {"host", 0, 0, G_OPTION_ARG_STRING, &o->host,
         "Start only the processes with this host tag (the rest run on other hosts)", "TAG"},
        {"run-dir", 0, 0, G_OPTION_ARG_FILENAME, &o->run_dir,
         "Run directory to create (default runs/<UTC time>, -2, -3 ... if taken)", "DIR"},
        {"lcm-url", 'u', 0, G_OPTION_ARG_STRING, &o->lcm_url,
         "LCM URL of the set; 'auto': a free port of its own (default $LCM_DEFAULT_URL, else LCM's)", "URL"},
        {"auto-ports", 0, 0, G_OPTION_ARG_STRING, &o->auto_ports,
         "Port range of --lcm-url auto on 239.255.76.67 (default 7700-7899)", "LO-HI"},
        {"lanes", 0, 0, G_OPTION_ARG_STRING, &o->lanes,
         "on: the busiest channels on ports of their own (HIL_LCM_LANES, docs/LOCKSTEP.md); off: one port; "
         "auto: on in lockstep (default: the set's [set] lanes, else auto)",
         "on|off|auto"},
        {"auth", 0, 0, G_OPTION_ARG_STRING, &o->auth,
         "on: every message sealed and checked with the set's key; auto: on when the URL's ttl > 0 (default: the "
         "set's [set] auth, else auto)",
         "on|off|auto"},
        {"key-file", 0, 0, G_OPTION_ARG_FILENAME, &o->key_file, "The set's key (hil-keygen; default [set] key_file)",
         "PATH"},
        {"append-args", 0, 0, G_OPTION_ARG_STRING_ARRAY, &o->append_args,
         "Append ARGS to process PROCESS's args (repeatable; hil-campaign's arms)", "PROCESS:ARGS"},
        {"seed", 's', 0, G_OPTION_ARG_INT64, &o->seed, "Seed for {seed} and {seed+N} (default 1)", "N"},
        {"run-id", 0, 0, G_OPTION_ARG_STRING, &o->run_id_hex,
         "The run's id, 16 hex digits (default: drawn; give every host's hil-launch of a set the same), or none: "
         "the processes take every run",
         "HEX|none"},
        {"bin", 0, 0, G_OPTION_ARG_FILENAME, &o->bin,
         "Where executables named without '/' are found first (default: hil-launch's directory)", "DIR"},
        {"probe", 0, 0, G_OPTION_ARG_DOUBLE, &o->probe,
         "Seconds to listen for another set on the URL before starting (default 1.5; 0: no check)", "S"},
        {"warmup", 0, 0, G_OPTION_ARG_DOUBLE, &o->warmup,
         "Wall s after a process's start at which its RSS baseline is taken for the manifest (default 10)", "S"},
        {"dry-run", 'n', 0, G_OPTION_ARG_NONE, &o->dry_run, "Check the set and print the commands; start nothing",
         NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    char *desc = launch_help_description();
    g_autoptr(GOptionContext) ctx = g_option_context_new("SET - run a process set of the HIL testbed");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_option_context_set_description(ctx, desc);
    g_autoptr(GError) err = NULL;
    int status = 2;
    if (!g_option_context_parse(ctx, &argc, &argv, &err))
        fprintf(stderr, "hil-launch: %s\n", err->message);
    else if (argc != 2)
        fprintf(stderr, "hil-launch: expected one SET file, got %d arguments (see --help)\n", argc - 1);
    else if (launch_opts_check(o, &err) != 0)
        fprintf(stderr, "hil-launch: %s\n", err->message);
    else
        status = launch_run(o, argv[1]);
    g_free(desc);
    launch_opts_clear(o);
    return status;
}
