/* The end-of-run judge of hil-launch (launch/launch_judge.h). */
#include "launch/launch_judge.h"

#include <math.h>
#include <sys/wait.h>

#include "launch/launch_child.h"

char *launch_judge_verdict_detail(launch_end_t verdict, double t_s)
{
    return g_strdup_printf("the controller reported %s at t=%.3f s", verdict == LAUNCH_END_DONE ? "CAPTURED" : "ABORT",
                           t_s);
}

/* The clock has ended: how, and whether that is the end yet. */
static launch_end_t judge_clock(const launch_judge_in_t *in, char **detail)
{
    double sim_dur = g_ascii_strtod(in->duration_arg, NULL);
    int at_end = isfinite(in->sim_s) && in->sim_s >= sim_dur - 1e-3;
    int ok = WIFEXITED(in->clock_status) && WEXITSTATUS(in->clock_status) == 0;
    int judged = in->now_us - in->clock_ended_us > LAUNCH_CRASH_JUDGE_US;
    double t = isfinite(in->sim_s) ? in->sim_s : 0.0;
    if (!ok && judged) {
        char *how = launch_child_describe_status(in->clock_status);
        launch_end_t e;
        if ((WIFEXITED(in->clock_status) && WEXITSTATUS(in->clock_status) == 2) || in->clock_aborted) {
            e = LAUNCH_END_LOCKSTEP;
            *detail = g_strdup_printf("the clock aborted the lockstep run (%s; see its lines above)", how);
        } else {
            e = LAUNCH_END_CRASHED;
            *detail = g_strdup_printf("the clock %s", how);
        }
        g_free(how);
        return e;
    }
    if (!ok || !(at_end || judged))
        return LAUNCH_END_NONE;
    if (in->pending != LAUNCH_END_NONE) { /* the verdict came in the run's last moments */
        *detail = launch_judge_verdict_detail(in->pending, in->pending_sim_s);
        return in->pending;
    }
    if (at_end) {
        *detail = in->until_done ? g_strdup_printf("the duration (%s s) ran out before the controller's CAPTURED or "
                                                   "ABORT",
                                                   in->duration_arg)
                                 : g_strdup_printf("%s simulated s done", in->duration_arg);
        return in->until_done ? LAUNCH_END_TIMEOUT : LAUNCH_END_DURATION;
    }
    *detail = g_strdup_printf("the clock was stopped from outside at t=%.3f s, before %s s", t, in->duration_arg);
    return LAUNCH_END_INTERRUPTED;
}

/* One process: a lockstep crash judged now, else its health. */
static launch_end_t judge_proc(const launch_judge_in_t *in, const launch_judge_proc_t *q, char **detail)
{
    if (q->crashed_at_us && in->now_us - q->crashed_at_us > LAUNCH_CRASH_JUDGE_US) {
        char *how = launch_child_describe_status(q->status);
        launch_end_t e = in->clock_aborted ? LAUNCH_END_LOCKSTEP : LAUNCH_END_CRASHED;
        *detail = in->clock_aborted ? g_strdup_printf("the clock aborted the run (%s then %s)", q->p->name, how)
                                    : g_strdup_printf("%s %s", q->p->name, how);
        g_free(how);
        return e;
    }
    if (!q->running)
        return LAUNCH_END_NONE;
    launch_health_t h = launch_health(q->p, &q->w, in->now_us);
    if (h == LAUNCH_HEALTH_NEVER_READY) {
        *detail = g_strdup_printf("%s sent no heartbeat within %.1f s of its start", q->p->name, q->p->ready_timeout_s);
        return LAUNCH_END_NEVER_READY;
    }
    if (h == LAUNCH_HEALTH_SILENT) {
        *detail = g_strdup_printf("%s fell silent: no heartbeat for %.1f s", q->p->name,
                                  (double)(in->now_us - q->w.last_hb_us) * 1e-6);
        return LAUNCH_END_SILENT;
    }
    return LAUNCH_END_NONE;
}

launch_end_t launch_judge(const launch_judge_in_t *in, char **detail)
{
    launch_end_t e = LAUNCH_END_NONE;
    if (in->clock_ended_us && (e = judge_clock(in, detail)) != LAUNCH_END_NONE)
        return e;
    for (int i = 0; i < in->n; i++)
        if ((e = judge_proc(in, &in->procs[i], detail)) != LAUNCH_END_NONE)
            return e;
    int64_t wall = in->now_us - in->t0_us;
    if (in->timeout_s > 0 && in->t0_us && wall > (int64_t)(in->timeout_s * 1e6)) {
        *detail = g_strdup_printf("--timeout %.1f s (wall) passed", in->timeout_s);
        return LAUNCH_END_TIMEOUT;
    }
    if (in->mode == HIL_SET_REALTIME && in->duration_s > 0 && in->t0_us && wall > (int64_t)(in->duration_s * 1e6)) {
        *detail = g_strdup_printf("%.1f s done", in->duration_s);
        return in->until_done ? LAUNCH_END_TIMEOUT : LAUNCH_END_DURATION;
    }
    if (!in->clock_ended_us) {
        int any = 0;
        for (int i = 0; i < in->n; i++)
            any |= in->procs[i].running || in->procs[i].pending;
        if (!any) {
            *detail = g_strdup("every process ended by itself");
            return LAUNCH_END_FINISHED;
        }
    }
    return LAUNCH_END_NONE;
}
