/* Oblique impacts with friction against the rigid-body theory of Maw, Barber
 * and Fawcett: in gross sliding (tan(theta) > 3.5 mu (1 + e)) the tangential
 * restitution is e_t = 1 - mu (1 + e) / tan(theta) and the spin R w = 2.5 mu
 * (1 + e) v_n; below that angle the slip stops during the contact, and the
 * contact point leaves at most as fast as it came (it may reverse, through the
 * tangential compliance). Grain onto a plane and grain onto grain, no gravity,
 * contact starting exactly at touching, small time step. Below the sliding
 * angle the outcome depends on the tangential compliance, so it is compared
 * with a direct integration of the contact law (LIGGGHTS hertz with
 * tangential history) besides the bounds theory gives. */
#include "check.h"
#include "physics_util.h"

#define MU 0.3
#define E_N 0.95
/* Normal approach speeds (m/s). Grain-wall: peak overlap ~1% of d keeps the
 * lever arm R - delta/2 within 0.5% of R. Grain-grain: the grains slide past
 * each other during the contact, so the line of centres turns by about
 * v_t t_c / d (0.03 rad at 0.2 m/s and 80 deg, 0.01 rad at 0.05 m/s); the
 * outcome is read in the frame of the normal at peak overlap, where the
 * rigid-body impulse acts, and the slower impact keeps the turn small. */
#define V_N_WALL 0.2
#define V_N_PAIR 0.05
#define DT 1e-7

typedef struct Oblique {
    double vin_n, vin_t; /* incoming normal and tangential relative speed (frame of the impulse) */
    double e_n;          /* normal restitution */
    double e_t;          /* tangential restitution of the centre (relative) velocity */
    double spin;         /* R w / v_n of grain 0 (about the axis friction drives) */
    double spin_other;   /* same for grain 1 (grain-grain) */
    double cp_ratio;     /* contact-point tangential velocity out / in */
    int ok;
} Oblique;

/* theta: angle of the approach velocity from the normal (degrees). */
static Oblique oblique(int wall, double theta_deg)
{
    Oblique out = {0};
    const double r = PU_D / 2;
    double th = theta_deg * M_PI / 180;
    double vn = wall ? V_N_WALL : V_N_PAIR, vt = vn * tan(th);
    char *grains;
    if (wall)
        grains = pu_printf("\"positions\": [[0, 0, %.17g]], \"velocities\": [[%.17g, 0, %.17g]]", r,
                           vt, -vn);
    else
        /* normal along x, tangential along y, each grain carries half */
        grains = pu_printf("\"positions\": [[%.17g, 0, 0], [%.17g, 0, 0]],"
                           " \"velocities\": [[%.17g, %.17g, 0], [%.17g, %.17g, 0]]",
                           -r, r, vn / 2, vt / 2, -vn / 2, -vt / 2);
    char *json =
        pu_printf("{\"name\": \"oblique\", \"seed\": 1, \"gravity\": [0, 0, 0],"
                  " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
                  " \"density\": %g}},"
                  " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": %g,"
                  " \"friction\": %g}],"
                  " \"grains\": {\"list\": {\"material\": \"glass\", \"diameter\": %g, %s}},"
                  " \"walls\": [%s],"
                  " \"stages\": [{\"type\": \"run\", \"time\": 1}],"
                  " \"outputs\": {\"series_interval\": 1},"
                  " \"numerics\": {\"dt\": %g, \"skin\": 0.00015}}",
                  PU_Y, PU_NU, PU_RHO, E_N, MU, PU_D, grains,
                  wall ? "{\"name\": \"floor\", \"type\": \"plane\", \"material\": \"glass\","
                         " \"point\": [0, 0, 0], \"normal\": [0, 0, 1]}"
                       : "",
                  DT);
    free(grains);
    PuSim *p = pu_sim_new(json, 1);
    free(json);
    if (!p)
        return out;
    GrGrain a, b;
    int started = 0;
    double dmax = 0, nmid[3] = {1, 0, 0};
    for (long s = 1; s <= 50000; s++) {
        if (pu_advance(p->sim, 1) != GR_OK || !pu_grain(p->sim, 0, &a))
            break;
        double delta;
        if (wall) {
            delta = r - a.x[2];
        } else {
            if (!pu_grain(p->sim, 1, &b))
                break;
            double dx[3] = {b.x[0] - a.x[0], b.x[1] - a.x[1], b.x[2] - a.x[2]};
            double len = pu_norm(dx);
            delta = 2 * r - len;
            if (delta > dmax) {
                dmax = delta;
                for (int k = 0; k < 3; k++)
                    nmid[k] = dx[k] / len;
            }
        }
        if (delta > 0)
            started = 1;
        if (delta <= 0 && started) {
            if (wall) {
                /* friction along -x at the contact point below the centre spins +y;
                 * contact point velocity v_x - R w_y */
                out.vin_n = vn;
                out.vin_t = vt;
                out.e_n = a.v[2] / vn;
                out.e_t = a.v[0] / vt;
                out.spin = r * a.w[1] / vn;
                out.cp_ratio = (a.v[0] - r * a.w[1]) / vt;
            } else {
                /* frame of the normal n (from 0 to 1) at peak overlap, tangent
                 * t = z x n; friction on grain 0 along -t spins both about -z */
                double t[3] = {-nmid[1], nmid[0], 0};
                double vin[3] = {vn, vt, 0};
                double vr[3] = {a.v[0] - b.v[0], a.v[1] - b.v[1], a.v[2] - b.v[2]};
                out.vin_n = pu_dot(vin, nmid);
                out.vin_t = pu_dot(vin, t);
                out.e_n = -pu_dot(vr, nmid) / out.vin_n;
                out.e_t = pu_dot(vr, t) / out.vin_t;
                out.spin = -r * a.w[2] / out.vin_n;
                out.spin_other = -r * b.w[2] / out.vin_n;
                /* contact points a + r n and b - r n: relative velocity along t is
                 * vr.t + r (w_a + w_b) */
                out.cp_ratio = (pu_dot(vr, t) + r * (a.w[2] + b.w[2])) / out.vin_t;
            }
            out.ok = 1;
            break;
        }
    }
    pu_sim_free(p);
    return out;
}

static Oblique reference(int wall, double vn, double vt);

static void sliding_case(int wall, double theta)
{
    Oblique o = oblique(wall, theta);
    CHECK(o.ok, "impact at %g deg did not complete", theta);
    if (!o.ok)
        return;
    double tn = o.vin_t / o.vin_n; /* in the frame of the impulse */
    printf("%s, theta = %g deg (tan %.3f, sliding above %.3f), mu = %g, e = %g\n",
           wall ? "grain-wall" : "grain-grain", theta, tn, 3.5 * MU * (1 + E_N), MU, E_N);
    CHECK_REL(o.e_n, E_N, 5e-3, "normal restitution");
    /* Rigid-body theory. The tangential spring must first load to mu F_n (a
     * short micro-slip phase), the Coulomb bound uses |F_n| of the whole normal
     * force (which is slightly negative at the very end), and the lever arm is
     * R - delta/2: each is of order 0.1% here; 0.5% tolerance (the spin and the
     * contact-point ratio, which add the rotation, 1% and 2%). */
    CHECK_REL(o.e_t, 1 - MU * (1 + E_N) / tn, 5e-3, "tangential restitution e_t");
    double spin = (wall ? 2.5 : 1.25) * MU * (1 + E_N);
    CHECK_REL(o.spin, spin, 1e-2, "spin R w / v_n");
    if (!wall)
        CHECK_REL(o.spin_other, spin, 1e-2, "spin R w / v_n of the other grain");
    CHECK_REL(o.cp_ratio, 1 - 3.5 * MU * (1 + E_N) / tn, 2e-2,
              "contact-point tangential velocity out/in");
    Oblique ref = reference(wall, o.vin_n, o.vin_t);
    CHECK_ABS(o.e_t, ref.e_t, 5e-3, "e_t vs direct integration of the law");
}

/* Reference: the contact law (LIGGGHTS hertz + tangential history)
 * integrated here independently with velocity Verlet for the 2-D
 * problem of the impact (normal z, tangent x, rotation about y). Below the
 * sliding angle the outcome depends on the tangential compliance (the contact
 * point's velocity may reverse, Maw-Barber-Fawcett), which rigid-body theory
 * cannot give; this direct integration can. A pair of equal grains is the same
 * problem with m/2 for the relative motion and I/2 for the sum of the two spins. */
static Oblique reference(int wall, double vn, double vt)
{
    const double r = PU_D / 2, m = pu_grain_mass(PU_D, PU_RHO), inertia = 0.4 * m * r * r;
    const double me = wall ? m : m / 2, ie = wall ? inertia : inertia / 2, rs = wall ? r : r / 2;
    const double ys = pu_ystar_same(PU_Y, PU_NU);
    const double gs = 1.0 / (2 * 2 * (2 - PU_NU) * (1 + PU_NU) / PU_Y);
    const double beta = log(E_N) / sqrt(log(E_N) * log(E_N) + M_PI * M_PI);
    double delta = 0, vx = vt, vz = -vn, w = 0, xi = 0, fx = 0, fz = 0, tq = 0;
    int started = 0;
    for (long s = 0; s < 200000; s++) {
        vx += DT / 2 * fx / me;
        vz += DT / 2 * fz / me;
        w += DT / 2 * tq / ie;
        delta -= DT * vz;
        fx = fz = tq = 0;
        if (delta > 0) {
            started = 1;
            double sq = sqrt(rs * delta), sn = 2 * ys * sq, st = 8 * gs * sq;
            double kn = 4.0 / 3.0 * ys * sq;
            double gn = -2 * sqrt(5.0 / 6.0) * beta * sqrt(sn * me);
            double gt = -2 * sqrt(5.0 / 6.0) * beta * sqrt(st * me);
            double fn = kn * delta - gn * vz, c = r - delta / 2;
            double vtr = vx - c * w;
            xi += vtr * DT;
            double ft = -st * xi;
            if (fabs(ft) > MU * fabs(fn)) {
                ft *= MU * fabs(fn) / fabs(ft);
                xi = -ft / st;
            } else {
                ft -= gt * vtr;
            }
            fz = fn;
            fx = ft;
            tq = -c * ft;
        } else {
            xi = 0;
        }
        vx += DT / 2 * fx / me;
        vz += DT / 2 * fz / me;
        w += DT / 2 * tq / ie;
        if (started && delta <= 0)
            break;
    }
    /* w is the summed spin for a pair: each grain has w/2 */
    return (Oblique){.vin_n = vn,
                     .vin_t = vt,
                     .e_n = vz / vn,
                     .e_t = vx / vt,
                     .spin = (wall ? 1 : 0.5) * r * w / vn,
                     .cp_ratio = (vx - r * w) / vt,
                     .ok = 1};
}

static void sticking_case(int wall, double theta)
{
    Oblique o = oblique(wall, theta);
    CHECK(o.ok, "impact at %g deg did not complete", theta);
    if (!o.ok)
        return;
    Oblique ref = reference(wall, o.vin_n, o.vin_t);
    double tn = o.vin_t / o.vin_n; /* in the frame of the impulse */
    printf("%s, theta = %g deg (tan %.3f, sticking below %.3f)\n",
           wall ? "grain-wall" : "grain-grain", theta, tn, 3.5 * MU * (1 + E_N));
    CHECK_REL(o.e_n, E_N, 5e-3, "normal restitution");
    printf("  rigid rolling would give e_t 5/7 and a contact-point ratio 0\n");
    /* Theory bounds. The slip stops before the end: the contact point leaves
     * faster (algebraically) than an unstopped Coulomb slip would let it, and no
     * faster than it came (the tangential spring returns at most its energy). */
    double cp_slide = 1 - 3.5 * MU * (1 + E_N) / tn;
    CHECK(o.cp_ratio > cp_slide + 0.05 && fabs(o.cp_ratio) < 1.0,
          "contact-point velocity ratio %.4f: not above the sliding value %.4f or |.| >= 1",
          o.cp_ratio, cp_slide);
    /* Coulomb: the tangential impulse is at most mu times the normal one. */
    double et_min = 1 - MU * (1 + E_N) / tn;
    CHECK(o.e_t >= et_min - 0.01, "e_t %.4f below the Coulomb bound %.4f", o.e_t, et_min);
    /* e_t = 1 + (ratio - 1)/3.5 from the impulse balance of a sphere (lever arm
     * R - delta/2 within 0.5% of R). */
    CHECK_ABS(o.e_t, 1 + (o.cp_ratio - 1) / 3.5, 1e-2, "e_t from the impulse balance");
    /* The contact law integrated directly: same dt and algorithm, so only the
     * 2-D reduction and rounding differ; 0.01 absolute on ratios of order 1. */
    CHECK_ABS(o.cp_ratio, ref.cp_ratio, 1e-2, "contact-point ratio vs direct integration");
    CHECK_ABS(o.e_t, ref.e_t, 1e-2, "e_t vs direct integration");
    CHECK_ABS(o.spin, ref.spin, 1e-2, "spin R w / v_n vs direct integration");
}

/* Maw-Barber-Fawcett's signature: just below the sliding angle the contact
 * point leaves backwards (its tangential velocity reverses),  while near-normal
 * incidence (checked in sticking_case against the direct integration) lets it
 * keep most of its velocity: the stiffer tangential spring completes most of an
 * oscillation within the contact. */
static void reversal_case(int wall)
{
    Oblique mid = oblique(wall, 45), ref = reference(wall, mid.vin_n, mid.vin_t);
    printf("%s, theta = 45 deg: contact-point ratio %.4f (direct integration %.4f)\n",
           wall ? "grain-wall" : "grain-grain", mid.cp_ratio, ref.cp_ratio);
    CHECK(mid.ok && mid.cp_ratio < -0.05, "no reversal of the contact point at 45 deg: %.4f",
          mid.cp_ratio);
}

int main(void)
{
    for (int wall = 1; wall >= 0; wall--) {
        sliding_case(wall, 70);
        sliding_case(wall, 80);
        sticking_case(wall, 10);
        sticking_case(wall, 35);
        sticking_case(wall, 55);
        reversal_case(wall);
    }
    return check_exit();
}
