/* Sweeps over the piston overweight W/W_D: the parent's scene (overweight 0)
 * and the children's scenes built from one submitted scene. */
#ifndef GRD_SWEEP_H
#define GRD_SWEEP_H

#include <jansson.h>

#include "granary/error.h"
#include "granary/sim.h"
#include "store.h"

/* The scene a sweep parent runs up to the piston stage: the silo shorthand with
 * the largest overweight (so its walls hold the piston every loaded child needs;
 * the piston is inactive until add_piston, so the packing is the unloaded one),
 * or the general form unchanged. malloc'd compact JSON, NULL with err set. */
char *grd_sweep_parent_scene(const json_t *scene, const json_t *overweights, GrError *err);

/* The scene of one child (general form, expanded) from the parent's scene:
 * the piston's overweight set to w (W/W_D; the engine turns it into a mass
 * with W_D of the packing as it lays the piston); with w = 0 the scene without
 * the piston wall, its add_piston stage and the settle after it: the free
 * discharge. malloc'd, NULL with err set. */
char *grd_sweep_child_scene(const json_t *scene, double w, GrError *err);

/* The child jobs of a finished parent (ids fresh, accepted). 0 on success. */
int grd_sweep_children(const GrdJob *parent, GrdJob **kids, int *n, GrError *err);

#endif
