/* Result views on a file written by the result writer from synthetic records:
 * block grouping, count-weighted block averages, profile slices equal to the
 * averaged field's row and column, scaled profiles, CSV equal to JSON, live
 * flow equal to the finished file's /derived flow, and the query errors. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "granary/result_file.h"
#include "granary/result_view.h"
#include "granary/scene.h"

enum { NR = 3, NZ = 4, NSNAP = 6 };
#define BIN 0.001
static const long snap_grains[NSNAP] = {1000, 950, 900, 850, 800, 700};

/* Synthetic snapshot s: every number distinct, one empty bin in snapshot 1. */
static float count_of(int s, int b)
{
    return s == 1 && b == 4 ? 0.0f : (float)(s + 1 + b % 3);
}
static float vz_of(int s, int b)
{
    return -(0.1f * (float)(s + 1)) - 0.01f * (float)b;
}
static float density_of(int s, int b)
{
    return 0.5f + 0.01f * (float)s + 0.001f * (float)b;
}

static void make_scene(GrScene *sc)
{
    gr_scene_default(sc);
    sc->nmaterials = 1;
    snprintf(sc->materials[0].name, sizeof sc->materials[0].name, "glass");
    sc->materials[0].youngs_modulus = 7e7;
    sc->materials[0].poisson_ratio = 0.25;
    sc->materials[0].density = 2500;
    sc->nwalls = 2;
    sc->walls[0] = gr_wall_default(GR_WALL_CYLINDER);
    sc->walls[0].radius = 0.015;
    sc->walls[1] = gr_wall_default(GR_WALL_BASE);
    sc->walls[1].z = 0.0;
    sc->walls[1].orifice_radius = 0.0075;
    sc->fill.count = 1000;
    sc->fill.diameter = 0.001;
}

/* Writes the fill (50 samples) and a discharge at 100 grains/s with NSNAP snapshots. */
static int feed(GrResultWriter *w, GrError *err)
{
    GrObserver o = gr_result_observer(w);
    GrStageEvent ev = {GR_EVENT_STAGE_BEGIN, 0, "fill", GR_STAGE_FILL, 0, 0.0, NULL, NULL};
    if (o.on_event(o.user, &ev, err))
        return 1;
    int snap = 0;
    for (int i = 0; i <= 400; i++) {
        double t = 0.01 * i;
        if (i == 50) {
            ev.type = GR_EVENT_STAGE_END;
            ev.step = 500;
            ev.time = 0.5;
            ev.reason = "condition";
            if (o.on_event(o.user, &ev, err))
                return 1;
            GrPackingInfo pk = {.grains = 1000,
                                .fill_height = 0.1,
                                .bulk_density = 1500,
                                .solid_fraction = 0.6,
                                .beverloo_rate = 100.0};
            GrStageEvent d = {
                GR_EVENT_STAGE_BEGIN, 1, "discharge", GR_STAGE_DISCHARGE, 500, 0.5, NULL, &pk};
            if (o.on_event(o.user, &d, err))
                return 1;
        }
        long dis = i < 50 ? 0 : (long)lround(100.0 * (t - 0.5));
        GrSeriesRecord r = {0};
        r.step = 10L * i;
        r.time = t;
        r.stage = i < 50 ? 0 : 1;
        r.grains = 1000 - dis;
        r.grains_in_silo = i < 50 ? 20L * i : 1000 - dis;
        r.discharged = dis;
        r.kinetic_energy = 1e-6 * i;
        r.bottom_pressure = 50.0 + i;
        r.piston_z = NAN;
        if (o.on_series(o.user, &r, err))
            return 1;
        if (snap < NSNAP && i >= 50 && r.grains_in_silo <= snap_grains[snap]) {
            float c[NR * NZ], vz[NR * NZ], vr[NR * NZ], de[NR * NZ], p[NR * NZ];
            for (int b = 0; b < NR * NZ; b++) {
                c[b] = count_of(snap, b);
                vz[b] = vz_of(snap, b);
                vr[b] = 0.001f * (float)b;
                de[b] = density_of(snap, b);
                p[b] = 100.0f * (float)snap + (float)b;
            }
            GrFieldSnapshot fs = {r.step, t, snap_grains[snap], NR, NZ, BIN, 0.0, c, vz, vr, de, p};
            if (o.on_field(o.user, &fs, err))
                return 1;
            snap++;
        }
    }
    return snap == NSNAP ? 0 : 1;
}

static double num(const json_t *x)
{
    return json_is_number(x) ? json_number_value(x) : NAN;
}
static double at2(const json_t *doc, const char *key, int iz, int ir)
{
    return num(json_array_get(json_array_get(json_object_get(doc, key), iz), ir));
}

static void check_blocks(GrResultView *v)
{
    GrError err;
    GrViewQuery q = gr_view_query_default();
    q.size = 100;
    json_t *b = gr_view_blocks(v, &q, &err);
    CHECK(b != NULL, "blocks: %s", err.message);
    json_t *bl = json_object_get(b, "blocks");
    CHECK(json_array_size(bl) == 4, "4 blocks of 100 grains, got %zu", json_array_size(bl));
    long expect[4] = {2, 2, 1, 1};
    for (size_t k = 0; k < json_array_size(bl) && k < 4; k++) {
        json_t *e = json_array_get(bl, k);
        CHECK(json_integer_value(json_object_get(e, "snapshots")) == expect[k],
              "block %zu holds %lld snapshots, expected %ld", k,
              (long long)json_integer_value(json_object_get(e, "snapshots")), expect[k]);
        CHECK(json_integer_value(json_object_get(e, "grains_max")) == 1000 - 100 * (long)k,
              "block %zu upper bound", k);
    }
    json_decref(b);
}

/* Expected count-weighted mean of vz over snapshots s0..s1 at bin b. */
static double expected_vz(int s0, int s1, int b, double *mean_count)
{
    double cw = 0, c = 0;
    for (int s = s0; s <= s1; s++) {
        cw += (double)count_of(s, b) * (double)vz_of(s, b);
        c += count_of(s, b);
    }
    *mean_count = c / (s1 - s0 + 1);
    return c > 0 ? cw / c : 0.0;
}

static void check_field_and_profiles(GrResultView *v)
{
    GrError err;
    GrViewQuery q = gr_view_query_default();
    snprintf(q.name, sizeof q.name, "vz");
    q.block = 0;
    q.size = 100;
    json_t *f = gr_view_field(v, &q, &err);
    CHECK(f != NULL, "field: %s", err.message);
    CHECK(json_integer_value(json_object_get(f, "snapshots")) == 2, "block 0 has 2 snapshots");
    double maxerr = 0, cerr = 0;
    for (int iz = 0; iz < NZ; iz++)
        for (int ir = 0; ir < NR; ir++) {
            double mc;
            double e = expected_vz(0, 1, iz * NR + ir, &mc);
            maxerr = fmax(maxerr, fabs(at2(f, "values", iz, ir) - e));
            cerr = fmax(cerr, fabs(at2(f, "count", iz, ir) - mc));
        }
    CHECK_ABS(maxerr, 0.0, 1e-6, "count-weighted v_z over block 0 (max abs err)");
    CHECK_ABS(cerr, 0.0, 1e-9, "mean count per snapshot over block 0");

    /* Bin (1, 1) is empty in snapshot 1: its mean is snapshot 0's value alone. */
    CHECK_ABS(at2(f, "values", 1, 1), (double)vz_of(0, 4), 1e-7,
              "v_z of a bin empty in one snapshot");

    /* Profile along r at z = 2.5 mm is row 2 of the field; the bin centre is reported. */
    q.z = 0.0027;
    json_t *p = gr_view_profile(v, &q, &err);
    CHECK(p != NULL, "profile: %s", err.message);
    CHECK_ABS(num(json_object_get(p, "z")), 0.0025, 1e-12, "profile row centre z");
    double perr = 0;
    for (int ir = 0; ir < NR; ir++)
        perr = fmax(perr, fabs(num(json_array_get(json_object_get(p, "values"), ir)) -
                               at2(f, "values", 2, ir)));
    CHECK_ABS(perr, 0.0, 0.0, "profile along r equals the field's row");

    /* Scaled: values / v_z(0,0) of the same block. */
    q.scaled = 1;
    json_t *ps = gr_view_profile(v, &q, &err);
    CHECK(ps != NULL, "scaled profile: %s", err.message);
    double scale = at2(f, "values", 0, 0);
    CHECK_REL(num(json_object_get(ps, "scale")), scale, 1e-12, "scale = v_z(0,0)");
    double serr = 0;
    for (int ir = 0; ir < NR; ir++)
        serr = fmax(serr, fabs(num(json_array_get(json_object_get(ps, "values"), ir)) -
                               at2(f, "values", 2, ir) / scale));
    CHECK_ABS(serr, 0.0, 1e-12, "scaled profile = values / v_z(0,0)");

    /* Profile along z at r = 1.5 mm is column 1. */
    q.scaled = 0;
    q.z = NAN;
    q.r = 0.0015;
    json_t *pz = gr_view_profile(v, &q, &err);
    CHECK(pz != NULL, "profile along z: %s", err.message);
    double zerr = 0;
    for (int iz = 0; iz < NZ; iz++)
        zerr = fmax(zerr, fabs(num(json_array_get(json_object_get(pz, "values"), iz)) -
                               at2(f, "values", iz, 1)));
    CHECK_ABS(zerr, 0.0, 0.0, "profile along z equals the field's column");
    CHECK(strcmp(json_string_value(json_object_get(pz, "axis")), "z") == 0, "axis z");

    /* Density is a per-volume quantity: plain mean over the block's snapshots. */
    snprintf(q.name, sizeof q.name, "density");
    q.block = 1;
    json_t *fd = gr_view_field(v, &q, &err);
    CHECK(fd != NULL, "density field: %s", err.message);
    CHECK_ABS(at2(fd, "values", 3, 2), 0.5 * (density_of(2, 11) + density_of(3, 11)), 1e-7,
              "density: plain mean over block 1");

    /* CSV of the field (long form) and of the profile match the JSON. */
    char *csv = gr_view_csv(GR_VIEW_FIELD, f, &err);
    CHECK(csv != NULL, "field csv: %s", err.message);
    if (csv) {
        CHECK(strncmp(csv, "z,r,vz,count\n", 13) == 0, "field csv header: %.30s", csv);
        int rows = 0;
        double cmax = 0;
        for (char *line = strchr(csv, '\n') + 1; *line; line = strchr(line, '\n') + 1) {
            double z, r, val, cnt;
            if (sscanf(line, "%lf,%lf,%lf,%lf", &z, &r, &val, &cnt) != 4)
                break;
            int iz = (int)floor(z / BIN), ir = (int)floor(r / BIN);
            cmax = fmax(cmax, fabs(val - at2(f, "values", iz, ir)));
            rows++;
        }
        CHECK(rows == NR * NZ, "field csv rows %d", rows);
        CHECK_ABS(cmax, 0.0, 0.0, "field csv equals json");
        free(csv);
    }
    csv = gr_view_csv(GR_VIEW_PROFILE, ps, &err);
    CHECK(csv != NULL, "profile csv: %s", err.message);
    if (csv) {
        char *line = strchr(csv, '\n') + 1;
        double cmax = 0;
        for (int ir = 0; ir < NR; ir++, line = strchr(line, '\n') + 1) {
            double r, val, cnt;
            CHECK(sscanf(line, "%lf,%lf,%lf", &r, &val, &cnt) == 3, "profile csv row %d", ir);
            cmax = fmax(cmax, fabs(val - num(json_array_get(json_object_get(ps, "values"), ir))));
        }
        CHECK_ABS(cmax, 0.0, 0.0, "profile csv equals json");
        free(csv);
    }
    json_decref(fd);
    json_decref(pz);
    json_decref(ps);
    json_decref(p);
    json_decref(f);
}

static void expect_error(json_t *doc, const GrError *err, const char *path, const char *what)
{
    CHECK(doc == NULL && err->code == GR_ERR_INVALID && strcmp(err->path, path) == 0,
          "%s: expected an invalid-input error at %s, got code %d path '%s' (%s)", what, path,
          err->code, err->path, err->message);
    printf("  %-30s -> %s: %s\n", what, err->path, err->message);
    json_decref(doc);
}

static void check_errors(GrResultView *v)
{
    GrError err;
    GrViewQuery q = gr_view_query_default();
    snprintf(q.name, sizeof q.name, "vz");
    q.block = 0;
    q.size = 100;
    q.z = 0.5;
    expect_error(gr_view_profile(v, &q, &err), &err, "/query/z", "z outside the grid");
    q.z = 0.001;
    q.block = 4;
    expect_error(gr_view_profile(v, &q, &err), &err, "/query/block", "block out of range");
    q.block = 0;
    snprintf(q.name, sizeof q.name, "speed");
    expect_error(gr_view_field(v, &q, &err), &err, "/query/name", "unknown field name");
    snprintf(q.name, sizeof q.name, "vz");
    q.r = 0.001;
    expect_error(gr_view_profile(v, &q, &err), &err, "/query/r", "both z and r");
    q = gr_view_query_default();
    snprintf(q.name, sizeof q.name, "grains_in_silo,nonsense");
    expect_error(gr_view_series(v, &q, &err), &err, "/query/names", "unknown series");
    CHECK(gr_view_query_set(&q, "z", "abc", &err) == GR_ERR_INVALID &&
              strcmp(err.path, "/query/z") == 0,
          "z=abc rejected at /query/z");
    CHECK(gr_view_query_set(&q, "block", "-2", &err) == GR_ERR_INVALID &&
              strcmp(err.path, "/query/block") == 0,
          "block=-2 rejected");
    CHECK(gr_view_query_set(&q, "colour", "red", &err) == GR_ERR_INVALID &&
              strcmp(err.path, "/query/colour") == 0,
          "unknown key rejected");
    CHECK(gr_view_query_set(&q, "scaled", "true", &err) == GR_OK && q.scaled == 1, "scaled=true");
    CHECK(gr_view_query_set(&q, "z", "0.0075", &err) == GR_OK && q.z == 0.0075, "z=0.0075");
    CHECK(gr_view_query_set(&q, "window", "0", &err) == GR_ERR_INVALID &&
              strcmp(err.path, "/query/window") == 0,
          "window=0 rejected at /query/window");
    CHECK(gr_view_query_set(&q, "window", "0.2", &err) == GR_OK && q.window == 0.2, "window=0.2");
}

static void check_series_csv(GrResultView *v)
{
    GrError err;
    GrViewQuery q = gr_view_query_default();
    json_t *s = gr_view_series(v, &q, &err);
    CHECK(s != NULL, "series: %s", err.message);
    CHECK(json_array_size(json_object_get(s, "time")) == 401, "401 series samples, got %zu",
          json_array_size(json_object_get(s, "time")));
    CHECK(json_is_null(json_array_get(json_object_get(s, "piston_z"), 0)),
          "NaN piston_z is null in JSON");
    char *csv = gr_view_csv(GR_VIEW_SERIES, s, &err);
    CHECK(csv != NULL, "series csv: %s", err.message);
    if (csv) {
        const char *l2 = strchr(strchr(csv, '\n') + 1, '\n') + 1; /* sample 1 */
        double t, step, gis, dis;
        CHECK(sscanf(l2, "%lf,%lf,%lf,%lf", &t, &step, &gis, &dis) == 4, "series csv row");
        CHECK_ABS(t, num(json_array_get(json_object_get(s, "time"), 1)), 0.0, "series csv time");
        CHECK_ABS(gis, num(json_array_get(json_object_get(s, "grains_in_silo"), 1)), 0.0,
                  "series csv grains_in_silo");
        free(csv);
    }
    q.max_points = 10;
    json_t *s10 = gr_view_series(v, &q, &err);
    CHECK(s10 && json_array_size(json_object_get(s10, "time")) == 10, "max_points=10");
    CHECK_ABS(num(json_array_get(json_object_get(s10, "time"), 9)), 4.0, 1e-12,
              "strided series keeps the last sample");
    double last = num(json_array_get(json_object_get(s, "grains_in_silo"), 400));
    CHECK_ABS(num(json_array_get(json_object_get(s10, "grains_in_silo"), 9)), last, 0.0,
              "strided series reads the values at the kept samples");
    CHECK_ABS(num(json_array_get(json_object_get(s10, "step"), 9)), 4000.0, 0.0,
              "strided series reads the steps at the kept samples");
    q.max_points = 0;
    q.t0 = 1.0 - 1e-9;
    q.t1 = 2.0 + 1e-9;
    json_t *sw = gr_view_series(v, &q, &err);
    CHECK(sw && json_array_size(json_object_get(sw, "time")) == 101, "t0..t1 keeps 101 samples");
    CHECK_ABS(num(json_array_get(json_object_get(sw, "discharged"), 0)), 50.0, 0.0,
              "windowed series starts at t0 (50 grains out at t = 1 s)");
    json_decref(sw);
    json_decref(s10);
    json_decref(s);
}

/* Reader mode (a second process, as `granary fetch` on a running job would
 * be): opens the file the parent's writer holds open and prints the number of
 * blocks of 100 grains; exit 0 when the views answer. */
static int reader_main(const char *path)
{
    GrError err;
    GrResultView *v = gr_view_open(path, &err);
    if (!v) {
        fprintf(stderr, "reader: %s\n", err.message);
        return 2;
    }
    GrViewQuery q = gr_view_query_default();
    q.size = 100;
    json_t *b = gr_view_blocks(v, &q, &err);
    json_t *s = gr_view_summary(v, &err);
    int rc = b && s ? 0 : 3;
    if (b)
        printf("%zu\n", json_array_size(json_object_get(b, "blocks")));
    json_decref(b);
    json_decref(s);
    gr_view_close(v);
    return rc;
}

/* Runs this program in reader mode on path; returns the block count it printed or -1. */
static long other_process_blocks(const char *self, const char *path)
{
    int fd[2];
    if (pipe(fd) != 0)
        return -1;
    pid_t pid = fork();
    if (pid == 0) {
        dup2(fd[1], 1);
        close(fd[0]);
        close(fd[1]);
        execl(self, self, "--reader", path, (char *)NULL);
        _exit(127);
    }
    close(fd[1]);
    char buf[64] = {0};
    ssize_t n = read(fd[0], buf, sizeof buf - 1);
    close(fd[0]);
    int status = 0;
    if (pid < 0 || waitpid(pid, &status, 0) != pid || !WIFEXITED(status) ||
        WEXITSTATUS(status) != 0 || n <= 0)
        return -1;
    return strtol(buf, NULL, 10);
}

int main(int argc, char **argv)
{
    if (argc == 3 && strcmp(argv[1], "--reader") == 0)
        return reader_main(argv[2]);
    char dir[] = "/tmp/granary-view-XXXXXX";
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    char path[256], part[300];
    snprintf(path, sizeof path, "%s/run.h5", dir);
    snprintf(part, sizeof part, "%s.part", path);
    GrScene sc;
    make_scene(&sc);
    GrError err = {0};
    GrResultWriter *w = gr_result_create(path, &sc, "{\"name\": \"synthetic\"}", &err);
    CHECK(w != NULL, "writer: %s", err.message);
    if (!w)
        return check_exit();

    /* A file with nothing written yet: views answer empty documents. */
    GrResultView *v = gr_view_open(path, &err);
    CHECK(v != NULL, "open the fresh .part: %s", err.message);
    if (v) {
        json_t *s = gr_view_summary(v, &err);
        CHECK(s != NULL, "summary of an empty file: %s", err.message);
        json_decref(s);
        GrViewQuery q = gr_view_query_default();
        json_t *b = gr_view_blocks(v, &q, &err);
        CHECK(b && json_array_size(json_object_get(b, "blocks")) == 0, "no blocks yet");
        json_decref(b);
        json_t *fl = gr_view_flow(v, &q, &err);
        CHECK(fl && json_array_size(json_object_get(fl, "rate")) == 0, "no flow yet");
        CHECK(fl && json_is_null(json_object_get(fl, "discharge_begin_time")),
              "no discharge yet: discharge_begin_time null");
        json_decref(fl);
        gr_view_close(v);
    }

    CHECK(feed(w, &err) == 0, "feeding the writer: %s", err.message);
    CHECK(gr_result_flush(w, &err) == GR_OK, "flush: %s", err.message);

    /* Another process reads the file the writer still holds open (file locking off). */
    long nb = other_process_blocks("/proc/self/exe", path);
    CHECK(nb == 4, "a second process reads the live .part: %ld blocks (expected 4)", nb);

    /* The run is still going: the live views. */
    json_t *live = NULL;
    v = gr_view_open(path, &err);
    CHECK(v != NULL, "open the .part: %s", err.message);
    if (v) {
        CHECK(!gr_view_finished(v), "a .part is not finished");
        check_blocks(v);
        check_field_and_profiles(v);
        check_errors(v);
        check_series_csv(v);
        GrViewQuery q = gr_view_query_default();
        live = gr_view_flow(v, &q, &err);
        CHECK(live != NULL, "live flow: %s", err.message);
        CHECK(strcmp(json_string_value(json_object_get(live, "source")), "live") == 0,
              "flow measured live");
        CHECK_REL(num(json_object_get(live, "steady_rate")), 100.0, 0.02, "live steady rate (1/s)");
        CHECK_REL(num(json_object_get(live, "beverloo_rate")), 100.0, 1e-12, "beverloo rate");
        CHECK_ABS(num(json_object_get(live, "discharge_begin_time")), 0.5, 0.0,
                  "live flow: discharge_begin_time = the discharge stage's begin time");
        char *csv = gr_view_csv(GR_VIEW_FLOW, live, &err);
        CHECK(csv && strncmp(csv, "time,rate,height,rate_over_beverloo\n", 36) == 0,
              "flow csv header");
        free(csv);
        gr_view_close(v);
    }

    CHECK(gr_result_finish(w, &err) == GR_OK, "finish: %s", err.message);
    CHECK(access(part, F_OK) != 0 && access(path, F_OK) == 0, "renamed to the final name");
    v = gr_view_open(path, &err);
    CHECK(v != NULL, "open the finished file: %s", err.message);
    if (v && live) {
        CHECK(gr_view_finished(v), "finished file");
        GrViewQuery q = gr_view_query_default();
        json_t *fin = gr_view_flow(v, &q, &err);
        CHECK(fin && strcmp(json_string_value(json_object_get(fin, "source")), "derived") == 0,
              "finished flow from /derived");
        json_t *lr = json_object_get(live, "rate"), *fr = json_object_get(fin, "rate");
        json_t *lh = json_object_get(live, "height"), *fh = json_object_get(fin, "height");
        CHECK(json_array_size(lr) == json_array_size(fr) && json_array_size(lr) > 300,
              "live and derived flow lengths %zu %zu", json_array_size(lr), json_array_size(fr));
        double dq = 0, dh = 0;
        for (size_t i = 0; i < json_array_size(lr); i++) {
            dq = fmax(dq, fabs(num(json_array_get(lr, i)) - num(json_array_get(fr, i))));
            dh = fmax(dh, fabs(num(json_array_get(lh, i)) - num(json_array_get(fh, i))));
        }
        CHECK_ABS(dq, 0.0, 1e-9, "live flow rate = derived flow rate (max abs diff)");
        CHECK_ABS(dh, 0.0, 1e-12, "live height = derived height (max abs diff)");
        CHECK_REL(num(json_object_get(fin, "steady_rate")),
                  num(json_object_get(live, "steady_rate")), 1e-12, "derived steady rate = live");
        /* another window measures the flow again from the series */
        GrViewQuery qw = gr_view_query_default();
        qw.window = 4.0 * num(json_object_get(fin, "window"));
        json_t *wide = gr_view_flow(v, &qw, &err);
        CHECK(wide && strcmp(json_string_value(json_object_get(wide, "source")), "live") == 0 &&
                  num(json_object_get(wide, "window")) == qw.window &&
                  json_array_size(json_object_get(wide, "rate")) == json_array_size(fr),
              "flow?window= measured again with that window");
        json_decref(wide);
        CHECK_ABS(num(json_object_get(fin, "discharge_begin_time")), 0.5, 0.0,
                  "finished flow: discharge_begin_time");
        json_t *s = gr_view_summary(v, &err);
        CHECK(s && json_is_true(json_object_get(s, "finished")), "summary says finished");
        CHECK_REL(num(json_object_get(json_object_get(s, "packing"), "grains")), 1000, 0,
                  "summary packing grains");
        CHECK_REL(num(json_object_get(json_object_get(s, "geometry"), "silo_radius")), 0.015, 0,
                  "summary silo radius");
        CHECK_ABS(num(json_object_get(json_object_get(s, "derived"), "discharge_begin_time")), 0.5,
                  0.0, "summary derived.discharge_begin_time");
        json_decref(s);
        json_decref(fin);
    }
    gr_view_close(v);
    json_decref(live);
    gr_scene_free(&sc);
    remove(path);
    rmdir(dir);
    return check_exit();
}
