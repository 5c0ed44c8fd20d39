"""Where Granary's time goes on the timing packing: `perf record` (Debian
linux-perf; skipped when perf cannot sample here) of one thread, grouped by
function, beside the CLI's own time per pipeline part; and of 1 against 2
threads, as thread-seconds per function, which shows what keeps 2 threads
from twice the speed of one."""
import os
import re
import shutil
import subprocess

import granary

STEPS_NOTE = "the bench's timing run (LIGGGHTS' settled packing, the open silo)"
FREQ = 999      # samples per second of each thread's CPU time
PAIRS = 3       # 1- and 2-thread recordings, alternating; the fastest of each kept


def _record(perf, cli, scene, d, threads):
    """One recording: its particle-steps/s and its samples per (dso, symbol)."""
    data = os.path.join(d, "perf.data")
    h5 = os.path.join(d, "p.h5")
    run = subprocess.run([perf, "record", "-q", "-F", str(FREQ), "-o", data, cli, "run", scene,
                          "-o", h5, "--threads", str(threads), "--quiet"],
                         capture_output=True, text=True)
    if run.returncode != 0:
        return None
    m = re.search(r"particle-steps/s\s+([0-9.eE+]+)", run.stdout)
    out = subprocess.run([perf, "report", "-i", data, "--no-children", "--stdio", "-n",
                          "--sort", "dso,symbol"], capture_output=True, text=True).stdout
    samples = {}
    for line in out.splitlines():
        r = re.match(r"\s+([0-9.]+)%\s+(\d+)\s+(\S+)\s+\[[.k]\]\s+(\S+)", line)
        if r:
            key = (r.group(3), r.group(4))
            samples[key] = samples.get(key, 0) + int(r.group(2))
    for f in (data, h5):
        if os.path.exists(f):
            os.remove(f)
    return {"particle_steps_per_s": float(m.group(1)) if m else None, "samples": samples}


def group_of(dso, sym):
    """Functions gathered by what they do (OpenMP's outlined copies and the
    kernel's ISA clones under their function's name)."""
    if dso.startswith("libgomp"):
        return "OpenMP runtime (threads waiting at joins)"
    if dso.startswith("[kernel"):
        return "kernel"
    if dso.startswith("[") or dso.startswith("lib") or ".so" in dso:
        return "other libraries"
    return sym.split(".")[0]


def thread_seconds(rec):
    out = {}
    for (dso, sym), n in rec["samples"].items():
        g = group_of(dso, sym)
        out[g] = out.get(g, 0.0) + n / FREQ
    return out


def run(args, cli, timing_scene):
    from bench import load, save
    d = os.path.join(args.out, "profile")
    os.makedirs(d, exist_ok=True)
    res = load(args.out, "profile") or {}
    if res and "profile" not in args.redo:
        return res
    res = {"note": STEPS_NOTE}
    r = granary.run(cli, timing_scene, os.path.join(d, "p.h5"), d, "plain", 1)
    res["parts_s"] = r.get("parts_s")
    res["cli_wall_s"] = r.get("cli_wall_s")
    perf = shutil.which("perf")
    if perf:
        best = {}
        for _ in range(PAIRS):
            for threads in (1, 2):
                rec = _record(perf, cli, timing_scene, d, threads)
                if rec and rec["particle_steps_per_s"] and (
                        threads not in best or
                        rec["particle_steps_per_s"] > best[threads]["particle_steps_per_s"]):
                    best[threads] = rec
        if 1 in best:
            tot = sum(best[1]["samples"].values()) or 1
            rows = sorted(((100.0 * n / tot, sym) for (dso, sym), n in best[1]["samples"].items()
                           if 100.0 * n / tot >= 0.5), reverse=True)
            res["perf"] = rows
        if 1 in best and 2 in best:
            t1, t2 = thread_seconds(best[1]), thread_seconds(best[2])
            res["threads"] = {
                "freq": FREQ,
                "particle_steps_per_s": {"1": best[1]["particle_steps_per_s"],
                                         "2": best[2]["particle_steps_per_s"]},
                "thread_s": {"1": t1, "2": t2}}
    if os.path.exists(os.path.join(d, "p.h5")):
        os.remove(os.path.join(d, "p.h5"))
    save(args.out, "profile", res)
    return res


# What each function of the profile is, for the report.
WHAT = {
    "run_block_variant": "force pass: contact test over the list's pairs, gather, scatter, "
                         "wall contacts",
    "gr_forces": "force pass: the reductions over slabs and walls",
    "gr_slab_forces": "a sweep's force operations: contact test over a slab's pairs, gather, "
                      "scatter, wall contacts",
    "run_block": "a sweep's scheduling of its operations",
    "gr_kick_drift": "a sweep's kicks and drift (or a single step's)",
    "gr_sweep": "a sweep's scheduling of its operations, and its threads waiting for an "
                "operation the other is running where the two meet",
    "forces": "force pass: contact test over the list's pairs, gather, scatter, wall contacts",
    "place_carries": "neighbour rebuild: finding each carried history's new pair",
    "move_carries": "neighbour rebuild: moving the carried histories into place",
    "pvm_irq_enable": "kernel (the hypervisor's interrupt handling)",
    "__memmove_avx512_unaligned_erms": "copies: the sort's gathers, the pair list into place",
    "chunk_rot_mono": "the contact law on 8 lanes (Hertz + tangential history + Coulomb)",
    "gr_integrate_first": "fused half kicks and drift",
    "gr_kick_flush": "second half kick before an output",
    "build_pairs": "neighbour rebuild: pair scan",
    "gr_neigh_rebuild": "neighbour rebuild: sort, cells, carried histories",
    "gr_wall_contact": "analytic wall geometry",
}


def describe(symbol):
    base = symbol.split(".")[0]
    return WHAT.get(base, "")
