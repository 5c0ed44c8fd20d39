"""Running the `granary` CLI and reading its result files (layout: api/RESULTS.md)."""
import json
import os
import re
import subprocess
import time

import numpy as np

from liggghts import cpu_seconds

PSTEPS_RE = re.compile(r"particle-steps/s\s+([0-9.eE+-]+)")
WALL_RE = re.compile(r"wall time\s+([0-9.eE+-]+) s")
RSS_RE = re.compile(r"Maximum resident set size \(kbytes\): (\d+)")
ENGINE_RE = re.compile(r"engine memory\s+([0-9.eE+-]+) MB \(([0-9.]+) bytes per grain\)")
PARTS_RE = re.compile(r"time per part\s+(.*)")


def find_cli(root):
    """The granary binary: $GRANARY, else the first build tree of the repo that has one."""
    env = os.environ.get("GRANARY")
    if env:
        return env if os.access(env, os.X_OK) else None
    for sub in ("build-bench", "build"):
        p = os.path.join(root, sub, "api", "granary")
        if os.access(p, os.X_OK):
            return p
    return None


def run(cli, scene, result, out_dir, tag, threads, extra=()):
    """`granary run SCENE -o RESULT --threads N [extra]` under /usr/bin/time -v.
    Returns the CLI's particle-steps/s and wall time, our wall time, peak RSS
    (kB) and the load average before."""
    os.makedirs(out_dir, exist_ok=True)
    timing = os.path.join(out_dir, "time_%s.txt" % tag)
    log = os.path.join(out_dir, "stdout_%s.txt" % tag)
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    with open(log, "w") as so:
        rc = subprocess.call(["/usr/bin/time", "-v", "-o", timing, cli, "run", scene, "-o", result,
                              "--threads", str(threads), "--quiet"] + list(extra),
                             stdout=so, stderr=subprocess.STDOUT)
    wall = time.monotonic() - t0
    if rc != 0:
        raise RuntimeError("granary run %s (%s) failed with %d: see %s" % (scene, tag, rc, log))
    text = open(log).read()
    out = {"wall_s": wall, "load_before": load0, "threads": threads}
    m = PSTEPS_RE.search(text)
    out["particle_steps_per_s"] = float(m.group(1)) if m else float("nan")
    m = WALL_RE.search(text)
    out["cli_wall_s"] = float(m.group(1)) if m else float("nan")
    m = ENGINE_RE.search(text)
    if m:
        out["engine_mb"] = float(m.group(1))
        out["engine_bytes_per_grain"] = float(m.group(2))
    m = PARTS_RE.search(text)
    if m:  # "neighbours 0.26 s, forces 3.12 s, ..."
        out["parts_s"] = {k: float(v) for k, v in re.findall(r"(\w+) ([0-9.]+) s", m.group(1))}
    text = open(timing).read()
    m = RSS_RE.search(text)
    out["peak_rss_kb"] = int(m.group(1)) if m else None
    out["cpu_s"] = cpu_seconds(text)
    out["load_after"] = os.getloadavg()[0]
    return out


def open_h5(path):
    import h5py  # Debian python3-h5py; imported here so LIGGGHTS-only runs need no h5py
    return h5py.File(path, "r")


def discharge_rows(f):
    """(begin_step, end_step) of the last discharge stage."""
    st = f["/stages"]
    types = [t.decode() if isinstance(t, bytes) else str(t) for t in st["type"][()]]
    idx = [i for i, t in enumerate(types) if t.strip("\0") == "discharge"]
    if not idx:
        return None
    i = idx[-1]
    return int(st["begin_step"][i]), int(st["end_step"][i])


def read_series(path):
    """t (s from the discharge's start), grains in the scene, grains in the silo,
    over the discharge stage."""
    with open_h5(path) as f:
        rows = discharge_rows(f)
        step = f["/observables/grains/step"][()]
        time_ = f["/observables/grains/time"][()]
        grains = f["/observables/grains/value"][()]
        silo = f["/observables/grains_in_silo/value"][()]
        if rows:
            sel = (step >= rows[0]) & (step <= rows[1])
            step, time_, grains, silo = step[sel], time_[sel], grains[sel], silo[sel]
        return time_ - time_[0], grains, silo


def read_derived(path):
    with open_h5(path) as f:
        out = {}
        for g in ("/derived", "/packing"):
            if g in f:
                for k, v in f[g].attrs.items():
                    out[g.strip("/") + "." + k] = v.decode() if isinstance(v, bytes) else float(v) \
                        if np.ndim(v) == 0 and not isinstance(v, (str,)) else v
        return out


def particle_frames(path):
    """Yields (step, positions [n][3], velocities [n][3], radii [n]) of the grains
    present in each /particles frame."""
    with open_h5(path) as f:
        if "/particles/grains" not in f:
            return
        g = f["/particles/grains"]
        steps = g["position/step"][()]
        for k in range(len(steps)):
            ids = g["id/value"][k]
            present = ids >= 0
            yield (int(steps[k]), g["position/value"][k][present], g["velocity/value"][k][present],
                   g["radius/value"][k][present])


def trajectory(path):
    """Every-frame particle data of a contact scene: dict row -> array [frames][13]
    (step, x y z, vx vy vz, wx wy wz, then NaN for forces, which the file does not hold)."""
    with open_h5(path) as f:
        g = f["/particles/grains"]
        steps = g["position/step"][()]
        pos, vel, omg = g["position/value"][()], g["velocity/value"][()], \
            g["angular_velocity/value"][()]
        ids = g["id/value"][()]
    out = {}
    for row in range(pos.shape[1]):
        keep = ids[:, row] >= 0
        a = np.full((int(keep.sum()), 13), np.nan)
        a[:, 0] = steps[keep]
        a[:, 1:4] = pos[keep, row]
        a[:, 4:7] = vel[keep, row]
        a[:, 7:10] = omg[keep, row]
        out[row] = a
    return out


def scene_grains(scene_path):
    """The explicit grains of a general-form scene (for the contact cases)."""
    with open(scene_path) as f:
        s = json.load(f)
    return s["grains"]["list"]
