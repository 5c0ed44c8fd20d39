/* /observables of the result file: one H5MD time-dependent group per field of
 * GrSeriesRecord. Records are buffered and appended in blocks; all groups share
 * one step and one time dataset (hard links, as H5MD allows) since every
 * observable is sampled together. */
#include "result_internal.h"

#include <stdio.h>
#include <stdlib.h>

#include "h5util.h"

const GrObservableDef gr_observables[] = {
    {"grains", GR_OBS_I64, "1"},       {"grains_in_silo", GR_OBS_I64, "1"},
    {"discharged", GR_OBS_I64, "1"},   {"kinetic_energy", GR_OBS_F64, "J"},
    {"bottom_force", GR_OBS_F64, "N"}, {"bottom_pressure", GR_OBS_F64, "Pa"},
    {"piston_z", GR_OBS_F64, "m"},     {"piston_v", GR_OBS_F64, "m s-1"},
    {"piston_force", GR_OBS_F64, "N"}, {"max_overlap", GR_OBS_F64, "1"},
    {"contacts", GR_OBS_I64, "1"},     {"stage", GR_OBS_I32, "1"},
};
const int gr_nobservables = (int)(sizeof gr_observables / sizeof gr_observables[0]);
_Static_assert(sizeof gr_observables / sizeof gr_observables[0] <= GR_RESULT_MAX_OBS,
               "raise GR_RESULT_MAX_OBS");

/* Field i of a record, as int64 or double. */
static int64_t field_i(const GrSeriesRecord *r, int i)
{
    switch (i) {
    case 0:
        return r->grains;
    case 1:
        return r->grains_in_silo;
    case 2:
        return r->discharged;
    case 10:
        return r->contacts;
    case 11:
        return r->stage;
    }
    return 0;
}

static double field_f(const GrSeriesRecord *r, int i)
{
    switch (i) {
    case 3:
        return r->kinetic_energy;
    case 4:
        return r->bottom_force;
    case 5:
        return r->bottom_pressure;
    case 6:
        return r->piston_z;
    case 7:
        return r->piston_v;
    case 8:
        return r->piston_force;
    case 9:
        return r->max_overlap;
    }
    return 0.0;
}

static hid_t obs_type(GrObsType t)
{
    return t == GR_OBS_I64 ? H5T_STD_I64LE : t == GR_OBS_I32 ? H5T_STD_I32LE : H5T_IEEE_F64LE;
}

GrStatus gr_result_series_create(GrResultWriter *w, GrError *err)
{
    GrStatus st = GR_OK;
    hid_t obs = h5u_group(w->file, "/observables", err);
    if (obs < 0)
        return GR_ERR_IO;
    for (int i = 0; i < gr_nobservables && st == GR_OK; i++) {
        const GrObservableDef *o = &gr_observables[i];
        hid_t g = h5u_group(obs, o->name, err);
        if (g < 0) {
            st = GR_ERR_IO;
            break;
        }
        if (i == 0) {
            st = h5u_append_create(g, "step", H5T_STD_I64LE, 1, NULL, 1024, 1, NULL, NULL, err);
            if (st == GR_OK)
                st = h5u_append_create(g, "time", H5T_IEEE_F64LE, 1, NULL, 1024, 1, NULL, "s", err);
        } else if (H5Lcreate_hard(obs, "grains/step", g, "step", H5P_DEFAULT, H5P_DEFAULT) < 0 ||
                   H5Lcreate_hard(obs, "grains/time", g, "time", H5P_DEFAULT, H5P_DEFAULT) < 0) {
            st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot link step/time of '%s'", o->name);
        }
        if (st == GR_OK)
            st = h5u_append_create(g, "value", obs_type(o->type), 1, NULL, 1024, 1, NULL, o->unit,
                                   err);
        H5Gclose(g);
    }
    H5Gclose(obs);
    return st;
}

GrStatus gr_result_series_add(GrResultWriter *w, const GrSeriesRecord *rec, GrError *err)
{
    if (rec->step <= w->last_series_step)
        return GR_OK;
    w->last_series_step = rec->step;
    w->block[w->nblock++] = *rec;
    return w->nblock == GR_RESULT_BLOCK ? gr_result_series_flush(w, err) : GR_OK;
}

void gr_result_series_close(GrResultWriter *w)
{
    if (!w->obs_open)
        return;
    for (int i = 0; i < 2 + gr_nobservables; i++)
        if (w->obs_ds[i] >= 0)
            H5Dclose(w->obs_ds[i]);
    w->obs_open = 0;
}

static GrStatus series_open(GrResultWriter *w, GrError *err)
{
    char path[96];
    for (int i = 0; i < 2 + gr_nobservables; i++)
        w->obs_ds[i] = H5I_INVALID_HID;
    w->obs_open = 1;
    for (int i = 0; i < 2 + gr_nobservables; i++) {
        if (i < 2)
            snprintf(path, sizeof path, "/observables/grains/%s", i == 0 ? "step" : "time");
        else
            snprintf(path, sizeof path, "/observables/%s/value", gr_observables[i - 2].name);
        w->obs_ds[i] = H5Dopen2(w->file, path, H5P_DEFAULT);
        if (w->obs_ds[i] < 0) {
            gr_result_series_close(w);
            return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open dataset '%s'", path);
        }
    }
    return GR_OK;
}

GrStatus gr_result_series_flush(GrResultWriter *w, GrError *err)
{
    int n = w->nblock;
    if (n == 0)
        return GR_OK;
    GrStatus st = w->obs_open ? GR_OK : series_open(w, err);
    if (st != GR_OK)
        return st;
    int64_t ibuf[GR_RESULT_BLOCK];
    double fbuf[GR_RESULT_BLOCK];
    int32_t sbuf[GR_RESULT_BLOCK];
    for (int k = 0; k < n; k++) {
        ibuf[k] = w->block[k].step;
        fbuf[k] = w->block[k].time;
    }
    st = h5u_append_ds(w->obs_ds[0], "/observables/grains/step", H5T_NATIVE_INT64, (hsize_t)n, ibuf,
                       err);
    if (st == GR_OK)
        st = h5u_append_ds(w->obs_ds[1], "/observables/grains/time", H5T_NATIVE_DOUBLE, (hsize_t)n,
                           fbuf, err);
    for (int i = 0; i < gr_nobservables && st == GR_OK; i++) {
        const GrObservableDef *o = &gr_observables[i];
        hid_t d = w->obs_ds[2 + i];
        if (o->type == GR_OBS_F64) {
            for (int k = 0; k < n; k++)
                fbuf[k] = field_f(&w->block[k], i);
            st = h5u_append_ds(d, o->name, H5T_NATIVE_DOUBLE, (hsize_t)n, fbuf, err);
        } else if (o->type == GR_OBS_I32) {
            for (int k = 0; k < n; k++)
                sbuf[k] = (int32_t)field_i(&w->block[k], i);
            st = h5u_append_ds(d, o->name, H5T_NATIVE_INT32, (hsize_t)n, sbuf, err);
        } else {
            for (int k = 0; k < n; k++)
                ibuf[k] = field_i(&w->block[k], i);
            st = h5u_append_ds(d, o->name, H5T_NATIVE_INT64, (hsize_t)n, ibuf, err);
        }
    }
    w->nblock = 0;
    return st;
}

GrStatus gr_result_rows_upto(hid_t file, const char *step_path, long step, hsize_t *rows,
                             GrError *err)
{
    int64_t *steps = NULL;
    hsize_t n = 0;
    GrStatus st = h5u_read_all(file, step_path, H5T_NATIVE_INT64, (void **)&steps, &n, err);
    if (st != GR_OK)
        return st;
    hsize_t k = 0;
    while (k < n && steps[k] <= step)
        k++;
    free(steps);
    *rows = k;
    return GR_OK;
}

long gr_result_last_step(hid_t file, const char *step_path)
{
    if (!h5u_exists(file, step_path))
        return -1;
    int64_t *steps = NULL;
    hsize_t n = 0;
    if (h5u_read_all(file, step_path, H5T_NATIVE_INT64, (void **)&steps, &n, NULL) != GR_OK)
        return -1;
    long last = n > 0 ? (long)steps[n - 1] : -1;
    free(steps);
    return last;
}

GrStatus gr_result_series_truncate(GrResultWriter *w, long step, GrError *err)
{
    hsize_t rows = 0;
    char path[96];
    GrStatus st = gr_result_rows_upto(w->file, "/observables/grains/step", step, &rows, err);
    if (st == GR_OK)
        st = h5u_truncate(w->file, "/observables/grains/step", rows, err);
    if (st == GR_OK)
        st = h5u_truncate(w->file, "/observables/grains/time", rows, err);
    for (int i = 0; i < gr_nobservables && st == GR_OK; i++) {
        snprintf(path, sizeof path, "/observables/%s/value", gr_observables[i].name);
        st = h5u_truncate(w->file, path, rows, err);
    }
    return st;
}
