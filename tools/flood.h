/* hil-flood: a TEST TOOL that floods one channel (issue 20 item 3): it
 * listens to CAMERA_POSE, and republishes the latest genuine pose, re-stamped
 * under a sequence and a sender of its own (in the camera's run), at --rate for at most --count messages and
 * --duration seconds (loopback sets only). Every message is a valid-looking
 * pose: it passes decoding, range and future checks, so only a receiver's
 * queue bound and rate check stand between it and the estimators. */
#pragma once

#include <stdint.h>

typedef struct flood_opts {
    const char *lcm_url; /* NULL: $LCM_DEFAULT_URL, else LCM's default */
    double rate;         /* messages per second */
    int64_t count;       /* at most this many */
    double duration;     /* s, at most this long after the first genuine pose */
    double start_after;  /* s, wait this long after the first genuine pose */
    double wait;         /* s, give up when no genuine pose came within this */
} flood_opts_t;

typedef struct flood_result {
    int64_t sent;
    int64_t genuine; /* genuine poses heard */
    double seconds;  /* from the first flood message to the last */
} flood_result_t;

/* 1 when url (NULL: $LCM_DEFAULT_URL, else LCM's default) keeps the flood on
 * this host: udpm with ttl=0 (LCM's default when no ttl is given) or memq. */
int flood_url_is_local(const char *url);

/* Run the flood. 0, 1 (LCM failure), 3 (no genuine pose within --wait). */
int flood_run(const flood_opts_t *o, flood_result_t *r);
