"""The process executor's mpirun path, with a stand-in engine (a shell script
run on every rank): a job asking 2 ranks on a server of 1 core is launched
as `mpirun -np 2 --oversubscribe ... granary run ...`, both ranks start in
the job's folder with OMP_NUM_THREADS, rank 0's status file is the job's
progress, and a DELETE stops every rank (mpirun puts each in a process group
of its own) and removes the folder; the memory limit counts every rank.
Skipped without mpirun."""
import os
import re
import shutil
import sys
import time

import grd
import scenes

MPIRUN = shutil.which("mpirun")
if not MPIRUN:
    print("SKIP: no mpirun (Debian's openmpi-bin)")
    sys.exit(77)

d = grd.Daemon()
fake = os.path.join(d.dir, "fake-engine")
grd.fake_engine(fake, "OMPI_COMM_WORLD_RANK")
d.args += ["--engine", fake, "--cores", "1", "--max-ranks", "2", "--threads", "1",
           "--cancel-grace", "2"]
leader = None
try:
    d.start()
    job = d.submit(scenes.lattice_silo(n=50), ranks=2).json()["jobID"]
    jd = d.job_dir(job)
    ranks = grd.read_ranks(jd)
    grd.check(all(len(x) > 3 for x in ranks), f"both ranks started in the job's folder: {ranks}")
    grd.check(all(x[1] == "1" and x[2:6] == ["run", "scene.json", "-o", "result.h5"] and
                  "--status" in x and "--checkpoint" in x for x in ranks if len(x) > 6),
              "each rank runs `granary run scene.json -o result.h5 --status ... --checkpoint "
              "...` with OMP_NUM_THREADS=1")
    m = re.search(rf"job {job}: process run local:(\d+):", d.log_text())
    leader = int(m.group(1)) if m else None
    cmd = open(f"/proc/{leader}/cmdline").read().split("\0") if leader else []
    grd.check(os.path.basename(cmd[0]) in ("mpirun", "mpiexec", "orterun", "prterun") and
              cmd[1:3] == ["-np", "2"] and "--oversubscribe" in cmd and
              (os.geteuid() != 0 or "--allow-run-as-root" in cmd),
              f"launched as {' '.join(cmd[:8])} ...")
    t0 = time.time()
    g = d.get(f"/jobs/{job}").json()
    while g["granary"]["step"] != 4321 and time.time() - t0 < 10:
        time.sleep(0.1)
        g = d.get(f"/jobs/{job}").json()
    grd.check(g["status"] == "running" and g["granary"]["step"] == 4321 and
              g["granary"]["executor"] == "process" and g["granary"]["ranks"] == 2,
              f"rank 0's status file is the job's progress (step {g['granary']['step']})")
    pids = [int(x[0]) for x in ranks if x]
    r = d.request("DELETE", f"/jobs/{job}")
    grd.check(r.status == 200, "dismissed")
    t0 = time.time()
    while time.time() - t0 < 15 and (any(grd.alive(p) for p in pids) or grd.alive(leader)):
        time.sleep(0.05)
    grd.check(not any(grd.alive(p) for p in pids) and not grd.alive(leader),
              f"mpirun and both ranks stopped {time.time() - t0:.2f} s after the DELETE")
    t0 = time.time()
    while os.path.exists(jd) and time.time() - t0 < 10:
        time.sleep(0.05)
    grd.check(not os.path.exists(jd), "the job's folder removed")
    rc = d.stop()
    grd.check(rc == 0, f"daemon exit 0 ({rc})")

    # -- the memory limit counts every rank (each holds the whole grain store)
    d.args += ["--max-memory-mb", "1"]
    d.start()
    one = d.submit(scenes.lattice_silo(n=700), ranks=1)
    two = d.submit(scenes.lattice_silo(n=700), ranks=2)
    detail = two.json().get("detail", "")
    grd.check(one.status == 201 and two.status == 400 and "each of 2 ranks" in detail,
              f"700 grains fit 1 MB on one rank, not on two: {detail}")
    if one.status == 201:
        d.request("DELETE", f"/jobs/{one.json()['jobID']}")
    rc = d.stop()
    grd.check(rc == 0, f"daemon exit 0 ({rc})")
finally:
    if d.proc:
        d.kill9()
    if leader:
        grd.kill_sessions({leader})
    d.cleanup()
grd.finish()
