/* A job's inputs, scene name and download name (see inputs.h). */
#include "inputs.h"

#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "util.h"

static const char leaf[] = "inputs.json";

int grd_inputs_save(const char *data_dir, const char *id, const json_t *inputs)
{
    char dir[PATH_MAX], path[PATH_MAX], tmp[PATH_MAX + 8];
    if (grd_job_path(dir, sizeof dir, data_dir, id, NULL) != 0 ||
        grd_job_path(path, sizeof path, data_dir, id, leaf) != 0 || grd_mkdirs(dir) != 0) {
        return -1;
    }
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    char *text = json_dumps(inputs, JSON_COMPACT | JSON_REAL_PRECISION(17));
    if (!text) {
        return -1;
    }
    size_t len = strlen(text);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    int rc = fd >= 0 ? 0 : -1;
    for (size_t off = 0; rc == 0 && off < len;) {
        ssize_t n = write(fd, text + off, len - off);
        if (n <= 0) {
            rc = -1;
        } else {
            off += (size_t)n;
        }
    }
    if (fd >= 0 && (fsync(fd) != 0 || close(fd) != 0)) {
        rc = -1;
    }
    free(text);
    if (rc == 0 && rename(tmp, path) != 0) {
        rc = -1;
    }
    if (rc != 0) {
        unlink(tmp);
    }
    return rc;
}

json_t *grd_inputs_of(const char *data_dir, const GrdJob *job)
{
    char path[PATH_MAX];
    if (!job->parent[0] && grd_job_path(path, sizeof path, data_dir, job->id, leaf) == 0 &&
        grd_file_exists(path)) {
        json_t *doc = json_load_file(path, JSON_REJECT_DUPLICATES, NULL);
        if (json_is_object(doc)) {
            return doc;
        }
        json_decref(doc);
    }
    json_t *scene = job->scene ? json_loads(job->scene, 0, NULL) : NULL;
    json_t *doc =
        json_pack("{s:o,s:i}", "scene", scene ? scene : json_object(), "priority", job->priority);
    if (doc && job->parent[0] && isfinite(job->overweight)) {
        json_object_set_new(doc, "overweight", json_real(job->overweight));
    }
    json_t *ws = doc && job->overweights ? json_loads(job->overweights, 0, NULL) : NULL;
    if (ws) {
        json_object_set_new(doc, "overweights", ws);
    }
    return doc;
}

/* The index just past the JSON string that starts at s[i] ('"'), -1 if unterminated. */
static long skip_string(const char *s, long i)
{
    for (i++; s[i]; i++) {
        if (s[i] == '\\') {
            if (!s[++i]) {
                return -1;
            }
        } else if (s[i] == '"') {
            return i + 1;
        }
    }
    return -1;
}

static long skip_space(const char *s, long i)
{
    while (s[i] == ' ' || s[i] == '\t' || s[i] == '\n' || s[i] == '\r') {
        i++;
    }
    return i;
}

/* Scans the stored (valid) scene for its top-level "name" without parsing it
 * whole: statusInfo names the scene of every row of a polled job list, and a
 * scene may list its grains inline (megabytes). */
void grd_scene_name(const char *scene_json, char *out, size_t len)
{
    out[0] = '\0';
    const char *s = scene_json;
    int depth = 0, key_next = 0;
    for (long i = 0; s && s[i];) {
        char c = s[i];
        if (c == '"') {
            long end = skip_string(s, i);
            if (end < 0) {
                return;
            }
            long j = skip_space(s, end);
            if (depth == 1 && key_next && s[j] == ':') {
                key_next = 0;
                if (end - i == 6 && strncmp(s + i, "\"name\"", 6) == 0) {
                    j = skip_space(s, j + 1);
                    long e = s[j] == '"' ? skip_string(s, j) : -1;
                    json_t *v =
                        e > j ? json_loadb(s + j, (size_t)(e - j), JSON_DECODE_ANY, NULL) : NULL;
                    if (json_is_string(v)) {
                        snprintf(out, len, "%s", json_string_value(v));
                    }
                    json_decref(v);
                    return;
                }
            }
            i = end;
            continue;
        }
        if (c == '{' || c == '[') {
            depth++;
            key_next = depth == 1 && c == '{';
        } else if (c == '}' || c == ']') {
            depth--;
        } else if (c == ',' && depth == 1) {
            key_next = 1;
        }
        i++;
    }
}

/* W/W_D of the job's piston: 0 without a loaded piston, NaN when its mass is given. */
static double overweight_of(const GrdJob *job)
{
    if (isfinite(job->overweight)) {
        return job->overweight;
    }
    json_t *doc = job->scene ? json_loads(job->scene, 0, NULL) : NULL;
    double w = 0;
    json_t *silo = json_object_get(doc, "silo");
    if (silo) {
        w = json_number_value(json_object_get(silo, "overweight"));
    }
    int laid = 0;
    size_t i;
    json_t *st;
    json_array_foreach(json_object_get(doc, "stages"), i, st)
    {
        const char *type = json_string_value(json_object_get(st, "type"));
        laid |= type && strcmp(type, "add_piston") == 0;
    }
    json_t *wall;
    json_array_foreach(json_object_get(doc, "walls"), i, wall)
    {
        const char *type = json_string_value(json_object_get(wall, "type"));
        if (laid && type && strcmp(type, "piston") == 0) {
            json_t *ow = json_object_get(wall, "overweight");
            w = ow ? json_number_value(ow) : NAN;
        }
    }
    json_decref(doc);
    return w;
}

/* Appends s to out[*n..] with every character outside [A-Za-z0-9.-] as '_'. */
static void append_safe(char *out, size_t len, size_t *n, const char *s)
{
    for (; *s && *n + 1 < len; s++) {
        char c = *s;
        int ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                 c == '.' || c == '-';
        out[(*n)++] = ok ? c : '_';
    }
    out[*n] = '\0';
}

void grd_result_filename(const GrdJob *job, char *out, size_t len)
{
    char name[72], w[32] = "";
    grd_scene_name(job->scene, name, sizeof name);
    double ow = overweight_of(job);
    if (ow > 0) {
        snprintf(w, sizeof w, "_W%.6g", ow);
    } else if (ow == 0) {
        snprintf(w, sizeof w, "_free");
    }
    size_t n = 0;
    out[0] = '\0';
    append_safe(out, len, &n, name[0] ? name : "run");
    append_safe(out, len, &n, w);
    append_safe(out, len, &n, "_");
    char id8[9];
    memcpy(id8, job->id, 8);
    id8[8] = '\0';
    append_safe(out, len, &n, id8);
    append_safe(out, len, &n, ".h5");
}
