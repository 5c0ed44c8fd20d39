/* The tangential history against LIGGGHTS 3.8 (`pair_style gran model hertz
 * tangential history`, `fix wall/gran ... primitive`), single contacts, the
 * reference numbers computed by LIGGGHTS itself.
 *
 * 1. The setup evaluation (the forces at t = 0) reads the history without
 *    advancing it: for grains already overlapping and sliding past each other
 *    the initial tangential force is the damping alone, -gamma_t v_t, not
 *    -(k_t v_t dt + gamma_t v_t), grain-grain and grain-wall. */
#include "check.h"
#include "physics_util.h"

/* The material of the bench's contact cases (tests/bench/liggghts/
 * contact_common.in): d = 1 mm, 2500 kg/m3, Y = 70 MPa, nu = 0.25, e = 0.95,
 * mu = 0.5, dt = 5e-6 s. */
#define MU 0.5
#define E_N 0.95
#define DT 5e-6

static char *scene_json(const char *gravity, const char *grains, int wall, const char *numerics)
{
    return pu_printf("{\"name\": \"history\", \"gravity\": [%s],"
                     " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
                     " \"density\": %g}},"
                     " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": %g,"
                     " \"friction\": %g}],"
                     " \"grains\": {\"list\": {\"material\": \"glass\", \"diameter\": %g, %s}},"
                     " \"walls\": [%s],"
                     " \"stages\": [{\"type\": \"run\", \"time\": 1}],"
                     " \"outputs\": {\"series_interval\": 1},"
                     " \"numerics\": {\"dt\": %g%s}}",
                     gravity, PU_Y, PU_NU, PU_RHO, E_N, MU, PU_D, grains,
                     wall ? "{\"name\": \"floor\", \"type\": \"plane\", \"material\": \"glass\","
                            " \"point\": [0, 0, 0], \"normal\": [0, 0, 1]}"
                          : "",
                     DT, numerics);
}

/* ---- 1. the setup evaluation ------------------------------------------- */

/* LIGGGHTS' values, from tests/bench/liggghts/contact_slide.in (the dump's
 * fx of atom 1 at steps 0 and 3, vx at step 3):
 *   liggghts -in contact_slide.in -var indir DIR -var out OUT
 *   liggghts -in contact_slide.in -var indir DIR -var out OUT -var case slidewall -var wall 1
 * Grain-grain: centres 0.99 mm apart on z (overlap 1e-5 m), +-0.005 m/s on x;
 * grain-wall: centre 0.49 mm above the plane, 0.01 m/s on x. Scenes
 * tests/bench/scenes/contact-slide.json and contact-slidewall.json. */
static const struct Slide {
    const char *label;
    int wall;
    const char *grains;
    double fx0, fx3, vx3; /* N, N, m/s: grain 0 */
} slides[] = {
    {"grain-grain", 0,
     "\"positions\": [[0, 0, 0.002], [0, 0, 0.00299]],"
     " \"velocities\": [[0.005, 0, 0], [-0.005, 0, 0]]",
     -1.3640224596090764e-05, -0.00018062783051608203, 0.0031361107451098312},
    {"grain-wall", 1, "\"positions\": [[0, 0, 0.00049]], \"velocities\": [[0.01, 0, 0]]",
     -2.2940031932216542e-05, -0.00035627871494536768, 0.006966501623587939},
};

/* gamma_t v_t from the closed form of REFERENCE (Hertz-Mindlin with
 * LIGGGHTS' damping), as an independent check of what the setup force is. */
static double damping_force(int wall, double v_t)
{
    const double delta = 1e-5, r = PU_D / 2, m = pu_grain_mass(PU_D, PU_RHO);
    const double rs = wall ? r : r / 2, ms = wall ? m : m / 2;
    const double gs = 1.0 / (2 * 2 * (2 - PU_NU) * (1 + PU_NU) / PU_Y);
    const double beta = log(E_N) / sqrt(log(E_N) * log(E_N) + M_PI * M_PI);
    const double st = 8 * gs * sqrt(rs * delta);
    return 2 * sqrt(5.0 / 6.0) * beta * sqrt(st * ms) * v_t;
}

static void setup_case(const struct Slide *c)
{
    printf("%s, overlap 1e-5 m, sliding at 0.01 m/s\n", c->label);
    char *json = scene_json("0, 0, 0", c->grains, c->wall, "");
    PuSim *p = pu_sim_new(json, 1);
    free(json);
    CHECK(p != NULL, "%s: scene rejected", c->label);
    if (!p)
        return;
    GrGrain g = {0};
    CHECK(pu_grain(p->sim, 0, &g), "grain 0 missing");
    /* LIGGGHTS computes the same operations in another order (its damping
     * coefficient, the contact frame): the codes agree to a few ulps (the
     * bench's contact cases: 1e-16 to 1e-14 of the velocities), so 1e-9
     * relative; advancing the history at setup as well adds k_t v_t dt, 10
     * to 12 times the damping here. */
    CHECK_REL(g.f[0], c->fx0, 1e-9, "initial tangential force (LIGGGHTS)");
    CHECK_REL(g.f[0], damping_force(c->wall, 0.01), 1e-9, "initial force = -gamma_t v_t");
    CHECK(pu_advance(p->sim, 3) == GR_OK && pu_grain(p->sim, 0, &g), "%s: steps failed", c->label);
    /* three steps on: the history has been advanced by steps 1 to 3 only
     * (one increment more, at setup, moves v_x by 8e-4 m/s grain-grain and
     * 1.4e-3 m/s grain-wall; rounding, by 1e-18) */
    CHECK_REL(g.f[0], c->fx3, 1e-9, "tangential force at step 3 (LIGGGHTS)");
    CHECK_ABS(g.v[0], c->vx3, 1e-13, "v_x at step 3 (LIGGGHTS)");
    pu_sim_free(p);
}

int main(void)
{
    for (size_t k = 0; k < sizeof slides / sizeof slides[0]; k++)
        setup_case(&slides[k]);
    return check_exit();
}
