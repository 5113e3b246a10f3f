/* The hil-truthdiff comparison: how far two runs' PLANT_TRUTH streams lie
 * apart, sample by sample at equal times (e.g. the plant's integration
 * error: the same run at the default step and at a step eight times
 * smaller). tools/main_truthdiff.c is its command line. */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

/* Reads the PLANT_TRUTH samples of both logs (damaged stretches skipped,
 * said on stderr), matches them by utime and prints the largest
 * joint-angle, end-effector position, carrier attitude and target position
 * differences over the common samples, and when each occurred; with
 * csv_path (or NULL) also the differences per common sample into that
 * file. Returns the exit status: 0, or 2 for an unreadable log, an
 * unwritable csv_path or no common samples (messages start with
 * "hil-truthdiff: "), or 3 when a log is damaged (the figures are printed,
 * over what could be read). */
int truthdiff_run(const char *log_a, const char *log_b, const char *csv_path);

#ifdef __cplusplus
}
#endif
