/* Result views as CSV: the same numbers as the JSON documents, one row per
 * sample (series, flow), per bin along the slice (profile) or per bin of the
 * grid in long form (field: z, r, value, count). Numbers are printed with 17
 * significant digits so CSV and JSON agree exactly; null becomes an empty cell. */
#include "result_view_internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct Buf {
    char *s;
    size_t len, cap;
    int failed;
} Buf;

static void put(Buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(Buf *b, const char *fmt, ...)
{
    if (b->failed)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(b->s + b->len, b->cap - b->len, fmt, ap);
        va_end(ap);
        if (n < 0) {
            b->failed = 1;
            return;
        }
        if ((size_t)n < b->cap - b->len) {
            b->len += (size_t)n;
            return;
        }
        size_t cap = b->cap * 2 + (size_t)n + 64;
        char *s = realloc(b->s, cap);
        if (!s) {
            b->failed = 1;
            return;
        }
        b->s = s;
        b->cap = cap;
    }
}

static void put_value(Buf *b, const json_t *x)
{
    if (json_is_integer(x))
        put(b, "%lld", (long long)json_integer_value(x));
    else if (json_is_real(x))
        put(b, "%.17g", json_real_value(x));
    /* null (a non-finite number) or missing: empty cell */
}

/* Columns: each key names an array of the document, all of one length. */
static void put_columns(Buf *b, const json_t *doc, const char *const *keys, int nk)
{
    size_t n = (size_t)-1;
    for (int k = 0; k < nk; k++) {
        size_t m = json_array_size(json_object_get(doc, keys[k]));
        n = m < n ? m : n;
        put(b, "%s%s", k ? "," : "", keys[k]);
    }
    put(b, "\n");
    for (size_t i = 0; nk > 0 && i < n; i++) {
        for (int k = 0; k < nk; k++) {
            if (k)
                put(b, ",");
            put_value(b, json_array_get(json_object_get(doc, keys[k]), i));
        }
        put(b, "\n");
    }
}

char *gr_view_csv(GrViewResource r, const json_t *doc, GrError *err)
{
    if (!json_is_object(doc)) {
        gr_error_set(err, GR_ERR_INVALID, "", "no document to write as CSV");
        return NULL;
    }
    Buf b = {malloc(4096), 0, 4096, 0};
    if (!b.s) {
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory writing CSV");
        return NULL;
    }
    b.s[0] = '\0';
    switch (r) {
    case GR_VIEW_SERIES: {
        /* time, step, then the series in the document's order */
        const char *keys[40];
        int nk = 0;
        keys[nk++] = "time";
        keys[nk++] = "step";
        const char *key;
        json_t *val;
        json_object_foreach((json_t *)doc, key, val)
        {
            if (strcmp(key, "time") != 0 && strcmp(key, "step") != 0 && json_is_array(val) &&
                nk < 40)
                keys[nk++] = key;
        }
        put_columns(&b, doc, keys, nk);
        break;
    }
    case GR_VIEW_FLOW: {
        static const char *const keys[] = {"time", "rate", "height", "rate_over_beverloo"};
        put_columns(&b, doc, keys, 4);
        break;
    }
    case GR_VIEW_PROFILE: {
        const char *axis = json_string_value(json_object_get(doc, "axis"));
        const char *keys[3] = {axis && strcmp(axis, "z") == 0 ? "z" : "r", "values", "count"};
        put(&b, "%s,%s,count\n", keys[0], json_string_value(json_object_get(doc, "name")));
        size_t n = json_array_size(json_object_get(doc, keys[0]));
        for (size_t i = 0; i < n; i++) {
            for (int k = 0; k < 3; k++) {
                if (k)
                    put(&b, ",");
                put_value(&b, json_array_get(json_object_get(doc, keys[k]), i));
            }
            put(&b, "\n");
        }
        break;
    }
    case GR_VIEW_FIELD: {
        const json_t *zs = json_object_get(doc, "z"), *rs = json_object_get(doc, "r");
        const json_t *vals = json_object_get(doc, "values"), *cnts = json_object_get(doc, "count");
        put(&b, "z,r,%s,count\n", json_string_value(json_object_get(doc, "name")));
        for (size_t iz = 0; iz < json_array_size(zs); iz++) {
            for (size_t ir = 0; ir < json_array_size(rs); ir++) {
                put_value(&b, json_array_get(zs, iz));
                put(&b, ",");
                put_value(&b, json_array_get(rs, ir));
                put(&b, ",");
                put_value(&b, json_array_get(json_array_get(vals, iz), ir));
                put(&b, ",");
                put_value(&b, json_array_get(json_array_get(cnts, iz), ir));
                put(&b, "\n");
            }
        }
        break;
    }
    default:
        free(b.s);
        gr_error_set(err, GR_ERR_INVALID, "/query/format", "%s has no CSV form",
                     gr_view_resource_name(r) ? gr_view_resource_name(r) : "this resource");
        return NULL;
    }
    if (b.failed) {
        free(b.s);
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory writing CSV");
        return NULL;
    }
    return b.s;
}
