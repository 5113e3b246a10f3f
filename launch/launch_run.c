/* One run of a process set (launch/launch_run.h): its options, its set-up
 * (the set, the URL, the run directory, every command line, the bus), the
 * main loop (launch/launch_loop.c) and what is left at the end. The
 * decisions are elsewhere: exit statuses, health and stop order in
 * launch/launch.c, what ends the run in launch/launch_judge.c; processes in
 * launch/launch_child.c, the run directory in launch/launch_rundir.c. */
#include "launch/launch_run.h"

#include <glib-unix.h>
#include <errno.h>
#include <glib/gstdio.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/random.h>
#include <unistd.h>

#include "common/hil_auth.h"
#include "common/hil_scenario.h"
#include "hil/hil_heartbeat_t.h"
#include "launch/launch_internal.h"
#include "launch/launch_rundir.h"

/* ---- options ----------------------------------------------------------------- */

void launch_opts_init(launch_opts_t *o) { *o = (launch_opts_t){.seed = 1, .probe = 1.5, .warmup = 10.0}; }

void launch_opts_clear(launch_opts_t *o)
{
    g_free(o->scenario);
    g_free(o->until);
    g_free(o->only);
    g_free(o->host);
    g_free(o->run_dir);
    g_free(o->lcm_url);
    g_free(o->bin);
    g_free(o->auto_ports);
    g_free(o->lanes);
    g_free(o->auth);
    g_free(o->key_file);
    g_free(o->run_id_hex);
    g_strfreev(o->append_args);
}

int launch_opts_check(launch_opts_t *o, GError **err)
{
    if ((o->lockstep && o->realtime) || (o->until && strcmp(o->until, "done") != 0) || !(o->duration >= 0) ||
        !(o->timeout >= 0) || !(o->probe >= 0) || !(o->warmup >= 0) || !isfinite(o->duration) ||
        !isfinite(o->timeout)) {
        g_set_error(err, HIL_SET_ERROR, 0,
                    "--lockstep and --realtime exclude each other; --until takes 'done'; --duration, "
                    "--timeout and --probe are finite seconds >= 0");
        return -1;
    }
    o->auto_lo = 7700;
    o->auto_hi = 7899;
    if (o->auto_ports && (sscanf(o->auto_ports, "%d-%d", &o->auto_lo, &o->auto_hi) != 2 || o->auto_lo < 1024 ||
                          o->auto_hi > 65535 || o->auto_lo > o->auto_hi)) {
        g_set_error(err, HIL_SET_ERROR, 0, "--auto-ports: expected LO-HI within 1024-65535, got '%s'", o->auto_ports);
        return -1;
    }
    o->run_id = 0;
    o->no_run_id = o->run_id_hex && strcmp(o->run_id_hex, "none") == 0;
    if (o->run_id_hex && !o->no_run_id && (hil_run_id_parse(o->run_id_hex, &o->run_id) != 0 || o->run_id == 0)) {
        g_set_error(err, HIL_SET_ERROR, 0, "--run-id: expected 16 hex digits, not all zero, or none, got '%s'",
                    o->run_id_hex);
        return -1;
    }
    return 0;
}

char *launch_help_description(void)
{
    char *table = launch_exit_table();
    char *desc = g_strdup_printf("Starts the processes of SET (config/sets/*.ini; format in config/sets/README.md) in\n"
                                 "dependency order, prefixes each one's output with its name, watches their\n"
                                 "HEARTBEATs, and stops the set in order (clock and producers first, recorder last\n"
                                 "after a drain) at the end: --until done, the duration, --timeout, a failure or\n"
                                 "SIGINT/SIGTERM. The run directory holds run.lcmlog (the set's recorder),\n"
                                 "logs/NAME.log, config/ (copies of the files used), launch.log and manifest.ini.\n\n"
                                 "Exit status:\n%s",
                                 table);
    g_free(table);
    return desc;
}

/* ---- the URL ------------------------------------------------------------------ */

static gboolean on_probe_end(gpointer user)
{
    launcher_t *L = user;
    g_main_loop_quit(L->loop);
    return G_SOURCE_REMOVE;
}

/* Listen on the URL for seconds before starting anything. */
static void probe(launcher_t *L, double seconds)
{
    L->probing = 1;
    g_timeout_add((guint)(seconds * 1000), on_probe_end, L);
    g_main_loop_run(L->loop);
    L->probing = 0;
}

/* Claim url on this host (launch/launch_claim.h) into L->claim_fd: 0, or
 * -1 when another launcher holds it (*holder: who, g_free()), -2 on a
 * failure (*holder: why). */
static int claim_url(launcher_t *L, const char *url, char **holder)
{
    char *names[LAUNCH_CLAIM_MAX];
    int n = launch_claim_names(url, L->lanes, L->o->host, names);
    pid_t pid = 0;
    int held = 0;
    int rc = launch_claim(names, n, L->claim_fd, &pid, &held);
    if (rc >= 0)
        L->n_claim = rc;
    else if (rc == -1)
        *holder = launch_claim_holder(pid);
    else
        *holder = g_strdup_printf("cannot claim %s: %s", url, g_strerror(errno));
    for (int k = 0; k < n; k++)
        g_free(names[k]);
    return rc < 0 ? rc : 0;
}

/* --lcm-url auto: a port of its own in --auto-ports, claimed on this host
 * and with nothing heard on it for the probe time; from a random port on,
 * each port of the range is tried once (at most 20). */
static char *pick_url(launcher_t *L, GError **err)
{
    int lo = L->o->auto_lo, hi = L->o->auto_hi;
    int span = hi - lo + 1;
    GRand *r = g_rand_new();
    int first = g_rand_int_range(r, 0, span);
    g_rand_free(r);
    for (int attempt = 0; attempt < span && attempt < 20; attempt++) {
        int port = lo + (first + attempt) % span;
        char *url = g_strdup_printf("udpm://239.255.76.67:%d?ttl=0", port);
        char *holder = NULL;
        int claimed = claim_url(L, url, &holder);
        if (claimed != 0) {
            launch_say(L, "--lcm-url auto: port %d is claimed (%s); trying another", port, holder);
            g_free(holder);
            g_free(url);
            continue;
        }
        hil_node_t *node = hil_node_create(LAUNCH_PROG, url, err);
        if (!node) {
            g_free(url);
            return NULL;
        }
        hil_node_set_run_id(node, L->run_id, 0); /* it listens for any other set */
        L->node = node;
        L->probe_msgs = 0;
        hil_node_subscribe_raw(node, ".*", launch_on_raw, L);
        int fds[HIL_NODE_LANES];
        int nfd = hil_node_fds(node, fds, HIL_NODE_LANES);
        guint src[HIL_NODE_LANES];
        for (int k = 0; k < nfd; k++)
            src[k] = g_unix_fd_add(fds[k], G_IO_IN, launch_on_lcm, L);
        probe(L, L->o->probe > 0 ? L->o->probe : 1.0);
        for (int k = 0; k < nfd; k++)
            g_source_remove(src[k]);
        hil_node_destroy(node);
        L->node = NULL;
        if (L->probe_msgs == 0)
            return url;
        launch_say(L, "--lcm-url auto: port %d carries traffic (%ld messages); trying another", port, L->probe_msgs);
        launch_claim_release(L->claim_fd, L->n_claim);
        L->n_claim = 0;
        g_free(url);
    }
    g_set_error(err, HIL_SET_ERROR, 0, "--lcm-url auto: every port tried in %d-%d carries traffic", lo, hi);
    return NULL;
}

/* ---- the run ------------------------------------------------------------------ */

static char *self_bin_dir(void)
{
    char *exe = g_file_read_link("/proc/self/exe", NULL);
    char *dir = exe ? g_path_get_dirname(exe) : g_strdup("build/bin");
    g_free(exe);
    return dir;
}

/* --lanes, else the set's [set] lanes: 1 if on in mode, -1 if bad. */
static int lanes_on(const launch_opts_t *o, const hil_set_t *set, unsigned mode)
{
    int lanes = set->lanes;
    if (o->lanes)
        lanes = strcmp(o->lanes, "on") == 0     ? HIL_SET_LANES_ON
                : strcmp(o->lanes, "off") == 0  ? HIL_SET_LANES_OFF
                : strcmp(o->lanes, "auto") == 0 ? HIL_SET_LANES_AUTO
                                                : -1;
    if (lanes < 0)
        return -1;
    return lanes == HIL_SET_LANES_ON || (lanes == HIL_SET_LANES_AUTO && mode == HIL_SET_LOCKSTEP);
}

/* --auth and --key-file, else the set's [set] auth and key_file: is the
 * bus on url authenticated (auto: when it leaves the host, ttl > 0), and
 * with which key. The key file is read here, as every process will read
 * it, so that a bad one stops the set before anything starts; then
 * HIL_AUTH_KEY_FILE names it (absolute) for the launcher's node and every
 * process, or is removed with authentication off. 0, or -1 with *err. */
static int auth_setup(launcher_t *L, const char *url, GError **err)
{
    const launch_opts_t *o = L->o;
    const hil_set_t *set = L->set;
    int auth = set->auth;
    if (o->auth)
        auth = strcmp(o->auth, "on") == 0     ? HIL_SET_AUTH_ON
               : strcmp(o->auth, "off") == 0  ? HIL_SET_AUTH_OFF
               : strcmp(o->auth, "auto") == 0 ? HIL_SET_AUTH_AUTO
                                              : -1;
    if (auth < 0) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE, "--auth: expected on, off or auto, got '%s'", o->auth);
        return -1;
    }
    L->auth = auth == HIL_SET_AUTH_ON || (auth == HIL_SET_AUTH_AUTO && hil_auth_url_crosses_hosts(url));
    g_unsetenv(HIL_AUTH_ENV);
    if (!L->auth)
        return 0;
    const char *key = o->key_file ? o->key_file : set->key_file;
    const char *where = o->auth ? "--auth" : set->auth_where;
    if (!key) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE,
                    "%s: %s, but the set names no key file: [set] key_file = PATH or hil-launch --key-file=PATH "
                    "(hil-keygen PATH makes one)%s",
                    where,
                    auth == HIL_SET_AUTH_ON ? "on" : "auto is on (the LCM URL's ttl > 0: the bus leaves the host)",
                    auth == HIL_SET_AUTH_AUTO ? "; or auth = off" : "");
        return -1;
    }
    GError *e = NULL;
    hil_auth_key_t *k = hil_auth_key_load(key, &e);
    if (!k) {
        g_set_error(err, HIL_SET_ERROR, HIL_SET_ERROR_VALUE, "%s: %s", o->key_file ? "--key-file" : set->key_file_where,
                    e->message);
        g_error_free(e);
        return -1;
    }
    hil_auth_key_destroy(k);
    L->key_file = g_canonicalize_filename(key, NULL);
    g_setenv(HIL_AUTH_ENV, L->key_file, TRUE);
    return 0;
}

/* The producers' rates (launch/launch_rates.h) to every receiver as
 * $HIL_RATES: in real time to all; in lockstep to the participants only
 * (rates are checked on the receiver's clock, and a process outside the
 * lockstep has only the wall clock, which a lockstep set outruns). Kept in
 * the manifest's [rates]. */
static void set_rates(launcher_t *L)
{
    char **warn = NULL;
    launch_rates_collect(&L->rates, L->c, L->n, L->bin_dir, &warn);
    for (int k = 0; warn[k]; k++)
        fprintf(stderr, LAUNCH_PROG ": warning: %s\n", warn[k]);
    g_strfreev(warn);
    char *text = launch_rates_env(&L->rates);
    for (int i = 0; i < L->n; i++) {
        int give = *text && (L->mode == HIL_SET_REALTIME || L->c[i].p->lockstep);
        L->c[i].env = give ? g_environ_setenv(L->c[i].env, HIL_NODE_RATES_ENV, text, TRUE)
                           : g_environ_unsetenv(L->c[i].env, HIL_NODE_RATES_ENV);
    }
    GHashTableIter it;
    gpointer k, v;
    g_hash_table_iter_init(&it, L->rates.hz);
    while (g_hash_table_iter_next(&it, &k, &v)) {
        char hz[G_ASCII_DTOSTR_BUF_SIZE];
        g_ascii_dtostr(hz, sizeof hz, *(const double *)v);
        char *val = g_strdup_printf("%s (%s)", hz, (const char *)g_hash_table_lookup(L->rates.by, k));
        g_key_file_set_value(L->reported, "rates", k, val);
        g_free(val);
    }
    g_free(text);
}

static void dry_run(const launcher_t *L)
{
    printf("set %s (%s): %s, duration %s, LCM %s\n", L->set->name, L->set->description, L->vars.clock, L->duration_arg,
           L->url);
    for (int i = 0; i < L->n; i++) {
        if (!L->c[i].p->selected)
            continue;
        char *cmd = g_strjoinv(" ", L->c[i].argv);
        printf("%s: %s\n", L->c[i].p->name, cmd);
        g_free(cmd);
    }
}

static void write_manifest(launcher_t *L, const char *end_iso)
{
    launch_manifest_t m = {.set = L->set,
                           .vars = &L->vars,
                           .seed = L->o->seed,
                           .duration_arg = L->duration_arg,
                           .until = L->o->until,
                           .url = L->url,
                           .host = L->o->host,
                           .only = L->o->only,
                           .lanes = L->lanes,
                           .auth = L->auth,
                           .key_file = L->key_file,
                           .run_id = L->run_id,
                           .start_iso = L->start_iso,
                           .end_iso = end_iso,
                           .end = L->end,
                           .end_detail = L->end_detail,
                           .c = L->c,
                           .n = L->n,
                           .reported = L->reported};
    GError *e = NULL;
    if (launch_rundir_write_manifest(L->run_dir, &m, &e) < 0) {
        launch_say(L, "%s", e->message);
        g_error_free(e);
    }
}

static char *now_iso(void)
{
    GDateTime *t = g_date_time_new_now_utc();
    char *iso = g_date_time_format_iso8601(t);
    g_date_time_unref(t);
    return iso;
}

/* From the bus up: another set on the URL, the run directory's files, the
 * main loop, the output drained, the manifest's end. L's exit status. */
static int run_set(launcher_t *L)
{
    GError *err = NULL;
    int status;
    L->node = hil_node_create(LAUNCH_PROG, L->url, &err);
    if (!L->node) {
        fprintf(stderr, LAUNCH_PROG ": %s\n", err->message);
        g_error_free(err);
        return launch_exit_status(LAUNCH_END_FAILURE);
    }
    /* its heartbeats carry the run; it hears every run (another set on the URL) */
    hil_node_set_run_id(L->node, L->run_id, 0);
    if (launch_subscribe(L) != 0) {
        fprintf(stderr, LAUNCH_PROG ": cannot subscribe on %s\n", L->url);
        return launch_exit_status(LAUNCH_END_FAILURE);
    }
    hil_node_set_queue_capacity(L->node, 1000);
    int lcm_fds[HIL_NODE_LANES];
    int n_lcm_fds = hil_node_fds(L->node, lcm_fds, HIL_NODE_LANES);
    guint lcm_src[HIL_NODE_LANES];
    for (int k = 0; k < n_lcm_fds; k++)
        lcm_src[k] = g_unix_fd_add(lcm_fds[k], G_IO_IN, launch_on_lcm, L);
    if (L->o->probe > 0 && !(L->o->lcm_url && strcmp(L->o->lcm_url, "auto") == 0)) /* auto: probed already */
        probe(L, L->o->probe);
    if (L->busy) {
        fprintf(stderr, LAUNCH_PROG ": %s is in use by another set: %s; nothing started\n", L->url, L->busy);
        g_rmdir(L->run_dir); /* still empty */
        for (int k = 0; k < n_lcm_fds; k++)
            g_source_remove(lcm_src[k]);
        return launch_exit_status(LAUNCH_END_BUSY);
    }

    int n_logs = 0;
    for (int i = 0; i < L->n; i++)
        n_logs += L->c[i].p->selected;
    if (launch_rundir_reserve(L->run_dir, n_logs, &err) != 0) {
        fprintf(stderr, LAUNCH_PROG ": %s; nothing started\n", err->message);
        g_error_free(err);
        g_rmdir(L->run_dir); /* still empty */
        for (int k = 0; k < n_lcm_fds; k++)
            g_source_remove(lcm_src[k]);
        return launch_exit_status(LAUNCH_END_FAILURE);
    }
    L->start_iso = now_iso();
    L->console = launch_rundir_open_logs(L->run_dir, L->c, L->n);
    char **warn = launch_rundir_copy_configs(L->run_dir, L->set, L->c, L->n);
    for (int k = 0; warn[k]; k++)
        launch_say(L, "warning: %s", warn[k]);
    g_strfreev(warn);
    write_manifest(L, NULL);
    char *detail = launch_detail(L->set->name, L->o->host, L->run_dir);
    hil_node_set_state(L->node, HIL_HEARTBEAT_T_STATE_RUNNING, detail);
    g_free(detail);
    launch_say(L, "set %s, %s, %s s%s, LCM %s%s, run directory %s", L->set->name, L->vars.clock, L->duration_arg,
               L->o->until ? ", until done" : "", L->url, L->auth ? " (authenticated)" : "", L->run_dir);

    launch_stopper_init(&L->stopper, L->set);
    guint tick = g_timeout_add(LAUNCH_TICK_MS, launch_on_tick, L);
    launch_on_tick(L);
    g_main_loop_run(L->loop);
    g_source_remove(tick);
    /* drain what the processes wrote last */
    for (int i = 0; i < L->n; i++)
        launch_child_drain(&L->c[i]);
    if (L->tty)
        fputs("\r\033[K", stdout);
    for (int k = 0; k < n_lcm_fds; k++)
        g_source_remove(lcm_src[k]);

    /* Every process is stopped: the reserve's room is the logs' and the
     * manifest's, whatever filled the disk. */
    launch_rundir_unreserve(L->run_dir);
    for (int i = 0; i < L->n; i++)
        if (launch_sink_flush(L->c[i].log) != 0)
            launch_say(L, "logs/%s.log: %s: its last %zu bytes could not be written", L->c[i].p->name,
                       g_strerror(errno), L->c[i].log->held->len);
    char *end_iso = now_iso();
    status = launch_exit_status(L->end);
    write_manifest(L, end_iso);
    g_free(end_iso);
    if (L->end == LAUNCH_END_INTERRUPTED)
        launch_say(L, "interrupted: the run in %s is truncated (exit %d)", L->run_dir, status);
    else if (status == 0)
        launch_say(L, "done (%s): %s", launch_end_name(L->end), L->run_dir);
    else
        launch_say(L, "failed (%s, exit %d): %s; see %s/logs/", launch_end_name(L->end), status, L->end_detail,
                   L->run_dir);
    return status;
}

/* A run id: 64 bits from the kernel's generator, never 0 (0 is "outside
 * any run"). */
static int64_t draw_run_id(void)
{
    uint64_t v = 0;
    while (v == 0)
        if (getrandom(&v, sizeof v, 0) != (ssize_t)sizeof v)
            v = (uint64_t)g_get_real_time() ^ ((uint64_t)getpid() << 32);
    return (int64_t)v;
}

/* The set, the URL, the run directory and every command line, so that
 * nothing starts if one cannot be made; then the run, or the dry run. */
static int prepare_and_run(launcher_t *L, const char *set_file)
{
    const launch_opts_t *o = L->o;
    GError *err = NULL;
    int status = 2;
    L->bin_dir = o->bin ? g_strdup(o->bin) : self_bin_dir();
    L->set = hil_set_load(set_file, L->bin_dir, &err);
    if (!L->set)
        goto fail;
    for (gchar **a = o->append_args; a && *a; a++)
        if (hil_set_append_args(L->set, *a, &err) != 0)
            goto fail;
    L->mode = o->lockstep ? HIL_SET_LOCKSTEP : o->realtime ? HIL_SET_REALTIME : L->set->mode;
    L->lanes = lanes_on(o, L->set, L->mode);
    if (L->lanes < 0) {
        fprintf(stderr, LAUNCH_PROG ": --lanes: expected on, off or auto, got '%s'\n", o->lanes);
        return 2;
    }
    /* the launcher's own node and, through the environment, every process */
    g_setenv("HIL_LCM_LANES", L->lanes ? "on" : "off", TRUE);
    /* the run's identity (docs/ARCHITECTURE.md, "Identity"): every process's HIL_RUN_ID */
    L->run_id = o->no_run_id ? 0 : o->run_id ? o->run_id : draw_run_id();
    char run_hex[17];
    g_snprintf(run_hex, sizeof run_hex, "%016" G_GINT64_MODIFIER "x", L->run_id);
    if (L->run_id)
        g_setenv("HIL_RUN_ID", run_hex, TRUE);
    else
        g_unsetenv("HIL_RUN_ID"); /* --run-id=none: outside any run */
    int n_sel = hil_set_select(L->set, L->mode, o->only, o->host, &err);
    if (n_sel < 0)
        goto fail;
    /* A set larger than the launcher's descriptors and tasks allow: refused
     * here, not thousands of processes later on "Too many open files". */
    struct rlimit nofile, nproc;
    char *why = NULL;
    getrlimit(RLIMIT_NOFILE, &nofile);
    getrlimit(RLIMIT_NPROC, &nproc);
    if (launch_set_fits(n_sel, nofile.rlim_cur, nproc.rlim_cur, geteuid() == 0, &why) != 0) {
        fprintf(stderr, LAUNCH_PROG ": %s: %s; nothing started\n", set_file, why);
        g_free(why);
        return 2;
    }
    /* The scenario, every group, with the processes' own loader: a bad
     * value is a bad command line (exit 2) before anything starts, not a
     * process that dies after the set is up. */
    hil_scenario_t scn;
    if (hil_scenario_load(o->scenario ? o->scenario : "config/scenario/paper.ini", HIL_SCN_ALL, &scn, &err) != 0)
        goto fail;
    double dur = o->duration > 0 ? o->duration : L->set->duration_s;
    L->duration_arg = dur > 0 ? g_strdup_printf("%g", dur) : g_strdup("1e7");
    L->participants = hil_set_participants(L->set, L->mode, o->only == NULL);
    L->loop = g_main_loop_new(NULL, FALSE);
    L->foreign = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, NULL);
    L->reported = g_key_file_new();
    L->tty = isatty(STDOUT_FILENO);

    /* --lcm-url auto is on this host (ttl=0) */
    int url_auto = o->lcm_url && strcmp(o->lcm_url, "auto") == 0;
    if (auth_setup(L,
                   url_auto                    ? "udpm://239.255.76.67:7700?ttl=0"
                   : o->lcm_url && *o->lcm_url ? o->lcm_url
                                               : hil_node_default_url(),
                   &err) != 0)
        goto fail;
    if (url_auto) {
        if (o->dry_run) {
            L->url = g_strdup("udpm://239.255.76.67:(auto)?ttl=0");
        } else if (!(L->url = pick_url(L, &err))) {
            status = launch_exit_status(LAUNCH_END_FAILURE);
            goto fail;
        }
    } else {
        L->url = g_strdup(o->lcm_url && *o->lcm_url ? o->lcm_url : hil_node_default_url());
        /* Two launchers started together on one URL: the claim decides at
         * once, before either listens or creates anything. */
        char *holder = NULL;
        int claimed = o->dry_run ? 0 : claim_url(L, L->url, &holder);
        if (claimed != 0) {
            if (claimed == -1)
                fprintf(stderr, LAUNCH_PROG ": %s is in use by another set on this host (%s); nothing started\n",
                        L->url, holder);
            else
                fprintf(stderr, LAUNCH_PROG ": %s\n", holder);
            g_free(holder);
            return launch_exit_status(claimed == -1 ? LAUNCH_END_BUSY : LAUNCH_END_FAILURE);
        }
    }

    if (o->dry_run)
        L->run_dir = g_strdup(o->run_dir ? o->run_dir : "runs/<UTC time>");
    else if (!(L->run_dir = launch_rundir_open(o->run_dir, &err))) {
        /* a --run-dir of the command line is the user's to fix */
        status = o->run_dir ? 2 : launch_exit_status(LAUNCH_END_FAILURE);
        goto fail;
    }
    L->vars = (hil_set_vars_t){.clock = L->mode == HIL_SET_LOCKSTEP ? "lockstep" : "realtime",
                               .lcm_url = L->url,
                               .run_dir = L->run_dir,
                               .scenario = o->scenario ? o->scenario : "config/scenario/paper.ini",
                               .duration = L->duration_arg,
                               .participants = L->participants,
                               .seed = o->seed};
    L->n = L->set->n;
    L->c = g_new0(launch_child_t, L->n);
    for (int i = 0; i < L->n; i++)
        launch_child_init(&L->c[i], &L->set->procs[i], launch_on_child_line, launch_on_child_exit, L);
    for (int i = 0; i < L->n; i++)
        if (launch_child_prepare(&L->c[i], L->set, &L->vars, L->url, &err) != 0)
            goto fail;
    if (o->dry_run) {
        dry_run(L);
        return 0;
    }
    set_rates(L);
    return run_set(L);
fail:
    fprintf(stderr, LAUNCH_PROG ": %s\n", err->message);
    g_error_free(err);
    return status;
}

int launch_run(const launch_opts_t *o, const char *set_file)
{
    launcher_t L = {.o = o, .end = LAUNCH_END_NONE, .sim_s = NAN, .rtf = NAN, .dP = NAN, .m0 = NAN};
    int status = prepare_and_run(&L, set_file);
    launch_claim_release(L.claim_fd, L.n_claim);
    hil_node_destroy(L.node);
    for (int i = 0; i < L.n; i++)
        launch_child_clear(&L.c[i]);
    g_free(L.c);
    launch_stopper_clear(&L.stopper);
    launch_sink_close(L.console);
    g_free(L.url);
    g_free(L.key_file);
    g_free(L.run_dir);
    g_free(L.participants);
    g_free(L.duration_arg);
    g_free(L.end_detail);
    g_free(L.busy);
    g_free(L.start_iso);
    if (L.foreign)
        g_hash_table_destroy(L.foreign);
    if (L.reported)
        g_key_file_free(L.reported);
    if (L.loop)
        g_main_loop_unref(L.loop);
    hil_set_destroy(L.set);
    launch_rates_clear(&L.rates);
    g_free(L.bin_dir);
    return status;
}
