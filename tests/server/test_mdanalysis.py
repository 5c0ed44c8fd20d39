"""The result file in MDAnalysis (Debian python3-mdanalysis 2.4), the usual
reader of H5MD. A short run with particle frames through `granary run`:

- every string attribute of the file is variable-length UTF-8 (h5py gives
  str), which H5MD readers expect;
- MDAnalysis' H5MDReader on the file as written refuses exactly what it
  refuses by design, the length unit "m" (it knows nm, Angstrom, pm, fm):
  the time unit "s" and the velocity unit "m s-1" before it were read, as str;
- opened through the workaround api/RESULTS.md gives (an in-memory copy
  without the position unit, convert_units=False), it finds the H5MD layout it
  checks (/particles/<group>/box@dimension 3, fixed N, step/time/value per
  element), translates our time and velocity units, and reads frames whose
  positions, velocities, times and steps equal h5py's."""
import io
import json
import os
import subprocess
import sys
import shutil
import tempfile
import warnings

import h5py  # Debian's python3-h5py
import numpy as np

import grd
import scenes

warnings.simplefilter("ignore", DeprecationWarning)
try:
    import MDAnalysis as mda
    from MDAnalysis.coordinates.H5MD import H5MDReader
except ImportError:
    print("SKIP: MDAnalysis is not installed (Debian python3-mdanalysis)")
    sys.exit(77)

CLI = os.environ.get("GRANARY_CLI", "granary")

tmp = tempfile.mkdtemp(prefix="granary-mda-")
try:
    scene = os.path.join(tmp, "frames.json")
    with open(scene, "w") as f:
        json.dump(scenes.frames_silo(every=500), f)
    out = os.path.join(tmp, "frames.h5")
    p = subprocess.run([CLI, "run", scene, "-o", out, "--threads", "1", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    grd.check(p.returncode == 0, f"granary run exits 0 (got {p.returncode}: {p.stderr[-200:]})")

    # -- the string types, everywhere in the file
    strings, wrong = 0, []
    with h5py.File(out, "r") as f:
        objs = [f]
        f.visititems(lambda name, o: objs.append(o))
        for o in objs:
            for k in o.attrs:
                info = h5py.check_string_dtype(o.attrs.get_id(k).dtype)
                if info is not None:
                    strings += 1
                    if info.encoding != "utf-8" or info.length is not None:
                        wrong.append(f"{o.name}@{k} {info}")
        pos = f["/particles/grains/position/value"][()]
        vel = f["/particles/grains/velocity/value"][()]
        step = f["/particles/grains/position/step"][()]
        time = f["/particles/grains/position/time"][()]
        unit = f["/particles/grains/velocity/value"].attrs["unit"]
    grd.check(strings > 40 and not wrong,
              f"{strings} string attributes, all variable-length UTF-8 {wrong[:3]}")
    grd.check(isinstance(unit, str) and unit == "m s-1", f"h5py reads a unit as str: {unit!r}")
    nframes, n = pos.shape[0], pos.shape[1]
    grd.check(nframes >= 4 and n == 200, f"{nframes} frames of {n} grains")

    # -- the file as written: refused for its length unit, by design
    try:
        H5MDReader(out, convert_units=False).close()
        grd.check(False, "MDAnalysis refuses positions in metres (it knows no 'm')")
    except RuntimeError as e:
        grd.check("length unit 'm'" in str(e),
                  f"MDAnalysis refuses only the length unit 'm', by design: {e}")

    # -- the documented workaround: an in-memory copy without the position unit
    with open(out, "rb") as fh:
        mem = h5py.File(io.BytesIO(fh.read()), "r+")
    del mem["/particles/grains/position/value"].attrs["unit"]
    r = H5MDReader(mem, convert_units=False)
    grd.check(r.n_atoms == n and r.n_frames == nframes,
              f"H5MDReader: {r.n_atoms} atoms, {r.n_frames} frames")
    grd.check(r.units["time"] == "s" and r.units["velocity"] == "m/s",
              f"our time and velocity units translated: {r.units}")
    for k in (0, nframes // 2, nframes - 1):
        ts = r[k]
        # MDAnalysis holds float32 coordinates
        okp = np.array_equal(ts.positions, pos[k].astype(np.float32), equal_nan=True)
        okv = np.array_equal(ts.velocities, vel[k].astype(np.float32), equal_nan=True)
        grd.check(okp and okv and ts.time == time[k] and ts.data["step"] == step[k],
                  f"frame {k} (step {step[k]}): positions and velocities equal h5py's")
    u = mda.Universe.empty(n, trajectory=False)
    u.load_new(mem, format=H5MDReader, convert_units=False)
    u.trajectory[nframes - 1]
    grd.check(u.trajectory.n_frames == nframes and
              np.array_equal(u.atoms.positions, pos[-1].astype(np.float32), equal_nan=True),
              "an MDAnalysis Universe over it: last frame's positions equal h5py's")
    u.trajectory.close()  # closes mem, the h5py file it was given
finally:
    shutil.rmtree(tmp, ignore_errors=True)
grd.finish()
