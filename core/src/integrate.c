/* Velocity Verlet for grains and the piston, as LIGGGHTS' fix nve/sphere:
 * half kick, drift, (rebuild, forces), half kick. Gravity enters at the kicks
 * instead of being added to every force. Grains that fell exit_depth below the
 * base leave the scene here (parked, compacted out at the next rebuild). */
#include <math.h>
#include <stddef.h>

#include <omp.h>

#include "sim_internal.h"

/* Each thread integrates the grains of the slabs whose forces it computes
 * (GrNeigh.own): the records it writes here are the ones it reads in the force
 * pass, so they stay in its core's cache instead of crossing to the other
 * core at every step. */
/* On several ranks a rank integrates its own slabs' grains only (its local
 * slabs begin with the ghost slab below; the grains that arrived since the
 * rebuild are every rank's: see tail_drift). */
static void clip_to_rank(const GrSim *sim, long *i0, long *i1)
{
    const GrDomain *d = &sim->dom;
    if (d->g1 < 0)
        return;
    *i0 = *i0 < d->g0 ? d->g0 : *i0;
    *i1 = *i1 > d->g1 ? d->g1 : *i1;
    *i1 = *i1 < *i0 ? *i0 : *i1;
}

static void owned_range(const GrSim *sim, int t, long *i0, long *i1)
{
    const GrNeigh *nb = &sim->nb;
    if (nb->nown <= 1) {
        *i0 = 0;
        *i1 = sim->s.n;
        clip_to_rank(sim, i0, i1);
        return;
    }
    *i0 = nb->slab_start[nb->own[t]];
    *i1 = t == nb->nown - 1 ? sim->s.n : nb->slab_start[nb->own[t + 1]];
    clip_to_rank(sim, i0, i1);
}

/* A half kick: v += dt/2 (F/m + g), w += dt/2 T/I. */
#define GR_HALF_KICK(v, w, i)                                                                      \
    do {                                                                                           \
        (v).x += h * (frc[i].x * (v).w + gx);                                                      \
        (v).y += h * (frc[i].y * (v).w + gy);                                                      \
        (v).z += h * (frc[i].z * (v).w + gz);                                                      \
        if (omg) {                                                                                 \
            (w).x += h * trq[i].x * (w).w;                                                         \
            (w).y += h * trq[i].y * (w).w;                                                         \
            (w).z += h * trq[i].z * (w).w;                                                         \
        }                                                                                          \
    } while (0)

/* Whether a grain's position, velocity and angular velocity are all finite
 * (one sum: a NaN or an Inf anywhere makes it non-finite). */
static inline int grain_finite(GrV4 p, GrV4 v, GrV4 w)
{
    return isfinite(v.x + v.y + v.z + p.x + p.y + p.z + w.x + w.y + w.z);
}

/* Grains [i0, i1): the last step's pending second half kick when pending
 * (its state checked for finiteness), then this step's first half kick and
 * the drift. Both kicks use the same forces, in the same order of operations
 * as two separate passes: the bits do not depend on the fusion. */
void gr_kick_drift(GrSim *sim, long i0, long i1, int pending, GrDrift *acc)
{
    GrStore *s = &sim->s;
    const double h = 0.5 * sim->dt, dt = sim->dt;
    const double gx = sim->gravity[0], gy = sim->gravity[1], gz = sim->gravity[2];
    const double exit_z = sim->exit_z;
    GrV4 *pos = s->pos, *vel = s->vel, *frc = s->frc, *omg = s->omg, *trq = s->trq;
    const float *ref = s->ref;
    double dmax = 0.0, vmax = 0.0;
    long exits = 0, esc = 0;
    int bad = 0;
    const double cx = sim->silo.center[0], cy = sim->silo.center[1];
    const double rim = sim->silo.orifice_radius;
    for (long i = i0; i < i1; i++) {
        GrV4 p = pos[i];
        if (GR_GONE(p))
            continue;
        GrV4 v = vel[i];
        GrV4 w = omg ? omg[i] : (GrV4){0, 0, 0, 0};
        if (pending) {
            GR_HALF_KICK(v, w, i);
            bad |= !grain_finite(p, v, w);
        }
        GR_HALF_KICK(v, w, i);
        vel[i] = v;
        const double v2 = v.x * v.x + v.y * v.y + v.z * v.z;
        vmax = v2 > vmax ? v2 : vmax;
        p.x += dt * v.x;
        p.y += dt * v.y;
        p.z += dt * v.z;
        frc[i] = (GrV4){0, 0, 0, 0};
        if (omg) {
            omg[i] = w;
            trq[i] = (GrV4){0, 0, 0, 0};
        }
        if (p.z < exit_z) {
            /* left through the orifice (else it went through the plate: an error) */
            double ex = p.x - cx, ey = p.y - cy, lim = rim + p.w;
            if (ex * ex + ey * ey > lim * lim)
                esc = i + 1 > esc ? i + 1 : esc;
            /* park it where nothing can touch it */
            p = (GrV4){0.0, 0.0, GR_PARK_Z, 0.0};
            vel[i] = (GrV4){0, 0, 0, v.w};
            exits++;
            pos[i] = p;
            continue;
        }
        pos[i] = p;
        double dx = p.x - ref[3 * i], dy = p.y - ref[3 * i + 1], dz = p.z - ref[3 * i + 2];
        double d2 = dx * dx + dy * dy + dz * dz;
        dmax = d2 > dmax ? d2 : dmax;
    }
    acc->dmax = dmax;
    acc->vmax = vmax;
    acc->exits = exits;
    acc->esc = esc;
    acc->bad = bad;
}

/* The error for a grain whose state is not finite after the last step. */
static GrStatus nonfinite_error(GrSim *sim, GrError *err)
{
    const GrStore *s = &sim->s;
    long g = -1;
    for (long i = 0; i < s->n && g < 0; i++)
        if (!grain_finite(s->pos[i], s->vel[i], s->omg ? s->omg[i] : (GrV4){0, 0, 0, 0}))
            g = i;
    return gr_error_set(err, GR_ERR_UNSTABLE, NULL,
                        "stage %s, step %ld, t = %.9g s: grain %lld has a non-finite position or "
                        "velocity (NaN or Inf); the time step is probably too large",
                        gr_stage_label(sim), sim->run.step, sim->run.time,
                        g >= 0 ? (long long)s->id[g] : -1LL);
}

static GrDrift drift_sum(const GrDrift *parts, int n)
{
    GrDrift a = {0};
    for (int k = 0; k < n; k++) {
        a.dmax = parts[k].dmax > a.dmax ? parts[k].dmax : a.dmax;
        a.vmax = parts[k].vmax > a.vmax ? parts[k].vmax : a.vmax;
        a.exits += parts[k].exits;
        a.esc = parts[k].esc > a.esc ? parts[k].esc : a.esc;
        a.bad |= parts[k].bad;
    }
    return a;
}

GrStatus gr_drift_done(GrSim *sim, const GrDrift *parts, int n, GrDrift *tot, GrError *err)
{
    GrDrift a = drift_sum(parts, n);
    *tot = a;
    if (a.bad)
        return nonfinite_error(sim, err);
    sim->last_d2 = a.dmax;
    sim->prev_v2 = isfinite(sim->last_v2) ? sim->last_v2 : a.vmax;
    sim->last_v2 = a.vmax;
    const double t_new = sim->run.time + sim->dt;
    for (long k = 0; k < a.exits && sim->nexits < sim->exits_cap; k++)
        sim->exit_time[sim->nexits++] = t_new;
    if (a.exits) {
        sim->run.discharged += a.exits;
        sim->run.last_exit_time = t_new;
    }
    return GR_OK;
}

GrStatus gr_integrate_first(GrSim *sim, double *max_disp2, double *piston_disp, long *escaped,
                            GrError *err)
{
    GrDrift acc[GR_MAX_OWNERS];
    const int nt = gr_owners(&sim->nb);
    const int pending = sim->kick_pending;
    const double tk = gr_wall_seconds();
#pragma omp parallel num_threads(nt) if (nt > 1)
    {
        const int t = omp_get_thread_num();
        long i0, i1;
        owned_range(sim, t, &i0, &i1);
        const double t0 = nt > 1 ? omp_get_wtime() : 0.0;
        gr_kick_drift(sim, i0, i1, pending, &acc[t]);
        if (nt > 1)
            sim->nb.busy[t] += omp_get_wtime() - t0;
    }
    sim->kick_pending = 0;
    GrDrift tot;
    GrStatus st;
    if (gr_domain_multi(&sim->dom)) {
        /* this rank's ranges, then every rank's in rank order, then the
         * grains that arrived since the rebuild (every rank moved them: no
         * list holds them yet, no force acts on them but gravity) */
        sim->dom.busy += gr_wall_seconds() - tk;
        GrDrift two[2];
        two[0] = drift_sum(acc, nt);
        gr_domain_drift(sim, &two[0]);
        long t0 = sim->dom.glist < sim->s.n ? sim->dom.glist : sim->s.n;
        gr_kick_drift(sim, t0, sim->s.n, pending, &two[1]);
        if (two[0].bad || two[1].bad)
            gr_domain_sync(sim, err); /* the grain named is the same on every rank */
        st = gr_drift_done(sim, two, 2, &tot, err);
    } else {
        st = gr_drift_done(sim, acc, nt, &tot, err);
    }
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

/* The second half kick of grains [i0, i1); non-zero when a state is not
 * finite. */
static int kick_range(GrSim *sim, long i0, long i1)
{
    GrStore *s = &sim->s;
    const double h = 0.5 * sim->dt;
    const double gx = sim->gravity[0], gy = sim->gravity[1], gz = sim->gravity[2];
    GrV4 *pos = s->pos, *vel = s->vel, *frc = s->frc, *omg = s->omg, *trq = s->trq;
    int bad = 0;
    for (long i = i0; i < i1; i++) {
        const GrV4 p = pos[i];
        if (GR_GONE(p))
            continue;
        GrV4 v = vel[i];
        GrV4 w = omg ? omg[i] : (GrV4){0, 0, 0, 0};
        GR_HALF_KICK(v, w, i);
        vel[i] = v;
        if (omg)
            omg[i] = w;
        bad |= !grain_finite(p, v, w);
    }
    return bad;
}

GrStatus gr_kick_flush_own(GrSim *sim, GrError *err)
{
    if (!sim->kick_pending)
        return GR_OK;
    const int nt = gr_owners(&sim->nb);
    int bad = 0;
#pragma omp parallel num_threads(nt) if (nt > 1) reduction(| : bad)
    {
        long i0, i1;
        owned_range(sim, omp_get_thread_num(), &i0, &i1);
        bad |= kick_range(sim, i0, i1);
    }
    sim->kick_pending = 0;
    if (gr_domain_multi(&sim->dom)) {
        /* the same error everywhere, naming a grain every rank knows */
        sim->dom.stale = 1;
        bad = gr_domain_status(sim, bad ? GR_ERR_UNSTABLE : GR_OK, NULL) != GR_OK;
        if (bad) {
            GrError ignored = {0};
            gr_domain_sync(sim, &ignored);
        }
    }
    return bad ? nonfinite_error(sim, err) : GR_OK;
}

GrStatus gr_kick_flush(GrSim *sim, GrError *err)
{
    /* whatever reads velocities reads the whole store: on several ranks
     * every rank's grains */
    GrStatus st = gr_kick_flush_own(sim, err);
    return st != GR_OK ? st : gr_domain_sync(sim, err);
}

/* The end of a step: the piston's second half kick now (its state is a few
 * numbers), the grains' left pending. */
GrStatus gr_integrate_second(GrSim *sim, GrError *err)
{
    if (sim->piston.active) {
        const double t_end = sim->run.time + sim->dt;
        gr_piston_kick(sim, t_end);
        GrStatus st = gr_piston_check(sim, sim->run.step + 1, t_end, err);
        if (st != GR_OK)
            return st;
    }
    sim->kick_pending = 1;
    return GR_OK;
}

/* Sums in fixed blocks, so the value does not depend on the thread count. */
double gr_kinetic_energy(const GrSim *sim)
{
    const GrStore *s = &sim->s;
    double e = 0.0;
    for (long i = 0; i < s->n; i++) {
        if (GR_GONE(s->pos[i]))
            continue;
        const GrV4 v = s->vel[i];
        e += 0.5 * (v.x * v.x + v.y * v.y + v.z * v.z) / v.w;
        if (s->omg) {
            const GrV4 w = s->omg[i];
            e += 0.5 * (w.x * w.x + w.y * w.y + w.z * w.z) / w.w;
        }
    }
    return e;
}

void gr_count_range(const GrSim *sim, long i0, long i1, long count[2])
{
    const GrStore *s = &sim->s;
    const double zb = sim->base_wall >= 0 ? sim->silo.base_z : -INFINITY;
    for (long i = i0; i < i1; i++) {
        const int live = !GR_GONE(s->pos[i]);
        count[0] += live;
        count[1] += live && s->pos[i].z > zb;
    }
}

/* Grains still in the scene (not parked) and, of those, above the base
 * plane: one pass for both. in_silo may be NULL. */
long gr_count_grains(const GrSim *sim, long *in_silo)
{
    long c[2] = {0, 0};
    gr_count_range(sim, 0, sim->s.n, c);
    if (in_silo)
        *in_silo = c[1];
    return c[0];
}

long gr_grains_in_silo(const GrSim *sim)
{
    long in;
    gr_count_grains(sim, &in);
    return in;
}
