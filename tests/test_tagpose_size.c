/* hil-tagpose's image-size bounds (issue 20 item 5; camera/camera.h
 * CAMERA_IMAGE_MIN_SIDE, CAMERA_IMAGE_MAX_PX; docs/CAMERA.md):
 *  - tiny images (1x1, 2x2, 1000x1, 9x200: on main 1x1, 2x2 and 1000x1
 *    segfaulted inside AprilTag) end with exit 2 and one line naming the
 *    size, with and without --camera; camera_detect_all() itself, called
 *    on every height 1..12 at quad_decimate 1, 2, 3 and 1.5, returns 0
 *    detections without crashing (the library's fault is below 3 rows);
 *  - a 20000 x 20000 PNG written here (about 1 MB, deflated) is
 *    refused from its header: exit 2, its size in the message, and the
 *    child, under RLIMIT_AS of 1 GiB, peaks below 200 MB (ru_maxrss; on
 *    main it took 4 GB);
 *  - camera_image_header() reads the size of PNG and JPEG files OpenCV
 *    writes, random sizes, the same as the decoded image's (a cross-check
 *    with OpenCV's decoder), and refuses truncated headers. */
#include <check.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "camera/camera.h"
#include "tests/testproc.h"

#ifdef __SANITIZE_ADDRESS__
#define UNDER_ASAN 1
#define RSS_MAX_KB (400 * 1024) /* the sanitizer's own; decoding 400 MP would add 400 MB at least */
#else
#define UNDER_ASAN 0
#define RSS_MAX_KB (200 * 1024)
#endif
#include "tests/testrand.h"

/* A grey PNG of w x h, every pixel v (OpenCV's encoder). A large image
 * of zeros costs no memory: calloc's untouched pages read as the shared
 * zero page. */
static void write_png(const char *path, int w, int h, uint8_t v)
{
    uint8_t *px = calloc((size_t)w * (size_t)h, 1);
    ck_assert_ptr_nonnull(px);
    if (v)
        memset(px, v, (size_t)w * (size_t)h);
    ck_assert_int_eq(camera_image_write(path, px, w, h), 0);
    free(px);
}

/* hil-tagpose IMAGE [arg] in a child under RLIMIT_AS = as_max bytes; exit
 * code (128 + signal when killed), its stderr in *err, peak RSS in KiB. */
static int run_tagpose(const char *dir, const char *img, const char *arg, rlim_t as_max, char **err, long *maxrss_kb)
{
    g_autofree char *bin = tp_bin("hil-tagpose");
    g_autofree char *errp = g_build_filename(dir, "err.txt", NULL);
    pid_t p = fork();
    ck_assert_int_ge(p, 0);
    if (p == 0) {
        struct rlimit rl = {as_max, as_max};
        if (!UNDER_ASAN) /* AddressSanitizer reserves terabytes of shadow address space */
            setrlimit(RLIMIT_AS, &rl);
        int fd = open(errp, O_WRONLY | O_CREAT | O_TRUNC, 0644), nul = open("/dev/null", O_WRONLY);
        dup2(fd, 2);
        dup2(nul, 1);
        alarm(60);
        if (arg)
            execl(bin, bin, img, arg, (char *)NULL);
        else
            execl(bin, bin, img, (char *)NULL);
        _exit(127);
    }
    int st = 0;
    struct rusage ru;
    ck_assert_int_eq(wait4(p, &st, 0, &ru), p);
    *maxrss_kb = ru.ru_maxrss;
    g_file_get_contents(errp, err, NULL, NULL);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

START_TEST(tiny_images_refused_not_crashed)
{
    char *dir = tp_dir_new("hil-test-tagpose-size");
    g_autofree char *cam = g_build_filename(tp_root(), "tests/data/stills/camera_799x533.ini", NULL);
    g_autofree char *cam_arg = g_strdup_printf("--camera=%s", cam);
    const int sizes[][2] = {{1, 1}, {2, 2}, {1000, 1}, {9, 200}, {200, 9}};
    for (size_t i = 0; i < G_N_ELEMENTS(sizes); i++) {
        g_autofree char *png = g_strdup_printf("%s/t%dx%d.png", dir, sizes[i][0], sizes[i][1]);
        write_png(png, sizes[i][0], sizes[i][1], 128);
        for (int with_cam = 0; with_cam < 2; with_cam++) {
            g_autofree char *e = NULL;
            long rss = 0;
            int rc = run_tagpose(dir, png, with_cam ? cam_arg : NULL, (rlim_t)1 << 30, &e, &rss);
            g_autofree char *want = g_strdup_printf("is %dx%d px, below 10x10", sizes[i][0], sizes[i][1]);
            ck_assert_msg(rc == 2 && e && strstr(e, want) && strchr(e, '\n') == e + strlen(e) - 1,
                          "%dx%d camera %d: exit %d, %s", sizes[i][0], sizes[i][1], with_cam, rc, e ? e : "");
        }
    }
    /* the smallest accepted: read, no tag, exit 0 */
    g_autofree char *ok = g_strdup_printf("%s/t10x10.png", dir);
    write_png(ok, 10, 10, 128);
    g_autofree char *e = NULL;
    long rss = 0;
    ck_assert_int_eq(run_tagpose(dir, ok, NULL, (rlim_t)1 << 30, &e, &rss), 0);
    tp_dir_remove(dir);
}
END_TEST

START_TEST(detector_survives_every_small_height)
{
    uint8_t img[12 * 12];
    memset(img, 128, sizeof img);
    const double decimate[] = {1, 1.5, 2, 3};
    for (size_t k = 0; k < G_N_ELEMENTS(decimate); k++) {
        camera_detector_cfg_t cfg = {.quad_decimate = decimate[k], .max_hamming = 2};
        camera_detector_t *d = camera_detector_create(&cfg);
        for (int h = 1; h <= 12; h++)
            for (int w = 1; w <= 12; w += 11) {
                camera_detection_t *out = NULL, one;
                ck_assert_int_eq(camera_detect_all(d, img, w, h, w, &out), 0);
                g_free(out);
                int dropped = -1;
                ck_assert_int_eq(camera_detect(d, img, w, h, w, &one, 1, &dropped), 0);
                ck_assert_int_eq(dropped, 0);
            }
        camera_detector_destroy(d);
    }
}
END_TEST

START_TEST(huge_header_refused_in_bounded_memory)
{
    char *dir = tp_dir_new("hil-test-tagpose-huge");
    g_autofree char *png = g_build_filename(dir, "huge.png", NULL);
    write_png(png, 20000, 20000, 0);
    struct stat sb;
    ck_assert_int_eq(stat(png, &sb), 0);
    ck_assert_int_lt(sb.st_size, 2 << 20); /* a small file, a 400 MP image */
    int w = 0, h = 0;
    ck_assert_int_eq(camera_image_size(png, &w, &h), 0);
    ck_assert_int_eq(w, 20000);
    ck_assert_int_eq(h, 20000);
    uint8_t *img = NULL;
    ck_assert_int_eq(camera_image_read(png, &img, &w, &h), -1); /* not decoded */
    g_autofree char *cam = g_build_filename(tp_root(), "tests/data/stills/camera_799x533.ini", NULL);
    g_autofree char *cam_arg = g_strdup_printf("--camera=%s", cam);
    for (int with_cam = 0; with_cam < 2; with_cam++) {
        g_autofree char *e = NULL;
        long rss = 0;
        int rc = run_tagpose(dir, png, with_cam ? cam_arg : NULL, (rlim_t)1 << 30, &e, &rss);
        ck_assert_msg(rc == 2 && e && strstr(e, "is 20000x20000 px (400 MP), above the 67 MP"), "exit %d: %s", rc,
                      e ? e : "");
        ck_assert_msg(rss < RSS_MAX_KB, "peak RSS %ld KiB", rss);
    }
    tp_dir_remove(dir);
}
END_TEST

START_TEST(header_size_matches_the_decoder)
{
    char *dir = tp_dir_new("hil-test-tagpose-hdr");
    rng_seed(20);
    for (int i = 0; i < 12; i++) {
        int w = 1 + (int)((rnd() + 1) * 350), h = 1 + (int)((rnd() + 1) * 350);
        uint8_t *px = g_malloc((size_t)w * h);
        for (int k = 0; k < w * h; k++)
            px[k] = (uint8_t)(k * 7);
        const char *ext = i % 2 ? "jpg" : "png";
        g_autofree char *path = g_strdup_printf("%s/r%d.%s", dir, i, ext);
        ck_assert_int_eq(camera_image_write(path, px, w, h), 0);
        int hw = 0, hh = 0, dw = 0, dh = 0;
        ck_assert_int_eq(camera_image_size(path, &hw, &hh), 0);
        uint8_t *back = NULL;
        ck_assert_int_eq(camera_image_read(path, &back, &dw, &dh), 0);
        ck_assert_msg(hw == w && hh == h && dw == w && dh == h, "%s: %dx%d header %dx%d decoded %dx%d", ext, w, h, hw,
                      hh, dw, dh);
        /* every truncation of the header is refused, never read past */
        gchar *bytes = NULL;
        gsize len = 0;
        ck_assert(g_file_get_contents(path, &bytes, &len, NULL));
        size_t hdr_end = i % 2 ? 0 : 24;
        if (i % 2) { /* the JPEG's SOFn: the first offset from which the size is read */
            for (size_t n = 4; n <= len && !hdr_end; n++) {
                int a, b;
                if (camera_image_header((const uint8_t *)bytes, n, &a, &b) == 0)
                    hdr_end = n;
            }
        }
        ck_assert_uint_gt(hdr_end, 0);
        for (size_t n = 0; n < hdr_end; n++) {
            uint8_t *cut = g_memdup2(bytes, n ? n : 1);
            int a, b;
            ck_assert_int_eq(camera_image_header(cut, n, &a, &b), -1);
            g_free(cut);
        }
        g_free(bytes);
        g_free(back);
        g_free(px);
    }
    tp_dir_remove(dir);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("tagpose_size");
    TCase *tc = tcase_create("size");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, tiny_images_refused_not_crashed);
    tcase_add_test(tc, detector_survives_every_small_height);
    tcase_add_test(tc, huge_header_refused_in_bounded_memory);
    tcase_add_test(tc, header_size_matches_the_decoder);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}
