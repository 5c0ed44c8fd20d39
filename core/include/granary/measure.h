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

/* Onset height h' of a forced flow's acceleration: walking down the discharge
 * (h decreasing), the largest h below which q stays above (1 + rise) q_steady
 * for all remaining samples but the last `tail` (which an emptying silo drops).
 * Returns NaN when the flow never rises. */
double gr_flow_onset_height(const double *h, const double *q, long n, double q_steady, double rise,
                            long tail);

#ifdef __cplusplus
}
#endif
#endif
