"""Load: 50 concurrent clients poll job status (with If-None-Match) and fetch
result slices of 2 running jobs for 30 s, while a third, short job starts,
finishes and is read the same way (its file is closed and renamed under the
readers). No request may fail; the latency percentiles are printed (p99 must
stay under 2 s on a loaded 2-core machine)."""
import os
import random
import threading
import time
import urllib.error
import urllib.request

import grd
import scenes

CLIENTS = int(os.environ.get("LOAD_CLIENTS", "50"))
SECONDS = float(os.environ.get("LOAD_SECONDS", "30"))
P99_MS = float(os.environ.get("LOAD_P99_MS", "2000"))  # sanitizer builds are slower


def jammed_silo(seed):
    """A silo whose narrow orifice jams: the discharge stage records fields for
    a long time without the silo emptying."""
    s = scenes.lattice_silo(seed=seed, discharge_time=20.0)
    s["walls"][1]["orifice_diameter"] = 0.0021
    s["stages"][-1]["stall_time"] = 0
    return s


d = grd.Daemon("--jobs", "3", "--threads", "1", "--per-ip", "200", "--http-threads", os.environ.get("LOAD_HTTP_THREADS", "16")).start()
try:
    jobs = [d.submit(jammed_silo(s)).json()["jobID"] for s in (1, 2)]
    t0 = time.time()
    while time.time() - t0 < 60:
        ready = all(d.get(f"/jobs/{j}/results/blocks?size=50").status == 200 and
                    d.get(f"/jobs/{j}/results/blocks?size=50").json()["blocks"] for j in jobs)
        if ready:
            break
        time.sleep(0.2)
    grd.check(ready, "both jobs are discharging and have field snapshots")

    short = d.submit(scenes.lattice_silo(seed=9, discharge_time=0.3)).json()["jobID"]
    lat, errors, codes, by_kind = [], [], {}, {}
    lock = threading.Lock()
    stop = time.time() + SECONDS

    def client(k):
        rnd = random.Random(k)
        etags = {}
        while time.time() < stop:
            j = rnd.choice(jobs + [short])
            kind = rnd.random()
            headers = {}
            if kind < 0.5:
                path = f"/jobs/{j}"
                if j in etags:
                    headers["If-None-Match"] = etags[j]
            elif kind < 0.7:
                path = f"/jobs/{j}/results/series?names=grains_in_silo,kinetic_energy"
            elif kind < 0.85:
                path = f"/jobs/{j}/results/profile?name=vz&z=0.0015&block=0&size=50"
            elif kind < 0.95:
                path = f"/jobs/{j}/results/field?name=density&block=0&size=50"
            else:
                path = f"/jobs/{j}/results/summary"
            req = urllib.request.Request(d.url + path, headers=headers)
            detail = b""
            t = time.perf_counter()
            try:
                with urllib.request.urlopen(req, timeout=30) as r:
                    r.read()
                    code = r.status
                    if path == f"/jobs/{j}":
                        etags[j] = r.headers["ETag"]
            except urllib.error.HTTPError as e:  # noqa: PERF203
                code = e.code
                detail = e.read()[:400]
                if code >= 500:
                    print(f"  {code} on {path}: {detail}", flush=True)
            except Exception as e:  # noqa: BLE001 - any transport failure is a failure
                code = repr(e)
            dt = time.perf_counter() - t
            kind_name = "status" if path == f"/jobs/{j}" else path.split("/")[4].split("?")[0]
            with lock:
                lat.append(dt)
                by_kind.setdefault(kind_name, []).append(dt)
                codes[code] = codes.get(code, 0) + 1
                # The short job has no result file until it starts.
                starting = j == short and "/results" in path and (
                    code == 404 or (code == 400 and b"no field snapshot" in detail))
                if code not in (200, 304) and not starting:
                    errors.append((path, code))
            time.sleep(rnd.uniform(0.0, 0.1))

    threads = [threading.Thread(target=client, args=(k,)) for k in range(CLIENTS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    lat.sort()
    n = len(lat)
    p = lambda q: lat[min(n - 1, int(q * n))] * 1000  # noqa: E731
    print(f"{CLIENTS} clients, {SECONDS:.0f} s: {n} requests ({n / SECONDS:.0f}/s), "
          f"codes {codes}; latency ms p50 {p(0.5):.1f} p90 {p(0.9):.1f} p99 {p(0.99):.1f} "
          f"max {lat[-1] * 1000:.1f}")
    for k, v in sorted(by_kind.items()):
        v.sort()
        print(f"  {k:8s} {len(v):5d} requests, p50 {v[len(v) // 2] * 1000:.1f} ms, "
              f"p99 {v[min(len(v) - 1, int(0.99 * len(v)))] * 1000:.1f} ms")
    grd.check(not errors, f"no failed request ({len(errors)} failed: {errors[:3]})")
    grd.check(p(0.99) < P99_MS, f"p99 latency {p(0.99):.1f} ms < {P99_MS:.0f} ms")
    running = [d.get(f"/jobs/{j}").json()["status"] for j in jobs]
    grd.check(running == ["running", "running"], f"both jobs still running ({running})")
    rate = [float(l.split()[1]) for l in d.get("/metrics").body.decode().splitlines()
            if l.startswith("granary_particle_steps_per_second")]
    grd.check(rate and rate[0] > 0, f"metrics show the simulation speed ({rate})")
    fin = d.wait(short, timeout=180)
    grd.check(fin["status"] == "successful", f"the short job finished under load ({fin['message']})")
    h5 = os.path.join(d.job_dir(short), "result.h5")
    grd.check(len(grd.h5_values(h5, "/observables/grains_in_silo/value")) > 10,
              "its result file is intact")
    for j in jobs:
        grd.check(d.request("DELETE", f"/jobs/{j}").json()["status"] == "dismissed",
                  "dismissed after the load")
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
