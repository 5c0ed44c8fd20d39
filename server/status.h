/* statusInfo documents (OGC API - Processes) of jobs, with our "granary" member. */
#ifndef GRD_STATUS_H
#define GRD_STATUS_H

#include <jansson.h>

#include "app.h"

/* The statusInfo of job, its live numbers overlaid when it runs here; a sweep
 * parent lists its children. New reference or NULL. */
json_t *grd_status_info(GrdApp *app, const GrdJob *job);
/* A strong ETag ("\"<hex>\"") of a response body. */
void grd_etag_of(const char *body, size_t len, char out[64]);

#endif
