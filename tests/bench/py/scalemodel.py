"""A model of Granary's step on P MPI ranks, fitted to the scaling part's
measurements (scaling.py), and what it predicts for the paper's scene on 16,
64 and 256 cores. A prediction, not a measurement: this machine has 2 cores.

The model follows the decomposition as the engine builds it (core/src/domain.c,
migrate.c): ranks own whole z slabs and hold one ghost slab on either side; a
rebuild reduces the grid and the cell layers' counts over the ranks, then each
rank sends the grains of its new layers' ranges to the ranks that hold them and
lists the pairs of its own grains and its ghost slab below. What the readers
need (series, fields, snapshots) is gathered into every store before they read
it. Per step:

  t(P, N) = c_par N / P * I(P)                  force pass and kicks of own slabs
          + c_nb (N / P * I(P) + 2 N / n_s) / k rebuild of the grains a rank holds,
                                                every k steps
          + t_halo(P, N)                        ghost slabs' position, velocity, spin
          + 2 ceil(log2 P) alpha                the per-step reductions (drift, slab sums)
          + [3 ceil(log2 P) alpha + 2 (alpha + m B_mig / beta)] / k
                                                a rebuild's reductions (box, layers, cut)
                                                and the grains it sends over each face
          + g [alpha ceil(log2 P) + (P-1)/P N B_sync / beta_ag(P)]
                                                the gathers onto every rank (fill checks,
                                                stage boundaries, sync points), g per step
          + g0 [alpha ceil(log2 P) + (P-1)/P N B_0 / beta_0(P)]
                                                the snapshots' gathers onto rank 0, g0 per step

with I(P) the largest rank's share of the slabs' work over the mean (whole
slabs cannot be split), t_halo = 2 faces x (alpha + 96 B x ghosts / beta), the
ghosts of a face one slab on each side (N / n_s grains each), m the grains a
rebuild sends over a face (its ghost slabs and the grains that crossed it,
measured on 2 ranks, in slabs' worth), B_mig = 184 B per grain record, and
B_sync the bytes per grain of a gather onto every rank (positions,
velocities, forces, spins, torques: 5 x 32 B, ids and materials 12 B), B_0
those of a snapshot's gather onto rank 0 (the records it reads), beta_0 what
rank 0 alone can receive (its node's memory, or its link from the other
nodes), beta_ag what each rank can when all of them receive.

Fitted on this machine: c_par and c_nb from the 1-rank single-step run's parts
(`time per part`), k from the rebuild count (the engine's), m and g from the
engine's counts on 2 ranks, g0 and B_0 likewise. The MPI calls themselves are timed alone on this
machine with the scene's byte counts (tests/bench/probe_mpi.c), and the model
with them is set against the 2-rank run's measured time per step. The network
of the predicted cluster is an assumption, stated beside the numbers. The
right-hand columns of the prediction drop the gathers onto every rank
(g = 0): the fill's and the sync points' checks reduced too."""
import math

import numpy as np

# the paper's scene (../shared/paper: Ds = 30 mm, D = 15 mm, d = 1 mm, 3e5
# grains, rho_b = 1500 kg/m3 as the paper states, dt = 5e-6 s)
PAPER = {"grains": 300000, "rs": 0.015, "orifice": 0.015, "d": 0.001, "rho": 2500.0,
         "rho_b": 1500.0, "dt": 5e-6}
G = 9.81
HALO_BYTES_PER_GHOST = 96.0   # GrV4 position, velocity, spin (32 B each), domain.c
SYNC_BYTES_PER_GRAIN = 172.0  # pos, vel, frc, omg, trq: 5 x 32 B; id 8 B, material 4 B
MIGRANT_BYTES = 184.0         # one grain's record on its way (migrate.c GrMigrant)
MIGRANT_SLABS = 2.0           # slabs' worth of grains a rebuild sends over a face (assumed)
PAIRS_PER_GRAIN = 5.0         # half list with a 0.15 d skin in a dense packing (assumed)

# the cluster the prediction assumes: 64-core nodes, InfiniBand-class network
CLUSTER = {
    "cores_per_node": 64,
    "alpha_node": 0.5e-6,   # s, MPI latency within a node (shared memory)
    "beta_node": 10e9,      # B/s, point to point within a node
    "beta_mem": 40e9,       # B/s, a node's memory bandwidth for copies, shared by its ranks
    "alpha_net": 2e-6,      # s, between nodes
    "beta_net": 12.5e9,     # B/s per node (100 Gb/s)
}


def n_slabs(n, layers=None):
    """The engine's slab count for n grains (neighbour.c cut_slabs): max(64,
    n / 1024), at most 512 and at most one per cell layer, even."""
    if n < 4096:
        return 1
    n = int(n)
    want = min(max(64, n // 1024), 512)
    ns = min(want, layers) if layers else want
    return ns & ~1 if ns > 1 else 1


def layers_of(n, rs, d, phi=0.6, skin=0.15):
    """Cell layers (side d + skin) of a column of n grains at solid fraction phi."""
    h = n * math.pi * d ** 3 / 6.0 / (phi * math.pi * rs ** 2)
    return max(1, int(h / ((1 + skin) * d)))


def imbalance(p, ns):
    """The largest rank's share over the mean when ns equal slabs are cut into
    p contiguous whole ranges: ceil(ns / p) / (ns / p); no rank without a slab
    when p > ns (those ranks idle: the share is one slab against ns / p)."""
    if p <= 1:
        return 1.0
    return math.ceil(ns / p) / (ns / p)


def paper_work(q_over_qb=0.94, c=0.58, k=1.5):
    """Steps and particle-steps of the paper's free discharge: Q = (Q / Q_B)
    Q_B, Q_B = C rho_b sqrt(g) (D - k d)^(5/2) / m, the column draining
    linearly from N to 0 in N / Q."""
    p = PAPER
    m = p["rho"] * math.pi * p["d"] ** 3 / 6.0
    qb = c * p["rho_b"] * math.sqrt(G) * (p["orifice"] - k * p["d"]) ** 2.5 / m
    q = q_over_qb * qb
    t = p["grains"] / q
    steps = t / p["dt"]
    return {"beverloo_rate": qb, "rate": q, "q_over_qb": q_over_qb, "discharge_s": t,
            "steps": steps, "particle_steps": 0.5 * p["grains"] * steps}


def step_time(P, n, par, net, local=False):
    """The model's seconds per step and its parts, for P ranks and n grains.
    local: the readers' gathers dropped (outputs reduced over the ranks, or
    gathered on rank 0 only)."""
    rs, d = par["rs"], PAPER["d"]
    ns = n_slabs(n, layers_of(n, rs, d))
    busy = min(P, ns)  # ranks holding a slab
    comp = par["c_par"] * n / busy * imbalance(busy, ns)
    rebuild = par["c_nb"] * n / par["k"]
    if P > 1:
        rebuild = par["c_nb"] * (n / busy * imbalance(busy, ns) + 2.0 * n / ns) / par["k"]
    if P <= 1:
        return {"compute": comp, "rebuild": rebuild, "halo": 0.0, "reductions": 0.0,
                "sync": 0.0, "total": comp + rebuild, "slabs": ns, "busy_ranks": 1}
    lg = math.ceil(math.log2(P))
    cpn = net["cores_per_node"]
    remote = max(0.0, 1.0 - cpn / P)
    alpha = net["alpha_node"] if P <= cpn else net["alpha_net"]
    # z slabs: a node holds a contiguous range, so one face per node boundary
    # crosses the network, with the node's link to itself
    beta_p2p = net["beta_node"] if P <= cpn else min(net["beta_node"], net["beta_net"])
    on_node = min(P, cpn)
    # each rank copies its received bytes; on one node they share its memory,
    # from other nodes they share its link
    beta_ag = 1.0 / ((1.0 - remote) * on_node / net["beta_mem"] +
                     remote * on_node / net["beta_net"])
    ghosts = 2.0 * n / ns  # one slab in, one out, per face
    halo = 2.0 * (alpha + HALO_BYTES_PER_GHOST * ghosts / beta_p2p)
    red = 2.0 * lg * alpha
    mig = par.get("migrant_slabs", MIGRANT_SLABS) * n / ns * MIGRANT_BYTES
    migrate = (3.0 * lg * alpha + 2.0 * (alpha + mig / beta_p2p)) / par["k"]
    bsync = par["sync_bytes_per_grain"] * n * (P - 1) / P
    gathers = 0.0 if local else par.get("other_gathers_per_step", 0.0)
    beta_0 = 1.0 / ((1.0 - remote) / net["beta_mem"] + remote / net["beta_net"])
    b0 = par.get("root_bytes_per_grain", 0.0) * n * (P - 1) / P
    root = (alpha * lg + b0 / beta_0) * par.get("root_gathers_per_step", 0.0)
    sync = migrate + (alpha * lg + bsync / beta_ag) * gathers + root
    tot = comp + rebuild + halo + red + sync
    return {"compute": comp, "rebuild": rebuild, "halo": halo, "reductions": red, "sync": sync,
            "migrate": migrate, "total": tot, "slabs": ns, "busy_ranks": busy,
            "ghosts_per_face": ghosts, "migrant_bytes_per_rebuild": mig,
            "gather_bytes": bsync}


def discharge_time(P, par, net, bins=60, local=False):
    """Seconds of the paper's discharge: the steps spread evenly over the
    column's drain from N to 0 (a constant flow rate), each at the model's
    step time for the grains left."""
    w = paper_work()
    n0 = PAPER["grains"]
    tot, parts = 0.0, {}
    for b in range(bins):
        n = n0 * (b + 0.5) / bins
        st = step_time(P, n, par, net, local=local)
        tot += st["total"] * w["steps"] / bins
        for k in ("compute", "rebuild", "halo", "reductions", "sync"):
            parts[k] = parts.get(k, 0.0) + st[k] * w["steps"] / bins
    return tot, parts


def fit(S, K=None):
    """The model's parameters from the scaling part's results (its 300000-grain
    case, else the 14000 one), with what each came from. None when the
    measurements it needs are missing."""
    import scaling
    cases = {k: v for k, v in (S.get("cases") or {}).items() if v.get("runs")}
    if not cases:
        return None
    case = max(cases, key=int)  # the largest measured: nearest the paper's
    c = cases[case]
    runs = c.get("runs") or {}
    g1s = runs.get("g_r1t1s1") or runs.get("g_r1t1")
    if not g1s or not g1s.get("parts_s"):
        return None
    steps = g1s.get("steps") or c.get("steps")
    n = float((c.get("packing") or {}).get("grains") or int(case))
    parts = g1s["parts_s"]
    wall = g1s.get("cli_wall_s")
    # the parts' seconds scaled to the run's wall time (set-up and output beside them)
    c_par = (parts.get("forces", 0.0) + parts.get("integrate", 0.0)) / steps / n
    c_nb_step = parts.get("neighbours", 0.0) / steps / n  # per grain and step, amortised
    # rebuilds: the engine's count, else LIGGGHTS' over the same steps
    rebuilds, src = None, None
    mpi = (runs.get("g_r2t1") or {}).get("mpi") or {}
    kmpi = ((((K or {}).get("cases") or {}).get(case) or {}).get("runs") or {}).get("g_r2t1") or {}
    kmpi = kmpi.get("mpi") or {}
    if not mpi.get("syncs") and kmpi.get("syncs"):
        mpi = dict(mpi, **{k: kmpi[k] for k in ("syncs", "sync_s", "sync_mb", "step_comm_s")})
        mpi["from_check"] = True
    if mpi.get("cuts"):
        rebuilds, src = float(mpi["cuts"]), "the engine's count of its cuts, one per rebuild"
    if rebuilds is None:
        lb = (runs.get("l_r1t1") or {}).get("neighbour_builds")
        if lb:
            rebuilds, src = float(lb), "LIGGGHTS' neighbour-list builds over the same steps"
    if not rebuilds:
        rebuilds, src = steps / 20.0, "assumed: one rebuild per 20 steps"
    k = steps / rebuilds
    c_nb = parts.get("neighbours", 0.0) / rebuilds / n  # per grain per rebuild
    # a run of a few thousand steps from rest rebuilds less often than the
    # steady discharge: there the fastest grains, below the orifice, reach
    # about sqrt(2 g (D + d)) (falling from the arch, about D above, to the exit
    # depth d below the base) and a rebuild is due when one moved skin / 2
    v = math.sqrt(2.0 * G * (PAPER["orifice"] + PAPER["d"]))
    k_flow = 0.5 * 0.15 * PAPER["d"] / (v * PAPER["dt"])
    if k_flow < k:
        k, src = k_flow, ("the steady discharge's rate: skin / 2 over the speed below the "
                          "orifice, sqrt(2 g (D + d)) = %.2f m/s (the timing run from rest: one "
                          "per %.0f steps, %s)" % (v, steps / rebuilds, src))
    rs = (scaling.CASES.get(case) or {}).get("rs", PAPER["rs"])
    bsync = SYNC_BYTES_PER_GRAIN
    bsrc = "the records a reader's gather moves"
    other_gathers = 0.0
    if mpi.get("syncs") and mpi.get("sync_mb"):
        bsync = mpi["sync_mb"] * 1e6 / mpi["syncs"] / (0.5 * n)
        bsrc = "the engine's bytes received per whole-store gather on 2 ranks%s" % (
            ", in the check run below" if mpi.get("from_check") else "")
        # the gathers before the state is read (series, fields, snapshots)
        other_gathers = mpi["syncs"] / steps
    root_g, root_b = 0.0, 0.0
    if mpi.get("root_gathers") and mpi.get("root_gather_mb"):
        root_g = mpi["root_gathers"] / steps
        root_b = mpi["root_gather_mb"] * 1e6 / mpi["root_gathers"] / (0.5 * n)
    mslabs, msrc = MIGRANT_SLABS, "assumed"
    if mpi.get("migrated") and mpi.get("rebuilds") and mpi.get("slabs"):
        mslabs = mpi["migrated"] / mpi["rebuilds"] / (n / mpi["slabs"])
        msrc = "rank 0's grains received per rebuild on 2 ranks, over a slab's grains"
    par = {"case": case, "grains": n, "steps": steps, "c_par": c_par, "c_nb": c_nb,
           "sync_source": bsrc,
           "k": k, "k_source": src, "rs": rs,
           "sync_bytes_per_grain": bsync, "other_gathers_per_step": other_gathers,
           "migrant_slabs": mslabs, "migrant_source": msrc,
           "root_gathers_per_step": root_g, "root_bytes_per_grain": root_b,
           "wall_per_step_1": wall / steps if wall else None}
    # this machine: the decomposition's MPI calls timed alone on 2 ranks with
    # this case's byte counts (probe_mpi, the median over the turns), and the
    # 2-rank run's time per step against the model with them
    probes = [p for p in c.get("probe_mpi") or [] if "gather" in p]
    if probes:
        med = lambda k: float(np.median([p[k]["seconds"] for p in probes]))
        par["here"] = {"halo_s": med("halo"), "reduce_s": med("reduce"), "gather_s": med("gather"),
                       "gather_bytes": probes[0]["gather"]["bytes_received"],
                       "halo_bytes": probes[0]["halo"]["bytes_received"],
                       "probes": len(probes),
                       "load": float(np.median([p.get("load_before", 0) for p in probes]))}
    g2 = runs.get("g_r2t1")
    if g2 and g2.get("cli_wall_s") and wall:
        t1, t2 = wall / steps, g2["cli_wall_s"] / steps
        other1 = t1 - (c_par + c_nb_step) * n  # set-up and output: the same on any P
        ns = n_slabs(n, layers_of(n, rs, PAPER["d"]))
        model = c_par * n / 2 * imbalance(2, ns) + c_nb_step * n + other1
        h = par.get("here")
        if h:
            # the ghost exchange and two reductions per step; per rebuild its
            # three reductions and its exchange (its bytes at the ghost
            # exchange's measured rate); the readers' gathers
            mig_bytes = par["migrant_slabs"] * n / ns * MIGRANT_BYTES
            mig_s = h["halo_s"] * mig_bytes / h["halo_bytes"] if h["halo_bytes"] else 0.0
            # (a snapshot's gather onto rank 0 on 2 ranks: the probe's gather
            # scaled to its bytes)
            model += (h["halo_s"] + 2 * h["reduce_s"] + (3 * h["reduce_s"] + mig_s) *
                      rebuilds / steps + h["gather_s"] * other_gathers +
                      h["gather_s"] * root_g * (root_b / bsync if bsync else 0.0))
        if mpi.get("rebuild_s") is not None:
            par["rebuild_exchange_s"] = mpi["rebuild_s"] / rebuilds
        par["t1_measured"] = t1
        par["t2_measured"] = t2
        par["t2_model"] = model if h else None
        par["t2_compute_only"] = c_par * n / 2 * imbalance(2, ns) + c_nb_step * n + other1
        par["load_2"] = g2.get("load_before")
        par["rebuilds_in_run"] = rebuilds
    return par


def predict(S, cores=(16, 64, 256), net=CLUSTER, K=None):
    """Rows of the prediction; None without a fit."""
    par = fit(S, K)
    if not par:
        return None
    w = paper_work()
    rows = []
    t1, _ = discharge_time(1, par, net)
    for c in (1,) + tuple(cores):
        t, parts = discharge_time(c, par, net)
        tl, parts_l = discharge_time(c, par, net, local=True)
        st = step_time(c, PAPER["grains"], par, net)
        rows.append({"cores": c, "wall_s": t, "speedup": t1 / t, "efficiency": t1 / t / c,
                     "parts_s": parts, "at_full": st, "grains_per_core": PAPER["grains"] / c,
                     "local_wall_s": tl, "local_efficiency": t1 / tl / c, "local_parts_s": parts_l})
    # the rank limit: one slab per rank (a slab is at least one cell layer)
    n0 = PAPER["grains"]
    lay = layers_of(n0, PAPER["rs"], PAPER["d"])
    limit = {"layers_full": lay, "slabs_full": n_slabs(n0, lay),
             "slabs_half": n_slabs(n0 // 2, layers_of(n0 // 2, PAPER["rs"], PAPER["d"])),
             "slabs_64k": n_slabs(65536, layers_of(65536, PAPER["rs"], PAPER["d"]))}
    return {"fit": par, "work": w, "rows": rows, "network": net, "limit": limit}
