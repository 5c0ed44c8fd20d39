/* The stage machine: fill, settle, lay the piston, remove the plug,
 * discharge, run; each with its stop condition, the observer's records and
 * the sync points where a checkpoint continues bit for bit.
 *
 * A sync point is a forced neighbour rebuild between two steps: after it the
 * grain order, lists and histories depend only on the state, not on the
 * history of rebuilds, so a state saved there and restored continues exactly
 * like the run that saved it. Sync points come at every stage boundary
 * (before the stage's action, so a packing saved there can serve a sweep over
 * piston weights) and every numerics.sync_every steps. */
#include <math.h>
#include <string.h>

#include "sim_internal.h"

const char *gr_stage_label(const GrSim *sim)
{
    int k = sim->run.stage;
    if (k < 0 || k >= sim->scene.nstages)
        return "end";
    return sim->scene.stages[k].name;
}

GrStatus gr_observer_said(int rc, GrError *err)
{
    if (!rc)
        return GR_OK;
    if (err && err->code != GR_OK)
        return err->code;
    return gr_error_set(err, GR_ERR_INTERRUPTED, NULL, "the run was stopped by its observer");
}

static GrStatus emit_event(GrSim *sim, const GrObserver *obs, GrEventType type, const char *reason,
                           GrError *err)
{
    if (!obs || !obs->on_event)
        return GR_OK;
    GrStatus fs = gr_kick_flush(sim, err);
    if (fs != GR_OK)
        return fs;
    int k = sim->run.stage;
    const GrStage *st = k < sim->scene.nstages ? &sim->scene.stages[k] : NULL;
    GrStageEvent ev = {.type = type,
                       .stage = k,
                       .name = st ? st->name : "end",
                       .stage_type = st ? st->type : GR_STAGE_RUN,
                       .step = sim->run.step,
                       .time = sim->run.time,
                       .reason = reason,
                       .packing = NULL};
    if (type == GR_EVENT_STAGE_BEGIN && st && st->type == GR_STAGE_DISCHARGE &&
        sim->run.have_packing)
        ev.packing = &sim->run.packing;
    gr_error_clear(err);
    return gr_observer_said(obs->on_event(obs->user, &ev, err), err);
}

static GrStatus sync_point(GrSim *sim, const GrObserver *obs, GrError *err)
{
    /* a saved state holds whole steps */
    GrStatus st = gr_kick_flush(sim, err);
    if (st != GR_OK)
        return st;
    st = gr_neigh_rebuild(sim, err);
    if (st == GR_OK) /* (on several ranks the rebuild moved grains) */
        st = gr_domain_sync(sim, err);
    if (st != GR_OK)
        return st;
    sim->run.last_sync_step = sim->run.step;
    if (!obs || !obs->on_sync)
        return GR_OK;
    gr_error_clear(err);
    return gr_observer_said(obs->on_sync(obs->user, sim, err), err);
}

static GrStatus series_sample(GrSim *sim, const GrObserver *obs, GrError *err)
{
    if (!obs || !obs->on_series)
        return GR_OK;
    /* a record of sums: reduced over the ranks, no gather */
    GrStatus fs = gr_kick_flush_own(sim, err);
    if (fs != GR_OK)
        return fs;
    const GrSiloInfo *si = &sim->silo;
    /* wall_force is the grains' force on the wall: the base is pushed down */
    double push = sim->base_wall >= 0 ? -sim->wall_force[sim->base_wall][2] : 0.0;
    /* the paper's bottom pressure: the grains' force on the base over the
     * silo's whole cross-section pi Rs^2 (the orifice included) */
    double area = M_PI * si->silo_radius * si->silo_radius;
    long in_silo;
    long active = gr_domain_count_grains(sim, &in_silo);
    GrSeriesRecord r = {
        .step = sim->run.step,
        .time = sim->run.time,
        .stage = sim->run.stage,
        .grains = active,
        .grains_in_silo = in_silo,
        .discharged = sim->run.discharged,
        .kinetic_energy = gr_energy_kinetic(sim),
        .bottom_force = push,
        .bottom_pressure = area > 0 ? push / area : 0.0,
        .piston_z = sim->piston.active ? sim->piston.z : NAN,
        .piston_v = sim->piston.active ? sim->piston.v : NAN,
        .piston_force = sim->piston.active ? sim->piston.f : NAN,
        .max_overlap = si->grain_diameter > 0 ? sim->run.max_overlap_acc / si->grain_diameter : 0.0,
        .contacts = sim->contacts};
    sim->run.max_overlap_acc = 0.0;
    gr_error_clear(err);
    return gr_observer_said(obs->on_series(obs->user, &r, err), err);
}

/* The packing, measured once: at the first of add_piston, remove_plug and
 * discharge to begin, i.e. on the settled grains before anything loads or
 * opens them. Every child of a sweep over W measures the same restored state,
 * so they share rho_b, W_D and Q_B to the bit. */
static void measure_packing_once(GrSim *sim)
{
    GrRun *run = &sim->run;
    if (run->have_packing)
        return;
    run->packing = gr_packing_measure(sim);
    run->have_packing = 1;
}

/* Stage actions at the beginning of a stage. Returns 1 for an instant stage. */
static GrStatus begin_stage(GrSim *sim, const GrObserver *obs, int *instant, GrError *err)
{
    GrStatus fs = gr_kick_flush(sim, err);
    if (fs != GR_OK)
        return fs;
    GrRun *run = &sim->run;
    const GrStage *st = &sim->scene.stages[run->stage];
    run->stage_begun = 1;
    run->stage_t0 = run->time;
    gr_energy_reset(sim); /* the guard's reference: the state the stage starts from */
    run->energy_stale = 0;
    *instant = 0;
    switch (st->type) {
    case GR_STAGE_ADD_PISTON: {
        measure_packing_once(sim);
        GrStatus ls = gr_piston_lay(sim, st, err);
        if (ls != GR_OK)
            return ls;
        const double mass = sim->piston.mass;
        sim->force_rebuild = 1;
        run->packing.piston_mass = mass;
        run->packing.overweight = run->packing.w_d > 0.0 ? mass / run->packing.w_d : 0.0;
        *instant = 1;
        break;
    }
    case GR_STAGE_REMOVE_PLUG:
        measure_packing_once(sim);
        sim->plugged[st->wall] = 0;
        sim->force_rebuild = 1;
        *instant = 1;
        break;
    case GR_STAGE_DISCHARGE:
        measure_packing_once(sim);
        run->grains_at_start = gr_grains_in_silo(sim);
        run->last_exit_time = run->time;
        if (sim->silo.has_silo && sim->scene.outputs.bin_size > 0) {
            double b = sim->scene.outputs.bin_size;
            run->fields_nr = (long)ceil(sim->silo.silo_radius / b - 1e-9);
            double top = run->packing.fill_height;
            if (sim->piston.active)
                top = fmax(top, sim->piston.z - sim->silo.base_z);
            run->fields_nz = (long)ceil(top / b) + 2;
            run->fields_z0 = sim->silo.base_z;
        }
        break;
    case GR_STAGE_SETTLE:
        run->settle_ke0 = gr_energy_kinetic(sim);
        break;
    default:
        break;
    }
    GrStatus s = emit_event(sim, obs, GR_EVENT_STAGE_BEGIN, NULL, err);
    if (s != GR_OK)
        return s;
    if (*instant)
        return emit_event(sim, obs, GR_EVENT_STAGE_END, "instant", err);
    return GR_OK;
}

/* Every how many steps a stage tests its condition on the state (0: only its
 * clock; -1: a stage that runs no steps). The sweeps' forecast (sweep_room)
 * keeps to the same schedule. */
static long check_period(const GrStage *st)
{
    switch (st->type) {
    case GR_STAGE_FILL:
        return 50;
    case GR_STAGE_SETTLE:
        return 100;
    case GR_STAGE_DISCHARGE:
        return 20;
    case GR_STAGE_RUN:
        return 100; /* the energy guard's; the stage itself ends on its clock */
    default:
        return -1;
    }
}

/* Every how many steps the energy guard looks (a multiple of every stage's
 * check period, so that it adds no reads of the state of its own). */
#define ENERGY_PERIOD 100

/* The energy guard at a stage check: every ENERGY_PERIOD steps, a new
 * reference after anything that added energy (and while the piston's weight
 * still ramps up), else the check. It flushes the pending kick itself. */
static GrStatus energy_guard(GrSim *sim, GrError *err)
{
    GrRun *run = &sim->run;
    if (run->step % ENERGY_PERIOD != 0)
        return GR_OK;
    GrStatus fs = gr_kick_flush_own(sim, err); /* (its sums reduce over the ranks) */
    if (fs != GR_OK)
        return fs;
    int ramping = sim->piston.active && gr_piston_weight_factor(sim, run->time) < 1.0;
    if (run->energy_stale || ramping) {
        gr_energy_reset(sim);
        run->energy_stale = 0;
        return GR_OK;
    }
    return gr_energy_check(sim, err);
}

/* How long the brake may take before the run gives up waiting (s): it brings
 * the piston to rest in a few GR_PISTON_BRAKE_TIME. */
#define PISTON_REST_MAX_TIME 0.5

/* Whether the stage has run for `limit` seconds at clock t. */
static int time_up(const GrSim *sim, double limit, double t)
{
    return t - sim->run.stage_t0 >= limit - 0.5 * sim->dt;
}

static const char *stage_condition(GrSim *sim, int *timeout, GrError *err, GrStatus *fail);

/* The stage's stop condition; NULL while it goes on. A stage that ends is
 * checked against the energy guard first, wherever its clock stopped it. */
static const char *stage_check(GrSim *sim, int *timeout, GrError *err, GrStatus *fail)
{
    const char *why = stage_condition(sim, timeout, err, fail);
    if (!why || *fail != GR_OK || strcmp(why, "instant") == 0)
        return why;
    GrStatus s = gr_kick_flush(sim, err);
    if (s == GR_OK && !sim->run.energy_stale)
        s = gr_energy_check(sim, err);
    if (s != GR_OK) {
        *fail = s;
        *timeout = 0;
        return "error";
    }
    return why;
}

static const char *stage_condition(GrSim *sim, int *timeout, GrError *err, GrStatus *fail)
{
    GrRun *run = &sim->run;
    const GrStage *st = &sim->scene.stages[run->stage];
    const int due = check_period(st) > 0 && run->step % check_period(st) == 0;
    *timeout = 0;
    *fail = GR_OK;
    switch (st->type) {
    case GR_STAGE_FILL:
        if (due) {
            int any = 0;
            GrStatus s = gr_kick_flush(sim, err);
            if (s == GR_OK)
                s = energy_guard(sim, err);
            if (s == GR_OK)
                s = gr_fill_step(sim, &any, err);
            if (s != GR_OK) {
                *fail = s;
                return "error";
            }
            if (any)
                run->energy_stale = 1; /* the batch brought its own energy */
            if (!any && gr_fill_done(sim))
                return "condition";
        }
        break;
    case GR_STAGE_SETTLE:
        if (due) {
            /* counts and sums: reduced over the ranks, no gather */
            GrStatus fs = gr_kick_flush_own(sim, err);
            if (fs == GR_OK)
                fs = energy_guard(sim, err);
            if (fs != GR_OK) {
                *fail = fs;
                return "error";
            }
            long n = gr_domain_count_grains(sim, NULL);
            double ke = gr_energy_kinetic(sim);
            const GrPiston *p = &sim->piston;
            int piston_ok = 1;
            if (p->active) {
                ke += gr_piston_kinetic_energy(sim);
                /* not settled before the piston rests on the grains with its full
                 * weight (the ramp over) and carries it within 2% */
                piston_ok = gr_piston_carries_weight(sim, run->time);
            }
            run->settle_ke = n ? ke / (double)n : 0.0;
            if (piston_ok && (n == 0 || ke / (double)n < st->ke_per_grain))
                return "condition";
        }
        break;
    case GR_STAGE_DISCHARGE:
        if (due) {
            GrStatus fs = energy_guard(sim, err);
            if (fs != GR_OK) {
                *fail = fs;
                return "error";
            }
            /* counted over the ranks' own grains: no sync */
            long in;
            gr_domain_count_grains(sim, &in);
            run->in_silo = in;
            if (in <= st->grains_left)
                return "condition";
            if (run->rest_t0 < 0.0 && gr_piston_landed(sim)) {
                /* the piston is down on the last layer, or thrown back up by
                 * what is left (while the column flows it only ever comes
                 * down): landing and bouncing unbraked, a heavy piston
                 * crushes the few grains under it past what the contact law
                 * describes (114 W_D on a 12 d silo, bouncing on its last
                 * 300 grains at 0.1 m/s, drove one through the plate) */
                run->rest_t0 = run->time;
                gr_piston_brake_on(sim);
            }
            if (run->rest_t0 >= 0.0) {
                /* the flow has stopped, or the piston is down on the last
                 * layer: wait for the braked piston to rest on what is left,
                 * carrying its weight */
                if (gr_piston_at_rest(sim))
                    return "piston_rest";
                if (run->time - run->rest_t0 > PISTON_REST_MAX_TIME)
                    return "stall";
                break;
            }
            if (st->stall_time > 0 && run->time - run->stage_t0 > st->stall_time) {
                /* a flat base keeps a residual heap that only trickles: the
                 * flow has ended when the last stall_time saw fewer than
                 * 1 + 0.5% of the starting grains leave */
                double since = run->time - st->stall_time;
                long lo = 0, hi = sim->nexits;
                while (lo < hi) {
                    long mid = lo + (hi - lo) / 2;
                    if (sim->exit_time[mid] <= since)
                        lo = mid + 1;
                    else
                        hi = mid;
                }
                long recent = sim->nexits - lo;
                if ((double)recent < 1.0 + 0.005 * (double)run->grains_at_start) {
                    if (!sim->piston.active)
                        return "stall";
                    /* A rigid piston on the last few grains bounces for a
                     * long time: the contacts' damping is set for a grain's
                     * mass, and against the piston's it is sqrt(m/M) as
                     * strong. The flow is over, so a brake brings it to rest
                     * and the run ends with the piston carrying its weight. */
                    run->rest_t0 = run->time;
                    gr_piston_brake_on(sim);
                }
            }
        }
        break;
    case GR_STAGE_RUN:
        if (due) {
            GrStatus fs = energy_guard(sim, err);
            if (fs != GR_OK) {
                *fail = fs;
                return "error";
            }
        }
        if (time_up(sim, st->max_time, run->time))
            return "condition";
        break;
    default:
        return "instant";
    }
    if (st->max_time > 0 && time_up(sim, st->max_time, run->time)) {
        *timeout = 1;
        return "max_time";
    }
    return NULL;
}

static double stage_fraction(const GrSim *sim)
{
    const GrRun *run = &sim->run;
    if (run->stage >= sim->scene.nstages)
        return 1.0;
    const GrStage *st = &sim->scene.stages[run->stage];
    double f = 0.0;
    double tf = st->max_time > 0 ? (run->time - run->stage_t0) / st->max_time : 0.0;
    switch (st->type) {
    case GR_STAGE_FILL:
        f = sim->scene.fill.count ? (double)run->inserted / (double)sim->scene.fill.count : 1.0;
        break;
    case GR_STAGE_SETTLE:
        if (run->settle_ke0 > st->ke_per_grain && run->settle_ke > 0) {
            long n = sim->s.n > 0 ? sim->s.n : 1;
            double k0 = run->settle_ke0 / (double)n;
            f = log(k0 / run->settle_ke) / log(k0 / st->ke_per_grain);
        }
        break;
    case GR_STAGE_DISCHARGE:
        if (run->grains_at_start > 0)
            f = 1.0 - (double)(run->in_silo - st->grains_left) /
                          (double)(run->grains_at_start - st->grains_left);
        break;
    default:
        f = tf;
    }
    if (tf > f)
        f = tf;
    return f < 0 ? 0 : (f > 1 ? 1 : f);
}

/* Rough weights of the stages in wall time, for the run's overall fraction. */
static double stage_weight(GrStageType t)
{
    switch (t) {
    case GR_STAGE_FILL:
        return 3.0;
    case GR_STAGE_SETTLE:
        return 2.0;
    case GR_STAGE_DISCHARGE:
        return 5.0;
    case GR_STAGE_RUN:
        return 3.0;
    default:
        return 0.0;
    }
}

typedef struct ProgressClock {
    double t_start, t_last;
    double psteps_last;
    double psteps_start;
} ProgressClock;

static GrStatus progress(GrSim *sim, const GrObserver *obs, ProgressClock *pc, int final,
                         GrError *err)
{
    if (!obs || !obs->on_progress)
        return GR_OK;
    double now = gr_wall_seconds();
    double interval = obs->progress_interval_s > 0 ? obs->progress_interval_s : 1.0;
    /* rank 0's clock decides for every rank (its answer is broadcast) */
    if (!gr_domain_bcast_int(sim, final || now - pc->t_last >= interval))
        return GR_OK;
    /* the observer may look at the grains: whole steps (on several ranks
     * the record is reduced and the store not gathered; on_sync sees it
     * whole) */
    GrStatus fs = gr_kick_flush_own(sim, err);
    if (fs != GR_OK)
        return fs;
    double total = 0, done = 0;
    for (int k = 0; k < sim->scene.nstages; k++) {
        double w = stage_weight(sim->scene.stages[k].type);
        total += w;
        if (k < sim->run.stage)
            done += w;
        else if (k == sim->run.stage)
            done += w * stage_fraction(sim);
    }
    long in_silo;
    gr_domain_count_grains(sim, &in_silo);
    double frac = total > 0 ? done / total : 1.0;
    if (final)
        frac = 1.0;
    double wall = now - pc->t_start;
    double rate =
        now > pc->t_last ? (sim->run.particle_steps - pc->psteps_last) / (now - pc->t_last) : 0.0;
    /* the last report gives the whole run's mean, not its last few steps' */
    if (final && now > pc->t_start)
        rate = (sim->run.particle_steps - pc->psteps_start) / (now - pc->t_start);
    GrProgress p = {.stage = sim->run.stage,
                    .stage_name = gr_stage_label(sim),
                    .nstages = sim->scene.nstages,
                    .stage_fraction = stage_fraction(sim),
                    .fraction = frac,
                    .step = sim->run.step,
                    .time = sim->run.time,
                    .grains = sim->s.n,
                    .grains_in_silo = in_silo,
                    .particle_steps_per_s = rate,
                    .eta_s = frac > 0.01 && !final ? wall * (1.0 - frac) / frac : (final ? 0 : -1),
                    .wall_s = wall,
                    .stage_seconds = sim->pipe_s};
    pc->t_last = now;
    pc->psteps_last = sim->run.particle_steps;
    gr_error_clear(err);
    return gr_observer_said(obs->on_progress(obs->user, &p, err), err);
}

static GrStatus run_stages(GrSim *sim, const GrObserver *obs, long limit, GrError *err);

/* Whether stage_check reads the state, or ends the stage, after the step
 * that ends at clock t with this step count. */
static int stage_reads(const GrSim *sim, const GrStage *st, long step, double t)
{
    const long period = check_period(st);
    if (period < 0 || (period > 0 && step % period == 0))
        return 1;
    if (st->type == GR_STAGE_RUN && time_up(sim, st->max_time, t))
        return 1;
    return st->max_time > 0 && time_up(sim, st->max_time, t);
}

/* Up to k steps in one sweep (gr_sweep runs a single step when k < 2 or the
 * sweep cannot start), counted into the run's particle-steps. */
static GrStatus run_steps(GrSim *sim, int k, int *ran, GrError *err)
{
    GrStatus s = gr_sweep(sim, k, ran, err);
    for (int j = 0; s == GR_OK && j < *ran; j++)
        sim->run.particle_steps += (double)sim->s.n; /* the sum a step at a time adds */
    return s;
}

/* How many of the next steps may run in one sweep (sweep.c): none of them but
 * the last may be followed by anything that reads the state (a sync point,
 * a series sample, particles, the stage's check), and none may need the
 * contact virial (a field snapshot). st: the stage, NULL past the last. */
static int sweep_room(const GrSim *sim, const GrStage *st, const GrObserver *obs, long limit,
                      long done, long sync_every)
{
    const GrRun *run = &sim->run;
    const GrOutputs *out = &sim->scene.outputs;
    int k = sim->sweep_off ? 1 : sim->sweep_steps;
    if (limit >= 0 && limit - done < k)
        k = (int)(limit - done);
    if (k < 2 || !st)
        return k < 1 ? 1 : k;
    if (out->series_interval <= 0)
        return 1;
    const int discharging = st->type == GR_STAGE_DISCHARGE;
    const int fields = discharging && out->field_every > 0 && obs && obs->on_field;
    const int particles = out->particles_every > 0 && (discharging || out->particles_all_stages);
    double t = run->time;
    for (int j = 1; j <= k; j++) {
        const long step = run->step + j;
        t += sim->dt; /* as the clock adds it */
        if (fields && step % out->field_every == 0)
            return j - 1 > 1 ? j - 1 : 1;
        if (j == k)
            break;
        if (step % sync_every == 0 || t >= run->next_series - 0.5 * sim->dt ||
            (particles && step % out->particles_every == 0) || stage_reads(sim, st, step, t))
            return j;
    }
    return k;
}

/* The run, and its state left whole: no kick pending for the caller. */
GrStatus gr_stages_run(GrSim *sim, const GrObserver *obs, long limit, GrError *err)
{
    GrPinned *pinned = gr_threads_pin(sim);
    GrStatus s = run_stages(sim, obs, limit, err);
    if (s == GR_OK)
        s = gr_kick_flush(sim, err);
    gr_threads_unpin(pinned);
    return s;
}

static GrStatus run_stages(GrSim *sim, const GrObserver *obs, long limit, GrError *err)
{
    GrRun *run = &sim->run;
    const GrOutputs *out = &sim->scene.outputs;
    ProgressClock pc = {gr_wall_seconds(), gr_wall_seconds(), run->particle_steps,
                        run->particle_steps};
    long done = 0;
    long sync_every = sim->scene.numerics.sync_every > 0 ? sim->scene.numerics.sync_every : 10000;
    GrStatus s;

    for (;;) {
        if (limit >= 0 && done >= limit)
            break;
        if (obs && obs->stop && *obs->stop)
            return gr_error_set(err, GR_ERR_INTERRUPTED, NULL, "the run was asked to stop");
        if (run->stage >= sim->scene.nstages) {
            if (limit < 0)
                break;
            int ran;
            s = run_steps(sim, sweep_room(sim, NULL, obs, limit, done, sync_every), &ran, err);
            if (s != GR_OK)
                return s;
            done += ran;
            continue;
        }
        if (!run->stage_begun) {
            s = sync_point(sim, obs, err);
            if (s != GR_OK)
                return s;
            int instant;
            s = begin_stage(sim, obs, &instant, err);
            if (s != GR_OK)
                return s;
            if (instant) {
                run->stage++;
                run->stage_begun = 0;
                continue;
            }
        } else if (run->step % sync_every == 0 && run->step != run->last_sync_step) {
            s = sync_point(sim, obs, err);
            if (s != GR_OK)
                return s;
        }

        const GrStage *st = &sim->scene.stages[run->stage];
        int discharging = st->type == GR_STAGE_DISCHARGE;
        int field_due = discharging && out->field_every > 0 &&
                        (run->step + 1) % out->field_every == 0 && obs && obs->on_field;
        sim->want_virial = field_due;

        int ran;
        s = run_steps(sim, field_due ? 1 : sweep_room(sim, st, obs, limit, done, sync_every), &ran,
                      err);
        if (s != GR_OK)
            return s;
        done += ran;
        const double t_out = gr_wall_seconds();

        if (out->series_interval <= 0 || run->time >= run->next_series - 0.5 * sim->dt) {
            s = series_sample(sim, obs, err);
            if (s != GR_OK)
                return s;
            if (out->series_interval > 0)
                while (run->next_series <= run->time + 0.5 * sim->dt)
                    run->next_series += out->series_interval;
        }
        if (field_due) {
            s = gr_fields_emit(sim, obs, err);
            if (s != GR_OK)
                return s;
        }
        if (out->particles_every > 0 && run->step % out->particles_every == 0 &&
            (discharging || out->particles_all_stages)) {
            s = gr_particles_emit(sim, obs, err);
            if (s != GR_OK)
                return s;
        }
        if ((run->step & ~63L) != ((run->step - ran) & ~63L)) { /* crossed a multiple of 64 */
            s = progress(sim, obs, &pc, 0, err);
            if (s != GR_OK)
                return s;
        }

        int timeout;
        GrStatus fail;
        const char *why = stage_check(sim, &timeout, err, &fail);
        if (fail != GR_OK)
            return fail;
        if (why) {
            if (timeout && st->timeout_is_error)
                return gr_error_set(err, GR_ERR_STAGE, NULL,
                                    "stage %s did not reach its stop condition within its "
                                    "max_time of %g s (t = %.6g s, step %ld)",
                                    st->name, st->max_time, run->time, run->step);
            s = emit_event(sim, obs, GR_EVENT_STAGE_END, why, err);
            if (s != GR_OK)
                return s;
            run->stage++;
            run->stage_begun = 0;
        }
        sim->pipe_s[GR_PIPE_OUTPUT] += gr_wall_seconds() - t_out;
    }
    if (run->stage >= sim->scene.nstages && limit < 0) {
        s = series_sample(sim, obs, err);
        if (s != GR_OK)
            return s;
        s = emit_event(sim, obs, GR_EVENT_RUN_END, "end", err);
        if (s != GR_OK)
            return s;
        s = progress(sim, obs, &pc, 1, err);
        if (s != GR_OK)
            return s;
    }
    return GR_OK;
}
