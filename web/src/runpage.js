// The run page of one job: live status (a banner when it failed or was
// dismissed), its scene with "edit and resubmit", the summary, Q/Q_B against
// h/Ds and the bottom pressure against t (paper Fig. 1), the (r, z) maps of a
// block of grains remaining in true aspect (Fig. 2) and the profiles at the
// four z_view for several blocks (Figs. 3-5); links to the figure pages.
// While the job runs everything refreshes in place from what the daemon has
// written, and only when the daemon says the job or a view changed (ETags).
import { poll, result, pollResult, del, resultPath, downloadBlob, getToken } from './api.js';
import { el, clear, num, when, duration, safeName } from './util.js';
import { chartPanel, lineOption, fieldMapsOption, fieldRange } from './charts.js';
import { badge, progressBar, stageText, etaText, speedText, explain, isRunning, isSweepParent, overweightOf, jobLabel, wText } from './jobs-common.js';
import { FIELD_NAMES, defaultBlockSize, zViews, gridZ0, gridTop, pollSeries, plugTime, notReady, gapPairs, seriesCsv } from './views.js';
import { inputsOf, sceneNameOf, stash } from './scenes.js';
import { figureHref, FIGURES } from './figures.js';

const STATUS_MS = 2000;
const RESULTS_MS = 5000;

const PROFILE_KINDS = [
  ['vz', 'v_z(r)', 'v_z (m/s)', false, 'vz', 1],
  ['vzs', 'v*_z(r) = v_z(r)/v_z(0,0)', 'v*_z', true, 'vz', 1],
  ['vr', '−v_r(r), inward radial speed', '−v_r (m/s)', false, 'vr', -1],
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

  const banner = el('div', { id: 'run-banner', role: 'alert', hidden: true });
  // Status: the header (badge, links, buttons) is built once, so focus stays.
  const statusBadge = el('span', {});
  // A plain link: the daemon names the file (<scene>_<W>_<id8>.h5) and the
  // browser saves it as it arrives; with a token it has to be fetched.
  const fileLink = el('a', { href: resultPath(id, 'file'), id: 'download-h5', download: '', hidden: true, onclick: downloadFile }, 'Download HDF5');
  const dismissBtn = el('button', { type: 'button', class: 'danger', hidden: true, onclick: async () => {
    if (!confirm('Dismiss this job? Its files are deleted.')) return;
    try { await del(jobPath); } catch (e) { alert(explain(e)); }
    pollStatus();
  } }, 'Dismiss');
  const figLinks = el('span', { class: 'fig-links' }, 'Figures: ',
    ...FIGURES.map(([f, s]) => [el('a', { href: figureHref(f, [id]) }, s.replace('Fig. ', '')), ' ']));
  const progressBox = el('div', { class: 'controls' });
  const kvBox = el('div');
  const statusBox = el('div', { class: 'panel', id: 'run-status' },
    el('header', {}, el('h3', {}, 'Status'), statusBadge, el('span', { class: 'spacer' }),
      fileLink, el('a', { href: `#/compare?jobs=${encodeURIComponent(id)}` }, 'Compare…'), figLinks, dismissBtn),
    progressBox, kvBox);
  const childrenBox = el('div', { class: 'panel', id: 'run-children', hidden: true });
  const scenePre = el('pre', { class: 'json', id: 'scene-json-view' }, 'loading…');
  const sceneNote = el('p', { class: 'note' });
  const resubmit = el('button', { type: 'button', id: 'resubmit', disabled: true }, 'Edit and resubmit');
  const sceneBox = el('details', { class: 'panel scene', id: 'run-scene' },
    el('summary', {}, 'Scene'), sceneNote, el('div', { class: 'controls' }, resubmit), scenePre);
  const summaryBox = el('div', { class: 'panel', id: 'run-summary' }, el('p', { class: 'muted' }, 'Waiting for results…'));

  const runMeta = (title, extra = {}) => () => {
    const name = sceneNameOf(job) || (job && job.processID) || 'run';
    const w = job && job.granary && Number.isFinite(job.granary.overweight) ? job.granary.overweight : overweightOf(summary);
    const wS = w > 0 ? `W${num(w, 3)}` : w === 0 ? 'free' : '';
    return { title: typeof title === 'function' ? title() : title, lines: [`run: ${job ? jobLabel(job, summary) : id} (${id})`, ...(extra.lines ? extra.lines() : [])],
      stem: [name, wS, id.slice(0, 8), extra.stem ? extra.stem() : ''].filter(Boolean).join('_') };
  };
  const flow = chartPanel('flow', 'Flow rate Q/Q_B against column height h/Ds', {
    csv: () => seriesCsv(flow.chart && flow.chart.getOption(), 'h/Ds', 'Q/Q_B'),
    meta: runMeta('Q/Q_B against h/Ds', { stem: () => 'flow' }),
    note: 'Fig. 1a: Q_B is Beverloo\'s rate of the packing; the discharge runs from right to left.' });
  const pressure = chartPanel('pressure', 'Bottom pressure against time', {
    csv: () => seriesCsv(pressure.chart && pressure.chart.getOption(), 't (s)', 'P (Pa)'),
    meta: runMeta('Bottom pressure against time', { stem: () => 'pressure' }),
    note: 'Fig. 1b: vertical force of the grains on the base over its area; dashed: the plug\'s removal.' });
  const grains = chartPanel('grains', 'Grains in the silo and discharged', {
    csv: () => seriesCsv(grains.chart && grains.chart.getOption(), 't (s)', 'grains'),
    meta: runMeta('Grains in the silo and discharged', { stem: () => 'grains' }) });

  // Heat map controls
  const fieldSel = el('select', { id: 'heatmap-field', onchange: () => { drawHeatmap(); drawStages(); } },
    ...FIELD_NAMES.map(([v, t]) => el('option', { value: v }, t)));
  const blockSel = el('select', { id: 'heatmap-block', onchange: () => drawHeatmap() });
  const unitSel = el('select', { id: 'heatmap-units', onchange: () => { drawHeatmap(); drawStages(); } },
    el('option', { value: 'paper' }, 'r/R, z/Ds'), el('option', { value: 'si' }, 'mm'));
  const sizeInput = el('input', { id: 'block-size', type: 'number', min: '1', step: '1', style: 'width:8em',
    onchange: () => {
      userSize = true;
      blockSize = Math.max(1, Math.round(Number(sizeInput.value) || 1));
      refreshBlocks(true).catch((e) => heat.setStatus(explain(e), true));
    } });
  let heatDoc = null;
  const fieldCsv = (doc) => doc && {
    header: ['z (m)', 'r (m)', `${doc.name} (${doc.unit})`, 'count'],
    rows: doc.z.flatMap((z, iz) => doc.r.map((r, ir) => [z, r, doc.count[iz][ir] > 0 ? doc.values[iz][ir] : null, doc.count[iz][ir]])),
  };
  const heat = chartPanel('heatmap', 'Field of the half silo, averaged over a block', {
    height: 560,
    csv: () => fieldCsv(heatDoc),
    meta: runMeta('Field of the half silo', { lines: () => [`${fieldSel.value}, block #${blockSel.value} of ${blockSize} grains`],
      stem: () => `${fieldSel.value}_block${blockSel.value}_size${blockSize}` }),
    note: 'Fig. 2: azimuthal average over the block\'s snapshots, true aspect; red lines: the z_view planes; blank bins held no grain.' });
  heat.panel.querySelector('header').after(el('div', { class: 'controls' },
    el('label', {}, 'Field', fieldSel), el('label', {}, 'Block', blockSel),
    el('label', {}, 'Block size (grains)', sizeInput), el('label', {}, 'Axes', unitSel)));

  // The same field for the blocks ticked below, side by side on one colour
  // scale (one chart, one colour bar): the discharge's stages as in Fig. 2.
  let stageDocs = [];
  const stages = chartPanel('stages', 'The field through the discharge', {
    height: 480,
    csv: () => ({ header: ['block', 'z (m)', 'r (m)', 'value', 'count'],
      rows: stageDocs.flatMap(({ b, doc }) => fieldCsv(doc).rows.map((row) => [b.index, ...row])) }),
    meta: runMeta('The field through the discharge', { lines: () => [`${fieldSel.value}, blocks ${[...chosenBlocks].join(', ')} of ${blockSize} grains`],
      stem: () => `${fieldSel.value}_blocks${[...chosenBlocks].join('-')}` }),
    note: 'The chosen field for each block ticked under the profiles, on one colour scale.' });
  stages.panel.id = 'heatmap-stages';

  // Profile controls
  const kindSel = el('select', { id: 'profile-kind', onchange: () => drawProfiles() },
    ...PROFILE_KINDS.map(([v, t]) => el('option', { value: v }, t)));
  const blockChecks = el('div', { class: 'checks', id: 'profile-blocks' });
  const profilesGrid = el('div', { class: 'grid four', id: 'profiles' });
  const profilesBox = el('section', { class: 'panel' },
    el('header', {}, el('h3', {}, 'Profiles at the z_view planes')),
    el('p', { class: 'note' }, 'Figs. 3–5: horizontal slices of the block-averaged field at z_view = d/2, D/2, Ds/2 and Ds; one curve per block (its mean column height h). Gaps: bins without grains.'),
    el('div', { class: 'controls' }, el('label', {}, 'Quantity', kindSel),
      el('div', {}, el('div', { class: 'muted' }, 'Blocks'), blockChecks)),
    profilesGrid);
  let profilePanels = [];
  const resultsArea = el('div', { id: 'run-results' }, summaryBox,
    el('div', { class: 'grid' }, flow.panel, pressure.panel, grains.panel),
    el('div', { class: 'grid wide' }, heat.panel), stages.panel, profilesBox);

  const title = el('h2', {}, `Run ${id}`);
  view.append(title, banner, statusBox, childrenBox, sceneBox, resultsArea);

  // ---- status -----------------------------------------------------------
  let resultsDirty = true;
  async function pollStatus() {
    if (stopped) return;
    try {
      const { changed, doc } = await poll(jobPath);
      const wasRunning = isRunning(job);
      job = doc;
      if (changed) {
        renderStatus();
        resultsDirty = true; // a new ETag: the run moved on (or ended)
      }
      if (wasRunning && !isRunning(job)) refreshResults(); // the final numbers
      statusBox.classList.remove('unreachable');
    } catch (e) {
      kvBox.replaceChildren(el('p', { class: 'errors' }, explain(e)));
    }
    // a sweep's parent ends before its runs: keep its list of runs current
    const kidsLive = job && ((job.granary && job.granary.children) || []).some((c) => c && (c.status === 'running' || c.status === 'accepted'));
    if (!stopped && (!job || isRunning(job) || kidsLive)) timers.push(setTimeout(pollStatus, STATUS_MS));
  }

  let sceneLoaded = false;
  function renderStatus() {
    const g = job.granary || {};
    const parent = isSweepParent(job);
    const name = sceneNameOf(job);
    title.textContent = `Run ${[name, Number.isFinite(g.overweight) ? wText(g.overweight) : ''].filter(Boolean).join(' · ') || id}`;
    title.title = id;
    statusBadge.replaceChildren(badge(job.status));
    fileLink.hidden = parent || !(job.status === 'successful' || g.result === 'failed');
    dismissBtn.hidden = !isRunning(job);
    figLinks.hidden = false;
    progressBox.replaceChildren(progressBar(job));
    const running = job.status === 'running';
    kvBox.replaceChildren(el('dl', { class: 'kv', id: 'status-kv', dataset: { status: job.status } },
      el('dt', {}, 'Job'), el('dd', {}, id),
      el('dt', {}, 'Process'), el('dd', {}, job.processID || '–'),
      el('dt', {}, 'Stage'), el('dd', { id: 'status-stage' }, stageText(job) || '–'),
      job.message ? [el('dt', {}, 'Message'), el('dd', {}, job.message)] : null,
      el('dt', {}, 'Progress'), el('dd', {}, `${num(job.progress, 3)} %`),
      running ? [el('dt', {}, 'ETA'), el('dd', {}, etaText(job))] : null,
      el('dt', {}, running ? 'Simulated time (live)' : 'Simulated time'), el('dd', {}, Number.isFinite(g.sim_time) && g.step > 0 ? `${num(g.sim_time)} s (step ${g.step})` : '–'),
      parent ? null : [el('dt', {}, 'Grains / in silo'), el('dd', {}, job.status === 'accepted' ? '– (queued)' : `${g.grains ?? '–'} / ${g.grains_in_silo ?? '–'}`)],
      el('dt', {}, 'Speed'), el('dd', { id: 'status-speed' }, speedText(job)),
      Number.isFinite(g.overweight) ? [el('dt', {}, 'Overweight'), el('dd', {}, wText(g.overweight))] : null,
      g.parent ? [el('dt', {}, 'Sweep'), el('dd', {}, el('a', { href: `#/run/${encodeURIComponent(g.parent)}` }, g.parent), ' · ',
        el('a', { href: figureHref('1a', [g.parent]), id: 'sweep-figures' }, 'the sweep\'s figures'))] : null,
      g.error ? [el('dt', {}, 'Error'), el('dd', { class: 'error' }, g.error)] : null,
      el('dt', {}, 'Created / started / finished'),
      el('dd', {}, `${when(job.created)} / ${when(job.started)} / ${when(job.finished)}`)));
    renderBanner();
    renderChildren(g.children);
    resultsArea.hidden = parent;
    if (!sceneLoaded) { sceneLoaded = true; loadScene(); }
  }

  function renderBanner(extra = '') {
    const g = job.granary || {};
    let text = '';
    let cls = 'run-banner';
    if (job.status === 'failed') {
      text = `This run failed${g.stage && g.stage !== 'end' ? ` in its ${g.stage} stage` : ''}: ${g.error || job.message || 'no message from the engine'}`;
    } else if (job.status === 'dismissed') {
      text = 'This run was dismissed (stopped by a user); its files were deleted.';
      cls += ' warn';
    }
    banner.hidden = !text;
    banner.className = cls;
    if (text) {
      banner.replaceChildren(el('strong', {}, job.status === 'failed' ? 'Failed run' : 'Dismissed run'), text,
        extra ? el('div', {}, extra) : '');
    }
  }

  async function loadScene() {
    const found = await inputsOf(job).catch(() => null);
    if (!found) {
      sceneNote.textContent = 'The daemon does not report the scene of a job, and this browser did not submit it.';
      scenePre.textContent = '';
      return;
    }
    const child = !!(job.granary && job.granary.parent);
    scenePre.textContent = JSON.stringify(found.inputs.scene, null, 2);
    sceneNote.textContent = found.source === 'daemon'
      ? (child ? 'This run of a sweep: its own scene (expanded) with its overweight; resubmitted as a single run.' : 'As submitted.')
      : `As submitted from this browser${found.fromParent ? ` (the sweep ${found.fromParent.slice(0, 8)}'s scene with this run's overweight)` : ''}.`;
    resubmit.disabled = false;
    resubmit.onclick = () => {
      // a sweep's run is resubmitted alone: its scene already holds its overweight
      const inputs = { ...found.inputs };
      const processID = child ? 'silo-discharge' : (found.processID || job.processID);
      if (child) { delete inputs.overweight; delete inputs.overweights; }
      stash({ processID, inputs, from: id });
      location.hash = `#/submit?from=${encodeURIComponent(id)}`;
    };
  }

  // With a token the file is fetched (a link cannot send it) and saved under
  // the run's name; without one the link does it.
  async function downloadFile(ev) {
    if (!getToken()) return;
    ev.preventDefault();
    const g = (job && job.granary) || {};
    const w = Number.isFinite(g.overweight) ? g.overweight : overweightOf(summary);
    const name = [sceneNameOf(job) || 'run', Number.isFinite(w) ? (w > 0 ? `W${num(w, 3)}` : 'free') : '',
      id.slice(0, 8)].filter(Boolean).join('_');
    fileLink.dataset.filename = `${safeName(name)}.h5`;
    try {
      await downloadBlob(resultPath(id, 'file'), fileLink.dataset.filename);
    } catch (e) {
      alert(`download failed: ${explain(e)}`);
    }
  }

  function renderChildren(children) {
    if (!Array.isArray(children) || !children.length) {
      if (isSweepParent(job)) {
        childrenBox.hidden = false;
        clear(childrenBox).append(el('p', { class: 'muted' }, job.status === 'successful' || job.status === 'running'
          ? 'The sweep\'s runs are being queued…' : 'This sweep has no runs.'));
      } else childrenBox.hidden = true;
      return;
    }
    childrenBox.hidden = false;
    const list = children.map((c) => (typeof c === 'string' ? { jobID: c } : c));
    const ids = list.map((c) => c.jobID);
    clear(childrenBox).append(el('header', {}, el('h3', {}, 'The sweep\'s runs'), el('span', { class: 'spacer' }),
      el('a', { href: `#/compare?jobs=${ids.map(encodeURIComponent).join(',')}` }, 'Compare the sweep'),
      el('a', { href: figureHref('1a', [id]) }, 'Paper figures')),
    el('p', { class: 'note' }, 'A sweep pours and settles once; each run discharges that packing with its own overweight. Its results are its runs\'.'),
    el('ul', {}, ...list.map((c) => el('li', {},
      el('a', { href: `#/run/${encodeURIComponent(c.jobID)}` }, Number.isFinite(c.overweight) ? wText(c.overweight) : c.jobID.slice(0, 8)),
      ` (${c.jobID.slice(0, 8)}) `, c.status ? badge(c.status) : ''))));
  }

  // ---- results ----------------------------------------------------------
  let resultsSeq = 0;
  async function refreshResults() {
    if (stopped || (job && isSweepParent(job))) return;
    resultsDirty = false;
    try {
      const my = ++resultsSeq;
      const s = await pollResult(id, 'summary');
      if (my !== resultsSeq) { // a later refresh (the final one) is under way
        if (s.changed) drawn.summary = ''; // and this answer took the change
        return;
      }
      summary = s.doc;
      // "live" or "final" depends on the job's state too
      const state = `${isRunning(job)}`;
      if (s.changed || drawn.summary !== state) { renderSummary(); drawn.summary = state; }
      if (job && job.status === 'failed') renderBanner('What it measured before it stopped is shown below (partial results).');
      const n0 = summary.packing && summary.packing.grains;
      if (!userSize && (blockSize === null || (!sizeFromPacking && Number.isFinite(n0)))) {
        blockSize = defaultBlockSize(n0);
        sizeFromPacking = Number.isFinite(n0);
        sizeInput.value = String(blockSize);
      }
      await Promise.all([drawFlow(my), drawSeries(my), refreshBlocks(false)]);
    } catch (e) {
      if (notReady(e)) {
        const msg = !job || isRunning(job) ? 'No result file yet (the run has not started writing).'
          : job.status === 'failed' ? 'The daemon kept no results for this failed run.'
            : job.status === 'dismissed' ? 'No results: the run was dismissed and its files deleted.' : 'No results.';
        clear(summaryBox).append(el('p', { class: 'muted', id: 'no-results' }, msg));
        for (const cp of [flow, pressure, grains, heat, stages]) cp.panel.hidden = !isRunning(job);
        profilesBox.hidden = !isRunning(job);
        if (job && job.status === 'failed') renderBanner(msg);
      } else {
        clear(summaryBox).append(el('p', { class: 'errors' }, explain(e)));
      }
    }
  }

  function renderSummary() {
    for (const cp of [flow, pressure, grains, heat, stages]) cp.panel.hidden = false;
    profilesBox.hidden = false;
    const p = summary.packing || {};
    const g = summary.geometry || {};
    const d = summary.derived || {};
    const w = overweightOf(summary);
    const final = !!summary.finished && !isRunning(job);
    const live = final ? '' : el('span', { class: 'live', title: 'measured on what the run has written so far' }, 'live');
    const row = (k, v, isLive = false) => [el('dt', {}, k), el('dd', {}, v, isLive && live ? live.cloneNode(true) : '')];
    const forced = Number.isFinite(p.piston_mass) && p.piston_mass > 0;
    const failed = job && job.status === 'failed';
    clear(summaryBox).append(el('header', {}, el('h3', {}, 'Summary'),
      el('span', { class: final ? 'muted' : 'live', id: 'summary-state' },
        final ? (failed ? 'partial (the run failed)' : 'final') : 'live: so far, not final')),
    el('div', { class: 'grid' },
      el('dl', { class: 'kv' },
        row('Grains at discharge start', num(p.grains, 6)),
        row('Fill height', `${num(p.fill_height)} m (h/Ds = ${num(p.fill_height / (2 * g.silo_radius), 3)})`),
        row('Bulk density', `${num(p.bulk_density)} kg/m³`),
        row('Solid fraction', num(p.solid_fraction)),
        row('Piston', forced ? `${num(p.piston_mass)} kg (W = ${num(w, 3)} W_D)` : 'none (free discharge)')),
      el('dl', { class: 'kv' },
        row('Silo diameter Ds', `${num(2 * g.silo_radius)} m`),
        row('Orifice diameter D', `${num(2 * g.orifice_radius)} m`),
        row('Grain diameter d', `${num(g.grain_diameter)} m`),
        row('Beverloo rate Q_B', `${num(p.beverloo_rate)} grains/s`)),
      el('dl', { class: 'kv', id: 'summary-derived' },
        row('Steady rate Q', `${num(d.steady_rate)} grains/s`, true),
        row('Q / Q_B', num(d.steady_over_beverloo), true),
        forced ? row('Onset height h\'', Number.isFinite(d.onset_height)
          ? `${num(d.onset_height)} m (h'/Ds = ${num(d.onset_height / (2 * g.silo_radius), 3)})` : 'no rise measured', true) : null,
        row(final ? 'Discharge time' : 'Discharge time so far', Number.isFinite(d.discharge_time)
          ? (d.discharge_time < 60 ? `${num(d.discharge_time)} s` : duration(d.discharge_time)) : '–', true),
        row('Outcome', final ? (d.status || '–') : 'running'))));
  }

  // What this page drew already: an unchanged view (304) is not redrawn.
  const drawn = { summary: '', flow: false, series: false };
  let t0Plug = null;
  async function drawFlow(my) {
    const { changed, doc: f } = await pollResult(id, 'flow', { max_points: 3000 });
    if (my !== resultsSeq) { if (changed) drawn.flow = false; return; }
    t0Plug = plugTime(f);
    if (!changed && drawn.flow) return;
    const Ds = 2 * summary.geometry.silo_radius;
    const data = gapPairs(f.height, f.rate_over_beverloo, null, (h) => h / Ds);
    if (!data.length) { flow.setStatus('no discharge yet'); return; }
    drawn.flow = true;
    flow.set(lineOption({ xName: 'h / Ds', yName: 'Q / Q_B', legend: false,
      series: [{ name: 'Q/Q_B', data }], markLines: [{ yAxis: 1, name: 'Q = Q_B' }] }));
    if (!summary.finished) flow.setStatus('live');
  }

  async function drawSeries(my) {
    const { changed, doc: s } = await pollSeries(id, ['bottom_pressure', 'grains_in_silo', 'discharged']);
    if (my !== resultsSeq) { if (changed) drawn.series = false; return; }
    if (!changed && drawn.series) return;
    if (!s.time || !s.time.length) { pressure.setStatus('no samples yet'); return; }
    drawn.series = true;
    const plug = t0Plug !== null ? [{ xAxis: t0Plug, name: 'plug removed' }] : [];
    pressure.set(lineOption({ xName: 't (s)', yName: 'P (Pa)', legend: false, markLines: plug,
      series: [{ name: 'bottom pressure', data: gapPairs(s.time, s.bottom_pressure) }] }));
    grains.set(lineOption({ xName: 't (s)', yName: 'grains', markLines: plug,
      series: [{ name: 'in silo', data: gapPairs(s.time, s.grains_in_silo) },
        { name: 'discharged', data: gapPairs(s.time, s.discharged) }] }));
  }

  // ---- blocks, heat map, profiles ----------------------------------------
  let blockSig = '';
  const chosenBlocks = new Set();
  let userPicked = false; // until the user ticks a box, the default spread follows new blocks
  async function refreshBlocks(force) {
    const { doc } = await pollResult(id, 'blocks', { size: blockSize });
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
    // Profiles: by default up to four blocks spread over the whole discharge.
    for (const k of [...chosenBlocks]) if (!blocks.some((b) => b.index === k)) chosenBlocks.delete(k);
    if (!userPicked) chosenBlocks.clear();
    if (!chosenBlocks.size) {
      const n = blocks.length;
      const picks = n <= 4 ? blocks : [0.08, 0.4, 0.7, 0.92].map((f) => blocks[Math.round(f * (n - 1))]);
      for (const b of picks) chosenBlocks.add(b.index);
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

  const Ds = () => 2 * summary.geometry.silo_radius;
  function shortLabel(b) {
    return `#${b.index}` + (Number.isFinite(b.height) ? ` h/Ds≈${num(b.height / Ds(), 3)}` : '');
  }

  function blockLabel(b) {
    const h = Number.isFinite(b.height) ? `, h/Ds ≈ ${num(b.height / Ds(), 3)}` : '';
    return `#${b.index} (${b.grains_min}–${b.grains_max} grains${h}, ${b.snapshots} snap.)`;
  }

  const geometry = () => ({ R: summary.geometry.silo_radius, Ds: Ds(), z0: gridZ0(summary) });
  const fieldLabel = (name) => (FIELD_NAMES.find((f) => f[0] === name) || [name, name])[1].replace(/ \(.*\)$/, '');
  async function drawHeatmap() {
    if (!blocks.length || blockSel.value === '') return;
    const name = fieldSel.value;
    const block = Number(blockSel.value);
    heat.setStatus('loading…');
    try {
      const doc = await result(id, 'field', { name, block, size: blockSize });
      heatDoc = doc;
      const z0 = gridZ0(summary);
      const lines = zViews(summary).map((v) => ({ z: z0 + v.h, label: v.label }));
      const b = blocks.find((x) => x.index === block);
      heat.render((w) => fieldMapsOption({ panels: [{ doc, title: `block ${b ? shortLabel(b) : `#${block}`} · ${doc.snapshots} snapshots` }],
        width: w, maxHeight: 820, units: unitSel.value, geometry: geometry(), zLines: lines, name, label: fieldLabel(name), unit: doc.unit }));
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
    try {
      const docs = await Promise.all(chosen.map((b) => result(id, 'field', { name, block: b.index, size: blockSize })));
      if (gen !== stageGen || stopped) return;
      stageDocs = chosen.map((b, i) => ({ b, doc: docs[i] }));
      const z0 = gridZ0(summary);
      const lines = zViews(summary).map((v) => ({ z: z0 + v.h, label: v.label }));
      const range = fieldRange(docs);
      stages.render((w) => fieldMapsOption({ panels: chosen.map((b, i) => ({ doc: docs[i], title: shortLabel(b) })), width: w,
        maxHeight: 700, units: unitSel.value, geometry: geometry(), zLines: lines, name, label: fieldLabel(name),
        unit: docs[0] ? docs[0].unit : '', range, cols: w < 600 ? 2 : null }));
      Object.assign(stages.panel.dataset, { field: name, blocks: chosen.map((b) => b.index).join(','), size: String(blockSize), ready: '1' });
    } catch (e) {
      stages.setStatus(explain(e), true);
    }
  }

  async function drawProfiles() {
    const views = zViews(summary);
    if (!views.length || !blocks.length) return;
    const [kind, ptitle, yName, scaled, name, sign] = PROFILE_KINDS.find((k) => k[0] === kindSel.value);
    const R = summary.geometry.silo_radius;
    if (profilePanels.length !== views.length) {
      profilePanels.forEach((p) => p.dispose());
      clear(profilesGrid);
      profilePanels = views.map((v, i) => {
        const p = chartPanel(`profile-${i}`, v.label, { height: 300,
          csv: () => seriesCsv(p.chart && p.chart.getOption(), 'r/R', p.panel.dataset.y || 'value'),
          meta: runMeta(() => `${p.panel.dataset.title || 'profile'} at ${p.heading.textContent}`, {
            lines: () => [`plane ${p.heading.textContent}; blocks ${p.panel.dataset.blocks} of ${blockSize} grains`],
            stem: () => `${p.panel.dataset.kind}_${v.key}_blocks${(p.panel.dataset.blocks || '').replace(/,/g, '-')}` }) });
        profilesGrid.append(p.panel);
        return p;
      });
    }
    const z0 = gridZ0(summary);
    const chosen = blocks.filter((b) => chosenBlocks.has(b.index));
    await Promise.all(views.map(async (v, i) => {
      const panel = profilePanels[i];
      // Fig. 5 reads v_r at z = d (where the inward flow peaks at r = D/2), not d/2
      const h = name === 'vr' && i === 0 ? summary.geometry.grain_diameter : v.h;
      panel.heading.textContent = name === 'vr' && i === 0 ? 'z = d' : v.label;
      try {
        const top = gridTop(summary);
        if (z0 + h >= top) {
          panel.dispose();
          panel.setHeight(0);
          panel.setStatus(`above the binned grid (top at ${(top * 1000).toFixed(1)} mm)`);
          return;
        }
        panel.setHeight(300);
        const docs = await Promise.all(chosen.map((b) => result(id, 'profile', {
          name, z: z0 + h, block: b.index, size: blockSize, scaled: scaled ? 'true' : undefined })));
        panel.set(lineOption({ xName: 'r / R', yName, xMin: 0, xMax: 1,
          series: docs.map((d, j) => ({ name: shortLabel(chosen[j]), data: gapPairs(d.r, d.values, d.count, (r) => r / R, (y) => sign * y) })) }));
        Object.assign(panel.panel.dataset, { kind, y: yName, name, z: String(z0 + h), title: ptitle,
          blocks: chosen.map((b) => b.index).join(','), size: String(blockSize), ready: '1' });
        panel.setStatus(`${ptitle}, bin at z = ${(docs[0] ? docs[0].z * 1000 : NaN).toFixed(1)} mm`);
      } catch (e) {
        panel.setStatus(explain(e), true);
      }
    }));
  }

  // ---- loop -------------------------------------------------------------
  async function resultsLoop() {
    if (stopped) return;
    if (resultsDirty) await refreshResults();
    if (!stopped && (!job || isRunning(job))) timers.push(setTimeout(resultsLoop, RESULTS_MS));
  }
  pollStatus().then(resultsLoop);
  return () => {
    stopped = true;
    timers.forEach(clearTimeout);
    [flow, pressure, grains, heat, stages, ...profilePanels].forEach((p) => p.dispose());
  };
}
