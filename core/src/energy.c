/* The energy guard: what tells a numerical blow-up from a violent but
 * physical state. The contact law only dissipates, gravity and a piston only
 * turn potential energy into motion, so between two points where nothing
 * adds energy (a stage's start, a fill batch, the piston's weight ramp) the
 * kinetic energy can never exceed
 *
 *     K_ref + U_ref + (P_ref - P_now)
 *
 * (K kinetic, U the elastic energy stored in the contacts, P the potential
 * energy in gravity, of the grains and the piston). An integration that runs
 * away creates energy: its kinetic energy soon exceeds that bound, whatever
 * the overlaps. A heavy piston resting on the last grains, or landing on
 * them, can compress contacts far past any fixed overlap limit and still
 * respects it. Velocity Verlet's energy error is bounded and small against
 * the bound, so the run stops only when the kinetic energy is more than twice
 * what the balance allows. */
#include <math.h>

#include "sim_internal.h"

/* Kinetic and gravitational potential energy of grains [i0, i1). */
static void grains_energy(const GrSim *sim, long i0, long i1, double *kin, double *pot)
{
    const GrStore *s = &sim->s;
    const double *g = sim->gravity;
    double k = 0.0, p = 0.0;
    for (long i = i0; i < i1; i++) {
        const GrV4 x = s->pos[i];
        if (GR_GONE(x))
            continue;
        const GrV4 v = s->vel[i];
        double m = 1.0 / v.w;
        k += 0.5 * m * (v.x * v.x + v.y * v.y + v.z * v.z);
        if (s->omg) {
            const GrV4 w = s->omg[i];
            k += 0.5 * (w.x * w.x + w.y * w.y + w.z * w.z) / w.w;
        }
        p -= m * (g[0] * x.x + g[1] * x.y + g[2] * x.z);
    }
    *kin = k;
    *pot = p;
}

/* Kinetic and gravitational potential energy of the grains, summed per slab
 * in slab order, then the grains that arrived since the last rebuild: on
 * several ranks each rank sums its own slabs (no gather of the store), every
 * rank the arrivals, which every rank holds alike. */
static void grains_motion(GrSim *sim, double *kin, double *pot)
{
    const GrNeigh *nb = &sim->nb;
    double pk[GR_MAX_SLABS], pp[GR_MAX_SLABS];
    const int ns = nb->rebuilds > 0 ? nb->nslab : 0;
    for (int k = 0; k < ns; k++) {
        pk[k] = pp[k] = 0.0;
        if (gr_domain_own_slab(sim, k))
            grains_energy(sim, nb->slab_start[k], nb->slab_start[k + 1], &pk[k], &pp[k]);
    }
    double k = 0.0, p = 0.0;
    if (ns > 0) {
        k = gr_domain_sum_slabs(sim, pk);
        p = gr_domain_sum_slabs(sim, pp);
    }
    double ka, pa;
    grains_energy(sim, gr_domain_arrivals(sim), sim->s.n, &ka, &pa);
    *kin = k + ka;
    *pot = p + pa;
}

double gr_energy_kinetic(GrSim *sim)
{
    double k, p;
    grains_motion(sim, &k, &p);
    return k;
}

/* The grains' and the piston's kinetic energy; potential energy in gravity
 * (-m g . x; the piston's with the weight it has at time t). */
static void motion_energy(GrSim *sim, double *kin, double *pot)
{
    double k, p;
    grains_motion(sim, &k, &p);
    if (sim->piston.active) {
        k += gr_piston_kinetic_energy(sim);
        p -= gr_piston_potential_energy(sim, sim->run.time);
    }
    *kin = k;
    *pot = p;
}

/* Hertz's stored energy (8/15) Y* sqrt(R*) delta^(5/2) and the tangential
 * spring's (1/2) k_t |xi|^2 of one contact. */
static double contact_energy(const GrPairCoef *c, double rstar, double delta, const double *xi)
{
    double root = sqrt(rstar * delta);
    double e = 8.0 / 15.0 * c->ystar * root * delta;
    double kt = 8.0 * c->gstar * root;
    return e + 0.5 * kt * (xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
}

/* Elastic energy in the grain-grain and grain-wall contacts of slab k, from
 * the neighbour list and the wall hits as the last force pass left them. */
static double slab_stored_energy(const GrSim *sim, int k)
{
    const GrStore *s = &sim->s;
    const GrNeigh *nb = &sim->nb;
    double u = 0.0;
    for (long i = nb->slab_start[k]; nb->start && i < nb->slab_start[k + 1]; i++) {
        const GrV4 a = s->pos[i];
        if (GR_GONE(a))
            continue;
        for (int32_t p = nb->start[i]; p < nb->start[i + 1]; p++) {
            const GrV4 b = s->pos[nb->j[p]];
            if (GR_GONE(b))
                continue;
            double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
            double delta = a.w + b.w - sqrt(dx * dx + dy * dy + dz * dz);
            if (!(delta > 0.0))
                continue;
            static const double none[3] = {0, 0, 0};
            const double *xi = sim->rotation && nb->xi ? &nb->xi[3 * p] : none;
            u += contact_energy(&sim->coef[s->mat[i]][s->mat[nb->j[p]]], a.w * b.w / (a.w + b.w),
                                delta, xi);
        }
    }
    for (long h = nb->slab_hit_start[k]; h < nb->slab_hit_start[k + 1]; h++) {
        const GrWallHit *hit = &nb->hits[h];
        const GrV4 p = s->pos[hit->grain];
        if (GR_GONE(p))
            continue;
        double n[3], vw[3] = {0, 0, 0};
        double delta = gr_wall_contact(sim, hit->wall, &p, n, vw);
        if (!(delta > 0.0))
            continue;
        const GrWall *w = &sim->scene.walls[hit->wall];
        u += contact_energy(&sim->coef[s->mat[hit->grain]][w->material], p.w, delta, hit->xi);
    }
    return u;
}

/* The stored energy of every slab, summed in slab order (on several ranks
 * each rank's own slabs, gathered: the same sum on any rank count). */
static double stored_energy(GrSim *sim)
{
    const GrNeigh *nb = &sim->nb;
    if (nb->rebuilds == 0) /* (no list yet: on every rank alike) */
        return 0.0;
    double part[GR_MAX_SLABS];
    for (int k = 0; k < nb->nslab; k++)
        part[k] = gr_domain_own_slab(sim, k) ? slab_stored_energy(sim, k) : 0.0;
    return gr_domain_sum_slabs(sim, part);
}

void gr_energy_reset(GrSim *sim)
{
    double k, p;
    motion_energy(sim, &k, &p);
    GrRun *run = &sim->run;
    run->energy_bound = k + p + stored_energy(sim);
    /* a floor for a scene at rest: a millionth of each grain's weight over
     * its diameter */
    double g = sqrt(sim->gravity[0] * sim->gravity[0] + sim->gravity[1] * sim->gravity[1] +
                    sim->gravity[2] * sim->gravity[2]);
    long n = gr_domain_count_grains(sim, NULL);
    run->energy_floor = 1e-6 * (double)(n > 0 ? n : 1) * sim->silo.grain_mass * g *
                        (sim->silo.grain_diameter > 0 ? sim->silo.grain_diameter : sim->rmax);
    if (!(run->energy_floor > 0.0))
        run->energy_floor = 1e-30;
}

GrStatus gr_energy_check(GrSim *sim, GrError *err)
{
    double k, p;
    motion_energy(sim, &k, &p);
    const GrRun *run = &sim->run;
    double allowed = run->energy_bound - p; /* K_ref + U_ref + P_ref - P_now */
    if (isfinite(k) && k <= 2.0 * allowed + run->energy_floor)
        return GR_OK;
    GrError ignored = {0};
    gr_domain_sync(sim, &ignored); /* (on several ranks: the fastest grain's id) */
    const GrStore *s = &sim->s;
    long fast = -1;
    double v2max = -1.0;
    for (long i = 0; i < s->n; i++) {
        if (GR_GONE(s->pos[i]))
            continue;
        const GrV4 v = s->vel[i];
        double v2 = v.x * v.x + v.y * v.y + v.z * v.z;
        if (v2 > v2max) {
            v2max = v2;
            fast = i;
        }
    }
    return gr_error_set(err, GR_ERR_UNSTABLE, NULL,
                        "stage %s, step %ld, t = %.9g s: the kinetic energy (%.4g J) is more "
                        "than twice what the energy balance since the last reference allows "
                        "(%.4g J): the integration creates energy, a numerical blow-up (the "
                        "time step is too large for these contacts); fastest grain %lld at "
                        "%.4g m/s",
                        gr_stage_label(sim), sim->run.step, sim->run.time, k, allowed,
                        fast >= 0 ? (long long)s->id[fast] : -1LL, sqrt(v2max > 0 ? v2max : 0));
}
