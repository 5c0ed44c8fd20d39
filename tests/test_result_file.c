/* The HDF5 result writer fed with synthetic events, records, fields and
 * particle snapshots through its observer (no engine): layout, units, H5MD
 * attributes, derived steady rate, abort, and resume after a crash. */
#include "check.h"

/* The tests' include path lacks HDF5's (Debian keeps it in hdf5/serial). */
#if __has_include(<hdf5.h>)
#include <hdf5.h>
#else
#include <hdf5/serial/hdf5.h>
#endif
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "granary/result_file.h"

enum { NGRAINS = 1000, NR = 4, NZ = 6 };
static const double DT = 1e-4;  /* s per step */
static const long EVERY = 10;   /* steps between records */
static const double Q = 5000.0; /* grains/s of the synthetic discharge */
static const long DISCHARGE_AT = 1000, END_AT = 3000;

static char dir[64];

static void scene_make(GrScene *s)
{
    gr_scene_default(s);
    s->seed = 42;
    s->nmaterials = 1;
    s->materials[0].density = 2500.0;
    s->fill.count = NGRAINS;
    s->fill.diameter = 0.001;
    s->nwalls = 2;
    s->walls[0] = gr_wall_default(GR_WALL_CYLINDER);
    s->walls[0].radius = 0.015;
    s->walls[1] = gr_wall_default(GR_WALL_BASE);
    s->walls[1].z = 0.0;
    s->walls[1].orifice_radius = 0.0075;
    s->outputs.flow_window = 0.02;
    s->outputs.particles_every = 500;
}

static GrSeriesRecord record(long step)
{
    GrSeriesRecord r = {0};
    r.step = step;
    r.time = step * DT;
    r.stage = step < DISCHARGE_AT ? 0 : 2;
    long out = step > DISCHARGE_AT ? (long)llround(Q * (step - DISCHARGE_AT) * DT) : 0;
    r.discharged = out;
    r.grains = NGRAINS - out;
    r.grains_in_silo = NGRAINS - out;
    r.kinetic_energy = 1e-6 * step;
    r.bottom_pressure = 100.0;
    r.piston_z = NAN;
    r.contacts = 3 * r.grains;
    return r;
}

static void event(GrObserver *o, GrEventType type, int stage, GrStageType st, long step,
                  const char *reason, const GrPackingInfo *p)
{
    static const char *names[] = {"settle", "open", "discharge"};
    GrStageEvent ev = {type, stage, names[stage], st, step, step * DT, reason, p};
    GrError err = {0};
    CHECK(o->on_event(o->user, &ev, &err) == 0, "on_event: %s", err.message);
}

static void field(GrObserver *o, long step)
{
    static float count[NR * NZ], vz[NR * NZ], vr[NR * NZ], rho[NR * NZ], p[NR * NZ];
    for (int i = 0; i < NR * NZ; i++) {
        count[i] = (float)(step + i);
        vz[i] = -0.1f;
        vr[i] = 0.0f;
        rho[i] = 0.6f;
        p[i] = 50.0f;
    }
    GrFieldSnapshot s = {
        step, step * DT, record(step).grains_in_silo, NR, NZ, 0.001, 0.0, count, vz, vr, rho, p};
    GrError err = {0};
    CHECK(o->on_field(o->user, &s, &err) == 0, "on_field: %s", err.message);
}

/* n grains with ids offset..offset+n-1 in reverse order (the engine's order is not
 * the id order). */
static void particles(GrObserver *o, long step, long n, long offset)
{
    int64_t *id = malloc(n * sizeof *id);
    double *x = malloc(3 * n * sizeof *x), *v = malloc(3 * n * sizeof *v);
    double *r = malloc(n * sizeof *r);
    for (long i = 0; i < n; i++) {
        id[i] = offset + n - 1 - i;
        r[i] = 0.0005;
        for (int k = 0; k < 3; k++) {
            x[3 * i + k] = (double)id[i] + 0.1 * k;
            v[3 * i + k] = -(double)k;
        }
    }
    GrParticleSnapshot s = {step, step * DT, n, id, x, v, NULL, r};
    GrError err = {0};
    CHECK(o->on_particles(o->user, &s, &err) == 0, "on_particles: %s", err.message);
    free(id);
    free(x);
    free(v);
    free(r);
}

static void series(GrObserver *o, long from, long to)
{
    for (long step = from; step <= to; step += EVERY) {
        GrSeriesRecord r = record(step);
        GrError err = {0};
        CHECK(o->on_series(o->user, &r, &err) == 0, "on_series: %s", err.message);
    }
}

static const GrPackingInfo packing = {.grains = NGRAINS,
                                      .fill_height = 0.08,
                                      .bulk_density = 1500.0,
                                      .solid_fraction = 0.6,
                                      .w_d = 2.0 * 3.14159265358979323846 * 0.015 * 0.015 * 0.015 *
                                             1500.0,
                                      .beverloo_rate = 44000.0};

/* The whole synthetic run; stop_at < END_AT stops after that step (crash) */
static void feed(GrObserver *o, long from, long stop_at)
{
    if (from == 0) {
        event(o, GR_EVENT_STAGE_BEGIN, 0, GR_STAGE_SETTLE, 0, NULL, NULL);
        series(o, 0, DISCHARGE_AT - EVERY);
        event(o, GR_EVENT_STAGE_END, 0, GR_STAGE_SETTLE, DISCHARGE_AT, "condition", NULL);
        event(o, GR_EVENT_STAGE_BEGIN, 1, GR_STAGE_REMOVE_PLUG, DISCHARGE_AT, NULL, NULL);
        event(o, GR_EVENT_STAGE_END, 1, GR_STAGE_REMOVE_PLUG, DISCHARGE_AT, "instant", NULL);
        event(o, GR_EVENT_STAGE_BEGIN, 2, GR_STAGE_DISCHARGE, DISCHARGE_AT, NULL, &packing);
        from = DISCHARGE_AT;
    }
    for (long step = from; step <= stop_at && step <= END_AT; step += 500) {
        long last = step + 500 - EVERY < END_AT ? step + 500 - EVERY : END_AT;
        series(o, step, last);
        field(o, step);
        particles(o, step, NGRAINS - (step - DISCHARGE_AT) / 10, (step - DISCHARGE_AT) / 10);
    }
    if (stop_at >= END_AT)
        event(o, GR_EVENT_STAGE_END, 2, GR_STAGE_DISCHARGE, END_AT, "condition", NULL);
}

static double attr_d(hid_t f, const char *obj, const char *name)
{
    double v = NAN;
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    CHECK(a >= 0, "attribute %s of %s", name, obj);
    if (a >= 0) {
        CHECK(H5Aread(a, H5T_NATIVE_DOUBLE, &v) >= 0, "read %s", name);
        H5Aclose(a);
    }
    return v;
}

static void attr_s(hid_t f, const char *obj, const char *name, char *buf, size_t len)
{
    buf[0] = '\0';
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    CHECK(a >= 0, "attribute %s of %s", name, obj);
    if (a < 0)
        return;
    /* H5MD readers (MDAnalysis through h5py) want variable-length UTF-8 */
    hid_t t = H5Aget_type(a);
    CHECK(H5Tget_class(t) == H5T_STRING && H5Tis_variable_str(t) > 0 &&
              H5Tget_cset(t) == H5T_CSET_UTF8,
          "%s of %s is a variable-length UTF-8 string", name, obj);
    hid_t mt = H5Tcopy(H5T_C_S1);
    H5Tset_size(mt, H5T_VARIABLE);
    H5Tset_cset(mt, H5T_CSET_UTF8);
    char *s = NULL;
    CHECK(H5Aread(a, mt, &s) >= 0 && s, "read %s", name);
    snprintf(buf, len, "%s", s ? s : "");
    H5free_memory(s);
    H5Tclose(mt);
    H5Tclose(t);
    H5Aclose(a);
}

/* Dimensions of a dataset; returns its rank. */
static int dims(hid_t f, const char *path, hsize_t *d)
{
    hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
    CHECK(ds >= 0, "dataset %s exists", path);
    if (ds < 0)
        return -1;
    hid_t sp = H5Dget_space(ds);
    int rank = H5Sget_simple_extent_dims(sp, d, NULL);
    H5Sclose(sp);
    H5Dclose(ds);
    return rank;
}

static void *read_all(hid_t f, const char *path, hid_t type, size_t size)
{
    hsize_t d[4] = {0};
    int rank = dims(f, path, d);
    size_t n = 1;
    for (int i = 0; i < rank; i++)
        n *= d[i];
    void *buf = calloc(n + 1, size);
    hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
    if (ds >= 0) {
        CHECK(H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0, "read %s", path);
        H5Dclose(ds);
    }
    return buf;
}

static void check_unit(hid_t f, const char *path, const char *unit)
{
    char buf[32];
    attr_s(f, path, "unit", buf, sizeof buf);
    CHECK(strcmp(buf, unit) == 0, "%s unit '%s', expected '%s'", path, buf, unit);
}

static void check_complete(const char *path)
{
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    CHECK(f >= 0, "result %s opens", path);
    if (f < 0)
        return;
    char buf[64];
    int version[2] = {0};
    hid_t a = H5Aopen_by_name(f, "/h5md", "version", H5P_DEFAULT, H5P_DEFAULT);
    CHECK(a >= 0 && H5Aread(a, H5T_NATIVE_INT, version) >= 0, "h5md version");
    H5Aclose(a);
    CHECK(version[0] == 1 && version[1] == 1, "h5md version %d.%d", version[0], version[1]);
    attr_s(f, "/h5md/creator", "name", buf, sizeof buf);
    CHECK(strcmp(buf, "granary") == 0, "creator '%s'", buf);
    attr_s(f, "/h5md/creator", "version", buf, sizeof buf);
    CHECK(strcmp(buf, gr_version()) == 0, "creator version '%s'", buf);
    attr_s(f, "/h5md/modules/units", "system", buf, sizeof buf);
    CHECK(strcmp(buf, "SI") == 0, "units system '%s'", buf);
    attr_s(f, "/h5md/author", "name", buf, sizeof buf);
    CHECK(buf[0] != '\0', "author name");

    long nrec = END_AT / EVERY + 1;
    hsize_t d[4];
    CHECK(dims(f, "/observables/grains_in_silo/value", d) == 1 && d[0] == (hsize_t)nrec,
          "grains_in_silo rows %llu, expected %ld", (unsigned long long)d[0], nrec);
    CHECK(dims(f, "/observables/stage/step", d) == 1 && d[0] == (hsize_t)nrec, "stage steps");
    int64_t *step = read_all(f, "/observables/discharged/step", H5T_NATIVE_INT64, 8);
    int64_t *dis = read_all(f, "/observables/discharged/value", H5T_NATIVE_INT64, 8);
    int ordered = 1;
    for (long i = 0; i < nrec; i++)
        ordered &= step[i] == i * EVERY && dis[i] == record(i * EVERY).discharged;
    CHECK(ordered, "steps and discharged counts as fed, no duplicates");
    free(step);
    free(dis);
    check_unit(f, "/observables/bottom_pressure/value", "Pa");
    check_unit(f, "/observables/kinetic_energy/value", "J");
    check_unit(f, "/observables/piston_v/value", "m s-1");
    check_unit(f, "/observables/grains/time", "s");

    CHECK(dims(f, "/stages/name", d) == 1 && d[0] == 3, "3 stage rows");
    int64_t *end = read_all(f, "/stages/end_step", H5T_NATIVE_INT64, 8);
    CHECK(end[0] == DISCHARGE_AT && end[2] == END_AT, "stage ends %lld %lld", (long long)end[0],
          (long long)end[2]);
    free(end);
    CHECK_ABS(attr_d(f, "/packing", "solid_fraction"), 0.6, 1e-12, "packing solid fraction");
    CHECK_ABS(attr_d(f, "/packing", "silo_radius"), 0.015, 1e-12, "packing silo radius (m)");
    CHECK_ABS(attr_d(f, "/packing", "orifice_radius"), 0.0075, 1e-12, "orifice radius (m)");

    long nsnap = (END_AT - DISCHARGE_AT) / 500 + 1;
    CHECK(dims(f, "/fields/vz", d) == 3 && d[0] == (hsize_t)nsnap && d[1] == NZ && d[2] == NR,
          "fields shape [%ld][%d][%d]", nsnap, NZ, NR);
    float *count = read_all(f, "/fields/count", H5T_NATIVE_FLOAT, 4);
    CHECK(count[NR * NZ + 5] == (float)(DISCHARGE_AT + 500 + 5), "field values by snapshot");
    free(count);
    check_unit(f, "/fields/pressure", "Pa");
    CHECK_ABS(attr_d(f, "/fields", "bin_size"), 0.001, 1e-15, "fields bin size (m)");

    CHECK(dims(f, "/particles/grains/position/value", d) == 3 && d[0] == (hsize_t)nsnap &&
              d[1] == NGRAINS && d[2] == 3,
          "position shape [%ld][%d][3]", nsnap, NGRAINS);
    int64_t *id = read_all(f, "/particles/grains/id/value", H5T_NATIVE_INT64, 8);
    double *x = read_all(f, "/particles/grains/position/value", H5T_NATIVE_DOUBLE, 8);
    /* second frame: ids 50..999 present at their own rows, rows 0..49 gone */
    CHECK(id[NGRAINS + 10] == -1 && id[NGRAINS + 60] == 60, "id fill -1 for gone grains");
    CHECK(x[3 * (NGRAINS + 60) + 1] == 60.1, "position of grain 60 in its row");
    free(id);
    free(x);
    check_unit(f, "/particles/grains/velocity/value", "m s-1");
    {
        hid_t a = H5Aopen_by_name(f, "/particles/grains/box", "boundary", H5P_DEFAULT, H5P_DEFAULT);
        hid_t t = a >= 0 ? H5Aget_type(a) : -1, sp = a >= 0 ? H5Aget_space(a) : -1;
        CHECK(t >= 0 && H5Tis_variable_str(t) > 0 && H5Tget_cset(t) == H5T_CSET_UTF8 &&
                  H5Sget_simple_extent_npoints(sp) == 3,
              "box boundary: 3 variable-length UTF-8 strings");
        char *b[3] = {NULL, NULL, NULL};
        hid_t mt = H5Tcopy(H5T_C_S1);
        H5Tset_size(mt, H5T_VARIABLE);
        H5Tset_cset(mt, H5T_CSET_UTF8);
        CHECK(H5Sget_simple_extent_npoints(sp) == 3 && H5Aread(a, mt, b) >= 0 && b[0] && b[2] &&
                  strcmp(b[0], "none") == 0 && strcmp(b[2], "none") == 0,
              "box boundary 'none' x 3");
        for (int i = 0; i < 3; i++)
            H5free_memory(b[i]);
        H5Tclose(mt);
        H5Sclose(sp);
        H5Tclose(t);
        H5Aclose(a);
    }

    double steady = attr_d(f, "/derived", "steady_rate");
    CHECK_REL(steady, Q, 1e-3, "derived steady rate of a linear discharge (grains/s)");
    CHECK_REL(attr_d(f, "/derived", "steady_over_beverloo"), Q / 44000.0, 1e-3, "Q/Q_B");
    CHECK_REL(attr_d(f, "/derived", "discharge_time"), (END_AT - DISCHARGE_AT) * DT, 1e-12,
              "discharge time (s)");
    CHECK(isnan(attr_d(f, "/derived", "onset_height")), "no onset in a steady discharge");
    attr_s(f, "/derived", "status", buf, sizeof buf);
    CHECK(strcmp(buf, "complete") == 0, "status '%s'", buf);
    attr_s(f, "/", "status", buf, sizeof buf);
    CHECK(strcmp(buf, "complete") == 0, "root status '%s'", buf);
    CHECK(H5Aexists(f, "error") == 0 && H5Aexists(f, "error_step") == 0,
          "no error attributes in a complete file");
    CHECK(dims(f, "/derived/flow_vs_height/rate", d) == 1 &&
              d[0] == (hsize_t)((END_AT - DISCHARGE_AT) / EVERY + 1),
          "flow_vs_height rows");
    double *q = read_all(f, "/derived/flow_rate/value", H5T_NATIVE_DOUBLE, 8);
    CHECK_REL(q[d[0] / 2], Q, 0.01, "mid-discharge windowed flow rate (grains/s)");
    free(q);
    H5Fclose(f);
}

static void test_complete(const GrScene *scene)
{
    char path[128], part[136];
    snprintf(path, sizeof path, "%s/run.h5", dir);
    snprintf(part, sizeof part, "%s.part", path);
    GrError err = {0};
    GrResultWriter *w = gr_result_create(path, scene, "{\"name\": \"synthetic\"}", &err);
    CHECK(w != NULL, "create: %s", err.message);
    if (!w)
        return;
    CHECK(access(part, F_OK) == 0 && access(path, F_OK) != 0, "writes go to the .part");
    GrObserver o = gr_result_observer(w);
    feed(&o, 0, END_AT);
    CHECK(gr_result_finish(w, &err) == GR_OK, "finish: %s", err.message);
    CHECK(access(part, F_OK) != 0, "no .part after finish");
    char xdmf[140];
    snprintf(xdmf, sizeof xdmf, "%s/run.xdmf", dir);
    CHECK(access(xdmf, F_OK) == 0, "the XDMF sidecar beside the finished file");
    check_complete(path);
}

static void test_abort(const GrScene *scene)
{
    char path[128], part[136];
    snprintf(path, sizeof path, "%s/failed.h5", dir);
    snprintf(part, sizeof part, "%s.part", path);
    GrError err = {0};
    GrResultWriter *w = gr_result_create(path, scene, "{}", &err);
    CHECK(w != NULL, "create: %s", err.message);
    if (!w)
        return;
    GrObserver o = gr_result_observer(w);
    feed(&o, 0, 1500);
    gr_result_abort(w);
    CHECK(access(part, F_OK) != 0 && access(path, F_OK) != 0, "abort leaves no file");
}

/* A run that fails at step 1500 keeps its file under the final name, marked
 * failed with the error, stage, step and time in the root attributes, its
 * series and frames as measured and /derived "partial"; a writer whose own
 * writes failed removes its file. */
static void test_failed(const GrScene *scene)
{
    char path[128], part[136];
    snprintf(path, sizeof path, "%s/kept.h5", dir);
    snprintf(part, sizeof part, "%s.part", path);
    GrError err = {0};
    GrResultWriter *w = gr_result_create(path, scene, "{}", &err);
    CHECK(w != NULL, "create: %s", err.message);
    if (!w)
        return;
    GrObserver o = gr_result_observer(w);
    feed(&o, 0, 1500); /* records to 1990, frames at 1000 and 1500 */
    GrError run = {0};
    gr_error_set(&run, GR_ERR_UNSTABLE, NULL, "grain 7 overlaps by 12%% of its diameter");
    GrRunError e = gr_run_error_of(NULL, GR_ERR_UNSTABLE, &run);
    CHECK(e.outcome == GR_RUN_FAILED && e.stage_index == -1 && e.step == 0,
          "run error without a simulation: before the first stage");
    snprintf(e.stage, sizeof e.stage, "discharge");
    e.stage_index = 2;
    e.step = 1990;
    e.time = 1990 * DT;
    CHECK(gr_result_finish_failed(w, &e, &err) == GR_OK, "finish failed: %s", err.message);
    CHECK(access(part, F_OK) != 0 && access(path, F_OK) == 0, "a failed run keeps its file");
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    CHECK(f >= 0, "failed result opens");
    if (f < 0)
        return;
    char buf[128];
    attr_s(f, "/", "status", buf, sizeof buf);
    CHECK(strcmp(buf, "failed") == 0, "root status '%s'", buf);
    attr_s(f, "/", "error", buf, sizeof buf);
    CHECK(strstr(buf, "overlaps by 12%") != NULL, "root error '%s'", buf);
    attr_s(f, "/", "error_code", buf, sizeof buf);
    CHECK(strcmp(buf, gr_status_name(GR_ERR_UNSTABLE)) == 0, "error_code '%s'", buf);
    attr_s(f, "/", "error_stage", buf, sizeof buf);
    CHECK(strcmp(buf, "discharge") == 0, "error_stage '%s'", buf);
    CHECK(attr_d(f, "/", "error_stage_index") == 2.0, "error_stage_index");
    CHECK(attr_d(f, "/", "error_step") == 1990.0, "error_step");
    CHECK_REL(attr_d(f, "/", "error_time"), 1990 * DT, 1e-15, "error_time (s)");
    attr_s(f, "/derived", "status", buf, sizeof buf);
    CHECK(strcmp(buf, "partial") == 0, "/derived status '%s' in a failed file", buf);
    hsize_t d[4];
    CHECK(dims(f, "/observables/grains_in_silo/value", d) == 1 && d[0] == 1990 / EVERY + 1,
          "the failed run's records all there (%llu)", (unsigned long long)d[0]);
    CHECK(dims(f, "/particles/grains/id/value", d) == 2 && d[0] == 2 && d[1] == NGRAINS,
          "its two frames of N rows");
    CHECK(dims(f, "/derived/flow_rate/value", d) == 1 && d[0] == (1990 - DISCHARGE_AT) / EVERY + 1,
          "flow derived over the discharge's samples that exist (%llu)", (unsigned long long)d[0]);
    CHECK_REL(attr_d(f, "/derived", "steady_rate"), Q, 1e-3, "steady rate of the part measured");
    H5Fclose(f);

    GrResultSummary sum;
    CHECK(gr_result_summary(path, &sum, &err) == GR_OK, "summary: %s", err.message);
    CHECK(!sum.complete && strcmp(sum.status, "failed") == 0, "summary status '%s'", sum.status);
    CHECK(strcmp(sum.error_stage, "discharge") == 0 && sum.error_stage_index == 2 &&
              sum.error_step == 1990 && strstr(sum.error, "overlaps") != NULL &&
              strcmp(sum.error_code, gr_status_name(GR_ERR_UNSTABLE)) == 0,
          "summary error fields");
    CHECK_REL(sum.error_time, 1990 * DT, 1e-15, "summary error time (s)");

    /* interrupted: the same with its own status */
    snprintf(path, sizeof path, "%s/interrupted.h5", dir);
    w = gr_result_create(path, scene, "{}", &err);
    CHECK(w != NULL, "create: %s", err.message);
    if (!w)
        return;
    o = gr_result_observer(w);
    feed(&o, 0, 500);
    GrRunError ie = gr_run_error_of(NULL, GR_ERR_INTERRUPTED, NULL);
    CHECK(ie.outcome == GR_RUN_INTERRUPTED, "GR_ERR_INTERRUPTED is an interruption");
    CHECK(gr_result_finish_failed(w, &ie, &err) == GR_OK, "finish interrupted: %s", err.message);
    CHECK(gr_result_summary(path, &sum, &err) == GR_OK && strcmp(sum.status, "interrupted") == 0 &&
              strcmp(sum.error_code, gr_status_name(GR_ERR_INTERRUPTED)) == 0 && !sum.complete,
          "interrupted summary '%s' '%s'", sum.status, sum.error_code);

    /* a writer whose own write failed: its file cannot be trusted and goes */
    snprintf(path, sizeof path, "%s/broken.h5", dir);
    snprintf(part, sizeof part, "%s.part", path);
    w = gr_result_create(path, scene, "{}", &err);
    CHECK(w != NULL, "create: %s", err.message);
    if (!w)
        return;
    o = gr_result_observer(w);
    GrFieldSnapshot bad = {0};
    bad.step = 10;
    CHECK(o.on_field(o.user, &bad, &err) != 0, "a field of 0 x 0 bins is refused");
    e = gr_run_error_of(NULL, GR_ERR_IO, &err);
    CHECK(gr_result_finish_failed(w, &e, &err) != GR_OK, "a broken writer's finish fails");
    CHECK(access(part, F_OK) != 0 && access(path, F_OK) != 0, "and leaves no file");
    snprintf(path, sizeof path, "%s/broken.xdmf", dir);
    CHECK(access(path, F_OK) != 0, "nor a sidecar");
    snprintf(path, sizeof path, "%s/kept.xdmf", dir);
    CHECK(access(path, F_OK) == 0, "the failed run's kept file has its sidecar");
}

/* Replaces a string attribute by the fixed-length, NUL-padded form older
 * versions wrote. */
static void attr_fixed(hid_t f, const char *obj, const char *name, const char *value)
{
    hid_t o = H5Oopen(f, obj, H5P_DEFAULT);
    H5Adelete(o, name);
    hid_t t = H5Tcopy(H5T_C_S1), sp = H5Screate(H5S_SCALAR);
    H5Tset_size(t, strlen(value) + 3); /* room left over: padded */
    H5Tset_strpad(t, H5T_STR_NULLPAD);
    char buf[128] = {0};
    snprintf(buf, sizeof buf, "%s", value);
    hid_t a = H5Acreate2(o, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
    CHECK(a >= 0 && H5Awrite(a, t, buf) >= 0, "write fixed-length %s", name);
    H5Aclose(a);
    H5Sclose(sp);
    H5Tclose(t);
    H5Oclose(o);
}

/* A file of an older version (fixed-length string attributes) still reads. */
static void test_legacy_strings(void)
{
    char path[128];
    snprintf(path, sizeof path, "%s/kept.h5", dir);
    hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    CHECK(f >= 0, "reopen %s", path);
    if (f < 0)
        return;
    attr_fixed(f, "/", "status", "failed");
    attr_fixed(f, "/", "error_stage", "discharge");
    attr_fixed(f, "/", "error_code", gr_status_name(GR_ERR_UNSTABLE));
    attr_fixed(f, "/derived", "status", "partial");
    attr_fixed(f, "/parameters", "engine_version", "0.0-old");
    H5Fclose(f);
    GrResultSummary sum;
    GrError err = {0};
    CHECK(gr_result_summary(path, &sum, &err) == GR_OK, "summary of an old file: %s", err.message);
    CHECK(strcmp(sum.status, "failed") == 0 && strcmp(sum.error_stage, "discharge") == 0 &&
              strcmp(sum.error_code, gr_status_name(GR_ERR_UNSTABLE)) == 0 &&
              strcmp(sum.engine_version, "0.0-old") == 0 && !sum.complete,
          "fixed-length strings read: '%s' '%s' '%s' '%s'", sum.status, sum.error_stage,
          sum.error_code, sum.engine_version);
}

/* A child writes up to step 2490 and dies without closing; the parent resumes
 * from a checkpoint at `at` and completes the run. At step 1000 (the discharge's
 * first step) the engine repeats the stage's begin and the records and frames
 * of that step, which are in the file already. */
static void test_resume(const GrScene *scene, long at)
{
    char path[128];
    snprintf(path, sizeof path, "%s/resumed%ld.h5", dir, at);
    pid_t pid = fork();
    if (pid == 0) {
        GrError err = {0};
        GrResultWriter *w = gr_result_create(path, scene, "{}", &err);
        if (!w)
            _exit(2);
        GrObserver o = gr_result_observer(w);
        feed(&o, 0, 2000); /* records up to 2490, frames at 1000..2000 */
        _exit(gr_result_flush(w, &err) == GR_OK && check_failures == 0 ? 0 : 3);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "child writer exit %d", status);

    GrError err = {0};
    GrResultWriter *w = gr_result_resume(path, at, &err);
    CHECK(w != NULL, "resume: %s", err.message);
    if (!w)
        return;
    GrObserver o = gr_result_observer(w);
    if (at == DISCHARGE_AT) {
        event(&o, GR_EVENT_STAGE_BEGIN, 2, GR_STAGE_DISCHARGE, DISCHARGE_AT, NULL, &packing);
        feed(&o, DISCHARGE_AT, END_AT);
    } else {
        /* the run continues after step 1500: records from 1510, frames from 2000 */
        series(&o, 1510, 1990);
        feed(&o, 2000, END_AT);
    }
    CHECK(gr_result_finish(w, &err) == GR_OK, "finish after resume: %s", err.message);
    check_complete(path);
}

/* A child writes the settle and the discharge's begin up to step 1490 but no
 * particle frame yet, and dies; the parent resumes at step 1490, when 49 grains
 * have gone: the frames keep the file's N rows, grain id in row id. */
static void test_resume_before_frames(const GrScene *scene)
{
    char path[128];
    snprintf(path, sizeof path, "%s/noframes.h5", dir);
    pid_t pid = fork();
    if (pid == 0) {
        GrError err = {0};
        GrResultWriter *w = gr_result_create(path, scene, "{}", &err);
        if (!w)
            _exit(2);
        GrObserver o = gr_result_observer(w);
        feed(&o, 0, DISCHARGE_AT - 1); /* the stage events, records to 990, no frame */
        series(&o, DISCHARGE_AT, 1490);
        _exit(gr_result_flush(w, &err) == GR_OK && check_failures == 0 ? 0 : 3);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "child writer exit %d", status);
    GrError err = {0};
    GrResultWriter *w = gr_result_resume(path, 1490, &err);
    CHECK(w != NULL, "resume before the first frame: %s", err.message);
    if (!w)
        return;
    GrObserver o = gr_result_observer(w);
    feed(&o, 1500, END_AT); /* first frame at 1500: 950 grains, ids 50..999 */
    CHECK(gr_result_finish(w, &err) == GR_OK, "finish: %s", err.message);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    CHECK(f >= 0, "%s opens", path);
    if (f < 0)
        return;
    hsize_t d[4] = {0};
    CHECK(dims(f, "/particles/grains/position/value", d) == 3 && d[1] == NGRAINS && d[2] == 3,
          "resumed before its first frame: position rows %llu, expected %d",
          (unsigned long long)d[1], NGRAINS);
    CHECK(dims(f, "/particles/grains/id/value", d) == 2 && d[1] == NGRAINS, "id rows %llu",
          (unsigned long long)d[1]);
    int64_t *id = read_all(f, "/particles/grains/id/value", H5T_NATIVE_INT64, 8);
    double *x = read_all(f, "/particles/grains/position/value", H5T_NATIVE_DOUBLE, 8);
    CHECK(id[10] == -1 && id[60] == 60 && id[NGRAINS - 1] == NGRAINS - 1,
          "grain id in row id (%lld %lld)", (long long)id[10], (long long)id[60]);
    CHECK(x[3 * 60 + 1] == 60.1 && isnan(x[3 * 10]), "position of grain 60 in its row");
    free(id);
    free(x);
    H5Fclose(f);
}

/* A run stopped at a checkpoint (step 1490) closes its writer keeping the .part,
 * and a later process resumes and completes it. */
static void test_close_resume(const GrScene *scene)
{
    char path[128], part[136];
    snprintf(path, sizeof path, "%s/closed.h5", dir);
    snprintf(part, sizeof part, "%s.part", path);
    GrError err = {0};
    GrResultWriter *w = gr_result_create(path, scene, "{}", &err);
    CHECK(w != NULL, "create: %s", err.message);
    if (!w)
        return;
    GrObserver o = gr_result_observer(w);
    feed(&o, 0, 1000); /* records to 1490, frame at 1000 */
    CHECK(gr_result_close(w, &err) == GR_OK, "close: %s", err.message);
    CHECK(access(part, F_OK) == 0 && access(path, F_OK) != 0, "close keeps only the .part");
    w = gr_result_resume(path, 1490, &err);
    CHECK(w != NULL, "resume after close: %s", err.message);
    if (!w)
        return;
    o = gr_result_observer(w);
    feed(&o, 1500, END_AT);
    CHECK(gr_result_finish(w, &err) == GR_OK, "finish after close and resume: %s", err.message);
    check_complete(path);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/granary-result-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    GrScene scene;
    scene_make(&scene);
    printf("complete run\n");
    test_complete(&scene);
    printf("aborted run\n");
    test_abort(&scene);
    printf("failed and interrupted runs\n");
    test_failed(&scene);
    printf("fixed-length string attributes of older files\n");
    test_legacy_strings();
    printf("resumed run (checkpoint at step 1500)\n");
    test_resume(&scene, 1500);
    printf("resumed run (checkpoint at the discharge's first step)\n");
    test_resume(&scene, DISCHARGE_AT);
    printf("closed and resumed run\n");
    test_close_resume(&scene);
    printf("resumed before the first particle frame\n");
    test_resume_before_frames(&scene);
    char cmd[160];
    if (getenv("GRANARY_KEEP_RESULT"))
        printf("files kept in %s\n", dir);
    snprintf(cmd, sizeof cmd, getenv("GRANARY_KEEP_RESULT") ? "true '%s'" : "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_exit();
}
