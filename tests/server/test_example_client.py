"""api/examples/client.py against a real daemon: submit, poll, fetch a profile."""
import json
import os
import subprocess
import tempfile

import grd
import scenes

src = os.environ.get("GRANARY_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
example = os.path.join(src, "api", "examples", "client.py")
d = grd.Daemon("--threads", "1").start()
try:
    scene = os.path.join(tempfile.mkdtemp(), "scene.json")
    json.dump(scenes.lattice_silo(discharge_time=0.2), open(scene, "w"))
    p = subprocess.run(["python3", example, scene, "--url", d.url, "--z", "0.0015",
                        "--size", "50"], capture_output=True, text=True, timeout=120)
    rows = [l for l in p.stdout.splitlines() if l and not l.startswith("#")]
    grd.check(p.returncode == 0, f"client.py exits 0 ({p.stderr.strip().splitlines()[-1:]})")
    grd.check(len(rows) >= 2 and all(len(r.split("\t")) == 3 for r in rows),
              f"prints a profile of {len(rows)} bins")
finally:
    grd.check(d.stop() == 0, "daemon exits 0 on SIGTERM")
    d.cleanup()
grd.finish()
