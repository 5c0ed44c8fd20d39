/* Private to the result views: the open file, HDF5 read helpers that treat a
 * missing object as empty, and jansson helpers that map non-finite numbers to
 * null (JSON has no NaN). */
#ifndef GRANARY_RESULT_VIEW_INTERNAL_H
#define GRANARY_RESULT_VIEW_INTERNAL_H

#include <hdf5.h>
#include <jansson.h>

#include "granary/error.h"
#include "granary/result_view.h"

struct GrResultView {
    hid_t file;
    int part;        /* 1: the in-progress "<x>.part" was opened */
    int has_derived; /* /derived exists */
    char path[1024];
};

/* 1 when every component of the absolute path exists, else 0. */
int rv_exists(hid_t file, const char *path);

/* A 1-D dataset as doubles (any numeric type). Absent: *out = NULL, *n = 0, GR_OK. */
GrStatus rv_read_1d(hid_t file, const char *path, double **out, long *n, GrError *err);
/* Elements idx[0..m) (increasing) of a 1-D dataset as doubles into out[m]: a
 * point selection when they are few, one whole read otherwise. */
GrStatus rv_read_selected(hid_t file, const char *path, const long *idx, long m, double *out,
                          GrError *err);
/* Length of a dataset's first dimension, 0 when absent. */
long rv_length(hid_t file, const char *path);

/* A 1-D dataset of fixed-length strings, as n NUL-terminated strings of
 * *width bytes each (*width includes the NUL). Absent: NULL, n = 0, GR_OK. */
GrStatus rv_read_strings(hid_t file, const char *path, char **out, long *n, size_t *width,
                         GrError *err);

/* Numeric attribute of an object: 1 when read, 0 when absent or unreadable. */
int rv_attr_double(hid_t file, const char *obj, const char *name, double *out);
/* String attribute (fixed or variable length): 1 when read, 0 otherwise. */
int rv_attr_string(hid_t file, const char *obj, const char *name, char *buf, size_t len);

/* How the run ended, from the root attributes (api/RESULTS.md): {status
 * ("running"|"complete"|"failed"|"interrupted"; a file older than the root
 * @status: "complete" with /derived, else "running"), partial (true unless
 * complete), error, code, stage, stage_index, step, time (null unless failed or
 * interrupted)}. */
json_t *rv_outcome(hid_t file, int has_derived);

/* The binned (r, z) fields' grid and per-snapshot index. */
typedef struct RvFields {
    long nsnap; /* snapshots fully present in every dataset read */
    int nr, nz;
    double bin_size, z0;
    double *step, *time, *grains; /* nsnap each */
} RvFields;
/* Loads the grid; nsnap = 0 (and GR_OK) when /fields does not exist yet. */
GrStatus rv_fields_load(hid_t file, RvFields *f, GrError *err);
void rv_fields_free(RvFields *f);
/* Snapshot s of /fields/<name> ([nz][nr] floats) into out. */
GrStatus rv_read_snapshot(hid_t file, const char *name, long s, const RvFields *f, float *out,
                          GrError *err);

/* The packing and geometry attributes of /packing (NaN when absent). */
typedef struct RvPacking {
    double grains, fill_height, bulk_density, solid_fraction, beverloo_rate, piston_mass, w_d,
        overweight;
    double silo_radius, orifice_radius, base_z, grain_diameter;
} RvPacking;
void rv_packing_load(hid_t file, RvPacking *p);

/* The discharge's flow, from /derived when finished or measured live. */
typedef struct RvFlow {
    long n;
    double *time, *rate, *height; /* n each */
    double beverloo_rate, steady_rate, onset_height, discharge_time;
    double onset_time, plateau_level, plateau_noise;
    double window;               /* s, of the rate */
    double discharge_begin_time; /* /stages/begin_time of the discharge (plug removal); NaN: none */
    int has_plateau;
    int from_derived;
} RvFlow;
/* window: the rate's window (s), NaN for the scene's (then a finished file's
 * /derived is read as it is). */
GrStatus rv_flow_compute(GrResultView *v, double window, RvFlow *flow, GrError *err);
void rv_flow_free(RvFlow *flow);

/* A double as JSON: a real, or null when not finite. */
json_t *rv_num(double x);
/* n doubles as a JSON array (non-finite as null). */
json_t *rv_array(const double *x, long n);
/* Sets obj[key] = val (stealing val); clears *ok when val is NULL or the set fails. */
void rv_set(json_t *obj, const char *key, json_t *val, int *ok);
/* The indices kept by the t0/t1 window and the max_points stride. */
long rv_select(const double *time, long n, const GrViewQuery *q, long *idx);

#endif
