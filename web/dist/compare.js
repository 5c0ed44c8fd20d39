// The compare page: several runs side by side (a sweep's children, or any
// jobs picked from the list): Q/Q_B against h/Ds, bottom pressure against t,
// the onset height h' against W on a log axis (paper Fig. 1b inset), profiles
// at the four z_view for up to four blocks (one curve per run: Fig. 3), and
// each run's field map of the same block on one colour scale (Fig. 2).
// While any run goes on, each is polled with its ETag and the plots are
// updated in place (the zoom stays) only when one of them changed.
import { listJobs, result, poll } from './api.js';
import { el, clear, num } from './util.js';
import { chartPanel, lineOption, fieldMapsOption, fieldRange } from './charts.js';
import { explain, jobLabel, curveLabel, badge, isRunning, NOT_DISMISSED } from './jobs-common.js';
import { FIELD_NAMES, defaultBlockSize, zViews, gridZ0, gridTop, series, gapPairs, seriesCsv, loadRuns, markDischarges, runProblem } from './views.js';
import { figureHref } from './figures.js';

const POLL_MS = 5000;
const PROFILE_KINDS = [
  ['vzs', 'v*_z(r) = v_z/v_z(0,0)', 'v*_z', 'vz', true, 1],
  ['vz', 'v_z(r)', 'v_z (m/s)', 'vz', false, 1],
  ['vr', '−v_r(r), inward radial speed', '−v_r (m/s)', 'vr', false, -1],
];
const SHOW_KEY = 'granary.showDismissed';

export function mount(view, params) {
  let stopped = false;
  const ids = (params.get('jobs') || '').split(',').map((s) => s.trim()).filter(Boolean);
  const picker = el('div', { class: 'panel', id: 'compare-picker' });
  const info = el('div', { class: 'muted', id: 'cmp-info', role: 'status' });
  const warn = el('div', { class: 'errors', id: 'cmp-warn', role: 'alert' });
  // the runs drawn: those with a discharge (one that failed before it is
  // listed under the banner instead)
  const usable = () => runs.filter((r) => r.summary && r.discharged);
  const names = () => usable().map((r) => jobLabel(r.job, r.summary)).join('; ');
  const stem = (what) => () => `compare_${what}_${usable().map((r) => (r.w > 0 ? `W${num(r.w, 3)}` : r.w === 0 ? 'free' : r.job.jobID.slice(0, 8))).join('-')}`;
  const meta = (title, what, lines = () => []) => () => ({ title: typeof title === 'function' ? title() : title, lines: [`runs: ${names()}`, ...lines()], stem: stem(what)() });
  const flow = chartPanel('cmp-flow', 'Q/Q_B against column height h/Ds', {
    csv: () => seriesCsv(flow.chart && flow.chart.getOption(), 'h/Ds', 'Q/Q_B'), meta: meta('Q/Q_B against h/Ds', 'flow'),
    note: 'Fig. 1a: one curve per run.' });
  const pressure = chartPanel('cmp-pressure', 'Bottom pressure against time', {
    csv: () => seriesCsv(pressure.chart && pressure.chart.getOption(), 't (s)', 'P (Pa)'), meta: meta('Bottom pressure against time', 'pressure'),
    note: 'Fig. 1b (the figure page counts t from each run\'s plug removal).' });
  const onset = chartPanel('cmp-onset', 'Onset height h\' against overweight W', {
    csv: () => seriesCsv(onset.chart && onset.chart.getOption(), 'W/W_D', 'h\' (m)'), meta: meta('h\' against W', 'onset'),
    note: 'Fig. 1b inset: runs with a piston whose flow rose (log axis in W).' });
  const kindSel = el('select', { id: 'cmp-kind', onchange: () => drawProfiles() },
    ...PROFILE_KINDS.map(([v, t]) => el('option', { value: v }, t)));
  const blockInput = el('input', { id: 'cmp-block', type: 'text', value: params.get('blocks') || '', inputmode: 'numeric',
    style: 'width:8em', title: 'one block or several, comma-separated (up to 4)',
    onchange: () => { blockInput.dataset.user = '1'; drawProfiles(); drawFields(); } });
  const sizeInput = el('input', { id: 'cmp-size', type: 'number', min: '1', step: '1', style: 'width:8em',
    onchange: () => { sizeInput.dataset.auto = '0'; refreshBlocks().then(() => { drawProfiles(); drawFields(); }); } });
  const fieldSel = el('select', { id: 'cmp-field', onchange: () => drawFields() },
    ...FIELD_NAMES.map(([v, t]) => el('option', { value: v }, t)));
  let fieldDocs = [];
  const fields = chartPanel('cmp-fields', 'Fields of the first chosen block, run by run', { height: 480,
    csv: () => ({ header: ['run', 'z (m)', 'r (m)', 'value', 'count'],
      rows: fieldDocs.flatMap(({ r, doc }) => (doc ? doc.z.flatMap((z, iz) => doc.r.map((rr, ir) => [r.label, z, rr, doc.count[iz][ir] > 0 ? doc.values[iz][ir] : null, doc.count[iz][ir]])) : [])) }),
    meta: meta('Fields run by run', 'field', () => [`${fieldSel.value}, block #${chosenBlocks()[0]} of ${blockSize()} grains`]),
    note: 'Fig. 2: the half silo of each run for the same block of grains remaining, true aspect, one colour scale; red lines: the z_view planes.' });
  fields.panel.querySelector('header').after(el('div', { class: 'controls' }, el('label', {}, 'Field', fieldSel)));
  const profilesGrid = el('div', { class: 'grid four' });
  let profilePanels = [];
  const profilesBox = el('section', { class: 'panel' },
    el('header', {}, el('h3', {}, 'Profiles at the z_view planes, run by run')),
    el('p', { class: 'note' }, 'Fig. 3: one row per z_view, one column per block (the same number of grains remaining in every run), one curve per run. Gaps: bins without grains.'),
    el('div', { class: 'controls' }, el('label', {}, 'Quantity', kindSel),
      el('label', {}, 'Blocks', blockInput), el('label', {}, 'Block size (grains)', sizeInput)),
    profilesGrid);
  const figLinks = el('div', { class: 'controls', id: 'cmp-figures' });

  view.append(el('h2', {}, 'Compare runs'), picker, info, warn, figLinks,
    el('div', { class: 'grid' }, flow.panel, pressure.panel, onset.panel), profilesBox, fields.panel);

  let runs = []; // {job, summary, label, w}
  let blockList = []; // the first run's blocks

  async function renderPicker() {
    const show = el('input', { type: 'checkbox', id: 'cmp-show-dismissed', checked: localStorage.getItem(SHOW_KEY) === '1',
      onchange: () => { localStorage.setItem(SHOW_KEY, show.checked ? '1' : '0'); renderPicker(); } });
    clear(picker).append(el('header', {}, el('h3', {}, 'Runs'), el('span', { class: 'spacer' }),
      el('label', { class: 'muted' }, show, ' show dismissed')));
    try {
      const { jobs } = await listJobs(show.checked ? {} : { status: NOT_DISMISSED }, 200);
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
    runs = await markDischarges(await loadRuns(ids));
    for (const r of runs) r.label = `${curveLabel(r.job, r.summary)}${r.partial ? ' (failed)' : ''}`;
    info.textContent = `${runs.length} run(s)`;
    clear(warn);
    for (const r of runs) {
      const why = runProblem(r);
      if (why) warn.append(el('div', { 'data-job': r.job.jobID }, `${jobLabel(r.job, r.summary)} ${why}`));
    }
    clear(figLinks).append('Paper figures for these runs: ',
      ...[['1a', 'Fig. 1a'], ['1b', 'Fig. 1b'], ['2', 'Fig. 2'], ['3', 'Fig. 3'], ['4', 'Fig. 4'], ['5', 'Fig. 5']]
        .map(([f, t]) => el('a', { href: figureHref(f, ids) }, t)));
    const ok = usable();
    if ((!sizeInput.value || sizeInput.dataset.auto === '1') && ok.length) {
      const n0 = ok[0].summary.packing && ok[0].summary.packing.grains;
      sizeInput.value = String(defaultBlockSize(n0));
      sizeInput.dataset.auto = Number.isFinite(n0) ? '0' : '1';
    }
    await refreshBlocks();
    await Promise.all([drawFlow(ok), drawPressure(ok), drawOnset(ok), drawProfiles(), drawFields()]);
  }

  async function refreshBlocks() {
    const ok = usable();
    await Promise.all(ok.map(async (r) => {
      try {
        r.blocks = ((await result(r.job.jobID, 'blocks', { size: blockSize() })).blocks || []).filter((b) => b.snapshots > 0);
      } catch (e) { r.blocks = []; }
    }));
    blockList = ok.length ? ok[0].blocks : [];
    if (!blockInput.dataset.user && blockList.length) {
      // the default: four blocks spread over the discharge of every run
      const common = blockList.filter((b) => ok.every((r) => r.blocks.some((x) => x.index === b.index)));
      const list = common.length ? common : blockList;
      const n = list.length;
      const picks = n <= 4 ? list : [0.08, 0.4, 0.7, 0.92].map((f) => list[Math.round(f * (n - 1))]);
      blockInput.value = [...new Set(picks.map((b) => b.index))].join(', ');
    }
  }

  async function drawFlow(ok) {
    const docs = await Promise.all(ok.map((r) => result(r.job.jobID, 'flow').catch(() => null)));
    flow.set(lineOption({ xName: 'h / Ds', yName: 'Q / Q_B', markLines: [{ yAxis: 1, name: 'Q = Q_B' }],
      series: ok.map((r, i) => ({ name: r.label, data: docs[i] ? gapPairs(docs[i].height, docs[i].rate_over_beverloo, null, (h) => h / (2 * r.summary.geometry.silo_radius)) : [], dashed: r.partial })) }));
  }
  async function drawPressure(ok) {
    const docs = await Promise.all(ok.map((r) => series(r.job.jobID, ['bottom_pressure']).catch(() => null)));
    pressure.set(lineOption({ xName: 't (s)', yName: 'P (Pa)',
      series: ok.map((r, i) => ({ name: r.label, data: docs[i] ? gapPairs(docs[i].time, docs[i].bottom_pressure) : [], dashed: r.partial })) }));
  }
  function drawOnset(ok) {
    const data = ok.filter((r) => r.w > 0 && Number.isFinite(r.summary.derived && r.summary.derived.onset_height))
      .map((r) => [r.w, r.summary.derived.onset_height]).sort((a, b) => a[0] - b[0]);
    onset.set(lineOption({ xName: 'W / W_D', yName: 'h\' (m)', xLog: true, legend: false,
      series: [{ name: 'h\'', data }] }));
    const none = ok.filter((r) => r.w > 0 && !Number.isFinite(r.summary.derived && r.summary.derived.onset_height));
    if (!data.length) onset.setStatus('no forced run with a rising flow among these');
    else if (none.length) onset.setStatus(`no rise measured: ${none.map((r) => r.label).join(', ')}`);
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
  const hLabel = (k) => {
    const b = blockList.find((x) => x.index === k);
    const ref = usable()[0];
    return b && Number.isFinite(b.height) && ref ? `h/Ds ≈ ${num(b.height / (2 * ref.summary.geometry.silo_radius), 3)}` : `block #${k}`;
  };

  let profileShape = '';
  async function drawProfiles() {
    const ok = usable();
    if (!ok.length) return;
    const [kind, title, yName, name, scaled, sign] = PROFILE_KINDS.find((k) => k[0] === kindSel.value);
    const views = zViews(ok[0].summary);
    const size = blockSize();
    const blocks = chosenBlocks();
    // Row-major: z_view i, block k -> panel i * nblocks + k; the first block's
    // panels keep the ids cmp-profile-<i>. Rebuilt only when the grid changes.
    const shape = `${views.length}:${blocks.join(',')}`;
    if (shape !== profileShape) {
      profileShape = shape;
      profilePanels.forEach((p) => p.dispose());
      clear(profilesGrid);
      profilesGrid.style.gridTemplateColumns = blocks.length > 1 && window.innerWidth > 900
        ? `repeat(${blocks.length}, minmax(0, 1fr))` : '';
      profilePanels = [];
      views.forEach((v, i) => blocks.forEach((block, k) => {
        const p = chartPanel(`cmp-profile-${i}${k ? `-${k}` : ''}`, `${v.label} · ${hLabel(block)}`, { height: 280,
          csv: () => seriesCsv(p.chart && p.chart.getOption(), 'r/R', p.panel.dataset.y || 'value'),
          meta: meta(() => `${p.panel.dataset.title || 'profile'} at ${p.heading.textContent}`, `${kind}_${v.key}_block${block}`,
            () => [`plane ${v.label}; block #${block} of ${size} grains`]) });
        p.view = v;
        p.block = block;
        profilesGrid.append(p.panel);
        profilePanels.push(p);
      }));
    }
    await Promise.all(profilePanels.map(async (panel) => {
      const v = panel.view;
      const block = panel.block;
      panel.heading.textContent = `${name === 'vr' && v.key === 'd2' ? 'z = d' : v.label} · ${hLabel(block)}`;
      const h = name === 'vr' && v.key === 'd2' ? ok[0].summary.geometry.grain_diameter : v.h;
      const missing = [];
      const inGrid = ok.filter((r) => gridZ0(r.summary) + h < gridTop(r.summary));
      if (!inGrid.length) {
        panel.dispose();
        panel.setHeight(0);
        panel.setStatus('above the binned grid of every run');
        return;
      }
      panel.setHeight(280);
      const docs = await Promise.all(ok.map((r) => {
        if (gridZ0(r.summary) + h >= gridTop(r.summary)) return null;
        if (r.blocks && !r.blocks.some((b) => b.index === block)) { missing.push(`${r.label}: not reached`); return null; }
        return result(r.job.jobID, 'profile', { name, z: gridZ0(r.summary) + h, block, size, scaled: scaled ? 'true' : undefined })
          .catch((e) => { missing.push(`${r.label}: ${explain(e)}`); return null; });
      }));
      if (stopped) return;
      panel.set(lineOption({ xName: 'r / R', yName, xMin: 0, xMax: 1,
        series: ok.map((r, j) => ({ name: r.label, data: docs[j] ? gapPairs(docs[j].r, docs[j].values, docs[j].count, (x) => x / r.summary.geometry.silo_radius, (y) => sign * y) : [], dashed: r.partial })) }));
      Object.assign(panel.panel.dataset, { kind, y: yName, title, block: String(block), size: String(size), ready: '1' });
      panel.setStatus(missing.length ? `missing: ${missing.join('; ')}` : title, missing.length > 0);
    }));
  }

  async function drawFields() {
    const ok = usable();
    if (!ok.length) return;
    const name = fieldSel.value;
    const block = chosenBlocks()[0];
    const size = blockSize();
    const docs = await Promise.all(ok.map((r) => (r.blocks && !r.blocks.some((b) => b.index === block) ? null
      : result(r.job.jobID, 'field', { name, block, size }).catch(() => null))));
    if (stopped) return;
    fieldDocs = ok.map((r, i) => ({ r, doc: docs[i] }));
    const ref = ok[0].summary;
    const z0 = gridZ0(ref);
    const range = fieldRange(docs);
    fields.render((w) => fieldMapsOption({ panels: ok.map((r, i) => ({ doc: docs[i], title: r.label, empty: 'not reached' })),
      width: w, maxHeight: 700, units: 'paper', name, label: (FIELD_NAMES.find((f) => f[0] === name) || [0, name])[1].replace(/ \(.*\)$/, ''),
      unit: (docs.find(Boolean) || {}).unit || '', range, cols: w < 600 ? 2 : null,
      geometry: { R: ref.geometry.silo_radius, Ds: 2 * ref.geometry.silo_radius, z0 },
      zLines: zViews(ref).map((v) => ({ z: z0 + v.h, label: v.label })) }));
    Object.assign(fields.panel.dataset, { field: name, block: String(block), size: String(size),
      jobs: ok.map((r) => r.job.jobID).join(','), ready: '1' });
    fields.setStatus(`${hLabel(block)} (block #${block})`);
  }

  // While any run goes on: poll each live one with its ETag; redraw in place
  // only when one changed.
  let timer = null;
  async function loop() {
    let changed = false;
    for (const r of runs.filter((x) => isRunning(x.job))) {
      try {
        const res = await poll(`/jobs/${encodeURIComponent(r.job.jobID)}`);
        if (res.changed) { changed = true; r.job = res.doc; }
      } catch (e) {
        info.textContent = explain(e);
      }
    }
    if (changed) {
      try { await load(); } catch (e) { info.textContent = explain(e); }
    }
    if (!stopped && runs.some((r) => isRunning(r.job))) timer = setTimeout(loop, POLL_MS);
  }
  renderPicker();
  load().catch((e) => { info.textContent = explain(e); }).then(() => {
    if (!stopped && runs.some((r) => isRunning(r.job))) timer = setTimeout(loop, POLL_MS);
  });
  return () => {
    stopped = true;
    clearTimeout(timer);
    [flow, pressure, onset, fields, ...profilePanels].forEach((p) => p.dispose());
  };
}
