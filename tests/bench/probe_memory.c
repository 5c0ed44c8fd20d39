/* The machine's memory as the engine's passes see it: each thread walks its
 * own buffer line by line, reading one double and updating the next (the
 * read-modify-write of a force or velocity record), for buffers from well
 * inside a core's L2 to well beyond the shared cache, on 1 and 2 threads.
 * Prints one JSON object per line: buffer bytes per thread, threads, GB/s
 * per thread (the best of 5 runs of 1 GB each: the machine is shared, and a
 * short run catches its neighbours' bursts). Built and run by
 * tests/bench/py/memprobe.py. */
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

static double walk(double *b, size_t n, size_t reps)
{
    double s = 0.0;
    for (size_t r = 0; r < reps; r++)
        for (size_t i = 0; i + 1 < n; i += 8) {
            s += b[i];
            b[i + 1] += 1.0;
        }
    return s;
}

int main(void)
{
    static const size_t kib[] = {256, 768, 2048, 4096, 8192, 16384, 32768, 65536, 131072};
    for (size_t k = 0; k < sizeof kib / sizeof kib[0]; k++) {
        const size_t bytes = kib[k] << 10, n = bytes / sizeof(double);
        /* about 1 GB walked per thread and run */
        const size_t reps = ((size_t)1 << 30) / bytes > 2 ? ((size_t)1 << 30) / bytes : 2;
        for (int nt = 1; nt <= 2; nt++) {
            double *buf[2] = {aligned_alloc(64, bytes), aligned_alloc(64, bytes)};
            if (!buf[0] || !buf[1])
                return 1;
            for (int t = 0; t < 2; t++)
                for (size_t i = 0; i < n; i++)
                    buf[t][i] = (double)i;
            double best = 1e30, sink = 0.0;
            for (int run = 0; run < 5; run++) {
                double t0 = omp_get_wtime(), s = 0.0;
#pragma omp parallel num_threads(nt) reduction(+ : s)
                s += walk(buf[omp_get_thread_num()], n, reps);
                double dt = omp_get_wtime() - t0;
                best = dt < best ? dt : best;
                sink += s;
            }
            printf("{\"bytes\": %zu, \"threads\": %d, \"gb_per_s\": %.2f, \"sink\": %d}\n", bytes,
                   nt, (double)bytes * (double)reps / best / 1e9, sink == 42.0);
            free(buf[0]);
            free(buf[1]);
        }
    }
    return 0;
}
