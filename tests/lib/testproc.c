/* Helpers for tests that run the executables as processes (tests/testproc.h). */
#include "tests/testproc.h"

#include "common/hil_msg.h"
#include "launch/launch_child.h"

char *tp_bin(const char *name)
{
    const char *dir = getenv("HIL_BIN");
    return g_build_filename(dir && *dir ? dir : "build/bin", name, NULL);
}

char *tp_dir_new(const char *prefix)
{
    char *tmpl = g_strdup_printf("%s-XXXXXX", prefix);
    char *dir = g_dir_make_tmp(tmpl, NULL);
    g_free(tmpl);
    ck_assert_ptr_nonnull(dir);
    return dir;
}

void tp_dir_remove(char *dir)
{
    GDir *d = g_dir_open(dir, 0, NULL);
    const char *f;
    while (d && (f = g_dir_read_name(d))) {
        char *p = g_build_filename(dir, f, NULL);
        g_unlink(p);
        g_free(p);
    }
    if (d)
        g_dir_close(d);
    g_rmdir(dir);
    g_free(dir);
}

void tp_tree_remove(const char *path)
{
    if (g_file_test(path, G_FILE_TEST_IS_DIR) && !g_file_test(path, G_FILE_TEST_IS_SYMLINK)) {
        GDir *d = g_dir_open(path, 0, NULL);
        const char *f;
        while (d && (f = g_dir_read_name(d))) {
            char *p = g_build_filename(path, f, NULL);
            tp_tree_remove(p);
            g_free(p);
        }
        if (d)
            g_dir_close(d);
        g_rmdir(path);
    } else {
        g_unlink(path);
    }
}

pid_t tp_spawn_argv(const char *dir, const char *tag, const char *const *argv, const char *cwd)
{
    char *out = g_strdup_printf("%s/%s.out", dir, tag);
    char *err = g_strdup_printf("%s/%s.err", dir, tag);
    GError *e = NULL;
    pid_t pid = launch_child_spawn_plain(argv, out, err, cwd, 0, &e);
    ck_assert_msg(pid >= 0, "%s: %s", argv[0], e ? e->message : "?");
    g_free(out);
    g_free(err);
    return pid;
}

pid_t tp_spawn(const char *dir, const char *tag, const char *name, const char *const *args)
{
    const char *argv[40];
    char *path = tp_bin(name);
    int argc = 0;
    argv[argc++] = path;
    for (int i = 0; args && args[i] && argc < 39; i++)
        argv[argc++] = args[i];
    argv[argc] = NULL;
    pid_t pid = tp_spawn_argv(dir, tag, argv, NULL);
    g_free(path);
    return pid;
}

pid_t tp_spawn_in_root(const char *dir, const char *tag, const char *name, const char *const *args)
{
    const char *argv[40];
    char *path = tp_bin(name);
    char *abs = g_canonicalize_filename(path, NULL);
    int argc = 0;
    argv[argc++] = abs;
    for (int i = 0; args && args[i] && argc < 39; i++)
        argv[argc++] = args[i];
    argv[argc] = NULL;
    pid_t pid = tp_spawn_argv(dir, tag, argv, tp_root());
    g_free(path);
    g_free(abs);
    return pid;
}

pid_t tp_spawnv(const char *dir, const char *tag, const char *name, va_list ap)
{
    const char *args[40];
    int n = 0;
    const char *a;
    while (n < 39 && (a = va_arg(ap, const char *)) != NULL)
        args[n++] = a;
    args[n] = NULL;
    return tp_spawn(dir, tag, name, args);
}

pid_t tp_spawnl(const char *dir, const char *tag, const char *name, ...)
{
    va_list ap;
    va_start(ap, name);
    pid_t pid = tp_spawnv(dir, tag, name, ap);
    va_end(ap);
    return pid;
}

char *tp_read(const char *dir, const char *tag, const char *ext)
{
    char *p = g_strdup_printf("%s/%s.%s", dir, tag, ext);
    char *text = NULL;
    /* the fallback is chosen at the return: assigned to text, GCC 12 warns at
     * inlined callers that the result may point to text (-Wdangling-pointer) */
    gboolean ok = g_file_get_contents(p, &text, NULL, NULL);
    g_free(p);
    return ok ? text : g_strdup("");
}

void tp_pump(lcm_t *lcm, int wait_ms)
{
    if (lcm_handle_timeout(lcm, wait_ms) > 0)
        while (lcm_handle_timeout(lcm, 0) > 0)
            ;
}

int tp_wait(pid_t pid, int64_t timeout_us, lcm_t *lcm)
{
    int64_t end = tp_mono_us() + timeout_us;
    for (;;) {
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid)
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        if (tp_mono_us() > end) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            return -1;
        }
        if (lcm)
            tp_pump(lcm, 5);
        else
            usleep(5000);
    }
}

void tp_channel_free(gpointer p)
{
    tp_channel_t *c = p;
    g_checksum_free(c->sum);
    g_free(c);
}

void tp_checksum_masked(GChecksum *c, const void *data, size_t len)
{
    size_t len1, off2;
    hil_msg_masked_spans(data, len, &len1, &off2);
    g_checksum_update(c, data, (gssize)len1);
    g_checksum_update(c, (const guchar *)data + off2, (gssize)(len - off2));
}

void tp_on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    tp_recorder_t *r = user;
    tp_channel_t *c = g_hash_table_lookup(r->channels, channel);
    if (!c) {
        c = g_new0(tp_channel_t, 1);
        c->sum = g_checksum_new(G_CHECKSUM_SHA256);
        g_hash_table_insert(r->channels, g_strdup(channel), c);
    }
    tp_checksum_masked(c->sum, rbuf->data, rbuf->data_size);
    c->count++;
    c->bytes += (long)rbuf->data_size;
}

void tp_recorder_start(tp_recorder_t *r, const char *url, const char *regex)
{
    char *u = g_strdup_printf("%s&recv_buf_size=8388608", url);
    r->lcm = lcm_create(u);
    g_free(u);
    ck_assert_ptr_nonnull(r->lcm);
    r->channels = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, tp_channel_free);
    r->sub = lcm_subscribe(r->lcm, regex, tp_on_message, r);
    lcm_subscription_set_queue_capacity(r->sub, 1000000);
    lcm_handle_timeout(r->lcm, 0); /* join the group before anyone publishes */
}

long tp_recorder_result(tp_recorder_t *r, const char *channel, char digest[65])
{
    tp_channel_t *c = tp_recorder_channel(r, channel);
    g_strlcpy(digest, c ? g_checksum_get_string(c->sum) : "", 65);
    return c ? c->count : 0;
}

void tp_recorder_stop(tp_recorder_t *r, int drain_ms)
{
    int64_t end = tp_mono_us() + (int64_t)drain_ms * 1000;
    while (tp_mono_us() < end)
        lcm_handle_timeout(r->lcm, 10);
    lcm_unsubscribe(r->lcm, r->sub);
    lcm_destroy(r->lcm);
    r->lcm = NULL;
}

void tp_recorder_free(tp_recorder_t *r) { g_hash_table_destroy(r->channels); }
