"""End to end: submit a small scene, follow it, read every result
sub-resource while it runs and when it is done, download the file, and check
the served numbers against the HDF5 file itself."""
import math
import os
import tempfile

import grd
import scenes

d = grd.Daemon("--threads", "1").start()
try:
    r = d.get("/")
    grd.check(r.status == 200 and any(l["rel"] == "service-desc" for l in r.json()["links"]),
              "landing page with links")
    grd.check(d.get("/conformance").status == 200, "conformance")
    grd.check(d.get("/health").json()["status"] == "ok", "health ok")
    procs = d.get("/processes").json()["processes"]
    grd.check(sorted(p["id"] for p in procs) == ["silo-discharge", "silo-sweep"],
              "two processes listed")
    desc = d.get("/processes/silo-sweep").json()
    grd.check("overweights" in desc["inputs"] and "scene" in desc["inputs"],
              "sweep description lists scene and overweights")

    r = d.submit(scenes.lattice_silo(discharge_time=0.4))
    grd.check(r.status == 201, f"submit -> 201 (got {r.status})")
    job = r.json()["jobID"]
    grd.check(r.headers["Location"] == f"{d.url}/jobs/{job}", "Location header (absolute)")

    # While it runs: ETag/304, Retry-After, live sub-resources.
    seen_running = False
    live_ok = False
    for _ in range(200):
        s = d.get(f"/jobs/{job}")
        st = s.json()
        if st["status"] == "running":
            seen_running = True
            etag = s.headers["ETag"]
            grd.check(s.headers.get("Retry-After") is not None, "Retry-After while running") \
                if not live_ok else None
            again = d.get(f"/jobs/{job}", headers={"If-None-Match": etag})
            if again.status == 304:
                live_ok = True
            series = d.get(f"/jobs/{job}/results/series?names=grains_in_silo")
            if series.status == 200:
                live_ok = live_ok and "grains_in_silo" in series.json()
        if st["status"] in ("successful", "failed"):
            break
        import time
        time.sleep(0.1)
    grd.check(seen_running, "job seen running")
    grd.check(live_ok, "304 on an unchanged status and series readable while running")
    final = d.wait(job)
    grd.check(final["status"] == "successful", f"job successful ({final.get('message')})")
    grd.check(final["progress"] == 100, "progress 100 at the end")

    lst = d.get("/jobs?limit=1&offset=0").json()
    grd.check(lst["numberMatched"] >= 1 and len(lst["jobs"]) == 1, "job list paging")
    grd.check(d.get("/jobs?status=successful").json()["jobs"][0]["jobID"] == job,
              "job list status filter")

    res = d.get(f"/jobs/{job}/results")
    grd.check(res.status == 200, "results document")
    outs = res.json()
    grd.check(sorted(outs) == ["result", "summary"] and
              outs["result"]["href"] == f"{d.url}/jobs/{job}/results/file" and
              outs["summary"]["href"] == f"{d.url}/jobs/{job}/results/summary",
              "results: the outputs by id, by reference")

    f = d.get(f"/jobs/{job}/results/file")
    grd.check(f.status == 200 and f.headers["Content-Type"] == "application/x-hdf5",
              "file download")
    h5 = os.path.join(tempfile.mkdtemp(), "result.h5")
    open(h5, "wb").write(f.body)
    grd.check(f.body == open(os.path.join(d.job_dir(job), "result.h5"), "rb").read(),
              "downloaded file equals the job's file")

    summ = d.get(f"/jobs/{job}/results/summary").json()
    for key in ("steady_rate", "onset_height", "discharge_time"):
        want = grd.h5_attr(h5, "/derived", key)
        got = summ["derived"][key]
        grd.check((got is None and math.isnan(want)) or got == want,
                  f"summary derived.{key} = file ({got} vs {want})")
    grd.check(summ["packing"]["grains"] == grd.h5_attr(h5, "/packing", "grains"),
              "summary packing.grains = file")

    ser = d.get(f"/jobs/{job}/results/series?names=grains_in_silo,discharged").json()
    want = grd.h5_values(h5, "/observables/grains_in_silo/value")
    grd.check(ser["grains_in_silo"] == want, f"series grains_in_silo = file ({len(want)} values)")
    want_t = grd.h5_values(h5, "/observables/grains_in_silo/time")
    grd.check(ser["time"] == want_t, "series time = file")

    flow = d.get(f"/jobs/{job}/results/flow").json()
    grd.check(flow["steady_rate"] == grd.h5_attr(h5, "/derived", "steady_rate"),
              "flow steady_rate = file")

    blocks = d.get(f"/jobs/{job}/results/blocks?size=50").json()
    grd.check(blocks["size"] == 50 and len(blocks["blocks"]) >= 1, "blocks of 50 grains")

    field = d.get(f"/jobs/{job}/results/field?name=count&block=0&size=50").json()
    grd.check(field["nr"] == len(field["r"]) and field["nz"] == len(field["z"]) and
              len(field["values"]) == field["nz"], "field shape nz x nr")
    nsnap = field["snapshots"]
    # The count field of block 0 recomputed from the file: mean over its snapshots.
    nr, nz = field["nr"], field["nz"]
    counts = grd.h5_values(h5, "/fields/count")
    gis = grd.h5_values(h5, "/fields/grains_in_silo")
    n0 = summ["packing"]["grains"]
    idx = [i for i, g in enumerate(gis) if n0 - 50 < g <= n0]
    grd.check(len(idx) == nsnap, f"block 0 holds {nsnap} snapshots (file: {len(idx)})")
    if idx:
        mean00 = sum(counts[i * nr * nz] for i in idx) / len(idx)
        grd.check(abs(field["values"][0][0] - mean00) <= 1e-6 * max(1, abs(mean00)),
                  f"field count[0][0] = mean of the file's snapshots ({mean00})")

    prof = d.get(f"/jobs/{job}/results/profile?name=vz&z=0.0015&block=0&size=50")
    grd.check(prof.status == 200 and prof.json()["axis"] == "r", "profile along r")
    profz = d.get(f"/jobs/{job}/results/profile?name=vz&r=0.0005&block=0&size=50")
    grd.check(profz.status == 200 and profz.json()["axis"] == "z", "profile along z")
    csv = d.get(f"/jobs/{job}/results/series?names=grains_in_silo&format=csv")
    grd.check(csv.status == 200 and csv.headers["Content-Type"].startswith("text/csv") and
              csv.body.decode().count("\n") == len(want) + 1, "series as CSV")
    bad = d.get(f"/jobs/{job}/results/field?name=nonsense")
    grd.check(bad.status == 400 and bad.json()["errors"][0]["pointer"].startswith("#/query/"),
              "bad field name -> 400 with a query pointer")
    m = d.get("/metrics").body.decode()
    grd.check("granary_queue_length 0" in m and 'granary_jobs{state="successful"} 1' in m and
              "granary_http_requests_total" in m, "metrics")
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
