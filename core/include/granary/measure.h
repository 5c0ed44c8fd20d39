/* Pure measurement functions on series: flow rates, Beverloo, onset height.
 * Shared by the engine, the result writer, the daemon's result views, tests and
 * benchmarks, so that every place measures a flow the same way. */
#ifndef GRANARY_MEASURE_H
#define GRANARY_MEASURE_H

#ifdef __cplusplus
extern "C" {
#endif

/* Beverloo's rate in grains/s: C rho_b sqrt(g) (D - k d)^(5/2) / m_grain.
 * Returns 0 when D <= k d. */
double gr_beverloo_rate(double bulk_density, double g, double orifice_diameter,
                        double grain_diameter, double c, double k, double grain_mass);

/* Steady flow rate (grains/s): least-squares slope of discharged(t) over the
 * samples where discharged lies between lo and hi times its final value
 * (e.g. 0.2 and 0.8 skip the start-up and the end). Returns 0 with fewer than
 * 3 samples in the range. */
double gr_flow_steady_rate(const double *t, const double *discharged, long n, double lo, double hi);

/* Flow rate at each sample (grains/s): slope of discharged(t) by least squares over
 * the samples within +-window/2 (one-sided at the ends). */
void gr_flow_rate_series(const double *t, const double *discharged, long n, double window,
                         double *q_out);

/* Column height of the grains in the silo (m) from their count, for a packing of
 * the given solid fraction in a silo of radius rs: h = N V_grain / (phi pi rs^2). */
double gr_column_height(double grains_in_silo, double grain_volume, double solid_fraction,
                        double silo_radius);

/* A discharge's flow analysed the paper's way: Q against the column height h,
 * its initial plateau and the height h' where a forced flow leaves it.
 *
 * The samples analysed run from the start-up's end (half a window after the
 * first sample, and 3% of the grains out) to half a window before the last
 * grain left (so that no window straddles the flow's end). The plateau starts
 * there; its level is the mean q of its samples and its noise the rms
 * difference of samples one window apart over sqrt(2) (a trend barely touches
 * it; floored at 0.5% of the level). A rise is confirmed by the first stretch
 * of at least two windows over which q stays above the level plus 3 noise (the
 * end of a forced flow may fall again as the column vanishes); it began where
 * that excursion came up through the level plus 1 noise: h' is h there
 * (interpolated), and the plateau ends there. Level,
 * noise and the plateau's end are iterated to a fixed point from a first
 * guess of the first quarter of the samples. Without a rise the plateau runs
 * to 90% of the grains out (the end of a free discharge drains the heap). A
 * plateau shorter than two windows (or than 8 samples) is none: the flow rises
 * from the start. The steady rate is the least-squares slope of discharged(t)
 * over the plateau, and exists only with one. */
typedef struct GrFlowAnalysis {
    long first, last; /* the samples analysed, [first, last]; last < first: none */
    long plateau_end; /* one past the plateau's last sample (first when none) */
    int has_plateau;
    double steady_rate;   /* grains/s over the plateau, NaN without one */
    double plateau_level; /* mean windowed q over the plateau (grains/s), NaN without one */
    double plateau_noise; /* rms of q about the level (grains/s), floored */
    double onset_height;  /* h' (m), NaN when the flow never leaves the plateau upwards */
    double onset_time;    /* s, at h', NaN likewise */
} GrFlowAnalysis;

/* h: column height per sample (m); q: the windowed rate (gr_flow_rate_series)
 * with that window (s); discharged counts from 0 at the discharge's start. */
void gr_flow_analyse(const double *t, const double *discharged, const double *h, const double *q,
                     long n, double window, GrFlowAnalysis *out);

#ifdef __cplusplus
}
#endif
#endif
