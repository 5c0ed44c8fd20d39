/* Saved states in HDF5: settled packings (reused across a sweep) and checkpoints
 * (a daemon job resumes from its last one). Written atomically: a temporary file,
 * fsync, rename. */
#ifndef GRANARY_STATE_FILE_H
#define GRANARY_STATE_FILE_H

#include "granary/error.h"
#include "granary/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

/* scene_json (may be NULL) is stored alongside for provenance. */
GrStatus gr_state_write(const char *path, const GrState *state, const char *scene_json,
                        GrError *err);
/* Fills *state (free with gr_state_free). */
GrStatus gr_state_read(const char *path, GrState *state, GrError *err);

#ifdef __cplusplus
}
#endif
#endif
