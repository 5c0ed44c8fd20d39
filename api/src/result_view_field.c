/* Result views over the binned (r, z) fields: the blocks of grains remaining,
 * a field averaged over a block's snapshots (or a time window), and profile
 * slices of it along r (at a height z) or along z (at a radius r). One
 * snapshot is read at a time, so a view costs a few grid-sized buffers
 * whatever the run's length. */
#include "result_view_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granary/measure.h"

typedef struct FieldKind {
    const char *name;
    const char *unit;
    int count_weighted; /* per-grain quantity (else per bin volume) */
} FieldKind;

static const FieldKind kinds[] = {{"vz", "m/s", 1},
                                  {"vr", "m/s", 1},
                                  {"pressure", "Pa", 1},
                                  {"density", "1", 0},
                                  {"count", "1", 0}};

static const FieldKind *find_kind(const char *name)
{
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++)
        if (strcmp(name, kinds[i].name) == 0)
            return &kinds[i];
    return NULL;
}

/* Grains at the start of the discharge: /packing, else the fullest snapshot. */
static double grains_at_start(hid_t file, const RvFields *f)
{
    RvPacking p;
    rv_packing_load(file, &p);
    if (isfinite(p.grains) && p.grains > 0)
        return p.grains;
    double n0 = 0;
    for (long s = 0; s < f->nsnap; s++)
        n0 = f->grains[s] > n0 ? f->grains[s] : n0;
    return n0;
}

/* Block index of a snapshot: grains in (N0 - (k+1) S, N0 - k S]; -1 above N0. */
static long block_of(double grains, double n0, long size)
{
    if (grains > n0)
        return -1;
    return (long)floor((n0 - grains) / (double)size);
}

static long block_count(const RvFields *f, double n0, long size)
{
    long nb = 0;
    for (long s = 0; s < f->nsnap; s++) {
        long k = block_of(f->grains[s], n0, size);
        nb = k + 1 > nb ? k + 1 : nb;
    }
    return nb;
}

json_t *gr_view_blocks(GrResultView *v, const GrViewQuery *q, GrError *err)
{
    if (q->size < 1) {
        gr_error_set(err, GR_ERR_INVALID, "/query/size", "size must be a positive grain count");
        return NULL;
    }
    RvFields f;
    if (rv_fields_load(v->file, &f, err) != GR_OK)
        return NULL;
    RvPacking p;
    rv_packing_load(v->file, &p);
    double n0 = grains_at_start(v->file, &f);
    long nb = block_count(&f, n0, q->size);
    double vgrain = M_PI * pow(p.grain_diameter, 3) / 6.0;
    int ok = 1;
    json_t *doc = json_object(), *blocks = json_array();
    for (long k = 0; k < nb; k++) {
        long ns = 0;
        double tmin = INFINITY, tmax = -INFINITY, gsum = 0;
        for (long s = 0; s < f.nsnap; s++) {
            if (block_of(f.grains[s], n0, q->size) != k)
                continue;
            ns++;
            tmin = f.time[s] < tmin ? f.time[s] : tmin;
            tmax = f.time[s] > tmax ? f.time[s] : tmax;
            gsum += f.grains[s];
        }
        double hi = n0 - (double)k * (double)q->size;
        double lo = n0 - (double)(k + 1) * (double)q->size + 1;
        double mean = ns ? gsum / (double)ns : NAN;
        json_t *b = json_object();
        rv_set(b, "index", json_integer(k), &ok);
        rv_set(b, "grains_min", json_integer(lo > 0 ? (json_int_t)lo : 0), &ok);
        rv_set(b, "grains_max", json_integer((json_int_t)hi), &ok);
        rv_set(b, "snapshots", json_integer(ns), &ok);
        rv_set(b, "time_min", rv_num(tmin), &ok);
        rv_set(b, "time_max", rv_num(tmax), &ok);
        rv_set(b, "grains_mean", rv_num(mean), &ok);
        rv_set(b, "height", rv_num(gr_column_height(mean, vgrain, p.solid_fraction, p.silo_radius)),
               &ok);
        if (json_array_append_new(blocks, b) != 0)
            ok = 0;
    }
    rv_set(doc, "size", json_integer(q->size), &ok);
    rv_set(doc, "grains_at_start", rv_num(n0), &ok);
    rv_set(doc, "snapshots", json_integer(f.nsnap), &ok);
    rv_set(doc, "blocks", blocks, &ok);
    rv_fields_free(&f);
    if (!ok) {
        json_decref(doc);
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory building a blocks view");
        return NULL;
    }
    return doc;
}

/* A field averaged over the selected snapshots. */
typedef struct RvAverage {
    RvFields f;
    long nsel;
    double tmin, tmax;
    double *values, *count; /* [nz][nr] */
} RvAverage;

static void average_free(RvAverage *a)
{
    rv_fields_free(&a->f);
    free(a->values);
    free(a->count);
    memset(a, 0, sizeof *a);
}

/* Selects the snapshots (block or t0..t1) and averages field `kind` over them. */
static GrStatus average(GrResultView *v, const GrViewQuery *q, const FieldKind *kind, RvAverage *a,
                        GrError *err)
{
    memset(a, 0, sizeof *a);
    int by_block = q->block >= 0;
    int by_time = isfinite(q->t0) || isfinite(q->t1);
    if (by_block && by_time)
        return gr_error_set(err, GR_ERR_INVALID, "/query/block",
                            "give either block or t0/t1, not both");
    if (!by_block && !by_time)
        return gr_error_set(err, GR_ERR_INVALID, "/query/block",
                            "block (with size) or a time window t0/t1 is required");
    if (q->size < 1)
        return gr_error_set(err, GR_ERR_INVALID, "/query/size",
                            "size must be a positive grain count");
    if (isfinite(q->t0) && isfinite(q->t1) && q->t1 < q->t0)
        return gr_error_set(err, GR_ERR_INVALID, "/query/t1", "t1 = %g s lies before t0 = %g s",
                            q->t1, q->t0);
    GrStatus st = rv_fields_load(v->file, &a->f, err);
    if (st != GR_OK)
        return st;
    RvFields *f = &a->f;
    double n0 = grains_at_start(v->file, f);
    if (by_block) {
        long nb = block_count(f, n0, q->size);
        if (q->block >= nb) {
            if (nb == 0)
                st = gr_error_set(err, GR_ERR_INVALID, "/query/block",
                                  "block %ld out of range: no field snapshot is written yet",
                                  q->block);
            else
                st =
                    gr_error_set(err, GR_ERR_INVALID, "/query/block",
                                 "block %ld out of range: %ld blocks of %ld grains (0..%ld) so far",
                                 q->block, nb, q->size, nb - 1);
            average_free(a);
            return st;
        }
    }
    size_t nbin = (size_t)f->nz * (size_t)f->nr;
    a->values = calloc(nbin, sizeof *a->values);
    a->count = calloc(nbin, sizeof *a->count);
    double *wsum = calloc(nbin, sizeof *wsum);
    float *cbuf = malloc(nbin * sizeof *cbuf), *vbuf = malloc(nbin * sizeof *vbuf);
    if (!a->values || !a->count || !wsum || !cbuf || !vbuf)
        st = gr_error_set(err, GR_ERR_NOMEM, "", "out of memory averaging a field");
    a->tmin = INFINITY;
    a->tmax = -INFINITY;
    for (long s = 0; st == GR_OK && s < f->nsnap; s++) {
        if (by_block && block_of(f->grains[s], n0, q->size) != q->block)
            continue;
        if (isfinite(q->t0) && f->time[s] < q->t0)
            continue;
        if (isfinite(q->t1) && f->time[s] > q->t1)
            continue;
        st = rv_read_snapshot(v->file, "count", s, f, cbuf, err);
        if (st == GR_OK && strcmp(kind->name, "count") != 0)
            st = rv_read_snapshot(v->file, kind->name, s, f, vbuf, err);
        if (st != GR_OK)
            break;
        const float *val = strcmp(kind->name, "count") == 0 ? cbuf : vbuf;
        for (size_t b = 0; b < nbin; b++) {
            double c = cbuf[b];
            a->count[b] += c;
            if (kind->count_weighted) {
                a->values[b] += c * (double)val[b];
                wsum[b] += c;
            } else {
                a->values[b] += (double)val[b];
            }
        }
        a->nsel++;
        a->tmin = f->time[s] < a->tmin ? f->time[s] : a->tmin;
        a->tmax = f->time[s] > a->tmax ? f->time[s] : a->tmax;
    }
    if (st == GR_OK) {
        for (size_t b = 0; b < nbin; b++) {
            if (kind->count_weighted)
                a->values[b] = wsum[b] > 0 ? a->values[b] / wsum[b] : 0.0;
            else
                a->values[b] = a->nsel ? a->values[b] / (double)a->nsel : 0.0;
            a->count[b] = a->nsel ? a->count[b] / (double)a->nsel : 0.0;
        }
    }
    free(wsum);
    free(cbuf);
    free(vbuf);
    if (st != GR_OK)
        average_free(a);
    return st;
}

static const FieldKind *kind_of(const GrViewQuery *q, GrError *err)
{
    if (!q->name[0]) {
        gr_error_set(err, GR_ERR_INVALID, "/query/name",
                     "name is required (vz, vr, density, pressure or count)");
        return NULL;
    }
    const FieldKind *k = find_kind(q->name);
    if (!k)
        gr_error_set(err, GR_ERR_INVALID, "/query/name",
                     "unknown field \"%.64s\" (known: vz, vr, density, pressure, count)", q->name);
    return k;
}

static json_t *centres(double origin, double bin, long n)
{
    json_t *a = json_array();
    for (long i = 0; a && i < n; i++)
        if (json_array_append_new(a, json_real(origin + ((double)i + 0.5) * bin)) != 0) {
            json_decref(a);
            return NULL;
        }
    return a;
}

/* Common members of field and profile documents. */
static void selection_members(json_t *doc, const GrViewQuery *q, const RvAverage *a, int *ok)
{
    rv_set(doc, "snapshots", json_integer(a->nsel), ok);
    rv_set(doc, "block", q->block >= 0 ? json_integer(q->block) : json_null(), ok);
    rv_set(doc, "size", json_integer(q->size), ok);
    rv_set(doc, "time_min", rv_num(a->tmin), ok);
    rv_set(doc, "time_max", rv_num(a->tmax), ok);
}

json_t *gr_view_field(GrResultView *v, const GrViewQuery *q, GrError *err)
{
    const FieldKind *kind = kind_of(q, err);
    RvAverage a;
    if (!kind || average(v, q, kind, &a, err) != GR_OK)
        return NULL;
    const RvFields *f = &a.f;
    int ok = 1;
    json_t *doc = json_object(), *vals = json_array(), *cnts = json_array();
    for (int iz = 0; iz < f->nz; iz++) {
        if (json_array_append_new(vals, rv_array(a.values + (size_t)iz * f->nr, f->nr)) != 0 ||
            json_array_append_new(cnts, rv_array(a.count + (size_t)iz * f->nr, f->nr)) != 0)
            ok = 0;
    }
    rv_set(doc, "name", json_string(kind->name), &ok);
    rv_set(doc, "unit", json_string(kind->unit), &ok);
    rv_set(doc, "nr", json_integer(f->nr), &ok);
    rv_set(doc, "nz", json_integer(f->nz), &ok);
    rv_set(doc, "bin_size", json_real(f->bin_size), &ok);
    rv_set(doc, "z0", json_real(f->z0), &ok);
    rv_set(doc, "r", centres(0.0, f->bin_size, f->nr), &ok);
    rv_set(doc, "z", centres(f->z0, f->bin_size, f->nz), &ok);
    rv_set(doc, "values", vals, &ok);
    rv_set(doc, "count", cnts, &ok);
    selection_members(doc, q, &a, &ok);
    average_free(&a);
    if (!ok) {
        json_decref(doc);
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory building a field view");
        return NULL;
    }
    return doc;
}

json_t *gr_view_profile(GrResultView *v, const GrViewQuery *q, GrError *err)
{
    const FieldKind *kind = kind_of(q, err);
    if (!kind)
        return NULL;
    int along_r = isfinite(q->z), along_z = isfinite(q->r);
    if (along_r == along_z) {
        gr_error_set(err, GR_ERR_INVALID, along_r ? "/query/r" : "/query/z",
                     "give exactly one of z (a profile along r) or r (a profile along z)");
        return NULL;
    }
    RvAverage a;
    if (average(v, q, kind, &a, err) != GR_OK)
        return NULL;
    const RvFields *f = &a.f;
    double bin = f->bin_size;
    long at, n;
    if (along_r) {
        at = (long)floor((q->z - f->z0) / bin);
        n = f->nr;
        if (at < 0 || at >= f->nz) {
            gr_error_set(err, GR_ERR_INVALID, "/query/z",
                         "z = %g m lies outside the grid [%g, %g) m", q->z, f->z0,
                         f->z0 + f->nz * bin);
            average_free(&a);
            return NULL;
        }
    } else {
        at = (long)floor(q->r / bin);
        n = f->nz;
        if (q->r < 0 || at >= f->nr) {
            gr_error_set(err, GR_ERR_INVALID, "/query/r",
                         "r = %g m lies outside the grid [0, %g) m", q->r, f->nr * bin);
            average_free(&a);
            return NULL;
        }
    }
    double scale = NAN;
    if (q->scaled) {
        /* v*_z = v_z / v_z(0,0): the axis bin of the lowest row, over the same snapshots. */
        RvAverage az;
        if (average(v, q, find_kind("vz"), &az, err) != GR_OK) {
            average_free(&a);
            return NULL;
        }
        scale = az.values[0];
        int empty = az.count[0] <= 0;
        average_free(&az);
        if (empty || scale == 0.0) {
            gr_error_set(err, GR_ERR_INVALID, "/query/scaled",
                         "cannot scale: v_z(0,0) is zero in the selected snapshots");
            average_free(&a);
            return NULL;
        }
    }
    double *vals = malloc((size_t)n * sizeof *vals), *cnts = malloc((size_t)n * sizeof *cnts);
    int ok = vals && cnts;
    for (long i = 0; ok && i < n; i++) {
        size_t b = along_r ? (size_t)at * f->nr + (size_t)i : (size_t)i * f->nr + (size_t)at;
        vals[i] = q->scaled ? a.values[b] / scale : a.values[b];
        cnts[i] = a.count[b];
    }
    json_t *doc = json_object();
    if (ok) {
        rv_set(doc, "name", json_string(kind->name), &ok);
        rv_set(doc, "unit", json_string(q->scaled ? "1" : kind->unit), &ok);
        rv_set(doc, "axis", json_string(along_r ? "r" : "z"), &ok);
        if (along_r) {
            rv_set(doc, "z", json_real(f->z0 + ((double)at + 0.5) * bin), &ok);
            rv_set(doc, "r", centres(0.0, bin, n), &ok);
        } else {
            rv_set(doc, "r", json_real(((double)at + 0.5) * bin), &ok);
            rv_set(doc, "z", centres(f->z0, bin, n), &ok);
        }
        rv_set(doc, "values", rv_array(vals, n), &ok);
        rv_set(doc, "count", rv_array(cnts, n), &ok);
        rv_set(doc, "scaled", json_boolean(q->scaled), &ok);
        rv_set(doc, "scale", q->scaled ? json_real(scale) : json_null(), &ok);
        selection_members(doc, q, &a, &ok);
    }
    free(vals);
    free(cnts);
    average_free(&a);
    if (!ok) {
        json_decref(doc);
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory building a profile view");
        return NULL;
    }
    return doc;
}
