/* The order in which a sweep's blocks list their operations (sweep.c): each
 * block's list for one step, upwards or downwards, must hold every slab's I
 * and P once, each P after the operations it needs (a thread only ever tries
 * the next operation of each step's list that the other block has not taken,
 * so one listed too early would wait for ever), and two blocks running their
 * lists, each taking the ready operation of its most lagging step unless the
 * other took it, must always finish with every operation run once, however
 * their turns fall. The dependencies are written here again, from core/ENGINE.md,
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

/* The blocks' threads in turns chosen by rng, as run_block runs them: each
 * takes the ready operation of its most lagging step unless the other block
 * took it, skipping those the other took; an operation taken runs until the
 * block's next turn, so the other sees it taken and not yet done. Returns 0
 * on a deadlock or when an operation ran other than once. */
static int run_blocks(int16_t *const seq[2], int n, int nb, int ns, uint64_t rng)
{
    static unsigned char taken[K][2][GR_MAX_SLABS];
    memset(done, 0, sizeof done);
    memset(taken, 0, sizeof taken);
    int next[2][K] = {{0}}, running[2] = {-1, -1}, finished = 0;
    /* whether each block had a turn with nothing to do since the last move */
    int idle[2] = {0, nb < 2};
    while (finished < K * 2 * ns) {
        rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
        int b = nb > 1 ? (int)(rng >> 63) : 0, moved = 0;
        if (running[b] >= 0) {
            int r = running[b], t = r / (2 * GR_MAX_SLABS), op = (r / GR_MAX_SLABS) & 1,
                s = r % GR_MAX_SLABS;
            if (done[t][op][s]++)
                return 0;
            finished++;
            running[b] = -1;
            moved = 1;
        }
        for (int t = K - 1; t >= 0 && !moved; t--) {
            while (next[b][t] < n) {
                int s = seq[b][next[b][t]] >> 1, op = seq[b][next[b][t]] & 1;
                if (taken[t][op][s]) {
                    next[b][t]++;
                    continue;
                }
                if (!ready(t, op, s, ns))
                    break;
                next[b][t]++;
                taken[t][op][s] = 1;
                running[b] = (t * 2 + op) * GR_MAX_SLABS + s;
                moved = 1;
                break;
            }
        }
        if (moved) {
            idle[0] = 0;
            idle[1] = nb < 2;
        } else if ((idle[b] = 1) && idle[1 - b]) {
            return 0;
        }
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
        int n = gr_sweep_sequence(a, 0, ns, 0);
        CHECK(check_list(a, n, 0, ns, ns), "%d slabs upwards: a bad list", ns);
        CHECK(gr_sweep_sequence(b, 0, ns, 1) == n && check_list(b, n, 0, ns, ns),
              "%d slabs downwards: a bad list", ns);
        lists += 2;
        CHECK(run_blocks(seq, n, 1, ns, 1), "one block of %d slabs: the sweep does not finish", ns);
        runs++;
        for (uint64_t r = 1; r <= 64; r++, runs++)
            CHECK(run_blocks(seq, n, 2, ns, r * 0x9e3779b97f4a7c15ULL),
                  "two blocks on %d slabs, turns %llu: the sweep does not finish, or an "
                  "operation ran other than once",
                  ns, (unsigned long long)r);
    }
    printf("%ld lists checked, %ld sweeps of %d steps run to their end\n", lists, runs, K);
    return check_exit();
}
