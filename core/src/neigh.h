/* Room: the neighbour structure. Owns GrNeigh (the half list with its
 * contact histories, the cell grid, the slabs and their cut among threads,
 * the wall hits, the carried histories) and GrSlabStat, GrContactRef,
 * GrWallHit. Built and rebuilt only by neighbour.c; forces.c writes the
 * histories, live flags and hit forces in the force pass, sweep.c and
 * forces.c the measured balance (busy, speed), state.c the carries of a
 * restored state. */
#ifndef GRANARY_NEIGH_H
#define GRANARY_NEIGH_H

#include <stdint.h>

#include "store.h"
#include "team.h"

/* At most this many slabs (neighbour.c cuts them: up to 64, more in large
 * scenes, so that the few a multi-step sweep works on at once stay in cache). */
#define GR_MAX_SLABS 512

/* What one slab's force pass found: the largest overlap and its grain, the
 * contacts, the seconds in the wall contacts. One cache line per slab. */
typedef struct GrSlabStat {
    double max_overlap;
    long max_grain;
    long contacts;
    double wall_s;
    char pad[32];
} GrSlabStat;

/* A grain-grain pair found in contact by the force pass: grains i < j and the
 * pair's index p in the neighbour list (for its history). A thread lists the
 * contacts of one slab at a time in its own buffer (GrNeigh.cont), with room
 * for the slab's pairs: no locking, and a buffer that stays in cache. */
typedef struct GrContactRef {
    int32_t i, j, p;
} GrContactRef;

/* One grain near one wall. Sorted by grain index (then wall). */
typedef struct GrWallHit {
    int32_t grain;
    int32_t wall;
    double xi[3];
    double f[3]; /* force of the grain on the wall in the last pass */
} GrWallHit;

typedef struct GrNeigh {
    /* half list in CSR form: pairs (i, j > i) */
    int32_t *start; /* n + 1 */
    int32_t *j;
    double *xi;    /* 3 per pair */
    uint8_t *live; /* per pair: touched in the last force pass (its xi may be non-zero) */
    int32_t *pi;   /* i of each pair: the force pass walks the pairs flat */
    GrContactRef *cont[GR_MAX_OWNERS]; /* per thread: the contacts of the slab at hand */
    long cont_cap[GR_MAX_OWNERS];
    long npairs, cap;
    long start_cap;
    /* the grains whose pairs the list holds: [list_lo, list_hi) (the whole
     * store on one process; on several ranks a rank's ghost slab below and
     * its own slabs, domain.h) */
    long list_lo, list_hi;
    int one_mat; /* the material of every grain in the list, -1 mixed */
    /* cells */
    double cell; /* cell edge (m) */
    double lo[3];
    int dims[3];
    long ncells, cells_cap;
    int32_t *cell_start; /* ncells + 1 */
    /* slabs */
    int nslab;
    int32_t slab_start[GR_MAX_SLABS + 2];
    /* which thread does which slabs: thread t the contiguous block
     * own[t] .. own[t+1]-1, balanced by work at each rebuild. Only who does
     * the work depends on the thread count, never the order of any sum. */
    int nown; /* 0 until the first rebuild: use gr_owners */
    int32_t own[GR_MAX_OWNERS + 1];
    /* measured balance: each thread's busy seconds in the force pass and the
     * kicks since the last cut, against the modelled cost of its block, give
     * its speed relative to the others (cores of a shared machine differ), by
     * which the next cut is weighted */
    double busy[GR_MAX_OWNERS];
    double block_cost[GR_MAX_OWNERS]; /* modelled cost of each block per step */
    double speed[GR_MAX_OWNERS];      /* relative speeds, mean 1; 0 = not measured yet */
    long busy_steps;                  /* force passes since the last cut */
    /* modelled cost of each slab's kicks [0] and force operation [1] per
     * step: the threads take each other's slabs as they come (sweep.c), and
     * their speeds are measured against the work each did */
    double slab_cost[GR_MAX_SLABS][2];
    /* the force pass prefetches the next chunk's histories and force records
     * (set at each rebuild when the records and histories outgrow the cache) */
    int prefetch;
    /* wall contacts */
    GrWallHit *hits;
    long nhits, hits_cap;
    int32_t slab_hit_start[GR_MAX_SLABS + 2];
    /* carried histories */
    long ncarry; /* histories waiting for the next list, at the front of pi, j, xi */
    GrWallHit *wcarry;
    long nwcarry, wcarry_cap;
    /* scratch for sorting */
    int32_t *order;   /* new -> old */
    int32_t *inverse; /* old -> new, -1 gone */
    int32_t *cellof;
    void *scratch;
    long scratch_cap;
    long rebuilds;
    int restored; /* carries were set by gr_sim_restore: keep them */
} GrNeigh;

/* The cell holding position p (clamped to the grid), z-major. */
static inline long gr_cell_of(const GrNeigh *nb, const GrV4 *p)
{
    int ix = (int)((p->x - nb->lo[0]) / nb->cell);
    int iy = (int)((p->y - nb->lo[1]) / nb->cell);
    int iz = (int)((p->z - nb->lo[2]) / nb->cell);
    ix = ix < 0 ? 0 : (ix >= nb->dims[0] ? nb->dims[0] - 1 : ix);
    iy = iy < 0 ? 0 : (iy >= nb->dims[1] ? nb->dims[1] - 1 : iy);
    iz = iz < 0 ? 0 : (iz >= nb->dims[2] ? nb->dims[2] - 1 : iz);
    return ((long)iz * nb->dims[1] + iy) * nb->dims[0] + ix;
}

/* neighbour.c */
GrStatus gr_neigh_rebuild(GrSim *sim, GrError *err);
/* *p with room for need entries of size bytes (a quarter more than asked
 * when it grows, contents kept); 0 when the allocation failed. */
int gr_grow_array(void **p, long *cap, long need, size_t size);
/* The cell grid over the box [lo, hi] of live grains (coarser cells when
 * the box is huge). */
GrStatus gr_neigh_grid(GrSim *sim, const double lo[3], const double hi[3], long live, GrError *err);
/* The slab cut of n grains over layers cell layers (neighbour.c says how);
 * returns the slab count. */
int gr_neigh_cut_slabs(long n, int layers, const int32_t *at, long stride, int32_t *start,
                       int *layer);

/* Room for n carried histories before the first rebuild (a restored state). */
GrStatus gr_neigh_reserve_carries(GrSim *sim, long n, GrError *err);
void gr_neigh_free(GrNeigh *nb);

/* The threads sharing the force pass and the kicks: the blocks of GrNeigh.own
 * (1 before the first rebuild has cut them). */
static inline int gr_owners(const GrNeigh *nb)
{
    return nb->nown > 1 ? nb->nown : 1;
}

#endif
