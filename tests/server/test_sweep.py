"""silo-sweep: one fill-and-settle parent, then one child per overweight from
that packing; the parent lists its children. Each child must end exactly like
a plain silo-discharge run of the same scene with that overweight (same status
and, when successful, identical series): the packing is a bitwise
continuation, not an approximation."""
import copy
import os

import grd

# The silo shorthand, small: a short pour, then the piston loads (or not).
SCENE = {
    "name": "sweep-tiny", "seed": 5,
    "silo": {"silo_diameter": 0.008, "orifice_diameter": 0.004, "grain_diameter": 0.001,
             "grain_count": 120, "settle_ke": 1e-9, "settle_max_time": 0.4,
             "discharge_max_time": 0.2, "stall_time": 0.1},
    "outputs": {"series_interval": 0.002, "fields": {"every": 2000}},
    "numerics": {"sync_every": 1000},
}

d = grd.Daemon("--jobs", "2", "--threads", "1").start()
try:
    bad = d.submit(SCENE, process="silo-sweep")
    grd.check(bad.status == 400 and bad.json()["errors"][0]["pointer"] ==
              "#/inputs/overweights", "a sweep without overweights -> 400")
    bad = d.submit(SCENE, process="silo-sweep", overweights=[0, -1])
    grd.check(bad.status == 400 and bad.json()["errors"][0]["pointer"] ==
              "#/inputs/overweights/1", "a negative overweight -> 400 naming it")
    r = d.submit(SCENE, process="silo-sweep", overweights=[0, 4])
    grd.check(r.status == 201, f"sweep accepted ({r.status} {r.body[:200]})")
    parent = r.json()["jobID"]
    grd.check(d.get(f"/jobs/{parent}/inputs").json() ==
              {"scene": SCENE, "overweights": [0, 4]},
              "the parent's inputs are the execute request's (the scene as submitted)")
    p = d.wait(parent, timeout=240)
    grd.check(p["granary"]["scene_name"] == "sweep-tiny", "the parent's granary.scene_name")
    grd.check(p["status"] == "successful", f"parent made the packing ({p['message']}; "
              f"{p['granary']['error']})")
    kids = p["granary"]["children"] or []
    grd.check([k["overweight"] for k in kids] == [0, 4], f"children listed: {kids}")
    grd.check(sum(1 for l in p["links"] if l["rel"] == "child") == len(kids),
              "a child link per child")
    for k in kids:
        c = d.wait(k["jobID"], timeout=240)
        grd.check(c["granary"]["parent"] == parent, "child names its parent")
        grd.check(c["granary"]["scene_name"] == "sweep-tiny", "the child's granary.scene_name")
        ci = d.get(f"/jobs/{k['jobID']}/inputs").json()
        walls = [w for w in ci.get("scene", {}).get("walls", []) if w.get("type") == "piston"]
        grd.check("silo" not in ci.get("scene", {}) and ci.get("overweight") == k["overweight"]
                  and (k["overweight"] == 0 or walls[0].get("overweight") == k["overweight"]),
                  f"child W/W_D={k['overweight']}: inputs = its own expanded scene and "
                  f"overweight")
        if c["status"] == "successful":
            cd = d.get(f"/jobs/{k['jobID']}/results/file").headers.get("Content-Disposition")
            w = "free" if k["overweight"] == 0 else f"W{k['overweight']:g}"
            grd.check(cd == f'attachment; filename="sweep-tiny_{w}_{k["jobID"][:8]}.h5"',
                      f"child W/W_D={k['overweight']}: file named {cd}")
        direct_scene = copy.deepcopy(SCENE)
        direct_scene["silo"]["overweight"] = k["overweight"]
        direct = d.wait(d.submit(direct_scene).json()["jobID"], timeout=240)
        print(f"  W/W_D={k['overweight']}: child {c['status']} ({c['granary']['error']}), "
              f"direct {direct['status']} ({direct['granary']['error']})")
        grd.check(c["status"] == direct["status"] and
                  c["granary"]["error"] == direct["granary"]["error"],
                  f"child W/W_D={k['overweight']} ends like the direct run ({c['status']})")
        grd.check(c["status"] == "successful", f"child W/W_D={k['overweight']} successful")
        if c["status"] == "successful" and direct["status"] == "successful":
            a = os.path.join(d.job_dir(c["jobID"]), "result.h5")
            b = os.path.join(d.job_dir(direct["jobID"]), "result.h5")
            for name in ("grains_in_silo", "discharged", "piston_z"):
                va = grd.h5_values(a, f"/observables/{name}/value")
                vb = grd.h5_values(b, f"/observables/{name}/value")
                # The child's file starts at the packing; the direct run's has the fill too.
                grd.check(len(va) > 0 and list(map(repr, vb[-len(va):])) == list(map(repr, va)),
                          f"W/W_D={k['overweight']}: {name} equals the direct run's "
                          f"({len(va)} samples)")
    r = d.request("DELETE", f"/jobs/{parent}")
    grd.check(r.status == 200 and r.json()["status"] == "dismissed", "dismiss the sweep")
    grd.check(all(d.get(f"/jobs/{k['jobID']}").json()["status"] == "dismissed" for k in kids),
              "dismissing the sweep dismisses its children")
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
