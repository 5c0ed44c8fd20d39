/* The JSON scene format: parse, validate, expand the `silo` shorthand, and
 * write back. Documented in api/SCENE.md, schema in api/scene.schema.json.
 *
 * Every rejection names the JSON pointer of the field at fault (err->path, e.g.
 * "/walls/2/radius") and the reason (err->message); nothing is half-filled:
 * on error *out is left zeroed. The CLI and the daemon share this validator. */
#ifndef GRANARY_SCENE_JSON_H
#define GRANARY_SCENE_JSON_H

#include <stddef.h>

#include "granary/error.h"
#include "granary/scene.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Limits that keep a hostile document from costing much. */
#define GR_SCENE_MAX_BYTES (64u << 20) /* 64 MiB of JSON */
#define GR_SCENE_MAX_DEPTH 32

/* Parse and validate a scene document (general form or `silo` shorthand).
 * On success *out owns its arrays (free with gr_scene_free). Includes
 * gr_scene_check(): geometry and the time-step limit. */
GrStatus gr_scene_parse(const char *text, size_t len, GrScene *out, GrError *err);
/* The same for a local run: `grains.list.file` may name an H5MD particle file
 * (relative paths from base_dir; NULL or "": the working directory).
 * gr_scene_parse refuses such references: a daemon must not read its own
 * files on a client's word. */
GrStatus gr_scene_parse_local(const char *text, size_t len, const char *base_dir, GrScene *out,
                              GrError *err);
/* Reading a file, as a local run (relative grain files from the file's own
 * directory); err->path is the JSON pointer, the file name goes in the message. */
GrStatus gr_scene_load(const char *filename, GrScene *out, GrError *err);
/* The directory part of a file name ("" for none); -1 when it does not fit. */
int gr_scene_dir_of(const char *filename, char *dir, size_t cap);

/* The general-form JSON of a document: the shorthand expanded, defaults filled in.
 * Returns a malloc'd NUL-terminated string (free()) or NULL with err set. This is
 * what results store as the scene that ran. */
char *gr_scene_expand_json(const char *text, size_t len, GrError *err);

/* Canonical JSON of a validated scene (general form, every field). malloc'd. */
char *gr_scene_to_json(const GrScene *scene);

#ifdef __cplusplus
}
#endif
#endif
