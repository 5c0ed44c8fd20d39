/* /derived of the result file, written by gr_result_finish: the flow rate Q(t)
 * and Q(h) of the discharge stage, the column height, and the summary scalars
 * (the plateau's steady Q and Q/Q_B, the onset height h', the discharge time),
 * measured by result_flow.c as every reader measures them. Everything is read
 * back from the file rather than kept in memory, so a resumed run derives from
 * the same records as an uninterrupted one. */
#include "result_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "h5util.h"
#include "result_flow.h"

typedef struct Discharge {
    long begin_step, end_step; /* end -1: open */
    double begin_time, end_time;
    int found;
} Discharge;

static GrStatus find_discharge(hid_t file, Discharge *d, GrError *err)
{
    memset(d, 0, sizeof *d);
    char *types = NULL;
    int64_t *bs = NULL, *es = NULL;
    double *bt = NULL, *et = NULL;
    hsize_t n = 0, n1, n2, n3, n4;
    hid_t tw = H5Tcopy(H5T_C_S1);
    if (tw < 0 || H5Tset_size(tw, 16) < 0 || H5Tset_strpad(tw, H5T_STR_NULLPAD) < 0) {
        if (tw >= 0)
            H5Tclose(tw);
        return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: string types");
    }
    GrStatus st = h5u_read_all(file, "/stages/type", tw, (void **)&types, &n, err);
    H5Tclose(tw);
    if (st == GR_OK)
        st = h5u_read_all(file, "/stages/begin_step", H5T_NATIVE_INT64, (void **)&bs, &n1, err);
    if (st == GR_OK)
        st = h5u_read_all(file, "/stages/end_step", H5T_NATIVE_INT64, (void **)&es, &n2, err);
    if (st == GR_OK)
        st = h5u_read_all(file, "/stages/begin_time", H5T_NATIVE_DOUBLE, (void **)&bt, &n3, err);
    if (st == GR_OK)
        st = h5u_read_all(file, "/stages/end_time", H5T_NATIVE_DOUBLE, (void **)&et, &n4, err);
    if (st == GR_OK && (n1 != n || n2 != n || n3 != n || n4 != n))
        st = gr_error_set(err, GR_ERR_IO, NULL, "the /stages columns differ in length");
    for (hsize_t i = 0; st == GR_OK && i < n; i++) {
        if (strncmp(types + 16 * i, "discharge", 16) != 0)
            continue; /* the last discharge stage wins */
        d->found = 1;
        d->begin_step = bs[i];
        d->end_step = es[i];
        d->begin_time = bt[i];
        d->end_time = et[i];
    }
    free(types);
    free(bs);
    free(es);
    free(bt);
    free(et);
    return st;
}

static double attr_or_nan(hid_t obj, const char *name)
{
    double v = NAN;
    if (H5Aexists(obj, name) > 0 && h5u_read_attr_double(obj, name, &v, NULL) != GR_OK)
        v = NAN;
    return v;
}

typedef struct Series {
    long n;
    double *t, *discharged, *in_silo;
} Series;

static void series_free(Series *s)
{
    free(s->t);
    free(s->discharged);
    free(s->in_silo);
}

/* The discharge's samples: time, discharged since the discharge began, grains
 * in the silo. */
static GrStatus load_series(hid_t file, const Discharge *d, Series *s, GrError *err)
{
    memset(s, 0, sizeof *s);
    int64_t *step = NULL, *dis = NULL, *gis = NULL;
    double *time = NULL;
    hsize_t n = 0, n1 = 0, n2 = 0, n3 = 0;
    GrStatus st =
        h5u_read_all(file, "/observables/grains/step", H5T_NATIVE_INT64, (void **)&step, &n, err);
    if (st == GR_OK)
        st = h5u_read_all(file, "/observables/grains/time", H5T_NATIVE_DOUBLE, (void **)&time, &n1,
                          err);
    if (st == GR_OK)
        st = h5u_read_all(file, "/observables/discharged/value", H5T_NATIVE_INT64, (void **)&dis,
                          &n2, err);
    if (st == GR_OK)
        st = h5u_read_all(file, "/observables/grains_in_silo/value", H5T_NATIVE_INT64,
                          (void **)&gis, &n3, err);
    if (st == GR_OK && (n1 != n || n2 != n || n3 != n))
        st = gr_error_set(err, GR_ERR_IO, NULL, "the /observables series differ in length");
    if (st == GR_OK && n > 0) {
        s->t = malloc(n * sizeof(double));
        s->discharged = malloc(n * sizeof(double));
        s->in_silo = malloc(n * sizeof(double));
        if (!s->t || !s->discharged || !s->in_silo)
            st = gr_error_set(err, GR_ERR_NOMEM, NULL, "no memory for the derived series");
    }
    long first = -1;
    for (hsize_t i = 0; st == GR_OK && i < n; i++) {
        if (step[i] < d->begin_step || (d->end_step >= 0 && step[i] > d->end_step))
            continue;
        if (first < 0)
            first = (long)i;
        s->t[s->n] = time[i];
        s->discharged[s->n] = (double)(dis[i] - dis[first]);
        s->in_silo[s->n] = (double)gis[i];
        s->n++;
    }
    free(step);
    free(time);
    free(dis);
    free(gis);
    if (st != GR_OK)
        series_free(s);
    return st;
}

static GrStatus write_derived(hid_t file, const GrFlowSeries *f, double beverloo,
                              double discharge_time, GrError *err)
{
    hid_t g = h5u_group(file, "/derived", err);
    if (g < 0)
        return GR_ERR_IO;
    hsize_t n = (hsize_t)f->n;
    GrStatus st = GR_OK;
    hid_t fr = h5u_group(g, "flow_rate", err);
    hid_t fh = fr >= 0 ? h5u_group(g, "flow_vs_height", err) : H5I_INVALID_HID;
    if (fr < 0 || fh < 0)
        st = GR_ERR_IO;
    if (st == GR_OK)
        st = h5u_write_1d(fr, "time", H5T_NATIVE_DOUBLE, n, f->t, "s", err);
    if (st == GR_OK)
        st = h5u_write_1d(fr, "value", H5T_NATIVE_DOUBLE, n, f->q, "s-1", err);
    if (st == GR_OK)
        st = h5u_write_1d(g, "column_height", H5T_NATIVE_DOUBLE, n, f->h, "m", err);
    if (st == GR_OK &&
        (H5Lcreate_hard(g, "column_height", fh, "height", H5P_DEFAULT, H5P_DEFAULT) < 0 ||
         H5Lcreate_hard(g, "flow_rate/value", fh, "rate", H5P_DEFAULT, H5P_DEFAULT) < 0))
        st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot link /derived/flow_vs_height");
    const GrFlowAnalysis *a = &f->a;
    double ratio = beverloo > 0.0 ? a->steady_rate / beverloo : NAN;
    const char *names[] = {"steady_rate",   "beverloo_rate", "steady_over_beverloo",
                           "onset_height",  "onset_time",    "plateau_level",
                           "plateau_noise", "discharge_time"};
    double values[] = {a->steady_rate,   beverloo,      ratio,
                       a->onset_height,  a->onset_time, a->plateau_level,
                       a->plateau_noise, discharge_time};
    for (int i = 0; i < 8 && st == GR_OK; i++)
        st = h5u_attr_double(g, names[i], values[i], err);
    if (st == GR_OK)
        st = h5u_attr_i64(g, "has_plateau", a->has_plateau, err);
    if (st == GR_OK)
        st = h5u_attr_str(g, "onset_height_definition", gr_def_onset, err);
    if (st == GR_OK)
        st = h5u_attr_str(g, "steady_rate_definition", gr_def_steady, err);
    if (st == GR_OK)
        st = h5u_attr_str(g, "column_height_definition", gr_def_column_height, err);
    if (st == GR_OK)
        st = h5u_attr_str(g, "status", "complete", err);
    if (fh >= 0)
        H5Gclose(fh);
    if (fr >= 0)
        H5Gclose(fr);
    H5Gclose(g);
    return st;
}

GrStatus gr_result_derived_write(GrResultWriter *w, GrError *err)
{
    Discharge d;
    GrStatus st = find_discharge(w->file, &d, err);
    if (st != GR_OK)
        return st;
    hid_t p = H5Gopen2(w->file, "/packing", H5P_DEFAULT);
    if (p < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/packing'");
    double phi = attr_or_nan(p, "solid_fraction"), beverloo = attr_or_nan(p, "beverloo_rate");
    double rs = attr_or_nan(p, "silo_radius"), dg = attr_or_nan(p, "grain_diameter");
    H5Gclose(p);
    double window = NAN;
    hid_t par = H5Gopen2(w->file, "/parameters", H5P_DEFAULT);
    if (par >= 0) {
        window = attr_or_nan(par, "flow_window");
        H5Gclose(par);
    }

    Series s = {0};
    if (d.found && (st = load_series(w->file, &d, &s, err)) != GR_OK)
        return st;
    GrFlowSeries f;
    double duration = NAN; /* NaN: no discharge was measured */
    st = gr_flow_series_make(s.t, s.discharged, s.in_silo, s.n, dg, phi, rs,
                             window > 0 ? window : 0.0, &f, err);
    if (st == GR_OK && s.n > 0) {
        double end = d.end_step >= 0 ? d.end_time : s.t[s.n - 1];
        duration = end - d.begin_time;
    }
    series_free(&s);
    if (st != GR_OK)
        return st;
    st = write_derived(w->file, &f, beverloo, duration, err);
    gr_flow_series_free(&f);
    return st;
}
