// The paper's figures (Madrid & Pugnaloni), one page each, for a run or a set
// of runs (a sweep's parent stands for its children):
//   1a  Q/Q_B against h/Ds, one curve per W, vertical lines at the h_fill;
//   1b  bottom pressure against the time since the plug's removal, lines at
//       the h_fill, inset h' against W (log-lin);
//   2   v_z maps of the half silo, free beside forced at the four h_fill;
//   3   v*_z(r) at z = Ds, Ds/2, D/2, d/2 (rows) for the four h_fill
//       (columns), one curve per W, inset: unscaled v_z;
//   4   v_z(r), free beside forced, one curve per h_fill;
//   5   inward radial speed -v_r(r) at z = d, D/2, Ds/2, Ds, free beside forced.
// The column heights h_fill are blocks of grains remaining, the same grains
// for every run. Controls: units (the paper's normalised ones or SI), the
// blocks, the block size, the forced run shown.
import { result, ApiError } from './api.js';
import { el, clear, num, safeName } from './util.js';
import { chartPanel, gridOption, lineOption, fieldMapsOption, fieldRange, PALETTE, refLines, niceRange } from './charts.js';
import { explain, curveLabel, jobLabel, badge } from './jobs-common.js';
import { sceneNameOf } from './scenes.js';
import { defaultBlockSize, gridZ0, series, gapPairs, loadRuns, columnHeight, pool, figurePlanes, plugTime, markDischarges, runProblem } from './views.js';

export const FIGURES = [
  ['1a', 'Fig. 1a', 'Flow rate against column height'],
  ['1b', 'Fig. 1b', 'Bottom pressure against time'],
  ['2', 'Fig. 2', 'v_z maps, free beside forced'],
  ['3', 'Fig. 3', 'v*_z(r) at four planes and four h_fill'],
  ['4', 'Fig. 4', 'v_z(r) through the discharge'],
  ['5', 'Fig. 5', 'radial speed through the discharge'],
];
// A run's legend entry: "(failed)" when it ended early.
const runName = (r) => `${curveLabel(r.job, r.summary)}${r.partial ? ' (failed)' : ''}`;
const HF_COLOURS = ['#1b9e77', '#d95f02', '#7570b3', '#e7298a', '#66a61e', '#e6ab02'];
const figures = (window.__granaryFigures = window.__granaryFigures || {});

export function figureHref(fig, ids, extra = '') {
  return `#/figures/${fig}?jobs=${ids.map(encodeURIComponent).join(',')}${extra}`;
}

export function mount(view, { fig = '1a', params }) {
  let stopped = false;
  const ids = (params.get('jobs') || '').split(',').map((s) => s.trim()).filter(Boolean);
  const units = params.get('units') === 'si' ? 'si' : 'paper';
  const info = el('div', { class: 'muted', id: 'fig-info', role: 'status' }, 'Loading the runs…');
  const warn = el('div', { class: 'errors', id: 'fig-warn', role: 'alert' });
  const q = (over) => {
    const p = new URLSearchParams(params);
    for (const [k, v] of Object.entries(over)) { if (v === null || v === '') p.delete(k); else p.set(k, v); }
    return p.toString().replace(/%2C/g, ',');
  };
  const tabs = el('nav', { class: 'tabs', 'aria-label': 'figures' },
    ...FIGURES.map(([f, short, what]) => el('a', { href: `#/figures/${f}?${q({})}`, class: f === fig ? 'active' : '',
      'aria-current': f === fig ? 'page' : false, title: what }, short)));
  const controls = el('div', { class: 'controls', id: 'fig-controls' });
  const holder = el('div', { id: 'fig-holder' });
  const [, short, what] = FIGURES.find((f) => f[0] === fig) || FIGURES[0];
  view.append(el('h2', {}, `${short}: ${what}`), tabs, info, warn, controls, holder);
  if (!ids.length) {
    info.textContent = 'No runs chosen: open the figures from a run page, a sweep, or runs picked on Compare.';
    return () => {};
  }

  let panel = null;
  (async () => {
    const ctx = await context(ids, params);
    if (stopped) return;
    renderInfo(ctx);
    renderControls(ctx);
    if (!ctx.ok.length) { info.textContent += ' · none of these runs has results to plot'; return; }
    const draw = { '1a': fig1a, '1b': fig1b, 2: fig2, 3: fig3, 4: (c) => figProfiles(c, 4), 5: (c) => figProfiles(c, 5) }[fig];
    panel = await draw(ctx);
  })().catch((e) => {
    info.textContent = explain(e);
    info.classList.add('error');
  });

  // ---- shared context ---------------------------------------------------
  async function context(ids, params) {
    const runs = await markDischarges(await loadRuns(ids));
    // only runs with a discharge are drawn (one that failed before it has
    // empty flow arrays and no plug time: it is listed under the banner)
    const ok = runs.filter((r) => r.summary && r.discharged);
    const ref = ok[0] ? ok[0].summary : null;
    const geo = ref ? {
      d: ref.geometry.grain_diameter, D: 2 * ref.geometry.orifice_radius, Ds: 2 * ref.geometry.silo_radius,
      R: ref.geometry.silo_radius, z0: gridZ0(ref),
    } : null;
    const n0 = Math.min(...ok.map((r) => r.summary.packing.grains).filter(Number.isFinite));
    const size = Number(params.get('size')) > 0 ? Math.round(Number(params.get('size'))) : defaultBlockSize(n0);
    const blocksOf = new Map();
    await Promise.all(ok.map(async (r) => {
      try {
        const doc = await result(r.job.jobID, 'blocks', { size });
        r.n0 = Number.isFinite(doc.grains_at_start) ? doc.grains_at_start : r.summary.packing.grains;
        blocksOf.set(r.job.jobID, (doc.blocks || []).filter((b) => b.snapshots > 0));
      } catch (e) {
        r.n0 = r.summary.packing.grains;
        blocksOf.set(r.job.jobID, []);
      }
    }));
    // The blocks every run has (else those any run has): the h_fill candidates,
    // by the reference run's grains remaining.
    const ref0 = ok[0];
    const refBlocks = ref0 ? blocksOf.get(ref0.job.jobID) : [];
    const all = new Map();
    for (const r of ok) for (const b of blocksOf.get(r.job.jobID)) if (!all.has(b.index)) all.set(b.index, b);
    const inAll = [...all.keys()].filter((k) => ok.every((r) => blocksOf.get(r.job.jobID).some((b) => b.index === k)));
    const candidates = (inAll.length >= 2 ? inAll : [...all.keys()]).sort((a, b) => a - b);
    const describeBlock = (k) => {
      const b = refBlocks.find((x) => x.index === k) || all.get(k);
      const grains = b && Number.isFinite(b.grains_mean) ? b.grains_mean
        : (ref0 ? ref0.n0 - (k + 0.5) * size : NaN);
      const h = b && Number.isFinite(b.height) ? b.height : columnHeight(ref0 && ref0.summary, grains);
      return { k, grains, h, hDs: geo ? h / geo.Ds : NaN };
    };
    let chosen = (params.get('blocks') || '').split(',').filter(Boolean).map(Number).filter((k) => Number.isInteger(k) && k >= 0);
    if (!chosen.length) {
      const n = candidates.length;
      const picks = n <= 4 ? candidates : [0.08, 0.4, 0.7, 0.92].map((f) => candidates[Math.round(f * (n - 1))]);
      chosen = [...new Set(picks)];
    }
    const hfill = chosen.slice(0, 6).map(describeBlock);
    // A run's own block for the same grains remaining (packings may differ).
    const blockFor = (r, hf) => {
      if (!Number.isFinite(hf.grains) || !Number.isFinite(r.n0) || r === ref0) return hf.k;
      return Math.max(0, Math.floor((r.n0 - hf.grains) / size));
    };
    // whether a run reached a block (no request for one it did not: a 400)
    const reached = (r, hf) => (blocksOf.get(r.job.jobID) || []).some((b) => b.index === blockFor(r, hf));
    const free = ok.find((r) => r.w === 0) || null;
    const forcedAll = ok.filter((r) => r.w > 0);
    return { runs, ok, geo, size, candidates: candidates.map(describeBlock), hfill, blockFor, reached, blocksOf, free, forcedAll, units };
  }

  function renderInfo(ctx) {
    clear(info).append(`${ctx.runs.length} run(s): `, ...ctx.runs.flatMap((r, i) => [i ? ', ' : '',
      el('a', { href: `#/run/${encodeURIComponent(r.job.jobID)}` }, jobLabel(r.job, r.summary)), ' ', badge(r.job.status)]));
    clear(warn);
    for (const r of ctx.runs) {
      const why = r.summary ? runProblem(r) : (r.job.status === 'failed' ? runProblem(r) : `no results: ${explain(r.error)}`);
      if (why) warn.append(el('div', { 'data-job': r.job.jobID }, `${jobLabel(r.job, r.summary)} ${why}`));
    }
  }

  function renderControls(ctx) {
    const go = (over) => { location.hash = `#/figures/${fig}?${q(over)}`; };
    const unitSel = el('select', { id: 'fig-units', onchange: () => go({ units: unitSel.value === 'si' ? 'si' : null }) },
      el('option', { value: 'paper', selected: units === 'paper' }, 'paper (h/Ds, r/R, v*_z)'),
      el('option', { value: 'si', selected: units === 'si' }, 'SI (m, m/s)'));
    const blockSels = ctx.hfill.map((hf, j) => el('select', { 'aria-label': `column height ${j + 1}`, class: 'fig-block',
      onchange: () => go({ blocks: blockSels.map((s) => s.value).join(',') }) },
    ...ctx.candidates.map((c) => el('option', { value: String(c.k), selected: c.k === hf.k },
      `h/Ds ≈ ${num(c.hDs, 3)} (#${c.k}, ${Math.round(c.grains)} grains)`))));
    const sizeIn = el('input', { id: 'fig-size', type: 'number', min: '1', step: '1', value: String(ctx.size), style: 'width:7em',
      onchange: () => go({ size: sizeIn.value, blocks: null }) });
    clear(controls).append(el('label', {}, 'Units', unitSel),
      el('label', {}, 'Column heights h_fill (blocks of grains remaining)', el('span', { class: 'checks' }, ...blockSels)),
      el('label', {}, 'Block size (grains)', sizeIn));
    if (['2', '4', '5'].includes(fig) && ctx.forcedAll.length) {
      const want = { 2: 114, 4: 4, 5: 20 }[fig];
      const cur = params.get('forced');
      const pick = ctx.forcedAll.find((r) => r.job.jobID === cur) ||
        [...ctx.forcedAll].sort((a, b) => Math.abs(Math.log(a.w / want)) - Math.abs(Math.log(b.w / want)))[0];
      ctx.forced = pick;
      const sel = el('select', { id: 'fig-forced', onchange: () => go({ forced: sel.value }) },
        ...ctx.forcedAll.map((r) => el('option', { value: r.job.jobID, selected: r === pick }, jobLabel(r.job, r.summary))));
      controls.append(el('label', {}, `Forced run (the paper: W = ${want} W_D)`, sel));
    }
  }

  // ---- helpers ------------------------------------------------------------
  const hLabel = (ctx, hf) => (units === 'paper' ? `h/Ds = ${num(hf.hDs, 3)}` : `h = ${num(hf.h * 1000, 3)} mm`);
  const runNames = (runs) => runs.map((r) => jobLabel(r.job, r.summary)).join('; ');
  const stemOf = (ctx, runs, extra) => {
    const names = [...new Set(runs.map((r) => sceneNameOf(r.job)).filter(Boolean))];
    const ws = runs.map((r) => (r.w > 0 ? `W${num(r.w, 3)}` : 'free')).join('-');
    return `fig${fig}_${names.join('-') || runs.map((r) => r.job.jobID.slice(0, 8)).join('-')}_${ws}${extra ? `_${extra}` : ''}_${units}`;
  };
  const blocksLine = (ctx) => `h_fill: ${ctx.hfill.map((hf) => `${hLabel(ctx, hf)} (block #${hf.k}, ~${Math.round(hf.grains)} grains left)`).join(', ')}; blocks of ${ctx.size} grains`;
  function figurePanel(ctx, id, title, runs, { csv, plane = '', extra = '', height = 420, note = '' }) {
    const p = chartPanel(id, title, { height, csv, note,
      meta: () => ({ title: `${short}: ${title}`, stem: stemOf(ctx, runs, extra),
        lines: [`runs: ${runNames(runs)}`, plane, blocksLine(ctx)].filter(Boolean) }) });
    holder.append(p.panel);
    return p;
  }
  function rememberFigure(data) {
    figures[fig] = { ...data, units, at: Date.now() };
    holder.dataset.ready = '1';
    holder.dataset.fig = fig;
  }

  // ---- Fig. 1a --------------------------------------------------------------
  async function fig1a(ctx) {
    const { ok, geo } = ctx;
    const paper = units === 'paper';
    const docs = await Promise.all(ok.map((r) => result(r.job.jobID, 'flow', { max_points: 3000 }).catch(() => null)));
    const series = ok.map((r, i) => ({ name: runName(r), color: PALETTE[i % PALETTE.length], dashed: r.partial,
      data: docs[i] ? gapPairs(docs[i].height, paper ? docs[i].rate_over_beverloo : docs[i].rate, null,
        (h) => (paper ? h / geo.Ds : h)) : [] }));
    const marks = ctx.hfill.map((hf) => ({ xAxis: paper ? hf.hDs : hf.h, name: hLabel(ctx, hf) }));
    if (paper) marks.push({ yAxis: 1, name: 'Q = Q_B' });
    const p = figurePanel(ctx, 'fig-1a', 'Q/Q_B against h/Ds', ok, { height: 460,
      note: 'One curve per overweight; the discharge runs from right to left. Dashed verticals: the column heights h_fill of Figs. 2–5.',
      csv: () => ({ header: ['run', paper ? 'h/Ds' : 'h (m)', paper ? 'Q/Q_B' : 'Q (grains/s)'],
        rows: series.flatMap((s) => s.data.map(([x, y]) => [s.name, x, y])) }) });
    p.set(lineOption({ xName: paper ? 'h / Ds' : 'h (m)', yName: paper ? 'Q / Q_B' : 'Q (grains/s)', series, markLines: marks }));
    rememberFigure({ series: series.map((s) => ({ name: s.name, data: s.data })), marks, jobs: ok.map((r) => r.job.jobID) });
    return p;
  }

  // ---- Fig. 1b --------------------------------------------------------------
  async function fig1b(ctx) {
    const { ok, geo } = ctx;
    const paper = units === 'paper';
    const flows = await Promise.all(ok.map((r) => result(r.job.jobID, 'flow', { max_points: 50 }).catch(() => null)));
    const sers = await Promise.all(ok.map((r) => series(r.job.jobID, ['bottom_pressure']).catch(() => null)));
    const t0s = flows.map(plugTime);
    const main = ok.map((r, i) => {
      const t0 = t0s[i];
      const s = sers[i];
      const data = s && t0 !== null ? gapPairs(s.time, s.bottom_pressure).filter(([t]) => t >= t0).map(([t, v]) => [t - t0, v]) : [];
      const blocks = ctx.blocksOf.get(r.job.jobID) || [];
      // this run's h_fill as times: the middle of its block's snapshots
      const lines = ctx.hfill.map((hf) => {
        const b = blocks.find((x) => x.index === ctx.blockFor(r, hf));
        return b && t0 !== null ? { name: '', value: (b.time_min + b.time_max) / 2 - t0 } : null;
      }).filter(Boolean);
      const colour = PALETTE[i % PALETTE.length];
      return { name: runName(r), color: colour, data, dashed: r.partial,
        markLine: lines.length ? { ...refLines(lines, { axis: 'xAxis', color: colour }), label: { show: false } } : undefined };
    });
    const onset = ok.filter((r) => r.w > 0 && r.summary.derived && Number.isFinite(r.summary.derived.onset_height))
      .map((r) => [r.w, paper ? r.summary.derived.onset_height / geo.Ds : r.summary.derived.onset_height]);
    const noOnset = ok.filter((r) => r.w > 0 && !(r.summary.derived && Number.isFinite(r.summary.derived.onset_height)));
    const width = () => p.width;
    const p = figurePanel(ctx, 'fig-1b', 'Bottom pressure against t − t_plug', ok, { height: 480,
      note: 't from the plug\'s removal (the discharge stage\'s begin time) in each run. Dashed verticals in each run\'s colour: when that run held the grains of each h_fill. Inset: h\' (the height where Q starts to rise) against W, log-lin; forced runs only.',
      csv: () => ({ header: ['curve', 'x', 'y'], rows: [...main.flatMap((s) => s.data.map(([x, y]) => [`${s.name}: t - t_plug (s), P (Pa)`, x, y])),
        ...onset.map(([w, h]) => [paper ? 'inset: W/W_D, h\'/Ds' : 'inset: W/W_D, h\' (m)', w, h])] }) });
    p.render((w) => {
      const base = lineOption({ xName: 't − t_plug (s)', yName: 'bottom pressure P (Pa)', series: main });
      const iw = Math.max(150, Math.min(300, w * 0.32));
      const ih = 150;
      base.grid = [base.grid, { right: 30, top: 58, width: iw, height: ih, show: true, backgroundColor: 'rgba(255,255,255,0.95)', borderColor: '#999' }];
      base.xAxis = [base.xAxis, { gridIndex: 1, type: 'log', name: 'W / W_D', nameLocation: 'middle', nameGap: 18, nameTextStyle: { fontSize: 10 },
        axisLabel: { fontSize: 9 }, splitLine: { show: false } }];
      base.yAxis = [base.yAxis, { gridIndex: 1, type: 'value', scale: true, name: paper ? 'h\' / Ds' : 'h\' (m)', nameLocation: 'middle',
        nameGap: 34, nameTextStyle: { fontSize: 10 }, axisLabel: { fontSize: 9 }, splitNumber: 3, splitLine: { show: false } }];
      base.series.push({ type: 'line', name: 'h\' (inset)', xAxisIndex: 1, yAxisIndex: 1, data: onset.sort((a, b) => a[0] - b[0]),
        symbolSize: 7, color: '#333', lineStyle: { width: 1 } });
      base.title = { text: onset.length ? 'h\' against W' : 'h\' against W: no forced run with a rise', left: w - 30 - iw / 2, top: 40,
        textAlign: 'center', textStyle: { fontSize: 10, fontWeight: 'normal' } };
      base.legend.data = main.map((s) => s.name);
      return { option: base, height: 480 };
    });
    if (noOnset.length) p.setStatus(`no rise measured: ${noOnset.map((r) => curveLabel(r.job, r.summary)).join(', ')}`);
    rememberFigure({ series: main.map((s) => ({ name: s.name, data: s.data })), onset, t0: t0s, jobs: ok.map((r) => r.job.jobID) });
    void width;
    return p;
  }

  // ---- Fig. 2 ---------------------------------------------------------------
  async function fig2(ctx) {
    const { geo } = ctx;
    const pair = [ctx.free, ctx.forced || ctx.forcedAll[ctx.forcedAll.length - 1]].filter(Boolean);
    const shown = pair.length ? pair : ctx.ok.slice(0, 2);
    const cells = [];
    for (const hf of ctx.hfill) for (const r of shown) cells.push({ r, hf });
    const docs = await pool(cells, 4, ({ r, hf }) => (!ctx.reached(r, hf) ? { error: { status: 400 } }
      : result(r.job.jobID, 'field', { name: 'vz', block: ctx.blockFor(r, hf), size: ctx.size }).catch((e) => ({ error: e }))));
    const panels = cells.map((c, i) => ({
      doc: docs[i] && !docs[i].error ? docs[i] : null,
      empty: docs[i] && docs[i].error ? (docs[i].error.status === 400 ? 'not reached' : explain(docs[i].error)) : '',
      title: runName(c.r),
    }));
    const groups = ctx.hfill.map((hf, j) => ({ title: hLabel(ctx, hf), first: j * shown.length, span: shown.length }));
    const range = fieldRange(panels.map((x) => x.doc));
    const z0 = geo.z0;
    const zLines = figurePlanes(ctx.ok[0].summary).map((v) => ({ z: z0 + v.h, label: v.label.replace('z = ', '') }));
    const p = figurePanel(ctx, 'fig-2', 'v_z(r, z) of the half silo, free beside forced', shown, { height: 700,
      note: 'Azimuthal averages over each block\'s snapshots, true aspect, one colour scale: white is stagnant, dark blue fast downward flow (dark red: upward). Red lines: the z_view planes. Blank bins held no grain.',
      csv: () => ({ header: ['run', 'h_fill', 'r (m)', 'z (m)', 'v_z (m/s)', 'count'],
        rows: panels.flatMap((x, i) => (x.doc ? x.doc.z.flatMap((z, iz) => x.doc.r.map((rr, ir) => [curveLabel(cells[i].r.job), hLabel(ctx, cells[i].hf), rr, z, x.doc.count[iz][ir] > 0 ? x.doc.values[iz][ir] : null, x.doc.count[iz][ir]])) : [])) }) });
    p.render((w) => {
      const narrow = w < 700;
      return fieldMapsOption({ panels, width: w, units, name: 'vz', label: 'v_z', unit: 'm/s', range,
        geometry: { R: geo.R, Ds: geo.Ds, z0: geo.z0 }, zLines, cols: narrow ? shown.length : null, maxHeight: narrow ? 2400 : 1400, groups });
    });
    rememberFigure({ panels: panels.map((x, i) => ({ job: cells[i].r.job.jobID, block: ctx.blockFor(cells[i].r, cells[i].hf), size: ctx.size, has: !!x.doc })) });
    return p;
  }

  // ---- Fig. 3 ---------------------------------------------------------------
  async function fig3(ctx) {
    const { ok, geo } = ctx;
    const paper = units === 'paper';
    const planes = figurePlanes(ok[0].summary).slice().reverse(); // top row z = Ds
    const jobs = [];
    for (const pl of planes) for (const hf of ctx.hfill) for (const r of ok) jobs.push({ pl, hf, r, scaled: paper });
    const lastHf = ctx.hfill[ctx.hfill.length - 1];
    const d2 = planes[planes.length - 1];
    if (paper) for (const r of ok) jobs.push({ pl: d2, hf: lastHf, r, scaled: false, inset: true });
    const docs = await pool(jobs, 6, (j) => (!ctx.reached(j.r, j.hf) ? null : result(j.r.job.jobID, 'profile', { name: 'vz', z: geo.z0 + j.pl.h,
      block: ctx.blockFor(j.r, j.hf), size: ctx.size, scaled: j.scaled ? 'true' : undefined }).catch(() => null)));
    const fx = (x) => (paper ? x / geo.R : x);
    const curve = (j, doc, i) => ({ name: runName(j.r), color: PALETTE[ok.indexOf(j.r) % PALETTE.length], dashed: j.r.partial,
      data: doc ? gapPairs(doc.r, doc.values, doc.count, fx) : [], idx: i });
    const cells = [];
    const readback = [];
    planes.forEach((pl, pi) => ctx.hfill.forEach((hf, hi) => {
      const mine = jobs.map((j, i) => [j, i]).filter(([j]) => !j.inset && j.pl === pl && j.hf === hf);
      const series = mine.map(([j, i]) => curve(j, docs[i], i));
      const has = series.some((s) => s.data.some((x) => x[1] !== null));
      const cell = { series, xName: paper ? 'r / R' : 'r (m)', yName: paper ? 'v*_z' : 'v_z (m/s)', xMin: 0, xMax: paper ? 1 : geo.R,
        empty: has ? '' : 'no grains at this plane', title: '' };
      if (paper && pi === planes.length - 1 && hi === ctx.hfill.length - 1) {
        const ins = jobs.map((j, i) => [j, i]).filter(([j]) => j.inset);
        cell.inset = { series: ins.map(([j, i]) => curve(j, docs[i], i)), xName: 'r/R', yName: 'v_z (m/s)', xMin: 0, xMax: 1, title: 'unscaled' };
      }
      cells.push(cell);
      mine.forEach(([j, i]) => readback.push({ job: j.r.job.jobID, plane: pl.key, z: geo.z0 + pl.h, block: ctx.blockFor(j.r, j.hf),
        size: ctx.size, scaled: j.scaled, data: curve(j, docs[i], i).data }));
    }));
    // One y range per row (a plane), so the h_fill compare at a glance.
    planes.forEach((pl, pi) => {
      let lo = Infinity; let hi = -Infinity;
      for (let k = 0; k < ctx.hfill.length; k++) for (const s of cells[pi * ctx.hfill.length + k].series) for (const [, y] of s.data) if (y !== null) { lo = Math.min(lo, y); hi = Math.max(hi, y); }
      const nr = niceRange(lo, hi);
      for (let k = 0; k < ctx.hfill.length; k++) Object.assign(cells[pi * ctx.hfill.length + k], { yMin: nr.min, yMax: nr.max, yStep: nr.step });
    });
    const p = figurePanel(ctx, 'fig-3', paper ? 'v*_z(r) = v_z(r)/v_z(0,0) at the z_view planes' : 'v_z(r) at the z_view planes', ok, {
      plane: `rows: ${planes.map((x) => x.label).join(', ')}`, height: 900,
      note: 'Rows: z_view (top: z = Ds); columns: the column heights h_fill; one curve per overweight. Gaps: bins without grains. Inset (bottom right): v_z before scaling.',
      csv: () => ({ header: ['plane', 'h_fill', 'run', paper ? 'r/R' : 'r (m)', paper ? 'v*_z' : 'v_z (m/s)'],
        rows: cells.flatMap((c, ci) => c.series.flatMap((s) => s.data.map(([x, y]) => [planes[Math.floor(ci / ctx.hfill.length)].label, hLabel(ctx, ctx.hfill[ci % ctx.hfill.length]), s.name, x, y]))) }) });
    p.render((w) => {
      const cols = w < 700 ? 1 : ctx.hfill.length;
      const cellsN = cols === 1 ? cells.map((c, ci) => ({ ...c, title: `${planes[Math.floor(ci / ctx.hfill.length)].label} · ${hLabel(ctx, ctx.hfill[ci % ctx.hfill.length])}` })) : cells;
      return gridOption({ cells: cellsN, cols, width: w, cellHeight: cols === 1 ? 240 : 215,
        colTitles: cols > 1 ? ctx.hfill.map((hf) => hLabel(ctx, hf)) : null,
        rowTitles: cols > 1 ? planes.map((x) => x.label.replace('z = ', '')) : null });
    });
    rememberFigure({ curves: readback, planes: planes.map((x) => x.key), hfill: ctx.hfill });
    return p;
  }

  // ---- Figs. 4 and 5 ----------------------------------------------------------
  async function figProfiles(ctx, n) {
    const { ok, geo } = ctx;
    const paper = units === 'paper';
    const radial = n === 5;
    const planes = figurePlanes(ok[0].summary, { radial }).slice().reverse();
    const pair = [ctx.free, ctx.forced].filter(Boolean);
    const cols = pair.length ? pair : ok.slice(0, 2);
    const jobs = [];
    for (const pl of planes) for (const r of cols) for (const hf of ctx.hfill) jobs.push({ pl, r, hf });
    const docs = await pool(jobs, 6, (j) => (!ctx.reached(j.r, j.hf) ? null : result(j.r.job.jobID, 'profile', { name: radial ? 'vr' : 'vz', z: geo.z0 + j.pl.h,
      block: ctx.blockFor(j.r, j.hf), size: ctx.size }).catch(() => null)));
    const fx = (x) => (paper ? x / geo.R : x);
    const fy = radial ? (y) => -y : (y) => y;
    const yName = radial ? '−v_r (m/s), inward' : 'v_z (m/s)';
    const cells = [];
    const readback = [];
    planes.forEach((pl) => cols.forEach((r) => {
      const series = ctx.hfill.map((hf, hi) => {
        const i = jobs.findIndex((j) => j.pl === pl && j.r === r && j.hf === hf);
        const doc = docs[i];
        const data = doc ? gapPairs(doc.r, doc.values, doc.count, fx, fy) : [];
        readback.push({ job: r.job.jobID, plane: pl.key, z: geo.z0 + pl.h, block: ctx.blockFor(r, hf), size: ctx.size, data, sign: radial ? -1 : 1 });
        return { name: hLabel(ctx, hf), color: HF_COLOURS[hi % HF_COLOURS.length], data, dashed: r.partial };
      }).filter((s) => s.data.some((x) => x[1] !== null));
      cells.push({ series, xName: paper ? 'r / R' : 'r (m)', yName, xMin: 0, xMax: paper ? 1 : geo.R,
        empty: series.length ? '' : 'no grains at this plane (above the column)',
        marks: radial && pl.key === 'd' ? refLines([{ name: 'r = D/2', value: fx(geo.D / 2) }], { axis: 'xAxis', color: '#777' }) : undefined });
    }));
    const title = radial ? 'inward radial speed −v_r(r), free beside forced' : 'v_z(r), free beside forced';
    const p = figurePanel(ctx, `fig-${n}`, title, cols, {
      plane: `rows: ${planes.map((x) => x.label).join(', ')}`, height: 900,
      note: radial ? 'Plotted: −v_r, so inward flow (towards the axis) is positive and its maximum at r = D/2 (z = d) reads as a maximum. One curve per column height; a plane above the column has no curve.'
        : 'Left: the free discharge; right: the forced one. One curve per column height h_fill; a plane above the column has no curve.',
      csv: () => ({ header: ['plane', 'run', 'h_fill', paper ? 'r/R' : 'r (m)', yName],
        rows: cells.flatMap((c, ci) => c.series.flatMap((s) => s.data.map(([x, y]) => [planes[Math.floor(ci / cols.length)].label, curveLabel(cols[ci % cols.length].job), s.name, x, y]))) }) });
    p.render((w) => {
      const k = w < 560 ? 1 : cols.length;
      const cellsN = cells.map((c, ci) => ({ ...c, title: k === 1 ? `${planes[Math.floor(ci / cols.length)].label} · ${runName(cols[ci % cols.length])}` : '' }));
      // one y range per row
      for (let pi = 0; pi < planes.length; pi++) {
        let lo = Infinity; let hi = -Infinity;
        for (let c = 0; c < cols.length; c++) for (const s of cellsN[pi * cols.length + c].series) for (const [, y] of s.data) if (y !== null) { lo = Math.min(lo, y); hi = Math.max(hi, y); }
        const nr = niceRange(lo, hi);
        for (let c = 0; c < cols.length; c++) Object.assign(cellsN[pi * cols.length + c], { yMin: nr.min, yMax: nr.max, yStep: nr.step });
      }
      return gridOption({ cells: cellsN, cols: k, width: w, cellHeight: 220,
        colTitles: k > 1 ? cols.map(runName) : null,
        rowTitles: k > 1 ? planes.map((x) => x.label.replace('z = ', '')) : null });
    });
    rememberFigure({ curves: readback, planes: planes.map((x) => x.key), hfill: ctx.hfill, columns: cols.map((r) => r.job.jobID) });
    return p;
  }

  return () => {
    stopped = true;
    if (panel) panel.dispose();
    delete figures[fig];
  };
}

export { safeName, ApiError };
