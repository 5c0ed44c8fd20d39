/* Engine internals shared by the files of core/src: the particle store, the
 * neighbour list with its contact histories, the wall contacts, the piston and
 * the run state. One GrSim owns all of it; nothing here is global.
 *
 * Layout for the cache and for growth past one machine:
 * - grains are stored as arrays of 4-double records (position+radius,
 *   velocity+inverse mass, ...), re-sorted along the cell grid (z-major) at
 *   every neighbour rebuild, so neighbours sit close in memory;
 * - the force loop works on slabs: contiguous index ranges of whole z-layers
 *   of cells. Pairs of slab k only touch slabs k and k+1, so even slabs run in
 *   parallel, then odd ones, with no atomics and no per-thread force copies.
 *   The same cut along z is where MPI subdomains (with ghost grains at the
 *   faces) will go. Slab boundaries depend on the grains only, never on the
 *   thread count, so results are bitwise the same for any number of threads. */
#ifndef GRANARY_SIM_INTERNAL_H
#define GRANARY_SIM_INTERNAL_H

#include <sched.h>
#include <stdint.h>

#include "granary/scene.h"
#include "granary/sim.h"

typedef struct GrV4 {
    double x, y, z, w;
} GrV4;

/* Per material pair: the constants of the Hertz law. */
typedef struct GrPairCoef {
    double ystar;  /* effective Young's modulus Y* (Pa) */
    double gstar;  /* effective shear modulus G* (Pa) */
    double gfac;   /* -2 sqrt(5/6) beta >= 0, damping factor */
    double mu;     /* Coulomb friction */
    double gn_fac; /* gfac sqrt(2 Y*): gamma_n = gn_fac sqrt(m* sqrt(R* delta)) */
    double gt_fac; /* gfac sqrt(8 G*) */
} GrPairCoef;

/* A grain whose radius is 0 has left the scene: it is parked far away until
 * the next rebuild compacts it out, so the force loop needs no extra test. */
#define GR_GONE(p) ((p).w == 0.0)
#define GR_PARK_Z (-1.0e9)

/* At most this many threads share the force pass. */
#define GR_MAX_OWNERS 64
/* At most this many slabs (neighbour.c cuts them: up to 64, more in large
 * scenes, so that the few a multi-step sweep works on at once stay in cache). */
#define GR_MAX_SLABS 512
/* At most this many steps in one sweep (sweep.c), and the default. */
#define GR_SWEEP_MAX 8
#define GR_SWEEP_DEFAULT 6

typedef struct GrStore {
    long n, cap;
    GrV4 *pos;  /* x, y, z, radius */
    GrV4 *vel;  /* vx, vy, vz, 1/m */
    GrV4 *omg;  /* wx, wy, wz, 1/I       (NULL without rotation) */
    GrV4 *frc;  /* fx, fy, fz, virial sum c F_n (for the contact pressure) */
    GrV4 *trq;  /* tx, ty, tz, unused    (NULL without rotation) */
    float *ref; /* 3n: positions at the last rebuild */
    int64_t *id;
    int32_t *mat;
} GrStore;

/* What one slab's force pass found: the largest overlap and its grain, the
 * contacts, the seconds in the wall contacts. One cache line per slab. */
typedef struct GrSlabStat {
    double max_overlap;
    long max_grain;
    long contacts;
    double wall_s;
    char pad[32];
} GrSlabStat;

/* What one range's kicks and drift found: the largest squared displacement
 * since the last rebuild and squared speed, grains that left, the last grain
 * through the plate outside the orifice (index + 1, 0 none), a non-finite
 * state. One cache line per range. */
typedef struct GrDrift {
    double dmax, vmax;
    long exits, esc;
    int bad;
    char pad[28];
} GrDrift;

/* A grain-grain pair found in contact by the force pass: grains i < j and the
 * pair's index p in the neighbour list (for its history). A thread lists the
 * contacts of one slab at a time in its own buffer (GrNeigh.cont), with room
 * for the slab's pairs: no locking, and a buffer that stays in cache. */
typedef struct GrContactRef {
    int32_t i, j, p;
} GrContactRef;

/* One grain near one wall. Sorted by grain index (then wall). */
typedef struct GrWallHit {
    int32_t grain;
    int32_t wall;
    double xi[3];
    double f[3]; /* force of the grain on the wall in the last pass */
} GrWallHit;

typedef struct GrNeigh {
    /* half list in CSR form: pairs (i, j > i) */
    int32_t *start; /* n + 1 */
    int32_t *j;
    double *xi;    /* 3 per pair */
    uint8_t *live; /* per pair: touched in the last force pass (its xi may be non-zero) */
    int32_t *pi;   /* i of each pair: the force pass walks the pairs flat */
    GrContactRef *cont[GR_MAX_OWNERS]; /* per thread: the contacts of the slab at hand */
    long cont_cap[GR_MAX_OWNERS];
    long npairs, cap;
    long start_cap;
    long nlist_grains; /* grains present when the list was built */
    int one_mat;       /* the material of every grain in the list, -1 mixed */
    /* cells */
    double cell; /* cell edge (m) */
    double lo[3];
    int dims[3];
    long ncells, cells_cap;
    int32_t *cell_start; /* ncells + 1 */
    /* slabs */
    int nslab;
    int32_t slab_start[GR_MAX_SLABS + 2];
    /* which thread does which slabs: thread t the contiguous block
     * own[t] .. own[t+1]-1, balanced by work at each rebuild. Only who does
     * the work depends on the thread count, never the order of any sum. */
    int nown; /* 0 until the first rebuild: use gr_owners */
    int32_t own[GR_MAX_OWNERS + 1];
    /* measured balance: each thread's busy seconds in the force pass and the
     * kicks since the last cut, against the modelled cost of its block, give
     * its speed relative to the others (cores of a shared machine differ), by
     * which the next cut is weighted */
    double busy[GR_MAX_OWNERS];
    double block_cost[GR_MAX_OWNERS]; /* modelled cost of each block per step */
    double speed[GR_MAX_OWNERS];      /* relative speeds, mean 1; 0 = not measured yet */
    long busy_steps;                  /* force passes since the last cut */
    /* modelled cost of each slab's kicks [0] and force operation [1] per
     * step: a sweep's blocks share the slabs as they come (sweep.c), and
     * their speeds are measured against the work each did */
    double slab_cost[GR_MAX_SLABS][2];
    /* the hand-over at each cut between blocks (gr_forces): the force pass's
     * number once the even slab beside the cut has run, one cache line each */
    struct {
        _Atomic long epoch;
        char pad[56];
    } cut_flag[GR_MAX_OWNERS + 1];
    long cut_epoch;
    /* the force pass prefetches the next chunk's histories and force records
     * (set at each rebuild when the records and histories outgrow the cache) */
    int prefetch;
    /* wall contacts */
    GrWallHit *hits;
    long nhits, hits_cap;
    int32_t slab_hit_start[GR_MAX_SLABS + 2];
    /* carried histories */
    long ncarry; /* histories waiting for the next list, at the front of pi, j, xi */
    GrWallHit *wcarry;
    long nwcarry, wcarry_cap;
    /* scratch for sorting */
    int32_t *order;   /* new -> old */
    int32_t *inverse; /* old -> new, -1 gone */
    int32_t *cellof;
    void *scratch;
    long scratch_cap;
    long rebuilds;
    int restored; /* carries were set by gr_sim_restore: keep them */
} GrNeigh;

typedef struct GrPiston {
    int wall; /* index of the piston wall, -1 none */
    int active;
    double z, v, f; /* lower face height, velocity, grains' upward force */
    double mass;
    double z_ref;  /* at the last rebuild */
    double t_laid; /* s, when add_piston laid it */
    double ramp;   /* s, its weight grows linearly from 0 over this time */
    int brake;     /* 1 once the flow has stopped: a viscous brake brings it to rest
                      (GR_PISTON_BRAKE_TIME, integrate.c) */
} GrPiston;

/* The brake's time constant (s): after the flow has stopped, the piston on the
 * last grains is brought to rest by a force -M v / GR_PISTON_BRAKE_TIME. */
#define GR_PISTON_BRAKE_TIME 2e-3

/* Run progress: everything the stage machine needs to continue exactly. */
typedef struct GrRun {
    int stage;
    int stage_begun;
    double stage_t0;
    long step;
    double time;
    /* fill */
    long inserted;
    long batch_first;   /* first id of the last batch */
    double batch_floor; /* bottom of the last batch's slab */
    int batch_active;
    int64_t next_id;
    uint64_t rng[4];
    /* discharge */
    long discharged;
    double last_exit_time;
    long grains_at_start;
    /* outputs */
    double next_series;
    long fields_nr, fields_nz;
    double fields_z0;
    double max_overlap_acc;
    long last_sync_step;
    double settle_ke0, settle_ke; /* J: whole scene at the settle's start, per grain now */
    long in_silo;                 /* at the last discharge check */
    double particle_steps;        /* sum of grains over steps, for the speed */
    /* the settled packing (gr_packing_measure), measured once */
    GrPackingInfo packing;
    int have_packing;
    /* the energy guard (energy.c): the reference K + U + P, a floor, and
     * whether the next check takes a new reference instead */
    double energy_bound, energy_floor;
    int energy_stale;
    /* s: when the flow stopped under a piston and its brake came on, -1 before */
    double rest_t0;
} GrRun;

struct GrSim {
    GrScene scene; /* the caller's, without the explicit grain arrays (n kept) */
    uint64_t scene_fixed[GR_PART_FIXED]; /* state hashes of the parts fixed for the run */
    int threads;                         /* the team granted (gr_threads_granted) */
    int threads_asked;                   /* GrRunOptions.threads, or OpenMP's default */
    int pin_threads, first_cpu;          /* GrRunOptions: threads.c */
    int rotation;                        /* any pair with friction */
    int nmat;
    GrPairCoef coef[GR_MAX_MATERIALS][GR_MAX_MATERIALS];
    double gravity[3];
    double dt;
    double skin;
    double rmax;
    double overlap_limit; /* absolute, m */
    int mono;             /* every grain of one radius and one density */
    double mono_rstar, mono_mstar;
    GrStore s;
    GrNeigh nb;
    GrPiston piston;
    int plugged[GR_MAX_WALLS];
    GrRun run;
    GrSiloInfo silo;
    int base_wall; /* -1 none */
    int cyl_wall;  /* -1 none */
    double exit_z; /* grains below leave */
    int force_rebuild;
    int setup_pass; /* the forces at t = 0: histories read, not advanced (contact.h) */
    int want_virial;
    int kick_pending; /* the grains' second half kick of the last step is not done yet */
    /* the last drift's largest squared displacement since the rebuild (0
     * right after one), and the largest squared speeds of the last two drifts
     * (infinite after the state was set from outside: the next step is a
     * single one, which measures them): what a sweep's margin starts from */
    double last_d2, last_v2, prev_v2;
    int sweep_steps; /* GrRunOptions: steps per sweep, 1 = none */
    int sweep_off;   /* after an overrun: single steps for the rest of the run */
    long sweeps, sweep_overruns;
    struct GrSweep *sweep; /* sweep.c's buffers, made at the first sweep */
    /* measurements of the last force pass */
    double max_overlap; /* m */
    long max_overlap_grain;
    long contacts;
    double wall_force[GR_MAX_WALLS][3];
    double *exit_time;
    long nexits, exits_cap;
    /* output buffers (allocated only when the scene asks) */
    float *field_buf;
    double *snap_buf;
    double *particle_buf;
    int64_t *snap_id;
    double pipe_s[GR_PIPE_COUNT];
};

/* store.c */
GrStatus gr_store_reserve(GrStore *s, long cap, int rotation, GrError *err);
void gr_store_free(GrStore *s);
long gr_store_add(GrSim *sim, const double x[3], const double v[3], const double w[3],
                  double radius, int mat, int64_t id);

/* neighbour.c */
GrStatus gr_neigh_rebuild(GrSim *sim, GrError *err);
/* Room for n carried histories before the first rebuild (a restored state). */
GrStatus gr_neigh_reserve_carries(GrSim *sim, long n, GrError *err);
void gr_neigh_free(GrNeigh *nb);

/* forces.c */
void gr_forces(GrSim *sim);
/* Slab k's pairs and wall contacts on their own, as gr_forces runs them (the
 * order of the sums is the caller's to keep), with the contact virial when vir. */
void gr_slab_forces(GrSim *sim, int k, int vir, GrSlabStat *st, GrContactRef *cont);
/* After a force pass: its slabs' findings summed in slab order (largest
 * overlap, contacts, wall seconds), and the walls' forces from their hits
 * (the piston's force among them). */
void gr_slab_stats_done(GrSim *sim, const GrSlabStat *st);
void gr_wall_forces_done(GrSim *sim);

/* walls.c: candidate test and contact geometry */
int gr_wall_near(const GrSim *sim, int wall, const GrV4 *p, double margin);
/* Contact of grain p with wall: returns overlap delta > 0 with the unit normal n
 * (from the wall to the grain) and the wall's velocity at the contact. */
double gr_wall_contact(const GrSim *sim, int wall, const GrV4 *p, double n[3], double vw[3]);

/* energy.c: the energy guard. reset takes the state now as the reference
 * (after anything that adds energy: a stage's start, a fill batch, the
 * piston's ramp, a velocity set from outside); check answers GR_ERR_UNSTABLE
 * when the kinetic energy exceeds twice what the balance allows. Both read
 * velocities: flush the pending kick first. */
void gr_energy_reset(GrSim *sim);
GrStatus gr_energy_check(GrSim *sim, GrError *err);

/* integrate.c */
double gr_piston_weight_factor(const GrSim *sim, double t);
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
/* The piston's half kick with its weight at time t, and the error when its
 * state is not finite after step number step, ending at t. */
void gr_piston_kick(GrSim *sim, double t);
GrStatus gr_piston_check(GrSim *sim, long step, double t, GrError *err);
GrStatus gr_kick_flush(GrSim *sim, GrError *err);
double gr_kinetic_energy(const GrSim *sim);
long gr_count_grains(const GrSim *sim, long *in_silo);
long gr_grains_in_silo(const GrSim *sim);
/* An observer callback's answer as a status: its own error, else interrupted. */
GrStatus gr_observer_said(int rc, GrError *err);

/* fill.c */
GrStatus gr_fill_step(GrSim *sim, int *inserted_any, GrError *err);
int gr_fill_done(const GrSim *sim);
/* One round of waiting for another thread: a pause, then, after 4,096 of
 * them, a yield (with more threads than free cores the thread waited for may
 * be waiting for this one's core). */
static inline void gr_spin_wait(int spins)
{
    if (spins < 4096) {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
    } else {
        sched_yield();
    }
}

/* The threads sharing the force pass and the kicks: the blocks of GrNeigh.own
 * (1 before the first rebuild has cut them). */
static inline int gr_owners(const GrNeigh *nb)
{
    return nb->nown > 1 ? nb->nown : 1;
}

/* The state's scene parts fixed for the whole run (seed and gravity,
 * materials, grains), hashed once at creation. */
void gr_scene_hash_fixed(const GrScene *scene, uint64_t fixed[GR_PART_FIXED]);
uint64_t gr_rng_next(uint64_t s[4]);
double gr_rng_uniform(uint64_t s[4]);
void gr_rng_seed(uint64_t s[4], uint64_t seed);

/* fields.c */
GrStatus gr_fields_emit(GrSim *sim, const GrObserver *obs, GrError *err);
GrPackingInfo gr_packing_measure(const GrSim *sim);
GrStatus gr_particles_emit(GrSim *sim, const GrObserver *obs, GrError *err);

/* step.c */
GrStatus gr_step(GrSim *sim, GrError *err);
/* The error that stops a step when a grain went through the base plate
 * outside the orifice; after a force pass, the error when its largest overlap
 * (sim->max_overlap and its grain) is beyond the limit, else that overlap
 * kept in the stage's largest. */
GrStatus gr_escape_error(GrSim *sim, long grain, GrError *err);
GrStatus gr_overlap_check(GrSim *sim, GrError *err);

/* sweep.c: up to k steps in one sweep over the slabs, the same operations as
 * k calls of gr_step; *done: how many steps it ran (fewer when a rebuild may
 * come within k steps; 1 when it fell back to gr_step: a rebuild due, a field
 * step, more than two threads). The caller makes sure nothing reads the state
 * between them. */
GrStatus gr_sweep(GrSim *sim, int k, int *done, GrError *err);
void gr_sweep_free(GrSim *sim);
/* One step's operations of the slabs [k0, k1) in the order a thread tries
 * them (upwards, or downwards when down), as slab * 2 + op (op 0 the kicks
 * and drift, 1 the pairs and walls); returns their number. */
int gr_sweep_sequence(int16_t *seq, int k0, int k1, int down);
size_t gr_sweep_bytes(const GrSim *sim);
double gr_wall_seconds(void);

/* sim.c: a simulation with its store and constants but no grains yet */
/* fixed: gr_scene_hash_fixed(scene), which the caller may have needed already */
GrSim *gr_sim_alloc(const GrScene *scene, const GrRunOptions *opt, const uint64_t *fixed,
                    GrError *err);

/* stages.c */
GrStatus gr_stages_run(GrSim *sim, const GrObserver *obs, long max_steps, GrError *err);

/* threads.c: the team pinned one thread to a CPU for one call into the stage
 * loop (NULL when not asked for, or not possible), and unpinned after it. */
typedef struct GrPinned GrPinned;
/* Dynamic team adjustment off for the calling thread (returns its setting,
 * for gr_threads_leave), and the team the runtime grants for nt threads. */
int gr_threads_enter(void);
void gr_threads_leave(int saved);
int gr_threads_granted(int nt);
GrPinned *gr_threads_pin(const GrSim *sim);
void gr_threads_unpin(GrPinned *p);

const char *gr_stage_label(const GrSim *sim);

#endif
