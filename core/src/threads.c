/* Threads pinned to CPUs while the engine runs (GrRunOptions.pin_threads).
 *
 * Each thread keeps its block of slabs from step to step: the records it
 * wrote in one pass are the ones it reads in the next, in its own core's
 * cache, and the cut between the blocks is sized by the speed each thread
 * measured. A thread the kernel's scheduler moves to the other core leaves its
 * cache behind and carries the other core's speed into its measurement; on a
 * virtual machine whose cores run at different speeds for minutes, the cut is
 * then wrong in both directions by turns. Measured with both in one process
 * (tests/bench/RESULTS.md, "Two threads against one"), pinned threads gave
 * 1% more of what the two cores give alone while the cores ran alike, and 4
 * to 8% more while one ran 20 to 30% slower than the other.
 *
 * Only for the length of a call into the stage loop: the caller's thread gets
 * its own CPU set back, and so do the OpenMP team's, so a program that runs
 * other work between runs sees no trace of it. */
#define _GNU_SOURCE
#include "sim_internal.h"

#include <omp.h>
#include <stdlib.h>

/* The engine's parallel regions share work by a cut made for the team it
 * asked for: a team OpenMP shrinks (OMP_DYNAMIC, OMP_THREAD_LIMIT, a nested
 * level) would leave slabs nobody takes, and the threads waiting for them
 * spin for ever. So the engine turns dynamic adjustment off for the calling
 * thread while it works (that thread's own setting, given back after) and
 * asks the runtime what team it grants; it runs with that many. */
int gr_threads_enter(void)
{
    int dyn = omp_get_dynamic();
    omp_set_dynamic(0);
    return dyn;
}

void gr_threads_leave(int saved)
{
    omp_set_dynamic(saved);
}

int gr_threads_granted(int nt)
{
    if (nt < 2)
        return 1;
    int got = 1;
#pragma omp parallel num_threads(nt)
    {
#pragma omp single
        got = omp_get_num_threads();
    }
    return got > 0 ? got : 1;
}

#ifdef __linux__
#include <sched.h>

struct GrPinned {
    cpu_set_t saved; /* the caller's thread's set, given to every thread back */
    int nt;
};

GrPinned *gr_threads_pin(const GrSim *sim)
{
    const int nt = sim->threads;
    if (!sim->pin_threads || nt < 2 || omp_get_proc_bind() != omp_proc_bind_false)
        return NULL; /* one thread, or OpenMP binds them itself (OMP_PROC_BIND) */
    GrPinned *p = malloc(sizeof *p);
    if (!p)
        return NULL; /* pinning is a speed-up, not a need: run unpinned */
    if (sched_getaffinity(0, sizeof p->saved, &p->saved) != 0 || CPU_COUNT(&p->saved) < nt) {
        free(p); /* more threads than CPUs: let the scheduler share them */
        return NULL;
    }
    int cpus[CPU_SETSIZE], m = 0;
    for (int c = 0; c < CPU_SETSIZE; c++)
        if (CPU_ISSET(c, &p->saved))
            cpus[m++] = c;
    const int first = sim->first_cpu > 0 ? sim->first_cpu : 0;
    p->nt = nt;
#pragma omp parallel num_threads(nt)
    {
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(cpus[(first + omp_get_thread_num()) % m], &one);
        /* a refusal leaves that thread where it was: slower, still correct */
        (void)sched_setaffinity(0, sizeof one, &one);
    }
    return p;
}

int gr_cpu_count(void)
{
    cpu_set_t set;
    return sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : omp_get_num_procs();
}

void gr_threads_unpin(GrPinned *p)
{
    if (!p)
        return;
#pragma omp parallel num_threads(p->nt)
    (void)sched_setaffinity(0, sizeof p->saved, &p->saved);
    free(p);
}

#else /* no CPU sets: the scheduler places the threads */

int gr_cpu_count(void)
{
    return omp_get_num_procs();
}

GrPinned *gr_threads_pin(const GrSim *sim)
{
    (void)sim;
    return NULL;
}

void gr_threads_unpin(GrPinned *p)
{
    (void)p;
}

#endif
