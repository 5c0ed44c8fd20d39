// Job presentation shared by the list, the run page and the compare page:
// status badge, progress bar, labels, and the explanation of API errors.
import { el, num, duration } from './util.js';

export function badge(status) {
  return el('span', { class: `badge ${status || ''}`, dataset: { status: status || '' } }, status || '?');
}

export function progressBar(job) {
  const p = Number.isFinite(job.progress) ? Math.max(0, Math.min(100, job.progress)) : 0;
  return el('div', { class: 'progress', title: `${p.toFixed(1)} %` },
    el('span', { style: `width:${p}%` }), el('em', {}, `${p.toFixed(0)} %`));
}

export function stageText(job) {
  const g = job.granary || {};
  if (!g.stage) return job.message || '';
  const idx = Number.isInteger(g.stage_index) && Number.isInteger(g.nstages)
    ? ` (${g.stage_index + 1}/${g.nstages})` : '';
  return `${g.stage}${idx}`;
}

export function etaText(job) {
  const g = job.granary || {};
  return job.status === 'running' ? duration(g.eta_s) : '–';
}

// "W = 20 W_D", "free" or the process id: a run's short label.
export function jobLabel(job, summary) {
  const g = (job && job.granary) || {};
  let w = Number.isFinite(g.overweight) ? g.overweight : null;
  if (w === null && summary) w = overweightOf(summary);
  const id = job ? job.jobID.slice(0, 8) : '';
  if (w === null) return `${id} ${job && job.processID ? job.processID : ''}`.trim();
  return w > 0 ? `W = ${num(w, 3)} W_D (${id})` : `free (${id})`;
}

// W / W_D from a summary: W_D = 2 pi Rs^3 rho_b (the paper's unit of overweight).
export function overweightOf(summary) {
  const p = (summary && summary.packing) || {};
  const g = (summary && summary.geometry) || {};
  if (!Number.isFinite(p.piston_mass) || !Number.isFinite(g.silo_radius) ||
    !Number.isFinite(p.bulk_density)) return null;
  const wd = 2 * Math.PI * g.silo_radius ** 3 * p.bulk_density;
  return wd > 0 ? p.piston_mass / wd : null;
}

export function explain(err) {
  if (!err) return '';
  if (err.status === 401) return 'This daemon needs a bearer token: set it with the Token button.';
  const errors = err.errors && err.errors.length
    ? ` (${err.errors.map((e) => `${e.pointer}: ${e.detail}`).join('; ')})` : '';
  return `${err.message || err}${errors}`;
}

export function isRunning(job) {
  return job && (job.status === 'running' || job.status === 'accepted');
}
