/* Entry points of the scene format: parse text or a file, expand it to the
 * general form, guarding against hostile documents (size, duplicate keys,
 * nesting depth) before any field is read. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granary/scene_json.h"
#include "scene_internal.h"

/* The document's general form as a new reference, or NULL with err set. */
static json_t *load_general(const char *text, size_t len, GrError *err)
{
    if (!text) {
        gr_error_set(err, GR_ERR_INVALID, "", "no scene text");
        return NULL;
    }
    if (len > GR_SCENE_MAX_BYTES) {
        gr_error_set(err, GR_ERR_INVALID, "", "the scene is %zu bytes, more than the limit of %u",
                     len, GR_SCENE_MAX_BYTES);
        return NULL;
    }
    json_error_t jerr;
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &jerr);
    if (!root) {
        gr_error_set(err, GR_ERR_INVALID, "", "JSON syntax error at line %d, column %d: %s",
                     jerr.line, jerr.column, jerr.text);
        return NULL;
    }
    SjCtx c;
    sj_init(&c, err);
    if (sj_check_depth(&c, root, 1, GR_SCENE_MAX_DEPTH)) {
        json_decref(root);
        return NULL;
    }
    if (!json_is_object(root)) {
        json_decref(root);
        gr_error_set(err, GR_ERR_INVALID, "", "a scene must be a JSON object");
        return NULL;
    }
    if (!json_object_get(root, "silo"))
        return root;
    json_t *doc = gr_scene_silo_expand(&c, root);
    json_decref(root);
    return doc;
}

static GrStatus parse(const char *text, size_t len, int allow_files, const char *base_dir,
                      GrScene *out, GrError *err)
{
    GrError local;
    gr_error_clear(&local);
    memset(out, 0, sizeof *out);
    json_t *doc = load_general(text, len, &local);
    if (!doc) {
        if (err)
            *err = local;
        return local.code ? local.code : GR_ERR_INVALID;
    }
    GrScene scene;
    SjCtx c;
    sj_init(&c, &local);
    c.allow_files = allow_files;
    c.base_dir = base_dir;
    int rc = gr_scene_from_json(&c, doc, &scene);
    json_decref(doc);
    if (rc == 0 && gr_scene_check(&scene, &local) == GR_OK) {
        *out = scene;
        gr_error_clear(err);
        return GR_OK;
    }
    gr_scene_free(&scene);
    if (err)
        *err = local;
    return local.code ? local.code : GR_ERR_INVALID;
}

GrStatus gr_scene_parse(const char *text, size_t len, GrScene *out, GrError *err)
{
    return parse(text, len, 0, NULL, out, err);
}

GrStatus gr_scene_parse_local(const char *text, size_t len, const char *base_dir, GrScene *out,
                              GrError *err)
{
    return parse(text, len, 1, base_dir, out, err);
}

int gr_scene_dir_of(const char *filename, char *dir, size_t cap)
{
    const char *slash = strrchr(filename, '/');
    size_t n = slash ? (size_t)(slash - filename) : 0;
    if (slash && n == 0)
        n = 1; /* "/scene.json": the root */
    if (n + 1 > cap)
        return -1;
    memcpy(dir, filename, n);
    dir[n] = '\0';
    return 0;
}

GrStatus gr_scene_load(const char *filename, GrScene *out, GrError *err)
{
    memset(out, 0, sizeof *out);
    FILE *f = fopen(filename, "rb");
    if (!f)
        return gr_error_set(err, GR_ERR_IO, "", "%s: %s", filename, strerror(errno));
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    GrStatus st = GR_OK;
    while (buf) {
        size_t got = fread(buf + len, 1, cap - len, f);
        len += got;
        if (len < cap) {
            if (ferror(f))
                st = gr_error_set(err, GR_ERR_IO, "", "%s: read error", filename);
            break;
        }
        if (cap > GR_SCENE_MAX_BYTES) {
            st = gr_error_set(err, GR_ERR_INVALID, "", "%s: larger than the limit of %u bytes",
                              filename, GR_SCENE_MAX_BYTES);
            break;
        }
        char *grown = realloc(buf, cap * 2);
        if (!grown) {
            free(buf);
            buf = NULL;
            break;
        }
        buf = grown;
        cap *= 2;
    }
    fclose(f);
    if (!buf)
        return gr_error_set(err, GR_ERR_NOMEM, "", "%s: out of memory reading the file", filename);
    if (st == GR_OK) {
        GrError local;
        char dir[GR_PATH_LEN];
        if (gr_scene_dir_of(filename, dir, sizeof dir))
            dir[0] = '\0';
        st = gr_scene_parse_local(buf, len, dir, out, &local);
        if (st != GR_OK && err) {
            *err = local;
            /* Truncation is acceptable: the path already names the field. */
            int n = snprintf(err->message, sizeof err->message, "%s: ", filename);
            size_t at = n > 0 ? (size_t)n : 0;
            if (at < sizeof err->message) {
                size_t k = strnlen(local.message, sizeof err->message - at - 1);
                memcpy(err->message + at, local.message, k);
                err->message[at + k] = '\0';
            }
        }
    }
    free(buf);
    return st;
}

char *gr_scene_expand_json(const char *text, size_t len, GrError *err)
{
    GrScene scene;
    if (gr_scene_parse(text, len, &scene, err) != GR_OK)
        return NULL;
    char *json = gr_scene_to_json(&scene);
    gr_scene_free(&scene);
    if (!json)
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory writing the expanded scene");
    return json;
}
