/* Saved states round-trip through HDF5 (state_file.h) bit for bit; a missing or
 * foreign file is an error value, and the write leaves no temporary file. */
#include "check.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "granary/state_file.h"

static void *filled(size_t count, size_t size, unsigned seed)
{
    unsigned char *p = malloc(count * size + 1);
    for (size_t i = 0; i < count * size; i++)
        p[i] = (unsigned char)(seed * 31u + i * 7u);
    return p;
}

static GrState synthetic(long n, long npairs, long nwall, long nexits)
{
    GrState s = {0};
    s.scene_hash = 0x9e3779b97f4a7c15ull;
    s.n = n;
    s.id = filled(n, 8, 1);
    s.position = malloc(3 * n * sizeof(double));
    s.velocity = malloc(3 * n * sizeof(double));
    s.angular_velocity = malloc(3 * n * sizeof(double));
    s.force = malloc(3 * n * sizeof(double));
    s.torque = malloc(3 * n * sizeof(double));
    s.radius = malloc(n * sizeof(double));
    s.material = filled(n, 4, 2);
    for (long i = 0; i < 3 * n; i++) {
        s.position[i] = 0.001 * (double)i / 3.0 + 1e-17;
        s.velocity[i] = -1.0 / (double)(i + 1);
        s.angular_velocity[i] = (double)i * 3.3e-3;
        s.force[i] = -9.81e-6 * (double)(i + 1);
        s.torque[i] = 1e-12 / (double)(i + 1);
    }
    for (long i = 0; i < n; i++)
        s.radius[i] = 0.0005 * (1.0 + 0.01 * (double)(i % 7));
    s.npairs = npairs;
    s.pair_a = filled(npairs, 8, 3);
    s.pair_b = filled(npairs, 8, 4);
    s.pair_xi = malloc(3 * npairs * sizeof(double));
    for (long i = 0; i < 3 * npairs; i++)
        s.pair_xi[i] = 1e-7 * (double)i;
    s.nwall = nwall;
    s.wall_grain = filled(nwall, 8, 5);
    s.wall_index = filled(nwall, 4, 6);
    s.wall_xi = malloc(3 * nwall * sizeof(double) + 1);
    for (long i = 0; i < 3 * nwall; i++)
        s.wall_xi[i] = -2e-7 * (double)i;
    s.nexits = nexits;
    s.exit_time = malloc(nexits * sizeof(double) + 1);
    for (long i = 0; i < nexits; i++)
        s.exit_time[i] = 0.5 + 1e-4 * (double)i;
    for (int i = 0; i < GR_STATE_NPARTS; i++)
        s.parts[i] = 0x243f6a8885a308d3ull * (uint64_t)(i + 1);
    for (int i = 0; i < GR_STATE_NINT; i++)
        s.ints[i] = 0xffffffffffffffffull - (uint64_t)i;
    for (int i = 0; i < GR_STATE_NREAL; i++)
        s.reals[i] = 1.0 / (i + 3.0);
    return s;
}

static int same(const void *a, const void *b, size_t bytes)
{
    return bytes == 0 || (a && b && memcmp(a, b, bytes) == 0);
}

static void round_trip(const char *dir, long n, long npairs, long nwall, long nexits)
{
    char path[128];
    snprintf(path, sizeof path, "%s/state.h5", dir);
    GrState a = synthetic(n, npairs, nwall, nexits), b;
    GrError err = {0};
    CHECK(gr_state_write(path, &a, "{\"name\": \"x\"}", &err) == GR_OK, "write: %s", err.message);
    CHECK(gr_state_read(path, &b, &err) == GR_OK, "read: %s", err.message);
    CHECK(b.scene_hash == a.scene_hash, "scene hash");
    CHECK(same(a.parts, b.parts, sizeof a.parts), "the scene's part hashes");
    CHECK(b.n == n && b.npairs == npairs && b.nwall == nwall && b.nexits == nexits,
          "counts %ld %ld %ld %ld", b.n, b.npairs, b.nwall, b.nexits);
    size_t un = (size_t)n, up = (size_t)npairs, uw = (size_t)nwall, ue = (size_t)nexits;
    CHECK(same(a.id, b.id, 8 * un) && same(a.material, b.material, 4 * un), "ids, materials");
    CHECK(same(a.position, b.position, 24 * un) && same(a.velocity, b.velocity, 24 * un) &&
              same(a.angular_velocity, b.angular_velocity, 24 * un) &&
              same(a.radius, b.radius, 8 * un) && same(a.force, b.force, 24 * un) &&
              same(a.torque, b.torque, 24 * un),
          "grain arrays bit for bit");
    CHECK(same(a.pair_a, b.pair_a, 8 * up) && same(a.pair_b, b.pair_b, 8 * up) &&
              same(a.pair_xi, b.pair_xi, 24 * up),
          "pair histories");
    CHECK(same(a.wall_grain, b.wall_grain, 8 * uw) && same(a.wall_index, b.wall_index, 4 * uw) &&
              same(a.wall_xi, b.wall_xi, 24 * uw),
          "wall histories");
    CHECK(same(a.exit_time, b.exit_time, 8 * ue), "exit times");
    CHECK(same(a.ints, b.ints, sizeof a.ints) && same(a.reals, b.reals, sizeof a.reals),
          "engine counters and scalars");
    gr_state_free(&a);
    gr_state_free(&b);
    unlink(path);
}

int main(void)
{
    char dir[] = "/tmp/granary-state-XXXXXX";
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    round_trip(dir, 1000, 2500, 300, 40);
    round_trip(dir, 5, 0, 0, 0); /* empty tables */

    GrState s;
    GrError err = {0};
    char path[128];
    snprintf(path, sizeof path, "%s/missing.h5", dir);
    CHECK(gr_state_read(path, &s, &err) == GR_ERR_IO, "missing file is an I/O error");
    CHECK(s.n == 0 && s.id == NULL, "nothing half-filled");
    snprintf(path, sizeof path, "%s/bad/state.h5", dir);
    GrState a = synthetic(3, 1, 1, 1);
    CHECK(gr_state_write(path, &a, NULL, &err) == GR_ERR_IO, "unwritable path is an I/O error");
    gr_state_free(&a);

    DIR *d = opendir(dir);
    int entries = 0;
    for (struct dirent *e; d && (e = readdir(d));)
        entries += e->d_name[0] != '.';
    if (d)
        closedir(d);
    CHECK(entries == 0, "%d files left behind (temporary files?)", entries);
    rmdir(dir);
    return check_exit();
}
