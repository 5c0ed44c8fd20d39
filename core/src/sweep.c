/* The scheduler: every step's work, on any number of threads, as operations
 * on the slabs that wait only for the operations they need.
 *
 * A plain step walks every grain's records twice, the kicks and drift, then
 * the force pass; once a packing outgrows the cache, both bring them from
 * memory at every step. A sweep of k steps runs step t + 1 on a slab as soon
 * as step t is done with the slabs around it, so a slab's records, its pairs
 * and its histories serve k steps while they are in cache.
 *
 * The operations of step t (0 .. k-1 within the sweep) on slab s:
 *   I(t,s)  the kicks and drift of slab s's grains (gr_kick_drift): after
 *           step t-1's forces on them are final, P(t-1,s-1) and P(t-1,s);
 *   P(t,s)  slab s's pairs and wall contacts (gr_slab_forces): after I(t,s)
 *           and I(t,s+1) (positions at t, forces cleared); an odd slab also
 *           after P(t,s-1) and P(t,s+1): every sum in the order of a force
 *           pass that runs the even slabs before the odd ones.
 * The dependencies fix the order of every floating-point sum, whichever
 * thread runs an operation and whenever: the bits are those of single steps,
 * and the same for any thread count. k steps in a sweep give the bits of k
 * plain steps as long as the plain steps would not have rebuilt the neighbour
 * list within them. That is decided before the sweep, from the largest
 * displacement since the rebuild and the largest speed, with a margin of
 * twice that speed; the drift measures every displacement as it goes, and a
 * sweep that went past the list's reach after all (an overrun: no grain may
 * move more than skin/2 before a rebuild) is counted (gr_sim_sweep_overruns)
 * and the run goes on in single steps.
 *
 * The piston, when there is one, is an operation of its own at each step:
 * Q(t) gives it step t-1's second half kick and step t's first and its drift,
 * from its force summed over its wall hits once P(t-1,s) ran for every slab s
 * holding one, and those slabs' P(t,s) wait for it.
 *
 * The same scheduler runs a single step: fused (a sweep of one step) when no
 * rebuild can come within it, else in two runs around the rebuild, the kicks
 * and drift of every slab (gr_drift), then the force pass (gr_forces).
 *
 * Threads: any number. Each has a home block of slabs (GrNeigh.own, cut at
 * each rebuild from the slabs' modelled costs and the threads' measured
 * speeds) and a list of every slab's operations of one step: its home block's
 * first, walked upwards by the even blocks and downwards by the odd ones, so
 * that the two blocks of a pair work towards the cut between them; then on
 * past the home block's end to the column's, then the rest. It takes the next
 * operation of a step's list once it is ready, unless another thread took it
 * first (a compare-and-swap per operation): a thread whose own operations are
 * blocked takes ready ones of the others', and two threads meet wherever
 * their speeds bring them, anew at each step. Each thread runs the operation
 * of its most advanced step that is ready, else of the one before, so the
 * slabs in hand at once stay few. No barrier inside a run, one release store
 * per operation.
 *
 * Deadlock-free by construction: a thread takes an operation only when it
 * can run at once, so a taken one always finishes; every list holds every
 * operation, each after the operations of its step it needs; so the first
 * operation not yet taken in the earliest step that has one is ready as soon
 * as the running ones finish, and every thread comes back to it. Fewer
 * threads than blocks (a team smaller than asked) only means fewer lists
 * walked: each holds every operation. */
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "sim_internal.h"

enum { OP_I = 0, OP_P = 1 };

typedef struct SlabFlags {
    _Atomic long done[GR_SWEEP_MAX][2];  /* the run's number once I, P of step t ran */
    _Atomic long taken[GR_SWEEP_MAX][2]; /* ... once a thread took it */
} SlabFlags;

/* One thread's seconds in I and P operations and their modelled cost, one
 * cache line per thread. */
typedef struct ThreadTime {
    double s[2];
    double work;
    char pad[40];
} ThreadTime;

typedef struct GrSweep {
    long epoch;
    /* the piston: the slabs holding its wall hits, per step whether a thread
     * took Q(t) and whether it ran, its displacement from the rebuild's place
     * after it, whether its state stayed finite */
    int pslab0, pslab1;
    _Atomic long ptaken[GR_SWEEP_MAX], pdone[GR_SWEEP_MAX];
    double pdisp[GR_SWEEP_MAX];
    int pbad[GR_SWEEP_MAX];
    double ptime[GR_SWEEP_MAX + 1];   /* the clock at the start of each step */
    SlabFlags *flags;                 /* GR_MAX_SLABS */
    int rows;                         /* steps the two below have room for */
    GrSlabStat (*stat)[GR_MAX_SLABS]; /* [step][slab] */
    GrDrift (*drift)[GR_MAX_SLABS];   /* [step][slab] */
    int16_t (*seq)[2 * GR_MAX_SLABS]; /* per block: one step's ops in its order, slab * 2 + op */
    int nlists, nseq;
    long seq_rebuild; /* the rebuild the lists were made for */
    ThreadTime time[GR_MAX_OWNERS];
} GrSweep;

static GrSweep *sweep_get(GrSim *sim)
{
    if (sim->sweep)
        return sim->sweep;
    GrSweep *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    w->rows = sim->sweep_steps > 1 ? sim->sweep_steps : 1;
    w->flags = calloc(GR_MAX_SLABS, sizeof *w->flags);
    w->stat = calloc((size_t)w->rows, sizeof *w->stat);
    w->drift = calloc((size_t)w->rows, sizeof *w->drift);
    w->seq_rebuild = -1;
    sim->sweep = w;
    if (!w->flags || !w->stat || !w->drift) {
        gr_sweep_free(sim);
        return NULL;
    }
    return w;
}

void gr_sweep_free(GrSim *sim)
{
    GrSweep *w = sim->sweep;
    if (!w)
        return;
    free(w->flags);
    free(w->stat);
    free(w->drift);
    free(w->seq);
    free(w);
    sim->sweep = NULL;
}

size_t gr_sweep_bytes(const GrSim *sim)
{
    if (!sim->sweep)
        return 0;
    const GrSweep *w = sim->sweep;
    return sizeof(GrSweep) + GR_MAX_SLABS * sizeof(SlabFlags) +
           (size_t)w->rows * GR_MAX_SLABS * (sizeof(GrSlabStat) + sizeof(GrDrift)) +
           (size_t)w->nlists * sizeof *w->seq;
}

/* Whether P(q) can be listed: the operations it needs are. */
static int p_listable(const unsigned char *hasI, const unsigned char *hasP, int q, int ns)
{
    const int top = q + 1 >= ns;
    if (!hasI[q] || (!top && !hasI[q + 1]))
        return 0;
    return !(q & 1) || (hasP[q - 1] && (top || hasP[q + 1]));
}

/* Lists P(q) if it can be, and the odd neighbours an even one completes. */
static void p_try(int16_t *seq, int *n, unsigned char *hasI, unsigned char *hasP, int q, int ns)
{
    if (q < 0 || q >= ns || hasP[q] || !p_listable(hasI, hasP, q, ns))
        return;
    seq[(*n)++] = (int16_t)(2 * q + OP_P);
    hasP[q] = 1;
    if (!(q & 1)) {
        p_try(seq, n, hasI, hasP, q - 1, ns);
        p_try(seq, n, hasI, hasP, q + 1, ns);
    }
}

int gr_sweep_sequence(int16_t *seq, int ns, int k0, int k1, int down)
{
    unsigned char hasI[GR_MAX_SLABS + 1] = {0}, hasP[GR_MAX_SLABS + 1] = {0};
    int order[GR_MAX_SLABS], m = 0;
    if (!down) { /* the home block up, on up to the top, then down from below it */
        for (int s = k0; s < ns; s++)
            order[m++] = s;
        for (int s = k0 - 1; s >= 0; s--)
            order[m++] = s;
    } else { /* the home block down, on down to the bottom, then up from above it */
        for (int s = k1 - 1; s >= 0; s--)
            order[m++] = s;
        for (int s = k1; s < ns; s++)
            order[m++] = s;
    }
    int n = 0;
    for (int c = 0; c < m; c++) {
        const int s = order[c];
        seq[n++] = (int16_t)(2 * s + OP_I);
        hasI[s] = 1;
        /* the P operations this I can complete: its own and the one below */
        p_try(seq, &n, hasI, hasP, down ? s : s - 1, ns);
        p_try(seq, &n, hasI, hasP, down ? s - 1 : s, ns);
    }
    return n; /* (every I listed, every P is: each P's needs are met in turn) */
}

static inline int done(const GrSweep *w, int t, int op, int s, long epoch)
{
    return atomic_load_explicit(&w->flags[s].done[t][op], memory_order_acquire) == epoch;
}

/* Q(t): the piston's kicks and drift, as gr_integrate_second (step t-1) and
 * gr_integrate_first (step t) move it. */
static void piston_op(GrSim *sim, GrSweep *w, int t)
{
    if (t > 0) {
        /* its force: per slab in hit order, the slabs' in slab order, as
         * gr_wall_forces_done sums them (one wall's hits of a few slabs: the
         * sweep needs it per step; the other slabs' sums are zeros) */
        gr_piston_take_hits(sim, w->pslab0, w->pslab1 + 1);
        gr_piston_kick(sim, w->ptime[t]);
        w->pbad[t - 1] = !gr_piston_finite(sim);
    }
    gr_piston_kick(sim, w->ptime[t]);
    w->pdisp[t] = gr_piston_drift(sim);
}

static inline int piston_slab(const GrSweep *w, int s)
{
    return w->pslab0 <= s && s <= w->pslab1;
}

static inline int ready(const GrSweep *w, int t, int op, int s, int ns, long epoch)
{
    if (op == OP_I)
        return t == 0 ||
               (done(w, t - 1, OP_P, s, epoch) && (s == 0 || done(w, t - 1, OP_P, s - 1, epoch)));
    const int top = s + 1 >= ns;
    if (!done(w, t, OP_I, s, epoch) || (!top && !done(w, t, OP_I, s + 1, epoch)))
        return 0;
    if (piston_slab(w, s) && atomic_load_explicit(&w->pdone[t], memory_order_acquire) != epoch)
        return 0;
    if (s & 1)
        return done(w, t, OP_P, s - 1, epoch) && (top || done(w, t, OP_P, s + 1, epoch));
    return 1;
}

/* Takes an operation unless another thread took it first: one
 * compare-and-swap per operation, never inside one. */
static inline int take(_Atomic long *flag, long epoch)
{
    long seen = atomic_load_explicit(flag, memory_order_relaxed);
    return seen != epoch && atomic_compare_exchange_strong_explicit(
                                flag, &seen, epoch, memory_order_acq_rel, memory_order_relaxed);
}

/* The grains slab s's I moves: the top slab's also those added since the
 * rebuild (a single step's drift before the rebuild they call for). */
static inline long i_end(const GrSim *sim, int s)
{
    return s + 1 == sim->nb.nslab ? sim->s.n : sim->nb.slab_start[s + 1];
}

/* One thread's share of k steps: its list (list), each step's walked from
 * where it stopped, the operations others took skipped, the next one taken
 * once it is ready; an operation not ready stops that step's walk until the
 * next turn. vir: the force operations sum the contact virial. */
static void run_list(GrSim *sim, GrSweep *w, int list, int tid, int k, int vir, long epoch)
{
    GrNeigh *nb = &sim->nb;
    const int ns = nb->nslab;
    const int16_t *seq = w->seq[list];
    const int n = w->nseq;
    GrContactRef *cont = nb->cont[tid];
    int next[GR_SWEEP_MAX] = {0};
    long left = (long)k * n;
    double ti = 0.0, tp = 0.0, work = 0.0;
    for (int spins = 0; left > 0;) {
        int ran = 0;
        for (int t = k - 1; t >= 0 && !ran; t--) {
            while (next[t] < n) {
                const int s = seq[next[t]] >> 1, op = seq[next[t]] & 1;
                _Atomic long *mine = &w->flags[s].taken[t][op];
                if (atomic_load_explicit(mine, memory_order_relaxed) == epoch) {
                    next[t]++; /* another thread's */
                    left--;
                    continue;
                }
                if (op == OP_P && piston_slab(w, s) &&
                    atomic_load_explicit(&w->pdone[t], memory_order_acquire) != epoch) {
                    /* the piston first, once step t-1 is done with its slabs */
                    int can = 1;
                    for (int q = w->pslab0; t > 0 && q <= w->pslab1 && can; q++)
                        can = done(w, t - 1, OP_P, q, epoch);
                    if (!can || !take(&w->ptaken[t], epoch))
                        break;
                    piston_op(sim, w, t);
                    atomic_store_explicit(&w->pdone[t], epoch, memory_order_release);
                }
                if (!ready(w, t, op, s, ns, epoch))
                    break;
                next[t]++;
                left--;
                if (!take(mine, epoch))
                    continue;
                const double t0 = gr_wall_seconds();
                if (op == OP_I) {
                    const int pending = t > 0 ? 1 : sim->kick_pending;
                    gr_kick_drift(sim, nb->slab_start[s], i_end(sim, s), pending, &w->drift[t][s]);
                    ti += gr_wall_seconds() - t0;
                } else {
                    gr_slab_forces(sim, s, vir, &w->stat[t][s], cont);
                    tp += gr_wall_seconds() - t0;
                }
                work += nb->slab_cost[s][op];
                atomic_store_explicit(&w->flags[s].done[t][op], epoch, memory_order_release);
                ran = 1;
                break;
            }
        }
        spins = ran ? 0 : spins + 1;
        if (!ran && left > 0)
            gr_spin_wait(spins);
    }
    ThreadTime *tt = &w->time[tid];
    tt->s[OP_I] = ti;
    tt->s[OP_P] = tp;
    tt->work = work;
}

/* What the scheduler needs from each neighbour list: its threads' lists of
 * the operations, and the slabs holding the piston's wall hits (none near
 * it: the top one). NULL when the lists find no room. */
static GrSweep *prepared(GrSim *sim)
{
    GrSweep *w = sweep_get(sim);
    if (!w)
        return NULL;
    const GrNeigh *nb = &sim->nb;
    if (w->seq_rebuild == nb->rebuilds) /* (the piston's activation forces a rebuild) */
        return w;
    const int nl = gr_owners(nb);
    if (nl > w->nlists) {
        void *q = realloc(w->seq, (size_t)nl * sizeof *w->seq);
        if (!q)
            return NULL;
        w->seq = q;
        w->nlists = nl;
    }
    for (int b = 0; b < nl; b++) {
        const int k0 = nl > 1 ? nb->own[b] : 0, k1 = nl > 1 ? nb->own[b + 1] : nb->nslab;
        w->nseq = gr_sweep_sequence(w->seq[b], nb->nslab, k0, k1, b & 1);
    }
    w->pslab0 = nb->nslab;
    w->pslab1 = -1;
    for (int q = 0; q < nb->nslab && sim->piston.active; q++)
        for (long h = nb->slab_hit_start[q]; h < nb->slab_hit_start[q + 1]; h++)
            if (nb->hits[h].wall == sim->piston.wall) {
                w->pslab0 = q < w->pslab0 ? q : w->pslab0;
                w->pslab1 = q;
                break;
            }
    if (sim->piston.active && w->pslab1 < 0)
        w->pslab0 = w->pslab1 = nb->nslab - 1;
    w->seq_rebuild = nb->rebuilds;
    return w;
}

/* What a run does besides the operations of whole steps: one step's drift
 * alone (its force operations marked as taken: skipped) or its force pass
 * alone (its drift and the piston's marked as run). */
enum { RUN_STEPS, RUN_DRIFT, RUN_FORCES };

/* k steps' operations on the threads. measure: the threads' speeds feed the
 * next cut (update_speeds in neighbour.c): from their operations' time alone,
 * against the work they did, as seconds for the share their block of slabs
 * would have. */
static void run_team(GrSim *sim, GrSweep *w, int k, int mode, int vir)
{
    GrNeigh *nb = &sim->nb;
    const int ns = nb->nslab, nt = gr_owners(nb);
    const long epoch = ++w->epoch;
    for (int s = 0; s < ns && mode != RUN_STEPS; s++) {
        if (mode == RUN_DRIFT) {
            atomic_store_explicit(&w->flags[s].taken[0][OP_P], epoch, memory_order_relaxed);
        } else {
            atomic_store_explicit(&w->flags[s].taken[0][OP_I], epoch, memory_order_relaxed);
            atomic_store_explicit(&w->flags[s].done[0][OP_I], epoch, memory_order_relaxed);
        }
    }
    if (mode == RUN_FORCES) {
        atomic_store_explicit(&w->ptaken[0], epoch, memory_order_relaxed);
        atomic_store_explicit(&w->pdone[0], epoch, memory_order_relaxed);
    }
    const int measure = nt > 1 && mode != RUN_DRIFT;
    double *busy = nb->busy;
    if (nt == 1) {
        run_list(sim, w, 0, 0, k, vir, epoch);
        return;
    }
#pragma omp parallel num_threads(nt)
    {
        /* a smaller team than asked walks fewer lists, each holding every
         * operation: it finishes, with the same bits */
        const int team = omp_get_num_threads(), b = omp_get_thread_num();
        run_list(sim, w, b, b, k, vir, epoch);
        const ThreadTime *tt = &w->time[b];
        if (measure && team == nt && tt->work > 0.0)
            busy[b] += (tt->s[OP_I] + tt->s[OP_P]) * nb->block_cost[b] * k / tt->work;
    }
    if (measure)
        nb->busy_steps += k;
}

/* Whether k steps can go without a rebuild. The largest displacement since
 * the last one grows by dt |v| per step; the largest speed is taken to grow
 * from the last drift's v as it grew over the last step (dv, at least
 * gravity's dt g), and the displacement so forecast is doubled:
 * 2 dt (k v + dv k (k + 1) / 2). Grains starting from overlaps, which speed
 * up by about the same dv at every step, stay within it. */
static int within_reach(const GrSim *sim, int k)
{
    if (!isfinite(sim->last_v2) || !isfinite(sim->prev_v2))
        return 0;
    const double g = sqrt(sim->gravity[0] * sim->gravity[0] + sim->gravity[1] * sim->gravity[1] +
                          sim->gravity[2] * sim->gravity[2]);
    const double dt = sim->dt, v = sqrt(sim->last_v2);
    const double dv = fmax(v - sqrt(sim->prev_v2), 0.0) + g * dt;
    const double reach = 2.0 * dt * (k * v + dv * 0.5 * k * (k + 1));
    if (sqrt(sim->last_d2) + reach > 0.5 * sim->skin)
        return 0;
    if (!sim->piston.active)
        return 1;
    return gr_piston_reach(sim, k, g) <= 0.5 * sim->skin;
}

/* After the sweep, step by step as gr_step does: the drift's checks and
 * exits, the force pass's checks, the clock. */
static GrStatus account(GrSim *sim, GrSweep *w, int k, GrError *err)
{
    const int ns = sim->nb.nslab;
    const double half = 0.5 * sim->skin;
    int overrun = 0;
    for (int t = 0; t < k; t++) {
        GrDrift d;
        GrStatus st = gr_drift_done(sim, w->drift[t], ns, &d, err);
        if (st != GR_OK)
            return st;
        if (d.esc > 0)
            return gr_escape_error(sim, d.esc - 1, err);
        overrun |= d.dmax > half * half || (sim->piston.active && w->pdisp[t] > half);
        gr_slab_stats_done(sim, w->stat[t]);
        st = gr_overlap_check(sim, err);
        if (st != GR_OK)
            return st;
        /* (a state that turned non-finite stays so: the check sees it now) */
        if (sim->piston.active && t + 1 < k && w->pbad[t])
            return gr_piston_check(sim, sim->run.step + 1, sim->run.time + sim->dt, err);
        sim->run.step++;
        sim->run.time += sim->dt;
    }
    if (overrun) {
        sim->sweep_overruns++;
        sim->sweep_off = 1;
    }
    gr_wall_forces_done(sim); /* the last step's, the piston's force among them */
    sim->kick_pending = 1;
    if (!sim->piston.active)
        return GR_OK;
    /* the last step's second half kick, as gr_integrate_second gives it (the
     * clock is at the step's end already) */
    gr_piston_kick(sim, sim->run.time);
    return gr_piston_check(sim, sim->run.step, sim->run.time, err);
}

GrStatus gr_sweep(GrSim *sim, int k, int *ran, GrError *err)
{
    GrSweep *w = NULL;
    if (k > sim->sweep_steps)
        k = sim->sweep_steps;
    if (k < 1 || sim->want_virial) /* (a field's step is a single one) */
        k = 1;
    /* (on several ranks every step exchanges its ghosts: plain steps) */
    const int can = !sim->sweep_off && !sim->force_rebuild && !gr_domain_multi(&sim->dom);
    /* as many of the k steps as the list's reach allows: the steps before a
     * rebuild go in shorter sweeps rather than one by one, and the step that
     * may need the rebuild alone, in two runs around it */
    while (can && k >= 1 && !within_reach(sim, k))
        k--;
    if (!can || k < 1 || !(w = prepared(sim))) {
        *ran = 1;
        return gr_step(sim, err);
    }
    w->ptime[0] = sim->run.time;
    for (int t = 0; t < k; t++)
        w->ptime[t + 1] = w->ptime[t] + sim->dt; /* as the clock adds it */
    const double t0 = gr_wall_seconds();
    run_team(sim, w, k, RUN_STEPS, sim->want_virial);
    /* the sweep's wall time, split between the parts as the first thread's
     * operations took it */
    const double wall = gr_wall_seconds() - t0;
    const double oi = w->time[0].s[OP_I], op = w->time[0].s[OP_P];
    const double fi = oi + op > 0.0 ? oi / (oi + op) : 0.0;
    sim->pipe_s[GR_PIPE_INTEGRATE] += wall * fi;
    sim->pipe_s[GR_PIPE_FORCES] += wall * (1.0 - fi);
    if (k >= 2)
        sim->sweeps++;
    *ran = k;
    return account(sim, w, k, err);
}

GrStatus gr_drift(GrSim *sim, double *max_disp2, double *piston_disp, long *escaped, GrError *err)
{
    /* (no room for the lists, or several ranks: the plain loops) */
    GrSweep *w = gr_domain_multi(&sim->dom) ? NULL : prepared(sim);
    if (!w)
        return gr_integrate_first(sim, max_disp2, piston_disp, escaped, err);
    run_team(sim, w, 1, RUN_DRIFT, 0);
    sim->kick_pending = 0;
    GrDrift tot;
    GrStatus st = gr_drift_done(sim, w->drift[0], sim->nb.nslab, &tot, err);
    if (st != GR_OK)
        return st;
    *max_disp2 = tot.dmax;
    *escaped = tot.esc - 1;
    *piston_disp = 0.0;
    if (sim->piston.active) {
        gr_piston_kick(sim, sim->run.time);
        *piston_disp = gr_piston_drift(sim);
    }
    return GR_OK;
}

void gr_forces(GrSim *sim)
{
    /* on several ranks the rank's slab list (its ghost slab and its own) on
     * its threads, the slabs' findings then summed over the ranks */
    const int multi = gr_domain_multi(&sim->dom);
    GrSweep *w = prepared(sim);
    if (w) {
        run_team(sim, w, 1, RUN_FORCES, sim->want_virial);
        if (multi) {
            gr_domain_forces_done(sim, w->stat[0]);
            return;
        }
        gr_slab_stats_done(sim, w->stat[0]);
    } else { /* (no room for the lists: one thread, the even slabs first) */
        GrSlabStat st[GR_MAX_SLABS];
        for (int odd = 0; odd < 2; odd++)
            for (int s = odd; s < sim->nb.nslab; s += 2)
                gr_slab_forces(sim, s, sim->want_virial, &st[s], sim->nb.cont[0]);
        if (multi) {
            gr_domain_forces_done(sim, st);
            return;
        }
        gr_slab_stats_done(sim, st);
    }
    gr_wall_forces_done(sim);
}
