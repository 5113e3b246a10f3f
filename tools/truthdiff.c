/* The hil-truthdiff comparison (tools/truthdiff.h). */
#include "tools/truthdiff.h"

#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/hil_log.h"
#include "common/hil_math.h"
#include "common/hil_msg.h"
#include "hil/hil_plant_truth_t.h"

typedef struct sample {
    int64_t utime;
    double theta[6];
    double pe[3], rt[3];
    double q_IB[4];
} sample_t;

/* The PLANT_TRUTH samples of path, in time order (later duplicates
 * dropped); *damaged set when the log had damaged stretches. */
static GArray *read_truth(const char *path, int *damaged)
{
    GError *err = NULL;
    hil_log_t *log = hil_log_open(path, &err);
    if (!log) {
        fprintf(stderr, "hil-truthdiff: %s\n", err->message);
        g_error_free(err);
        return NULL;
    }
    GArray *a = g_array_new(FALSE, FALSE, sizeof(sample_t));
    hil_log_event_t ev;
    int st;
    while ((st = hil_log_next(log, &ev)) != HIL_LOG_END) {
        if (st != HIL_LOG_EVENT || strcmp(ev.channel, "PLANT_TRUTH") != 0)
            continue;
        hil_plant_truth_t m;
        if (hil_msg_decode(HIL_MSG(hil_plant_truth_t), ev.data, ev.datalen, &m) != 0)
            continue;
        if (!a->len || m.utime > g_array_index(a, sample_t, a->len - 1).utime) {
            sample_t s = {.utime = m.utime};
            memcpy(s.theta, m.theta, sizeof s.theta);
            memcpy(s.pe, m.pe_I, sizeof s.pe);
            memcpy(s.rt, m.rt_I, sizeof s.rt);
            memcpy(s.q_IB, m.q_IB, sizeof s.q_IB);
            g_array_append_val(a, s);
        }
        hil_plant_truth_t_decode_cleanup(&m);
    }
    if (hil_log_damaged_count(log)) {
        fprintf(stderr, "hil-truthdiff: %s: %" G_GINT64_FORMAT " damaged stretch(es) skipped\n", path,
                hil_log_damaged_count(log));
        *damaged = 1;
    }
    hil_log_close(log);
    return a;
}

static double dist3(const double *a, const double *b)
{
    return hil_v3_norm(hil_v3_sub(hil_v3_load(a), hil_v3_load(b)));
}

int truthdiff_run(const char *log_a, const char *log_b, const char *csv_path)
{
    int damaged = 0;
    GArray *a = read_truth(log_a, &damaged), *b = a ? read_truth(log_b, &damaged) : NULL;
    if (!a || !b) {
        if (a)
            g_array_free(a, TRUE);
        return 2;
    }
    FILE *csv = csv_path ? fopen(csv_path, "w") : NULL;
    if (csv_path && !csv) {
        fprintf(stderr, "hil-truthdiff: cannot write %s\n", csv_path);
        g_array_free(a, TRUE);
        g_array_free(b, TRUE);
        return 2;
    }
    if (csv)
        fprintf(csv, "t_s,dtheta_max_rad,dpe_m,dq_IB_rad,drt_m\n");
    double m_th = 0, m_pe = 0, m_q = 0, m_rt = 0, t_th = 0, t_pe = 0, t_q = 0, t_rt = 0;
    long common = 0;
    for (guint i = 0, j = 0; i < a->len && j < b->len;) {
        const sample_t *x = &g_array_index(a, sample_t, i), *y = &g_array_index(b, sample_t, j);
        if (x->utime < y->utime) {
            i++;
            continue;
        }
        if (y->utime < x->utime) {
            j++;
            continue;
        }
        double t = (double)x->utime * 1e-6, dth = 0;
        for (int k = 0; k < 6; k++)
            dth = fmax(dth, fabs(x->theta[k] - y->theta[k]));
        double dpe = dist3(x->pe, y->pe), drt = dist3(x->rt, y->rt);
        double dq = hil_quat_angle_between(hil_quat_load(x->q_IB), hil_quat_load(y->q_IB));
        if (dth > m_th)
            m_th = dth, t_th = t;
        if (dpe > m_pe)
            m_pe = dpe, t_pe = t;
        if (dq > m_q)
            m_q = dq, t_q = t;
        if (drt > m_rt)
            m_rt = drt, t_rt = t;
        if (csv)
            fprintf(csv, "%.6f,%.9g,%.9g,%.9g,%.9g\n", t, dth, dpe, dq, drt);
        common++;
        i++;
        j++;
    }
    if (csv)
        fclose(csv);
    g_array_free(a, TRUE);
    g_array_free(b, TRUE);
    if (!common) {
        fprintf(stderr, "hil-truthdiff: the two logs have no PLANT_TRUTH sample at a common time\n");
        return 2;
    }
    printf("common samples: %ld\n", common);
    printf("max |theta_A - theta_B| (any joint): %.3e rad at t = %.2f s\n", m_th, t_th);
    printf("max |pe_A - pe_B| (end-effector):    %.3e m at t = %.2f s\n", m_pe, t_pe);
    printf("max carrier attitude difference:     %.3e rad at t = %.2f s\n", m_q, t_q);
    printf("max |rt_A - rt_B| (target):          %.3e m at t = %.2f s\n", m_rt, t_rt);
    if (damaged) /* the figures cover what could be read, not the whole runs */
        printf("a log is damaged: the comparison covers only the samples read around the damage\n");
    return damaged ? 3 : 0;
}
