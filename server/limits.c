/* Cost estimates of a scene, so that one submission cannot occupy the machine
 * or the disk beyond what the operator allowed. The estimates are deliberately
 * simple upper bounds: each timed stage runs to its max_time; field and
 * particle snapshots are counted over the steps of the stages that record them. */
#include "limits.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static int instant(GrStageType t)
{
    return t == GR_STAGE_ADD_PISTON || t == GR_STAGE_REMOVE_PLUG;
}

int grd_scene_within_limits(const GrScene *sc, const GrdConfig *cfg, char *pointer, size_t plen,
                            char *detail, size_t dlen)
{
    long grains = sc->fill.count + sc->grains.n;
    if (grains > cfg->max_grains) {
        snprintf(pointer, plen, "%s", sc->fill.count > 0 ? "/fill/count" : "/grains");
        snprintf(detail, dlen, "the scene has %ld grains; this server allows at most %ld", grains,
                 cfg->max_grains);
        return -1;
    }
    double dt = sc->numerics.dt;
    double steps = 0, discharge_steps = 0;
    for (int i = 0; i < sc->nstages; i++) {
        const GrStage *st = &sc->stages[i];
        if (instant(st->type)) {
            continue;
        }
        if (!(st->max_time > 0)) {
            snprintf(pointer, plen, "/stages/%d/max_time", i);
            snprintf(detail, dlen,
                     "stage '%s' has no max_time, so its length cannot be bounded; set one",
                     st->name);
            return -1;
        }
        double s = st->max_time / dt;
        steps += s;
        if (st->type == GR_STAGE_DISCHARGE) {
            discharge_steps += s;
        }
    }
    if (!(steps <= (double)cfg->max_steps)) {
        snprintf(pointer, plen, "/stages");
        snprintf(detail, dlen,
                 "the stages' max_time over dt allow up to %.3g steps; this server allows at "
                 "most %ld",
                 steps, cfg->max_steps);
        return -1;
    }
    /* Result size: series records, binned fields, particle snapshots. */
    const GrOutputs *o = &sc->outputs;
    double total_time = steps * dt;
    double nseries = o->series_interval > 0 ? total_time / o->series_interval : steps;
    double bytes = nseries * 13.0 * 3.0 * 8.0;
    double radius = 0, height = 0;
    for (int w = 0; w < sc->nwalls; w++) {
        if (sc->walls[w].type == GR_WALL_CYLINDER) {
            radius = fmax(radius, sc->walls[w].radius);
            if (isfinite(sc->walls[w].z_max) && isfinite(sc->walls[w].z_min)) {
                height = fmax(height, sc->walls[w].z_max - sc->walls[w].z_min);
            }
        }
    }
    if (o->field_every > 0 && o->bin_size > 0 && radius > 0 && height > 0) {
        double bins = ceil(radius / o->bin_size) * ceil(height / o->bin_size);
        bytes += discharge_steps / (double)o->field_every * bins * 5.0 * 4.0;
    }
    if (o->particles_every > 0) {
        double psteps = o->particles_all_stages ? steps : discharge_steps;
        bytes += psteps / (double)o->particles_every * (double)grains * 88.0;
    }
    double mb = bytes / (1024.0 * 1024.0);
    if (!(mb <= (double)cfg->max_disk_mb)) {
        snprintf(pointer, plen, "/outputs");
        snprintf(detail, dlen,
                 "the outputs would take up to %.0f MB; this server allows %ld MB per job", mb,
                 cfg->max_disk_mb);
        return -1;
    }
    return 0;
}

int grd_json_depth_exceeds(const char *text, size_t len, int max_depth)
{
    /* Brackets outside strings: cheap, and done before jansson builds anything. */
    int depth = 0, in_str = 0;
    for (size_t i = 0; i < len; i++) {
        char c = text[i];
        if (in_str) {
            if (c == '\\') {
                i++;
            } else if (c == '"') {
                in_str = 0;
            }
        } else if (c == '"') {
            in_str = 1;
        } else if (c == '{' || c == '[') {
            if (++depth > max_depth) {
                return 1;
            }
        } else if (c == '}' || c == ']') {
            depth--;
        }
    }
    return 0;
}
