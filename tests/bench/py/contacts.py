"""Single-contact equivalence: the same one- or two-grain scene in LIGGGHTS and
Granary, compared step by step, plus the impact's outcome (restitution, spin)
against theory, so a difference can be told from an error of either code."""
import math

import numpy as np

# name: (LIGGGHTS input, Granary scene, extra LIGGGHTS variables taken from the scene)
CASES = {
    "pair": ("contact_pair.in", "contact-pair.json"),
    "wall": ("contact_wall.in", "contact-wall.json"),
    "oblique": ("contact_oblique.in", "contact-oblique.json"),
    "oblique80": ("contact_oblique.in", "contact-oblique80.json"),
    # the setup evaluation: touching grains sliding past each other
    "slide": ("contact_slide.in", "contact-slide.json"),
    "slidewall": ("contact_slide.in", "contact-slidewall.json"),
    # histories between contacts: kept until the rebuild (LIGGGHTS' default,
    # Granary's numerics.history "rebuild"), dropped when a contact ends
    # (LIGGGHTS rebuilding at every step, Granary's default "contact")
    "graze": ("contact_graze.in", "contact-graze.json"),
    "grazeclear": ("contact_graze.in", "contact-grazeclear.json"),
}

MU, E, R = 0.5, 0.95, 0.0005


def liggghts_vars(case, grains):
    """Variables that make the LIGGGHTS case start from the scene's exact numbers."""
    if case.startswith("oblique"):
        v = grains["velocities"][0]
        return {"case": case, "vx": repr(float(v[0])), "vdown": repr(-float(v[2]))}
    if case == "slidewall":
        return {"case": case, "wall": 1}
    if case == "grazeclear":
        return {"case": case, "check": "no"}
    return {}


def outcome(traj, case, grains):
    """Restitution and spin of grain 1 (row 0) after the impact: normal and
    tangential velocity ratios and R w / |v_n,in| (the last frame; contacts
    last ~10 steps of the 200-400 run). The incoming velocity is the scene's
    (Granary's first frame is after step 1, LIGGGHTS' before it)."""
    a = traj[min(traj)]
    v0, v1 = np.array(grains["velocities"][0], float), a[-1, 4:7]
    w1 = a[-1, 7:10]
    if case.startswith("slide"):
        # the tangential force of the setup evaluation (step 0; LIGGGHTS' dump
        # only: Granary's file holds no forces, tests/test_physics_tangential_history.c
        # checks its value against this one)
        return {"ft0": float(a[0, 10]) if a[0, 0] == 0 else float("nan")}
    if case.startswith("graze"):
        # the lower grain's velocity at the end: where the two ways of keeping
        # a history differ most
        return {"vx_end": float(v1[0]), "vz_end": float(v1[2])}
    if case == "pair":
        return {"e_n": abs(v1[0] / v0[0])}
    out = {"e_n": abs(v1[2] / v0[2])}
    if case == "wall":
        # gravity acts during the flight after the bounce: take the speed just after
        # the contact, the first frame where the grain is off the wall and rising
        z, vz = a[:, 3], a[:, 6]
        k = np.nonzero((z > R) & (vz > 0))[0]
        if len(k):
            out["e_n"] = abs(vz[k[0]] / v0[2])
        return out
    out["e_t"] = v1[0] / v0[0]
    out["spin"] = R * abs(w1[1]) / abs(v0[2])
    return out


def theory(case, grains):
    """Maw, Barber and Fawcett: gross sliding when tan(theta) > 3.5 mu (1 + e),
    then e_t = 1 - mu (1 + e)/tan(theta) and R w / v_n = 2.5 mu (1 + e)."""
    if case.startswith("slide"):
        return {"ft0": setup_damping(case == "slidewall", 1e-5, 0.01)}
    if case.startswith("graze"):
        return {}
    if not case.startswith("oblique"):
        return {"e_n": E}
    v = grains["velocities"][0]
    tan = abs(v[0] / v[2])
    if tan > 3.5 * MU * (1 + E):
        return {"e_n": E, "e_t": 1 - MU * (1 + E) / tan, "spin": 2.5 * MU * (1 + E)}
    return {"e_n": E}


def setup_damping(wall, delta, v_t):
    """-gamma_t v_t, the tangential force of the setup evaluation (the history
    not advanced): Hertz-Mindlin with LIGGGHTS' damping, the bench's material."""
    y, nu, rho = 7.0e7, 0.25, 2500.0
    m = rho * math.pi / 6 * (2 * R) ** 3
    rs, ms = (R, m) if wall else (R / 2, m / 2)
    gs = y / (4 * (2 - nu) * (1 + nu))
    beta = math.log(E) / math.sqrt(math.log(E) ** 2 + math.pi ** 2)
    st = 8 * gs * math.sqrt(rs * delta)
    return 2 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(st * ms) * v_t


def compare(lig, gra, speed):
    """Largest differences over the common steps: positions in grain diameters,
    velocities relative to the impact speed, R w relative to it."""
    res = {}
    for row, key in zip(sorted(gra), sorted(lig)):
        a, b = lig[key], gra[row]
        steps = np.intersect1d(a[:, 0], b[:, 0])
        ia = np.searchsorted(a[:, 0], steps)
        ib = np.searchsorted(b[:, 0], steps)
        dx = np.max(np.abs(a[ia, 1:4] - b[ib, 1:4])) / (2 * R)
        dv = np.max(np.abs(a[ia, 4:7] - b[ib, 4:7])) / speed
        dw = np.max(np.abs(a[ia, 7:10] - b[ib, 7:10])) * R / speed
        res[int(row)] = {"steps": int(len(steps)), "dx_over_d": float(dx),
                         "dv_over_v": float(dv), "dRw_over_v": float(dw)}
    return res


def impact_speed(grains):
    v = np.array(grains["velocities"], float)
    if len(v) == 2:
        return float(np.linalg.norm(v[0] - v[1]))
    return float(np.linalg.norm(v[0]))


def fmt(x):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else "%.4g" % x
