/* Writes a GrScene as canonical general-form JSON: every field explicit, so
 * a stored scene is complete and re-parsing it gives the same scene. Doubles
 * are printed with 17 significant digits (jansson's default), which round-trip
 * exactly. Open cylinder ends and inactive pistons are written by omission,
 * since JSON has no infinity. */
#include <math.h>
#include <stdlib.h>

#include "granary/scene_json.h"
#include "scene_internal.h"

static void set(json_t *obj, const char *key, json_t *v, int *bad)
{
    if (!v || json_object_set_new(obj, key, v))
        *bad = 1;
}

static void add(json_t *arr, json_t *v, int *bad)
{
    if (!v || json_array_append_new(arr, v))
        *bad = 1;
}

static json_t *vec(const double *x, int n)
{
    json_t *a = json_array();
    if (!a)
        return NULL;
    for (int i = 0; i < n; i++)
        if (json_array_append_new(a, json_real(x[i]))) {
            json_decref(a);
            return NULL;
        }
    return a;
}

static json_t *materials(const GrScene *s, int *bad)
{
    json_t *o = json_object();
    for (int i = 0; o && i < s->nmaterials; i++) {
        const GrMaterial *m = &s->materials[i];
        set(o, m->name,
            json_pack("{s:f,s:f,s:f}", "youngs_modulus", m->youngs_modulus, "poisson_ratio",
                      m->poisson_ratio, "density", m->density),
            bad);
    }
    return o;
}

static json_t *contacts(const GrScene *s, int *bad)
{
    json_t *a = json_array();
    for (int i = 0; a && i < s->nmaterials; i++)
        for (int j = i; j < s->nmaterials; j++) {
            const GrPairLaw *l = &s->laws[i][j];
            if (l->restitution > 0.0)
                add(a,
                    json_pack("{s:[s,s],s:f,s:f}", "between", s->materials[i].name,
                              s->materials[j].name, "restitution", l->restitution, "friction",
                              l->friction),
                    bad);
        }
    return a;
}

static json_t *rows(const double *x, long n, int width)
{
    json_t *a = json_array();
    if (!a)
        return NULL;
    for (long i = 0; i < n; i++) {
        json_t *v = width == 1 ? json_real(x[i]) : vec(&x[3 * i], 3);
        if (json_array_append_new(a, v)) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

static json_t *grains(const GrScene *s, int *bad)
{
    json_t *g = json_object();
    if (!g)
        return NULL;
    const GrFill *f = &s->fill;
    if (f->count > 0)
        set(g, "fill",
            json_pack("{s:I,s:s,s:f,s:f,s:{s:[f,f],s:f,s:f,s:f},s:f,s:f,s:b}", "count",
                      (json_int_t)f->count, "material", s->materials[f->material].name, "diameter",
                      f->diameter, "diameter_spread", f->diameter_spread, "region", "center",
                      f->center[0], f->center[1], "radius", f->radius, "z_min", f->z_min, "height",
                      f->height, "packing_fraction", f->packing_fraction, "velocity", f->velocity,
                      "follow_surface", f->follow_surface),
            bad);
    const GrGrainList *l = &s->grains;
    if (l->n > 0 && l->source.path[0]) {
        /* read from a particle file: written back as the same reference, the
         * frame resolved (a file that grows later still gives these grains) */
        json_t *o =
            json_pack("{s:s,s:I,s:s}", "file", l->source.path, "frame", (json_int_t)l->source.frame,
                      "material", s->materials[l->material[0]].name);
        if (o && l->source.group[0])
            set(o, "group", json_string(l->source.group), bad);
        if (o && l->source.diameter_from_scene)
            set(o, "diameter", json_real(l->diameter[0]), bad);
        set(g, "list", o, bad);
    } else if (l->n > 0) {
        json_t *o = json_object();
        set(g, "list", o, bad);
        if (!o)
            return g;
        json_t *mats = json_array();
        for (long i = 0; mats && i < l->n; i++)
            add(mats, json_string(s->materials[l->material[i]].name), bad);
        set(o, "material", json_string(s->materials[l->material[0]].name), bad);
        set(o, "diameter", json_real(l->diameter[0]), bad);
        set(o, "positions", rows(l->position, l->n, 3), bad);
        if (l->velocity)
            set(o, "velocities", rows(l->velocity, l->n, 3), bad);
        if (l->angular_velocity)
            set(o, "angular_velocities", rows(l->angular_velocity, l->n, 3), bad);
        set(o, "diameters", rows(l->diameter, l->n, 1), bad);
        set(o, "materials", mats, bad);
    }
    return g;
}

static json_t *wall(const GrScene *s, const GrWall *w, int *bad)
{
    json_t *o = json_pack("{s:s,s:s,s:s}", "name", w->name, "type", gr_wall_type_name(w->type),
                          "material", s->materials[w->material].name);
    if (!o)
        return NULL;
    if (w->type == GR_WALL_PLANE) {
        set(o, "point", vec(w->point, 3), bad);
        set(o, "normal", vec(w->normal, 3), bad);
        return o;
    }
    set(o, "center", vec(w->center, 2), bad);
    switch (w->type) {
    case GR_WALL_CYLINDER:
        set(o, "radius", json_real(w->radius), bad);
        if (isfinite(w->z_min))
            set(o, "z_min", json_real(w->z_min), bad);
        if (isfinite(w->z_max))
            set(o, "z_max", json_real(w->z_max), bad);
        break;
    case GR_WALL_BASE:
        set(o, "z", json_real(w->z), bad);
        set(o, "orifice_diameter", json_real(2.0 * w->orifice_radius), bad);
        set(o, "plugged", json_boolean(w->plugged), bad);
        break;
    case GR_WALL_PISTON:
        set(o, "radius", json_real(w->radius), bad);
        if (w->overweight > 0.0)
            set(o, "overweight", json_real(w->overweight), bad);
        else
            set(o, "mass", json_real(w->mass), bad);
        if (w->active_at_start)
            set(o, "z_start", json_real(w->z_start), bad);
        break;
    default:
        break;
    }
    return o;
}

static json_t *stage(const GrScene *s, const GrStage *st, int *bad)
{
    json_t *o = json_pack("{s:s,s:s}", "name", st->name, "type", gr_stage_type_name(st->type));
    if (!o)
        return NULL;
    switch (st->type) {
    case GR_STAGE_SETTLE:
        set(o, "ke_per_grain", json_real(st->ke_per_grain), bad);
        /* fall through */
    case GR_STAGE_FILL:
        set(o, "max_time", json_real(st->max_time), bad);
        set(o, "timeout_is_error", json_boolean(st->timeout_is_error), bad);
        break;
    case GR_STAGE_ADD_PISTON:
        set(o, "wall", json_string(s->walls[st->wall].name), bad);
        set(o, "gap", json_real(st->gap), bad);
        set(o, "ramp_time", json_real(st->ramp_time), bad);
        break;
    case GR_STAGE_REMOVE_PLUG:
        set(o, "wall", json_string(s->walls[st->wall].name), bad);
        break;
    case GR_STAGE_DISCHARGE:
        set(o, "grains_left", json_integer(st->grains_left), bad);
        set(o, "stall_time", json_real(st->stall_time), bad);
        set(o, "max_time", json_real(st->max_time), bad);
        set(o, "timeout_is_error", json_boolean(st->timeout_is_error), bad);
        break;
    case GR_STAGE_RUN:
        set(o, "time", json_real(st->max_time), bad);
        break;
    }
    return o;
}

json_t *gr_scene_json_object(const GrScene *s)
{
    int bad = 0;
    json_t *doc = json_object();
    if (!doc)
        return NULL;
    if (s->name[0])
        set(doc, "name", json_string(s->name), &bad);
    set(doc, "seed", json_integer((json_int_t)s->seed), &bad);
    set(doc, "gravity", vec(s->gravity, 3), &bad);
    set(doc, "materials", materials(s, &bad), &bad);
    set(doc, "contacts", contacts(s, &bad), &bad);
    set(doc, "grains", grains(s, &bad), &bad);
    json_t *walls = json_array(), *stages = json_array();
    for (int i = 0; walls && i < s->nwalls; i++)
        add(walls, wall(s, &s->walls[i], &bad), &bad);
    for (int i = 0; stages && i < s->nstages; i++)
        add(stages, stage(s, &s->stages[i], &bad), &bad);
    set(doc, "walls", walls, &bad);
    set(doc, "stages", stages, &bad);
    const GrOutputs *o = &s->outputs;
    json_t *fields = json_pack("{s:I}", "every", (json_int_t)o->field_every);
    /* A scene built in code may leave bin_size 0 when it records no fields. */
    if (fields && o->bin_size > 0.0)
        set(fields, "bin_size", json_real(o->bin_size), &bad);
    set(doc, "outputs",
        json_pack("{s:f,s:o,s:{s:I,s:b},s:f,s:{s:f,s:f}}", "series_interval", o->series_interval,
                  "fields", fields, "particles", "every", (json_int_t)o->particles_every,
                  "all_stages", o->particles_all_stages, "flow_window", o->flow_window, "beverloo",
                  "c", o->beverloo_c, "k", o->beverloo_k),
        &bad);
    const GrNumerics *n = &s->numerics;
    set(doc, "numerics",
        json_pack("{s:f,s:f,s:f,s:b,s:f,s:f,s:I,s:s}", "dt", n->dt, "skin", n->skin, "max_overlap",
                  n->max_overlap, "check_dt", n->check_dt, "expected_max_speed",
                  n->expected_max_speed, "exit_depth", n->exit_depth, "sync_every",
                  (json_int_t)n->sync_every, "history", gr_history_mode_name(n->history)),
        &bad);
    if (bad) {
        json_decref(doc);
        return NULL;
    }
    return doc;
}

char *gr_scene_to_json(const GrScene *scene)
{
    json_t *doc = gr_scene_json_object(scene);
    if (!doc)
        return NULL;
    char *text = json_dumps(doc, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(doc);
    return text;
}
