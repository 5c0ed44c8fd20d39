"""Tiny scenes for the daemon's tests: a narrow silo with explicit grains on a
jittered lattice (no pouring stage), so a whole run takes seconds."""
import json
import random


def lattice_silo(n=200, seed=3, piston=None, settle_time=0.05, discharge_time=0.4,
                 dt=5e-6, check_dt=True, sync_every=1000):
    rs, d = 0.004, 0.001
    rnd = random.Random(seed)
    pos = []
    a = 1.08 * d
    z = 0.6 * d
    while len(pos) < n:
        layer = (len(pos) // 1) % 2
        for i in range(-4, 5):
            for j in range(-4, 5):
                x = i * a + (0.5 * a if layer else 0.0)
                y = j * a
                if (x * x + y * y) ** 0.5 <= rs - 0.6 * d and len(pos) < n:
                    pos.append([x + rnd.uniform(-0.02, 0.02) * d,
                                y + rnd.uniform(-0.02, 0.02) * d, z])
        z += a
    height = z + 4 * d
    walls = [
        {"name": "wall", "type": "cylinder", "material": "grain", "center": [0, 0],
         "radius": rs, "z_min": 0.0, "z_max": height + 0.01},
        {"name": "base", "type": "base", "material": "grain", "center": [0, 0], "z": 0.0,
         "orifice_diameter": 0.004, "plugged": True},
    ]
    stages = [{"name": "settle", "type": "settle", "ke_per_grain": 1e-9,
               "max_time": settle_time, "timeout_is_error": False}]
    if piston is not None:
        walls.append({"name": "piston", "type": "piston", "material": "grain",
                      "center": [0, 0], "radius": rs - 0.05 * d, "mass": piston})
        stages.append({"name": "add_piston", "type": "add_piston", "wall": "piston"})
    stages += [{"name": "remove_plug", "type": "remove_plug", "wall": "base"},
               {"name": "discharge", "type": "discharge", "grains_left": 0,
                "stall_time": 0.1, "max_time": discharge_time}]
    return {
        "name": "lattice-silo", "seed": seed,
        "materials": {"grain": {"youngs_modulus": 7e7, "poisson_ratio": 0.25,
                                "density": 2500}},
        "contacts": [{"between": ["grain", "grain"], "restitution": 0.95, "friction": 0.5}],
        "grains": {"list": {"positions": pos, "material": "grain", "diameter": d}},
        "walls": walls,
        "stages": stages,
        "outputs": {"series_interval": 0.002, "fields": {"every": 2000}},
        "numerics": {"dt": dt, "check_dt": check_dt, "sync_every": sync_every},
    }


def frames_silo(every=500):
    """The lattice silo, short, with particle frames and field snapshots every
    `every` steps of its discharge and a series record every 100 steps (more
    records than frames: MDAnalysis reads /observables by frame index)."""
    s = lattice_silo(settle_time=0.005, discharge_time=0.02)
    s["outputs"]["series_interval"] = 0.0005
    s["outputs"]["particles"] = {"every": every}
    s["outputs"]["fields"] = {"every": every}
    return s


if __name__ == "__main__":
    print(json.dumps(lattice_silo()))
