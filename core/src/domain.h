/* The MPI domain decomposition (domain.c, migrate.c): ranks own contiguous
 * ranges of whole slabs along z. A rank holds its own slabs' grains and one
 * ghost slab on either side, in the store's global order (a grain's index is
 * the one it has on one process); the rest of its store is stale between
 * sync points (gr_domain_sync gathers every rank's grains into it).
 *
 * Why the bits do not depend on the rank count: the neighbour rebuild
 * (migrate.c) makes, from reductions over the ranks, the grid, the global
 * grain order, the slabs and each grain's index that one process would make;
 * each rank then builds the list of its ghost slab below and its own slabs,
 * the same pairs in the same order as one process's list there. A rank's
 * force pass runs its slabs and the slab below them (whose pairs reach its
 * grains), numbered with the global parity, so every grain's force is summed
 * in the serial order; the pairs of a ghost slab are computed by both ranks
 * on the same inputs (identical forces and histories, each keeping its own
 * grains' forces); the walls' forces and the stored energy are per-slab
 * partial sums added in slab order on any rank count. Without MPI (or on one
 * rank) all of this is a no-op. */
#ifndef GRANARY_DOMAIN_H
#define GRANARY_DOMAIN_H

#include <stddef.h>
#include <stdint.h>

#include "granary/sim.h"

typedef struct GrDomain {
    int nranks, rank; /* 1, 0 on one process */
    void *comm;       /* MPI_Comm *, the run's own duplicate (NULL on one process) */
    int valid;        /* cuts made since the state was last whole on every rank */
    int stale;        /* some rank changed its grains since the last sync */
    /* the global slabs of the last rebuild: their first grains */
    int gnslab;
    int32_t *gslab_start; /* gnslab + 1 */
    int *gslab_layer;     /* the cell layer each global slab starts at */
    int *owner;           /* per global slab */
    long gslab_cap;
    int *cut;    /* nranks + 1: rank r owns global slabs [cut[r], cut[r + 1]) */
    long g0, g1; /* the grains this rank integrates (the whole store on one process) */
    long h0, h1; /* the grains it holds: its ghost slab below, its own, its ghost slab above */
    long glist;  /* grains in the last rebuild's global order (the rest arrived since) */
    /* measured balance: this rank's busy seconds and modelled work since the
     * last cut, and every rank's relative speed */
    double busy, work, t_mark;
    long steps; /* force passes since the speeds were last measured */
    double *speed;
    double *slab_cost; /* per global slab, modelled cost of a step */
    /* scratch */
    int *counts, *displs;
    double *rec, *tmp;
    long rec_cap;
    /* the rebuild's (migrate.c): per cell layer the grains, modelled cost,
     * first grain and the ranks holding it; the grains, pair and wall
     * histories sent and received; the grains this rank sorts */
    long *layer_n;
    double *layer_cost;
    int32_t *layer_start;
    int *layer_qlo, *layer_qhi;
    long layer_cap;
    void *sbuf[3], *rbuf[3], *cand;
    long sbuf_cap[3], rbuf_cap[3], cand_cap;
    int32_t *cursor;
    long cursor_cap;
    long migrated;    /* grains received from other ranks at the last rebuild */
    double rebuild_s; /* seconds in the rebuilds' exchanges and sorts */
    /* the live histories of every rank's own slabs in the global order,
     * gathered on rank 0 at each sync (what a saved state holds) */
    struct GrHistRec *hist;
    long nhist_pairs, nhist_walls, hist_cap;
    int hist_valid;
    /* measurements: grains received as ghosts per step, bytes moved per step
     * by the ghost exchange, and rebuilds' cuts */
    long ghosts;
    double halo_bytes;
    /* their sums over the steps (for the means), and every rank's busy
     * seconds summed over the measured windows (update_speeds) */
    double ghosts_sum, halo_bytes_sum;
    long halo_steps;
    double *rank_busy;
    long cuts, syncs;
    double step_comm_s, sync_s, sync_bytes;
    long root_gathers; /* gathers onto rank 0 alone (snapshots) */
    double root_gather_s, root_gather_bytes;
} GrDomain;

static inline int gr_domain_multi(const GrDomain *d)
{
    return d->nranks > 1;
}

/* The run's communicator (GrRunOptions.comm) duplicated; one process
 * without one, or without MPI in the build (then a comm is an error). */
GrStatus gr_domain_init(GrDomain *d, const GrRunOptions *opt, GrError *err);
void gr_domain_free(GrDomain *d);
/* The whole state is the same on every rank (created, restored): the next
 * rebuild needs no gather. */
void gr_domain_reset(GrSim *sim);
/* Every rank's grains gathered into every rank's store when some rank
 * changed them since the last sync, and the live histories of every rank's
 * own slabs onto rank 0 (for a saved state). */
GrStatus gr_domain_sync(GrSim *sim, GrError *err);
/* The records a snapshot reads, of every rank's own grains, gathered onto
 * rank 0 only (what = GR_GATHER_* bits): rank 0's store is then whole for
 * those arrays until the next step; the others' is unchanged, and so is
 * whether the store counts as whole (the collectives' paths stay the same
 * on every rank). */
enum {
    GR_GATHER_POS = 1,
    GR_GATHER_VEL = 2,
    GR_GATHER_FRC = 4,
    GR_GATHER_OMG = 8,
    GR_GATHER_ID = 16
};
void gr_domain_gather_root(GrSim *sim, int what);
/* Whether this process computes what only rank 0 reports (1 on one
 * process). */
int gr_domain_is_root(const GrSim *sim);
/* The rebuild's part on several ranks (migrate.c), after the old list's live
 * histories were collected: the grid and the slabs over every rank's grains,
 * the ranks' cuts (from the modelled cost of the slabs and the ranks'
 * measured speeds), each grain with its pair and wall histories sent to the
 * ranks that hold it next, this rank's grains sorted into their global
 * places, the histories left as carries keyed by the old global order, and
 * this rank's local view of the slabs (its ghost slab, its own, the global
 * parity). */
GrStatus gr_domain_migrate(GrSim *sim, GrError *err);
/* domain.c for migrate.c: room for ns global slabs; the ranks' cuts from
 * the slabs' modelled costs and the measured speeds (rank 0's everywhere);
 * this rank's local slab list and grain ranges from the cuts. */
GrStatus gr_domain_reserve_slabs(GrDomain *d, int ns, GrError *err);
void gr_domain_cut_ranks(GrSim *sim);
void gr_domain_local_view(GrSim *sim);
/* The grains whose pairs this rank's list holds, and the grains it holds. */
void gr_domain_list_range(const GrSim *sim, long *p0, long *p1);
void gr_domain_held(const GrSim *sim, long *h0, long *h1);
/* Whether slab k of the local slab list is this rank's own (always on one
 * process). */
int gr_domain_own_slab(const GrSim *sim, int k);
/* The sum in global slab order of per-slab values (part[k] for the local
 * slab k; other ranks' own slabs gathered), the same on every rank. */
double gr_domain_sum_slabs(GrSim *sim, const double *part);
/* The first grain that arrived since the last rebuild (a fill batch's):
 * every rank holds those alike; the store's end before any rebuild. */
long gr_domain_arrivals(const GrSim *sim);
/* The grains in the scene and (in_silo, may be NULL) above the base,
 * counted over every rank's own grains (no sync needed). */
long gr_domain_count_grains(GrSim *sim, long *in_silo);
/* A live history of a saved state: a pair of grain ids, or a grain id and a
 * wall index. */
typedef struct GrHistRec {
    int64_t a, b;
    double xi[3];
} GrHistRec;
/* After the drift: the drift's findings combined over the ranks in rank
 * order (tot: this rank's in, every rank's out), and meanwhile the ghost
 * slabs' positions, velocities and spins from the ranks beside. */
struct GrDrift;
void gr_domain_drift(GrSim *sim, struct GrDrift *tot);
/* After a force pass on this rank's slabs: the findings of every slab and
 * the walls' forces, summed in global slab order (as gr_slab_stats_done and
 * gr_wall_forces_done do on one process). */
struct GrSlabStat;
void gr_domain_forces_done(GrSim *sim, const struct GrSlabStat *st);
/* Rank 0's value on every rank. */
int gr_domain_bcast_int(GrSim *sim, int v);
/* A status that is not OK on some rank, the same on every rank (the lowest
 * rank's error). */
GrStatus gr_domain_status(GrSim *sim, GrStatus st, GrError *err);
/* The observer the engine calls on every rank: obs's callbacks run on rank 0
 * only, their answers broadcast. */
typedef struct GrDomainObserver {
    GrObserver wrap;
    const GrObserver *obs;
    GrSim *sim;
} GrDomainObserver;
const GrObserver *gr_domain_observer(GrSim *sim, const GrObserver *obs, GrDomainObserver *w);
/* The walls' forces of the hits [h0, h1) (one slab's), in hit order. */
struct GrNeigh;
void gr_hits_force(const struct GrNeigh *nb, long h0, long h1, int nwalls, double (*out)[3]);

#endif
