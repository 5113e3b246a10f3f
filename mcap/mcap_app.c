/* hil-mcap's process (mcap_app.h): find the log and the run's config files,
 * start the writer, pass every event through the converter. */
#include "mcap/mcap_app.h"

#include <errno.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>

#include "camera/camera.h"
#include "common/hil_config.h"
#include "common/hil_log.h"
#include "common/hil_scenario.h"
#include "launch/run_dir.h"
#include "mcap/mcap.h"

#ifndef HIL_MCAP_PYTHON
#define HIL_MCAP_PYTHON "build/venv/bin/python3"
#endif
#ifndef HIL_MCAP_WRITER
#define HIL_MCAP_WRITER "mcap/mcap_writer.py"
#endif

/* ---- the pipe to the writer (mcap/mcap_writer.py's records) ---- */

static int put(FILE *f, const void *p, size_t n) { return n == 0 || fwrite(p, 1, n, f) == n ? 0 : -1; }
static int put_u16(FILE *f, unsigned v)
{
    uint8_t b[2] = {(uint8_t)v, (uint8_t)(v >> 8)};
    return put(f, b, 2);
}
static int put_u32(FILE *f, uint32_t v)
{
    uint8_t b[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
    return put(f, b, 4);
}
static int put_i64(FILE *f, int64_t v)
{
    return put_u32(f, (uint32_t)(uint64_t)v) || put_u32(f, (uint32_t)((uint64_t)v >> 32));
}
static int put_str16(FILE *f, const char *s)
{
    size_t n = strlen(s);
    return n > 0xffff || put_u16(f, (unsigned)n) || put(f, s, n) ? -1 : 0;
}

static int pipe_schema(void *user, int id, const char *name, const char *encoding, const void *data, size_t len)
{
    FILE *f = user;
    return id > 0xffff || len > 0xffffffffu || put(f, "S", 1) || put_u16(f, (unsigned)id) || put_str16(f, name) ||
                   put_str16(f, encoding) || put_u32(f, (uint32_t)len) || put(f, data, len)
               ? -1
               : 0;
}

static int pipe_channel(void *user, int id, int schema_id, const char *topic, const char *encoding)
{
    FILE *f = user;
    return id > 0xffff || put(f, "C", 1) || put_u16(f, (unsigned)id) || put_u16(f, (unsigned)schema_id) ||
                   put_str16(f, topic) || put_str16(f, encoding)
               ? -1
               : 0;
}

static int pipe_message(void *user, int channel_id, uint32_t seq, int64_t log_ns, int64_t publish_ns, const void *data,
                        size_t len)
{
    FILE *f = user;
    return len > 0xffffffffu || put(f, "M", 1) || put_u16(f, (unsigned)channel_id) || put_u32(f, seq) ||
                   put_i64(f, log_ns) || put_i64(f, publish_ns) || put_u32(f, (uint32_t)len) || put(f, data, len)
               ? -1
               : 0;
}

mcap_sink_t mcap_app_pipe_sink(FILE *pipe)
{
    mcap_sink_t s = {pipe_schema, pipe_channel, pipe_message, pipe};
    return s;
}

const char *mcap_app_python(const char *python)
{
    return python ? python : g_getenv("HIL_MCAP_PYTHON") ? g_getenv("HIL_MCAP_PYTHON") : HIL_MCAP_PYTHON;
}

FILE *mcap_app_writer_start(const char *prog, const char *python, const char *const *args, GPid *pid)
{
    const char *writer = HIL_MCAP_WRITER;
    if (!g_file_test(python, G_FILE_TEST_IS_EXECUTABLE) || !g_file_test(writer, G_FILE_TEST_IS_REGULAR)) {
        fprintf(stderr, "%s: the writer needs %s (`make all` makes build/venv from deps/python.txt) and %s\n", prog,
                python, writer);
        return NULL;
    }
    GPtrArray *argv = g_ptr_array_new();
    g_ptr_array_add(argv, (char *)python);
    g_ptr_array_add(argv, (char *)writer);
    for (int i = 0; args[i]; i++)
        g_ptr_array_add(argv, (char *)args[i]);
    g_ptr_array_add(argv, NULL);
    g_autoptr(GError) err = NULL;
    int in_fd = -1;
    gboolean ok = g_spawn_async_with_pipes(NULL, (char **)argv->pdata, NULL, G_SPAWN_DO_NOT_REAP_CHILD, NULL, NULL, pid,
                                           &in_fd, NULL, NULL, &err);
    g_ptr_array_free(argv, TRUE);
    if (!ok) {
        fprintf(stderr, "%s: cannot start the writer: %s\n", prog, err->message);
        return NULL;
    }
    FILE *pipe = fdopen(in_fd, "wb");
    setvbuf(pipe, NULL, _IOFBF, 1 << 20);
    return pipe;
}

int mcap_app_writer_end(FILE *pipe, GPid pid, int ok)
{
    int sent = ok && put(pipe, "E", 1) == 0;
    sent = fclose(pipe) == 0 && sent;
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    g_spawn_close_pid(pid);
    return !sent ? -1 : WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : -2;
}

/* ---- the run's config files ---- */

int mcap_app_scene_load(const char *dir, mcap_scene_cfg_t *s)
{
    memset(s, 0, sizeof *s);
    s->target_size = 1.0;
    if (!dir)
        return 0;
    g_autoptr(GError) err = NULL;
    g_autofree char *scn = run_dir_find_scenario(dir), *robot = run_dir_find_robot(dir);
    g_autofree char *rig = run_dir_find_rig(dir), *cam = run_dir_find_camera(dir);
    if (scn) {
        hil_scenario_t sc;
        if (hil_scenario_load(scn, HIL_SCN_TARGET, &sc, &err) != 0)
            goto fail;
        s->have_target = 1;
        s->T_TG = hil_xform(hil_quat_to_mat3(sc.target.q_TG), sc.target.p_TG);
        s->target_size = 2 * hil_v3_norm(sc.target.p_TG);
    }
    if (robot) {
        if (hil_robot_load(robot, &s->robot, &err) != 0)
            goto fail;
        s->have_robot = 1;
    }
    if (rig) {
        hil_config_t *c = hil_config_load(rig, &err);
        hil_vec3_t pa, pb;
        hil_quat_t qa, qb;
        int bad = !c || hil_config_get_vec3(c, "robot_a", "p_Lb", &pa, &err) ||
                  hil_config_get_unit_quat(c, "robot_a", "q_Lb", &qa, &err) ||
                  hil_config_get_vec3(c, "robot_b", "p_Lb", &pb, &err) ||
                  hil_config_get_unit_quat(c, "robot_b", "q_Lb", &qb, &err);
        hil_config_destroy(c);
        if (bad)
            goto fail;
        s->have_rig = 1;
        s->T_LA = hil_xform(hil_quat_to_mat3(qa), pa);
        s->T_LB = hil_xform(hil_quat_to_mat3(qb), pb);
    }
    if (cam) {
        hil_config_t *c = hil_config_load(cam, &err);
        camera_intrinsics_t K;
        long scale = 1;
        int bad = !c || camera_intrinsics_load(c, &K, &err) ||
                  hil_config_get_int_in(c, "output", "image_scale", 1, 16, &scale, &err);
        hil_config_destroy(c);
        if (bad)
            goto fail;
        s->have_camera = 1;
        s->fx = K.fx, s->fy = K.fy, s->cx = K.cx, s->cy = K.cy;
        s->k1 = K.k1, s->k2 = K.k2, s->p1 = K.p1, s->p2 = K.p2;
        s->image_scale = (int)scale;
    }
    const char *missing[4] = {s->have_target ? NULL : "the scenario (no frame G, no tag)",
                              s->have_robot ? NULL : "the robot (no arm links)",
                              s->have_rig ? NULL : "rig.ini (no frames robot_A, robot_B)",
                              s->have_camera ? NULL : "the camera config (no /camera/calibration)"};
    for (int i = 0; i < 4; i++)
        if (missing[i])
            fprintf(stderr, "hil-mcap: %s: not found: %s\n", dir, missing[i]);
    return 0;
fail:
    fprintf(stderr, "hil-mcap: %s\n", err ? err->message : "config error");
    return -1;
}

/* ---- the conversion ---- */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Every event of log into conv; the damaged stretches on stderr. Returns
 * the number of damaged stretches, or -1 when the writer refused. */
static int64_t convert_log(hil_log_t *log, const char *path, mcap_conv_t *conv)
{
    hil_log_event_t ev;
    int st;
    while ((st = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (st == HIL_LOG_DAMAGED) {
            const hil_log_damage_t *d = hil_log_damage(log);
            fprintf(stderr, "hil-mcap: %s: damaged at byte %" G_GINT64_FORMAT " (%" G_GINT64_FORMAT " bytes: %s)\n",
                    path, d->offset, d->length, d->reason);
            continue;
        }
        if (mcap_conv_event(conv, ev.channel, ev.data, ev.datalen, ev.timestamp) != 0)
            return -1;
    }
    return hil_log_damaged_count(log);
}

int mcap_app_run(const mcap_app_opts_t *o)
{
    const char *comp = o->compression ? o->compression : "zstd";
    if (strcmp(comp, "zstd") && strcmp(comp, "lz4") && strcmp(comp, "none")) {
        fprintf(stderr, "hil-mcap: --compression=%s: expected zstd, lz4 or none\n", comp);
        return MCAP_EXIT_USAGE;
    }
    if (!g_file_test(o->input, G_FILE_TEST_EXISTS)) {
        fprintf(stderr, "hil-mcap: %s: no such file or directory\n", o->input);
        return MCAP_EXIT_USAGE;
    }
    int is_dir = g_file_test(o->input, G_FILE_TEST_IS_DIR);
    g_autofree char *log_path = is_dir ? run_dir_find_log(o->input) : g_strdup(o->input);
    if (!log_path) {
        fprintf(stderr, "hil-mcap: %s: no .lcmlog in this directory or one below\n", o->input);
        return MCAP_EXIT_USAGE;
    }
    /* a log's own directory is read for configs only when it is a run
     * directory: not whatever else lies beside a log in /tmp */
    g_autofree char *cfg_dir = is_dir ? g_strdup(o->input) : g_path_get_dirname(o->input);
    g_autofree char *manifest = g_build_filename(cfg_dir, "manifest.ini", NULL);
    g_autofree char *config = g_build_filename(cfg_dir, "config", NULL);
    if (!is_dir && !g_file_test(manifest, G_FILE_TEST_IS_REGULAR) && !g_file_test(config, G_FILE_TEST_IS_DIR)) {
        fprintf(stderr,
                "hil-mcap: %s is not in a run directory: the scene has no config files (no G, no arm links, "
                "no robot frames, no calibration)\n",
                o->input);
        g_free(cfg_dir);
        cfg_dir = NULL;
    }
    mcap_scene_cfg_t scene;
    if (mcap_app_scene_load(cfg_dir, &scene) != 0)
        return MCAP_EXIT_USAGE;
    g_autoptr(GError) err = NULL;
    hil_log_t *log = hil_log_open(log_path, &err);
    if (!log) {
        fprintf(stderr, "hil-mcap: %s\n", err->message);
        return MCAP_EXIT_USAGE;
    }
    double t0 = now_s();
    const char *args[] = {o->output, comp, NULL};
    GPid pid;
    FILE *pipe = mcap_app_writer_start("hil-mcap", mcap_app_python(o->python), args, &pid);
    if (!pipe) {
        hil_log_close(log);
        return MCAP_EXIT_USAGE;
    }
    mcap_sink_t sink = mcap_app_pipe_sink(pipe);
    mcap_conv_t *conv = mcap_conv_create(&scene, &sink);
    int64_t damaged = convert_log(log, log_path, conv);
    int end = mcap_app_writer_end(pipe, pid, damaged >= 0);
    double dt = now_s() - t0;
    mcap_conv_stats_t st;
    mcap_conv_stats(conv, &st);
    mcap_conv_destroy(conv);
    int64_t events = hil_log_events(log);
    hil_log_close(log);
    if (end != 0) {
        fprintf(stderr, "hil-mcap: %s: the writer failed (%s): the file is incomplete\n", o->output,
                end == -1 ? "it stopped reading" : "non-zero exit");
        return MCAP_EXIT_WRITER;
    }
    struct stat sb;
    double mb = stat(o->output, &sb) == 0 ? (double)sb.st_size / 1e6 : NAN;
    printf("hil-mcap: %s -> %s: %" G_GINT64_FORMAT " LCM messages (%" G_GINT64_FORMAT " kept raw) and %" G_GINT64_FORMAT
           " scene messages on %d channels, %.1f MB (%s) in %.2f s\n",
           log_path, o->output, st.messages, st.raw, st.scene, st.channels, mb, comp, dt);
    if (events != st.messages)
        fprintf(stderr, "hil-mcap: %" G_GINT64_FORMAT " events read but %" G_GINT64_FORMAT " written\n", events,
                st.messages);
    if (damaged > 0) {
        fprintf(stderr, "hil-mcap: %s: %" G_GINT64_FORMAT " damaged stretch(es): the file holds what was read\n",
                log_path, damaged);
        return MCAP_EXIT_DAMAGED;
    }
    return MCAP_EXIT_OK;
}
