"""Crash safety: kill -9 during a run, restart, the job resumes from its last
checkpoint and its result file equals an uninterrupted run's exactly: every
object, every dataset's type, shape and values bit for bit (/particles
included) and every attribute; a SIGTERM in the middle of a run also leaves it
resumable; a queued job survives both."""
import os
import time

import grd
import scenes

SCENE = scenes.lattice_silo(n=300, settle_time=0.02, discharge_time=0.5)
# Particle frames every 40000 steps (0.2 s) in the discharge, which begins at
# step 4000: the kill after the first checkpoint (0.2 s of wall time, 15,000 to
# 30,000 steps here) falls in the discharge before the first frame, where a
# resumed file once sized its frames by the grains still in the silo.
PARTICLES_EVERY = 40000
SCENE["outputs"]["particles"] = {"every": PARTICLES_EVERY}
# Attributes that may legitimately differ between the two files. None does:
# the result file holds no wall-clock time, host or job id (the author is the
# same user, the engine the same build). An entry here needs its reason.
SKIP_ATTRS = ()
# Checkpoints every 0.2 s: the job (about 1 s in a release build) must still be
# running when it is killed just after its first checkpoint, and again at its
# SIGTERM after the next one (with checkpoints every 0.5 s and a kill 0.3 s
# later, the engine finished the job first).
ARGS = ("--jobs", "1", "--threads", "1", "--checkpoint-s", "0.2", "--progress-s", "0.2")


def wait_checkpoint(d, job, after_step=0, timeout=60):
    t0 = time.time()
    while time.time() - t0 < timeout:
        g = d.get(f"/jobs/{job}").json()
        if g["status"] != "running" and g["status"] != "accepted":
            return g
        step = g["granary"].get("checkpoint_step", -1)
        if step > after_step:
            return g
        time.sleep(0.1)
    raise RuntimeError("no checkpoint")


def compare(a, b, what):
    for name in ("grains_in_silo", "discharged", "kinetic_energy", "bottom_pressure"):
        va = grd.h5_values(a, f"/observables/{name}/value")
        vb = grd.h5_values(b, f"/observables/{name}/value")
        sa = grd.h5_values(a, f"/observables/{name}/step")
        sb = grd.h5_values(b, f"/observables/{name}/step")
        grd.check(va == vb and sa == sb, f"{what}: series {name} identical ({len(va)} samples)")
    for key in ("steady_rate", "onset_height", "discharge_time", "steady_over_beverloo"):
        x, y = grd.h5_attr(a, "/derived", key), grd.h5_attr(b, "/derived", key)
        grd.check(x == y or (x != x and y != y), f"{what}: derived {key} identical ({x})")
    fa = grd.h5_values(a, "/fields/vz")
    fb = grd.h5_values(b, "/fields/vz")
    grd.check(fa == fb, f"{what}: fields vz identical ({len(fa)} values)")
    # The whole file: every object, dataset and attribute.
    diffs, n = grd.h5_differences(a, b, SKIP_ATTRS)
    for line in diffs[:20]:
        print("     " + line)
    grd.check(not diffs and n["datasets"] > 70,
              f"{what}: whole files identical ({n['groups']} groups, {n['datasets']} datasets, "
              f"{n['attributes']} attributes; {len(diffs)} differences)")
    pb = grd.h5_values(b, "/particles/grains/id/value")
    frames = len(grd.h5_values(b, "/particles/grains/position/step"))
    grd.check(frames > 0 and len(pb) == 300 * frames,
              f"{what}: {frames} particle frames of 300 rows ({len(pb)} ids)")


d = grd.Daemon(*ARGS)
ref = None
try:
    d.start()
    # The uninterrupted reference.
    ref = d.submit(SCENE).json()["jobID"]
    t0 = time.time()
    grd.check(d.wait(ref)["status"] == "successful", "reference run successful")
    print(f"reference run took {time.time() - t0:.1f} s")

    job = d.submit(SCENE).json()["jobID"]
    queued = d.submit(scenes.lattice_silo(discharge_time=0.1)).json()["jobID"]
    g = wait_checkpoint(d, job)
    grd.check(g["status"] == "running", "job running with a checkpoint")
    time.sleep(0.05)  # a few steps past the checkpoint: they are done again after the restart
    d.kill9()
    if os.environ.get("CRASH_COPY"):
        import shutil
        shutil.copytree(d.dir, os.environ["CRASH_COPY"], dirs_exist_ok=True)
    step_killed = g["granary"]["checkpoint_step"]
    print(f"killed -9 after the checkpoint at step {step_killed}"
          + (" (before the first particle frame)" if step_killed < PARTICLES_EVERY else ""))

    d.start()
    g = d.get(f"/jobs/{job}").json()
    grd.check(g["status"] == "running", "after the crash the job is still running (resumed)")
    grd.check(d.get(f"/jobs/{queued}").json()["status"] in ("accepted", "running",
                                                              "successful"),
              "the queued job survived the crash")
    g2 = wait_checkpoint(d, job, after_step=step_killed)
    if g2["status"] == "running":
        rc = d.stop()
        grd.check(rc == 0, f"SIGTERM during a run exits 0 (got {rc})")
        d.start()
        st = d.get(f"/jobs/{job}").json()["status"]
        grd.check(st == "running", f"after SIGTERM the job stays running and resumes (got {st})")
    fin = d.wait(job, timeout=180)
    grd.check(fin["status"] == "successful",
              f"resumed job successful ({fin['message']}: {fin['granary']['error']})")
    grd.check("resumed" in d.log_text(), "the log says the job resumed")
    compare(os.path.join(d.job_dir(ref), "result.h5"), os.path.join(d.job_dir(job), "result.h5"),
            "resumed vs uninterrupted")
    grd.check(d.wait(queued)["status"] == "successful", "the queued job ran after the restart")
    grd.check(not os.path.exists(os.path.join(d.job_dir(job), "checkpoint.h5")) and
              not os.path.exists(os.path.join(d.job_dir(job), "result.ckpt.h5")),
              "checkpoint and result copy removed once the job finished")
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
