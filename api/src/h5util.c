/* HDF5 helpers (h5util.h): attributes, appendable datasets, whole reads, each
 * with every return checked and the failing object named in the error. */
#include "h5util.h"

#include <stdlib.h>
#include <string.h>

void h5u_quiet(void)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

static GrStatus io_error(GrError *err, const char *what, const char *name)
{
    return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot %s '%s'", what, name);
}

/* Fixed-length, NUL-terminated string type of `size` bytes (at least 1). */
static hid_t str_type(size_t size)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    if (t < 0)
        return H5I_INVALID_HID;
    if (H5Tset_size(t, size ? size : 1) < 0 || H5Tset_strpad(t, H5T_STR_NULLTERM) < 0) {
        H5Tclose(t);
        return H5I_INVALID_HID;
    }
    return t;
}

/* Writes an attribute of `type`, shape n (n = 0: scalar), replacing any old one. */
static GrStatus attr_write(hid_t obj, const char *name, hid_t type, hsize_t n, const void *data,
                           GrError *err)
{
    if (H5Aexists(obj, name) > 0 && H5Adelete(obj, name) < 0)
        return io_error(err, "replace attribute", name);
    hid_t space = n ? H5Screate_simple(1, &n, NULL) : H5Screate(H5S_SCALAR);
    if (space < 0)
        return io_error(err, "create attribute", name);
    hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    herr_t rc = a < 0 ? -1 : H5Awrite(a, type, data);
    if (a >= 0)
        H5Aclose(a);
    H5Sclose(space);
    return rc < 0 ? io_error(err, "write attribute", name) : GR_OK;
}

/* Variable-length UTF-8 string type, the form H5MD readers expect of string
 * attributes (h5py reads it as str, not bytes). */
static hid_t vlen_str_type(void)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    if (t < 0)
        return H5I_INVALID_HID;
    if (H5Tset_size(t, H5T_VARIABLE) < 0 || H5Tset_cset(t, H5T_CSET_UTF8) < 0 ||
        H5Tset_strpad(t, H5T_STR_NULLTERM) < 0) {
        H5Tclose(t);
        return H5I_INVALID_HID;
    }
    return t;
}

GrStatus h5u_attr_str(hid_t obj, const char *name, const char *value, GrError *err)
{
    hid_t t = vlen_str_type();
    if (t < 0)
        return io_error(err, "make string type for", name);
    GrStatus st = attr_write(obj, name, t, 0, &value, err);
    H5Tclose(t);
    return st;
}

GrStatus h5u_attr_strs(hid_t obj, const char *name, const char *const *values, int n, GrError *err)
{
    if (n < 1)
        return gr_error_set(err, GR_ERR_INVALID, NULL, "empty string list for '%s'", name);
    hid_t t = vlen_str_type();
    if (t < 0)
        return io_error(err, "make string type for", name);
    GrStatus st = attr_write(obj, name, t, (hsize_t)n, values, err);
    H5Tclose(t);
    return st;
}

GrStatus h5u_attr_ints(hid_t obj, const char *name, const int *values, int n, GrError *err)
{
    return attr_write(obj, name, H5T_NATIVE_INT, (hsize_t)n, values, err);
}

GrStatus h5u_attr_double(hid_t obj, const char *name, double value, GrError *err)
{
    return attr_write(obj, name, H5T_NATIVE_DOUBLE, 0, &value, err);
}

GrStatus h5u_attr_i64(hid_t obj, const char *name, int64_t value, GrError *err)
{
    return attr_write(obj, name, H5T_NATIVE_INT64, 0, &value, err);
}

GrStatus h5u_attr_u64(hid_t obj, const char *name, uint64_t value, GrError *err)
{
    return attr_write(obj, name, H5T_NATIVE_UINT64, 0, &value, err);
}

static GrStatus attr_read(hid_t obj, const char *name, hid_t memtype, void *value, GrError *err)
{
    hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
    if (a < 0)
        return io_error(err, "open attribute", name);
    herr_t rc = H5Aread(a, memtype, value);
    H5Aclose(a);
    return rc < 0 ? io_error(err, "read attribute", name) : GR_OK;
}

GrStatus h5u_read_attr_double(hid_t obj, const char *name, double *value, GrError *err)
{
    return attr_read(obj, name, H5T_NATIVE_DOUBLE, value, err);
}

GrStatus h5u_read_attr_i64(hid_t obj, const char *name, int64_t *value, GrError *err)
{
    return attr_read(obj, name, H5T_NATIVE_INT64, value, err);
}

GrStatus h5u_read_attr_u64(hid_t obj, const char *name, uint64_t *value, GrError *err)
{
    return attr_read(obj, name, H5T_NATIVE_UINT64, value, err);
}

GrStatus h5u_read_attr_str(hid_t obj, const char *name, char *buf, size_t len, GrError *err)
{
    hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
    if (a < 0)
        return io_error(err, "open attribute", name);
    hid_t ft = H5Aget_type(a), fs = H5Aget_space(a);
    htri_t vlen = ft >= 0 ? H5Tis_variable_str(ft) : -1;
    size_t size = ft >= 0 ? H5Tget_size(ft) : 0;
    GrStatus st = GR_OK;
    if (ft < 0 || fs < 0 || H5Tget_class(ft) != H5T_STRING || vlen < 0 || size == 0 ||
        H5Sget_simple_extent_npoints(fs) != 1) {
        st = gr_error_set(err, GR_ERR_IO, NULL, "attribute '%s' is not a single string", name);
    } else if (vlen) {
        /* this version's form: variable-length (UTF-8); HDF5 converts no
         * character sets, so the memory type takes the file's */
        char *s = NULL;
        hid_t mt = vlen_str_type();
        if (mt < 0 || H5Tset_cset(mt, H5Tget_cset(ft)) < 0 || H5Aread(a, mt, &s) < 0)
            st = io_error(err, "read attribute", name);
        else if (len)
            snprintf(buf, len, "%s", s ? s : "");
        if (s)
            H5free_memory(s);
        if (mt >= 0)
            H5Tclose(mt);
    } else {
        /* older files: fixed-length, NUL-terminated or NUL-padded */
        char *tmp = calloc(1, size + 1);
        hid_t mt = str_type(size + 1);
        if (!tmp || mt < 0 || H5Tset_cset(mt, H5Tget_cset(ft)) < 0 || H5Aread(a, mt, tmp) < 0)
            st = io_error(err, "read attribute", name);
        else if (len)
            snprintf(buf, len, "%s", tmp);
        if (mt >= 0)
            H5Tclose(mt);
        free(tmp);
    }
    if (fs >= 0)
        H5Sclose(fs);
    if (ft >= 0)
        H5Tclose(ft);
    H5Aclose(a);
    return st;
}

hid_t h5u_group(hid_t loc, const char *path, GrError *err)
{
    hid_t g = H5Gcreate2(loc, path, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0)
        io_error(err, "create group", path);
    return g;
}

GrStatus h5u_append_create(hid_t loc, const char *path, hid_t type, int rank, const hsize_t *inner,
                           hsize_t chunk_rows, int compress, const void *fill, const char *unit,
                           GrError *err)
{
    hsize_t dims[4] = {0}, maxdims[4] = {H5S_UNLIMITED}, chunk[4] = {chunk_rows ? chunk_rows : 1};
    if (rank < 1 || rank > 4)
        return gr_error_set(err, GR_ERR_INVALID, NULL, "rank %d of '%s' out of range", rank, path);
    for (int i = 1; i < rank; i++) {
        dims[i] = maxdims[i] = inner[i - 1];
        chunk[i] = inner[i - 1] ? inner[i - 1] : 1;
    }
    GrStatus st = GR_OK;
    hid_t space = H5Screate_simple(rank, dims, maxdims);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (space < 0 || dcpl < 0 || H5Pset_chunk(dcpl, rank, chunk) < 0 ||
        (compress && (H5Pset_shuffle(dcpl) < 0 || H5Pset_deflate(dcpl, 4) < 0)) ||
        (fill && H5Pset_fill_value(dcpl, type, fill) < 0)) {
        st = io_error(err, "set up dataset", path);
    } else {
        hid_t d = H5Dcreate2(loc, path, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
        if (d < 0)
            st = io_error(err, "create dataset", path);
        else {
            if (unit)
                st = h5u_attr_str(d, "unit", unit, err);
            H5Dclose(d);
        }
    }
    if (dcpl >= 0)
        H5Pclose(dcpl);
    if (space >= 0)
        H5Sclose(space);
    return st;
}

/* Writes `nrows` rows starting at row `at` of an open dataset. */
static GrStatus write_rows(hid_t d, const char *path, hid_t memtype, hsize_t at, hsize_t nrows,
                           const void *data, GrError *err)
{
    hsize_t dims[4], start[4] = {at}, count[4] = {nrows};
    hid_t fs = H5Dget_space(d);
    int rank = fs >= 0 ? H5Sget_simple_extent_dims(fs, dims, NULL) : -1;
    if (rank < 1 || rank > 4) {
        if (fs >= 0)
            H5Sclose(fs);
        return io_error(err, "inspect dataset", path);
    }
    for (int i = 1; i < rank; i++) {
        start[i] = 0;
        count[i] = dims[i];
    }
    hid_t ms = H5Screate_simple(rank, count, NULL);
    herr_t rc = ms < 0 ? -1 : H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, NULL, count, NULL);
    if (rc >= 0)
        rc = H5Dwrite(d, memtype, ms, fs, H5P_DEFAULT, data);
    if (ms >= 0)
        H5Sclose(ms);
    H5Sclose(fs);
    return rc < 0 ? io_error(err, "write rows of", path) : GR_OK;
}

GrStatus h5u_append_ds(hid_t d, const char *name, hid_t memtype, hsize_t nrows, const void *data,
                       GrError *err)
{
    if (nrows == 0)
        return GR_OK;
    hsize_t dims[4];
    hid_t fs = H5Dget_space(d);
    int rank = fs >= 0 ? H5Sget_simple_extent_dims(fs, dims, NULL) : -1;
    if (fs >= 0)
        H5Sclose(fs);
    if (rank < 1 || rank > 4)
        return io_error(err, "inspect dataset", name);
    hsize_t at = dims[0];
    dims[0] += nrows;
    if (H5Dset_extent(d, dims) < 0)
        return io_error(err, "extend dataset", name);
    return write_rows(d, name, memtype, at, nrows, data, err);
}

/* Opens a dataset to write without a chunk cache: H5Dwrite then writes its
 * chunks itself, and a failed write (ENOSPC) fails there. With a cache, the
 * dirty chunk of a failed write stays behind and HDF5 1.10 overruns the cache
 * retrying it in H5Dclose, then crashes at exit. The datasets opened here are
 * closed after one write, so the cache would not be reused anyway. */
static hid_t open_uncached(hid_t loc, const char *path)
{
    hid_t dapl = H5Pcreate(H5P_DATASET_ACCESS);
    if (dapl < 0 || H5Pset_chunk_cache(dapl, H5D_CHUNK_CACHE_NSLOTS_DEFAULT, 0,
                                       H5D_CHUNK_CACHE_W0_DEFAULT) < 0) {
        if (dapl >= 0)
            H5Pclose(dapl);
        return H5I_INVALID_HID;
    }
    hid_t d = H5Dopen2(loc, path, dapl);
    H5Pclose(dapl);
    return d;
}

GrStatus h5u_append(hid_t loc, const char *path, hid_t memtype, hsize_t nrows, const void *data,
                    GrError *err)
{
    if (nrows == 0)
        return GR_OK;
    hid_t d = open_uncached(loc, path);
    if (d < 0)
        return io_error(err, "open dataset", path);
    GrStatus st = h5u_append_ds(d, path, memtype, nrows, data, err);
    H5Dclose(d);
    return st;
}

GrStatus h5u_write_row(hid_t loc, const char *path, hid_t memtype, hsize_t row, const void *data,
                       GrError *err)
{
    hid_t d = open_uncached(loc, path);
    if (d < 0)
        return io_error(err, "open dataset", path);
    GrStatus st = write_rows(d, path, memtype, row, 1, data, err);
    H5Dclose(d);
    return st;
}

GrStatus h5u_truncate(hid_t loc, const char *path, hsize_t nrows, GrError *err)
{
    hid_t d = H5Dopen2(loc, path, H5P_DEFAULT);
    if (d < 0)
        return io_error(err, "open dataset", path);
    hsize_t dims[4];
    hid_t fs = H5Dget_space(d);
    int rank = fs >= 0 ? H5Sget_simple_extent_dims(fs, dims, NULL) : -1;
    if (fs >= 0)
        H5Sclose(fs);
    GrStatus st = GR_OK;
    if (rank < 1 || rank > 4)
        st = io_error(err, "inspect dataset", path);
    else if (dims[0] > nrows) {
        dims[0] = nrows;
        if (H5Dset_extent(d, dims) < 0)
            st = io_error(err, "truncate dataset", path);
    }
    H5Dclose(d);
    return st;
}

GrStatus h5u_rows(hid_t loc, const char *path, hsize_t *nrows, hsize_t *per_row, GrError *err)
{
    hid_t d = H5Dopen2(loc, path, H5P_DEFAULT);
    if (d < 0)
        return io_error(err, "open dataset", path);
    hsize_t dims[4];
    hid_t fs = H5Dget_space(d);
    int rank = fs >= 0 ? H5Sget_simple_extent_dims(fs, dims, NULL) : -1;
    if (fs >= 0)
        H5Sclose(fs);
    H5Dclose(d);
    if (rank < 0 || rank > 4)
        return io_error(err, "inspect dataset", path);
    hsize_t per = 1;
    for (int i = 1; i < rank; i++)
        per *= dims[i];
    *nrows = rank == 0 ? 1 : dims[0];
    if (per_row)
        *per_row = per;
    return GR_OK;
}

herr_t h5u_read_extent(hid_t d, hid_t memtype, hid_t fs, void *buf)
{
    hssize_t np = H5Sget_simple_extent_npoints(fs);
    if (np <= 0)
        return np < 0 ? -1 : 0;
    hsize_t n = (hsize_t)np;
    hid_t ms = H5Screate_simple(1, &n, NULL);
    herr_t rc = ms < 0 ? -1 : H5Dread(d, memtype, ms, fs, H5P_DEFAULT, buf);
    if (ms >= 0)
        H5Sclose(ms);
    return rc;
}

GrStatus h5u_read_all(hid_t loc, const char *path, hid_t memtype, void **data, hsize_t *nrows,
                      GrError *err)
{
    *data = NULL;
    *nrows = 0;
    hid_t d = H5Dopen2(loc, path, H5P_DEFAULT);
    if (d < 0)
        return io_error(err, "open dataset", path);
    hid_t fs = H5Dget_space(d);
    hsize_t dims[4];
    int rank = fs >= 0 ? H5Sget_simple_extent_dims(fs, dims, NULL) : -1;
    hssize_t np = fs >= 0 ? H5Sget_simple_extent_npoints(fs) : -1;
    GrStatus st = GR_OK;
    if (rank < 0 || rank > 4 || np < 0) {
        st = io_error(err, "inspect dataset", path);
    } else if (np > 0) {
        void *buf = malloc((size_t)np * H5Tget_size(memtype));
        if (!buf)
            st = gr_error_set(err, GR_ERR_NOMEM, NULL, "no memory to read '%s'", path);
        else if (h5u_read_extent(d, memtype, fs, buf) < 0) {
            free(buf);
            st = io_error(err, "read dataset", path);
        } else {
            *data = buf;
            *nrows = rank == 0 ? 1 : dims[0];
        }
    }
    if (fs >= 0)
        H5Sclose(fs);
    H5Dclose(d);
    return st;
}

GrStatus h5u_write_1d(hid_t loc, const char *path, hid_t type, hsize_t n, const void *data,
                      const char *unit, GrError *err)
{
    hid_t space = H5Screate_simple(1, &n, NULL);
    if (space < 0)
        return io_error(err, "create dataspace for", path);
    hid_t d = H5Dcreate2(loc, path, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    GrStatus st = GR_OK;
    if (d < 0)
        st = io_error(err, "create dataset", path);
    else {
        if (n > 0 && H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
            st = io_error(err, "write dataset", path);
        if (st == GR_OK && unit)
            st = h5u_attr_str(d, "unit", unit, err);
        H5Dclose(d);
    }
    H5Sclose(space);
    return st;
}

GrStatus h5u_write_text(hid_t loc, const char *path, const char *text, GrError *err)
{
    hid_t t = str_type(strlen(text) + 1);
    hid_t space = H5Screate(H5S_SCALAR);
    GrStatus st = GR_OK;
    if (t < 0 || space < 0)
        st = io_error(err, "set up text", path);
    else {
        hid_t d = H5Dcreate2(loc, path, t, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (d < 0 || H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, text) < 0)
            st = io_error(err, "write text", path);
        if (d >= 0)
            H5Dclose(d);
    }
    if (space >= 0)
        H5Sclose(space);
    if (t >= 0)
        H5Tclose(t);
    return st;
}

GrStatus h5u_read_text(hid_t loc, const char *path, char **text, GrError *err)
{
    *text = NULL;
    hid_t d = H5Dopen2(loc, path, H5P_DEFAULT);
    if (d < 0)
        return io_error(err, "open text", path);
    hid_t ft = H5Dget_type(d);
    size_t size = ft >= 0 ? H5Tget_size(ft) : 0;
    GrStatus st = GR_OK;
    if (ft < 0 || size == 0 || H5Tget_class(ft) != H5T_STRING || H5Tis_variable_str(ft) != 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "'%s' is not a fixed-length string", path);
    else {
        char *buf = calloc(1, size + 1);
        hid_t mt = str_type(size + 1);
        if (!buf || mt < 0 || H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) {
            free(buf);
            st = io_error(err, "read text", path);
        } else
            *text = buf;
        if (mt >= 0)
            H5Tclose(mt);
    }
    if (ft >= 0)
        H5Tclose(ft);
    H5Dclose(d);
    return st;
}

int h5u_exists(hid_t loc, const char *path)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", path);
    /* H5Lexists fails (rather than answering 0) when a parent is missing, so
     * walk the components one at a time. */
    for (char *p = buf + (buf[0] == '/'); *p; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        if (H5Lexists(loc, buf, H5P_DEFAULT) <= 0)
            return 0;
        *p = '/';
    }
    return H5Lexists(loc, buf, H5P_DEFAULT) > 0;
}
