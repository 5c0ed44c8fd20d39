/* JSON pointer bookkeeping and typed member readers for the scene parser.
 *
 * jansson's own unpack errors point into its format string, not into the
 * document, so the parser walks the tree itself and every reader here fails
 * with the RFC 6901 pointer of the value at fault and a reason sentence. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "scene_internal.h"

void sj_init(SjCtx *c, GrError *err)
{
    c->path[0] = '\0';
    c->len = 0;
    c->err = err;
    c->allow_files = 0;
    c->base_dir = NULL;
}

size_t sj_push_key(SjCtx *c, const char *key)
{
    size_t mark = c->len;
    size_t cap = sizeof c->path;
    if (c->len + 1 < cap)
        c->path[c->len++] = '/';
    for (const char *p = key; *p && c->len + 2 < cap; p++) {
        if (*p == '~' || *p == '/') {
            c->path[c->len++] = '~';
            c->path[c->len++] = *p == '~' ? '0' : '1';
        } else {
            c->path[c->len++] = *p;
        }
    }
    c->path[c->len] = '\0';
    return mark;
}

size_t sj_push_index(SjCtx *c, size_t index)
{
    char tok[32];
    snprintf(tok, sizeof tok, "%zu", index);
    return sj_push_key(c, tok);
}

void sj_pop(SjCtx *c, size_t mark)
{
    c->len = mark;
    c->path[mark] = '\0';
}

static int vfail(SjCtx *c, const char *fmt, va_list ap)
{
    if (c->err) {
        c->err->code = GR_ERR_INVALID;
        snprintf(c->err->path, sizeof c->err->path, "%s", c->path);
        vsnprintf(c->err->message, sizeof c->err->message, fmt, ap);
    }
    return -1;
}

int sj_fail(SjCtx *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfail(c, fmt, ap);
    va_end(ap);
    return -1;
}

int sj_fail_at(SjCtx *c, const char *key, const char *fmt, ...)
{
    size_t mark = sj_push_key(c, key);
    va_list ap;
    va_start(ap, fmt);
    vfail(c, fmt, ap);
    va_end(ap);
    sj_pop(c, mark);
    return -1;
}

static const char *type_name(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT:
        return "an object";
    case JSON_ARRAY:
        return "an array";
    case JSON_STRING:
        return "a string";
    case JSON_INTEGER:
        return "an integer";
    case JSON_REAL:
        return "a number";
    case JSON_TRUE:
    case JSON_FALSE:
        return "a boolean";
    case JSON_NULL:
        return "null";
    }
    return "unknown";
}

int sj_object(SjCtx *c, const json_t *obj, const char *const *allowed)
{
    if (!json_is_object(obj))
        return sj_fail(c, "expected an object, found %s", type_name(obj));
    const char *key;
    json_t *val;
    json_object_foreach((json_t *)obj, key, val)
    {
        int ok = 0;
        for (const char *const *a = allowed; *a; a++)
            if (strcmp(*a, key) == 0)
                ok = 1;
        if (!ok) {
            char list[512];
            size_t k = 0;
            list[0] = '\0';
            for (const char *const *a = allowed; *a && k < sizeof list; a++)
                k += (size_t)snprintf(list + k, sizeof list - k, "%s%s", a == allowed ? "" : ", ",
                                      *a);
            return sj_fail_at(c, key, "unknown key '%s'; allowed keys here: %s", key, list);
        }
    }
    return 0;
}

json_t *sj_member(SjCtx *c, const json_t *obj, const char *key, int required, int *failed)
{
    json_t *v = json_object_get(obj, key);
    if (!v && required) {
        sj_fail_at(c, key, "missing required field '%s'", key);
        *failed = 1;
    }
    return v;
}

int sj_number(SjCtx *c, const json_t *obj, const char *key, int required, enum SjRange range,
              double *out)
{
    int failed = 0;
    json_t *v = sj_member(c, obj, key, required, &failed);
    if (failed)
        return -1;
    if (!v)
        return 0;
    if (!json_is_number(v))
        return sj_fail_at(c, key, "'%s' must be a number, found %s", key, type_name(v));
    double x = json_number_value(v);
    if (!isfinite(x))
        return sj_fail_at(c, key, "'%s' must be a finite number", key);
    if (range == SJ_POSITIVE && !(x > 0.0))
        return sj_fail_at(c, key, "'%s' must be > 0, found %g", key, x);
    if (range == SJ_NONNEGATIVE && !(x >= 0.0))
        return sj_fail_at(c, key, "'%s' must be >= 0, found %g", key, x);
    *out = x;
    return 1;
}

int sj_integer(SjCtx *c, const json_t *obj, const char *key, int required, long long min,
               long long *out)
{
    int failed = 0;
    json_t *v = sj_member(c, obj, key, required, &failed);
    if (failed)
        return -1;
    if (!v)
        return 0;
    if (!json_is_integer(v))
        return sj_fail_at(c, key, "'%s' must be an integer, found %s", key, type_name(v));
    long long x = json_integer_value(v);
    if (x < min)
        return sj_fail_at(c, key, "'%s' must be >= %lld, found %lld", key, min, x);
    *out = x;
    return 1;
}

int sj_bool(SjCtx *c, const json_t *obj, const char *key, int required, int *out)
{
    int failed = 0;
    json_t *v = sj_member(c, obj, key, required, &failed);
    if (failed)
        return -1;
    if (!v)
        return 0;
    if (!json_is_boolean(v))
        return sj_fail_at(c, key, "'%s' must be true or false, found %s", key, type_name(v));
    *out = json_is_true(v);
    return 1;
}

int sj_string(SjCtx *c, const json_t *obj, const char *key, int required, char *buf, size_t cap)
{
    int failed = 0;
    json_t *v = sj_member(c, obj, key, required, &failed);
    if (failed)
        return -1;
    if (!v)
        return 0;
    if (!json_is_string(v))
        return sj_fail_at(c, key, "'%s' must be a string, found %s", key, type_name(v));
    const char *s = json_string_value(v);
    size_t n = json_string_length(v);
    if (n == 0)
        return sj_fail_at(c, key, "'%s' must not be empty", key);
    if (n >= cap || strlen(s) != n)
        return sj_fail_at(c, key, "'%s' must be at most %zu characters without NUL", key, cap - 1);
    memcpy(buf, s, n + 1);
    return 1;
}

int sj_vector_value(SjCtx *c, const json_t *v, double *out, size_t n)
{
    if (!json_is_array(v) || json_array_size(v) != n)
        return sj_fail(c, "expected an array of %zu numbers", n);
    for (size_t i = 0; i < n; i++) {
        json_t *e = json_array_get(v, i);
        if (!json_is_number(e) || !isfinite(json_number_value(e))) {
            size_t mark = sj_push_index(c, i);
            sj_fail(c, "expected a finite number, found %s", type_name(e));
            sj_pop(c, mark);
            return -1;
        }
        out[i] = json_number_value(e);
    }
    return 0;
}

int sj_vector(SjCtx *c, const json_t *obj, const char *key, int required, double *out, size_t n)
{
    int failed = 0;
    json_t *v = sj_member(c, obj, key, required, &failed);
    if (failed)
        return -1;
    if (!v)
        return 0;
    size_t mark = sj_push_key(c, key);
    int rc = sj_vector_value(c, v, out, n);
    sj_pop(c, mark);
    return rc < 0 ? -1 : 1;
}

int sj_check_depth(SjCtx *c, const json_t *v, int depth, int max)
{
    if (!json_is_object(v) && !json_is_array(v))
        return 0;
    if (depth > max)
        return sj_fail(c, "the document nests deeper than %d levels", max);
    if (json_is_object(v)) {
        const char *key;
        json_t *val;
        json_object_foreach((json_t *)v, key, val)
        {
            size_t mark = sj_push_key(c, key);
            int rc = sj_check_depth(c, val, depth + 1, max);
            sj_pop(c, mark);
            if (rc)
                return rc;
        }
    } else {
        for (size_t i = 0; i < json_array_size(v); i++) {
            size_t mark = sj_push_index(c, i);
            int rc = sj_check_depth(c, json_array_get(v, i), depth + 1, max);
            sj_pop(c, mark);
            if (rc)
                return rc;
        }
    }
    return 0;
}
