/* `granary info RESULT.h5`: the summary scalars of a result file. */
#include <math.h>
#include <stdio.h>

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
    fprintf(out, "%-22s %s\n", "status", s.complete ? "complete" : "incomplete");
    fprintf(out, "%-22s %s\n", "engine_version", s.engine_version[0] ? s.engine_version : "-");
    if (s.grains >= 0)
        fprintf(out, "%-22s %ld\n", "grains", s.grains);
    else
        fprintf(out, "%-22s -\n", "grains");
    line(out, "fill_height", s.fill_height, "m");
    line(out, "bulk_density", s.bulk_density, "kg/m3");
    line(out, "solid_fraction", s.solid_fraction, "");
    line(out, "piston_mass", s.piston_mass, "kg");
    line(out, "beverloo_rate", s.beverloo_rate, "grains/s");
    line(out, "steady_rate", s.steady_rate, "grains/s");
    line(out, "steady_over_beverloo", s.steady_over_beverloo, "");
    line(out, "onset_height", s.onset_height, "m");
    line(out, "discharge_time", s.discharge_time, "s");
    return CLI_OK;
}

int cli_info(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: granary info RESULT.h5\n");
        return CLI_USAGE;
    }
    return cli_print_result_summary(argv[1], stdout);
}
