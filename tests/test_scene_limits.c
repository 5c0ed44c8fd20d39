/* Scene API edges not covered by the file corpus: the size and depth limits,
 * file loading errors, scenes built in code and checked by gr_scene_check,
 * and the type-name tables. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "granary/scene_json.h"

static const char *const two_grains =
    "{\"materials\": {\"g\": {\"youngs_modulus\": 7e7, \"poisson_ratio\": 0.25, \"density\": "
    "2500}}, \"contacts\": [{\"between\": [\"g\", \"g\"], \"restitution\": 0.9, \"friction\": "
    "0.5}], \"grains\": {\"list\": {\"material\": \"g\", \"diameter\": 0.001, \"positions\": "
    "[[0, 0, 0], [0.002, 0, 0]]}}, \"stages\": [{\"type\": \"run\", \"time\": 0.01}], "
    "\"outputs\": %s}";

static GrStatus parse_str(const char *text, GrError *err)
{
    GrScene s;
    GrStatus st = gr_scene_parse(text, strlen(text), &s, err);
    if (st == GR_OK)
        gr_scene_free(&s);
    return st;
}

/* Nested arrays as the value of outputs: the depth limit is exactly 32. */
static void check_depth(void)
{
    char doc[2048], nest[256];
    GrError err;
    /* The root object is level 1, so 31 arrays under "outputs" reach level 32. */
    for (int extra = 31; extra <= 32; extra++) {
        size_t k = 0;
        for (int i = 0; i < extra; i++)
            nest[k++] = '[';
        for (int i = 0; i < extra; i++)
            nest[k++] = ']';
        nest[k] = '\0';
        snprintf(doc, sizeof doc, two_grains, nest);
        GrStatus st = parse_str(doc, &err);
        CHECK(st == GR_ERR_INVALID, "depth %d: expected invalid", extra + 1);
        if (extra == 32)
            CHECK(strstr(err.message, "deeper than 32") != NULL, "33 levels: %s", err.message);
        else
            CHECK(strstr(err.message, "deeper") == NULL && strcmp(err.path, "/outputs") == 0,
                  "32 levels pass the depth check and fail as a non-object: %s %s", err.path,
                  err.message);
    }
}

static void check_size_and_text(void)
{
    GrError err;
    GrScene s;
    char tiny[2] = "{";
    /* The size check comes before any byte is read. */
    GrStatus st = gr_scene_parse(tiny, (size_t)GR_SCENE_MAX_BYTES + 1, &s, &err);
    CHECK(st == GR_ERR_INVALID && strstr(err.message, "limit"), "size limit: %s", err.message);
    st = gr_scene_parse(NULL, 0, &s, &err);
    CHECK(st == GR_ERR_INVALID, "NULL text is invalid");
    st = parse_str("", &err);
    CHECK(st == GR_ERR_INVALID && strstr(err.message, "line"), "empty text: %s", err.message);
    char doc[2048];
    snprintf(doc, sizeof doc, two_grains, "{\"series_interval\": 0}");
    CHECK(parse_str(doc, &err) == GR_OK, "the base document parses: %s %s", err.path, err.message);
    /* jansson refuses \u0000 unless asked: no name can hide a NUL. */
    const char *nul = "{\"name\": \"a\\u0000b\"}";
    CHECK(parse_str(nul, &err) == GR_ERR_INVALID && err.path[0] == '\0',
          "embedded NUL in a string: %s %s", err.path, err.message);
}

static void check_load(void)
{
    GrScene s;
    GrError err;
    GrStatus st = gr_scene_load("scenes/does-not-exist.json", &s, &err);
    CHECK(st == GR_ERR_IO && strstr(err.message, "does-not-exist.json"), "missing file: %s",
          err.message);
    st = gr_scene_load("scenes/invalid/unknown-key-top/scene.json", &s, &err);
    CHECK(st == GR_ERR_INVALID && strcmp(err.path, "/colour") == 0 &&
              strstr(err.message, "scene.json: unknown key"),
          "load names the file in the message: %s %s", err.path, err.message);
}

/* A scene built in code, as tests and benchmarks do. */
static void build(GrScene *s)
{
    gr_scene_default(s);
    s->nmaterials = 1;
    s->materials[0] = (GrMaterial){"glass", 7e7, 0.25, 2500.0};
    s->laws[0][0] = (GrPairLaw){0.95, 0.5};
    s->grains.n = 1;
    s->grains.position = calloc(3, sizeof(double));
    s->grains.velocity = calloc(3, sizeof(double));
    s->grains.angular_velocity = calloc(3, sizeof(double));
    s->grains.diameter = calloc(1, sizeof(double));
    s->grains.material = calloc(1, sizeof(int));
    if (s->grains.diameter)
        s->grains.diameter[0] = 1e-3;
    if (s->grains.position)
        s->grains.position[2] = 5e-4;
    s->walls[0] = gr_wall_default(GR_WALL_PLANE);
    s->nwalls = 1;
    s->stages[0] = gr_stage_default(GR_STAGE_RUN);
    s->stages[0].max_time = 0.01;
    s->nstages = 1;
    s->numerics.skin = 1.5e-4;
    s->outputs.field_every = 0;
}

static void check_code_scene(void)
{
    GrScene s;
    GrError err;
    build(&s);
    CHECK(s.grains.diameter != NULL, "allocation");
    if (!s.grains.diameter)
        return;
    CHECK(gr_scene_check(&s, &err) == GR_OK, "code scene passes: %s %s", err.path, err.message);
    char *json = gr_scene_to_json(&s);
    CHECK(json != NULL, "code scene writes");
    GrScene back;
    if (json) {
        CHECK(gr_scene_parse(json, strlen(json), &back, &err) == GR_OK,
              "code scene re-parses: %s %s", err.path, err.message);
        if (back.nmaterials)
            gr_scene_free(&back);
        free(json);
    }
    s.numerics.dt = 1e-4;
    CHECK(gr_scene_check(&s, &err) == GR_ERR_INVALID && strcmp(err.path, "/numerics/dt") == 0,
          "dt too large: %s", err.message);
    s.numerics.check_dt = 0;
    CHECK(gr_scene_check(&s, &err) == GR_OK, "check_dt off passes: %s", err.message);
    s.numerics.dt = 5e-6;
    s.numerics.check_dt = 1;
    s.grains.material[0] = 3;
    CHECK(gr_scene_check(&s, &err) == GR_ERR_INVALID &&
              strcmp(err.path, "/grains/list/materials/0") == 0,
          "material index out of range: %s", err.path);
    s.grains.material[0] = 0;
    s.laws[0][0].restitution = 0.0;
    CHECK(gr_scene_check(&s, &err) == GR_ERR_INVALID && strcmp(err.path, "/contacts") == 0,
          "missing law: %s", err.path);
    s.laws[0][0].restitution = 0.95;
    s.walls[0].normal[2] = 2.0;
    CHECK(gr_scene_check(&s, &err) == GR_ERR_INVALID && strcmp(err.path, "/walls/0/normal") == 0,
          "non-unit normal: %s", err.path);
    s.walls[0].normal[2] = 1.0;
    s.stages[0].type = GR_STAGE_REMOVE_PLUG;
    s.stages[0].wall = 0;
    CHECK(gr_scene_check(&s, &err) == GR_ERR_INVALID && strcmp(err.path, "/stages/0/wall") == 0,
          "remove_plug on a plane: %s", err.path);
    s.stages[0].type = GR_STAGE_RUN;
    GrScene copy;
    CHECK(gr_scene_copy(&copy, &s, &err) == GR_OK, "copy");
    CHECK(copy.grains.position != s.grains.position &&
              copy.grains.position[2] == s.grains.position[2],
          "deep copy");
    gr_scene_free(&copy);
    CHECK(copy.grains.position == NULL && copy.grains.n == 0, "free clears the arrays");
    gr_scene_free(&s);
    gr_scene_default(&s);
    CHECK(gr_scene_check(&s, &err) == GR_ERR_INVALID && strcmp(err.path, "/materials") == 0,
          "an empty scene fails at /materials: %s", err.path);
}

static void check_names_defaults(void)
{
    const char *stages[] = {"fill", "settle", "add_piston", "remove_plug", "discharge", "run"};
    for (int t = GR_STAGE_FILL; t <= GR_STAGE_RUN; t++)
        CHECK(strcmp(gr_stage_type_name((GrStageType)t), stages[t]) == 0, "stage name %d", t);
    const char *walls[] = {"plane", "cylinder", "base", "piston"};
    for (int t = GR_WALL_PLANE; t <= GR_WALL_PISTON; t++)
        CHECK(strcmp(gr_wall_type_name((GrWallType)t), walls[t]) == 0, "wall name %d", t);
    GrWall c = gr_wall_default(GR_WALL_CYLINDER);
    CHECK(c.z_min == -INFINITY && c.z_max == INFINITY, "open cylinder by default");
    GrScene s;
    gr_scene_default(&s);
    CHECK(s.numerics.dt == 5e-6 && s.numerics.sync_every == 10000 && s.seed == 1 &&
              s.gravity[2] == -9.81 && s.outputs.beverloo_c == 0.58 &&
              s.outputs.beverloo_k == 1.5 && s.numerics.max_overlap == 0.5 &&
              s.outputs.flow_window == 0.05 && s.outputs.series_interval == 1e-3,
          "documented defaults");
}

int main(void)
{
    check_depth();
    check_size_and_text();
    check_load();
    check_code_scene();
    check_names_defaults();
    return check_exit();
}
