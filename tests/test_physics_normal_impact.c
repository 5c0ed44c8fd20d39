/* Normal impacts against Hertz theory: two grains head-on and one grain onto a
 * plane, without gravity. Elastic (e = 1) contact time and peak overlap, and
 * the restitution recovered for e = 0.95 and 0.5, first at a small time step
 * with the contact starting exactly at touching, then at the paper's time step
 * averaged over the phase at which the contact starts. */
#include "check.h"
#include "physics_util.h"

typedef struct Impact {
    double contact_time; /* s, from the interpolated zero crossings of the overlap */
    double max_overlap;  /* m */
    double restitution;  /* separating / approaching normal speed */
    int ok;
} Impact;

/* One impact at approach speed v (relative). wall = 0: two grains along x,
 * wall = 1: one grain onto the plane z = 0. gap: initial surface distance (m). */
static Impact impact(int wall, double e, double v, double dt, double gap)
{
    Impact out = {0};
    const double r = PU_D / 2;
    char *grains;
    if (wall)
        grains = pu_printf("\"positions\": [[0, 0, %.17g]], \"velocities\": [[0, 0, %.17g]]",
                           r + gap, -v);
    else
        grains = pu_printf("\"positions\": [[%.17g, 0, 0], [%.17g, 0, 0]],"
                           " \"velocities\": [[%.17g, 0, 0], [%.17g, 0, 0]]",
                           -(r + gap / 2), r + gap / 2, v / 2, -v / 2);
    char *json =
        pu_printf("{\"name\": \"impact\", \"seed\": 1, \"gravity\": [0, 0, 0],"
                  " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
                  " \"density\": %g}},"
                  " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": %.17g,"
                  " \"friction\": 0}],"
                  " \"grains\": {\"list\": {\"material\": \"glass\", \"diameter\": %g, %s}},"
                  " \"walls\": [%s],"
                  " \"stages\": [{\"type\": \"run\", \"time\": 1}],"
                  " \"outputs\": {\"series_interval\": 1},"
                  " \"numerics\": {\"dt\": %.17g, \"skin\": 0.00015}}",
                  PU_Y, PU_NU, PU_RHO, e, PU_D, grains,
                  wall ? "{\"name\": \"floor\", \"type\": \"plane\", \"material\": \"glass\","
                         " \"point\": [0, 0, 0], \"normal\": [0, 0, 1]}"
                       : "",
                  dt);
    free(grains);
    PuSim *p = pu_sim_new(json, 1);
    free(json);
    if (!p)
        return out;

    /* Expected contact time only bounds the loop. */
    double mstar = pu_grain_mass(PU_D, PU_RHO) / (wall ? 1 : 2);
    double rstar = wall ? r : r / 2;
    double tc = PU_HERTZ_TC * pu_hertz_delta_max(mstar, v, pu_ystar_same(PU_Y, PU_NU), rstar) / v;
    long max_steps = (long)((gap / v + 3 * tc) / dt) + 10;

    double prev = -gap, t_start = NAN, t_end = NAN, dmax = 0;
    GrGrain a, b;
    for (long s = 1; s <= max_steps; s++) {
        if (pu_advance(p->sim, 1) != GR_OK)
            break;
        double delta;
        if (!pu_grain(p->sim, 0, &a))
            break;
        if (wall) {
            delta = r - a.x[2];
        } else {
            if (!pu_grain(p->sim, 1, &b))
                break;
            double dx[3] = {b.x[0] - a.x[0], b.x[1] - a.x[1], b.x[2] - a.x[2]};
            delta = 2 * r - pu_norm(dx);
        }
        double t = s * dt;
        if (delta > 0 && isnan(t_start))
            t_start = prev >= 0 ? t - dt : t - dt * delta / (delta - prev);
        if (delta > dmax)
            dmax = delta;
        if (delta <= 0 && !isnan(t_start)) {
            t_end = t - dt * (-delta) / (prev - delta);
            double vout = wall ? a.v[2] : b.v[0] - a.v[0];
            out.restitution = vout / v;
            out.contact_time = t_end - t_start;
            out.max_overlap = dmax;
            out.ok = 1;
            break;
        }
        prev = delta;
    }
    pu_sim_free(p);
    return out;
}

static void elastic_case(int wall)
{
    const double v = 1.0, dt = 1e-7, r = PU_D / 2;
    double mstar = pu_grain_mass(PU_D, PU_RHO) / (wall ? 1 : 2);
    double rstar = wall ? r : r / 2;
    double dm = pu_hertz_delta_max(mstar, v, pu_ystar_same(PU_Y, PU_NU), rstar);
    double tc = PU_HERTZ_TC * dm / v;
    printf("%s, e = 1, v = %g m/s, dt = %g s (%.0f steps per contact)\n",
           wall ? "grain-wall" : "grain-grain", v, dt, tc / dt);
    Impact im = impact(wall, 1.0, v, dt, 0.0);
    CHECK(im.ok, "elastic %s impact did not complete", wall ? "wall" : "pair");
    if (!im.ok)
        return;
    /* About 500 steps per contact: velocity Verlet's error is O((dt/t_c)^2) ~ 1e-5
     * and reading the end from a linear interpolation of the overlap adds about
     * the same; 0.05% leaves room for the rounding of the 2.94328 constant. */
    CHECK_REL(im.contact_time, tc, 5e-4, "contact time (s)");
    CHECK_REL(im.max_overlap, dm, 5e-4, "peak overlap (m)");
    /* Elastic: no energy lost beyond the integrator's O((dt/t_c)^2). */
    CHECK_REL(im.restitution, 1.0, 1e-3, "restitution (e = 1)");
}

static void restitution_case(int wall, double e)
{
    printf("%s, e = %g, v = 1 m/s, dt = 1e-7 s, starting at touching\n",
           wall ? "grain-wall" : "grain-grain", e);
    Impact im = impact(wall, e, 1.0, 1e-7, 0.0);
    CHECK(im.ok, "%s impact with e = %g did not complete", wall ? "wall" : "pair", e);
    if (!im.ok)
        return;
    /* With F_n allowed negative the continuous restitution is exactly e. The
     * damping force uses the half-step velocity, a lag of dt/2 in a contact of
     * ~500 steps: a first-order error of order (1 - e) dt / t_c < 0.1%. */
    CHECK_REL(im.restitution, e, 1e-3, "restitution");
}

/* The same head-on impact integrated here directly (1-D: overlap and normal
 * velocity, reduced mass m*, radius R*) with velocity Verlet and the LIGGGHTS
 * hertz law, from the same start gap: what the engine must reproduce step for
 * step, whatever the time-discretisation error of the law itself. */
static double reference_restitution(int wall, double e, double v, double dt, double gap)
{
    const double r = PU_D / 2;
    double m = pu_grain_mass(PU_D, PU_RHO) / (wall ? 1 : 2), rs = wall ? r : r / 2;
    double ys = pu_ystar_same(PU_Y, PU_NU);
    double beta = log(e) / sqrt(log(e) * log(e) + M_PI * M_PI);
    double delta = -gap, vn = -v, f = 0; /* vn: rate of separation */
    int started = 0;
    for (long s = 0; s < 10000000; s++) {
        vn += dt / 2 * f / m;
        delta -= dt * vn;
        f = 0;
        if (delta > 0) {
            started = 1;
            double sq = sqrt(rs * delta);
            double gn = -2 * sqrt(5.0 / 6.0) * beta * sqrt(2 * ys * sq * m);
            f = 4.0 / 3.0 * ys * sq * delta - gn * vn;
        }
        vn += dt / 2 * f / m;
        if (started && delta <= 0)
            break;
    }
    return vn / v;
}

/* At the paper's dt a contact lasts 8-11 steps, so one impact's restitution
 * depends on where in a step the contact starts; average over the start phase
 * by shifting the initial gap over one step's travel. */
static void phase_averaged_case(int wall, double e)
{
    const double v = 1.0, dt = 5e-6;
    const int nphase = 10;
    double sum = 0, lo = 1e9, hi = -1e9, ref_sum = 0, worst = 0;
    int n = 0;
    for (int k = 0; k < nphase; k++) {
        double gap = v * dt * (k + 0.5) / nphase;
        Impact im = impact(wall, e, v, dt, gap);
        if (!im.ok)
            continue;
        sum += im.restitution;
        double ref = reference_restitution(wall, e, v, dt, gap);
        ref_sum += ref;
        worst = fmax(worst, fabs(im.restitution - ref));
        lo = fmin(lo, im.restitution);
        hi = fmax(hi, im.restitution);
        n++;
    }
    printf("%s, e = %g, dt = 5e-6 s over %d phases: min %.5f max %.5f\n",
           wall ? "grain-wall" : "grain-grain", e, n, lo, hi);
    CHECK(n == nphase, "only %d of %d impacts completed", n, nphase);
    if (n == 0)
        return;
    /* The engine against the direct integration of the same steps: only the
     * order of floating-point operations differs. */
    CHECK_ABS(worst, 0.0, 1e-6, "largest |e - e_direct| over the phases");
    /* Theory. With ~10 steps per contact the restitution of one impact depends
     * on where in a step the contact starts: +-0.5% at e = 0.95 (for the
     * paper's law at 1 m/s). The damping force uses the half-step
     * velocity, a first-order error of order gamma_n dt / m* ~ 0.1 (1 - e) that
     * the phase average does not remove: ~0.1% at e = 0.95, 2% at e = 0.5. */
    double tol_mean = e > 0.9 ? 5e-3 : 3e-2, tol_one = e > 0.9 ? 1e-2 : 6e-2;
    printf("  direct integration: phase-averaged e = %.5f\n", ref_sum / n);
    CHECK_REL(sum / n, e, tol_mean, "phase-averaged restitution");
    CHECK_REL(lo, e, tol_one, "lowest single-phase restitution");
    CHECK_REL(hi, e, tol_one, "highest single-phase restitution");
}

int main(void)
{
    for (int wall = 0; wall <= 1; wall++) {
        elastic_case(wall);
        restitution_case(wall, 0.95);
        restitution_case(wall, 0.5);
        phase_averaged_case(wall, 0.95);
        phase_averaged_case(wall, 0.5);
    }
    return check_exit();
}
