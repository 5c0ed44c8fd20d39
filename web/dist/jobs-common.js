// Job presentation shared by the list, the run page and the compare page:
// status badge, progress bar, labels, a smoothed ETA, and the explanation of
// API errors.
import { el, num, duration } from './util.js';
import { sceneNameOf } from './scenes.js';

// The status filter of GET /jobs that leaves dismissed jobs out.
export const NOT_DISMISSED = 'accepted,running,successful,failed';

export function badge(status) {
  return el('span', { class: `badge ${status || ''}`, dataset: { status: status || '' } }, status || '?');
}

export function progressBar(job) {
  const p = Number.isFinite(job.progress) ? Math.max(0, Math.min(100, job.progress)) : 0;
  return el('div', { class: 'progress', title: `${p.toFixed(1)} %`, role: 'progressbar',
    'aria-valuenow': p.toFixed(0), 'aria-valuemin': '0', 'aria-valuemax': '100' },
  el('span', { style: `width:${p}%` }), el('em', {}, `${p.toFixed(0)} %`));
}

export function isRunning(job) {
  return !!job && (job.status === 'running' || job.status === 'accepted');
}

export function isSweepParent(job) {
  return !!job && job.processID === 'silo-sweep' && !(job.granary && job.granary.parent);
}

// "discharge (4/5)" while running; the outcome once the job has ended (the
// engine's last stage index is one past the last stage: "end (5/4)" means nothing).
export function stageText(job) {
  const g = job.granary || {};
  if (job.status === 'accepted') return 'queued';
  if (job.status === 'successful') return 'finished';
  if (job.status === 'failed') return g.stage && g.stage !== 'end' ? `failed in ${g.stage}` : 'failed';
  if (job.status === 'dismissed') return 'dismissed';
  if (!g.stage) return job.message || '';
  const ok = Number.isInteger(g.stage_index) && Number.isInteger(g.nstages) && g.nstages > 0 &&
    g.stage_index >= 0 && g.stage_index < g.nstages;
  return `${g.stage}${ok ? ` (${g.stage_index + 1}/${g.nstages})` : ''}`;
}

export function speedText(job) {
  const g = job.granary || {};
  if (job.status !== 'running' || !(g.particle_steps_per_s > 0)) return '–';
  return `${num(g.particle_steps_per_s, 3)} particle-steps/s`;
}

// The daemon's ETA is the run's wall time so far scaled by its weighted
// progress, so it jumps when a stage's weight was a poor guess. Shown: a value
// that counts down between reports and moves a fraction of the way to each new
// report, at most by a quarter of itself (plus 5 s) per report.
const etaState = new Map(); // jobID -> {eta, at, stage}
export function smoothEta(job, now = Date.now()) {
  const g = job.granary || {};
  const raw = Number.isFinite(g.eta_s) && g.eta_s >= 0 ? g.eta_s : null;
  if (job.status !== 'running' || raw === null) {
    if (job.status !== 'running') etaState.delete(job.jobID);
    return null;
  }
  const prev = etaState.get(job.jobID);
  let eta = raw;
  if (prev) {
    const pred = Math.max(0, prev.eta - (now - prev.at) / 1000);
    const target = pred + 0.3 * (raw - pred);
    const cap = 0.25 * pred + 5;
    eta = Math.max(0, Math.min(pred + cap, Math.max(pred - cap, target)));
  }
  etaState.set(job.jobID, { eta, at: now });
  return eta;
}

// Rounded so that it reads as an estimate.
export function etaText(job) {
  if (job.status === 'accepted') return 'queued';
  const eta = smoothEta(job);
  if (eta === null) return job.status === 'running' ? 'estimating…' : '–';
  if (eta < 60) return `≈ ${Math.max(1, Math.round(eta / 5) * 5)} s`;
  if (eta < 3600) return `≈ ${Math.round(eta / 60)} min`;
  return `≈ ${duration(Math.round(eta / 300) * 300)}`;
}

export function wText(w) {
  if (!Number.isFinite(w)) return '';
  return w > 0 ? `W = ${num(w, 3)} W_D` : 'free (W = 0)';
}

// "web-sweep · W = 20 W_D (1a2b3c4d)": a run's short label.
export function jobLabel(job, summary) {
  const g = (job && job.granary) || {};
  let w = Number.isFinite(g.overweight) ? g.overweight : null;
  if (w === null && summary) w = overweightOf(summary);
  const id = job ? job.jobID.slice(0, 8) : '';
  const name = sceneNameOf(job);
  const parts = [];
  if (name) parts.push(name);
  if (w !== null) parts.push(w > 0 ? `W = ${num(w, 3)} W_D` : 'free');
  if (!parts.length) parts.push(job && job.processID ? job.processID : 'run');
  return `${parts.join(' · ')} (${id})`;
}

// Shorter, for legends: "free", "W = 20 W_D" (the id only when nothing else tells runs apart).
export function curveLabel(job, summary) {
  const g = (job && job.granary) || {};
  let w = Number.isFinite(g.overweight) ? g.overweight : null;
  if (w === null && summary) w = overweightOf(summary);
  if (w === null) return jobLabel(job, summary);
  return w > 0 ? `W = ${num(w, 3)} W_D` : 'free';
}

// W / W_D from a summary: W_D = 2 pi Rs^3 rho_b (the paper's unit of overweight).
export function overweightOf(summary) {
  const p = (summary && summary.packing) || {};
  const g = (summary && summary.geometry) || {};
  if (!Number.isFinite(g.silo_radius) || !Number.isFinite(p.bulk_density)) return null;
  if (!Number.isFinite(p.piston_mass) || p.piston_mass <= 0) return Number.isFinite(p.bulk_density) ? 0 : null;
  const wd = 2 * Math.PI * g.silo_radius ** 3 * p.bulk_density;
  return wd > 0 ? p.piston_mass / wd : null;
}

export function explain(err) {
  if (!err) return '';
  if (err.status === 0 && err.problem && err.problem.unreachable) return err.message;
  if (err.status === 401) return 'This daemon needs a bearer token: set it with the Token button.';
  if (err instanceof TypeError && /fetch/i.test(err.message)) return 'The daemon is not answering; retrying…';
  const errors = err.errors && err.errors.length
    ? ` (${err.errors.map((e) => `${e.pointer}: ${e.detail}`).join('; ')})` : '';
  return `${err.message || err}${errors}`;
}
