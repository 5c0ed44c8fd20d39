"""What the dashboard polls and shows: a job's inputs as submitted
(GET /jobs/{id}/inputs) and its scene's name in statusInfo, the job list's
ETag/304 and its status list filter, the result file's download name, the
plug's removal time in the flow and summary views, and the ETags (304) of the
result views."""
import copy
import json
import os
import re
import time

import grd
import scenes

NAME = 'lattice "A"/b c'  # characters a file name must not carry


def discharge_begin_time(h5):
    """/stages/begin_time of the last discharge row, read with h5py."""
    import h5py  # Debian's python3-h5py
    os.environ["HDF5_USE_FILE_LOCKING"] = "FALSE"
    with h5py.File(h5, "r") as f:
        types = [t.decode() if isinstance(t, bytes) else str(t) for t in f["/stages/type"][()]]
        times = list(f["/stages/begin_time"][()])
    rows = [t for ty, t in zip(types, times) if ty == "discharge"]
    return float(rows[-1]) if rows else None


def etag_cycle(d, path, what):
    """A finished job's view: a strong ETag, 304 with no body for it, 200 for another."""
    r = d.get(path)
    tag = r.headers.get("ETag")
    ok = grd.check(r.status == 200 and tag is not None and re.fullmatch(r'"[0-9a-f]{16}"', tag),
                   f"{what}: 200 with a strong ETag ({r.status} {tag})")
    if not ok:
        return None
    again = d.get(path, headers={"If-None-Match": tag})
    grd.check(again.status == 304 and again.body == b"" and again.headers.get("ETag") == tag,
              f"{what}: If-None-Match -> 304, empty, same ETag")
    listed = d.get(path, headers={"If-None-Match": f'"0000000000000000", {tag}'})
    grd.check(listed.status == 304, f"{what}: a tag among several -> 304")
    stale = d.get(path, headers={"If-None-Match": '"0123456789abcdef"'})
    grd.check(stale.status == 200 and stale.body == r.body, f"{what}: another tag -> 200, same body")
    return tag


d = grd.Daemon("--jobs", "1", "--threads", "1").start()
try:
    scene = scenes.lattice_silo(discharge_time=0.4)
    scene["name"] = NAME
    r = d.submit(scene, priority=3)
    grd.check(r.status == 201, f"submit -> 201 ({r.status})")
    job = r.json()["jobID"]
    first = d.get("/jobs")  # while the job is queued or runs
    final = d.wait(job, timeout=600)  # sanitizer builds are slow
    grd.check(final["status"] == "successful", f"job successful ({final['granary']['error']})")
    h5 = os.path.join(d.job_dir(job), "result.h5")

    # 1. The inputs as submitted, the scene's name.
    grd.check(r.json()["granary"]["scene_name"] == NAME, "201 statusInfo: granary.scene_name")
    grd.check(all("scene_name" in j["granary"] for j in first.json()["jobs"]) and
              first.json()["jobs"][0]["granary"]["scene_name"] == NAME,
              "every row of /jobs has granary.scene_name")
    inp = d.get(f"/jobs/{job}/inputs")
    grd.check(inp.status == 200 and inp.headers["Content-Type"] == "application/json",
              f"GET /jobs/{{id}}/inputs -> 200 JSON ({inp.status})")
    grd.check(inp.json() == {"scene": scene, "priority": 3},
              "inputs equal the execute request's inputs (scene and priority)")
    r = d.get(f"/jobs/{job}/inputs", headers={"If-None-Match": inp.headers.get("ETag", "-")})
    grd.check(r.status == 304, "inputs: If-None-Match -> 304")
    unknown = d.get("/jobs/00000000-0000-4000-8000-000000000000/inputs")
    grd.check(unknown.status == 404 and
              unknown.headers["Content-Type"] == "application/problem+json" and
              unknown.json()["type"].endswith("/no-such-job"),
              f"inputs of an unknown job -> 404 no-such-job ({unknown.status})")
    grd.check(d.get("/jobs/not-a-job/inputs").status == 404, "inputs of a malformed id -> 404")
    grd.check(d.request("POST", f"/jobs/{job}/inputs", {}).status == 405, "POST inputs -> 405")
    grd.check(d.get(f"/jobs/{job}/inputs/x").status == 404, "below inputs -> 404")
    grd.check(d.get(f"/jobs/{job}").json()["granary"]["scene_name"] == NAME,
              "GET /jobs/{id}: granary.scene_name")
    # Jobs of an older daemon (no inputs.json) and dismissed ones (folder gone):
    # the stored scene, expanded.
    gone = d.submit(scenes.lattice_silo(discharge_time=0.4, seed=6), priority=-2).json()["jobID"]
    d.request("DELETE", f"/jobs/{gone}")
    legacy = d.get(f"/jobs/{gone}/inputs")
    grd.check(legacy.status == 200 and legacy.json().get("priority") == -2 and
              "walls" in legacy.json().get("scene", {}) and
              legacy.json()["scene"].get("name") == "lattice-silo",
              "a dismissed job (folder deleted): the stored, expanded scene and the priority")

    # 2. The job list: ETag/304, a list of statuses.
    lst = d.get("/jobs")
    tag = lst.headers.get("ETag")
    grd.check(lst.status == 200 and tag and re.fullmatch(r'"[0-9a-f]{16}"', tag),
              f"GET /jobs has a strong ETag ({tag})")
    grd.check(d.get("/jobs", headers={"If-None-Match": tag}).status == 304,
              "GET /jobs: If-None-Match while nothing changed -> 304")
    other = d.submit(scenes.lattice_silo(discharge_time=0.4, seed=4)).json()["jobID"]
    d.request("DELETE", f"/jobs/{other}")
    grd.check(d.get(f"/jobs/{other}").json()["status"] == "dismissed", "second job dismissed")
    r = d.get("/jobs", headers={"If-None-Match": tag})
    grd.check(r.status == 200 and r.headers["ETag"] != tag,
              "GET /jobs after a change -> 200 with a new ETag")
    every = d.get("/jobs?limit=1000").json()["jobs"]
    dismissed = [j["jobID"] for j in every if j["status"] == "dismissed"]
    kept = [j["jobID"] for j in every if j["status"] != "dismissed"]
    grd.check(other in dismissed and job in kept, "the unfiltered list holds both")
    alive = d.get("/jobs?status=accepted,running,successful,failed")
    ids = [j["jobID"] for j in alive.json()["jobs"]]
    grd.check(alive.status == 200 and ids == kept and alive.json()["numberMatched"] == len(kept),
              f"status=accepted,running,successful,failed leaves dismissed jobs out ({ids})")
    grd.check(any(l["rel"] == "self" and "status=accepted,running,successful,failed&" in l["href"]
                  for l in alive.json()["links"]), "the self link keeps the status list")
    both = d.get("/jobs?status=dismissed,successful").json()
    grd.check(sorted(j["jobID"] for j in both["jobs"]) == sorted(dismissed + [job]),
              "status=dismissed,successful lists both kinds")
    grd.check([j["jobID"] for j in d.get("/jobs?status=dismissed").json()["jobs"]] == dismissed,
              "a single status still filters")
    for bad in ("running,", ",running", "running,,failed", "running,bogus", "", "x" * 80):
        r = d.get(f"/jobs?status={bad}")
        grd.check(r.status == 400 and r.json()["errors"][0]["pointer"] == "#/query/status",
                  f"status={bad[:20]!r} -> 400 naming #/query/status ({r.status})")

    # 3. The file's download name.
    f = d.get(f"/jobs/{job}/results/file")
    want = f'attachment; filename="lattice__A__b_c_free_{job[:8]}.h5"'
    grd.check(f.status == 200 and f.headers.get("Content-Disposition") == want,
              f"Content-Disposition {f.headers.get('Content-Disposition')!r} == {want!r}")
    grd.check(f.body == open(os.path.join(d.job_dir(job), "result.h5"), "rb").read(),
              "the file as sent equals the job's file")
    r = d.get(f"/jobs/{job}/results/file", headers={"If-None-Match": f.headers["ETag"]})
    grd.check(r.status == 304 and r.body == b"", "file: If-None-Match -> 304")

    # 4. The plug's removal in the flow and the summary.
    t_plug = discharge_begin_time(h5)
    flow = d.get(f"/jobs/{job}/results/flow").json()
    summ = d.get(f"/jobs/{job}/results/summary").json()
    grd.check(t_plug is not None and t_plug > 0, f"the file has a discharge stage ({t_plug} s)")
    grd.check(flow["discharge_begin_time"] == t_plug,
              f"flow.discharge_begin_time = /stages/begin_time ({flow['discharge_begin_time']})")
    grd.check(summ["derived"]["discharge_begin_time"] == t_plug,
              "summary derived.discharge_begin_time = /stages/begin_time")
    grd.check(flow["time"] and min(flow["time"]) >= t_plug,
              "the flow's samples are from the discharge (time >= plug removal)")

    # 5. ETags of the result views of a finished job.
    tags = {}
    for what, path in (
            ("results", ""), ("summary", "/summary"), ("flow", "/flow"),
            ("flow csv", "/flow?format=csv"), ("series", "/series?names=grains_in_silo"),
            ("series 2", "/series?names=grains_in_silo,discharged"),
            ("blocks", "/blocks?size=50"), ("field", "/field?name=vz&block=0&size=50"),
            ("field count", "/field?name=count&block=0&size=50"),
            ("profile", "/profile?name=vz&z=0.0015&block=0&size=50")):
        tags[what] = etag_cycle(d, f"/jobs/{job}/results{path}", what)
    grd.check(len(set(tags.values())) == len(tags),
              "every resource and query has its own ETag")
    bad = d.get(f"/jobs/{job}/results/field?name=nope",
                headers={"If-None-Match": tags["field"] or "-"})
    grd.check(bad.status == 400 and bad.headers.get("ETag") is None,
              "a bad query is a 400 without an ETag, whatever If-None-Match says")
    os.utime(h5, (time.time() + 5, time.time() + 5))  # a changed file changes the tags
    r = d.get(f"/jobs/{job}/results/flow", headers={"If-None-Match": tags["flow"] or "-"})
    grd.check(r.status == 200 and r.headers.get("ETag") != tags["flow"],
              "a touched result file -> 200 with a new ETag")

    # A running job's views: the ETag of the body; an unchanged body -> 304.
    run = d.submit(scenes.lattice_silo(discharge_time=0.6, seed=5)).json()["jobID"]
    seen = running_304 = 0
    t0 = time.time()
    while time.time() - t0 < 600:
        st = d.get(f"/jobs/{run}").json()["status"]
        if st != "running" and st != "accepted":
            break
        r = d.get(f"/jobs/{run}/results/blocks?size=50")
        if st == "running" and r.status == 200 and r.headers.get("ETag"):
            seen += 1
            again = d.get(f"/jobs/{run}/results/blocks?size=50",
                          headers={"If-None-Match": r.headers["ETag"]})
            grd.check(again.status == 304 or (again.status == 200 and
                                               again.headers.get("ETag") != r.headers["ETag"]),
                      "running: the same ETag is never a 200") if seen < 4 else None
            running_304 += again.status == 304
        time.sleep(0.05)
    grd.check(seen > 0 and running_304 > 0,
              f"a running job's view has an ETag and answers 304 while unchanged "
              f"({seen} polls, {running_304} x 304)")
    d.wait(run, timeout=600)

finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
