/* Small HDF5 helpers shared by the result writer and the state files: string
 * (variable-length UTF-8, as H5MD readers expect) and scalar attributes, appendable (unlimited
 * first dimension) datasets, whole-dataset reads. Every helper checks every HDF5 return and answers
 * a GrError naming the object, so callers stay short. Requires the automatic HDF5 error stack to be
 * silenced (h5u_quiet). */
#ifndef GRANARY_H5UTIL_H
#define GRANARY_H5UTIL_H

#include <hdf5.h>
#include <stdint.h>

#include "granary/error.h"

/* Turns off HDF5's automatic error printing (errors are values here). */
void h5u_quiet(void);

/* Attributes on an object; a present attribute of the same name is replaced.
 * Strings are written variable-length UTF-8 (a list: an array of them). */
GrStatus h5u_attr_str(hid_t obj, const char *name, const char *value, GrError *err);
GrStatus h5u_attr_strs(hid_t obj, const char *name, const char *const *values, int n, GrError *err);
GrStatus h5u_attr_ints(hid_t obj, const char *name, const int *values, int n, GrError *err);
GrStatus h5u_attr_double(hid_t obj, const char *name, double value, GrError *err);
GrStatus h5u_attr_i64(hid_t obj, const char *name, int64_t value, GrError *err);
GrStatus h5u_attr_u64(hid_t obj, const char *name, uint64_t value, GrError *err);

GrStatus h5u_read_attr_double(hid_t obj, const char *name, double *value, GrError *err);
GrStatus h5u_read_attr_i64(hid_t obj, const char *name, int64_t *value, GrError *err);
GrStatus h5u_read_attr_u64(hid_t obj, const char *name, uint64_t *value, GrError *err);
/* Reads a single string attribute into buf (truncated to len - 1 characters):
 * variable-length as written now, or fixed-length as in older files. */
GrStatus h5u_read_attr_str(hid_t obj, const char *name, char *buf, size_t len, GrError *err);

/* Creates a group (path relative to loc, parents must exist); returns its id or
 * H5I_INVALID_HID with err set. */
hid_t h5u_group(hid_t loc, const char *path, GrError *err);

/* Creates an appendable dataset of `rank` dimensions, the first unlimited and
 * starting at 0, the others given by inner[rank - 1]. chunk_rows rows per chunk;
 * compress adds shuffle + deflate(4); fill (may be NULL) is the fill value in
 * `type`; unit (may be NULL) becomes the `unit` attribute. */
GrStatus h5u_append_create(hid_t loc, const char *path, hid_t type, int rank, const hsize_t *inner,
                           hsize_t chunk_rows, int compress, const void *fill, const char *unit,
                           GrError *err);
/* Appends nrows rows of `memtype` data to the dataset. */
GrStatus h5u_append(hid_t loc, const char *path, hid_t memtype, hsize_t nrows, const void *data,
                    GrError *err);
/* The same on a dataset kept open (its chunk cache then survives between
 * appends); name is for error messages. */
GrStatus h5u_append_ds(hid_t d, const char *name, hid_t memtype, hsize_t nrows, const void *data,
                       GrError *err);
/* Overwrites row `row` (which must exist) of a dataset. */
GrStatus h5u_write_row(hid_t loc, const char *path, hid_t memtype, hsize_t row, const void *data,
                       GrError *err);
/* Sets the first dimension to nrows (drops later rows). */
GrStatus h5u_truncate(hid_t loc, const char *path, hsize_t nrows, GrError *err);
/* Number of rows (first dimension) and, optionally, elements per row. */
GrStatus h5u_rows(hid_t loc, const char *path, hsize_t *nrows, hsize_t *per_row, GrError *err);
/* Reads the whole dataset into a malloc'd buffer of `memtype` elements (free());
 * *nrows gets the first dimension. A 0-row dataset gives a NULL buffer. The
 * rows read are those counted, whatever a writer appends meanwhile. */
GrStatus h5u_read_all(hid_t loc, const char *path, hid_t memtype, void **data, hsize_t *nrows,
                      GrError *err);

/* A fixed-size dataset of rank 1 (n values, n may be 0), optional unit. */
GrStatus h5u_write_1d(hid_t loc, const char *path, hid_t type, hsize_t n, const void *data,
                      const char *unit, GrError *err);
/* A scalar fixed-length string dataset (for texts too long for an attribute). */
GrStatus h5u_write_text(hid_t loc, const char *path, const char *text, GrError *err);
/* Reads a string dataset written by h5u_write_text into a malloc'd string. */
GrStatus h5u_read_text(hid_t loc, const char *path, char **text, GrError *err);

/* Reads the elements of file space `fs` of dataset d (the extent it had when
 * fs was taken, not the dataset's current one: a writer may be appending)
 * into buf, contiguous; < 0 on failure. */
herr_t h5u_read_extent(hid_t d, hid_t memtype, hid_t fs, void *buf);

/* Whether a link exists at path (every component checked). */
int h5u_exists(hid_t loc, const char *path);

#endif
