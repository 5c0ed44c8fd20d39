/* The `silo` shorthand: a flat-bottomed cylindrical silo with a centred
 * orifice, poured, settled, optionally loaded by a piston, then discharged.
 * Expands into the general form, which the ordinary reader then parses; the
 * geometry is checked here first so that errors name the shorthand's fields. */
#include <math.h>
#include <string.h>

#include "scene_internal.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Solid fraction assumed for a poured packing when converting a fill height
 * into a grain count (the paper's packings are close to 0.6). Only that
 * conversion assumes it: rho_b, W_D and Q_B are measured on the settled
 * packing (gr_packing_measure). */
#define SILO_SOLID_FRACTION 0.6

typedef struct Silo {
    double ds, orifice, d, fill_height, overweight, bulk_density;
    long long count;
    double youngs, poisson, density, restitution, friction;
    double settle_ke, settle_max_time, discharge_max_time, stall_time;
} Silo;

static int read_material(SjCtx *c, const json_t *silo, Silo *p)
{
    static const char *const keys[] = {"youngs_modulus", "poisson_ratio", "density",
                                       "restitution",    "friction",      NULL};
    json_t *m = json_object_get(silo, "material");
    if (!m)
        return 0;
    size_t mark = sj_push_key(c, "material");
    if (sj_object(c, m, keys) ||
        sj_number(c, m, "youngs_modulus", 0, SJ_POSITIVE, &p->youngs) < 0 ||
        sj_number(c, m, "poisson_ratio", 0, SJ_NONNEGATIVE, &p->poisson) < 0 ||
        sj_number(c, m, "density", 0, SJ_POSITIVE, &p->density) < 0 ||
        sj_number(c, m, "restitution", 0, SJ_POSITIVE, &p->restitution) < 0 ||
        sj_number(c, m, "friction", 0, SJ_NONNEGATIVE, &p->friction) < 0)
        return -1;
    if (!(p->poisson < 0.5))
        return sj_fail_at(c, "poisson_ratio", "'poisson_ratio' must be in [0, 0.5)");
    if (!(p->restitution <= 1.0))
        return sj_fail_at(c, "restitution", "'restitution' must be in (0, 1]");
    sj_pop(c, mark);
    return 0;
}

static int read_silo(SjCtx *c, const json_t *silo, Silo *p)
{
    static const char *const keys[] = {"silo_diameter",
                                       "orifice_diameter",
                                       "grain_diameter",
                                       "grain_count",
                                       "fill_height",
                                       "overweight",
                                       "bulk_density",
                                       "material",
                                       "settle_ke",
                                       "settle_max_time",
                                       "discharge_max_time",
                                       "stall_time",
                                       NULL};
    *p = (Silo){.youngs = 7e7,
                .poisson = 0.25,
                .density = 2500.0,
                .restitution = 0.95,
                .friction = 0.5,
                .settle_ke = 5e-12,
                .settle_max_time = 3.0,
                .discharge_max_time = 60.0,
                .stall_time = 0.5};
    size_t mark = sj_push_key(c, "silo");
    int has_count, has_height, has_bulk;
    if (sj_object(c, silo, keys) ||
        sj_number(c, silo, "silo_diameter", 1, SJ_POSITIVE, &p->ds) < 0 ||
        sj_number(c, silo, "orifice_diameter", 1, SJ_POSITIVE, &p->orifice) < 0 ||
        sj_number(c, silo, "grain_diameter", 1, SJ_POSITIVE, &p->d) < 0 ||
        (has_count = sj_integer(c, silo, "grain_count", 0, 1, &p->count)) < 0 ||
        (has_height = sj_number(c, silo, "fill_height", 0, SJ_POSITIVE, &p->fill_height)) < 0 ||
        sj_number(c, silo, "overweight", 0, SJ_NONNEGATIVE, &p->overweight) < 0 ||
        (has_bulk = sj_number(c, silo, "bulk_density", 0, SJ_POSITIVE, &p->bulk_density)) < 0 ||
        read_material(c, silo, p) ||
        sj_number(c, silo, "settle_ke", 0, SJ_POSITIVE, &p->settle_ke) < 0 ||
        sj_number(c, silo, "settle_max_time", 0, SJ_NONNEGATIVE, &p->settle_max_time) < 0 ||
        sj_number(c, silo, "discharge_max_time", 0, SJ_NONNEGATIVE, &p->discharge_max_time) < 0 ||
        sj_number(c, silo, "stall_time", 0, SJ_NONNEGATIVE, &p->stall_time) < 0)
        return -1;
    if (has_count == has_height)
        return sj_fail(c, "give exactly one of 'grain_count' and 'fill_height'");
    if (p->orifice >= p->ds)
        return sj_fail_at(c, "orifice_diameter",
                          "the orifice (%g m) must be narrower than the silo (%g m)", p->orifice,
                          p->ds);
    if (p->d >= p->orifice)
        return sj_fail_at(c, "grain_diameter",
                          "the grains (%g m) must be narrower than the orifice (%g m)", p->d,
                          p->orifice);
    if (2.0 * p->d >= p->ds)
        return sj_fail_at(c, "grain_diameter", "the silo must be wider than two grains");
    double rs = 0.5 * p->ds;
    double vgrain = M_PI * p->d * p->d * p->d / 6.0;
    if (!has_bulk)
        p->bulk_density = SILO_SOLID_FRACTION * p->density;
    if (!(p->bulk_density < p->density))
        return sj_fail_at(c, "bulk_density",
                          "the bulk density (%g kg/m3) must be below the grains' density (%g)",
                          p->bulk_density, p->density);
    double column = p->bulk_density / p->density * M_PI * rs * rs;
    if (has_height) {
        double n = round(column * p->fill_height / vgrain);
        if (!(n >= 1.0 && n < 1e9))
            return sj_fail_at(c, "fill_height", "the fill height gives %g grains (1 to 1e9)", n);
        p->count = (long long)n;
    } else {
        if (p->count >= 1000000000LL)
            return sj_fail_at(c, "grain_count", "at most 1e9 grains");
        p->fill_height = (double)p->count * vgrain / column;
    }
    sj_pop(c, mark);
    return 0;
}

/* Appends to arr, stealing v; records failure when v is NULL. */
static void push(json_t *arr, json_t *v, int *bad)
{
    if (!v || json_array_append_new(arr, v))
        *bad = 1;
}

static json_t *build(const Silo *p)
{
    double rs = 0.5 * p->ds, d = p->d;
    double slab = 10.0 * d;
    int bad = 0;
    json_t *walls = json_array(), *stages = json_array();
    json_t *doc = json_pack(
        "{s:{s:{s:f,s:f,s:f}}, s:[{s:[s,s],s:f,s:f}],"
        " s:{s:{s:I,s:s,s:f,s:f,s:{s:[f,f],s:f,s:f,s:f},s:f,s:f,s:b}}, s:o, s:o}",
        "materials", "grain", "youngs_modulus", p->youngs, "poisson_ratio", p->poisson, "density",
        p->density, "contacts", "between", "grain", "grain", "restitution", p->restitution,
        "friction", p->friction, "grains", "fill", "count", (json_int_t)p->count, "material",
        "grain", "diameter", d, "diameter_spread", 0.0, "region", "center", 0.0, 0.0, "radius",
        rs - 0.5 * d, "z_min", 0.5 * d, "height", slab, "packing_fraction", 0.3, "velocity", -0.5,
        "follow_surface", 1, "walls", walls, "stages", stages);
    if (!doc)
        return NULL;
    push(walls,
         /* open at the top: grains bouncing off the pour must not fly out over a rim */
         json_pack("{s:s,s:s,s:s,s:[f,f],s:f,s:f}", "name", "wall", "type", "cylinder", "material",
                   "grain", "center", 0.0, 0.0, "radius", rs, "z_min", 0.0),
         &bad);
    push(walls,
         json_pack("{s:s,s:s,s:s,s:[f,f],s:f,s:f,s:b}", "name", "base", "type", "base", "material",
                   "grain", "center", 0.0, 0.0, "z", 0.0, "orifice_diameter", p->orifice, "plugged",
                   1),
         &bad);
    push(stages,
         json_pack("{s:s,s:s,s:f}", "name", "fill", "type", "fill", "max_time",
                   20.0 + p->fill_height / 0.05),
         &bad);
    push(stages,
         json_pack("{s:s,s:s,s:f,s:f}", "name", "settle", "type", "settle", "ke_per_grain",
                   p->settle_ke, "max_time", p->settle_max_time),
         &bad);
    if (p->overweight > 0.0) {
        push(walls,
             /* the engine sets its mass to overweight x W_D as it lays it */
             json_pack("{s:s,s:s,s:s,s:[f,f],s:f,s:f}", "name", "piston", "type", "piston",
                       "material", "grain", "center", 0.0, 0.0, "radius", rs - 0.05 * d,
                       "overweight", p->overweight),
             &bad);
        push(stages,
             json_pack("{s:s,s:s,s:s,s:f}", "name", "add_piston", "type", "add_piston", "wall",
                       "piston", "gap", 0.2 * d),
             &bad);
        push(stages,
             json_pack("{s:s,s:s,s:f,s:f}", "name", "settle_piston", "type", "settle",
                       "ke_per_grain", p->settle_ke, "max_time", p->settle_max_time),
             &bad);
    }
    push(stages,
         json_pack("{s:s,s:s,s:s}", "name", "remove_plug", "type", "remove_plug", "wall", "base"),
         &bad);
    push(stages,
         json_pack("{s:s,s:s,s:I,s:f,s:f}", "name", "discharge", "type", "discharge", "grains_left",
                   (json_int_t)0, "stall_time", p->stall_time, "max_time", p->discharge_max_time),
         &bad);
    if (bad) {
        json_decref(doc);
        return NULL;
    }
    return doc;
}

json_t *gr_scene_silo_expand(SjCtx *c, const json_t *root)
{
    static const char *const keys[] = {"name", "seed", "silo", "outputs", "numerics", NULL};
    static const char *const general[] = {"materials", "contacts", "grains", "walls",
                                          "stages",    "gravity",  NULL};
    for (const char *const *g = general; *g; g++)
        if (json_object_get(root, *g)) {
            sj_fail_at(c, *g,
                       "'%s' cannot be combined with the 'silo' shorthand (it defines "
                       "materials, grains, walls and stages itself)",
                       *g);
            return NULL;
        }
    if (sj_object(c, root, keys))
        return NULL;
    Silo p;
    if (read_silo(c, json_object_get(root, "silo"), &p))
        return NULL;
    json_t *doc = build(&p);
    if (!doc) {
        if (c->err)
            gr_error_set(c->err, GR_ERR_NOMEM, "", "out of memory expanding the silo shorthand");
        return NULL;
    }
    /* name, seed, outputs and numerics pass through to the general reader. */
    static const char *const pass[] = {"name", "seed", "outputs", "numerics", NULL};
    for (const char *const *k = pass; *k; k++) {
        json_t *v = json_object_get(root, *k);
        if (v && json_object_set(doc, *k, v)) {
            json_decref(doc);
            if (c->err)
                gr_error_set(c->err, GR_ERR_NOMEM, "", "out of memory expanding the shorthand");
            return NULL;
        }
    }
    if (!json_object_get(doc, "name") && json_object_set_new(doc, "name", json_string("silo"))) {
        json_decref(doc);
        if (c->err)
            gr_error_set(c->err, GR_ERR_NOMEM, "", "out of memory expanding the shorthand");
        return NULL;
    }
    return doc;
}
