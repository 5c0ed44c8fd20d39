#!/usr/bin/env python3
"""A granaryd client with Python's standard library only: submit a scene,
poll its status cheaply (If-None-Match), then fetch a velocity profile.

    python3 client.py SCENE.json [--url http://127.0.0.1:8080] [--token T]
                      [--z 0.0075] [--block 0] [--size 10000]

The URL and token default to GRANARY_URL and GRANARY_TOKEN.
"""
import argparse
import json
import os
import sys
import time
import urllib.error
import urllib.request


class Granary:
    def __init__(self, url, token=None):
        self.url = url.rstrip("/")
        self.token = token

    def request(self, method, path, body=None, headers=None):
        """Returns (status, headers, parsed JSON or raw bytes)."""
        h = {"Accept": "application/json"}
        if self.token:
            h["Authorization"] = f"Bearer {self.token}"
        data = None
        if body is not None:
            data = json.dumps(body).encode()
            h["Content-Type"] = "application/json"
        h.update(headers or {})
        req = urllib.request.Request(self.url + path, data=data, method=method, headers=h)
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                status, rh, raw = r.status, r.headers, r.read()
        except urllib.error.HTTPError as e:
            status, rh, raw = e.code, e.headers, e.read()
        ctype = rh.get("Content-Type", "")
        if "json" in ctype and raw:
            return status, rh, json.loads(raw)
        return status, rh, raw

    def submit(self, scene, overweights=None, priority=0):
        process = "silo-sweep" if overweights else "silo-discharge"
        inputs = {"scene": scene, "priority": priority}
        if overweights:
            inputs["overweights"] = overweights
        status, _, doc = self.request("POST", f"/processes/{process}/execution",
                                      {"inputs": inputs})
        if status != 201:
            raise RuntimeError(problem_text(doc))
        return doc["jobID"]

    def wait(self, job_id, interval=1.0):
        """Polls until the job ends; prints progress when it changed."""
        etag, doc = None, None
        while True:
            status, headers, body = self.request(
                "GET", f"/jobs/{job_id}", headers={"If-None-Match": etag} if etag else None)
            if status == 200:
                doc, etag = body, headers.get("ETag")
                g = doc["granary"]
                print(f"{doc['status']:10s} {doc['progress']:5.1f}%  stage {g['stage'] or '-'}"
                      f"  t = {g['sim_time']:.3f} s  {g['grains_in_silo']} grains in silo",
                      file=sys.stderr)
            elif status != 304:
                raise RuntimeError(problem_text(body))
            if doc and doc["status"] in ("successful", "failed", "dismissed"):
                return doc
            time.sleep(float(headers.get("Retry-After", interval)) if status == 200 and
                       doc["status"] == "accepted" else interval)

    def profile(self, job_id, name="vz", z=0.0075, block=0, size=10000, scaled=False):
        q = f"name={name}&z={z}&block={block}&size={size}" + ("&scaled=true" if scaled else "")
        status, _, doc = self.request("GET", f"/jobs/{job_id}/results/profile?{q}")
        if status != 200:
            raise RuntimeError(problem_text(doc))
        return doc


def problem_text(doc):
    if isinstance(doc, dict):
        ptr = (doc.get("errors") or [{}])[0].get("pointer")
        return f"{doc.get('status')} {doc.get('title')}: " + (f"{ptr}: " if ptr else "") + \
            str(doc.get("detail"))
    return str(doc)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--url", default=os.environ.get("GRANARY_URL", "http://127.0.0.1:8080"))
    ap.add_argument("--token", default=os.environ.get("GRANARY_TOKEN"))
    ap.add_argument("--z", type=float, default=0.0075, help="height of the profile (m)")
    ap.add_argument("--block", type=int, default=0)
    ap.add_argument("--size", type=int, default=10000, help="block size (grains)")
    args = ap.parse_args()

    g = Granary(args.url, args.token)
    with open(args.scene) as f:
        scene = json.load(f)
    try:
        job = g.submit(scene)
        print(f"job {job}", file=sys.stderr)
        final = g.wait(job)
        if final["status"] != "successful":
            print(f"job {final['status']}: {final['message']} {final['granary']['error'] or ''}",
                  file=sys.stderr)
            return 1
        prof = g.profile(job, z=args.z, block=args.block, size=args.size)
    except RuntimeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"# {prof['name']} ({prof['unit']}) along r at z = {prof['z']} m, "
          f"{prof.get('snapshots', '?')} snapshots")
    for r, v, c in zip(prof["r"], prof["values"], prof["count"]):
        print(f"{r:.6g}\t{v:.6g}\t{c:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
