"""`granary run` on a full disk: a short run with a particle frame every 20
steps writes its result onto a tiny tmpfs (150, 300, 600 KiB) in a private
mount namespace (unshare -rm), so an HDF5 write fails with ENOSPC at different
points of the run. Each must fail cleanly: exit 1 (no signal: HDF5 1.10
crashed at exit closing a file whose close had failed, and overran its chunk
cache under ASan), an error naming the write that failed, and no result or
.part left on the disk. Skips (77) without a private mount namespace."""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import grd
import scenes

CLI = os.environ.get("GRANARY_CLI", "granary")

probe = subprocess.run(["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=1m x /mnt"],
                       capture_output=True) if shutil.which("unshare") else None
if probe is None or probe.returncode != 0:
    print("SKIP: no private mount namespace for a tiny disk (unshare -rm)")
    sys.exit(77)

tmp = tempfile.mkdtemp(prefix="granary-fulldisk-")
try:
    scene = os.path.join(tmp, "frames.json")
    with open(scene, "w") as f:
        json.dump(scenes.frames_silo(every=20), f)
    disk = os.path.join(tmp, "disk")
    os.mkdir(disk)
    for size in ("150k", "300k", "600k"):
        out = os.path.join(disk, "run.h5")
        script = ('mount -t tmpfs -o size="$1" granary-test "$2" && "$3" run "$4" -o "$5" '
                  '--threads 1 --quiet; rc=$?; ls -A "$2"; exit $rc')
        p = subprocess.run(["unshare", "-rm", "sh", "-c", script, "sh", size, disk, CLI, scene,
                            out], capture_output=True, text=True, timeout=300)
        grd.check(p.returncode == 1,
                  f"{size} disk: exit 1, not a crash (got {p.returncode}): {p.stderr[-300:]}")
        grd.check("HDF5: cannot write rows of" in p.stderr or "cannot flush" in p.stderr,
                  f"{size} disk: the error names the failed write: {p.stderr.strip()[:160]}")
        grd.check(p.stdout.strip() == "", f"{size} disk: nothing left on it ({p.stdout.split()})")
finally:
    shutil.rmtree(tmp, ignore_errors=True)
grd.finish()
