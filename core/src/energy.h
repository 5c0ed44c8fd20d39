/* Room: the energy guard (energy.c). Its state is GrRun's energy_bound,
 * energy_floor and energy_stale, written only through these functions and by
 * the stage machine's staleness flag. */
#ifndef GRANARY_ENERGY_H
#define GRANARY_ENERGY_H

#include "granary/sim.h"

/* energy.c: the energy guard. reset takes the state now as the reference
 * (after anything that adds energy: a stage's start, a fill batch, the
 * piston's ramp, a velocity set from outside); check answers GR_ERR_UNSTABLE
 * when the kinetic energy exceeds twice what the balance allows. Both read
 * velocities: flush the pending kick first. */
void gr_energy_reset(GrSim *sim);
GrStatus gr_energy_check(GrSim *sim, GrError *err);
/* The grains' kinetic energy (translation and rotation), summed per slab in
 * slab order over the ranks (the series' value; needs no gather). */
double gr_energy_kinetic(GrSim *sim);

#endif
