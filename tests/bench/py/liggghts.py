"""Running LIGGGHTS (Debian's `liggghts`, OpenMPI's mpirun) and reading what it
writes: run logs (loop times), the discharge series and the dump snapshots."""
import glob
import os
import re
import subprocess
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
INPUTS = os.path.join(os.path.dirname(HERE), "liggghts")

LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
RSS_RE = re.compile(r"Maximum resident set size \(kbytes\): (\d+)")


def command(input_name, ranks, variables):
    """The command line running one input on `ranks` MPI ranks (1 = no mpirun)."""
    # (no "-screen none": LIGGGHTS 3.8 mesh fixes print to the screen unchecked and crash)
    cmd = ["liggghts", "-echo", "none",
           "-in", os.path.join(INPUTS, input_name), "-var", "indir", INPUTS]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "-np", str(ranks), "--bind-to", "none"] + cmd
    return cmd


def run(input_name, ranks, variables, out_dir, tag):
    """Runs under /usr/bin/time -v; returns wall seconds, the peak RSS of the
    largest process (kB; one rank), the load average before, and the log name."""
    os.makedirs(out_dir, exist_ok=True)
    timing = os.path.join(out_dir, "time_%s.txt" % tag)
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    with open(os.path.join(out_dir, "stdout_%s.txt" % tag), "w") as so:
        rc = subprocess.call(["/usr/bin/time", "-v", "-o", timing] + command(input_name, ranks, variables),
                             stdout=so, stderr=subprocess.STDOUT, cwd=out_dir)
    wall = time.monotonic() - t0
    if rc != 0:
        raise RuntimeError("liggghts %s (%s) failed with %d: see %s" % (input_name, tag, rc, out_dir))
    with open(timing) as f:
        text = f.read()
    m = RSS_RE.search(text)
    return {"wall_s": wall, "peak_rss_kb": int(m.group(1)) if m else None, "cpu_s": cpu_seconds(text),
            "load_before": load0, "load_after": os.getloadavg()[0], "ranks": ranks}


def cpu_seconds(time_v_text):
    """User + system CPU seconds from /usr/bin/time -v (all processes): on a shared,
    overloaded machine a steadier measure of the work than the wall time."""
    total = 0.0
    for key in ("User time (seconds):", "System time (seconds):"):
        i = time_v_text.find(key)
        if i >= 0:
            total += float(time_v_text[i + len(key):].split()[0])
    return total


def loop_times(log_path, atoms_before):
    """Sums the runs of a log: steps, loop seconds and particle-steps (each run
    counted with the mean of its atom counts at start and end; `atoms_before` is
    the count before the first run)."""
    steps = 0
    seconds = 0.0
    psteps = 0.0
    prev = atoms_before
    with open(log_path, errors="replace") as f:
        for line in f:
            m = LOOP_RE.search(line)
            if not m:
                continue
            t, _, s, a = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
            steps += s
            seconds += t
            psteps += s * 0.5 * (prev + a)
            prev = a
    out = {"steps": steps, "loop_s": seconds, "particle_steps": psteps,
           "particle_steps_per_s": psteps / seconds if seconds > 0 else float("nan")}
    # LIGGGHTS' own breakdown of the last run: "Pair  time (%) = 13.7 (78.05)"
    parts = {}
    with open(log_path, errors="replace") as f:
        for line in f:
            m = re.match(r"(\w+)\s+time \(%\) = ([0-9.eE+-]+) \(([0-9.eE+-]+)\)", line)
            if m:
                parts[m.group(1).lower()] = float(m.group(3))
    if parts:
        out["parts_percent"] = parts
    return out


def read_series(path):
    """t, grains in the box, grains above the base (columns of series_TAG.txt)."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    return data[:, 0], data[:, 1], data[:, 2]


def read_settled(path):
    """The key/value line silo_prepare.in prints into settled.txt."""
    with open(path) as f:
        words = f.read().split()
    return {words[i]: float(words[i + 1]) for i in range(0, len(words) - 1, 2)}


def read_dump(path):
    """One `dump custom` snapshot: (step, dict column -> array)."""
    with open(path) as f:
        lines = f.readlines()
    step = int(lines[1])
    n = int(lines[3])
    cols = lines[8].split()[2:]
    data = np.loadtxt(lines[9:9 + n], ndmin=2) if n else np.zeros((0, len(cols)))
    return step, {c: data[:, i] for i, c in enumerate(cols)}


def dumps(directory):
    return sorted(glob.glob(os.path.join(directory, "dump.*")))


def read_traj(path):
    """Every-step dump of the contact cases: dict id -> array [steps][13]
    (step, x y z, vx vy vz, wx wy wz, fx fy fz)."""
    out = {}
    with open(path) as f:
        lines = f.readlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step = int(lines[i + 1])
            n = int(lines[i + 3])
            for row in lines[i + 9:i + 9 + n]:
                v = row.split()
                out.setdefault(int(v[0]), []).append([step] + [float(x) for x in v[1:13]])
            i += 9 + n
        else:
            i += 1
    return {k: np.array(v) for k, v in out.items()}
