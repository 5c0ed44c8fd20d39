/* Pouring: random non-overlapping insertion of batches into a horizontal slab,
 * each batch falling under gravity before the next one comes.
 *
 * A batch is placed by random sequential addition (rejection against the
 * batch and against any grain already near the slab) up to the scene's packing
 * fraction, which stays below the ~0.38 where random addition jams. With
 * follow_surface the slab sits just above the highest grain, so grains fall a
 * short way instead of the whole silo height: less impact speed and far less
 * simulated time. The next batch waits until the last one left its slab. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim_internal.h"

/* xoshiro256** seeded by splitmix64: small, fast, reproducible everywhere. */
static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

uint64_t gr_rng_next(uint64_t s[4])
{
    uint64_t r = rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return r;
}

double gr_rng_uniform(uint64_t s[4])
{
    return (double)(gr_rng_next(s) >> 11) * 0x1.0p-53;
}

void gr_rng_seed(uint64_t s[4], uint64_t seed)
{
    uint64_t z = seed;
    for (int k = 0; k < 4; k++) {
        z += 0x9e3779b97f4a7c15ull;
        uint64_t x = z;
        x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
        x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
        s[k] = x ^ (x >> 31);
    }
}

/* The last batch is out of the way when it fell below its slab, or when it
 * landed: its mean speed dropped well under the insertion speed (a batch still
 * falling is never slower than that). */
static int batch_left_slab(const GrSim *sim)
{
    const GrStore *s = &sim->s;
    double g = sqrt(sim->gravity[0] * sim->gravity[0] + sim->gravity[1] * sim->gravity[1] +
                    sim->gravity[2] * sim->gravity[2]);
    double vland = 0.1 * fmax(fabs(sim->scene.fill.velocity), sqrt(g * 2.0 * sim->rmax));
    double speed = 0.0;
    long n = 0;
    int above = 0;
    for (long i = 0; i < s->n; i++) {
        if (GR_GONE(s->pos[i]) || s->id[i] < sim->run.batch_first)
            continue;
        const GrV4 v = s->vel[i];
        speed += sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
        n++;
        above |= s->pos[i].z > sim->run.batch_floor - sim->rmax;
    }
    return !above || (n > 0 && speed / (double)n < vland);
}

int gr_fill_done(const GrSim *sim)
{
    if (sim->run.inserted < sim->scene.fill.count)
        return 0;
    return !sim->run.batch_active || batch_left_slab(sim);
}

/* A throw-away hash grid over the slab for the overlap test. */
typedef struct FillGrid {
    double lo[3], cell;
    int dims[3];
    int32_t *head, *next;
    double *xyzr;
    long n, cap;
} FillGrid;

static int grid_free_at(const FillGrid *g, const double x[3], double r)
{
    int c[3];
    for (int a = 0; a < 3; a++)
        c[a] = (int)floor((x[a] - g->lo[a]) / g->cell);
    for (int dz = -1; dz <= 1; dz++)
        for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
                int q[3] = {c[0] + dx, c[1] + dy, c[2] + dz};
                if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= g->dims[0] || q[1] >= g->dims[1] ||
                    q[2] >= g->dims[2])
                    continue;
                long cell = ((long)q[2] * g->dims[1] + q[1]) * g->dims[0] + q[0];
                for (int32_t k = g->head[cell]; k >= 0; k = g->next[k]) {
                    const double *o = &g->xyzr[4 * k];
                    double ex = x[0] - o[0], ey = x[1] - o[1], ez = x[2] - o[2];
                    double m = r + o[3];
                    if (ex * ex + ey * ey + ez * ez < m * m)
                        return 0;
                }
            }
    return 1;
}

static void grid_put(FillGrid *g, const double x[3], double r)
{
    int c[3];
    for (int a = 0; a < 3; a++) {
        c[a] = (int)floor((x[a] - g->lo[a]) / g->cell);
        c[a] = c[a] < 0 ? 0 : (c[a] >= g->dims[a] ? g->dims[a] - 1 : c[a]);
    }
    long cell = ((long)c[2] * g->dims[1] + c[1]) * g->dims[0] + c[0];
    long k = g->n++;
    memcpy(&g->xyzr[4 * k], x, 3 * sizeof *x);
    g->xyzr[4 * k + 3] = r;
    g->next[k] = g->head[cell];
    g->head[cell] = (int32_t)k;
}

GrStatus gr_fill_step(GrSim *sim, int *inserted_any, GrError *err)
{
    const GrFill *f = &sim->scene.fill;
    GrRun *run = &sim->run;
    *inserted_any = 0;
    if (run->inserted >= f->count)
        return GR_OK;
    if (run->batch_active && !batch_left_slab(sim))
        return GR_OK;

    const GrStore *s = &sim->s;
    double dmax = f->diameter * (1.0 + f->diameter_spread);
    double rmax = 0.5 * dmax;
    double floor_z = f->z_min;
    if (f->follow_surface) {
        double top = -INFINITY;
        for (long i = 0; i < s->n; i++)
            if (!GR_GONE(s->pos[i]))
                top = fmax(top, s->pos[i].z + s->pos[i].w);
        if (isfinite(top))
            floor_z = fmax(floor_z, top + 0.5 * dmax);
    }
    double vol_slab = M_PI * f->radius * f->radius * f->height;
    double vmean = M_PI / 6.0 * f->diameter * f->diameter * f->diameter;
    long want = (long)floor(f->packing_fraction * vol_slab / vmean);
    if (want < 1)
        want = 1;
    if (want > f->count - run->inserted)
        want = f->count - run->inserted;

    /* grid over the slab, holding grains already near it and the new ones */
    FillGrid g = {0};
    g.cell = 2.0 * fmax(rmax, sim->rmax);
    g.lo[0] = f->center[0] - f->radius - g.cell;
    g.lo[1] = f->center[1] - f->radius - g.cell;
    g.lo[2] = floor_z - g.cell;
    g.dims[0] = g.dims[1] = (int)ceil(2.0 * (f->radius + g.cell) / g.cell) + 1;
    g.dims[2] = (int)ceil((f->height + 2.0 * g.cell) / g.cell) + 1;
    long ncell = (long)g.dims[0] * g.dims[1] * g.dims[2];
    long near = 0;
    for (long i = 0; i < s->n; i++)
        near += !GR_GONE(s->pos[i]) && s->pos[i].z + s->pos[i].w > floor_z - g.cell;
    g.cap = near + want;
    g.head = malloc((size_t)ncell * sizeof *g.head);
    g.next = malloc((size_t)g.cap * sizeof *g.next);
    g.xyzr = malloc((size_t)g.cap * 4 * sizeof *g.xyzr);
    if (!g.head || !g.next || !g.xyzr) {
        free(g.head);
        free(g.next);
        free(g.xyzr);
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the fill grid");
    }
    for (long c = 0; c < ncell; c++)
        g.head[c] = -1;
    for (long i = 0; i < s->n; i++) {
        const GrV4 *p = &s->pos[i];
        if (!GR_GONE(*p) && p->z + p->w > floor_z - g.cell) {
            double x[3] = {p->x, p->y, p->z};
            grid_put(&g, x, p->w);
        }
    }

    int64_t first = run->next_id;
    long placed = 0;
    long attempts = 0, max_attempts = 200 * want + 1000;
    while (placed < want && attempts < max_attempts) {
        attempts++;
        double d = f->diameter;
        if (f->diameter_spread > 0)
            d *= 1.0 + f->diameter_spread * (2.0 * gr_rng_uniform(run->rng) - 1.0);
        double r = 0.5 * d;
        double rr = (f->radius - r) * sqrt(gr_rng_uniform(run->rng));
        double th = 2.0 * M_PI * gr_rng_uniform(run->rng);
        double x[3] = {f->center[0] + rr * cos(th), f->center[1] + rr * sin(th),
                       floor_z + r + (f->height - 2.0 * r) * gr_rng_uniform(run->rng)};
        if (!grid_free_at(&g, x, r))
            continue;
        grid_put(&g, x, r);
        double v[3] = {0.0, 0.0, f->velocity};
        if (gr_store_add(sim, x, v, NULL, r, f->material, run->next_id) < 0)
            break;
        run->next_id++;
        placed++;
    }
    free(g.head);
    free(g.next);
    free(g.xyzr);
    if (placed == 0)
        return gr_error_set(err, GR_ERR_STAGE, "/grains/fill",
                            "stage %s, t = %.6g s: no room to insert grains in the fill slab at "
                            "z = %.6g m",
                            gr_stage_label(sim), run->time, floor_z);
    run->inserted += placed;
    run->batch_first = first;
    run->batch_floor = floor_z;
    run->batch_active = 1;
    *inserted_any = 1;
    return GR_OK;
}
