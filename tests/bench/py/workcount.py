"""The work per particle-step at each size of the cost-against-size runs,
counted rather than timed: Valgrind's cachegrind (Debian valgrind; skipped
without it) runs each packing for two numbers of steps, and the difference
between the two runs is the cost of the extra steps alone, without the
loading and the first neighbour build. Instructions and data references per
particle-step show whether the algorithm's work stays flat as N grows;
cachegrind's simulated caches (a core's L1 data cache and a last level the size
of this machine's shared cache, from the memory probe) count what has to come
from memory. The counts repeat within 0.1% from run to run (only the wall
clock's part varies: progress reports, timers), with no noise from the
machine's neighbours. One thread (cachegrind runs threads one at a time)."""
import os
import re
import shutil
import subprocess

import packings

STEPS = (8, 24)             # the difference: 16 steps of the discharge
D1 = "49152,12,64"          # 48 kB, 12-way, 64-byte lines: the core's L1 data cache
LL = "33554432,16,64"       # 32 MB: where the memory probe's rate falls
EVENTS = {"I   refs": "instructions", "D   refs": "data_refs", "D1  misses": "d1_misses",
          "LLd misses": "ll_misses"}


def _counts(log):
    text = open(log).read()
    out = {}
    for key, name in EVENTS.items():
        m = re.search(re.escape(key) + r":\s+([\d,]+)", text)
        if m:
            out[name] = int(m.group(1).replace(",", ""))
        m = re.search(re.escape(key) + r":\s+[\d,]+\s+\(\s*([\d,]+) rd\s+\+\s+([\d,]+) wr", text)
        if m:
            out[name + "_read"] = int(m.group(1).replace(",", ""))
            out[name + "_write"] = int(m.group(2).replace(",", ""))
    return out


def run(args, cli):
    from bench import load, save, settled_state, SIZES
    res = load(args.out, "work")
    if res and "work" not in args.redo:
        return res
    vg = shutil.which("valgrind")
    if not vg:
        print("work counts: no valgrind, skipped")
        return {}
    d = os.path.join(args.out, "work")
    os.makedirs(d, exist_ok=True)
    base, _ = settled_state(args)
    res = {"d1": D1, "ll": LL, "steps": list(STEPS), "sizes": {}}
    for n, _ in SIZES:
        if n > args.max_size:
            continue
        pos = packings.stack(base, n)
        grains = os.path.join(d, "work_%d.grains.h5" % n)  # one grain file for both runs
        packings.write_grains(grains, pos)
        runs = []
        for steps in STEPS:
            scene = os.path.join(d, "work_%d_%d.json" % (n, steps))
            packings.write_scene(scene, pos, steps, grains=grains)
            log = os.path.join(d, "work_%d_%d.log" % (n, steps))
            with open(log, "w") as so:
                subprocess.check_call([vg, "--tool=cachegrind", "--cache-sim=yes", "--D1=" + D1,
                                       "--LL=" + LL, "--cachegrind-out-file=/dev/null", cli, "run",
                                       scene, "-o", os.path.join(d, "w.h5"), "--threads", "1",
                                       "--quiet"], stdout=so, stderr=subprocess.STDOUT)
            runs.append(_counts(log))
            for f in (scene, os.path.join(d, "w.h5")):
                if os.path.exists(f):
                    os.remove(f)
        os.remove(grains)
        psteps = float(n * (STEPS[1] - STEPS[0]))
        res["sizes"][str(n)] = {k: (runs[1][k] - runs[0][k]) / psteps for k in runs[0] if k in runs[1]}
        save(args.out, "work", res)
    return res
