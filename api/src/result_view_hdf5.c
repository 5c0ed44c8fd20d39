/* Result views: opening a result file read-only beside its live writer, and
 * the HDF5 reads the views share. Every read tolerates objects the writer has
 * not created yet (they read as empty) and never prints the HDF5 error stack. */
#include "result_view_internal.h"

#include "h5util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static hid_t open_file(const char *path)
{
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    if (fapl < 0)
        return -1;
    hid_t file = -1;
    H5E_BEGIN_TRY
    {
        /* The writer keeps the file open: a lock would refuse us, and a reader
         * must never block or disturb the run. */
        if (H5Pset_file_locking(fapl, 0, 1) >= 0)
            file = H5Fopen(path, H5F_ACC_RDONLY, fapl);
        /* A file this process holds open already (the daemon's own writer)
         * only reopens with the access properties it was opened with. */
        if (file < 0)
            file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
        if (file < 0) /* a writer in SWMR mode only admits SWMR readers */
            file = H5Fopen(path, H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, fapl);
    }
    H5E_END_TRY;
    H5Pclose(fapl);
    return file;
}

GrResultView *gr_view_open(const char *path, GrError *err)
{
    if (!path || !*path) {
        gr_error_set(err, GR_ERR_INVALID, "", "no result file name given");
        return NULL;
    }
    char part[sizeof((GrResultView *)0)->path];
    size_t len = strlen(path);
    if (len + 6 > sizeof part) {
        gr_error_set(err, GR_ERR_INVALID, "", "result file name is too long");
        return NULL;
    }
    const char *use = path;
    int is_part = len > 5 && strcmp(path + len - 5, ".part") == 0;
    if (!file_exists(path)) {
        snprintf(part, sizeof part, "%s.part", path);
        if (!file_exists(part)) {
            gr_error_set(err, GR_ERR_IO, "", "no result file %s (nor its .part) exists", path);
            return NULL;
        }
        use = part;
        is_part = 1;
    }
    GrResultView *v = calloc(1, sizeof *v);
    if (!v) {
        gr_error_set(err, GR_ERR_NOMEM, "", "out of memory opening a result view");
        return NULL;
    }
    v->file = open_file(use);
    if (v->file < 0) {
        gr_error_set(err, GR_ERR_IO, "", "cannot open result file %s as HDF5", use);
        free(v);
        return NULL;
    }
    snprintf(v->path, sizeof v->path, "%s", use);
    v->part = is_part;
    v->has_derived = rv_exists(v->file, "/derived");
    return v;
}

void gr_view_close(GrResultView *v)
{
    if (!v)
        return;
    if (v->file >= 0)
        H5Fclose(v->file);
    free(v);
}

int gr_view_finished(const GrResultView *v)
{
    return v && !v->part && v->has_derived;
}

int rv_exists(hid_t file, const char *path)
{
    char buf[512];
    if (strlen(path) >= sizeof buf || path[0] != '/')
        return 0;
    snprintf(buf, sizeof buf, "%s", path);
    /* H5Lexists on "/a/b/c" fails when "/a/b" is missing: check each prefix. */
    for (char *p = buf + 1;; p++) {
        if (*p == '/' || *p == '\0') {
            char saved = *p;
            *p = '\0';
            htri_t ok;
            H5E_BEGIN_TRY
            {
                ok = H5Lexists(file, buf, H5P_DEFAULT);
            }
            H5E_END_TRY;
            if (ok <= 0)
                return 0;
            *p = saved;
            if (saved == '\0')
                return 1;
        }
    }
}

long rv_length(hid_t file, const char *path)
{
    if (!rv_exists(file, path))
        return 0;
    long n = 0;
    H5E_BEGIN_TRY
    {
        hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
        if (d >= 0) {
            hid_t s = H5Dget_space(d);
            if (s >= 0) {
                hsize_t dims[8];
                int rank = H5Sget_simple_extent_ndims(s);
                if (rank >= 1 && rank <= 8 && H5Sget_simple_extent_dims(s, dims, NULL) >= 0)
                    n = (long)dims[0];
                H5Sclose(s);
            }
            H5Dclose(d);
        }
    }
    H5E_END_TRY;
    return n;
}

GrStatus rv_read_1d(hid_t file, const char *path, double **out, long *n, GrError *err)
{
    *out = NULL;
    *n = 0;
    if (!rv_exists(file, path))
        return GR_OK;
    GrStatus st = GR_OK;
    H5E_BEGIN_TRY
    {
        hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
        hid_t s = d >= 0 ? H5Dget_space(d) : -1;
        hsize_t dims[1] = {0};
        if (s < 0 || H5Sget_simple_extent_ndims(s) != 1 ||
            H5Sget_simple_extent_dims(s, dims, NULL) < 0) {
            st = gr_error_set(err, GR_ERR_IO, "", "result dataset %s is not a readable 1-D array",
                              path);
        } else if (dims[0] > 0) {
            double *buf = malloc(dims[0] * sizeof *buf);
            if (!buf)
                st = gr_error_set(err, GR_ERR_NOMEM, "", "out of memory reading %s", path);
            else if (h5u_read_extent(d, H5T_NATIVE_DOUBLE, s, buf) < 0) {
                free(buf);
                st = gr_error_set(err, GR_ERR_IO, "", "cannot read result dataset %s", path);
            } else {
                *out = buf;
                *n = (long)dims[0];
            }
        }
        if (s >= 0)
            H5Sclose(s);
        if (d >= 0)
            H5Dclose(d);
    }
    H5E_END_TRY;
    return st;
}

GrStatus rv_read_strings(hid_t file, const char *path, char **out, long *n, size_t *width,
                         GrError *err)
{
    *out = NULL;
    *n = 0;
    *width = 0;
    if (!rv_exists(file, path))
        return GR_OK;
    GrStatus st = GR_OK;
    H5E_BEGIN_TRY
    {
        hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
        hid_t ft = d >= 0 ? H5Dget_type(d) : -1;
        hid_t s = d >= 0 ? H5Dget_space(d) : -1;
        hsize_t dims[1] = {0};
        size_t w = ft >= 0 ? H5Tget_size(ft) : 0;
        if (ft < 0 || s < 0 || H5Tget_class(ft) != H5T_STRING || H5Tis_variable_str(ft) != 0 ||
            w == 0 || H5Sget_simple_extent_ndims(s) != 1 ||
            H5Sget_simple_extent_dims(s, dims, NULL) < 0) {
            st = gr_error_set(err, GR_ERR_IO, "", "result dataset %s is not a 1-D string array",
                              path);
        } else if (dims[0] > 0) {
            /* One byte more per string than stored, so each ends in NUL. */
            hid_t mt = H5Tcopy(H5T_C_S1);
            char *buf = calloc(dims[0], w + 1);
            if (!buf || mt < 0 || H5Tset_size(mt, w + 1) < 0 ||
                H5Tset_strpad(mt, H5T_STR_NULLTERM) < 0 || h5u_read_extent(d, mt, s, buf) < 0) {
                free(buf);
                st = gr_error_set(err, GR_ERR_IO, "", "cannot read result dataset %s", path);
            } else {
                *out = buf;
                *n = (long)dims[0];
                *width = w + 1;
            }
            if (mt >= 0)
                H5Tclose(mt);
        }
        if (s >= 0)
            H5Sclose(s);
        if (ft >= 0)
            H5Tclose(ft);
        if (d >= 0)
            H5Dclose(d);
    }
    H5E_END_TRY;
    return st;
}

GrStatus rv_read_selected(hid_t file, const char *path, const long *idx, long m, double *out,
                          GrError *err)
{
    if (m == 0)
        return GR_OK;
    long n = rv_length(file, path);
    if (n <= idx[m - 1])
        return gr_error_set(err, GR_ERR_IO, "", "result dataset %s is shorter than expected", path);
    if (m * 4 > n) { /* most of it: one contiguous read is cheaper than points */
        double *all = NULL;
        long got = 0;
        GrStatus st = rv_read_1d(file, path, &all, &got, err);
        if (st == GR_OK && got <= idx[m - 1])
            st = gr_error_set(err, GR_ERR_IO, "", "result dataset %s is shorter than expected",
                              path);
        for (long j = 0; st == GR_OK && j < m; j++)
            out[j] = all[idx[j]];
        free(all);
        return st;
    }
    hsize_t *coord = malloc((size_t)m * sizeof *coord);
    if (!coord)
        return gr_error_set(err, GR_ERR_NOMEM, "", "out of memory reading %s", path);
    for (long j = 0; j < m; j++)
        coord[j] = (hsize_t)idx[j];
    GrStatus st = GR_OK;
    H5E_BEGIN_TRY
    {
        hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
        hid_t fs = d >= 0 ? H5Dget_space(d) : -1;
        hsize_t count = (hsize_t)m;
        hid_t ms = H5Screate_simple(1, &count, NULL);
        if (fs < 0 || ms < 0 || H5Sselect_elements(fs, H5S_SELECT_SET, (size_t)m, coord) < 0 ||
            H5Dread(d, H5T_NATIVE_DOUBLE, ms, fs, H5P_DEFAULT, out) < 0)
            st = gr_error_set(err, GR_ERR_IO, "", "cannot read samples of result dataset %s", path);
        if (ms >= 0)
            H5Sclose(ms);
        if (fs >= 0)
            H5Sclose(fs);
        if (d >= 0)
            H5Dclose(d);
    }
    H5E_END_TRY;
    free(coord);
    return st;
}

int rv_attr_double(hid_t file, const char *obj, const char *name, double *out)
{
    if (!rv_exists(file, obj))
        return 0;
    int found = 0;
    H5E_BEGIN_TRY
    {
        if (H5Aexists_by_name(file, obj, name, H5P_DEFAULT) > 0) {
            hid_t a = H5Aopen_by_name(file, obj, name, H5P_DEFAULT, H5P_DEFAULT);
            if (a >= 0) {
                hid_t t = H5Aget_type(a);
                hid_t s = H5Aget_space(a);
                double x;
                if (t >= 0 && s >= 0 &&
                    (H5Tget_class(t) == H5T_INTEGER || H5Tget_class(t) == H5T_FLOAT) &&
                    H5Sget_simple_extent_npoints(s) == 1 &&
                    H5Aread(a, H5T_NATIVE_DOUBLE, &x) >= 0) {
                    *out = x;
                    found = 1;
                }
                if (s >= 0)
                    H5Sclose(s);
                if (t >= 0)
                    H5Tclose(t);
                H5Aclose(a);
            }
        }
    }
    H5E_END_TRY;
    return found;
}

int rv_attr_string(hid_t file, const char *obj, const char *name, char *buf, size_t len)
{
    if (!rv_exists(file, obj) || len == 0)
        return 0;
    int found = 0;
    H5E_BEGIN_TRY
    {
        if (H5Aexists_by_name(file, obj, name, H5P_DEFAULT) > 0) {
            hid_t a = H5Aopen_by_name(file, obj, name, H5P_DEFAULT, H5P_DEFAULT);
            hid_t t = a >= 0 ? H5Aget_type(a) : -1;
            hid_t sp = a >= 0 ? H5Aget_space(a) : -1;
            /* one string; the memory type in the file's character set (HDF5
             * converts none) */
            if (t >= 0 && H5Tget_class(t) == H5T_STRING && sp >= 0 &&
                H5Sget_simple_extent_npoints(sp) == 1) {
                if (H5Tis_variable_str(t) > 0) {
                    char *s = NULL;
                    hid_t mt = H5Tcopy(H5T_C_S1);
                    if (mt >= 0 && H5Tset_size(mt, H5T_VARIABLE) >= 0 &&
                        H5Tset_cset(mt, H5Tget_cset(t)) >= 0 && H5Aread(a, mt, &s) >= 0 && s) {
                        snprintf(buf, len, "%s", s);
                        H5free_memory(s);
                        found = 1;
                    }
                    if (mt >= 0)
                        H5Tclose(mt);
                } else {
                    size_t sz = H5Tget_size(t);
                    char *tmp = calloc(1, sz + 1);
                    hid_t mt = H5Tcopy(H5T_C_S1);
                    if (tmp && mt >= 0 && H5Tset_size(mt, sz + 1) >= 0 &&
                        H5Tset_strpad(mt, H5T_STR_NULLTERM) >= 0 &&
                        H5Tset_cset(mt, H5Tget_cset(t)) >= 0 && H5Aread(a, mt, tmp) >= 0) {
                        snprintf(buf, len, "%s", tmp);
                        found = 1;
                    }
                    if (mt >= 0)
                        H5Tclose(mt);
                    free(tmp);
                }
            }
            if (sp >= 0)
                H5Sclose(sp);
            if (t >= 0)
                H5Tclose(t);
            if (a >= 0)
                H5Aclose(a);
        }
    }
    H5E_END_TRY;
    return found;
}

void rv_packing_load(hid_t file, RvPacking *p)
{
    static const char *names[] = {
        "grains",        "fill_height",    "bulk_density", "solid_fraction",
        "beverloo_rate", "piston_mass",    "w_d",          "overweight",
        "silo_radius",   "orifice_radius", "base_z",       "grain_diameter"};
    double *dst[] = {&p->grains,        &p->fill_height,    &p->bulk_density, &p->solid_fraction,
                     &p->beverloo_rate, &p->piston_mass,    &p->w_d,          &p->overweight,
                     &p->silo_radius,   &p->orifice_radius, &p->base_z,       &p->grain_diameter};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        *dst[i] = NAN;
        rv_attr_double(file, "/packing", names[i], dst[i]);
    }
}

void rv_fields_free(RvFields *f)
{
    free(f->step);
    free(f->time);
    free(f->grains);
    memset(f, 0, sizeof *f);
}

/* Snapshots in a 3-D field dataset (its first dimension), -1 when the shape is wrong. */
static long field_snapshots(hid_t file, const char *name, int nz, int nr)
{
    char path[64];
    snprintf(path, sizeof path, "/fields/%s", name);
    if (!rv_exists(file, path))
        return 0;
    long n = -1;
    H5E_BEGIN_TRY
    {
        hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
        hid_t s = d >= 0 ? H5Dget_space(d) : -1;
        hsize_t dims[3];
        if (s >= 0 && H5Sget_simple_extent_ndims(s) == 3 &&
            H5Sget_simple_extent_dims(s, dims, NULL) >= 0 && dims[1] == (hsize_t)nz &&
            dims[2] == (hsize_t)nr)
            n = (long)dims[0];
        if (s >= 0)
            H5Sclose(s);
        if (d >= 0)
            H5Dclose(d);
    }
    H5E_END_TRY;
    return n;
}

GrStatus rv_fields_load(hid_t file, RvFields *f, GrError *err)
{
    memset(f, 0, sizeof *f);
    double nr = 0, nz = 0;
    if (!rv_exists(file, "/fields") || !rv_attr_double(file, "/fields", "nr", &nr) ||
        !rv_attr_double(file, "/fields", "nz", &nz))
        return GR_OK;
    if (!(nr >= 1 && nr <= 1e5 && nz >= 1 && nz <= 1e6) ||
        !rv_attr_double(file, "/fields", "bin_size", &f->bin_size) ||
        !rv_attr_double(file, "/fields", "z0", &f->z0) || !(f->bin_size > 0))
        return gr_error_set(err, GR_ERR_IO, "",
                            "result /fields has a bad grid (nr, nz, bin_size, z0)");
    f->nr = (int)nr;
    f->nz = (int)nz;
    long n1, n2, n3;
    GrStatus st = rv_read_1d(file, "/fields/step", &f->step, &n1, err);
    if (st == GR_OK)
        st = rv_read_1d(file, "/fields/time", &f->time, &n2, err);
    if (st == GR_OK)
        st = rv_read_1d(file, "/fields/grains_in_silo", &f->grains, &n3, err);
    if (st != GR_OK) {
        rv_fields_free(f);
        return st;
    }
    /* While the run goes on the datasets grow one by one: use the snapshots
     * that every one of them holds already. */
    long n = n1 < n2 ? n1 : n2;
    n = n < n3 ? n : n3;
    static const char *names[] = {"count", "vz", "vr", "density", "pressure"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        long m = field_snapshots(file, names[i], f->nz, f->nr);
        if (m < 0) {
            rv_fields_free(f);
            return gr_error_set(err, GR_ERR_IO, "", "result /fields/%s does not match the grid",
                                names[i]);
        }
        n = n < m ? n : m;
    }
    f->nsnap = n;
    return GR_OK;
}

GrStatus rv_read_snapshot(hid_t file, const char *name, long s, const RvFields *f, float *out,
                          GrError *err)
{
    char path[64];
    snprintf(path, sizeof path, "/fields/%s", name);
    GrStatus st = GR_OK;
    H5E_BEGIN_TRY
    {
        hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
        hid_t fs = d >= 0 ? H5Dget_space(d) : -1;
        hsize_t start[3] = {(hsize_t)s, 0, 0}, count[3] = {1, (hsize_t)f->nz, (hsize_t)f->nr};
        hid_t ms = H5Screate_simple(3, count, NULL);
        if (fs < 0 || ms < 0 ||
            H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, NULL, count, NULL) < 0 ||
            H5Dread(d, H5T_NATIVE_FLOAT, ms, fs, H5P_DEFAULT, out) < 0)
            st = gr_error_set(err, GR_ERR_IO, "", "cannot read snapshot %ld of result %s", s, path);
        if (ms >= 0)
            H5Sclose(ms);
        if (fs >= 0)
            H5Sclose(fs);
        if (d >= 0)
            H5Dclose(d);
    }
    H5E_END_TRY;
    return st;
}

json_t *rv_outcome(hid_t file, int has_derived)
{
    char status[32], error[768] = "", code[32] = "", stage[64] = "";
    if (!rv_attr_string(file, "/", "status", status, sizeof status))
        snprintf(status, sizeof status, "%s", has_derived ? "complete" : "running");
    int stopped = strcmp(status, "failed") == 0 || strcmp(status, "interrupted") == 0;
    double index = NAN, step = NAN, time = NAN;
    if (stopped) {
        rv_attr_string(file, "/", "error", error, sizeof error);
        rv_attr_string(file, "/", "error_code", code, sizeof code);
        rv_attr_string(file, "/", "error_stage", stage, sizeof stage);
        rv_attr_double(file, "/", "error_stage_index", &index);
        rv_attr_double(file, "/", "error_step", &step);
        rv_attr_double(file, "/", "error_time", &time);
    }
    int ok = 1;
    json_t *o = json_object();
    rv_set(o, "status", json_string(status), &ok);
    rv_set(o, "partial", json_boolean(strcmp(status, "complete") != 0), &ok);
    rv_set(o, "error", stopped ? json_string(error) : json_null(), &ok);
    rv_set(o, "code", stopped ? json_string(code) : json_null(), &ok);
    rv_set(o, "stage", stopped && index >= 0 ? json_string(stage) : json_null(), &ok);
    rv_set(o, "stage_index",
           stopped && isfinite(index) ? json_integer((json_int_t)index) : json_null(), &ok);
    rv_set(o, "step", stopped && isfinite(step) ? json_integer((json_int_t)step) : json_null(),
           &ok);
    rv_set(o, "time", stopped ? rv_num(time) : json_null(), &ok);
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}
