/* Neighbour rebuild: drop departed grains, sort the rest along the cell grid,
 * cut the slabs, build the half neighbour list and the wall-contact list, and
 * carry every live contact history across.
 *
 * A rebuild runs when some grain (or the piston) moved more than half the skin
 * since the last one, so no pair closer than the cutoff 2 R + skin can be
 * missed in between. Sorting at every rebuild is a counting sort, O(N), and
 * keeps neighbours adjacent in memory; it also makes the slab cut exact (all
 * pairs of slab k lie in slabs k and k+1). Histories are keyed by grain
 * through the sort's permutation, so a contact keeps its tangential spring
 * across rebuilds, as LIGGGHTS does. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "sim_internal.h"

/* Slabs per scene: up to 64, or one per about 1,024 grains in larger scenes
 * (up to GR_MAX_SLABS), so that the few slabs a multi-step sweep has in hand
 * at once (sweep.c) stay in the cache. */
#define BASE_SLABS 64
#define GRAINS_PER_SLAB 1024
/* Scenes below SMALL_SCENE grains: one slab per SMALL_PER_SLAB grains from
 * SMALL_GRAINS on, so that their threads share the work too (one below).
 * Measured on 1,000 grains, one thread: 5.1 to 6.1e6 particle-steps/s with
 * one slab or with one per 256 grains alike. */
#define SMALL_SCENE 4096
#define SMALL_GRAINS 512
#define SMALL_PER_SLAB 256

/* The rebuild's passes over the grains run on the threads above this many
 * grains: below it a pass takes a few microseconds, about what waking the
 * other threads costs. On two threads the serial passes cost more than their
 * own work: the other core wrote half of what they read. */
#define PARALLEL_GRAINS 4096

/* Room for a rebuild's temporary arrays: the histories' array past the
 * carried histories compacted at its front (collect_carry), when it is big
 * enough; else a buffer of its own, freed at the end of the rebuild. */
static size_t xi_room(const GrNeigh *nb)
{
    return nb->xi ? (size_t)(nb->cap - nb->ncarry) * 3 * sizeof *nb->xi : 0;
}

static void *rebuild_scratch(GrNeigh *nb, size_t bytes)
{
    if (xi_room(nb) >= bytes)
        return nb->xi + 3 * nb->ncarry;
    if ((size_t)nb->scratch_cap < bytes) {
        free(nb->scratch);
        nb->scratch = malloc(bytes);
        nb->scratch_cap = nb->scratch ? (long)bytes : 0;
    }
    return nb->scratch;
}

int gr_grow_array(void **p, long *cap, long need, size_t size)
{
    if (need <= *cap)
        return 1;
    long ncap = need + need / 4 + 64;
    void *q = realloc(*p, (size_t)ncap * size);
    if (!q)
        return 0;
    *p = q;
    *cap = ncap;
    return 1;
}

void gr_neigh_free(GrNeigh *nb)
{
    free(nb->start);
    free(nb->j);
    free(nb->xi);
    free(nb->live);
    free(nb->pi);
    for (int t = 0; t < GR_MAX_OWNERS; t++)
        free(nb->cont[t]);
    free(nb->cell_start);
    free(nb->hits);
    free(nb->wcarry);
    free(nb->order);
    free(nb->inverse);
    free(nb->cellof);
    free(nb->scratch);
    memset(nb, 0, sizeof *nb);
}

/* The live contact histories, compacted in place to the front of the list's
 * own arrays: carry c is the pair (pi[c], j[c]) of grains in the current
 * order with history xi[c]. Entry c is written after entry k >= c was read,
 * so nothing is overwritten unread, and the carries cost no memory of their
 * own. */
static GrStatus collect_carry(GrSim *sim, GrError *err)
{
    GrNeigh *nb = &sim->nb;
    long n = sim->s.n;
    if (nb->restored) {
        nb->restored = 0;
        return GR_OK;
    }
    nb->ncarry = 0;
    if (nb->start && nb->npairs > 0 && sim->rotation &&
        sim->scene.numerics.history == GR_HISTORY_REBUILD) {
        /* LIGGGHTS' way: a history kept since its contact ended goes only
         * into a rebuild that finds its grains touching again; the others
         * are dropped here */
        long c = 0;
        const GrV4 *pos = sim->s.pos;
        int32_t *restrict pi = nb->pi, *restrict jj = nb->j;
        double *restrict xi = nb->xi;
        for (long i = nb->list_lo; i < nb->list_hi && i < n; i++) {
            for (int32_t k = nb->start[i]; k < nb->start[i + 1]; k++) {
                const double x0 = xi[3 * k], x1 = xi[3 * k + 1], x2 = xi[3 * k + 2];
                const int32_t jk = jj[k];
                const GrV4 a = pos[i], b = pos[jk];
                const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
                const double rsum = a.w + b.w;
                const int touch = dx * dx + dy * dy + dz * dz < rsum * rsum;
                pi[c] = (int32_t)i;
                jj[c] = jk;
                xi[3 * c] = x0;
                xi[3 * c + 1] = x1;
                xi[3 * c + 2] = x2;
                c += touch & ((x0 != 0) | (x1 != 0) | (x2 != 0));
            }
        }
        nb->ncarry = c;
    } else if (nb->start && nb->npairs > 0 && sim->rotation) {
        long c = 0;
        /* only grains that were in the list when it was built have entries;
         * a pair not live has a zero history (forces.c) */
        long nlist = nb->list_hi;
        /* written always, kept when carried (c <= k: entry k is read before
         * anything is written over it): whether a pair carries a history is
         * a coin toss, a branch on it mispredicted every other pair */
        int32_t *restrict pi = nb->pi, *restrict jj = nb->j;
        double *restrict xi = nb->xi;
        const uint8_t *restrict live = nb->live;
        for (long i = nb->list_lo; i < nlist && i < n; i++) {
            for (int32_t k = nb->start[i]; k < nb->start[i + 1]; k++) {
                const double x0 = xi[3 * k], x1 = xi[3 * k + 1], x2 = xi[3 * k + 2];
                const int32_t jk = jj[k];
                pi[c] = (int32_t)i;
                jj[c] = jk;
                xi[3 * c] = x0;
                xi[3 * c + 1] = x1;
                xi[3 * c + 2] = x2;
                c += live[k] & ((x0 != 0) | (x1 != 0) | (x2 != 0));
            }
        }
        nb->ncarry = c;
    }
    nb->nwcarry = 0;
    if (nb->nhits) {
        if (!gr_grow_array((void **)&nb->wcarry, &nb->wcarry_cap, nb->nhits, sizeof *nb->wcarry))
            return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate wall histories");
        long c = 0;
        for (long k = 0; k < nb->nhits; k++) {
            const GrWallHit *h = &nb->hits[k];
            if (h->xi[0] != 0 || h->xi[1] != 0 || h->xi[2] != 0)
                nb->wcarry[c++] = *h;
        }
        nb->nwcarry = c;
    }
    return GR_OK;
}

/* Cell grid over the live grains; coarser cells when the box is huge so the
 * grid never costs more memory than the grains. */
static GrStatus make_grid(GrSim *sim, GrError *err)
{
    GrStore *s = &sim->s;
    double lo0 = INFINITY, lo1 = INFINITY, lo2 = INFINITY;
    double hi0 = -INFINITY, hi1 = -INFINITY, hi2 = -INFINITY;
    long live = 0;
    const long n = s->n;
    const GrV4 *pos = s->pos;
    /* (comparisons, not fmin and fmax: those are calls; a NaN is skipped by
     * both) */
#pragma omp parallel for num_threads(sim->threads) if (n > PARALLEL_GRAINS)                      \
    reduction(min : lo0, lo1, lo2) reduction(max : hi0, hi1, hi2) reduction(+ : live)
    for (long i = 0; i < n; i++) {
        const GrV4 p = pos[i];
        if (GR_GONE(p))
            continue;
        live++;
        lo0 = p.x < lo0 ? p.x : lo0;
        lo1 = p.y < lo1 ? p.y : lo1;
        lo2 = p.z < lo2 ? p.z : lo2;
        hi0 = p.x > hi0 ? p.x : hi0;
        hi1 = p.y > hi1 ? p.y : hi1;
        hi2 = p.z > hi2 ? p.z : hi2;
    }
    const double lo[3] = {lo0, lo1, lo2}, hi[3] = {hi0, hi1, hi2};
    return gr_neigh_grid(sim, lo, hi, live, err);
}

GrStatus gr_neigh_grid(GrSim *sim, const double lo_in[3], const double hi_in[3], long live,
                       GrError *err)
{
    GrNeigh *nb = &sim->nb;
    double lo[3] = {lo_in[0], lo_in[1], lo_in[2]}, hi[3] = {hi_in[0], hi_in[1], hi_in[2]};
    if (live == 0) {
        lo[0] = lo[1] = lo[2] = 0;
        hi[0] = hi[1] = hi[2] = 0;
    }
    for (int a = 0; a < 3; a++) {
        if (!isfinite(lo[a]) || !isfinite(hi[a]))
            return gr_error_set(err, GR_ERR_UNSTABLE, NULL,
                                "a grain position is not finite at the neighbour rebuild");
    }
    double cell = 2.0 * sim->rmax + sim->skin;
    double maxcells = 4.0 * (double)live + 4096.0;
    for (;;) {
        double c = 1;
        for (int a = 0; a < 3; a++)
            c *= floor((hi[a] - lo[a]) / cell) + 1;
        if (c <= maxcells)
            break;
        cell *= 1.26;
    }
    nb->cell = cell;
    long nc = 1;
    for (int a = 0; a < 3; a++) {
        nb->lo[a] = lo[a];
        nb->dims[a] = (int)floor((hi[a] - lo[a]) / cell) + 1;
        nc *= nb->dims[a];
    }
    nb->ncells = nc;
    if (!gr_grow_array((void **)&nb->cell_start, &nb->cells_cap, nc + 1, sizeof *nb->cell_start))
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate %ld cells", nc);
    return GR_OK;
}

#define GATHER(type, arr)                                                                          \
    do {                                                                                           \
        if (arr) {                                                                                 \
            type *tmp_ = (type *)tmp;                                                              \
            _Pragma("omp parallel num_threads(nt) if (n > PARALLEL_GRAINS)")                       \
            {                                                                                      \
                _Pragma("omp for") for (long k = 0; k < n; k++) tmp_[k] = (arr)[nb->order[k]];     \
                _Pragma("omp for") for (long k = 0; k < n; k++)(arr)[k] = tmp_[k];                 \
            }                                                                                      \
        }                                                                                          \
    } while (0)

/* Counting sort by cell (stable), dropping departed grains. */
static GrStatus sort_grains(GrSim *sim, GrError *err)
{
    GrStore *s = &sim->s;
    GrNeigh *nb = &sim->nb;
    long nold = s->n;
    long nc = nb->ncells;
    int32_t *cs = nb->cell_start;
    const int nt = sim->threads;
    memset(cs, 0, (size_t)(nc + 1) * sizeof *cs);
    /* each grain's cell on the threads, their counts in one pass (the
     * histogram's increments collide) */
#pragma omp parallel for num_threads(nt) if (nold > PARALLEL_GRAINS)
    for (long i = 0; i < nold; i++) {
        nb->cellof[i] = GR_GONE(s->pos[i]) ? -1 : (int32_t)gr_cell_of(nb, &s->pos[i]);
        nb->inverse[i] = -1;
    }
    for (long i = 0; i < nold; i++)
        cs[nb->cellof[i] + 1] += nb->cellof[i] >= 0;
    for (long c = 0; c < nc; c++)
        cs[c + 1] += cs[c];
    long n = cs[nc];
    /* scatter: order[new] = old, with cs[c] as the running cursor of cell c */
    for (long i = 0; i < nold; i++) {
        int32_t c = nb->cellof[i];
        if (c < 0)
            continue;
        nb->order[cs[c]++] = (int32_t)i;
    }
    /* cs[c] now holds the end of cell c: shift back to starts */
    for (long c = nc; c > 0; c--)
        cs[c] = cs[c - 1];
    cs[0] = 0;
#pragma omp parallel for num_threads(nt) if (n > PARALLEL_GRAINS)
    for (long k = 0; k < n; k++)
        nb->inverse[nb->order[k]] = (int32_t)k;

    void *tmp = rebuild_scratch(nb, (size_t)(n > 0 ? n : 1) * sizeof(GrV4));
    if (!tmp)
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the sort's buffer");
    GATHER(GrV4, s->pos);
    GATHER(GrV4, s->vel);
    GATHER(GrV4, s->omg);
    GATHER(GrV4, s->frc);
    GATHER(GrV4, s->trq);
    GATHER(int64_t, s->id);
    GATHER(int32_t, s->mat);
    s->n = n;
#pragma omp parallel for num_threads(nt) if (n > PARALLEL_GRAINS)
    for (long k = 0; k < n; k++) {
        s->ref[3 * k] = (float)s->pos[k].x;
        s->ref[3 * k + 1] = (float)s->pos[k].y;
        s->ref[3 * k + 2] = (float)s->pos[k].z;
    }
    return GR_OK;
}

/* Slabs: whole z-layers of cells, balanced by grain count; their number
 * depends on the grains alone, never on the thread or rank count (the cuts
 * decide the order of the sums). at[L * stride] is the first grain of cell
 * layer L (L = 0 .. layers); the slab starts go to start, the layer each
 * begins at to layer when given. */
int gr_neigh_cut_slabs(long n, int layers, const int32_t *at, long stride, int32_t *start,
                       int *layer)
{
    long want = n / GRAINS_PER_SLAB > BASE_SLABS ? n / GRAINS_PER_SLAB : BASE_SLABS;
    if (n < SMALL_SCENE) /* fewer, of SMALL_PER_SLAB grains */
        want = n < SMALL_GRAINS ? 1 : n / SMALL_PER_SLAB;
    if (want > GR_MAX_SLABS)
        want = GR_MAX_SLABS;
    int ns = layers < want ? layers : (int)want;
    if (ns > 1)
        ns &= ~1; /* even: the two colour phases pair up */
    if (ns < 2)
        ns = 1;
    start[0] = 0;
    if (layer)
        layer[0] = 0;
    int L = 0;
    for (int k = 1; k < ns; k++) {
        long target = n * k / ns;
        /* at least one layer per slab, leaving enough layers for the rest */
        int Lmin = L + 1, Lmax = layers - (ns - k);
        int Lk = Lmin;
        while (Lk < Lmax && at[(long)Lk * stride] < target)
            Lk++;
        start[k] = at[(long)Lk * stride];
        if (layer)
            layer[k] = Lk;
        L = Lk;
    }
    start[ns] = (int32_t)n;
    if (layer)
        layer[ns] = layers;
    return ns;
}

/* The candidate neighbours j > i of grain i, in ascending j: its own cell
 * after i, then the 13 forward cells in ascending cell order. Returns the
 * number of index ranges written to b[], e[] and, in *room, their total. */
static inline int candidate_ranges(const GrNeigh *nb, long i, const GrV4 *pi, int32_t b[14],
                                   int32_t e[14], long *room)
{
    static const int8_t fwd[14][3] = {{0, 0, 0},   {1, 0, 0},  {-1, 1, 0}, {0, 1, 0},  {1, 1, 0},
                                      {-1, -1, 1}, {0, -1, 1}, {1, -1, 1}, {-1, 0, 1}, {0, 0, 1},
                                      {1, 0, 1},   {-1, 1, 1}, {0, 1, 1},  {1, 1, 1}};
    long c = gr_cell_of(nb, pi);
    int nx = nb->dims[0], ny = nb->dims[1], nz = nb->dims[2];
    int ix = (int)(c % nx), iy = (int)((c / nx) % ny), iz = (int)(c / ((long)nx * ny));
    int nr = 0;
    long total = 0;
    for (int s = 0; s < 14; s++) {
        int jx = ix + fwd[s][0], jy = iy + fwd[s][1], jz = iz + fwd[s][2];
        if (jx < 0 || jx >= nx || jy < 0 || jy >= ny || jz >= nz)
            continue;
        long cj = ((long)jz * ny + jy) * nx + jx;
        b[nr] = s == 0 ? (int32_t)i + 1 : nb->cell_start[cj];
        e[nr] = nb->cell_start[cj + 1];
        if (e[nr] > b[nr]) {
            total += e[nr] - b[nr];
            nr++;
        }
    }
    *room = total;
    return nr;
}

/* The neighbours j > i of grain i within the skin, written to out (room for
 * every candidate): written always, kept when near, so no branch to
 * mispredict (near or not is a coin toss per candidate). */
static inline long scan_pairs(const GrSim *sim, const GrV4 pi, int nr, const int32_t *b,
                              const int32_t *e, int32_t *restrict out)
{
    const GrV4 *pos = sim->s.pos;
    const double skin = sim->skin;
    long count = 0;
    for (int r = 0; r < nr; r++) {
        for (int32_t j = b[r]; j < e[r]; j++) {
            double dx = pi.x - pos[j].x, dy = pi.y - pos[j].y, dz = pi.z - pos[j].z;
            double cut = pi.w + pos[j].w + skin;
            out[count] = j;
            count += dx * dx + dy * dy + dz * dz < cut * cut;
        }
    }
    return count;
}

/* The list's per-pair arrays with room for cap pairs (their contents kept),
 * the histories' too when asked; 0, or -1 when an allocation failed. */
static int grow_list(GrNeigh *nb, long cap, int histories)
{
    int32_t *j = realloc(nb->j, (size_t)cap * sizeof *j);
    if (j)
        nb->j = j;
    int32_t *pi = realloc(nb->pi, (size_t)cap * sizeof *pi);
    if (pi)
        nb->pi = pi;
    int ok = j && pi;
    if (histories) {
        double *xi = realloc(nb->xi, (size_t)cap * 3 * sizeof *xi);
        if (xi)
            nb->xi = xi;
        uint8_t *live = realloc(nb->live, (size_t)cap);
        if (live)
            nb->live = live;
        ok = ok && xi && live;
    }
    if (!ok)
        return -1;
    nb->cap = cap;
    return 0;
}

/* Where each carried history goes in the new list: its grains mapped to the
 * new order, its pair found by bisection among the new pairs of its first
 * grain (still in the scan's regions: thread t's grains [p0 + m t / nt,
 * p0 + m (t+1) / nt) from buf + t region, m = p1 - p0). The new index
 * replaces pi[c], -1 when the pair is gone or its first grain has no pairs in
 * this list (on several ranks: another rank's); a pair whose grains swapped
 * order takes the history with its sign flipped. */
static void place_carries(GrSim *sim, long p0, long p1, const int32_t *buf, long region, int nt)
{
    GrNeigh *nb = &sim->nb;
    const long n = p1 - p0;
    const int32_t *inv = nb->inverse;
#pragma omp parallel for num_threads(nt) if (nb->ncarry > 20000)
    for (long c = 0; c < nb->ncarry; c++) {
        int32_t a = inv[nb->pi[c]], b = inv[nb->j[c]];
        nb->pi[c] = -1;
        if (a < 0 || b < 0)
            continue;
        double sgn = 1.0;
        if (a > b) {
            int32_t t = a;
            a = b;
            b = t;
            sgn = -1.0;
        }
        if (a < p0 || a >= p1)
            continue;
        /* the thread whose range holds a */
        const long ra = a - p0;
        int t = (int)((ra * nt) / n);
        while (t + 1 < nt && n * (t + 1) / nt <= ra)
            t++;
        while (t > 0 && n * t / nt > ra)
            t--;
        const long i0 = p0 + n * t / nt;
        const int32_t *js = buf + (long)t * region + (nb->start[a] - nb->start[i0]);
        const int32_t cnt = nb->start[a + 1] - nb->start[a];
        int32_t lo = 0, hi = cnt;
        while (lo < hi) {
            int32_t mid = lo + (hi - lo) / 2;
            if (js[mid] < b)
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo < cnt && js[lo] == b) {
            nb->pi[c] = nb->start[a] + lo;
            double *x = &nb->xi[3 * c];
            x[0] = sgn * x[0];
            x[1] = sgn * x[1];
            x[2] = sgn * x[2];
        }
    }
}

/* Moves carry c's history from xi[c] to its pair's slot pi[c] (a partial
 * permutation: the slots are distinct), in place, following each chain
 * through slots that still hold a carry not yet moved; then clears every slot
 * that received none. live marks the slots that received one. */
static void move_carries(GrNeigh *nb, long np, int nt)
{
    const long nc = nb->ncarry;
    double *xi = nb->xi;
    int32_t *to = nb->pi;
    const int32_t done = -2;
    if (np > 0)
        memset(nb->live, 0, (size_t)np);
    for (long c = 0; c < nc; c++) {
        int32_t t = to[c];
        if (t == done)
            continue;
        to[c] = done;
        if (t < 0)
            continue;
        double v[3] = {xi[3 * c], xi[3 * c + 1], xi[3 * c + 2]};
        for (;;) {
            /* slot t may hold carry t, not moved yet: take it along */
            int32_t next = t < nc ? to[t] : done;
            double w[3] = {xi[3 * t], xi[3 * t + 1], xi[3 * t + 2]};
            xi[3 * t] = v[0];
            xi[3 * t + 1] = v[1];
            xi[3 * t + 2] = v[2];
            nb->live[t] = 1;
            if (next == done)
                break;
            to[t] = done;
            if (next < 0)
                break;
            memcpy(v, w, sizeof v);
            t = next;
        }
    }
#pragma omp parallel for num_threads(nt) if (np > 8 * PARALLEL_GRAINS)
    for (long p = 0; p < np; p++)
        if (!nb->live[p])
            xi[3 * p] = xi[3 * p + 1] = xi[3 * p + 2] = 0.0;
}

/* One scan of the cells: each thread lists the pairs of a contiguous range of
 * grains into its own region of a scratch buffer, then the regions are copied
 * into the CSR list at offsets known from the counts. A region that fills up
 * makes the scan run again with twice the room (only when the list grew a
 * lot, or at the first build, whose guess is 8 pairs per grain). */
static GrStatus build_pairs(GrSim *sim, long p0, long p1, GrError *err)
{
    GrNeigh *nb = &sim->nb;
    const long n = p1 - p0; /* the grains whose pairs this list holds */
    int nt = sim->threads < GR_MAX_OWNERS ? sim->threads : GR_MAX_OWNERS;
    if (n <= 8192 || nt < 1)
        nt = 1;
    long cap_start = nb->start_cap;
    if (!gr_grow_array((void **)&nb->start, &cap_start, p1 + 1, sizeof *nb->start))
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the neighbour list");
    nb->start_cap = cap_start;
    nb->start[p0] = 0;
    long used[GR_MAX_OWNERS];
    size_t bytes = (size_t)(8 * n + 4096) * sizeof(int32_t);
    if (xi_room(nb) > bytes)
        bytes = xi_room(nb);
    int32_t *buf;
    long region;
    for (;;) {
        buf = rebuild_scratch(nb, bytes);
        if (!buf)
            return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the neighbour scan");
        region = (long)(bytes / sizeof(int32_t)) / nt;
        int full = 0;
#pragma omp parallel num_threads(nt) reduction(| : full)
        {
            const int t = omp_get_thread_num();
            const long i0 = p0 + n * t / nt, i1 = p0 + n * (t + 1) / nt;
            int32_t *out = buf + (long)t * region;
            long u = 0;
            for (long i = i0; i < i1; i++) {
                const GrV4 pi = sim->s.pos[i];
                int32_t b[14], e[14];
                long room;
                int nr = candidate_ranges(nb, i, &pi, b, e, &room);
                if (u + room > region) {
                    full = 1;
                    break;
                }
                long c = scan_pairs(sim, pi, nr, b, e, out + u);
                nb->start[i + 1] = (int32_t)c;
                u += c;
            }
            used[t] = u;
        }
        if (!full)
            break;
        bytes *= 2;
    }
    for (long i = p0; i < p1; i++)
        nb->start[i + 1] += nb->start[i];
    long np = nb->start[p1];
    long cap = nb->cap;
    if (np > cap || !nb->j) { /* never NULL: the fill pass offsets into it */
        const int in_xi = nb->xi && buf == (int32_t *)(void *)(nb->xi + 3 * nb->ncarry);
        /* histories only with friction (realloc keeps the scan's regions in xi) */
        if (grow_list(nb, np + np / 8 + 1024, sim->rotation))
            return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate %ld neighbour pairs", np);
        if (in_xi)
            buf = (int32_t *)(void *)(nb->xi + 3 * nb->ncarry);
    }
    place_carries(sim, p0, p1, buf, region, nt);
#pragma omp parallel num_threads(nt)
    {
        const int t = omp_get_thread_num();
        const long i0 = p0 + n * t / nt;
        if (used[t] > 0)
            memmove(nb->j + nb->start[i0], buf + (long)t * region, (size_t)used[t] * sizeof *nb->j);
    }
    if (sim->rotation)
        move_carries(nb, np, nt);
#pragma omp parallel for schedule(static) num_threads(nt)
    for (long i = p0; i < p1; i++)
        for (int32_t p = nb->start[i]; p < nb->start[i + 1]; p++)
            nb->pi[p] = (int32_t)i;
    nb->ncarry = 0;
    nb->npairs = np;
    nb->list_lo = p0;
    nb->list_hi = p1;
    /* one material: the force pass takes the pair coefficients as constants
     * (over the grains this process holds: its ghosts are its pairs' too) */
    long h0 = 0, h1 = sim->s.n;
    gr_domain_held(sim, &h0, &h1);
    nb->one_mat = h1 > h0 ? sim->s.mat[h0] : -1;
    for (long i = h0 + 1; i < h1 && nb->one_mat >= 0; i++)
        if (sim->s.mat[i] != nb->one_mat)
            nb->one_mat = -1;
    return GR_OK;
}

static GrStatus build_hits(GrSim *sim, GrError *err)
{
    GrNeigh *nb = &sim->nb;
    const GrStore *s = &sim->s;
    int nw = sim->scene.nwalls;
    nb->nhits = 0;
    for (int k = 0; k <= nb->nslab; k++)
        nb->slab_hit_start[k] = 0;
    if (nw == 0)
        return GR_OK;
    double margin = sim->skin;
    /* count per slab, then fill per slab: each slab's hits stay contiguous */
    long counts[GR_MAX_SLABS + 1] = {0};
    int nt = sim->threads;
    int ns = nb->nslab;
#pragma omp parallel for schedule(dynamic, 1) num_threads(nt) if (s->n > 8192)
    for (int k = 0; k < ns; k++) {
        long c = 0;
        for (long i = nb->slab_start[k]; i < nb->slab_start[k + 1]; i++)
            for (int w = 0; w < nw; w++)
                c += gr_wall_near(sim, w, &s->pos[i], margin);
        counts[k + 1] = c;
    }
    for (int k = 0; k < ns; k++)
        counts[k + 1] += counts[k];
    long total = counts[ns];
    if (!gr_grow_array((void **)&nb->hits, &nb->hits_cap, total, sizeof *nb->hits))
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate wall contacts");
#pragma omp parallel for schedule(dynamic, 1) num_threads(nt) if (s->n > 8192)
    for (int k = 0; k < ns; k++) {
        long c = counts[k];
        for (long i = nb->slab_start[k]; i < nb->slab_start[k + 1]; i++)
            for (int w = 0; w < nw; w++)
                if (gr_wall_near(sim, w, &s->pos[i], margin))
                    nb->hits[c++] = (GrWallHit){(int32_t)i, w, {0, 0, 0}, {0, 0, 0}};
    }
    for (int k = 0; k <= ns; k++)
        nb->slab_hit_start[k] = (int32_t)counts[k];
    nb->nhits = total;

    for (long k = 0; k < nb->nwcarry; k++) {
        const GrWallHit *h = &nb->wcarry[k];
        int32_t g = nb->inverse[h->grain];
        if (g < 0)
            continue;
        long lo = 0, hi = total;
        while (lo < hi) {
            long mid = lo + (hi - lo) / 2;
            const GrWallHit *m = &nb->hits[mid];
            if (m->grain < g || (m->grain == g && m->wall < h->wall))
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo < total && nb->hits[lo].grain == g && nb->hits[lo].wall == h->wall)
            memcpy(nb->hits[lo].xi, h->xi, sizeof h->xi);
    }
    return GR_OK;
}

/* Blocks of whole slabs, one per thread, of about equal work. A slab's cost
 * is estimated from its pairs (the contact test), its live pairs (contacts
 * carried into this list: the law, gather and scatter), its wall hits and its
 * grains (the second kick), weighted by their costs per item measured on the
 * silo bench (about 2.5, 11, 15 and 4 ns). The threads meet at the end of
 * the force pass and of the kicks, so with two threads the cut minimises the
 * larger share of the forces plus the larger share of the kicks; with more,
 * blocks of equal total cost. Steps run in sweeps (sweep.c) share the slabs
 * as they come and do not use the cut (but their buffers have room for any
 * slab: size_contact_buffers).
 *
 * Each share is divided by its thread's measured speed (update_speeds): on a
 * shared machine one core can run persistently slower than the other, and the
 * model's weights are only averages, so a cut by counts alone leaves one
 * thread waiting. The speeds move only who does the work, never a sum. */
static void update_speeds(GrNeigh *nb, int nt)
{
    const int measured = nb->nown == nt && nb->busy_steps > 0;
    double sp[GR_MAX_OWNERS], mean = 0.0;
    int nm = 0;
    for (int t = 0; t < nt && measured; t++) {
        double work = nb->block_cost[t] * (double)nb->busy_steps;
        sp[t] = nb->busy[t] > 0.0 && work > 0.0 ? work / nb->busy[t] : 0.0;
        mean += sp[t];
        nm += sp[t] > 0.0;
    }
    mean = nm > 0 ? mean / nm : 0.0; /* (of the threads measured) */
    for (int t = 0; t < nt; t++) {
        double old = nb->speed[t] > 0.0 ? nb->speed[t] : 1.0;
        double now = measured && mean > 0.0 && sp[t] > 0.0 ? sp[t] / mean : old;
        /* half the new measurement: a rebuild's few steps are noisy */
        double v = 0.5 * (old + now);
        nb->speed[t] = v < 0.25 ? 0.25 : (v > 4.0 ? 4.0 : v);
        nb->busy[t] = 0.0;
    }
    nb->busy_steps = 0;
}

static void assign_owners(GrSim *sim)
{
    GrNeigh *nb = &sim->nb;
    int ns = nb->nslab;
    int nt = sim->threads < ns ? sim->threads : ns;
    if (nt > GR_MAX_OWNERS)
        nt = GR_MAX_OWNERS;
    if (nt < 1)
        nt = 1;
    if (nt > 1)
        update_speeds(nb, nt);
    nb->nown = nt;
    nb->own[0] = 0;
    nb->own[nt] = ns;
    if (nt == 1)
        return;
    /* [k][0]: the kicks, [k][1]: the forces (the sweeps weigh their
     * threads' work by the same costs) */
    double(*cost)[2] = nb->slab_cost;
    for (int k = 0; k < ns; k++) {
        int32_t g0 = nb->slab_start[k], g1 = nb->slab_start[k + 1];
        long live = 0;
        if (nb->live)
            for (int32_t p = nb->start[g0]; p < nb->start[g1]; p++)
                live += nb->live[p];
        cost[k][0] = 1.5 * (double)(g1 - g0);
        cost[k][1] = (double)(nb->start[g1] - nb->start[g0]) + 4.5 * (double)live +
                     6.0 * (double)(nb->slab_hit_start[k + 1] - nb->slab_hit_start[k]);
    }
    if (nt == 2) {
        /* sums below and above each cut: forces, kicks */
        double tot[2] = {0, 0};
        for (int k = 0; k < ns; k++) {
            tot[0] += cost[k][1];
            tot[1] += cost[k][0];
        }
        const double s0 = nb->speed[0], s1 = nb->speed[1];
        double lo[2] = {0, 0}, best = INFINITY, best_lo = 0.0;
        int best_m = ns / 2;
        for (int m = 1; m < ns; m++) {
            lo[0] += cost[m - 1][1];
            lo[1] += cost[m - 1][0];
            double w =
                fmax(lo[0] / s0, (tot[0] - lo[0]) / s1) + fmax(lo[1] / s0, (tot[1] - lo[1]) / s1);
            if (w < best) {
                best = w;
                best_m = m;
                best_lo = lo[0] + lo[1];
            }
        }
        nb->own[1] = best_m;
        nb->block_cost[0] = best_lo;
        nb->block_cost[1] = tot[0] + tot[1] - best_lo;
        return;
    }
    double prefix[GR_MAX_SLABS + 2], total = 0.0;
    prefix[0] = 0.0;
    for (int k = 0; k < ns; k++) {
        total += cost[k][1] + cost[k][0];
        prefix[k + 1] = total;
    }
    double speed_sum = 0.0, speed_below = 0.0;
    for (int t = 0; t < nt; t++)
        speed_sum += nb->speed[t];
    int k = 0;
    for (int t = 1; t < nt; t++) {
        speed_below += nb->speed[t - 1];
        double target = total * speed_below / speed_sum;
        /* at least one slab per block, leaving one for each block after */
        int kmin = k + 1, kmax = ns - (nt - t);
        k = kmin;
        while (k < kmax && prefix[k] < target)
            k++;
        nb->own[t] = k;
    }
    for (int t = 0; t < nt; t++)
        nb->block_cost[t] = prefix[nb->own[t + 1]] - prefix[nb->own[t]];
}

/* Each thread's contact buffer holds the contacts of one slab at a time: room
 * for the pairs of its largest slab, a small fraction of the list that stays
 * in the core's cache. */
static GrStatus size_contact_buffers(GrSim *sim, GrError *err)
{
    GrNeigh *nb = &sim->nb;
    /* (a thread may take any slab, sweep.c: room for the largest) */
    for (int t = 0; t < nb->nown; t++) {
        long need = 1;
        for (int k = 0; k < nb->nslab; k++) {
            long np = nb->start[nb->slab_start[k + 1]] - nb->start[nb->slab_start[k]];
            need = np > need ? np : need;
        }
        if (!gr_grow_array((void **)&nb->cont[t], &nb->cont_cap[t], need, sizeof *nb->cont[t]))
            return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the contact buffers");
    }
    return GR_OK;
}

GrStatus gr_neigh_reserve_carries(GrSim *sim, long n, GrError *err)
{
    GrNeigh *nb = &sim->nb;
    long cap = n > 0 ? n : 1;
    if (nb->cap >= cap && nb->j)
        return GR_OK;
    if (grow_list(nb, cap, 1))
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate %ld contact histories", n);
    return GR_OK;
}

/* The first build has no histories' array to borrow its scratch from: give
 * it one just big enough for the sort's buffer and the scan's first guess.
 * The scratch then lives inside an array the list needs anyway, and the first
 * build's peak is no higher than any later build's. */
static GrStatus first_room(GrSim *sim, GrError *err)
{
    GrNeigh *nb = &sim->nb;
    long n = sim->s.n;
    if (!sim->rotation || nb->xi || n <= 0)
        return GR_OK;
    size_t sort = (size_t)n * sizeof(GrV4), scan = (size_t)(8 * n + 4096) * sizeof(int32_t);
    size_t bytes = sort > scan ? sort : scan;
    long cap = (long)(bytes / (3 * sizeof(double))) + 1;
    if (grow_list(nb, cap, 1))
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate %ld neighbour pairs", cap);
    return GR_OK;
}

/* Above this working set the force pass prefetches: measured on the bench's
 * machine, prefetching costs 2 to 4% up to 20,000 grains (about 5 MB, in
 * cache anyway) and gains 3% at 40,000 (11 MB), 10% at 80,000 and 7% at
 * 300,000 grains, one thread. */
#define GR_PREFETCH_BYTES (8u << 20)

/* The bytes the force pass streams through: the grains' records and the
 * contact histories. */
static size_t working_set_bytes(const GrSim *sim)
{
    size_t per_grain = (sim->rotation ? 5 : 3) * sizeof(GrV4);
    size_t hist = sim->rotation ? (size_t)sim->nb.cap * 3 * sizeof(double) : 0;
    return (size_t)sim->s.n * per_grain + hist;
}

GrStatus gr_neigh_rebuild(GrSim *sim, GrError *err)
{
    GrNeigh *nb = &sim->nb;
    /* on several ranks the grid, the order and the slabs come from every
     * rank's grains, and each rank lists its own slabs' pairs (migrate.c) */
    const int multi = gr_domain_multi(&sim->dom);
    GrStatus st = collect_carry(sim, err);
    if (st == GR_OK && !multi)
        st = first_room(sim, err);
    if (st != GR_OK)
        return st;
    long p0 = 0, p1 = 0;
    if (multi) {
        st = gr_domain_migrate(sim, err);
        if (st != GR_OK)
            return st;
        gr_domain_list_range(sim, &p0, &p1);
    } else {
        st = make_grid(sim, err);
        if (st == GR_OK)
            st = sort_grains(sim, err);
        if (st != GR_OK)
            return st;
        nb->nslab = gr_neigh_cut_slabs(sim->s.n, nb->dims[2], nb->cell_start,
                                       (long)nb->dims[0] * nb->dims[1], nb->slab_start, NULL);
        p1 = sim->s.n;
    }
    st = build_pairs(sim, p0, p1, err);
    if (st == GR_OK)
        st = build_hits(sim, err);
    if (st != GR_OK)
        return st;
    assign_owners(sim);
    nb->prefetch = working_set_bytes(sim) > GR_PREFETCH_BYTES;
    st = size_contact_buffers(sim, err);
    if (st != GR_OK)
        return st;
    free(nb->scratch);
    nb->scratch = NULL;
    nb->scratch_cap = 0;
    gr_piston_rebuilt(sim);
    sim->force_rebuild = 0;
    sim->last_d2 = 0.0; /* the reference positions are these */
    nb->rebuilds++;
    return GR_OK;
}
