"""Where Granary's time goes on the timing packing: `perf record` of one
thread (Debian linux-perf; skipped when perf cannot sample here), grouped by
function, beside the CLI's own time per pipeline part."""
import os
import re
import shutil
import subprocess

import granary

STEPS_NOTE = "the bench's timing run (LIGGGHTS' settled packing, the open silo)"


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
        data = os.path.join(d, "perf.data")
        rc = subprocess.call([perf, "record", "-q", "-o", data, cli, "run", timing_scene, "-o",
                              os.path.join(d, "p.h5"), "--threads", "1", "--quiet"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if rc == 0:
            out = subprocess.run([perf, "report", "-i", data, "--no-children", "--stdio",
                                  "--sort", "symbol", "--percent-limit", "0.5"],
                                 capture_output=True, text=True).stdout
            rows = []
            for line in out.splitlines():
                m = re.match(r"\s+([0-9.]+)%\s+\[[.k]\]\s+(\S+)", line)
                if m:
                    rows.append((float(m.group(1)), m.group(2)))
            res["perf"] = rows
        os.remove(data) if os.path.exists(data) else None
    if os.path.exists(os.path.join(d, "p.h5")):
        os.remove(os.path.join(d, "p.h5"))
    save(args.out, "profile", res)
    return res


# What each function of the profile is, for the report.
WHAT = {
    "run_block_variant": "force pass: contact test over the list's pairs, gather, scatter, "
                         "wall contacts",
    "gr_forces": "force pass: the reductions over slabs and walls",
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
