/* The inputs of a job as they were submitted (kept in the job's folder as
 * inputs.json), the name of its scene, and the file name its result is
 * downloaded under. */
#ifndef GRD_INPUTS_H
#define GRD_INPUTS_H

#include <jansson.h>
#include <stddef.h>

#include "store.h"

/* Writes the execute request's inputs to <data_dir>/jobs/<id>/inputs.json
 * (creating the folder; written whole, then renamed). 0 on success. */
int grd_inputs_save(const char *data_dir, const char *id, const json_t *inputs);

/* The inputs of job: those submitted when the file is there; a sweep child's
 * own scene (the stored general form) with its overweight; otherwise (a job
 * of an older daemon, or dismissed: its folder is gone) the stored scene with
 * its priority and overweights. New reference, NULL when out of memory. */
json_t *grd_inputs_of(const char *data_dir, const GrdJob *job);

/* The scene's top-level "name" into out ("" when it has none). */
void grd_scene_name(const char *scene_json, char *out, size_t len);

/* "<scene>_<W>_<id8>.h5" with only [A-Za-z0-9._-]: W is "W<W/W_D>" for a
 * loaded piston, "free" without one, left out when the piston has a mass. */
void grd_result_filename(const GrdJob *job, char *out, size_t len);

#endif
