/* Free and forced discharge of a scaled silo (Ds = 16 d, D = 8 d, the paper's
 * material and time step) from one settled packing: the free flow is steady and
 * matches Beverloo with the measured bulk density; an overweight laid on the
 * same packing makes the flow rise late in the discharge (Madrid et al.). The
 * packing is poured once, saved, and restored into the two discharge scenes,
 * which differ only in their later stages and in the piston mass. */
#include "check.h"
#include "physics_util.h"

#define DS 0.016
#define D_ORIFICE 0.008
#define COUNT 4000
#define W_OVER_WD 35.0

/* stages after the shared fill + settle */
#define STAGES_PACK ""
#define STAGES_FREE                                                                                \
    ", {\"type\": \"remove_plug\", \"wall\": \"base\"},"                                           \
    " {\"type\": \"discharge\", \"grains_left\": 0, \"stall_time\": 0.3, \"max_time\": 3}"
#define STAGES_FORCED                                                                              \
    ", {\"type\": \"add_piston\", \"wall\": \"piston\", \"gap\": 0.0002},"                         \
    " {\"name\": \"load\", \"type\": \"settle\", \"ke_per_grain\": 5e-12, \"max_time\": 1},"       \
    " {\"type\": \"remove_plug\", \"wall\": \"base\"},"                                            \
    " {\"type\": \"discharge\", \"grains_left\": 0, \"stall_time\": 0.3, \"max_time\": 3}"

static char *silo_json(double piston_mass, const char *later_stages)
{
    double rs = DS / 2;
    return pu_printf(
        "{\"name\": \"discharge\", \"seed\": 3, \"gravity\": [0, 0, %g],"
        " \"materials\": {\"glass\": {\"youngs_modulus\": %g, \"poisson_ratio\": %g,"
        " \"density\": %g}},"
        " \"contacts\": [{\"between\": [\"glass\", \"glass\"], \"restitution\": 0.95,"
        " \"friction\": 0.5}],"
        " \"grains\": {\"fill\": {\"count\": %d, \"material\": \"glass\", \"diameter\": %g,"
        " \"region\": {\"center\": [0, 0], \"radius\": %g, \"z_min\": 0.0005, \"height\": 0.01},"
        " \"packing_fraction\": 0.3, \"velocity\": -0.5, \"follow_surface\": true}},"
        " \"walls\": [{\"name\": \"wall\", \"type\": \"cylinder\", \"material\": \"glass\","
        " \"center\": [0, 0], \"radius\": %g, \"z_min\": 0, \"z_max\": 0.2},"
        " {\"name\": \"base\", \"type\": \"base\", \"material\": \"glass\", \"center\": [0, 0],"
        " \"z\": 0, \"orifice_diameter\": %g, \"plugged\": true},"
        " {\"name\": \"piston\", \"type\": \"piston\", \"material\": \"glass\","
        " \"center\": [0, 0], \"radius\": %g, \"mass\": %.17g}],"
        " \"stages\": [{\"type\": \"fill\", \"max_time\": 5},"
        " {\"type\": \"settle\", \"ke_per_grain\": 5e-12, \"max_time\": 3}%s],"
        " \"outputs\": {\"series_interval\": 1e-3},"
        " \"numerics\": {\"dt\": 5e-6}}",
        -PU_G, PU_Y, PU_NU, PU_RHO, COUNT, PU_D, rs - 0.0002, rs, D_ORIFICE, rs - 0.0001,
        piston_mass, later_stages);
}

typedef struct Flow {
    double q_steady;   /* grains/s, fit over 20..80% of the discharge */
    double q_early;    /* mean Q over 10..35% discharged */
    double q_late;     /* mean Q over 60..80% discharged */
    double q_beverloo; /* grains/s from the measured bulk density */
    double bulk_density;
    long discharged;
    int ok;
} Flow;

static double mean_q(const double *frac, const double *q, long n, double lo, double hi)
{
    double s = 0;
    long k = 0;
    for (long i = 0; i < n; i++)
        if (frac[i] >= lo && frac[i] <= hi) {
            s += q[i];
            k++;
        }
    return k ? s / k : NAN;
}

/* Restores the saved packing into a scene with the given later stages and runs it. */
static Flow discharge(const GrState *packing, double piston_mass, const char *stages)
{
    Flow out = {0};
    char *json = silo_json(piston_mass, stages);
    GrScene scene;
    GrError err;
    GrStatus st = pu_parse(json, &scene, &err);
    free(json);
    if (st != GR_OK)
        return out;
    GrSim *sim = gr_sim_restore(&scene, &(GrRunOptions){.threads = 2}, packing, &err);
    if (!sim) {
        fprintf(stderr, "gr_sim_restore: %s: %s\n", gr_status_name(err.code), err.message);
        gr_scene_free(&scene);
        return out;
    }
    PuRecorder rec;
    pu_rec_init(&rec);
    if (pu_run(sim, &rec) == GR_OK && rec.have_packing && rec.discharge_begin_index >= 0) {
        long i0 = rec.discharge_begin_index, n = rec.n - i0;
        double *t = malloc(n * sizeof *t), *dis = malloc(n * sizeof *dis),
               *q = malloc(n * sizeof *q), *frac = malloc(n * sizeof *frac);
        long d0 = rec.rec[i0].discharged, dn = rec.rec[rec.n - 1].discharged - d0;
        for (long i = 0; i < n; i++) {
            t[i] = rec.rec[i0 + i].time;
            dis[i] = (double)(rec.rec[i0 + i].discharged - d0);
            frac[i] = dn > 0 ? dis[i] / dn : 0;
        }
        out.discharged = dn;
        out.q_steady = gr_flow_steady_rate(t, dis, n, 0.2, 0.8);
        /* a window of ~1/10 of the discharge duration smooths the grain-by-grain
         * noise without blurring the late rise */
        double window = n > 1 ? (t[n - 1] - t[0]) / 10 : 0.01;
        gr_flow_rate_series(t, dis, n, window, q);
        out.q_early = mean_q(frac, q, n, 0.10, 0.35);
        out.q_late = mean_q(frac, q, n, 0.60, 0.80);
        out.q_beverloo = rec.packing.beverloo_rate;
        out.bulk_density = rec.packing.bulk_density;
        out.ok = 1;
        printf("  W = %.4g kg: %ld grains out in %.3f s, rho_b %.1f kg/m3, h_fill %.4g m\n",
               piston_mass, dn, t[n - 1] - t[0], out.bulk_density, rec.packing.fill_height);
        printf("  Q steady %.1f /s, Beverloo %.1f /s, early %.1f, late %.1f, late/early %.3f\n",
               out.q_steady, out.q_beverloo, out.q_early, out.q_late, out.q_late / out.q_early);
        free(t);
        free(dis);
        free(q);
        free(frac);
    }
    pu_rec_free(&rec);
    gr_sim_free(sim);
    gr_scene_free(&scene);
    return out;
}

int main(void)
{
    /* 1. pour and settle once */
    char *json = silo_json(0.01, STAGES_PACK);
    PuSim *p = pu_sim_new(json, 2);
    free(json);
    CHECK(p != NULL, "packing scene rejected");
    if (!p)
        return check_exit();
    PuRecorder rec;
    pu_rec_init(&rec);
    GrStatus st = pu_run(p->sim, &rec);
    pu_rec_free(&rec);
    CHECK(st == GR_OK, "fill + settle failed: %s", gr_status_name(st));
    GrState packing = {0};
    GrError err;
    GrPackingInfo pk = gr_sim_packing_info(p->sim);
    if (st == GR_OK)
        st = gr_sim_save(p->sim, &packing, &err);
    CHECK(st == GR_OK, "gr_sim_save failed: %s", err.message);
    printf("packing: %ld grains, h = %.4g m, rho_b = %.1f kg/m3, poured and settled in %.3f s\n",
           pk.grains, pk.fill_height, pk.bulk_density, gr_sim_time(p->sim));
    pu_sim_free(p);
    if (st != GR_OK)
        return check_exit();

    /* 2. free discharge */
    printf("free discharge\n");
    Flow free_flow = discharge(&packing, 0.01, STAGES_FREE);
    CHECK(free_flow.ok, "free discharge failed");
    if (free_flow.ok) {
        CHECK(free_flow.discharged == COUNT, "free discharge emptied %ld of %d grains",
              free_flow.discharged, COUNT);
        /* Beverloo with C = 0.58 and k = 1.5 is an empirical fit with about 10%
         * scatter across experiments (C 0.55-0.65); 15% as asked. */
        CHECK_REL(free_flow.q_steady, free_flow.q_beverloo, 0.15,
                  "free steady Q vs Beverloo (grains/s)");
        /* a free discharge keeps its rate while h > D */
        double r = free_flow.q_late / free_flow.q_early;
        CHECK(r > 0.85 && r < 1.15, "free discharge late/early Q = %.3f not flat", r);
    }

    /* 3. forced: the same packing under W = 35 W_D, W_D = 2 pi Rs^3 rho_b */
    double rs = DS / 2, wd = 2 * M_PI * rs * rs * rs * pk.bulk_density;
    printf("forced discharge, W = %g W_D (W_D = %.4g kg)\n", W_OVER_WD, wd);
    Flow forced = discharge(&packing, W_OVER_WD * wd, STAGES_FORCED);
    CHECK(forced.ok, "forced discharge failed");
    if (forced.ok && free_flow.ok) {
        /* the paper: the initial flow follows Beverloo whatever W */
        CHECK_REL(forced.q_early, free_flow.q_early, 0.2, "forced early Q vs free early Q");
        double r = forced.q_late / forced.q_early;
        CHECK(r > 1.15, "forced discharge late/early Q = %.3f: no late rise", r);
    }
    gr_state_free(&packing);
    return check_exit();
}
