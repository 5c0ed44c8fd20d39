/* One time step as a timed pipeline: integrate (the last step's pending
 * second half kick, this step's first and the drift, in one pass), neighbours
 * when needed, forces, checks; the grains' second half kick is left pending
 * (gr_kick_flush). */
#include <math.h>
#include <stddef.h>
#include <time.h>

#include "sim_internal.h"

double gr_wall_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

const char *gr_pipe_name(int pipe)
{
    static const char *names[GR_PIPE_COUNT] = {"neighbours", "forces", "integrate", "output",
                                               "walls"};
    return pipe >= 0 && pipe < GR_PIPE_COUNT ? names[pipe] : "?";
}

GrStatus gr_escape_error(GrSim *sim, long grain, GrError *err)
{
    GrError ignored = {0};
    gr_domain_sync(sim, &ignored); /* (on several ranks: the grain's id) */
    return gr_error_set(err, GR_ERR_UNSTABLE, NULL,
                        "stage %s, step %ld, t = %.9g s: grain %lld went through the base "
                        "plate outside the orifice",
                        gr_stage_label(sim), sim->run.step + 1, sim->run.time + sim->dt,
                        (long long)sim->s.id[grain]);
}

GrStatus gr_overlap_check(GrSim *sim, GrError *err)
{
    if (sim->max_overlap <= sim->overlap_limit) {
        if (sim->max_overlap > sim->run.max_overlap_acc)
            sim->run.max_overlap_acc = sim->max_overlap;
        return GR_OK;
    }
    long g = sim->max_overlap_grain;
    GrError ignored = {0};
    gr_domain_sync(sim, &ignored); /* (on several ranks: the grain's id) */
    return gr_error_set(err, GR_ERR_UNSTABLE, NULL,
                        "stage %s, step %ld, t = %.9g s: grain %lld overlaps by %.3g%% of "
                        "its diameter, beyond the limit of %.3g%% (numerics.max_overlap): "
                        "the contact law no longer describes these grains (the time step is "
                        "too large, or the load crushes them)",
                        gr_stage_label(sim), sim->run.step + 1, sim->run.time + sim->dt,
                        g >= 0 ? (long long)sim->s.id[g] : -1LL,
                        100.0 * sim->max_overlap / (2.0 * sim->s.pos[g >= 0 ? g : 0].w),
                        100.0 * sim->scene.numerics.max_overlap);
}

GrStatus gr_step(GrSim *sim, GrError *err)
{
    double t0 = gr_wall_seconds();
    double d2, pdisp;
    long esc;
    GrStatus st = gr_drift(sim, &d2, &pdisp, &esc, err);
    if (st != GR_OK)
        return st;
    if (esc >= 0)
        return gr_escape_error(sim, esc, err);
    double t1 = gr_wall_seconds();
    double half = 0.5 * sim->skin;
    if (sim->force_rebuild || d2 > half * half || pdisp > half) {
        st = gr_neigh_rebuild(sim, err);
        if (st != GR_OK)
            return st;
    }
    double t2 = gr_wall_seconds();
    gr_forces(sim);
    double t3 = gr_wall_seconds();
    st = gr_overlap_check(sim, err);
    if (st != GR_OK)
        return st;
    st = gr_integrate_second(sim, err);
    if (st != GR_OK)
        return st;
    sim->run.step++;
    sim->run.time += sim->dt;
    double t4 = gr_wall_seconds();
    sim->pipe_s[GR_PIPE_INTEGRATE] += (t1 - t0) + (t4 - t3);
    sim->pipe_s[GR_PIPE_NEIGHBOURS] += t2 - t1;
    sim->pipe_s[GR_PIPE_FORCES] += t3 - t2;
    return GR_OK;
}
