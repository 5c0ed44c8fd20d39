/* The particle store: one allocation per array, sized once for every grain the
 * scene can hold (explicit grains plus the fill), so the time loop never
 * allocates. Rotation arrays exist only when some pair has friction. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim_internal.h"

static void *zalloc(size_t n, size_t size)
{
    if (n == 0)
        n = 1;
    return calloc(n, size);
}

GrStatus gr_store_reserve(GrStore *s, long cap, int rotation, GrError *err)
{
    memset(s, 0, sizeof *s);
    s->cap = cap;
    s->pos = zalloc((size_t)cap, sizeof *s->pos);
    s->vel = zalloc((size_t)cap, sizeof *s->vel);
    s->frc = zalloc((size_t)cap, sizeof *s->frc);
    s->ref = zalloc((size_t)cap * 3, sizeof *s->ref);
    s->id = zalloc((size_t)cap, sizeof *s->id);
    s->mat = zalloc((size_t)cap, sizeof *s->mat);
    if (rotation) {
        s->omg = zalloc((size_t)cap, sizeof *s->omg);
        s->trq = zalloc((size_t)cap, sizeof *s->trq);
    }
    if (!s->pos || !s->vel || !s->frc || !s->ref || !s->id || !s->mat ||
        (rotation && (!s->omg || !s->trq))) {
        gr_store_free(s);
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "cannot allocate the store for %ld grains",
                            cap);
    }
    return GR_OK;
}

void gr_store_free(GrStore *s)
{
    free(s->pos);
    free(s->vel);
    free(s->omg);
    free(s->frc);
    free(s->trq);
    free(s->ref);
    free(s->id);
    free(s->mat);
    memset(s, 0, sizeof *s);
}

long gr_store_add(GrSim *sim, const double x[3], const double v[3], const double w[3],
                  double radius, int mat, int64_t id)
{
    GrStore *s = &sim->s;
    if (s->n >= s->cap)
        return -1;
    long i = s->n++;
    double rho = sim->scene.materials[mat].density;
    double m = rho * 4.0 / 3.0 * M_PI * radius * radius * radius;
    s->pos[i] = (GrV4){x[0], x[1], x[2], radius};
    s->vel[i] = (GrV4){v[0], v[1], v[2], 1.0 / m};
    s->frc[i] = (GrV4){0, 0, 0, 0};
    if (s->omg) {
        double inertia = 0.4 * m * radius * radius;
        s->omg[i] = (GrV4){w ? w[0] : 0, w ? w[1] : 0, w ? w[2] : 0, 1.0 / inertia};
        s->trq[i] = (GrV4){0, 0, 0, 0};
    }
    s->ref[3 * i] = (float)x[0];
    s->ref[3 * i + 1] = (float)x[1];
    s->ref[3 * i + 2] = (float)x[2];
    s->id[i] = id;
    s->mat[i] = mat;
    sim->force_rebuild = 1;
    return i;
}
