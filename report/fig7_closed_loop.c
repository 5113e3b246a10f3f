/* Figure 7 (fig7_closed_loop): closed-loop responses, from truth when the
 * scene is known, else as the controller measured them. */
#include "report/report_internal.h"

int report_fig7_closed_loop(const report_t *r, const char *dir, int *written)
{
    const table_t *src7 = table_rows(&r->fig7) ? &r->fig7 : &r->ctl;
    if (!table_rows(src7))
        return 0;
    const char *csv = "fig7_closed_loop.csv";
    panel_t p[2] = {{.title = "(a) Position errors {/Symbol D}P (G relative to E, in I)", .ylabel = "mm"},
                    {.title = "(b) Angle errors {/Symbol DF} = {/Symbol c}{/Symbol r} (in I)", .ylabel = "deg"}};
    for (int a = 0; a < 3; a++) {
        report_panel_add(&p[0], csv, 2 + a, report_xyz[a], a, 1);
        report_panel_add(&p[1], csv, 5 + a, report_xyz[a], a, 1);
    }
    const table_t *t[] = {src7};
    const char *files[] = {csv};
    const char *title = src7 == &r->fig7 ? "Fig. 7  Closed-loop responses (truth: PLANT\\_TRUTH and the scenario)"
                                         : "Fig. 7  Closed-loop responses (as the controller measured them)";
    return report_figure(dir, "fig7_closed_loop", title, p, 2, t, files, 1, written);
}
