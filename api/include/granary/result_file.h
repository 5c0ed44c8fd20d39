/* The HDF5 result file: an observer that writes what the engine measures.
 * Layout documented in api/RESULTS.md; particle data follows H5MD 1.1.
 *
 * The writer works on "<path>.part" and renames it to <path> only when
 * gr_result_finish() succeeds, so a failed or blown-up run never leaves a file
 * that looks like a result. */
#ifndef GRANARY_RESULT_FILE_H
#define GRANARY_RESULT_FILE_H

#include "granary/error.h"
#include "granary/scene.h"
#include "granary/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct GrResultWriter GrResultWriter;

/* Creates <path>.part. scene_json is stored verbatim in /parameters. */
GrResultWriter *gr_result_create(const char *path, const GrScene *scene, const char *scene_json,
                                 GrError *err);
/* Reopens a <path>.part left by an interrupted run and drops every record after
 * `step` (the step of the checkpoint the run resumes from). */
GrResultWriter *gr_result_resume(const char *path, long step, GrError *err);
/* The observer to pass to gr_sim_run (on_event, on_series, on_field, on_particles). */
GrObserver gr_result_observer(GrResultWriter *w);
/* Flushes what is written so far (readers see it). */
GrStatus gr_result_flush(GrResultWriter *w, GrError *err);
/* Derived series (Q(t), Q(h), steady Q, Q/Q_B, onset h'), close, rename to <path>. */
GrStatus gr_result_finish(GrResultWriter *w, GrError *err);
/* Close and delete the .part file (failed run). */
void gr_result_abort(GrResultWriter *w);
/* Flush and close, keeping the .part file for a later gr_result_resume()
 * (a run stopped at a checkpoint, e.g. at shutdown). */
GrStatus gr_result_close(GrResultWriter *w, GrError *err);

/* Summary scalars of a result file (/packing, /derived), NaN where absent, so
 * that readers without HDF5 headers (the CLI) can show a result. */
typedef struct GrResultSummary {
    int complete;        /* /derived exists with status "complete" */
    long grains;         /* in the silo as the discharge started, -1 if unknown */
    double fill_height;  /* m */
    double bulk_density; /* kg/m3 */
    double solid_fraction;
    double piston_mass;   /* kg */
    double beverloo_rate; /* grains/s */
    double steady_rate;   /* grains/s */
    double steady_over_beverloo;
    double onset_height;   /* m */
    double discharge_time; /* s */
    char engine_version[32];
} GrResultSummary;
GrStatus gr_result_summary(const char *path, GrResultSummary *out, GrError *err);

#ifdef __cplusplus
}
#endif
#endif
