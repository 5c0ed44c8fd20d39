"""Time-step / Young's-modulus-softening study (Granary): the scaled silo run
whole (pour, settle, discharge) at several (dt, Y), each measured by its wall
time per simulated second and by its error in the steady flow rate and in the
v_z(r) profiles against the finest run (smallest dt at the full Y). Softening
Y by a factor s lengthens the contact time by s^(2/5), which is what allows the
larger dt; the study shows what that costs in accuracy."""
import json
import math
import os
import subprocess

import numpy as np

import granary
import measure

# (dt, Y): the first is the reference. dt/t_R at Y = 70 MPa: 2.5e-6 -> 0.15,
# 5e-6 -> 0.31 (the paper's), 7.5e-6 -> 0.46, 1e-5 -> 0.62, 1.5e-5 -> 0.93,
# 2e-5 -> 1.24 (all run with check_dt off, so the runs past the validator's
# limit show what it guards against); softened Y likewise up to about t_R.
RUNS = [(2.5e-6, 7e7), (5e-6, 7e7), (7.5e-6, 7e7), (1e-5, 7e7), (1.5e-5, 7e7), (2e-5, 7e7),
        (1e-5, 7e6), (2e-5, 7e6), (3e-5, 7e6), (5e-5, 7e6),
        (2e-5, 7e5), (4e-5, 7e5), (1e-4, 7e5)]


def rayleigh_time(youngs, nu=0.25, rho=2500.0, r=0.0005):
    g = youngs / (2 * (1 + nu))
    return math.pi * r * math.sqrt(rho / g) / (0.1631 * nu + 0.8766)


def scene(dt, youngs, grains):
    return {"name": "dtstudy", "seed": 1,
            "silo": {"silo_diameter": 0.02, "orifice_diameter": 0.01, "grain_diameter": 0.001,
                     "grain_count": grains, "material": {"youngs_modulus": youngs}},
            "outputs": {"series_interval": 5e-4, "fields": {"every": 0},
                        "particles": {"every": max(1, int(round(0.025 / dt)))}},
            "numerics": {"dt": dt, "check_dt": False}}


def run(args, cli, grains=14000):
    from bench import load, save, profiles_from, flow_numbers, RS, RHO
    d = os.path.join(args.out, "dtstudy")
    os.makedirs(d, exist_ok=True)
    res = load(args.out, "dtstudy") or {"runs": []}
    if res.get("grains", grains) != grains:
        res = {"runs": []}  # another silo size: start over
    res["grains"] = grains
    done = {(r["dt"], r["youngs"]) for r in res["runs"]}
    for dt, y in RUNS:
        if (dt, y) in done:
            continue
        tag = "dt%g_Y%g" % (dt, y)
        sp = os.path.join(d, tag + ".json")
        with open(sp, "w") as f:
            json.dump(scene(dt, y, grains), f)
        h5 = os.path.join(d, tag + ".h5")
        try:
            r = granary.run(cli, sp, h5, d, tag, 1)
        except RuntimeError:
            # the engine stopped the run (overlap, NaN, a grain through the
            # base): keep its message, which is the point of the row
            log = open(os.path.join(d, "stdout_%s.txt" % tag)).read().strip().splitlines()
            msg = next((l for l in log if l.startswith("error:")), log[-1] if log else "failed")
            res["runs"].append({"dt": dt, "youngs": y, "dt_over_tr": dt / rayleigh_time(y),
                                "failed": msg})
            save(args.out, "dtstudy", res)
            continue
        t, _, in_silo = granary.read_series(h5)
        frames = list(granary.particle_frames(h5))
        _, pos0, _, rad0 = frames[0]
        r.update(flow_numbers(t, in_silo, in_silo[0],
                              measure.column_bulk_density(pos0[:, 2], rad0, RS, RHO)))
        r["profiles"] = profiles_from(((int(np.sum(p[:, 2] > 0)), p, v) for _, p, v, _ in frames),
                                      grains)
        with granary.open_h5(h5) as f:
            total = float(f["/observables/grains/time"][-1])
        # the cost of the whole run (pour, settle, discharge) per simulated second of it
        r.update({"dt": dt, "youngs": y, "dt_over_tr": dt / rayleigh_time(y),
                  "discharge_s": float(t[-1]), "simulated_s": total})
        r["wall_per_sim"] = r["cli_wall_s"] / total if total else None
        os.remove(h5)
        res["runs"].append(r)
        save(args.out, "dtstudy", res)
    # what the validator says of each setting (the same scene with check_dt on)
    for r in res["runs"]:
        sp = os.path.join(d, "validate.json")
        sc = scene(r["dt"], r["youngs"], grains)
        sc["numerics"]["check_dt"] = True
        with open(sp, "w") as f:
            json.dump(sc, f)
        p = subprocess.run([cli, "validate", sp], capture_output=True, text=True)
        r["validator"] = "accepts" if p.returncode == 0 else "refuses"
        os.remove(sp)
    ref = res["runs"][0]
    for r in res["runs"]:
        if "failed" in r:
            continue
        r["q_error"] = r["steady_rate"] / ref["steady_rate"] - 1
        for key, name in (("D/2", "vz_error_D2"), ("Ds/2", "vz_error_Ds2")):
            r[name] = measure.profile_difference(r["profiles"][key], ref["profiles"][key])["rms"]
    save(args.out, "dtstudy", res)
    plot(res, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "dtstudy.png"))
    return res


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    first = True
    for r in [x for x in res["runs"][1:] if "failed" not in x]:
        label = "dt %.2g, Y %.0e" % (r["dt"], r["youngs"])
        ax[0].loglog(r["wall_per_sim"], abs(r["q_error"]) + 1e-6, "o")
        ax[0].annotate(label, (r["wall_per_sim"], abs(r["q_error"]) + 1e-6), fontsize=7)
        ax[1].loglog(r["wall_per_sim"], r["vz_error_D2"], "s", color="C0",
                     label="z = D/2" if first else None)
        ax[1].loglog(r["wall_per_sim"], r["vz_error_Ds2"], "^", color="C1",
                     label="z = Ds/2" if first else None)
        first = False
    ax[0].set_xlabel("wall s per simulated s")
    ax[0].set_ylabel("|Q / Q_ref - 1|")
    ax[1].set_xlabel("wall s per simulated s")
    ax[1].set_ylabel("RMS error of v_z(r) (m/s)")
    ax[1].legend()
    fig.suptitle("Silo Ds 20 mm, D 10 mm, %d grains: cost against accuracy\n(reference dt %.2g s, Y %.0e Pa)"
                 % (res["grains"], res["runs"][0]["dt"], res["runs"][0]["youngs"]))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
