/* The estimator's config file, config/estimator.ini (estimator.h). */
#include "estimator/estimator.h"

#include <string.h>

int est_file_load(const char *path, est_file_t *out, GError **err)
{
    memset(out, 0, sizeof *out);
    hil_config_t *c = hil_config_load(path, err);
    if (!c)
        return -1;
    int rc = est_config_method_in_use(c, &out->in_use, err);
    for (int m = 0; m < EST_NMETHODS && rc == 0; m++)
        rc = est_config_load(c, (est_method_t)m, &out->cfg[m], err);
    out->has_excitation = hil_config_has_group(c, "excitation");
    if (rc == 0 && out->has_excitation)
        rc = est_excite_load(c, "excitation", &out->excitation, err);
    if (rc == 0)
        rc = est_asm_config_load(c, &out->stream_gap_max_s, err);
    if (rc == 0)
        rc = hil_config_finish(c, err);
    hil_config_destroy(c);
    return rc != 0 ? -1 : 0;
}
