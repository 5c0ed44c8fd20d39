/* A grain on an inclined plane (plane normal tilted, gravity vertical), released
 * at rest touching the plane: below the slip angle (tan(theta) < 3.5 mu) it
 * rolls without slipping with a = 5/7 g sin(theta); above it slides with
 * a = g (sin(theta) - mu cos(theta)) while friction spins it up at
 * dw/dt = 2.5 mu g cos(theta) / R. Angles on both sides close to the slip
 * angle check that the regime changes where theory puts it. */
#include "check.h"
#include "physics_util.h"

#define MU 0.2 /* slip angle atan(3.5 mu) = 35 deg */
#define DT 2e-6
#define T_RUN 0.04 /* s: the normal bounce of the release dies within a few ms */

typedef struct Slope {
    double accel;          /* along the slope, m/s2 */
    double slip_ratio;     /* |contact-point velocity| / |centre velocity| at the end */
    double alpha;          /* angular acceleration, rad/s2 */
    double max_normal_dev; /* |normal displacement| max over the run, m */
    int ok;
} Slope;

static Slope incline(double theta_deg)
{
    Slope out = {0};
    const double r = PU_D / 2;
    double th = theta_deg * M_PI / 180;
    /* plane through the origin, normal n = (sin, 0, cos); downhill s = (cos, 0, -sin) */
    double n[3] = {sin(th), 0, cos(th)}, sd[3] = {cos(th), 0, -sin(th)};
    char *json =
        pu_printf("{\"name\": \"incline\", \"seed\": 1, \"gravity\": [0, 0, %g],"
                  " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
                  " \"density\": %g}},"
                  /* e = 0.5 damps the small normal bounce of the release quickly */
                  " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": 0.5,"
                  " \"friction\": %g}],"
                  " \"grains\": {\"list\": {\"material\": \"glass\", \"diameter\": %g,"
                  " \"positions\": [[%.17g, 0, %.17g]], \"velocities\": [[0, 0, 0]]}},"
                  " \"walls\": [{\"name\": \"slope\", \"type\": \"plane\", \"material\": \"glass\","
                  " \"point\": [0, 0, 0], \"normal\": [%.17g, 0, %.17g]}],"
                  " \"stages\": [{\"type\": \"run\", \"time\": 1}],"
                  " \"outputs\": {\"series_interval\": 1},"
                  " \"numerics\": {\"dt\": %g, \"skin\": 0.00015}}",
                  -PU_G, PU_Y, PU_NU, PU_RHO, MU, PU_D, r * n[0], r * n[2], n[0], n[2], DT);
    PuSim *p = pu_sim_new(json, 1);
    free(json);
    if (!p)
        return out;
    long nsteps = (long)(T_RUN / DT);
    double *t = malloc(nsteps * sizeof *t), *vs = malloc(nsteps * sizeof *vs),
           *wy = malloc(nsteps * sizeof *wy);
    GrGrain g = {0};
    long k = 0;
    for (long s = 1; s <= nsteps; s++) {
        if (pu_advance(p->sim, 1) != GR_OK || !pu_grain(p->sim, 0, &g))
            break;
        double hn = pu_dot(g.x, n) - r; /* centre height above touching */
        out.max_normal_dev = fmax(out.max_normal_dev, fabs(hn));
        t[k] = s * DT;
        vs[k] = pu_dot(g.v, sd);
        wy[k] = g.w[1];
        k++;
    }
    if (k == nsteps) {
        /* fit over the second half: the release transient has died out */
        long h = k / 2;
        out.accel = pu_slope(t + h, vs + h, k - h);
        out.alpha = pu_slope(t + h, wy + h, k - h);
        /* contact point at x - r n: velocity v + w x (-r n) */
        double rn[3] = {-r * n[0], -r * n[1], -r * n[2]}, wxr[3];
        pu_cross(g.w, rn, wxr);
        double vcp[3] = {g.v[0] + wxr[0], g.v[1] + wxr[1], g.v[2] + wxr[2]};
        out.slip_ratio = pu_norm(vcp) / pu_norm(g.v);
        out.ok = 1;
    }
    free(t);
    free(vs);
    free(wy);
    pu_sim_free(p);
    return out;
}

int main(void)
{
    const double r = PU_D / 2;
    double rolling[] = {10, 25, 33}, sliding[] = {37, 45, 60};
    for (int i = 0; i < 3; i++) {
        double th = rolling[i] * M_PI / 180;
        printf("rolling: theta = %g deg, tan %.3f < 3.5 mu = %.3f\n", rolling[i], tan(th),
               3.5 * MU);
        Slope s = incline(rolling[i]);
        CHECK(s.ok, "incline run at %g deg failed", rolling[i]);
        if (!s.ok)
            continue;
        /* 5/7 g sin(theta) up to O(delta/R) ~ 1e-4 (the lever arm R - delta/2);
         * the tangential spring's oscillation averages out over the fit: 0.2%. */
        CHECK_REL(s.accel, 5.0 / 7.0 * PU_G * sin(th), 2e-3, "acceleration (m/s2)");
        /* rolling: the contact point is at rest up to the spring's small creep */
        CHECK(s.slip_ratio < 1e-2, "contact point slips: |v_cp|/|v| = %.3g", s.slip_ratio);
        printf("  |v_cp|/|v| = %.3g, largest normal displacement %.3g m\n", s.slip_ratio,
               s.max_normal_dev);
        /* it stays on the plane: the static overlap is ~1e-4 d */
        CHECK(s.max_normal_dev < 0.01 * PU_D, "grain left the plane by %.3g m", s.max_normal_dev);
    }
    for (int i = 0; i < 3; i++) {
        double th = sliding[i] * M_PI / 180;
        printf("sliding: theta = %g deg, tan %.3f > 3.5 mu = %.3f\n", sliding[i], tan(th),
               3.5 * MU);
        Slope s = incline(sliding[i]);
        CHECK(s.ok, "incline run at %g deg failed", sliding[i]);
        if (!s.ok)
            continue;
        /* Coulomb sliding: exact once the release bounce has died; 0.2%. */
        CHECK_REL(s.accel, PU_G * (sin(th) - MU * cos(th)), 2e-3, "acceleration (m/s2)");
        /* friction torque mu m g cos R on I = 0.4 m R^2; lever arm within 1e-4 */
        CHECK_REL(s.alpha, 2.5 * MU * PU_G * cos(th) / r, 2e-3, "angular acceleration (rad/s2)");
        /* from rest, v and R w both grow linearly: the contact point slips at
         * 1 - 2.5 mu cos / (sin - mu cos) of the centre's speed; 2% for the
         * release transient in the integrated velocities */
        CHECK_REL(s.slip_ratio, 1 - 2.5 * MU * cos(th) / (sin(th) - MU * cos(th)), 2e-2,
                  "slip velocity / centre velocity");
        CHECK(s.max_normal_dev < 0.01 * PU_D, "grain left the plane by %.3g m", s.max_normal_dev);
    }
    return check_exit();
}
