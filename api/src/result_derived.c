/* /derived of the result file, written by gr_result_finish: the flow rate Q(t)
 * and Q(h) of the discharge stage, the column height, and the summary scalars
 * (steady Q, Q/Q_B, onset height h', discharge time). Everything is read back
 * from the file rather than kept in memory, so a resumed run derives from the
 * same records as an uninterrupted one. */
#include "result_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "granary/measure.h"
#include "h5util.h"

/* Onset detection: q must exceed the steady rate by this fraction; the last
 * TAIL_FRACTION of the samples (the silo emptying) are ignored. */
#define ONSET_RISE 0.1
#define TAIL_FRACTION 0.05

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
    double *t, *discharged, *in_silo, *q, *h;
} Series;

static void series_free(Series *s)
{
    free(s->t);
    free(s->discharged);
    free(s->in_silo);
    free(s->q);
    free(s->h);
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
        s->q = malloc(n * sizeof(double));
        s->h = malloc(n * sizeof(double));
        if (!s->t || !s->discharged || !s->in_silo || !s->q || !s->h)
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

static GrStatus write_derived(hid_t file, const Series *s, double steady, double beverloo,
                              double onset, double discharge_time, GrError *err)
{
    hid_t g = h5u_group(file, "/derived", err);
    if (g < 0)
        return GR_ERR_IO;
    hsize_t n = (hsize_t)s->n;
    GrStatus st = GR_OK;
    hid_t fr = h5u_group(g, "flow_rate", err);
    hid_t fh = fr >= 0 ? h5u_group(g, "flow_vs_height", err) : H5I_INVALID_HID;
    if (fr < 0 || fh < 0)
        st = GR_ERR_IO;
    if (st == GR_OK)
        st = h5u_write_1d(fr, "time", H5T_NATIVE_DOUBLE, n, s->t, "s", err);
    if (st == GR_OK)
        st = h5u_write_1d(fr, "value", H5T_NATIVE_DOUBLE, n, s->q, "s-1", err);
    if (st == GR_OK)
        st = h5u_write_1d(g, "column_height", H5T_NATIVE_DOUBLE, n, s->h, "m", err);
    if (st == GR_OK &&
        (H5Lcreate_hard(g, "column_height", fh, "height", H5P_DEFAULT, H5P_DEFAULT) < 0 ||
         H5Lcreate_hard(g, "flow_rate/value", fh, "rate", H5P_DEFAULT, H5P_DEFAULT) < 0))
        st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot link /derived/flow_vs_height");
    double ratio = beverloo > 0.0 ? steady / beverloo : NAN;
    const char *names[] = {"steady_rate", "beverloo_rate", "steady_over_beverloo", "onset_height",
                           "discharge_time"};
    double values[] = {steady, beverloo, ratio, onset, discharge_time};
    for (int i = 0; i < 5 && st == GR_OK; i++)
        st = h5u_attr_double(g, names[i], values[i], err);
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
    double steady = NAN, onset = NAN, duration = NAN; /* NaN: no discharge was measured */
    if (s.n > 0) {
        gr_flow_rate_series(s.t, s.discharged, s.n, window > 0 ? window : 0.0, s.q);
        /* Column height for the mean grain: a monodisperse estimate. */
        double vgrain = 3.14159265358979323846 / 6.0 * dg * dg * dg;
        for (long i = 0; i < s.n; i++)
            s.h[i] = gr_column_height(s.in_silo[i], vgrain, phi, rs);
        steady = gr_flow_steady_rate(s.t, s.discharged, s.n, 0.2, 0.8);
        long tail = (long)(TAIL_FRACTION * (double)s.n);
        onset = gr_flow_onset_height(s.h, s.q, s.n, steady, ONSET_RISE, tail);
        double end = d.end_step >= 0 ? d.end_time : s.t[s.n - 1];
        duration = end - d.begin_time;
    }
    st = write_derived(w->file, &s, steady, beverloo, onset, duration, err);
    series_free(&s);
    return st;
}
