/* Listed grains from an H5MD particle file (grains.list.file): one frame
 * read, absent rows skipped, radii to diameters, the reference written back
 * and re-read to the same scene; the daemon's parser refuses the reference,
 * and bad files, frames or groups are named in the error. */
#include <hdf5.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "granary/scene_json.h"

/* Two frames of three grains under /particles/grains, as the result writer
 * lays them out; in frame 1 the middle grain is gone (id -1, NaN position). */
static void write_file(const char *path, int with_radius)
{
    hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t p = H5Gcreate2(f, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hid_t g = H5Gcreate2(p, "grains", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const double nan = NAN;
    double pos[2][3][3] = {{{0, 0, 0.001}, {0.002, 0, 0.001}, {0, 0.002, 0.001}},
                           {{0, 0, 0.0011}, {nan, nan, nan}, {0, 0.002, 0.0012}}};
    double vel[2][3][3] = {{{0}}, {{0.1, 0, -0.2}, {nan, nan, nan}, {0, 0.3, 0}}};
    double rad[2][3] = {{5e-4, 5e-4, 5e-4}, {5e-4, 5e-4, 4e-4}};
    int64_t ids[2][3] = {{0, 1, 2}, {0, -1, 2}};
    struct {
        const char *name;
        int rank;
        hsize_t dims[3];
        hid_t type;
        const void *data;
    } el[] = {{"position", 3, {2, 3, 3}, H5T_NATIVE_DOUBLE, pos},
              {"velocity", 3, {2, 3, 3}, H5T_NATIVE_DOUBLE, vel},
              {"radius", 2, {2, 3, 0}, H5T_NATIVE_DOUBLE, rad},
              {"id", 2, {2, 3, 0}, H5T_NATIVE_INT64, ids}};
    for (int k = 0; k < 4; k++) {
        if (!with_radius && strcmp(el[k].name, "radius") == 0)
            continue;
        hid_t e = H5Gcreate2(g, el[k].name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        hid_t sp = H5Screate_simple(el[k].rank, el[k].dims, NULL);
        hid_t d = H5Dcreate2(e, "value", el[k].type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        H5Dwrite(d, el[k].type, H5S_ALL, H5S_ALL, H5P_DEFAULT, el[k].data);
        H5Dclose(d);
        H5Sclose(sp);
        H5Gclose(e);
    }
    H5Gclose(g);
    H5Gclose(p);
    H5Fclose(f);
}

static const char *scene_with(const char *list)
{
    static char buf[2048];
    snprintf(buf, sizeof buf,
             "{\"materials\": {\"grain\": {\"youngs_modulus\": 7e7, \"poisson_ratio\": 0.25, "
             "\"density\": 2500}}, \"contacts\": [{\"between\": [\"grain\", \"grain\"], "
             "\"restitution\": 0.95, \"friction\": 0.5}], \"grains\": {\"list\": %s}, "
             "\"walls\": [{\"name\": \"floor\", \"type\": \"plane\", \"material\": \"grain\", "
             "\"point\": [0, 0, 0], \"normal\": [0, 0, 1]}], "
             "\"stages\": [{\"name\": \"run\", \"type\": \"run\", \"time\": 1e-3}], "
             "\"numerics\": {\"dt\": 5e-6}}",
             list);
    return buf;
}

static GrStatus parse_local(const char *dir, const char *list, GrScene *s, GrError *e)
{
    const char *t = scene_with(list);
    return gr_scene_parse_local(t, strlen(t), dir, s, e);
}

int main(void)
{
    char dir[] = "/tmp/granary-grainfile-XXXXXX";
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    char path[256], path2[256];
    snprintf(path, sizeof path, "%s/packing.h5", dir);
    snprintf(path2, sizeof path2, "%s/noradius.h5", dir);
    write_file(path, 1);
    write_file(path2, 0);
    GrError err = {0};
    GrScene s;

    /* the last frame, relative to the scene's directory */
    GrStatus st = parse_local(dir, "{\"file\": \"packing.h5\", \"material\": \"grain\"}", &s, &err);
    CHECK(st == GR_OK, "last frame: %s: %s", err.path, err.message);
    if (st == GR_OK) {
        CHECK(s.grains.n == 2, "absent row skipped: %ld grains", s.grains.n);
        CHECK(s.grains.position[2] == 0.0011 && s.grains.position[5] == 0.0012,
              "positions of frame 1: z %g %g", s.grains.position[2], s.grains.position[5]);
        CHECK(s.grains.velocity[0] == 0.1 && s.grains.velocity[4] == 0.3, "velocities of frame 1");
        CHECK(s.grains.diameter[0] == 1e-3 && s.grains.diameter[1] == 8e-4,
              "diameters from radii: %g %g", s.grains.diameter[0], s.grains.diameter[1]);
        CHECK(s.grains.source.frame == 1, "resolved frame %ld", s.grains.source.frame);
        /* written back as the reference, which re-reads to the same grains */
        char *json = gr_scene_to_json(&s);
        CHECK(json && strstr(json, "\"file\"") && !strstr(json, "\"positions\""),
              "written back as a file reference");
        GrScene b;
        if (json && gr_scene_parse_local(json, strlen(json), NULL, &b, &err) == GR_OK) {
            CHECK(b.grains.n == s.grains.n &&
                      !memcmp(b.grains.position, s.grains.position, 6 * sizeof(double)) &&
                      !memcmp(b.grains.diameter, s.grains.diameter, 2 * sizeof(double)),
                  "round trip gives the same grains");
            gr_scene_free(&b);
        } else {
            CHECK(0, "re-parse of the written scene: %s: %s", err.path, err.message);
        }
        free(json);
        gr_scene_free(&s);
    }

    /* frame 0 by index and from the end */
    st = parse_local(dir, "{\"file\": \"packing.h5\", \"frame\": -2, \"material\": \"grain\"}", &s,
                     &err);
    CHECK(st == GR_OK && s.grains.n == 3 && s.grains.position[2] == 0.001,
          "frame -2 is frame 0: %s", err.message);
    if (st == GR_OK)
        gr_scene_free(&s);

    /* no radius in the file: the scene's diameter, else an error at diameter */
    st = parse_local(dir,
                     "{\"file\": \"noradius.h5\", \"material\": \"grain\", \"diameter\": 0.0009}",
                     &s, &err);
    CHECK(st == GR_OK && s.grains.diameter[0] == 0.0009, "diameter from the scene: %s",
          err.message);
    if (st == GR_OK) {
        char *json = gr_scene_to_json(&s);
        CHECK(json && strstr(json, "\"diameter\""), "the scene's diameter is written back");
        free(json);
        gr_scene_free(&s);
    }
    st = parse_local(dir, "{\"file\": \"noradius.h5\", \"material\": \"grain\"}", &s, &err);
    CHECK(st != GR_OK && strcmp(err.path, "/grains/list/diameter") == 0, "no radius: %s: %s",
          err.path, err.message);

    /* errors name the field and the reason */
    struct {
        const char *list, *path, *word;
    } bad[] = {
        {"{\"file\": \"missing.h5\", \"material\": \"grain\"}", "/grains/list/file", "missing.h5"},
        {"{\"file\": \"packing.h5\", \"frame\": 5, \"material\": \"grain\"}", "/grains/list/file",
         "frame 5"},
        {"{\"file\": \"packing.h5\", \"group\": \"atoms\", \"material\": \"grain\"}",
         "/grains/list/file", "atoms"},
        {"{\"file\": \"packing.h5\", \"material\": \"grain\", \"positions\": [[0, 0, 0]]}",
         "/grains/list/positions", ""},
        {"{\"file\": \"packing.h5\"}", "/grains/list/material", ""},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        st = parse_local(dir, bad[k].list, &s, &err);
        CHECK(st != GR_OK && strcmp(err.path, bad[k].path) == 0 && strstr(err.message, bad[k].word),
              "case %zu: %s: %s", k, err.path, err.message);
        if (st == GR_OK)
            gr_scene_free(&s);
    }

    /* the daemon's parser does not read files */
    const char *t = scene_with("{\"file\": \"packing.h5\", \"material\": \"grain\"}");
    st = gr_scene_parse(t, strlen(t), &s, &err);
    CHECK(st != GR_OK && strcmp(err.path, "/grains/list/file") == 0 &&
              strstr(err.message, "local runs"),
          "gr_scene_parse refuses a file: %s: %s", err.path, err.message);

    unlink(path);
    unlink(path2);
    rmdir(dir);
    return check_exit();
}
