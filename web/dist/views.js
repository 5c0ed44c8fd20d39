// Fetching result views for the plots: block size choice, z_view heights,
// and a series request that falls back when a daemon does not know
// max_points. Shared by the run page and the compare page.
import { get, result, pollResult, ApiError } from './api.js';

export const FIELD_NAMES = [
  ['vz', 'v_z (m/s)'], ['vr', 'v_r (m/s)'], ['density', 'solid fraction'],
  ['pressure', 'pressure (Pa)'], ['count', 'grains per bin'],
];

// Block size: the paper's 10 000 grains for large runs, about a fifth of the
// packing (a round number) for small ones.
export function defaultBlockSize(grains) {
  if (!Number.isFinite(grains) || grains <= 0) return 10000;
  if (grains >= 50000) return 10000;
  const nice = [10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000];
  let best = nice[0];
  for (const n of nice) if (n <= grains / 5) best = n;
  return best;
}

// The paper's observation planes z_view = d/2, D/2, Ds/2, Ds (heights above the base).
export function zViews(summary) {
  const g = (summary && summary.geometry) || {};
  const d = g.grain_diameter;
  const D = 2 * g.orifice_radius;
  const Ds = 2 * g.silo_radius;
  if (![d, D, Ds].every(Number.isFinite)) return [];
  return [
    { label: 'z = d/2', h: d / 2, key: 'd2' },
    { label: 'z = D/2', h: D / 2, key: 'D2' },
    { label: 'z = Ds/2', h: Ds / 2, key: 'Ds2' },
    { label: 'z = Ds', h: Ds, key: 'Ds' },
  ];
}

export function gridZ0(summary) {
  const f = (summary && summary.fields) || {};
  if (Number.isFinite(f.z0)) return f.z0;
  const g = (summary && summary.geometry) || {};
  return Number.isFinite(g.base_z) ? g.base_z : 0;
}

// Height of the top of the binned grid (m); Infinity when not known yet.
export function gridTop(summary) {
  const f = (summary && summary.fields) || {};
  if (!Number.isFinite(f.nz) || !Number.isFinite(f.bin_size) || !(f.nz > 0)) return Infinity;
  return gridZ0(summary) + f.nz * f.bin_size;
}

let maxPointsKnown = true;
export async function series(jobId, names, maxPoints = 3000) {
  const params = { names: names.join(',') };
  if (maxPointsKnown) params.max_points = maxPoints;
  try {
    return await result(jobId, 'series', params);
  } catch (e) {
    if (maxPointsKnown && e instanceof ApiError && e.status === 400 &&
      JSON.stringify(e.problem).includes('max_points')) {
      maxPointsKnown = false;
      return result(jobId, 'series', { names: names.join(',') });
    }
    throw e;
  }
}

// When the plug was removed (s): the daemon's discharge_begin_time (the
// discharge stage's begin time), else the first sample of the discharge's
// flow; null before the discharge.
export function plugTime(flow) {
  if (!flow) return null;
  if (Number.isFinite(flow.discharge_begin_time)) return flow.discharge_begin_time;
  return flow.time && flow.time.length ? flow.time[0] : null;
}

// The series through pollResult: {changed, doc}, 304 while unchanged.
export function pollSeries(jobId, names, maxPoints = 3000) {
  return pollResult(jobId, 'series', { names: names.join(','), max_points: maxPoints });
}

export function notReady(e) {
  return e instanceof ApiError && e.status === 404;
}

// z_view planes for a figure: Fig. 5 (v_r) uses z = d where the others use d/2.
export function figurePlanes(summary, { radial = false } = {}) {
  const v = zViews(summary);
  if (radial && v.length) {
    const d = summary.geometry.grain_diameter;
    v[0] = { label: 'z = d', h: d, key: 'd' };
  }
  return v;
}

// Pairs [x, y] with [x, null] where y is missing or its bin held no grain
// (count 0): the line breaks there instead of drawing a zero.
export function gapPairs(xs, ys, counts = null, fx = (x) => x, fy = (y) => y) {
  const out = [];
  const n = Math.min(xs ? xs.length : 0, ys ? ys.length : 0);
  for (let i = 0; i < n; i++) {
    if (xs[i] === null) continue;
    const empty = ys[i] === null || !Number.isFinite(ys[i]) || (counts && !(counts[i] > 0));
    out.push([fx(xs[i]), empty ? null : fy(ys[i])]);
  }
  return out;
}

// The summary of a job's result, whichever shape the results document has:
// /results/summary, or /results holding it (a "summary" member, an OGC
// outputs map with the summary inline or as a link).
export async function summaryOf(jobId) {
  try {
    return await result(jobId, 'summary');
  } catch (e) {
    if (!(e instanceof ApiError) || e.status !== 404 || /not-ready/.test(e.type)) throw e;
    const doc = await get(`/jobs/${encodeURIComponent(jobId)}/results`);
    const s = doc && (doc.summary || (doc.outputs && doc.outputs.summary));
    if (s && s.packing) return s;
    if (s && s.href) return get(s.href);
    if (s && s.value && s.value.packing) return s.value;
    throw e;
  }
}

// The runs behind a list of job ids, a sweep's parent standing for its
// children: [{job, summary|null, error|null, w}], sorted by W.
export async function loadRuns(ids) {
  const jobs = [];
  const seen = new Set();
  for (const id of ids) {
    const job = await get(`/jobs/${encodeURIComponent(id)}`);
    const ch = (job.granary && job.granary.children) || [];
    const list = ch.length ? await Promise.all(ch.map((c) => get(`/jobs/${encodeURIComponent(typeof c === 'string' ? c : c.jobID)}`))) : [job];
    for (const j of list) if (!seen.has(j.jobID)) { seen.add(j.jobID); jobs.push(j); }
  }
  const runs = await Promise.all(jobs.map(async (job) => {
    try {
      return { job, summary: await summaryOf(job.jobID), error: null };
    } catch (e) {
      return { job, summary: null, error: e };
    }
  }));
  for (const r of runs) {
    const g = r.job.granary || {};
    r.w = Number.isFinite(g.overweight) ? g.overweight : wOf(r.summary);
  }
  runs.sort((a, b) => (a.w ?? -1) - (b.w ?? -1));
  return runs;
}

function wOf(summary) {
  const p = (summary && summary.packing) || {};
  const g = (summary && summary.geometry) || {};
  if (!Number.isFinite(g.silo_radius) || !Number.isFinite(p.bulk_density)) return null;
  if (!(p.piston_mass > 0)) return 0;
  return p.piston_mass / (2 * Math.PI * g.silo_radius ** 3 * p.bulk_density);
}

// Column height (m) of `grains` grains at the packing's solid fraction.
export function columnHeight(summary, grains) {
  const p = (summary && summary.packing) || {};
  const g = (summary && summary.geometry) || {};
  const d = g.grain_diameter;
  const R = g.silo_radius;
  const phi = p.solid_fraction;
  if (![d, R, phi, grains].every(Number.isFinite) || !(phi > 0) || !(R > 0)) return NaN;
  return grains * (Math.PI / 6) * d ** 3 / (phi * Math.PI * R * R);
}

// Runs `fn` over items with at most `limit` at a time (the daemon reads one
// HDF5 file per view).
export async function pool(items, limit, fn) {
  const out = new Array(items.length);
  let next = 0;
  const worker = async () => {
    while (next < items.length) {
      const i = next++;
      out[i] = await fn(items[i], i);
    }
  };
  await Promise.all(Array.from({ length: Math.min(limit, items.length) }, worker));
  return out;
}

// Pairs [x, y] of two arrays, skipping nulls.
export function pairs(xs, ys) {
  const out = [];
  const n = Math.min(xs ? xs.length : 0, ys ? ys.length : 0);
  for (let i = 0; i < n; i++) {
    if (xs[i] === null || ys[i] === null) continue;
    out.push([xs[i], ys[i]]);
  }
  return out;
}

// Rows for a CSV of line-chart series: series, x, y.
export function seriesCsv(option, xName, yName) {
  const rows = [];
  for (const s of (option && option.series) || []) for (const [x, y] of s.data) rows.push([s.name, x, y]);
  return { header: ['series', xName, yName], rows };
}

// Whether each run has a discharge to plot, and whether it ended early:
// sets r.flow0 (a short flow view, or null), r.discharged (its flow has
// samples: a run that failed before its discharge answers empty arrays and a
// null discharge_begin_time) and r.partial (it failed or was interrupted, so
// its curves are what it measured, drawn dashed). Runs without a summary are
// not discharged.
export async function markDischarges(runs) {
  await Promise.all(runs.map(async (r) => {
    r.flow0 = r.summary ? await result(r.job.jobID, 'flow', { max_points: 50 }).catch(() => null) : null;
    r.discharged = !!(r.flow0 && Array.isArray(r.flow0.time) && r.flow0.time.length > 0 && plugTime(r.flow0) !== null);
    const out = (r.summary && r.summary.outcome) || {};
    r.partial = r.job.status === 'failed' || r.job.status === 'dismissed' || out.status === 'failed' || out.status === 'interrupted';
  }));
  return runs;
}

// The engine's error of a run that ended early, or ''.
export function runError(r) {
  const g = (r.job && r.job.granary) || {};
  const out = (r.summary && r.summary.outcome) || {};
  return g.error || out.error || r.job.message || '';
}

// What the failed-runs banner says of a run (null when nothing is wrong).
export function runProblem(r) {
  const err = runError(r) || 'no message';
  if (!r.summary) return r.job.status === 'failed' ? `failed: ${err} — no results kept` : `no results: ${r.error ? r.error.message || r.error : 'none yet'}`;
  if (!r.discharged) return r.partial ? `failed before its discharge: ${err}` : 'no discharge measured yet';
  if (r.partial) return `${r.job.status === 'dismissed' ? 'interrupted' : 'failed'} during its discharge: ${err} — what it measured is drawn dashed`;
  return null;
}
