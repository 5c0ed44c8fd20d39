/* Error values returned by every fallible call of the engine and of the formats.
 * Errors are values, never prints: the caller decides how to show them. */
#ifndef GRANARY_ERROR_H
#define GRANARY_ERROR_H

#include <stdarg.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum GrStatus {
    GR_OK = 0,
    GR_ERR_INVALID,     /* bad input: path names the field, message the reason */
    GR_ERR_NOMEM,       /* an allocation failed */
    GR_ERR_UNSTABLE,    /* numerical blow-up: NaN/Inf, overlap too deep, grain escaped */
    GR_ERR_STAGE,       /* a stage could not reach its stop condition in its time limit */
    GR_ERR_INTERRUPTED, /* an observer asked the run to stop */
    GR_ERR_IO,          /* reading or writing a file failed */
    GR_ERR_MISMATCH     /* a saved state does not belong to this scene */
} GrStatus;

typedef struct GrError {
    GrStatus code;
    char path[256];    /* JSON pointer of the field at fault ("/walls/2/radius"), or "" */
    char message[768]; /* one sentence, no trailing newline */
} GrError;

/* Sets err (if not NULL) and returns code. path may be NULL. */
GrStatus gr_error_set(GrError *err, GrStatus code, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
void gr_error_clear(GrError *err);
const char *gr_status_name(GrStatus code);

#ifdef __cplusplus
}
#endif
#endif
