/* Measurements on series (measure.h): Beverloo's rate, steady and windowed flow
 * rates, column height and the onset height of a forced flow's acceleration.
 * Pure functions: no allocation, no state, so the engine, the result writer and
 * the daemon all measure a flow the same way. */
#include "granary/measure.h"

#include <math.h>

static const double PI = 3.14159265358979323846;

double gr_beverloo_rate(double bulk_density, double g, double orifice_diameter,
                        double grain_diameter, double c, double k, double grain_mass)
{
    double opening = orifice_diameter - k * grain_diameter;
    if (!(opening > 0.0) || !(grain_mass > 0.0))
        return 0.0;
    return c * bulk_density * sqrt(fabs(g)) * pow(opening, 2.5) / grain_mass;
}

/* Least-squares slope of y(x) over indices [lo, hi], centred on the first
 * point so that large times do not cancel digits. Returns 0 when the points
 * span no time. */
static double ls_slope(const double *x, const double *y, long lo, long hi)
{
    long m = hi - lo + 1;
    if (m < 2)
        return 0.0;
    double x0 = x[lo], y0 = y[lo];
    double sx = 0, sy = 0;
    for (long j = lo; j <= hi; j++) {
        sx += x[j] - x0;
        sy += y[j] - y0;
    }
    double mx = sx / (double)m, my = sy / (double)m;
    double sxx = 0, sxy = 0;
    for (long j = lo; j <= hi; j++) {
        double dx = x[j] - x0 - mx;
        sxx += dx * dx;
        sxy += dx * (y[j] - y0 - my);
    }
    return sxx > 0.0 ? sxy / sxx : 0.0;
}

double gr_flow_steady_rate(const double *t, const double *discharged, long n, double lo, double hi)
{
    if (n < 3)
        return 0.0;
    double final = discharged[n - 1];
    double a = lo * final, b = hi * final;
    /* The samples in the range may not be contiguous when the count is noisy;
     * fit them directly rather than assume a single index interval. */
    long m = 0;
    double t0 = 0, d0 = 0, st = 0, sd = 0;
    for (long i = 0; i < n; i++) {
        if (discharged[i] < a || discharged[i] > b)
            continue;
        if (m == 0) {
            t0 = t[i];
            d0 = discharged[i];
        }
        st += t[i] - t0;
        sd += discharged[i] - d0;
        m++;
    }
    if (m < 3)
        return 0.0;
    double mt = st / (double)m, md = sd / (double)m;
    double stt = 0, std = 0;
    for (long i = 0; i < n; i++) {
        if (discharged[i] < a || discharged[i] > b)
            continue;
        double dt = t[i] - t0 - mt;
        stt += dt * dt;
        std += dt * (discharged[i] - d0 - md);
    }
    return stt > 0.0 ? std / stt : 0.0;
}

void gr_flow_rate_series(const double *t, const double *discharged, long n, double window,
                         double *q_out)
{
    double half = 0.5 * window;
    long lo = 0, hi = 0;
    for (long i = 0; i < n; i++) {
        /* Times increase, so the window's ends only move forward. */
        while (t[lo] < t[i] - half)
            lo++;
        if (hi < i)
            hi = i;
        while (hi + 1 < n && t[hi + 1] <= t[i] + half)
            hi++;
        q_out[i] = ls_slope(t, discharged, lo, hi);
    }
}

double gr_column_height(double grains_in_silo, double grain_volume, double solid_fraction,
                        double silo_radius)
{
    double area = PI * silo_radius * silo_radius;
    if (!(solid_fraction > 0.0) || !(area > 0.0))
        return 0.0;
    return grains_in_silo * grain_volume / (solid_fraction * area);
}

double gr_flow_onset_height(const double *h, const double *q, long n, double q_steady, double rise,
                            long tail)
{
    long m = n - (tail > 0 ? tail : 0);
    double threshold = (1.0 + rise) * q_steady;
    /* The highest column at which the flow is not yet risen: every sample below
     * it must have risen. Taking the maximum over failing samples (rather than
     * the last one in time) keeps a noisy, non-monotonic h honest. */
    double h_fail = -INFINITY;
    for (long i = 0; i < m; i++)
        if (!(q[i] > threshold) && h[i] > h_fail)
            h_fail = h[i];
    double onset = NAN;
    for (long i = 0; i < m; i++) {
        int below = h_fail == -INFINITY || h[i] < h_fail;
        if (q[i] > threshold && below && (isnan(onset) || h[i] > onset))
            onset = h[i];
    }
    return onset;
}
