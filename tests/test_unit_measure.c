/* Unit tests of the pure measurements (measure.h) on synthetic series whose
 * answers are known exactly: a linear discharge, an accelerating one, Beverloo
 * for the paper's silo. */
#include "check.h"

#include <math.h>
#include <stdio.h>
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

/* A synthetic discharge of N0 grains sampled every DT_S: the rate is q0 while
 * more than n_on grains remain, then grows linearly to (1 + rise) q0 as the
 * column drains; counts carry a Poisson-like noise (a sum of uniforms with the
 * count's variance) from a fixed LCG. h = N * HPER. Fills t, discharged, h
 * and q (windowed) and returns the sample count. */
#define NMAX 20000
#define DT_S 1e-3
#define HPER 1e-5
#define WINDOW 0.05
static unsigned long long lcg = 12345;
static double uniform(void)
{
    lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(lcg >> 11) / 9007199254740992.0;
}
static long synthetic(double q0, double n0, double n_on, double rise, double *t, double *dis,
                      double *h, double *q)
{
    double left = n0, cum = 0.0;
    long n = 0;
    while (left > 1.0 && n < NMAX) {
        double rate = left > n_on ? q0 : q0 * (1.0 + rise * (n_on - left) / n_on);
        double mean = rate * DT_S;
        double u = 0.0;
        for (int k = 0; k < 12; k++)
            u += uniform();
        double dn = mean + (u - 6.0) * sqrt(mean); /* variance = mean, as Poisson */
        if (dn < 0.0)
            dn = 0.0;
        if (dn > left)
            dn = left;
        left -= dn;
        cum += dn;
        t[n] = (double)n * DT_S;
        dis[n] = floor(cum);
        h[n] = (n0 - dis[n]) * HPER;
        n++;
    }
    for (int k = 0; k < 200 && n < NMAX; k++, n++) { /* the flow has ended */
        t[n] = (double)n * DT_S;
        dis[n] = dis[n - 1];
        h[n] = h[n - 1];
    }
    gr_flow_rate_series(t, dis, n, WINDOW, q);
    return n;
}

static void test_onset(void)
{
    static double t[NMAX], dis[NMAX], h[NMAX], q[NMAX];
    const double q0 = 10000.0, n0 = 20000.0, n_on = 8000.0;
    GrFlowAnalysis a;
    long n = synthetic(q0, n0, n_on, 3.0, t, dis, h, q);
    gr_flow_analyse(t, dis, h, q, n, WINDOW, &a);
    printf("forced: plateau %d, level %.1f, noise %.1f, steady %.1f, h' %.5g m (kink %.5g m)\n",
           a.has_plateau, a.plateau_level, a.plateau_noise, a.steady_rate, a.onset_height,
           n_on * HPER);
    CHECK(a.has_plateau, "a plateau before the rise");
    /* the plateau's rate from 12,000 grains: Poisson error 1%; the slope fit
     * over the plateau is exact for a constant rate up to that noise */
    CHECK_REL(a.steady_rate, q0, 0.02, "steady rate over the plateau (grains/s)");
    /* h' is where q comes up through level + 1 noise: the linear rise of 3 q0
     * over n_on grains passes it noise / (3 q0 / n_on) grains after the kink
     * (about 1% of n_on here), and the centred window sees the kink half a
     * window early: 3% of h' covers both */
    CHECK_REL(a.onset_height, n_on * HPER, 0.03, "onset height h' at the kink (m)");

    n = synthetic(q0, n0, n0 * 2.0, 0.0, t, dis, h, q); /* never rises */
    gr_flow_analyse(t, dis, h, q, n, WINDOW, &a);
    printf("free: plateau %d, steady %.1f, h' %g\n", a.has_plateau, a.steady_rate, a.onset_height);
    CHECK(a.has_plateau && isnan(a.onset_height), "a free flow has a plateau and no onset");
    CHECK_REL(a.steady_rate, q0, 0.02, "free steady rate (grains/s)");

    n = synthetic(q0, n0, n0 * 1.01, 3.0, t, dis, h, q); /* risen from the start */
    gr_flow_analyse(t, dis, h, q, n, WINDOW, &a);
    printf("risen from the start: plateau %d, steady %g, h' %g\n", a.has_plateau, a.steady_rate,
           a.onset_height);
    CHECK(!a.has_plateau && isnan(a.steady_rate) && isnan(a.onset_height),
          "a flow rising from the start has no plateau, no steady rate and no onset");
}

int main(void)
{
    test_beverloo();
    test_linear();
    test_column_height();
    test_onset();
    return check_exit();
}
