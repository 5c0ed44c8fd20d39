/* Result views over the global series: the summary, the observables and the
 * discharge's flow (from /derived once finished, measured live with the
 * functions of granary/measure.h while the run goes on, so both agree). */
#include "result_view_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granary/measure.h"
#include "result_flow.h"

/* The observables a result may hold, in the order the writer lists them. */
static const char *observable_names[] = {"grains",         "grains_in_silo", "discharged",
                                         "kinetic_energy", "bottom_force",   "bottom_pressure",
                                         "piston_z",       "piston_v",       "piston_force",
                                         "max_overlap",    "contacts",       "stage"};
static const char *default_series = "grains_in_silo,discharged,bottom_pressure,piston_z,"
                                    "kinetic_energy";

/* Live measurement parameters: the same fractions and thresholds as the
 * writer's /derived, so a finished and a running view measure alike. */

static int known_observable(const char *name)
{
    for (size_t i = 0; i < sizeof observable_names / sizeof observable_names[0]; i++)
        if (strcmp(name, observable_names[i]) == 0)
            return 1;
    return 0;
}

json_t *gr_view_series(GrResultView *v, const GrViewQuery *q, GrError *err)
{
    char list[sizeof q->name];
    snprintf(list, sizeof list, "%s", q->name[0] ? q->name : default_series);
    char *names[32];
    int nn = 0;
    for (char *save = NULL, *tok = strtok_r(list, ",", &save); tok;
         tok = strtok_r(NULL, ",", &save)) {
        if (!known_observable(tok)) {
            gr_error_set(err, GR_ERR_INVALID, "/query/names",
                         "unknown series \"%.64s\" (known: grains, grains_in_silo, discharged, "
                         "kinetic_energy, bottom_force, bottom_pressure, piston_z, piston_v, "
                         "piston_force, max_overlap, contacts, stage)",
                         tok);
            return NULL;
        }
        if (nn == 32) {
            gr_error_set(err, GR_ERR_INVALID, "/query/names", "too many series names");
            return NULL;
        }
        names[nn++] = tok;
    }
    if (nn == 0) {
        gr_error_set(err, GR_ERR_INVALID, "/query/names", "no series name given");
        return NULL;
    }
    /* Only the time axis is read whole (for the t0/t1 window); the other
     * columns are read at the kept samples, so a strided view of a long run
     * costs little more than its points. */
    char path[128];
    double *time = NULL, *step = NULL, *vals[32] = {0};
    long nt = 0, n = 0, m = 0;
    snprintf(path, sizeof path, "/observables/%s/time", names[0]);
    GrStatus st = rv_read_1d(v->file, path, &time, &nt, err);
    n = nt;
    snprintf(path, sizeof path, "/observables/%s/step", names[0]);
    long ns = rv_length(v->file, path);
    n = ns < n ? ns : n;
    for (int i = 0; i < nn; i++) {
        snprintf(path, sizeof path, "/observables/%s/value", names[i]);
        long len = rv_length(v->file, path);
        n = len < n ? len : n; /* series still being flushed: keep the common part */
    }
    json_t *doc = NULL;
    long *idx = st == GR_OK ? malloc((size_t)(n > 0 ? n : 1) * sizeof *idx) : NULL;
    if (st == GR_OK && !idx)
        st = gr_error_set(err, GR_ERR_NOMEM, "", "out of memory for a series view");
    if (st == GR_OK) {
        m = rv_select(time, n, q, idx);
        step = malloc((size_t)(m > 0 ? m : 1) * sizeof *step);
        if (!step)
            st = gr_error_set(err, GR_ERR_NOMEM, "", "out of memory for a series view");
        snprintf(path, sizeof path, "/observables/%s/step", names[0]);
        if (st == GR_OK)
            st = rv_read_selected(v->file, path, idx, m, step, err);
        for (int i = 0; st == GR_OK && i < nn; i++) {
            vals[i] = malloc((size_t)(m > 0 ? m : 1) * sizeof *vals[i]);
            snprintf(path, sizeof path, "/observables/%s/value", names[i]);
            st = vals[i] ? rv_read_selected(v->file, path, idx, m, vals[i], err)
                         : gr_error_set(err, GR_ERR_NOMEM, "", "out of memory for a series view");
        }
        for (long j = 0; st == GR_OK && j < m; j++)
            time[j] = time[idx[j]]; /* idx is increasing: gather in place */
    }
    if (st == GR_OK) {
        int ok = 1;
        doc = json_object();
        rv_set(doc, "time", rv_array(time, m), &ok);
        json_t *steps = json_array();
        for (long j = 0; steps && j < m; j++)
            if (json_array_append_new(steps, json_integer((json_int_t)step[j])) != 0)
                ok = 0;
        rv_set(doc, "step", steps, &ok);
        for (int i = 0; i < nn; i++)
            rv_set(doc, names[i], rv_array(vals[i], m), &ok);
        if (!ok) {
            json_decref(doc);
            doc = NULL;
            gr_error_set(err, GR_ERR_NOMEM, "", "out of memory building a series view");
        }
    }
    free(idx);
    free(time);
    free(step);
    for (int i = 0; i < nn; i++)
        free(vals[i]);
    return doc;
}

/* The last discharge stage of the /stages table: its first and last step
 * (last -1 while it runs) and its start time. Returns 0 when there is none yet. */
static int find_discharge(hid_t file, double *begin_step, double *end_step, double *begin_time,
                          GrError *err, GrStatus *st)
{
    char *types = NULL;
    double *bs = NULL, *es = NULL, *bt = NULL;
    long n = 0, n1 = 0, n2 = 0, n3 = 0;
    size_t width = 0;
    int found = 0;
    *st = rv_read_strings(file, "/stages/type", &types, &n, &width, err);
    if (*st == GR_OK)
        *st = rv_read_1d(file, "/stages/begin_step", &bs, &n1, err);
    if (*st == GR_OK)
        *st = rv_read_1d(file, "/stages/end_step", &es, &n2, err);
    if (*st == GR_OK)
        *st = rv_read_1d(file, "/stages/begin_time", &bt, &n3, err);
    n = n < n1 ? n : n1;
    n = n < n2 ? n : n2;
    n = n < n3 ? n : n3;
    for (long i = 0; *st == GR_OK && i < n; i++) {
        if (strcmp(types + (size_t)i * width, "discharge") != 0)
            continue; /* the last discharge stage wins, as in the writer's /derived */
        found = 1;
        *begin_step = bs[i];
        *end_step = es[i];
        *begin_time = bt[i];
    }
    free(types);
    free(bs);
    free(es);
    free(bt);
    return found;
}

void rv_flow_free(RvFlow *f)
{
    free(f->time);
    free(f->rate);
    free(f->height);
    memset(f, 0, sizeof *f);
}

/* The finished run's flow, as the writer measured it. Returns 0 when /derived
 * lacks the series (an older or partial file): then it is measured live. */
static int flow_from_derived(GrResultView *v, RvFlow *f, GrError *err, GrStatus *st)
{
    double *t = NULL, *q = NULL, *h = NULL;
    long nt = 0, nq = 0, nh = 0;
    *st = rv_read_1d(v->file, "/derived/flow_rate/time", &t, &nt, err);
    if (*st == GR_OK)
        *st = rv_read_1d(v->file, "/derived/flow_rate/value", &q, &nq, err);
    if (*st == GR_OK) {
        if (rv_exists(v->file, "/derived/column_height/value"))
            *st = rv_read_1d(v->file, "/derived/column_height/value", &h, &nh, err);
        else
            *st = rv_read_1d(v->file, "/derived/column_height", &h, &nh, err);
    }
    if (*st != GR_OK || nt == 0 || nq != nt || nh != nt) {
        free(t);
        free(q);
        free(h);
        return 0;
    }
    f->n = nt;
    f->time = t;
    f->rate = q;
    f->height = h;
    f->from_derived = 1;
    rv_attr_double(v->file, "/parameters", "flow_window", &f->window);
    rv_attr_double(v->file, "/derived", "steady_rate", &f->steady_rate);
    rv_attr_double(v->file, "/derived", "onset_height", &f->onset_height);
    rv_attr_double(v->file, "/derived", "onset_time", &f->onset_time);
    rv_attr_double(v->file, "/derived", "plateau_level", &f->plateau_level);
    rv_attr_double(v->file, "/derived", "plateau_noise", &f->plateau_noise);
    double hp = NAN;
    rv_attr_double(v->file, "/derived", "has_plateau", &hp);
    f->has_plateau = hp > 0;
    rv_attr_double(v->file, "/derived", "discharge_time", &f->discharge_time);
    double b;
    if (rv_attr_double(v->file, "/derived", "beverloo_rate", &b))
        f->beverloo_rate = b;
    return 1;
}

GrStatus rv_flow_compute(GrResultView *v, double window_override, RvFlow *f, GrError *err)
{
    memset(f, 0, sizeof *f);
    RvPacking p;
    rv_packing_load(v->file, &p);
    f->beverloo_rate = p.beverloo_rate;
    f->steady_rate = f->onset_height = f->discharge_time = NAN;
    f->onset_time = f->plateau_level = f->plateau_noise = f->window = NAN;
    f->discharge_begin_time = NAN;
    GrStatus st = GR_OK;
    double bstep = 0, estep = -1, btime = 0;
    int discharging = find_discharge(v->file, &bstep, &estep, &btime, err, &st);
    if (st != GR_OK)
        return st;
    if (discharging)
        f->discharge_begin_time = btime;
    if (isnan(window_override) && v->has_derived && flow_from_derived(v, f, err, &st))
        return GR_OK;
    if (st != GR_OK)
        return st;
    if (!discharging)
        return GR_OK; /* no discharge yet: an empty flow */
    double *t = NULL, *step = NULL, *d = NULL, *g = NULL;
    long nt = 0, ns = 0, nd = 0, ng = 0;
    st = rv_read_1d(v->file, "/observables/grains/time", &t, &nt, err);
    if (st == GR_OK)
        st = rv_read_1d(v->file, "/observables/grains/step", &step, &ns, err);
    if (st == GR_OK)
        st = rv_read_1d(v->file, "/observables/discharged/value", &d, &nd, err);
    if (st == GR_OK)
        st = rv_read_1d(v->file, "/observables/grains_in_silo/value", &g, &ng, err);
    long n = nt < ns ? nt : ns;
    n = n < nd ? n : nd;
    n = n < ng ? n : ng;
    /* The discharge's samples, counting grains discharged since it began. */
    long m = 0;
    for (long i = 0; st == GR_OK && i < n; i++) {
        if (step[i] < bstep || (estep >= 0 && step[i] > estep))
            continue;
        t[m] = t[i];
        g[m] = g[i];
        d[m] = d[i];
        m++;
    }
    for (long i = m - 1; i >= 0; i--)
        d[i] -= d[0];
    if (st == GR_OK && m > 0) {
        double window = window_override;
        if (isnan(window))
            rv_attr_double(v->file, "/parameters", "flow_window", &window);
        f->window = window;
        GrFlowSeries fs;
        st = gr_flow_series_make(t, d, g, m, p.grain_diameter, p.solid_fraction, p.silo_radius,
                                 window > 0 ? window : 0.0, &fs, err);
        if (st == GR_OK) {
            f->n = m;
            f->time = fs.t;
            f->rate = fs.q;
            f->height = fs.h;
            fs.t = fs.q = fs.h = NULL;
            f->steady_rate = fs.a.steady_rate;
            f->onset_height = fs.a.onset_height;
            f->onset_time = fs.a.onset_time;
            f->plateau_level = fs.a.plateau_level;
            f->plateau_noise = fs.a.plateau_noise;
            f->has_plateau = fs.a.has_plateau;
            f->discharge_time = f->time[m - 1] - btime;
        }
        gr_flow_series_free(&fs);
    }
    free(step);
    free(t);
    free(d);
    free(g);
    if (st != GR_OK)
        rv_flow_free(f);
    return st;
}

/* The initial plateau: whether there is one, its level and noise (grains/s),
 * and the rule that found it. */
static json_t *flow_plateau(const RvFlow *f)
{
    json_t *o = json_object();
    int ok = o != NULL;
    rv_set(o, "found", json_boolean(f->has_plateau), &ok);
    rv_set(o, "level", rv_num(f->plateau_level), &ok);
    rv_set(o, "noise", rv_num(f->plateau_noise), &ok);
    rv_set(o, "steady_rate_definition", json_string(gr_def_steady), &ok);
    rv_set(o, "onset_height_definition", json_string(gr_def_onset), &ok);
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

json_t *gr_view_flow(GrResultView *v, const GrViewQuery *q, GrError *err)
{
    RvFlow f;
    if (rv_flow_compute(v, q->window, &f, err) != GR_OK)
        return NULL;
    long *idx = malloc((size_t)(f.n > 0 ? f.n : 1) * sizeof *idx);
    double *qb = malloc((size_t)(f.n > 0 ? f.n : 1) * sizeof *qb);
    json_t *doc = NULL;
    if (idx && qb) {
        long m = rv_select(f.time, f.n, q, idx);
        for (long j = 0; j < m; j++) {
            f.time[j] = f.time[idx[j]];
            f.rate[j] = f.rate[idx[j]];
            f.height[j] = f.height[idx[j]];
            qb[j] = f.beverloo_rate > 0 ? f.rate[j] / f.beverloo_rate : NAN;
        }
        int ok = 1;
        doc = json_object();
        rv_set(doc, "time", rv_array(f.time, m), &ok);
        rv_set(doc, "rate", rv_array(f.rate, m), &ok);
        rv_set(doc, "height", rv_array(f.height, m), &ok);
        rv_set(doc, "rate_over_beverloo", rv_array(qb, m), &ok);
        rv_set(doc, "beverloo_rate", rv_num(f.beverloo_rate), &ok);
        rv_set(doc, "steady_rate", rv_num(f.steady_rate), &ok);
        rv_set(doc, "onset_height", rv_num(f.onset_height), &ok);
        rv_set(doc, "onset_time", rv_num(f.onset_time), &ok);
        rv_set(doc, "discharge_begin_time", rv_num(f.discharge_begin_time), &ok);
        rv_set(doc, "plateau", flow_plateau(&f), &ok);
        rv_set(doc, "window", rv_num(f.window), &ok);
        rv_set(doc, "source", json_string(f.from_derived ? "derived" : "live"), &ok);
        if (!ok) {
            json_decref(doc);
            doc = NULL;
        }
    }
    if (!doc)
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory building a flow view");
    free(idx);
    free(qb);
    rv_flow_free(&f);
    return doc;
}

json_t *gr_view_summary(GrResultView *v, GrError *err)
{
    RvPacking p;
    rv_packing_load(v->file, &p);
    RvFlow f;
    if (rv_flow_compute(v, NAN, &f, err) != GR_OK)
        return NULL;
    RvFields fl;
    if (rv_fields_load(v->file, &fl, err) != GR_OK) {
        rv_flow_free(&f);
        return NULL;
    }
    int ok = 1;
    json_t *doc = json_object(), *pk = json_object(), *geo = json_object(), *der = json_object(),
           *fields = json_object();
    rv_set(pk, "grains", rv_num(p.grains), &ok);
    rv_set(pk, "fill_height", rv_num(p.fill_height), &ok);
    rv_set(pk, "bulk_density", rv_num(p.bulk_density), &ok);
    rv_set(pk, "solid_fraction", rv_num(p.solid_fraction), &ok);
    rv_set(pk, "beverloo_rate", rv_num(p.beverloo_rate), &ok);
    rv_set(pk, "piston_mass", rv_num(p.piston_mass), &ok);
    rv_set(pk, "w_d", rv_num(p.w_d), &ok);
    rv_set(pk, "overweight", rv_num(p.overweight), &ok);
    rv_set(geo, "silo_radius", rv_num(p.silo_radius), &ok);
    rv_set(geo, "orifice_radius", rv_num(p.orifice_radius), &ok);
    rv_set(geo, "base_z", rv_num(p.base_z), &ok);
    rv_set(geo, "grain_diameter", rv_num(p.grain_diameter), &ok);
    double sob = f.steady_rate / f.beverloo_rate;
    if (f.from_derived)
        rv_attr_double(v->file, "/derived", "steady_over_beverloo", &sob);
    char status[64] = "running";
    if (v->has_derived && !rv_attr_string(v->file, "/derived", "status", status, sizeof status))
        snprintf(status, sizeof status, "finished");
    rv_set(der, "steady_rate", rv_num(f.steady_rate), &ok);
    rv_set(der, "steady_over_beverloo", rv_num(sob), &ok);
    rv_set(der, "onset_height", rv_num(f.onset_height), &ok);
    rv_set(der, "onset_time", rv_num(f.onset_time), &ok);
    rv_set(der, "plateau", flow_plateau(&f), &ok);
    rv_set(der, "discharge_time", rv_num(f.discharge_time), &ok);
    rv_set(der, "discharge_begin_time", rv_num(f.discharge_begin_time), &ok);
    rv_set(der, "status", json_string(status), &ok);
    rv_set(der, "source", json_string(f.from_derived ? "derived" : "live"), &ok);
    rv_set(fields, "snapshots", json_integer(fl.nsnap), &ok);
    rv_set(fields, "nr", json_integer(fl.nr), &ok);
    rv_set(fields, "nz", json_integer(fl.nz), &ok);
    rv_set(fields, "bin_size", fl.nsnap || fl.nr ? rv_num(fl.bin_size) : json_null(), &ok);
    rv_set(fields, "z0", fl.nsnap || fl.nr ? rv_num(fl.z0) : json_null(), &ok);
    rv_set(doc, "finished", json_boolean(gr_view_finished(v)), &ok);
    rv_set(doc, "outcome", rv_outcome(v->file, v->has_derived), &ok);
    rv_set(doc, "packing", pk, &ok);
    rv_set(doc, "geometry", geo, &ok);
    rv_set(doc, "derived", der, &ok);
    rv_set(doc, "fields", fields, &ok);
    rv_set(doc, "series_samples",
           json_integer(rv_length(v->file, "/observables/grains_in_silo/time")), &ok);
    rv_flow_free(&f);
    rv_fields_free(&fl);
    if (!ok) {
        json_decref(doc);
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory building a summary view");
        return NULL;
    }
    return doc;
}
