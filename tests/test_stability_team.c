/* The OpenMP team the engine runs with is the one it is granted: run under
 * OMP_THREAD_LIMIT=2 and OMP_DYNAMIC=true (tests/CMakeLists.txt sets them),
 * a simulation asked for 4 threads is made with 2, never hangs waiting for
 * slabs no thread takes, and gives the bits of 1 thread. */
#include "check.h"
#include "physics_util.h"

#include <omp.h>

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
    char *json = pu_lattice_json();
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
