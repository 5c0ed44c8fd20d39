/* Reading the summary scalars back from a result file (gr_result_summary):
 * what `granary info` and the end of `granary run` print, the run's outcome
 * (the root attributes) first. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "granary/result_file.h"
#include "h5util.h"

static double attr_or_nan(hid_t obj, const char *name)
{
    double v = NAN;
    if (H5Aexists(obj, name) > 0 && h5u_read_attr_double(obj, name, &v, NULL) != GR_OK)
        v = NAN;
    return v;
}

GrStatus gr_result_summary(const char *path, GrResultSummary *out, GrError *err)
{
    h5u_quiet();
    memset(out, 0, sizeof *out);
    out->grains = -1;
    out->error_stage_index = -1;
    out->error_step = -1;
    out->error_time = NAN;
    out->fill_height = out->bulk_density = out->solid_fraction = out->piston_mass = out->w_d =
        out->overweight = NAN;
    out->beverloo_rate = out->steady_rate = out->steady_over_beverloo = NAN;
    out->onset_height = out->discharge_time = NAN;
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "cannot open '%s' as an HDF5 file", path);
    if (!h5u_exists(f, "/h5md") || !h5u_exists(f, "/observables")) {
        H5Fclose(f);
        return gr_error_set(err, GR_ERR_IO, NULL, "'%s' is not a granary result file", path);
    }
    hid_t root = H5Gopen2(f, "/", H5P_DEFAULT);
    if (root >= 0) {
        if (H5Aexists(root, "status") > 0)
            h5u_read_attr_str(root, "status", out->status, sizeof out->status, NULL);
        if (H5Aexists(root, "error") > 0)
            h5u_read_attr_str(root, "error", out->error, sizeof out->error, NULL);
        if (H5Aexists(root, "error_code") > 0)
            h5u_read_attr_str(root, "error_code", out->error_code, sizeof out->error_code, NULL);
        if (H5Aexists(root, "error_stage") > 0)
            h5u_read_attr_str(root, "error_stage", out->error_stage, sizeof out->error_stage, NULL);
        int64_t v = -1;
        if (H5Aexists(root, "error_step") > 0 &&
            h5u_read_attr_i64(root, "error_step", &v, NULL) == GR_OK)
            out->error_step = (long)v;
        v = -1;
        if (H5Aexists(root, "error_stage_index") > 0 &&
            h5u_read_attr_i64(root, "error_stage_index", &v, NULL) == GR_OK)
            out->error_stage_index = (int)v;
        out->error_time = attr_or_nan(root, "error_time");
        H5Gclose(root);
    }
    hid_t p = H5Gopen2(f, "/parameters", H5P_DEFAULT);
    if (p >= 0) {
        if (H5Aexists(p, "engine_version") > 0)
            h5u_read_attr_str(p, "engine_version", out->engine_version, sizeof out->engine_version,
                              NULL);
        H5Gclose(p);
    }
    p = H5Gopen2(f, "/packing", H5P_DEFAULT);
    if (p >= 0) {
        int64_t grains = -1;
        if (H5Aexists(p, "grains") > 0 && h5u_read_attr_i64(p, "grains", &grains, NULL) == GR_OK)
            out->grains = (long)grains;
        out->fill_height = attr_or_nan(p, "fill_height");
        out->bulk_density = attr_or_nan(p, "bulk_density");
        out->solid_fraction = attr_or_nan(p, "solid_fraction");
        out->piston_mass = attr_or_nan(p, "piston_mass");
        out->w_d = attr_or_nan(p, "w_d");
        out->overweight = attr_or_nan(p, "overweight");
        out->beverloo_rate = attr_or_nan(p, "beverloo_rate");
        H5Gclose(p);
    }
    int derived_complete = 0;
    hid_t d = h5u_exists(f, "/derived") ? H5Gopen2(f, "/derived", H5P_DEFAULT) : -1;
    if (d >= 0) {
        char status[32] = "";
        if (H5Aexists(d, "status") > 0)
            h5u_read_attr_str(d, "status", status, sizeof status, NULL);
        derived_complete = strcmp(status, "complete") == 0;
        out->steady_rate = attr_or_nan(d, "steady_rate");
        out->steady_over_beverloo = attr_or_nan(d, "steady_over_beverloo");
        out->onset_height = attr_or_nan(d, "onset_height");
        out->discharge_time = attr_or_nan(d, "discharge_time");
        double b = attr_or_nan(d, "beverloo_rate");
        if (!isnan(b))
            out->beverloo_rate = b;
        H5Gclose(d);
    }
    H5Fclose(f);
    if (!out->status[0]) /* written before the root @status existed */
        snprintf(out->status, sizeof out->status, "%s",
                 derived_complete ? "complete" : "incomplete");
    out->complete = derived_complete && strcmp(out->status, "complete") == 0;
    return GR_OK;
}
