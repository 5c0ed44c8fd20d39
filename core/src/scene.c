/* Scene helpers of the engine: defaults, copy/free, the consistency checks the
 * engine relies on (gr_scene_check) and the time-step stability limit.
 *
 * The checks report the JSON pointer of the field at fault in the JSON scene
 * format (api/SCENE.md), so that a scene built in code and a scene parsed from
 * a document fail with the same words. */
#include "granary/scene.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

void gr_scene_default(GrScene *scene)
{
    memset(scene, 0, sizeof *scene);
    snprintf(scene->name, sizeof scene->name, "scene");
    scene->seed = 1;
    scene->gravity[2] = -9.81;
    scene->numerics.dt = 5e-6;
    scene->numerics.skin = 0.0; /* the parser sets 0.15 d_max when absent */
    /* past half a diameter the law no longer describes two spheres; blow-ups
     * are the energy guard's to catch (energy.c), long before */
    scene->numerics.max_overlap = 0.5;
    scene->numerics.check_dt = 1;
    scene->numerics.expected_max_speed = 0.0;
    scene->numerics.exit_depth = 0.0; /* the parser sets d_max when absent */
    scene->numerics.sync_every = 10000;
    scene->numerics.history = GR_HISTORY_CONTACT;
    scene->outputs.series_interval = 1e-3;
    scene->outputs.field_every = 5000;
    scene->outputs.bin_size = 0.0; /* the parser sets d_max when absent */
    scene->outputs.particles_every = 0;
    scene->outputs.particles_all_stages = 0;
    scene->outputs.flow_window = 0.05;
    scene->outputs.beverloo_c = 0.58;
    scene->outputs.beverloo_k = 1.5;
    scene->fill.packing_fraction = 0.3;
    scene->fill.follow_surface = 1;
}

GrStage gr_stage_default(GrStageType type)
{
    GrStage s;
    memset(&s, 0, sizeof s);
    s.type = type;
    snprintf(s.name, sizeof s.name, "%s", gr_stage_type_name(type));
    s.wall = -1;
    switch (type) {
    case GR_STAGE_FILL:
        s.max_time = 60.0;
        s.timeout_is_error = 1;
        break;
    case GR_STAGE_SETTLE:
        s.max_time = 10.0;
        s.ke_per_grain = 5e-12;
        s.timeout_is_error = 1;
        break;
    case GR_STAGE_ADD_PISTON:
        s.ramp_time = 0.2;
        break;
    case GR_STAGE_REMOVE_PLUG:
        break;
    case GR_STAGE_DISCHARGE:
        s.max_time = 60.0;
        s.grains_left = 0;
        s.stall_time = 0.5;
        break;
    case GR_STAGE_RUN:
        s.max_time = 0.0; /* required */
        break;
    }
    return s;
}

GrWall gr_wall_default(GrWallType type)
{
    GrWall w;
    memset(&w, 0, sizeof w);
    w.type = type;
    snprintf(w.name, sizeof w.name, "%s", gr_wall_type_name(type));
    w.normal[2] = 1.0;
    w.z_min = -INFINITY;
    w.z_max = INFINITY;
    return w;
}

void gr_scene_free(GrScene *scene)
{
    if (!scene)
        return;
    GrGrainList *g = &scene->grains;
    free(g->position);
    free(g->velocity);
    free(g->angular_velocity);
    free(g->diameter);
    free(g->material);
    memset(g, 0, sizeof *g);
}

static void *dup_array(const void *src, size_t bytes, int *failed)
{
    if (!src || bytes == 0)
        return NULL;
    void *p = malloc(bytes);
    if (!p) {
        *failed = 1;
        return NULL;
    }
    memcpy(p, src, bytes);
    return p;
}

GrStatus gr_scene_copy(GrScene *dst, const GrScene *src, GrError *err)
{
    GrScene tmp = *src;
    const GrGrainList *g = &src->grains;
    size_t n = g->n > 0 ? (size_t)g->n : 0;
    int failed = 0;
    tmp.grains.position = dup_array(g->position, 3 * n * sizeof(double), &failed);
    tmp.grains.velocity = dup_array(g->velocity, 3 * n * sizeof(double), &failed);
    tmp.grains.angular_velocity = dup_array(g->angular_velocity, 3 * n * sizeof(double), &failed);
    tmp.grains.diameter = dup_array(g->diameter, n * sizeof(double), &failed);
    tmp.grains.material = dup_array(g->material, n * sizeof(int), &failed);
    if (failed) {
        gr_scene_free(&tmp);
        memset(dst, 0, sizeof *dst);
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "out of memory copying %ld grains", g->n);
    }
    *dst = tmp;
    return GR_OK;
}

const char *gr_stage_type_name(GrStageType type)
{
    switch (type) {
    case GR_STAGE_FILL:
        return "fill";
    case GR_STAGE_SETTLE:
        return "settle";
    case GR_STAGE_ADD_PISTON:
        return "add_piston";
    case GR_STAGE_REMOVE_PLUG:
        return "remove_plug";
    case GR_STAGE_DISCHARGE:
        return "discharge";
    case GR_STAGE_RUN:
        return "run";
    }
    return "unknown";
}

const char *gr_wall_type_name(GrWallType type)
{
    switch (type) {
    case GR_WALL_PLANE:
        return "plane";
    case GR_WALL_CYLINDER:
        return "cylinder";
    case GR_WALL_BASE:
        return "base";
    case GR_WALL_PISTON:
        return "piston";
    }
    return "unknown";
}

const char *gr_history_mode_name(GrHistoryMode mode)
{
    switch (mode) {
    case GR_HISTORY_CONTACT:
        return "contact";
    case GR_HISTORY_REBUILD:
        return "rebuild";
    }
    return "unknown";
}

/* ---- grain sizes ------------------------------------------------------- */

static double grain_diameter(const GrGrainList *g, long i)
{
    return g->diameter[i];
}

double gr_scene_max_diameter(const GrScene *scene)
{
    double d = 0.0;
    if (scene->fill.count > 0)
        d = scene->fill.diameter * (1.0 + scene->fill.diameter_spread);
    for (long i = 0; i < scene->grains.n; i++)
        if (grain_diameter(&scene->grains, i) > d)
            d = grain_diameter(&scene->grains, i);
    return d;
}

double gr_scene_min_diameter(const GrScene *scene)
{
    double d = INFINITY;
    if (scene->fill.count > 0)
        d = scene->fill.diameter * (1.0 - scene->fill.diameter_spread);
    for (long i = 0; i < scene->grains.n; i++)
        if (grain_diameter(&scene->grains, i) < d)
            d = grain_diameter(&scene->grains, i);
    return isfinite(d) ? d : 0.0;
}

/* ---- time-step limit --------------------------------------------------- */

/* Which materials grains are made of (walls may use others). */
static void grain_materials(const GrScene *scene, int used[GR_MAX_MATERIALS])
{
    memset(used, 0, GR_MAX_MATERIALS * sizeof used[0]);
    if (scene->fill.count > 0 && scene->fill.material >= 0 &&
        scene->fill.material < GR_MAX_MATERIALS)
        used[scene->fill.material] = 1;
    for (long i = 0; i < scene->grains.n; i++) {
        int m = scene->grains.material[i];
        if (m >= 0 && m < GR_MAX_MATERIALS)
            used[m] = 1;
    }
}

static double effective_modulus(const GrMaterial *a, const GrMaterial *b)
{
    double inv = (1.0 - a->poisson_ratio * a->poisson_ratio) / a->youngs_modulus +
                 (1.0 - b->poisson_ratio * b->poisson_ratio) / b->youngs_modulus;
    return 1.0 / inv;
}

/* Elastic Hertz contact duration of a head-on impact at speed v:
 * 2.94328 delta_max / v with delta_max = (15 m* v^2 / (16 Y* sqrt(R*)))^(2/5),
 * written as c^(2/5) v^(-1/5) so that no speed overflows it (v^2 would pass
 * infinity above 1e154 m/s and let any dt through). A speed that is not
 * finite has no contact time: 0, which no dt passes. */
static double hertz_time(double mstar, double ystar, double rstar, double v)
{
    if (!isfinite(v))
        return 0.0;
    double c = 15.0 * mstar / (16.0 * ystar * sqrt(rstar));
    return 2.94328 * pow(c, 0.4) * pow(v, -0.2);
}

/* The fastest a grain can plausibly hit something: what it starts with plus
 * a free fall over the scene's height. Deliberately generous. */
static double estimate_speed(const GrScene *scene)
{
    double vmax = 0.0, top = -INFINITY, bottom = INFINITY;
    const GrGrainList *g = &scene->grains;
    for (long i = 0; i < g->n; i++) {
        const double *v = g->velocity ? &g->velocity[3 * i] : NULL;
        if (v) {
            double s = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if (s > vmax)
                vmax = s;
        }
        double z = g->position[3 * i + 2];
        top = fmax(top, z);
        bottom = fmin(bottom, z);
    }
    if (scene->fill.count > 0) {
        vmax += fabs(scene->fill.velocity);
        top = fmax(top, scene->fill.z_min + scene->fill.height);
        bottom = fmin(bottom, scene->fill.z_min);
    }
    int nw = scene->nwalls < GR_MAX_WALLS ? scene->nwalls : GR_MAX_WALLS;
    for (int w = 0; w < nw; w++) {
        const GrWall *wall = &scene->walls[w];
        if (wall->type == GR_WALL_PISTON && wall->active_at_start)
            top = fmax(top, wall->z_start);
        else if (wall->type == GR_WALL_BASE)
            bottom = fmin(bottom, wall->z);
        else if (wall->type == GR_WALL_PLANE)
            bottom = fmin(bottom, wall->point[2]);
    }
    double gmag =
        sqrt(scene->gravity[0] * scene->gravity[0] + scene->gravity[1] * scene->gravity[1] +
             scene->gravity[2] * scene->gravity[2]);
    double h = (isfinite(top) && isfinite(bottom) && top > bottom) ? top - bottom : 0.0;
    double v = vmax + sqrt(2.0 * gmag * h);
    return v > 0.5 ? v : 0.5;
}

GrDtLimit gr_scene_dt_limit(const GrScene *scene)
{
    GrDtLimit out = {INFINITY, INFINITY, 0.0, INFINITY};
    double d = gr_scene_min_diameter(scene);
    if (!(d > 0.0) || scene->nmaterials <= 0)
        return out;
    double r = 0.5 * d;
    out.max_speed = scene->numerics.expected_max_speed > 0.0 ? scene->numerics.expected_max_speed
                                                             : estimate_speed(scene);
    double v = out.max_speed;
    int used[GR_MAX_MATERIALS];
    grain_materials(scene, used);
    int nm = scene->nmaterials < GR_MAX_MATERIALS ? scene->nmaterials : GR_MAX_MATERIALS;
    for (int i = 0; i < nm; i++) {
        if (!used[i])
            continue;
        const GrMaterial *a = &scene->materials[i];
        double shear = a->youngs_modulus / (2.0 * (1.0 + a->poisson_ratio));
        double tr = M_PI * r * sqrt(a->density / shear) / (0.1631 * a->poisson_ratio + 0.8766);
        out.rayleigh_time = fmin(out.rayleigh_time, tr);
        double mi = a->density * M_PI * d * d * d / 6.0;
        for (int j = 0; j < nm; j++) {
            if (!used[j])
                continue;
            const GrMaterial *b = &scene->materials[j];
            double mj = b->density * M_PI * d * d * d / 6.0;
            double tc = hertz_time(mi * mj / (mi + mj), effective_modulus(a, b), 0.5 * r, v);
            out.contact_time = fmin(out.contact_time, tc);
        }
        int nw = scene->nwalls < GR_MAX_WALLS ? scene->nwalls : GR_MAX_WALLS;
        for (int w = 0; w < nw; w++) {
            int wm = scene->walls[w].material;
            if (wm < 0 || wm >= nm)
                continue;
            double tc = hertz_time(mi, effective_modulus(a, &scene->materials[wm]), r, v);
            out.contact_time = fmin(out.contact_time, tc);
        }
    }
    out.limit = fmin(GR_DT_RAYLEIGH_FRACTION * out.rayleigh_time,
                     out.contact_time / GR_DT_STEPS_PER_CONTACT);
    return out;
}

/* ---- consistency checks ------------------------------------------------ */

/* RFC 6901 escaping of one reference token ('~' -> "~0", '/' -> "~1"). */
static void escape_token(char *dst, size_t cap, const char *src)
{
    size_t k = 0;
    for (; *src && k + 3 < cap; src++) {
        if (*src == '~' || *src == '/') {
            dst[k++] = '~';
            dst[k++] = *src == '~' ? '0' : '1';
        } else {
            dst[k++] = *src;
        }
    }
    dst[k] = '\0';
}

static int finite_pos(double x)
{
    return isfinite(x) && x > 0.0;
}

static GrStatus invalid(GrError *err, const char *path, const char *msg)
{
    return gr_error_set(err, GR_ERR_INVALID, path, "%s", msg);
}

static GrStatus check_materials(const GrScene *s, GrError *err)
{
    char path[256], tok[128];
    if (s->nmaterials < 1 || s->nmaterials > GR_MAX_MATERIALS)
        return gr_error_set(err, GR_ERR_INVALID, "/materials",
                            "the scene needs 1 to %d materials, it has %d", GR_MAX_MATERIALS,
                            s->nmaterials);
    for (int i = 0; i < s->nmaterials; i++) {
        const GrMaterial *m = &s->materials[i];
        escape_token(tok, sizeof tok, m->name);
        if (m->name[0] == '\0')
            return invalid(err, "/materials", "a material has an empty name");
        for (int j = 0; j < i; j++)
            if (strcmp(s->materials[j].name, m->name) == 0) {
                snprintf(path, sizeof path, "/materials/%s", tok);
                return invalid(err, path, "two materials have the same name");
            }
        if (!finite_pos(m->youngs_modulus)) {
            snprintf(path, sizeof path, "/materials/%s/youngs_modulus", tok);
            return invalid(err, path, "Young's modulus must be a positive finite number (Pa)");
        }
        if (!(m->poisson_ratio >= 0.0 && m->poisson_ratio < 0.5)) {
            snprintf(path, sizeof path, "/materials/%s/poisson_ratio", tok);
            return invalid(err, path, "Poisson's ratio must be in [0, 0.5)");
        }
        if (!finite_pos(m->density)) {
            snprintf(path, sizeof path, "/materials/%s/density", tok);
            return invalid(err, path, "density must be a positive finite number (kg/m3)");
        }
    }
    return GR_OK;
}

static GrStatus check_law(const GrScene *s, int a, int b, GrError *err)
{
    const GrPairLaw *l = &s->laws[a][b];
    const GrPairLaw *r = &s->laws[b][a];
    if (l->restitution != r->restitution || l->friction != r->friction)
        return gr_error_set(err, GR_ERR_INVALID, "/contacts",
                            "the contact law between '%s' and '%s' is not symmetric",
                            s->materials[a].name, s->materials[b].name);
    if (l->restitution == 0.0)
        return gr_error_set(err, GR_ERR_INVALID, "/contacts",
                            "no contact law between materials '%s' and '%s', which can touch",
                            s->materials[a].name, s->materials[b].name);
    if (!(l->restitution > 0.0 && l->restitution <= 1.0))
        return gr_error_set(err, GR_ERR_INVALID, "/contacts",
                            "restitution between '%s' and '%s' must be in (0, 1]",
                            s->materials[a].name, s->materials[b].name);
    if (!(isfinite(l->friction) && l->friction >= 0.0))
        return gr_error_set(err, GR_ERR_INVALID, "/contacts",
                            "friction between '%s' and '%s' must be finite and >= 0",
                            s->materials[a].name, s->materials[b].name);
    return GR_OK;
}

static GrStatus check_laws(const GrScene *s, GrError *err)
{
    int used[GR_MAX_MATERIALS];
    grain_materials(s, used);
    for (int a = 0; a < s->nmaterials; a++) {
        if (!used[a])
            continue;
        for (int b = 0; b < s->nmaterials; b++)
            if (used[b] && check_law(s, a, b, err))
                return GR_ERR_INVALID;
        for (int w = 0; w < s->nwalls; w++)
            if (check_law(s, a, s->walls[w].material, err))
                return GR_ERR_INVALID;
    }
    return GR_OK;
}

/* The first silo cylinder, used by the geometric plausibility checks. */
static const GrWall *first_cylinder(const GrScene *s)
{
    for (int w = 0; w < s->nwalls; w++)
        if (s->walls[w].type == GR_WALL_CYLINDER)
            return &s->walls[w];
    return NULL;
}

static GrStatus check_fill(const GrScene *s, GrError *err)
{
    const GrFill *f = &s->fill;
    if (f->count < 0)
        return invalid(err, "/grains/fill/count", "the fill count must be >= 0");
    if (f->count == 0)
        return GR_OK;
    if (f->material < 0 || f->material >= s->nmaterials)
        return invalid(err, "/grains/fill/material", "material index out of range");
    if (!finite_pos(f->diameter))
        return invalid(err, "/grains/fill/diameter",
                       "the grain diameter must be a positive finite number (m)");
    if (!(f->diameter_spread >= 0.0 && f->diameter_spread < 1.0))
        return invalid(err, "/grains/fill/diameter_spread",
                       "the diameter spread must be in [0, 1)");
    if (!(isfinite(f->center[0]) && isfinite(f->center[1])))
        return invalid(err, "/grains/fill/region/center", "the fill centre must be finite");
    double dmax = f->diameter * (1.0 + f->diameter_spread);
    if (!finite_pos(f->radius))
        return invalid(err, "/grains/fill/region/radius",
                       "the fill radius must be a positive finite number (m)");
    if (f->radius <= 0.5 * dmax)
        return invalid(err, "/grains/fill/region/radius",
                       "the fill radius must exceed half the largest grain diameter");
    if (!isfinite(f->z_min))
        return invalid(err, "/grains/fill/region/z_min", "z_min must be finite");
    if (!finite_pos(f->height) || f->height < dmax)
        return invalid(err, "/grains/fill/region/height",
                       "the fill slab height must be finite and at least one grain diameter");
    if (!(f->packing_fraction > 0.0 && f->packing_fraction <= 0.35))
        return invalid(err, "/grains/fill/packing_fraction",
                       "the packing fraction of a poured batch must be in (0, 0.35]");
    if (!isfinite(f->velocity))
        return invalid(err, "/grains/fill/velocity", "the fill velocity must be finite");
    const GrWall *cyl = first_cylinder(s);
    if (cyl) {
        double dx = f->center[0] - cyl->center[0], dy = f->center[1] - cyl->center[1];
        if (sqrt(dx * dx + dy * dy) + f->radius > cyl->radius * (1.0 + 1e-12))
            return gr_error_set(err, GR_ERR_INVALID, "/grains/fill/region/radius",
                                "the fill region (radius %g m) is wider than the cylinder '%s' "
                                "(radius %g m)",
                                f->radius, cyl->name, cyl->radius);
    }
    return GR_OK;
}

/* A grain may start touching a wall, but not deeper than a tenth of its
 * diameter (or max_overlap, if smaller), and never on the wrong side of it. */
static GrStatus check_grain_walls(const GrScene *s, long i, GrError *err)
{
    const GrGrainList *g = &s->grains;
    const double *x = &g->position[3 * i];
    double r = 0.5 * g->diameter[i];
    double lim = fmin(s->numerics.max_overlap, 0.1) * g->diameter[i];
    char path[256];
    snprintf(path, sizeof path, "/grains/list/positions/%ld", i);
    for (int w = 0; w < s->nwalls; w++) {
        const GrWall *wall = &s->walls[w];
        double dx = x[0] - wall->center[0], dy = x[1] - wall->center[1];
        double rho = sqrt(dx * dx + dy * dy);
        switch (wall->type) {
        case GR_WALL_PLANE: {
            double dist = (x[0] - wall->point[0]) * wall->normal[0] +
                          (x[1] - wall->point[1]) * wall->normal[1] +
                          (x[2] - wall->point[2]) * wall->normal[2];
            if (dist < 0.0 || r - dist > lim)
                return gr_error_set(err, GR_ERR_INVALID, path,
                                    "grain %ld lies behind or too deep in the plane '%s'", i,
                                    wall->name);
            break;
        }
        case GR_WALL_CYLINDER:
            if (x[2] < wall->z_min || x[2] > wall->z_max)
                break;
            if (rho > wall->radius || r - (wall->radius - rho) > lim)
                return gr_error_set(err, GR_ERR_INVALID, path,
                                    "grain %ld lies outside or too deep in the cylinder '%s'", i,
                                    wall->name);
            break;
        case GR_WALL_BASE: {
            double dist = x[2] - wall->z;
            /* a grain starting under the plate would never be in the silo (under
             * the orifice it would just count as discharged at once) */
            if (dist < 0.0)
                return gr_error_set(err, GR_ERR_INVALID, path,
                                    "grain %ld starts below the base '%s' (z = %g m under %g m)", i,
                                    wall->name, x[2], wall->z);
            if (fabs(dist) < r && rho > wall->orifice_radius && r - fabs(dist) > lim)
                return gr_error_set(err, GR_ERR_INVALID, path,
                                    "grain %ld overlaps the base '%s' too deeply", i, wall->name);
            break;
        }
        case GR_WALL_PISTON:
            if (wall->active_at_start && rho < wall->radius && x[2] + r - wall->z_start > lim)
                return gr_error_set(err, GR_ERR_INVALID, path,
                                    "grain %ld lies above or too deep in the piston '%s'", i,
                                    wall->name);
            break;
        }
    }
    return GR_OK;
}

static GrStatus check_list(const GrScene *s, GrError *err)
{
    const GrGrainList *g = &s->grains;
    char path[256];
    if (g->n < 0)
        return invalid(err, "/grains/list", "negative grain count");
    if (g->n == 0)
        return GR_OK;
    if (!g->position || !g->diameter || !g->material)
        return invalid(err, "/grains/list", "grain arrays missing");
    for (long i = 0; i < g->n; i++) {
        for (int k = 0; k < 3; k++) {
            if (!isfinite(g->position[3 * i + k])) {
                snprintf(path, sizeof path, "/grains/list/positions/%ld/%d", i, k);
                return invalid(err, path, "positions must be finite");
            }
            if (g->velocity && !isfinite(g->velocity[3 * i + k])) {
                snprintf(path, sizeof path, "/grains/list/velocities/%ld/%d", i, k);
                return invalid(err, path, "velocities must be finite");
            }
            if (g->angular_velocity && !isfinite(g->angular_velocity[3 * i + k])) {
                snprintf(path, sizeof path, "/grains/list/angular_velocities/%ld/%d", i, k);
                return invalid(err, path, "angular velocities must be finite");
            }
        }
        if (!finite_pos(g->diameter[i])) {
            snprintf(path, sizeof path, "/grains/list/diameters/%ld", i);
            return invalid(err, path, "diameters must be positive finite numbers (m)");
        }
        if (g->velocity) {
            /* finite components can still square past the largest double */
            const double *v = &g->velocity[3 * i];
            if (!isfinite(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])) {
                snprintf(path, sizeof path, "/grains/list/velocities/%ld", i);
                return invalid(err, path, "the grain's kinetic energy is not finite");
            }
        }
        if (g->material[i] < 0 || g->material[i] >= s->nmaterials) {
            snprintf(path, sizeof path, "/grains/list/materials/%ld", i);
            return invalid(err, path, "material index out of range");
        }
        if (check_grain_walls(s, i, err))
            return GR_ERR_INVALID;
    }
    return GR_OK;
}

static GrStatus wall_error(GrError *err, int w, const char *field, const char *msg)
{
    char path[256];
    snprintf(path, sizeof path, "/walls/%d%s%s", w, field[0] ? "/" : "", field);
    return invalid(err, path, msg);
}

static GrStatus check_walls(const GrScene *s, GrError *err)
{
    if (s->nwalls < 0 || s->nwalls > GR_MAX_WALLS)
        return gr_error_set(err, GR_ERR_INVALID, "/walls", "at most %d walls", GR_MAX_WALLS);
    const GrWall *cyl = first_cylinder(s);
    double dmax = gr_scene_max_diameter(s);
    for (int w = 0; w < s->nwalls; w++) {
        const GrWall *wall = &s->walls[w];
        for (int v = 0; v < w; v++)
            if (strcmp(s->walls[v].name, wall->name) == 0)
                return wall_error(err, w, "name", "two walls have the same name");
        if (wall->material < 0 || wall->material >= s->nmaterials)
            return wall_error(err, w, "material", "material index out of range");
        if (wall->type != GR_WALL_PLANE &&
            !(isfinite(wall->center[0]) && isfinite(wall->center[1])))
            return wall_error(err, w, "center", "the axis position must be finite");
        switch (wall->type) {
        case GR_WALL_PLANE: {
            const double *n = wall->normal;
            double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            for (int k = 0; k < 3; k++)
                if (!isfinite(wall->point[k]))
                    return wall_error(err, w, "point", "the point must be finite");
            if (!(fabs(len - 1.0) < 1e-9))
                return wall_error(err, w, "normal", "the normal must be a unit vector");
            break;
        }
        case GR_WALL_CYLINDER:
            if (!finite_pos(wall->radius))
                return wall_error(err, w, "radius",
                                  "the radius must be a positive finite number (m)");
            if (isnan(wall->z_min) || wall->z_min == INFINITY)
                return wall_error(err, w, "z_min", "z_min must be a number below z_max");
            if (isnan(wall->z_max) || !(wall->z_max > wall->z_min))
                return wall_error(err, w, "z_max", "z_max must be above z_min");
            break;
        case GR_WALL_BASE:
            if (!isfinite(wall->z))
                return wall_error(err, w, "z", "z must be finite");
            if (!(isfinite(wall->orifice_radius) && wall->orifice_radius >= 0.0))
                return wall_error(err, w, "orifice_diameter",
                                  "the orifice diameter must be finite and >= 0 (m)");
            if (cyl && 2.0 * wall->orifice_radius >= 2.0 * cyl->radius)
                return wall_error(err, w, "orifice_diameter",
                                  "the orifice must be narrower than the silo cylinder");
            if (wall->orifice_radius > 0.0 && dmax >= 2.0 * wall->orifice_radius)
                return wall_error(err, w, "orifice_diameter",
                                  "the largest grain is as wide as the orifice or wider");
            if (wall->plugged && wall->orifice_radius == 0.0)
                return wall_error(err, w, "plugged", "a base without orifice has no plug");
            break;
        case GR_WALL_PISTON:
            if (!finite_pos(wall->radius))
                return wall_error(err, w, "radius",
                                  "the radius must be a positive finite number (m)");
            if (wall->overweight != 0.0) {
                if (!finite_pos(wall->overweight) || wall->overweight > 1e6)
                    return wall_error(err, w, "overweight",
                                      "the overweight must be a positive finite number of W_D "
                                      "(at most 1e6)");
                if (wall->mass != 0.0)
                    return wall_error(err, w, "overweight",
                                      "give either the mass or the overweight, not both");
                if (wall->active_at_start)
                    return wall_error(err, w, "overweight",
                                      "an overweight needs the piston laid by an add_piston stage");
            } else if (!finite_pos(wall->mass))
                return wall_error(err, w, "mass", "the mass must be a positive finite number (kg)");
            if (cyl && wall->radius >= cyl->radius)
                return wall_error(err, w, "radius",
                                  "the piston must be narrower than the silo cylinder");
            if (wall->active_at_start && !isfinite(wall->z_start))
                return wall_error(err, w, "z_start", "z_start must be finite");
            break;
        default:
            return wall_error(err, w, "type", "unknown wall type");
        }
    }
    return GR_OK;
}

static GrStatus stage_error(GrError *err, int i, const char *field, const char *msg)
{
    char path[256];
    snprintf(path, sizeof path, "/stages/%d%s%s", i, field[0] ? "/" : "", field);
    return invalid(err, path, msg);
}

static GrStatus check_stages(const GrScene *s, GrError *err)
{
    if (s->nstages < 1 || s->nstages > GR_MAX_STAGES)
        return gr_error_set(err, GR_ERR_INVALID, "/stages", "the scene needs 1 to %d stages",
                            GR_MAX_STAGES);
    int has_base = 0, has_fill_stage = 0;
    for (int w = 0; w < s->nwalls; w++)
        has_base |= s->walls[w].type == GR_WALL_BASE;
    for (int i = 0; i < s->nstages; i++) {
        const GrStage *st = &s->stages[i];
        if (st->name[0] == '\0')
            return stage_error(err, i, "name", "the stage name is empty");
        for (int j = 0; j < i; j++)
            if (strcmp(s->stages[j].name, st->name) == 0)
                return stage_error(err, i, "name", "two stages have the same name");
        if (!(isfinite(st->max_time) && st->max_time >= 0.0))
            return stage_error(err, i, st->type == GR_STAGE_RUN ? "time" : "max_time",
                               "the time limit must be finite and >= 0 (s)");
        const GrWall *wall = NULL;
        if (st->type == GR_STAGE_ADD_PISTON || st->type == GR_STAGE_REMOVE_PLUG) {
            if (st->wall < 0 || st->wall >= s->nwalls)
                return stage_error(err, i, "wall", "wall index out of range");
            wall = &s->walls[st->wall];
        }
        switch (st->type) {
        case GR_STAGE_FILL:
            if (s->fill.count <= 0)
                return stage_error(err, i, "type", "a fill stage needs grains.fill");
            has_fill_stage = 1;
            break;
        case GR_STAGE_SETTLE:
            if (!finite_pos(st->ke_per_grain))
                return stage_error(err, i, "ke_per_grain",
                                   "the kinetic energy threshold must be positive (J)");
            break;
        case GR_STAGE_ADD_PISTON:
            if (wall->type != GR_WALL_PISTON)
                return stage_error(err, i, "wall", "add_piston needs a wall of type piston");
            if (wall->active_at_start)
                return stage_error(err, i, "wall",
                                   "this piston is active from the start (it has z_start)");
            if (!(isfinite(st->gap) && st->gap >= 0.0))
                return stage_error(err, i, "gap", "the gap must be finite and >= 0 (m)");
            if (!(isfinite(st->ramp_time) && st->ramp_time >= 0.0))
                return stage_error(err, i, "ramp_time",
                                   "the ramp time must be finite and >= 0 (s)");
            break;
        case GR_STAGE_REMOVE_PLUG:
            if (wall->type != GR_WALL_BASE)
                return stage_error(err, i, "wall", "remove_plug needs a wall of type base");
            if (!wall->plugged)
                return stage_error(err, i, "wall", "this base is not plugged");
            break;
        case GR_STAGE_DISCHARGE:
            if (!has_base)
                return stage_error(err, i, "type", "a discharge stage needs a wall of type base");
            if (st->grains_left < 0)
                return stage_error(err, i, "grains_left", "grains_left must be >= 0");
            if (!(isfinite(st->stall_time) && st->stall_time >= 0.0))
                return stage_error(err, i, "stall_time", "the stall time must be finite and >= 0");
            break;
        case GR_STAGE_RUN:
            if (!(st->max_time > 0.0))
                return stage_error(err, i, "time", "a run stage needs a positive time (s)");
            break;
        default:
            return stage_error(err, i, "type", "unknown stage type");
        }
    }
    if (s->fill.count > 0 && !has_fill_stage)
        return invalid(err, "/grains/fill", "grains.fill is given but no fill stage pours it");
    return GR_OK;
}

static GrStatus check_outputs_numerics(const GrScene *s, GrError *err)
{
    const GrOutputs *o = &s->outputs;
    const GrNumerics *n = &s->numerics;
    if (!(isfinite(o->series_interval) && o->series_interval >= 0.0))
        return invalid(err, "/outputs/series_interval", "must be finite and >= 0 (s)");
    if (o->field_every < 0)
        return invalid(err, "/outputs/fields/every", "must be >= 0 (steps)");
    if (o->field_every > 0 && !finite_pos(o->bin_size))
        return invalid(err, "/outputs/fields/bin_size", "must be a positive finite number (m)");
    if (o->particles_every < 0)
        return invalid(err, "/outputs/particles/every", "must be >= 0 (steps)");
    if (!finite_pos(o->flow_window))
        return invalid(err, "/outputs/flow_window", "must be a positive finite number (s)");
    if (!finite_pos(o->beverloo_c))
        return invalid(err, "/outputs/beverloo/c", "must be a positive finite number");
    if (!(isfinite(o->beverloo_k) && o->beverloo_k >= 0.0))
        return invalid(err, "/outputs/beverloo/k", "must be finite and >= 0");
    if (!finite_pos(n->dt))
        return invalid(err, "/numerics/dt", "the time step must be a positive finite number (s)");
    if (!finite_pos(n->skin))
        return invalid(err, "/numerics/skin", "the skin must be a positive finite number (m)");
    if (!(n->max_overlap > 0.0 && n->max_overlap <= 0.5))
        return invalid(err, "/numerics/max_overlap", "must be in (0, 0.5]");
    if (!(isfinite(n->expected_max_speed) && n->expected_max_speed >= 0.0))
        return invalid(err, "/numerics/expected_max_speed", "must be finite and >= 0 (m/s)");
    if (!(isfinite(n->exit_depth) && n->exit_depth >= 0.0))
        return invalid(err, "/numerics/exit_depth", "must be finite and >= 0 (m)");
    if (n->sync_every < 1)
        return invalid(err, "/numerics/sync_every", "must be >= 1 (steps)");
    if (n->history != GR_HISTORY_CONTACT && n->history != GR_HISTORY_REBUILD)
        return invalid(err, "/numerics/history", "must be \"contact\" or \"rebuild\"");
    return GR_OK;
}

GrStatus gr_scene_check(const GrScene *s, GrError *err)
{
    for (int k = 0; k < 3; k++)
        if (!isfinite(s->gravity[k]))
            return invalid(err, "/gravity", "gravity must be finite");
    if (check_materials(s, err) || check_outputs_numerics(s, err) || check_walls(s, err) ||
        check_fill(s, err) || check_list(s, err) || check_laws(s, err) || check_stages(s, err))
        return GR_ERR_INVALID;
    if (s->fill.count + s->grains.n <= 0)
        return invalid(err, "/grains", "the scene has no grains: give grains.fill or grains.list");
    if (s->numerics.check_dt) {
        GrDtLimit lim = gr_scene_dt_limit(s);
        if (!(s->numerics.dt <= lim.limit))
            return gr_error_set(
                err, GR_ERR_INVALID, "/numerics/dt",
                "dt = %.3g s exceeds the stability limit %.3g s = min(%.2g t_R, t_c / %.0f) "
                "with Rayleigh time t_R = %.3g s and Hertz contact time t_c = %.3g s at "
                "%.3g m/s; lower numerics.dt, or set \"numerics.check_dt\": false to opt out",
                s->numerics.dt, lim.limit, GR_DT_RAYLEIGH_FRACTION, GR_DT_STEPS_PER_CONTACT,
                lim.rayleigh_time, lim.contact_time, lim.max_speed);
    }
    return GR_OK;
}
