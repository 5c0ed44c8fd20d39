"""OGC API - Processes as its clients expect it: OWSLib's client (Debian
python3-owslib) reads the landing page, the OpenAPI document through the
service-desc link, the conformance, the processes and a description, and the
results document of a job it follows; every link is absolute (from the Host
the request named); /jobs/{id}/results is the map of outputs by id; the
execute request's 'response', 'outputs', 'subscriber' and the Prefer header
are honoured or refused naming the field; an Idempotency-Key makes a retried
submission return the first job."""
import json
import os
import sys
import time

# OWSLib comes from the distribution's Python; re-run there when this one lacks it.
try:
    from owslib.ogcapi.processes import Processes
except ImportError:
    if os.path.exists("/usr/bin/python3") and os.path.realpath(sys.executable) != \
            os.path.realpath("/usr/bin/python3") and not os.environ.get("GRANARY_REEXEC"):
        os.environ["GRANARY_REEXEC"] = "1"
        os.execv("/usr/bin/python3", ["/usr/bin/python3"] + sys.argv)
    print("skip: OWSLib is not installed (python3-owslib)")
    sys.exit(77)

import grd
import scenes

P = "/processes/silo-discharge/execution"


def hrefs(doc):
    if isinstance(doc, dict):
        for k, v in doc.items():
            if k == "href":
                yield v
            else:
                yield from hrefs(v)
    elif isinstance(doc, list):
        for v in doc:
            yield from hrefs(v)


def all_absolute(doc, base):
    hs = list(hrefs(doc))
    return bool(hs) and all(h.startswith(base + "/") for h in hs), hs


def pointer(r):
    return r.json().get("errors", [{}])[0].get("pointer")


d = grd.Daemon("--threads", "1").start()
try:
    base = d.url
    api = Processes(base)
    oa = api.api()  # follows the service-desc link (it failed while it was relative)
    grd.check("/processes/{processID}/execution" in oa.get("paths", {}) and
              oa["servers"][0]["url"] == base, "OWSLib: api() reads the OpenAPI document")
    conf = api.conformance()["conformsTo"]
    grd.check(any(c.endswith("/conf/core") for c in conf), "OWSLib: conformance")
    procs = api.processes()
    grd.check(sorted(p["id"] for p in procs["processes"]) == ["silo-discharge", "silo-sweep"],
              "OWSLib: processes")
    desc = api.process("silo-discharge")
    grd.check(sorted(desc["outputs"]) == ["result", "summary"], "OWSLib: a description with "
                                                                "its outputs")
    for what, doc in (("landing", api.response), ("processes", procs), ("description", desc)):
        ok, hs = all_absolute(doc, base)
        grd.check(ok, f"{what}: absolute links ({hs[:2]})")

    # The Host the request named is the links' base.
    r = d.get("/processes", headers={"Host": f"localhost:{d.port}"})
    ok, hs = all_absolute(r.json(), f"http://localhost:{d.port}")
    grd.check(ok, f"links follow the Host header ({hs[:1]})")

    scene = scenes.lattice_silo(discharge_time=0.1)
    body = {"inputs": {"scene": scene}, "response": "document",
            "outputs": {"summary": {"transmissionMode": "reference"}}}
    r = d.request("POST", P, body, headers={"Prefer": "respond-async"})
    grd.check(r.status == 201, f"response document, outputs summary, respond-async -> {r.status}")
    job = r.json()["jobID"]
    grd.check(r.headers["Location"] == f"{base}/jobs/{job}", "an absolute Location")
    ok, hs = all_absolute(r.json(), base)
    grd.check(ok, "statusInfo links absolute")
    ok, hs = all_absolute(d.get("/jobs").json(), base)
    grd.check(ok, "job list links absolute")
    d.wait(job)
    res = api._request(f"jobs/{job}/results")  # OWSLib's own request path
    grd.check(sorted(res) == ["summary"] and res["summary"]["href"] ==
              f"{base}/jobs/{job}/results/summary",
              f"results: only the selected output, by reference ({sorted(res)})")
    summ = api._request(res["summary"]["href"][len(base) + 1:])
    grd.check("packing" in json.dumps(summ), "the summary output is readable")

    full = d.submit(scene).json()["jobID"]
    d.wait(full)
    res = api._request(f"jobs/{full}/results")
    grd.check(sorted(res) == ["result", "summary"] and
              res["result"]["type"] == "application/x-hdf5",
              "results without a selection: every output")

    for extra, headers, ptr, what in (
            ({"response": "raw"}, {}, "#/response", "response raw"),
            ({"outputs": {"nope": {}}}, {}, "#/outputs/nope", "an unknown output"),
            ({"outputs": {"result": {"transmissionMode": "value"}}}, {},
             "#/outputs/result/transmissionMode", "an output by value"),
            ({"outputs": {"result": {"format": {"mediaType": "text/csv"}}}}, {},
             "#/outputs/result/format", "another format"),
            ({"outputs": {}}, {}, "#/outputs", "an empty selection"),
            ({"subscriber": {"successUri": "http://127.0.0.1:1/"}}, {}, "#/subscriber",
             "a subscriber"),
            ({}, {"Prefer": "respond-sync"}, "#/headers/Prefer", "Prefer respond-sync"),
            ({}, {"Prefer": "wait=10"}, "#/headers/Prefer", "Prefer wait")):
        r = d.request("POST", P, dict({"inputs": {"scene": scene}}, **extra), headers=headers)
        grd.check(r.status == 400 and pointer(r) == ptr, f"{what}: {r.status} {pointer(r)}")

    # Idempotency-Key: the retry returns the first job, nothing new is created.
    n0 = d.get("/jobs").json()["numberMatched"]
    key = {"Idempotency-Key": "submit-7f3a"}
    a = d.request("POST", P, {"inputs": {"scene": scene}}, headers=key)
    b = d.request("POST", P, {"inputs": {"scene": scene}}, headers=key)
    grd.check(a.status == 201 and b.status == 201 and a.json()["jobID"] == b.json()["jobID"],
              "a retried submission returns the first job")
    grd.check(b.headers["Location"] == a.headers["Location"], "with the same Location")
    grd.check(d.get("/jobs").json()["numberMatched"] == n0 + 1, "and creates no second job")
    other = dict(scene, seed=99)
    r = d.request("POST", P, {"inputs": {"scene": other}}, headers=key)
    grd.check(r.status == 422 and pointer(r) == "#/headers/Idempotency-Key",
              f"the key reused for another request -> {r.status}")
    r = d.request("POST", P, {"inputs": {"scene": scene}}, headers={"Idempotency-Key": "x" * 200})
    grd.check(r.status == 400, f"an overlong key -> {r.status}")
    d.wait(a.json()["jobID"])
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()

# Idempotency survives a restart (the key is in the database).
d = grd.Daemon("--threads", "1").start()
try:
    key = {"Idempotency-Key": "across-restart"}
    a = d.request("POST", P, {"inputs": {"scene": scenes.lattice_silo(discharge_time=0.1)}},
                  headers=key)
    d.stop()
    d.start()
    b = d.request("POST", P, {"inputs": {"scene": scenes.lattice_silo(discharge_time=0.1)}},
                  headers=key)
    grd.check(a.json()["jobID"] == b.json()["jobID"], "the same job after a restart")
    d.wait(a.json()["jobID"])
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()
grd.finish()
