/* Save and restore: a GrState holds everything a run needs to continue bit for
 * bit (grains in the engine's order, their last forces, contact histories
 * keyed by grain ids, the piston, the stage machine and the random stream),
 * and a hash of the scene parts it depends on. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_internal.h"

/* ---- hashing ------------------------------------------------------------ */

typedef struct Fnv {
    uint64_t h;
} Fnv;

static void fnv_bytes(Fnv *f, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) {
        f->h ^= b[i];
        f->h *= 0x100000001b3ull;
    }
}

static void fnv_d(Fnv *f, double x)
{
    if (x == 0.0)
        x = 0.0; /* -0 and +0 hash alike */
    fnv_bytes(f, &x, sizeof x);
}

static void fnv_i(Fnv *f, int64_t x)
{
    fnv_bytes(f, &x, sizeof x);
}

static void hash_wall(Fnv *f, const GrWall *w, int with_mass)
{
    fnv_i(f, w->type);
    fnv_i(f, w->material);
    for (int a = 0; a < 3; a++) {
        fnv_d(f, w->point[a]);
        fnv_d(f, w->normal[a]);
    }
    fnv_d(f, w->center[0]);
    fnv_d(f, w->center[1]);
    fnv_d(f, w->radius);
    fnv_d(f, w->z_min);
    fnv_d(f, w->z_max);
    fnv_d(f, w->z);
    fnv_d(f, w->orifice_radius);
    fnv_i(f, w->plugged);
    fnv_i(f, w->active_at_start);
    fnv_d(f, w->z_start);
    if (with_mass) {
        fnv_d(f, w->mass);
        fnv_d(f, w->overweight);
    }
}

static void hash_stage(Fnv *f, const GrStage *s)
{
    fnv_i(f, s->type);
    fnv_d(f, s->max_time);
    fnv_d(f, s->ke_per_grain);
    fnv_i(f, s->grains_left);
    fnv_d(f, s->stall_time);
    fnv_i(f, s->timeout_is_error);
    fnv_i(f, s->wall);
    fnv_d(f, s->gap);
    fnv_d(f, s->ramp_time);
}

/* The scene parts a state depends on, each hashed on its own so that a
 * mismatch can name what differs. The fixed parts (seed and gravity,
 * materials, grains) are taken once, at creation: the engine keeps no copy of
 * the grain arrays. */
static uint64_t hash_base(const GrScene *sc)
{
    Fnv f = {0xcbf29ce484222325ull};
    fnv_i(&f, sc->seed);
    for (int a = 0; a < 3; a++)
        fnv_d(&f, sc->gravity[a]);
    return f.h;
}

static uint64_t hash_materials(const GrScene *sc)
{
    Fnv f = {0xcbf29ce484222325ull};
    fnv_i(&f, sc->nmaterials);
    for (int m = 0; m < sc->nmaterials; m++) {
        fnv_d(&f, sc->materials[m].youngs_modulus);
        fnv_d(&f, sc->materials[m].poisson_ratio);
        fnv_d(&f, sc->materials[m].density);
        for (int k = 0; k < sc->nmaterials; k++) {
            fnv_d(&f, sc->laws[m][k].restitution);
            fnv_d(&f, sc->laws[m][k].friction);
        }
    }
    return f.h;
}

static uint64_t hash_grains(const GrScene *sc)
{
    Fnv f = {0xcbf29ce484222325ull};
    const GrFill *fl = &sc->fill;
    fnv_i(&f, fl->count);
    fnv_i(&f, fl->material);
    fnv_d(&f, fl->diameter);
    fnv_d(&f, fl->diameter_spread);
    fnv_d(&f, fl->center[0]);
    fnv_d(&f, fl->center[1]);
    fnv_d(&f, fl->radius);
    fnv_d(&f, fl->z_min);
    fnv_d(&f, fl->height);
    fnv_d(&f, fl->packing_fraction);
    fnv_d(&f, fl->velocity);
    fnv_i(&f, fl->follow_surface);
    fnv_i(&f, sc->grains.n);
    for (long i = 0; i < sc->grains.n; i++) {
        for (int a = 0; a < 3; a++) {
            fnv_d(&f, sc->grains.position[3 * i + a]);
            fnv_d(&f, sc->grains.velocity[3 * i + a]);
        }
        fnv_d(&f, sc->grains.diameter[i]);
        fnv_i(&f, sc->grains.material[i]);
    }
    return f.h;
}

void gr_scene_hash_fixed(const GrScene *sc, uint64_t fixed[GR_PART_FIXED])
{
    fixed[GR_PART_BASE] = hash_base(sc);
    fixed[GR_PART_MATERIALS] = hash_materials(sc);
    fixed[GR_PART_GRAINS] = hash_grains(sc);
}

/* A piston not yet laid on the grains is no part of the state: a packing
 * settled without one starts a forced discharge, and the other way round.
 * Its mass enters only once it is laid. */
static int wall_in_state(const GrWall *w, int piston_laid)
{
    return w->type != GR_WALL_PISTON || w->active_at_start || piston_laid;
}

/* The parts for a state saved in stage `stage` (begun or not), continuing the
 * fixed ones: numerics, the stages run so far, the walls in the state (their
 * scene indices in `index`, in order). */
static void scene_parts(const GrScene *sc, const uint64_t fixed[GR_PART_FIXED], int stage,
                        int begun, int piston_laid, uint64_t part[GR_STATE_NPARTS],
                        int index[GR_MAX_WALLS])
{
    memset(part, 0, GR_STATE_NPARTS * sizeof *part);
    memcpy(part, fixed, GR_PART_FIXED * sizeof *part);
    Fnv f = {0xcbf29ce484222325ull};
    const GrNumerics *nu = &sc->numerics;
    fnv_d(&f, nu->dt);
    fnv_d(&f, nu->skin);
    fnv_d(&f, nu->exit_depth);
    fnv_i(&f, nu->sync_every);
    if (nu->history != GR_HISTORY_CONTACT) /* the default adds nothing */
        fnv_i(&f, nu->history);
    part[GR_PART_NUMERICS] = f.h;
    f.h = 0xcbf29ce484222325ull;
    int upto = stage + (begun ? 1 : 0);
    if (upto > sc->nstages)
        upto = sc->nstages;
    fnv_i(&f, upto);
    for (int k = 0; k < upto; k++)
        hash_stage(&f, &sc->stages[k]);
    part[GR_PART_STAGES] = f.h;
    int n = 0;
    for (int w = 0; w < sc->nwalls && w < GR_MAX_WALLS; w++) {
        if (!wall_in_state(&sc->walls[w], piston_laid))
            continue;
        f.h = 0xcbf29ce484222325ull;
        hash_wall(&f, &sc->walls[w], sc->walls[w].type == GR_WALL_PISTON);
        if (index)
            index[n] = w;
        part[GR_PART_WALLS + n++] = f.h | 1; /* never 0: 0 marks no wall */
    }
    part[GR_PART_NWALLS] = (uint64_t)n;
}

static uint64_t combine(const uint64_t part[GR_STATE_NPARTS])
{
    Fnv f = {0xcbf29ce484222325ull};
    fnv_bytes(&f, part, GR_STATE_NPARTS * sizeof *part);
    return f.h;
}

uint64_t gr_scene_state_hash(const GrScene *scene, int stage)
{
    int piston = 0;
    for (int k = 0; k < stage && k < scene->nstages; k++)
        piston |= scene->stages[k].type == GR_STAGE_ADD_PISTON;
    uint64_t fixed[GR_PART_FIXED], part[GR_STATE_NPARTS];
    gr_scene_hash_fixed(scene, fixed);
    scene_parts(scene, fixed, stage, 0, piston, part, NULL);
    return combine(part);
}

/* What differs between a state's parts and the scene's, in words (index: the
 * scene's walls in the state, from scene_parts). Returns 0 when they match. */
static int parts_differ(const GrScene *sc, const uint64_t *saved, const uint64_t *mine, int stage,
                        const int *index, char *why, size_t len)
{
    static const char *const what[] = {
        "the seed or gravity", "the materials or contact laws",
        "the grains (fill or listed grains)",
        "the numerics (dt, skin, exit_depth, sync_every or history)"};
    for (int p = 0; p < GR_PART_STAGES; p++)
        if (saved[p] != mine[p]) {
            snprintf(why, len, "%s differ", what[p]);
            return 1;
        }
    if (saved[GR_PART_STAGES] != mine[GR_PART_STAGES]) {
        snprintf(why, len,
                 "the %d stages run before it was saved differ from this scene's first "
                 "%d (types, limits, walls they act on)",
                 stage, stage);
        return 1;
    }
    uint64_t ns = saved[GR_PART_NWALLS], nm = mine[GR_PART_NWALLS];
    for (uint64_t k = 0; k < ns && k < nm; k++)
        if (saved[GR_PART_WALLS + k] != mine[GR_PART_WALLS + k]) {
            snprintf(why, len,
                     "wall '%s' differs from the one it was settled in (type, shape, position, "
                     "material, plug or piston mass)",
                     sc->walls[index[k]].name);
            return 1;
        }
    if (ns != nm) {
        snprintf(why, len,
                 "it was settled in %llu walls and this scene has %llu at that point (a piston "
                 "not yet laid does not count)",
                 (unsigned long long)ns, (unsigned long long)nm);
        return 1;
    }
    return 0;
}

uint64_t gr_sim_state_hash(const GrSim *sim)
{
    /* in id order, so the engine's internal order does not matter */
    const GrStore *s = &sim->s;
    long n = s->n;
    int64_t maxid = -1;
    for (long i = 0; i < n; i++)
        if (!GR_GONE(s->pos[i]) && s->id[i] > maxid)
            maxid = s->id[i];
    long *where = malloc((size_t)(maxid + 2) * sizeof *where);
    Fnv f = {0xcbf29ce484222325ull};
    if (!where)
        return 0;
    for (int64_t k = 0; k <= maxid; k++)
        where[k] = -1;
    for (long i = 0; i < n; i++)
        if (!GR_GONE(s->pos[i]))
            where[s->id[i]] = i;
    for (int64_t k = 0; k <= maxid; k++) {
        long i = where[k];
        if (i < 0)
            continue;
        fnv_i(&f, k);
        fnv_bytes(&f, &s->pos[i], sizeof s->pos[i]);
        fnv_bytes(&f, &s->vel[i], sizeof s->vel[i]);
        if (s->omg)
            fnv_bytes(&f, &s->omg[i], sizeof s->omg[i]);
    }
    free(where);
    if (sim->piston.active) {
        fnv_d(&f, sim->piston.z);
        fnv_d(&f, sim->piston.v);
    }
    fnv_d(&f, sim->run.time);
    return f.h;
}

/* ---- the opaque counters ---------------------------------------------- */

enum {
    I_STAGE,
    I_BEGUN,
    I_STEP,
    I_INSERTED,
    I_BATCH_FIRST,
    I_BATCH_ACTIVE,
    I_NEXT_ID,
    I_RNG0,
    I_RNG1,
    I_RNG2,
    I_RNG3,
    I_DISCHARGED,
    I_AT_START,
    I_FNR,
    I_FNZ,
    I_HAVE_PACKING,
    I_PISTON_ACTIVE,
    I_PISTON_WALL,
    I_PLUGGED,
    I_LAST_SYNC,
    I_IN_SILO,
    I_PK_GRAINS,
    I_BRAKE,
    I_COUNT
};
enum {
    R_T0,
    R_TIME,
    R_BATCH_FLOOR,
    R_LAST_EXIT,
    R_NEXT_SERIES,
    R_FZ0,
    R_MAXOV,
    R_PZ,
    R_PV,
    R_PF,
    R_PMASS,
    R_PK_H,
    R_PK_RHO,
    R_PK_PHI,
    R_PK_QB,
    R_PK_PM,
    R_KE0,
    R_KE,
    R_PSTEPS,
    R_PT0,
    R_PRAMP,
    R_PK_WD,
    R_PK_OW,
    R_REST_T0,
    R_COUNT
};
_Static_assert((int)I_COUNT <= (int)GR_STATE_NINT, "state ints");
_Static_assert((int)R_COUNT <= (int)GR_STATE_NREAL, "state reals");

void gr_state_free(GrState *st)
{
    if (!st)
        return;
    free(st->id);
    free(st->position);
    free(st->velocity);
    free(st->angular_velocity);
    free(st->force);
    free(st->torque);
    free(st->radius);
    free(st->material);
    free(st->pair_a);
    free(st->pair_b);
    free(st->pair_xi);
    free(st->wall_grain);
    free(st->wall_index);
    free(st->wall_xi);
    free(st->exit_time);
    memset(st, 0, sizeof *st);
}

GrStatus gr_sim_save(const GrSim *sim, GrState *out, GrError *err)
{
    memset(out, 0, sizeof *out);
    const GrStore *s = &sim->s;
    const GrNeigh *nb = &sim->nb;
    const GrRun *run = &sim->run;
    long n = 0;
    for (long i = 0; i < s->n; i++)
        n += !GR_GONE(s->pos[i]);
    /* on several ranks the list is each rank's own: the histories are those
     * the last sync gathered on rank 0 (domain.c), in the same order */
    const GrDomain *d = &sim->dom;
    const int gathered = gr_domain_multi(d) && d->valid;
    if (gathered && !d->hist_valid)
        return gr_error_set(err, GR_ERR_INVALID, NULL,
                            "on several ranks a state is saved on rank 0, after a sync");
    long np = 0;
    if (gathered)
        np = d->nhist_pairs;
    else if (sim->rotation && nb->start)
        for (long k = 0; k < nb->npairs; k++)
            np += nb->xi[3 * k] != 0 || nb->xi[3 * k + 1] != 0 || nb->xi[3 * k + 2] != 0;
    long nw = 0;
    if (gathered)
        nw = d->nhist_walls;
    else
        for (long k = 0; k < nb->nhits; k++)
            nw += nb->hits[k].xi[0] != 0 || nb->hits[k].xi[1] != 0 || nb->hits[k].xi[2] != 0;
    size_t n3 = (size_t)(n ? n : 1) * 3;
    out->n = n;
    out->id = malloc((n ? n : 1) * sizeof *out->id);
    out->position = malloc(n3 * sizeof(double));
    out->velocity = malloc(n3 * sizeof(double));
    out->angular_velocity = calloc(n3, sizeof(double));
    out->force = malloc(n3 * sizeof(double));
    out->torque = calloc(n3, sizeof(double));
    out->radius = malloc((n ? n : 1) * sizeof(double));
    out->material = malloc((n ? n : 1) * sizeof(int32_t));
    out->npairs = np;
    out->pair_a = malloc((np ? np : 1) * sizeof(int64_t));
    out->pair_b = malloc((np ? np : 1) * sizeof(int64_t));
    out->pair_xi = malloc((np ? np : 1) * 3 * sizeof(double));
    out->nwall = nw;
    out->wall_grain = malloc((nw ? nw : 1) * sizeof(int64_t));
    out->wall_index = malloc((nw ? nw : 1) * sizeof(int32_t));
    out->wall_xi = malloc((nw ? nw : 1) * 3 * sizeof(double));
    out->nexits = sim->nexits;
    out->exit_time = malloc((sim->nexits ? sim->nexits : 1) * sizeof(double));
    if (!out->id || !out->position || !out->velocity || !out->angular_velocity || !out->force ||
        !out->torque || !out->radius || !out->material || !out->pair_a || !out->pair_b ||
        !out->pair_xi || !out->wall_grain || !out->wall_index || !out->wall_xi || !out->exit_time) {
        gr_state_free(out);
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the saved state");
    }
    long c = 0;
    for (long i = 0; i < s->n; i++) {
        const GrV4 p = s->pos[i];
        if (GR_GONE(p))
            continue;
        out->id[c] = s->id[i];
        double *x = &out->position[3 * c], *v = &out->velocity[3 * c], *f = &out->force[3 * c];
        x[0] = p.x, x[1] = p.y, x[2] = p.z;
        v[0] = s->vel[i].x, v[1] = s->vel[i].y, v[2] = s->vel[i].z;
        f[0] = s->frc[i].x, f[1] = s->frc[i].y, f[2] = s->frc[i].z;
        if (s->omg) {
            double *w = &out->angular_velocity[3 * c], *t = &out->torque[3 * c];
            w[0] = s->omg[i].x, w[1] = s->omg[i].y, w[2] = s->omg[i].z;
            t[0] = s->trq[i].x, t[1] = s->trq[i].y, t[2] = s->trq[i].z;
        }
        out->radius[c] = p.w;
        out->material[c] = s->mat[i];
        c++;
    }
    c = 0;
    for (long k = 0; gathered && k < np + nw; k++) {
        const GrHistRec *h = &d->hist[k];
        if (k < np) {
            out->pair_a[k] = h->a;
            out->pair_b[k] = h->b;
            memcpy(&out->pair_xi[3 * k], h->xi, sizeof h->xi);
        } else {
            out->wall_grain[k - np] = h->a;
            out->wall_index[k - np] = (int32_t)h->b;
            memcpy(&out->wall_xi[3 * (k - np)], h->xi, sizeof h->xi);
        }
    }
    if (np && !gathered)
        for (long i = nb->list_lo; i < nb->list_hi; i++)
            for (int32_t k = nb->start[i]; k < nb->start[i + 1]; k++) {
                const double *x = &nb->xi[3 * k];
                if (x[0] == 0 && x[1] == 0 && x[2] == 0)
                    continue;
                out->pair_a[c] = s->id[i];
                out->pair_b[c] = s->id[nb->j[k]];
                memcpy(&out->pair_xi[3 * c], x, 3 * sizeof *x);
                c++;
            }
    c = 0;
    for (long k = 0; !gathered && k < nb->nhits; k++) {
        const GrWallHit *h = &nb->hits[k];
        if (h->xi[0] == 0 && h->xi[1] == 0 && h->xi[2] == 0)
            continue;
        out->wall_grain[c] = s->id[h->grain];
        out->wall_index[c] = h->wall;
        memcpy(&out->wall_xi[3 * c], h->xi, sizeof h->xi);
        c++;
    }
    memcpy(out->exit_time, sim->exit_time, (size_t)sim->nexits * sizeof(double));

    uint64_t *I = out->ints;
    double *R = out->reals;
    I[I_STAGE] = (uint64_t)run->stage;
    I[I_BEGUN] = (uint64_t)run->stage_begun;
    I[I_STEP] = (uint64_t)run->step;
    I[I_INSERTED] = (uint64_t)run->inserted;
    I[I_BATCH_FIRST] = (uint64_t)run->batch_first;
    I[I_BATCH_ACTIVE] = (uint64_t)run->batch_active;
    I[I_NEXT_ID] = (uint64_t)run->next_id;
    for (int k = 0; k < 4; k++)
        I[I_RNG0 + k] = run->rng[k];
    I[I_DISCHARGED] = (uint64_t)run->discharged;
    I[I_AT_START] = (uint64_t)run->grains_at_start;
    I[I_FNR] = (uint64_t)run->fields_nr;
    I[I_FNZ] = (uint64_t)run->fields_nz;
    I[I_HAVE_PACKING] = (uint64_t)run->have_packing;
    I[I_PISTON_ACTIVE] = (uint64_t)sim->piston.active;
    I[I_LAST_SYNC] = (uint64_t)(int64_t)run->last_sync_step;
    I[I_IN_SILO] = (uint64_t)run->in_silo;
    I[I_PK_GRAINS] = (uint64_t)run->packing.grains;
    R[R_T0] = run->stage_t0;
    R[R_TIME] = run->time;
    R[R_BATCH_FLOOR] = run->batch_floor;
    R[R_LAST_EXIT] = run->last_exit_time;
    R[R_NEXT_SERIES] = run->next_series;
    R[R_FZ0] = run->fields_z0;
    R[R_MAXOV] = run->max_overlap_acc;
    R[R_PZ] = sim->piston.z;
    R[R_PV] = sim->piston.v;
    R[R_PF] = sim->piston.f;
    R[R_PMASS] = sim->piston.mass;
    R[R_PK_H] = run->packing.fill_height;
    R[R_PK_RHO] = run->packing.bulk_density;
    R[R_PK_PHI] = run->packing.solid_fraction;
    R[R_PK_QB] = run->packing.beverloo_rate;
    R[R_PK_PM] = run->packing.piston_mass;
    R[R_PK_WD] = run->packing.w_d;
    R[R_REST_T0] = run->rest_t0;
    I[I_BRAKE] = (uint64_t)sim->piston.brake;
    R[R_PK_OW] = run->packing.overweight;
    R[R_KE0] = run->settle_ke0;
    R[R_KE] = run->settle_ke;
    R[R_PSTEPS] = run->particle_steps;
    R[R_PT0] = sim->piston.t_laid;
    R[R_PRAMP] = sim->piston.ramp;
    int index[GR_MAX_WALLS];
    scene_parts(&sim->scene, sim->scene_fixed, run->stage, run->stage_begun, sim->piston.active,
                out->parts, index);
    out->scene_hash = combine(out->parts);
    /* wall indices in the state count the walls in it, in order */
    int slot[GR_MAX_WALLS];
    for (int w = 0; w < GR_MAX_WALLS; w++)
        slot[w] = -1;
    for (uint64_t k = 0; k < out->parts[GR_PART_NWALLS]; k++)
        slot[index[k]] = (int)k;
    for (long k = 0; k < out->nwall; k++)
        out->wall_index[k] = slot[out->wall_index[k]];
    uint64_t packed = 0;
    for (uint64_t k = 0; k < out->parts[GR_PART_NWALLS]; k++)
        packed |= (uint64_t)(sim->plugged[index[k]] != 0) << k;
    I[I_PLUGGED] = packed;
    I[I_PISTON_WALL] =
        (uint64_t)(int64_t)(sim->piston.wall >= 0 && sim->piston.active ? slot[sim->piston.wall]
                                                                        : -1);
    return GR_OK;
}

/* A state read from a file is checked before anything is built from it: ids,
 * materials and wall indices in range, grains finite and of positive size,
 * each history naming grains of the state. */
static GrStatus check_state(const GrScene *sc, const GrState *st, int nin, GrError *err)
{
    const char *bad = "the saved state is corrupt";
    int64_t maxid = -1;
    for (long i = 0; i < st->n; i++) {
        if (st->id[i] < 0 || st->id[i] > 4000000000LL)
            return gr_error_set(err, GR_ERR_MISMATCH, NULL, "%s: grain %ld has id %lld", bad, i,
                                (long long)st->id[i]);
        if (st->material[i] < 0 || st->material[i] >= sc->nmaterials)
            return gr_error_set(err, GR_ERR_MISMATCH, NULL,
                                "%s: grain %ld has material %d, the scene has %d", bad, i,
                                (int)st->material[i], sc->nmaterials);
        if (!(st->radius[i] > 0.0 && isfinite(st->radius[i])))
            return gr_error_set(err, GR_ERR_MISMATCH, NULL, "%s: grain %ld has radius %g", bad, i,
                                st->radius[i]);
        for (int a = 0; a < 3; a++)
            if (!isfinite(st->position[3 * i + a]) || !isfinite(st->velocity[3 * i + a]))
                return gr_error_set(err, GR_ERR_MISMATCH, NULL,
                                    "%s: grain %ld has a non-finite position or velocity", bad, i);
        if (st->id[i] > maxid)
            maxid = st->id[i];
    }
    for (long k = 0; k < st->npairs; k++)
        if (st->pair_a[k] < 0 || st->pair_b[k] < 0 || st->pair_a[k] > maxid ||
            st->pair_b[k] > maxid)
            return gr_error_set(err, GR_ERR_MISMATCH, NULL,
                                "%s: contact history %ld names grains %lld and %lld", bad, k,
                                (long long)st->pair_a[k], (long long)st->pair_b[k]);
    for (long k = 0; k < st->nwall; k++)
        if (st->wall_grain[k] < 0 || st->wall_grain[k] > maxid || st->wall_index[k] < 0 ||
            st->wall_index[k] >= nin)
            return gr_error_set(err, GR_ERR_MISMATCH, NULL,
                                "%s: wall history %ld names grain %lld and wall %d of %d", bad, k,
                                (long long)st->wall_grain[k], (int)st->wall_index[k], nin);
    return GR_OK;
}

static GrSim *restore_state(const GrScene *scene, const GrRunOptions *opt, const GrState *st,
                            GrError *err);

GrSim *gr_sim_restore(const GrScene *scene, const GrRunOptions *opt, const GrState *st,
                      GrError *err)
{
    int dyn = gr_threads_enter(); /* the team as the engine's regions need it */
    GrSim *sim = restore_state(scene, opt, st, err);
    gr_threads_leave(dyn);
    return sim;
}

static GrSim *restore_state(const GrScene *scene, const GrRunOptions *opt, const GrState *st,
                            GrError *err)
{
    const uint64_t *I = st->ints;
    const double *R = st->reals;
    int stage = (int)I[I_STAGE], begun = (int)I[I_BEGUN];
    if (stage < 0 || stage > scene->nstages) {
        gr_error_set(err, GR_ERR_MISMATCH, NULL,
                     "the saved state is at stage %d but the scene has %d stages", stage,
                     scene->nstages);
        return NULL;
    }
    uint64_t fixed[GR_PART_FIXED], mine[GR_STATE_NPARTS];
    int index[GR_MAX_WALLS];
    gr_scene_hash_fixed(scene, fixed);
    const int laid = (int)I[I_PISTON_ACTIVE];
    scene_parts(scene, fixed, stage, begun, laid, mine, index);
    char why[256];
    if (parts_differ(scene, st->parts, mine, stage, index, why, sizeof why)) {
        gr_error_set(err, GR_ERR_MISMATCH, NULL,
                     "the saved state does not belong to this scene: %s", why);
        return NULL;
    }
    const int nin = (int)mine[GR_PART_NWALLS];
    if (check_state(scene, st, nin, err) != GR_OK)
        return NULL;
    GrSim *sim = gr_sim_alloc(scene, opt, fixed, err);
    if (!sim)
        return NULL;
    if (st->n > sim->s.cap) {
        gr_error_set(err, GR_ERR_MISMATCH, NULL, "the saved state has more grains than the scene");
        gr_sim_free(sim);
        return NULL;
    }
    GrStore *s = &sim->s;
    for (long i = 0; i < st->n; i++) {
        long k =
            gr_store_add(sim, &st->position[3 * i], &st->velocity[3 * i],
                         &st->angular_velocity[3 * i], st->radius[i], st->material[i], st->id[i]);
        s->frc[k] = (GrV4){st->force[3 * i], st->force[3 * i + 1], st->force[3 * i + 2], 0.0};
        if (s->trq)
            s->trq[k] = (GrV4){st->torque[3 * i], st->torque[3 * i + 1], st->torque[3 * i + 2], 0};
    }
    GrRun *run = &sim->run;
    run->stage = stage;
    run->stage_begun = begun;
    run->step = (long)I[I_STEP];
    run->inserted = (long)I[I_INSERTED];
    run->batch_first = (long)I[I_BATCH_FIRST];
    run->batch_active = (int)I[I_BATCH_ACTIVE];
    run->next_id = (int64_t)I[I_NEXT_ID];
    for (int k = 0; k < 4; k++)
        run->rng[k] = I[I_RNG0 + k];
    run->discharged = (long)I[I_DISCHARGED];
    run->grains_at_start = (long)I[I_AT_START];
    run->fields_nr = (long)I[I_FNR];
    run->fields_nz = (long)I[I_FNZ];
    run->have_packing = (int)I[I_HAVE_PACKING];
    run->last_sync_step = (long)(int64_t)I[I_LAST_SYNC];
    run->in_silo = (long)I[I_IN_SILO];
    run->packing.grains = (long)I[I_PK_GRAINS];
    run->stage_t0 = R[R_T0];
    run->time = R[R_TIME];
    run->batch_floor = R[R_BATCH_FLOOR];
    run->last_exit_time = R[R_LAST_EXIT];
    run->next_series = R[R_NEXT_SERIES];
    run->fields_z0 = R[R_FZ0];
    run->max_overlap_acc = R[R_MAXOV];
    run->packing.fill_height = R[R_PK_H];
    run->packing.bulk_density = R[R_PK_RHO];
    run->packing.solid_fraction = R[R_PK_PHI];
    run->packing.beverloo_rate = R[R_PK_QB];
    run->packing.piston_mass = R[R_PK_PM];
    run->packing.w_d = R[R_PK_WD];
    run->rest_t0 = R[R_REST_T0];
    sim->piston.brake = (int)I[I_BRAKE];
    run->energy_stale = 1; /* the guard takes its reference at the next check */
    run->packing.overweight = R[R_PK_OW];
    run->settle_ke0 = R[R_KE0];
    run->settle_ke = R[R_KE];
    run->particle_steps = R[R_PSTEPS];
    sim->piston.active = (int)I[I_PISTON_ACTIVE];
    int64_t pw = (int64_t)I[I_PISTON_WALL];
    sim->piston.wall = laid && pw >= 0 && pw < nin ? index[pw] : -1;
    sim->piston.z = R[R_PZ];
    sim->piston.v = R[R_PV];
    sim->piston.f = R[R_PF];
    sim->piston.mass = R[R_PMASS];
    sim->piston.t_laid = R[R_PT0];
    sim->piston.ramp = R[R_PRAMP];
    for (int k = 0; k < nin; k++)
        sim->plugged[index[k]] = (int)((I[I_PLUGGED] >> k) & 1);
    if (st->nexits > sim->exits_cap) {
        gr_error_set(err, GR_ERR_MISMATCH, NULL, "the saved state has more exits than grains");
        gr_sim_free(sim);
        return NULL;
    }
    if (st->nexits > 0)
        memcpy(sim->exit_time, st->exit_time, (size_t)st->nexits * sizeof(double));
    sim->nexits = st->nexits;

    /* Histories go in as the first rebuild's carries (neighbour.c), keyed by
     * index in the store order (which is the saved order). */
    int64_t maxid = -1;
    for (long i = 0; i < s->n; i++)
        maxid = s->id[i] > maxid ? s->id[i] : maxid;
    long *where = malloc((size_t)(maxid + 2) * sizeof *where);
    GrNeigh *nb = &sim->nb;
    nb->wcarry = malloc((size_t)(st->nwall ? st->nwall : 1) * sizeof *nb->wcarry);
    if (!where || !nb->wcarry || gr_neigh_reserve_carries(sim, st->npairs, err) != GR_OK) {
        free(where);
        gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the restored histories");
        gr_sim_free(sim);
        return NULL;
    }
    nb->wcarry_cap = st->nwall ? st->nwall : 1;
    for (int64_t k = 0; k <= maxid; k++)
        where[k] = -1;
    for (long i = 0; i < s->n; i++)
        where[s->id[i]] = i;
    long c = 0;
    for (long k = 0; k < st->npairs; k++) {
        int64_t a = st->pair_a[k], b = st->pair_b[k];
        if (a < 0 || b < 0 || a > maxid || b > maxid || where[a] < 0 || where[b] < 0)
            continue;
        nb->pi[c] = (int32_t)where[a];
        nb->j[c] = (int32_t)where[b];
        memcpy(&nb->xi[3 * c], &st->pair_xi[3 * k], 3 * sizeof(double));
        c++;
    }
    nb->ncarry = c;
    c = 0;
    for (long k = 0; k < st->nwall; k++) {
        int64_t g = st->wall_grain[k];
        int32_t wk = st->wall_index[k];
        if (g < 0 || g > maxid || where[g] < 0 || wk < 0 || wk >= nin)
            continue;
        GrWallHit hit = {(int32_t)where[g], (int32_t)index[wk], {0, 0, 0}, {0, 0, 0}};
        memcpy(hit.xi, &st->wall_xi[3 * k], sizeof hit.xi);
        nb->wcarry[c++] = hit;
    }
    nb->nwcarry = c;
    free(where);
    /* The first rebuild must take these carries as they are: it runs with no
     * list yet, so collect_carry keeps them (see neighbour.c). */
    nb->restored = 1;
    gr_domain_reset(sim); /* every rank restored the same state */
    if (gr_neigh_rebuild(sim, err) != GR_OK) {
        gr_sim_free(sim);
        return NULL;
    }
    /* a state is taken after its sync point's rebuild: the next loop turn must
     * not sync again at this step */
    run->last_sync_step = run->step;
    (void)R;
    return sim;
}
