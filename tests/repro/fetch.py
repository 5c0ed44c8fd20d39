"""Submits the study's sweep to a running granaryd and fetches every view the
analysis needs over HTTP, as a script of a user would (standard library only).

usage: fetch.py URL SCENE.json OUT_DIR
"""
import json
import os
import sys
import time
import urllib.error
import urllib.request

OVERWEIGHTS = [float(w) for w in os.environ.get("REPRO_OVERWEIGHTS", "0,4,20,35,114").split(",")]
BLOCK = int(os.environ.get("REPRO_BLOCK", "1000"))  # grains per block of grains remaining (the paper: 1e4 of 3e5)
# The four column heights h_fill, as fractions of the settled column h0 (8, 5,
# 3 and 1.5 Ds of a 10 Ds fill), at which fields and profiles are compared:
# the same grains remaining for every run.
H_FILL = [0.8, 0.5, 0.3, 0.15]
# The flow rate's window (s): the study's flows are slow (about 3,000 grains/s
# through a 6 d orifice), and a 0.25 s window holds some 700 grains, so the
# windowed rate's noise is a few percent and a rise of the paper's size stands
# out of it; the scene's own 0.05 s suits the paper's 44,000 grains/s.
WINDOW = float(os.environ.get("REPRO_WINDOW", "0.25"))


class NotReady(Exception):
    pass


def call(url, body=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(url, data=data, method="POST" if data else "GET")
    if data:
        req.add_header("Content-Type", "application/json")
    for attempt in range(20):
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                return json.loads(r.read().decode())
        except urllib.error.HTTPError as e:
            if e.code in (429, 503) and attempt < 19:
                time.sleep(2)
                continue
            if e.code == 404:
                raise NotReady(f"{url}: {e.read().decode()[:300]}")
            raise SystemExit(f"{url}: HTTP {e.code}: {e.read().decode()[:500]}")
        except urllib.error.URLError:
            time.sleep(2)
    raise SystemExit(f"{url}: no answer")


def save(out, name, doc):
    with open(os.path.join(out, name), "w") as f:
        json.dump(doc, f)


def main():
    url, scene_path, out = sys.argv[1], sys.argv[2], sys.argv[3]
    scene = json.load(open(scene_path))
    t0 = time.time()
    parent = os.environ.get("REPRO_PARENT")  # follow a sweep already submitted
    if not parent:
        job = call(f"{url}/processes/silo-sweep/execution",
                   {"inputs": {"scene": scene, "overweights": OVERWEIGHTS}})
        parent = job["jobID"]
        print(f"sweep {parent} submitted", flush=True)
    kids = []
    last = ""
    while True:
        st = call(f"{url}/jobs/{parent}")
        kids = (st.get("granary") or {}).get("children") or []
        states = [k["status"] for k in kids]
        line = f"{time.time() - t0:7.0f} s parent {st['status']} {st.get('progress', 0)}%, " \
               f"children {states}"
        if line != last:
            print(line, flush=True)
            last = line
        if st["status"] in ("failed", "dismissed"):
            raise SystemExit(f"the sweep failed: {st.get('message')}")
        if kids and len(kids) == len(OVERWEIGHTS) and all(
                s in ("successful", "failed") for s in states):
            break
        time.sleep(10)
    wall = time.time() - t0
    index = {"url": url, "parent": parent, "wall_s": wall, "block": BLOCK, "window": WINDOW,
             "h_fill": H_FILL, "runs": []}
    for k in kids:
        jid = k["jobID"]
        info = call(f"{url}/jobs/{jid}")
        w = k.get("overweight")
        w = 0 if w is None else w
        tag = f"w{w:g}"
        try:
            summary = call(f"{url}/jobs/{jid}/results/summary")
        except NotReady as e:
            # a run that failed before it had a result: listed, with its error
            index["runs"].append({"w": w, "job": jid, "status": info["status"],
                                  "message": info.get("message"), "error":
                                  (info.get("granary") or {}).get("error"), "tag": None})
            print(f"no result for {tag}: {e}", flush=True)
            continue
        flow = call(f"{url}/jobs/{jid}/results/flow?window={WINDOW:g}")
        series = call(f"{url}/jobs/{jid}/results/series?names=grains_in_silo,discharged,"
                      "bottom_pressure,bottom_force,piston_z,piston_force,stage&max_points=6000")
        blocks = call(f"{url}/jobs/{jid}/results/blocks?size={BLOCK}")
        for name, doc in (("summary", summary), ("flow", flow), ("series", series),
                          ("blocks", blocks), ("status", info)):
            save(out, f"{tag}-{name}.json", doc)
        geo = summary["geometry"]
        pk = summary["packing"]
        rs, d, ro = geo["silo_radius"], geo["grain_diameter"], geo["orifice_radius"]
        n0 = pk["grains"]
        h0 = pk["fill_height"]
        chosen = []
        have = [b["index"] for b in blocks.get("blocks", []) if b.get("snapshots", 0) > 0]
        for frac in H_FILL:
            remaining = n0 * frac
            kblk = int((n0 - remaining) // BLOCK)
            if kblk not in have:
                # a run that clogged or ended before this column height: its
                # nearest block that has snapshots, as the analysis notes
                kblk = min(have, key=lambda b: abs(b - kblk)) if have else 0
            chosen.append(kblk)
            for name in ("vz", "vr", "count"):
                f = call(f"{url}/jobs/{jid}/results/field?name={name}&block={kblk}&size={BLOCK}")
                save(out, f"{tag}-field-{name}-b{kblk}.json", f)
            planes = {"vz": [d / 2, ro, rs, 2 * rs], "vr": [d, ro, rs, 2 * rs]}
            for name, zs in planes.items():
                for j, z in enumerate(zs):
                    for scaled in (("false", "true") if name == "vz" else ("false",)):
                        p = call(f"{url}/jobs/{jid}/results/profile?name={name}&z={z:.6g}"
                                 f"&block={kblk}&size={BLOCK}&scaled={scaled}")
                        s = "-scaled" if scaled == "true" else ""
                        save(out, f"{tag}-profile-{name}{s}-z{j}-b{kblk}.json", p)
        index["runs"].append({"w": w, "job": jid, "status": info["status"],
                              "message": info.get("message"), "error":
                              (info.get("granary") or {}).get("error"), "blocks": chosen,
                              "tag": tag})
        print(f"fetched {tag} ({info['status']})", flush=True)
    # the sweep's wall time: its submission to the last child's end
    import datetime as dt
    def stamp(s):
        return dt.datetime.fromisoformat(s.replace("Z", "+00:00")).timestamp()
    try:
        created = stamp(st["created"])
        ends = [stamp(call(f"{url}/jobs/{k['jobID']}")["finished"]) for k in kids]
        index["sweep_s"] = max(ends) - created
    except (KeyError, TypeError, ValueError):
        pass
    save(out, "index.json", index)


if __name__ == "__main__":
    main()
