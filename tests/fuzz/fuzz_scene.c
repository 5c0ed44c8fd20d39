/* libFuzzer target of the scene parser: any byte string must give either a
 * valid scene or an error value with a message, never a crash, a leak or an
 * out-of-bounds access; and a valid scene's canonical JSON must parse again
 * (the daemon stores what the parser wrote and reparses it when the job runs).
 * Built with -fsanitize=fuzzer by clang; replay.c runs the corpus without it. */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granary/scene_json.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *text = (const char *)data;
    GrScene scene;
    GrError err;
    gr_error_clear(&err);
    memset(&scene, 0, sizeof scene);
    if (gr_scene_parse(text, size, &scene, &err) == GR_OK) {
        char *canon = gr_scene_to_json(&scene);
        if (canon) {
            GrScene again;
            GrError e2;
            gr_error_clear(&e2);
            memset(&again, 0, sizeof again);
            if (gr_scene_parse(canon, strlen(canon), &again, &e2) != GR_OK) {
                fprintf(stderr, "canonical JSON of a valid scene is rejected: %s: %s\n", e2.path,
                        e2.message);
                abort();
            }
            gr_scene_free(&again);
            free(canon);
        }
        gr_scene_free(&scene);
    } else if (err.code == GR_OK || err.message[0] == '\0') {
        fprintf(stderr, "a rejection without an error value\n");
        abort();
    }
    gr_error_clear(&err);
    char *expanded = gr_scene_expand_json(text, size, &err);
    free(expanded);
    return 0;
}
