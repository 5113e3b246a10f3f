/* Line plots to PNG, drawn with OpenCV (plot.cpp), behind a C header.
 * Enough for time-series figures of a run: several series, axes with round
 * ticks, a legend. Not a general plotting library.
 */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hil_plot hil_plot_t;

/* A plot of width x height pixels. Strings are copied. The caller must call
 * hil_plot_destroy(). Returns NULL on bad sizes. */
hil_plot_t *hil_plot_create(int width, int height, const char *title, const char *xlabel, const char *ylabel);
void hil_plot_destroy(hil_plot_t *plot);

/* Add a series of n points (copied). Non-finite points are skipped. Returns
 * 0, or -1 when the plot already has its maximum of 8 series. */
int hil_plot_add(hil_plot_t *plot, const char *label, const double *x, const double *y, int n);

/* Draw and write the PNG. Returns 0, or -1 when OpenCV cannot write path. */
int hil_plot_write_png(const hil_plot_t *plot, const char *path);

/* Round tick step for a span, about target ticks (1, 2 or 5 times 10^k). */
double hil_plot_tick_step(double span, int target);

#ifdef __cplusplus
}
#endif
