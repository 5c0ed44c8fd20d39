/* The discharge's flow from its samples, the one way every reader of a result
 * measures it (the writer's /derived at the end, the daemon's live views):
 * the column height from the grains in the silo at the measured packing, the
 * windowed flow rate and the paper's analysis of Q(h) (gr_flow_analyse). */
#ifndef GRANARY_RESULT_FLOW_H
#define GRANARY_RESULT_FLOW_H

#include "granary/error.h"
#include "granary/measure.h"

typedef struct GrFlowSeries {
    long n;
    double *t, *discharged, *h, *q; /* n each: s, grains since the start, m, grains/s */
    GrFlowAnalysis a;
} GrFlowSeries;

/* t, discharged (counted from the discharge's start) and in_silo: n samples
 * of the discharge stage. h = N V_grain / (phi pi Rs^2), with V_grain of the
 * mean diameter and phi the packing's measured solid fraction, so that h is
 * the measured column height h0 at the start. window: the rate's (s). The
 * arrays are copied. */
GrStatus gr_flow_series_make(const double *t, const double *discharged, const double *in_silo,
                             long n, double grain_diameter, double solid_fraction,
                             double silo_radius, double window, GrFlowSeries *out, GrError *err);
void gr_flow_series_free(GrFlowSeries *f);

/* How the quantities are defined, for the result's records (/derived and
 * /packing attributes named *_definition). */
extern const char gr_def_bulk_density[], gr_def_column_height[], gr_def_w_d[], gr_def_beverloo[],
    gr_def_pressure[], gr_def_onset[], gr_def_steady[];

#endif
