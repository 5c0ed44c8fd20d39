/* `granary info RESULT.h5`: the summary scalars of a result file, after a
 * FAILED or INTERRUPTED banner with the error, stage, step and time when the
 * run did not complete (exit 1 then, 0 otherwise). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "granary/result_file.h"

static void line(FILE *out, const char *key, double v, const char *unit)
{
    if (isnan(v))
        fprintf(out, "%-22s -\n", key);
    else
        fprintf(out, "%-22s %.6g%s%s\n", key, v, unit[0] ? " " : "", unit);
}

int cli_print_result_summary(const char *path, FILE *out)
{
    GrResultSummary s;
    GrError err = {0};
    if (gr_result_summary(path, &s, &err) != GR_OK) {
        fprintf(stderr, "%s: %s\n", path, err.message);
        return CLI_FAILED;
    }
    int failed = strcmp(s.status, "failed") == 0, stopped = strcmp(s.status, "interrupted") == 0;
    if (failed || stopped) {
        /* first and loud: nothing below is a complete result */
        fprintf(out, "%s: this run %s; the file holds what it measured until then\n",
                failed ? "FAILED" : "INTERRUPTED", failed ? "failed" : "was interrupted");
        fprintf(out, "%-22s %s (%s)\n", "error", s.error[0] ? s.error : "-",
                s.error_code[0] ? s.error_code : "-");
        if (s.error_stage_index < 0)
            fprintf(out, "%-22s - (before the first stage)\n", "error_stage");
        else
            fprintf(out, "%-22s %s (index %d)\n", "error_stage", s.error_stage,
                    s.error_stage_index);
        fprintf(out, "%-22s %ld (the last step completed)\n", "error_step", s.error_step);
        line(out, "error_time", s.error_time, "s");
    }
    fprintf(out, "%-22s %s\n", "status", s.status);
    fprintf(out, "%-22s %s\n", "engine_version", s.engine_version[0] ? s.engine_version : "-");
    if (s.grains >= 0)
        fprintf(out, "%-22s %ld\n", "grains", s.grains);
    else
        fprintf(out, "%-22s -\n", "grains");
    line(out, "fill_height", s.fill_height, "m");
    line(out, "bulk_density", s.bulk_density, "kg/m3");
    line(out, "solid_fraction", s.solid_fraction, "");
    line(out, "piston_mass", s.piston_mass, "kg");
    line(out, "w_d", s.w_d, "kg");
    line(out, "overweight", s.overweight, "W_D");
    line(out, "beverloo_rate", s.beverloo_rate, "grains/s");
    line(out, "steady_rate", s.steady_rate, "grains/s");
    line(out, "steady_over_beverloo", s.steady_over_beverloo, "");
    line(out, "onset_height", s.onset_height, "m");
    line(out, "discharge_time", s.discharge_time, "s");
    return failed || stopped ? CLI_FAILED : CLI_OK;
}

int cli_info(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: granary info RESULT.h5\n");
        return CLI_USAGE;
    }
    return cli_print_result_summary(argv[1], stdout);
}
