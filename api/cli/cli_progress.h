/* Progress display of `granary run` on stderr: a one-line bar redrawn in place
 * on a terminal, a plain line every ~10 s otherwise (logs, pipes), nothing when
 * quiet. */
#ifndef GRANARY_CLI_PROGRESS_H
#define GRANARY_CLI_PROGRESS_H

#include "granary/sim.h"

typedef enum { CLI_PROGRESS_QUIET, CLI_PROGRESS_BAR, CLI_PROGRESS_LINES } CliProgressMode;

typedef struct CliProgress {
    CliProgressMode mode;
    double last_line_s; /* wall time of the last plain line */
    int drawn;          /* a bar is on screen: end it with a newline */
} CliProgress;

void cli_progress_init(CliProgress *p, int quiet);
/* Interval (s) the engine should call on_progress at for this display. */
double cli_progress_interval(const CliProgress *p);
void cli_progress_show(CliProgress *p, const GrProgress *g);
/* Ends the bar line so that later messages start on a fresh line. */
void cli_progress_end(CliProgress *p);

#endif
