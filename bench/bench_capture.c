/* The capture set (config/sets/capture.ini) in lockstep, `hil-launch
 * --until done`, with hil-camera's latency as lookahead (the shipped
 * config/camera/camera.ini: input 1 ms, publication [output] latency
 * (200 ms) after the exposure, the frame computed by the worker in between while the rest of
 * the set runs on) and without it (latency = input_delay = 1 ms: the frame
 * work inside one step, the set waits), each unpinned and pinned to one CPU
 * (taskset -c 0). Per case: the real-time factor (hil-clock's summary
 * line), the CPU time of the whole set (user + sys of every process,
 * through hil-launch's rusage of its children) and the wall time hil-camera
 * waited for its worker at publication, per frame (its camera_worker
 * counters). A bus of its own (--lcm-url=auto). Needs $HIL_BIN (make bench sets it); run from the repository
 * root. docs/CAMERA.md, "Latency". */
#include <glib.h>
#include <glib/gstdio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

static double children_cpu_s(void)
{
    struct rusage ru;
    getrusage(RUSAGE_CHILDREN, &ru);
    return (double)ru.ru_utime.tv_sec + (double)ru.ru_utime.tv_usec * 1e-6 + (double)ru.ru_stime.tv_sec +
           (double)ru.ru_stime.tv_usec * 1e-6;
}

/* src with the one occurrence of from replaced by to, written to path;
 * whole_line: from is the start of a line, replaced up to its end. 0 or -1. */
static int write_replaced_any(const char *src, const char *from, const char *to, int whole_line, const char *path)
{
    gchar *text = NULL;
    if (!g_file_get_contents(src, &text, NULL, NULL))
        return -1;
    char *at = strstr(text, from);
    int rc = -1;
    if (at) {
        const char *rest = at + strlen(from);
        if (whole_line)
            rest += strcspn(rest, "\n");
        GString *s = g_string_new_len(text, at - text);
        g_string_append(s, to);
        g_string_append(s, rest);
        rc = g_file_set_contents(path, s->str, -1, NULL) ? 0 : -1;
        g_string_free(s, TRUE);
    }
    g_free(text);
    if (rc != 0)
        fprintf(stderr, "bench_capture: cannot make %s from %s\n", path, src);
    return rc;
}

static int write_replaced(const char *src, const char *from, const char *to, const char *path)
{
    return write_replaced_any(src, from, to, 0, path);
}

/* The number after key in file path, or -1. */
static double number_after(const char *path, const char *key)
{
    gchar *text = NULL;
    double v = -1.0;
    if (g_file_get_contents(path, &text, NULL, NULL)) {
        const char *p = g_strrstr(text, key);
        if (p)
            v = g_ascii_strtod(p + strlen(key), NULL);
    }
    g_free(text);
    return v;
}

static int run_case(const char *bin, const char *tmp, const char *label, const char *set, int one_cpu)
{
    char *run_dir = g_strdup_printf("%s/run_%s%s", tmp, label, one_cpu ? "_one_cpu" : "");
    char *launch = g_build_filename(bin, "hil-launch", NULL);
    const char *argv[] = {"taskset",      "-c",        "0",     launch,           set,
                          "--until=done", "--run-dir", run_dir, "--lcm-url=auto", NULL};
    const char **args = one_cpu ? argv : argv + 3;
    double cpu0 = children_cpu_s();
    int status = 0;
    GError *err = NULL;
    gboolean ok = g_spawn_sync(NULL, (char **)args, NULL, G_SPAWN_SEARCH_PATH | G_SPAWN_STDOUT_TO_DEV_NULL, NULL, NULL,
                               NULL, NULL, &status, &err);
    double cpu = children_cpu_s() - cpu0;
    int rc = 0;
    if (!ok || !g_spawn_check_wait_status(status, NULL)) {
        fprintf(stderr, "bench_capture: %s: hil-launch failed (%s); see %s/logs\n", label,
                err ? err->message : "not captured", run_dir);
        g_clear_error(&err);
        rc = 1;
    } else {
        char *clk = g_build_filename(run_dir, "logs", "hil-clock.log", NULL);
        char *cam = g_build_filename(run_dir, "logs", "hil-camera.log", NULL);
        double rtf = number_after(clk, "real-time factor ");
        double waited = number_after(cam, "camera_worker waited "), wait_ms = number_after(cam, " wait_ms ");
        double frames = number_after(cam, "camera_frames ");
        const char *suffix = one_cpu ? "_one_cpu" : "";
        printf("capture_lockstep_rtf_%s%s %.2f\n", label, suffix, rtf);
        printf("capture_lockstep_cpu_s_%s%s %.1f\n", label, suffix, cpu);
        printf("capture_camera_wait_ms_per_frame_%s%s %.1f (waited %.0f of %.0f frames)\n", label, suffix,
               frames > 0 ? wait_ms / frames : -1.0, waited, frames);
        fflush(stdout);
        g_free(clk);
        g_free(cam);
        char *rm[] = {"rm", "-rf", run_dir, NULL};
        g_spawn_sync(NULL, rm, NULL, G_SPAWN_SEARCH_PATH, NULL, NULL, NULL, NULL, NULL, NULL);
    }
    g_free(launch);
    g_free(run_dir);
    return rc;
}

int main(void)
{
    const char *bin = getenv("HIL_BIN");
    if (!bin) {
        fprintf(stderr, "bench_capture: needs HIL_BIN (the build's bin directory)\n");
        return 1;
    }
    char *tmp = g_dir_make_tmp("bench-capture-XXXXXX", NULL);
    if (!tmp)
        return 1;
    char *cam_sync = g_build_filename(tmp, "camera_sync.ini", NULL);
    char *set_sync = g_build_filename(tmp, "capture_sync.ini", NULL);
    char *cam_arg = g_strdup_printf("--config=%s", cam_sync);
    int rc = write_replaced_any("config/camera/camera.ini", "\nlatency = ", "\nlatency = 0.001", 1, cam_sync) ||
             write_replaced("config/sets/capture.ini", "--config=config/camera/camera.ini", cam_arg, set_sync);
    for (int one_cpu = 0; one_cpu < 2 && rc == 0; one_cpu++) {
        rc = run_case(bin, tmp, "latency", "config/sets/capture.ini", one_cpu) ||
             run_case(bin, tmp, "sync", set_sync, one_cpu);
    }
    g_unlink(cam_sync);
    g_unlink(set_sync);
    if (rc == 0)
        g_rmdir(tmp);
    g_free(cam_arg);
    g_free(cam_sync);
    g_free(set_sync);
    g_free(tmp);
    return rc;
}
