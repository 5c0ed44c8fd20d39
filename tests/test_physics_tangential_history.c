/* The tangential history against LIGGGHTS 3.8 (`pair_style gran model hertz
 * tangential history`, `fix wall/gran ... primitive`), single contacts, the
 * reference numbers computed by LIGGGHTS itself.
 *
 * 1. The setup evaluation (the forces at t = 0) reads the history without
 *    advancing it: for grains already overlapping and sliding past each other
 *    the initial tangential force is the damping alone, -gamma_t v_t, not
 *    -(k_t v_t dt + gamma_t v_t), grain-grain and grain-wall.
 * 2. numerics.history: "contact" (the default) clears a grain-grain history
 *    when its contact ends, "rebuild" keeps it until the next neighbour
 *    rebuild, as LIGGGHTS does. A grain bouncing on a grain resting on the
 *    floor touches, leaves and touches again between rebuilds: "rebuild"
 *    follows LIGGGHTS' default run, "contact" LIGGGHTS rebuilding its list at
 *    every step (which drops a history as soon as the contact has ended). */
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

/* ---- 2. histories between contacts ------------------------------------- */

/* LIGGGHTS' state at step 4000 (t = 0.02 s) of tests/bench/liggghts/
 * contact_graze.in: grain A (atom 1) on the floor, grain B (atom 2) dropped
 * on it at 0.02 m/s with 0.01 m/s along x, under gravity; skin 0.2 mm. It
 * touches, leaves and touches A again several times, with one neighbour
 * rebuild in between (at a grain displacement of half the skin, in both
 * codes). Default run (`neigh_modify delay 0 every 1 check yes`):
 *   liggghts -in contact_graze.in -var indir DIR -var out OUT
 * and rebuilding at every step:
 *   liggghts -in contact_graze.in -var indir DIR -var out OUT -var check no -var case grazeclear
 * Scenes tests/bench/scenes/contact-graze.json ("rebuild") and
 * contact-grazeclear.json ("contact"). */
typedef struct Graze {
    double va[3], vb[3]; /* velocities of A and B (m/s) */
} Graze;
static const Graze lig_keep = {{-0.00137022664332457, 0, 0.00043847138140502953},
                               {0.017701853886074932, 0, -0.013031503901193243}};
static const Graze lig_clear = {{-0.0013474029213760407, 0, -0.00052278993549758289},
                                {0.01770295835786475, 0, -0.013058605780039286}};

/* kept[0], kept[1]: how many grain-grain histories the state holds (that of
 * A and B, or none) at the first step after the first contact ended and at
 * the step after it */
static int graze_run(const char *numerics, Graze *out, long kept[2])
{
    char *json = scene_json("0, 0, -9.81",
                            "\"positions\": [[0, 0, 0.0005], [0, 0, 0.0015]],"
                            " \"velocities\": [[0, 0, 0], [0.01, 0, -0.02]]",
                            1, numerics);
    PuSim *p = pu_sim_new(json, 1);
    free(json);
    if (!p)
        return 0;
    GrGrain a = {0}, b = {0};
    int ok = 1;
    kept[0] = kept[1] = -1;
    int touched = 0, after = 0;
    for (long s = 1; s <= 4000 && ok; s++) {
        ok = pu_advance(p->sim, 1) == GR_OK && pu_grain(p->sim, 0, &a) && pu_grain(p->sim, 1, &b);
        if (!ok)
            break;
        double d[3] = {b.x[0] - a.x[0], b.x[1] - a.x[1], b.x[2] - a.x[2]};
        int touch = pu_norm(d) < PU_D;
        if (touched && !touch && after < 2) {
            GrState st;
            GrError err;
            if (gr_sim_save(p->sim, &st, &err) == GR_OK) {
                kept[after] = st.npairs;
                gr_state_free(&st);
            }
            after++;
        } else if (touched && touch) {
            after = after ? 2 : 0;
        }
        touched |= touch;
    }
    if (ok) {
        memcpy(out->va, a.v, sizeof a.v);
        memcpy(out->vb, b.v, sizeof b.v);
    }
    pu_sim_free(p);
    return ok;
}

static void check_graze(const char *label, const Graze *g, const Graze *ref)
{
    /* The codes agree to 2e-9 m/s at every step of both runs (largest
     * difference over the 4000 steps, the impacts amplifying rounding); the
     * two ways of keeping a history differ at step 4000 by 1.1e-6 (B's v_x) to
     * 9.6e-4 m/s (A's v_z). 1e-7 m/s lies between, 50 times above the first. */
    char what[64];
    for (int k = 0; k < 3; k += 2) {
        snprintf(what, sizeof what, "%s: A's v_%c", label, "xyz"[k]);
        CHECK_ABS(g->va[k], ref->va[k], 1e-7, what);
        snprintf(what, sizeof what, "%s: B's v_%c", label, "xyz"[k]);
        CHECK_ABS(g->vb[k], ref->vb[k], 1e-7, what);
    }
}

static void graze_cases(void)
{
    printf("a grain bouncing on a grain on the floor, 4000 steps\n");
    Graze keep, clear, every;
    long kept[2], cleared[2], every_kept[2];
    int ok_keep = graze_run(", \"skin\": 0.0002, \"history\": \"rebuild\"", &keep, kept);
    int ok_clear = graze_run(", \"skin\": 0.0002, \"history\": \"contact\"", &clear, cleared);
    /* "rebuild" with a rebuild at every step (sync_every 1) is LIGGGHTS'
     * `check no`: each history is dropped at the first rebuild after its
     * contact ended, before any force uses it */
    int ok_every = graze_run(", \"skin\": 0.0002, \"history\": \"rebuild\", \"sync_every\": 1",
                             &every, every_kept);
    CHECK(ok_keep && ok_clear && ok_every, "a run failed");
    if (!(ok_keep && ok_clear && ok_every))
        return;
    /* a sync point's rebuild comes between two steps: the history of a
     * contact that ended in step s is dropped by the rebuild after step s */
    CHECK(kept[0] == 1 && kept[1] == 1,
          "\"rebuild\": %ld, %ld histories after the first contact ended, expected 1, 1", kept[0],
          kept[1]);
    CHECK(cleared[0] == 0 && cleared[1] == 0,
          "\"contact\": %ld, %ld histories after the first contact ended, expected 0, 0",
          cleared[0], cleared[1]);
    CHECK(every_kept[0] == 1 && every_kept[1] == 0,
          "rebuilding every step: %ld, %ld histories after the first contact ended, expected 1, 0",
          every_kept[0], every_kept[1]);
    check_graze("\"rebuild\" vs LIGGGHTS", &keep, &lig_keep);
    check_graze("\"contact\" vs LIGGGHTS rebuilding every step", &clear, &lig_clear);
    check_graze("\"rebuild\", sync_every 1, vs LIGGGHTS rebuilding every step", &every, &lig_clear);
}

/* ---- the option itself --------------------------------------------------- */

static void option_cases(void)
{
    GrScene s;
    GrError err;
    char *json = scene_json("0, 0, 0", slides[0].grains, 0, "");
    CHECK(pu_parse(json, &s, &err) == GR_OK && s.numerics.history == GR_HISTORY_CONTACT,
          "the default history is not \"contact\"");
    free(json);
    gr_scene_free(&s);
    json = scene_json("0, 0, 0", slides[0].grains, 0, ", \"history\": \"rebuild\"");
    CHECK(pu_parse(json, &s, &err) == GR_OK && s.numerics.history == GR_HISTORY_REBUILD,
          "\"rebuild\" not read");
    uint64_t h_rebuild = gr_scene_state_hash(&s, 0);
    gr_scene_free(&s);
    free(json);
    json = scene_json("0, 0, 0", slides[0].grains, 0, ", \"history\": \"contact\"");
    CHECK(pu_parse(json, &s, &err) == GR_OK, "\"contact\" not read");
    uint64_t h_contact = gr_scene_state_hash(&s, 0);
    gr_scene_free(&s);
    free(json);
    /* a state saved under one way must not restore under the other */
    CHECK(h_contact != h_rebuild, "the state hash ignores numerics.history");
    json = scene_json("0, 0, 0", slides[0].grains, 0, ", \"history\": \"separation\"");
    gr_error_clear(&err);
    GrStatus st = gr_scene_parse(json, strlen(json), &s, &err);
    free(json);
    printf("  \"history\": \"separation\" -> %s at '%s': %s\n", gr_status_name(st), err.path,
           err.message);
    CHECK(st != GR_OK && strstr(err.path, "history") && strstr(err.message, "separation"),
          "a bad history must be refused naming the field and the value");
    if (st == GR_OK)
        gr_scene_free(&s);
    json = scene_json("0, 0, 0", slides[0].grains, 0, ", \"history\": 1");
    st = gr_scene_parse(json, strlen(json), &s, &err);
    free(json);
    CHECK(st != GR_OK && strstr(err.path, "history"), "a history that is not a string passed");
    if (st == GR_OK)
        gr_scene_free(&s);
}

int main(void)
{
    for (size_t k = 0; k < sizeof slides / sizeof slides[0]; k++)
        setup_case(&slides[k]);
    graze_cases();
    option_cases();
    return check_exit();
}
