/* Listed grains read from an H5MD particle file (`grains.list.file`): one
 * frame of /particles/<group>, laid out as Granary's results write it
 * (api/RESULTS.md) or as any H5MD writer does: each element a group with a
 * time-dependent `value` [frames][N](3), or a dataset [N](3) fixed in time.
 * A packing of 3e5 grains then costs the scene a few arrays instead of a JSON
 * tree of a million numbers. Only local runs read files (see
 * gr_scene_parse_local); the daemon refuses the reference. */
#include <hdf5.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "h5util.h"
#include "scene_internal.h"

/* The grains of one frame above this count are refused (a hostile or broken
 * file could otherwise ask for any allocation). */
#define MAX_FILE_GRAINS 100000000L

typedef struct Elem {
    hid_t ds;
    int timed; /* value [frames][N](width) rather than [N](width) */
    hsize_t frames, n;
} Elem;

/* Opens element `name` of the particles group with rows of `width` values
 * (1: scalars). Returns 1 when found, 0 when absent, -1 (why set) when its
 * shape is not an H5MD element's. */
static int open_elem(hid_t grp, const char *name, int width, Elem *e, char *why, size_t len)
{
    memset(e, 0, sizeof *e);
    e->ds = H5I_INVALID_HID;
    if (!h5u_exists(grp, name))
        return 0;
    char path[96];
    /* a group is a time-dependent element (HDF5 errors are silenced) */
    hid_t g = H5Gopen2(grp, name, H5P_DEFAULT);
    e->timed = g >= 0;
    if (g >= 0)
        H5Gclose(g);
    snprintf(path, sizeof path, e->timed ? "%s/value" : "%s", name);
    e->ds = H5Dopen2(grp, path, H5P_DEFAULT);
    if (e->ds < 0)
        return snprintf(why, len, "cannot open '%s'", path), -1;
    hid_t sp = H5Dget_space(e->ds);
    int rank = H5Sget_simple_extent_ndims(sp);
    hsize_t dims[4] = {0, 0, 0, 0};
    if (rank >= 1 && rank <= 4)
        H5Sget_simple_extent_dims(sp, dims, NULL);
    H5Sclose(sp);
    int want = (e->timed ? 1 : 0) + (width > 1 ? 2 : 1);
    if (rank != want || (width > 1 && dims[rank - 1] != (hsize_t)width))
        return snprintf(why, len, "'%s' has rank %d; an H5MD element of %s %s is expected", path,
                        rank, width > 1 ? "3-vectors" : "scalars",
                        e->timed ? "[frames][N]..." : "[N]..."),
               -1;
    e->frames = e->timed ? dims[0] : 1;
    e->n = e->timed ? dims[1] : dims[0];
    return 1;
}

/* Frame f of element e into out (n x width doubles, or int64 for ids). */
static int read_frame(const Elem *e, hsize_t f, int width, hid_t memtype, void *out)
{
    hsize_t start[3] = {0, 0, 0}, count[3] = {1, 1, 1};
    int rank = 0;
    if (e->timed) {
        start[rank] = f;
        count[rank++] = 1;
    }
    count[rank++] = e->n;
    if (width > 1)
        count[rank++] = (hsize_t)width;
    hid_t fs = H5Dget_space(e->ds);
    hsize_t mcount = e->n * (hsize_t)(width > 1 ? width : 1);
    hid_t ms = H5Screate_simple(1, &mcount, NULL);
    int ok = fs >= 0 && ms >= 0 &&
             H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, NULL, count, NULL) >= 0 &&
             H5Dread(e->ds, memtype, ms, fs, H5P_DEFAULT, out) >= 0;
    if (ms >= 0)
        H5Sclose(ms);
    if (fs >= 0)
        H5Sclose(fs);
    return ok ? 0 : -1;
}

static void close_elem(Elem *e)
{
    if (e->ds >= 0)
        H5Dclose(e->ds);
    e->ds = H5I_INVALID_HID;
}

/* The only group under /particles, when group is empty. */
static int pick_group(hid_t file, char *group, size_t cap, char *why, size_t len)
{
    if (group[0])
        return 0;
    hid_t p = H5Gopen2(file, "particles", H5P_DEFAULT);
    if (p < 0)
        return snprintf(why, len, "no /particles group (not an H5MD particle file)"), -1;
    H5G_info_t gi;
    int rc = -1;
    if (H5Gget_info(p, &gi) >= 0 && gi.nlinks == 1) {
        ssize_t k =
            H5Lget_name_by_idx(p, ".", H5_INDEX_NAME, H5_ITER_INC, 0, group, cap, H5P_DEFAULT);
        rc = k > 0 && (size_t)k < cap ? 0 : -1;
        if (rc)
            snprintf(why, len, "cannot read the name of the group under /particles");
    } else {
        snprintf(why, len, "/particles holds %llu groups: name one with 'group'",
                 (unsigned long long)gi.nlinks);
    }
    H5Gclose(p);
    return rc;
}

int gr_grain_file_read(SjCtx *c, const char *path, const char *group_in, long frame_in,
                       double diameter, int has_diameter, GrGrainList *g)
{
    char why[320] = "";
    char group[GR_NAME_LEN];
    snprintf(group, sizeof group, "%s", group_in ? group_in : "");
    h5u_quiet();
    hid_t file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file < 0)
        return sj_fail_at(c, "file", "cannot open '%s' as an HDF5 file", path);
    Elem pos, vel, ang, rad, id;
    memset(&pos, 0, sizeof pos);
    pos.ds = vel.ds = ang.ds = rad.ds = id.ds = H5I_INVALID_HID;
    hid_t grp = H5I_INVALID_HID;
    double *x = NULL, *v = NULL, *w = NULL, *r = NULL;
    int64_t *ids = NULL;
    int rc = -1;
    if (pick_group(file, group, sizeof group, why, sizeof why))
        goto done;
    char gpath[GR_NAME_LEN + 16];
    snprintf(gpath, sizeof gpath, "particles/%s", group);
    if (!h5u_exists(file, gpath)) {
        snprintf(why, sizeof why, "no group /%s", gpath);
        goto done;
    }
    grp = H5Gopen2(file, gpath, H5P_DEFAULT);
    int hp = grp < 0 ? -1 : open_elem(grp, "position", 3, &pos, why, sizeof why);
    if (hp <= 0) {
        if (hp == 0)
            snprintf(why, sizeof why, "/%s has no 'position'", gpath);
        goto done;
    }
    if (open_elem(grp, "velocity", 3, &vel, why, sizeof why) < 0 ||
        open_elem(grp, "angular_velocity", 3, &ang, why, sizeof why) < 0 ||
        open_elem(grp, "radius", 1, &rad, why, sizeof why) < 0 ||
        open_elem(grp, "id", 1, &id, why, sizeof why) < 0)
        goto done;
    long frames = (long)pos.frames;
    long f = frame_in < 0 ? frames + frame_in : frame_in;
    if (f < 0 || f >= frames) {
        snprintf(why, sizeof why, "frame %ld is outside the file's %ld frames", frame_in, frames);
        goto done;
    }
    const Elem *others[] = {&vel, &ang, &rad, &id};
    for (int k = 0; k < 4; k++)
        if (others[k]->ds >= 0 &&
            (others[k]->n != pos.n || (others[k]->timed && others[k]->frames <= (hsize_t)f))) {
            snprintf(why, sizeof why, "its elements disagree with 'position' in size or frames");
            goto done;
        }
    if (pos.n == 0 || pos.n > (hsize_t)MAX_FILE_GRAINS) {
        snprintf(why, sizeof why, "'position' holds %llu grains (1 to %ld allowed)",
                 (unsigned long long)pos.n, MAX_FILE_GRAINS);
        goto done;
    }
    if (rad.ds < 0 && !has_diameter) {
        rc = sj_fail_at(c, "diameter", "the file has no 'radius': give 'diameter'");
        goto out;
    }
    long n = (long)pos.n;
    x = malloc((size_t)n * 3 * sizeof *x);
    v = calloc((size_t)n * 3, sizeof *v);
    w = calloc((size_t)n * 3, sizeof *w);
    r = malloc((size_t)n * sizeof *r);
    ids = id.ds >= 0 ? malloc((size_t)n * sizeof *ids) : NULL;
    if (!x || !v || !w || !r || (id.ds >= 0 && !ids)) {
        snprintf(why, sizeof why, "out of memory for %ld grains", n);
        goto done;
    }
    hsize_t fr = (hsize_t)f;
    if (read_frame(&pos, pos.timed ? fr : 0, 3, H5T_NATIVE_DOUBLE, x) ||
        (vel.ds >= 0 && read_frame(&vel, vel.timed ? fr : 0, 3, H5T_NATIVE_DOUBLE, v)) ||
        (ang.ds >= 0 && read_frame(&ang, ang.timed ? fr : 0, 3, H5T_NATIVE_DOUBLE, w)) ||
        (rad.ds >= 0 && read_frame(&rad, rad.timed ? fr : 0, 1, H5T_NATIVE_DOUBLE, r)) ||
        (ids && read_frame(&id, id.timed ? fr : 0, 1, H5T_NATIVE_INT64, ids))) {
        snprintf(why, sizeof why, "cannot read frame %ld", f);
        goto done;
    }
    /* rows of absent grains (id -1, NaN position: Granary's fill values) are
     * skipped; the others are compacted in order */
    long m = 0;
    for (long i = 0; i < n; i++) {
        if ((ids && ids[i] < 0) || !isfinite(x[3 * i]) || !isfinite(x[3 * i + 1]) ||
            !isfinite(x[3 * i + 2]))
            continue;
        double d = rad.ds >= 0 ? 2.0 * r[i] : diameter;
        if (!(d > 0.0) || !isfinite(d)) {
            snprintf(why, sizeof why, "grain row %ld has radius %g: radii must be > 0", i, 0.5 * d);
            goto done;
        }
        for (int a = 0; a < 3; a++) {
            if (!isfinite(v[3 * i + a]) || !isfinite(w[3 * i + a])) {
                snprintf(why, sizeof why, "grain row %ld has a non-finite velocity", i);
                goto done;
            }
            x[3 * m + a] = x[3 * i + a];
            v[3 * m + a] = v[3 * i + a];
            w[3 * m + a] = w[3 * i + a];
        }
        r[m] = d;
        m++;
    }
    if (m == 0) {
        snprintf(why, sizeof why, "frame %ld holds no grain", f);
        goto done;
    }
    g->n = m;
    g->position = x;
    g->velocity = v;
    g->angular_velocity = w;
    g->diameter = r;
    x = v = w = r = NULL;
    snprintf(g->source.path, sizeof g->source.path, "%s", path);
    snprintf(g->source.group, sizeof g->source.group, "%s", group);
    g->source.frame = f;
    g->source.diameter_from_scene = rad.ds < 0;
    rc = 0;
done:
    if (rc)
        rc = sj_fail_at(c, "file", "%s: %s", path, why);
out:
    close_elem(&pos);
    close_elem(&vel);
    close_elem(&ang);
    close_elem(&rad);
    close_elem(&id);
    if (grp >= 0)
        H5Gclose(grp);
    H5Fclose(file);
    free(x);
    free(v);
    free(w);
    free(r);
    free(ids);
    return rc;
}
