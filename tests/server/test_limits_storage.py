"""Limits and storage: the memory a scene needs is bounded before it is
accepted (a 1000 m silo is refused naming its diameter); the disk estimate
counts the checkpoint's copies; a full data disk fails the job with "no space
left on the data disk" and no server paths, leaving no empty job folder;
failed checkpoints back off instead of being retried at every sync point; and
the progress shown never goes backwards across a kill -9 and restart."""
import json
import os
import shutil
import subprocess
import tempfile
import time

import grd
import scenes

P = "/processes/silo-discharge/execution"


def silo(diameter, count=1000):
    return {"silo": {"silo_diameter": diameter, "orifice_diameter": 0.005,
                     "grain_diameter": 0.001, "grain_count": count}}


def pointer(r):
    return r.json().get("errors", [{}])[0].get("pointer")


d = grd.Daemon("--threads", "1").start()
try:
    r = d.submit(silo(1000.0))
    grd.check(r.status == 400 and pointer(r) == "#/inputs/scene/silo/silo_diameter" and
              "memory" in r.json()["detail"],
              f"a 1000 m silo refused before it runs: {r.status} {pointer(r)} "
              f"{r.json().get('detail')}")
    g = scenes.lattice_silo()
    g["walls"][0]["radius"] = 1000.0
    g["grains"] = {"fill": {"count": 100, "material": "grain", "diameter": 0.001,
                            "region": {"center": [0, 0], "radius": 999.0, "z_min": 0.001,
                                       "height": 0.01}}}
    g["stages"].insert(0, {"name": "fill", "type": "fill", "max_time": 1.0})
    r = d.submit(g)
    grd.check(r.status == 400 and pointer(r) == "#/inputs/scene/grains/fill/region/radius",
              f"general form: the fill region's radius named ({r.status} {pointer(r)})")
    r = d.submit(silo(0.02, 200))
    grd.check(r.status == 201, f"a 2 cm silo is accepted ({r.status}: {r.body[:200]})")
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()

d = grd.Daemon("--threads", "1", "--max-memory-mb", "1", "--max-disk-mb", "1").start()
try:
    # About 0.7 MB of particle snapshots: fits 1 MB, not with the checkpoint's copy.
    sc = scenes.lattice_silo()
    sc["outputs"]["particles"] = {"every": 2000}
    r = d.submit(sc)
    det = r.json().get("detail", "")
    grd.check(r.status == 400 and "checkpoint" in det and pointer(r) == "#/inputs/scene/outputs",
              f"the disk estimate counts the checkpoint copies ({r.status}: {det})")
    r = d.submit(scenes.lattice_silo(n=2000))
    grd.check(r.status == 400 and pointer(r) == "#/inputs/scene/grains/list" and
              "1 MB" in r.json()["detail"],
              f"--max-memory-mb bounds the grains ({r.status} {pointer(r)})")
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()

# Failed checkpoints back off: a directory where the checkpoint's copy goes
# makes every checkpoint of the second job fail; the job itself runs on.
d = grd.Daemon("--threads", "1", "--jobs", "1", "--checkpoint-s", "0.1").start()
try:
    first = d.submit(scenes.lattice_silo(discharge_time=0.1)).json()["jobID"]
    second = d.submit(scenes.lattice_silo(discharge_time=0.4)).json()["jobID"]
    os.makedirs(os.path.join(d.job_dir(second), "result.ckpt.h5.tmp"))
    st = d.wait(second, timeout=300)
    grd.check(st["status"] == "successful", f"the job succeeds without checkpoints "
                                            f"({st['status']})")
    steps = st["granary"]["step"]
    fails = d.log_text().count(f"job {second}: next checkpoint in")
    grd.check(1 <= fails <= 12, f"{fails} checkpoint attempts failed over {steps} steps "
                                f"(sync points every 1000 steps: {steps // 1000} chances)")
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()

# Progress never goes backwards across a kill -9 and a restart: the kill
# comes 1.5 s after the first checkpoint, so the resumed run starts
# behind the figures the database already holds.
d = grd.Daemon("--threads", "1", "--checkpoint-s", "1.5", "--progress-s", "0.1")
d.start()
try:
    job = d.submit(scenes.lattice_silo(n=400, dt=2e-6)).json()["jobID"]  # about 7 s
    seen = []
    t0 = time.time()
    t_ckpt = None
    while time.time() - t0 < 60:
        s = d.get(f"/jobs/{job}").json()
        seen.append((s["status"], s["progress"]))
        if t_ckpt is None and s["granary"].get("checkpoint_step", -1) >= 0:
            t_ckpt = time.time()
        if t_ckpt is not None and time.time() - t_ckpt > 1.5:
            break
        time.sleep(0.05)
    killed_at = seen[-1][1]
    d.kill9()
    d.start()
    while time.time() - t0 < 300:
        s = d.get(f"/jobs/{job}").json()
        seen.append((s["status"], s["progress"]))
        if s["status"] in ("successful", "failed"):
            break
        time.sleep(0.05)
    progress = [p for _, p in seen]
    back = [(a, b) for a, b in zip(progress, progress[1:]) if b < a]
    grd.check(seen[-1][0] == "successful", f"the resumed job succeeds ({seen[-1][0]})")
    grd.check(t_ckpt is not None and killed_at > 0, f"killed at {killed_at:.1f}% after a "
                                                    f"checkpoint")
    grd.check(not back, f"progress never goes back over {len(seen)} polls ({back[:3]})")
    order = {"accepted": 0, "running": 1, "successful": 2}
    ranks = [order.get(s, 3) for s, _ in seen]
    grd.check(ranks == sorted(ranks), "nor the status")
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()


# A full data disk: a 2 MB tmpfs in a private mount namespace.
class TinyDisk(grd.Daemon):
    def start(self, timeout=20):
        port_file = os.path.join(self.dir, "port")
        var = os.path.join(self.dir, "var")
        os.makedirs(var, exist_ok=True)
        self.log = open(os.path.join(self.dir, "daemon.log"), "ab")
        cmd = ["unshare", "-rm", "sh", "-c",
               'mount -t tmpfs -o size=2m granary-test "$1" && shift && exec "$@"', "sh", var,
               grd.GRANARYD, "--listen", "127.0.0.1:0", "--port-file", port_file,
               "--data-dir", var] + self.args
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=self.log, env=self.env)
        t0 = time.time()
        while not os.path.exists(port_file):
            if self.proc.poll() is not None:
                return None
            if time.time() - t0 > timeout:
                raise RuntimeError("granaryd did not write its port file")
            time.sleep(0.05)
        self.port = int(open(port_file).read())
        self.url = f"http://127.0.0.1:{self.port}"
        return self


probe = subprocess.run(["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=1m x /mnt"],
                       capture_output=True)
if shutil.which("unshare") and probe.returncode == 0:
    d = TinyDisk("--threads", "1", "--checkpoint-s", "0.2", "--min-free-mb", "1")
    if d.start() is None:
        grd.check(False, "granaryd on a 2 MB tmpfs: " + d.log_text())
    else:
        try:
            sc = scenes.lattice_silo(discharge_time=0.4)
            sc["outputs"]["particles"] = {"every": 200, "all_stages": True}  # about 3.3 MB
            r = d.submit(sc)
            job = r.json()["jobID"]
            st = d.wait(job, timeout=300)
            text = json.dumps(st)
            grd.check(st["status"] == "failed", f"the job fails on the full disk "
                                                f"({st['status']})")
            grd.check(st["granary"]["error"] == "no space left on the data disk",
                      f"and says why: {st['granary']['error']!r}")
            grd.check(d.dir not in text and "/jobs/" + job + "/" not in text and ".part" not in text,
                      "no server path in its status")
            jd = d.job_dir(job)
            grd.check(not os.path.isdir(jd) or os.listdir(jd),
                      f"no empty job folder left ({os.listdir(jd) if os.path.isdir(jd) else '-'})")
            grd.check(d.get("/health").status == 200, "the daemon serves on")
        finally:
            t_stop = time.time()
            rc = d.stop()
            grd.check(rc == 0, f"daemon exits 0 ({rc} after {time.time() - t_stop:.1f} s)")
            d.cleanup()
else:
    print("skip: no private mount namespace for a tiny disk (unshare -rm)")
grd.finish()
