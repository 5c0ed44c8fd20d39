/* The simulation: create from a scene, run its stages, observe, save and restore.
 *
 * A GrSim owns all engine state; there is no global state, so several
 * simulations may run in one process (the daemon runs jobs side by side).
 * Everything the engine measures reaches the caller through a GrObserver:
 * the engine never writes files itself. */
#ifndef GRANARY_SIM_H
#define GRANARY_SIM_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>

#include "granary/error.h"
#include "granary/scene.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct GrSim GrSim;

typedef struct GrRunOptions {
    int threads; /* OpenMP threads for this simulation; 0 = the OpenMP default */
    /* Pin the threads one to a CPU while the engine runs: thread k on the
     * (first_cpu + k)-th CPU this process may use (mod their number), the
     * caller's thread and the team's getting their CPU sets back after each
     * gr_sim_run or gr_sim_advance. Off unless asked: a library does not move
     * its caller's threads. Ignored with one thread, with more threads than
     * CPUs, and when OpenMP binds threads itself (OMP_PROC_BIND). */
    int pin_threads;
    int first_cpu;
    /* Steps per sweep over the slabs (0 = the engine's default, 1 = one step
     * at a time): several steps in one sweep use each slab's records while
     * they are in cache, for the same bits as single steps (core/ENGINE.md). */
    int sweep_steps;
    /* A pointer to an MPI_Comm (built with GRANARY_HAVE_MPI) whose ranks all
     * run this scene with the same options, each with its share of the slabs
     * along z: the results are the same bits on any number of ranks. NULL:
     * one process. Observers are called on rank 0 only. */
    void *comm;
} GrRunOptions;

/* The CPUs this process may run on (its affinity mask): what pin_threads
 * counts first_cpu in. */
int gr_cpu_count(void);

/* ---- what the observer receives ---------------------------------------- */

/* Geometry facts the measurements need, derived from the scene's walls. */
typedef struct GrSiloInfo {
    int has_silo;          /* 1 when the scene has a cylinder and a base */
    double center[2];      /* axis (m) */
    double silo_radius;    /* Rs (m) */
    double orifice_radius; /* D/2 (m) */
    double base_z;         /* m */
    double grain_diameter; /* mean d (m) */
    double grain_mass;     /* mean m (kg) */
    double grain_density;  /* kg/m3 */
} GrSiloInfo;

/* The settled packing, measured once as the paper does, before the piston is
 * laid or the plug removed (gr_packing_measure in fields.c: the one place
 * these quantities are defined). */
typedef struct GrPackingInfo {
    long grains;           /* in the silo */
    double fill_height;    /* h (m above the base): the mean free surface (the top of the
                              highest grain in each 2d x 2d cell of the cross-section,
                              averaged), or the piston's face for a piston there from the start */
    double bulk_density;   /* rho_b (kg/m3) = grain mass in the silo / (pi Rs^2 h) */
    double solid_fraction; /* grain volume in the silo / (pi Rs^2 h) */
    double w_d;            /* W_D (kg) = 2 pi Rs^3 rho_b, the paper's unit of overweight */
    double beverloo_rate;  /* Q_B (grains/s) = C rho_b sqrt(g) (D - k d)^(5/2) / m */
    double piston_mass;    /* kg as laid, 0 without a piston */
    double overweight;     /* W / W_D = piston_mass / w_d, 0 without a piston */
} GrPackingInfo;

typedef enum GrEventType { GR_EVENT_STAGE_BEGIN, GR_EVENT_STAGE_END, GR_EVENT_RUN_END } GrEventType;

typedef struct GrStageEvent {
    GrEventType type;
    int stage; /* index into scene stages */
    const char *name;
    GrStageType stage_type;
    long step;
    double time;
    const char *reason;           /* STAGE_END: "condition", "max_time", "stall", "instant" */
    const GrPackingInfo *packing; /* at the discharge's STAGE_BEGIN, else NULL */
} GrStageEvent;

/* One sample of the global series. */
typedef struct GrSeriesRecord {
    long step;
    double time; /* s */
    int stage;
    long grains;            /* active grains in the scene */
    long grains_in_silo;    /* centre above the base plane */
    long discharged;        /* grains that left through the orifice since t = 0 */
    double kinetic_energy;  /* J, translational + rotational, grains only */
    double bottom_force;    /* N, vertical force of the grains on the base (plate and rim) */
    double bottom_pressure; /* Pa, bottom_force / annulus area pi (Rs^2 - R0^2) */
    double piston_z;        /* m, NaN without an active piston */
    double piston_v;        /* m/s */
    double piston_force;    /* N, upward force of the grains on the piston */
    double max_overlap;     /* fraction of d, largest overlap since the last sample */
    long contacts;          /* grain-grain contacts now */
} GrSeriesRecord;

/* Azimuthally averaged (r, z) fields of one snapshot, row-major [iz][ir].
 * Averages are over grains whose centre lies in the bin; bins without a grain
 * hold count 0 and value 0. Pressure is the contact-stress pressure
 * -tr(sigma)/3 of the bin's grains' contacts per bin volume. */
typedef struct GrFieldSnapshot {
    long step;
    double time;
    long grains_in_silo;
    int nr, nz;
    double bin_size;       /* m */
    double z0;             /* m, bottom of the grid (the base plane) */
    const float *count;    /* grains (centres) in the bin */
    const float *vz;       /* m/s mean */
    const float *vr;       /* m/s mean, outward positive */
    const float *density;  /* solid fraction: grain volume of centres in bin / bin volume */
    const float *pressure; /* Pa */
} GrFieldSnapshot;

/* Full particle data of one snapshot (arrays of n, 3n). Gone grains are absent;
 * id identifies a grain across snapshots. */
typedef struct GrParticleSnapshot {
    long step;
    double time;
    long n;
    const int64_t *id;
    const double *position;
    const double *velocity;
    const double *angular_velocity; /* NULL when the scene has no rotation */
    const double *radius;
} GrParticleSnapshot;

typedef struct GrProgress {
    int stage;
    const char *stage_name;
    int nstages;
    double stage_fraction; /* 0..1 estimate */
    double fraction;       /* 0..1 of the whole run, weighted by stage */
    long step;
    double time;
    long grains;
    long grains_in_silo;
    double particle_steps_per_s; /* over the last progress interval */
    double eta_s;                /* wall seconds, < 0 when unknown */
    double wall_s;               /* since the run started */
    const double *stage_seconds; /* time per pipeline stage, GR_PIPE_COUNT values */
} GrProgress;

/* Pipeline stages of one step, timed into GrProgress.stage_seconds. */
enum {
    GR_PIPE_NEIGHBOURS, /* rebuilds: sort, cells, pairs, carried histories */
    GR_PIPE_FORCES,     /* grain-grain and grain-wall contacts */
    GR_PIPE_INTEGRATE,  /* both half kicks and the drift */
    GR_PIPE_OUTPUT,     /* samples, fields, snapshots, stage checks, callbacks */
    GR_PIPE_WALLS,      /* the grain-wall contacts within FORCES, summed over threads */
    GR_PIPE_COUNT
};
const char *gr_pipe_name(int pipe);

/* Callbacks return 0 to go on; non-zero stops the run with err (set it) or, when
 * err is left GR_OK, with GR_ERR_INTERRUPTED. Any callback may be NULL. On
 * several ranks (GrRunOptions.comm) they run on rank 0 only; the simulation's
 * grains are whole there in on_event and on_sync; on_field and on_particles
 * get snapshots rank 0 made from records gathered onto it, on_series and
 * on_progress records reduced over the ranks. */
typedef struct GrObserver {
    void *user;
    int (*on_event)(void *user, const GrStageEvent *ev, GrError *err);
    int (*on_series)(void *user, const GrSeriesRecord *rec, GrError *err);
    int (*on_field)(void *user, const GrFieldSnapshot *snap, GrError *err);
    int (*on_particles)(void *user, const GrParticleSnapshot *snap, GrError *err);
    int (*on_progress)(void *user, const GrProgress *p, GrError *err);
    /* At each sync point (every numerics.sync_every steps, and at stage
     * boundaries) the state is canonical: a checkpoint taken here (gr_sim_save)
     * continues bit for bit like the uninterrupted run. */
    int (*on_sync)(void *user, GrSim *sim, GrError *err);
    double progress_interval_s; /* wall seconds between on_progress calls; 0 = 1 s */
    /* A stop request (a signal handler's flag, NULL none): polled before
     * every step or sweep; once non-zero the run stops there with
     * GR_ERR_INTERRUPTED, as when a callback asks it to. */
    const volatile sig_atomic_t *stop;
} GrObserver;

/* ---- lifecycle ----------------------------------------------------------- */

/* Builds the engine for a scene. It keeps what it needs (the explicit grains
 * go into its store), so the caller may free the scene's grain arrays as soon
 * as this returns. */
GrSim *gr_sim_create(const GrScene *scene, const GrRunOptions *opt, GrError *err);
/* gr_sim_create that frees the scene's grain arrays (gr_scene_free, grains.n
 * kept) as soon as the grains are in the engine, before its first neighbour
 * build: a large listed packing is then never held twice at the peak. The
 * arrays are freed whether or not the creation succeeds. */
GrSim *gr_sim_create_freeing(GrScene *scene, const GrRunOptions *opt, GrError *err);
void gr_sim_free(GrSim *sim);

/* Runs the remaining stages to the end. Returns GR_OK when the last stage ended;
 * on any error the state is left as it was at the failure, for inspection. */
GrStatus gr_sim_run(GrSim *sim, const GrObserver *obs, GrError *err);

/* Advances exactly nsteps steps within the current stage logic, without stage
 * transitions firing observers other than obs (may be NULL). For tests. */
GrStatus gr_sim_advance(GrSim *sim, long nsteps, const GrObserver *obs, GrError *err);

/* ---- inspection (tests, measurements) ----------------------------------- */

long gr_sim_step_count(const GrSim *sim);
double gr_sim_time(const GrSim *sim);
int gr_sim_stage(const GrSim *sim); /* current stage index, nstages when done */
/* The scene the engine runs, without its explicit grain arrays: grains.n is
 * kept, the arrays are NULL (the grains are in the engine). */
const GrScene *gr_sim_scene(const GrSim *sim);
GrSiloInfo gr_sim_silo_info(const GrSim *sim);

/* Active grains, in the engine's current (spatially sorted) order. */
long gr_sim_grain_count(const GrSim *sim);
typedef struct GrGrain {
    int64_t id;
    double x[3], v[3], w[3];
    double radius;
    double f[3], t[3]; /* last force and torque, gravity included */
} GrGrain;
/* Index lookup by id: returns -1 when the grain is gone. O(N). */
long gr_sim_find_grain(const GrSim *sim, int64_t id);
GrGrain gr_sim_grain(const GrSim *sim, long index);
void gr_sim_set_grain_velocity(GrSim *sim, long index, const double v[3], const double w[3]);

/* Piston state; returns 0 when there is no active piston. */
int gr_sim_piston(const GrSim *sim, double *z, double *v, double *force);

/* Measurements over the current state. */
double gr_sim_kinetic_energy(const GrSim *sim); /* J */
/* The threads the engine runs with: those OpenMP granted at creation, dynamic
 * adjustment off (fewer than asked under OMP_THREAD_LIMIT, say); *asked (may
 * be NULL) gets what was asked. */
int gr_sim_threads(const GrSim *sim, int *asked);
double gr_sim_max_overlap(const GrSim *sim); /* fraction of d, in the last force pass */
long gr_sim_contact_count(const GrSim *sim);
/* Wall seconds spent in each pipeline part since the simulation was made. */
void gr_sim_pipe_seconds(const GrSim *sim, double out[GR_PIPE_COUNT]);
/* Bytes the engine holds for grains, neighbour list, contact histories and
 * scratch (not the scene, nor output buffers). */
size_t gr_sim_memory_bytes(const GrSim *sim);
/* Sweeps run (of several steps each), and sweeps that found afterwards a grain past the
 * neighbour list's reach (skin/2 from where the list was built: the margin
 * taken before the sweep was not enough; the run then goes on one step at a
 * time). Overruns should stay 0; a scene where they do not should say so. */
long gr_sim_sweep_count(const GrSim *sim);
long gr_sim_sweep_overruns(const GrSim *sim);
/* The ranks (GrRunOptions.comm) at the last rebuild: their number, this
 * one's, its global slabs [slab0, slab1) of slabs, the ghost grains it
 * received and the bytes it sent and received in the last step's exchange,
 * the cuts made (one per rebuild), and the heights of the faces between rank
 * r - 1 and rank r in face_z[r - 1] (up to 63 faces; NAN for a face in an
 * empty layer); wall seconds this rank spent in the per-step exchanges and
 * gathers (waiting for the others included) and in the whole-store gathers
 * (before the state is read), and their bytes received; the grains it holds
 * (its own and its two ghost slabs) of the scene's, the grains it received
 * from other ranks at all rebuilds, and the wall seconds of the rebuilds'
 * reductions, exchange and sort (migrate.c; the pair scan not included);
 * the ghosts and exchange bytes per step averaged over the run; the largest
 * and smallest rank's busy seconds (kicks, drift and force pass, waiting
 * excluded) over the windows the cuts measured. ranks = 1 on one process. */
typedef struct GrRanksInfo {
    int ranks, rank, slabs, slab0, slab1;
    long ghosts, cuts, syncs;
    double exchange_bytes;
    double step_comm_s, sync_s, sync_bytes;
    double face_z[63];
    long held, grains, migrated;
    double rebuild_s;
    double mean_ghosts, mean_exchange_bytes;
    double busy_max_s, busy_min_s;
    long root_gathers; /* gathers of the snapshots' records onto rank 0 alone */
    double root_gather_s, root_gather_bytes;
} GrRanksInfo;
GrRanksInfo gr_sim_ranks(const GrSim *sim);
/* Vertical force of grains on a wall (N) in the last force pass. */
double gr_sim_wall_force_z(const GrSim *sim, int wall);
/* Total force vector on a wall. */
void gr_sim_wall_force(const GrSim *sim, int wall, double f[3]);
GrPackingInfo gr_sim_packing_info(const GrSim *sim);
/* FNV-1a hash of positions, velocities and angular velocities in id order:
 * equal hashes mean bitwise equal states. */
uint64_t gr_sim_state_hash(const GrSim *sim);

/* ---- save / restore -------------------------------------------------------
 * A GrState is everything needed to continue a run bit for bit: grains,
 * contact histories, piston, stage progress, counters and the random stream.
 * Take it in on_sync (or after a stage ended). The formats layer stores it. */
enum { GR_STATE_NINT = 32, GR_STATE_NREAL = 32 };
/* The scene parts a state depends on, hashed one by one so that a mismatch
 * names what differs: seed and gravity, materials, grains, numerics, the
 * stages run so far, then the walls present in the state (a piston not yet
 * laid is not), their count and one hash each. */
enum {
    GR_PART_BASE,
    GR_PART_MATERIALS,
    GR_PART_GRAINS,
    GR_PART_FIXED, /* the parts above are fixed for a whole run */
    GR_PART_NUMERICS = GR_PART_FIXED,
    GR_PART_STAGES,
    GR_PART_NWALLS,
    GR_PART_WALLS,
    GR_STATE_NPARTS = GR_PART_WALLS + GR_MAX_WALLS
};
typedef struct GrState {
    uint64_t scene_hash;             /* of all the parts below */
    uint64_t parts[GR_STATE_NPARTS]; /* see GR_PART_* */
    long n;
    int64_t *id;
    double *position, *velocity, *angular_velocity; /* 3n */
    double *force, *torque; /* 3n: the last forces, which velocity Verlet's next half kick needs */
    double *radius;         /* n */
    int32_t *material;      /* n */
    long npairs;            /* grain-grain contact histories, keyed by ids (a < b) */
    int64_t *pair_a, *pair_b;
    double *pair_xi; /* 3 npairs, in the orientation of a relative to b */
    long nwall;      /* grain-wall histories */
    int64_t *wall_grain;
    int32_t *wall_index;
    double *wall_xi; /* 3 nwall */
    long nexits;     /* exit times of discharged grains so far (for Q) */
    double *exit_time;
    uint64_t ints[GR_STATE_NINT]; /* opaque engine counters */
    double reals[GR_STATE_NREAL]; /* opaque engine scalars */
} GrState;

GrStatus gr_sim_save(const GrSim *sim, GrState *out, GrError *err);
void gr_state_free(GrState *state);
/* A simulation of scene continued from state. The scene must match the one the
 * state was saved from in materials, grains, numerics, the walls present at the
 * save and its stages up to the saved stage (GR_ERR_MISMATCH otherwise, with
 * the part that differs named); later stages may differ, and so may a piston not
 * yet laid (its mass, or whether there is one at all): a packing settled without
 * a piston starts a forced discharge of the same silo and the other way round.
 * Wall indices in the state count the walls present, in order. */
GrSim *gr_sim_restore(const GrScene *scene, const GrRunOptions *opt, const GrState *state,
                      GrError *err);
/* The hash a state of this scene would carry when saved at the given stage. */
uint64_t gr_scene_state_hash(const GrScene *scene, int stage);

const char *gr_version(void);

#ifdef __cplusplus
}
#endif
#endif
