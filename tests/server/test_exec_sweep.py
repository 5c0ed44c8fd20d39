"""A sweep's children side by side: once the parent's packing is settled, the
children run as independent process jobs, as many at once as --slots allows
(their run times overlap); one child killed (no relaunch allowed) fails alone
while its siblings complete; the parent's granary.sweep counts them."""
import json
import os
import re
import signal
import time

import grd

SCENE = {
    "name": "sweep-side", "seed": 5,
    "silo": {"silo_diameter": 0.008, "orifice_diameter": 0.004, "grain_diameter": 0.001,
             "grain_count": 150, "settle_ke": 1e-9, "settle_max_time": 0.4,
             "discharge_max_time": 1.5, "stall_time": 0.3},
    "outputs": {"series_interval": 0.002, "fields": {"every": 2000}},
    "numerics": {"sync_every": 1000},
}
WS = [0, 2, 4]

d = grd.Daemon("--executor", "process", "--slots", "3", "--threads", "1", "--cores", "2",
               "--max-restarts", "0", "--checkpoint-s", "0.5", "--progress-s", "0.2")
try:
    d.start()
    r = d.submit(SCENE, process="silo-sweep", overweights=WS, threads=1)
    grd.check(r.status == 201, f"sweep accepted ({r.status})")
    parent = r.json()["jobID"]
    p = d.wait(parent, timeout=300)
    grd.check(p["status"] == "successful" and p["granary"]["executor"] == "inprocess",
              f"the packing made on a worker thread ({p['message']})")
    kids = [k["jobID"] for k in p["granary"]["children"]]
    grd.check(len(kids) == 3, f"{len(kids)} children")
    # All three running at once (three slots), each its own process.
    t0 = time.time()
    running = []
    while time.time() - t0 < 60:
        sts = [d.get(f"/jobs/{k}").json() for k in kids]
        running = [s for s in sts if s["status"] == "running" and s["granary"]["step"] > 0]
        if len(running) == 3 or any(s["status"] not in ("accepted", "running") for s in sts):
            break
        time.sleep(0.1)
    grd.check(len(running) == 3 and all(s["granary"]["executor"] == "process" for s in running),
              f"{len(running)} children running at once as processes")
    agg = d.get(f"/jobs/{parent}").json()["granary"]["sweep"]
    grd.check(agg["children"] == 3 and agg["running"] + agg["accepted"] + agg["successful"] == 3,
              f"the parent aggregates its children while they run: {agg}")
    # One child killed, relaunches not allowed: it fails, alone.
    victim = kids[1]
    handle = re.findall(rf"job {victim}: process run local:(\d+):", d.log_text())
    grd.check(len(handle) == 1, "the victim's process found in the log")
    os.killpg(int(handle[0]), signal.SIGKILL)
    ends = {k: d.wait(k, timeout=300) for k in kids}
    v = ends[victim]
    grd.check(v["status"] == "failed" and "died" in v["message"],
              f"the killed child failed: {v['message']} ({v['granary']['error']})")
    others = [ends[k] for k in kids if k != victim]
    grd.check(all(o["status"] == "successful" for o in others),
              "its siblings completed: " + ", ".join(o["status"] for o in others))
    starts = [ends[k]["started"] for k in kids]
    finishes = [ends[k]["finished"] for k in kids]
    grd.check(max(starts) < min(finishes),
              f"the children's run times overlap (last start {max(starts)}, "
              f"first end {min(finishes)})")
    agg = d.get(f"/jobs/{parent}").json()["granary"]["sweep"]
    grd.check(agg["successful"] == 2 and agg["failed"] == 1 and agg["running"] == 0,
              f"the parent's aggregate at the end: {agg}")
    rc = d.stop()
    grd.check(rc == 0, f"daemon exit 0 ({rc})")
finally:
    if d.proc:
        d.kill9()
    # what is left of the runs it launched (their sessions), then the daemon's files
    grd.kill_runs(d)
    d.cleanup()
grd.finish()
