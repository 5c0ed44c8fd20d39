"""The `granary` CLI as the daemon's client: submit (and a sweep), status,
wait (exit 0 when successful), fetch of the file and of a profile, and the
exit codes of bad input. Skipped (77) when the CLI has no client commands."""
import json
import os
import subprocess
import sys
import tempfile

import grd
import scenes

CLI = os.environ.get("GRANARY_CLI", "granary")


def cli(*args, env=None):
    p = subprocess.run([CLI, *args], capture_output=True, text=True, timeout=180,
                       env=dict(os.environ, **(env or {})))
    return p.returncode, p.stdout, p.stderr


try:
    probe = subprocess.run([CLI, "status", "--help"], capture_output=True, text=True)
except FileNotFoundError:
    print(f"skipped: no granary CLI at {CLI}")
    sys.exit(77)
if "unknown command" in probe.stderr:
    print("skipped: this granary CLI has no daemon client commands")
    sys.exit(77)

tmp = tempfile.mkdtemp()
d = grd.Daemon("--threads", "1").start()
try:
    env = {"GRANARY_URL": d.url}
    scene = os.path.join(tmp, "scene.json")
    json.dump(scenes.lattice_silo(discharge_time=0.2), open(scene, "w"))
    rc, out, err = cli("submit", scene, "--url", d.url)
    job = out.strip()
    grd.check(rc == 0 and len(job) == 36, f"submit prints the job id ({rc} {out!r} {err!r})")
    rc, out, err = cli("status", job, env=env)
    grd.check(rc == 0 and job in out, f"status via GRANARY_URL: {out.strip()}")
    rc, out, err = cli("wait", job, "--interval", "0.2", env=env)
    grd.check(rc == 0, f"wait exits 0 on success (rc {rc}; last: {err.strip().splitlines()[-1:]})")
    h5 = os.path.join(tmp, "r.h5")
    rc, out, err = cli("fetch", job, "-o", h5, env=env)
    grd.check(rc == 0 and open(h5, "rb").read() ==
              open(os.path.join(d.job_dir(job), "result.h5"), "rb").read(),
              "fetch -o writes the result file")
    rc, out, err = cli("fetch", job, "--what", "profile", "--name", "vz", "--z", "0.0015",
                       "--block", "0", "--size", "50", env=env)
    grd.check(rc == 0 and json.loads(out)["axis"] == "r", "fetch --what profile prints JSON")
    rc, out, err = cli("fetch", job, "--what", "series", "--names", "grains_in_silo", "--csv",
                       env=env)
    grd.check(rc == 0 and out.startswith("time,") or out.startswith("step,"),
              f"fetch --csv prints CSV ({out[:40]!r})")
    rc, out, err = cli("status", "not-an-id", env=env)
    grd.check(rc == 2, "a malformed id is a usage error")
    rc, out, err = cli("status", "00000000-0000-4000-8000-000000000000", env=env)
    grd.check(rc == 1 and "404" in err, f"an unknown job: {err.strip()}")
    bad = os.path.join(tmp, "bad.json")
    json.dump({"silo": {"silo_diameter": 0.01, "orifice_diameter": 0.02,
                        "grain_diameter": 0.001, "grain_count": 10}}, open(bad, "w"))
    rc, out, err = cli("submit", bad, env=env)
    grd.check(rc == 2 and "#/inputs/scene/silo/orifice_diameter" in err,
              f"a rejected scene shows the pointer: {err.strip()}")
    rc, out, err = cli("submit", scene, "--sweep", "0,x", env=env)
    grd.check(rc == 2, "a bad --sweep list is a usage error")
    rc, out, err = cli("status", job, "--url", "http://127.0.0.1:1")
    grd.check(rc == 1 and err, f"no daemon: {err.strip()}")
    t = grd.Daemon("--token", "tok").start()
    try:
        rc, out, err = cli("status", job, "--url", t.url)
        grd.check(rc == 1 and "401" in err, "without the token: 401")
        rc, out, err = cli("submit", scene, "--url", t.url, "--token", "tok")
        grd.check(rc == 0 and len(out.strip()) == 36, "with --token: accepted")
        rc, out, err = cli("status", out.strip(), "--url", t.url, env={"GRANARY_TOKEN": "tok"})
        grd.check(rc == 0, "GRANARY_TOKEN is used")
    finally:
        grd.check(t.stop() == 0, "token daemon exits 0")
        t.cleanup()
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
