"""The process executor: a job run as `granary run` (under mpirun for more than
one rank) in a process of its own. Its result equals the same scene run by
the CLI directly, bit for bit; its progress comes from the run's status file;
a kill -9 of the daemon leaves the run going and the next daemon takes it up
(one run, never two); a run killed with the daemon is relaunched from its
checkpoint; a dismissal stops the process; ranks and threads are validated
against the server's maxima."""
import json
import os
import re
import shutil
import subprocess
import time

import grd
import scenes

CLI = os.environ.get("GRANARY_CLI", "granary")
MPIRUN = shutil.which("mpirun")
# Two ranks once the engine is built with MPI (the CLI links libmpi), else
# one: the same process path either way.
LINKS = subprocess.run(["ldd", shutil.which(CLI) or CLI], capture_output=True, text=True).stdout
# One rank in a sanitizer build: Open MPI never frees what MPI_Init and its
# plugins allocate (and unloads the plugins, whose frames cannot be named), so
# LeakSanitizer would fail every rank at exit on the library's allocations.
SANITIZED = os.environ.get("GRANARY_SANITIZED") == "1"
RANKS = 2 if MPIRUN and "libmpi" in LINKS and not SANITIZED else 1
print(f"ranks {RANKS} (mpirun {MPIRUN or 'none'}; the CLI "
      f"{'links' if 'libmpi' in LINKS else 'does not link'} libmpi"
      f"{'; a sanitizer build: one rank' if SANITIZED else ''})")

SCENE = scenes.lattice_silo(n=150, settle_time=0.02, discharge_time=0.2)
SCENE["outputs"]["particles"] = {"every": 10000}


def long_scene(seconds, steps_per_s):
    """A run of about `seconds` of wall time at the rate measured: a silo
    whose narrow orifice jams, so the discharge lasts its whole max_time."""
    s = scenes.lattice_silo(n=150, settle_time=0.02, discharge_time=1.0)
    s["walls"][1]["orifice_diameter"] = 0.0021
    s["stages"][-1]["stall_time"] = 0
    s["stages"][-1]["max_time"] = max(0.02, seconds * steps_per_s * s["numerics"]["dt"])
    return s


def wall_s(g):
    from datetime import datetime
    t = [datetime.fromisoformat(g[k].replace("Z", "+00:00")) for k in ("started", "finished")]
    return (t[1] - t[0]).total_seconds()

ARGS = ("--executor", "process", "--threads", "1", "--checkpoint-s", "0.3",
        "--progress-s", "0.2", "--cancel-grace", "2", "--cores", "2")


def launches(d, job):
    """The handles the daemon's log says it launched for job."""
    return re.findall(rf"job {job}: process run (local:\d+:\d+:\w+)", d.log_text())


def wait_running(d, job, step=1, timeout=60):
    t0 = time.time()
    while time.time() - t0 < timeout:
        g = d.get(f"/jobs/{job}").json()
        if g["status"] == "running" and g["granary"]["step"] >= step:
            return g
        if g["status"] not in ("accepted", "running"):
            return g
        time.sleep(0.1)
    raise RuntimeError("job not running")


def wait_checkpoint(d, job, timeout=60):
    t0 = time.time()
    while time.time() - t0 < timeout:
        g = d.get(f"/jobs/{job}").json()
        if g["granary"].get("checkpoint_step", -1) > 0 or g["status"] not in ("accepted",
                                                                               "running"):
            return g
        time.sleep(0.1)
    raise RuntimeError("no checkpoint")


d = grd.Daemon(*ARGS)
try:
    d.start()
    # -- inputs
    for bad, ptr in (({"ranks": 0}, "#/inputs/ranks"), ({"ranks": "2"}, "#/inputs/ranks"),
                     ({"ranks": 3}, "#/inputs/ranks"), ({"threads": 0}, "#/inputs/threads"),
                     ({"threads": 3}, "#/inputs/threads")):
        r = d.submit(SCENE, **bad)
        body = r.json()
        grd.check(r.status == 400 and body["errors"][0]["pointer"] == ptr and
                  r.headers["Content-Type"].startswith("application/problem+json"),
                  f"{bad} -> 400 naming {ptr}: {body.get('detail')}")
    desc = d.get("/processes/silo-discharge").json()["inputs"]
    grd.check(desc["ranks"]["schema"]["maximum"] == 2 and desc["threads"]["schema"]["maximum"] == 2,
              "the description bounds ranks and threads by the server's maxima")

    # -- the result equals the CLI's, bit for bit
    r = d.submit(SCENE, ranks=RANKS, threads=1)
    grd.check(r.status == 201, f"a {RANKS}-rank job accepted ({r.status})")
    job = r.json()["jobID"]
    g = d.wait(job, timeout=300)
    grd.check(g["status"] == "successful", f"process job successful ({g['message']})")
    grd.check(len(launches(d, job)) == 1, "launched once")
    jd = d.job_dir(job)
    st = json.load(open(os.path.join(jd, "status.json")))
    grd.check(st["state"] == "successful" and st["step"] == g["granary"]["step"],
              f"the status file's outcome and step are the job's ({st['step']})")
    work = os.path.join(d.dir, "direct")
    os.makedirs(work)
    cmd = [CLI, "run", os.path.join(jd, "scene.json"), "-o", os.path.join(work, "ref.h5"),
           "--threads", "1", "--no-pin", "-q"]
    if RANKS > 1:
        cmd = [MPIRUN, "-np", str(RANKS), "--oversubscribe", "--bind-to", "none"] + \
              (["--allow-run-as-root"] if os.geteuid() == 0 else []) + cmd
    t0 = time.time()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    print(f"direct run {time.time() - t0:.1f} s: {' '.join(cmd[:4])} ...")
    diffs, n = grd.h5_differences(os.path.join(jd, "result.h5"), os.path.join(work, "ref.h5"))
    for line in diffs[:10]:
        print("     " + line)
    rate = g["granary"]["step"] / max(wall_s(g), 0.1)
    LONG = long_scene(6.0, rate)
    print(f"{rate:.0f} steps/s: the long runs simulate {LONG['stages'][-1]['max_time']:.3g} s")
    grd.check(not diffs and n["datasets"] > 70,
              f"the job's result equals `{'mpirun -np %d ' % RANKS if RANKS > 1 else ''}granary "
              f"run` of its scene ({n['datasets']} datasets, {n['attributes']} attributes, "
              f"{len(diffs)} differences)")

    # -- progress from the status file, live views from the checkpoint copy
    job = d.submit(LONG, ranks=RANKS).json()["jobID"]
    g = wait_running(d, job, step=1000)
    st = json.load(open(os.path.join(d.job_dir(job), "status.json")))
    grd.check(g["granary"]["stage"] != "" and 0 < g["granary"]["step"] <= st["step"] and
              g["granary"]["particle_steps_per_s"] > 0,
              f"running: stage {g['granary']['stage']}, step {g['granary']['step']} "
              f"(status file {st['step']}), {g['granary']['particle_steps_per_s']:.3g} p-steps/s")
    wait_checkpoint(d, job)
    v = d.get(f"/jobs/{job}/results/series?names=grains_in_silo")
    grd.check(v.status == 200, f"a series view of the running job ({v.status})")
    # the engine's live copy (every min(10 s, --checkpoint-s) here 0.3 s) beside
    # the checkpoint's: the views read the newer, and it grows as the run goes
    live = os.path.join(d.job_dir(job), "result.live.h5")
    t0 = time.time()
    while not os.path.exists(live) and time.time() - t0 < 30:
        time.sleep(0.1)
    n0 = len(v.json().get("time", []))
    n1, t0 = n0, time.time()
    while n1 <= n0 and time.time() - t0 < 60:
        time.sleep(0.3)
        v2 = d.get(f"/jobs/{job}/results/series?names=grains_in_silo")
        n1 = len(v2.json().get("time", [])) if v2.status == 200 else -1
        if d.get(f"/jobs/{job}").json()["status"] != "running":
            break
    grd.check(os.path.exists(live) and v2.status == 200 and (n1 > n0 or
              d.get(f"/jobs/{job}").json()["status"] != "running"),
              f"a live copy of the result file, and the view follows the run ({n0} then {n1} "
              f"samples)")

    # -- kill -9 of the daemon: the run goes on, the next daemon takes it up
    engine = st["pid"]
    d.kill9()
    time.sleep(0.5)
    grd.check(grd.alive(engine), f"the engine (pid {engine}) outlives the daemon's kill -9")
    d.start()
    g = d.wait(job, timeout=300)
    grd.check(g["status"] == "successful", f"taken up and finished ({g['message']})")
    adopted = job
    log = open(os.path.join(d.job_dir(job), "engine.log")).read()
    grd.check(len(launches(d, job)) == 1 and "took up its process run" in d.log_text() and
              "resumed from" not in log and log.count("result: ") == 1,
              "one run: launched once, taken up once, never resumed or run twice")

    # -- the daemon and the engine killed: relaunched from the checkpoint
    job = d.submit(LONG, ranks=RANKS).json()["jobID"]
    wait_checkpoint(d, job)
    st = json.load(open(os.path.join(d.job_dir(job), "status.json")))
    d.kill9()
    leader = int(launches(d, job)[0].split(":")[1])
    grd.kill_sessions({leader})
    time.sleep(0.3)
    grd.check(not grd.alive(st["pid"]), "the engine is gone too")
    d.start()
    g = d.wait(job, timeout=300)
    log = open(os.path.join(d.job_dir(job), "engine.log")).read()
    grd.check(g["status"] == "successful" and "resumed from checkpoint.h5" in log and
              len(launches(d, job)) == 2,
              f"relaunched once, resumed from its checkpoint, finished ({g['message']})")
    diffs, n = grd.h5_differences(os.path.join(d.job_dir(job), "result.h5"),
                                  os.path.join(d.job_dir(adopted), "result.h5"))
    grd.check(not diffs, f"the resumed result equals an uninterrupted one ({len(diffs)} "
              f"differences in {n['datasets']} datasets)")

    # -- the run ends while no daemon watches: the next daemon takes its outcome
    job = d.submit(LONG, ranks=RANKS).json()["jobID"]
    wait_running(d, job, step=1000)
    d.kill9()
    status = os.path.join(d.job_dir(job), "status.json")
    t0 = time.time()
    while time.time() - t0 < 300 and json.load(open(status))["state"] != "successful":
        time.sleep(0.2)
    # the engine writes its outcome, then closes its files and exits: a daemon
    # started before that exit rightly takes the run up as still running
    pid = json.load(open(status))["pid"]
    while time.time() - t0 < 300 and grd.alive(pid):
        time.sleep(0.05)
    d.start()
    g = d.wait(job, timeout=60)
    grd.check(g["status"] == "successful" and len(launches(d, job)) == 1 and
              f"job {job}: its process run" in d.log_text(),
              f"a run that ended unwatched is judged by its status file ({g['message']})")

    # -- dismissal stops the process
    job = d.submit(LONG, ranks=RANKS).json()["jobID"]
    wait_running(d, job, step=1000)
    pid = json.load(open(os.path.join(d.job_dir(job), "status.json")))["pid"]
    t0 = time.time()
    r = d.request("DELETE", f"/jobs/{job}")
    grd.check(r.status == 200 and r.json()["status"] == "dismissed", "dismissed while running")
    while grd.alive(pid) and time.time() - t0 < 10:
        time.sleep(0.05)
    grd.check(not grd.alive(pid), f"its engine stopped {time.time() - t0:.2f} s after the DELETE")
    t0 = time.time()
    while os.path.exists(d.job_dir(job)) and time.time() - t0 < 10:
        time.sleep(0.05)
    grd.check(not os.path.exists(d.job_dir(job)), "its folder removed")
    rc = d.stop()
    grd.check(rc == 0, f"daemon exit 0 ({rc})")

    # -- an engine that refuses to run: failed with its words, not relaunched
    fake = os.path.join(d.dir, "refusing-engine")
    with open(fake, "w") as f:
        f.write("#!/bin/sh\necho \"granary run: $PWD/scene.json: not a scene I accept\" >&2\n"
                "exit 2\n")
    os.chmod(fake, 0o700)
    d.args += ["--engine", fake]
    d.start()
    job = d.submit(SCENE).json()["jobID"]
    g = d.wait(job, timeout=60)
    err = g["granary"]["error"] or ""
    grd.check(g["status"] == "failed" and "not a scene I accept" in err and "/" not in err and
              len(launches(d, job)) == 1,
              f"a refusing engine: failed once, its message without paths ({err})")
    rc = d.stop()
    grd.check(rc == 0, f"daemon exit 0 ({rc})")
finally:
    if d.proc:
        d.kill9()
    grd.kill_runs(d)
    d.cleanup()
grd.finish()
