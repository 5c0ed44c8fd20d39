"""The result file of the paper's full scene (api/scenes/silo-paper.json:
Ds 30 mm, D 15 mm, 291,600 grains, fields every 5000 steps on 1 mm bins),
from a run of the same silo, orifice, outputs and numerics with a shorter
column (RUN_FILL_HEIGHT), which takes minutes instead of hours.

What the run gives, measured on its own result file:
- the bytes of each field snapshot (one deflated chunk per field and
  snapshot, read from the file's chunk index) against the bins that hold
  grains in it: a line, bytes = a + b * occupied bins;
- the bytes of the rest of the file (series, stages, packing, scene) per
  series row;
- the flow rate Q, which does not depend on the column's height (Beverloo,
  Janssen): it sets how long the full column takes to discharge.

The full scene's file is then the sum over its snapshots of that line, with
the column's top falling from the full fill height at the rate Q, plus the
series of the whole run. Its upper bound without any compression is given
beside it (every bin of every snapshot stored raw)."""
import copy
import json
import math
import os
import subprocess

import numpy as np

import granary

RUN_FILL_HEIGHT = 0.05  # m: about 40,000 grains in the 30 mm silo
THREADS = 2
FIELDS = ("count", "vz", "vr", "density", "pressure")


def _expand(cli, path):
    return json.loads(subprocess.check_output([cli, "expand", path]))


def _storage_bytes(f):
    """Bytes of every dataset in the file as stored (after the filters)."""
    import h5py
    sizes = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            sizes[name] = obj.id.get_storage_size()
    f.visititems(visit)
    return sizes


def _measure(path):
    with granary.open_h5(path) as f:
        fl = f["/fields"]
        count = fl["count"]
        nsnap = count.shape[0]
        per = np.zeros(nsnap)
        for name in FIELDS:
            ds = fl[name]
            for s in range(nsnap):
                per[s] += ds.id.get_chunk_info_by_coord((s, 0, 0)).size
        occupied = np.array([(count[s] > 0).sum() for s in range(nsnap)], float)
        sizes = _storage_bytes(f)
        field_bytes = sum(v for k, v in sizes.items() if k.startswith("fields/"))
        series_rows = f["/observables/grains/step"].shape[0]
        nz, nr = count.shape[1], count.shape[2]
    total = os.path.getsize(path)
    return {"snapshots": int(nsnap), "nz": int(nz), "nr": int(nr),
            "snapshot_bytes": per.tolist(), "occupied_bins": occupied.tolist(),
            "field_bytes": int(field_bytes), "file_bytes": int(total),
            "other_bytes": int(total - field_bytes), "series_rows": int(series_rows)}


def run(args, cli, root):
    from bench import load, save
    res = load(args.out, "resultsize") or {}
    if res.get("run") and "resultsize" not in args.redo:
        return res
    d = os.path.join(args.out, "resultsize")
    os.makedirs(d, exist_ok=True)
    paper_path = os.path.join(root, "api", "scenes", "silo-paper.json")
    with open(paper_path) as fp:
        paper = json.load(fp)
    small = copy.deepcopy(paper)
    small["name"] = "silo-paper-short-column"
    small["silo"]["fill_height"] = RUN_FILL_HEIGHT
    sp = os.path.join(d, "short.json")
    with open(sp, "w") as fp:
        json.dump(small, fp, indent=1)
    h5 = os.path.join(d, "short.h5")
    r = granary.run(cli, sp, h5, d, "short", THREADS)
    m = _measure(h5)
    der = granary.read_derived(h5)
    m["steady_rate"] = float(der.get("derived.steady_rate", float("nan")))
    m["beverloo_rate"] = float(der.get("derived.beverloo_rate", float("nan")))
    with granary.open_h5(h5) as f:
        st = f["/stages"]
        names = [x.decode() if isinstance(x, bytes) else str(x) for x in st["type"][()]]
        times = st["end_time"][()] - st["begin_time"][()]
        m["stage_seconds"] = {n.strip("\0"): float(t) for n, t in zip(names, times)}
        m["grains"] = int(f["/parameters"].attrs["total_grains"])
    os.remove(h5)
    m["wall_s"] = r.get("cli_wall_s")
    res["run"] = m
    res["paper"] = _expand(cli, paper_path)
    save(args.out, "resultsize", res)
    return res


def predict(res):
    """The paper scene's result file from the short column's measurements."""
    m, paper = res["run"], res["paper"]
    occ = np.asarray(m["occupied_bins"])
    b = np.asarray(m["snapshot_bytes"])
    slope, icept = np.polyfit(occ, b, 1)
    out = paper["outputs"]
    dt = paper["numerics"]["dt"]
    bin_size = out["fields"]["bin_size"]
    every = out["fields"]["every"]
    fill = paper["grains"]["fill"]
    n = fill["count"]
    radius = next(w["radius"] for w in paper["walls"] if w["type"] == "cylinder")
    nr = math.ceil(radius / bin_size - 1e-9)
    # the packing's height in bin rows, at the short run's grains per row
    grains_per_row = m["grains"] / (m["nz"] - 2)
    height_rows = n / grains_per_row
    nz = math.ceil(height_rows) + 2
    q = m["steady_rate"]
    t_dis = n / q
    snap_dt = every * dt
    nsnap = int(t_dis / snap_dt) + 1 + int(paper["stages"][-1].get("stall_time", 0) / snap_dt)
    ts = np.arange(nsnap) * snap_dt
    rows = np.clip(height_rows * (1 - ts / t_dis), 0, None)
    occ_paper = np.minimum(rows, nz) * nr * (occ.max() / (nr * (m["nz"] - 2)))
    field_bytes = float(np.sum(icept + slope * occ_paper))
    # the rest grows with the series: pour and settle scale with the count
    per_row = m["other_bytes"] / max(m["series_rows"], 1)
    pre = sum(v for k, v in m["stage_seconds"].items() if k != "discharge")
    run_s = pre * n / m["grains"] + t_dis + paper["stages"][-1].get("stall_time", 0)
    series_rows = run_s / out["series_interval"]
    other = per_row * series_rows
    raw = nsnap * nz * nr * len(FIELDS) * 4
    return {"slope_bytes_per_bin": slope, "intercept_bytes": icept, "nz": nz, "nr": nr,
            "snapshots": nsnap, "discharge_s": t_dis, "field_bytes": field_bytes,
            "other_bytes": other, "total_bytes": field_bytes + other,
            "raw_field_bytes": raw, "run_s": run_s}
