/* The discharge's flow, measured one way for every reader (result_flow.h). */
#include "result_flow.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

const char gr_def_column_height[] =
    "h0: mean height of the free surface of the settled packing (top of the highest grain in "
    "each 2d x 2d cell of the cross-section, averaged over the cells), measured before the "
    "piston is laid or the plug removed (the piston's face when it stood there from the start); "
    "h(t) = N(t) V_grain / (phi pi Rs^2), N the grains in the silo, phi the solid fraction "
    "measured with h0";
const char gr_def_bulk_density[] =
    "rho_b = M / (pi Rs^2 h0), M the mass of the grains in the silo of the settled packing";
const char gr_def_w_d[] = "W_D = 2 pi Rs^3 rho_b; the piston's mass is overweight x W_D";
const char gr_def_beverloo[] =
    "Q_B = C rho_b sqrt(g) (D - k d)^(5/2) / m_grain, with the measured rho_b and the scene's g";
const char gr_def_pressure[] =
    "bottom pressure = vertical force of the grains on the base / (pi Rs^2)";
const char gr_def_onset[] =
    "h': column height where Q(h) leaves its initial plateau: the first stretch of at least "
    "two windows over which q (least-squares slope of discharged(t) over the window) stays "
    "above level + 3 noise confirms a rise, and h' is where it came up through level + 1 "
    "noise; level is the mean of q over the plateau, noise the rms difference of samples one "
    "window apart over sqrt(2) (floor 0.5% of the level), iterated to a fixed point; none "
    "without such a rise";
const char gr_def_steady[] =
    "steady rate: least-squares slope of discharged(t) over the initial plateau (from 3% of the "
    "grains out and half a window after the start, to h' or to 90% of the grains out); none "
    "without a plateau of two windows";

void gr_flow_series_free(GrFlowSeries *f)
{
    free(f->t);
    free(f->discharged);
    free(f->h);
    free(f->q);
    memset(f, 0, sizeof *f);
}

GrStatus gr_flow_series_make(const double *t, const double *discharged, const double *in_silo,
                             long n, double grain_diameter, double solid_fraction,
                             double silo_radius, double window, GrFlowSeries *f, GrError *err)
{
    memset(f, 0, sizeof *f);
    gr_flow_analyse(NULL, NULL, NULL, NULL, 0, window, &f->a);
    if (n <= 0)
        return GR_OK;
    size_t bytes = (size_t)n * sizeof(double);
    f->t = malloc(bytes);
    f->discharged = malloc(bytes);
    f->h = malloc(bytes);
    f->q = malloc(bytes);
    if (!f->t || !f->discharged || !f->h || !f->q) {
        gr_flow_series_free(f);
        return gr_error_set(err, GR_ERR_NOMEM, NULL, "no memory for the flow series");
    }
    f->n = n;
    memcpy(f->t, t, bytes);
    memcpy(f->discharged, discharged, bytes);
    double vgrain = M_PI / 6.0 * grain_diameter * grain_diameter * grain_diameter;
    for (long i = 0; i < n; i++)
        f->h[i] = gr_column_height(in_silo[i], vgrain, solid_fraction, silo_radius);
    gr_flow_rate_series(f->t, f->discharged, n, window > 0 ? window : 0.0, f->q);
    gr_flow_analyse(f->t, f->discharged, f->h, f->q, n, window, &f->a);
    return GR_OK;
}
