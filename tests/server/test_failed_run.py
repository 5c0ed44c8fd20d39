"""A failed run keeps what it measured. A scene that blows up numerically in
its discharge (dt ten times the stable one with the check off: grains overlap
past numerics.max_overlap within a few hundred steps) through `granary run`:
exit 1, the file under its final name, marked failed at the root with the
error, stage, step and time, its series, frames and fields readable, /derived
"partial", and `granary info` printing the FAILED banner and exiting 1.
SIGINT on a run leaves its file marked interrupted. Through the daemon the
job is failed with the engine's message, granary.result says "failed", and
the results document, its views and the file serve what was measured."""
import os
import signal
import subprocess
import tempfile
import time

import h5py  # Debian's python3-h5py

import grd
import scenes

CLI = os.environ.get("GRANARY_CLI", "granary")
DT = 5e-5  # the lattice silo runs at 5e-6


def blow_up():
    s = scenes.lattice_silo(dt=DT, check_dt=False, settle_time=0.0005, discharge_time=0.5)
    s["outputs"]["series_interval"] = 0.0002
    s["outputs"]["fields"] = {"every": 20}
    s["outputs"]["particles"] = {"every": 20}
    return s


def root_attrs(path):
    with h5py.File(path, "r") as f:
        # string attributes are variable-length UTF-8: h5py gives str, not bytes
        a = {k: f.attrs[k] for k in f.attrs}
        a["derived_status"] = f["/derived"].attrs["status"]
        a["series"] = f["/observables/grains/time"].shape[0]
        a["frames"] = f["/particles/grains/id/value"].shape
        a["fields"] = f["/fields/vz"].shape[0] if "vz" in f["/fields"] else 0
        a["in_silo"] = list(f["/observables/grains_in_silo/value"][:])
    return a


def check_failed_file(path, what):
    a = root_attrs(path)
    grd.check(a.get("status") == "failed", f"{what}: root status {a.get('status')!r}")
    grd.check("overlaps" in a.get("error", "") and a.get("error_code") == "unstable",
              f"{what}: error {a.get('error_code')!r}: {a.get('error', '')[:60]}...")
    grd.check(a.get("error_stage") == "discharge" and a.get("error_stage_index") == 2,
              f"{what}: error_stage {a.get('error_stage')!r} (index {a.get('error_stage_index')})")
    step, t = int(a.get("error_step", -1)), float(a.get("error_time", -1))
    grd.check(step > 10 and abs(t - step * DT) < 1e-9 * max(t, 1e-12) + 1e-15,
              f"{what}: error_step {step}, error_time {t} s = step x dt")
    grd.check(f"step {step + 1}," in a.get("error", ""),
              f"{what}: the message names the failing step, the one after error_step")
    grd.check(a["derived_status"] == "partial", f"{what}: /derived status {a['derived_status']!r}")
    grd.check(a["series"] >= 10 and len(a["in_silo"]) == a["series"],
              f"{what}: {a['series']} series records readable")
    grd.check(a["frames"][0] >= 2 and a["frames"][1] == 200,
              f"{what}: particle frames {a['frames']}")
    grd.check(a["fields"] >= 2, f"{what}: {a['fields']} field snapshots")
    return a


tmp = tempfile.mkdtemp(prefix="granary-failed-")
try:
    # -- granary run: an engine error
    scene = os.path.join(tmp, "blowup.json")
    with open(scene, "w") as f:
        import json
        json.dump(blow_up(), f)
    out = os.path.join(tmp, "blowup.h5")
    p = subprocess.run([CLI, "run", scene, "-o", out, "--threads", "1", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    grd.check(p.returncode == 1, f"granary run of a blow-up exits 1 (got {p.returncode})")
    grd.check("unstable" in p.stderr and f"kept in {out}" in p.stderr,
              f"it prints the error and where the result is: {p.stderr.strip()[-120:]}")
    grd.check(os.path.exists(out) and not os.path.exists(out + ".part"),
              "the failed run's file has its final name, no .part left")
    grd.check(os.path.exists(os.path.join(tmp, "blowup.xdmf")),
              "and its XDMF sidecar for ParaView beside it")
    cli_attrs = check_failed_file(out, "run")

    info = subprocess.run([CLI, "info", out], capture_output=True, text=True, timeout=60)
    lines = info.stdout.splitlines()
    grd.check(info.returncode == 1, f"granary info of a failed file exits 1 (got {info.returncode})")
    grd.check(bool(lines) and lines[0].startswith("FAILED:"), f"banner first: {lines[:1]}")
    text = info.stdout
    grd.check("overlaps" in text and "error_stage            discharge" in text and
              f"error_step             {cli_attrs['error_step']}" in text and
              "error_time" in text and "status                 failed" in text,
              "info shows the error, its stage, step and time and the status")

    # -- granary run before its first step: a packing that does not exist
    early = os.path.join(tmp, "early.h5")
    p = subprocess.run([CLI, "run", scene, "-o", early, "--packing",
                        os.path.join(tmp, "missing.h5"), "--quiet"],
                       capture_output=True, text=True, timeout=60)
    grd.check(p.returncode != 0 and os.path.exists(early),
              f"a run failing before its first step keeps its file too (exit {p.returncode})")
    if os.path.exists(early):
        with h5py.File(early, "r") as f:
            st = f.attrs["status"]
            stage = int(f.attrs["error_stage_index"])
            has_scene = "scene" in f["/parameters"]
        grd.check(st == "failed" and stage == -1 and has_scene,
                  f"marked failed before any stage ({st}, stage {stage}), scene kept")

    # -- granary run: SIGINT
    long_scene = scenes.lattice_silo(settle_time=30.0)
    long_scene["stages"][0]["ke_per_grain"] = 1e-30  # never settles: runs until stopped
    ls = os.path.join(tmp, "long.json")
    with open(ls, "w") as f:
        json.dump(long_scene, f)
    lout = os.path.join(tmp, "long.h5")
    proc = subprocess.Popen([CLI, "run", ls, "-o", lout, "--threads", "1", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not os.path.exists(lout + ".part") and time.time() - t0 < 30:
        time.sleep(0.05)
    time.sleep(1.0)  # some records (a few under the sanitizers, a hundred in a release build)
    proc.send_signal(signal.SIGINT)
    so, se = proc.communicate(timeout=60)
    grd.check(proc.returncode == 1, f"SIGINT: granary run exits 1 (got {proc.returncode})")
    grd.check(os.path.exists(lout) and not os.path.exists(lout + ".part"),
              "SIGINT: the file is kept under its final name")
    if os.path.exists(lout):
        with h5py.File(lout, "r") as f:
            st = f.attrs["status"]
            code = f.attrs["error_code"]
            n = f["/observables/grains/time"].shape[0]
            stage = f.attrs["error_stage"]
            msg = f.attrs["error"]
        grd.check(st == "interrupted" and code == "interrupted" and stage == "settle" and n >= 2,
                  f"SIGINT: marked {st} ({code}) in stage {stage!r} with {n} series records")
        grd.check(msg == "interrupted by SIGINT" and "interrupted by SIGINT" in se,
                  f"SIGINT: the error says so ({msg!r})")
        info = subprocess.run([CLI, "info", lout], capture_output=True, text=True, timeout=60)
        grd.check(info.returncode == 1 and info.stdout.startswith("INTERRUPTED:"),
                  f"info of an interrupted file: INTERRUPTED banner, exit {info.returncode}")

    # -- the daemon
    d = grd.Daemon("--jobs", "1", "--threads", "1").start()
    try:
        job = d.submit(blow_up()).json()["jobID"]
        fin = d.wait(job)
        grd.check(fin["status"] == "failed", f"daemon: job failed ({fin['message']})")
        grd.check("unstable" in fin["message"] and "overlaps" in (fin["granary"]["error"] or ""),
                  f"daemon: status message and error kept: {fin['granary']['error'][:60]}...")
        grd.check(fin["granary"].get("result") == "failed",
                  f"daemon: granary.result {fin['granary'].get('result')!r}")
        grd.check(any(lk["href"].endswith(f"/jobs/{job}/results") for lk in fin["links"]),
                  "daemon: the failed job links its results")
        jd = d.job_dir(job)
        grd.check(os.path.exists(os.path.join(jd, "result.h5")) and
                  not os.path.exists(os.path.join(jd, "checkpoint.h5")) and
                  not os.path.exists(os.path.join(jd, "result.ckpt.h5")),
                  "daemon: result file kept, checkpoints removed")

        res = d.get(f"/jobs/{job}/results")
        grd.check(res.status == 200 and "summary" in res.json(),
                  f"daemon: results document 200 with its summary (got {res.status})")
        res = d.get(f"/jobs/{job}/results/summary")
        grd.check(res.status == 200, f"daemon: results summary 200 (got {res.status})")
        if res.status == 200:
            s = res.json()
            o = s.get("outcome", {})
            grd.check(o.get("status") == "failed" and o.get("partial") is True and
                      o.get("stage") == "discharge" and o.get("code") == "unstable" and
                      "overlaps" in (o.get("error") or "") and
                      o.get("step") == int(cli_attrs["error_step"]),
                      f"daemon: summary outcome {o}")
            grd.check(s["derived"]["status"] == "partial",
                      f"daemon: summary derived status {s['derived']['status']!r}")
        ser = d.get(f"/jobs/{job}/results/series?names=grains_in_silo")
        grd.check(ser.status == 200 and
                  ser.json()["grains_in_silo"] == [float(x) for x in cli_attrs["in_silo"]],
                  f"daemon: series 200, the partial data ({ser.status}), same as the CLI's run")
        flow = d.get(f"/jobs/{job}/results/flow")
        grd.check(flow.status == 200 and len(flow.json()["time"]) >= 5,
                  f"daemon: flow 200 with {len(flow.json().get('time', [])) if flow.status == 200 else 0} samples")
        for sub in ("blocks?size=50", "field?name=vz&block=0&size=50",
                    "profile?name=vz&z=0.0015&block=0&size=50"):
            r = d.get(f"/jobs/{job}/results/{sub}")
            grd.check(r.status == 200, f"daemon: {sub.split('?')[0]} 200 (got {r.status})")
        f = d.get(f"/jobs/{job}/results/file")
        grd.check(f.status == 200 and f.headers.get("Content-Type") == "application/x-hdf5",
                  f"daemon: the file downloads ({f.status})")
        if f.status == 200:
            dl = os.path.join(tmp, "download.h5")
            with open(dl, "wb") as fh:
                fh.write(f.body)
            check_failed_file(dl, "daemon download")
        r = d.request("DELETE", f"/jobs/{job}")
        grd.check(r.status == 200 and r.json()["status"] == "dismissed", "daemon: dismiss")
        t0 = time.time()
        while os.path.exists(jd) and time.time() - t0 < 20:
            time.sleep(0.1)
        grd.check(not os.path.exists(jd), "daemon: a dismissed failed job's files are deleted")
    finally:
        rc = d.stop()
        grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
        d.cleanup()
finally:
    import shutil
    shutil.rmtree(tmp, ignore_errors=True)
grd.finish()
