/* Configurations of the engine measured under the same conditions: all the
 * simulations live in one process and advance in turns, in bursts of about
 * the same number of particle-steps, so whatever the machine's neighbours do
 * over a second or more falls on all of them alike. Separate runs a minute
 * apart differ on a shared machine by more than the effects the bench has to
 * show (a second thread's gain, the cost of a larger packing); bursts a tenth
 * of a second apart do not.
 *
 *   probe_interleave [--burst PSTEPS] [--total PSTEPS] [--cycle STEPS [--warm STEPS]]
 *                    SCENE:THREADS[@CPU|@free][/SWEEP] ...
 *
 * A 1-thread configuration with @CPU runs its bursts on that CPU alone (else
 * anywhere): on a virtual machine one core can run slower than the other for
 * minutes, and a 1-thread run then measures the core it landed on. Several
 * threads are pinned one to a CPU as the CLI pins them (from CPU 0, or from
 * @CPU), or left to the kernel's scheduler with @free. /SWEEP sets the
 * engine's steps per sweep (GrRunOptions.sweep_steps; 1: one at a time). Each
 * configuration first runs one burst untimed (its first neighbour build, the
 * caches); then they take turns, the first of each round rotating, until
 * each has run TOTAL particle-steps or its scene has no grains left. With
 * --cycle, a configuration that has run STEPS timed steps starts its scene
 * again (untimed: loading, and the first burst, of --warm steps, by default
 * a burst's, the same for every configuration), so that packings of different
 * sizes are timed over the same steps of their evolution, and so in the same
 * physical state, where a small one would otherwise run many more steps (a
 * packing's contacts per grain change as it relaxes or flows, and the force
 * pass's cost with them). Prints one JSON line per burst (round, config,
 * steps, particle-steps, seconds, grain-grain contacts per grain at its
 * end) and, per configuration, its step and state hash (the same scene must
 * give the same bits on any thread count) and the seconds of each part of
 * its pipeline over the timed bursts. Run by tests/bench/py/interleave.py. */
#define _GNU_SOURCE
#include <granary/scene_json.h>
#include <granary/sim.h>
#include <omp.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { MAX_CONFIGS = 8 };

typedef struct Config {
    char scene[1024];
    int threads, cpu; /* cpu < 0: any */
    int free;         /* several threads, not pinned */
    int sweep;        /* GrRunOptions.sweep_steps, 0 the default */
    GrSim *sim;
    long burst_steps;
    long cycle_done; /* timed steps since the scene last started */
    int cycles;      /* starts of the scene */
    double psteps;
    double pipe0[GR_PIPE_COUNT]; /* the pipeline's seconds after the untimed burst */
    double pipe[GR_PIPE_COUNT];  /* ... over the timed bursts of earlier starts */
} Config;

static int parse_config(const char *arg, Config *c)
{
    const char *colon = strrchr(arg, ':');
    if (!colon || (size_t)(colon - arg) >= sizeof c->scene)
        return 0;
    memcpy(c->scene, arg, (size_t)(colon - arg));
    c->scene[colon - arg] = '\0';
    char *end;
    c->threads = (int)strtol(colon + 1, &end, 10);
    c->cpu = -1;
    c->free = 0;
    if (strcmp(end, "@free") == 0)
        c->free = 1, end += 5;
    else if (*end == '@')
        c->cpu = (int)strtol(end + 1, &end, 10);
    c->sweep = 0;
    if (*end == '/')
        c->sweep = (int)strtol(end + 1, &end, 10);
    return *end == '\0' && c->threads >= 1 && (c->cpu >= -1 && c->cpu < CPU_SETSIZE) &&
           c->sweep >= 0;
}

static cpu_set_t process_cpus; /* the set the probe was started with */

/* The main thread on one CPU, or (cpu < 0) back on the process's own set. */
static int pin(int cpu)
{
    cpu_set_t set = process_cpus;
    if (cpu >= 0) {
        CPU_ZERO(&set);
        CPU_SET(cpu, &set);
    }
    return sched_setaffinity(0, sizeof set, &set);
}

/* One burst of `steps` steps; returns its seconds, or a negative value on an
 * engine error. */
static double burst(Config *c, long steps, double *psteps, GrError *err)
{
    /* a 1-thread configuration with @CPU runs there; the engine pins the
     * threads of the others itself */
    if (pin(c->threads == 1 ? c->cpu : -1) != 0) {
        gr_error_set(err, GR_ERR_INVALID, NULL, "cannot run on cpu %d (sched_setaffinity)", c->cpu);
        return -1.0;
    }
    long before = gr_sim_grain_count(c->sim);
    double t0 = omp_get_wtime();
    if (gr_sim_advance(c->sim, steps, NULL, err) != GR_OK)
        return -1.0;
    double dt = omp_get_wtime() - t0;
    /* grains leave during a burst: count the mean of both ends */
    *psteps = 0.5 * (double)(before + gr_sim_grain_count(c->sim)) * (double)steps;
    return dt;
}

/* The configuration's scene from its start, and its untimed first burst. */
static int start(Config *c, double burst_psteps, long cycle, long warm, GrError *err)
{
    if (c->sim) {
        double now[GR_PIPE_COUNT];
        gr_sim_pipe_seconds(c->sim, now);
        for (int q = 0; q < GR_PIPE_COUNT; q++)
            c->pipe[q] += now[q] - c->pipe0[q];
        gr_sim_free(c->sim);
        c->sim = NULL;
    }
    GrScene scene;
    /* as the CLI runs them: several threads pinned from CPU 0 on, or from
     * @CPU, or left to the scheduler (@free) */
    GrRunOptions opt = {.threads = c->threads,
                        .pin_threads = c->threads > 1 && !c->free,
                        .first_cpu = c->cpu > 0 ? c->cpu : 0,
                        .sweep_steps = c->sweep};
    if (gr_scene_load(c->scene, &scene, err) != GR_OK ||
        !(c->sim = gr_sim_create_freeing(&scene, &opt, err)))
        return -1;
    long n = gr_sim_grain_count(c->sim);
    c->burst_steps = n > 0 ? (long)(burst_psteps / (double)n + 0.5) : 1;
    c->burst_steps = c->burst_steps > 0 ? c->burst_steps : 1;
    if (cycle > 0 && c->burst_steps > cycle)
        c->burst_steps = cycle;
    double ps;
    if (burst(c, warm > 0 ? warm : c->burst_steps, &ps, err) < 0.0)
        return -1;
    gr_sim_pipe_seconds(c->sim, c->pipe0);
    c->cycle_done = 0;
    c->cycles++;
    return 0;
}

static int usage(void)
{
    fprintf(stderr, "usage: probe_interleave [--burst PSTEPS] [--total PSTEPS] [--cycle STEPS "
                    "[--warm STEPS]] "
                    "SCENE:THREADS[@CPU|@free][/SWEEP] ...\n");
    return 2;
}

int main(int argc, char **argv)
{
    double burst_psteps = 1.5e6, total_psteps = 6e7;
    long cycle = 0, warm = 0;
    static Config cfg[MAX_CONFIGS];
    int nc = 0, max_threads = 1;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--burst") == 0 && i + 1 < argc)
            burst_psteps = atof(argv[++i]);
        else if (strcmp(argv[i], "--total") == 0 && i + 1 < argc)
            total_psteps = atof(argv[++i]);
        else if (strcmp(argv[i], "--cycle") == 0 && i + 1 < argc && atol(argv[i + 1]) > 0)
            cycle = atol(argv[++i]);
        else if (strcmp(argv[i], "--warm") == 0 && i + 1 < argc && atol(argv[i + 1]) > 0)
            warm = atol(argv[++i]);
        else if (nc < MAX_CONFIGS && parse_config(argv[i], &cfg[nc])) {
            if (cfg[nc].threads > max_threads)
                max_threads = cfg[nc].threads;
            nc++;
        } else
            return usage();
    }
    if (nc < 1 || !(burst_psteps >= 1.0) || !(total_psteps >= 1.0))
        return usage();
    if (sched_getaffinity(0, sizeof process_cpus, &process_cpus) != 0) {
        perror("probe_interleave: sched_getaffinity");
        return 1;
    }
    /* The OpenMP threads start here, free to run anywhere: a thread started
     * while the main one is pinned would inherit its single CPU. */
#pragma omp parallel num_threads(max_threads)
    {
    }
    GrError err;
    for (int k = 0; k < nc; k++) {
        if (start(&cfg[k], burst_psteps, cycle, warm, &err) != 0) {
            fprintf(stderr, "probe_interleave: %s: %s\n", cfg[k].scene, err.message);
            return 1;
        }
    }
    for (long round = 0;; round++) {
        int ran = 0;
        for (int q = 0; q < nc; q++) {
            Config *c = &cfg[(q + round) % nc];
            if (c->psteps >= total_psteps || gr_sim_grain_count(c->sim) == 0)
                continue;
            long steps = c->burst_steps;
            if (cycle > 0 && steps > cycle - c->cycle_done)
                steps = cycle - c->cycle_done;
            double ps, s = burst(c, steps, &ps, &err);
            if (s < 0.0) {
                fprintf(stderr, "probe_interleave: %s: %s\n", c->scene, err.message);
                return 1;
            }
            c->psteps += ps;
            c->cycle_done += steps;
            const long grains = gr_sim_grain_count(c->sim);
            const double per_grain =
                grains > 0 ? (double)gr_sim_contact_count(c->sim) / (double)grains : 0.0;
            ran = 1;
            /* OpenMP's idle threads spin for a while before they sleep
             * (libgomp: 300,000 pauses, about 7 ms here): let them sleep
             * before the next burst, which they would otherwise slow */
            if (c->threads > 1)
                nanosleep(&(struct timespec){0, 30000000L}, NULL);
            printf("{\"round\": %ld, \"config\": %d, \"steps\": %ld, \"psteps\": %.0f, "
                   "\"seconds\": %.6f, \"contacts_per_grain\": %.4f}\n",
                   round, (int)(c - cfg), steps, ps, s, per_grain);
            if (cycle > 0 && c->cycle_done >= cycle && c->psteps < total_psteps &&
                start(c, burst_psteps, cycle, warm, &err) != 0) {
                fprintf(stderr, "probe_interleave: %s: %s\n", c->scene, err.message);
                return 1;
            }
        }
        if (!ran)
            break;
    }
    for (int k = 0; k < nc; k++) {
        double pipe[GR_PIPE_COUNT];
        gr_sim_pipe_seconds(cfg[k].sim, pipe);
        printf("{\"config\": %d, \"threads\": %d, \"cpu\": %d, \"grains\": %ld, \"step\": %ld, "
               "\"state_hash\": \"%016llx\", \"sweeps\": %ld, \"sweep_overruns\": %ld, "
               "\"starts\": %d, \"pipe_seconds\": {",
               k, cfg[k].threads, cfg[k].cpu, gr_sim_grain_count(cfg[k].sim),
               gr_sim_step_count(cfg[k].sim), (unsigned long long)gr_sim_state_hash(cfg[k].sim),
               gr_sim_sweep_count(cfg[k].sim), gr_sim_sweep_overruns(cfg[k].sim), cfg[k].cycles);
        for (int q = 0; q < GR_PIPE_COUNT; q++)
            printf("%s\"%s\": %.4f", q ? ", " : "", gr_pipe_name(q),
                   cfg[k].pipe[q] + pipe[q] - cfg[k].pipe0[q]);
        printf("}}\n");
        gr_sim_free(cfg[k].sim);
    }
    return 0;
}
