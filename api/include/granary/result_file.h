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

#ifdef __cplusplus
}
#endif
#endif
