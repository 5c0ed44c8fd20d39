/* Error values: formatting and names. */
#include "granary/error.h"

#include <stdio.h>
#include <string.h>

GrStatus gr_error_set(GrError *err, GrStatus code, const char *path, const char *fmt, ...)
{
    if (err) {
        err->code = code;
        snprintf(err->path, sizeof err->path, "%s", path ? path : "");
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return code;
}

void gr_error_clear(GrError *err)
{
    if (err)
        memset(err, 0, sizeof *err);
}

const char *gr_status_name(GrStatus code)
{
    switch (code) {
    case GR_OK:
        return "ok";
    case GR_ERR_INVALID:
        return "invalid";
    case GR_ERR_NOMEM:
        return "out-of-memory";
    case GR_ERR_UNSTABLE:
        return "unstable";
    case GR_ERR_STAGE:
        return "stage-timeout";
    case GR_ERR_INTERRUPTED:
        return "interrupted";
    case GR_ERR_IO:
        return "io";
    case GR_ERR_MISMATCH:
        return "mismatch";
    }
    return "unknown";
}
