/* Valid scenes: every example in api/scenes and tests/scenes/valid parses,
 * writes back to JSON that re-parses to the same scene, and the shorthand's
 * expansion and the time scales match hand computations. */
#include <dirent.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "granary/scene_json.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Field-by-field comparison; returns the first differing field or NULL.
 * Exact equality on purpose: the writer prints round-tripping doubles. */
static const char *scene_diff(const GrScene *a, const GrScene *b)
{
#define SAME(f)                                                                                    \
    do {                                                                                           \
        if (memcmp(&a->f, &b->f, sizeof a->f) != 0)                                                \
            return #f;                                                                             \
    } while (0)
    SAME(name);
    SAME(seed);
    SAME(gravity);
    SAME(nmaterials);
    for (int i = 0; i < a->nmaterials; i++) {
        SAME(materials[i]);
        for (int j = 0; j < a->nmaterials; j++)
            SAME(laws[i][j]);
    }
    SAME(fill.count);
    if (a->fill.count > 0)
        SAME(fill);
    SAME(grains.n);
    long n = a->grains.n;
    if (n > 0) {
        if (memcmp(a->grains.position, b->grains.position, 3 * n * sizeof(double)))
            return "grains.position";
        if (memcmp(a->grains.velocity, b->grains.velocity, 3 * n * sizeof(double)))
            return "grains.velocity";
        if (memcmp(a->grains.angular_velocity, b->grains.angular_velocity, 3 * n * sizeof(double)))
            return "grains.angular_velocity";
        if (memcmp(a->grains.diameter, b->grains.diameter, n * sizeof(double)))
            return "grains.diameter";
        if (memcmp(a->grains.material, b->grains.material, n * sizeof(int)))
            return "grains.material";
    }
    SAME(nwalls);
    for (int i = 0; i < a->nwalls; i++) {
        SAME(walls[i].name);
        SAME(walls[i].type);
        SAME(walls[i].material);
        SAME(walls[i].point);
        SAME(walls[i].normal);
        SAME(walls[i].center);
        SAME(walls[i].radius);
        SAME(walls[i].z_min);
        SAME(walls[i].z_max);
        SAME(walls[i].z);
        SAME(walls[i].orifice_radius);
        SAME(walls[i].plugged);
        SAME(walls[i].mass);
        SAME(walls[i].overweight);
        SAME(walls[i].active_at_start);
        SAME(walls[i].z_start);
    }
    SAME(nstages);
    for (int i = 0; i < a->nstages; i++)
        SAME(stages[i]);
    SAME(outputs);
    SAME(numerics);
#undef SAME
    return NULL;
}

static void check_round_trip(const char *file, const GrScene *s)
{
    char *json = gr_scene_to_json(s);
    CHECK(json != NULL, "%s: gr_scene_to_json failed", file);
    if (!json)
        return;
    GrScene back;
    GrError err;
    GrStatus st = gr_scene_parse(json, strlen(json), &back, &err);
    CHECK(st == GR_OK, "%s: re-parse failed at '%s': %s", file, err.path, err.message);
    if (st == GR_OK) {
        const char *diff = scene_diff(s, &back);
        CHECK(diff == NULL, "%s: round trip changed %s", file, diff);
        /* Writing twice gives the same text: the form is canonical. */
        char *again = gr_scene_to_json(&back);
        CHECK(again && strcmp(again, json) == 0, "%s: second write differs", file);
        free(again);
        gr_scene_free(&back);
    }
    free(json);
}

static int check_dir(const char *dir)
{
    DIR *d = opendir(dir);
    CHECK(d != NULL, "cannot open %s", dir);
    if (!d)
        return 0;
    int count = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        size_t len = strlen(e->d_name);
        if (len < 6 || strcmp(e->d_name + len - 5, ".json") != 0)
            continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        GrScene s;
        GrError err;
        GrStatus st = gr_scene_load(path, &s, &err);
        CHECK(st == GR_OK, "%s rejected at '%s': %s", path, err.path, err.message);
        if (st != GR_OK)
            continue;
        count++;
        GrDtLimit lim = gr_scene_dt_limit(&s);
        printf("  %-32s ok: dt %.3g, limit %.3g (t_R %.3g, t_c %.3g at %.3g m/s)\n", e->d_name,
               s.numerics.dt, lim.limit, lim.rayleigh_time, lim.contact_time, lim.max_speed);
        check_round_trip(path, &s);
        GrScene copy;
        CHECK(gr_scene_copy(&copy, &s, &err) == GR_OK, "%s: copy failed", path);
        CHECK(scene_diff(&s, &copy) == NULL, "%s: copy differs", path);
        gr_scene_free(&copy);
        gr_scene_free(&s);
    }
    closedir(d);
    return count;
}

static GrStatus load(const char *path, GrScene *s)
{
    GrError err;
    GrStatus st = gr_scene_load(path, s, &err);
    CHECK(st == GR_OK, "%s: %s %s", path, err.path, err.message);
    return st;
}

static int find_wall(const GrScene *s, GrWallType type)
{
    for (int i = 0; i < s->nwalls; i++)
        if (s->walls[i].type == type)
            return i;
    return -1;
}

static void check_expansion(void)
{
    GrScene s;
    /* Overweight 20: the piston keeps it in W_D, a mass only once the engine
     * has measured rho_b on the settled packing (test_physics_forced_end). */
    if (load("../api/scenes/silo-small-forced.json", &s) == GR_OK) {
        int p = find_wall(&s, GR_WALL_PISTON);
        CHECK(p >= 0, "no piston in the forced silo");
        if (p >= 0) {
            CHECK(s.walls[p].overweight == 20.0 && s.walls[p].mass == 0.0,
                  "piston given as 20 W_D, no mass yet: %g W_D, %g kg", s.walls[p].overweight,
                  s.walls[p].mass);
            CHECK_REL(s.walls[p].radius, 0.01 - 0.05e-3, 1e-12, "piston radius (m)");
            CHECK(!s.walls[p].active_at_start, "the piston waits for add_piston");
        }
        CHECK(s.nstages == 6, "fill, settle, add_piston, settle, remove_plug, discharge: %d",
              s.nstages);
        CHECK(s.fill.count == 14000, "grain count %ld", s.fill.count);
        int b = find_wall(&s, GR_WALL_BASE);
        CHECK(b >= 0 && s.walls[b].plugged && s.walls[b].orifice_radius == 0.005,
              "plugged base with a 10 mm orifice");
        CHECK_REL(s.numerics.skin, 0.15e-3, 1e-12, "default skin = 0.15 d (m)");
        CHECK_REL(s.outputs.bin_size, 1e-3, 1e-12, "default bin size = d (m)");
        CHECK(s.outputs.field_every == 5000, "fields every %ld", s.outputs.field_every);
        gr_scene_free(&s);
    }
    /* Paper silo: count = round(0.6 pi Rs^2 h / (pi d^3 / 6)) for h = 0.36 m. */
    if (load("../api/scenes/silo-paper.json", &s) == GR_OK) {
        double expect = round(0.6 * M_PI * 0.015 * 0.015 * 0.36 / (M_PI * 1e-9 / 6.0));
        CHECK_ABS((double)s.fill.count, expect, 0.0, "grain count from fill_height 0.36 m");
        CHECK_ABS((double)s.fill.count, 291600.0, 0.0, "grain count by hand");
        int c = find_wall(&s, GR_WALL_CYLINDER);
        CHECK(c >= 0, "no cylinder");
        if (c >= 0)
            /* open at the top, so no grain bouncing off the pour leaves over a rim */
            CHECK(isinf(s.walls[c].z_max) && s.walls[c].z_max > 0 && s.walls[c].z_min == 0.0,
                  "cylinder from z = 0, open at the top: z_min %g z_max %g", s.walls[c].z_min,
                  s.walls[c].z_max);
        CHECK_REL(s.fill.radius, 0.015 - 0.0005, 1e-12, "fill radius Rs - d/2 (m)");
        CHECK(find_wall(&s, GR_WALL_PISTON) < 0, "free discharge has no piston");
        GrDtLimit lim = gr_scene_dt_limit(&s);
        CHECK_REL(lim.rayleigh_time, 1.62e-5, 0.01, "Rayleigh time of the paper's grains (s)");
        CHECK(s.numerics.dt <= lim.limit, "dt 5e-6 within the limit %g", lim.limit);
        gr_scene_free(&s);
    }
    if (load("../api/scenes/silo-paper-forced.json", &s) == GR_OK) {
        int p = find_wall(&s, GR_WALL_PISTON);
        CHECK(p >= 0 && s.walls[p].overweight == 114.0, "the paper's forced silo: 114 W_D");
        gr_scene_free(&s);
    }
}

/* The limit computed by hand for a scene built in code. */
static void check_dt_limit_by_hand(void)
{
    GrScene s;
    gr_scene_default(&s);
    s.nmaterials = 1;
    snprintf(s.materials[0].name, GR_NAME_LEN, "glass");
    s.materials[0] = (GrMaterial){"glass", 7e7, 0.25, 2500.0};
    s.fill.count = 10;
    s.fill.diameter = 1e-3;
    s.numerics.expected_max_speed = 1.0;
    GrDtLimit lim = gr_scene_dt_limit(&s);
    double g = 7e7 / 2.5, r = 5e-4;
    double tr = M_PI * r * sqrt(2500.0 / g) / (0.1631 * 0.25 + 0.8766);
    CHECK_REL(lim.rayleigh_time, tr, 1e-12, "t_R formula (s)");
    CHECK_REL(lim.rayleigh_time, 1.62e-5, 0.01, "t_R paper value (s)");
    /* grain-grain: R* = R/2, m* = m/2, Y* = Y / (2 (1 - nu^2)) */
    double m = 2500.0 * M_PI * 1e-9 / 6.0;
    double ys = 7e7 / (2.0 * (1.0 - 0.0625));
    double dmax = pow(15.0 * 0.5 * m / (16.0 * ys * sqrt(0.5 * r)), 0.4);
    CHECK_REL(lim.contact_time, 2.94328 * dmax, 1e-12, "t_c grain-grain at 1 m/s (s)");
    CHECK_REL(lim.contact_time, 4.7e-5, 0.02, "t_c reference at 1 m/s (s)");
    /* the fractions of the time-step study (tests/bench/RESULTS.md) */
    CHECK_REL(lim.limit, fmin(0.65 * tr, 2.94328 * dmax / 4.0), 1e-12, "dt limit (s)");
}

/* The expanded shorthand is complete general form and parses to the same scene. */
static void check_expand(const char *file)
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = fopen(file, "rb");
    CHECK(f != NULL, "cannot open %s", file);
    if (!f)
        return;
    text = malloc(1 << 16);
    if (text)
        len = fread(text, 1, 1 << 16, f);
    fclose(f);
    if (!text)
        return;
    GrError err;
    char *general = gr_scene_expand_json(text, len, &err);
    CHECK(general != NULL, "%s: expand failed at '%s': %s", file, err.path, err.message);
    CHECK(general && !strstr(general, "\"silo\""), "%s: expansion still has the shorthand", file);
    GrScene a, b;
    if (general && gr_scene_parse(text, len, &a, &err) == GR_OK) {
        CHECK(gr_scene_parse(general, strlen(general), &b, &err) == GR_OK,
              "%s: expanded form rejected at '%s': %s", file, err.path, err.message);
        if (b.nmaterials) {
            const char *diff = scene_diff(&a, &b);
            CHECK(diff == NULL, "%s: expansion changed %s", file, diff);
            gr_scene_free(&b);
        }
        gr_scene_free(&a);
    }
    free(general);
    free(text);
}

int main(void)
{
    check_expand("../api/scenes/silo-small-forced.json");
    check_expand("../api/scenes/silo-paper.json");
    int n = check_dir("../api/scenes");
    CHECK(n >= 7, "api/scenes holds %d valid scenes, expected at least 7", n);
    check_dir("scenes/valid");
    check_expansion();
    check_dt_limit_by_hand();
    return check_exit();
}
