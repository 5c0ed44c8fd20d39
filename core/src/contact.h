/* The contact law: LIGGGHTS 3.8 `model hertz tangential history`, grain-grain
 * and grain-wall alike (a wall is a grain of infinite radius and mass).
 * Equations in shared REFERENCE (Hertz normal force with its damping,
 * tangential spring with history, Coulomb truncation comparing the elastic
 * tangential force with the total normal force, no damping while sliding).
 *
 * Choices, on purpose:
 * - F_n may go negative at the very end of a contact (LIGGGHTS' default,
 *   limitForce off): then the restitution equals the input e for every speed.
 * - A history is cleared the moment its contact ends (LIGGGHTS keeps a
 *   grain-grain history until the next neighbour rebuild, which makes results
 *   depend on the skin; clearing at separation is the physical choice). */
#ifndef GRANARY_CONTACT_H
#define GRANARY_CONTACT_H

#include <math.h>

#include "sim_internal.h"

typedef struct GrContactOut {
    double f[3];  /* force on i */
    double ti[3]; /* torque on i */
    double tj[3]; /* torque on j */
    double fn;    /* normal force (N), positive in compression */
} GrContactOut;

/* n: unit normal from j to i; delta > 0 overlap; vr = v_i - v_j; ci, cj lever
 * arms R - delta/2; wi, wj angular velocities (NULL: none); xi: history (NULL
 * without friction); dt: time step. */
static inline void gr_contact(const GrPairCoef *c, double rstar, double mstar, double delta,
                              const double n[3], const double vr[3], double ci, double cj,
                              const double *wi, const double *wj, double *xi, double dt,
                              GrContactOut *out)
{
    double srd = sqrt(rstar * delta);
    double kn = (4.0 / 3.0) * c->ystar * srd;
    /* gamma_n = gfac sqrt(S_n m*) with S_n = 2 Y* srd, and gamma_t likewise
     * with S_t = 8 G* srd: one square root q = sqrt(m* srd) serves both */
    double q = sqrt(mstar * srd);
    double gn = c->gn_fac * q;
    double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
    double fn = kn * delta - gn * vn;
    out->fn = fn;
    out->f[0] = fn * n[0];
    out->f[1] = fn * n[1];
    out->f[2] = fn * n[2];
    if (!xi) {
        out->ti[0] = out->ti[1] = out->ti[2] = 0.0;
        out->tj[0] = out->tj[1] = out->tj[2] = 0.0;
        return;
    }
    /* relative tangential velocity at the contact point */
    double vt[3] = {vr[0] - vn * n[0], vr[1] - vn * n[1], vr[2] - vn * n[2]};
    double ws[3] = {0, 0, 0};
    if (wi) {
        ws[0] += ci * wi[0];
        ws[1] += ci * wi[1];
        ws[2] += ci * wi[2];
    }
    if (wj) {
        ws[0] += cj * wj[0];
        ws[1] += cj * wj[1];
        ws[2] += cj * wj[2];
    }
    double vtr[3] = {vt[0] - (ws[1] * n[2] - ws[2] * n[1]), vt[1] - (ws[2] * n[0] - ws[0] * n[2]),
                     vt[2] - (ws[0] * n[1] - ws[1] * n[0])};
    /* history: integrate, then project onto the tangent plane (no rescaling) */
    xi[0] += vtr[0] * dt;
    xi[1] += vtr[1] * dt;
    xi[2] += vtr[2] * dt;
    double xn = xi[0] * n[0] + xi[1] * n[1] + xi[2] * n[2];
    xi[0] -= xn * n[0];
    xi[1] -= xn * n[1];
    xi[2] -= xn * n[2];
    double st = 8.0 * c->gstar * srd;
    double kt = st;
    double ft[3] = {-kt * xi[0], -kt * xi[1], -kt * xi[2]};
    double ft2 = ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2];
    double fmax = c->mu * fabs(fn);
    if (ft2 > fmax * fmax) {
        /* sliding: Coulomb limit, the spring shortened to match, no damping */
        double s = fmax / sqrt(ft2);
        ft[0] *= s;
        ft[1] *= s;
        ft[2] *= s;
        xi[0] = -ft[0] / kt;
        xi[1] = -ft[1] / kt;
        xi[2] = -ft[2] / kt;
    } else {
        double gt = c->gt_fac * q;
        ft[0] -= gt * vtr[0];
        ft[1] -= gt * vtr[1];
        ft[2] -= gt * vtr[2];
    }
    out->f[0] += ft[0];
    out->f[1] += ft[1];
    out->f[2] += ft[2];
    /* tau = -c n x F_t on both (the contact point sits at -c_i n from i and +c_j n from j) */
    double nxf[3] = {n[1] * ft[2] - n[2] * ft[1], n[2] * ft[0] - n[0] * ft[2],
                     n[0] * ft[1] - n[1] * ft[0]};
    out->ti[0] = -ci * nxf[0];
    out->ti[1] = -ci * nxf[1];
    out->ti[2] = -ci * nxf[2];
    out->tj[0] = -cj * nxf[0];
    out->tj[1] = -cj * nxf[1];
    out->tj[2] = -cj * nxf[2];
}

#endif
