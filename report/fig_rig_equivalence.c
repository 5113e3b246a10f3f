/* rig_equivalence: the rig's kinematic-equivalence error (RIG_STATE). */
#include "report/report_internal.h"

int report_fig_rig_equivalence(const report_t *r, const char *dir, int *written)
{
    if (!table_rows(&r->rig))
        return 0;
    const char *csv = "rig_equivalence.csv";
    panel_t p[2] = {{.title = "(a) Equivalence error, position", .ylabel = "mm"},
                    {.title = "(b) Equivalence error, attitude", .ylabel = "deg"}};
    report_panel_add(&p[0], csv, 2, "|reproduced - commanded|", 0, 1);
    report_panel_add(&p[1], csv, 3, "|reproduced - commanded|", 1, 1);
    const table_t *t[] = {&r->rig};
    const char *files[] = {csv};
    return report_figure(dir, "rig_equivalence", "Rig: kinematic-equivalence error (RIG\\_STATE)", p, 2, t, files, 1,
                         written);
}
