/* Reads a general-form scene document into a GrScene, level by level, naming
 * the JSON pointer of every rejected value. Defaults that depend on the
 * grains (skin, exit depth, bin size, piston gap) are resolved here; the
 * engine-level consistency checks come afterwards (gr_scene_check). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "scene_internal.h"

/* Which optional members were present, for defaults that need d_max. */
typedef struct Given {
    int skin, exit_depth, bin_size;
    int gap[GR_MAX_STAGES];
    int pair[GR_MAX_MATERIALS][GR_MAX_MATERIALS];
} Given;

static int find_material(const GrScene *s, const char *name)
{
    for (int i = 0; i < s->nmaterials; i++)
        if (strcmp(s->materials[i].name, name) == 0)
            return i;
    return -1;
}

static int material_ref(SjCtx *c, const GrScene *s, const json_t *v, int *out)
{
    if (!json_is_string(v))
        return sj_fail(c, "a material name (string) is expected");
    int m = find_material(s, json_string_value(v));
    if (m < 0) {
        char list[400];
        size_t k = 0;
        list[0] = '\0';
        for (int i = 0; i < s->nmaterials && k < sizeof list; i++)
            k += (size_t)snprintf(list + k, sizeof list - k, "%s'%s'", i ? ", " : "",
                                  s->materials[i].name);
        return sj_fail(c, "unknown material '%s'; the materials are %s", json_string_value(v),
                       list);
    }
    *out = m;
    return 0;
}

static int material_member(SjCtx *c, const GrScene *s, const json_t *obj, const char *key,
                           int required, int *out)
{
    int failed = 0;
    json_t *v = sj_member(c, obj, key, required, &failed);
    if (failed)
        return -1;
    if (!v)
        return 0;
    size_t mark = sj_push_key(c, key);
    int rc = material_ref(c, s, v, out);
    sj_pop(c, mark);
    return rc < 0 ? -1 : 1;
}

/* ---- materials and contacts ------------------------------------------- */

static int read_materials(SjCtx *c, const json_t *root, GrScene *s)
{
    static const char *const keys[] = {"youngs_modulus", "poisson_ratio", "density", NULL};
    int failed = 0;
    json_t *mats = sj_member(c, root, "materials", 1, &failed);
    if (failed)
        return -1;
    size_t mark = sj_push_key(c, "materials");
    if (!json_is_object(mats))
        return sj_fail(c, "'materials' must be an object mapping names to materials");
    size_t n = json_object_size(mats);
    if (n < 1 || n > GR_MAX_MATERIALS)
        return sj_fail(c, "give 1 to %d materials, found %zu", GR_MAX_MATERIALS, n);
    const char *name;
    json_t *m;
    json_object_foreach(mats, name, m)
    {
        size_t mk = sj_push_key(c, name);
        size_t len = strlen(name);
        if (len == 0 || len >= GR_NAME_LEN)
            return sj_fail(c, "material names must have 1 to %d characters", GR_NAME_LEN - 1);
        if (sj_object(c, m, keys))
            return -1;
        GrMaterial *mat = &s->materials[s->nmaterials++];
        memcpy(mat->name, name, len + 1);
        if (sj_number(c, m, "youngs_modulus", 1, SJ_POSITIVE, &mat->youngs_modulus) < 0 ||
            sj_number(c, m, "poisson_ratio", 1, SJ_NONNEGATIVE, &mat->poisson_ratio) < 0 ||
            sj_number(c, m, "density", 1, SJ_POSITIVE, &mat->density) < 0)
            return -1;
        if (!(mat->poisson_ratio < 0.5))
            return sj_fail_at(c, "poisson_ratio", "'poisson_ratio' must be in [0, 0.5), found %g",
                              mat->poisson_ratio);
        sj_pop(c, mk);
    }
    sj_pop(c, mark);
    return 0;
}

static int read_contacts(SjCtx *c, const json_t *root, GrScene *s, Given *given)
{
    static const char *const keys[] = {"between", "restitution", "friction", NULL};
    int failed = 0;
    json_t *arr = sj_member(c, root, "contacts", 1, &failed);
    if (failed)
        return -1;
    size_t mark = sj_push_key(c, "contacts");
    if (!json_is_array(arr))
        return sj_fail(c, "'contacts' must be an array of contact laws");
    for (size_t i = 0; i < json_array_size(arr); i++) {
        json_t *e = json_array_get(arr, i);
        size_t mk = sj_push_index(c, i);
        if (sj_object(c, e, keys))
            return -1;
        json_t *between = sj_member(c, e, "between", 1, &failed);
        if (failed)
            return -1;
        size_t mb = sj_push_key(c, "between");
        if (!json_is_array(between) || json_array_size(between) != 2)
            return sj_fail(c, "'between' must be an array of two material names");
        int ab[2];
        for (size_t k = 0; k < 2; k++) {
            size_t mi = sj_push_index(c, k);
            if (material_ref(c, s, json_array_get(between, k), &ab[k]))
                return -1;
            sj_pop(c, mi);
        }
        if (given->pair[ab[0]][ab[1]])
            return sj_fail(c, "the pair ('%s', '%s') has two contact laws",
                           s->materials[ab[0]].name, s->materials[ab[1]].name);
        sj_pop(c, mb);
        GrPairLaw law;
        if (sj_number(c, e, "restitution", 1, SJ_ANY, &law.restitution) < 0 ||
            sj_number(c, e, "friction", 1, SJ_NONNEGATIVE, &law.friction) < 0)
            return -1;
        if (!(law.restitution > 0.0 && law.restitution <= 1.0))
            return sj_fail_at(c, "restitution", "'restitution' must be in (0, 1], found %g",
                              law.restitution);
        s->laws[ab[0]][ab[1]] = s->laws[ab[1]][ab[0]] = law;
        given->pair[ab[0]][ab[1]] = given->pair[ab[1]][ab[0]] = 1;
        sj_pop(c, mk);
    }
    sj_pop(c, mark);
    return 0;
}

/* Every pair that can touch needs a law: grain x grain and grain x wall. */
static int check_pairs(SjCtx *c, const GrScene *s, const Given *given)
{
    int used[GR_MAX_MATERIALS] = {0};
    if (s->fill.count > 0)
        used[s->fill.material] = 1;
    for (long i = 0; i < s->grains.n; i++)
        used[s->grains.material[i]] = 1;
    size_t mark = sj_push_key(c, "contacts");
    for (int a = 0; a < s->nmaterials; a++) {
        if (!used[a])
            continue;
        for (int b = a; b < s->nmaterials; b++)
            if (used[b] && !given->pair[a][b])
                return sj_fail(c,
                               "missing contact law between '%s' and '%s' (grains of both touch)",
                               s->materials[a].name, s->materials[b].name);
        for (int w = 0; w < s->nwalls; w++) {
            int b = s->walls[w].material;
            if (!given->pair[a][b])
                return sj_fail(c,
                               "missing contact law between '%s' and '%s' (grains touch wall '%s')",
                               s->materials[a].name, s->materials[b].name, s->walls[w].name);
        }
    }
    sj_pop(c, mark);
    return 0;
}

/* ---- grains ----------------------------------------------------------- */

static int read_fill(SjCtx *c, const json_t *f, GrScene *s)
{
    static const char *const keys[] = {"count",           "material",       "diameter",
                                       "diameter_spread", "region",         "packing_fraction",
                                       "velocity",        "follow_surface", NULL};
    static const char *const rkeys[] = {"center", "radius", "z_min", "height", NULL};
    GrFill *fill = &s->fill;
    long long count = 0;
    if (sj_object(c, f, keys) || sj_integer(c, f, "count", 1, 1, &count) < 0 ||
        material_member(c, s, f, "material", 1, &fill->material) < 0 ||
        sj_number(c, f, "diameter", 1, SJ_POSITIVE, &fill->diameter) < 0 ||
        sj_number(c, f, "diameter_spread", 0, SJ_NONNEGATIVE, &fill->diameter_spread) < 0 ||
        sj_number(c, f, "packing_fraction", 0, SJ_POSITIVE, &fill->packing_fraction) < 0 ||
        sj_number(c, f, "velocity", 0, SJ_ANY, &fill->velocity) < 0 ||
        sj_bool(c, f, "follow_surface", 0, &fill->follow_surface) < 0)
        return -1;
    fill->count = (long)count;
    if (!(fill->diameter_spread < 1.0))
        return sj_fail_at(c, "diameter_spread", "'diameter_spread' must be in [0, 1)");
    if (fill->packing_fraction > 0.35)
        return sj_fail_at(c, "packing_fraction",
                          "'packing_fraction' must be in (0, 0.35] (random insertion jams above)");
    int failed = 0;
    json_t *r = sj_member(c, f, "region", 1, &failed);
    if (failed)
        return -1;
    size_t mark = sj_push_key(c, "region");
    if (sj_object(c, r, rkeys) || sj_vector(c, r, "center", 0, fill->center, 2) < 0 ||
        sj_number(c, r, "radius", 1, SJ_POSITIVE, &fill->radius) < 0 ||
        sj_number(c, r, "z_min", 1, SJ_ANY, &fill->z_min) < 0 ||
        sj_number(c, r, "height", 1, SJ_POSITIVE, &fill->height) < 0)
        return -1;
    sj_pop(c, mark);
    return 0;
}

/* An array of n vectors (width 3) or scalars (width 1) at member key. */
static int read_rows(SjCtx *c, const json_t *obj, const char *key, long n, int width, double *out)
{
    json_t *a = json_object_get(obj, key);
    size_t mark = sj_push_key(c, key);
    if (!json_is_array(a))
        return sj_fail(c, "'%s' must be an array", key);
    if ((long)json_array_size(a) != n)
        return sj_fail(c, "'%s' has %zu entries but 'positions' has %ld", key, json_array_size(a),
                       n);
    for (long i = 0; i < n; i++) {
        size_t mi = sj_push_index(c, (size_t)i);
        json_t *e = json_array_get(a, (size_t)i);
        if (width == 1) {
            if (!json_is_number(e) || !isfinite(json_number_value(e)))
                return sj_fail(c, "expected a finite number");
            out[i] = json_number_value(e);
            if (!(out[i] > 0.0))
                return sj_fail(c, "diameters must be > 0, found %g", out[i]);
        } else if (sj_vector_value(c, e, &out[3 * i], 3)) {
            return -1;
        }
        sj_pop(c, mi);
    }
    sj_pop(c, mark);
    return 0;
}

/* The common 'material' and 'diameter' of a grain list, each flagged when
 * given; -1 when one is malformed (or the material required and absent). */
static int list_common(SjCtx *c, const GrScene *s, const json_t *l, int need_material, int *mat,
                       int *has_mat, double *d, int *has_d)
{
    *mat = -1;
    *d = 0.0;
    *has_mat = material_member(c, s, l, "material", need_material, mat);
    *has_d = sj_number(c, l, "diameter", 0, SJ_POSITIVE, d);
    return *has_mat < 0 || *has_d < 0 ? -1 : 0;
}

static int grains_nomem(SjCtx *c, long n)
{
    if (c->err)
        gr_error_set(c->err, GR_ERR_NOMEM, c->path, "out of memory for %ld grains", n);
    return -2;
}

/* grains.list.file: the grains of one frame of an H5MD particle file, all of
 * one material. */
static int read_list_file(SjCtx *c, const json_t *l, GrScene *s)
{
    static const char *const keys[] = {"file", "frame", "group", "material", "diameter", NULL};
    if (sj_object(c, l, keys))
        return -1;
    char file[GR_PATH_LEN], group[GR_NAME_LEN] = "";
    long long frame = -1;
    if (sj_string(c, l, "file", 1, file, sizeof file) < 0 ||
        sj_string(c, l, "group", 0, group, sizeof group) < 0)
        return -1;
    json_t *fr = json_object_get(l, "frame");
    if (fr && (!json_is_integer(fr)))
        return sj_fail_at(c, "frame", "'frame' must be an integer (negative: from the last)");
    if (fr)
        frame = json_integer_value(fr);
    if (!c->allow_files)
        return sj_fail_at(c, "file",
                          "grain files are read by local runs only (granary run); send the "
                          "grains inline as 'positions' and the rest");
    if (!file[0])
        return sj_fail_at(c, "file", "'file' must name an HDF5 file");
    char path[GR_PATH_LEN];
    if (file[0] != '/' && c->base_dir && c->base_dir[0]) {
        if ((size_t)snprintf(path, sizeof path, "%s/%s", c->base_dir, file) >= sizeof path)
            return sj_fail_at(c, "file", "the path is longer than %d characters", GR_PATH_LEN - 1);
    } else {
        snprintf(path, sizeof path, "%s", file);
    }
    char *abs = realpath(path, NULL);
    if (abs) {
        snprintf(path, sizeof path, "%s", abs);
        free(abs);
    }
    int mat, has_mat, has_d;
    double d;
    if (list_common(c, s, l, 1, &mat, &has_mat, &d, &has_d))
        return -1;
    GrGrainList *g = &s->grains;
    if (gr_grain_file_read(c, path, group, (long)frame, d, has_d, g))
        return -1;
    g->material = malloc((size_t)g->n * sizeof *g->material);
    if (!g->material)
        return grains_nomem(c, g->n);
    for (long i = 0; i < g->n; i++)
        g->material[i] = mat;
    return 0;
}

static int read_list(SjCtx *c, const json_t *l, GrScene *s)
{
    static const char *const keys[] = {"material",           "diameter",  "positions", "velocities",
                                       "angular_velocities", "diameters", "materials", NULL};
    if (json_is_object(l) && json_object_get(l, "file"))
        return read_list_file(c, l, s);
    if (sj_object(c, l, keys))
        return -1;
    int failed = 0;
    json_t *pos = sj_member(c, l, "positions", 1, &failed);
    if (failed)
        return -1;
    if (!json_is_array(pos) || json_array_size(pos) == 0)
        return sj_fail_at(c, "positions", "'positions' must be a non-empty array of [x, y, z]");
    long n = (long)json_array_size(pos);
    GrGrainList *g = &s->grains;
    g->n = n;
    g->position = calloc((size_t)n * 3, sizeof(double));
    g->velocity = calloc((size_t)n * 3, sizeof(double));
    g->angular_velocity = calloc((size_t)n * 3, sizeof(double));
    g->diameter = calloc((size_t)n, sizeof(double));
    g->material = calloc((size_t)n, sizeof(int));
    if (!g->position || !g->velocity || !g->angular_velocity || !g->diameter || !g->material)
        return grains_nomem(c, n);
    int mat, has_mat, has_d;
    double d;
    if (list_common(c, s, l, 0, &mat, &has_mat, &d, &has_d))
        return -1;
    if (read_rows(c, l, "positions", n, 3, g->position))
        return -1;
    if (json_object_get(l, "velocities") && read_rows(c, l, "velocities", n, 3, g->velocity))
        return -1;
    if (json_object_get(l, "angular_velocities") &&
        read_rows(c, l, "angular_velocities", n, 3, g->angular_velocity))
        return -1;
    if (json_object_get(l, "diameters")) {
        if (read_rows(c, l, "diameters", n, 1, g->diameter))
            return -1;
    } else if (has_d) {
        for (long i = 0; i < n; i++)
            g->diameter[i] = d;
    } else {
        return sj_fail_at(c, "diameter", "missing required field 'diameter' (or 'diameters')");
    }
    json_t *mats = json_object_get(l, "materials");
    if (mats) {
        size_t mark = sj_push_key(c, "materials");
        if (!json_is_array(mats) || (long)json_array_size(mats) != n)
            return sj_fail(c, "'materials' must be an array with one name per position (%ld)", n);
        for (long i = 0; i < n; i++) {
            size_t mi = sj_push_index(c, (size_t)i);
            if (material_ref(c, s, json_array_get(mats, (size_t)i), &g->material[i]))
                return -1;
            sj_pop(c, mi);
        }
        sj_pop(c, mark);
    } else if (has_mat) {
        for (long i = 0; i < n; i++)
            g->material[i] = mat;
    } else {
        return sj_fail_at(c, "material", "missing required field 'material' (or 'materials')");
    }
    return 0;
}

static int read_grains(SjCtx *c, const json_t *root, GrScene *s)
{
    static const char *const keys[] = {"fill", "list", NULL};
    int failed = 0;
    json_t *g = sj_member(c, root, "grains", 1, &failed);
    if (failed)
        return -1;
    size_t mark = sj_push_key(c, "grains");
    if (sj_object(c, g, keys))
        return -1;
    json_t *f = json_object_get(g, "fill"), *l = json_object_get(g, "list");
    if (!f && !l)
        return sj_fail(c, "give 'fill' and/or 'list'");
    if (f) {
        size_t m = sj_push_key(c, "fill");
        if (read_fill(c, f, s))
            return -1;
        sj_pop(c, m);
    }
    if (l) {
        size_t m = sj_push_key(c, "list");
        int rc = read_list(c, l, s);
        if (rc)
            return rc;
        sj_pop(c, m);
    }
    sj_pop(c, mark);
    return 0;
}

/* ---- walls ------------------------------------------------------------ */

static int wall_type(const char *name, GrWallType *out)
{
    for (int t = GR_WALL_PLANE; t <= GR_WALL_PISTON; t++)
        if (strcmp(name, gr_wall_type_name((GrWallType)t)) == 0) {
            *out = (GrWallType)t;
            return 0;
        }
    return -1;
}

static int read_wall(SjCtx *c, const json_t *w, GrScene *s, GrWall *wall)
{
    static const char *const plane[] = {"name", "type", "material", "point", "normal", NULL};
    static const char *const cyl[] = {"name",   "type",  "material", "center",
                                      "radius", "z_min", "z_max",    NULL};
    static const char *const base[] = {
        "name", "type", "material", "center", "z", "orifice_diameter", "plugged", NULL};
    static const char *const piston[] = {"name", "type",       "material", "center", "radius",
                                         "mass", "overweight", "z_start",  NULL};
    static const char *const *const allowed[] = {plane, cyl, base, piston};
    char tname[32];
    if (!json_is_object(w))
        return sj_fail(c, "a wall must be an object");
    if (sj_string(c, w, "type", 1, tname, sizeof tname) < 0)
        return -1;
    GrWallType type;
    if (wall_type(tname, &type))
        return sj_fail_at(c, "type", "unknown wall type '%s'; use plane, cylinder, base or piston",
                          tname);
    *wall = gr_wall_default(type);
    if (sj_object(c, w, allowed[type]) ||
        sj_string(c, w, "name", 0, wall->name, sizeof wall->name) < 0 ||
        material_member(c, s, w, "material", 1, &wall->material) < 0)
        return -1;
    double orifice = 0.0;
    int rc = 0;
    switch (type) {
    case GR_WALL_PLANE: {
        if (sj_vector(c, w, "point", 1, wall->point, 3) < 0 ||
            sj_vector(c, w, "normal", 1, wall->normal, 3) < 0)
            return -1;
        double *n = wall->normal;
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (!(len > 1e-12) || !isfinite(len))
            return sj_fail_at(c, "normal", "the normal must be a non-zero vector");
        for (int k = 0; k < 3; k++)
            n[k] /= len;
        break;
    }
    case GR_WALL_CYLINDER:
        if (sj_vector(c, w, "center", 0, wall->center, 2) < 0 ||
            sj_number(c, w, "radius", 1, SJ_POSITIVE, &wall->radius) < 0 ||
            sj_number(c, w, "z_min", 0, SJ_ANY, &wall->z_min) < 0 ||
            sj_number(c, w, "z_max", 0, SJ_ANY, &wall->z_max) < 0)
            return -1;
        if (!(wall->z_max > wall->z_min))
            return sj_fail_at(c, "z_max", "'z_max' must be above 'z_min'");
        break;
    case GR_WALL_BASE:
        if (sj_vector(c, w, "center", 0, wall->center, 2) < 0 ||
            sj_number(c, w, "z", 1, SJ_ANY, &wall->z) < 0 ||
            sj_number(c, w, "orifice_diameter", 1, SJ_NONNEGATIVE, &orifice) < 0 ||
            sj_bool(c, w, "plugged", 0, &wall->plugged) < 0)
            return -1;
        wall->orifice_radius = 0.5 * orifice;
        break;
    case GR_WALL_PISTON: {
        int has_mass, has_over;
        if (sj_vector(c, w, "center", 0, wall->center, 2) < 0 ||
            sj_number(c, w, "radius", 1, SJ_POSITIVE, &wall->radius) < 0 ||
            (has_mass = sj_number(c, w, "mass", 0, SJ_POSITIVE, &wall->mass)) < 0 ||
            (has_over = sj_number(c, w, "overweight", 0, SJ_POSITIVE, &wall->overweight)) < 0 ||
            (rc = sj_number(c, w, "z_start", 0, SJ_ANY, &wall->z_start)) < 0)
            return -1;
        if (has_mass == has_over)
            return sj_fail(c, "a piston needs exactly one of 'mass' (kg) and 'overweight' (W/W_D)");
        wall->active_at_start = rc == 1;
        if (has_over && wall->active_at_start)
            return sj_fail_at(c, "overweight",
                              "'overweight' is measured in W_D of the settled packing: the piston "
                              "must be laid by an add_piston stage (no 'z_start'), or give 'mass'");
        break;
    }
    }
    return 0;
}

static int read_walls(SjCtx *c, const json_t *root, GrScene *s)
{
    json_t *arr = json_object_get(root, "walls");
    if (!arr)
        return 0;
    size_t mark = sj_push_key(c, "walls");
    if (!json_is_array(arr))
        return sj_fail(c, "'walls' must be an array");
    if (json_array_size(arr) > GR_MAX_WALLS)
        return sj_fail(c, "at most %d walls, found %zu", GR_MAX_WALLS, json_array_size(arr));
    for (size_t i = 0; i < json_array_size(arr); i++) {
        size_t mi = sj_push_index(c, i);
        GrWall *wall = &s->walls[i];
        if (read_wall(c, json_array_get(arr, i), s, wall))
            return -1;
        for (size_t j = 0; j < i; j++)
            if (strcmp(s->walls[j].name, wall->name) == 0)
                return sj_fail_at(c, "name", "wall name '%s' is already used by /walls/%zu",
                                  wall->name, j);
        s->nwalls = (int)i + 1;
        sj_pop(c, mi);
    }
    sj_pop(c, mark);
    return 0;
}

/* ---- stages ----------------------------------------------------------- */

static int stage_type(const char *name, GrStageType *out)
{
    for (int t = GR_STAGE_FILL; t <= GR_STAGE_RUN; t++)
        if (strcmp(name, gr_stage_type_name((GrStageType)t)) == 0) {
            *out = (GrStageType)t;
            return 0;
        }
    return -1;
}

static int wall_ref(SjCtx *c, const json_t *st, const GrScene *s, int *out)
{
    char name[GR_NAME_LEN];
    if (sj_string(c, st, "wall", 1, name, sizeof name) < 0)
        return -1;
    for (int w = 0; w < s->nwalls; w++)
        if (strcmp(s->walls[w].name, name) == 0) {
            *out = w;
            return 0;
        }
    char list[600];
    size_t k = 0;
    list[0] = '\0';
    for (int w = 0; w < s->nwalls && k < sizeof list; w++)
        k += (size_t)snprintf(list + k, sizeof list - k, "%s'%s'", w ? ", " : "", s->walls[w].name);
    return sj_fail_at(c, "wall", "unknown wall '%s'; the walls are %s", name,
                      s->nwalls ? list : "(none)");
}

static int read_stage(SjCtx *c, const json_t *st, GrScene *s, GrStage *stage, int *gap_given)
{
    static const char *const fill[] = {"name", "type", "max_time", "timeout_is_error", NULL};
    static const char *const settle[] = {
        "name", "type", "ke_per_grain", "max_time", "timeout_is_error", NULL};
    static const char *const piston[] = {"name", "type", "wall", "gap", "ramp_time", NULL};
    static const char *const plug[] = {"name", "type", "wall", NULL};
    static const char *const discharge[] = {
        "name", "type", "grains_left", "stall_time", "max_time", "timeout_is_error", NULL};
    static const char *const run[] = {"name", "type", "time", NULL};
    static const char *const *const allowed[] = {fill, settle, piston, plug, discharge, run};
    char tname[32];
    if (!json_is_object(st))
        return sj_fail(c, "a stage must be an object");
    if (sj_string(c, st, "type", 1, tname, sizeof tname) < 0)
        return -1;
    GrStageType type;
    if (stage_type(tname, &type))
        return sj_fail_at(c, "type",
                          "unknown stage type '%s'; use fill, settle, add_piston, remove_plug, "
                          "discharge or run",
                          tname);
    *stage = gr_stage_default(type);
    if (sj_object(c, st, allowed[type]) ||
        sj_string(c, st, "name", 0, stage->name, sizeof stage->name) < 0)
        return -1;
    long long left = 0;
    int rc = 0;
    switch (type) {
    case GR_STAGE_SETTLE:
        if (sj_number(c, st, "ke_per_grain", 0, SJ_POSITIVE, &stage->ke_per_grain) < 0)
            return -1;
        /* fall through */
    case GR_STAGE_FILL:
        if (sj_number(c, st, "max_time", 0, SJ_NONNEGATIVE, &stage->max_time) < 0 ||
            sj_bool(c, st, "timeout_is_error", 0, &stage->timeout_is_error) < 0)
            return -1;
        break;
    case GR_STAGE_ADD_PISTON:
        if (wall_ref(c, st, s, &stage->wall) ||
            (rc = sj_number(c, st, "gap", 0, SJ_NONNEGATIVE, &stage->gap)) < 0 ||
            sj_number(c, st, "ramp_time", 0, SJ_NONNEGATIVE, &stage->ramp_time) < 0)
            return -1;
        *gap_given = rc == 1;
        break;
    case GR_STAGE_REMOVE_PLUG:
        if (wall_ref(c, st, s, &stage->wall))
            return -1;
        break;
    case GR_STAGE_DISCHARGE:
        left = stage->grains_left;
        if (sj_integer(c, st, "grains_left", 0, 0, &left) < 0 ||
            sj_number(c, st, "stall_time", 0, SJ_NONNEGATIVE, &stage->stall_time) < 0 ||
            sj_number(c, st, "max_time", 0, SJ_NONNEGATIVE, &stage->max_time) < 0 ||
            sj_bool(c, st, "timeout_is_error", 0, &stage->timeout_is_error) < 0)
            return -1;
        stage->grains_left = (long)left;
        break;
    case GR_STAGE_RUN:
        if (sj_number(c, st, "time", 1, SJ_POSITIVE, &stage->max_time) < 0)
            return -1;
        break;
    }
    return 0;
}

static int read_stages(SjCtx *c, const json_t *root, GrScene *s, Given *given)
{
    int failed = 0;
    json_t *arr = sj_member(c, root, "stages", 1, &failed);
    if (failed)
        return -1;
    size_t mark = sj_push_key(c, "stages");
    if (!json_is_array(arr))
        return sj_fail(c, "'stages' must be an array");
    size_t n = json_array_size(arr);
    if (n < 1 || n > GR_MAX_STAGES)
        return sj_fail(c, "give 1 to %d stages, found %zu", GR_MAX_STAGES, n);
    for (size_t i = 0; i < n; i++) {
        size_t mi = sj_push_index(c, i);
        GrStage *st = &s->stages[i];
        if (read_stage(c, json_array_get(arr, i), s, st, &given->gap[i]))
            return -1;
        for (size_t j = 0; j < i; j++)
            if (strcmp(s->stages[j].name, st->name) == 0)
                return sj_fail_at(c, "name",
                                  "stage name '%s' is already used by /stages/%zu (names "
                                  "default to the type; name repeated stages)",
                                  st->name, j);
        s->nstages = (int)i + 1;
        sj_pop(c, mi);
    }
    sj_pop(c, mark);
    return 0;
}

/* ---- outputs and numerics --------------------------------------------- */

static int read_outputs(SjCtx *c, const json_t *root, GrScene *s, Given *given)
{
    static const char *const keys[] = {"series_interval", "fields",   "particles",
                                       "flow_window",     "beverloo", NULL};
    static const char *const fkeys[] = {"every", "bin_size", NULL};
    static const char *const pkeys[] = {"every", "all_stages", NULL};
    static const char *const bkeys[] = {"c", "k", NULL};
    json_t *o = json_object_get(root, "outputs");
    if (!o)
        return 0;
    GrOutputs *out = &s->outputs;
    size_t mark = sj_push_key(c, "outputs");
    if (sj_object(c, o, keys) ||
        sj_number(c, o, "series_interval", 0, SJ_NONNEGATIVE, &out->series_interval) < 0 ||
        sj_number(c, o, "flow_window", 0, SJ_POSITIVE, &out->flow_window) < 0)
        return -1;
    json_t *f = json_object_get(o, "fields");
    long long every;
    int rc;
    if (f) {
        size_t m = sj_push_key(c, "fields");
        if (sj_object(c, f, fkeys) || (rc = sj_integer(c, f, "every", 0, 0, &every)) < 0 ||
            (given->bin_size = sj_number(c, f, "bin_size", 0, SJ_POSITIVE, &out->bin_size)) < 0)
            return -1;
        if (rc == 1)
            out->field_every = (long)every;
        sj_pop(c, m);
    }
    json_t *p = json_object_get(o, "particles");
    if (p) {
        size_t m = sj_push_key(c, "particles");
        if (sj_object(c, p, pkeys) || (rc = sj_integer(c, p, "every", 0, 0, &every)) < 0 ||
            sj_bool(c, p, "all_stages", 0, &out->particles_all_stages) < 0)
            return -1;
        if (rc == 1)
            out->particles_every = (long)every;
        sj_pop(c, m);
    }
    json_t *b = json_object_get(o, "beverloo");
    if (b) {
        size_t m = sj_push_key(c, "beverloo");
        if (sj_object(c, b, bkeys) || sj_number(c, b, "c", 0, SJ_POSITIVE, &out->beverloo_c) < 0 ||
            sj_number(c, b, "k", 0, SJ_NONNEGATIVE, &out->beverloo_k) < 0)
            return -1;
        sj_pop(c, m);
    }
    sj_pop(c, mark);
    return 0;
}

static int read_numerics(SjCtx *c, const json_t *root, GrScene *s, Given *given)
{
    static const char *const keys[] = {
        "dt",         "skin",       "max_overlap", "check_dt", "expected_max_speed",
        "exit_depth", "sync_every", "history",     NULL};
    json_t *o = json_object_get(root, "numerics");
    if (!o)
        return 0;
    GrNumerics *n = &s->numerics;
    size_t mark = sj_push_key(c, "numerics");
    long long sync = 0;
    int rc;
    if (sj_object(c, o, keys) || sj_number(c, o, "dt", 0, SJ_POSITIVE, &n->dt) < 0 ||
        (given->skin = sj_number(c, o, "skin", 0, SJ_POSITIVE, &n->skin)) < 0 ||
        sj_number(c, o, "max_overlap", 0, SJ_POSITIVE, &n->max_overlap) < 0 ||
        sj_bool(c, o, "check_dt", 0, &n->check_dt) < 0 ||
        sj_number(c, o, "expected_max_speed", 0, SJ_NONNEGATIVE, &n->expected_max_speed) < 0 ||
        (given->exit_depth = sj_number(c, o, "exit_depth", 0, SJ_NONNEGATIVE, &n->exit_depth)) <
            0 ||
        (rc = sj_integer(c, o, "sync_every", 0, 1, &sync)) < 0)
        return -1;
    if (rc == 1)
        n->sync_every = (long)sync;
    if (n->max_overlap > 0.5)
        return sj_fail_at(c, "max_overlap", "'max_overlap' must be in (0, 0.5]");
    char hist[64];
    if ((rc = sj_string(c, o, "history", 0, hist, sizeof hist)) < 0)
        return -1;
    if (rc == 1) {
        if (strcmp(hist, gr_history_mode_name(GR_HISTORY_CONTACT)) == 0)
            n->history = GR_HISTORY_CONTACT;
        else if (strcmp(hist, gr_history_mode_name(GR_HISTORY_REBUILD)) == 0)
            n->history = GR_HISTORY_REBUILD;
        else
            return sj_fail_at(c, "history",
                              "unknown history '%s'; use \"contact\" (cleared when a contact "
                              "ends) or \"rebuild\" (kept until the next neighbour rebuild, "
                              "as LIGGGHTS)",
                              hist);
    }
    sj_pop(c, mark);
    return 0;
}

/* ---- the document ----------------------------------------------------- */

int gr_scene_from_json(SjCtx *c, const json_t *root, GrScene *s)
{
    static const char *const keys[] = {"name",     "seed",     "gravity", "materials",
                                       "contacts", "grains",   "walls",   "stages",
                                       "outputs",  "numerics", NULL};
    Given given;
    memset(&given, 0, sizeof given);
    gr_scene_default(s);
    snprintf(s->name, sizeof s->name, "scene");
    long long seed = 1;
    if (sj_object(c, root, keys) || sj_string(c, root, "name", 0, s->name, sizeof s->name) < 0 ||
        sj_integer(c, root, "seed", 0, 0, &seed) < 0 ||
        sj_vector(c, root, "gravity", 0, s->gravity, 3) < 0 || read_materials(c, root, s) ||
        read_contacts(c, root, s, &given) || read_grains(c, root, s) || read_walls(c, root, s) ||
        check_pairs(c, s, &given) || read_stages(c, root, s, &given) ||
        read_outputs(c, root, s, &given) || read_numerics(c, root, s, &given))
        return -1;
    s->seed = (uint64_t)seed;
    double dmax = gr_scene_max_diameter(s);
    if (!given.skin)
        s->numerics.skin = 0.15 * dmax;
    if (!given.exit_depth)
        s->numerics.exit_depth = dmax;
    if (!given.bin_size)
        s->outputs.bin_size = dmax;
    for (int i = 0; i < s->nstages; i++)
        if (s->stages[i].type == GR_STAGE_ADD_PISTON && !given.gap[i])
            s->stages[i].gap = 0.2 * dmax;
    return 0;
}
