/* The order in which a sweep's blocks list their operations (sweep.c): each
 * block's list for one step must hold every I and P of its slabs once, each P
 * after the operations of its own block it needs (a thread only ever tries
 * the next operation of each step's list, so one listed too early would wait
 * for ever), and two blocks running their lists, each taking the ready
 * operation of its most lagging step, must always finish, however their
 * turns fall. The dependencies are written here again, from core/ENGINE.md,
 * as the specification the engine's lists are checked against. */
#include "check.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "sim_internal.h"

enum { K = 6, OPI = 0, OPP = 1 };

static unsigned char done[K][2][GR_MAX_SLABS];

static int is_done(int t, int op, int s)
{
    return done[t][op][s];
}

/* I(t,s) after P(t-1,s-1) and P(t-1,s); P(t,s) after I(t,s) and I(t,s+1),
 * an odd slab's also after P(t,s-1) and P(t,s+1). */
static int ready(int t, int op, int s, int ns)
{
    if (op == OPI)
        return t == 0 || (is_done(t - 1, OPP, s) && (s == 0 || is_done(t - 1, OPP, s - 1)));
    int top = s + 1 >= ns;
    if (!is_done(t, OPI, s) || (!top && !is_done(t, OPI, s + 1)))
        return 0;
    return !(s & 1) || (is_done(t, OPP, s - 1) && (top || is_done(t, OPP, s + 1)));
}

/* One block's list: each operation once, each P after those of its block it
 * needs. */
static int check_list(const int16_t *seq, int n, int k0, int k1, int ns)
{
    unsigned char seen[2][GR_MAX_SLABS] = {{0}};
    if (n != 2 * (k1 - k0))
        return 0;
    for (int i = 0; i < n; i++) {
        int s = seq[i] >> 1, op = seq[i] & 1;
        if (s < k0 || s >= k1 || seen[op][s])
            return 0;
        if (op == OPP) {
            int in_next = s + 1 < k1 && s + 1 < ns;
            if (!seen[OPI][s] || (in_next && !seen[OPI][s + 1]))
                return 0;
            if ((s & 1) && ((s - 1 >= k0 && !seen[OPP][s - 1]) || (in_next && !seen[OPP][s + 1])))
                return 0;
        }
        seen[op][s] = 1;
    }
    return 1;
}

/* The blocks' threads in turns chosen by rng: returns 0 on a deadlock. */
static int run_blocks(int16_t *const seq[2], const int n[2], int nb, int ns, uint64_t rng)
{
    memset(done, 0, sizeof done);
    int next[2][K] = {{0}}, left = 0;
    for (int b = 0; b < nb; b++)
        left += K * n[b];
    while (left > 0) {
        int moved = 0;
        rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
        int first = nb > 1 ? (int)(rng >> 63) : 0;
        for (int c = 0; c < nb && !moved; c++) {
            int b = (first + c) % nb;
            for (int t = K - 1; t >= 0; t--) {
                if (next[b][t] == n[b])
                    continue;
                int s = seq[b][next[b][t]] >> 1, op = seq[b][next[b][t]] & 1;
                if (!ready(t, op, s, ns))
                    continue;
                done[t][op][s] = 1;
                next[b][t]++;
                left--;
                moved = 1;
                break;
            }
        }
        if (!moved)
            return 0;
    }
    return 1;
}

int main(void)
{
    static int16_t a[2 * GR_MAX_SLABS], b[2 * GR_MAX_SLABS];
    int16_t *const seq[2] = {a, b};
    const int sizes[] = {2,  3,  4,  5,  6,  7,  8,  9,  10,  11,  12,  13,
                         16, 17, 33, 34, 36, 48, 64, 65, 127, 292, 511, 512};
    long lists = 0, runs = 0;
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        int ns = sizes[i];
        /* one block */
        int n[2] = {gr_sweep_sequence(a, 0, ns, 0), 0};
        CHECK(check_list(a, n[0], 0, ns, ns), "one block of %d slabs: a bad list", ns);
        CHECK(run_blocks(seq, n, 1, ns, 1), "one block of %d slabs: the sweep does not finish", ns);
        lists++, runs++;
        /* two blocks, cut anywhere */
        for (int c = 1; c<ns; c += ns> 40 ? ns / 13 + 1 : 1) {
            n[0] = gr_sweep_sequence(a, 0, c, 0);
            n[1] = gr_sweep_sequence(b, c, ns, 1);
            CHECK(check_list(a, n[0], 0, c, ns) && check_list(b, n[1], c, ns, ns),
                  "%d slabs cut at %d: a bad list", ns, c);
            lists += 2;
            for (uint64_t r = 1; r <= 8; r++, runs++)
                CHECK(run_blocks(seq, n, 2, ns, r * 0x9e3779b97f4a7c15ULL),
                      "%d slabs cut at %d, turns %llu: the sweep does not finish", ns, c,
                      (unsigned long long)r);
        }
    }
    printf("%ld lists checked, %ld sweeps of %d steps run to their end\n", lists, runs, K);
    return check_exit();
}
