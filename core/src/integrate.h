/* Room: the grains' time integration (integrate.c) and the single step
 * (step.c). Writes the store's velocities and positions, the pending kick
 * and the last drift's margins (GrSim.kick_pending, last_d2, last_v2,
 * prev_v2) and the exits (GrSim.exit_time, GrRun's discharge counts). */
#ifndef GRANARY_INTEGRATE_H
#define GRANARY_INTEGRATE_H

#include "granary/sim.h"
#include "team.h"

/* integrate.c */
/* The grains' second half kick is left pending (GrSim.kick_pending) and done
 * in the same pass as the next step's first one; whatever reads velocities
 * between steps calls gr_kick_flush first. */
GrStatus gr_integrate_first(GrSim *sim, double *max_disp2, double *piston_disp, long *escaped,
                            GrError *err);
GrStatus gr_integrate_second(GrSim *sim, GrError *err);
/* Grains [i0, i1): the pending second half kick when pending, the first half
 * kick and the drift, forces cleared (what gr_integrate_first does to all). */
void gr_kick_drift(GrSim *sim, long i0, long i1, int pending, GrDrift *acc);
/* A step's drift, from the n ranges that made it: their sum in *tot, the
 * non-finite state error, the largest displacement and speeds kept for the
 * next sweep's margin, the grains that left recorded at the step's end. */
GrStatus gr_drift_done(GrSim *sim, const GrDrift *parts, int n, GrDrift *tot, GrError *err);
GrStatus gr_kick_flush(GrSim *sim, GrError *err);
/* The pending kick of this rank's own grains only, without the gather (for
 * readers that reduce over the ranks: the energy guard). */
GrStatus gr_kick_flush_own(GrSim *sim, GrError *err);
double gr_kinetic_energy(const GrSim *sim);
long gr_count_grains(const GrSim *sim, long *in_silo);
/* Adds grains [i0, i1) still in the scene to count[0], those of them above
 * the base plane to count[1]. */
void gr_count_range(const GrSim *sim, long i0, long i1, long count[2]);
long gr_grains_in_silo(const GrSim *sim);

/* step.c */
GrStatus gr_step(GrSim *sim, GrError *err);
/* The error that stops a step when a grain went through the base plate
 * outside the orifice; after a force pass, the error when its largest overlap
 * (sim->max_overlap and its grain) is beyond the limit, else that overlap
 * kept in the stage's largest. */
GrStatus gr_escape_error(GrSim *sim, long grain, GrError *err);
GrStatus gr_overlap_check(GrSim *sim, GrError *err);

#endif
