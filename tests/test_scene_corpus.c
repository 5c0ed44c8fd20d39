/* Invalid-scene corpus: every tests/scenes/invalid/<case>/scene.json must be
 * rejected with the JSON pointer on line 1 of <case>/error and a message
 * containing line 2, and leave the output scene zeroed. */
#include <dirent.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "granary/scene_json.h"

static int read_text(const char *path, char **text, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap + 1);
    while (buf) {
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap)
            break;
        char *grown = realloc(buf, 2 * cap + 1);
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
        return -1;
    buf[n] = '\0';
    *text = buf;
    *len = n;
    return 0;
}

static int is_zero(const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++)
        if (b[i])
            return 0;
    return 1;
}

static void run_case(const char *dir, const char *name)
{
    char path[1024];
    char *scene = NULL, *expect = NULL;
    size_t len = 0, elen = 0;
    snprintf(path, sizeof path, "%s/%s/scene.json", dir, name);
    CHECK(read_text(path, &scene, &len) == 0, "%s: cannot read scene.json", name);
    snprintf(path, sizeof path, "%s/%s/error", dir, name);
    CHECK(read_text(path, &expect, &elen) == 0, "%s: cannot read error", name);
    if (!scene || !expect) {
        free(scene);
        free(expect);
        return;
    }
    char *nl = strchr(expect, '\n');
    char *want_path = expect, *want_msg = nl ? nl + 1 : (char *)"";
    if (nl)
        *nl = '\0';
    char *nl2 = strchr(want_msg, '\n');
    if (nl2)
        *nl2 = '\0';
    GrScene out;
    GrError err;
    memset(&out, 0x5a, sizeof out);
    GrStatus st = gr_scene_parse(scene, len, &out, &err);
    CHECK(st == GR_ERR_INVALID, "%s: expected invalid, got %s", name, gr_status_name(st));
    if (st == GR_OK) {
        gr_scene_free(&out);
    } else {
        CHECK(strcmp(err.path, want_path) == 0, "%s: path '%s', expected '%s' (%s)", name, err.path,
              want_path, err.message);
        CHECK(strstr(err.message, want_msg) != NULL, "%s: message '%s' lacks '%s'", name,
              err.message, want_msg);
        CHECK(is_zero(&out, sizeof out), "%s: output scene not zeroed", name);
        printf("  %-34s %s: %s\n", name, err.path[0] ? err.path : "\"\"", err.message);
    }
    free(scene);
    free(expect);
}

int main(void)
{
    const char *dir = "scenes/invalid";
    DIR *d = opendir(dir);
    CHECK(d != NULL, "cannot open %s", dir);
    if (!d)
        return check_exit();
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.')
            continue;
        run_case(dir, e->d_name);
        n++;
    }
    closedir(d);
    CHECK(n >= 40, "only %d invalid cases", n);
    printf("%d invalid cases\n", n);
    return check_exit();
}
