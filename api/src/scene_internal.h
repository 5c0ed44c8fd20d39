/* Private helpers shared by the scene format's source files: the JSON pointer
 * being walked, typed member readers that fail with that pointer, and the
 * entry points between parsing, shorthand expansion and writing. */
#ifndef GRANARY_SCENE_INTERNAL_H
#define GRANARY_SCENE_INTERNAL_H

#include <jansson.h>
#include <stddef.h>

#include "granary/error.h"
#include "granary/scene.h"

/* Where the walk is: the JSON pointer (RFC 6901) of the current value, and
 * the error to fill when something there is wrong. */
typedef struct SjCtx {
    char path[256];
    size_t len;
    GrError *err;
    /* grains.list.file: allowed for local runs only, relative to base_dir
     * (NULL: the working directory) */
    int allow_files;
    const char *base_dir;
} SjCtx;

void sj_init(SjCtx *c, GrError *err);
/* Push one reference token (escaped ~0 ~1) or an array index; both return
 * the previous length, which sj_pop restores. */
size_t sj_push_key(SjCtx *c, const char *key);
size_t sj_push_index(SjCtx *c, size_t index);
void sj_pop(SjCtx *c, size_t mark);

/* Fail at the current path / at member key of the current object. Return -1. */
int sj_fail(SjCtx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int sj_fail_at(SjCtx *c, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* obj must be an object whose keys are all in allowed (NULL-terminated). */
int sj_object(SjCtx *c, const json_t *obj, const char *const *allowed);
/* The member, or NULL when absent (an error when required; *failed set). */
json_t *sj_member(SjCtx *c, const json_t *obj, const char *key, int required, int *failed);

enum SjRange { SJ_ANY, SJ_POSITIVE, SJ_NONNEGATIVE };
/* Readers: absent and not required leaves *out untouched and returns 0;
 * present values must have the right type (integers count as numbers, numbers
 * must be finite) and lie in range. Each returns 1 when the member was
 * present, 0 when absent, -1 on error. */
int sj_number(SjCtx *c, const json_t *obj, const char *key, int required, enum SjRange range,
              double *out);
int sj_integer(SjCtx *c, const json_t *obj, const char *key, int required, long long min,
               long long *out);
int sj_bool(SjCtx *c, const json_t *obj, const char *key, int required, int *out);
int sj_string(SjCtx *c, const json_t *obj, const char *key, int required, char *buf, size_t cap);
/* Array of n finite numbers. */
int sj_vector(SjCtx *c, const json_t *obj, const char *key, int required, double *out, size_t n);
/* The value itself (not a member) as n finite numbers, at the current path. */
int sj_vector_value(SjCtx *c, const json_t *v, double *out, size_t n);

/* Depth limit: fails at the first node nested deeper than max. */
int sj_check_depth(SjCtx *c, const json_t *v, int depth, int max);

/* The general form of a `silo` shorthand document (new reference), or NULL. */
json_t *gr_scene_silo_expand(SjCtx *c, const json_t *root);
/* Grains of one frame of an H5MD particle file (scene_grain_file.c): fills
 * g's arrays but the materials, and g->source. Returns 0, or -1 with the
 * error at member `file` (or `diameter`) of the current object. */
int gr_grain_file_read(SjCtx *c, const char *path, const char *group, long frame, double diameter,
                       int has_diameter, GrGrainList *g);

/* The general-form document as a scene (no gr_scene_check yet). */
int gr_scene_from_json(SjCtx *c, const json_t *root, GrScene *out);
/* The scene as a general-form document (new reference), or NULL on no memory. */
json_t *gr_scene_json_object(const GrScene *scene);

#endif
