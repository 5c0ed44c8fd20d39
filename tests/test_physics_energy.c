/* Energy conservation of the integrator: a dozen elastic (e = 1), frictionless
 * grains bouncing in a closed box of six planes under gravity for many
 * collisions. Total energy = kinetic + potential + the Hertz elastic energy
 * stored in the active contacts, reconstructed from the overlaps. Velocity
 * Verlet is second order: halving dt must shrink the energy error about 4x. */
#include "check.h"
#include "physics_util.h"

#define L 0.005    /* box side (m) */
#define T_RUN 0.08 /* s: several hundred collisions */
#define NG 12

static double energy(const GrSim *sim, double m, double ystar)
{
    const double r = PU_D / 2;
    long n = gr_sim_grain_count(sim);
    double e = gr_sim_kinetic_energy(sim);
    GrGrain g[NG];
    for (long i = 0; i < n && i < NG; i++) {
        g[i] = gr_sim_grain(sim, i);
        e += m * PU_G * g[i].x[2];
        for (int k = 0; k < 3; k++) {
            e += pu_hertz_energy(ystar, r, r - g[i].x[k]);       /* wall at 0 */
            e += pu_hertz_energy(ystar, r, r - (L - g[i].x[k])); /* wall at L */
        }
        for (long j = 0; j < i; j++) {
            double dx[3] = {g[i].x[0] - g[j].x[0], g[i].x[1] - g[j].x[1], g[i].x[2] - g[j].x[2]};
            e += pu_hertz_energy(ystar, r / 2, 2 * r - pu_norm(dx));
        }
    }
    return e;
}

/* Largest |E - E0| / E0 over the run, and the number of grain-grain contacts
 * seen (to show the run exercised collisions). */
static double run(double dt, long *pair_contacts)
{
    PuBuf pos = {0}, vel = {0};
    uint64_t s = 12345;
    for (int i = 0; i < NG; i++) {
        double x = (i % 2) ? 3.5e-3 : 1.5e-3, y = ((i / 2) % 2) ? 3.5e-3 : 1.5e-3;
        double z = 1.0e-3 + 1.5e-3 * (i / 4);
        double v[3];
        for (int k = 0; k < 3; k++) {
            s = s * 6364136223846793005ULL + 1442695040888963407ULL;
            v[k] = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * 0.8; /* +-0.4 m/s */
        }
        pu_buf_add(&pos, "%s[%.17g, %.17g, %.17g]", i ? ", " : "", x, y, z);
        pu_buf_add(&vel, "%s[%.17g, %.17g, %.17g]", i ? ", " : "", v[0], v[1], v[2]);
    }
    PuBuf walls = {0};
    for (int k = 0; k < 3; k++)
        for (int side = 0; side < 2; side++) {
            double p[3] = {0, 0, 0}, n[3] = {0, 0, 0};
            p[k] = side ? L : 0;
            n[k] = side ? -1 : 1;
            pu_buf_add(&walls,
                       "%s{\"name\": \"w%d\", \"type\": \"plane\", \"material\": \"glass\","
                       " \"point\": [%g, %g, %g], \"normal\": [%g, %g, %g]}",
                       walls.len ? ", " : "", 2 * k + side, p[0], p[1], p[2], n[0], n[1], n[2]);
        }
    char *json =
        pu_printf("{\"name\": \"energy\", \"seed\": 1, \"gravity\": [0, 0, %g],"
                  " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
                  " \"density\": %g}},"
                  " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": 1,"
                  " \"friction\": 0}],"
                  " \"grains\": {\"list\": {\"material\": \"glass\", \"diameter\": %g,"
                  " \"positions\": [%s], \"velocities\": [%s]}},"
                  " \"walls\": [%s],"
                  " \"stages\": [{\"type\": \"run\", \"time\": 1}],"
                  " \"outputs\": {\"series_interval\": 1},"
                  " \"numerics\": {\"dt\": %g, \"skin\": 0.00015}}",
                  -PU_G, PU_Y, PU_NU, PU_RHO, PU_D, pos.s, vel.s, walls.s, dt);
    free(pos.s);
    free(vel.s);
    free(walls.s);
    PuSim *p = pu_sim_new(json, 1);
    free(json);
    if (!p)
        return NAN;
    double m = pu_grain_mass(PU_D, PU_RHO), ystar = pu_ystar_same(PU_Y, PU_NU);
    double e0 = energy(p->sim, m, ystar), worst = 0;
    long nsteps = (long)(T_RUN / dt + 0.5);
    *pair_contacts = 0;
    long prev_contacts = 0;
    for (long i = 0; i < nsteps; i++) {
        if (pu_advance(p->sim, 1) != GR_OK) {
            worst = NAN;
            break;
        }
        if (gr_sim_grain_count(p->sim) != NG) {
            fprintf(stderr, "a grain left the closed box\n");
            worst = NAN;
            break;
        }
        double err = fabs(energy(p->sim, m, ystar) - e0) / e0;
        if (err > worst)
            worst = err;
        long c = gr_sim_contact_count(p->sim);
        if (c > prev_contacts)
            *pair_contacts += c - prev_contacts;
        prev_contacts = c;
    }
    printf("  dt = %-8g E0 = %.6g J, max |E - E0|/E0 = %.3g over %ld steps, %ld grain-grain "
           "contacts formed\n",
           dt, e0, worst, nsteps, *pair_contacts);
    pu_sim_free(p);
    return worst;
}

int main(void)
{
    double dts[3] = {5e-6, 2.5e-6, 1.25e-6}, err[3];
    long contacts[3];
    for (int i = 0; i < 3; i++)
        err[i] = run(dts[i], &contacts[i]);
    for (int i = 0; i < 3; i++)
        CHECK(isfinite(err[i]), "run at dt = %g failed", dts[i]);
    CHECK(contacts[0] >= 20, "only %ld grain-grain collisions: the test exercises too little",
          contacts[0]);
    /* At the paper's dt a collision spans ~10 steps: an energy error of a few
     * 1e-3 of the total is the expected O((dt/t_c)^2) size; 1% fails a real leak
     * (e.g. damping left on at e = 1, or a missing half kick). */
    CHECK(err[0] < 1e-2, "energy error %.3g at dt = %g", err[0], dts[0]);
    /* Second order: each halving of dt divides the error by ~4. The error is a
     * maximum over many collisions whose phases differ between runs, so allow
     * 2.5..6.5 (first order would give 2, a leak would not shrink at all). */
    for (int i = 0; i < 2; i++) {
        double ratio = err[i] / err[i + 1];
        printf("  error ratio dt %g -> %g: %.2f (second order: 4)\n", dts[i], dts[i + 1], ratio);
        CHECK(ratio > 2.5 && ratio < 6.5, "error ratio %.2f is not second order", ratio);
    }
    return check_exit();
}
