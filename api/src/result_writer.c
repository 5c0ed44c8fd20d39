/* The result writer's lifecycle (result_file.h): creating the file with its
 * H5MD header, /parameters and the silo geometry, the stage table and the
 * packing, the observer callbacks, resume, flush, finish (complete, failed or
 * interrupted: the outcome in the root attributes), close and abort. The work
 * is done on "<path>.part", renamed to <path> by a finish. */
#include "result_internal.h"

#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "h5util.h"
#include "result_flow.h"

enum { STAGE_NAME_LEN = GR_NAME_LEN, STAGE_WORD_LEN = 16 };

/* Fixed-length string types of the stage table (created on demand, closed by caller). */
static hid_t fixed_str(size_t size)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    if (t >= 0 && (H5Tset_size(t, size) < 0 || H5Tset_strpad(t, H5T_STR_NULLPAD) < 0)) {
        H5Tclose(t);
        return H5I_INVALID_HID;
    }
    return t;
}

static GrStatus write_h5md(hid_t file, GrError *err)
{
    int version[2] = {1, 1}, units_version[2] = {1, 0};
    const char *user = getenv("USER");
    GrStatus st = GR_OK;
    hid_t h = h5u_group(file, "/h5md", err);
    hid_t a = h >= 0 ? h5u_group(h, "author", err) : H5I_INVALID_HID;
    hid_t c = h >= 0 ? h5u_group(h, "creator", err) : H5I_INVALID_HID;
    hid_t m = h >= 0 ? h5u_group(h, "modules", err) : H5I_INVALID_HID;
    hid_t u = m >= 0 ? h5u_group(m, "units", err) : H5I_INVALID_HID;
    if (h < 0 || a < 0 || c < 0 || m < 0 || u < 0)
        st = GR_ERR_IO;
    if (st == GR_OK)
        st = h5u_attr_ints(h, "version", version, 2, err);
    if (st == GR_OK)
        st = h5u_attr_str(a, "name", user && *user ? user : "unknown", err);
    if (st == GR_OK)
        st = h5u_attr_str(c, "name", "granary", err);
    if (st == GR_OK)
        st = h5u_attr_str(c, "version", gr_version(), err);
    if (st == GR_OK)
        st = h5u_attr_ints(u, "version", units_version, 2, err);
    if (st == GR_OK)
        st = h5u_attr_str(u, "system", "SI", err);
    hid_t ids[] = {u, m, c, a, h};
    for (int i = 0; i < 5; i++)
        if (ids[i] >= 0)
            H5Gclose(ids[i]);
    return st;
}

static GrStatus write_parameters(hid_t file, const GrScene *scene, const char *scene_json,
                                 GrError *err)
{
    hid_t p = h5u_group(file, "/parameters", err);
    if (p < 0)
        return GR_ERR_IO;
    const GrOutputs *o = &scene->outputs;
    GrStatus st = h5u_write_text(p, "scene", scene_json ? scene_json : "", err);
    if (st == GR_OK)
        st = h5u_attr_str(p, "engine_version", gr_version(), err);
    if (st == GR_OK)
        st = h5u_attr_u64(p, "seed", scene->seed, err);
    if (st == GR_OK)
        st = h5u_attr_double(p, "flow_window", o->flow_window, err);
    if (st == GR_OK)
        st = h5u_attr_double(p, "beverloo_c", o->beverloo_c, err);
    if (st == GR_OK)
        st = h5u_attr_double(p, "beverloo_k", o->beverloo_k, err);
    if (st == GR_OK)
        st = h5u_attr_double(p, "series_interval", o->series_interval, err);
    if (st == GR_OK)
        st = h5u_attr_i64(p, "particles_every", o->particles_every, err);
    if (st == GR_OK)
        st = h5u_attr_i64(p, "total_grains", scene->fill.count + scene->grains.n, err);
    H5Gclose(p);
    return st;
}

/* Silo geometry from the scene's walls: the first cylinder and the first base. */
static GrStatus write_geometry(hid_t file, const GrScene *s, GrError *err)
{
    double rs = NAN, r0 = NAN, zb = NAN, cx = NAN, cy = NAN, d = NAN, rho = NAN;
    for (int i = s->nwalls - 1; i >= 0; i--) {
        const GrWall *wl = &s->walls[i];
        if (wl->type == GR_WALL_CYLINDER) {
            rs = wl->radius;
            cx = wl->center[0];
            cy = wl->center[1];
        } else if (wl->type == GR_WALL_BASE) {
            zb = wl->z;
            r0 = wl->orifice_radius;
        }
    }
    int mat = -1;
    if (s->fill.count > 0) {
        d = s->fill.diameter;
        mat = s->fill.material;
    } else if (s->grains.n > 0) {
        double sum = 0;
        for (long i = 0; i < s->grains.n; i++)
            sum += s->grains.diameter[i];
        d = sum / (double)s->grains.n;
        mat = s->grains.material[0];
    }
    if (mat >= 0 && mat < s->nmaterials)
        rho = s->materials[mat].density;
    hid_t p = h5u_group(file, "/packing", err);
    if (p < 0)
        return GR_ERR_IO;
    const char *names[] = {"silo_radius", "orifice_radius", "base_z",       "center_x",
                           "center_y",    "grain_diameter", "grain_density"};
    double values[] = {rs, r0, zb, cx, cy, d, rho};
    GrStatus st = GR_OK;
    for (int i = 0; i < 7 && st == GR_OK; i++)
        st = h5u_attr_double(p, names[i], values[i], err);
    H5Gclose(p);
    return st;
}

static GrStatus write_stage_table(hid_t file, GrError *err)
{
    hid_t g = h5u_group(file, "/stages", err);
    if (g < 0)
        return GR_ERR_IO;
    hid_t tn = fixed_str(STAGE_NAME_LEN), tw = fixed_str(STAGE_WORD_LEN);
    GrStatus st =
        tn < 0 || tw < 0 ? gr_error_set(err, GR_ERR_IO, NULL, "HDF5: string types") : GR_OK;
    if (st == GR_OK)
        st = h5u_append_create(g, "index", H5T_STD_I32LE, 1, NULL, 16, 0, NULL, NULL, err);
    if (st == GR_OK)
        st = h5u_append_create(g, "name", tn, 1, NULL, 16, 0, NULL, NULL, err);
    if (st == GR_OK)
        st = h5u_append_create(g, "type", tw, 1, NULL, 16, 0, NULL, NULL, err);
    if (st == GR_OK)
        st = h5u_append_create(g, "begin_step", H5T_STD_I64LE, 1, NULL, 16, 0, NULL, NULL, err);
    if (st == GR_OK)
        st = h5u_append_create(g, "begin_time", H5T_IEEE_F64LE, 1, NULL, 16, 0, NULL, "s", err);
    if (st == GR_OK)
        st = h5u_append_create(g, "end_step", H5T_STD_I64LE, 1, NULL, 16, 0, NULL, NULL, err);
    if (st == GR_OK)
        st = h5u_append_create(g, "end_time", H5T_IEEE_F64LE, 1, NULL, 16, 0, NULL, "s", err);
    if (st == GR_OK)
        st = h5u_append_create(g, "end_reason", tw, 1, NULL, 16, 0, NULL, NULL, err);
    if (tn >= 0)
        H5Tclose(tn);
    if (tw >= 0)
        H5Tclose(tw);
    H5Gclose(g);
    return st;
}

const char *gr_run_outcome_name(GrRunOutcome o)
{
    switch (o) {
    case GR_RUN_COMPLETE:
        return "complete";
    case GR_RUN_FAILED:
        return "failed";
    case GR_RUN_INTERRUPTED:
        return "interrupted";
    }
    return "failed";
}

GrRunError gr_run_error_of(const GrSim *sim, GrStatus code, const GrError *err)
{
    GrRunError e = {0};
    e.outcome = code == GR_ERR_INTERRUPTED ? GR_RUN_INTERRUPTED : GR_RUN_FAILED;
    e.code = code;
    e.message = err && err->message[0] ? err->message : gr_status_name(code);
    e.stage_index = -1;
    if (sim) {
        const GrScene *s = gr_sim_scene(sim);
        int k = gr_sim_stage(sim);
        if (k >= 0 && k < s->nstages) {
            e.stage_index = k;
            snprintf(e.stage, sizeof e.stage, "%s", s->stages[k].name);
        } else if (k >= s->nstages) { /* after the last stage ended */
            e.stage_index = s->nstages;
            snprintf(e.stage, sizeof e.stage, "end");
        }
        e.step = gr_sim_step_count(sim);
        e.time = gr_sim_time(sim);
    }
    return e;
}

/* The root attributes saying how the run ended: @status alone ("running" while
 * it goes, "complete"), or with @error, @error_code, @error_stage,
 * @error_stage_index, @error_step and @error_time for a failed or interrupted
 * run. e NULL: running; e->outcome GR_RUN_COMPLETE: complete. */
static GrStatus write_outcome(hid_t file, const GrRunError *e, GrError *err)
{
    static const char *const keys[] = {
        "error", "error_code", "error_stage", "error_stage_index", "error_step", "error_time"};
    hid_t root = H5Gopen2(file, "/", H5P_DEFAULT);
    if (root < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open the root group");
    const char *status = e ? gr_run_outcome_name(e->outcome) : "running";
    GrStatus st = h5u_attr_str(root, "status", status, err);
    int failed = e && e->outcome != GR_RUN_COMPLETE;
    for (int i = 0; i < 6 && st == GR_OK && !failed; i++)
        if (H5Aexists(root, keys[i]) > 0 && H5Adelete(root, keys[i]) < 0)
            st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot drop '@%s'", keys[i]);
    if (st == GR_OK && failed)
        st = h5u_attr_str(root, "error", e->message ? e->message : "", err);
    if (st == GR_OK && failed)
        st = h5u_attr_str(root, "error_code", gr_status_name(e->code), err);
    if (st == GR_OK && failed)
        st = h5u_attr_str(root, "error_stage", e->stage, err);
    if (st == GR_OK && failed)
        st = h5u_attr_i64(root, "error_stage_index", e->stage_index, err);
    if (st == GR_OK && failed)
        st = h5u_attr_i64(root, "error_step", e->step, err);
    if (st == GR_OK && failed)
        st = h5u_attr_double(root, "error_time", e->time, err);
    H5Gclose(root);
    return st;
}

static void writer_free(GrResultWriter *w)
{
    free(w->p_id);
    free(w->p_pos);
    free(w->p_vel);
    free(w->p_ang);
    free(w->p_rad);
    free(w);
}

static GrResultWriter *writer_new(const char *path, GrError *err)
{
    h5u_quiet();
    GrResultWriter *w = calloc(1, sizeof *w);
    if (!w) {
        gr_error_set(err, GR_ERR_NOMEM, NULL, "no memory for the result writer");
        return NULL;
    }
    if (strlen(path) >= sizeof w->path) {
        gr_error_set(err, GR_ERR_INVALID, NULL, "result path too long");
        free(w);
        return NULL;
    }
    snprintf(w->path, sizeof w->path, "%s", path);
    snprintf(w->part, sizeof w->part, "%s.part", path);
    w->file = H5I_INVALID_HID;
    w->last_series_step = w->last_field_step = w->last_particle_step = -1;
    return w;
}

GrResultWriter *gr_result_create(const char *path, const GrScene *scene, const char *scene_json,
                                 GrError *err)
{
    GrResultWriter *w = writer_new(path, err);
    if (!w)
        return NULL;
    w->file = H5Fcreate(w->part, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (w->file < 0) {
        gr_error_set(err, GR_ERR_IO, NULL, "cannot create '%s'", w->part);
        writer_free(w);
        return NULL;
    }
    GrStatus st = write_h5md(w->file, err);
    if (st == GR_OK)
        st = write_parameters(w->file, scene, scene_json, err);
    if (st == GR_OK)
        st = write_geometry(w->file, scene, err);
    if (st == GR_OK)
        st = write_stage_table(w->file, err);
    if (st == GR_OK)
        st = write_outcome(w->file, NULL, err);
    if (st == GR_OK)
        st = gr_result_series_create(w, err);
    if (st == GR_OK) {
        hid_t f = h5u_group(w->file, "/fields", err);
        st = f < 0 ? GR_ERR_IO : GR_OK;
        if (f >= 0)
            H5Gclose(f);
    }
    if (st == GR_OK && scene->outputs.particles_every > 0) {
        w->particle_rows = scene->fill.count + scene->grains.n;
        hid_t p = h5u_group(w->file, "/particles", err);
        hid_t g = p >= 0 ? h5u_group(p, "grains", err) : H5I_INVALID_HID;
        hid_t b = g >= 0 ? h5u_group(g, "box", err) : H5I_INVALID_HID;
        int dim = 3;
        const char *none[] = {"none", "none", "none"};
        st = b < 0 ? GR_ERR_IO : h5u_attr_ints(b, "dimension", &dim, 1, err);
        if (st == GR_OK)
            st = h5u_attr_strs(b, "boundary", none, 3, err);
        hid_t ids[] = {b, g, p};
        for (int i = 0; i < 3; i++)
            if (ids[i] >= 0)
                H5Gclose(ids[i]);
    }
    if (st != GR_OK) {
        gr_result_abort(w);
        return NULL;
    }
    return w;
}

/* Stage rows begun after `step` go; a row that ended after it is open again. */
static GrStatus stages_truncate(GrResultWriter *w, long step, GrError *err)
{
    hsize_t rows = 0;
    GrStatus st = gr_result_rows_upto(w->file, "/stages/begin_step", step, &rows, err);
    const char *cols[] = {"index",      "name",     "type",     "begin_step",
                          "begin_time", "end_step", "end_time", "end_reason"};
    for (int i = 0; i < 8 && st == GR_OK; i++) {
        char path[48];
        snprintf(path, sizeof path, "/stages/%s", cols[i]);
        st = h5u_truncate(w->file, path, rows, err);
    }
    if (st != GR_OK || rows == 0)
        return st;
    int64_t *end = NULL;
    hsize_t n = 0;
    st = h5u_read_all(w->file, "/stages/end_step", H5T_NATIVE_INT64, (void **)&end, &n, err);
    if (st == GR_OK && n == rows && end[rows - 1] > step) {
        int64_t open_step = -1;
        double nan = NAN;
        char reason[STAGE_WORD_LEN] = {0};
        hid_t tw = fixed_str(STAGE_WORD_LEN);
        st =
            h5u_write_row(w->file, "/stages/end_step", H5T_NATIVE_INT64, rows - 1, &open_step, err);
        if (st == GR_OK)
            st = h5u_write_row(w->file, "/stages/end_time", H5T_NATIVE_DOUBLE, rows - 1, &nan, err);
        if (st == GR_OK)
            st = tw < 0 ? GR_ERR_IO
                        : h5u_write_row(w->file, "/stages/end_reason", tw, rows - 1, reason, err);
        if (tw >= 0)
            H5Tclose(tw);
    }
    free(end);
    return st;
}

static GrStatus resume_particle_rows(GrResultWriter *w, GrError *err)
{
    if (h5u_exists(w->file, "/particles/grains/id/value")) {
        hsize_t rows = 0, per = 0;
        GrStatus st = h5u_rows(w->file, "/particles/grains/id/value", &rows, &per, err);
        w->particle_rows = (long)per;
        return st;
    }
    int64_t total = -1;
    hid_t p = H5Gopen2(w->file, "/parameters", H5P_DEFAULT);
    GrStatus st = p < 0 ? gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/parameters'")
                        : h5u_read_attr_i64(p, "total_grains", &total, err);
    if (p >= 0)
        H5Gclose(p);
    if (st == GR_OK && total < 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "'%s': /parameters total_grains is %lld", w->part,
                          (long long)total);
    if (st == GR_OK)
        w->particle_rows = (long)total;
    return st;
}

GrResultWriter *gr_result_resume(const char *path, long step, GrError *err)
{
    GrResultWriter *w = writer_new(path, err);
    if (!w)
        return NULL;
    w->file = H5Fopen(w->part, H5F_ACC_RDWR, H5P_DEFAULT);
    if (w->file < 0) {
        gr_error_set(err, GR_ERR_IO, NULL, "cannot reopen '%s'", w->part);
        writer_free(w);
        return NULL;
    }
    GrStatus st = gr_result_series_truncate(w, step, err);
    if (st == GR_OK)
        st = gr_result_frames_truncate(w, step, err);
    if (st == GR_OK)
        st = stages_truncate(w, step, err);
    /* A finish that died half-way may have left derived data. */
    if (st == GR_OK && h5u_exists(w->file, "/derived") &&
        H5Ldelete(w->file, "/derived", H5P_DEFAULT) < 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot drop '/derived'");
    if (st == GR_OK)
        st = write_outcome(w->file, NULL, err); /* a finish that died half-way */
    if (st == GR_OK && H5Fflush(w->file, H5F_SCOPE_GLOBAL) < 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot flush '%s'", w->part);
    /* The particle frames keep the file's N rows, one per grain id: from the
     * frames already written, else from the grain count the file was made for
     * (a run resumed before its first frame would otherwise size them by the
     * grains still in the silo). */
    if (st == GR_OK && h5u_exists(w->file, "/particles/grains"))
        st = resume_particle_rows(w, err);
    w->last_series_step = gr_result_last_step(w->file, "/observables/grains/step");
    w->last_field_step = gr_result_last_step(w->file, "/fields/step");
    w->last_particle_step = gr_result_last_step(w->file, "/particles/grains/position/step");
    if (st != GR_OK) {
        H5Fclose(w->file);
        writer_free(w);
        return NULL;
    }
    return w;
}

static GrStatus write_packing(GrResultWriter *w, const GrPackingInfo *p, GrError *err)
{
    hid_t g = H5Gopen2(w->file, "/packing", H5P_DEFAULT);
    if (g < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/packing'");
    GrStatus st = h5u_attr_i64(g, "grains", p->grains, err);
    const char *names[] = {"fill_height", "bulk_density", "solid_fraction", "beverloo_rate",
                           "piston_mass", "w_d",          "overweight"};
    double values[] = {p->fill_height, p->bulk_density, p->solid_fraction, p->beverloo_rate,
                       p->piston_mass, p->w_d,          p->overweight};
    for (int i = 0; i < 7 && st == GR_OK; i++)
        st = h5u_attr_double(g, names[i], values[i], err);
    /* how each was measured: the paper's definitions (result_flow.c) */
    const char *dn[] = {"fill_height_definition", "bulk_density_definition", "w_d_definition",
                        "beverloo_rate_definition", "bottom_pressure_definition"};
    const char *dv[] = {gr_def_column_height, gr_def_bulk_density, gr_def_w_d, gr_def_beverloo,
                        gr_def_pressure};
    for (int i = 0; i < 5 && st == GR_OK; i++)
        st = h5u_attr_str(g, dn[i], dv[i], err);
    H5Gclose(g);
    return st;
}

/* Whether the last stage row is this stage, begun at this step and still open:
 * a resumed run re-announcing the stage its checkpoint sat in front of. */
static int same_open_row(GrResultWriter *w, const GrStageEvent *ev)
{
    int32_t *index = NULL;
    int64_t *begin = NULL, *end = NULL;
    hsize_t n = 0, n1 = 0, n2 = 0;
    int same = 0;
    if (h5u_read_all(w->file, "/stages/index", H5T_NATIVE_INT32, (void **)&index, &n, NULL) ==
            GR_OK &&
        h5u_read_all(w->file, "/stages/begin_step", H5T_NATIVE_INT64, (void **)&begin, &n1, NULL) ==
            GR_OK &&
        h5u_read_all(w->file, "/stages/end_step", H5T_NATIVE_INT64, (void **)&end, &n2, NULL) ==
            GR_OK &&
        n > 0 && n1 == n && n2 == n)
        same = index[n - 1] == ev->stage && begin[n - 1] == ev->step && end[n - 1] < 0;
    free(index);
    free(begin);
    free(end);
    return same;
}

static GrStatus stage_begin(GrResultWriter *w, const GrStageEvent *ev, GrError *err)
{
    if (same_open_row(w, ev))
        return ev->packing ? write_packing(w, ev->packing, err) : GR_OK;
    int32_t index = ev->stage;
    int64_t begin = ev->step, end = -1;
    double nan = NAN;
    char name[STAGE_NAME_LEN] = {0}, type[STAGE_WORD_LEN] = {0}, reason[STAGE_WORD_LEN] = {0};
    snprintf(name, sizeof name, "%s", ev->name ? ev->name : "");
    snprintf(type, sizeof type, "%s", gr_stage_type_name(ev->stage_type));
    hid_t tn = fixed_str(STAGE_NAME_LEN), tw = fixed_str(STAGE_WORD_LEN);
    GrStatus st =
        tn < 0 || tw < 0 ? gr_error_set(err, GR_ERR_IO, NULL, "HDF5: string types") : GR_OK;
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/index", H5T_NATIVE_INT32, 1, &index, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/name", tn, 1, name, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/type", tw, 1, type, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/begin_step", H5T_NATIVE_INT64, 1, &begin, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/begin_time", H5T_NATIVE_DOUBLE, 1, &ev->time, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/end_step", H5T_NATIVE_INT64, 1, &end, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/end_time", H5T_NATIVE_DOUBLE, 1, &nan, err);
    if (st == GR_OK)
        st = h5u_append(w->file, "/stages/end_reason", tw, 1, reason, err);
    if (tn >= 0)
        H5Tclose(tn);
    if (tw >= 0)
        H5Tclose(tw);
    if (st == GR_OK && ev->packing)
        st = write_packing(w, ev->packing, err);
    return st;
}

static GrStatus stage_end(GrResultWriter *w, const GrStageEvent *ev, GrError *err)
{
    int32_t *index = NULL;
    hsize_t n = 0;
    GrStatus st =
        h5u_read_all(w->file, "/stages/index", H5T_NATIVE_INT32, (void **)&index, &n, err);
    if (st != GR_OK)
        return st;
    int ok = n > 0 && index[n - 1] == ev->stage;
    free(index);
    if (!ok)
        return gr_error_set(err, GR_ERR_INVALID, NULL, "end of stage %d that never began",
                            ev->stage);
    int64_t end = ev->step;
    char reason[STAGE_WORD_LEN] = {0};
    snprintf(reason, sizeof reason, "%s", ev->reason ? ev->reason : "");
    hid_t tw = fixed_str(STAGE_WORD_LEN);
    st = h5u_write_row(w->file, "/stages/end_step", H5T_NATIVE_INT64, n - 1, &end, err);
    if (st == GR_OK)
        st = h5u_write_row(w->file, "/stages/end_time", H5T_NATIVE_DOUBLE, n - 1, &ev->time, err);
    if (st == GR_OK)
        st = tw < 0 ? gr_error_set(err, GR_ERR_IO, NULL, "HDF5: string types")
                    : h5u_write_row(w->file, "/stages/end_reason", tw, n - 1, reason, err);
    if (tw >= 0)
        H5Tclose(tw);
    return st;
}

/* Observer callbacks: a failure is sticky, so the run stops at the first one. */
static int failed(GrResultWriter *w, GrStatus st, GrError *err)
{
    if (st != GR_OK)
        w->failed = 1;
    else if (w->failed)
        gr_error_set(err, GR_ERR_IO, NULL, "the result file '%s' failed earlier", w->part);
    return w->failed;
}

static int on_event(void *user, const GrStageEvent *ev, GrError *err)
{
    GrResultWriter *w = user;
    if (w->failed)
        return failed(w, GR_OK, err);
    GrStatus st = GR_OK;
    if (ev->type == GR_EVENT_STAGE_BEGIN)
        st = stage_begin(w, ev, err);
    else if (ev->type == GR_EVENT_STAGE_END)
        st = stage_end(w, ev, err);
    else
        st = gr_result_series_flush(w, err);
    return failed(w, st, err);
}

static int on_series(void *user, const GrSeriesRecord *rec, GrError *err)
{
    GrResultWriter *w = user;
    return failed(w, w->failed ? GR_OK : gr_result_series_add(w, rec, err), err);
}

static int on_field(void *user, const GrFieldSnapshot *snap, GrError *err)
{
    GrResultWriter *w = user;
    return failed(w, w->failed ? GR_OK : gr_result_fields_add(w, snap, err), err);
}

static int on_particles(void *user, const GrParticleSnapshot *snap, GrError *err)
{
    GrResultWriter *w = user;
    return failed(w, w->failed ? GR_OK : gr_result_particles_add(w, snap, err), err);
}

GrObserver gr_result_observer(GrResultWriter *w)
{
    GrObserver o = {0};
    o.user = w;
    o.on_event = on_event;
    o.on_series = on_series;
    o.on_field = on_field;
    o.on_particles = on_particles;
    return o;
}

GrStatus gr_result_flush(GrResultWriter *w, GrError *err)
{
    if (w->failed)
        return gr_error_set(err, GR_ERR_IO, NULL, "the result file '%s' failed earlier", w->part);
    GrStatus st = gr_result_series_flush(w, err);
    if (st == GR_OK && H5Fflush(w->file, H5F_SCOPE_GLOBAL) < 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot flush '%s'", w->part);
    if (st != GR_OK)
        w->failed = 1;
    return st;
}

/* Empties a .part that is about to be removed, while HDF5 still holds it. On
 * a full disk HDF5 cannot flush its dirty metadata, H5Fclose fails and leaves
 * the file half-closed, and HDF5 1.10 then crashes closing it again at exit;
 * the space freed here lets the close flush (into a file that goes). */
static void part_discard(const GrResultWriter *w)
{
    int fd = open(w->part, O_WRONLY);
    if (fd >= 0) {
        if (ftruncate(fd, 0) != 0) {
            /* nothing more to free: the close may still fail */
        }
        close(fd);
    }
}

/* The end of every run's file: what was measured flushed, /derived, the
 * outcome, then durable before it gets its final name (a result never appears
 * half-written). On failure the .part goes: it could not be written. */
static GrStatus finish(GrResultWriter *w, const GrRunError *e, GrError *err)
{
    GrStatus st = gr_result_flush(w, err);
    gr_result_series_close(w);
    if (st == GR_OK)
        st = gr_result_derived_write(w, err);
    if (st == GR_OK && e->outcome != GR_RUN_COMPLETE) {
        /* derived from the samples that exist, and saying so */
        hid_t d = H5Gopen2(w->file, "/derived", H5P_DEFAULT);
        st = d < 0 ? gr_error_set(err, GR_ERR_IO, NULL, "HDF5: cannot open '/derived'")
                   : h5u_attr_str(d, "status", "partial", err);
        if (d >= 0)
            H5Gclose(d);
    }
    if (st == GR_OK)
        st = write_outcome(w->file, e, err);
    if (st == GR_OK && H5Fflush(w->file, H5F_SCOPE_GLOBAL) < 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot flush '%s'", w->part);
    if (st != GR_OK)
        part_discard(w);
    if (H5Fclose(w->file) < 0 && st == GR_OK)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot close '%s'", w->part);
    w->file = H5I_INVALID_HID;
    if (st == GR_OK) {
        int fd = open(w->part, O_RDONLY);
        if (fd < 0 || fsync(fd) != 0)
            st = gr_error_set(err, GR_ERR_IO, NULL, "cannot sync '%s'", w->part);
        if (fd >= 0)
            close(fd);
    }
    if (st == GR_OK && rename(w->part, w->path) != 0)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot rename '%s' to '%s'", w->part, w->path);
    /* The XDMF sidecar for ParaView: a convenience beside the result, so a
     * failure to write it does not fail the run (and leaves no sidecar). */
    if (st == GR_OK)
        gr_result_xdmf_write(w->path, NULL);
    if (st != GR_OK)
        unlink(w->part);
    writer_free(w);
    return st;
}

GrStatus gr_result_finish(GrResultWriter *w, GrError *err)
{
    GrRunError complete = {0};
    complete.outcome = GR_RUN_COMPLETE;
    return finish(w, &complete, err);
}

GrStatus gr_result_finish_failed(GrResultWriter *w, const GrRunError *e, GrError *err)
{
    GrRunError f = *e;
    if (f.outcome == GR_RUN_COMPLETE)
        f.outcome = GR_RUN_FAILED;
    return finish(w, &f, err);
}

GrStatus gr_result_close(GrResultWriter *w, GrError *err)
{
    GrStatus st = w->failed ? GR_OK : gr_result_flush(w, err);
    gr_result_series_close(w);
    if (H5Fclose(w->file) < 0 && st == GR_OK)
        st = gr_error_set(err, GR_ERR_IO, NULL, "cannot close '%s'", w->part);
    writer_free(w);
    return st;
}

void gr_result_abort(GrResultWriter *w)
{
    if (!w)
        return;
    gr_result_series_close(w);
    if (w->file >= 0) {
        part_discard(w);
        H5Fclose(w->file);
    }
    unlink(w->part);
    writer_free(w);
}
