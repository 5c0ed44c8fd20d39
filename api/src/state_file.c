/* Saved states (state_file.h) in HDF5: every GrState array as its own dataset,
 * shapes [n] or [n][3], the opaque engine counters as ints[32] / reals[32], the
 * scene hash and the scene JSON for provenance. Written to a temporary name in
 * the same directory, flushed, fsync'd and renamed, so a crash mid-write never
 * replaces a good state with a torn one. */
#include "granary/state_file.h"

#include <fcntl.h>
#include <hdf5.h>
#include <libgen.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "h5util.h"

#define STATE_FORMAT "granary-state"
/* 2: the scene's parts hashed one by one ("parts"), wall indices counting the
 * walls present at the save */
#define STATE_FORMAT_VERSION 2

typedef struct Column {
    const char *name;
    int code;  /* 0 int64, 1 double, 2 int32 */
    int width; /* 1 or 3 values per row */
    int table; /* 0: grains (n), 1: pairs (npairs), 2: wall contacts (nwall), 3: exits */
    size_t offset;
} Column;

#define COL(n, t, w, tab)                                                                          \
    {                                                                                              \
#n, t, w, tab, offsetof(GrState, n)                                                        \
    }

static const Column columns[] = {
    COL(id, 0, 1, 0),         COL(position, 1, 3, 0),
    COL(velocity, 1, 3, 0),   COL(angular_velocity, 1, 3, 0),
    COL(force, 1, 3, 0),      COL(torque, 1, 3, 0),
    COL(radius, 1, 1, 0),     COL(material, 2, 1, 0),
    COL(pair_a, 0, 1, 1),     COL(pair_b, 0, 1, 1),
    COL(pair_xi, 1, 3, 1),    COL(wall_grain, 0, 1, 2),
    COL(wall_index, 2, 1, 2), COL(wall_xi, 1, 3, 2),
    COL(exit_time, 1, 1, 3),
};
enum { NCOLUMNS = sizeof columns / sizeof columns[0] };

static hid_t col_type(int i)
{
    int c = columns[i].code;
    return c == 0 ? H5T_NATIVE_INT64 : c == 1 ? H5T_NATIVE_DOUBLE : H5T_NATIVE_INT32;
}

static long table_rows(const GrState *s, int table)
{
    return table == 0 ? s->n : table == 1 ? s->npairs : table == 2 ? s->nwall : s->nexits;
}

static void **col_ptr(GrState *s, int i)
{
    return (void **)((char *)s + columns[i].offset);
}

static GrStatus write_column(hid_t file, const GrState *s, int i, GrError *err)
{
    const Column *c = &columns[i];
    hsize_t dims[2] = {(hsize_t)table_rows(s, c->table), (hsize_t)c->width};
    const void *data = *col_ptr((GrState *)s, i);
    if (dims[0] > 0 && !data)
        return gr_error_set(err, GR_ERR_INVALID, NULL, "state array '%s' is NULL", c->name);
    hid_t space = H5Screate_simple(c->width == 1 ? 1 : 2, dims, NULL);
    if (space < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: dataspace of '%s'", c->name);
    hid_t d = H5Dcreate2(file, c->name, col_type(i), space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    GrStatus st = GR_OK;
    if (d < 0 || (dims[0] > 0 && H5Dwrite(d, col_type(i), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0))
        st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot write '%s'", c->name);
    if (d >= 0)
        H5Dclose(d);
    H5Sclose(space);
    return st;
}

static GrStatus sync_path(const char *path, int directory, GrError *err)
{
    int fd = open(path, directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
    if (fd < 0 || fsync(fd) != 0) {
        if (fd >= 0)
            close(fd);
        return gr_error_set(err, GR_ERR_IO, NULL, "cannot sync '%s'", path);
    }
    close(fd);
    return GR_OK;
}

GrStatus gr_state_write(const char *path, const GrState *state, const char *scene_json,
                        GrError *err)
{
    h5u_quiet();
    char tmp[4200];
    if (snprintf(tmp, sizeof tmp, "%s.tmp%ld", path, (long)getpid()) >= (int)sizeof tmp)
        return gr_error_set(err, GR_ERR_INVALID, NULL, "state path too long");
    hid_t file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (file < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "cannot create '%s'", tmp);
    hid_t root = H5Gopen2(file, "/", H5P_DEFAULT);
    GrStatus st = root < 0 ? gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/'") : GR_OK;
    int version = STATE_FORMAT_VERSION;
    if (st == GR_OK)
        st = h5u_attr_str(root, "format", STATE_FORMAT, err);
    if (st == GR_OK)
        st = h5u_attr_ints(root, "format_version", &version, 1, err);
    if (st == GR_OK)
        st = h5u_attr_u64(root, "scene_hash", state->scene_hash, err);
    if (st == GR_OK)
        st = h5u_attr_str(root, "engine_version", gr_version(), err);
    for (int i = 0; i < NCOLUMNS && st == GR_OK; i++)
        st = write_column(file, state, i, err);
    if (st == GR_OK)
        st = h5u_write_1d(file, "parts", H5T_NATIVE_UINT64, GR_STATE_NPARTS, state->parts, NULL,
                          err);
    if (st == GR_OK)
        st = h5u_write_1d(file, "ints", H5T_NATIVE_UINT64, GR_STATE_NINT, state->ints, NULL, err);
    if (st == GR_OK)
        st =
            h5u_write_1d(file, "reals", H5T_NATIVE_DOUBLE, GR_STATE_NREAL, state->reals, NULL, err);
    if (st == GR_OK)
        st = h5u_write_text(file, "scene_json", scene_json ? scene_json : "", err);
    if (root >= 0)
        H5Gclose(root);
    if (st == GR_OK && H5Fflush(file, H5F_SCOPE_GLOBAL) < 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot flush '%s'", tmp);
    if (H5Fclose(file) < 0 && st == GR_OK)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot close '%s'", tmp);
    if (st == GR_OK)
        st = sync_path(tmp, 0, err);
    if (st == GR_OK && rename(tmp, path) != 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot rename '%s' to '%s'", tmp, path);
    if (st != GR_OK) {
        unlink(tmp);
        return st;
    }
    /* The rename itself is durable once the directory is synced. */
    char dir[4200];
    snprintf(dir, sizeof dir, "%s", path);
    return sync_path(dirname(dir), 1, err);
}

/* Reads one column, checking its shape against the table's row count (the
 * first column read of a table sets it). */
static GrStatus read_column(hid_t file, GrState *s, int i, long *rows, GrError *err)
{
    const Column *c = &columns[i];
    hid_t d = H5Dopen2(file, c->name, H5P_DEFAULT);
    if (d < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "state file: no dataset '%s'", c->name);
    hsize_t dims[2] = {0, 1};
    hid_t sp = H5Dget_space(d);
    int rank = sp >= 0 ? H5Sget_simple_extent_dims(sp, dims, NULL) : -1;
    if (sp >= 0)
        H5Sclose(sp);
    GrStatus st = GR_OK;
    if (rank != (c->width == 1 ? 1 : 2) || (rank == 2 && dims[1] != (hsize_t)c->width))
        st = gr_error_set(err, GR_ERR_IO, NULL, "state file: '%s' has the wrong shape", c->name);
    else if (*rows >= 0 && dims[0] != (hsize_t)*rows)
        st = gr_error_set(err, GR_ERR_IO, NULL, "state file: '%s' has %llu rows, expected %ld",
                          c->name, (unsigned long long)dims[0], *rows);
    if (st == GR_OK) {
        *rows = (long)dims[0];
        size_t bytes = (size_t)dims[0] * (size_t)c->width * H5Tget_size(col_type(i));
        void *buf = malloc(bytes ? bytes : 1);
        if (!buf)
            st = gr_error_set(err, GR_ERR_NOMEM, NULL, "no memory for '%s'", c->name);
        else if (bytes && H5Dread(d, col_type(i), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) {
            free(buf);
            st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot read '%s'", c->name);
        } else
            *col_ptr(s, i) = buf;
    }
    H5Dclose(d);
    return st;
}

static GrStatus read_fixed(hid_t file, const char *name, hid_t type, hsize_t n, void *out,
                           GrError *err)
{
    hsize_t rows = 0, per = 0;
    GrStatus st = h5u_rows(file, name, &rows, &per, err);
    if (st == GR_OK && (rows != n || per != 1))
        st = gr_error_set(err, GR_ERR_IO, NULL, "state file: '%s' should hold %llu values", name,
                          (unsigned long long)n);
    hid_t d = st == GR_OK ? H5Dopen2(file, name, H5P_DEFAULT) : H5I_INVALID_HID;
    if (st == GR_OK && (d < 0 || H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0))
        st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot read '%s'", name);
    if (d >= 0)
        H5Dclose(d);
    return st;
}

GrStatus gr_state_read(const char *path, GrState *state, GrError *err)
{
    h5u_quiet();
    memset(state, 0, sizeof *state);
    hid_t file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "cannot open state file '%s'", path);
    char format[32] = "";
    hid_t root = H5Gopen2(file, "/", H5P_DEFAULT);
    GrStatus st = root < 0 ? gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/'") : GR_OK;
    if (st == GR_OK && (h5u_read_attr_str(root, "format", format, sizeof format, NULL) != GR_OK ||
                        strcmp(format, STATE_FORMAT) != 0))
        st = gr_error_set(err, GR_ERR_IO, NULL, "'%s' is not a granary state file", path);
    int64_t version = 0;
    if (st == GR_OK &&
        (h5u_read_attr_i64(root, "format_version", &version, NULL) != GR_OK || version < 1))
        st = gr_error_set(err, GR_ERR_IO, NULL, "'%s': no readable format_version", path);
    if (st == GR_OK && version != STATE_FORMAT_VERSION)
        st = gr_error_set(err, GR_ERR_MISMATCH, NULL,
                          "'%s' is a state of format version %lld; this Granary reads version %d "
                          "(settle the packing again)",
                          path, (long long)version, STATE_FORMAT_VERSION);
    if (st == GR_OK)
        st = h5u_read_attr_u64(root, "scene_hash", &state->scene_hash, err);
    if (root >= 0)
        H5Gclose(root);
    long rows[4] = {-1, -1, -1, -1};
    for (int i = 0; i < NCOLUMNS && st == GR_OK; i++)
        st = read_column(file, state, i, &rows[columns[i].table], err);
    if (st == GR_OK) {
        state->n = rows[0];
        state->npairs = rows[1];
        state->nwall = rows[2];
        state->nexits = rows[3];
        st = read_fixed(file, "ints", H5T_NATIVE_UINT64, GR_STATE_NINT, state->ints, err);
    }
    if (st == GR_OK) {
        st = read_fixed(file, "parts", H5T_NATIVE_UINT64, GR_STATE_NPARTS, state->parts, err);
    }
    if (st == GR_OK)
        st = read_fixed(file, "reals", H5T_NATIVE_DOUBLE, GR_STATE_NREAL, state->reals, err);
    H5Fclose(file);
    if (st != GR_OK) {
        for (int i = 0; i < NCOLUMNS; i++) {
            free(*col_ptr(state, i));
            *col_ptr(state, i) = NULL;
        }
        memset(state, 0, sizeof *state);
    }
    return st;
}
