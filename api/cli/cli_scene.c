/* Scene commands of the CLI: loading a scene file with the error format
 * "FILE: <json pointer>: <reason>", `granary validate` and `granary expand`. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "granary/scene_json.h"

static void print_error(const char *file, const GrError *err)
{
    if (err->path[0])
        fprintf(stderr, "%s: %s: %s\n", file, err->path, err->message);
    else
        fprintf(stderr, "%s: %s\n", file, err->message);
}

/* Whole file into a NUL-terminated buffer, at most GR_SCENE_MAX_BYTES. */
static char *read_file(const char *file, size_t *len, GrError *err)
{
    FILE *f = fopen(file, "rb");
    if (!f) {
        gr_error_set(err, GR_ERR_IO, NULL, "cannot open: %s", strerror(errno));
        return NULL;
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (n < cap)
            break;
        if (cap >= GR_SCENE_MAX_BYTES) {
            gr_error_set(err, GR_ERR_INVALID, NULL, "larger than %u bytes", GR_SCENE_MAX_BYTES);
            free(buf);
            fclose(f);
            return NULL;
        }
        cap *= 2;
        char *grown = realloc(buf, cap + 1);
        if (!grown)
            free(buf);
        buf = grown;
    }
    int bad = ferror(f);
    fclose(f);
    if (!buf) {
        gr_error_set(err, GR_ERR_NOMEM, NULL, "no memory to read the file");
        return NULL;
    }
    if (bad) {
        gr_error_set(err, GR_ERR_IO, NULL, "read error");
        free(buf);
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

int cli_load_scene(const char *file, GrScene *scene, char **text, size_t *len)
{
    GrError err = {0};
    *text = read_file(file, len, &err);
    if (!*text) {
        print_error(file, &err);
        return CLI_USAGE;
    }
    char dir[GR_PATH_LEN];
    if (gr_scene_dir_of(file, dir, sizeof dir))
        dir[0] = '\0';
    if (gr_scene_parse_local(*text, *len, dir, scene, &err) != GR_OK) {
        print_error(file, &err);
        free(*text);
        *text = NULL;
        return CLI_USAGE;
    }
    return CLI_OK;
}

static int one_scene_arg(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: granary %s SCENE.json\n", argv[0]);
        return 0;
    }
    return 1;
}

int cli_validate(int argc, char **argv)
{
    if (!one_scene_arg(argc, argv))
        return CLI_USAGE;
    GrScene scene;
    char *text;
    size_t len;
    int rc = cli_load_scene(argv[1], &scene, &text, &len);
    if (rc != CLI_OK)
        return rc;
    printf("ok\n");
    gr_scene_free(&scene);
    free(text);
    return CLI_OK;
}

int cli_expand(int argc, char **argv)
{
    if (!one_scene_arg(argc, argv))
        return CLI_USAGE;
    GrScene scene;
    char *text;
    size_t len;
    int rc = cli_load_scene(argv[1], &scene, &text, &len);
    if (rc != CLI_OK)
        return rc;
    free(text);
    text = NULL;
    /* the scene as parsed, written back in the general form */
    char *general = gr_scene_to_json(&scene);
    if (!general) {
        fprintf(stderr, "%s: out of memory writing the expanded scene\n", argv[1]);
        rc = CLI_USAGE;
    } else {
        printf("%s\n", general);
        free(general);
    }
    gr_scene_free(&scene);
    free(text);
    return rc;
}
