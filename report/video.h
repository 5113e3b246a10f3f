/* What hil-report --video's frame loop (report/video.c) asks of OpenCV
 * (report/video_text.cpp): text and the camera's inset on an RGBA frame.
 * Private to report/. */
#pragma once

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* An RGBA frame of w x h pixels, row 0 on top, 4 bytes a pixel. */
typedef struct report_frame {
    uint8_t *rgba;
    int w, h;
} report_frame_t;

/* Text s at (x, y) (its baseline's left end, px) in OpenCV's Hershey
 * simplex font, px_height tall (a capital letter), colour rgb, on a dark
 * box when boxed. */
void report_frame_text(report_frame_t *f, int x, int y, double px_height, const uint8_t rgb[3], int boxed,
                       const char *s);

/* The grey image (gw x gh, stride bytes a row) resized (area averaging or
 * linear) into the rectangle x0, y0, w x h of the frame. */
void report_frame_inset(report_frame_t *f, int x0, int y0, int w, int h, const uint8_t *grey, int gw, int gh,
                        int stride);

/* A 1 px frame of colour rgb around the rectangle x0, y0, w x h. */
void report_frame_border(report_frame_t *f, int x0, int y0, int w, int h, const uint8_t rgb[3]);

#ifdef __cplusplus
}
#endif
