/* Shared helpers of the physics and stability tests: build a simulation from a
 * JSON scene string, collect the series and the packing the observer reports,
 * step until a condition, and the closed-form Hertz results the tests compare
 * against. Header-only (static inline) because every test is one executable
 * built from one source file. */
#ifndef GRANARY_TEST_PHYSICS_UTIL_H
#define GRANARY_TEST_PHYSICS_UTIL_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "granary/error.h"
#include "granary/measure.h"
#include "granary/scene.h"
#include "granary/scene_json.h"
#include "granary/sim.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The paper's material (Madrid & Pugnaloni): glass-like spheres of 1 mm. */
#define PU_Y 7e7
#define PU_NU 0.25
#define PU_RHO 2500.0
#define PU_D 1e-3
#define PU_G 9.81

/* Hertz contact time t_c = PU_HERTZ_TC delta_max / v (elastic, head-on). */
#define PU_HERTZ_TC 2.94328

/* ---- JSON scenes ---------------------------------------------------------- */

/* printf into a malloc'd string; aborts the test on allocation failure, which
 * is a broken test machine, not a result. */
static inline char *pu_printf(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static inline char *pu_printf(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (n < 0) {
        fprintf(stderr, "pu_printf: bad format\n");
        exit(2);
    }
    char *s = malloc((size_t)n + 1);
    if (!s) {
        fprintf(stderr, "pu_printf: out of memory\n");
        exit(2);
    }
    va_start(ap, fmt);
    vsnprintf(s, (size_t)n + 1, fmt, ap);
    va_end(ap);
    return s;
}

/* A growing string, for scenes with many explicit grains. */
typedef struct PuBuf {
    char *s;
    size_t len, cap;
} PuBuf;

static inline void pu_buf_add(PuBuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static inline void pu_buf_add(PuBuf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (n < 0)
        exit(2);
    if (b->len + (size_t)n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->len + (size_t)n + 1)
            cap *= 2;
        char *s = realloc(b->s, cap);
        if (!s) {
            fprintf(stderr, "pu_buf_add: out of memory\n");
            exit(2);
        }
        b->s = s;
        b->cap = cap;
    }
    va_start(ap, fmt);
    vsnprintf(b->s + b->len, b->cap - b->len, fmt, ap);
    va_end(ap);
    b->len += (size_t)n;
}

/* A simulation together with the scene it was made from (kept alive for the
 * simulation's lifetime, whatever the engine copies). */
typedef struct PuSim {
    GrScene scene;
    GrSim *sim;
} PuSim;

/* Parses json into *scene; prints the error and returns its code on failure. */
static inline GrStatus pu_parse(const char *json, GrScene *scene, GrError *err)
{
    GrError local;
    if (!err)
        err = &local;
    gr_error_clear(err);
    GrStatus st = gr_scene_parse(json, strlen(json), scene, err);
    if (st != GR_OK)
        fprintf(stderr, "scene rejected: %s at '%s': %s\n", gr_status_name(st), err->path,
                err->message);
    return st;
}

/* Parses and creates; returns NULL (error printed) on failure. */
static inline PuSim *pu_sim_new(const char *json, int threads)
{
    PuSim *p = calloc(1, sizeof *p);
    if (!p)
        return NULL;
    GrError err;
    if (pu_parse(json, &p->scene, &err) != GR_OK) {
        free(p);
        return NULL;
    }
    p->sim = gr_sim_create(&p->scene, &(GrRunOptions){.threads = threads}, &err);
    if (!p->sim) {
        fprintf(stderr, "gr_sim_create: %s at '%s': %s\n", gr_status_name(err.code), err.path,
                err.message);
        gr_scene_free(&p->scene);
        free(p);
        return NULL;
    }
    return p;
}

static inline void pu_sim_free(PuSim *p)
{
    if (!p)
        return;
    gr_sim_free(p->sim);
    gr_scene_free(&p->scene);
    free(p);
}

/* Advances n steps; prints the error and returns its code on failure. */
static inline GrStatus pu_advance(GrSim *sim, long n)
{
    GrError err;
    gr_error_clear(&err);
    GrStatus st = gr_sim_advance(sim, n, NULL, &err);
    if (st != GR_OK)
        fprintf(stderr, "gr_sim_advance: %s: %s\n", gr_status_name(st), err.message);
    return st;
}

/* The grain of a given id; returns 0 when it is gone. */
static inline int pu_grain(const GrSim *sim, int64_t id, GrGrain *g)
{
    long i = gr_sim_find_grain(sim, id);
    if (i < 0)
        return 0;
    *g = gr_sim_grain(sim, i);
    return 1;
}

/* ---- observer: series, events and packing --------------------------------- */

typedef struct PuRecorder {
    GrSeriesRecord *rec;
    long n, cap;
    GrPackingInfo packing; /* at the discharge's start */
    int have_packing;
    long discharge_begin_index; /* first record of the discharge, -1 before */
    double discharge_begin_time;
    int last_stage_ended;
    char last_reason[32];
} PuRecorder;

static inline int pu_rec_series(void *user, const GrSeriesRecord *r, GrError *err)
{
    PuRecorder *p = user;
    if (p->n == p->cap) {
        long cap = p->cap ? 2 * p->cap : 1024;
        GrSeriesRecord *nr = realloc(p->rec, (size_t)cap * sizeof *nr);
        if (!nr)
            return gr_error_set(err, GR_ERR_NOMEM, NULL, "recorder out of memory"), 1;
        p->rec = nr;
        p->cap = cap;
    }
    p->rec[p->n++] = *r;
    return 0;
}

static inline int pu_rec_event(void *user, const GrStageEvent *ev, GrError *err)
{
    (void)err;
    PuRecorder *p = user;
    if (ev->type == GR_EVENT_STAGE_BEGIN && ev->stage_type == GR_STAGE_DISCHARGE) {
        if (ev->packing) {
            p->packing = *ev->packing;
            p->have_packing = 1;
        }
        p->discharge_begin_index = p->n;
        p->discharge_begin_time = ev->time;
    }
    if (ev->type == GR_EVENT_STAGE_END) {
        p->last_stage_ended = ev->stage;
        snprintf(p->last_reason, sizeof p->last_reason, "%s", ev->reason ? ev->reason : "");
    }
    return 0;
}

static inline void pu_rec_init(PuRecorder *p)
{
    memset(p, 0, sizeof *p);
    p->discharge_begin_index = -1;
    p->last_stage_ended = -1;
}

static inline void pu_rec_free(PuRecorder *p)
{
    free(p->rec);
    memset(p, 0, sizeof *p);
}

static inline GrObserver pu_rec_observer(PuRecorder *p)
{
    return (GrObserver){.user = p, .on_event = pu_rec_event, .on_series = pu_rec_series};
}

/* Runs all remaining stages with a recorder; prints the error on failure. */
static inline GrStatus pu_run(GrSim *sim, PuRecorder *rec)
{
    GrObserver obs = pu_rec_observer(rec);
    GrError err;
    gr_error_clear(&err);
    GrStatus st = gr_sim_run(sim, &obs, &err);
    if (st != GR_OK)
        fprintf(stderr, "gr_sim_run: %s at '%s': %s\n", gr_status_name(st), err.path, err.message);
    return st;
}

/* ---- scenes ---------------------------------------------------------------- */

/* The engine parallelises forces over slabs only above 4096 grains, so the
 * thread-count check needs a scene that large: a lattice of 4352 grains with
 * random velocities in a box, colliding from the first steps. */
static inline char *pu_lattice_json(void)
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

/* ---- theory ----------------------------------------------------------------- */

static inline double pu_grain_mass(double d, double rho)
{
    return rho * M_PI * d * d * d / 6.0;
}

/* Effective modulus of two bodies of the same material. */
static inline double pu_ystar_same(double y, double nu)
{
    return 1.0 / (2.0 * (1.0 - nu * nu) / y);
}

/* Peak overlap of an elastic Hertz impact at normal speed v. */
static inline double pu_hertz_delta_max(double mstar, double v, double ystar, double rstar)
{
    return pow(15.0 * mstar * v * v / (16.0 * ystar * sqrt(rstar)), 0.4);
}

/* Elastic energy stored in a Hertz contact of overlap delta. */
static inline double pu_hertz_energy(double ystar, double rstar, double delta)
{
    return delta > 0 ? (8.0 / 15.0) * ystar * sqrt(rstar) * pow(delta, 2.5) : 0.0;
}

/* Least-squares slope of y(x) over n samples. */
static inline double pu_slope(const double *x, const double *y, long n)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (long i = 0; i < n; i++) {
        sx += x[i];
        sy += y[i];
        sxx += x[i] * x[i];
        sxy += x[i] * y[i];
    }
    double den = n * sxx - sx * sx;
    return den != 0 ? (n * sxy - sx * sy) / den : 0.0;
}

static inline double pu_dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline double pu_norm(const double a[3])
{
    return sqrt(pu_dot(a, a));
}

static inline void pu_cross(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static inline int pu_finite3(const double a[3])
{
    return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

#endif
