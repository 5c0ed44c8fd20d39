// The job list: status, stage, progress and ETA of every job, polled every
// two seconds with the list's ETag (304: nothing to do) and updated in place: a
// row is rewritten only when its job changed (its statusInfo differs), so
// focus, ticks and scroll stay. Dismissed jobs are left out by the daemon
// (a status list without them) unless asked for; pick jobs to compare or to
// draw the paper's figures.
import { poll, del } from './api.js';
import { el, when, num } from './util.js';
import { badge, progressBar, stageText, etaText, explain, isRunning, isSweepParent, NOT_DISMISSED } from './jobs-common.js';
import { sceneNameOf } from './scenes.js';
import { figureHref } from './figures.js';

const REFRESH_MS = 2000;
const SHOW_KEY = 'granary.showDismissed';
const MAX_ROWS = 200;

export function mount(view, params) {
  const selected = new Set();
  const status = el('select', { 'aria-label': 'status filter', id: 'job-filter', onchange: () => refresh() },
    ...['', 'running', 'accepted', 'successful', 'failed', 'dismissed']
      .map((s) => el('option', { value: s, selected: s === (params.get('status') || '') }, s || 'all')));
  const showDismissed = el('input', { type: 'checkbox', id: 'show-dismissed',
    checked: localStorage.getItem(SHOW_KEY) === '1',
    onchange: () => { localStorage.setItem(SHOW_KEY, showDismissed.checked ? '1' : '0'); refresh(); } });
  const compareBtn = el('button', { type: 'button', id: 'compare-selected', disabled: true, onclick: () => {
    location.hash = `#/compare?jobs=${[...selected].join(',')}`;
  } }, 'Compare selected');
  const figBtn = el('button', { type: 'button', id: 'figures-selected', disabled: true, onclick: () => {
    location.hash = figureHref('1a', [...selected]);
  } }, 'Paper figures');
  const info = el('span', { class: 'muted', id: 'jobs-info', role: 'status' });
  const body = el('tbody');
  const table = el('table', { id: 'job-table' },
    el('thead', {}, el('tr', {},
      el('th', {}, el('span', { class: 'skip' }, 'select')), el('th', {}, 'Run'), el('th', {}, 'Status'),
      el('th', {}, 'Progress · ETA'), el('th', { class: 'hide-narrow' }, 'Grains in silo'),
      el('th', { class: 'hide-narrow' }, 'Created'), el('th', {}, el('span', { class: 'skip' }, 'actions')))),
    body);
  const empty = el('tr', {}, el('td', { colspan: 7, class: 'muted' }, 'No jobs yet.'));
  view.append(
    el('h2', {}, 'Jobs'),
    el('div', { class: 'controls' }, el('label', {}, 'Status', status),
      el('label', { class: 'inline' }, el('span', {}, ''), el('span', {}, showDismissed, ' show dismissed')),
      compareBtn, figBtn, el('a', { href: '#/submit' }, 'Submit a run…'), info),
    el('div', { class: 'panel table-wrap' }, table));

  const rows = new Map(); // jobID -> {tr, sig, parts}
  let timer = null;
  let stopped = false;
  let rendered = false; // this page drew the list (a 304 answers a poll of an earlier visit too)
  async function refresh() {
    clearTimeout(timer);
    try {
      const q = new URLSearchParams({ limit: String(MAX_ROWS) });
      const filter = status.value || (showDismissed.checked ? '' : NOT_DISMISSED);
      if (filter) q.set('status', filter);
      const { changed, doc } = await poll(`/jobs?${q}`);
      const jobs = doc.jobs || [];
      if (changed || !rendered) { render(jobs); rendered = true; }
      const more = Number.isFinite(doc.numberMatched) && doc.numberMatched > jobs.length ? ` of ${doc.numberMatched}` : '';
      info.textContent = `${jobs.length}${more} job(s)${filter === NOT_DISMISSED ? ' (dismissed hidden)' : ''} · ${new Date().toLocaleTimeString()}`;
      info.classList.remove('error');
    } catch (e) {
      info.textContent = explain(e);
      info.classList.add('error');
    }
    if (!stopped) timer = setTimeout(refresh, REFRESH_MS);
  }

  function makeRow(job) {
    const id = job.jobID;
    const check = el('input', { type: 'checkbox', 'aria-label': `select ${id}`, onchange: () => {
      if (check.checked) selected.add(id); else selected.delete(id);
      compareBtn.disabled = selected.size === 0;
      figBtn.disabled = selected.size === 0;
    } });
    const link = el('a', { href: `#/run/${encodeURIComponent(id)}`, class: 'job-name' });
    const sub = el('div', { class: 'job-sub' });
    const statusCell = el('td');
    const progressCell = el('td', { class: 'progress-cell' });
    const grainsCell = el('td', { class: 'hide-narrow' });
    const createdCell = el('td', { class: 'hide-narrow' });
    const dismiss = el('button', { type: 'button', class: 'small', 'aria-label': `dismiss ${id}`, title: 'Dismiss (stop and delete its files)',
      onclick: async () => {
        if (!confirm(`Dismiss job ${id}?`)) return;
        try { await del(`/jobs/${encodeURIComponent(id)}`); } catch (e) { alert(explain(e)); }
        refresh();
      } }, 'Dismiss');
    const tr = el('tr', { dataset: { job: id } },
      el('td', {}, check), el('td', {}, link, sub), statusCell, progressCell, grainsCell, createdCell, el('td', {}, dismiss));
    return { tr, sig: '', check, link, sub, statusCell, progressCell, grainsCell, createdCell, dismiss };
  }

  function update(r, job) {
    const g = job.granary || {};
    const name = sceneNameOf(job);
    const w = Number.isFinite(g.overweight) ? (g.overweight > 0 ? `W = ${num(g.overweight, 3)} W_D` : 'free') : '';
    r.tr.dataset.status = job.status;
    r.link.textContent = [name || (isSweepParent(job) ? 'sweep' : g.parent ? '' : job.processID), w].filter(Boolean).join(' · ') || job.jobID.slice(0, 8);
    const kind = g.parent ? `child of ${g.parent.slice(0, 8)}` : isSweepParent(job)
      ? `sweep of ${(g.children || []).length} run(s)` : job.processID;
    r.sub.textContent = `${job.jobID.slice(0, 8)} · ${kind}`;
    r.statusCell.replaceChildren(badge(job.status), el('div', { class: 'job-sub' }, stageText(job)),
      g.error ? el('div', { class: 'job-sub error hide-narrow', title: g.error }, g.error.length > 90 ? `${g.error.slice(0, 90)}…` : g.error) : '');
    r.progressCell.replaceChildren(progressBar(job), el('div', { class: 'eta' }, isRunning(job) ? `ETA ${etaText(job)}` : ''));
    r.grainsCell.textContent = job.status !== 'accepted' && Number.isFinite(g.grains_in_silo) && g.grains > 0 ? String(g.grains_in_silo) : '–';
    r.createdCell.textContent = when(job.created);
    r.dismiss.hidden = !isRunning(job);
  }

  function render(jobs) {
    if (!jobs.length) { body.replaceChildren(empty); rows.clear(); return; }
    if (empty.parentNode) empty.remove();
    const keep = new Set(jobs.map((j) => j.jobID));
    for (const [id, r] of rows) if (!keep.has(id)) { r.tr.remove(); rows.delete(id); selected.delete(id); }
    jobs.forEach((job, i) => {
      let r = rows.get(job.jobID);
      if (!r) { r = makeRow(job); rows.set(job.jobID, r); }
      // the whole statusInfo: anything the daemon changed (its `updated` time,
      // the live numbers) rewrites the row's text, nothing else does
      const sig = JSON.stringify(job);
      if (sig !== r.sig) { update(r, job); r.sig = sig; }
      if (body.children[i] !== r.tr) body.insertBefore(r.tr, body.children[i] || null);
    });
    compareBtn.disabled = selected.size === 0;
    figBtn.disabled = selected.size === 0;
  }
  refresh();
  return () => { stopped = true; clearTimeout(timer); };
}
