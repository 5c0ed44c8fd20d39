/* The MPI domain decomposition: cuts, ghost exchange, reductions in slab
 * order, sync points and the rank-0 observer; the rebuild's migration is in
 * migrate.c (domain.h says why the bits do not depend on the rank count). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef GRANARY_HAVE_MPI
#include <mpi.h>
#endif

#include "sim_internal.h"

void gr_hits_force(const GrNeigh *nb, long h0, long h1, int nwalls, double (*out)[3])
{
    for (int w = 0; w < nwalls; w++)
        out[w][0] = out[w][1] = out[w][2] = 0.0;
    for (long h = h0; h < h1; h++) {
        const GrWallHit *hit = &nb->hits[h];
        out[hit->wall][0] += hit->f[0];
        out[hit->wall][1] += hit->f[1];
        out[hit->wall][2] += hit->f[2];
    }
}

long gr_domain_arrivals(const GrSim *sim)
{
    const GrDomain *d = &sim->dom;
    long a = 0;
    if (gr_domain_multi(d))
        a = d->valid ? d->glist : 0;
    else
        a = sim->nb.rebuilds > 0 ? sim->nb.list_hi : 0;
    return a < sim->s.n ? a : sim->s.n;
}

GrRanksInfo gr_sim_ranks(const GrSim *sim)
{
    const GrDomain *d = &sim->dom;
    const GrNeigh *nb = &sim->nb;
    GrRanksInfo r = {.ranks = d->nranks, .rank = d->rank, .slabs = nb->nslab, .slab1 = nb->nslab};
    if (!gr_domain_multi(d) || !d->valid)
        return r;
    r.slabs = d->gnslab;
    r.slab0 = d->cut[d->rank];
    r.slab1 = d->cut[d->rank + 1];
    r.ghosts = d->ghosts;
    r.cuts = d->cuts;
    r.exchange_bytes = d->halo_bytes;
    r.syncs = d->syncs;
    r.step_comm_s = d->step_comm_s;
    r.sync_s = d->sync_s;
    r.sync_bytes = d->sync_bytes;
    r.root_gathers = d->root_gathers;
    r.root_gather_s = d->root_gather_s;
    r.root_gather_bytes = d->root_gather_bytes;
    r.held = d->h1 - d->h0;
    r.grains = d->glist;
    r.migrated = d->migrated;
    r.rebuild_s = d->rebuild_s;
    if (d->halo_steps > 0) {
        r.mean_ghosts = d->ghosts_sum / (double)d->halo_steps;
        r.mean_exchange_bytes = d->halo_bytes_sum / (double)d->halo_steps;
    }
    r.busy_min_s = INFINITY;
    for (int q = 0; d->rank_busy && q < d->nranks; q++) {
        r.busy_max_s = d->rank_busy[q] > r.busy_max_s ? d->rank_busy[q] : r.busy_max_s;
        r.busy_min_s = d->rank_busy[q] < r.busy_min_s ? d->rank_busy[q] : r.busy_min_s;
    }
    if (!isfinite(r.busy_min_s))
        r.busy_min_s = 0.0;
    const long per_layer = (long)nb->dims[0] * nb->dims[1];
    for (int q = 1; q < d->nranks && q <= 63; q++) {
        /* the cell layer whose first grain starts rank q's first slab */
        int32_t g = d->gslab_start[d->cut[q]];
        double z = NAN;
        int found = 0;
        for (int L = 0; L <= nb->dims[2] && !found; L++) {
            int32_t at = nb->cell_start[(long)L * per_layer];
            if (at == g && (L == nb->dims[2] || nb->cell_start[(long)(L + 1) * per_layer] > g)) {
                z = nb->lo[2] + (double)L * nb->cell;
                found = 1;
            }
        }
        r.face_z[q - 1] = z;
    }
    return r;
}

#ifndef GRANARY_HAVE_MPI

GrStatus gr_domain_init(GrDomain *d, const GrRunOptions *opt, GrError *err)
{
    memset(d, 0, sizeof *d);
    d->nranks = 1;
    d->g1 = -1;
    if (opt && opt->comm)
        return gr_error_set(err, GR_ERR_INVALID, NULL,
                            "a communicator was given but this build has no MPI "
                            "(configure with -DGRANARY_MPI=ON)");
    return GR_OK;
}

void gr_domain_free(GrDomain *d)
{
    memset(d, 0, sizeof *d);
}

void gr_domain_reset(GrSim *sim)
{
    (void)sim;
}

GrStatus gr_domain_sync(GrSim *sim, GrError *err)
{
    (void)sim;
    (void)err;
    return GR_OK;
}

GrStatus gr_domain_migrate(GrSim *sim, GrError *err)
{
    (void)sim;
    return gr_error_set(err, GR_ERR_INVALID, NULL, "this build has no MPI");
}

void gr_domain_gather_root(GrSim *sim, int what)
{
    (void)sim;
    (void)what;
}

int gr_domain_is_root(const GrSim *sim)
{
    (void)sim;
    return 1;
}

void gr_domain_list_range(const GrSim *sim, long *p0, long *p1)
{
    *p0 = 0;
    *p1 = sim->s.n;
}

void gr_domain_held(const GrSim *sim, long *h0, long *h1)
{
    *h0 = 0;
    *h1 = sim->s.n;
}

int gr_domain_own_slab(const GrSim *sim, int k)
{
    (void)sim;
    (void)k;
    return 1;
}

double gr_domain_sum_slabs(GrSim *sim, const double *part)
{
    double u = 0.0;
    for (int k = 0; k < sim->nb.nslab; k++)
        u += part[k];
    return u;
}

long gr_domain_count_grains(GrSim *sim, long *in_silo)
{
    return gr_count_grains(sim, in_silo);
}

void gr_domain_drift(GrSim *sim, GrDrift *tot)
{
    (void)sim;
    (void)tot;
}

void gr_domain_forces_done(GrSim *sim, const GrSlabStat *st)
{
    (void)sim;
    (void)st;
}

int gr_domain_bcast_int(GrSim *sim, int v)
{
    (void)sim;
    return v;
}

GrStatus gr_domain_status(GrSim *sim, GrStatus st, GrError *err)
{
    (void)sim;
    (void)err;
    return st;
}

const GrObserver *gr_domain_observer(GrSim *sim, const GrObserver *obs, GrDomainObserver *w)
{
    (void)sim;
    (void)w;
    return obs;
}

#else

static MPI_Comm comm_of(const GrDomain *d)
{
    return *(MPI_Comm *)d->comm;
}

GrStatus gr_domain_init(GrDomain *d, const GrRunOptions *opt, GrError *err)
{
    memset(d, 0, sizeof *d);
    d->nranks = 1;
    d->g1 = -1;
    if (!opt || !opt->comm)
        return GR_OK;
    int inited = 0;
    MPI_Initialized(&inited);
    if (!inited)
        return gr_error_set(err, GR_ERR_INVALID, NULL,
                            "a communicator was given but MPI is not initialised");
    MPI_Comm *c = malloc(sizeof *c);
    if (!c)
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the communicator");
    MPI_Comm_dup(*(const MPI_Comm *)opt->comm, c);
    d->comm = c;
    MPI_Comm_size(*c, &d->nranks);
    MPI_Comm_rank(*c, &d->rank);
    d->cut = calloc((size_t)d->nranks + 1, sizeof *d->cut);
    d->speed = malloc((size_t)d->nranks * sizeof *d->speed);
    d->counts = malloc((size_t)d->nranks * sizeof *d->counts);
    d->displs = malloc((size_t)d->nranks * sizeof *d->displs);
    d->tmp = malloc((size_t)d->nranks * 5 * sizeof *d->tmp);
    d->rank_busy = calloc((size_t)d->nranks, sizeof *d->rank_busy);
    if (!d->cut || !d->speed || !d->counts || !d->displs || !d->tmp || !d->rank_busy) {
        gr_domain_free(d);
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the domain's tables");
    }
    for (int r = 0; r < d->nranks; r++)
        d->speed[r] = 1.0;
    return GR_OK;
}

void gr_domain_free(GrDomain *d)
{
    if (d->comm) {
        MPI_Comm_free((MPI_Comm *)d->comm);
        free(d->comm);
    }
    free(d->gslab_start);
    free(d->gslab_layer);
    free(d->owner);
    free(d->layer_n);
    free(d->layer_cost);
    free(d->layer_start);
    free(d->layer_qlo);
    free(d->layer_qhi);
    for (int k = 0; k < 3; k++) {
        free(d->sbuf[k]);
        free(d->rbuf[k]);
    }
    free(d->cand);
    free(d->cursor);
    free(d->hist);
    free(d->rank_busy);
    free(d->slab_cost);
    free(d->cut);
    free(d->speed);
    free(d->counts);
    free(d->displs);
    free(d->rec);
    free(d->tmp);
    memset(d, 0, sizeof *d);
    d->nranks = 1;
}

void gr_domain_reset(GrSim *sim)
{
    sim->dom.valid = 0;
    sim->dom.stale = 0;
}

/* counts and displacements (bytes) of each rank's own grains in an array of
 * unit bytes per grain */
static void shares(GrDomain *d, size_t unit)
{
    const int32_t *at = d->gslab_start;
    for (int r = 0; r < d->nranks; r++) {
        d->counts[r] = (int)((size_t)(at[d->cut[r + 1]] - at[d->cut[r]]) * unit);
        d->displs[r] = (int)((size_t)at[d->cut[r]] * unit);
    }
}

static void gather(GrDomain *d, void *base)
{
    for (int r = 0; r < d->nranks; r++)
        d->sync_bytes += r == d->rank ? 0.0 : (double)d->counts[r];
    MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, base, d->counts, d->displs, MPI_BYTE,
                   comm_of(d));
}

/* The local slab list's offset: local slab l is global slab off + l. */
static int local_offset(const GrDomain *d)
{
    const int a = d->cut[d->rank], b = d->cut[d->rank + 1];
    return a == b ? 0 : ((a > 0 ? a - 1 : 0) & ~1);
}

/* This rank's own slabs' live histories, in list order (pairs, then wall
 * hits), into out (room for all); returns how many of each. */
static void own_histories(const GrSim *sim, GrHistRec *out, long *np, long *nw)
{
    const GrDomain *d = &sim->dom;
    const GrNeigh *nb = &sim->nb;
    const GrStore *s = &sim->s;
    long c = 0;
    if (sim->rotation && nb->xi && nb->npairs > 0)
        for (long i = d->g0; i < d->g1; i++)
            for (int32_t k = nb->start[i]; k < nb->start[i + 1]; k++) {
                const double *x = &nb->xi[3 * k];
                if (x[0] == 0 && x[1] == 0 && x[2] == 0)
                    continue;
                out[c] = (GrHistRec){s->id[i], s->id[nb->j[k]], {x[0], x[1], x[2]}};
                c++;
            }
    *np = c;
    const int a = d->cut[d->rank], b = d->cut[d->rank + 1], off = local_offset(d);
    long h0 = a == b ? 0 : nb->slab_hit_start[a - off],
         h1 = a == b ? 0 : nb->slab_hit_start[b - off];
    for (long h = h0; h < h1; h++) {
        const GrWallHit *w = &nb->hits[h];
        if (w->xi[0] == 0 && w->xi[1] == 0 && w->xi[2] == 0)
            continue;
        out[c++] = (GrHistRec){s->id[w->grain], w->wall, {w->xi[0], w->xi[1], w->xi[2]}};
    }
    *nw = c - *np;
}

/* Every rank's own live histories onto rank 0, in rank order: the order of
 * one process's list (pairs by first grain, wall hits by grain). */
static GrStatus gather_histories(GrSim *sim, GrError *err)
{
    GrDomain *d = &sim->dom;
    const GrNeigh *nb = &sim->nb;
    long room = (sim->rotation ? nb->npairs : 0) + nb->nhits + 1;
    GrHistRec *mine = malloc((size_t)room * sizeof *mine);
    if (!mine)
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the histories' gather");
    long np, nw;
    own_histories(sim, mine, &np, &nw);
    long cnt[2] = {np, nw};
    long *all = d->rank == 0 ? malloc((size_t)d->nranks * 2 * sizeof *all) : NULL;
    MPI_Gather(cnt, 2, MPI_LONG, all, 2, MPI_LONG, 0, comm_of(d));
    MPI_Datatype rec;
    MPI_Type_contiguous((int)sizeof(GrHistRec), MPI_BYTE, &rec);
    MPI_Type_commit(&rec);
    int ok = 1;
    if (d->rank == 0) {
        long tp = 0, tw = 0;
        for (int r = 0; r < d->nranks; r++) {
            tp += all[2 * r];
            tw += all[2 * r + 1];
        }
        if (tp + tw + 1 > d->hist_cap) {
            GrHistRec *h = realloc(d->hist, (size_t)(tp + tw + 1) * sizeof *h);
            ok = h != NULL;
            if (h) {
                d->hist = h;
                d->hist_cap = tp + tw + 1;
            }
        }
        /* pairs of every rank first, then the wall hits: two gathers */
        for (int part = 0; part < 2; part++) {
            long at = part ? tp : 0;
            for (int r = 0; r < d->nranks; r++) {
                d->counts[r] = ok ? (int)all[2 * r + part] : 0;
                d->displs[r] = (int)at;
                at += ok ? all[2 * r + part] : 0;
            }
            MPI_Gatherv(part ? mine + np : mine, part ? (int)nw : (int)np, rec, d->hist, d->counts,
                        d->displs, rec, 0, comm_of(d));
        }
        d->nhist_pairs = tp;
        d->nhist_walls = tw;
    } else {
        MPI_Gatherv(mine, (int)np, rec, NULL, NULL, NULL, rec, 0, comm_of(d));
        MPI_Gatherv(mine + np, (int)nw, rec, NULL, NULL, NULL, rec, 0, comm_of(d));
    }
    MPI_Type_free(&rec);
    free(all);
    free(mine);
    d->hist_valid = d->rank == 0 && ok;
    if (!ok)
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the gathered histories");
    return GR_OK;
}

/* One array's own ranges onto rank 0. */
static void gather_root(GrDomain *d, void *base, size_t unit)
{
    shares(d, unit);
    for (int r = 1; r < d->nranks; r++)
        d->root_gather_bytes += d->rank == 0 ? (double)d->counts[r] : 0.0;
    if (d->rank == 0)
        MPI_Gatherv(MPI_IN_PLACE, 0, MPI_BYTE, base, d->counts, d->displs, MPI_BYTE, 0, comm_of(d));
    else
        MPI_Gatherv((char *)base + d->displs[d->rank], d->counts[d->rank], MPI_BYTE, NULL, NULL,
                    NULL, MPI_BYTE, 0, comm_of(d));
}

void gr_domain_gather_root(GrSim *sim, int what)
{
    GrDomain *d = &sim->dom;
    if (!gr_domain_multi(d) || !d->valid || !d->stale)
        return;
    GrStore *s = &sim->s;
    const double t0 = gr_wall_seconds();
    if (what & GR_GATHER_POS)
        gather_root(d, s->pos, sizeof(GrV4));
    if (what & GR_GATHER_VEL)
        gather_root(d, s->vel, sizeof(GrV4));
    if (what & GR_GATHER_FRC)
        gather_root(d, s->frc, sizeof(GrV4));
    if ((what & GR_GATHER_OMG) && s->omg)
        gather_root(d, s->omg, sizeof(GrV4));
    if (what & GR_GATHER_ID)
        gather_root(d, s->id, sizeof *s->id);
    d->root_gathers++;
    d->root_gather_s += gr_wall_seconds() - t0;
}

int gr_domain_is_root(const GrSim *sim)
{
    return sim->dom.rank == 0;
}

GrStatus gr_domain_sync(GrSim *sim, GrError *err)
{
    GrDomain *d = &sim->dom;
    if (!gr_domain_multi(d) || !d->valid || !d->stale)
        return GR_OK;
    GrStore *s = &sim->s;
    const double t0 = gr_wall_seconds();
    shares(d, sizeof(GrV4));
    gather(d, s->pos);
    gather(d, s->vel);
    gather(d, s->frc);
    if (s->omg) {
        gather(d, s->omg);
        gather(d, s->trq);
    }
    /* the ids and materials: a rebuild moved grains between ranks */
    shares(d, sizeof *s->id);
    gather(d, s->id);
    shares(d, sizeof *s->mat);
    gather(d, s->mat);
    GrStatus st = gather_histories(sim, err);
    d->stale = 0;
    d->syncs++;
    d->sync_s += gr_wall_seconds() - t0;
    return st;
}

/* The ranks' speeds from their busy seconds against their modelled work
 * since the last cut (every rank gets the same numbers: the cuts are the
 * same everywhere), half the new measurement, as fix balance shift damps;
 * over at least MEASURE_STEPS steps (the same count on every rank), fewer
 * say little: the cut stays where the last measurement put it. The speeds
 * stay within a factor 2 of the mean: a rank left with little work measures
 * mostly its fixed costs per step (the team's start, the exchange's setup),
 * which would make it look slower still and take more work from it. */
#define MEASURE_STEPS 50
static void update_speeds(GrDomain *d)
{
    if (d->steps < MEASURE_STEPS)
        return;
    double mine[2] = {d->busy, d->work};
    double *all = d->tmp;
    MPI_Allgather(mine, 2, MPI_DOUBLE, all, 2, MPI_DOUBLE, comm_of(d));
    double sp_mean = 0.0;
    int measured = 1;
    for (int r = 0; r < d->nranks; r++)
        measured &= all[2 * r] > 0.0 && all[2 * r + 1] > 0.0;
    if (!measured)
        return;
    for (int r = 0; r < d->nranks; r++)
        d->rank_busy[r] += all[2 * r];
    for (int r = 0; r < d->nranks; r++)
        sp_mean += all[2 * r + 1] / all[2 * r] / d->nranks;
    for (int r = 0; r < d->nranks; r++) {
        double now = all[2 * r + 1] / all[2 * r] / sp_mean;
        double v = 0.5 * (d->speed[r] + now);
        d->speed[r] = v < 0.5 ? 0.5 : (v > 2.0 ? 2.0 : v);
    }
    d->busy = 0.0;
    d->work = 0.0;
    d->steps = 0;
}

static int grow_rec(GrDomain *d, long need)
{
    if (need <= d->rec_cap)
        return 1;
    double *q = realloc(d->rec, (size_t)need * sizeof *q);
    if (!q)
        return 0;
    d->rec = q;
    d->rec_cap = need;
    return 1;
}

GrStatus gr_domain_reserve_slabs(GrDomain *d, int ns, GrError *err)
{
    if (d->gslab_cap >= ns + 2)
        return GR_OK;
    long cap = ns + 2;
    int32_t *a = realloc(d->gslab_start, (size_t)cap * sizeof *a);
    if (a)
        d->gslab_start = a;
    int *l = realloc(d->gslab_layer, (size_t)cap * sizeof *l);
    if (l)
        d->gslab_layer = l;
    int *o = realloc(d->owner, (size_t)cap * sizeof *o);
    if (o)
        d->owner = o;
    double *c = realloc(d->slab_cost, (size_t)cap * sizeof *c);
    if (c)
        d->slab_cost = c;
    if (!a || !l || !o || !c)
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the domain's slabs");
    d->gslab_cap = cap;
    long recn = cap * (3 + 3 * GR_MAX_WALLS);
    if (!grow_rec(d, recn))
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the domain's records");
    return GR_OK;
}

void gr_domain_cut_ranks(GrSim *sim)
{
    GrDomain *d = &sim->dom;
    const int ns = d->gnslab, P = d->nranks;
    /* equal modelled cost over the ranks' measured speeds */
    update_speeds(d);
    double total = 0.0, ssum = 0.0, below = 0.0, acc = 0.0;
    for (int k = 0; k < ns; k++)
        total += d->slab_cost[k];
    for (int r = 0; r < P; r++)
        ssum += d->speed[r];
    d->cut[0] = 0;
    d->cut[P] = ns;
    int k = 0;
    for (int r = 1; r < P; r++) {
        if (ns < P) {
            d->cut[r] = r < ns ? r : ns;
            continue;
        }
        below += d->speed[r - 1];
        double target = total * below / ssum;
        int kmin = d->cut[r - 1] + 1, kmax = ns - (P - r);
        while (k < kmin)
            acc += d->slab_cost[k++];
        while (k < kmax && acc + 0.5 * d->slab_cost[k] < target)
            acc += d->slab_cost[k++];
        d->cut[r] = k;
    }
    /* rank 0's cut everywhere (the costs are reduced sums: never trust
     * their last bit to agree) */
    MPI_Bcast(d->cut, P + 1, MPI_INT, 0, comm_of(d));
    for (int r = 0; r < P; r++)
        for (int q = d->cut[r]; q < d->cut[r + 1]; q++)
            d->owner[q] = r;
    d->cuts++;
}

void gr_domain_local_view(GrSim *sim)
{
    GrDomain *d = &sim->dom;
    GrNeigh *nb = &sim->nb;
    /* [the slab below] [its own], numbered with the global parity (an empty
     * slab first when the slab below is odd) */
    const int a = d->cut[d->rank], b = d->cut[d->rank + 1];
    d->g0 = d->gslab_start[a];
    d->g1 = d->gslab_start[b];
    if (a == b) {
        nb->nslab = 1;
        nb->slab_start[0] = nb->slab_start[1] = (int32_t)d->g0;
        d->h0 = d->h1 = d->g0;
    } else {
        const int glo = a > 0 ? a - 1 : 0, off = glo & ~1;
        nb->nslab = b - off;
        for (int l = 0; l <= nb->nslab; l++) {
            int g = off + l < glo ? glo : off + l;
            nb->slab_start[l] = d->gslab_start[g];
        }
        d->h0 = d->gslab_start[glo];
        d->h1 = d->gslab_start[b < d->gnslab ? b + 1 : b];
    }
    d->glist = d->gslab_start[d->gnslab];
    d->valid = 1;
    d->stale = 1; /* the store outside the held grains is the old one */
    d->t_mark = gr_wall_seconds();
}

void gr_domain_list_range(const GrSim *sim, long *p0, long *p1)
{
    const GrDomain *d = &sim->dom;
    *p0 = d->h0;
    *p1 = d->g1 > d->h0 ? d->g1 : d->h0;
}

void gr_domain_held(const GrSim *sim, long *h0, long *h1)
{
    *h0 = sim->dom.h0;
    *h1 = sim->dom.h1;
}

int gr_domain_own_slab(const GrSim *sim, int k)
{
    const GrDomain *d = &sim->dom;
    if (!gr_domain_multi(d))
        return 1;
    const int g = local_offset(d) + k;
    return d->cut[d->rank] < d->cut[d->rank + 1] && g >= d->cut[d->rank] && g < d->cut[d->rank + 1];
}

double gr_domain_sum_slabs(GrSim *sim, const double *part)
{
    GrDomain *d = &sim->dom;
    if (!gr_domain_multi(d) || !d->valid) {
        double u = 0.0;
        for (int k = 0; k < sim->nb.nslab; k++)
            u += part[k];
        return u;
    }
    const int a = d->cut[d->rank], b = d->cut[d->rank + 1], off = local_offset(d);
    for (int k = a; k < b; k++)
        d->rec[k] = part[k - off];
    for (int q = 0; q < d->nranks; q++) {
        d->counts[q] = d->cut[q + 1] - d->cut[q];
        d->displs[q] = d->cut[q];
    }
    MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, d->rec, d->counts, d->displs, MPI_DOUBLE,
                   comm_of(d));
    double u = 0.0;
    for (int k = 0; k < d->gnslab; k++)
        u += d->rec[k];
    return u;
}

long gr_domain_count_grains(GrSim *sim, long *in_silo)
{
    GrDomain *d = &sim->dom;
    if (!gr_domain_multi(d) || !d->valid || !d->stale)
        return gr_count_grains(sim, in_silo);
    long c[2] = {0, 0};
    gr_count_range(sim, d->g0, d->g1, c);
    /* the grains that arrived since the rebuild: every rank has them */
    if (d->rank == 0)
        gr_count_range(sim, d->glist, sim->s.n, c);
    MPI_Allreduce(MPI_IN_PLACE, c, 2, MPI_LONG, MPI_SUM, comm_of(d));
    if (in_silo)
        *in_silo = c[1];
    return c[0];
}

/* The step's modelled work of this rank, for its speed. */
static double my_cost(const GrDomain *d)
{
    double c = 0.0;
    for (int q = d->cut[d->rank]; q < d->cut[d->rank + 1]; q++)
        c += d->slab_cost[q];
    return c;
}

/* The ghost exchange's receives and sends posted into req (up to 12). */
static int post_halo(GrSim *sim, MPI_Request *req)
{
    GrDomain *d = &sim->dom;
    const int a = d->cut[d->rank], b = d->cut[d->rank + 1];
    d->ghosts = 0;
    d->halo_bytes = 0.0;
    if (!d->valid || a == b)
        return 0;
    GrStore *s = &sim->s;
    const int32_t *G = d->gslab_start;
    GrV4 *arr[3] = {s->pos, s->vel, s->omg};
    const int narr = s->omg ? 3 : 2;
    const int unit = (int)sizeof(GrV4);
    int nreq = 0;
    MPI_Comm c = comm_of(d);
    if (a > 0) { /* below: its top slab a - 1 in, my bottom slab a out */
        int q = d->owner[a - 1];
        for (int k = 0; k < narr; k++) {
            MPI_Irecv(arr[k] + G[a - 1], (G[a] - G[a - 1]) * unit, MPI_BYTE, q, 100 + k, c,
                      &req[nreq++]);
            MPI_Isend(arr[k] + G[a], (G[a + 1] - G[a]) * unit, MPI_BYTE, q, 200 + k, c,
                      &req[nreq++]);
        }
        d->ghosts += G[a] - G[a - 1];
        d->halo_bytes += (double)narr * unit * (double)(G[a + 1] - G[a - 1]);
    }
    if (b < d->gnslab) { /* above: its bottom slab b in, my top slab b - 1 out */
        int q = d->owner[b];
        for (int k = 0; k < narr; k++) {
            MPI_Irecv(arr[k] + G[b], (G[b + 1] - G[b]) * unit, MPI_BYTE, q, 200 + k, c,
                      &req[nreq++]);
            MPI_Isend(arr[k] + G[b - 1], (G[b] - G[b - 1]) * unit, MPI_BYTE, q, 100 + k, c,
                      &req[nreq++]);
        }
        d->ghosts += G[b + 1] - G[b];
        d->halo_bytes += (double)narr * unit * (double)(G[b + 1] - G[b - 1]);
    }
    d->ghosts_sum += (double)d->ghosts;
    d->halo_bytes_sum += d->halo_bytes;
    d->halo_steps++;
    return nreq;
}

/* The drift's findings gathered while the ghosts travel: one wait per step
 * for both. */
void gr_domain_drift(GrSim *sim, GrDrift *tot)
{
    GrDomain *d = &sim->dom;
    if (!gr_domain_multi(d))
        return;
    double mine[5] = {tot->dmax, tot->vmax, (double)tot->exits, (double)tot->esc, (double)tot->bad};
    double *all = d->tmp;
    MPI_Request req[13];
    MPI_Iallgather(mine, 5, MPI_DOUBLE, all, 5, MPI_DOUBLE, comm_of(d), &req[0]);
    const double t0 = gr_wall_seconds();
    int nreq = 1 + post_halo(sim, req + 1);
    MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE);
    d->step_comm_s += gr_wall_seconds() - t0;
    GrDrift a = {0};
    for (int r = 0; r < d->nranks; r++) {
        const double *m = &all[5 * r];
        a.dmax = m[0] > a.dmax ? m[0] : a.dmax;
        a.vmax = m[1] > a.vmax ? m[1] : a.vmax;
        a.exits += (long)m[2];
        a.esc = (long)m[3] > a.esc ? (long)m[3] : a.esc;
        a.bad |= m[4] != 0.0;
    }
    *tot = a;
    d->stale = 1;
    d->t_mark = gr_wall_seconds();
}

void gr_domain_forces_done(GrSim *sim, const GrSlabStat *st)
{
    GrDomain *d = &sim->dom;
    GrNeigh *nb = &sim->nb;
    const int nw = sim->scene.nwalls;
    const int R = 3 + 3 * nw;
    const int a = d->cut[d->rank], b = d->cut[d->rank + 1];
    const int off = local_offset(d);
    d->busy += gr_wall_seconds() - d->t_mark;
    d->work += my_cost(d);
    d->steps++;
    for (int l = 0; l < nb->nslab; l++)
        sim->pipe_s[GR_PIPE_WALLS] += st[l].wall_s;
    for (int k = a; k < b; k++) {
        double *r = &d->rec[(long)k * R];
        const GrSlabStat *x = &st[k - off];
        r[0] = x->max_overlap;
        r[1] = (double)x->max_grain;
        r[2] = (double)x->contacts;
        gr_hits_force(nb, nb->slab_hit_start[k - off], nb->slab_hit_start[k - off + 1], nw,
                      (double(*)[3])(r + 3));
    }
    for (int q = 0; q < d->nranks; q++) {
        d->counts[q] = (d->cut[q + 1] - d->cut[q]) * R;
        d->displs[q] = d->cut[q] * R;
    }
    const double t0 = gr_wall_seconds();
    MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, d->rec, d->counts, d->displs, MPI_DOUBLE,
                   comm_of(d));
    d->step_comm_s += gr_wall_seconds() - t0;
    double maxov = 0.0;
    long maxg = -1, ncont = 0;
    memset(sim->wall_force, 0, sizeof sim->wall_force);
    for (int k = 0; k < d->gnslab; k++) {
        const double *r = &d->rec[(long)k * R];
        if (r[0] > maxov) {
            maxov = r[0];
            maxg = (long)r[1];
        }
        ncont += (long)r[2];
        for (int w = 0; w < nw; w++) {
            sim->wall_force[w][0] += r[3 + 3 * w];
            sim->wall_force[w][1] += r[4 + 3 * w];
            sim->wall_force[w][2] += r[5 + 3 * w];
        }
    }
    sim->max_overlap = maxov;
    sim->max_overlap_grain = maxg;
    sim->contacts = ncont;
    gr_piston_take_wall_force(sim);
    d->stale = 1;
}

int gr_domain_bcast_int(GrSim *sim, int v)
{
    if (!gr_domain_multi(&sim->dom))
        return v;
    MPI_Bcast(&v, 1, MPI_INT, 0, comm_of(&sim->dom));
    return v;
}

GrStatus gr_domain_status(GrSim *sim, GrStatus st, GrError *err)
{
    GrDomain *d = &sim->dom;
    if (!gr_domain_multi(d))
        return st;
    int mine = st != GR_OK ? d->rank : d->nranks, first;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_of(d));
    if (first == d->nranks)
        return GR_OK;
    GrError e = {0};
    if (d->rank == first && err)
        e = *err;
    MPI_Bcast(&e, sizeof e, MPI_BYTE, first, comm_of(d));
    if (err)
        *err = e;
    return e.code != GR_OK ? e.code : GR_ERR_INTERRUPTED;
}

/* rank 0's answer and error on every rank */
static int relay(GrDomainObserver *o, int rc, GrError *err)
{
    struct {
        int rc;
        GrError e;
    } m;
    memset(&m, 0, sizeof m);
    if (o->sim->dom.rank == 0) {
        m.rc = rc;
        if (err)
            m.e = *err;
    }
    MPI_Bcast(&m, sizeof m, MPI_BYTE, 0, comm_of(&o->sim->dom));
    if (err)
        *err = m.e;
    return m.rc;
}

#define RELAY(name, type)                                                                          \
    static int relay_##name(void *user, type arg, GrError *err)                                    \
    {                                                                                              \
        GrDomainObserver *o = user;                                                                \
        int rc = o->sim->dom.rank == 0 ? o->obs->name(o->obs->user, arg, err) : 0;                 \
        return relay(o, rc, err);                                                                  \
    }
RELAY(on_event, const GrStageEvent *)
RELAY(on_series, const GrSeriesRecord *)
RELAY(on_field, const GrFieldSnapshot *)
RELAY(on_particles, const GrParticleSnapshot *)
RELAY(on_progress, const GrProgress *)
RELAY(on_sync, GrSim *)

const GrObserver *gr_domain_observer(GrSim *sim, const GrObserver *obs, GrDomainObserver *w)
{
    if (!obs || !gr_domain_multi(&sim->dom))
        return obs;
    w->obs = obs;
    w->sim = sim;
    w->wrap = (GrObserver){
        w, obs->on_event ? relay_on_event : NULL, obs->on_series ? relay_on_series : NULL,
        obs->on_field ? relay_on_field : NULL, obs->on_particles ? relay_on_particles : NULL,
        obs->on_progress ? relay_on_progress : NULL, obs->on_sync ? relay_on_sync : NULL,
        obs->progress_interval_s,
        /* a signal reaches the ranks at different steps: rank 0's
         * progress callback stops them all at the same one */
        NULL};
    return &w->wrap;
}

#endif
