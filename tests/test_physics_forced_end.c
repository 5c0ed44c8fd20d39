/* A forced discharge runs to its end as a discharge: one small silo, poured
 * and settled once without a piston, then discharged freely and under each of
 * the paper's overweights (4, 20, 35 and 114 W_D) from that same packing. Each
 * run must end normally with the piston resting on what is left, carrying its
 * weight, and the definitions must be the paper's: rho_b = M / (pi Rs^2 h0),
 * W_D = 2 pi Rs^3 rho_b, the piston's mass W W_D, the bottom pressure
 * force / (pi Rs^2). A packing that does not belong to a scene is refused
 * with the difference named. */
#include "check.h"
#include "physics_util.h"

#include "granary/scene_json.h"

#define DS 0.008
#define D_ORIFICE 0.004
#define COUNT 1200

static char *silo_json(double overweight, double orifice, int count)
{
    char w[64] = "";
    if (overweight > 0)
        snprintf(w, sizeof w, ", \"overweight\": %.17g", overweight);
    return pu_printf("{\"name\": \"forced-end\", \"seed\": 3, \"silo\": {\"silo_diameter\": %g,"
                     " \"orifice_diameter\": %g, \"grain_diameter\": 0.001, \"grain_count\": %d,"
                     " \"settle_max_time\": 1.5, \"discharge_max_time\": 5, \"stall_time\": 0.2%s},"
                     " \"outputs\": {\"series_interval\": 5e-4}}",
                     DS, orifice, count, w);
}

static char *expand(const char *json)
{
    GrError err;
    char *out = gr_scene_expand_json(json, strlen(json), &err);
    if (!out)
        fprintf(stderr, "expand: %s\n", err.message);
    return out;
}

typedef struct Saver {
    int stage; /* save at the sync point once this stage is reached, then stop */
    GrState state;
    int saved;
} Saver;

static int save_and_stop(void *user, GrSim *sim, GrError *err)
{
    Saver *s = user;
    if (s->saved || gr_sim_stage(sim) < s->stage)
        return 0;
    if (gr_sim_save(sim, &s->state, err) != GR_OK)
        return 1;
    s->saved = 1;
    return 1; /* stop here: the packing is what the test needs */
}

/* Runs a scene up to the sync point before stage `stage` and keeps the state. */
static int settle(const char *shorthand, int stage, GrState *out, GrPackingInfo *pk)
{
    char *json = expand(shorthand);
    PuSim *p = json ? pu_sim_new(json, 1) : NULL;
    free(json);
    if (!p)
        return 0;
    Saver s = {.stage = stage};
    GrObserver obs = {.user = &s, .on_sync = save_and_stop};
    GrError err;
    gr_error_clear(&err);
    gr_sim_run(p->sim, &obs, &err);
    if (s.saved && pk)
        *pk = gr_sim_packing_info(p->sim);
    pu_sim_free(p);
    *out = s.state;
    return s.saved;
}

/* A restore of the packing into a scene; NULL with the error in err. */
static GrSim *restore(const char *shorthand, const GrState *st, GrScene *scene, GrError *err)
{
    char *json = expand(shorthand);
    if (!json || pu_parse(json, scene, err) != GR_OK) {
        free(json);
        return NULL;
    }
    free(json);
    GrSim *sim = gr_sim_restore(scene, &(GrRunOptions){.threads = 1}, st, err);
    if (!sim)
        gr_scene_free(scene);
    return sim;
}

static void refused(const char *what, const char *shorthand, const GrState *st, const char *word)
{
    GrScene scene;
    GrError err;
    gr_error_clear(&err);
    GrSim *sim = restore(shorthand, st, &scene, &err);
    printf("  %s: %s\n", what, sim ? "accepted" : err.message);
    CHECK(!sim && err.code == GR_ERR_MISMATCH && strstr(err.message, word),
          "%s: expected a mismatch naming '%s', got '%s'", what, word, err.message);
    if (sim) {
        gr_sim_free(sim);
        gr_scene_free(&scene);
    }
}

static void discharge(const GrState *packing, const GrPackingInfo *pk0, double w)
{
    char *sh = silo_json(w, D_ORIFICE, COUNT);
    GrScene scene;
    GrError err;
    gr_error_clear(&err);
    GrSim *sim = restore(sh, packing, &scene, &err);
    free(sh);
    CHECK(sim != NULL, "W = %g: the free packing does not start the scene: %s", w, err.message);
    if (!sim)
        return;
    PuRecorder rec;
    pu_rec_init(&rec);
    GrStatus st = pu_run(sim, &rec);
    printf("W = %g W_D: %s, the discharge ended on '%s'\n", w, gr_status_name(st), rec.last_reason);
    CHECK(st == GR_OK, "W = %g: the run failed (%s)", w, gr_status_name(st));
    if (st == GR_OK && rec.have_packing) {
        const GrPackingInfo *pk = &rec.packing;
        /* measured once, on the packing as restored: the same bits for every W */
        CHECK(pk->bulk_density == pk0->bulk_density && pk->fill_height == pk0->fill_height,
              "W = %g: rho_b %.17g / h0 %.17g differ from the packing's %.17g / %.17g", w,
              pk->bulk_density, pk->fill_height, pk0->bulk_density, pk0->fill_height);
        /* the piston's mass is W x W_D, to rounding */
        if (w > 0)
            CHECK_REL(pk->piston_mass, w * pk->w_d, 1e-12, "piston mass = W W_D (kg)");
        else
            CHECK(pk->piston_mass == 0, "a free discharge has no piston");
        CHECK(w == 0 || fabs(pk->overweight - w) < 1e-9 * w, "recorded W/W_D %.17g for %g",
              pk->overweight, w);
    }
    if (st == GR_OK && rec.n > 10) {
        const GrSeriesRecord *last = &rec.rec[rec.n - 1];
        /* the paper's bottom pressure: the base's force over pi Rs^2 */
        CHECK_REL(last->bottom_pressure, last->bottom_force / (M_PI * DS * DS / 4), 1e-12,
                  "bottom pressure = force / (pi Rs^2) (Pa)");
        if (w > 0) {
            double pz, pv, pf;
            gr_sim_piston(sim, &pz, &pv, &pf);
            double weight = rec.packing.piston_mass * PU_G;
            printf("  end: %ld grains left, piston at %.4g m, v = %.3g m/s, force / weight "
                   "%.4f\n",
                   last->grains_in_silo, pz, pv, pf / weight);
            /* at rest, carrying its weight: the criterion the run ended on is
             * 2% and 1 mm/s; nothing may bounce afterwards */
            CHECK(strcmp(rec.last_reason, "piston_rest") == 0 ||
                      strcmp(rec.last_reason, "condition") == 0,
                  "W = %g: the discharge ended on '%s', not with the piston at rest", w,
                  rec.last_reason);
            if (strcmp(rec.last_reason, "piston_rest") == 0) {
                CHECK(fabs(pf - weight) < 0.02 * weight,
                      "W = %g: piston force %.4g N for a "
                      "weight of %.4g N",
                      w, pf, weight);
                CHECK(fabs(pv) < 1e-3, "W = %g: piston still moving at %.3g m/s", w, pv);
                /* at rest the base and the cylinder (through the grains'
                 * friction on it, as in Janssen's column) carry the piston and
                 * what is left of the grains: within 3%, the piston's own 2%
                 * criterion plus the last grains still settling under it (their
                 * accelerations, not yet zero, measured up to 1% of the load) */
                double cyl[3];
                gr_sim_wall_force(sim, 0, cyl);
                double load =
                    weight + (double)last->grains_in_silo * pu_grain_mass(PU_D, PU_RHO) * PU_G;
                double held = last->bottom_force - cyl[2];
                printf("  base %.4g N + cylinder %.4g N for a load of %.4g N\n", last->bottom_force,
                       -cyl[2], load);
                CHECK(fabs(held - load) < 0.03 * load,
                      "W = %g: base and wall hold %.4g N of a "
                      "load of %.4g N",
                      w, held, load);
            }
        } else {
            CHECK(strcmp(rec.last_reason, "stall") == 0 ||
                      strcmp(rec.last_reason, "condition") == 0,
                  "free discharge ended on '%s'", rec.last_reason);
        }
    }
    pu_rec_free(&rec);
    gr_sim_free(sim);
    gr_scene_free(&scene);
}

int main(void)
{
    setvbuf(stdout, NULL, _IOLBF, 0);
    /* 1. pour and settle without a piston; save before the plug is removed
     * (stage 2 of the free scene: fill, settle, remove_plug, discharge) */
    char *free_sh = silo_json(0, D_ORIFICE, COUNT);
    GrState packing = {0};
    GrPackingInfo pk = {0};
    int ok = settle(free_sh, 2, &packing, &pk);
    CHECK(ok, "the free packing was not saved");
    if (!ok)
        return check_exit();
    double zmax = 0;
    for (long i = 0; i < packing.n; i++)
        zmax = fmax(zmax, packing.position[3 * i + 2] + packing.radius[i]);
    printf("packing: %ld grains, h0 = %.5g m (highest grain top %.5g m), rho_b = %.1f kg/m3, "
           "W_D = %.4g kg\n",
           pk.grains, pk.fill_height, zmax, pk.bulk_density, pk.w_d);
    /* the mean free surface lies below the highest grain's top and within
     * two diameters of it (a settled surface is rough by about a grain) */
    CHECK(pk.fill_height < zmax && pk.fill_height > zmax - 0.002,
          "h0 %.5g m not within two diameters below the top %.5g m", pk.fill_height, zmax);
    double mass = 0;
    for (long i = 0; i < packing.n; i++)
        mass += PU_RHO * 4.0 / 3.0 * M_PI * pow(packing.radius[i], 3);
    CHECK_REL(pk.bulk_density, mass / (M_PI * DS * DS / 4 * pk.fill_height), 1e-9,
              "rho_b = M / (pi Rs^2 h0) (kg/m3)");
    CHECK_REL(pk.w_d, 2 * M_PI * pow(DS / 2, 3) * pk.bulk_density, 1e-12,
              "W_D = 2 pi Rs^3 rho_b (kg)");

    /* 2. what must match is checked, and the difference named */
    char *sh = silo_json(0, 0.005, COUNT);
    refused("another orifice", sh, &packing, "base");
    free(sh);
    sh = silo_json(20, D_ORIFICE, COUNT + 1);
    refused("another grain count", sh, &packing, "grains");
    free(sh);

    /* a corrupt state is refused before anything is built from it */
    sh = silo_json(0, D_ORIFICE, COUNT);
    int32_t mat = packing.material[7];
    packing.material[7] = 99;
    refused("a grain of material 99", sh, &packing, "corrupt");
    packing.material[7] = mat;
    int64_t id = packing.id[3];
    packing.id[3] = -5;
    refused("a grain of id -5", sh, &packing, "corrupt");
    packing.id[3] = id;
    free(sh);

    /* 3. the free discharge and every overweight of the paper, from it */
    static const double ws[] = {0, 4, 20, 35, 114};
    for (int k = 0; k < 5; k++)
        discharge(&packing, &pk, ws[k]);
    gr_state_free(&packing);

    /* 4. a packing settled under the piston does not start a free discharge */
    char *forced_sh = silo_json(20, D_ORIFICE, COUNT);
    GrState loaded = {0};
    ok = settle(forced_sh, 4, &loaded, NULL); /* after settle_piston */
    CHECK(ok, "the loaded packing was not saved");
    if (ok)
        refused("a loaded packing into a free scene", free_sh, &loaded, "stages");
    gr_state_free(&loaded);
    free(forced_sh);
    free(free_sh);
    return check_exit();
}
