/* The validated scene: what the engine runs, in SI units, with every field set.
 *
 * The JSON scene format (api/) parses and checks a document and fills this
 * struct; tests and benchmarks may also fill it directly, starting from
 * gr_scene_default(). The engine trusts nothing here blindly: gr_sim_create()
 * re-checks what it relies on (gr_scene_check) and answers GR_ERR_INVALID
 * with the field's JSON path. */
#ifndef GRANARY_SCENE_H
#define GRANARY_SCENE_H

#include <stdint.h>

#include "granary/error.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { GR_MAX_MATERIALS = 8, GR_MAX_WALLS = 16, GR_MAX_STAGES = 16, GR_NAME_LEN = 32 };

typedef struct GrMaterial {
    char name[GR_NAME_LEN];
    double youngs_modulus; /* Pa */
    double poisson_ratio;  /* - */
    double density;        /* kg/m3; ignored for wall-only materials */
} GrMaterial;

/* Contact law of one pair of materials (symmetric). */
typedef struct GrPairLaw {
    double restitution; /* e in (0, 1] */
    double friction;    /* Coulomb mu >= 0; 0 switches rotation off for the pair */
} GrPairLaw;

typedef enum GrWallType {
    GR_WALL_PLANE,    /* infinite plane through point with normal (grains on the normal's side) */
    GR_WALL_CYLINDER, /* vertical cylinder around (center), grains inside, z_min..z_max */
    GR_WALL_BASE,     /* horizontal plate at z with a circular orifice; a plug may close it */
    GR_WALL_PISTON    /* horizontal disc of finite mass moving along z, pressing down */
} GrWallType;

typedef struct GrWall {
    char name[GR_NAME_LEN];
    GrWallType type;
    int material; /* index into GrScene.materials */
    /* plane */
    double point[3];
    double normal[3]; /* unit */
    /* cylinder, base, piston: axis position */
    double center[2];
    double radius;       /* cylinder radius; piston radius (m) */
    double z_min, z_max; /* cylinder extent (m); -inf/+inf when open */
    /* base */
    double z;              /* base plane height (m) */
    double orifice_radius; /* 0 for a closed base (m) */
    int plugged;           /* 1: the orifice starts closed by a plug */
    /* piston */
    double mass;         /* kg; 0 when given by overweight */
    double overweight;   /* W / W_D (the paper's unit): the mass is set to overweight x
                            W_D = 2 pi Rs^3 rho_b, rho_b measured on the packing as the
                            piston is laid (gr_packing_measure); 0 when mass is given */
    int active_at_start; /* 0: laid on the packing by a GR_STAGE_ADD_PISTON stage */
    double z_start;      /* initial height of the lower face when active at start (m) */
} GrWall;

/* Pouring: random non-overlapping insertion in batches into a horizontal slab
 * inside a vertical cylinder, each batch falling under gravity. */
typedef struct GrFill {
    long count; /* grains to pour; 0 = no fill */
    int material;
    double diameter;        /* m */
    double diameter_spread; /* relative half-width of a uniform size spread, 0 = monodisperse */
    double center[2];
    double radius;           /* insertion cylinder radius, grain centres stay within radius - d/2 */
    double z_min;            /* lowest slab bottom (m) */
    double height;           /* slab height (m) */
    double packing_fraction; /* of each inserted batch, <= 0.35 */
    double velocity;         /* initial vertical velocity (m/s, negative = down) */
    int follow_surface;      /* 1: each batch goes just above the highest grain */
} GrFill;

/* Explicit grains, present from t = 0. Arrays of n (or 3n) values, owned by the scene. */
enum { GR_PATH_LEN = 512 };

typedef struct GrGrainList {
    long n;
    double *position;         /* 3n, m */
    double *velocity;         /* 3n, m/s */
    double *angular_velocity; /* 3n, rad/s */
    double *diameter;         /* n, m */
    int *material;            /* n */
    /* Where the grains came from when the scene named a particle file
     * (empty: listed in the scene itself). The engine never reads files;
     * this is only so that the scene can be written back as it was given. */
    struct {
        char path[GR_PATH_LEN];  /* absolute */
        char group[GR_NAME_LEN]; /* /particles/<group> */
        long frame;              /* row of the time-dependent elements, >= 0 */
        int diameter_from_scene; /* the file had no radius: `diameter` gave it */
    } source;
} GrGrainList;

typedef enum GrStageType {
    GR_STAGE_FILL,        /* pour GrScene.fill, then wait until the last batch left the slab */
    GR_STAGE_SETTLE,      /* run until KE per grain < ke_per_grain */
    GR_STAGE_ADD_PISTON,  /* lay the piston just above the packing (instant) */
    GR_STAGE_REMOVE_PLUG, /* open the orifice (instant) */
    GR_STAGE_DISCHARGE,   /* run until grains in silo <= grains_left, a stall, or max_time */
    GR_STAGE_RUN          /* run for max_time */
} GrStageType;

typedef struct GrStage {
    char name[GR_NAME_LEN];
    GrStageType type;
    double max_time;      /* s of simulated time in this stage; 0 = no limit (not for RUN) */
    double ke_per_grain;  /* J, settle threshold */
    long grains_left;     /* discharge stops when grains in the silo <= this */
    double stall_time;    /* s: discharge ends when no grain left the silo for this long; 0 = off */
    int timeout_is_error; /* 1: reaching max_time before the condition fails the run */
    int wall;             /* ADD_PISTON / REMOVE_PLUG: index of the wall acted on */
    double gap;           /* ADD_PISTON: gap between highest grain top and piston (m) */
    double ramp_time;     /* ADD_PISTON: s over which the piston's weight grows from 0 to W */
} GrStage;

typedef struct GrOutputs {
    double series_interval;   /* s between samples of the global series; 0 = every step */
    long field_every;         /* steps between binned (r,z) snapshots during discharge; 0 = none */
    double bin_size;          /* m, side of the (r,z) bins */
    long particles_every;     /* steps between full particle snapshots; 0 = none */
    int particles_all_stages; /* 1: particle snapshots in every stage, 0: discharge only */
    double flow_window;       /* s, window of the flow-rate derivative */
    double beverloo_c;        /* Beverloo constant C */
    double beverloo_k;        /* Beverloo constant k */
} GrOutputs;

/* How long a grain-grain contact keeps its tangential history. */
typedef enum GrHistoryMode {
    GR_HISTORY_CONTACT = 0, /* cleared when the contact ends (the physical default) */
    GR_HISTORY_REBUILD = 1  /* LIGGGHTS 3.8: kept until the next neighbour rebuild */
} GrHistoryMode;

typedef struct GrNumerics {
    double dt;                 /* s */
    double skin;               /* m, neighbour-list skin */
    double max_overlap;        /* fraction of the smaller diameter that stops the run (default
                                  0.5: past it the contact law no longer describes the grains;
                                  blow-ups are caught by the energy guard) */
    int check_dt;              /* 1: refuse a dt beyond the stability limit (gr_scene_check) */
    double expected_max_speed; /* m/s for the dt check; 0 = estimate from the scene */
    double exit_depth;         /* m below the base plane where a grain leaves the scene */
    long sync_every;           /* steps between forced neighbour rebuilds (checkpoint points) */
    GrHistoryMode history;     /* numerics.history: "contact" (default) or "rebuild" */
} GrNumerics;

typedef struct GrScene {
    char name[64];
    uint64_t seed;
    double gravity[3]; /* m/s2 */
    int nmaterials;
    GrMaterial materials[GR_MAX_MATERIALS];
    GrPairLaw laws[GR_MAX_MATERIALS][GR_MAX_MATERIALS]; /* symmetric */
    GrFill fill;
    GrGrainList grains;
    int nwalls;
    GrWall walls[GR_MAX_WALLS];
    int nstages;
    GrStage stages[GR_MAX_STAGES];
    GrOutputs outputs;
    GrNumerics numerics;
} GrScene;

/* Zeroed scene with the defaults documented in api/SCENE.md (no materials, walls or stages). */
void gr_scene_default(GrScene *scene);
/* Defaults for one stage / wall of a type, to be filled further. */
GrStage gr_stage_default(GrStageType type);
GrWall gr_wall_default(GrWallType type);
/* Frees the explicit grain arrays. */
void gr_scene_free(GrScene *scene);
/* Deep copy (explicit grain arrays included). */
GrStatus gr_scene_copy(GrScene *dst, const GrScene *src, GrError *err);

/* Consistency and stability checks the engine relies on: indices in range,
 * positive sizes, impossible geometry, and (unless numerics.check_dt is 0)
 * the time step against gr_scene_dt_limit(). */
GrStatus gr_scene_check(const GrScene *scene, GrError *err);

/* Time-step stability: the limit and the two time scales it comes from. */
typedef struct GrDtLimit {
    double rayleigh_time; /* s, smallest grain */
    double contact_time;  /* s, Hertz contact time at max_speed, stiffest pair */
    double max_speed;     /* m/s used */
    double limit;         /* s: min(rayleigh_fraction * t_R, contact_time / steps_per_contact) */
} GrDtLimit;
/* The fractions behind the limit, from the time-step study (tests/bench/RESULTS.md):
 * the silo poured, settled and discharged kept its flow rate within 1.5% up to
 * 0.93 t_R and t_c / 3.2 at the paper's stiffness, and the runs stopped at
 * 1.24 t_R, and at t_c / 2.4 to t_c / 3 when softened. The limit takes the
 * largest steps the study found accurate with at least 1.5x to the first
 * failure: 0.65 t_R (0.62 ran within 1%) and t_c / 4. */
#define GR_DT_RAYLEIGH_FRACTION 0.65
#define GR_DT_STEPS_PER_CONTACT 4.0
GrDtLimit gr_scene_dt_limit(const GrScene *scene);

/* Diameter of the largest / smallest grain the scene can hold (m). */
double gr_scene_max_diameter(const GrScene *scene);
double gr_scene_min_diameter(const GrScene *scene);

/* Stage type names as in the JSON format ("fill", "settle", ...). */
const char *gr_stage_type_name(GrStageType type);
const char *gr_wall_type_name(GrWallType type);
/* "contact" or "rebuild" (numerics.history); "unknown" out of range. */
const char *gr_history_mode_name(GrHistoryMode mode);

#ifdef __cplusplus
}
#endif
#endif
