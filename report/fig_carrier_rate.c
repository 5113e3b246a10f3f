/* carrier_rate: the carrier's angular rate in B, true (PLANT_TRUTH) and
 * measured (GYRO). */
#include "report/report_internal.h"

int report_fig_carrier_rate(const report_t *r, const char *dir, int *written)
{
    if (!table_rows(&r->truth))
        return 0;
    panel_t p[2] = {{.title = "(a) Carrier angular rate in B (truth)", .ylabel = "rad/s"},
                    {.title = "(b) Gyro rate in B (measured)", .ylabel = "rad/s"}};
    for (int a = 0; a < 3; a++) {
        report_panel_add(&p[0], "carrier_truth.csv", 5 + a, report_xyz[a], a, 1);
        report_panel_add(&p[1], "carrier_gyro.csv", 2 + a, report_xyz[a], a, 1);
    }
    const table_t *t[] = {&r->truth, &r->gy};
    const char *files[] = {"carrier_truth.csv", "carrier_gyro.csv"};
    int np = table_rows(&r->gy) ? 2 : 1;
    return report_figure(dir, "carrier_rate", "Carrier rate", p, np, t, files, np, written);
}
