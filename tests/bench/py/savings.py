"""What 'only what the scene needs' saves (Granary), each choice measured
against the same run without it, on 1 thread:

- no rotation, no histories when no pair has friction: the timing packing
  with mu = 0 against mu = 0.5 (a different flow: only the cost per
  particle-step is compared);
- analytic walls: the share of the run the wall contacts take (the engine's
  own timer around them), set beside LIGGGHTS' share of its loop outside the
  pair forces and neighbour lists, where its mesh walls are;
- grains leave the scene as soon as they fall below the base: the
  particle-steps of the discharge against those it would take if the
  discharged grains stayed until the end;
- a settled packing reused across a sweep over W: the whole run (pour,
  settle, discharge) against the discharge from the saved packing;
- outputs only when asked: the run with fields every 100 steps and particle
  snapshots every 0.005 s against the run with neither."""
import copy
import json
import os

import numpy as np

import granary

GRAINS = 4000  # the poured silo of these runs: small enough for a minute each
FEW_STEPS = 2000


def silo_scene(outputs):
    return {"name": "savings", "seed": 1,
            "silo": {"silo_diameter": 0.02, "orifice_diameter": 0.01, "grain_diameter": 0.001,
                     "grain_count": GRAINS},
            "outputs": outputs, "numerics": {"dt": 5e-6}}


def _write(path, scene):
    with open(path, "w") as f:
        json.dump(scene, f, separators=(",", ":"))


def _variant(base, steps, mu=None):
    s = copy.deepcopy(base)
    s["stages"][0]["time"] = steps * s["numerics"]["dt"]
    if mu is not None:
        for c in s["contacts"]:
            c["friction"] = mu
    return s


def run(args, cli, timing_scene):
    from bench import load, save
    d = os.path.join(args.out, "savings")
    os.makedirs(d, exist_ok=True)
    res = load(args.out, "savings") or {}
    with open(timing_scene) as f:
        base = json.load(f)
    lst = base["grains"]["list"]
    if "file" in lst:  # the variants live in another directory
        lst["file"] = os.path.join(os.path.dirname(os.path.abspath(timing_scene)), lst["file"])

    def go(tag, scene_or_path, extra=()):
        if tag in res and "savings" not in args.redo:
            return res[tag]
        sp = scene_or_path
        if not isinstance(sp, str):
            sp = os.path.join(d, tag + ".json")
            _write(sp, scene_or_path)
        h5 = os.path.join(d, tag + ".h5")
        r = granary.run(cli, sp, h5, d, tag, 1, list(extra))
        if tag.startswith("silo"):
            t, grains, in_silo = granary.read_series(h5)
            r["series"] = {"t": list(map(float, t)), "grains": list(map(int, grains))}
        os.remove(h5)
        res[tag] = r
        save(args.out, "savings", res)
        return r

    go("friction", _variant(base, FEW_STEPS))
    go("frictionless", _variant(base, FEW_STEPS, mu=0.0))
    quiet = {"series_interval": 0.001, "fields": {"every": 0}}
    loud = {"series_interval": 0.001, "fields": {"every": 100},
            "particles": {"every": 1000}}
    packing = os.path.join(d, "silo.state.h5")
    go("silo_quiet", silo_scene(quiet), ["--save-packing", packing])
    go("silo_outputs", silo_scene(loud))
    go("silo_from_packing", os.path.join(d, "silo_quiet.json"), ["--packing", packing])
    save(args.out, "savings", res)
    return res


def leaving_saving(series, dt=5e-6):
    """Particle-steps of the discharge as run, and as they would be if every
    grain present at its start stayed in the scene to its end (from the
    series: grains in the scene at each sample)."""
    g = np.asarray(series["grains"], float)
    t = np.asarray(series["t"], float)
    if g.size < 2:
        return None
    steps = np.diff(t) / dt
    return float(np.sum(g[:-1] * steps)), float(g[0] * np.sum(steps))
