/* The OpenMP team the engine runs with is the one it is granted: run under
 * OMP_THREAD_LIMIT=2 and OMP_DYNAMIC=true (tests/CMakeLists.txt sets them),
 * a simulation asked for 4 threads is made with 2, never hangs waiting for
 * slabs no thread takes, and gives the bits of 1 thread. */
#include "check.h"
#include "physics_util.h"

#include <omp.h>

/* The engine parallelises forces over slabs only above 4096 grains, so the
 * thread-count check needs a scene that large: a lattice of 4352 grains with
 * random velocities in a box, colliding from the first steps. */
static char *lattice_json(void)
{
    PuBuf pos = {0}, vel = {0};
    uint64_t s = 99;
    for (int i = 0; i < 16 * 16 * 17; i++) {
        double x = 1.1e-3 * (i % 16 + 0.5), y = 1.1e-3 * ((i / 16) % 16 + 0.5);
        double z = 1.1e-3 * (i / 256 + 0.5);
        double v[3];
        for (int k = 0; k < 3; k++) {
            s = s * 6364136223846793005ULL + 1442695040888963407ULL;
            v[k] = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * 0.6;
        }
        pu_buf_add(&pos, "%s[%.17g, %.17g, %.17g]", i ? ", " : "", x, y, z);
        pu_buf_add(&vel, "%s[%.17g, %.17g, %.17g]", i ? ", " : "", v[0], v[1], v[2]);
    }
    PuBuf walls = {0};
    for (int k = 0; k < 3; k++)
        for (int side = 0; side < 2; side++) {
            double p[3] = {0, 0, 0}, n[3] = {0, 0, 0};
            p[k] = side ? 1.1e-3 * (k == 2 ? 20 : 16) : 0;
            n[k] = side ? -1 : 1;
            pu_buf_add(&walls,
                       "%s{\"name\": \"w%d\", \"type\": \"plane\", \"material\": \"glass\","
                       " \"point\": [%g, %g, %g], \"normal\": [%g, %g, %g]}",
                       walls.len ? ", " : "", 2 * k + side, p[0], p[1], p[2], n[0], n[1], n[2]);
        }
    char *json =
        pu_printf("{\"name\": \"lattice\", \"seed\": 1, \"gravity\": [0, 0, %g],"
                  " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
                  " \"density\": %g}},"
                  " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": 0.95,"
                  " \"friction\": 0.5}],"
                  " \"grains\": {\"list\": {\"material\": \"glass\", \"diameter\": %g,"
                  " \"positions\": [%s], \"velocities\": [%s]}},"
                  " \"walls\": [%s],"
                  " \"stages\": [{\"type\": \"run\", \"time\": 0.01}],"
                  " \"outputs\": {\"series_interval\": 1e-3},"
                  " \"numerics\": {\"dt\": 5e-6, \"sync_every\": 500}}",
                  -PU_G, PU_Y, PU_NU, PU_RHO, PU_D, pos.s, vel.s, walls.s);
    free(pos.s);
    free(vel.s);
    free(walls.s);
    return json;
}

typedef struct Saver {
    long syncs;
    long target; /* save at this sync */
    GrState state;
    int saved;
    long saved_step;
} Saver;

static uint64_t run(const char *json, int threads, int *granted)
{
    PuSim *p = pu_sim_new(json, threads);
    if (!p)
        return 0;
    int asked = 0;
    *granted = gr_sim_threads(p->sim, &asked);
    GrError err;
    gr_error_clear(&err);
    GrStatus st = gr_sim_advance(p->sim, 600, NULL, &err);
    CHECK(st == GR_OK, "%d threads: %s", threads, err.message);
    uint64_t h = gr_sim_state_hash(p->sim);
    pu_sim_free(p);
    return h;
}

int main(void)
{
    char *json = lattice_json();
    int limit = omp_get_thread_limit(), dyn = omp_get_dynamic();
    printf("OMP_THREAD_LIMIT %d, OMP_DYNAMIC %d\n", limit, dyn);
    int g1, g4;
    uint64_t h1 = run(json, 1, &g1);
    uint64_t h4 = run(json, 4, &g4);
    printf("1 thread: granted %d, hash %016llx; 4 asked: granted %d, hash %016llx\n", g1,
           (unsigned long long)h1, g4, (unsigned long long)h4);
    CHECK(g4 <= limit && g4 >= 1, "granted %d threads under a limit of %d", g4, limit);
    CHECK(h1 != 0 && h1 == h4, "the granted team gives the bits of one thread");
    CHECK(omp_get_dynamic() == dyn, "the caller's dynamic setting is given back");
    free(json);
    return check_exit();
}
