/* joints: joint rates and their tracking error (JOINT_STATE). */
#include "report/report_internal.h"

int report_fig_joints(const report_t *r, const char *dir, int *written)
{
    if (!table_rows(&r->js))
        return 0;
    const char *csv = "joints.csv";
    panel_t p[2] = {{.title = "(a) Joint rates (JOINT\\_STATE)", .ylabel = "rad/s"},
                    {.title = "(b) Rate tracking error (measured - set point)", .ylabel = "rad/s"}};
    for (int j = 0; j < 6; j++) {
        char lab[16];
        g_snprintf(lab, sizeof lab, "joint %d", j + 1);
        report_panel_add(&p[0], csv, 2 + j, lab, j, 1);
        report_panel_add(&p[1], csv, 8 + j, lab, j, 1);
    }
    const table_t *t[] = {&r->js};
    const char *files[] = {csv};
    return report_figure(dir, "joints", "Joints", p, 2, t, files, 1, written);
}
