/* The hil-chainnoise tool around the pure core tools/chainnoise.h: each
 * input (a log, or a run directory with its log, scenario and frames) read
 * with common/hil_log.h (damage located, named and read around), its
 * CAMERA_POSE of status OK paired with PLANT_TRUTH at mid-exposure, the
 * error's statistics per axis (in C and in I) printed, the pooled isotropic
 * model printed as an [estimator] snippet, and with --apply written into an
 * estimator config (docs/ESTIMATOR.md, "The chain's measured noise").
 * tools/main_chainnoise.c is its command line. */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

/* Exit status (docs/OPERATIONS.md). */
enum {
    CHAINNOISE_EXIT_OK = 0,
    CHAINNOISE_EXIT_NO_PAIRS = 1, /* a log without a usable pair (no model is applied) */
    CHAINNOISE_EXIT_USAGE = 2,    /* bad command line, unreadable or empty file, not a log, missing keys */
    CHAINNOISE_EXIT_DAMAGED = 3,  /* a log is damaged (the statistics cover the events that could be read) */
};

typedef struct chainnoise_tool_opts {
    double from_s, to_s;  /* camera frames in [from_s, to_s] only (-inf, inf: all); from_s <= to_s */
    const char *scenario; /* [target] p_TG, q_TG; NULL: a run directory's copy, for a log the paper's */
    const char *frames;   /* [hand_eye], [mockup]; NULL: a run directory's copy, for a log config/frames.ini */
    const char *csv_path; /* every pair into this file, or NULL */
    const char *apply;    /* the estimator config to rewrite, or NULL */
} chainnoise_tool_opts_t;

/* The n inputs (logs or run directories) measured and the model printed
 * (and applied): messages on stderr start with "hil-chainnoise: ". Returns
 * a CHAINNOISE_EXIT_* status. */
int chainnoise_tool_run(const chainnoise_tool_opts_t *o, char *const *inputs, int n);

#ifdef __cplusplus
}
#endif
