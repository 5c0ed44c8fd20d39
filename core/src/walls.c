/* Analytic wall geometry: the closest point of each primitive to a grain.
 *
 * Walls are exact shapes, not meshes: a plane, the inside of a vertical
 * cylinder, the flat base with its circular orifice, and the piston's lower
 * face. A grain over the orifice touches the rim's edge circle (the closest
 * point of the annulus), never a phantom plane across the hole; while the
 * plug is in, the base is a full plane. */
#include <math.h>
#include <stddef.h>

#include "sim_internal.h"

static double base_contact(const GrWall *w, int plugged, const GrV4 *p, double n[3])
{
    double dx = p->x - w->center[0], dy = p->y - w->center[1];
    double dz = p->z - w->z;
    double rho2 = dx * dx + dy * dy;
    double ro = w->orifice_radius;
    if (plugged || rho2 >= ro * ro) {
        /* contact point on the plate: a two-sided thin plate */
        double s = dz >= 0 ? 1.0 : -1.0;
        n[0] = 0;
        n[1] = 0;
        n[2] = s;
        return p->w - fabs(dz);
    }
    /* over the hole: the closest point of the annulus is on the rim circle */
    double rho = sqrt(rho2);
    if (rho == 0.0)
        return -1.0;              /* equidistant from the whole rim, which is farther than R */
    double er = (rho - ro) / rho; /* (rho - ro) along the radial unit, per unit dx */
    double vx = dx * er, vy = dy * er;
    double dist = sqrt(vx * vx + vy * vy + dz * dz);
    if (dist == 0.0)
        return -1.0;
    n[0] = vx / dist;
    n[1] = vy / dist;
    n[2] = dz / dist;
    return p->w - dist;
}

double gr_wall_contact(const GrSim *sim, int wi, const GrV4 *p, double n[3], double vw[3])
{
    const GrWall *w = &sim->scene.walls[wi];
    vw[0] = vw[1] = vw[2] = 0.0;
    switch (w->type) {
    case GR_WALL_PLANE: {
        double dist = (p->x - w->point[0]) * w->normal[0] + (p->y - w->point[1]) * w->normal[1] +
                      (p->z - w->point[2]) * w->normal[2];
        n[0] = w->normal[0];
        n[1] = w->normal[1];
        n[2] = w->normal[2];
        return p->w - dist;
    }
    case GR_WALL_CYLINDER: {
        if (p->z < w->z_min || p->z > w->z_max)
            return -1.0;
        double dx = p->x - w->center[0], dy = p->y - w->center[1];
        double rho = sqrt(dx * dx + dy * dy);
        if (rho == 0.0)
            return -1.0;
        n[0] = -dx / rho;
        n[1] = -dy / rho;
        n[2] = 0.0;
        return p->w - (w->radius - rho);
    }
    case GR_WALL_BASE:
        return base_contact(w, sim->plugged[wi], p, n);
    case GR_WALL_PISTON: {
        if (!sim->piston.active || sim->piston.wall != wi)
            return -1.0;
        double dx = p->x - w->center[0], dy = p->y - w->center[1];
        if (dx * dx + dy * dy > w->radius * w->radius)
            return -1.0;
        n[0] = 0;
        n[1] = 0;
        n[2] = -1.0;
        vw[2] = sim->piston.v;
        return p->w - (sim->piston.z - p->z);
    }
    }
    return -1.0;
}

int gr_wall_near(const GrSim *sim, int wi, const GrV4 *p, double margin)
{
    double n[3], vw[3];
    const GrWall *w = &sim->scene.walls[wi];
    if (w->type == GR_WALL_CYLINDER && (p->z < w->z_min - margin || p->z > w->z_max + margin))
        return 0;
    if (w->type == GR_WALL_CYLINDER) {
        /* the z extent test above already allowed the margin */
        GrV4 q = *p;
        q.z = fmin(fmax(q.z, w->z_min), w->z_max);
        return gr_wall_contact(sim, wi, &q, n, vw) > -margin;
    }
    return gr_wall_contact(sim, wi, p, n, vw) > -margin;
}
