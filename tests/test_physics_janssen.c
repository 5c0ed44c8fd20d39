/* Janssen's wall-friction screening in a settled column: poured grains in a
 * cylinder with friction against the wall and a closed base. The bottom
 * pressure of a column several silo diameters tall is well below the
 * hydrostatic rho_b g h and matches Janssen's p = rho_b g lambda (1 - exp(-h /
 * lambda)), lambda = Ds / (4 K mu_w), for a lateral stress ratio K in the range
 * granular packings show; a column shorter than Ds stays close to hydrostatic. */
#include "check.h"
#include "physics_util.h"

#define MU_W 0.5 /* the paper's friction, grain-grain and grain-wall */

typedef struct Column {
    double ds;           /* silo diameter (m) */
    double height;       /* fill height (m) */
    double bulk_density; /* kg/m3 */
    double p_bottom;     /* Pa, force on the base / base area */
    double p_series;     /* Pa, the series' bottom_pressure at the end of settling */
    double p_hydro;      /* Pa, total grain weight / base area */
    int ok;
} Column;

static Column column(double ds, long count)
{
    Column out = {.ds = ds};
    double rs = ds / 2;
    /* e = 0.5 instead of the paper's 0.95 only shortens settling; the static
     * stresses Janssen describes depend on friction, not on restitution. */
    char *json = pu_printf(
        "{\"name\": \"janssen\", \"seed\": 7, \"gravity\": [0, 0, %g],"
        " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
        " \"density\": %g}},"
        " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": 0.5,"
        " \"friction\": %g}],"
        " \"grains\": {\"fill\": {\"count\": %ld, \"material\": \"glass\", \"diameter\": %g,"
        " \"region\": {\"center\": [0, 0], \"radius\": %g, \"z_min\": 0.0005, \"height\": 0.008},"
        " \"packing_fraction\": 0.3, \"velocity\": -0.5, \"follow_surface\": true}},"
        " \"walls\": [{\"name\": \"wall\", \"type\": \"cylinder\", \"material\": \"glass\","
        " \"center\": [0, 0], \"radius\": %g, \"z_min\": 0, \"z_max\": 0.2},"
        " {\"name\": \"base\", \"type\": \"base\", \"material\": \"glass\", \"center\": [0, 0],"
        " \"z\": 0, \"orifice_diameter\": 0}],"
        " \"stages\": [{\"type\": \"fill\", \"max_time\": 5},"
        " {\"type\": \"settle\", \"ke_per_grain\": 5e-12, \"max_time\": 3}],"
        " \"outputs\": {\"series_interval\": 1e-3},"
        " \"numerics\": {\"dt\": 5e-6}}",
        -PU_G, PU_Y, PU_NU, PU_RHO, MU_W, count, PU_D, rs - 0.0002, rs);
    PuSim *p = pu_sim_new(json, 2);
    free(json);
    if (!p)
        return out;
    PuRecorder rec;
    pu_rec_init(&rec);
    if (pu_run(p->sim, &rec) == GR_OK && rec.n > 0) {
        double area = M_PI * rs * rs;
        long n = gr_sim_grain_count(p->sim);
        GrPackingInfo pk = gr_sim_packing_info(p->sim);
        out.height = pk.fill_height;
        out.bulk_density = pk.bulk_density;
        out.p_bottom = fabs(gr_sim_wall_force_z(p->sim, 1)) / area;
        out.p_series = rec.rec[rec.n - 1].bottom_pressure;
        out.p_hydro = n * pu_grain_mass(PU_D, PU_RHO) * PU_G / area;
        out.ok = 1;
        printf("  Ds = %g m, %ld grains, settled in %.3f s: h = %.4g m (%.2f Ds), rho_b = %.1f "
               "kg/m3, KE/grain %.3g J\n",
               ds, n, gr_sim_time(p->sim), out.height, out.height / ds, out.bulk_density,
               gr_sim_kinetic_energy(p->sim) / n);
    }
    pu_rec_free(&rec);
    pu_sim_free(p);
    return out;
}

/* Janssen's bottom pressure for a length lambda. */
static double janssen(double rho_g, double h, double lambda)
{
    return rho_g * lambda * -expm1(-h / lambda);
}

/* The K that makes Janssen's formula give p (bisection on lambda; it grows
 * monotonically from 0 to rho g h). Returns 0 when p is at or above hydrostatic. */
static double effective_k(const Column *c)
{
    double rho_g = c->bulk_density * PU_G;
    if (c->p_bottom >= rho_g * c->height)
        return 0.0;
    double lo = 1e-7, hi = 1e3;
    for (int i = 0; i < 200; i++) {
        double mid = sqrt(lo * hi);
        if (janssen(rho_g, c->height, mid) < c->p_bottom)
            lo = mid;
        else
            hi = mid;
    }
    return c->ds / (4 * MU_W * lo);
}

int main(void)
{
    printf("tall column\n");
    Column tall = column(0.008, 1500);
    CHECK(tall.ok, "tall column run failed");
    if (tall.ok) {
        /* the two ways of reading the bottom force agree (same force pass, or the
         * last sample 1 ms before the end of a settled packing) */
        CHECK_REL(tall.p_series, tall.p_bottom, 5e-2, "series bottom_pressure vs wall force (Pa)");
        /* rho_b g h from the packing agrees with the weight per area */
        CHECK_REL(tall.bulk_density * PU_G * tall.height, tall.p_hydro, 2e-2,
                  "rho_b g h vs weight / area (Pa)");
        double ratio = tall.p_bottom / tall.p_hydro;
        double k = effective_k(&tall);
        printf("  bottom pressure %.4g Pa, hydrostatic %.4g Pa, ratio %.3f, Janssen K = %.3f\n",
               tall.p_bottom, tall.p_hydro, ratio, k);
        CHECK(tall.height > 2.5 * tall.ds, "column only %.2f Ds tall", tall.height / tall.ds);
        /* Janssen with K >= 0.3 and h > 2.5 Ds gives at most 0.49 of hydrostatic; the
         * 0.6 bound leaves room for locked-in stress but fails a frictionless wall
         * (ratio 1). */
        CHECK(ratio < 0.6, "bottom pressure %.3f of hydrostatic: no wall screening", ratio);
        /* Lateral stress ratio: Rankine active (1 - sin phi)/(1 + sin phi) = 0.33 at
         * phi = 30 deg up to ~1 for a densely poured packing; a wall friction not
         * fully mobilised lowers the apparent K, so accept 0.2..1.2. */
        CHECK(k > 0.2 && k < 1.2, "Janssen K = %.3f outside 0.2..1.2", k);
        double rho_g = tall.bulk_density * PU_G;
        double p_sat_hi = rho_g * tall.ds / (4 * 0.3 * MU_W);
        printf("  Janssen saturation rho_b g lambda: %.4g Pa (K = 1) .. %.4g Pa (K = 0.3)\n",
               rho_g * tall.ds / (4 * MU_W), p_sat_hi);
        CHECK(tall.p_bottom < 1.1 * p_sat_hi, "bottom pressure %.4g above the saturation %.4g",
              tall.p_bottom, p_sat_hi);
    }

    printf("short column\n");
    Column shallow = column(0.016, 900);
    CHECK(shallow.ok, "short column run failed");
    if (shallow.ok) {
        double ratio = shallow.p_bottom / shallow.p_hydro;
        double rho_g = shallow.bulk_density * PU_G;
        /* Janssen for K in 0.3..1 at this h */
        double r_hi = janssen(rho_g, shallow.height, shallow.ds / (4 * 0.3 * MU_W)) /
                      (rho_g * shallow.height);
        double r_lo = janssen(rho_g, shallow.height, shallow.ds / (4 * 1.0 * MU_W)) /
                      (rho_g * shallow.height);
        printf("  bottom pressure %.4g Pa, hydrostatic %.4g Pa, ratio %.3f (Janssen %.3f..%.3f)\n",
               shallow.p_bottom, shallow.p_hydro, ratio, r_lo, r_hi);
        CHECK(shallow.height < shallow.ds, "short column is %.2f Ds tall",
              shallow.height / shallow.ds);
        /* close to hydrostatic: within 10% below Janssen's K = 1 value, and never
         * above the full weight (5% for the residual motion of settling) */
        CHECK(ratio > 0.9 * r_lo && ratio < 1.05, "short column ratio %.3f outside %.3f..1.05",
              ratio, 0.9 * r_lo);
    }
    return check_exit();
}
