"""The XDMF sidecar in ParaView. A short run with particle frames and field
snapshots through `granary run` writes RESULT.xdmf beside RESULT.h5; pvpython
(Debian paraview), headless, opens the sidecar with paraview.simple's
XDMFReader and must find: the file's frame times as its time steps, at each of
three times a particle block of N points with velocity, id and radius whose
positions and id range equal h5py's, and a field block of nr x nz cells whose
vz and count ranges (and vz cell by cell) equal h5py's for that snapshot. Skips (77) only when
pvpython is absent."""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import h5py  # Debian's python3-h5py
import numpy as np

import grd
import scenes

PVPYTHON = shutil.which("pvpython")
if not PVPYTHON:
    print("SKIP: pvpython not found (Debian package paraview; see api/RESULTS.md)")
    sys.exit(77)
CLI = os.environ.get("GRANARY_CLI", "granary")

PV_SCRIPT = r'''
import json, sys
from paraview.simple import XDMFReader, UpdatePipeline
from paraview import servermanager as sm
from vtk.util.numpy_support import vtk_to_numpy
r = XDMFReader(FileNames=[sys.argv[1]])
r.UpdatePipelineInformation()
out = {"times": list(r.TimestepValues), "at": []}
for t in json.loads(sys.argv[2]):
    UpdatePipeline(time=t, proxy=r)
    d = sm.Fetch(r)
    at = {}
    for i in range(d.GetNumberOfBlocks()):
        b = d.GetBlock(i)
        name = d.GetMetaData(i).Get(d.NAME())
        pd, cd = b.GetPointData(), b.GetCellData()
        e = {"points": b.GetNumberOfPoints(), "cells": b.GetNumberOfCells(),
             "point_arrays": sorted(pd.GetArrayName(j) for j in range(pd.GetNumberOfArrays())),
             "cell_arrays": sorted(cd.GetArrayName(j) for j in range(cd.GetNumberOfArrays())),
             "bounds": list(b.GetBounds())}
        if name == "particles":
            e["positions"] = vtk_to_numpy(b.GetPoints().GetData()).tolist()
            e["id_range"] = list(pd.GetArray("id").GetRange())
        if name == "fields":
            e["vz_range"] = list(cd.GetArray("vz").GetRange())
            e["count_range"] = list(cd.GetArray("count").GetRange())
            e["vz"] = vtk_to_numpy(cd.GetArray("vz")).tolist()
            e["dims"] = list(b.GetDimensions())
        at[name] = e
    out["at"].append(at)
print("RESULT " + json.dumps(out))
'''

tmp = tempfile.mkdtemp(prefix="granary-pv-")
try:
    scene = os.path.join(tmp, "frames.json")
    with open(scene, "w") as f:
        json.dump(scenes.frames_silo(every=500), f)
    out = os.path.join(tmp, "frames.h5")
    xdmf = os.path.join(tmp, "frames.xdmf")
    p = subprocess.run([CLI, "run", scene, "-o", out, "--threads", "1", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    grd.check(p.returncode == 0, f"granary run exits 0 (got {p.returncode}: {p.stderr[-200:]})")
    grd.check(os.path.exists(xdmf), "the XDMF sidecar is written beside the result")

    with h5py.File(out, "r") as f:
        pt = f["/particles/grains/position/time"][()]
        pos = f["/particles/grains/position/value"][()]
        ids = f["/particles/grains/id/value"][()]
        ft = f["/fields/time"][()]
        vz = f["/fields/vz"][()]
        count = f["/fields/count"][()]
        nr, nz = int(f["/fields"].attrs["nr"]), int(f["/fields"].attrs["nz"])
        b, z0 = float(f["/fields"].attrs["bin_size"]), float(f["/fields"].attrs["z0"])
    n = pos.shape[1]
    picks = sorted({0, len(pt) // 2, len(pt) - 1})

    # moved elsewhere with its result: the sidecar names the file relatively
    moved = os.path.join(tmp, "moved")
    os.mkdir(moved)
    for x in (out, xdmf):
        shutil.move(x, moved)
    script = os.path.join(tmp, "pv.py")
    with open(script, "w") as f:
        f.write(PV_SCRIPT)
    q = subprocess.run([PVPYTHON, "--force-offscreen-rendering", script,
                        os.path.join(moved, "frames.xdmf"), json.dumps([float(pt[k]) for k in picks])],
                       capture_output=True, text=True, timeout=300)
    line = [l for l in q.stdout.splitlines() if l.startswith("RESULT ")]
    grd.check(q.returncode == 0 and line, f"pvpython reads the sidecar (exit {q.returncode}: "
              f"{q.stderr.strip()[-300:]})")
    if line:
        pv = json.loads(line[0][len("RESULT "):])
        want = sorted(set(pt.tolist()) | set(ft.tolist()))
        grd.check(len(pv["times"]) == len(want) and np.allclose(pv["times"], want, rtol=1e-12),
                  f"{len(pv['times'])} time steps, the frames' and snapshots' times ({len(want)})")
        for k, at in zip(picks, pv["at"]):
            par, fld = at.get("particles", {}), at.get("fields", {})
            grd.check(par.get("points") == n and
                      par.get("point_arrays") == ["angular_velocity", "id", "radius", "velocity"],
                      f"frame {k}: {par.get('points')} points of {n}, arrays {par.get('point_arrays')}")
            got = np.array(par.get("positions", []), dtype=float)
            grd.check(got.shape == pos[k].shape and np.array_equal(got, pos[k], equal_nan=True),
                      f"frame {k}: positions equal h5py's")
            grd.check(par.get("id_range") == [float(ids[k].min()), float(ids[k].max())],
                      f"frame {k}: id range {par.get('id_range')}")
            s = int(np.argmin(abs(ft - pt[k])))
            grd.check(fld.get("cells") == nr * nz and fld.get("dims") == [nr + 1, 2, nz + 1],
                      f"snapshot {s}: {fld.get('cells')} cells of {nr} x {nz} (r, z)")
            bx = fld.get("bounds", [0] * 6)
            # the lattice silo's axis is x = y = 0: x = r, z from the base up,
            # one bin thick about y = 0
            grd.check(np.allclose(bx, [0, nr * b, -b / 2, b / 2, z0, z0 + nz * b], atol=1e-12),
                      f"snapshot {s}: x spans r, z spans z from z0, about y = 0: {bx}")
            grd.check(fld.get("vz_range") == [float(vz[s].min()), float(vz[s].max())] and
                      fld.get("count_range") == [float(count[s].min()), float(count[s].max())],
                      f"snapshot {s}: vz range {fld.get('vz_range')}, count range "
                      f"{fld.get('count_range')} as h5py's")
            grd.check(np.array_equal(np.array(fld.get("vz", []), dtype=np.float32),
                                     vz[s].ravel()),
                      f"snapshot {s}: vz cell by cell in h5py's [iz][ir] order")
finally:
    shutil.rmtree(tmp, ignore_errors=True)
grd.finish()
