/* camera_error: CAMERA_POSE against the rig's actual poses and against
 * space truth. */
#include "report/report_internal.h"

int report_fig_camera_error(const report_t *r, const char *dir, int *written)
{
    if (!table_rows(&r->cam))
        return 0;
    const char *csv = "camera_error.csv";
    panel_t p[2] = {{.title = "(a) Position error of M in C (camera - rig)", .ylabel = "mm"},
                    {.title = "(b) Attitude error", .ylabel = "deg"}};
    for (int a = 0; a < 3; a++)
        report_panel_add(&p[0], csv, 2 + a, report_xyz[a], a, 1);
    report_panel_add(&p[0], csv, 6, "|camera - space truth|", 3, 2);
    report_panel_add(&p[1], csv, 5, "camera - rig", 0, 1);
    report_panel_add(&p[1], csv, 7, "camera - space truth", 3, 2);
    const table_t *t[] = {&r->cam};
    const char *files[] = {csv};
    return report_figure(dir, "camera_error", "Camera: measured against true pose (CAMERA\\_POSE)", p, 2, t, files, 1,
                         written);
}
