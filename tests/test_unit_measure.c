/* Unit tests of the pure measurements (measure.h) on synthetic series whose
 * answers are known exactly: a linear discharge, an accelerating one, Beverloo
 * for the paper's silo. */
#include "check.h"

#include <math.h>
#include <stdlib.h>

#include "granary/measure.h"

enum { N = 2001 };

static void test_beverloo(void)
{
    double m = 2500.0 * 3.14159265358979323846 / 6.0 * 1e-9;
    double q = gr_beverloo_rate(1500.0, 9.81, 0.015, 0.001, 0.58, 1.5, m);
    CHECK_REL(q, 44000.0, 0.01, "Beverloo rate, paper silo (grains/s)");
    CHECK(gr_beverloo_rate(1500.0, 9.81, 0.001, 0.001, 0.58, 1.5, m) == 0.0,
          "orifice below k d must give 0");
}

static void test_linear(void)
{
    static double t[N], d[N], q[N];
    for (int i = 0; i < N; i++) {
        t[i] = 1.0 + 1e-3 * i; /* offset: the fit must not depend on t = 0 */
        d[i] = 44000.0 * (t[i] - 1.0);
    }
    CHECK_REL(gr_flow_steady_rate(t, d, N, 0.2, 0.8), 44000.0, 1e-12,
              "steady rate of a linear discharge");
    gr_flow_rate_series(t, d, N, 0.05, q);
    double worst = 0;
    for (int i = 0; i < N; i++)
        worst = fmax(worst, fabs(q[i] - 44000.0));
    CHECK_ABS(worst, 0.0, 1e-6, "windowed rate of a linear discharge, worst sample");
    CHECK(gr_flow_steady_rate(t, d, 2, 0.2, 0.8) == 0.0, "fewer than 3 samples gives 0");
}

static void test_column_height(void)
{
    double v = 3.14159265358979323846 / 6.0 * 1e-9;
    double rs = 0.015;
    double h = gr_column_height(1e5, v, 0.6, rs);
    CHECK_REL(h, 1e5 * v / (0.6 * 3.14159265358979323846 * rs * rs), 1e-12, "column height");
}

/* q steady at q0 while h > h_on, then rising linearly as the column drains
 * further; the last samples drop to 0 (the silo empties). */
static void test_onset(void)
{
    static double h[N], q[N];
    double q0 = 40000.0, h_on = 0.1;
    for (int i = 0; i < N; i++) {
        h[i] = 0.4 * (1.0 - (double)i / (N - 1)); /* 0.4 m down to 0 */
        q[i] = h[i] > h_on ? q0 : q0 * (1.0 + 5.0 * (h_on - h[i]) / h_on);
    }
    long tail = N / 20;
    for (long i = N - tail; i < N; i++)
        q[i] = 0.0;
    /* With rise 0.1 the flow exceeds 1.1 q0 once h < h_on (1 - 0.1/5). */
    double expect = h_on * (1.0 - 0.1 / 5.0);
    double got = gr_flow_onset_height(h, q, N, q0, 0.1, tail);
    CHECK_ABS(got, expect, 2.0 * 0.4 / (N - 1), "onset height (m), within two samples");

    for (int i = 0; i < N; i++)
        q[i] = q0;
    CHECK(isnan(gr_flow_onset_height(h, q, N, q0, 0.1, tail)), "free flow: NaN onset");
}

int main(void)
{
    test_beverloo();
    test_linear();
    test_column_height();
    test_onset();
    return check_exit();
}
