/* Snapshot frames of the result file: /fields (binned (r,z) fields, one chunk
 * per snapshot) and /particles/grains (H5MD particle data with a fixed number of
 * rows N per frame, id -1 in the rows of gone grains). Datasets are created at
 * the first snapshot, when the grid size is known. */
#include "result_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "h5util.h"

static const char *const field_names[] = {"count", "vz", "vr", "density", "pressure"};
static const char *const field_units[] = {"1", "m s-1", "m s-1", "1", "Pa"};
enum { NFIELDS = 5 };

static GrStatus fields_create(GrResultWriter *w, const GrFieldSnapshot *s, GrError *err)
{
    hid_t g = H5Gopen2(w->file, "/fields", H5P_DEFAULT);
    if (g < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/fields'");
    hsize_t inner[2] = {(hsize_t)s->nz, (hsize_t)s->nr};
    int nr = s->nr, nz = s->nz;
    GrStatus st = h5u_attr_ints(g, "nr", &nr, 1, err);
    if (st == GR_OK)
        st = h5u_attr_ints(g, "nz", &nz, 1, err);
    if (st == GR_OK)
        st = h5u_attr_double(g, "bin_size", s->bin_size, err);
    if (st == GR_OK)
        st = h5u_attr_double(g, "z0", s->z0, err);
    if (st == GR_OK)
        st = h5u_attr_double(g, "r0", 0.0, err);
    for (int i = 0; i < NFIELDS && st == GR_OK; i++)
        st = h5u_append_create(g, field_names[i], H5T_IEEE_F32LE, 3, inner, 1, 1, NULL,
                               field_units[i], err);
    if (st == GR_OK)
        st = h5u_append_create(g, "step", H5T_STD_I64LE, 1, NULL, 256, 1, NULL, NULL, err);
    if (st == GR_OK)
        st = h5u_append_create(g, "time", H5T_IEEE_F64LE, 1, NULL, 256, 1, NULL, "s", err);
    if (st == GR_OK)
        st = h5u_append_create(g, "grains_in_silo", H5T_STD_I64LE, 1, NULL, 256, 1, NULL, "1", err);
    H5Gclose(g);
    return st;
}

GrStatus gr_result_fields_add(GrResultWriter *w, const GrFieldSnapshot *s, GrError *err)
{
    if (s->step <= w->last_field_step)
        return GR_OK; /* already in the file (a resumed run repeating its checkpoint step) */
    if (s->nr <= 0 || s->nz <= 0)
        return gr_error_set(err, GR_ERR_INVALID, NULL, "field snapshot of %d x %d bins", s->nz,
                            s->nr);
    GrStatus st = GR_OK;
    if (!h5u_exists(w->file, "/fields/count"))
        st = fields_create(w, s, err);
    else {
        hsize_t rows, per;
        st = h5u_rows(w->file, "/fields/count", &rows, &per, err);
        if (st == GR_OK && per != (hsize_t)s->nr * (hsize_t)s->nz)
            st = gr_error_set(err, GR_ERR_INVALID, NULL,
                              "field snapshot of %d x %d bins does not match the file's grid",
                              s->nz, s->nr);
    }
    const float *data[NFIELDS] = {s->count, s->vz, s->vr, s->density, s->pressure};
    char path[64];
    for (int i = 0; i < NFIELDS && st == GR_OK; i++) {
        snprintf(path, sizeof path, "/fields/%s", field_names[i]);
        st = h5u_append(w->file, path, H5T_NATIVE_FLOAT, 1, data[i], err);
    }
    int64_t step = s->step, gis = s->grains_in_silo;
    if (st == GR_OK)
        st = h5u_append(w->file, "/fields/step", H5T_NATIVE_INT64, 1, &step, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/fields/time", H5T_NATIVE_DOUBLE, 1, &s->time, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/fields/grains_in_silo", H5T_NATIVE_INT64, 1, &gis, err);
    if (st == GR_OK)
        w->last_field_step = s->step;
    return st;
}

static const char *const elem_names[] = {"position", "velocity", "angular_velocity", "radius",
                                         "id"};
static const char *const elem_units[] = {"m", "m s-1", "rad s-1", "m", NULL};
enum { NELEMS = 5 };

static GrStatus particles_create(GrResultWriter *w, GrError *err)
{
    hid_t g = H5Gopen2(w->file, "/particles/grains", H5P_DEFAULT);
    if (g < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/particles/grains'");
    GrStatus st = GR_OK;
    double nan = NAN;
    int64_t gone = -1;
    for (int i = 0; i < NELEMS && st == GR_OK; i++) {
        hid_t e = h5u_group(g, elem_names[i], err);
        if (e < 0) {
            st = GR_ERR_IO;
            break;
        }
        if (i == 0) {
            st = h5u_append_create(e, "step", H5T_STD_I64LE, 1, NULL, 256, 0, NULL, NULL, err);
            if (st == GR_OK)
                st = h5u_append_create(e, "time", H5T_IEEE_F64LE, 1, NULL, 256, 0, NULL, "s", err);
        } else if (H5Lcreate_hard(g, "position/step", e, "step", H5P_DEFAULT, H5P_DEFAULT) < 0 ||
                   H5Lcreate_hard(g, "position/time", e, "time", H5P_DEFAULT, H5P_DEFAULT) < 0) {
            st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot link step/time of '%s'",
                              elem_names[i]);
        }
        hsize_t inner[2] = {(hsize_t)w->particle_rows, 3};
        int rank = i < 3 ? 3 : 2;
        if (st == GR_OK)
            st = h5u_append_create(e, "value", i == 4 ? H5T_STD_I64LE : H5T_IEEE_F64LE, rank, inner,
                                   1, 1, i == 4 ? (const void *)&gone : (const void *)&nan,
                                   elem_units[i], err);
        H5Gclose(e);
    }
    H5Gclose(g);
    return st;
}

static GrStatus particle_buffers(GrResultWriter *w, GrError *err)
{
    size_t n = (size_t)w->particle_rows;
    w->p_id = malloc(n * sizeof *w->p_id);
    w->p_pos = malloc(3 * n * sizeof(double));
    w->p_vel = malloc(3 * n * sizeof(double));
    w->p_ang = malloc(3 * n * sizeof(double));
    w->p_rad = malloc(n * sizeof(double));
    if (!w->p_id || !w->p_pos || !w->p_vel || !w->p_ang || !w->p_rad)
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "no memory for %ld particle rows",
                            w->particle_rows);
    return GR_OK;
}

GrStatus gr_result_particles_add(GrResultWriter *w, const GrParticleSnapshot *s, GrError *err)
{
    if (!h5u_exists(w->file, "/particles/grains"))
        return GR_OK; /* the scene asked for no particle data */
    if (s->step <= w->last_particle_step)
        return GR_OK; /* already in the file */
    GrStatus st = GR_OK;
    if (!h5u_exists(w->file, "/particles/grains/id/value")) {
        if (s->n > w->particle_rows)
            w->particle_rows = s->n;
        st = particles_create(w, err);
    } else if (w->particle_rows == 0) {
        hsize_t rows, per;
        st = h5u_rows(w->file, "/particles/grains/id/value", &rows, &per, err);
        w->particle_rows = (long)per;
    }
    if (st == GR_OK && s->n > w->particle_rows)
        st = gr_error_set(err, GR_ERR_INVALID, NULL,
                          "particle snapshot of %ld grains exceeds the file's %ld rows", s->n,
                          w->particle_rows);
    if (st == GR_OK && !w->p_id)
        st = particle_buffers(w, err);
    if (st != GR_OK)
        return st;

    long rows = w->particle_rows;
    /* Rows indexed by id when every id fits, so that a grain keeps its row across
     * frames (what fixed-N readers expect); otherwise in the snapshot's order. */
    int by_id = 1;
    for (long i = 0; i < s->n && by_id; i++)
        by_id = s->id[i] >= 0 && s->id[i] < rows;
    for (long r = 0; r < rows; r++) {
        w->p_id[r] = -1;
        w->p_rad[r] = NAN;
        for (int k = 0; k < 3; k++)
            w->p_pos[3 * r + k] = w->p_vel[3 * r + k] = w->p_ang[3 * r + k] = NAN;
    }
    for (long i = 0; i < s->n; i++) {
        long r = by_id ? (long)s->id[i] : i;
        w->p_id[r] = s->id[i];
        w->p_rad[r] = s->radius[i];
        for (int k = 0; k < 3; k++) {
            w->p_pos[3 * r + k] = s->position[3 * i + k];
            w->p_vel[3 * r + k] = s->velocity[3 * i + k];
            w->p_ang[3 * r + k] = s->angular_velocity ? s->angular_velocity[3 * i + k] : 0.0;
        }
    }
    int64_t step = s->step;
    st = h5u_append(w->file, "/particles/grains/position/step", H5T_NATIVE_INT64, 1, &step, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/particles/grains/position/time", H5T_NATIVE_DOUBLE, 1, &s->time,
                        err);
    const void *data[NELEMS] = {w->p_pos, w->p_vel, w->p_ang, w->p_rad, w->p_id};
    char path[80];
    for (int i = 0; i < NELEMS && st == GR_OK; i++) {
        snprintf(path, sizeof path, "/particles/grains/%s/value", elem_names[i]);
        st = h5u_append(w->file, path, i == 4 ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE, 1, data[i],
                        err);
    }
    return st;
}

GrStatus gr_result_frames_truncate(GrResultWriter *w, long step, GrError *err)
{
    GrStatus st = GR_OK;
    hsize_t rows;
    char path[80];
    if (h5u_exists(w->file, "/fields/step")) {
        st = gr_result_rows_upto(w->file, "/fields/step", step, &rows, err);
        for (int i = 0; i < NFIELDS && st == GR_OK; i++) {
            snprintf(path, sizeof path, "/fields/%s", field_names[i]);
            st = h5u_truncate(w->file, path, rows, err);
        }
        if (st == GR_OK)
            st = h5u_truncate(w->file, "/fields/step", rows, err);
        if (st == GR_OK)
            st = h5u_truncate(w->file, "/fields/time", rows, err);
        if (st == GR_OK)
            st = h5u_truncate(w->file, "/fields/grains_in_silo", rows, err);
    }
    if (st == GR_OK && h5u_exists(w->file, "/particles/grains/position/step")) {
        st = gr_result_rows_upto(w->file, "/particles/grains/position/step", step, &rows, err);
        for (int i = 0; i < NELEMS && st == GR_OK; i++) {
            snprintf(path, sizeof path, "/particles/grains/%s/value", elem_names[i]);
            st = h5u_truncate(w->file, path, rows, err);
        }
        if (st == GR_OK)
            st = h5u_truncate(w->file, "/particles/grains/position/step", rows, err);
        if (st == GR_OK)
            st = h5u_truncate(w->file, "/particles/grains/position/time", rows, err);
    }
    return st;
}
