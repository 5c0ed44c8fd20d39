/* The HDF5 result file: an observer that writes what the engine measures.
 * Layout documented in api/RESULTS.md; particle data follows H5MD 1.1.
 *
 * The writer works on "<path>.part" and renames it to <path> when the run ends:
 * gr_result_finish() for a run that completed, gr_result_finish_failed() for
 * one that failed or was interrupted, which keeps what was measured and records
 * the outcome in the root attributes (status, error, error_code, error_stage,
 * error_stage_index, error_step, error_time) with /derived@status "partial",
 * so nothing in it can pass for a complete result. Only a file that could not
 * be written (an I/O error on the result itself) is removed. */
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
/* How a run ended, as the result file's root attribute `status` names it. */
typedef enum GrRunOutcome { GR_RUN_COMPLETE, GR_RUN_FAILED, GR_RUN_INTERRUPTED } GrRunOutcome;
/* "complete", "failed", "interrupted". */
const char *gr_run_outcome_name(GrRunOutcome o);

/* Where and why a run stopped. */
typedef struct GrRunError {
    GrRunOutcome outcome;    /* GR_RUN_FAILED or GR_RUN_INTERRUPTED */
    GrStatus code;           /* stored by its name (gr_status_name) */
    const char *message;     /* the error's sentence */
    char stage[GR_NAME_LEN]; /* the stage it stopped in; "" before the first began */
    int stage_index;         /* -1 before the first stage began */
    long step;               /* steps completed when it stopped (an engine message names the
                                step that failed: the next one) */
    double time;             /* s, at `step` */
} GrRunError;
/* The outcome of a run that stopped with `code` and `err` (message kept by
 * pointer): GR_ERR_INTERRUPTED is an interruption, anything else a failure.
 * sim may be NULL (the run could not start): stage -1, step 0, time 0. */
GrRunError gr_run_error_of(const GrSim *sim, GrStatus code, const GrError *err);
/* Finishes the file of a failed or interrupted run: flushes what was measured,
 * derives /derived from the samples that exist (its status "partial"), records
 * the outcome in the root attributes, fsyncs and renames to <path>. Fails, and
 * removes the .part, only when the result file itself cannot be written (a
 * writer whose writes failed earlier included). w is freed either way. */
GrStatus gr_result_finish_failed(GrResultWriter *w, const GrRunError *e, GrError *err);
/* Close and delete the .part file (a run whose result file failed, or one
 * that is discarded on purpose, e.g. a dismissed job). */
void gr_result_abort(GrResultWriter *w);
/* Flush and close, keeping the .part file for a later gr_result_resume()
 * (a run stopped at a checkpoint, e.g. at shutdown). */
GrStatus gr_result_close(GrResultWriter *w, GrError *err);

/* Summary scalars of a result file (/packing, /derived), NaN where absent, so
 * that readers without HDF5 headers (the CLI) can show a result. */
typedef struct GrResultSummary {
    int complete;                  /* status "complete" and /derived complete */
    char status[16];               /* root @status: complete|failed|interrupted|running; files
                                      written before it existed: "complete" with a complete
                                      /derived, else "incomplete" */
    char error[768];               /* the error of a failed or interrupted run, else "" */
    char error_code[32];           /* its status name (UNSTABLE, INTERRUPTED, ...) */
    char error_stage[GR_NAME_LEN]; /* "" before the first stage */
    int error_stage_index;         /* -1 before the first stage or unknown */
    long error_step;               /* -1 unknown */
    double error_time;             /* s, NaN unknown */
    long grains;                   /* in the silo as the discharge started, -1 if unknown */
    double fill_height;            /* m */
    double bulk_density;           /* kg/m3 */
    double solid_fraction;
    double piston_mass;   /* kg */
    double w_d;           /* kg, W_D of the measured packing */
    double overweight;    /* W / W_D, 0 without a piston */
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
