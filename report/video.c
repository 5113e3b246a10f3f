/* hil-report --video (report.h): the run as an MP4. Left, an outside view
 * of the space scene from PLANT_TRUTH (the carrier's box, the arm's links
 * from its joint angles, the end-effector, the target and its tag); right,
 * above, the rig from RIG_STATE (robots A and B, the camera on A's flange,
 * the mockup on B's) and below the camera's own view (the latest
 * CAMERA_IMAGE the recorder had logged, or a note when the log has none);
 * over the space view the time, the approach errors of Figure 7 and each
 * estimator method's m0 and b0 with its 1 sigma (MASS_ESTIMATE).
 *
 * The views are drawn as the camera draws its image: the camera's own
 * projection and rectangles (camera/render_gl.h) through a pinhole camera
 * placed outside the scene, in an OSMesa context with a depth buffer. Each
 * view's camera is fixed for the run (so that motion shows as motion): it
 * looks at the centre of everything the run moves through (a first pass
 * over the log), from the side of the carrier-target line, from 25 deg
 * above, at the distance where the bounding sphere fills the view; the
 * cameras are written to video_views.ini for anyone who overlays the video.
 * Frames go as raw RGBA through a pipe to ffmpeg (libx264, yuv420p), at
 * the run's own time: frame k shows the state at t0 + k / fps. */
#include "report/report_internal.h"
#include "report/video.h"
#include "report/video_scene.h"

#include <errno.h>
#include <signal.h>
#include <string.h>
#include <sys/wait.h>

#include "common/hil_model.h"
#include "common/hil_msg.h"
#include "hil/hil_camera_image_t.h"

void report_video_add_options(GOptionContext *ctx, report_video_args_t *v)
{
    GOptionEntry e[] = {
        {"video", 0, 0, G_OPTION_ARG_NONE, &v->enabled,
         "also write OUT_DIR/video.mp4: outside views of the space scene and the rig, the camera's view and the "
         "estimates over time (needs ffmpeg), and the views' cameras in OUT_DIR/video_views.ini",
         NULL},
        {"video-width", 0, 0, G_OPTION_ARG_INT, &v->width, "video width (px, even; default 1280)", "W"},
        {"video-height", 0, 0, G_OPTION_ARG_INT, &v->height, "video height (px, even, <= W; default 720)", "H"},
        {"video-fps", 0, 0, G_OPTION_ARG_DOUBLE, &v->fps, "video frames per simulated second (default 25)", "FPS"},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_option_context_add_main_entries(ctx, e, NULL);
}

/* ---- the state a frame shows ---- */

typedef struct video_est {
    int have, in_use, status;
    double m0, sig_m0, b0[3], sig_b0[3]; /* kg, m; a sigma <= 0: none */
} video_est_t;

typedef struct video_state {
    int have_truth, have_rig;
    hil_plant_truth_t truth;
    hil_rig_state_t rig;
    uint8_t *img; /* the latest CAMERA_IMAGE's pixels (NULL: none yet) */
    int iw, ih, istride;
    double img_t; /* s, its mid-exposure time from the run's start */
    long n_img;
    video_est_t est[N_METHODS];
} video_state_t;

static const uint8_t kText[3] = {235, 235, 235}, kDim[3] = {160, 165, 175}, kGood[3] = {120, 230, 140},
                     kBad[3] = {250, 120, 100};

static const char *num(char *buf, size_t n, double v, int prec) { return fmt_num(buf, n, v, prec, 0); }

/* The text over the space view: time and verdict, Figure 7's errors, each method's estimate. */
static void draw_text(report_frame_t *f, const report_t *r, const video_cfg_t *c, const video_state_t *s, double t,
                      const video_view_t *space)
{
    double px = fmax(8.0, f->h / 56.0), lh = 1.9 * px;
    int x = space->x0 + (int)px, y = space->y0 + (int)(1.6 * px);
    char line[256], a[32], b[32];
    const char *verdict = "";
    const uint8_t *vc = kText;
    if (r->captured && t >= r->capture_time - 1e-9) {
        g_snprintf(a, sizeof a, "CAPTURED at %.2f s", r->capture_time);
        verdict = a, vc = kGood;
    } else if (r->aborted && t >= r->abort_time - 1e-9) {
        g_snprintf(a, sizeof a, "ABORT at %.2f s", r->abort_time);
        verdict = a, vc = kBad;
    }
    g_snprintf(line, sizeof line, "t = %6.2f s", t);
    report_frame_text(f, x, y, px, kText, 1, line);
    if (*verdict)
        report_frame_text(f, x + (int)(9 * px), y, px, vc, 1, verdict);
    y += (int)lh;
    if (s->have_truth && c->have_target) { /* Eq. 28, 29: G against E, from the truth */
        const hil_plant_truth_t *m = &s->truth;
        hil_xform_t T_IE = video_xform_of(m->q_IE, m->pe_I),
                    T_IG = hil_xform_mul(video_xform_of(m->q_IT, m->rt_I), c->T_TG);
        double dP = hil_v3_norm(hil_v3_sub(T_IG.p, T_IE.p)) * 1e3;
        double dPhi =
            hil_v3_norm(hil_quat_log(hil_mat3_to_quat(hil_m3_mul(T_IG.R, hil_m3_transpose(T_IE.R))))) * REPORT_RAD2DEG;
        g_snprintf(line, sizeof line, "|dP| = %s mm   |dPhi| = %s deg", num(a, sizeof a, dP, 1),
                   num(b, sizeof b, dPhi, 2));
        report_frame_text(f, x, y, px, kText, 1, line);
        y += (int)lh;
    }
    double m0_true = r->scene.have_mass ? hil_scn_m0_at(r->scene.m0, &r->scene.mass_change, t) : NAN;
    for (int k = 0; k < N_METHODS; k++) {
        const video_est_t *e = &s->est[k];
        if (!e->have)
            continue;
        char sm[32], tm[32];
        static const char *const status[] = {"nominal",       "updated", "ill-conditioned, kept",
                                             "skipped, kept", "held",    "implausible, kept"};
        g_snprintf(line, sizeof line, "%s%s: m0 = %s +- %s kg (true %s)  [%s]", report_method_name(k),
                   e->in_use ? " (in use)" : "", num(a, sizeof a, e->m0, 2),
                   num(sm, sizeof sm, e->sig_m0 > 0 ? e->sig_m0 : NAN, 2), num(tm, sizeof tm, m0_true, 2),
                   e->status >= 0 && e->status < (int)G_N_ELEMENTS(status) ? status[e->status] : "?");
        report_frame_text(f, x, y, px, e->in_use ? kText : kDim, 1, line);
        y += (int)lh;
        char bx[3][16], sx[3][16], tx[3][16];
        for (int i = 0; i < 3; i++) {
            fmt_num(bx[i], sizeof bx[i], e->b0[i] * 1e3, 1, 1);
            num(sx[i], sizeof sx[i], e->sig_b0[i] > 0 ? e->sig_b0[i] * 1e3 : NAN, 1);
            fmt_num(tx[i], sizeof tx[i], r->scene.have_mass ? r->scene.b0_B[i] * 1e3 : NAN, 1, 1);
        }
        g_snprintf(line, sizeof line, "   b0 = (%s, %s, %s) +- (%s, %s, %s) mm (true %s, %s, %s)", bx[0], bx[1], bx[2],
                   sx[0], sx[1], sx[2], tx[0], tx[1], tx[2]);
        report_frame_text(f, x, y, px * 0.9, e->in_use ? kText : kDim, 1, line);
        y += (int)lh;
    }
}

/* The camera's panel: the latest CAMERA_IMAGE fitted into the rectangle, or the note. */
static void draw_camera_panel(report_frame_t *f, const video_state_t *s, int x0, int y0, int w, int h)
{
    double px = fmax(8.0, f->h / 60.0);
    if (!s->img) {
        report_frame_text(f, x0 + (int)px, y0 + h / 2, px, kDim, 0,
                          s->n_img ? "CAMERA_IMAGE: none yet" : "the log has no CAMERA_IMAGE");
        return;
    }
    double k = fmin((double)w / s->iw, (double)h / s->ih);
    int iw = (int)(s->iw * k), ih = (int)(s->ih * k);
    report_frame_inset(f, x0 + (w - iw) / 2, y0 + (h - ih) / 2, iw, ih, s->img, s->iw, s->ih, s->istride);
    char line[64];
    g_snprintf(line, sizeof line, "camera (CAMERA_IMAGE, t = %.2f s)", s->img_t);
    report_frame_text(f, x0 + (int)px, y0 + h - (int)px, px, kText, 1, line);
}

/* ---- ffmpeg ---- */

typedef struct video_out {
    FILE *pipe;
    GPid pid;
} video_out_t;

/* ffmpeg reading raw RGBA frames on its standard input into path (H.264,
 * yuv420p: what every player reads). 0, or -1 (said on stderr). */
static int ffmpeg_start(video_out_t *o, const char *path, int w, int h, double fps)
{
    char size[32], rate[32];
    g_snprintf(size, sizeof size, "%dx%d", w, h);
    g_ascii_formatd(rate, sizeof rate, "%.6g", fps);
    const char *argv[] = {"ffmpeg",   "-hide_banner", "-loglevel", "error",     "-y",         "-f",       "rawvideo",
                          "-pix_fmt", "rgba",         "-s",        size,        "-framerate", rate,       "-i",
                          "pipe:0",   "-an",          "-c:v",      "libx264",   "-preset",    "veryfast", "-crf",
                          "23",       "-pix_fmt",     "yuv420p",   "-movflags", "+faststart", path,       NULL};
    g_autoptr(GError) err = NULL;
    int in_fd = -1;
    if (!g_spawn_async_with_pipes(NULL, (char **)argv, NULL, G_SPAWN_SEARCH_PATH | G_SPAWN_DO_NOT_REAP_CHILD, NULL,
                                  NULL, &o->pid, &in_fd, NULL, NULL, &err)) {
        fprintf(stderr, "hil-report: --video needs ffmpeg (Debian package ffmpeg, deps/debian.txt): %s\n",
                err->message);
        return -1;
    }
    o->pipe = fdopen(in_fd, "wb");
    return 0;
}

/* Close the pipe and wait: 0 ffmpeg wrote the file, -1 not (said on stderr). */
static int ffmpeg_end(video_out_t *o, int ok)
{
    ok = fclose(o->pipe) == 0 && ok;
    int status = 0;
    while (waitpid(o->pid, &status, 0) < 0 && errno == EINTR) {
    }
    g_spawn_close_pid(o->pid);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        fprintf(stderr, "hil-report: --video: ffmpeg failed (status %d)\n", status);
        return -1;
    }
    if (!ok)
        fprintf(stderr, "hil-report: --video: the frames could not be written to ffmpeg\n");
    return ok ? 0 : -1;
}

/* ---- the run ---- */

typedef struct video {
    const report_t *r;
    video_cfg_t cfg;
    video_view_t space, rig;
    int W, H, cam_x0, cam_y0, cam_w, cam_h;
    double fps, t_first, t_end; /* s from the run's start: the first and last PLANT_TRUTH in the report's window */
    video_bounds_t b_space, b_rig;
    hil_vec3_t across_I;
    int have_across;
    double floor_z;
    OSMesaContext ctx;
    uint8_t *rgba;
    video_state_t st;
    long frames;
} video_t;

static double rel_s(const report_t *r, int64_t utime) { return (double)(utime - r->t0) * 1e-6; }

/* The first pass: what the views must hold, and the truth's time span. */
static void scan_log(video_t *v, hil_log_t *log)
{
    hil_log_event_t ev;
    int st;
    void *msg =
        g_malloc(HIL_MSG(hil_plant_truth_t)->size > HIL_MSG(hil_rig_state_t)->size ? HIL_MSG(hil_plant_truth_t)->size
                                                                                   : HIL_MSG(hil_rig_state_t)->size);
    double next_kin = -INFINITY;
    double carrier_rad = 0.5 * hil_v3_norm(video_carrier_size(&v->cfg)), target_rad = 0.87 * v->cfg.target_size;
    v->t_first = NAN;
    v->floor_z = INFINITY;
    while ((st = hil_log_next(log, &ev)) != HIL_LOG_END) {
        hil_msg_peek_t pk;
        if (st == HIL_LOG_DAMAGED || ev.timestamp > v->r->window_end || hil_msg_peek(ev.data, (size_t)ev.datalen, &pk))
            continue;
        if (pk.type == HIL_MSG(hil_plant_truth_t) && hil_msg_decode(pk.type, ev.data, ev.datalen, msg) == 0) {
            const hil_plant_truth_t *m = msg;
            double t = rel_s(v->r, m->utime);
            if (isnan(v->t_first))
                v->t_first = t;
            v->t_end = t;
            video_bounds_add(&v->b_space, hil_v3_load(m->r0_I), carrier_rad);
            video_bounds_add(&v->b_space, hil_v3_load(m->rt_I), target_rad);
            if (!v->have_across) {
                v->across_I = hil_v3_sub(hil_v3_load(m->rt_I), hil_v3_load(m->r0_I));
                v->have_across = hil_v3_isfinite(v->across_I);
            }
            hil_kin_t kin; /* the arm's joints ten times a second: it moves slowly on that scale */
            if (v->cfg.have_robot && t >= next_kin &&
                hil_kin_compute(&v->cfg.robot, hil_quat_to_mat3(hil_quat_normalize(hil_quat_load(m->q_IB))),
                                hil_v3_load(m->r0_I), m->theta, &kin) == 0) {
                for (int i = 1; i <= kin.n + 1; i++)
                    video_bounds_add(&v->b_space, kin.p[i], 0.1);
                next_kin = t + 0.1;
            }
            pk.type->decode_cleanup(msg);
        } else if (pk.type == HIL_MSG(hil_rig_state_t) && hil_msg_decode(pk.type, ev.data, ev.datalen, msg) == 0) {
            const hil_rig_state_t *m = msg;
            video_bounds_add(&v->b_rig, hil_v3_load(m->p_LC), 0.1);
            video_bounds_add(&v->b_rig, hil_v3_load(m->p_LM), 0.2);
            pk.type->decode_cleanup(msg);
        }
    }
    g_free(msg);
    if (v->cfg.have_rig) {
        const hil_xform_t *base[2] = {&v->cfg.T_LA, &v->cfg.T_LB};
        for (int k = 0; k < 2; k++) {
            video_bounds_add(&v->b_rig, base[k]->p, 0.3);
            video_bounds_add(&v->b_rig, hil_xform_apply(*base[k], hil_v3(0, 0, 0.4)), 0.3);
            v->floor_z = fmin(v->floor_z, base[k]->p.z);
        }
    }
    if (!isfinite(v->floor_z))
        v->floor_z = v->b_rig.n ? v->b_rig.lo.z : 0.0;
}

static void view_begin(const video_t *v, const video_view_t *w)
{
    glViewport(w->x0, v->H - w->y0 - w->h, w->w, w->h);
    glScissor(w->x0, v->H - w->y0 - w->h, w->w, w->h);
    glClearColor(w->bg[0], w->bg[1], w->bg[2], 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
}

/* Frame t (s from the run's start) into ffmpeg. 0, or -1 (the pipe failed). */
static int emit_frame(video_t *v, video_out_t *o, double t)
{
    const video_state_t *s = &v->st;
    glEnable(GL_SCISSOR_TEST);
    glScissor(0, 0, v->W, v->H);
    glClearColor(0.06f, 0.06f, 0.07f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    view_begin(v, &v->space);
    if (s->have_truth)
        video_draw_space(&v->space, &v->cfg, &s->truth);
    view_begin(v, &v->rig);
    if (s->have_rig)
        video_draw_rig(&v->rig, &v->cfg, &s->rig, v->floor_z, &v->b_rig);
    glFinish();
    report_frame_t f = {v->rgba, v->W, v->H};
    draw_camera_panel(&f, s, v->cam_x0, v->cam_y0, v->cam_w, v->cam_h);
    double px = fmax(8.0, v->H / 60.0);
    report_frame_text(&f, v->space.x0 + (int)px, v->space.y0 + v->space.h - (int)px, px, kDim, 1,
                      "space: carrier, arm, target and tag (PLANT_TRUTH), frame I");
    report_frame_text(&f, v->rig.x0 + (int)px, v->rig.y0 + v->rig.h - (int)px, px, kDim, 1,
                      "rig: robots A, B, camera, mockup (RIG_STATE)");
    report_frame_border(&f, v->rig.x0, v->rig.y0, v->rig.w, v->rig.h, kDim);
    report_frame_border(&f, v->cam_x0, v->cam_y0, v->cam_w, v->cam_h, kDim);
    draw_text(&f, v->r, &v->cfg, s, t, &v->space);
    size_t n = (size_t)v->W * (size_t)v->H * 4;
    v->frames++;
    return fwrite(v->rgba, 1, n, o->pipe) == n ? 0 : -1;
}

/* One decoded message into the state. */
static void state_add(video_t *v, const hil_msg_type_t *type, const void *msg)
{
    video_state_t *s = &v->st;
    if (type == HIL_MSG(hil_plant_truth_t)) {
        s->truth = *(const hil_plant_truth_t *)msg;
        s->have_truth = 1;
    } else if (type == HIL_MSG(hil_rig_state_t)) {
        s->rig = *(const hil_rig_state_t *)msg;
        s->have_rig = 1;
    } else if (type == HIL_MSG(hil_mass_estimate_t)) {
        const hil_mass_estimate_t *m = msg;
        video_est_t *e = &s->est[((m->method % N_METHODS) + N_METHODS) % N_METHODS];
        e->have = 1;
        e->in_use = m->in_use;
        e->status = m->status;
        e->m0 = m->m0;
        e->sig_m0 = m->sigma_m0;
        memcpy(e->b0, m->b0_B, sizeof e->b0);
        memcpy(e->sig_b0, m->sigma_b0_B, sizeof e->sig_b0);
    } else if (type == HIL_MSG(hil_camera_image_t)) {
        const hil_camera_image_t *m = msg;
        s->n_img++;
        if (m->width <= 0 || m->height <= 0 || m->stride < m->width || (int64_t)m->stride * m->height != m->size)
            return; /* not an image */
        s->img = g_realloc(s->img, (size_t)m->size);
        memcpy(s->img, m->data, (size_t)m->size);
        s->iw = m->width, s->ih = m->height, s->istride = m->stride;
        s->img_t = rel_s(v->r, m->utime);
    }
}

/* The second pass: the frames at t_first + k / fps up to t_end, each with
 * the state the log held at its time (the last PLANT_TRUTH at or before it). */
static int render_log(video_t *v, hil_log_t *log, video_out_t *o)
{
    hil_log_event_t ev;
    int st;
    size_t cap = 0;
    void *msg = NULL;
    long k = 0;
    const double eps = 1e-9;
    while ((st = hil_log_next(log, &ev)) != HIL_LOG_END) {
        hil_msg_peek_t pk;
        if (st == HIL_LOG_DAMAGED || ev.timestamp > v->r->window_end || hil_msg_peek(ev.data, (size_t)ev.datalen, &pk))
            continue;
        const hil_msg_type_t *t = pk.type;
        if (t != HIL_MSG(hil_plant_truth_t) && t != HIL_MSG(hil_rig_state_t) && t != HIL_MSG(hil_mass_estimate_t) &&
            t != HIL_MSG(hil_camera_image_t))
            continue;
        if (t->size > cap)
            msg = g_realloc(msg, cap = t->size);
        if (hil_msg_decode(t, ev.data, ev.datalen, msg) != 0)
            continue;
        if (t == HIL_MSG(hil_plant_truth_t)) {
            double tm = rel_s(v->r, ((const hil_plant_truth_t *)msg)->utime), tk;
            while (v->st.have_truth && (tk = v->t_first + (double)k / v->fps) < tm - eps && tk <= v->t_end + eps) {
                if (emit_frame(v, o, tk) != 0) {
                    t->decode_cleanup(msg);
                    g_free(msg);
                    return -1;
                }
                k++;
            }
        }
        state_add(v, t, msg);
        t->decode_cleanup(msg);
    }
    g_free(msg);
    for (double tk; v->st.have_truth && (tk = v->t_first + (double)k / v->fps) <= v->t_end + eps; k++)
        if (emit_frame(v, o, tk) != 0)
            return -1;
    return 0;
}

/* The views' cameras (for overlays, and the test's check of the picture). */
static int write_views(const video_t *v, const char *path)
{
    g_autoptr(GKeyFile) kf = g_key_file_new();
    g_key_file_set_comment(kf, NULL, NULL,
                           " hil-report --video: the views' pinhole cameras. p_WC (m), q_WC (w,x,y,z): the camera "
                           "C in the view's world frame W\n (frame), OpenCV's axes (z_C forward, x_C right, y_C "
                           "down); x0, y0, width, height (px): the view's rectangle in the video frame",
                           NULL);
    g_key_file_set_integer(kf, "video", "width", v->W);
    g_key_file_set_integer(kf, "video", "height", v->H);
    g_key_file_set_double(kf, "video", "fps", v->fps);
    g_key_file_set_int64(kf, "video", "frames", v->frames);
    g_key_file_set_double(kf, "video", "t_first_s", v->t_first);
    const video_view_t *views[2] = {&v->space, &v->rig};
    for (int i = 0; i < 2; i++) {
        const video_view_t *w = views[i];
        hil_quat_t q = hil_mat3_to_quat(w->T_WC.R);
        double p[3] = {w->T_WC.p.x, w->T_WC.p.y, w->T_WC.p.z}, qa[4] = {q.w, q.x, q.y, q.z};
        g_key_file_set_string(kf, w->name, "frame", w->frame);
        g_key_file_set_integer(kf, w->name, "x0", w->x0);
        g_key_file_set_integer(kf, w->name, "y0", w->y0);
        g_key_file_set_integer(kf, w->name, "width", w->w);
        g_key_file_set_integer(kf, w->name, "height", w->h);
        g_key_file_set_double(kf, w->name, "fx", w->P.fx);
        g_key_file_set_double(kf, w->name, "fy", w->P.fy);
        g_key_file_set_double(kf, w->name, "cx", w->P.cx);
        g_key_file_set_double(kf, w->name, "cy", w->P.cy);
        g_key_file_set_double_list(kf, w->name, "p_WC", p, 3);
        g_key_file_set_double_list(kf, w->name, "q_WC", qa, 4);
    }
    g_autoptr(GError) err = NULL;
    if (!g_key_file_save_to_file(kf, path, &err)) {
        fprintf(stderr, "hil-report: cannot write %s: %s\n", path, err->message);
        return -1;
    }
    return 0;
}

int report_video_check_args(const report_video_args_t *a)
{
    if (a->width < 64 || a->height < 48 || a->width % 2 || a->height % 2 || a->width < a->height || a->width > 7680 ||
        a->height > 4320) {
        fprintf(stderr,
                "hil-report: --video-width=%d --video-height=%d: expected even sizes, 64 x 48 to 7680 x 4320, "
                "width >= height\n",
                a->width, a->height);
        return -1;
    }
    if (!(a->fps >= 1 && a->fps <= 240)) {
        fprintf(stderr, "hil-report: --video-fps=%g: expected 1 to 240 frames per second\n", a->fps);
        return -1;
    }
    return 0;
}

int report_video_write(const report_t *r, const char *run_dir, const char *log_path, const char *out_dir,
                       const report_video_args_t *a)
{
    if (report_video_check_args(a) != 0)
        return REPORT_EXIT_USAGE;
    video_t *v = g_new0(video_t, 1);
    v->r = r;
    v->W = a->width, v->H = a->height, v->fps = a->fps;
    int rc = REPORT_EXIT_RUNTIME;
    g_autoptr(GError) err = NULL;
    g_autofree char *mp4 = g_build_filename(out_dir, "video.mp4", NULL);
    g_autofree char *ini = g_build_filename(out_dir, "video_views.ini", NULL);
    hil_log_t *log = NULL;
    if (video_cfg_load(r, run_dir, &v->cfg) != 0) {
        rc = REPORT_EXIT_USAGE;
        goto out;
    }
    if (!(log = hil_log_open(log_path, &err))) {
        fprintf(stderr, "hil-report: --video: cannot open log %s: %s\n", log_path, err->message);
        goto out;
    }
    scan_log(v, log);
    hil_log_close(log);
    log = NULL;
    if (isnan(v->t_first)) {
        fprintf(stderr, "hil-report: --video: %s has no PLANT_TRUTH: no video\n", log_path);
        goto out;
    }
    /* the layout: the space view on the left; right, a column of two 4:3 panels, the rig over the camera */
    int col = (2 * v->H / 3) & ~1;
    v->space = (video_view_t){
        .name = "space", .frame = "I", .x0 = 0, .y0 = 0, .w = v->W - col, .h = v->H, .bg = {0.02f, 0.03f, 0.07f}};
    v->rig = (video_view_t){
        .name = "rig", .frame = "L", .x0 = v->W - col, .y0 = 0, .w = col, .h = v->H / 2, .bg = {0.16f, 0.17f, 0.19f}};
    v->cam_x0 = v->W - col, v->cam_y0 = v->H / 2, v->cam_w = col, v->cam_h = v->H - v->H / 2;
    video_view_fit(&v->space, &v->b_space, v->have_across ? v->across_I : hil_v3(1, 0, 0), hil_v3(0, 0, 1));
    hil_vec3_t across_L = v->cfg.have_rig ? hil_v3_sub(v->cfg.T_LB.p, v->cfg.T_LA.p) : hil_v3(1, 0, 0);
    video_view_fit(&v->rig, &v->b_rig, across_L, hil_v3(0, 0, 1));
    v->rgba = g_malloc0((size_t)v->W * (size_t)v->H * 4);
    if (!(v->ctx = camera_gl_context_create(24, &err))) {
        fprintf(stderr, "hil-report: --video: %s\n", err->message);
        goto out;
    }
    OSMesaMakeCurrent(v->ctx, v->rgba, GL_UNSIGNED_BYTE, v->W, v->H);
    OSMesaPixelStore(OSMESA_Y_UP, 0);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_TEXTURE_2D);
    glMatrixMode(GL_PROJECTION); /* vertices come in clip coordinates (camera_gl_clip()) */
    glLoadIdentity();
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glEnableClientState(GL_VERTEX_ARRAY);
    if (!(log = hil_log_open(log_path, &err))) {
        fprintf(stderr, "hil-report: --video: cannot open log %s: %s\n", log_path, err->message);
        goto out;
    }
    video_out_t o;
    if (ffmpeg_start(&o, mp4, v->W, v->H, v->fps) != 0)
        goto out;
    /* an ffmpeg that dies shows as a failed write, not as SIGPIPE */
    void (*old)(int) = signal(SIGPIPE, SIG_IGN);
    int ok = render_log(v, log, &o) == 0;
    ok = ffmpeg_end(&o, ok) == 0;
    signal(SIGPIPE, old);
    if (ok && write_views(v, ini) == 0) {
        printf("video: %s (%ld frames, %d x %d, %g fps, %.2f s of the run from t = %.2f s)\n", mp4, v->frames, v->W,
               v->H, v->fps, (double)v->frames / v->fps, v->t_first);
        rc = REPORT_EXIT_OK;
    }
out:
    if (log)
        hil_log_close(log);
    if (v->ctx)
        OSMesaDestroyContext(v->ctx);
    camera_gl_view_free(&v->space.gl);
    camera_gl_view_free(&v->rig.gl);
    g_free(v->rgba);
    g_free(v->st.img);
    g_free(v);
    return rc;
}
