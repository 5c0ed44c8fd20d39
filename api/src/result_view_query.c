/* Result views: query parameters from URL text, resource names and dispatch,
 * and the small JSON helpers the views share. */
#include "result_view_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *resource_names[GR_VIEW_COUNT] = {"summary", "series", "flow",
                                                    "blocks",  "field",  "profile"};

const char *gr_view_resource_name(GrViewResource r)
{
    return (int)r >= 0 && r < GR_VIEW_COUNT ? resource_names[r] : NULL;
}

int gr_view_resource_from_name(const char *name)
{
    for (int i = 0; name && i < GR_VIEW_COUNT; i++)
        if (strcmp(name, resource_names[i]) == 0)
            return i;
    return -1;
}

GrViewQuery gr_view_query_default(void)
{
    GrViewQuery q;
    memset(&q, 0, sizeof q);
    q.block = -1;
    q.size = GR_VIEW_DEFAULT_BLOCK_SIZE;
    q.z = q.r = q.t0 = q.t1 = q.window = NAN;
    return q;
}

static GrStatus parse_real(const char *key, const char *value, double *out, GrError *err)
{
    char path[96];
    snprintf(path, sizeof path, "/query/%s", key);
    char *end = NULL;
    errno = 0;
    double x = value && *value ? strtod(value, &end) : NAN;
    if (!value || !*value || *end != '\0' || errno == ERANGE || !isfinite(x))
        return gr_error_set(err, GR_ERR_INVALID, path, "%s must be a finite number, got \"%.64s\"",
                            key, value ? value : "");
    *out = x;
    return GR_OK;
}

static GrStatus parse_long(const char *key, const char *value, long lo, long hi, long *out,
                           GrError *err)
{
    char path[96];
    snprintf(path, sizeof path, "/query/%s", key);
    char *end = NULL;
    errno = 0;
    long x = value && *value ? strtol(value, &end, 10) : 0;
    if (!value || !*value || *end != '\0' || errno == ERANGE)
        return gr_error_set(err, GR_ERR_INVALID, path, "%s must be an integer, got \"%.64s\"", key,
                            value ? value : "");
    if (x < lo || x > hi)
        return gr_error_set(err, GR_ERR_INVALID, path, "%s must lie in [%ld, %ld], got %ld", key,
                            lo, hi, x);
    *out = x;
    return GR_OK;
}

GrStatus gr_view_query_set(GrViewQuery *q, const char *key, const char *value, GrError *err)
{
    if (!key)
        return gr_error_set(err, GR_ERR_INVALID, "/query", "query parameter without a name");
    if (strcmp(key, "name") == 0 || strcmp(key, "names") == 0) {
        if (!value || strlen(value) >= sizeof q->name) {
            char path[96];
            snprintf(path, sizeof path, "/query/%s", key);
            return gr_error_set(err, GR_ERR_INVALID, path, "%s is missing or too long", key);
        }
        snprintf(q->name, sizeof q->name, "%s", value);
        return GR_OK;
    }
    if (strcmp(key, "block") == 0)
        return parse_long(key, value, 0, 100000000L, &q->block, err);
    if (strcmp(key, "size") == 0)
        return parse_long(key, value, 1, 1000000000L, &q->size, err);
    if (strcmp(key, "max_points") == 0)
        return parse_long(key, value, 0, 100000000L, &q->max_points, err);
    if (strcmp(key, "window") == 0) {
        GrStatus st = parse_real(key, value, &q->window, err);
        if (st == GR_OK && !(q->window > 0.0 && q->window <= 10.0))
            st = gr_error_set(err, GR_ERR_INVALID, "/query/window",
                              "window must lie in (0, 10] s, got %g", q->window);
        return st;
    }
    if (strcmp(key, "z") == 0)
        return parse_real(key, value, &q->z, err);
    if (strcmp(key, "r") == 0)
        return parse_real(key, value, &q->r, err);
    if (strcmp(key, "t0") == 0)
        return parse_real(key, value, &q->t0, err);
    if (strcmp(key, "t1") == 0)
        return parse_real(key, value, &q->t1, err);
    if (strcmp(key, "scaled") == 0) {
        if (value && (strcmp(value, "true") == 0 || strcmp(value, "1") == 0 || !*value))
            q->scaled = 1;
        else if (value && (strcmp(value, "false") == 0 || strcmp(value, "0") == 0))
            q->scaled = 0;
        else
            return gr_error_set(err, GR_ERR_INVALID, "/query/scaled",
                                "scaled must be true or false, got \"%.64s\"", value ? value : "");
        return GR_OK;
    }
    if (strcmp(key, "format") == 0) {
        if (value && (strcmp(value, "csv") == 0 || strcmp(value, "json") == 0))
            return GR_OK;
        return gr_error_set(err, GR_ERR_INVALID, "/query/format",
                            "format must be json or csv, got \"%.64s\"", value ? value : "");
    }
    char path[96];
    snprintf(path, sizeof path, "/query/%.80s", key);
    return gr_error_set(err, GR_ERR_INVALID, path, "unknown query parameter \"%.80s\"", key);
}

json_t *gr_view_get(GrResultView *v, GrViewResource r, const GrViewQuery *q, GrError *err)
{
    GrViewQuery def = gr_view_query_default();
    if (!q)
        q = &def;
    switch (r) {
    case GR_VIEW_SUMMARY:
        return gr_view_summary(v, err);
    case GR_VIEW_SERIES:
        return gr_view_series(v, q, err);
    case GR_VIEW_FLOW:
        return gr_view_flow(v, q, err);
    case GR_VIEW_BLOCKS:
        return gr_view_blocks(v, q, err);
    case GR_VIEW_FIELD:
        return gr_view_field(v, q, err);
    case GR_VIEW_PROFILE:
        return gr_view_profile(v, q, err);
    case GR_VIEW_COUNT:
        break;
    }
    gr_error_set(err, GR_ERR_INVALID, "", "unknown result resource %d", (int)r);
    return NULL;
}

json_t *rv_num(double x)
{
    return isfinite(x) ? json_real(x) : json_null();
}

json_t *rv_array(const double *x, long n)
{
    json_t *a = json_array();
    for (long i = 0; a && i < n; i++) {
        if (json_array_append_new(a, rv_num(x[i])) != 0) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

void rv_set(json_t *obj, const char *key, json_t *val, int *ok)
{
    /* json_object_set_new steals val even when it fails (NULL obj included). */
    if (json_object_set_new(obj, key, val) != 0)
        *ok = 0;
}

long rv_select(const double *time, long n, const GrViewQuery *q, long *idx)
{
    long m = 0;
    for (long i = 0; i < n; i++) {
        if (isfinite(q->t0) && time[i] < q->t0)
            continue;
        if (isfinite(q->t1) && time[i] > q->t1)
            continue;
        idx[m++] = i;
    }
    if (q->max_points > 0 && m > q->max_points) {
        /* Even stride that keeps the first and the last sample. */
        long k = q->max_points;
        for (long j = 0; j < k; j++)
            idx[j] = idx[k == 1 ? 0 : (long)((double)j * (double)(m - 1) / (double)(k - 1) + 0.5)];
        m = k;
    }
    return m;
}
