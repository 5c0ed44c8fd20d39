/* The force pass: grain-grain pairs and grain-wall contacts, slab by slab.
 *
 * Even slabs run in parallel, then odd ones (see sim_internal.h): no atomics,
 * no per-thread force copies, and the order of every sum is fixed by the
 * grains alone, so the result is the same for any thread count. A slab also
 * does the wall contacts of its own grains. The loop is instantiated twice:
 * with rotation and friction, and frictionless (normal forces only, no
 * history, no torques), so a scene that needs no rotation pays for none. */
#include <math.h>
#include <string.h>

#include "contact.h"
#include "sim_internal.h"

typedef struct SlabStat {
    double max_overlap;
    long max_grain;
    long contacts;
    char pad[40]; /* one cache line per slab */
} SlabStat;

static inline __attribute__((always_inline)) void slab_forces(GrSim *sim, int k, const int rot,
                                                              const int vir, SlabStat *st)
{
    GrStore *s = &sim->s;
    GrNeigh *nb = &sim->nb;
    const GrV4 *pos = s->pos;
    const GrV4 *vel = s->vel;
    const GrV4 *omg = s->omg;
    GrV4 *frc = s->frc;
    GrV4 *trq = s->trq;
    const int32_t *mat = s->mat;
    const double dt = sim->dt;
    const int mono = sim->mono;
    const double mono_rstar = sim->mono_rstar, mono_mstar = sim->mono_mstar;
    double maxov = 0.0;
    long maxg = -1, ncont = 0;

    for (long i = nb->slab_start[k]; i < nb->slab_start[k + 1]; i++) {
        const GrV4 pi = pos[i];
        const GrV4 vi = vel[i];
        double fi[4] = {0, 0, 0, 0}, ti[3] = {0, 0, 0};
        const int mi = mat[i];
        double wi[3] = {0, 0, 0};
        if (rot) {
            wi[0] = omg[i].x;
            wi[1] = omg[i].y;
            wi[2] = omg[i].z;
        }
        for (int32_t p = nb->start[i]; p < nb->start[i + 1]; p++) {
            const int32_t j = nb->j[p];
            const GrV4 pj = pos[j];
            double dx = pi.x - pj.x, dy = pi.y - pj.y, dz = pi.z - pj.z;
            double d2 = dx * dx + dy * dy + dz * dz;
            double rsum = pi.w + pj.w;
            double *xi = rot ? &nb->xi[3 * (long)p] : NULL;
            if (d2 >= rsum * rsum) {
                if (rot && (xi[0] != 0.0 || xi[1] != 0.0 || xi[2] != 0.0))
                    xi[0] = xi[1] = xi[2] = 0.0;
                continue;
            }
            double dist = sqrt(d2);
            double inv = 1.0 / dist;
            double n[3] = {dx * inv, dy * inv, dz * inv};
            double delta = rsum - dist;
            if (delta > maxov) {
                maxov = delta;
                maxg = i;
            }
            ncont++;
            const GrV4 vj = vel[j];
            double vr[3] = {vi.x - vj.x, vi.y - vj.y, vi.z - vj.z};
            double rstar, mstar;
            if (mono) { /* one size and density: no divisions */
                rstar = mono_rstar;
                mstar = mono_mstar;
            } else {
                rstar = pi.w * pj.w / rsum;
                mstar = 1.0 / (vi.w + vj.w);
            }
            double ci = pi.w - 0.5 * delta, cj = pj.w - 0.5 * delta;
            GrContactOut o;
            const GrPairCoef *c = &sim->coef[mi][mat[j]];
            if (rot) {
                double wj[3] = {omg[j].x, omg[j].y, omg[j].z};
                gr_contact(c, rstar, mstar, delta, n, vr, ci, cj, wi, wj, xi, dt, &o);
                ti[0] += o.ti[0];
                ti[1] += o.ti[1];
                ti[2] += o.ti[2];
                trq[j].x += o.tj[0];
                trq[j].y += o.tj[1];
                trq[j].z += o.tj[2];
            } else {
                gr_contact(c, rstar, mstar, delta, n, vr, ci, cj, NULL, NULL, NULL, dt, &o);
            }
            fi[0] += o.f[0];
            fi[1] += o.f[1];
            fi[2] += o.f[2];
            frc[j].x -= o.f[0];
            frc[j].y -= o.f[1];
            frc[j].z -= o.f[2];
            if (vir) {
                fi[3] += ci * o.fn;
                frc[j].w += cj * o.fn;
            }
        }
        frc[i].x += fi[0];
        frc[i].y += fi[1];
        frc[i].z += fi[2];
        frc[i].w += fi[3];
        if (rot) {
            trq[i].x += ti[0];
            trq[i].y += ti[1];
            trq[i].z += ti[2];
        }
    }

    /* wall contacts of this slab's grains */
    for (long h = nb->slab_hit_start[k]; h < nb->slab_hit_start[k + 1]; h++) {
        GrWallHit *hit = &nb->hits[h];
        long i = hit->grain;
        const GrV4 pi = pos[i];
        double n[3], vw[3];
        double delta = gr_wall_contact(sim, hit->wall, &pi, n, vw);
        if (delta <= 0.0) {
            hit->xi[0] = hit->xi[1] = hit->xi[2] = 0.0;
            hit->f[0] = hit->f[1] = hit->f[2] = 0.0;
            continue;
        }
        /* a wall is deformable too (its own material) but has no radius: R* = R */
        if (delta > maxov) {
            maxov = delta;
            maxg = i;
        }
        const GrV4 vi = vel[i];
        double vr[3] = {vi.x - vw[0], vi.y - vw[1], vi.z - vw[2]};
        double ci = pi.w - 0.5 * delta;
        const GrPairCoef *c = &sim->coef[mat[i]][sim->scene.walls[hit->wall].material];
        GrContactOut o;
        if (rot) {
            double wi[3] = {omg[i].x, omg[i].y, omg[i].z};
            gr_contact(c, pi.w, 1.0 / vi.w, delta, n, vr, ci, 0.0, wi, NULL, hit->xi, dt, &o);
            trq[i].x += o.ti[0];
            trq[i].y += o.ti[1];
            trq[i].z += o.ti[2];
        } else {
            gr_contact(c, pi.w, 1.0 / vi.w, delta, n, vr, ci, 0.0, NULL, NULL, NULL, dt, &o);
        }
        frc[i].x += o.f[0];
        frc[i].y += o.f[1];
        frc[i].z += o.f[2];
        if (vir)
            frc[i].w += ci * o.fn;
        hit->f[0] = -o.f[0];
        hit->f[1] = -o.f[1];
        hit->f[2] = -o.f[2];
    }
    st->max_overlap = maxov;
    st->max_grain = maxg;
    st->contacts = ncont;
}

static inline __attribute__((always_inline)) void run_slabs(GrSim *sim, const int rot,
                                                            const int vir, SlabStat *st)
{
    int ns = sim->nb.nslab;
    int nt = sim->threads;
    if (ns == 1) {
        slab_forces(sim, 0, rot, vir, &st[0]);
        return;
    }
#pragma omp parallel num_threads(nt)
    {
        for (int phase = 0; phase < 2; phase++) {
#pragma omp for schedule(dynamic, 1)
            for (int k = phase; k < ns; k += 2)
                slab_forces(sim, k, rot, vir, &st[k]);
            /* the implicit barrier of the loop separates the two colours */
        }
    }
}

void gr_forces(GrSim *sim)
{
    SlabStat st[130];
    const int rot = sim->rotation;
    const int vir = sim->want_virial;
    if (rot && vir)
        run_slabs(sim, 1, 1, st);
    else if (rot)
        run_slabs(sim, 1, 0, st);
    else if (vir)
        run_slabs(sim, 0, 1, st);
    else
        run_slabs(sim, 0, 0, st);

    /* reductions in slab order: deterministic */
    double maxov = 0.0;
    long maxg = -1, ncont = 0;
    for (int k = 0; k < sim->nb.nslab; k++) {
        if (st[k].max_overlap > maxov) {
            maxov = st[k].max_overlap;
            maxg = st[k].max_grain;
        }
        ncont += st[k].contacts;
    }
    sim->max_overlap = maxov;
    sim->max_overlap_grain = maxg;
    sim->contacts = ncont;
    memset(sim->wall_force, 0, sizeof sim->wall_force);
    const GrNeigh *nb = &sim->nb;
    for (long h = 0; h < nb->nhits; h++) {
        const GrWallHit *hit = &nb->hits[h];
        sim->wall_force[hit->wall][0] += hit->f[0];
        sim->wall_force[hit->wall][1] += hit->f[1];
        sim->wall_force[hit->wall][2] += hit->f[2];
    }
    if (sim->piston.active)
        sim->piston.f = sim->wall_force[sim->piston.wall][2]; /* upward push of the grains */
}
