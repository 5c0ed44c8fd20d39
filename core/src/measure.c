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

/* Mean of q over [a, b), and its noise: the rms difference of samples one
 * window apart (lag) over sqrt(2), which a trend over the range barely
 * touches, so a flow rising from the start does not pass for a noisy plateau. */
static void level_noise(const double *q, long a, long b, long lag, double *mean, double *rms)
{
    double m = 0.0;
    for (long i = a; i < b; i++)
        m += q[i];
    m /= (double)(b - a);
    if (lag > (b - a) / 2)
        lag = (b - a) / 2 > 0 ? (b - a) / 2 : 1;
    double v = 0.0;
    long k = 0;
    for (long i = a; i + lag < b; i++, k++)
        v += (q[i + lag] - q[i]) * (q[i + lag] - q[i]);
    *mean = m;
    *rms = k > 0 ? sqrt(0.5 * v / (double)k) : 0.0;
}

/* Whether [a, b) is long enough to be a plateau: 8 samples over two windows. */
static int long_enough(const double *t, long a, long b, double window)
{
    return b - a >= 8 && t[b - 1] - t[a] >= 2.0 * window;
}

void gr_flow_analyse(const double *t, const double *discharged, const double *h, const double *q,
                     long n, double window, GrFlowAnalysis *out)
{
    *out = (GrFlowAnalysis){.first = 0,
                            .last = -1,
                            .plateau_end = 0,
                            .steady_rate = NAN,
                            .plateau_level = NAN,
                            .plateau_noise = NAN,
                            .onset_height = NAN,
                            .onset_time = NAN};
    if (n < 3)
        return;
    double final = discharged[n - 1];
    if (!(final > 0.0))
        return;
    double t_end = t[n - 1];
    for (long i = 0; i < n; i++)
        if (discharged[i] >= final) {
            t_end = t[i];
            break;
        }
    long first = 0, last = n - 1;
    while (first < n && (t[first] < t[0] + 0.5 * window || discharged[first] < 0.03 * final))
        first++;
    while (last >= 0 && t[last] + 0.5 * window > t_end)
        last--;
    out->first = first;
    out->last = last;
    out->plateau_end = first;
    if (last < first || !long_enough(t, first, last + 1, window))
        return;
    long cap = first; /* 90% of the grains out */
    while (cap <= last && discharged[cap] < 0.9 * final)
        cap++;

    long lag = 1; /* samples in one window: a window's rates are independent */
    while (first + lag <= last && t[first + lag] - t[first] < window)
        lag++;
    long end = first + (last - first + 1) / 4;
    if (end - first < 8)
        end = first + 8 < last + 1 ? first + 8 : last + 1;
    int rises = 0;
    double level = NAN, noise = NAN, t_lo = NAN;
    long dep = -1;
    for (int iter = 0; iter < 16; iter++) {
        level_noise(q, first, end, lag, &level, &noise);
        if (noise < 0.005 * level)
            noise = 0.005 * level;
        double t_hi = level + 3.0 * noise;
        t_lo = level + noise;
        /* the first excursion above the confirming threshold that lasts two
         * windows: the end of a forced flow may fall again as the column
         * vanishes, so the rise need not last to the end */
        long run0 = -1, hit = -1;
        for (long i = first; i <= last; i++) {
            if (!(q[i] > t_hi)) {
                run0 = -1;
                continue;
            }
            if (run0 < 0)
                run0 = i;
            if (t[i] - t[run0] >= 2.0 * window) {
                hit = run0;
                break;
            }
        }
        rises = hit >= 0;
        long next;
        if (rises) {
            long d = hit - 1; /* back through the excursion while above level + 1 noise */
            while (d >= first && q[d] > t_lo)
                d--;
            dep = d + 1;
            next = dep;
        } else {
            dep = -1;
            next = cap;
        }
        if (next > cap)
            next = cap;
        if (next == end || !long_enough(t, first, next, window)) {
            end = next;
            break;
        }
        end = next;
    }
    if (!long_enough(t, first, end, window)) {
        /* no plateau: the flow is risen from the start */
        out->plateau_end = first;
        return;
    }
    out->has_plateau = 1;
    out->plateau_end = end;
    level_noise(q, first, end, lag, &level, &noise);
    out->plateau_level = level;
    out->plateau_noise = noise < 0.005 * level ? 0.005 * level : noise;
    out->steady_rate = ls_slope(t, discharged, first, end - 1);
    if (rises && dep > first) {
        /* where q came up through level + 1 noise, between dep - 1 and dep */
        double q0 = q[dep - 1], q1 = q[dep];
        double f = q1 > q0 ? (t_lo - q0) / (q1 - q0) : 1.0;
        f = f < 0.0 ? 0.0 : (f > 1.0 ? 1.0 : f);
        out->onset_height = h[dep - 1] + f * (h[dep] - h[dep - 1]);
        out->onset_time = t[dep - 1] + f * (t[dep] - t[dep - 1]);
    }
}
