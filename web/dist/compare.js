// The compare page: several runs side by side (a sweep's children, or any
// jobs picked from the list): Q/Q_B against h, bottom pressure against t,
// the onset height h' against W on a log axis (paper Fig. 1b inset), and the
// profiles of one block at the four z_view planes, one curve per run (Fig. 3).
import { get, listJobs, result } from './api.js';
import { el, clear, num } from './util.js';
import { chartPanel, lineOption, heatmapOption, fieldRange } from './charts.js';
import { explain, jobLabel, overweightOf, badge, isRunning } from './jobs-common.js';
import { FIELD_NAMES, defaultBlockSize, zViews, gridZ0, gridTop, series, pairs, seriesCsv } from './views.js';

const PROFILE_KINDS = [
  ['vzs', 'v*_z(r) = v_z/v_z(0,0)', 'v*_z', 'vz', true],
  ['vz', 'v_z(r)', 'v_z (m/s)', 'vz', false],
  ['vr', 'v_r(r)', 'v_r (m/s)', 'vr', false],
];

export function mount(view, params) {
  let stopped = false;
  const ids = (params.get('jobs') || '').split(',').map((s) => s.trim()).filter(Boolean);
  const picker = el('div', { class: 'panel', id: 'compare-picker' });
  const info = el('div', { class: 'muted' });
  const flow = chartPanel('cmp-flow', 'Q/Q_B against column height h', {
    csv: () => seriesCsv(flow.chart && flow.chart.getOption(), 'h (m)', 'Q/Q_B'),
    note: 'Fig. 1a: one curve per run.' });
  const pressure = chartPanel('cmp-pressure', 'Bottom pressure against time', {
    csv: () => seriesCsv(pressure.chart && pressure.chart.getOption(), 't (s)', 'P (Pa)'),
    note: 'Fig. 1b.' });
  const onset = chartPanel('cmp-onset', 'Onset height h\' against overweight W', {
    csv: () => seriesCsv(onset.chart && onset.chart.getOption(), 'W/W_D', 'h\' (m)'),
    note: 'Fig. 1b inset: runs with a piston whose flow rose (log axis in W).' });
  const kindSel = el('select', { id: 'cmp-kind', onchange: () => drawProfiles() },
    ...PROFILE_KINDS.map(([v, t]) => el('option', { value: v }, t)));
  const blockInput = el('input', { id: 'cmp-block', type: 'text', value: '0', inputmode: 'numeric',
    style: 'width:8em', title: 'one block or several, comma-separated (up to 4)',
    onchange: () => { drawProfiles(); drawFields(); } });
  const sizeInput = el('input', { id: 'cmp-size', type: 'number', min: '1', step: '1', style: 'width:8em',
    onchange: () => { sizeInput.dataset.auto = '0'; drawProfiles(); drawFields(); } });
  const fieldSel = el('select', { id: 'cmp-field', onchange: () => drawFields() },
    ...FIELD_NAMES.map(([v, t]) => el('option', { value: v }, t)));
  const fieldsGrid = el('div', { class: 'grid four', id: 'cmp-fields' });
  let fieldPanels = [];
  const fieldsBox = el('section', { class: 'panel' },
    el('header', {}, el('h3', {}, 'Fields of the first chosen block, run by run')),
    el('p', { class: 'note' }, 'Fig. 2: the half silo of each run for the same block of grains remaining, on one colour scale; red lines: the z_view planes.'),
    el('div', { class: 'controls' }, el('label', {}, 'Field', fieldSel)),
    fieldsGrid);
  const profilesGrid = el('div', { class: 'grid four' });
  let profilePanels = [];
  const profilesBox = el('section', { class: 'panel' },
    el('header', {}, el('h3', {}, 'Profiles at the z_view planes, run by run')),
    el('p', { class: 'note' }, 'Fig. 3: one row per z_view, one column per block (the same number of grains remaining in every run), one curve per run.'),
    el('div', { class: 'controls' }, el('label', {}, 'Quantity', kindSel),
      el('label', {}, 'Blocks', blockInput), el('label', {}, 'Block size (grains)', sizeInput)),
    profilesGrid);

  view.append(el('h2', {}, 'Compare runs'), picker, info,
    el('div', { class: 'grid' }, flow.panel, pressure.panel, onset.panel), profilesBox, fieldsBox);

  let runs = []; // {job, summary, label}

  async function renderPicker() {
    clear(picker).append(el('header', {}, el('h3', {}, 'Runs')));
    try {
      const { jobs } = await listJobs({}, 200);
      const boxes = [];
      const list = el('div', { class: 'checks' });
      for (const j of jobs) {
        const c = el('input', { type: 'checkbox', value: j.jobID, checked: ids.includes(j.jobID) });
        boxes.push(c);
        list.append(el('label', {}, c, jobLabel(j), ' ', badge(j.status)));
      }
      picker.append(el('div', { class: 'controls' }, list),
        el('button', { type: 'button', id: 'cmp-apply', onclick: () => {
          const sel = boxes.filter((b) => b.checked).map((b) => b.value);
          location.hash = `#/compare?jobs=${sel.map(encodeURIComponent).join(',')}`;
        } }, 'Compare selected'));
    } catch (e) {
      picker.append(el('p', { class: 'errors' }, explain(e)));
    }
  }

  async function load() {
    if (!ids.length) { info.textContent = 'Pick runs above (or open a sweep\'s parent job).'; return; }
    info.textContent = 'Loading…';
    // A sweep's parent stands for its children.
    const expanded = [];
    for (const id of ids) {
      const job = await get(`/jobs/${encodeURIComponent(id)}`);
      const ch = (job.granary && job.granary.children) || [];
      if (ch.length) {
        for (const c of ch) {
          const cid = typeof c === 'string' ? c : c.jobID;
          expanded.push(await get(`/jobs/${encodeURIComponent(cid)}`));
        }
      } else {
        expanded.push(job);
      }
    }
    runs = [];
    for (const job of expanded) {
      try {
        const summary = await result(job.jobID, 'summary');
        runs.push({ job, summary, label: jobLabel(job, summary), w: weightOf(job, summary) });
      } catch (e) {
        runs.push({ job, summary: null, label: jobLabel(job), error: explain(e), w: weightOf(job, null) });
      }
    }
    runs.sort((a, b) => (a.w ?? -1) - (b.w ?? -1));
    const missing = runs.filter((r) => !r.summary);
    info.textContent = `${runs.length} run(s)` + (missing.length ? ` · no results yet: ${missing.map((r) => r.label).join(', ')}` : '');
    const ok = runs.filter((r) => r.summary);
    // The default block size waits for a known packing (unless the user chose one).
    if ((!sizeInput.value || sizeInput.dataset.auto === '1') && ok.length) {
      const n0 = ok[0].summary.packing && ok[0].summary.packing.grains;
      sizeInput.value = String(defaultBlockSize(n0));
      sizeInput.dataset.auto = Number.isFinite(n0) ? '0' : '1';
    }
    await Promise.all([drawFlow(ok), drawPressure(ok), drawOnset(ok), drawProfiles(), drawFields()]);
  }

  function weightOf(job, summary) {
    const g = job.granary || {};
    if (Number.isFinite(g.overweight)) return g.overweight;
    return summary ? overweightOf(summary) : null;
  }

  async function drawFlow(ok) {
    const docs = await Promise.all(ok.map((r) => result(r.job.jobID, 'flow').catch(() => null)));
    flow.set(lineOption({ xName: 'h (m)', yName: 'Q / Q_B', markLines: [{ yAxis: 1, name: 'Q_B' }],
      series: ok.map((r, i) => ({ name: r.label, data: docs[i] ? pairs(docs[i].height, docs[i].rate_over_beverloo) : [] })) }));
  }
  async function drawPressure(ok) {
    const docs = await Promise.all(ok.map((r) => series(r.job.jobID, ['bottom_pressure']).catch(() => null)));
    pressure.set(lineOption({ xName: 't (s)', yName: 'P (Pa)',
      series: ok.map((r, i) => ({ name: r.label, data: docs[i] ? pairs(docs[i].time, docs[i].bottom_pressure) : [] })) }));
  }
  function drawOnset(ok) {
    const data = ok.filter((r) => r.w > 0 && Number.isFinite(r.summary.derived && r.summary.derived.onset_height))
      .map((r) => [r.w, r.summary.derived.onset_height]);
    if (!data.length) { onset.setStatus('no forced run with a rising flow among these'); }
    onset.set(lineOption({ xName: 'W / W_D', yName: 'h\' (m)', xLog: true, legend: false,
      series: [{ name: 'h\'', data }] }));
    if (!data.length) onset.setStatus('no forced run with a rising flow among these');
  }

  function chosenBlocks() {
    const list = String(blockInput.value).split(/[\s,;]+/).filter(Boolean).map(Number)
      .filter((k) => Number.isInteger(k) && k >= 0);
    const uniq = [...new Set(list)].slice(0, 4);
    return uniq.length ? uniq : [0];
  }
  function blockSize() {
    return Math.max(1, Math.round(Number(sizeInput.value) || 10000));
  }

  async function drawProfiles() {
    const ok = runs.filter((r) => r.summary);
    if (!ok.length) return;
    const [kind, title, yName, name, scaled] = PROFILE_KINDS.find((k) => k[0] === kindSel.value);
    const views = zViews(ok[0].summary);
    const size = blockSize();
    const blocks = chosenBlocks();
    // Row-major: z_view i, block k -> panel i * nblocks + k; the first block's
    // panels keep the ids cmp-profile-<i>.
    profilePanels.forEach((p) => p.dispose());
    clear(profilesGrid);
    profilesGrid.style.gridTemplateColumns = blocks.length > 1 && window.innerWidth > 900
      ? `repeat(${blocks.length}, minmax(0, 1fr))` : '';
    profilePanels = [];
    views.forEach((v, i) => blocks.forEach((block, k) => {
      const p = chartPanel(`cmp-profile-${i}${k ? `-${k}` : ''}`, `${v.label} · block #${block}`, { height: 280,
        csv: () => seriesCsv(p.chart && p.chart.getOption(), 'r (m)', p.panel.dataset.y || 'value') });
      p.view = v;
      p.block = block;
      profilesGrid.append(p.panel);
      profilePanels.push(p);
    }));
    await Promise.all(profilePanels.map(async (panel) => {
      const v = panel.view;
      const block = panel.block;
      const missing = [];
      const inGrid = ok.filter((r) => gridZ0(r.summary) + v.h < gridTop(r.summary));
      if (!inGrid.length) {
        panel.dispose();
        panel.setStatus('above the binned grid of every run');
        return;
      }
      const docs = await Promise.all(ok.map((r) => (gridZ0(r.summary) + v.h >= gridTop(r.summary) ? null : result(r.job.jobID, 'profile', {
        name, z: gridZ0(r.summary) + v.h, block, size, scaled: scaled ? 'true' : undefined,
      }).catch((e) => { missing.push(`${r.label}: ${explain(e)}`); return null; }))));
      if (stopped) return;
      panel.set(lineOption({ xName: 'r (m)', yName,
        series: ok.map((r, j) => ({ name: r.label, data: docs[j] ? pairs(docs[j].r, docs[j].values) : [] })) }));
      Object.assign(panel.panel.dataset, { kind, y: yName, block: String(block), size: String(size), ready: '1' });
      panel.setStatus(missing.length ? `missing: ${missing.join('; ')}` : title, missing.length > 0);
    }));
  }

  async function drawFields() {
    const ok = runs.filter((r) => r.summary);
    if (!ok.length) return;
    const name = fieldSel.value;
    const block = chosenBlocks()[0];
    const size = blockSize();
    fieldPanels.forEach((p) => p.dispose());
    clear(fieldsGrid);
    fieldPanels = ok.map((r, i) => {
      const p = chartPanel(`cmp-field-${i}`, r.label, { height: 420,
        csv: () => p.doc && { header: ['z (m)', 'r (m)', `${p.doc.name} (${p.doc.unit})`, 'count'],
          rows: p.doc.z.flatMap((z, iz) => p.doc.r.map((rr, ir) => [z, rr, p.doc.values[iz][ir], p.doc.count[iz][ir]])) } });
      fieldsGrid.append(p.panel);
      return p;
    });
    const panels = fieldPanels;
    const docs = await Promise.all(ok.map((r, i) => result(r.job.jobID, 'field', { name, block, size })
      .catch((e) => { panels[i].setStatus(explain(e), true); return null; })));
    if (stopped || panels !== fieldPanels) return;
    const range = fieldRange(docs.filter(Boolean));
    docs.forEach((doc, i) => {
      if (!doc) return;
      const r = ok[i];
      const z0 = gridZ0(r.summary);
      const p = panels[i];
      p.doc = doc;
      p.setHeight(Math.max(360, Math.min(700, doc.nz * 4 + 90)));
      p.set(heatmapOption(doc, { range, compact: true,
        zLines: zViews(r.summary).map((v) => ({ z: z0 + v.h, label: v.label })) }));
      Object.assign(p.panel.dataset, { field: name, block: String(block), size: String(size), job: r.job.jobID, ready: '1' });
      p.setStatus(`block #${block}, ${doc.snapshots} snapshots`);
    });
  }

  // While any of the runs goes on, the page reloads their results.
  let timer = null;
  async function loop() {
    try {
      await load();
    } catch (e) {
      info.textContent = explain(e);
    }
    if (!stopped && runs.some((r) => isRunning(r.job))) timer = setTimeout(loop, 10000);
  }
  renderPicker();
  loop();
  return () => {
    stopped = true;
    clearTimeout(timer);
    [flow, pressure, onset, ...profilePanels, ...fieldPanels].forEach((p) => p.dispose());
  };
}
