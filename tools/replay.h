/* The hil-replay run: a recorded lockstep run replayed into live lockstep
 * participants, as their clock master (docs/OPERATIONS.md, "Replay").
 * tools/main_replay.c is its command line.
 *
 * Plays, in log order, the log's CLOCK ticks (their fences included) and
 * the events on the played channels, and before each next tick waits for
 * every named participant's CLOCK_ACK of the current one, as hil-clock
 * does. In lockstep a participant's work at step k depends only on the
 * messages of steps < k, which the recorded fence of tick k lists and the
 * log holds right after the tick (hil-record writes what the fence
 * releases), so a participant fed this way does exactly what it did in the
 * run, however loaded the machine: the pace is its own. With --compare the
 * participants' outputs on those channels are checked, payload for payload,
 * against the recorded ones (the open-loop regression of a change).
 *
 * The loop is its own, not common/hil_proc's: hil_proc runs participants,
 * and hil-replay is a master (as hil-clock, tools/clock_app.h). */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

typedef struct replay_opts {
    const char *log_path;     /* LOG, required */
    const char *participants; /* --participants, comma-separated, required and not empty */
    const char *channels;     /* --channels regex, NULL: JOINT_STATE|GYRO|CAMERA_POSE */
    const char *compare;      /* --compare regex, NULL: none */
    double timeout_s;         /* --timeout, > 0 */
    const char *lcm_url;      /* NULL: the default */
} replay_opts_t;

/* Replay o->log_path (messages on stderr and the summary on stdout start
 * with "hil-replay: "). Returns the exit status: 0 done (and identical); 1
 * a difference, a participant missed the timeout (ABORT sent), LCM failed;
 * 2 an empty name in the participants, a bad regex, an unreadable or
 * damaged log, not a lockstep log, a channel both played and compared; 130
 * SIGINT/SIGTERM (STOP sent, no comparison). */
int replay_run(const replay_opts_t *o);

#ifdef __cplusplus
}
#endif
