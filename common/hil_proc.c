/* The process skeleton (common/hil_proc.h). */
#include "common/hil_proc.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_time.h"

#include "hil/hil_heartbeat_t.h"

#define HIL_PROC_HEARTBEAT_US 1000000

struct hil_proc {
    const hil_proc_def_t *def;
    hil_cli_t cli;
    hil_node_t *node;
    hil_clock_t *clk;
    int failed;
    int64_t intruded_mono; /* when the node first reported a second publisher (0: never) */
    int nargs;             /* the arguments after the options */
    char **args;
    GPtrArray *pub_ch; /* hil_proc_publishes(): channels (owned) */
    GArray *pub_hz;    /* and their rates (double) */
};

void hil_proc_publishes(hil_proc_t *p, const char *channel, double rate_hz)
{
    if (!channel || !isfinite(rate_hz) || !(rate_hz > 0.0))
        return;
    for (guint i = 0; i < p->pub_ch->len; i++)
        if (strcmp(g_ptr_array_index(p->pub_ch, i), channel) == 0) {
            double *hz = &g_array_index(p->pub_hz, double, i);
            if (rate_hz > *hz)
                *hz = rate_hz;
            return;
        }
    g_ptr_array_add(p->pub_ch, g_strdup(channel));
    g_array_append_val(p->pub_hz, rate_hz);
}

int hil_proc_rates_only(const hil_proc_t *p) { return p->cli.print_rates; }

/* --print-rates: what hil_proc_publishes() was told, "CHANNEL HZ" a line. */
static int print_rates(const hil_proc_t *p)
{
    for (guint i = 0; i < p->pub_ch->len; i++) {
        char hz[G_ASCII_DTOSTR_BUF_SIZE];
        g_ascii_dtostr(hz, sizeof hz, g_array_index(p->pub_hz, double, i));
        printf("%s %s\n", (const char *)g_ptr_array_index(p->pub_ch, i), hz);
    }
    return fflush(stdout) == 0 ? HIL_EXIT_OK : HIL_EXIT_FAILURE;
}

const hil_cli_t *hil_proc_cli(const hil_proc_t *p) { return &p->cli; }

const char *hil_proc_name(const hil_proc_t *p) { return p->cli.name; }

int hil_proc_nargs(const hil_proc_t *p) { return p->nargs; }

const char *hil_proc_arg(const hil_proc_t *p, int i) { return i >= 0 && i < p->nargs ? p->args[i] : NULL; }

void hil_proc_set_lcm_url(hil_proc_t *p, const char *url)
{
    g_free(p->cli.lcm_url);
    p->cli.lcm_url = g_strdup(url);
}

hil_node_t *hil_proc_node(hil_proc_t *p) { return p->node; }

hil_clock_t *hil_proc_clock(hil_proc_t *p) { return p->clk; }

int64_t hil_proc_now(const hil_proc_t *p)
{
    if (p->clk)
        return hil_clock_now(p->clk);
    return p->def->poll && p->node ? hil_wall_utime() : 0;
}

int hil_proc_publish(hil_proc_t *p, const char *channel, const hil_msg_type_t *type, const void *msg)
{
    if (hil_node_publish(p->node, channel, type, msg) == 0)
        return 0;
    fprintf(stderr, "%s: publish on %s failed\n", hil_proc_name(p), channel);
    p->failed = 1;
    return -1;
}

void hil_proc_fail(hil_proc_t *p, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    g_autofree gchar *msg = g_strdup_vprintf(fmt, ap);
    va_end(ap);
    fprintf(stderr, "%s: %s\n", hil_proc_name(p), msg);
    p->failed = 1;
}

int hil_proc_read_config(const char *path, int (*read)(hil_config_t *cfg, void *out, GError **err), void *out,
                         GError **err)
{
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = read(c, out, err) != 0 || hil_config_finish(c, err) != 0 ? -1 : 0;
    hil_config_destroy(c);
    return rc;
}

/* The option strings GLib allocated into the process's entries. */
static void free_option_strings(const GOptionEntry *e)
{
    for (; e && e->long_name; e++) {
        if (e->arg == G_OPTION_ARG_STRING || e->arg == G_OPTION_ARG_FILENAME)
            g_clear_pointer((gchar **)e->arg_data, g_free);
        else if (e->arg == G_OPTION_ARG_STRING_ARRAY || e->arg == G_OPTION_ARG_FILENAME_ARRAY)
            g_clear_pointer((gchar ***)e->arg_data, g_strfreev);
    }
}

/* A second publisher on a command channel (hil_node_second_publisher()):
 * nonzero when the loop is to end, i.e. the process is safe: it reports
 * SAFE (its watchdog on the closed channel), the channel was CLOCK
 * (nothing moves without ticks), or HIL_PROC_SAFE_WAIT_US passed. */
static int intruded_and_safe(hil_proc_t *p)
{
    const char *ch = hil_node_second_publisher(p->node, NULL);
    if (!ch)
        return 0;
    int64_t now = hil_mono_us();
    if (!p->intruded_mono)
        p->intruded_mono = now;
    return strcmp(ch, "CLOCK") == 0 || hil_node_state(p->node) == HIL_HEARTBEAT_T_STATE_SAFE ||
           now - p->intruded_mono >= HIL_PROC_SAFE_WAIT_US;
}

/* The loop of a process driven by the bus (def->poll); returns the exit
 * status. */
static int poll_loop(hil_proc_t *p, void *app, int64_t hb_us)
{
    while (!hil_node_should_stop(p->node)) {
        if (hil_node_handle(p->node, HIL_PROC_POLL_MS) < 0) {
            fprintf(stderr, "%s: LCM failure\n", hil_proc_name(p));
            return HIL_EXIT_FAILURE;
        }
        int64_t now = hil_proc_now(p);
        int done = p->def->poll(p, app, now);
        if (p->failed)
            return HIL_EXIT_FAILURE;
        if (done || intruded_and_safe(p))
            break;
        hil_node_heartbeat(p->node, now, hb_us);
    }
    return HIL_EXIT_OK;
}

/* The loop paced by the clock (def->step, or none: follow the clock);
 * returns the exit status. */
static int clock_loop(hil_proc_t *p, void *app, int64_t hb_us)
{
    const hil_proc_def_t *def = p->def;
    int rc;
    if (!def->step) {
        rc = hil_clock_wait(p->clk, HIL_CLOCK_NEVER);
    } else {
        int64_t next = hil_clock_now(p->clk);
        while ((rc = hil_clock_wait(p->clk, next)) == HIL_CLOCK_OK) {
            int64_t now = hil_clock_now(p->clk);
            next = def->step(p, app, now);
            if (p->failed || next == HIL_PROC_DONE || intruded_and_safe(p))
                break;
            hil_node_heartbeat(p->node, now, hb_us);
        }
    }
    if (p->failed)
        return HIL_EXIT_FAILURE;
    if (rc == HIL_CLOCK_ABORT) {
        fprintf(stderr, "%s: clock aborted at t=%.6f s\n", hil_proc_name(p), (double)hil_clock_now(p->clk) * 1e-6);
        return HIL_EXIT_FAILURE;
    }
    return HIL_EXIT_OK;
}

/* Steps 4 to 6 of hil_proc_main(); returns the exit status. */
static int run(hil_proc_t *p, void *app)
{
    const hil_proc_def_t *def = p->def;
    const char *name = hil_proc_name(p);
    g_autoptr(GError) err = NULL;
    p->node = hil_node_create(name, p->cli.lcm_url, &err);
    if (!p->node) {
        fprintf(stderr, "%s: %s\n", name, err->message);
        return hil_node_error_exit(err);
    }
    for (const hil_proc_sub_t *s = def->subs; s && s->channel; s++)
        if (hil_node_subscribe_flags(p->node, s->channel, s->type, s->flags, s->handler, app) != 0) {
            fprintf(stderr, "%s: cannot subscribe %s\n", name, s->channel);
            return HIL_EXIT_FAILURE;
        }
    if (def->connect) {
        int rc = def->connect(p, app, &err);
        if (rc != 0) {
            fprintf(stderr, "%s: %s\n", name, err ? err->message : "cannot connect");
            return rc;
        }
    }
    if (!def->poll) {
        p->clk = hil_clock_create(p->node, p->cli.clock, &err);
        if (!p->clk) {
            fprintf(stderr, "%s: %s\n", name, err->message);
            return HIL_EXIT_FAILURE;
        }
    }
    const int64_t hb_us = def->heartbeat_us > 0 ? def->heartbeat_us : HIL_PROC_HEARTBEAT_US;
    hil_node_heartbeat(p->node, hil_proc_now(p), hb_us); /* up, signals handled */
    int status = def->poll ? poll_loop(p, app, hb_us) : clock_loop(p, app, hb_us);
    char *intr = hil_node_second_publisher_describe(p->node);
    if (intr && status != HIL_EXIT_FAILURE) {
        fprintf(stderr, "%s: %s: safe, exiting %d\n", name, intr, HIL_EXIT_SECOND_PUBLISHER);
        status = HIL_EXIT_SECOND_PUBLISHER;
    }
    if (def->finish)
        status = def->finish(p, app, status);
    /* the last heartbeat names the intruder (hil-launch's manifest) */
    hil_node_set_state(p->node, HIL_HEARTBEAT_T_STATE_STOPPING, intr);
    g_free(intr);
    hil_node_heartbeat(p->node, hil_proc_now(p), 0);
    return status;
}

int hil_proc_main(const hil_proc_def_t *def, void *app, int argc, char **argv)
{
    hil_proc_t p = {.def = def, .cli = def->cli};
    p.cli.options |= HIL_CLI_RATES;
    p.pub_ch = g_ptr_array_new_with_free_func(g_free);
    p.pub_hz = g_array_new(FALSE, FALSE, sizeof(double));
    int status;
    if (hil_cli_parse(&p.cli, &argc, &argv) != 0) {
        status = HIL_EXIT_USAGE;
        goto out_cli;
    }
    p.nargs = argc - 1;
    p.args = argv + 1;
    if (def->parsed) {
        g_autoptr(GError) err = NULL;
        status = def->parsed(&p, app, &err);
        if (status != HIL_PROC_CONTINUE) {
            if (err)
                fprintf(stderr, "%s: %s\n", hil_proc_name(&p), err->message);
            goto out_app;
        }
    }
    if (def->configure) {
        g_autoptr(GError) err = NULL;
        status = def->configure(&p, app, &err);
        if (status != 0) {
            fprintf(stderr, "%s: %s\n", hil_proc_name(&p), err ? err->message : "bad configuration");
            goto out_app;
        }
    }
    if (p.cli.print_rates) {
        status = print_rates(&p);
        goto out_app;
    }
    status = run(&p, app);
    if (p.clk)
        hil_clock_destroy(p.clk);
    if (p.node)
        hil_node_destroy(p.node);
out_app:
    if (def->destroy)
        def->destroy(app);
out_cli:
    g_ptr_array_free(p.pub_ch, TRUE);
    g_array_free(p.pub_hz, TRUE);
    hil_cli_clear(&p.cli);
    free_option_strings(def->cli.entries);
    return status;
}
