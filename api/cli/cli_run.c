/* `granary run`: a scene through the engine into a result file, with a progress
 * display, optional saving of the settled packing (--save-packing) and starting
 * from a saved one (--packing). The observer given to the engine chains the
 * result writer's callbacks with the display and the packing save. */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifdef GRANARY_HAVE_MPI
#include <mpi.h>
#endif

#include "cli.h"
#include "cli_progress.h"
#include "cli_status.h"
#include "granary/result_file.h"
#include "granary/scene_json.h"
#include "granary/sim.h"
#include "granary/state_file.h"

typedef struct RunArgs {
    const char *scene_file, *output, *save_packing, *save_at, *packing;
    const char *status, *checkpoint; /* --status FILE, --checkpoint FILE */
    double checkpoint_every;         /* wall seconds between checkpoints */
    double progress_every;           /* wall seconds between progress reports, 0 = default */
    double live_every;               /* --live-copy-every S: wall seconds between live copies */
    int threads, quiet, no_pin;
    int sweep; /* steps per sweep, 0 the engine's default */
} RunArgs;

typedef struct RunCtx {
    GrObserver result;
    CliProgress progress;
    CliStatus status;
    GrResultWriter *writer;
    char result_copy[4096]; /* the .part file's copy at the last checkpoint */
    double last_ckpt;
    char live_copy[4096]; /* the .part file's latest copy for readers (--live-copy-every) */
    double last_live, live_wait;
    const GrScene *scene;
    const char *scene_json;
    const RunArgs *args;
    int save_stage;   /* index of the stage after which the packing is saved, -1 none */
    int save_pending; /* that stage ended: save at the next sync point */
    int saved;
    long last_step;
    double particle_steps; /* grains x steps, for the average rate */
    double wall_s;
} RunCtx;

static volatile sig_atomic_t interrupted = 0;

static void on_signal(int sig)
{
    interrupted = sig;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int usage(void)
{
    fprintf(stderr, "usage: granary run SCENE.json -o RESULT.h5 [--threads N] [--no-pin] "
                    "[--sweep K] [--save-packing FILE [--save-at STAGE]] [--packing FILE] "
                    "[--quiet] [--status FILE] [--progress-every S] [--live-copy-every S]\n"
                    "       [--checkpoint FILE [--checkpoint-every S]]\n");
    return CLI_USAGE;
}

static int parse_args(int argc, char **argv, RunArgs *a)
{
    memset(a, 0, sizeof *a);
    for (int i = 1; i < argc; i++) {
        const char *o = argv[i];
        int has_value = i + 1 < argc;
        if (strcmp(o, "-o") == 0 && has_value)
            a->output = argv[++i];
        else if (strcmp(o, "--threads") == 0 && has_value) {
            char *end;
            long n = strtol(argv[++i], &end, 10);
            if (*end || n < 0 || n > 4096) {
                fprintf(stderr, "granary run: --threads: '%s' is not a thread count\n", argv[i]);
                return 0;
            }
            a->threads = (int)n;
        } else if (strcmp(o, "--sweep") == 0 && has_value) {
            char *end;
            long n = strtol(argv[++i], &end, 10);
            if (*end || n < 1 || n > 8) {
                fprintf(stderr, "granary run: --sweep: '%s' is not a number of steps from 1 to 8\n",
                        argv[i]);
                return 0;
            }
            a->sweep = (int)n;
        } else if (strcmp(o, "--save-packing") == 0 && has_value)
            a->save_packing = argv[++i];
        else if (strcmp(o, "--save-at") == 0 && has_value)
            a->save_at = argv[++i];
        else if (strcmp(o, "--packing") == 0 && has_value)
            a->packing = argv[++i];
        else if (strcmp(o, "--status") == 0 && has_value)
            a->status = argv[++i];
        else if (strcmp(o, "--checkpoint") == 0 && has_value)
            a->checkpoint = argv[++i];
        else if (strcmp(o, "--checkpoint-every") == 0 && has_value) {
            char *end;
            double v = strtod(argv[++i], &end);
            if (*end || !(v > 0) || v > 1e9) {
                fprintf(stderr,
                        "granary run: --checkpoint-every: '%s' is not a number of seconds\n",
                        argv[i]);
                return 0;
            }
            a->checkpoint_every = v;
        } else if (strcmp(o, "--progress-every") == 0 && has_value) {
            char *end;
            double v = strtod(argv[++i], &end);
            if (*end || !(v >= 0.01) || v > 1e6) {
                fprintf(stderr,
                        "granary run: --progress-every: '%s' is not a number of seconds "
                        "from 0.01 on\n",
                        argv[i]);
                return 0;
            }
            a->progress_every = v;
        } else if (strcmp(o, "--live-copy-every") == 0 && has_value) {
            char *end;
            double v = strtod(argv[++i], &end);
            if (*end || !(v >= 0.1) || v > 1e9) {
                fprintf(stderr,
                        "granary run: --live-copy-every: '%s' is not a number of seconds "
                        "from 0.1 on\n",
                        argv[i]);
                return 0;
            }
            a->live_every = v;
        } else if (strcmp(o, "--quiet") == 0 || strcmp(o, "-q") == 0)
            a->quiet = 1;
        else if (strcmp(o, "--no-pin") == 0)
            a->no_pin = 1;
        else if (o[0] == '-' || a->scene_file) {
            fprintf(stderr, "granary run: unexpected argument '%s'\n", o);
            return 0;
        } else
            a->scene_file = o;
    }
    if (!a->scene_file || !a->output)
        return 0;
    if (a->checkpoint_every > 0 && !a->checkpoint) {
        fprintf(stderr, "granary run: --checkpoint-every needs --checkpoint\n");
        return 0;
    }
    if (a->checkpoint && a->save_packing) {
        fprintf(stderr, "granary run: --checkpoint and --save-packing cannot be combined\n");
        return 0;
    }
    if (a->checkpoint_every <= 0)
        a->checkpoint_every = 300;
    if (a->save_at && !a->save_packing) {
        fprintf(stderr, "granary run: --save-at needs --save-packing\n");
        return 0;
    }
    return 1;
}

/* The stage after which --save-packing saves: the one named by --save-at, or
 * the last settle stage before the first remove_plug. */
static int find_save_stage(const GrScene *s, const char *name)
{
    if (name) {
        for (int i = 0; i < s->nstages; i++)
            if (strcmp(s->stages[i].name, name) == 0)
                return i;
        return -1;
    }
    int settle = -1;
    for (int i = 0; i < s->nstages; i++) {
        if (s->stages[i].type == GR_STAGE_REMOVE_PLUG)
            return settle;
        if (s->stages[i].type == GR_STAGE_SETTLE)
            settle = i;
    }
    return -1;
}

static int save_packing(RunCtx *c, GrSim *sim, GrError *err)
{
    GrState state;
    if (gr_sim_save(sim, &state, err) != GR_OK)
        return 1;
    GrStatus st = gr_state_write(c->args->save_packing, &state, c->scene_json, err);
    gr_state_free(&state);
    if (st != GR_OK)
        return 1;
    c->saved = 1;
    c->save_pending = 0;
    if (!c->args->quiet) {
        cli_progress_end(&c->progress);
        fprintf(stderr, "saved packing after stage '%s' to %s\n",
                c->scene->stages[c->save_stage].name, c->args->save_packing);
    }
    return 0;
}

static int on_event(void *user, const GrStageEvent *ev, GrError *err)
{
    RunCtx *c = user;
    if (c->result.on_event(c->result.user, ev, err))
        return 1;
    if (ev->type == GR_EVENT_STAGE_END && ev->stage == c->save_stage && !c->saved)
        c->save_pending = 1;
    return 0;
}

static int on_series(void *user, const GrSeriesRecord *rec, GrError *err)
{
    RunCtx *c = user;
    return c->result.on_series(c->result.user, rec, err);
}

static int on_field(void *user, const GrFieldSnapshot *snap, GrError *err)
{
    RunCtx *c = user;
    return c->result.on_field(c->result.user, snap, err);
}

static int on_particles(void *user, const GrParticleSnapshot *snap, GrError *err)
{
    RunCtx *c = user;
    return c->result.on_particles(c->result.user, snap, err);
}

static int on_progress(void *user, const GrProgress *p, GrError *err)
{
    RunCtx *c = user;
    (void)err;
    c->particle_steps += (double)p->grains * (double)(p->step - c->last_step);
    c->last_step = p->step;
    cli_progress_show(&c->progress, p);
    cli_status_progress(&c->status, p);
    return interrupted; /* non-zero with err left GR_OK: GR_ERR_INTERRUPTED */
}

static int copy_file(const char *from, const char *to)
{
    FILE *in = fopen(from, "rb");
    if (!in)
        return -1;
    FILE *out = fopen(to, "wb");
    if (!out) {
        fclose(in);
        return -1;
    }
    char buf[1 << 16];
    size_t n;
    int ok = 1;
    while ((n = fread(buf, 1, sizeof buf, in)) > 0)
        if (fwrite(buf, 1, n, out) != n)
            ok = 0;
    if (ferror(in))
        ok = 0;
    fclose(in);
    if (fflush(out) != 0 || fsync(fileno(out)) != 0)
        ok = 0;
    if (fclose(out) != 0)
        ok = 0;
    return ok ? 0 : -1;
}

/* A checkpoint: the result file flushed and copied (a kill while HDF5 writes
 * can tear the live file; the copy is taken between two writes), then the
 * state written last, atomically. A failure is reported and the run goes on. */
static void write_checkpoint(RunCtx *c, GrSim *sim)
{
    GrError err = {0};
    char tmp[4200];
    char part[4200];
    c->last_ckpt = now_s();
    snprintf(part, sizeof part, "%s.part", c->args->output);
    snprintf(tmp, sizeof tmp, "%s.tmp", c->result_copy);
    if (gr_result_flush(c->writer, &err) != GR_OK || copy_file(part, tmp) != 0 ||
        rename(tmp, c->result_copy) != 0) {
        unlink(tmp);
        fprintf(stderr, "granary run: checkpoint: cannot copy the result file %s\n", part);
        return;
    }
    GrState st;
    if (gr_sim_save(sim, &st, &err) != GR_OK) {
        fprintf(stderr, "granary run: checkpoint: %s\n", err.message);
        return;
    }
    GrStatus s = gr_state_write(c->args->checkpoint, &st, c->scene_json, &err);
    gr_state_free(&st);
    if (s != GR_OK) {
        fprintf(stderr, "granary run: checkpoint: %s\n", err.message);
        return;
    }
    c->status.checkpoint_step = gr_sim_step_count(sim);
}

/* A copy of the result file as it stands, for readers of a running job (a
 * reader of the file HDF5 is writing could see it torn): taken between two
 * writes, renamed over the last. At most 5% of the run's time goes to them:
 * the next waits at least 20 times what this one took. */
static void write_live_copy(RunCtx *c)
{
    GrError err = {0};
    char tmp[4200], part[4200];
    double t0 = now_s();
    snprintf(part, sizeof part, "%s.part", c->args->output);
    snprintf(tmp, sizeof tmp, "%s.tmp", c->live_copy);
    if (gr_result_flush(c->writer, &err) != GR_OK || copy_file(part, tmp) != 0 ||
        rename(tmp, c->live_copy) != 0) {
        unlink(tmp);
        fprintf(stderr, "granary run: live copy: cannot copy the result file %s\n", part);
    }
    double t1 = now_s();
    c->last_live = t1;
    c->live_wait = fmax(c->args->live_every, 20.0 * (t1 - t0));
}

static int on_sync(void *user, GrSim *sim, GrError *err)
{
    RunCtx *c = user;
    if (c->args->live_every > 0 && !interrupted && now_s() - c->last_live >= c->live_wait)
        write_live_copy(c);
    if (c->args->checkpoint && !interrupted && now_s() - c->last_ckpt >= c->args->checkpoint_every)
        write_checkpoint(c, sim);
    /* The stage boundary after the chosen stage is a canonical point: a packing
     * saved here continues bit for bit. */
    if (c->save_pending && gr_sim_stage(sim) > c->save_stage)
        return save_packing(c, sim, err);
    return interrupted;
}

static void print_run_error(GrSim *sim, const GrError *err)
{
    int stage = gr_sim_stage(sim);
    const GrScene *s = gr_sim_scene(sim);
    const char *name = stage >= 0 && stage < s->nstages ? s->stages[stage].name : "end";
    /* The engine's messages usually say where already. */
    if (strncmp(err->message, "stage ", 6) == 0)
        fprintf(stderr, "error: %s (%s)\n", err->message, gr_status_name(err->code));
    else
        fprintf(stderr, "error: stage '%s', step %ld, t = %.6g s: %s (%s)\n", name,
                gr_sim_step_count(sim), gr_sim_time(sim), err->message, gr_status_name(err->code));
}

static void print_summary(RunCtx *c, const char *path, double wall, const GrSim *sim)
{
    GrResultSummary s;
    GrError err = {0};
    if (gr_result_summary(path, &s, &err) != GR_OK) {
        fprintf(stderr, "%s: %s\n", path, err.message);
        return;
    }
    printf("result: %s\n", path);
    if (isnan(s.discharge_time)) {
        printf("no discharge in this scene: no flow rate\n");
    } else {
        if (isnan(s.steady_rate))
            printf("steady flow rate Q     none: no initial plateau (the flow rises from the "
                   "start)\n");
        else
            printf("steady flow rate Q     %.6g grains/s (the initial plateau)\n", s.steady_rate);
        printf("Q / Q_Beverloo         %.4g (Q_B = %.6g grains/s)\n", s.steady_over_beverloo,
               s.beverloo_rate);
        printf("bulk density           %.6g kg/m3 (solid fraction %.4g, h0 %.5g m)\n",
               s.bulk_density, s.solid_fraction, s.fill_height);
        if (s.piston_mass > 0)
            printf("overweight             %.4g W_D = %.5g kg (W_D = %.5g kg)\n", s.overweight,
                   s.piston_mass, s.w_d);
        if (isnan(s.onset_height) && isnan(s.steady_rate))
            printf("onset height h'        none (no plateau to leave)\n");
        else if (isnan(s.onset_height))
            printf("onset height h'        none: the flow never leaves its plateau upwards\n");
        else
            printf("onset height h'        %.5g m\n", s.onset_height);
    }
    printf("particle-steps/s       %.4g\n", wall > 0 ? c->particle_steps / wall : 0.0);
    int asked = 0, threads = gr_sim_threads(sim, &asked);
    if (threads < asked)
        printf("threads                %d (%d asked: OpenMP granted %d)\n", threads, asked,
               threads);
    printf("wall time              %.1f s\n", wall);
    /* where the time went: what a user tuning the skin or the outputs looks at */
    double part[GR_PIPE_COUNT];
    gr_sim_pipe_seconds(sim, part);
    size_t mem = gr_sim_memory_bytes(sim);
    long ng = gr_sim_scene(sim)->grains.n + gr_sim_scene(sim)->fill.count;
    printf("engine memory          %.1f MB (%.0f bytes per grain)\n", (double)mem / 1e6,
           ng > 0 ? (double)mem / (double)ng : 0.0);
    printf("time per part          ");
    for (int k = 0; k < GR_PIPE_COUNT; k++) {
        if (k == GR_PIPE_WALLS)
            continue;
        printf("%s%s %.2f s", k ? ", " : "", gr_pipe_name(k), part[k]);
        if (k == GR_PIPE_FORCES) /* thread-seconds within the force pass */
            printf(" (walls %.2f s)", part[GR_PIPE_WALLS]);
    }
    printf("\n");
    GrRanksInfo ri = gr_sim_ranks(sim);
    if (ri.ranks > 1) {
        printf("ranks                  %d: rank 0 slabs %d-%d of %d, %ld cuts, exchange %ld ghosts "
               "%.0f bytes per step; faces at z =",
               ri.ranks, ri.slab0, ri.slab1 - 1, ri.slabs, ri.cuts, ri.ghosts, ri.exchange_bytes);
        for (int q = 0; q < ri.ranks - 1 && q < 63; q++)
            printf(" %.6g", ri.face_z[q]);
        printf(" m\n");
        printf("rank 0 communication   %.2f s in the steps' exchanges, %.2f s in %ld whole-store "
               "gathers (%.1f MB in), %.2f s in %ld gathers onto rank 0 (%.1f MB in)\n",
               ri.step_comm_s, ri.sync_s, ri.syncs, ri.sync_bytes / 1e6, ri.root_gather_s,
               ri.root_gathers, ri.root_gather_bytes / 1e6);
        printf("rank 0 rebuilds        holds %ld of %ld grains, received %ld from other ranks in "
               "%ld rebuilds, %.2f s in their reductions, exchanges and sorts\n",
               ri.held, ri.grains, ri.migrated, ri.cuts, ri.rebuild_s);
        printf("ranks' means           %.0f ghosts and %.0f bytes exchanged per step on rank 0; "
               "busy %.2f s on the busiest rank, %.2f s on the least busy\n",
               ri.mean_ghosts, ri.mean_exchange_bytes, ri.busy_max_s, ri.busy_min_s);
    }
    printf("sweeps                 %ld", gr_sim_sweep_count(sim));
    long over = gr_sim_sweep_overruns(sim);
    if (over)
        printf(" (%ld past the neighbour list's reach: single steps after it)", over);
    printf("\n");
}

/* A run that stopped keeps its file, marked failed or interrupted; only a
 * file that cannot be written is removed (gr_result_finish_failed). */
static void keep_failed(GrResultWriter *w, const GrRunError *e, const char *path)
{
    GrError ferr = {0};
    const char *what = gr_run_outcome_name(e->outcome);
    if (gr_result_finish_failed(w, e, &ferr) == GR_OK)
        fprintf(stderr, "partial result (%s) kept in %s: `granary info %s` shows it\n", what, path,
                path);
    else
        fprintf(stderr, "%s: the result file could not be written, removed: %s\n", path,
                ferr.message);
}

/* The engine, which takes the grains: the scene's grain arrays are freed on
 * return (before the first neighbour build when starting fresh), so the
 * packing is never held twice. */
static GrSim *make_sim(const RunArgs *a, GrScene *scene, void *comm, GrError *err)
{
    /* threads pinned one to a CPU unless asked not to (GrRunOptions) */
    GrRunOptions opt = {
        .threads = a->threads, .pin_threads = !a->no_pin, .sweep_steps = a->sweep, .comm = comm};
    if (!a->packing)
        return gr_sim_create_freeing(scene, &opt, err);
    GrState state;
    if (gr_state_read(a->packing, &state, err) != GR_OK)
        return NULL;
    GrSim *sim = gr_sim_restore(scene, &opt, &state, err);
    gr_state_free(&state);
    gr_scene_free(scene);
    return sim;
}

/* Under mpirun (OpenMPI's or a PMI launcher's environment) every rank runs
 * the scene with its share of the slabs; rank 0 writes the result and shows
 * the progress. Run directly, no MPI is started. */
typedef struct CliRanks {
    int rank, size, started;
    int abort; /* this rank failed alone (its result file): stop them all */
#ifdef GRANARY_HAVE_MPI
    MPI_Comm comm;
#endif
} CliRanks;

static int ranks_start(CliRanks *r, int *argc, char ***argv)
{
    memset(r, 0, sizeof *r);
    r->size = 1;
#ifdef GRANARY_HAVE_MPI
    if (!getenv("OMPI_COMM_WORLD_SIZE") && !getenv("PMI_SIZE") && !getenv("PMIX_RANK"))
        return 1;
    int provided = 0;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
        fprintf(stderr, "granary run: MPI could not be initialised\n");
        return 0;
    }
    r->started = 1;
    if (provided < MPI_THREAD_FUNNELED) {
        fprintf(stderr, "granary run: the MPI library does not support threads "
                        "(MPI_THREAD_FUNNELED)\n");
        return 0;
    }
    r->comm = MPI_COMM_WORLD;
    MPI_Comm_rank(r->comm, &r->rank);
    MPI_Comm_size(r->comm, &r->size);
#else
    (void)argc;
    (void)argv;
#endif
    return 1;
}

static void *ranks_comm(CliRanks *r)
{
#ifdef GRANARY_HAVE_MPI
    return r->size > 1 ? (void *)&r->comm : NULL;
#else
    (void)r;
    return NULL;
#endif
}

static int ranks_end(CliRanks *r, int rc)
{
#ifdef GRANARY_HAVE_MPI
    if (r->started) {
        if (r->abort && r->size > 1)
            MPI_Abort(MPI_COMM_WORLD, rc); /* the other ranks would wait for this one */
        MPI_Finalize();
    }
#else
    (void)r;
#endif
    return rc;
}

/* The run resumed from --checkpoint FILE when it exists: the state restored,
 * the result file put back to its copy taken with it and reopened past the
 * restored step. NULL to start afresh (no checkpoint, or one that cannot be
 * used: said on stderr and removed). */
static GrSim *resume(const RunArgs *a, RunCtx *c, GrScene *scene, CliRanks *ranks)
{
    /* every rank restores the state; rank 0 alone owns the result file */
    const int rank0 = ranks->rank == 0;
    if (access(a->checkpoint, F_OK) != 0)
        return NULL;
    GrError err = {0};
    GrState state;
    GrRunOptions opt = {.threads = a->threads,
                        .pin_threads = !a->no_pin,
                        .sweep_steps = a->sweep,
                        .comm = ranks_comm(ranks)};
    GrSim *sim = NULL;
    char part[4200], tmp[4300];
    snprintf(part, sizeof part, "%s.part", a->output);
    snprintf(tmp, sizeof tmp, "%s.tmp", part);
    if (gr_state_read(a->checkpoint, &state, &err) == GR_OK) {
        sim = gr_sim_restore(scene, &opt, &state, &err);
        gr_state_free(&state);
    }
    if (rank0 && sim && (copy_file(c->result_copy, tmp) != 0 || rename(tmp, part) != 0)) {
        unlink(tmp);
        gr_error_set(&err, GR_ERR_IO, NULL, "no usable copy of the result file (%s)",
                     c->result_copy);
        gr_sim_free(sim);
        sim = NULL;
    }
    if (rank0 && sim && !(c->writer = gr_result_resume(a->output, gr_sim_step_count(sim), &err))) {
        gr_sim_free(sim);
        sim = NULL;
    }
    if (!sim && ranks->size > 1) {
        /* the ranks must agree on resuming or starting afresh: stop them all */
        fprintf(stderr, "granary run: checkpoint %s unusable on rank %d (%s)\n", a->checkpoint,
                ranks->rank, err.message);
        ranks->abort = 1;
        return NULL;
    }
    if (!sim) {
        fprintf(stderr, "granary run: checkpoint %s unusable (%s): starting afresh\n",
                a->checkpoint, err.message);
        unlink(a->checkpoint);
        unlink(c->result_copy);
        return NULL;
    }
    c->status.checkpoint_step = gr_sim_step_count(sim);
    if (!a->quiet && rank0)
        fprintf(stderr, "resumed from %s at step %ld\n", a->checkpoint, gr_sim_step_count(sim));
    return sim;
}

static int run_ranked(int argc, char **argv, CliRanks *ranks);

int cli_run(int argc, char **argv)
{
    CliRanks ranks;
    if (!ranks_start(&ranks, &argc, &argv))
        return ranks_end(&ranks, CLI_FAILED);
    return ranks_end(&ranks, run_ranked(argc, argv, &ranks));
}

static int run_ranked(int argc, char **argv, CliRanks *ranks)
{
    const int rank0 = ranks->rank == 0;
    RunArgs a;
    if (!parse_args(argc, argv, &a))
        return usage();
    GrScene scene;
    char *text = NULL;
    size_t len = 0;
    int rc = cli_load_scene(a.scene_file, &scene, &text, &len);
    if (rc != CLI_OK)
        return rc;
    GrError err = {0};
    free(text);
    /* what the result stores as the scene that ran: the general form of the
     * scene as parsed (a grain file stays a reference) */
    char *general = gr_scene_to_json(&scene);
    if (!general) {
        fprintf(stderr, "%s: out of memory writing the expanded scene\n", a.scene_file);
        gr_scene_free(&scene);
        return CLI_USAGE;
    }
    RunCtx c = {0};
    c.scene = &scene;
    c.scene_json = general;
    c.args = &a;
    c.save_stage = -1;
    if (a.save_packing && (c.save_stage = find_save_stage(&scene, a.save_at)) < 0) {
        fprintf(stderr, "%s: --save-at: %s\n", a.scene_file,
                a.save_at ? "no stage of that name" : "no settle stage before remove_plug");
        free(general);
        gr_scene_free(&scene);
        return CLI_USAGE;
    }
    c.status.path = rank0 ? a.status : NULL; /* rank 0 tells how the run goes */
    c.status.checkpoint_step = -1;
    cli_status_starting(&c.status);
    if (a.checkpoint) {
        const char *dot = strrchr(a.output, '.');
        size_t stem = dot && strcmp(dot, ".h5") == 0 ? (size_t)(dot - a.output) : strlen(a.output);
        snprintf(c.result_copy, sizeof c.result_copy, "%.*s.ckpt.h5", (int)stem, a.output);
    }
    if (a.live_every > 0) {
        const char *dot = strrchr(a.output, '.');
        size_t stem = dot && strcmp(dot, ".h5") == 0 ? (size_t)(dot - a.output) : strlen(a.output);
        snprintf(c.live_copy, sizeof c.live_copy, "%.*s.live.h5", (int)stem, a.output);
    }
    GrSim *sim = a.checkpoint ? resume(&a, &c, &scene, ranks) : NULL;
    if (!sim && ranks->abort)
        return CLI_FAILED;
    GrResultWriter *w = c.writer;
    if (sim)
        goto run; /* resumed: the engine and the writer are there */
    /* The writer first: it reads the listed grains (their mean size), which
     * the engine then takes. It writes to a part file renamed at the end,
     * complete, failed or interrupted. */
    w = rank0 ? gr_result_create(a.output, &scene, general, &err) : NULL;
    if (rank0 && !w) {
        ranks->abort = 1;
        fprintf(stderr, "%s: %s\n", a.output, err.message);
        free(general);
        gr_scene_free(&scene);
        return CLI_FAILED;
    }
    sim = make_sim(&a, &scene, ranks_comm(ranks), &err);
    if (!sim && !rank0) {
        free(general);
        gr_scene_free(&scene);
        return CLI_FAILED;
    }
    if (!sim) {
        fprintf(stderr, "%s: %s%s%s\n", a.packing ? a.packing : a.scene_file, err.path,
                err.path[0] ? ": " : "", err.message);
        /* The file has the scene and parameters: kept, marked failed. */
        GrRunError fe = gr_run_error_of(NULL, err.code, &err);
        keep_failed(w, &fe, a.output);
        cli_status_final(&c.status, NULL, &fe);
        free(general);
        gr_scene_free(&scene);
        return err.code == GR_ERR_INVALID || err.code == GR_ERR_MISMATCH ? CLI_USAGE : CLI_FAILED;
    }
run:
    c.writer = w;
    c.last_ckpt = now_s();
    c.last_live = now_s();
    c.live_wait = a.live_every;
    if (w)
        c.result = gr_result_observer(w);
    c.last_step = gr_sim_step_count(sim);
    cli_progress_init(&c.progress, a.quiet || !rank0);
    /* the status file follows the progress reports: as often as asked */
    double every = a.progress_every > 0 ? a.progress_every : cli_progress_interval(&c.progress);
    GrObserver obs = {&c,          on_event, on_series, on_field,    on_particles,
                      on_progress, on_sync,  every,     &interrupted};

    struct sigaction sa = {0};
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    double t0 = now_s();
    GrStatus st = gr_sim_run(sim, &obs, &err);
    double wall = now_s() - t0;
    c.particle_steps +=
        (double)gr_sim_grain_count(sim) * (double)(gr_sim_step_count(sim) - c.last_step);
    cli_progress_end(&c.progress);
    if (!rank0) { /* rank 0 writes the result and says how the run went */
        gr_sim_free(sim);
        free(general);
        gr_scene_free(&scene);
        return st == GR_OK ? CLI_OK : CLI_FAILED;
    }
    /* A packing stage that ended the run has no later sync point. */
    if (st == GR_OK && c.save_pending && save_packing(&c, sim, &err) != 0)
        st = err.code ? err.code : GR_ERR_IO;
    if (st == GR_OK && a.save_packing && !c.saved)
        st = gr_error_set(&err, GR_ERR_STAGE, NULL, "stage '%s' never ended: no packing saved",
                          scene.stages[c.save_stage].name);
    if (st != GR_OK) {
        if (interrupted && st == GR_ERR_INTERRUPTED)
            gr_error_set(&err, st, NULL, "interrupted by %s",
                         interrupted == SIGINT ? "SIGINT" : "SIGTERM");
        print_run_error(sim, &err);
        GrRunError fe = gr_run_error_of(sim, st, &err);
        keep_failed(w, &fe, a.output);
        cli_status_final(&c.status, sim, &fe);
        rc = CLI_FAILED;
    } else if (gr_result_finish(w, &err) != GR_OK) {
        fprintf(stderr, "%s: %s\n", a.output, err.message);
        GrRunError fe = gr_run_error_of(sim, err.code ? err.code : GR_ERR_IO, &err);
        cli_status_final(&c.status, sim, &fe);
        rc = CLI_FAILED;
    } else {
        print_summary(&c, a.output, wall, sim);
        cli_status_final(&c.status, sim, NULL);
        rc = CLI_OK;
    }
    if (a.live_every > 0)
        unlink(c.live_copy); /* the file itself is final now */
    if (a.checkpoint && !(st == GR_ERR_INTERRUPTED && interrupted)) {
        /* the run ended (its file says how): nothing to resume from; an
         * interrupted one keeps its checkpoint for a later run to resume */
        unlink(a.checkpoint);
        unlink(c.result_copy);
    }
    gr_sim_free(sim);
    free(general);
    gr_scene_free(&scene);
    return rc;
}
