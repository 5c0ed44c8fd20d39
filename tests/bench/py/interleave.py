"""Ratios measured under the same conditions: tests/bench/probe_interleave.c
holds several simulations in one process and advances them in turns, in
bursts of about the same number of particle-steps (a tenth of a second or
so), so the machine's neighbours weigh on every configuration alike. Separate
runs a minute apart differ on this kind of machine by more than the effects
measured here.

- threads: the timing scene on 1 thread on each CPU, and on 2 threads pinned
  (as the CLI runs them) and unpinned. On a virtual machine the two CPUs can
  run at different speeds for minutes, so a 1-thread run measures the CPU it
  landed on; the 2-thread speed is set against each CPU's and against their
  sum (the parallel efficiency, which does not depend on which CPU is the
  faster). All four must end in the same state hash.
- sizes: the cost-against-size packings on 1 thread, all on CPU 0, each
  timed over the same steps of its evolution (the probe's --cycle: steps 10
  to 110 from the packing, the scene started again as often as its total
  needs), since a packing's contacts per grain change as it runs and the
  force pass's cost with them; and once running freely, where the smaller
  packings run many more steps than the largest, to show what that does.
- threads by size: the larger packings on 1 thread on each CPU and on 2
  pinned threads, as for the timing scene.
- copies: several copies of the 20,000-grain packing advancing one step per
  turn, beside the 300,000-grain one, also one step per turn: every copy's
  step then finds its records evicted by the others' steps, as the large
  packing's step does, so a copy costs what the large packing costs if the
  difference between sizes is where the data comes from and not the work.
- sweeps: each of the timing scene (2 threads) and the 20,000- and
  300,000-grain packings (1 thread, CPU 0) one step at a time (`/1`) and in
  the engine's default sweeps, in one process: what the sweeps buy, and that
  both end in the same state."""
import json
import os
import statistics
import subprocess

import packings

BURST = 1.5e6          # particle-steps per burst: about 0.1 s
THREAD_TOTAL = 5e7     # particle-steps per configuration and repeat
THREAD_REPEATS = 3
THREAD_CONFIGS = ("1@0", "1@1", "2", "2@free")
SIZE_BURST = 3e6       # 10 steps at 300,000 grains
SIZE_TOTAL = 3e7
SIZE_REPEATS = 2
SIZE_CYCLE = 100       # timed steps per start of a packing's scene
SIZE_WARM = 10         # untimed steps after each start (the first neighbour build)
SIZE_THREAD_TOTAL = 1.5e7
COPIES = 7             # of the 20,000-grain packing, beside the 300,000-grain one
COPY_TOTAL = 6e6       # particle-steps per configuration: 300 steps of a copy, 20 of the large one


def find_probe(cli):
    """probe_interleave from the build tree the CLI comes from."""
    build = os.path.dirname(os.path.dirname(os.path.abspath(cli)))
    p = os.path.join(build, "tests", "bench", "probe_interleave")
    return p if os.access(p, os.X_OK) else None


def probe(exe, specs, burst, total, log, extra=()):
    """Runs the probe; returns its bursts and its final states."""
    cmd = [exe, "--burst", "%g" % burst, "--total", "%g" % total] + list(extra) + list(specs)
    with open(log, "w") as so:
        subprocess.check_call(cmd, stdout=so, stderr=subprocess.STDOUT)
    rows = [json.loads(line) for line in open(log) if line.startswith("{")]
    return [r for r in rows if "round" in r], [r for r in rows if "state_hash" in r]


def same_bits(states):
    """Whether every configuration ended at the same step in the same state."""
    return len({s["state_hash"] for s in states}) == 1 and len({s["step"] for s in states}) == 1


def speeds(bursts, nconf):
    """Particle-steps per second of each configuration over all its bursts,
    and each round's speeds (the rounds in which every configuration ran)."""
    ps, sec, rounds = [0.0] * nconf, [0.0] * nconf, {}
    for b in bursts:
        ps[b["config"]] += b["psteps"]
        sec[b["config"]] += b["seconds"]
        rounds.setdefault(b["round"], {})[b["config"]] = b["psteps"] / b["seconds"]
    full = [r for r in rounds.values() if len(r) == nconf]
    return [p / s for p, s in zip(ps, sec)], full


def quartiles(xs):
    xs = sorted(xs)
    n = len(xs)
    return [xs[n // 4], statistics.median(xs), xs[(3 * n) // 4]] if n else []


def threads(exe, scene, d):
    runs = []
    for rep in range(THREAD_REPEATS):
        specs = ["%s:%s" % (scene, c) for c in THREAD_CONFIGS]
        bursts, states = probe(exe, specs, BURST, THREAD_TOTAL,
                               os.path.join(d, "threads_%d.jsonl" % rep))
        sp, rounds = speeds(bursts, len(THREAD_CONFIGS))
        c0, c1, pinned, free = sp
        runs.append({
            "speeds": dict(zip(THREAD_CONFIGS, sp)),
            "pinned_over_cpu": [pinned / c0, pinned / c1],
            "efficiency_pinned": pinned / (c0 + c1),
            "efficiency_free": free / (c0 + c1),
            # per round: what the quartiles of the turn-by-turn ratio say about its spread
            "efficiency_pinned_rounds": quartiles([r[2] / (r[0] + r[1]) for r in rounds]),
            "efficiency_free_rounds": quartiles([r[3] / (r[0] + r[1]) for r in rounds]),
            "rounds": len(rounds),
            # each configuration's pipeline seconds over its timed bursts
            "pipe_seconds": {c: st.get("pipe_seconds") for c, st in zip(THREAD_CONFIGS, states)},
            "same_bits": same_bits(states),
        })
        print("interleaved threads, repeat %d: 1 thread %.3g (cpu0) %.3g (cpu1), 2 threads %.3g "
              "pinned %.3g free; efficiency %.3f pinned, %.3f free"
              % (rep + 1, c0, c1, pinned, free, runs[-1]["efficiency_pinned"],
                 runs[-1]["efficiency_free"]))
    return runs


def size_scenes(args, d):
    """The cost-against-size packings as scenes: {N: path}."""
    from bench import settled_state, SIZES
    base, _ = settled_state(args)
    scenes = {}
    for n, steps in SIZES:
        if n > args.max_size:
            continue
        scene = os.path.join(d, "size_%d.json" % n)
        packings.write_scene(scene, packings.stack(base, n), steps)
        scenes[n] = scene
    return scenes


def contacts_per_grain(bursts, nconf):
    """Each configuration's grain-grain contacts per grain at its bursts' ends,
    weighted by the bursts' particle-steps."""
    num, den = [0.0] * nconf, [0.0] * nconf
    for b in bursts:
        if "contacts_per_grain" in b:
            num[b["config"]] += b["contacts_per_grain"] * b["psteps"]
            den[b["config"]] += b["psteps"]
    return [x / y if y else None for x, y in zip(num, den)]


def sizes(scenes, exe, d):
    ns = sorted(scenes)
    specs = [scenes[n] + ":1@0" for n in ns]
    ref = ns.index(20000) if 20000 in ns else 0
    runs = []
    # the timed repeats over the same steps of every packing, then one free run
    for rep in range(SIZE_REPEATS + 1):
        cycled = rep < SIZE_REPEATS
        extra = ["--cycle", str(SIZE_CYCLE), "--warm", str(SIZE_WARM)] if cycled else []
        log = os.path.join(d, "sizes_%d.jsonl" % rep if cycled else "sizes_free.jsonl")
        bursts, states = probe(exe, specs, SIZE_BURST, SIZE_TOTAL, log, extra)
        sp, rounds = speeds(bursts, len(ns))
        cg = contacts_per_grain(bursts, len(ns))
        runs.append({
            "cycled": cycled,
            "speeds": dict(zip(map(str, ns), sp)),
            # cost per particle-step relative to 20,000 grains: > 1 is slower
            "cost_vs_20k": dict(zip(map(str, ns), (sp[ref] / s for s in sp))),
            "cost_vs_20k_rounds": {str(n): quartiles([r[ref] / r[k] for r in rounds])
                                   for k, n in enumerate(ns)},
            "contacts_per_grain": dict(zip(map(str, ns), cg)),
            "steps": {str(ns[st["config"]]): st["step"] for st in states},
            "rounds": len(rounds),
            "ns_per_pstep": pipe_ns(bursts, states, ns),
        })
        print("interleaved sizes, %s: cost per particle-step against 20k: %s; contacts per "
              "grain %s" % ("repeat %d" % (rep + 1) if cycled else "running freely",
                            ", ".join("%d %.2f" % (n, runs[-1]["cost_vs_20k"][str(n)]) for n in ns),
                            ", ".join("%d %.3f" % (n, c or 0) for n, c in zip(ns, cg))))
    return runs


def pipe_ns(bursts, states, names):
    """Each configuration's pipeline parts in nanoseconds per timed particle-step."""
    out = {}
    for st in states:
        k = st["config"]
        n = sum(b["psteps"] for b in bursts if b["config"] == k)
        if n:
            out[str(names[k])] = {p: 1e9 * v / n for p, v in (st.get("pipe_seconds") or {}).items()}
    return out


def threads_by_size(scenes, exe, d):
    """2 pinned threads against 1 thread on each CPU, per packing from 20,000
    grains up (the timing scene's group covers the small end)."""
    out = {}
    for n in sorted(scenes):
        if n < 20000:
            continue
        specs = ["%s:%s" % (scenes[n], c) for c in ("1@0", "1@1", "2")]
        bursts, states = probe(exe, specs, SIZE_BURST, SIZE_THREAD_TOTAL,
                               os.path.join(d, "threads_n%d.jsonl" % n))
        (c0, c1, two), rounds = speeds(bursts, 3)
        out[str(n)] = {
            "speeds": {"1@0": c0, "1@1": c1, "2": two},
            "efficiency": two / (c0 + c1),
            "efficiency_rounds": quartiles([r[2] / (r[0] + r[1]) for r in rounds]),
            "same_bits": same_bits(states),
        }
        print("interleaved threads at %d grains: 1 thread %.3g (cpu0) %.3g (cpu1), 2 threads "
              "%.3g; efficiency %.3f" % (n, c0, c1, two, out[str(n)]["efficiency"]))
    return out


def copies(scenes, exe, d):
    """COPIES copies of the 20,000-grain packing and the 300,000-grain one,
    one step per turn each, all on CPU 0."""
    if 20000 not in scenes or 300000 not in scenes:
        return {}
    specs = [scenes[20000] + ":1@0"] * COPIES + [scenes[300000] + ":1@0"]
    bursts, states = probe(exe, specs, 2e4, COPY_TOTAL, os.path.join(d, "copies.jsonl"))
    # the large packing reaches the total in 20 turns, the copies in 300 (all
    # of them cold: 7 x 7.8 MB): only the rounds in which all ran are used
    _, rounds = speeds(bursts, len(specs))
    copy = len(specs) - 1
    cold = [sum(r[k] for k in range(copy)) / copy for r in rounds]
    res = {
        "copies": COPIES,
        "rounds": len(rounds),
        # medians over the rounds in which all of them ran
        "copy_speed": statistics.median(cold) if rounds else None,
        "large_speed": statistics.median([r[copy] for r in rounds]) if rounds else None,
        "large_over_copy_rounds": quartiles([r[copy] / c for r, c in zip(rounds, cold)]),
    }
    print("interleaved copies: 20k one step per turn among %d copies %.3g p-steps/s, 300k %.3g"
          % (COPIES, res["copy_speed"], res["large_speed"]))
    return res


def sweeps(scenes, timing_scene, exe, d):
    """Single steps against the default sweeps, per scene, in one process."""
    cases = [("timing scene, 2 threads", timing_scene, "2", BURST)]
    for n in (20000, 300000):
        if n in scenes:
            cases.append(("%d grains, 1 thread" % n, scenes[n], "1@0", SIZE_BURST))
    out = []
    for k, (label, scene, threads, burst) in enumerate(cases):
        specs = ["%s:%s/1" % (scene, threads), "%s:%s" % (scene, threads)]
        bursts, states = probe(exe, specs, burst, SIZE_THREAD_TOTAL,
                               os.path.join(d, "sweeps_%d.jsonl" % k))
        (single, swept), rounds = speeds(bursts, 2)
        out.append({
            "case": label, "single": single, "swept": swept,
            "gain_rounds": quartiles([r[1] / r[0] for r in rounds]),
            "sweeps": [s.get("sweeps") for s in states],
            "overruns": [s.get("sweep_overruns") for s in states],
            "same_bits": same_bits(states),
        })
        print("interleaved sweeps, %s: single steps %.3g, sweeps %.3g (%.2fx)"
              % (label, single, swept, swept / single))
    return out


def remove_scenes(scenes):
    for path in scenes.values():
        for f in (path, path + ".grains.h5"):
            if os.path.exists(f):
                os.remove(f)


def run(args, cli, timing_scene):
    from bench import load, save
    res = load(args.out, "interleave")
    if res and "interleave" not in args.redo:
        return res
    exe = find_probe(cli)
    if not exe:
        print("interleave: probe_interleave not built next to the CLI, skipped")
        return {}
    if (os.cpu_count() or 1) < 2:
        print("interleave: one CPU, nothing to compare, skipped")
        return {}
    d = os.path.join(args.out, "interleave")
    os.makedirs(d, exist_ok=True)
    res = {"burst_psteps": BURST, "configs": list(THREAD_CONFIGS),
           "threads": threads(exe, timing_scene, d), "size_burst_psteps": SIZE_BURST,
           "size_cycle": SIZE_CYCLE, "size_warm": SIZE_WARM}
    scenes = size_scenes(args, d)
    try:
        res["sizes"] = sizes(scenes, exe, d)
        res["threads_by_size"] = threads_by_size(scenes, exe, d)
        res["copies"] = copies(scenes, exe, d)
        res["sweeps"] = sweeps(scenes, timing_scene, exe, d)
    finally:
        remove_scenes(scenes)
    save(args.out, "interleave", res)
    return res
