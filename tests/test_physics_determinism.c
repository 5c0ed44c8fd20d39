/* Determinism contract: the same scene and seed give bitwise the same state
 * (gr_sim_state_hash) on every run and for any number of threads, and a state
 * saved at a sync point and restored continues bit for bit like the
 * uninterrupted run. A different seed must give a different state, or the hash
 * proves nothing. */
#include "check.h"
#include "physics_util.h"

static char *scene_json(int seed)
{
    return pu_printf(
        "{\"name\": \"determinism\", \"seed\": %d, \"gravity\": [0, 0, %g],"
        " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
        " \"density\": %g}},"
        " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": 0.95,"
        " \"friction\": 0.5}],"
        " \"grains\": {\"fill\": {\"count\": 400, \"material\": \"glass\", \"diameter\": %g,"
        " \"region\": {\"center\": [0, 0], \"radius\": 0.0045, \"z_min\": 0.0005,"
        " \"height\": 0.006}, \"packing_fraction\": 0.3, \"velocity\": -0.5,"
        " \"follow_surface\": true}},"
        " \"walls\": [{\"name\": \"wall\", \"type\": \"cylinder\", \"material\": \"glass\","
        " \"center\": [0, 0], \"radius\": 0.005, \"z_min\": 0, \"z_max\": 0.1},"
        " {\"name\": \"base\", \"type\": \"base\", \"material\": \"glass\", \"center\": [0, 0],"
        " \"z\": 0, \"orifice_diameter\": 0.004, \"plugged\": true}],"
        " \"stages\": [{\"type\": \"fill\", \"max_time\": 2},"
        " {\"type\": \"remove_plug\", \"wall\": \"base\"},"
        " {\"type\": \"discharge\", \"grains_left\": 0, \"stall_time\": 0, \"max_time\": 0.03}],"
        " \"outputs\": {\"series_interval\": 1e-3},"
        " \"numerics\": {\"dt\": 5e-6, \"sync_every\": 2000}}",
        seed, -PU_G, PU_Y, PU_NU, PU_RHO, PU_D);
}

typedef struct Saver {
    long syncs;
    long target; /* save at this sync */
    GrState state;
    int saved;
    long saved_step;
} Saver;

static int on_sync(void *user, GrSim *sim, GrError *err)
{
    Saver *s = user;
    if (++s->syncs == s->target) {
        if (gr_sim_save(sim, &s->state, err) != GR_OK)
            return 1;
        s->saved = 1;
        s->saved_step = gr_sim_step_count(sim);
    }
    return 0;
}

typedef struct Outcome {
    uint64_t hash;
    long step;
    long grains;
    int ok;
} Outcome;

static Outcome run(int seed, int threads, Saver *saver)
{
    Outcome out = {0};
    char *json = scene_json(seed);
    PuSim *p = pu_sim_new(json, threads);
    free(json);
    if (!p)
        return out;
    GrObserver obs = {.user = saver, .on_sync = saver ? on_sync : NULL};
    GrError err;
    gr_error_clear(&err);
    GrStatus st = gr_sim_run(p->sim, &obs, &err);
    if (st == GR_OK) {
        out.hash = gr_sim_state_hash(p->sim);
        out.step = gr_sim_step_count(p->sim);
        out.grains = gr_sim_grain_count(p->sim);
        out.ok = 1;
    } else {
        fprintf(stderr, "run failed: %s: %s\n", gr_status_name(st), err.message);
    }
    printf("  seed %d, %d thread(s)%s: hash %016llx after %ld steps, %ld grains left\n", seed,
           threads, saver ? ", saving at a sync" : "", (unsigned long long)out.hash, out.step,
           out.grains);
    pu_sim_free(p);
    return out;
}

int main(void)
{
    Outcome a = run(1, 1, NULL);
    Outcome b = run(1, 1, NULL);
    Outcome c = run(1, 2, NULL);
    Outcome other = run(2, 1, NULL);
    CHECK(a.ok && b.ok && c.ok && other.ok, "a run failed");
    CHECK(a.step > 4000, "the run is too short (%ld steps) to test much", a.step);
    CHECK(a.grains < 400, "no grain discharged: the run does not exercise removal");
    CHECK(a.hash == b.hash, "same scene, same seed: %016llx != %016llx", (unsigned long long)a.hash,
          (unsigned long long)b.hash);
    CHECK(a.hash == c.hash, "1 thread %016llx != 2 threads %016llx", (unsigned long long)a.hash,
          (unsigned long long)c.hash);
    CHECK(a.hash != other.hash, "a different seed gave the same state");

    /* save at the 3rd sync (well inside the fill), restore into a fresh
     * simulation of the same scene and finish */
    Saver saver = {.target = 3};
    Outcome d = run(1, 2, &saver);
    CHECK(d.ok && d.hash == a.hash, "saving in on_sync changed the run: %016llx != %016llx",
          (unsigned long long)d.hash, (unsigned long long)a.hash);
    CHECK(saver.saved, "no sync point reached (%ld syncs)", saver.syncs);
    if (saver.saved) {
        char *json = scene_json(1);
        GrScene scene;
        GrError err;
        if (pu_parse(json, &scene, &err) == GR_OK) {
            GrSim *sim = gr_sim_restore(&scene, &(GrRunOptions){.threads = 1}, &saver.state, &err);
            CHECK(sim != NULL, "gr_sim_restore failed: %s", err.message);
            if (sim) {
                CHECK(gr_sim_step_count(sim) == saver.saved_step,
                      "restored at step %ld, saved at %ld", gr_sim_step_count(sim),
                      saver.saved_step);
                GrObserver none = {0};
                GrStatus st = gr_sim_run(sim, &none, &err);
                CHECK(st == GR_OK, "restored run failed: %s", err.message);
                uint64_t h = gr_sim_state_hash(sim);
                printf("  restored at step %ld: hash %016llx after %ld steps\n", saver.saved_step,
                       (unsigned long long)h, gr_sim_step_count(sim));
                CHECK(h == a.hash, "restored run %016llx != uninterrupted %016llx",
                      (unsigned long long)h, (unsigned long long)a.hash);
                CHECK(gr_sim_step_count(sim) == a.step, "restored run ended at step %ld, not %ld",
                      gr_sim_step_count(sim), a.step);
                gr_sim_free(sim);
            }
            gr_scene_free(&scene);
        }
        free(json);
        gr_state_free(&saver.state);
    }
    return check_exit();
}
