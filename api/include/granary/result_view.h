/* Read-only views of a result file for the REST API and the CLI: summary,
 * series, flow, blocks, averaged (r, z) fields and profile slices, as jansson
 * documents (and CSV text), computed from what the writer has flushed so far.
 *
 * A view opens "<x>.h5" or, while the run goes on, "<x>.h5.part", with HDF5
 * file locking off (the writer holds the file open), and treats every group or
 * dataset that does not exist yet as empty rather than as an error. Each call
 * reads only the slices it needs, so a large run never costs a whole-file read.
 *
 * Blocks (the paper's convention, Madrid & Pugnaloni): field snapshots are
 * grouped by the number of grains remaining in the silo. With N0 the grains in
 * the silo when the discharge starts (/packing grains) and S the block size,
 * block k holds the snapshots with grains_in_silo in (N0 - (k+1) S, N0 - k S].
 *
 * Averages over a block: v_z, v_r and pressure are per-grain quantities,
 * averaged over the block's snapshots weighting each bin by its grain count
 * (bins with no grain in any snapshot hold 0 and count 0); density (solid
 * fraction) and count are per-bin-volume quantities, averaged over the
 * snapshots with equal weights. The "count" member is the mean number of grain
 * centres in the bin per snapshot. */
#ifndef GRANARY_RESULT_VIEW_H
#define GRANARY_RESULT_VIEW_H

#include <jansson.h>

#include "granary/error.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct GrResultView GrResultView;

/* The sub-resources of /jobs/{id}/results. */
typedef enum GrViewResource {
    GR_VIEW_SUMMARY,
    GR_VIEW_SERIES,
    GR_VIEW_FLOW,
    GR_VIEW_BLOCKS,
    GR_VIEW_FIELD,
    GR_VIEW_PROFILE,
    GR_VIEW_COUNT
} GrViewResource;

/* Name as in the URL ("summary", "series", ...); NULL when out of range. */
const char *gr_view_resource_name(GrViewResource r);
/* Resource from its URL name; returns -1 when unknown. */
int gr_view_resource_from_name(const char *name);

enum { GR_VIEW_DEFAULT_BLOCK_SIZE = 10000 };

/* Query parameters. Unset numbers are NaN (z, r, t0, t1) or -1 (block). */
typedef struct GrViewQuery {
    char name[256];  /* field/profile: vz|vr|density|pressure|count;
                        series: comma-separated observable names ("" = default set) */
    long block;      /* block index, -1 = not given */
    long size;       /* block size in grains (default GR_VIEW_DEFAULT_BLOCK_SIZE) */
    double z;        /* m: profile along r at this height */
    double r;        /* m: profile along z at this radius */
    double t0, t1;   /* s: snapshot (field, profile) or sample (series, flow) time window */
    int scaled;      /* profile: divide by v_z(0,0) of the same snapshots */
    long max_points; /* series/flow: keep at most this many samples (evenly strided), 0 = all */
    double window;   /* s, flow: the rate's window instead of the scene's outputs.flow_window
                        (the flow is then measured again from the series); NaN = the scene's */
} GrViewQuery;

/* All parameters unset, size at its default. */
GrViewQuery gr_view_query_default(void);

/* Sets one query parameter from its URL text (key "name", "names", "block",
 * "size", "z", "r", "t0", "t1", "scaled", "max_points", "window", "format"
 * (ignored)).
 * Errors name the path "/query/<key>" and the reason; an unknown key is an error. */
GrStatus gr_view_query_set(GrViewQuery *q, const char *key, const char *value, GrError *err);

/* Opens path read-only; when path does not exist, opens "<path>.part" instead.
 * GR_ERR_IO when neither can be opened. */
GrResultView *gr_view_open(const char *path, GrError *err);
void gr_view_close(GrResultView *v);
/* 1 when the file opened is a finished file (not a .part and has /derived):
 * complete, or finished as failed or interrupted (the summary's outcome). */
int gr_view_finished(const GrResultView *v);

/* Each returns a new reference (json_decref it) or NULL with err set:
 * GR_ERR_INVALID for a bad parameter (path "/query/<key>"), GR_ERR_IO for a
 * file that cannot be read, GR_ERR_NOMEM. Non-finite numbers are null.
 *
 * summary: {finished, outcome{status ("running"|"complete"|"failed"|
 *   "interrupted"), partial, error, code, stage, stage_index, step, time (the
 *   error's, null unless failed or interrupted)}, packing{grains, fill_height, bulk_density,
 * solid_fraction, beverloo_rate, piston_mass}, geometry{silo_radius, orifice_radius, base_z,
 *   grain_diameter}, derived{steady_rate, steady_over_beverloo, onset_height,
 *   discharge_time, status ("running" until /derived exists), source ("derived"|
 *   "live")}, fields{snapshots, nr, nz, bin_size, z0}, series_samples}
 * series (q->name = names): {time[], step[], <name>[]...}, t0/t1 and max_points apply.
 * flow: {time[], rate[] (1/s), height[] (m), rate_over_beverloo[], beverloo_rate,
 *   steady_rate, onset_height, source}; the discharge stage's samples only.
 * blocks (q->size): {size, grains_at_start, snapshots, blocks[{index, grains_min,
 *   grains_max, snapshots, time_min, time_max, grains_mean, height}]}; grains_min..
 *   grains_max is the block's range, height the column height of grains_mean.
 * field (q->name, q->block or q->t0/t1): {name, unit, nr, nz, bin_size, z0, r[],
 *   z[] (bin centres, m), values[nz][nr], count[nz][nr], snapshots, block, size,
 *   time_min, time_max}.
 * profile (as field, plus q->z or q->r, q->scaled): {name, unit, axis ("r"|"z"),
 *   z (the row's centre) and r[] along r, or r (the column's centre) and z[] along
 *   z, values[], count[], scaled, scale (v_z(0,0) or null), snapshots, block, ...}. */
json_t *gr_view_summary(GrResultView *v, GrError *err);
json_t *gr_view_series(GrResultView *v, const GrViewQuery *q, GrError *err);
json_t *gr_view_flow(GrResultView *v, const GrViewQuery *q, GrError *err);
json_t *gr_view_blocks(GrResultView *v, const GrViewQuery *q, GrError *err);
json_t *gr_view_field(GrResultView *v, const GrViewQuery *q, GrError *err);
json_t *gr_view_profile(GrResultView *v, const GrViewQuery *q, GrError *err);
/* Dispatches on the resource. */
json_t *gr_view_get(GrResultView *v, GrViewResource r, const GrViewQuery *q, GrError *err);

/* CSV text (header line, then one row per sample; RFC 4180, "\n" line ends)
 * of a document returned by gr_view_series, gr_view_flow, gr_view_profile or
 * gr_view_field (long form: z,r,value,count). malloc'd; NULL with err set
 * (GR_ERR_INVALID for a resource without a CSV form: summary, blocks). */
char *gr_view_csv(GrViewResource r, const json_t *doc, GrError *err);

#ifdef __cplusplus
}
#endif
#endif
