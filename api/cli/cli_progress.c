/* Progress display (cli_progress.h). */
#include "cli_progress.h"

#include <stdio.h>
#include <unistd.h>

#define LINE_INTERVAL_S 10.0
enum { BAR_WIDTH = 24 };

void cli_progress_init(CliProgress *p, int quiet)
{
    p->mode = quiet                   ? CLI_PROGRESS_QUIET
              : isatty(STDERR_FILENO) ? CLI_PROGRESS_BAR
                                      : CLI_PROGRESS_LINES;
    p->last_line_s = -1e300;
    p->drawn = 0;
}

double cli_progress_interval(const CliProgress *p)
{
    return p->mode == CLI_PROGRESS_BAR ? 0.25 : 1.0;
}

/* "1h02m", "3m05s", "12s", or "?" when unknown. */
static void format_eta(double s, char *buf, size_t len)
{
    if (!(s >= 0.0)) {
        snprintf(buf, len, "?");
        return;
    }
    long t = (long)(s + 0.5);
    if (t >= 3600)
        snprintf(buf, len, "%ldh%02ldm", t / 3600, t % 3600 / 60);
    else if (t >= 60)
        snprintf(buf, len, "%ldm%02lds", t / 60, t % 60);
    else
        snprintf(buf, len, "%lds", t);
}

void cli_progress_show(CliProgress *p, const GrProgress *g)
{
    if (p->mode == CLI_PROGRESS_QUIET)
        return;
    double f = g->fraction < 0 ? 0 : g->fraction > 1 ? 1 : g->fraction;
    char eta[32];
    format_eta(g->eta_s, eta, sizeof eta);
    const char *name = g->stage_name ? g->stage_name : "";
    /* After the last stage the engine reports stage == nstages ("end"). */
    int stage = g->stage < g->nstages ? g->stage + 1 : g->nstages;
    if (p->mode == CLI_PROGRESS_BAR) {
        char bar[BAR_WIDTH + 1];
        int full = (int)(f * BAR_WIDTH + 0.5);
        for (int i = 0; i < BAR_WIDTH; i++)
            bar[i] = i < full ? '#' : '.';
        bar[BAR_WIDTH] = '\0';
        /* \r and erase-to-end-of-line redraw the same line in place. */
        fprintf(stderr,
                "\r%d/%d %-12s [%s] %5.1f%%  t=%.4f s  in silo %ld  %.3g p-steps/s  ETA %s\033[K",
                stage, g->nstages, name, bar, 100.0 * f, g->time, g->grains_in_silo,
                g->particle_steps_per_s, eta);
        fflush(stderr);
        p->drawn = 1;
        return;
    }
    if (g->wall_s - p->last_line_s < LINE_INTERVAL_S)
        return;
    p->last_line_s = g->wall_s;
    fprintf(stderr,
            "progress: stage %d/%d %s, %.1f%%, step %ld, t = %.4f s, %ld grains in silo, "
            "%.3g particle-steps/s, ETA %s\n",
            stage, g->nstages, name, 100.0 * f, g->step, g->time, g->grains_in_silo,
            g->particle_steps_per_s, eta);
}

void cli_progress_end(CliProgress *p)
{
    if (p->drawn)
        fputc('\n', stderr);
    p->drawn = 0;
}
