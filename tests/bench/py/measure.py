"""Measurements shared by both codes' sides of the benchmark, so that Granary and
LIGGGHTS are measured by the very same code: steady flow rate, Beverloo rate,
bulk density, v_z(r) profiles of a grains-remaining block, and their noise.

The flow-rate definitions follow core/include/granary/measure.h (the engine's
own /derived values are read as a cross-check, not used)."""
import math

import numpy as np

BEVERLOO_C = 0.58
BEVERLOO_K = 1.5
G = 9.81


def steady_rate(t, discharged, lo=0.2, hi=0.8, total=None):
    """Least-squares slope of discharged(t) over the samples where discharged lies
    between lo and hi times its final value (gr_flow_steady_rate), or times
    `total` when given: the grains poured, the same for both codes whichever
    way each decides that the residual heap has stopped trickling."""
    t = np.asarray(t, float)
    n = np.asarray(discharged, float)
    if len(n) < 3:
        return float("nan")
    final = n[-1] if total is None else float(total)
    sel = (n >= lo * final) & (n <= hi * final)
    if sel.sum() < 3:
        return float("nan")
    slope, _ = np.polyfit(t[sel], n[sel], 1)
    return float(slope)


def grain_mass(d, rho):
    return rho * math.pi * d ** 3 / 6.0


def beverloo_rate(bulk_density, orifice, d, rho, c=BEVERLOO_C, k=BEVERLOO_K):
    """Q_B in grains/s: C rho_b sqrt(g) (D - k d)^(5/2) / m_grain."""
    if orifice <= k * d:
        return 0.0
    return c * bulk_density * math.sqrt(G) * (orifice - k * d) ** 2.5 / grain_mass(d, rho)


def column_bulk_density(z, radius, silo_radius, rho, base_z=0.0):
    """Bulk density as Granary's /packing@bulk_density defines it: the mass of the
    grains above the base over pi Rs^2 times the column top (highest grain top)."""
    z = np.asarray(z, float)
    r = np.asarray(radius, float)
    inside = z > base_z
    if not inside.any():
        return float("nan")
    top = float(np.max(z[inside] + r[inside])) - base_z
    mass = float(np.sum(rho * 4.0 / 3.0 * math.pi * r[inside] ** 3))
    return mass / (math.pi * silo_radius ** 2 * top)


def core_bulk_density(z, radius, silo_radius, rho, d, base_z=0.0):
    """Bulk density of the packing's core: grain centres between 2 d above the base
    and 80% of the column top (no base layering, no loose surface)."""
    z = np.asarray(z, float)
    r = np.asarray(radius, float)
    inside = z > base_z
    top = float(np.max(z[inside] + r[inside])) - base_z
    z0, z1 = base_z + 2 * d, base_z + 0.8 * top
    sel = (z >= z0) & (z < z1)
    mass = float(np.sum(rho * 4.0 / 3.0 * math.pi * r[sel] ** 3))
    return mass / (math.pi * silo_radius ** 2 * (z1 - z0))


class Profile:
    """Block average of v_z(r) in the horizontal slice of bins of side `bin_size`
    that holds height z_view (bins as Granary's /fields: z0 + iz b <= z < z0 +
    (iz+1) b, ir b <= r < (ir+1) b), over the snapshots whose grains-in-silo
    count lies in [n_lo, n_hi]. Each snapshot's bin means are kept, so the
    block's standard error per bin comes from their scatter."""

    def __init__(self, z_view, bin_size, silo_radius, n_lo, n_hi, base_z=0.0):
        self.z_view, self.b, self.n_lo, self.n_hi = z_view, bin_size, n_lo, n_hi
        self.iz = int(math.floor((z_view - base_z) / bin_size))
        self.z0 = base_z
        self.nr = int(math.ceil(silo_radius / bin_size))
        self.sum_v = np.zeros(self.nr)
        self.count = np.zeros(self.nr)
        self.snap_means = []

    def add(self, in_silo, pos, vel):
        """Adds one snapshot (pos, vel: arrays [n][3] of the grains present)."""
        if not (self.n_lo <= in_silo <= self.n_hi):
            return False
        z = pos[:, 2]
        sel = np.floor((z - self.z0) / self.b).astype(int) == self.iz
        r = np.hypot(pos[sel, 0], pos[sel, 1])
        ir = np.floor(r / self.b).astype(int)
        ok = ir < self.nr
        s = np.bincount(ir[ok], weights=vel[sel, 2][ok], minlength=self.nr)
        c = np.bincount(ir[ok], minlength=self.nr).astype(float)
        self.sum_v += s
        self.count += c
        with np.errstate(invalid="ignore", divide="ignore"):
            self.snap_means.append(np.where(c > 0, s / np.maximum(c, 1), np.nan))
        return True

    def result(self):
        """Dict with r (bin centres), v_z (block mean, count-weighted), the
        standard error per bin and the number of snapshots."""
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(self.count > 0, self.sum_v / np.maximum(self.count, 1), np.nan)
        ns = len(self.snap_means)
        if ns >= 2:
            m = np.array(self.snap_means)
            se = np.nanstd(m, axis=0, ddof=1) / np.sqrt(np.sum(~np.isnan(m), axis=0))
        else:
            se = np.full(self.nr, np.nan)
        r = (np.arange(self.nr) + 0.5) * self.b
        return {"z_view": self.z_view, "r": r.tolist(), "vz": mean.tolist(),
                "se": se.tolist(), "count": self.count.tolist(), "snapshots": ns}


def profile_difference(a, b):
    """RMS and largest absolute difference of two profiles over the bins both
    hold, and the noise they should be compared with: the RMS of the combined
    standard errors sqrt(se_a^2 + se_b^2)."""
    va, vb = np.array(a["vz"], float), np.array(b["vz"], float)
    sa, sb = np.array(a["se"], float), np.array(b["se"], float)
    ok = ~np.isnan(va) & ~np.isnan(vb)
    if not ok.any():
        return {"rms": float("nan"), "max": float("nan"), "noise": float("nan"), "bins": 0}
    diff = va[ok] - vb[ok]
    noise = np.sqrt(np.nanmean(sa[ok] ** 2 + sb[ok] ** 2))
    return {"rms": float(np.sqrt(np.mean(diff ** 2))), "max": float(np.max(np.abs(diff))),
            "noise": float(noise), "bins": int(ok.sum())}
