/* Free and forced discharge of a scaled silo (Ds = 12 d, D = 6 d: the paper's
 * Ds/D = 2, its material and time step) from one settled packing: the free flow
 * is steady and matches Beverloo with the measured bulk density; an overweight
 * laid on the same packing makes the flow rise late in the discharge (Madrid et
 * al.). The packing is poured once, saved, and restored into the two discharge
 * scenes, which differ only in their later stages and in the piston mass. One
 * thread: the scene is below the engine's parallel threshold anyway. */
#include "check.h"
#include "physics_util.h"

#define DS 0.012
#define D_ORIFICE 0.006
#define COUNT 2600     /* column ~3.3 D tall: room for an early and a late window above h = D */
#define W_OVER_WD 35.0 /* one of the paper's overweights */

/* stages after the shared fill + settle */
#define STAGES_PACK ""
#define STAGES_FREE                                                                                \
    ", {\"type\": \"remove_plug\", \"wall\": \"base\"},"                                           \
    " {\"type\": \"discharge\", \"grains_left\": 260, \"stall_time\": 0.2, \"max_time\": 3}"
#define STAGES_FORCED                                                                              \
    ", {\"type\": \"add_piston\", \"wall\": \"piston\", \"gap\": 0.0002},"                         \
    " {\"name\": \"load\", \"type\": \"settle\", \"ke_per_grain\": 5e-12, \"max_time\": 1},"       \
    " {\"type\": \"remove_plug\", \"wall\": \"base\"},"                                            \
    " {\"type\": \"discharge\", \"grains_left\": 260, \"stall_time\": 0.2, \"max_time\": 3}"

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
    double q_early;    /* mean Q while the column is 2.0..2.8 D tall */
    double q_late;     /* mean Q while the column is 1.0..1.5 D tall */
    double q_beverloo; /* grains/s from the measured bulk density */
    double bulk_density;
    long discharged;
    int ok;
} Flow;

/* Mean of q over the samples whose column height h lies in [lo, hi]. */
static double mean_q(const double *h, const double *q, long n, double lo, double hi)
{
    double s = 0;
    long k = 0;
    for (long i = 0; i < n; i++)
        if (h[i] >= lo && h[i] <= hi) {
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
    GrSim *sim = gr_sim_restore(&scene, &(GrRunOptions){.threads = 1}, packing, &err);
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
               *q = malloc(n * sizeof *q), *h = malloc(n * sizeof *h);
        long d0 = rec.rec[i0].discharged, dn = rec.rec[rec.n - 1].discharged - d0;
        for (long i = 0; i < n; i++) {
            t[i] = rec.rec[i0 + i].time;
            dis[i] = (double)(rec.rec[i0 + i].discharged - d0);
            /* column height from the grains left at the packing's solid fraction */
            h[i] =
                gr_column_height((double)rec.rec[i0 + i].grains_in_silo,
                                 M_PI / 6 * PU_D * PU_D * PU_D, rec.packing.solid_fraction, DS / 2);
        }
        out.discharged = dn;
        out.q_steady = gr_flow_steady_rate(t, dis, n, 0.2, 0.8);
        /* a window of ~1/10 of the discharge duration smooths the grain-by-grain
         * noise without blurring the late rise */
        double window = n > 1 ? (t[n - 1] - t[0]) / 10 : 0.01;
        gr_flow_rate_series(t, dis, n, window, q);
        /* Windows by column height, not by time, so that free and forced runs
         * compare at the same fill: the free rate is height-independent while
         * h > D (below it the orifice region starves and Q falls) */
        out.q_early = mean_q(h, q, n, 2.0 * D_ORIFICE, 2.8 * D_ORIFICE);
        out.q_late = mean_q(h, q, n, 1.0 * D_ORIFICE, 1.5 * D_ORIFICE);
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
        free(h);
    }
    pu_rec_free(&rec);
    gr_sim_free(sim);
    gr_scene_free(&scene);
    return out;
}

int main(void)
{
    setvbuf(stdout, NULL, _IOLBF, 0); /* progress of a long test shows as it runs */
    /* 1. pour and settle once */
    char *json = silo_json(0.01, STAGES_PACK);
    PuSim *p = pu_sim_new(json, 1);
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
        /* down to grains_left = 10% (a flat base keeps a dead heap anyway) */
        CHECK(free_flow.discharged >= 0.85 * COUNT, "free discharge emptied only %ld of %d grains",
              free_flow.discharged, COUNT);
        /* Beverloo with C = 0.58 and k = 1.5 is an empirical fit with about 10%
         * scatter across experiments (C 0.55-0.65); 15% as asked. */
        CHECK_REL(free_flow.q_steady, free_flow.q_beverloo, 0.15,
                  "free steady Q vs Beverloo (grains/s)");
        /* a free discharge keeps its rate while h > D (Beverloo's premise) */
        double r = free_flow.q_late / free_flow.q_early;
        CHECK(r > 0.85 && r < 1.15, "free discharge late/early Q = %.3f not flat", r);
    }

    /* 3. forced: the same packing under W = 35 W_D, W_D = 2 pi Rs^3 rho_b */
    double rs = DS / 2, wd = 2 * M_PI * rs * rs * rs * pk.bulk_density;
    printf("forced discharge, W = %g W_D (W_D = %.4g kg)\n", W_OVER_WD, wd);
    Flow forced = discharge(&packing, W_OVER_WD * wd, STAGES_FORCED);
    CHECK(forced.ok, "forced discharge failed");
    if (forced.ok && free_flow.ok) {
        /* Madrid et al.: under an overweight the flow rises late in the
         * discharge, above the free rate at the same column height. The paper's
         * onset h' of 35 W_D is a few Ds, above this 1.7 Ds column, so here the
         * forced flow is already above Beverloo when the early window starts
         * (the paper's initial Beverloo phase needs h > h', i.e. a silo too big
         * for a test); what must hold is the raised and still rising late flow. */
        printf("  forced / free: early %.3f, late %.3f\n", forced.q_early / free_flow.q_early,
               forced.q_late / free_flow.q_late);
        CHECK(forced.q_late > 1.15 * free_flow.q_late,
              "forced late Q %.1f not clearly above the free late Q %.1f", forced.q_late,
              free_flow.q_late);
        double r = forced.q_late / forced.q_early;
        CHECK(r > 1.0, "forced discharge late/early Q = %.3f: the flow does not rise", r);
    }
    gr_state_free(&packing);
    return check_exit();
}
