// The job list: live status, stage, progress and ETA of every job, refreshed
// every two seconds; dismiss; pick jobs to compare.
import { listJobs, del } from './api.js';
import { el, clear, when, num } from './util.js';
import { badge, progressBar, stageText, etaText, explain } from './jobs-common.js';

const REFRESH_MS = 2000;

export function mount(view, params) {
  const selected = new Set();
  const status = el('select', { 'aria-label': 'status filter', onchange: refresh },
    ...['', 'running', 'accepted', 'successful', 'failed', 'dismissed']
      .map((s) => el('option', { value: s, selected: s === (params.get('status') || '') }, s || 'all')));
  const compareBtn = el('button', { type: 'button', disabled: true, onclick: () => {
    location.hash = `#/compare?jobs=${[...selected].join(',')}`;
  } }, 'Compare selected');
  const info = el('span', { class: 'muted' });
  const body = el('tbody');
  const table = el('table', { id: 'job-table' },
    el('thead', {}, el('tr', {},
      el('th', {}, ''), el('th', {}, 'Job'), el('th', {}, 'Status'), el('th', {}, 'Stage'),
      el('th', {}, 'Progress'), el('th', {}, 'ETA'), el('th', { class: 'hide-narrow' }, 'Grains in silo'),
      el('th', { class: 'hide-narrow' }, 'Created'), el('th', {}, ''))),
    body);
  view.append(
    el('h2', {}, 'Jobs'),
    el('div', { class: 'controls' }, el('label', {}, 'Status', status), compareBtn,
      el('a', { href: '#/submit' }, 'Submit a run…'), info),
    el('div', { class: 'panel table-wrap' }, table));

  let timer = null;
  let stopped = false;
  async function refresh() {
    clearTimeout(timer);
    try {
      const filter = status.value ? { status: status.value } : {};
      const { jobs, numberMatched } = await listJobs(filter);
      render(jobs);
      info.textContent = `${numberMatched} job(s) · refreshed ${new Date().toLocaleTimeString()}`;
      info.classList.remove('error');
    } catch (e) {
      info.textContent = explain(e);
    }
    if (!stopped) timer = setTimeout(refresh, REFRESH_MS);
  }
  function render(jobs) {
    clear(body);
    if (!jobs.length) {
      body.append(el('tr', {}, el('td', { colspan: 9, class: 'muted' }, 'No jobs yet.')));
    }
    for (const job of jobs) {
      const g = job.granary || {};
      const check = el('input', { type: 'checkbox', 'aria-label': `select ${job.jobID}`,
        checked: selected.has(job.jobID), onchange: () => {
          if (check.checked) selected.add(job.jobID); else selected.delete(job.jobID);
          compareBtn.disabled = selected.size === 0;
        } });
      const canDismiss = job.status === 'running' || job.status === 'accepted';
      const kind = g.parent ? `child of ${g.parent.slice(0, 8)}` : job.processID;
      const w = Number.isFinite(g.overweight) ? ` · W = ${num(g.overweight, 3)} W_D` : '';
      body.append(el('tr', { dataset: { job: job.jobID, status: job.status } },
        el('td', {}, check),
        el('td', {}, el('a', { href: `#/run/${encodeURIComponent(job.jobID)}` }, job.jobID.slice(0, 12)),
          el('div', { class: 'muted' }, `${kind || ''}${w}`)),
        el('td', {}, badge(job.status), g.error ? el('div', { class: 'muted' }, g.error) : null),
        el('td', {}, stageText(job)),
        el('td', {}, progressBar(job)),
        el('td', {}, etaText(job)),
        el('td', { class: 'hide-narrow' }, Number.isFinite(g.grains_in_silo) ? String(g.grains_in_silo) : '–'),
        el('td', { class: 'hide-narrow' }, when(job.created)),
        el('td', {}, canDismiss ? el('button', { type: 'button', class: 'small', onclick: async () => {
          if (!confirm(`Dismiss job ${job.jobID}?`)) return;
          try { await del(`/jobs/${encodeURIComponent(job.jobID)}`); } catch (e) { alert(explain(e)); }
          refresh();
        } }, 'Dismiss') : null)));
    }
  }
  refresh();
  return () => { stopped = true; clearTimeout(timer); };
}
