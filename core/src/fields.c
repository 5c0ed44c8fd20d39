/* Measurements for the observer: the azimuthally averaged (r, z) fields of a
 * snapshot, the packing as the discharge starts, and full particle snapshots.
 * Computed only when the scene asks for them. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "granary/measure.h"
#include "sim_internal.h"

/* The column height of a packing without a piston: the mean height of its free
 * surface. The cross-section is cut into square cells of side 2d (those whose
 * centre lies within Rs - d); a cell's surface is the top of its highest grain
 * (z + r), and h is their mean over the cells holding grains, less the base.
 * The highest grain of a cell sits about a quarter of a diameter above the
 * surface a density profile would put at half the bulk value, an error of
 * d / (4 h): 0.3% for a column of 80 grains. */
static double free_surface_height(const GrSim *sim)
{
    const GrStore *s = &sim->s;
    const GrSiloInfo *si = &sim->silo;
    double a = 2.0 * si->grain_diameter, rs = si->silo_radius;
    int m = (int)ceil(rs / a);
    int side = 2 * m;
    double *top = malloc((size_t)side * (size_t)side * sizeof *top);
    if (!top)
        return NAN;
    for (int k = 0; k < side * side; k++)
        top[k] = -INFINITY;
    for (long i = 0; i < s->n; i++) {
        const GrV4 p = s->pos[i];
        if (GR_GONE(p) || p.z <= si->base_z)
            continue;
        int cx = (int)floor((p.x - si->center[0]) / a) + m;
        int cy = (int)floor((p.y - si->center[1]) / a) + m;
        if (cx < 0 || cy < 0 || cx >= side || cy >= side)
            continue;
        double *t = &top[cy * side + cx];
        if (p.z + p.w > *t)
            *t = p.z + p.w;
    }
    double sum = 0.0;
    long cells = 0;
    double lim = rs - 0.5 * a;
    for (int cy = 0; cy < side; cy++)
        for (int cx = 0; cx < side; cx++) {
            double x = (cx - m + 0.5) * a, y = (cy - m + 0.5) * a;
            double t = top[cy * side + cx];
            if (x * x + y * y > lim * lim || t == -INFINITY)
                continue;
            sum += t;
            cells++;
        }
    free(top);
    return cells ? sum / (double)cells - si->base_z : NAN;
}

/* The packing as the paper measures it, once, on the settled grains before the
 * piston is laid or the plug removed: the column height h (the mean free
 * surface, or the piston's face when the piston stood there from the start),
 * the bulk density rho_b = M / (pi Rs^2 h) of the grains in the silo, W_D =
 * 2 pi Rs^3 rho_b, and Beverloo's Q_B from that rho_b and the scene's gravity. */
GrPackingInfo gr_packing_measure(const GrSim *sim)
{
    GrPackingInfo pk = {0};
    if (!sim->silo.has_silo)
        return pk;
    const GrStore *s = &sim->s;
    const GrSiloInfo *si = &sim->silo;
    double zb = si->base_z, rs = si->silo_radius;
    double area = M_PI * rs * rs;
    double vol = 0.0, mass = 0.0;
    long n = 0;
    for (long i = 0; i < s->n; i++) {
        const GrV4 p = s->pos[i];
        if (GR_GONE(p) || p.z <= zb)
            continue;
        n++;
        vol += 4.0 / 3.0 * M_PI * p.w * p.w * p.w;
        mass += 1.0 / s->vel[i].w;
    }
    pk.grains = n;
    if (n == 0)
        return pk;
    double h = sim->piston.active ? sim->piston.z - zb : free_surface_height(sim);
    if (!(h > 0.0))
        return pk;
    pk.fill_height = h;
    pk.bulk_density = mass / (area * h);
    pk.solid_fraction = vol / (area * h);
    pk.w_d = 2.0 * M_PI * rs * rs * rs * pk.bulk_density;
    double g = sqrt(sim->gravity[0] * sim->gravity[0] + sim->gravity[1] * sim->gravity[1] +
                    sim->gravity[2] * sim->gravity[2]);
    pk.beverloo_rate =
        gr_beverloo_rate(pk.bulk_density, g, 2.0 * si->orifice_radius, si->grain_diameter,
                         sim->scene.outputs.beverloo_c, sim->scene.outputs.beverloo_k, mass / n);
    return pk;
}

/* The field snapshot of the store's grains into snap (the buffers made at
 * the first). */
static GrStatus field_snapshot(GrSim *sim, GrFieldSnapshot *out, GrError *err)
{
    const GrStore *s = &sim->s;
    int nr = (int)sim->run.fields_nr, nz = (int)sim->run.fields_nz;
    long nb = (long)nr * nz;
    if (!sim->field_buf) { /* both or neither: a failure leaves none half made */
        float *fb = malloc((size_t)nb * 5 * sizeof *fb);
        double *sb = malloc((size_t)nb * 5 * sizeof *sb);
        if (!fb || !sb) {
            free(fb);
            free(sb);
            return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the field snapshot");
        }
        sim->field_buf = fb;
        sim->snap_buf = sb;
    }
    double *acc = sim->snap_buf; /* count, vz, vr, volume, virial */
    memset(acc, 0, (size_t)nb * 5 * sizeof *acc);
    double b = sim->scene.outputs.bin_size, z0 = sim->run.fields_z0;
    double cx = sim->silo.center[0], cy = sim->silo.center[1];
    long in_silo = 0;
    for (long i = 0; i < s->n; i++) {
        const GrV4 p = s->pos[i];
        if (GR_GONE(p) || p.z <= sim->silo.base_z)
            continue;
        in_silo++;
        double dx = p.x - cx, dy = p.y - cy;
        double rho = sqrt(dx * dx + dy * dy);
        int ir = (int)(rho / b), iz = (int)floor((p.z - z0) / b);
        if (ir < 0 || ir >= nr || iz < 0 || iz >= nz)
            continue;
        const GrV4 v = s->vel[i];
        double vr = rho > 0 ? (dx * v.x + dy * v.y) / rho : 0.0;
        double *a = &acc[5 * ((long)iz * nr + ir)];
        a[0] += 1.0;
        a[1] += v.z;
        a[2] += vr;
        a[3] += 4.0 / 3.0 * M_PI * p.w * p.w * p.w;
        a[4] += s->frc[i].w;
    }
    float *count = sim->field_buf, *vz = count + nb, *vr = vz + nb, *den = vr + nb, *pr = den + nb;
    for (int iz = 0; iz < nz; iz++)
        for (int ir = 0; ir < nr; ir++) {
            long k = (long)iz * nr + ir;
            const double *a = &acc[5 * k];
            double vbin = M_PI * ((ir + 1.0) * (ir + 1.0) - (double)ir * ir) * b * b * b;
            count[k] = (float)a[0];
            vz[k] = a[0] > 0 ? (float)(a[1] / a[0]) : 0.0f;
            vr[k] = a[0] > 0 ? (float)(a[2] / a[0]) : 0.0f;
            den[k] = (float)(a[3] / vbin);
            pr[k] = (float)(a[4] / (3.0 * vbin));
        }
    *out = (GrFieldSnapshot){.step = sim->run.step,
                             .time = sim->run.time,
                             .grains_in_silo = in_silo,
                             .nr = nr,
                             .nz = nz,
                             .bin_size = b,
                             .z0 = z0,
                             .count = count,
                             .vz = vz,
                             .vr = vr,
                             .density = den,
                             .pressure = pr};
    return GR_OK;
}

/* On several ranks rank 0 alone computes a snapshot, from its own records
 * and those gathered onto it; the others take part in its callback's answer
 * (the observer runs on rank 0), and in its error when it has one. */
GrStatus gr_fields_emit(GrSim *sim, const GrObserver *obs, GrError *err)
{
    if (!obs || !obs->on_field || !sim->silo.has_silo)
        return GR_OK;
    GrStatus fs = gr_kick_flush_own(sim, err);
    if (fs != GR_OK)
        return fs;
    if (sim->run.fields_nr <= 0 || sim->run.fields_nz <= 0)
        return GR_OK;
    gr_domain_gather_root(sim, GR_GATHER_POS | GR_GATHER_VEL | GR_GATHER_FRC);
    GrFieldSnapshot snap = {.step = sim->run.step, .time = sim->run.time};
    fs = gr_domain_is_root(sim) ? field_snapshot(sim, &snap, err) : GR_OK;
    fs = gr_domain_status(sim, fs, err);
    if (fs != GR_OK)
        return fs;
    gr_error_clear(err);
    return gr_observer_said(obs->on_field(obs->user, &snap, err), err);
}

/* The particle snapshot of the store's grains into snap. */
static GrStatus particle_snapshot(GrSim *sim, GrParticleSnapshot *out, GrError *err)
{
    const GrStore *s = &sim->s;
    long cap = s->cap;
    if (!sim->snap_id) { /* both or neither */
        int64_t *id = malloc((size_t)cap * sizeof *id);
        double *buf = malloc((size_t)cap * 10 * sizeof *buf);
        if (!id || !buf) {
            free(id);
            free(buf);
            return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate particle snapshots");
        }
        sim->snap_id = id;
        sim->particle_buf = buf;
    }
    double *x = sim->particle_buf, *v = x + 3 * cap, *w = v + 3 * cap, *r = w + 3 * cap;
    long n = 0;
    for (long i = 0; i < s->n; i++) {
        const GrV4 p = s->pos[i];
        if (GR_GONE(p))
            continue;
        sim->snap_id[n] = s->id[i];
        x[3 * n] = p.x;
        x[3 * n + 1] = p.y;
        x[3 * n + 2] = p.z;
        v[3 * n] = s->vel[i].x;
        v[3 * n + 1] = s->vel[i].y;
        v[3 * n + 2] = s->vel[i].z;
        if (s->omg) {
            w[3 * n] = s->omg[i].x;
            w[3 * n + 1] = s->omg[i].y;
            w[3 * n + 2] = s->omg[i].z;
        }
        r[n] = p.w;
        n++;
    }
    *out = (GrParticleSnapshot){.step = sim->run.step,
                                .time = sim->run.time,
                                .n = n,
                                .id = sim->snap_id,
                                .position = x,
                                .velocity = v,
                                .angular_velocity = s->omg ? w : NULL,
                                .radius = r};
    return GR_OK;
}

/* As gr_fields_emit: rank 0 alone computes it, from the records gathered
 * onto it. */
GrStatus gr_particles_emit(GrSim *sim, const GrObserver *obs, GrError *err)
{
    if (!obs || !obs->on_particles)
        return GR_OK;
    GrStatus fs = gr_kick_flush_own(sim, err);
    if (fs != GR_OK)
        return fs;
    gr_domain_gather_root(sim, GR_GATHER_POS | GR_GATHER_VEL | GR_GATHER_OMG | GR_GATHER_ID);
    GrParticleSnapshot snap = {.step = sim->run.step, .time = sim->run.time};
    fs = gr_domain_is_root(sim) ? particle_snapshot(sim, &snap, err) : GR_OK;
    fs = gr_domain_status(sim, fs, err);
    if (fs != GR_OK)
        return fs;
    gr_error_clear(err);
    return gr_observer_said(obs->on_particles(obs->user, &snap, err), err);
}
