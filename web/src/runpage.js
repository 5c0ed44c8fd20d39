// The run page of one job: live status, the summary, Q/Q_B against h and the
// bottom pressure against t (paper Fig. 1), the (r, z) heat maps of a block of
// grains remaining with the z_view lines (Fig. 2) and the profiles v_z(r),
// v*_z(r) and v_r(r) at the four z_view for several blocks (Figs. 3-5).
// While the job runs everything refreshes from what the daemon has written.
import { poll, result, del, resultPath, getToken } from './api.js';
import { el, clear, num, when, duration } from './util.js';
import { chartPanel, lineOption, heatmapOption, fieldRange } from './charts.js';
import { badge, progressBar, stageText, etaText, explain, isRunning, overweightOf } from './jobs-common.js';
import { FIELD_NAMES, defaultBlockSize, zViews, gridZ0, gridTop, series, notReady, pairs, seriesCsv } from './views.js';

const STATUS_MS = 2000;
const RESULTS_MS = 5000;

const PROFILE_KINDS = [
  ['vz', 'v_z(r)', 'v_z (m/s)', false],
  ['vzs', 'v*_z(r) = v_z(r)/v_z(0,0)', 'v*_z', true],
  ['vr', 'v_r(r)', 'v_r (m/s)', false],
];

export function mount(view, { id }) {
  let stopped = false;
  let job = null;
  let summary = null;
  let blocks = [];
  let blockSize = null;
  let userSize = false;
  let sizeFromPacking = false;
  const timers = [];
  const jobPath = `/jobs/${encodeURIComponent(id)}`;

  const statusBox = el('div', { class: 'panel', id: 'run-status' });
  const childrenBox = el('div', { class: 'panel', id: 'run-children', hidden: true });
  const summaryBox = el('div', { class: 'panel', id: 'run-summary' }, el('p', { class: 'muted' }, 'Waiting for results…'));

  const flow = chartPanel('flow', 'Flow rate Q/Q_B against column height h', {
    csv: () => seriesCsv(flow.chart && flow.chart.getOption(), 'h (m)', 'Q/Q_B'),
    note: 'Fig. 1a: Q_B is Beverloo\'s rate of the packing; the discharge runs from right to left.' });
  const pressure = chartPanel('pressure', 'Bottom pressure against time', {
    csv: () => seriesCsv(pressure.chart && pressure.chart.getOption(), 't (s)', 'P (Pa)'),
    note: 'Fig. 1b: vertical force of the grains on the base over its area.' });
  const grains = chartPanel('grains', 'Grains in the silo and discharged', {
    csv: () => seriesCsv(grains.chart && grains.chart.getOption(), 't (s)', 'grains') });

  // Heat map controls
  const fieldSel = el('select', { id: 'heatmap-field', onchange: () => { drawHeatmap(); drawStages(); } },
    ...FIELD_NAMES.map(([v, t]) => el('option', { value: v }, t)));
  const blockSel = el('select', { id: 'heatmap-block', onchange: () => drawHeatmap() });
  const sizeInput = el('input', { id: 'block-size', type: 'number', min: '1', step: '1', style: 'width:8em',
    onchange: () => {
      userSize = true;
      blockSize = Math.max(1, Math.round(Number(sizeInput.value) || 1));
      refreshBlocks(true).catch((e) => heat.setStatus(explain(e), true));
    } });
  let heatDoc = null;
  const heat = chartPanel('heatmap', 'Field of the half silo, averaged over a block', {
    height: 560,
    csv: () => heatDoc && {
      header: ['z (m)', 'r (m)', `${heatDoc.name} (${heatDoc.unit})`, 'count'],
      rows: heatDoc.z.flatMap((z, iz) => heatDoc.r.map((r, ir) => [z, r, heatDoc.values[iz][ir], heatDoc.count[iz][ir]])),
    },
    note: 'Fig. 2: azimuthal average over the block\'s snapshots; red lines: the z_view planes.' });
  heat.panel.querySelector('header').after(el('div', { class: 'controls' },
    el('label', {}, 'Field', fieldSel), el('label', {}, 'Block', blockSel),
    el('label', {}, 'Block size (grains)', sizeInput)));

  // The same field for the blocks ticked below, side by side on one colour
  // scale: the discharge's stages as in the paper's Fig. 2.
  const stagesGrid = el('div', { class: 'grid four', id: 'heatmap-stages' });
  const stagesBox = el('section', { class: 'panel' },
    el('header', {}, el('h3', {}, 'The field through the discharge')),
    el('p', { class: 'note' }, 'The chosen field for each block ticked under the profiles, on one colour scale (Fig. 2 shows v_z at four column heights).'),
    stagesGrid);
  let stagePanels = [];

  // Profile controls
  const kindSel = el('select', { id: 'profile-kind', onchange: () => drawProfiles() },
    ...PROFILE_KINDS.map(([v, t]) => el('option', { value: v }, t)));
  const blockChecks = el('div', { class: 'checks', id: 'profile-blocks' });
  const profilesGrid = el('div', { class: 'grid four', id: 'profiles' });
  const profilesBox = el('section', { class: 'panel' },
    el('header', {}, el('h3', {}, 'Profiles at the z_view planes')),
    el('p', { class: 'note' }, 'Figs. 3–5: horizontal slices of the block-averaged field at z_view = d/2, D/2, Ds/2 and Ds; one curve per block (its mean column height h).'),
    el('div', { class: 'controls' }, el('label', {}, 'Quantity', kindSel),
      el('div', {}, el('div', { class: 'muted' }, 'Blocks'), blockChecks)),
    profilesGrid);
  let profilePanels = [];

  view.append(el('h2', {}, `Run ${id}`), statusBox, childrenBox, summaryBox,
    el('div', { class: 'grid' }, flow.panel, pressure.panel, grains.panel),
    el('div', { class: 'grid wide' }, heat.panel), stagesBox, profilesBox);

  // ---- status -----------------------------------------------------------
  async function pollStatus() {
    if (stopped) return;
    try {
      const { changed, doc } = await poll(jobPath);
      const wasRunning = isRunning(job);
      job = doc;
      if (changed) renderStatus();
      if (wasRunning && !isRunning(job)) refreshResults(); // the final numbers
    } catch (e) {
      clear(statusBox).append(el('p', { class: 'errors' }, explain(e)));
    }
    if (!stopped && (!job || isRunning(job))) timers.push(setTimeout(pollStatus, STATUS_MS));
  }

  function renderStatus() {
    const g = job.granary || {};
    const dismiss = isRunning(job) ? el('button', { type: 'button', class: 'danger', onclick: async () => {
      if (!confirm('Dismiss this job? Its files are deleted.')) return;
      try { await del(jobPath); } catch (e) { alert(explain(e)); }
      pollStatus();
    } }, 'Dismiss') : null;
    const file = job.status === 'successful'
      ? el('a', { href: resultPath(id, 'file'), download: `${id}.h5`, onclick: downloadFile }, 'Download HDF5') : null;
    clear(statusBox).append(
      el('header', {}, el('h3', {}, 'Status'), badge(job.status), el('span', { class: 'spacer' }),
        file, el('a', { href: `#/compare?jobs=${encodeURIComponent(id)}` }, 'Compare…'), dismiss),
      el('div', { class: 'controls' }, progressBar(job)),
      el('dl', { class: 'kv', id: 'status-kv', dataset: { status: job.status } },
        el('dt', {}, 'Process'), el('dd', {}, job.processID || '–'),
        el('dt', {}, 'Stage'), el('dd', {}, stageText(job) || '–'),
        el('dt', {}, 'Message'), el('dd', {}, job.message || '–'),
        el('dt', {}, 'Progress'), el('dd', {}, `${num(job.progress, 3)} %`),
        el('dt', {}, 'ETA'), el('dd', {}, etaText(job)),
        el('dt', {}, 'Simulated time'), el('dd', {}, Number.isFinite(g.sim_time) ? `${num(g.sim_time)} s (step ${g.step})` : '–'),
        el('dt', {}, 'Grains / in silo'), el('dd', {}, `${g.grains ?? '–'} / ${g.grains_in_silo ?? '–'}`),
        el('dt', {}, 'Speed'), el('dd', {}, Number.isFinite(g.particle_steps_per_s) ? `${num(g.particle_steps_per_s, 3)} particle-steps/s` : '–'),
        Number.isFinite(g.overweight) ? [el('dt', {}, 'Overweight'), el('dd', {}, `${num(g.overweight, 3)} W_D`)] : null,
        g.parent ? [el('dt', {}, 'Sweep'), el('dd', {}, el('a', { href: `#/run/${encodeURIComponent(g.parent)}` }, g.parent))] : null,
        g.error ? [el('dt', {}, 'Error'), el('dd', { class: 'error' }, g.error)] : null,
        el('dt', {}, 'Created / started / finished'),
        el('dd', {}, `${when(job.created)} / ${when(job.started)} / ${when(job.finished)}`)));
    renderChildren(g.children);
  }

  // A plain link cannot send the bearer token: with one set, fetch the file
  // with it and hand the browser the bytes.
  async function downloadFile(ev) {
    if (!getToken()) return;
    ev.preventDefault();
    try {
      const res = await fetch(resultPath(id, 'file'), { headers: { Authorization: `Bearer ${getToken()}` } });
      if (!res.ok) throw new Error(`HTTP ${res.status}`);
      const url = URL.createObjectURL(await res.blob());
      const a = el('a', { href: url, download: `${id}.h5` });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 5000);
    } catch (e) {
      alert(`download failed: ${e.message}`);
    }
  }

  function renderChildren(children) {
    if (!Array.isArray(children) || !children.length) { childrenBox.hidden = true; return; }
    childrenBox.hidden = false;
    const list = children.map((c) => (typeof c === 'string' ? { jobID: c } : c));
    clear(childrenBox).append(el('header', {}, el('h3', {}, 'Sweep children'), el('span', { class: 'spacer' }),
      el('a', { href: `#/compare?jobs=${list.map((c) => encodeURIComponent(c.jobID)).join(',')}` }, 'Compare the sweep')),
    el('ul', {}, ...list.map((c) => el('li', {},
      el('a', { href: `#/run/${encodeURIComponent(c.jobID)}` }, c.jobID),
      Number.isFinite(c.overweight) ? ` — W = ${num(c.overweight, 3)} W_D` : '',
      c.status ? [' ', badge(c.status)] : ''))));
  }

  // ---- results ----------------------------------------------------------
  async function refreshResults() {
    if (stopped) return;
    try {
      summary = await result(id, 'summary');
      renderSummary();
      // The default block size follows the packing once the discharge has
      // begun (its grain count is unknown before), unless the user chose one.
      const n0 = summary.packing && summary.packing.grains;
      if (!userSize && (blockSize === null || (!sizeFromPacking && Number.isFinite(n0)))) {
        blockSize = defaultBlockSize(n0);
        sizeFromPacking = Number.isFinite(n0);
        sizeInput.value = String(blockSize);
      }
      await Promise.all([drawFlow(), drawSeries(), refreshBlocks(false)]);
    } catch (e) {
      if (notReady(e)) {
        clear(summaryBox).append(el('p', { class: 'muted' }, 'No result file yet (the run has not started writing).'));
      } else {
        clear(summaryBox).append(el('p', { class: 'errors' }, explain(e)));
      }
    }
  }

  function renderSummary() {
    const p = summary.packing || {};
    const g = summary.geometry || {};
    const d = summary.derived || {};
    const w = overweightOf(summary);
    const row = (k, v) => [el('dt', {}, k), el('dd', {}, v)];
    clear(summaryBox).append(el('header', {}, el('h3', {}, 'Summary'),
      el('span', { class: 'muted' }, summary.finished ? 'final' : 'so far (live)')),
    el('div', { class: 'grid' },
      el('dl', { class: 'kv' },
        row('Grains at discharge start', num(p.grains, 6)),
        row('Fill height', `${num(p.fill_height)} m`),
        row('Bulk density', `${num(p.bulk_density)} kg/m³`),
        row('Solid fraction', num(p.solid_fraction)),
        row('Piston', Number.isFinite(p.piston_mass) && p.piston_mass > 0
          ? `${num(p.piston_mass)} kg (W = ${num(w, 3)} W_D)` : 'none')),
      el('dl', { class: 'kv' },
        row('Silo radius Rs', `${num(g.silo_radius)} m`),
        row('Orifice radius', `${num(g.orifice_radius)} m`),
        row('Grain diameter d', `${num(g.grain_diameter)} m`),
        row('Beverloo rate Q_B', `${num(p.beverloo_rate)} grains/s`)),
      el('dl', { class: 'kv', id: 'summary-derived' },
        row('Steady rate Q', `${num(d.steady_rate)} grains/s`),
        row('Q / Q_B', num(d.steady_over_beverloo)),
        row('Onset height h\'', Number.isFinite(d.onset_height) ? `${num(d.onset_height)} m` : 'no rise'),
        row('Discharge time', Number.isFinite(d.discharge_time) ? (d.discharge_time < 60 ? `${num(d.discharge_time)} s` : duration(d.discharge_time)) : '–'),
        row('Status', d.status || '–'))));
  }

  async function drawFlow() {
    const f = await result(id, 'flow', { max_points: 3000 }).catch((e) => {
      if (JSON.stringify((e && e.problem) || {}).includes('max_points')) return result(id, 'flow');
      throw e;
    });
    const data = pairs(f.height, f.rate_over_beverloo);
    if (!data.length) { flow.setStatus('no discharge yet'); return; }
    flow.set(lineOption({ xName: 'h (m)', yName: 'Q / Q_B', legend: false,
      series: [{ name: 'Q/Q_B', data }], markLines: [{ yAxis: 1, name: 'Q_B' }] }));
  }

  async function drawSeries() {
    const s = await series(id, ['bottom_pressure', 'grains_in_silo', 'discharged']);
    if (!s.time || !s.time.length) { pressure.setStatus('no samples yet'); return; }
    pressure.set(lineOption({ xName: 't (s)', yName: 'P (Pa)', legend: false,
      series: [{ name: 'bottom pressure', data: pairs(s.time, s.bottom_pressure) }] }));
    grains.set(lineOption({ xName: 't (s)', yName: 'grains',
      series: [{ name: 'in silo', data: pairs(s.time, s.grains_in_silo) },
        { name: 'discharged', data: pairs(s.time, s.discharged) }] }));
  }

  // ---- blocks, heat map, profiles ----------------------------------------
  let blockSig = '';
  const chosenBlocks = new Set();
  let userPicked = false; // until the user ticks a box, the default spread follows new blocks
  async function refreshBlocks(force) {
    const doc = await result(id, 'blocks', { size: blockSize });
    const list = (doc.blocks || []).filter((b) => b.snapshots > 0);
    const sig = `${blockSize}:${list.map((b) => `${b.index}.${b.snapshots}`).join(',')}`;
    if (!force && sig === blockSig) return;
    blockSig = sig;
    blocks = list;
    const keep = blockSel.value;
    clear(blockSel).append(...blocks.map((b) => el('option', { value: String(b.index) }, blockLabel(b))));
    if (blocks.some((b) => String(b.index) === keep)) blockSel.value = keep;
    if (!blocks.length) {
      heat.setStatus('no field snapshot yet');
      clear(blockChecks).append(el('span', { class: 'muted' }, 'none yet'));
      return;
    }
    // Profiles: by default up to four blocks spread over the discharge.
    for (const k of [...chosenBlocks]) if (!blocks.some((b) => b.index === k)) chosenBlocks.delete(k);
    if (!userPicked) chosenBlocks.clear();
    if (!chosenBlocks.size) {
      const step = Math.max(1, Math.floor(blocks.length / 4));
      for (let i = 0; i < blocks.length && chosenBlocks.size < 4; i += step) chosenBlocks.add(blocks[i].index);
    }
    clear(blockChecks).append(...blocks.map((b) => {
      const c = el('input', { type: 'checkbox', value: String(b.index), checked: chosenBlocks.has(b.index),
        onchange: () => {
          userPicked = true;
          if (c.checked) chosenBlocks.add(b.index); else chosenBlocks.delete(b.index);
          drawProfiles();
          drawStages();
        } });
      return el('label', {}, c, blockLabel(b));
    }));
    await Promise.all([drawHeatmap(), drawProfiles(), drawStages()]);
  }

  function shortLabel(b) {
    return `#${b.index}` + (Number.isFinite(b.height) ? ` h≈${(b.height * 1000).toFixed(0)} mm` : '');
  }

  function blockLabel(b) {
    const h = Number.isFinite(b.height) ? `, h ≈ ${(b.height * 1000).toFixed(0)} mm` : '';
    return `#${b.index} (${b.grains_min}–${b.grains_max} grains${h}, ${b.snapshots} snap.)`;
  }

  async function drawHeatmap() {
    if (!blocks.length || blockSel.value === '') return;
    const name = fieldSel.value;
    const block = Number(blockSel.value);
    heat.setStatus('loading…');
    try {
      const doc = await result(id, 'field', { name, block, size: blockSize });
      heatDoc = doc;
      // About 5 px per bin row, within what a screen shows at once.
      heat.setHeight(Math.max(420, Math.min(900, doc.nz * 5 + 90)));
      const z0 = gridZ0(summary);
      const lines = zViews(summary).map((v) => ({ z: z0 + v.h, label: v.label }));
      heat.set(heatmapOption(doc, { zLines: lines,
        title: `${name}, block #${block} (${doc.snapshots} snapshots)` }));
      Object.assign(heat.panel.dataset, { field: name, block: String(block), size: String(blockSize), ready: '1' });
    } catch (e) {
      heat.setStatus(explain(e), true);
    }
  }

  let stageGen = 0;
  async function drawStages() {
    if (!blocks.length) return;
    const gen = ++stageGen; // a later call supersedes this one
    const chosen = blocks.filter((b) => chosenBlocks.has(b.index));
    const name = fieldSel.value;
    stagePanels.forEach((p) => p.dispose());
    clear(stagesGrid);
    stagePanels = chosen.map((b) => {
      const p = chartPanel(`stage-${b.index}`, blockLabel(b).split(' (')[0] +
        (Number.isFinite(b.height) ? ` · h ≈ ${(b.height * 1000).toFixed(0)} mm` : ''), {
        height: 420,
        csv: () => p.doc && { header: ['z (m)', 'r (m)', `${p.doc.name} (${p.doc.unit})`, 'count'],
          rows: p.doc.z.flatMap((z, iz) => p.doc.r.map((r, ir) => [z, r, p.doc.values[iz][ir], p.doc.count[iz][ir]])) },
      });
      stagesGrid.append(p.panel);
      return p;
    });
    try {
      const docs = await Promise.all(chosen.map((b) => result(id, 'field', { name, block: b.index, size: blockSize })));
      if (gen !== stageGen || stopped) return;
      const range = fieldRange(docs);
      const z0 = gridZ0(summary);
      const lines = zViews(summary).map((v) => ({ z: z0 + v.h, label: v.label }));
      docs.forEach((doc, i) => {
        const p = stagePanels[i];
        if (!p) return;
        p.doc = doc;
        p.setHeight(Math.max(360, Math.min(700, doc.nz * 4 + 90)));
        p.set(heatmapOption(doc, { zLines: lines, range, compact: true }));
        Object.assign(p.panel.dataset, { field: name, block: String(chosen[i].index), size: String(blockSize), ready: '1' });
      });
    } catch (e) {
      stagePanels.forEach((p) => p.setStatus(explain(e), true));
    }
  }

  async function drawProfiles() {
    const views = zViews(summary);
    if (!views.length || !blocks.length) return;
    const [kind, title, yName, scaled] = PROFILE_KINDS.find((k) => k[0] === kindSel.value);
    const name = kind === 'vr' ? 'vr' : 'vz';
    if (profilePanels.length !== views.length) {
      profilePanels.forEach((p) => p.dispose());
      clear(profilesGrid);
      profilePanels = views.map((v, i) => {
        const p = chartPanel(`profile-${i}`, v.label, { height: 280,
          csv: () => seriesCsv(p.chart && p.chart.getOption(), 'r (m)', p.panel.dataset.y || 'value') });
        profilesGrid.append(p.panel);
        return p;
      });
    }
    const z0 = gridZ0(summary);
    const chosen = blocks.filter((b) => chosenBlocks.has(b.index));
    await Promise.all(views.map(async (v, i) => {
      const panel = profilePanels[i];
      try {
        const top = gridTop(summary);
        if (z0 + v.h >= top) {
          panel.dispose();
          panel.setStatus(`above the binned grid (top at ${(top * 1000).toFixed(1)} mm)`);
          return;
        }
        const docs = await Promise.all(chosen.map((b) => result(id, 'profile', {
          name, z: z0 + v.h, block: b.index, size: blockSize, scaled: scaled ? 'true' : undefined })));
        panel.set(lineOption({ xName: 'r (m)', yName,
          series: docs.map((d, j) => ({ name: shortLabel(chosen[j]), data: pairs(d.r, d.values) })) }));
        Object.assign(panel.panel.dataset, { kind, y: yName, name, z: String(z0 + v.h),
          blocks: chosen.map((b) => b.index).join(','), size: String(blockSize), ready: '1' });
        panel.setStatus(`${title}, bin at z = ${(docs[0] ? docs[0].z * 1000 : NaN).toFixed(1)} mm`);
      } catch (e) {
        panel.setStatus(explain(e), true);
      }
    }));
  }

  // ---- loop -------------------------------------------------------------
  async function resultsLoop() {
    if (stopped) return;
    await refreshResults();
    if (!stopped && (!job || isRunning(job))) timers.push(setTimeout(resultsLoop, RESULTS_MS));
  }
  pollStatus().then(resultsLoop);
  return () => {
    stopped = true;
    timers.forEach(clearTimeout);
    [flow, pressure, grains, heat, ...profilePanels, ...stagePanels].forEach((p) => p.dispose());
  };
}
