"""Dismissing a queued and a running job; a scene the engine rejects at run
time (a huge dt with the check off blows up) ends failed with the engine's
message, its partial result kept, while the daemon keeps serving."""
import os
import time

import grd
import scenes

d = grd.Daemon("--jobs", "1", "--threads", "1").start()
try:
    long_scene = scenes.lattice_silo(settle_time=30.0)
    long_scene["stages"][0]["ke_per_grain"] = 1e-30  # never settles: runs until stopped
    run = d.submit(long_scene).json()["jobID"]
    queued = d.submit(scenes.lattice_silo()).json()["jobID"]
    d.wait(run, ("running",), timeout=30)
    grd.check(d.get(f"/jobs/{queued}").json()["status"] == "accepted",
              "second job waits while the only worker is busy")

    r = d.request("DELETE", f"/jobs/{queued}")
    grd.check(r.status == 200 and r.json()["status"] == "dismissed", "dismiss a queued job")
    grd.check(d.get(f"/jobs/{queued}").json()["status"] == "dismissed", "stays dismissed")

    # Let the running job write something first.
    t0 = time.time()
    while not os.path.exists(os.path.join(d.job_dir(run), "result.h5.part")) and \
            time.time() - t0 < 20:
        time.sleep(0.1)
    grd.check(os.path.isdir(d.job_dir(run)), "running job has its directory")
    r = d.request("DELETE", f"/jobs/{run}")
    grd.check(r.status == 200 and r.json()["status"] == "dismissed", "dismiss a running job")
    t0 = time.time()
    while os.path.exists(d.job_dir(run)) and time.time() - t0 < 20:
        time.sleep(0.1)
    grd.check(not os.path.exists(d.job_dir(run)), "a dismissed job's files are deleted")
    grd.check(d.get(f"/jobs/{run}").json()["status"] == "dismissed", "row says dismissed")
    h = d.get("/health").json()
    grd.check(h["running"] == 0, "no job running after the dismissal")
    grd.check(d.get(f"/jobs/{run}/results").status == 404, "no results for a dismissed job")

    bad = scenes.lattice_silo(dt=2e-3, check_dt=False)
    r = d.submit(bad)
    grd.check(r.status == 201, "a scene with check_dt false is accepted")
    fail = d.wait(r.json()["jobID"])
    grd.check(fail["status"] == "failed", f"blown-up run marked failed ({fail['message']})")
    grd.check(bool(fail["granary"]["error"]), f"engine message kept: {fail['granary']['error']}")
    grd.check("UNSTABLE" in fail["message"].upper() or "unstable" in fail["message"],
              "message names the engine status")
    res = d.get(f"/jobs/{fail['jobID']}/results")
    grd.check(res.status == 200 and "summary" in res.json(), "failed job: its outputs are listed")
    res = d.get(f"/jobs/{fail['jobID']}/results/summary")
    grd.check(res.status == 200 and res.json()["outcome"]["status"] == "failed",
              "failed job: its partial results are served, their outcome failed "
              "(test_failed_run.py checks them in detail)")

    ok = d.submit(scenes.lattice_silo(discharge_time=0.1))
    grd.check(ok.status == 201, "daemon still accepts jobs after a failure")
    grd.check(d.wait(ok.json()["jobID"])["status"] == "successful",
              "and runs them to success")
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
