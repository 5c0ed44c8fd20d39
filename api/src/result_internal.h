/* The result writer's private state, shared by its parts: result_writer.c
 * (lifecycle, stages, packing), result_series.c (/observables), result_frames.c
 * (/fields and /particles) and result_derived.c (/derived at finish). */
#ifndef GRANARY_RESULT_INTERNAL_H
#define GRANARY_RESULT_INTERNAL_H

#include <hdf5.h>

#include "granary/result_file.h"

/* Records gathered before one block write: HDF5 calls per record would cost
 * more than the simulation steps between two records. */
enum { GR_RESULT_BLOCK = 256, GR_RESULT_MAX_OBS = 16 };

struct GrResultWriter {
    char path[4096];
    char part[4104];
    hid_t file;
    GrSeriesRecord block[GR_RESULT_BLOCK];
    int nblock;
    /* /observables datasets kept open while appending (step, time, then the
     * values in gr_observables order), so that a partly filled compressed chunk
     * stays in the chunk cache instead of being recompressed on every block */
    hid_t obs_ds[2 + GR_RESULT_MAX_OBS];
    int obs_open;
    /* particle frames: rows per frame (fixed for the file) and scatter buffers */
    long particle_rows;
    int64_t *p_id;
    double *p_pos, *p_vel, *p_ang, *p_rad;
    /* Last step written per kind: a resumed engine may repeat the records of
     * the checkpoint's own step, which are already in the file. */
    long last_series_step, last_field_step, last_particle_step;
    int failed; /* a write failed: later callbacks refuse, finish fails */
};

/* Observable names with their unit, in GrSeriesRecord order. */
typedef enum { GR_OBS_I64, GR_OBS_F64, GR_OBS_I32 } GrObsType;
typedef struct GrObservableDef {
    const char *name;
    GrObsType type;
    const char *unit;
} GrObservableDef;
extern const GrObservableDef gr_observables[];
extern const int gr_nobservables;

GrStatus gr_result_series_create(GrResultWriter *w, GrError *err);
GrStatus gr_result_series_add(GrResultWriter *w, const GrSeriesRecord *rec, GrError *err);
GrStatus gr_result_series_flush(GrResultWriter *w, GrError *err);
/* Closes the kept-open datasets (before truncating, deriving or closing). */
void gr_result_series_close(GrResultWriter *w);
GrStatus gr_result_series_truncate(GrResultWriter *w, long step, GrError *err);

GrStatus gr_result_fields_add(GrResultWriter *w, const GrFieldSnapshot *s, GrError *err);
GrStatus gr_result_particles_add(GrResultWriter *w, const GrParticleSnapshot *s, GrError *err);
/* Drops field and particle frames with step > `step`. */
GrStatus gr_result_frames_truncate(GrResultWriter *w, long step, GrError *err);

GrStatus gr_result_derived_write(GrResultWriter *w, GrError *err);

/* The XDMF sidecar of a finished (closed) result file: "<name>.xdmf" beside
 * "<name>.h5" (".xdmf" appended to another name), describing its particle
 * frames and field snapshots by the result's relative name
 * (result_xdmf.c). */
void gr_result_xdmf_path(const char *h5path, char *out, size_t len);
GrStatus gr_result_xdmf_write(const char *h5path, GrError *err);

/* Last value of an int64 step dataset, -1 when it is empty or absent. */
long gr_result_last_step(hid_t file, const char *step_path);

/* Rows of a dataset group whose `step` dataset holds steps <= step (steps are
 * written in increasing order). */
GrStatus gr_result_rows_upto(hid_t file, const char *step_path, long step, hsize_t *rows,
                             GrError *err);

#endif
