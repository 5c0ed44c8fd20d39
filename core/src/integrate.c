/* Velocity Verlet for grains and the piston, as LIGGGHTS' fix nve/sphere:
 * half kick, drift, (rebuild, forces), half kick. Gravity enters at the kicks
 * instead of being added to every force. Grains that fell exit_depth below the
 * base leave the scene here (parked, compacted out at the next rebuild). */
#include <math.h>
#include <stddef.h>

#include "sim_internal.h"

/* Laying the piston on: its weight grows linearly over the ramp, as a hand
 * lowering it onto the grains would, instead of a drop whose impact on a
 * rough free surface drives the top contacts deep. */
double gr_piston_weight_factor(const GrSim *sim, double t)
{
    const GrPiston *p = &sim->piston;
    if (p->ramp <= 0.0)
        return 1.0;
    double f = (t - p->t_laid) / p->ramp;
    return f < 0.0 ? 0.0 : (f > 1.0 ? 1.0 : f);
}

void gr_integrate_first(GrSim *sim, double *max_disp2, double *piston_disp, long *escaped)
{
    GrStore *s = &sim->s;
    const long n = s->n;
    const double h = 0.5 * sim->dt, dt = sim->dt;
    const double gx = sim->gravity[0], gy = sim->gravity[1], gz = sim->gravity[2];
    const double exit_z = sim->exit_z;
    GrV4 *pos = s->pos, *vel = s->vel, *frc = s->frc, *omg = s->omg, *trq = s->trq;
    const float *ref = s->ref;
    double dmax = 0.0;
    long exits = 0, esc = 0;
    const double cx = sim->silo.center[0], cy = sim->silo.center[1];
    const double rim = sim->silo.orifice_radius;
    int nt = sim->threads;
#pragma omp parallel for schedule(static) num_threads(nt) if (n > 4096) reduction(max : dmax)   \
    reduction(+ : exits) reduction(max : esc)
    for (long i = 0; i < n; i++) {
        if (GR_GONE(pos[i]))
            continue;
        GrV4 v = vel[i];
        v.x += h * (frc[i].x * v.w + gx);
        v.y += h * (frc[i].y * v.w + gy);
        v.z += h * (frc[i].z * v.w + gz);
        vel[i] = v;
        GrV4 p = pos[i];
        p.x += dt * v.x;
        p.y += dt * v.y;
        p.z += dt * v.z;
        frc[i] = (GrV4){0, 0, 0, 0};
        if (omg) {
            GrV4 w = omg[i];
            w.x += h * trq[i].x * w.w;
            w.y += h * trq[i].y * w.w;
            w.z += h * trq[i].z * w.w;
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
    *max_disp2 = dmax;
    *escaped = esc - 1;
    double t_new = sim->run.time + dt;
    for (long k = 0; k < exits && sim->nexits < sim->exits_cap; k++)
        sim->exit_time[sim->nexits++] = t_new;
    if (exits) {
        sim->run.discharged += exits;
        sim->run.last_exit_time = t_new;
    }

    GrPiston *pp = &sim->piston;
    *piston_disp = 0.0;
    if (pp->active) {
        pp->v += h * (pp->f / pp->mass + gz * gr_piston_weight_factor(sim, sim->run.time));
        pp->z += dt * pp->v;
        *piston_disp = fabs(pp->z - pp->z_ref);
    }
}

GrStatus gr_integrate_second(GrSim *sim, GrError *err)
{
    GrStore *s = &sim->s;
    const long n = s->n;
    const double h = 0.5 * sim->dt;
    const double gx = sim->gravity[0], gy = sim->gravity[1], gz = sim->gravity[2];
    GrV4 *pos = s->pos, *vel = s->vel, *frc = s->frc, *omg = s->omg, *trq = s->trq;
    int bad = 0;
    int nt = sim->threads;
#pragma omp parallel for schedule(static) num_threads(nt) if (n > 4096) reduction(| : bad)
    for (long i = 0; i < n; i++) {
        if (GR_GONE(pos[i]))
            continue;
        GrV4 v = vel[i];
        v.x += h * (frc[i].x * v.w + gx);
        v.y += h * (frc[i].y * v.w + gy);
        v.z += h * (frc[i].z * v.w + gz);
        vel[i] = v;
        double sum = v.x + v.y + v.z + pos[i].x + pos[i].y + pos[i].z;
        if (omg) {
            GrV4 w = omg[i];
            w.x += h * trq[i].x * w.w;
            w.y += h * trq[i].y * w.w;
            w.z += h * trq[i].z * w.w;
            omg[i] = w;
            sum += w.x + w.y + w.z;
        }
        bad |= !isfinite(sum);
    }
    GrPiston *pp = &sim->piston;
    if (pp->active) {
        pp->v +=
            h * (pp->f / pp->mass + gz * gr_piston_weight_factor(sim, sim->run.time + sim->dt));
        if (!isfinite(pp->v) || !isfinite(pp->z))
            return gr_error_set(err, GR_ERR_UNSTABLE, NULL,
                                "stage %s, step %ld, t = %.9g s: the piston's state is not finite",
                                gr_stage_label(sim), sim->run.step + 1, sim->run.time + sim->dt);
    }
    if (bad) {
        for (long i = 0; i < n; i++) {
            double sum = vel[i].x + vel[i].y + vel[i].z + pos[i].x + pos[i].y + pos[i].z;
            if (omg)
                sum += omg[i].x + omg[i].y + omg[i].z;
            if (!isfinite(sum))
                return gr_error_set(
                    err, GR_ERR_UNSTABLE, NULL,
                    "stage %s, step %ld, t = %.9g s: grain %lld has a non-finite position or "
                    "velocity (NaN or Inf); the time step is probably too large",
                    gr_stage_label(sim), sim->run.step + 1, sim->run.time + sim->dt,
                    (long long)s->id[i]);
        }
    }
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

/* Grains still in the scene (not parked) and, of those, above the base
 * plane: one pass for both. in_silo may be NULL. */
long gr_count_grains(const GrSim *sim, long *in_silo)
{
    const GrStore *s = &sim->s;
    long active = 0, above = 0;
    double zb = sim->base_wall >= 0 ? sim->silo.base_z : -INFINITY;
    for (long i = 0; i < s->n; i++) {
        int live = !GR_GONE(s->pos[i]);
        active += live;
        above += live && s->pos[i].z > zb;
    }
    if (in_silo)
        *in_silo = above;
    return active;
}

long gr_grains_in_silo(const GrSim *sim)
{
    long in;
    gr_count_grains(sim, &in);
    return in;
}
