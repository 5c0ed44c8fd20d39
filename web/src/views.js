// Fetching result views for the plots: block size choice, z_view heights,
// and a series request that falls back when a daemon does not know
// max_points. Shared by the run page and the compare page.
import { result, ApiError } from './api.js';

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
    { label: 'z = d/2', h: d / 2 },
    { label: 'z = D/2', h: D / 2 },
    { label: 'z = Ds/2', h: Ds / 2 },
    { label: 'z = Ds', h: Ds },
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

export function notReady(e) {
  return e instanceof ApiError && e.status === 404;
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
