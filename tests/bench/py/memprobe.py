"""The machine's memory at the sizes the engine's working sets take: the
stream rate of one and of two threads over buffers from inside a core's L2 to
beyond the shared cache (tests/bench/probe_memory.c, built here with the
system's cc and OpenMP). It shows where the cost per particle-step must rise
(the working set leaving the shared cache) and what two threads share."""
import json
import os
import shutil
import subprocess

BENCH = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(args):
    from bench import load, save
    res = load(args.out, "memory")
    if res and "memory" not in args.redo:
        return res
    cc = shutil.which("cc") or shutil.which("gcc")
    if not cc:
        print("memory probe: no C compiler, skipped")
        return {}
    d = os.path.join(args.out, "memory")
    os.makedirs(d, exist_ok=True)
    exe = os.path.join(d, "probe_memory")
    subprocess.check_call([cc, "-O2", "-fopenmp", "-o", exe,
                           os.path.join(BENCH, "probe_memory.c")])
    out = subprocess.run([exe], capture_output=True, text=True, check=True).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    res = {"rows": [{k: r[k] for k in ("bytes", "threads", "gb_per_s")} for r in rows]}
    save(args.out, "memory", res)
    return res
