"""The "MPI scaling" section of tests/bench/RESULTS.md, from the scaling part's
results (OUT/results/scaling.json) and the model fitted to them (scalemodel.py)."""
import numpy as np

import scalemodel
from report import f, ratio

TITLE = "## MPI scaling: measured on this machine, predicted for a cluster"

LABELS = {
    "g_r1t2": "Granary 1 rank x 2 threads",
    "g_r2t1": "Granary 2 ranks x 1 thread",
    "g_r1t1": "Granary 1 rank x 1 thread",
    "g_r1t1s1": "Granary 1 x 1, single steps (`--sweep 1`)",
    "l_r1t1": "LIGGGHTS 1 rank",
    "l_r2t1": "LIGGGHTS 2 ranks (`processors 1 1 2`)",
}
# the 1-core run each configuration's parallel efficiency is set against
BASELINE = {"g_r1t2": "g_r1t1", "g_r2t1": "g_r1t1s1", "l_r2t1": "l_r1t1"}
CORES = {"g_r1t2": 2, "g_r2t1": 2, "g_r1t1": 1, "g_r1t1s1": 1, "l_r1t1": 1, "l_r2t1": 2}

LITERATURE = [
    ("Lethe-DEM (Golshan, Munch, Gassmoeller, Kronbichler, Blais, Comp. Part. Mech. 2022)",
     "https://link.springer.com/article/10.1007/s40571-022-00478-6",
     "strong scaling on 1 to 192 processes (wedge-shaped silo, rotating drum), weak scaling on "
     "32 to 320; the best scalability at 5,000 to 15,000 particles per core; load balancing "
     "raises the parallel efficiency by about 25 to 70%; a cylindrical silo of 4.3e6 "
     "particles on 320 cores"),
    ("Lethe-DEM load balancing (Golshan, Blais, Processes 10(1) 79, 2022)",
     "https://www.mdpi.com/2227-9717/10/1/79",
     "a silo among four benchmarks; for a silo, where the particles move one way, frequent or "
     "dynamic rebalancing is preferred; optimum load balancing needs about 40% less time "
     "than none; a packing of 1e8 particles on 4,800 processes (about 21,000 per process)"),
    ("LIGGGHTS hybrid MPI/OpenMP (Berger, Kloss, Kohlmeyer, Pirker, Powder Technol. 278, 2015)",
     "https://www.bohrium.com/paper-details/hybrid-parallelization-of-the-liggghts-open-source-"
     "dem-code/814641892435165185-3887",
     "a static MPI domain decomposition can leave DEM ranks unevenly loaded; the paper adds "
     "an OpenMP layer with dynamic load balancing under LIGGGHTS' MPI decomposition (DOI "
     "10.1016/j.powtec.2015.03.019)"),
    ("LAMMPS benchmarks", "https://www.lammps.org/bench.html",
     "the granular chute benchmark (32,000 particles, frictional history, about 7 neighbours "
     "per particle) is one of its five standard problems, timed fixed-size (strong scaling) "
     "and scaled-size (weak scaling) on the machines listed there; its documentation "
     "(<http://lammps.sandia.gov/doc/Section_perf.html>) takes the CPU cost per atom per step as the measure, since the cost "
     "grows about linearly with the atoms and the steps"),
]


def _mb(kb):
    return kb / 1024.0 if kb else None


def _rate(r, key="particle_steps_per_s"):
    return r.get(key) if r else None


def measured(w, S):
    cases = S.get("cases") or {}
    if not cases:
        w.append("Not measured yet: `tests/bench/run.sh scaling`.\n")
        return
    w.append("Each configuration ran %s time(s), the configurations taking turns in a rotating "
             "order, and the table keeps its fastest run (all runs listed after it). Particle-steps "
             "count the grains present at each step; Granary's time is the CLI's run time, "
             "LIGGGHTS' its loop time. Parallel efficiency: the speed on c cores over c times the "
             "same code's 1-core speed (Granary's 2-rank run against its 1-rank single steps, "
             "since on several ranks the engine takes single steps; against the default sweeps "
             "in brackets). Peak RSS: each rank under its own `/usr/bin/time -v`, the largest "
             "rank; bytes per grain = that over the grains (the whole process: libraries, MPI "
             "buffers; Granary's own count of its arrays beside it).%s\n"
             % (S.get("turns", "-"), "" if S.get("granary_mpi") else
                " **This granary CLI was built without MPI: its 2-rank run is missing.**"))
    if S.get("build"):
        w.append("Granary build measured: %s.\n" % S["build"])
    loads = [x.get("load_before") for c in cases.values() for r in (c.get("runs") or {}).values()
             for x in r.get("all") or [] if x.get("load_before") is not None]
    if loads and max(loads) > 2.5:
        w.append("**Caveat:** the 1-minute load average before these runs was %s to %s on 2 "
                 "cores: other work shared the cores throughout, so every 2-core efficiency "
                 "below measures that contention as much as the code (an MPI rank or an OpenMP "
                 "thread waits at every step for a partner that is descheduled). LIGGGHTS' own "
                 "2-rank efficiency here is the yardstick: compare Granary's with it, not with "
                 "1. Rerun `tests/bench/run.sh scaling --redo scaling` on a quiet machine.\n"
                 % (f(min(loads), "%.1f"), f(max(loads), "%.1f")))
    for case in sorted(cases, key=int):
        c = cases[case]
        if not c.get("runs"):
            continue
        runs = c.get("runs") or {}
        pk = c.get("packing") or {}
        n = pk.get("grains") or int(case)
        w.append("### %s grains, %s steps of discharge\n" % (f(n, "%d"), c.get("steps", "-")))
        if case == "14000":
            w.append("The scaled silo (Ds = 20 mm, D = 10 mm): Granary's own pour and settle of "
                     "`scenes/silo-bench.json` (its fill and settle stages), saved and handed to "
                     "both codes as an H5MD file (LIGGGHTS: a data file of the same grains), at "
                     "rest, the orifice open from the first step.\n")
        else:
            how = pk.get("how", "-")
            w.append("The paper's silo (Ds = 30 mm, D = 15 mm, d = 1 mm): %s (tests/bench/py/"
                     "papersilo.py); column top %s m, bulk density %s kg/m3 (core %s), the last "
                     "settle ended by %s with %s J per grain. Handed to both codes as for the "
                     "small case.\n" % (how, f(pk.get("settled_top"), "%.3f"),
                                        f(pk.get("bulk_density"), "%.0f"),
                                        f(pk.get("core_bulk_density"), "%.0f"),
                                        pk.get("settle_reason", "-"),
                                        f(pk.get("final_ke_per_grain"), "%.2g")))
        w.append("| configuration | particle-steps/s | parallel efficiency | peak RSS per rank "
                 "(MB) | bytes per grain per rank | engine bytes per grain | all runs | load "
                 "before |")
        w.append("|---|---|---|---|---|---|---|---|")
        for tag in ("g_r1t1", "g_r1t1s1", "g_r1t2", "g_r2t1", "l_r1t1", "l_r2t1"):
            r = runs.get(tag)
            if not r:
                w.append("| %s | not run | | | | | | |" % LABELS[tag])
                continue
            base = runs.get(BASELINE.get(tag, ""))
            eff = ratio(_rate(r), CORES[tag] * _rate(base)) if base else None
            eff_s = f(eff, "%.2f")
            if tag == "g_r2t1" and runs.get("g_r1t1"):
                eff_s += " (%s)" % f(ratio(_rate(r), 2 * _rate(runs["g_r1t1"])), "%.2f")
            rss = [x for x in (r.get("peak_rss_kb_per_rank") or []) if x]
            top = max(rss) if rss else None
            w.append("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
                LABELS[tag], f(_rate(r)), eff_s if CORES[tag] > 1 else "",
                " / ".join(f(_mb(x), "%.0f") for x in rss) if rss else "-",
                f(top * 1024.0 / n if top else None, "%.0f"), f(r.get("engine_bytes_per_grain"), "%.0f"),
                ", ".join(f(x) for x in r.get("repeats") or []),
                f(r.get("load_before"), "%.1f")))
        turns = per_turn(runs)
        if turns:
            w.append("\nThe same efficiencies turn by turn (each turn runs every configuration "
                     "within minutes; on this shared machine the fastest runs of the table can "
                     "come from different minutes, and an efficiency above 1 means the 1-core run "
                     "it is set against was slowed by the neighbours): %s.\n" % "; ".join(
                         "%s %s (median %s)" % (LABELS[t], ", ".join(f(x, "%.2f") for x in v),
                                                f(float(np.median(v)), "%.2f"))
                         for t, v in turns))
        g2, l2 = runs.get("g_r2t1"), runs.get("l_r2t1")
        g12 = runs.get("g_r1t2")
        if l2 and (g2 or g12):
            w.append("\nOn 2 cores, Granary over LIGGGHTS 2 ranks: %s (2 ranks), %s (2 threads)."
                     % (f(ratio(_rate(g2), _rate(l2)), "%.2f"), f(ratio(_rate(g12), _rate(l2)), "%.2f")))
        w.append("")
        decomposition(w, c, runs, n)
        agreement(w, c, runs)


def per_turn(runs):
    """[(tag, [efficiency of each turn])] for the multi-core configurations."""
    by = {}
    for tag, r in runs.items():
        for x in r.get("all") or []:
            if x.get("turn") is not None and x.get("particle_steps_per_s"):
                by.setdefault(x["turn"], {})[tag] = x["particle_steps_per_s"]
    out = []
    for tag in ("g_r1t2", "g_r2t1", "l_r2t1"):
        base = BASELINE[tag]
        v = [t[tag] / (2 * t[base]) for _, t in sorted(by.items()) if tag in t and base in t]
        if v:
            out.append((tag, v))
    return out


def memory_between(w, cases):
    """Peak RSS per grain between the two sizes: the difference of the largest
    rank's peak over the difference of the grains (the fixed base cancels)."""
    ks = sorted((k for k in cases if cases[k].get("runs")), key=int)
    if len(ks) < 2:
        return
    a, b = cases[ks[0]], cases[ks[-1]]
    na = (a.get("packing") or {}).get("grains") or int(ks[0])
    nb = (b.get("packing") or {}).get("grains") or int(ks[-1])
    rows = []
    for tag in ("g_r1t1", "g_r1t2", "g_r2t1", "l_r1t1", "l_r2t1"):
        ra, rb = (a["runs"].get(tag) or {}), (b["runs"].get(tag) or {})
        pa = [x for x in ra.get("peak_rss_kb_per_rank") or [] if x]
        pb = [x for x in rb.get("peak_rss_kb_per_rank") or [] if x]
        if pa and pb:
            rows.append("| %s | %s | %s | %s |" % (
                LABELS[tag], f(max(pa) / 1024.0, "%.0f"), f(max(pb) / 1024.0, "%.0f"),
                f((max(pb) - max(pa)) * 1024.0 / (nb - na), "%.0f")))
    if rows:
        w.append("**Memory per grain per rank**, without the fixed base (libraries, MPI): the "
                 "largest rank's peak RSS at %s and at %s grains, and its growth per grain "
                 "between them. On 2 ranks a Granary rank lists the pairs and histories of its "
                 "own grains only, but keeps its store's record arrays sized for the whole "
                 "scene (a reader's gather fills them: 204 bytes per grain of the scene), and "
                 "rank 0 also holds every rank's live histories gathered for a saved state, so "
                 "its bytes per grain per rank do not halve as LIGGGHTS' do:\n" % (f(na, "%d"), f(nb, "%d")))
        w.append("| configuration | MB at %s | MB at %s | bytes per grain |" % (f(na, "%d"), f(nb, "%d")))
        w.append("|---|---|---|---|")
        w.extend(rows)
        w.append("")


def decomposition(w, c, runs, n):
    geo = c.get("geometry") or {}
    g2 = runs.get("g_r2t1") or {}
    mpi = g2.get("mpi") or {}
    lines = mpi.get("lines") or []
    w.append("**Decomposition.** ")
    if lines:
        w.append("What Granary's 2-rank run reports of it (its output, verbatim):\n")
        w.append("```\n%s\n```\n" % "\n".join(lines))
        if mpi.get("cuts") is not None:
            steps = c.get("steps") or 1
            w.append("That is: rank 0 owns slabs %d to %d of %d; %d cuts of the slabs among the "
                     "ranks over %s steps, one per neighbour rebuild (one every %s steps); at the "
                     "last rebuild its one face received %d ghost grains per step and moved %s kB "
                     "per step (in and out); the face at z = %s m.\n" % (
                         mpi["rank0_slabs"][0], mpi["rank0_slabs"][1], mpi["slabs"], mpi["cuts"],
                         steps, f(steps / mpi["cuts"] if mpi["cuts"] else None, "%.0f"),
                         mpi["rank0_ghosts"], f(mpi["rank0_exchange_bytes"] / 1e3, "%.0f"),
                         " ".join("%.4f" % z for z in mpi["faces_z"])))
        if mpi.get("rebuilds"):
            w.append("At its rebuilds rank 0 received %d grains from the other rank (%s per "
                     "rebuild: its ghost slabs and the grains that crossed the face), in %s ms "
                     "per rebuild of reductions, exchange and sort; it held %d of the %d grains at "
                     "the last one. Over the run its face had %s ghosts and %s kB per step on "
                     "average%s.\n" % (
                         mpi["migrated"], f(mpi["migrated"] / mpi["rebuilds"], "%.0f"),
                         f(mpi["rebuild_s"] / mpi["rebuilds"] * 1e3, "%.2f"), mpi["rank0_held"],
                         mpi["grains"], f(mpi.get("mean_ghosts"), "%.0f"),
                         f((mpi.get("mean_exchange_bytes") or 0) / 1e3, "%.0f"),
                         "; the busiest rank was busy %s s, the least busy %s s (kicks, drift and "
                         "force pass over the windows the cuts measured)" % (
                             f(mpi["busy_max_s"], "%.2f"), f(mpi["busy_min_s"], "%.2f"))
                         if mpi.get("busy_max_s") is not None else ""))
        if mpi.get("syncs"):
            steps = c.get("steps") or 1
            w.append("Rank 0 spent %s s in the steps' exchanges (%s ms per step, waiting for the "
                     "other rank included) and %s s in %d whole-store gathers before the state "
                     "was read (%s ms and %s MB received each: %s bytes per grain of the other "
                     "rank's share).\n" % (
                         f(mpi["step_comm_s"], "%.2f"), f(mpi["step_comm_s"] / steps * 1e3, "%.3f"),
                         f(mpi["sync_s"], "%.2f"), mpi["syncs"],
                         f(mpi["sync_s"] / mpi["syncs"] * 1e3, "%.1f"),
                         f(mpi["sync_mb"] / mpi["syncs"], "%.1f"),
                         f(mpi["sync_mb"] * 1e6 / mpi["syncs"] / (0.5 * n), "%.0f")))
    else:
        w.append("Granary's 2-rank run reports no decomposition numbers (ghosts, halo bytes, "
                 "rebalances) on its output%s; from the geometry instead:\n"
                 % ("" if g2 else " (it did not run)"))
    pr = geo.get("per_ranks") or {}
    if geo:
        w.append("From the geometry of the settled packing (the engine's slab cut, "
                 "core/src/neighbour.c: cell layers of d + 0.15 d, %s slabs of whole layers, "
                 "%s grains each on average, %s layers): each face between two ranks moves one "
                 "slab each way per step, position, velocity and spin (3 x 32 B per grain, "
                 "core/src/domain.c), and at each neighbour rebuild each rank receives the "
                 "grains of its new ghost slabs and those that crossed a face, with their "
                 "histories (core/src/migrate.c).\n" % (geo.get("slabs"), f(geo.get("grains_per_slab_mean"), "%.0f"),
                                                    geo.get("layers")))
        w.append("| ranks | grains per rank | ghost grains per face (in + out), mean / max | halo "
                 "bytes per face per step | largest rank's share / mean (whole slabs) |")
        w.append("|---|---|---|---|---|")
        for p in sorted(pr, key=int):
            x = pr[p]
            if not x.get("possible"):
                w.append("| %s | more ranks than slabs: not possible | | | |" % p)
                continue
            w.append("| %s | %s | %s / %s | %s kB | %s |" % (
                p, f(x["grains_per_rank"], "%.0f"), f(x["ghosts_per_face_mean"], "%.0f"),
                f(x["ghosts_per_face_max"], "%d"),
                f(scalemodel.HALO_BYTES_PER_GHOST * x["ghosts_per_face_mean"] / 1e3, "%.0f"),
                f(x["imbalance"], "%.3f")))
        w.append("")
    probes = [p for p in c.get("probe_mpi") or [] if "gather" in p]
    gather = float(np.median([p["gather"]["seconds"] for p in probes])) if probes else None
    gbytes = probes[0]["gather"]["bytes_received"] if probes else None
    w.append("**The cost of a rebalance.** The engine recuts the slabs among the ranks at every "
             "neighbour rebuild (equal modelled cost of the slabs over the ranks' measured "
             "speeds, as LAMMPS' `fix balance shift` does along one axis; core/src/domain.c "
             "`gr_domain_cut_ranks`), so a rebalance costs what a rebuild on several ranks costs "
             "beyond one: the reductions that give every rank the grid and the layers' counts "
             "and costs, the recut (a loop over the slabs), and the exchange of the grains whose "
             "holder changed. %s%s\n" % (
                 "The engine times that part of its rebuilds itself (above: %s ms per rebuild on "
                 "2 ranks). " % f(mpi["rebuild_s"] / mpi["rebuilds"] * 1e3, "%.2f")
                 if lines and mpi.get("rebuilds") else "",
                 "A reader's gather of the whole store, timed alone here on 2 ranks with this "
                 "case's counts (tests/bench/probe_mpi.c, median of %d turns): %s ms for %s MB "
                 "received per rank; no rebuild needs one any more." % (
                     len(probes), f(gather * 1e3, "%.2f"), f(gbytes / 1e6, "%.1f"))
                 if probes else "probe_mpi was not built (no MPI for C)."))


def agreement(w, c, runs):
    bw = c.get("bitwise") or {}
    flows = [(t, (runs[t].get("flow") or {})) for t in ("g_r1t1", "g_r1t1s1", "g_r1t2", "g_r2t1",
                                                        "l_r1t1", "l_r2t1") if t in runs]
    if bw:
        w.append("**The same results on any P.** Every dataset and attribute of each Granary "
                 "result file against the 1 x 1 run's (tests/bench/py/scaling.py "
                 "`compare_results`):\n")
        w.append("| run | entries compared | identical | differing entries |")
        w.append("|---|---|---|---|")
        for tag, x in sorted(bw.items()):
            w.append("| %s | %s | %s | %s |" % (LABELS.get(tag, tag), x.get("compared"),
                                              "yes, bitwise" if x.get("identical") else "**no**",
                                              ", ".join(x.get("differing") or []) or "none"))
        w.append("")
    if flows:
        w.append("Flow rate over the run (least-squares slope of the discharged count; a few "
                 "thousand steps from rest, so the start-up of the flow, not its steady rate) and "
                 "the grains discharged:\n")
        w.append("| run | Q (grains/s) | discharged |")
        w.append("|---|---|---|")
        for tag, fl in flows:
            w.append("| %s | %s | %s |" % (LABELS[tag], f(fl.get("rate"), "%.0f"),
                                          f(fl.get("discharged"), "%.0f")))
        w.append("")
    ref = ((runs.get("g_r1t1") or {}).get("flow") or {}).get("profiles") or {}
    other = ((runs.get("g_r2t1") or {}).get("flow") or {}).get("profiles") or {}
    for zk in ("D/2", "Ds/2"):
        a, b = ref.get(zk), other.get(zk)
        if not a:
            continue
        same = b is not None and np.array_equal(np.array(a["vz"], float), np.array(b["vz"], float),
                                                equal_nan=True)
        w.append("v_z(r) at z = %s = %s mm from /fields (count-weighted over the %s snapshots), "
                 "1 rank%s:\n" % (zk, f(a["z"] * 1e3, "%.1f"), a.get("snapshots"),
                                  " and 2 ranks (identical)" if same else
                                  (" against 2 ranks" if b else "")))
        w.append("| r (mm) | " + " | ".join(f(r * 1e3, "%.1f") for r in a["r"]) + " |")
        w.append("|---|" + "---|" * len(a["r"]))
        w.append("| v_z, 1 rank (m/s) | " + " | ".join(f(v, "%.4f") for v in a["vz"]) + " |")
        if b and not same:
            w.append("| v_z, 2 ranks (m/s) | " + " | ".join(f(v, "%.4f") for v in b["vz"]) + " |")
        w.append("")


def prediction(w, S, K=None):
    P = scalemodel.predict(S, K=K)
    w.append("### The model and its prediction for the paper's scene\n")
    if not P:
        w.append("Not fitted yet: it needs the 1-rank single-step run's parts.\n")
        return
    par, work, net = P["fit"], P["work"], P["network"]
    w.append(scalemodel.__doc__.split("\n\n", 1)[1].strip() + "\n")
    w.append("**Fitted here** (the %s-grain case): c_par = %s ns per particle-step (force pass "
             "and kicks, single steps, 1 core), c_nb = %s ns per grain per rebuild, one rebuild "
             "per k = %s steps (%s), B_sync = %s bytes per grain (%s), g = %s gathers onto every "
             "rank per step (the engine's count over the run's steps), g0 = %s gathers onto rank "
             "0 per step of B_0 = %s bytes per grain (the same), m = %s slabs' worth of "
             "grains sent over a face per rebuild (%s).%s\n" % (
                 f(par["grains"], "%d"), f(par["c_par"] * 1e9, "%.1f"), f(par["c_nb"] * 1e9, "%.0f"),
                 f(par["k"], "%.1f"), par["k_source"], f(par["sync_bytes_per_grain"], "%.0f"),
                 par["sync_source"], f(par.get("other_gathers_per_step"), "%.4f"),
                 f(par.get("root_gathers_per_step"), "%.4f"),
                 f(par.get("root_bytes_per_grain"), "%.0f"), f(par.get("migrant_slabs"), "%.2f"), par.get("migrant_source"), here_text(par)))
    w.append("**The paper's scene** (Ds = 30 mm, D = 15 mm, 3e5 grains, rho_b = 1500 kg/m3 as "
             "the paper states): Q_B = %s grains/s, Q = %s x Q_B = %s grains/s (the scaled "
             "silo's measured Q / Q_B above), so the free discharge lasts %s s of simulated "
             "time, %s steps, %s particle-steps with the column draining linearly (each step "
             "costs the model's time at the grains left). The issue's figure of 5e11 "
             "particle-steps per discharge is %s times this estimate of the free discharge "
             "alone; the pour and the settle, not counted here, add to it.\n" % (
                 f(work["beverloo_rate"], "%.0f"), f(work["q_over_qb"], "%.2f"),
                 f(work["rate"], "%.0f"), f(work["discharge_s"], "%.2f"), f(work["steps"], "%.3g"),
                 f(work["particle_steps"], "%.2g"), f(5e11 / work["particle_steps"], "%.1f")))
    w.append("**The cluster assumed** (not measured): %d-core nodes; within a node %s us "
             "latency, %s GB/s point to point, %s GB/s of memory bandwidth for the gather's "
             "copies shared by the node's ranks; between nodes %s us and %s GB/s per node "
             "(100 Gb/s InfiniBand). One rank per core, 1 thread each.\n" % (
                 net["cores_per_node"], f(net["alpha_node"] * 1e6, "%.1f"),
                 f(net["beta_node"] / 1e9, "%.0f"), f(net["beta_mem"] / 1e9, "%.0f"),
                 f(net["alpha_net"] * 1e6, "%.1f"), f(net["beta_net"] / 1e9, "%.1f")))
    w.append("**PREDICTION** (model, not measured): wall time of the paper's free discharge.\n")
    w.append("| cores | grains per core | as built: wall time | speed-up | efficiency | of "
             "which compute / rebuild / halo / reductions / migration and gathers (h) | "
             "without the gathers onto every rank: wall time | efficiency |")
    w.append("|---|---|---|---|---|---|---|---|")
    for r in P["rows"]:
        p = r["parts_s"]
        w.append("| %d | %s | %s h | %s | %s | %s | %s h | %s |" % (
            r["cores"], f(r["grains_per_core"], "%.0f"), f(r["wall_s"] / 3600, "%.2f"),
            f(r["speedup"], "%.1f"), f(r["efficiency"], "%.2f"),
            " / ".join(f(p[k] / 3600, "%.2f") for k in ("compute", "rebuild", "halo", "reductions",
                                                       "sync")),
            f(r["local_wall_s"] / 3600, "%.2f"), f(r["local_efficiency"], "%.2f")))
    w.append("")
    best = min(P["rows"], key=lambda r: r["wall_s"])
    lim = P["limit"]
    w.append("As built, each rank rebuilds the list of the grains it holds and a rebuild moves "
             "only the grains whose holder changed, so the rebuild shrinks with the ranks; the "
             "checks, series and progress reduce, and the snapshots gather onto rank 0 alone. "
             "What does not shrink is the gather of the whole store onto every rank at the fill "
             "checks, the stage boundaries and the sync points (its bytes grow with the ranks "
             "that receive them) and rank 0's share of the snapshots' gathers. Of the core "
             "counts above the model's fastest is %d cores (%s h). Without the gathers onto "
             "every rank the model gives the right-hand columns.\n"
             % (best["cores"], f(best["wall_s"] / 3600, "%.2f")))
    w.append("**How many ranks a column can take.** Ranks own whole slabs and a slab is at "
             "least one cell layer (d + skin = 1.15 mm): the full 3e5-grain column (about %d "
             "layers) takes at most %d ranks with the engine's slab count (max(64, N / 1024)), "
             "%d when half drained, %d below 65,536 grains; ranks beyond the slab count idle. "
             "A slab of 1,000 grains is about the grains per core where Lethe's efficiency "
             "falls (below 5,000): z slabs alone cannot reach 256 cores usefully on this scene, "
             "a brick decomposition (slabs cut in x and y too) or threads within a rank are the "
             "way past some 60 ranks.\n" % (lim["layers_full"], lim["slabs_full"],
                                              lim["slabs_half"], lim["slabs_64k"]))
    w.append("**Published strong scaling of other DEM codes** (their words, not measured here):\n")
    for name, url, what in LITERATURE:
        w.append("- %s, <%s>: %s." % (name, url, what))
    w.append("\nAt Lethe's best 5,000 to 15,000 grains per core the paper's 3e5 grains would "
             "use 20 to 60 cores, and fewer as the column drains.\n")


def here_text(par):
    s = ""
    h = par.get("here")
    if h:
        s += (" On this machine the decomposition's MPI calls, timed alone on 2 ranks with this "
              "case's byte counts (tests/bench/probe_mpi.c, median of %d turns, load average "
              "%s): the ghost exchange %s us per step (%s kB received), a reduction of 5 doubles "
              "%s us, a reader's gather of the whole store %s ms (%s MB received: %s GB/s)." % (
                  h["probes"], f(h["load"], "%.1f"), f(h["halo_s"] * 1e6, "%.0f"),
                  f(h["halo_bytes"] / 1e3, "%.0f"), f(h["reduce_s"] * 1e6, "%.1f"),
                  f(h["gather_s"] * 1e3, "%.1f"), f(h["gather_bytes"] / 1e6, "%.1f"),
                  f(h["gather_bytes"] / h["gather_s"] / 1e9 if h["gather_s"] else None, "%.2f")))
    if par.get("t2_measured") is not None:
        s += (" The 2-rank run took %s ms per step; the model with these calls gives %s ms, "
              "compute and rebuild alone %s ms (the 1-rank single steps: %s ms)" % (
                  f(par["t2_measured"] * 1e3, "%.2f"), f(par.get("t2_model") and par["t2_model"] * 1e3, "%.2f"),
                  f(par["t2_compute_only"] * 1e3, "%.2f"), f(par["t1_measured"] * 1e3, "%.2f")))
        load = par.get("load_2")
        if load and load > 2.5:
            s += (": with a load average of %s on 2 cores the ranks wait for each other while "
                  "descheduled, at every one of the step's exchanges, which no model of the "
                  "calls holds" % f(load, "%.1f"))
        s += "."
    return s


def needs(w, S):
    """What the engine should report for this section to be complete."""
    w.append("**Wanted from the engine**, so that more of these numbers are measured in the run "
             "instead of by the probe and the model: every rank's means, not only rank 0's (the "
             "ghosts, exchange bytes and grains received per rebuild of its two faces); the "
             "seconds spent waiting at the step's exchanges apart from the exchanges "
             "themselves; the seconds of the pair scan on a rank against the whole rebuild.\n")


def check_section(w, K):
    """A shorter run of the Granary configurations on another build (main's
    engine once merged): its speeds, the engine's own lines, the bits."""
    if not K or not K.get("cases"):
        return
    w.append("### The same on %s\n" % (K.get("label") or "a second build"))
    w.append("Granary's configurations only, %s turn(s), minutes after the runs above, on this "
             "newer build, which also prints the time rank 0 spends communicating (the 1-core "
             "and 2-thread speeds beside it measure the load of that minute as much as the "
             "code):\n" % K.get("turns", "-"))
    for case in sorted(K["cases"], key=int):
        c = K["cases"][case]
        runs = c.get("runs") or {}
        if not runs:
            continue
        w.append("%s grains, %s steps: %s.\n" % (case, c.get("steps"), "; ".join(
            "%s %s particle-steps/s" % (LABELS[t], f(_rate(r))) for t, r in sorted(runs.items()))))
        mpi = (runs.get("g_r2t1") or {}).get("mpi") or {}
        if mpi.get("lines"):
            w.append("```\n%s\n```\n" % "\n".join(mpi["lines"]))
        if mpi.get("syncs"):
            st = c.get("steps") or 1
            w.append("Rank 0: %s ms per step in the steps' exchanges (waiting included), %d "
                     "whole-store gathers of %s ms and %s MB each.\n" % (
                         f(mpi["step_comm_s"] / st * 1e3, "%.3f"), mpi["syncs"],
                         f(mpi["sync_s"] / mpi["syncs"] * 1e3, "%.1f"),
                         f(mpi["sync_mb"] / mpi["syncs"], "%.1f")))
        bw = c.get("bitwise") or {}
        if bw:
            w.append("Result files against 1 x 1: %s.\n" % "; ".join(
                "%s %s" % (LABELS.get(t, t), "bitwise identical (%d entries)" % x["compared"]
                           if x.get("identical") else "**differ in %d entries**" % x["n_differing"])
                for t, x in sorted(bw.items())))


def section(S, K=None):
    w = [TITLE + "\n"]
    w.append("The issue's item 4: Granary on 1 rank x 2 threads, on 2 ranks x 1 thread and on 1 "
             "x 1 against LIGGGHTS on 1 and 2 ranks, at 14,000 and 3e5 grains "
             "(`tests/bench/run.sh scaling`), then a model fitted to them that predicts the "
             "paper's scene on 16, 64 and 256 cores.\n")
    measured(w, S)
    memory_between(w, S.get("cases") or {})
    check_section(w, K)
    prediction(w, S, K)
    needs(w, S)
    return w


def splice(path, lines):
    """Puts the section into an existing RESULTS.md in place of its old one (or
    before "What each change bought", else at the end), leaving the rest."""
    with open(path) as fh:
        text = fh.read()
    block = "\n".join(lines).rstrip() + "\n\n"
    if TITLE in text:
        i = text.index(TITLE)
        j = text.find("\n## ", i + len(TITLE))
        text = text[:i] + block + (text[j + 1:] if j >= 0 else "")
    elif "\n## What each change bought" in text:
        i = text.index("\n## What each change bought") + 1
        text = text[:i] + block + text[i:]
    else:
        text = text.rstrip() + "\n\n" + block
    with open(path, "w") as fh:
        fh.write(text.rstrip() + "\n")

