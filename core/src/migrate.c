/* The neighbour rebuild's part on several ranks: grains owned by ranks.
 *
 * Each rank holds its own slabs' grains and a ghost slab on either side, at
 * their indices in the global order (domain.h). A rebuild makes, from
 * reductions over the ranks, what one process would make from the whole
 * store: the grid from the grains' bounds, each cell layer's grain count and
 * so the first global index of every layer, the slabs (the serial rule on
 * those counts, gr_neigh_cut_slabs), and the ranks' new cuts. Each rank then
 * sends every grain it owns to the ranks that hold its new cell layer (its
 * new owner and the ranks whose ghost slab it falls in), with the live
 * histories of the pairs it computed for it and its wall histories. A rank
 * sorts what it received by cell, stably in the old global order (the
 * senders' ranges follow each other in that order, and a grain's key is its
 * old global index), which is the serial sort restricted to its layers: each
 * grain lands at the index one process gives it. The histories arrive keyed
 * by the old global order, a key every rank reads the same way, and become
 * the new list's carries (neighbour.c places them). Grains that arrived
 * since the last rebuild (a fill batch) are on every rank: each keeps those
 * in its layers. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#ifdef GRANARY_HAVE_MPI
#include <mpi.h>
#endif

#include "sim_internal.h"

#ifdef GRANARY_HAVE_MPI

/* One grain on its way: its key (old global index), its records and cell. */
typedef struct GrMigrant {
    int64_t key, id;
    int32_t mat, cell;
    GrV4 pos, vel, frc, omg, trq;
} GrMigrant;

/* One pair's history on its way, its grains by key (a < b, the old order). */
typedef struct GrPairCarry {
    int32_t a, b;
    double xi[3];
} GrPairCarry;

enum { BUF_GRAINS, BUF_PAIRS, BUF_WALLS };
static const size_t unit_of[3] = {sizeof(GrMigrant), sizeof(GrPairCarry), sizeof(GrWallHit)};

static MPI_Comm comm_of(const GrDomain *d)
{
    return *(MPI_Comm *)d->comm;
}

static GrStatus nomem(GrError *err, const char *what)
{
    return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the rebuild's %s", what);
}

/* The cell layer ranges rank q holds after the cut: its ghost slab below,
 * its own, its ghost slab above; empty for a rank without slabs. */
static void held_layers(const GrDomain *d, int q, int *L0, int *L1)
{
    const int a = d->cut[q], b = d->cut[q + 1];
    if (a == b) {
        *L0 = *L1 = 0;
        return;
    }
    *L0 = d->gslab_layer[a > 0 ? a - 1 : 0];
    *L1 = d->gslab_layer[b < d->gnslab ? b + 1 : b];
}

/* Whether rank q holds layer L. */
static int holds(const GrDomain *d, int q, int L)
{
    int L0, L1;
    held_layers(d, q, &L0, &L1);
    return L >= L0 && L < L1;
}

static void pack_grain(const GrStore *s, long i, int32_t cell, GrMigrant *m)
{
    static const GrV4 zero = {0, 0, 0, 0};
    *m = (GrMigrant){.key = i,
                     .id = s->id[i],
                     .mat = s->mat[i],
                     .cell = cell,
                     .pos = s->pos[i],
                     .vel = s->vel[i],
                     .frc = s->frc[i],
                     .omg = s->omg ? s->omg[i] : zero,
                     .trq = s->trq ? s->trq[i] : zero};
}

/* The grid's box and the live grains over every rank: each rank's own
 * grains and (counted once) those every rank holds. */
static GrStatus reduce_grid(GrSim *sim, long o0, long o1, long e0, GrError *err)
{
    GrDomain *d = &sim->dom;
    const GrStore *s = &sim->s;
    double m[6] = {INFINITY, INFINITY, INFINITY, INFINITY, INFINITY, INFINITY};
    long live = 0;
    for (int part = 0; part < 2; part++) {
        const long i0 = part ? e0 : o0, i1 = part ? s->n : o1;
        for (long i = i0; i < i1; i++) {
            const GrV4 p = s->pos[i];
            if (GR_GONE(p))
                continue;
            live += !part || d->rank == 0;
            /* (comparisons: a NaN is skipped, as on one process) */
            m[0] = p.x < m[0] ? p.x : m[0];
            m[1] = p.y < m[1] ? p.y : m[1];
            m[2] = p.z < m[2] ? p.z : m[2];
            m[3] = -p.x < m[3] ? -p.x : m[3];
            m[4] = -p.y < m[4] ? -p.y : m[4];
            m[5] = -p.z < m[5] ? -p.z : m[5];
        }
    }
    MPI_Allreduce(MPI_IN_PLACE, m, 6, MPI_DOUBLE, MPI_MIN, comm_of(d));
    MPI_Allreduce(MPI_IN_PLACE, &live, 1, MPI_LONG, MPI_SUM, comm_of(d));
    const double lo[3] = {m[0], m[1], m[2]}, hi[3] = {-m[3], -m[4], -m[5]};
    return gr_neigh_grid(sim, lo, hi, live, err);
}

/* Each layer's grains and modelled cost (the threads' weights: a grain's
 * kicks, its pairs, live pairs and wall hits in the old list; a grain new
 * since then as a grain with six pairs), summed over the ranks; the layers'
 * first global indices. */
static GrStatus reduce_layers(GrSim *sim, long o0, long o1, long e0, long k0, long k1, GrError *err)
{
    GrDomain *d = &sim->dom;
    GrStore *s = &sim->s;
    GrNeigh *nb = &sim->nb;
    const int nl = nb->dims[2];
    const long pl = (long)nb->dims[0] * nb->dims[1];
    if (!gr_grow_array((void **)&d->layer_n, &d->layer_cap, nl + 1, sizeof *d->layer_n))
        return nomem(err, "layers");
    long cap = d->layer_cap;
    double *c = realloc(d->layer_cost, (size_t)cap * sizeof *c);
    if (c)
        d->layer_cost = c;
    int32_t *ls = realloc(d->layer_start, (size_t)(cap + 1) * sizeof *ls);
    if (ls)
        d->layer_start = ls;
    int *qlo = realloc(d->layer_qlo, (size_t)cap * sizeof *qlo);
    if (qlo)
        d->layer_qlo = qlo;
    int *qhi = realloc(d->layer_qhi, (size_t)cap * sizeof *qhi);
    if (qhi)
        d->layer_qhi = qhi;
    if (!c || !ls || !qlo || !qhi)
        return nomem(err, "layers");
    memset(d->layer_n, 0, (size_t)nl * sizeof *d->layer_n);
    memset(d->layer_cost, 0, (size_t)nl * sizeof *d->layer_cost);
    /* the cells of the grains held (own and ghosts: a pair's grains) and of
     * those every rank holds */
    for (int part = 0; part < 2; part++) {
        const long i0 = part ? e0 : k0, i1 = part ? s->n : k1;
        for (long i = i0; i < i1; i++)
            nb->cellof[i] = GR_GONE(s->pos[i]) ? -1 : (int32_t)gr_cell_of(nb, &s->pos[i]);
    }
    const int have_list = nb->start && nb->list_hi > nb->list_lo;
    for (long i = o0; i < o1; i++) {
        if (nb->cellof[i] < 0)
            continue;
        const int L = (int)(nb->cellof[i] / pl);
        double w = 1.5;
        if (have_list && i >= nb->list_lo && i < nb->list_hi) {
            w += (double)(nb->start[i + 1] - nb->start[i]);
            if (nb->live)
                for (int32_t p = nb->start[i]; p < nb->start[i + 1]; p++)
                    w += 4.5 * nb->live[p];
        }
        d->layer_n[L]++;
        d->layer_cost[L] += w;
    }
    for (long h = 0; h < nb->nhits; h++) {
        const long g = nb->hits[h].grain;
        if (g >= o0 && g < o1 && nb->cellof[g] >= 0)
            d->layer_cost[nb->cellof[g] / pl] += 6.0;
    }
    for (long i = e0; d->rank == 0 && i < s->n; i++) {
        if (nb->cellof[i] < 0)
            continue;
        const int L = (int)(nb->cellof[i] / pl);
        d->layer_n[L]++;
        d->layer_cost[L] += 1.5 + 6.0;
    }
    MPI_Allreduce(MPI_IN_PLACE, d->layer_n, nl, MPI_LONG, MPI_SUM, comm_of(d));
    MPI_Allreduce(MPI_IN_PLACE, d->layer_cost, nl, MPI_DOUBLE, MPI_SUM, comm_of(d));
    long at = 0;
    for (int L = 0; L < nl; L++) {
        d->layer_start[L] = (int32_t)at;
        at += d->layer_n[L];
    }
    d->layer_start[nl] = (int32_t)at;
    return GR_OK;
}

/* The global slabs, their costs, the ranks' cuts, and which ranks hold each
 * layer (a contiguous run of ranks: qlo..qhi, -1 none). */
static GrStatus cut_everything(GrSim *sim, GrError *err)
{
    GrDomain *d = &sim->dom;
    const GrNeigh *nb = &sim->nb;
    const int nl = nb->dims[2];
    const long n = d->layer_start[nl];
    GrStatus st = gr_domain_reserve_slabs(d, GR_MAX_SLABS, err);
    if (st != GR_OK)
        return st;
    d->gnslab = gr_neigh_cut_slabs(n, nl, d->layer_start, 1, d->gslab_start, d->gslab_layer);
    for (int k = 0; k < d->gnslab; k++) {
        double c = 1.0;
        for (int L = d->gslab_layer[k]; L < d->gslab_layer[k + 1]; L++)
            c += d->layer_cost[L];
        d->slab_cost[k] = c;
    }
    gr_domain_cut_ranks(sim);
    for (int L = 0; L < nl; L++) {
        d->layer_qlo[L] = d->nranks;
        d->layer_qhi[L] = -1;
    }
    for (int q = 0; q < d->nranks; q++) {
        int L0, L1;
        held_layers(d, q, &L0, &L1);
        for (int L = L0; L < L1; L++) {
            d->layer_qlo[L] = q < d->layer_qlo[L] ? q : d->layer_qlo[L];
            d->layer_qhi[L] = q > d->layer_qhi[L] ? q : d->layer_qhi[L];
        }
    }
    return GR_OK;
}

/* Walks what this rank sends (grains it owns, the pair histories whose
 * first grain it owns, its own grains' wall histories) to the other ranks
 * that hold them next, counting into cnt (3 per rank) when out is NULL, else
 * writing at the cursors cnt. What stays on this rank is not sent: it is
 * read in place (place_grains, keep_carries). */
static void route(GrSim *sim, long o0, long o1, long *cnt, void **out)
{
    GrDomain *d = &sim->dom;
    const GrStore *s = &sim->s;
    const GrNeigh *nb = &sim->nb;
    const long pl = (long)nb->dims[0] * nb->dims[1];
    const int32_t *cellof = nb->cellof;
    for (long i = o0; i < o1; i++) {
        if (cellof[i] < 0)
            continue;
        const int L = (int)(cellof[i] / pl);
        for (int q = d->layer_qlo[L]; q <= d->layer_qhi[L]; q++) {
            if (q == d->rank || !holds(d, q, L))
                continue;
            long at = cnt[3 * q + BUF_GRAINS]++;
            if (out)
                pack_grain(s, i, cellof[i], (GrMigrant *)out[q * 3 + BUF_GRAINS] + at);
        }
    }
    for (long c = 0; c < nb->ncarry; c++) {
        const int32_t a = nb->pi[c], b = nb->j[c];
        if (a < o0 || a >= o1 || cellof[a] < 0 || cellof[b] < 0)
            continue;
        const int La = (int)(cellof[a] / pl), Lb = (int)(cellof[b] / pl);
        const int q0 = d->layer_qlo[La] > d->layer_qlo[Lb] ? d->layer_qlo[La] : d->layer_qlo[Lb];
        const int q1 = d->layer_qhi[La] < d->layer_qhi[Lb] ? d->layer_qhi[La] : d->layer_qhi[Lb];
        for (int q = q0; q <= q1; q++) {
            if (q == d->rank || !holds(d, q, La) || !holds(d, q, Lb))
                continue;
            long at = cnt[3 * q + BUF_PAIRS]++;
            if (out) {
                GrPairCarry *pc = (GrPairCarry *)out[q * 3 + BUF_PAIRS] + at;
                pc->a = a;
                pc->b = b;
                memcpy(pc->xi, &nb->xi[3 * c], sizeof pc->xi);
            }
        }
    }
    for (long c = 0; c < nb->nwcarry; c++) {
        const int32_t g = nb->wcarry[c].grain;
        if (g < o0 || g >= o1 || cellof[g] < 0)
            continue;
        const int L = (int)(cellof[g] / pl);
        for (int q = d->layer_qlo[L]; q <= d->layer_qhi[L]; q++) {
            if (q == d->rank || !holds(d, q, L))
                continue;
            long at = cnt[3 * q + BUF_WALLS]++;
            if (out)
                ((GrWallHit *)out[q * 3 + BUF_WALLS])[at] = nb->wcarry[c];
        }
    }
}

/* The exchange: every rank's grains and histories to the ranks that hold
 * them next. Received in rank order: the grains' keys ascend. */
static GrStatus exchange(GrSim *sim, long o0, long o1, long rcount[3], long rcount_below[1],
                         GrError *err)
{
    GrDomain *d = &sim->dom;
    const int P = d->nranks;
    long *cnt = calloc((size_t)P * 3, sizeof *cnt);
    long *rc = calloc((size_t)P * 3, sizeof *rc);
    int *sc = malloc((size_t)P * 4 * sizeof *sc);
    void **out = malloc((size_t)P * 3 * sizeof *out);
    if (!cnt || !rc || !sc || !out) {
        free(cnt), free(rc), free(sc), free(out);
        return nomem(err, "exchange's tables");
    }
    rcount_below[0] = 0;
    route(sim, o0, o1, cnt, NULL);
    MPI_Alltoall(cnt, 3, MPI_LONG, rc, 3, MPI_LONG, comm_of(d));
    GrStatus st = GR_OK;
    for (int k = 0; k < 3 && st == GR_OK; k++) {
        long ts = 0, tr = 0;
        for (int q = 0; q < P; q++) {
            ts += cnt[3 * q + k];
            tr += rc[3 * q + k];
        }
        if (!gr_grow_array(&d->sbuf[k], &d->sbuf_cap[k], ts + 1, unit_of[k]) ||
            !gr_grow_array(&d->rbuf[k], &d->rbuf_cap[k], tr + 1, unit_of[k]))
            st = nomem(err, "exchange's buffers");
        rcount[k] = tr;
    }
    int ok = st == GR_OK, all_ok;
    MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, comm_of(d));
    if (!all_ok) {
        free(cnt), free(rc), free(sc), free(out);
        return st != GR_OK ? st : nomem(err, "exchange's buffers (on another rank)");
    }
    /* cursors into the send buffers, per rank and kind */
    long base[3] = {0, 0, 0};
    for (int q = 0; q < P; q++)
        for (int k = 0; k < 3; k++) {
            out[q * 3 + k] = (char *)d->sbuf[k] + (size_t)base[k] * unit_of[k];
            base[k] += cnt[3 * q + k];
        }
    long *cur = calloc((size_t)P * 3, sizeof *cur);
    if (!cur) {
        free(cnt), free(rc), free(sc), free(out);
        return nomem(err, "exchange's cursors");
    }
    route(sim, o0, o1, cur, out);
    free(cur);
    int *scount = sc, *sdisp = sc + P, *rcnt = sc + 2 * P, *rdisp = sc + 3 * P;
    for (int k = 0; k < 3; k++) {
        MPI_Datatype t;
        MPI_Type_contiguous((int)unit_of[k], MPI_BYTE, &t);
        MPI_Type_commit(&t);
        long sd = 0, rd = 0;
        for (int q = 0; q < P; q++) {
            scount[q] = (int)cnt[3 * q + k];
            sdisp[q] = (int)sd;
            sd += cnt[3 * q + k];
            rcnt[q] = (int)rc[3 * q + k];
            rdisp[q] = (int)rd;
            rd += rc[3 * q + k];
            if (k == BUF_GRAINS) {
                d->migrated += rc[3 * q + k];
                if (q < d->rank)
                    rcount_below[0] += rc[3 * q + k];
            }
        }
        MPI_Alltoallv(d->sbuf[k], scount, sdisp, t, d->rbuf[k], rcnt, rdisp, t, comm_of(d));
        MPI_Type_free(&t);
    }
    free(cnt), free(rc), free(sc), free(out);
    return GR_OK;
}

/* The source of new slot k: a store index (>= 0) or received grain r
 * (-1 - r); its field f. */
#define FROM(f, k) (order[k] >= 0 ? s->f[order[k]] : recv[-1 - order[k]].f)

/* The grains this rank holds next, sorted by cell (stably in key order) into
 * their global places; the old global order's inverse for the carries. The
 * candidates in key order: those received from the ranks below, this rank's
 * own that stay, those received from above, then the grains every rank
 * holds that fall in its layers (keys above every old grain's). Like the
 * serial sort: each slot's source in order, then each record array gathered
 * through a buffer and copied into place. */
static GrStatus place_grains(GrSim *sim, long o0, long o1, long e0, long nrecv, long nbelow,
                             GrError *err)
{
    GrDomain *d = &sim->dom;
    GrStore *s = &sim->s;
    GrNeigh *nb = &sim->nb;
    const int nl = nb->dims[2];
    const long pl = (long)nb->dims[0] * nb->dims[1];
    const GrMigrant *recv = d->rbuf[BUF_GRAINS];
    int L0, L1;
    held_layers(d, d->rank, &L0, &L1);
    const long c0 = (long)L0 * pl, nc = (long)(L1 - L0) * pl;
    if (!gr_grow_array((void **)&d->cursor, &d->cursor_cap, nc + 1, sizeof *d->cursor))
        return nomem(err, "sort");
    int32_t *cur = d->cursor;
    memset(cur, 0, (size_t)(nc + 1) * sizeof *cur);
    /* the cell of each candidate, walked in key order by visit() */
#define MINE(i) (nb->cellof[i] >= c0 && nb->cellof[i] < c0 + nc)
#define VISIT(BODY_STORE, BODY_RECV)                                                               \
    do {                                                                                           \
        for (long r = 0; r < nbelow; r++) {                                                        \
            const long cell = recv[r].cell, code = -1 - r;                                         \
            BODY_RECV;                                                                             \
        }                                                                                          \
        for (long i = o0; i < o1; i++)                                                             \
            if (MINE(i)) {                                                                         \
                const long cell = nb->cellof[i], code = i;                                         \
                BODY_STORE;                                                                        \
            }                                                                                      \
        for (long r = nbelow; r < nrecv; r++) {                                                    \
            const long cell = recv[r].cell, code = -1 - r;                                         \
            BODY_RECV;                                                                             \
        }                                                                                          \
        for (long i = e0; i < s->n; i++)                                                           \
            if (MINE(i)) {                                                                         \
                const long cell = nb->cellof[i], code = i;                                         \
                BODY_STORE;                                                                        \
            }                                                                                      \
    } while (0)
    long m = 0;
    VISIT((cur[cell - c0 + 1]++, m++, (void)code), (cur[cell - c0 + 1]++, m++, (void)code));
    /* a check of the whole construction: this rank has every grain of its
     * layers, as the reduced counts say */
    const long want = d->layer_start[L1] - d->layer_start[L0];
    int bad = m != want, any_bad;
    MPI_Allreduce(&bad, &any_bad, 1, MPI_INT, MPI_MAX, comm_of(d));
    if (any_bad)
        return gr_error_set(err, GR_ERR_INVALID, NULL,
                            "internal error: the rebuild's exchange left rank %d with %ld grains "
                            "of its cell layers instead of %ld",
                            d->rank, m, want);
    for (long c = 0; c < nc; c++)
        cur[c + 1] += cur[c];
    /* the cells' first grains: the held layers' from the sort, every other
     * layer's cells empty at its first grain (no pair scan reaches them) */
    const long h0 = L0 < nl ? d->layer_start[L0] : 0;
    int32_t *cs = nb->cell_start;
    for (int L = 0; L < nl; L++) {
        if (L >= L0 && L < L1)
            continue;
        for (long c = (long)L * pl; c < (long)(L + 1) * pl; c++)
            cs[c] = d->layer_start[L];
    }
    for (long c = 0; c < nc; c++)
        cs[c0 + c] = (int32_t)(h0 + cur[c]);
    cs[nb->ncells] = d->layer_start[nl];
    /* each new slot's source, and the old order's inverse */
    const long nold = s->n;
    for (long i = 0; i < nold; i++)
        nb->inverse[i] = -1;
    int32_t *order = nb->order;
    VISIT(
        {
            const long k = cur[cell - c0]++;
            order[k] = (int32_t)code;
            nb->inverse[code] = (int32_t)(h0 + k);
        },
        {
            const long k = cur[cell - c0]++;
            order[k] = (int32_t)code;
            nb->inverse[recv[-1 - code].key] = (int32_t)(h0 + k);
        });
#undef VISIT
#undef MINE
    /* every record array through one buffer: all its sources are read
     * before any slot is written */
    if (!gr_grow_array(&d->cand, &d->cand_cap, m + 1, sizeof(GrV4)))
        return nomem(err, "sort's buffer");
    GrV4 *tmp = d->cand;
    GrV4 *arr[5] = {s->pos, s->vel, s->frc, s->omg, s->trq};
    static const size_t field[5] = {offsetof(GrMigrant, pos), offsetof(GrMigrant, vel),
                                    offsetof(GrMigrant, frc), offsetof(GrMigrant, omg),
                                    offsetof(GrMigrant, trq)};
    for (int a = 0; a < 5; a++) {
        if (!arr[a])
            continue;
        for (long k = 0; k < m; k++)
            tmp[k] =
                order[k] >= 0
                    ? arr[a][order[k]]
                    : *(const GrV4 *)(const void *)((const char *)&recv[-1 - order[k]] + field[a]);
        memcpy(arr[a] + h0, tmp, (size_t)m * sizeof *tmp);
    }
    int64_t *ids = (int64_t *)(void *)tmp;
    for (long k = 0; k < m; k++)
        ids[k] = FROM(id, k);
    memcpy(s->id + h0, ids, (size_t)m * sizeof *ids);
    int32_t *mats = (int32_t *)(void *)tmp;
    for (long k = 0; k < m; k++)
        mats[k] = FROM(mat, k);
    memcpy(s->mat + h0, mats, (size_t)m * sizeof *mats);
    for (long k = 0; k < m; k++) {
        const GrV4 p = s->pos[h0 + k];
        s->ref[3 * (h0 + k)] = (float)p.x;
        s->ref[3 * (h0 + k) + 1] = (float)p.y;
        s->ref[3 * (h0 + k) + 2] = (float)p.z;
    }
    s->n = d->layer_start[nl];
    return GR_OK;
}
#undef FROM

/* The carries this rank keeps of its own (the pairs whose first grain it
 * owns and whose grains it holds next, its own grains' wall histories when
 * it holds them next), compacted in place at the front. */
static void keep_carries(GrSim *sim, long o0, long o1)
{
    GrDomain *d = &sim->dom;
    GrNeigh *nb = &sim->nb;
    const long pl = (long)nb->dims[0] * nb->dims[1];
    const int32_t *cellof = nb->cellof;
    long c = 0;
    for (long k = 0; k < nb->ncarry; k++) {
        const int32_t a = nb->pi[k], b = nb->j[k];
        if (a < o0 || a >= o1 || cellof[a] < 0 || cellof[b] < 0 ||
            !holds(d, d->rank, (int)(cellof[a] / pl)) || !holds(d, d->rank, (int)(cellof[b] / pl)))
            continue;
        nb->pi[c] = a;
        nb->j[c] = b;
        memmove(&nb->xi[3 * c], &nb->xi[3 * k], 3 * sizeof *nb->xi);
        c++;
    }
    nb->ncarry = c;
    c = 0;
    for (long k = 0; k < nb->nwcarry; k++) {
        const int32_t g = nb->wcarry[k].grain;
        if (g < o0 || g >= o1 || cellof[g] < 0 || !holds(d, d->rank, (int)(cellof[g] / pl)))
            continue;
        nb->wcarry[c++] = nb->wcarry[k];
    }
    nb->nwcarry = c;
}

/* The histories received become the new list's carries, keyed by the old
 * global order (place_carries and build_hits map them through inverse). */
static GrStatus take_carries(GrSim *sim, const long rcount[3], GrError *err)
{
    GrNeigh *nb = &sim->nb;
    GrDomain *d = &sim->dom;
    const long np = rcount[BUF_PAIRS], nw = rcount[BUF_WALLS];
    const long c0 = nb->ncarry, w0 = nb->nwcarry; /* kept by keep_carries */
    if (np > 0) {
        GrStatus st = gr_neigh_reserve_carries(sim, c0 + np, err);
        if (st != GR_OK)
            return st;
        const GrPairCarry *pc = d->rbuf[BUF_PAIRS];
        for (long c = 0; c < np; c++) {
            nb->pi[c0 + c] = pc[c].a;
            nb->j[c0 + c] = pc[c].b;
            memcpy(&nb->xi[3 * (c0 + c)], pc[c].xi, sizeof pc[c].xi);
        }
        nb->ncarry = c0 + np;
    }
    if (nw > 0) {
        if (!gr_grow_array((void **)&nb->wcarry, &nb->wcarry_cap, w0 + nw, sizeof *nb->wcarry))
            return nomem(err, "wall histories");
        memcpy(nb->wcarry + w0, d->rbuf[BUF_WALLS], (size_t)nw * sizeof *nb->wcarry);
        nb->nwcarry = w0 + nw;
    }
    return GR_OK;
}

GrStatus gr_domain_migrate(GrSim *sim, GrError *err)
{
    GrDomain *d = &sim->dom;
    GrStore *s = &sim->s;
    const double t0 = gr_wall_seconds();
    /* before the first rebuild (created, restored) every rank holds every
     * grain alike: all of them are "every rank's", none is sent */
    const int whole = !d->valid;
    const long e0 = whole ? 0 : (d->glist < s->n ? d->glist : s->n);
    const long o0 = whole ? 0 : d->g0, o1 = whole ? 0 : d->g1;
    const long k0 = whole ? 0 : d->h0, k1 = whole ? 0 : d->h1;
    GrStatus st = reduce_grid(sim, o0, o1, e0, err);
    if (st == GR_OK)
        st = reduce_layers(sim, o0, o1, e0, k0, k1, err);
    if (st == GR_OK)
        st = cut_everything(sim, err);
    if (st != GR_OK)
        return st;
    if (whole) {
        /* no grain travels; a restored state's carries are already keyed
         * by the old (the saved) order on every rank */
        st = place_grains(sim, 0, 0, e0, 0, 0, err);
    } else {
        long rcount[3], below;
        st = exchange(sim, o0, o1, rcount, &below, err);
        if (st == GR_OK)
            st = place_grains(sim, o0, o1, e0, rcount[BUF_GRAINS], below, err);
        if (st == GR_OK) {
            keep_carries(sim, o0, o1);
            st = take_carries(sim, rcount, err);
        }
    }
    if (st != GR_OK)
        return st;
    gr_domain_local_view(sim);
    d->rebuild_s += gr_wall_seconds() - t0;
    return GR_OK;
}

#endif
