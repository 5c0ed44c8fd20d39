"""MPI scaling on this machine, side by side: Granary on 1 rank x 2 threads,
2 ranks x 1 thread (mpirun) and 1 rank x 1 thread, LIGGGHTS on 1 and 2 ranks
(`processors 1 1 2`: z slabs, as Granary's subdomains), at 14,000 grains (the
scaled silo, tests/bench/scenes/silo-bench.json) and at 3e5 grains (the
paper's silo, papersilo.py), each a few thousand steps of discharge from a
settled packing that both codes read (an H5MD particle file; LIGGGHTS gets it
as a data file). The configurations take turns, in a rotating order, and each
keeps its fastest run.

Measured: particle-steps/s, parallel efficiency (speed on c cores over c times
the 1-core speed of the same code), the peak RSS of every rank (each rank runs
under its own /usr/bin/time -v) over the grains, and from Granary's MPI runs
whatever the engine reports of its decomposition (ghost grains, halo bytes,
rebalances). Whether the result files of every Granary configuration are
bitwise identical (every dataset and attribute but the run's own timings and
layout) and the flow rate and v_z(r) of each.

The ghost counts are also computed from the geometry (the engine's slabs: the
grains sorted by cell layer of side d + skin, cut into slabs of equal count,
at most one per 1,024 grains or 64), and the model in scalemodel.py is fitted
to these numbers."""
import json
import math
import os
import re
import subprocess
import time

import numpy as np

import granary
import liggghts
import packings
import papersilo

BENCH = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = os.path.join(BENCH, "scenes")
D, RHO, DT, SKIN = 0.001, 2500.0, 5e-6, 0.15
TURNS = 3
PAIRS_PER_GRAIN = 5  # listed pairs per grain assumed for the gather's histories

CASES = {
    # grains: (silo radius, orifice diameter, timed steps, fields every)
    "14000": {"rs": 0.01, "orifice": 0.01, "steps": 5000, "fields_every": 500},
    "300000": {"rs": 0.015, "orifice": 0.015, "steps": 2000, "fields_every": 500},
}
# (code, ranks, threads, single steps): Granary's MPI runs take single steps
# (no sweeps of several steps on several ranks), so 1 x 1 also runs with
# `--sweep 1`: the baseline of the MPI runs' parallel efficiency and of the
# model's compute per particle-step.
CONFIGS = [("granary", 1, 2, False), ("granary", 2, 1, False), ("granary", 1, 1, False),
           ("granary", 1, 1, True), ("liggghts", 1, 1, False), ("liggghts", 2, 1, False)]

RSS_RE = granary.RSS_RE


def tag_of(code, ranks, threads, single=False):
    return "%s_r%dt%d%s" % (code[0], ranks, threads, "s1" if single else "")


def mpirun_prefix(ranks, oversubscribe=False):
    cmd = ["mpirun"]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    if oversubscribe:
        cmd.append("--oversubscribe")
    return cmd + ["-np", str(ranks), "--bind-to", "none"]


def timed(cmd, ranks, timing_base, log, cwd=None, env=None):
    """Runs cmd (its ranks under mpirun when ranks > 1), each rank under its
    own /usr/bin/time -v writing timing_base.RANK. Returns (rc, wall s, the
    peak RSS of each rank in kB, CPU s of all ranks)."""
    for old in [timing_base + ".%d" % r for r in range(max(ranks, 1))]:
        if os.path.exists(old):
            os.remove(old)
    if ranks > 1:
        wrap = ["sh", "-c", 'exec /usr/bin/time -v -o "$0.$OMPI_COMM_WORLD_RANK" "$@"', timing_base]
        full = mpirun_prefix(ranks) + wrap + cmd
    else:
        full = ["/usr/bin/time", "-v", "-o", timing_base + ".0"] + cmd
    t0 = time.monotonic()
    with open(log, "w") as so:
        rc = subprocess.call(full, stdout=so, stderr=subprocess.STDOUT, cwd=cwd, env=env)
    wall = time.monotonic() - t0
    rss, cpu = [], 0.0
    for r in range(max(ranks, 1)):
        p = timing_base + ".%d" % r
        if not os.path.exists(p):
            rss.append(None)
            continue
        text = open(p).read()
        m = RSS_RE.search(text)
        rss.append(int(m.group(1)) if m else None)
        cpu += liggghts.cpu_seconds(text)
    return rc, wall, rss, cpu


# ---------------------------------------------------------------- packings

def packing_14000(args, cli):
    """Granary's own settled packing of the scaled silo (silo-bench.json: the
    shorthand's fill and settle stages, then saved) as an H5MD file."""
    d = os.path.join(args.out, "scaling")
    os.makedirs(d, exist_ok=True)
    out = os.path.join(d, "packing_14000.h5")
    info_path = os.path.join(d, "packing_14000.json")
    if os.path.exists(out) and os.path.exists(info_path) and "packing" not in args.redo:
        with open(info_path) as f:
            return out, json.load(f)
    text = subprocess.check_output([cli, "expand", os.path.join(SCENES, "silo-bench.json")])
    scene = json.loads(text)
    names = [s["type"] for s in scene["stages"]]
    scene["stages"] = scene["stages"][:names.index("settle") + 1]
    scene["outputs"]["particles"] = {"every": 0}
    scene["outputs"]["fields"] = {"every": 0}
    sp = os.path.join(d, "prepare_14000.json")
    with open(sp, "w") as f:
        json.dump(scene, f)
    state = os.path.join(d, "settled_14000.state.h5")
    r = granary.run(cli, sp, os.path.join(d, "prepare_14000.h5"), d, "prepare_14000", 2,
                    ["--save-packing", state, "--save-at", "settle"])
    pos, rad = papersilo.state_to_h5md(state, out)
    info = {"grains": int(len(pos)), "settled_top": float(np.max(pos[:, 2] + rad)), "run": r}
    with granary.open_h5(os.path.join(d, "prepare_14000.h5")) as f:
        st = f["/stages"]
        info["stages"] = {st["name"][i].decode().strip("\0"): float(st["end_time"][i] - st["begin_time"][i])
                          for i in range(len(st["name"]))}
    with open(info_path, "w") as f:
        json.dump(info, f, indent=1, default=float)
    return out, info


def read_packing(path):
    import h5py
    with h5py.File(path, "r") as f:
        return f["particles/grains/position"][()], f["particles/grains/radius"][()]


# ---------------------------------------------------------------- scenes

def timing_scene(path, packing, case):
    """The discharge from the packing through the open orifice for the case's
    steps: one discharge stage (no stall end), series every 5e-4 s, fields
    every fields_every steps."""
    c = CASES[case]
    pos, rad = read_packing(packing)
    top = float(np.max(pos[:, 2] + rad))
    scene = {
        "name": "scaling-%s" % case,
        "seed": 1,
        "materials": {"grain": {"youngs_modulus": 7e7, "poisson_ratio": 0.25, "density": RHO}},
        "contacts": [{"between": ["grain", "grain"], "restitution": 0.95, "friction": 0.5}],
        "grains": {"list": {"material": "grain", "file": os.path.relpath(packing, os.path.dirname(path))}},
        "walls": [
            {"name": "wall", "type": "cylinder", "material": "grain", "center": [0, 0],
             "radius": c["rs"], "z_min": 0.0, "z_max": top + 10 * D},
            {"name": "base", "type": "base", "material": "grain", "center": [0, 0], "z": 0.0,
             "orifice_diameter": c["orifice"]},
        ],
        "stages": [{"name": "discharge", "type": "discharge", "max_time": c["steps"] * DT,
                    "stall_time": 0, "timeout_is_error": False}],
        "outputs": {"series_interval": 5e-4, "fields": {"every": c["fields_every"]}},
        "numerics": {"dt": DT},
    }
    with open(path, "w") as f:
        json.dump(scene, f, indent=1)


# ---------------------------------------------------------------- runs

RANKS_RE = re.compile(r"ranks\s+(\d+): rank 0 slabs (\d+)-(\d+) of (\d+), (\d+) cuts, exchange "
                      r"(\d+) ghosts ([0-9.eE+]+) bytes per step; faces at z =([^m]*) m")


COMM_RE = re.compile(r"rank 0 communication\s+([0-9.]+) s in the steps' exchanges, ([0-9.]+) s in "
                     r"(\d+) whole-store gathers \(([0-9.]+) MB in\)")


ROOT_RE = re.compile(r"([0-9.]+) s in (\d+) gathers onto rank 0 \(([0-9.]+) MB in\)")
MEANS_RE = re.compile(r"ranks' means\s+([0-9.]+) ghosts and ([0-9.]+) bytes exchanged per step on "
                      r"rank 0; busy ([0-9.]+) s on the busiest rank, ([0-9.]+) s")
REBUILD_RE = re.compile(r"rank 0 rebuilds\s+holds (\d+) of (\d+) grains, received (\d+) from other "
                        r"ranks in (\d+) rebuilds, ([0-9.]+) s")


def mpi_report(text):
    """What `granary run` prints of the decomposition on several ranks (its
    `ranks` line: rank 0's slabs, the cuts made, one per rebuild, rank 0's
    ghosts and exchange bytes per step, the faces' heights), the lines kept
    verbatim."""
    lines = [ln.rstrip() for ln in text.splitlines()
             if ln.startswith("ranks ") or ln.startswith("rank 0 communication")
             or ln.startswith("rank 0 rebuilds") or ln.startswith("ranks' means")]
    out = {"lines": lines}
    m = ROOT_RE.search(text)
    if m:
        out.update({"root_gather_s": float(m.group(1)), "root_gathers": int(m.group(2)),
                    "root_gather_mb": float(m.group(3))})
    m = MEANS_RE.search(text)
    if m:
        out.update({"mean_ghosts": float(m.group(1)), "mean_exchange_bytes": float(m.group(2)),
                    "busy_max_s": float(m.group(3)), "busy_min_s": float(m.group(4))})
    m = REBUILD_RE.search(text)
    if m:
        out.update({"rank0_held": int(m.group(1)), "grains": int(m.group(2)),
                    "migrated": int(m.group(3)), "rebuilds": int(m.group(4)),
                    "rebuild_s": float(m.group(5))})
    m = COMM_RE.search(text)
    if m:
        out.update({"step_comm_s": float(m.group(1)), "sync_s": float(m.group(2)),
                    "syncs": int(m.group(3)), "sync_mb": float(m.group(4))})
    m = RANKS_RE.search(text)
    if m:
        out.update({"ranks": int(m.group(1)), "rank0_slabs": [int(m.group(2)), int(m.group(3))],
                    "slabs": int(m.group(4)), "cuts": int(m.group(5)),
                    "rank0_ghosts": int(m.group(6)), "rank0_exchange_bytes": float(m.group(7)),
                    "faces_z": [float(x) for x in m.group(8).split()]})
    return out


def run_granary(cli, scene, result, d, tag, ranks, threads, single=False):
    cmd = [cli, "run", scene, "-o", result, "--threads", str(threads)]
    if single:
        cmd += ["--sweep", "1"]
    log = os.path.join(d, "stdout_%s.txt" % tag)
    load0 = os.getloadavg()[0]
    rc, wall, rss, cpu = timed(cmd, ranks, os.path.join(d, "time_%s" % tag), log)
    text = open(log, errors="replace").read()
    if rc != 0:
        raise RuntimeError("granary %s failed (%d): see %s" % (tag, rc, log))
    out = {"code": "granary", "ranks": ranks, "threads": threads, "single_steps": single,
           "wall_s": wall,
           "peak_rss_kb_per_rank": rss, "cpu_s": cpu, "load_before": load0,
           "load_after": os.getloadavg()[0]}
    m = granary.PSTEPS_RE.search(text)
    out["particle_steps_per_s"] = float(m.group(1)) if m else float("nan")
    m = granary.WALL_RE.search(text)
    out["cli_wall_s"] = float(m.group(1)) if m else float("nan")
    m = granary.ENGINE_RE.search(text)
    if m:
        out["engine_mb"] = float(m.group(1))
        out["engine_bytes_per_grain"] = float(m.group(2))
    m = granary.PARTS_RE.search(text)
    if m:
        import re
        out["parts_s"] = {k: float(v) for k, v in re.findall(r"(\w+) ([0-9.]+) s", m.group(1))}
    out["mpi"] = mpi_report(text)
    return out


def neighbour_builds(log):
    """LIGGGHTS' count of neighbour-list builds in a run's log (its last run)."""
    import re
    n = None
    for line in open(log, errors="replace"):
        m = re.match(r"Neighbor list builds = (\d+)", line)
        if m:
            n = int(m.group(1))
    return n


def run_liggghts(case, data, meshdir, d, tag, ranks, n0):
    c = CASES[case]
    v = {"out": d, "data": data, "nsteps": c["steps"], "tag": tag, "px": 1, "py": 1, "pz": ranks,
         "Ds": 2 * c["rs"], "D": c["orifice"], "meshdir": meshdir}
    cmd = liggghts.command("silo_scaling.in", 1, v)  # ranks added by timed()
    log = os.path.join(d, "stdout_%s.txt" % tag)
    load0 = os.getloadavg()[0]
    rc, wall, rss, cpu = timed(cmd, ranks, os.path.join(d, "time_%s" % tag), log, cwd=d)
    if rc != 0:
        raise RuntimeError("liggghts %s failed (%d): see %s" % (tag, rc, log))
    out = {"code": "liggghts", "ranks": ranks, "threads": 1, "wall_s": wall,
           "peak_rss_kb_per_rank": rss, "cpu_s": cpu, "load_before": load0,
           "load_after": os.getloadavg()[0], "layout": "1 1 %d" % ranks}
    log = os.path.join(d, "scaling_%s.log" % tag)
    out.update(liggghts.loop_times(log, n0))
    out["neighbour_builds"] = neighbour_builds(log)
    return out


# ---------------------------------------------------------------- results

def compare_results(a, b):
    """Entries that differ between two result files (or exist in one only),
    by tests/mpi/compare_results.py's rule (every dataset and attribute but
    those describing the run itself)."""
    import sys
    sys.path.insert(0, os.path.join(os.path.dirname(BENCH), "mpi"))
    import compare_results as cr
    diff, n, skipped = cr.differing(a, b)
    return {"identical": not diff, "differing": diff[:40], "n_differing": len(diff),
            "compared": n, "skipped": sorted(skipped)}


def granary_flow(path, case):
    """Flow rate (slope of the discharged count over the run) and v_z(r) at
    z = D/2 and Ds/2 from /fields (count-weighted over all snapshots)."""
    c = CASES[case]
    t, _, silo = granary.read_series(path)
    dis = silo[0] - np.asarray(silo, float)
    q = float(np.polyfit(t, dis, 1)[0]) if len(t) >= 3 else float("nan")
    out = {"rate": q, "discharged": float(dis[-1]), "series_points": int(len(t))}
    with granary.open_h5(path) as f:
        if "/fields/vz" in f and f["/fields/vz"].shape[0]:
            g = f["/fields"]
            b, z0 = float(g.attrs["bin_size"]), float(g.attrs["z0"])
            cnt, vz = g["count"][()].astype(float), g["vz"][()].astype(float)
            prof = {}
            for name, z in (("D/2", 0.5 * c["orifice"]), ("Ds/2", c["rs"])):
                iz = int(math.floor((z - z0) / b))
                if not 0 <= iz < cnt.shape[1]:
                    continue
                w = cnt[:, iz, :]
                s = np.sum(w * vz[:, iz, :], axis=0)
                n = np.sum(w, axis=0)
                with np.errstate(invalid="ignore", divide="ignore"):
                    prof[name] = {"z": z, "r": ((np.arange(len(n)) + 0.5) * b).tolist(),
                                  "vz": np.where(n > 0, s / np.maximum(n, 1), np.nan).tolist(),
                                  "count": n.tolist(), "snapshots": int(cnt.shape[0])}
            out["profiles"] = prof
    return out


def liggghts_flow(d, tag):
    path = os.path.join(d, "series_%s.txt" % tag)
    if not os.path.exists(path):
        return {}
    t, _, silo = liggghts.read_series(path)
    dis = silo[0] - np.asarray(silo, float)
    return {"rate": float(np.polyfit(t, dis, 1)[0]) if len(t) >= 3 else float("nan"),
            "discharged": float(dis[-1]), "series_points": int(len(t))}


# ---------------------------------------------------------------- geometry

def slabs_of(z, rmax=0.5 * D, skin=SKIN * D):
    """The engine's slab cut (core/src/neighbour.c cut_slabs) of grains at
    heights z: cell layers of side 2 rmax + skin from the lowest centre, slabs
    of whole layers balanced by grain count, max(64, n / 1024) of them (at most
    512, even, at most one per layer). Returns the slab of every grain, sorted
    by z, and the slabs' grain counts."""
    z = np.sort(np.asarray(z, float))
    n = len(z)
    cell = 2 * rmax + skin
    layer = np.floor((z - z[0]) / cell).astype(int)
    layers = int(layer[-1]) + 1
    want = max(64, n // 1024)
    want = min(want, 512)
    ns = min(layers, want)
    if ns > 1:
        ns &= ~1
    if n < 4096 or ns < 2:
        ns = 1
    starts = [0]
    per_layer_start = np.searchsorted(layer, np.arange(layers + 1))
    L = 0
    for k in range(1, ns):
        target = n * k // ns
        lk = L + 1
        lmax = layers - (ns - k)
        while lk < lmax and per_layer_start[lk] < target:
            lk += 1
        starts.append(int(per_layer_start[lk]))
        L = lk
    starts.append(n)
    counts = np.diff(starts)
    return counts, layers, cell


def ghost_geometry(packing, ranks_list=(2, 4, 8, 16, 32, 64, 128, 256)):
    """Per rank count: the cut of the slabs into contiguous ranges of equal
    grain count (the engine cuts by measured cost; at rest that is close to the
    count), the ghosts a face moves each step (the slab on each side of it),
    the largest rank's share over the mean (slab granularity), and whether
    every rank gets a slab."""
    pos, _ = read_packing(packing)
    counts, layers, cell = slabs_of(pos[:, 2])
    ns = len(counts)
    cum = np.concatenate([[0], np.cumsum(counts)])
    n = int(cum[-1])
    out = {"grains": n, "slabs": ns, "layers": layers, "cell_m": cell,
           "grains_per_slab_mean": float(np.mean(counts)), "per_ranks": {}}
    for p in ranks_list:
        if p > ns:
            out["per_ranks"][str(p)] = {"possible": False}
            continue
        # cut k: the first slab boundary at or past k n / p, leaving room
        cuts = [0]
        for k in range(1, p):
            j = int(np.searchsorted(cum, k * n / p))
            j = max(j, cuts[-1] + 1)
            j = min(j, ns - (p - k))
            cuts.append(j)
        cuts.append(ns)
        share = np.array([cum[cuts[r + 1]] - cum[cuts[r]] for r in range(p)], float)
        ghosts = [int(counts[cuts[r] - 1] + counts[cuts[r]]) for r in range(1, p)]
        out["per_ranks"][str(p)] = {
            "possible": True, "imbalance": float(share.max() / share.mean()),
            "ghosts_per_face_mean": float(np.mean(ghosts)),
            "ghosts_per_face_max": int(np.max(ghosts)),
            "grains_per_rank": float(n / p)}
    return out


# ---------------------------------------------------------------- driver

def prepare(args, cli):
    """Packings, scenes and LIGGGHTS data files of both cases."""
    d = os.path.join(args.out, "scaling")
    os.makedirs(d, exist_ok=True)
    prep = {}
    for case in CASES:
        if int(case) > args.max_size:
            continue
        if case == "14000":
            packing, info = packing_14000(args, cli)
        else:
            packing, info = papersilo.packing(args, cli, int(case))
        cd = os.path.join(d, "n%s" % case)
        os.makedirs(cd, exist_ok=True)
        scene = os.path.join(cd, "scene.json")
        timing_scene(scene, packing, case)
        data = os.path.join(cd, "packing.data")
        if not os.path.exists(data) or "packing" in args.redo:
            pos, _ = read_packing(packing)
            packings.write_data(data, pos, CASES[case]["rs"])
        meshdir = os.path.join(cd, "mesh")
        papersilo_meshes(meshdir, CASES[case])
        prep[case] = {"packing": packing, "info": info, "scene": scene, "data": data,
                      "meshdir": meshdir, "dir": cd}
    return prep


def papersilo_meshes(d, c):
    import sys
    os.makedirs(d, exist_ok=True)
    subprocess.check_call([sys.executable, os.path.join(BENCH, "liggghts", "make_meshes.py"), d,
                           str(0.5 * c["orifice"]), str(c["rs"] + 0.5 * D), "128", "2"])


def find_probe_mpi(cli, root):
    """probe_mpi from the CLI's build tree, else from the repository's build/."""
    build = os.path.dirname(os.path.dirname(os.path.abspath(cli)))
    for b in (build, os.path.join(root, "build")):
        p = os.path.join(b, "tests", "bench", "probe_mpi")
        if os.access(p, os.X_OK):
            return p
    return None


def probe_mpi(exe, n, slab, d, tag, ranks=2):
    """The decomposition's MPI calls timed alone (tests/bench/probe_mpi.c) for
    n grains in slabs of `slab`: {halo, reduce, gather: seconds, bytes}."""
    log = os.path.join(d, "probe_%s.jsonl" % tag)
    cmd = mpirun_prefix(ranks) + [exe, str(int(n)), str(int(slab)),
                                  str(PAIRS_PER_GRAIN), "50"]
    with open(log, "w") as so:
        rc = subprocess.call(cmd, stdout=so, stderr=subprocess.STDOUT)
    if rc != 0:
        return {"failed": rc}
    out = {"load_before": os.getloadavg()[0]}
    for line in open(log):
        if line.startswith("{"):
            x = json.loads(line)
            if "what" in x:
                out[x["what"]] = {"seconds": x["seconds"], "bytes_received": x["bytes_received"]}
    return out


def granary_has_mpi(cli):
    """Whether the CLI was built with MPI (ldd names an MPI library)."""
    try:
        text = subprocess.check_output(["ldd", cli], text=True)
    except (OSError, subprocess.CalledProcessError):
        return False
    return "libmpi" in text


def run(args, cli):
    from bench import load, save
    for item in filter(None, (getattr(args, "scaling_steps", "") or "").split(",")):
        case, steps = item.split(":")
        if case not in CASES or int(steps) < 1:
            raise SystemExit("--scaling-steps: %r is not CASE:STEPS with CASE one of %s"
                             % (item, ", ".join(CASES)))
        CASES[case]["steps"] = int(steps)
        CASES[case]["fields_every"] = max(1, min(CASES[case]["fields_every"], int(steps) // 4))
    name = getattr(args, "scaling_name", "scaling") or "scaling"
    res = load(args.out, name) or {}
    if res.get("complete") and "scaling" not in args.redo:
        return res
    prep = prepare(args, cli)
    has_mpi = granary_has_mpi(cli)
    res["granary_mpi"] = has_mpi
    res["cli"] = os.path.abspath(cli)
    res["session"] = args.session
    res["turns"] = args.turns
    res.setdefault("cases", {})
    for case, p in prep.items():
        r = res["cases"].setdefault(case, {})
        r["packing"] = p["info"]
        r["steps"] = CASES[case]["steps"]
        r["geometry"] = ghost_geometry(p["packing"])
    save(args.out, name, res)
    only = [t for t in (getattr(args, "scaling_configs", "") or "").split(",") if t]
    bad = [t for t in only if t not in [tag_of(*c) for c in CONFIGS]]
    if bad:
        raise SystemExit("--scaling-configs: unknown %s (tags: %s)"
                         % (", ".join(bad), ", ".join(tag_of(*c) for c in CONFIGS)))
    configs = [c for c in CONFIGS if (c[0] == "liggghts" or c[1] == 1 or has_mpi)
               and (not only or tag_of(*c) in only)]
    skipped = [tag_of(*c) for c in CONFIGS if c not in configs and (not only or tag_of(*c) in only)]
    if skipped:
        print("scaling: the granary CLI has no MPI: %s not run" % ", ".join(skipped))
    res["not_run"] = skipped
    root = os.path.dirname(os.path.dirname(BENCH))
    pexe = find_probe_mpi(cli, root)
    for turn in range(args.turns):
        order = configs[turn % len(configs):] + configs[:turn % len(configs)]
        for case, p in prep.items():
            r = res["cases"][case]
            runs = r.setdefault("runs", {})
            for code, ranks, threads, single in order:
                tag = tag_of(code, ranks, threads, single)
                if code == "granary":
                    out_h5 = os.path.join(p["dir"], "%s.h5" % tag)
                    x = run_granary(cli, p["scene"], out_h5, p["dir"], tag, ranks, threads, single)
                    x["steps"] = CASES[case]["steps"]
                    x["flow"] = granary_flow(out_h5, case)
                else:
                    x = run_liggghts(case, p["data"], p["meshdir"], p["dir"], tag, ranks,
                                     int(p["info"]["grains"]))
                    x["flow"] = liggghts_flow(p["dir"], tag)
                x["turn"] = turn
                prev = runs.get(tag, {}).get("all", []) if runs.get(tag, {}).get("session") == args.session else []
                allr = prev + [{k: v for k, v in x.items() if k not in ("flow",)}]
                best = dict(max(allr, key=lambda y: y.get("particle_steps_per_s") or 0))
                best["all"] = allr
                best["repeats"] = [y.get("particle_steps_per_s") for y in allr]
                best["session"] = args.session
                best["flow"] = x["flow"]
                runs[tag] = best
                print("scaling %s turn %d: %s %.3g particle-steps/s, RSS per rank %s kB"
                      % (case, turn + 1, tag, x.get("particle_steps_per_s") or float("nan"),
                         x.get("peak_rss_kb_per_rank")))
                save(args.out, name, res)
            if pexe:
                geo = r["geometry"]
                pr = probe_mpi(pexe, geo["grains"], geo["grains_per_slab_mean"], p["dir"],
                               "t%d" % turn)
                probes = r.setdefault("probe_mpi", [])
                if r.get("probe_session") != args.session:
                    probes[:] = []
                    r["probe_session"] = args.session
                probes.append(pr)
                print("scaling %s turn %d: probe_mpi %s" % (case, turn + 1, pr))
                save(args.out, name, res)
    # the result files against the 1 x 1 run's
    for case, p in prep.items():
        r = res["cases"][case]
        ref = os.path.join(p["dir"], "%s.h5" % tag_of("granary", 1, 1))
        cmp_ = {}
        for c in configs:
            tag = tag_of(*c)
            if c[0] != "granary" or tag == tag_of("granary", 1, 1):
                continue
            other = os.path.join(p["dir"], "%s.h5" % tag)
            if os.path.exists(ref) and os.path.exists(other):
                cmp_[tag] = compare_results(ref, other)
        r["bitwise"] = cmp_
    res["complete"] = True
    save(args.out, name, res)
    return res
