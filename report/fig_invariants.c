/* invariants: the centroid and angular momentum drift of the free-floating
 * plant (PLANT_TRUTH). */
#include "report/report_internal.h"

int report_fig_invariants(const report_t *r, const char *dir, int *written)
{
    if (!table_rows(&r->truth))
        return 0;
    panel_t q[2] = {{.title = "(a) System centroid drift |r_g(t) - r_g(0)|", .ylabel = "m"},
                    {.title = "(b) Angular momentum drift |h(t) - h(0)|", .ylabel = "N m s"}};
    report_panel_add(&q[0], "carrier_truth.csv", 2, "centroid", 0, 1);
    report_panel_add(&q[1], "carrier_truth.csv", 4, "angular momentum", 1, 1);
    const table_t *t[] = {&r->truth};
    const char *files[] = {"carrier_truth.csv"};
    return report_figure(dir, "invariants", "Invariants of the free-floating plant (PLANT\\_TRUTH)", q, 2, t, files, 1,
                         written);
}
