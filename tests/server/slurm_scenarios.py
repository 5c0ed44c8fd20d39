"""What the Slurm tests do through granaryd, on either path to Slurm (REST or
sbatch): a job end to end, a cancel while the Slurm job runs, a kill -9 of
the daemon while it runs, a scancel from outside."""
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time

import grd
import scenes
import slurm_cluster

# about 1 s of engine CPU time (2 s of wall time on a quiet machine): the
# end-to-end job, compared with a direct run
SHORT = scenes.lattice_silo(n=200, settle_time=0.02, discharge_time=0.3)
# the same with 10 times the steps (about 5 s of CPU time): a job still running
# when the test cancels it or kills the daemon (many times slower in a
# sanitizer build)
LONGER = scenes.lattice_silo(n=200, settle_time=0.02, discharge_time=0.3, dt=5e-7)
CLI = os.environ.get("GRANARY_CLI", "granary")


def skip_unless_available():
    why = slurm_cluster.unavailable()
    if why:
        print("skipped:", why)
        sys.exit(77)


class Setup:
    """A cluster, a shared folder for the job folders, and a daemon on them."""

    def __init__(self, rest):
        self.rest = rest
        self.cluster = slurm_cluster.Cluster(rest=rest)
        self.shared = tempfile.mkdtemp(prefix="granary-shared-")
        self.daemon = None

    def daemon_args(self, *extra):
        args = ["--executor", "slurm", "--shared-dir", self.shared, "--jobs", "4",
                "--default-threads", "1", "--checkpoint-s", "1", "--progress-s", "0.2",
                "--slurm-poll-s", "0.5", "--cancel-grace", "5"]
        if self.rest:
            args += ["--slurm-rest", "unix:" + self.cluster.rest_socket]
        return args + list(extra)

    def start(self):
        t0 = time.time()
        self.cluster.start()
        print(f"one-node Slurm up in {time.time() - t0:.1f} s ({self.cluster.cpus} CPUs, "
              f"{'slurmrestd' if self.rest else 'no slurmrestd'})", flush=True)
        self.daemon = grd.Daemon(*self.daemon_args(), env={"SLURM_CONF": self.cluster.conf})
        self.daemon.start()
        return self

    def job_dir(self, job):
        return os.path.join(self.shared, "jobs", job)

    def handle(self, job):
        db = sqlite3.connect(os.path.join(self.daemon.dir, "var", "granary.db"), timeout=10)
        try:
            row = db.execute("SELECT executor, exec_handle FROM jobs WHERE id = ?",
                             (job,)).fetchone()
        finally:
            db.close()
        return row or ("", "")

    def slurm_jobs(self, job):
        return self.cluster.jobs("granary-" + job)

    def slurm_state(self, job):
        js = self.slurm_jobs(job)
        return js[-1][2] if js else None

    def wait_slurm(self, job, states, timeout=60):
        t0 = time.time()
        while time.time() - t0 < timeout:
            s = self.slurm_state(job)
            if s in states:
                return s
            time.sleep(0.2)
        return self.slurm_state(job)

    def wait_step(self, job, timeout=60):
        """Until the job's status shows engine steps (the run is under way)."""
        t0 = time.time()
        while time.time() - t0 < timeout:
            g = self.daemon.get(f"/jobs/{job}").json()
            if g["status"] != "running" or g["granary"].get("step", 0) > 0:
                return g
            time.sleep(0.2)
        return self.daemon.get(f"/jobs/{job}").json()

    def stop(self):
        if self.daemon:
            rc = self.daemon.stop()
            grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
            if grd.FAILURES:
                print(self.daemon.log_text()[-3000:])
            self.daemon.cleanup()
        if grd.FAILURES and self.cluster.dir:
            print(self.cluster.logs(tail=15))
        self.cluster.stop()
        if not os.environ.get("KEEP_TEST_DIRS"):
            shutil.rmtree(self.shared, ignore_errors=True)


def end_to_end(s):
    """A short job through granaryd and Slurm, the same file as a direct run."""
    d = s.daemon
    r = d.submit(SHORT)
    grd.check(r.status == 201, f"submitted ({r.status})")
    job = r.json()["jobID"]
    t0 = time.time()
    fin = d.wait(job, timeout=400)
    grd.check(fin["status"] == "successful",
              f"end to end: successful in {time.time() - t0:.1f} s ({fin['message']})")
    executor, handle = s.handle(job)
    sid = handle.split(":")[1] if handle.startswith("slurm:") else None
    grd.check(executor == "slurm" and sid and sid.isdigit(),
              f"the row names the Slurm job ({executor} {handle})")
    jobs = s.slurm_jobs(job)
    grd.check(len(jobs) == 1 and jobs[0][0] == sid and jobs[0][2] == "COMPLETED",
              f"Slurm ran it once, as job {sid}, COMPLETED ({jobs})")
    folder = s.job_dir(job)
    result = os.path.join(folder, "result.h5")
    grd.check(os.path.exists(result) and os.path.exists(os.path.join(folder, "slurm-job.sh")),
              "the result and the batch script are in the shared folder")
    res = d.get(f"/jobs/{job}/results/summary")
    grd.check(res.status == 200 and res.json()["packing"]["grains"] == 200,
              f"the summary is served from the shared folder ({res.status})")
    f = d.get(f"/jobs/{job}/results/file")
    grd.check(f.status == 200 and f.body == open(result, "rb").read(),
              "the downloaded result file is the one in the shared folder")
    # the same scene run directly
    ref_dir = tempfile.mkdtemp(prefix="granary-ref-")
    try:
        with open(os.path.join(ref_dir, "scene.json"), "w") as f:
            json.dump(SHORT, f)
        scene = d.get(f"/jobs/{job}/inputs")
        subprocess.run([CLI, "run", os.path.join(folder, "scene.json"), "-o",
                        os.path.join(ref_dir, "ref.h5"), "--threads", "1", "--no-pin",
                        "--quiet"], check=True, capture_output=True, cwd=ref_dir)
        diffs, n = grd.h5_differences(result, os.path.join(ref_dir, "ref.h5"))
        for line in diffs[:10]:
            print("     " + line)
        grd.check(not diffs and n["datasets"] > 20,
                  f"the result equals a direct 'granary run' of its scene ({n['datasets']} "
                  f"datasets, {n['attributes']} attributes, {len(diffs)} differences; "
                  f"inputs {scene.status})")
    finally:
        shutil.rmtree(ref_dir, ignore_errors=True)
    return job


def cancel_running(s):
    """DELETE while the Slurm job runs: Slurm says CANCELLED, the job is dismissed."""
    d = s.daemon
    # every CPU of the node taken by another job: ours waits in the queue
    r = s.cluster.run("sbatch", "--parsable", f"--ntasks={s.cluster.cpus}", "--job-name=blocker",
                      "-o", "/dev/null", "--wrap", "sleep 120")
    blocker = r.stdout.strip().split(";")[0]
    s.cluster._wait("the blocker running", lambda: ("blocker", "RUNNING") in [
        (n, st) for _, n, st in s.cluster.jobs("blocker")], 30)
    job = d.submit(LONGER).json()["jobID"]
    t0 = time.time()
    g = d.get(f"/jobs/{job}").json()
    while "Resources" not in g["message"] and time.time() - t0 < 30:
        time.sleep(0.2)
        g = d.get(f"/jobs/{job}").json()
    grd.check(g["status"] == "running" and "queued in Slurm as job" in g["message"] and
              "Resources" in g["message"],
              f"a job waiting in Slurm's queue says so: {g['status']}, '{g['message']}'")
    s.cluster.run("scancel", blocker)
    st = s.wait_slurm(job, ("RUNNING",))
    grd.check(st == "RUNNING", f"cancel: the Slurm job runs ({st})")
    g = s.wait_step(job)
    # the steps come from the status file at once, the message from the
    # daemon's next poll of Slurm (every --slurm-poll seconds)
    t0 = time.time()
    while "running in Slurm as job" not in g["message"] and time.time() - t0 < 10:
        time.sleep(0.2)
        g = d.get(f"/jobs/{job}").json()
    grd.check("running in Slurm as job" in g["message"],
              f"its message says where it runs within 10 s of its first steps: '{g['message']}'")
    grd.check(g["status"] == "running" and g["granary"].get("step", 0) > 0,
              f"cancel: the engine reports steps through its status file "
              f"(step {g['granary'].get('step')})")
    r = d.request("DELETE", f"/jobs/{job}")
    grd.check(r.status == 200, f"DELETE answered 200 ({r.status})")
    st = s.wait_slurm(job, ("CANCELLED",), timeout=30)
    grd.check(st == "CANCELLED", f"Slurm says CANCELLED ({st})")
    fin = d.wait(job, timeout=30)
    grd.check(fin["status"] == "dismissed", f"the job's status is dismissed ({fin['status']})")
    t0 = time.time()
    while os.path.exists(s.job_dir(job)) and time.time() - t0 < 15:
        time.sleep(0.2)
    grd.check(not os.path.exists(s.job_dir(job)), "the job's folder is removed")


def restart_while_running(s):
    """kill -9 of the daemon while the Slurm job runs: the next daemon finds it
    again (same Slurm job, never a second one) and the job completes."""
    d = s.daemon
    job = d.submit(LONGER).json()["jobID"]
    st = s.wait_slurm(job, ("RUNNING",))
    g = s.wait_step(job)
    _, handle = s.handle(job)
    grd.check(st == "RUNNING" and g["status"] == "running",
              f"restart: the Slurm job runs ({st}, {handle})")
    d.kill9()
    st = s.slurm_state(job)
    grd.check(st == "RUNNING", f"the Slurm job goes on without the daemon ({st})")
    d.start()
    g = d.get(f"/jobs/{job}").json()
    grd.check(g["status"] == "running", f"after the restart the job is running ({g['status']})")
    fin = d.wait(job, timeout=400)
    grd.check(fin["status"] == "successful",
              f"the job found again completes ({fin['status']}: {fin['message']})")
    _, handle2 = s.handle(job)
    jobs = s.slurm_jobs(job)
    grd.check(handle2 == handle and len(jobs) == 1 and jobs[0][2] == "COMPLETED",
              f"one Slurm job, the same before and after the restart ({handle2}, {jobs})")
    grd.check("took up its slurm run" in d.log_text(), "the log says the run was taken up again")
    grd.check(os.path.exists(os.path.join(s.job_dir(job), "result.h5")), "result in place")


def cancelled_outside(s):
    """An operator's scancel: the job fails, saying so."""
    d = s.daemon
    job = d.submit(LONGER).json()["jobID"]
    st = s.wait_slurm(job, ("RUNNING",))
    _, handle = s.handle(job)
    s.cluster.run("scancel", handle.split(":")[1])
    fin = d.wait(job, timeout=60)
    msg = f"{fin['message']} / {fin['granary'].get('error')}"
    grd.check(fin["status"] == "failed" and "cancel" in msg,
              f"scancel from outside: the job failed, saying it was cancelled ({st}; {msg})")


def vanished(s):
    """The Slurm job ends while no daemon watches, and slurmctld forgets it
    (restarted without its state): the engine's status file decides, and the
    job that finished is successful. Then a stored Slurm id that names another
    job now (ids wrap, a new slurmctld numbers from 1): taken for LOST, that
    job left alone, the status file decides again."""
    d = s.daemon
    job = d.submit(SHORT).json()["jobID"]
    st = s.wait_slurm(job, ("RUNNING",))
    d.kill9()
    st = s.wait_slurm(job, ("COMPLETED", "FAILED"), timeout=300)
    grd.check(st == "COMPLETED", f"vanished: the Slurm job completed without the daemon ({st})")
    s.cluster.restart_controller(clean=True)
    grd.check(s.slurm_jobs(job) == [], "vanished: slurmctld forgot the job")
    d.start()
    fin = d.wait(job, timeout=60)
    grd.check(fin["status"] == "successful",
              f"vanished: the status file's outcome decides: successful ({fin['message']})")
    grd.check("no longer knows" in d.log_text(), "vanished: the log says Slurm forgot the job")

    job = d.submit(SHORT).json()["jobID"]
    st = s.wait_slurm(job, ("RUNNING",))
    d.kill9()
    st = s.wait_slurm(job, ("COMPLETED", "FAILED"), timeout=300)
    r = s.cluster.run("sbatch", "--parsable", "--hold", "--job-name=someone-else", "--wrap",
                      "true", "-o", "/dev/null")
    other = r.stdout.strip().split(";")[0]
    db = sqlite3.connect(os.path.join(d.dir, "var", "granary.db"), timeout=10)
    with db:
        db.execute("UPDATE jobs SET exec_handle = ? WHERE id = ?", (f"slurm:{other}:{job}", job))
    db.close()
    d.start()
    fin = d.wait(job, timeout=60)
    grd.check(fin["status"] == "successful",
              f"an id naming another job: the status file decides ({fin['message']})")
    grd.check("is now another job" in d.log_text(), "the log says the id names another job now")
    others = s.cluster.jobs("someone-else")
    grd.check(len(others) == 1 and others[0][2] == "PENDING",
              f"the other job is left alone ({others})")
    s.cluster.run("scancel", "--name", "someone-else", check=False)


def rest_unreachable(s):
    """slurmrestd stops while a job runs: the job stays running (nothing is
    relaunched while Slurm cannot say), and completes once it answers again."""
    d = s.daemon
    job = d.submit(LONGER).json()["jobID"]
    st = s.wait_slurm(job, ("RUNNING",))
    s.wait_step(job)
    s.cluster.stop_daemon("slurmrestd")
    time.sleep(3)
    g = d.get(f"/jobs/{job}").json()
    grd.check(g["status"] == "running" and "cannot ask Slurm" in d.log_text(),
              f"slurmrestd gone: the job stays running, the log says why ({g['status']})")
    s.cluster.start_rest()
    fin = d.wait(job, timeout=400)
    jobs = s.slurm_jobs(job)
    grd.check(fin["status"] == "successful" and len(jobs) == 1,
              f"slurmrestd back: the job completes, one Slurm job ({fin['status']}, {jobs})")
    grd.check("Slurm answers again" in d.log_text(), "the log says Slurm answers again")


def two_ranks(s):
    """A job of 2 ranks: one Slurm job of 2 tasks, both started by srun
    --mpi=pmix in the job's folder (a stand-in engine), rank 0's status file
    the job's progress; a DELETE cancels the Slurm job and every rank."""
    fake = os.path.join(s.shared, "fake-engine")
    grd.fake_engine(fake, "SLURM_PROCID", "SLURM_NTASKS")
    d = grd.Daemon(*s.daemon_args("--engine", fake, "--max-ranks", "2"),
                   env={"SLURM_CONF": s.cluster.conf})
    try:
        d.start()
        job = d.submit(scenes.lattice_silo(n=50), ranks=2).json()["jobID"]
        jd = s.job_dir(job)
        ranks = grd.read_ranks(jd)
        grd.check(all(len(x) > 6 and x[1] == "1" and x[2] == "2" and
                      x[3:7] == ["run", "scene.json", "-o", "result.h5"] for x in ranks),
                  f"two ranks: both tasks of one Slurm job run the engine in its folder: {ranks}")
        script = open(os.path.join(jd, "slurm-job.sh")).read()
        grd.check("exec srun --mpi=pmix --ntasks=2 --cpus-per-task=1 --kill-on-bad-exit=1 '"
                  in script, "the batch script starts them with srun --mpi=pmix --ntasks=2")
        t0 = time.time()
        g = d.get(f"/jobs/{job}").json()
        while g["granary"]["step"] != 4321 and time.time() - t0 < 10:
            time.sleep(0.1)
            g = d.get(f"/jobs/{job}").json()
        grd.check(g["status"] == "running" and g["granary"]["step"] == 4321 and
                  g["granary"]["executor"] == "slurm" and g["granary"]["ranks"] == 2,
                  f"rank 0's status file is the job's progress (step {g['granary']['step']})")
        pids = [int(x[0]) for x in ranks if x]
        r = d.request("DELETE", f"/jobs/{job}")
        st = s.wait_slurm(job, ("CANCELLED",), timeout=30)
        t0 = time.time()
        while time.time() - t0 < 15 and any(os.path.exists(f"/proc/{p}") for p in pids):
            time.sleep(0.1)
        grd.check(r.status == 200 and st == "CANCELLED" and
                  not any(os.path.exists(f"/proc/{p}") for p in pids),
                  f"DELETE: Slurm says {st}, both ranks gone")
        rc = d.stop()
        grd.check(rc == 0, f"that daemon exits 0 ({rc})")
    finally:
        d.cleanup()
