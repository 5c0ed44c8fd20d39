// ECharts panels: a titled box with PNG, SVG and CSV export, and option
// builders (line charts, small multiples of line charts on one canvas, field
// maps in true aspect). Every chart is registered in window.__granaryCharts
// under its id, so tests (and curious users in the console) can read back
// exactly what is plotted.
//
// Layout rules: the top band of every chart (TOP px) holds only the zoom and
// restore icons; legends go below the plot; line labels sit at the plot's left
// end. Updates of a line chart keep the user's zoom (a merge of the new series,
// not a rebuild); plots laid out for their width are drawn anew.
import { el, download, toCsv, safeName, num, niceRange } from './util.js';

export { niceRange };

const registry = (window.__granaryCharts = window.__granaryCharts || {});
// Tableau-like colours, distinguishable in print and for most colour-blind readers.
export const PALETTE = ['#1f77b4', '#ff7f0e', '#9467bd', '#d62728', '#2ca02c', '#8c564b', '#e377c2',
  '#17becf', '#bcbd22', '#7f7f7f'];
export const TOP = 34;

// meta(): {title, lines: [text...], stem} for exports: the figure's title, the
// runs, plane and blocks, and the file name's stem.
export function chartPanel(id, title, { height = 320, csv = null, note = '', meta = null } = {}) {
  const box = el('div', { class: 'chart', style: `height:${height}px`, dataset: { chart: id } });
  const status = el('span', { class: 'chart-status', role: 'status' });
  const btn = (label, what, fn) => el('button', { type: 'button', class: 'small', title: what,
    'aria-label': `${what}: ${title}`, onclick: fn }, label);
  const heading = el('h3', {}, title);
  const panel = el('section', { class: 'panel', id: `panel-${id}` },
    el('header', {}, heading, status, el('span', { class: 'spacer' }),
      btn('PNG', 'Save the plot as PNG', () => saveImage('png')),
      btn('SVG', 'Save the plot as SVG (vector, for papers)', () => saveImage('svg')),
      csv ? btn('CSV', 'Save the plotted data as CSV', () => saveCsv()) : null),
    note ? el('p', { class: 'note' }, note) : null,
    box);
  let chart = null;
  let layout = null; // width -> {option, height}: redone when the box is resized
  let lastWidth = 0;
  let shape = '';
  const describe = () => {
    const m = (meta && meta()) || {};
    return { title: m.title || title, lines: m.lines || [], stem: m.stem || `${id}` };
  };
  function apply(option, rebuild = false) {
    if (!chart) {
      chart = window.echarts.init(box, null, { renderer: 'canvas' });
      registry[id] = chart;
      new ResizeObserver(() => {
        if (!chart) return;
        const w = box.clientWidth;
        if (layout && Math.abs(w - lastWidth) > 2) draw();
        else chart.resize();
      }).observe(box);
    }
    // The same grids and axes: merge the series so the zoom stays; else rebuild.
    const s = shapeOf(option);
    if (s === shape && !rebuild) chart.setOption(option, { replaceMerge: ['series', 'title', 'graphic'] });
    else chart.setOption(option, { notMerge: true });
    shape = s;
  }
  function draw() {
    lastWidth = box.clientWidth || 600;
    const { option, height: h } = layout(lastWidth);
    if (h && Math.abs(box.clientHeight - h) > 1) {
      box.style.height = `${Math.round(h)}px`;
      if (chart) chart.resize();
    }
    // laid out for the width (small multiples, field maps): drawn anew, as a
    // merge of moved grids can leave a series without its axes
    apply(option, true);
  }
  const api = {
    panel,
    id,
    heading,
    setStatus(text, isError = false) {
      status.textContent = text || '';
      status.classList.toggle('error', !!isError);
    },
    set(option) {
      layout = null;
      apply(option);
      api.setStatus('');
    },
    // fn(width px) -> {option, height px}: for plots whose shape follows the width.
    render(fn) {
      layout = fn;
      draw();
      api.setStatus('');
    },
    setHeight(px) {
      box.style.height = `${Math.round(px)}px`;
      if (chart) chart.resize();
    },
    get chart() {
      return chart;
    },
    get width() {
      return box.clientWidth || 600;
    },
    dispose() {
      if (chart) chart.dispose();
      chart = null;
      shape = '';
      if (registry[id]) delete registry[id];
    },
    describe,
    exportImage: (type) => exportImage(chart, box, describe(), type),
  };
  async function saveImage(type) {
    if (!chart) return;
    const d = describe();
    const out = await exportImage(chart, box, d, type);
    download(`${safeName(d.stem)}.${type}`, out, type === 'svg' ? 'image/svg+xml' : 'image/png');
  }
  function saveCsv() {
    if (!csv) return;
    const data = csv();
    if (!data) return;
    const d = describe();
    const head = [d.title, ...d.lines].map((l) => `# ${l}`).join('\n');
    download(`${safeName(d.stem)}.csv`, `${head}\n${toCsv(data.header, data.rows)}`);
  }
  return api;
}

function shapeOf(o) {
  const n = (x) => (Array.isArray(x) ? x.length : x ? 1 : 0);
  const types = (x) => (Array.isArray(x) ? x : x ? [x] : []).map((a) => a.type || 'value').join('');
  return `${n(o.grid)}:${types(o.xAxis)}:${types(o.yAxis)}:${n(o.visualMap)}:${o.legend ? 1 : 0}`;
}

// The chart as it is on screen (zoom included, without the icons) with the
// title and a few lines above it: a data: URL (png) or SVG text.
export async function exportImage(chart, box, { title, lines }, type = 'png') {
  const w = box.clientWidth || 800;
  const h = box.clientHeight || 400;
  const holder = el('div', { style: `position:absolute;left:-20000px;top:0;width:${w}px;height:${h}px` });
  document.body.append(holder);
  const opt = chart.getOption();
  opt.toolbox = [{ show: false }];
  opt.animation = false;
  const off = window.echarts.init(holder, null, { renderer: type === 'svg' ? 'svg' : 'canvas', width: w, height: h });
  try {
    off.setOption(opt, { notMerge: true });
    const all = [title, ...lines].filter(Boolean);
    const lineH = 16;
    const band = 10 + all.length * lineH;
    if (type === 'svg') {
      const inner = off.renderToSVGString();
      const esc = (s) => String(s).replace(/&/g, '&amp;').replace(/</g, '&lt;');
      const texts = all.map((t, i) => `<text x="8" y="${14 + i * lineH}" font-family="sans-serif" ` +
        `font-size="${i ? 11 : 13}" font-weight="${i ? 'normal' : 'bold'}" fill="#222">${esc(t)}</text>`).join('');
      return `<?xml version="1.0" encoding="UTF-8"?>\n<svg xmlns="http://www.w3.org/2000/svg" ` +
        `width="${w}" height="${h + band}" viewBox="0 0 ${w} ${h + band}"><rect width="100%" height="100%" fill="#fff"/>` +
        `${texts}<g transform="translate(0 ${band})">${inner.replace(/^<\?xml[^>]*>/, '')}</g></svg>`;
    }
    const ratio = 2;
    const url = off.getDataURL({ type: 'png', pixelRatio: ratio, backgroundColor: '#fff' });
    const img = await new Promise((resolve, reject) => {
      const i = new Image();
      i.onload = () => resolve(i);
      i.onerror = reject;
      i.src = url;
    });
    const canvas = document.createElement('canvas');
    canvas.width = w * ratio;
    canvas.height = (h + band) * ratio;
    const g = canvas.getContext('2d');
    g.scale(ratio, ratio);
    g.fillStyle = '#fff';
    g.fillRect(0, 0, w, h + band);
    g.fillStyle = '#222';
    all.forEach((t, i) => {
      g.font = `${i ? '' : 'bold '}${i ? 11 : 13}px sans-serif`;
      g.fillText(t, 8, 14 + i * lineH, w - 16);
    });
    g.drawImage(img, 0, band, w, h);
    return canvas.toDataURL('image/png');
  } finally {
    off.dispose();
    holder.remove();
  }
}

const axisStyle = {
  nameLocation: 'middle',
  nameGap: 30,
  nameTextStyle: { fontWeight: 'bold' },
  splitLine: { lineStyle: { color: '#eee' } },
};
const toolbox = (right = 6) => ({ right, top: 2, itemSize: 14,
  feature: { dataZoom: { yAxisIndex: 'none', title: { zoom: 'zoom a box', back: 'undo zoom' } },
    restore: { title: 'restore' } } });
const tick = (v) => String(Number(Number(v).toPrecision(3)));
const tooltipFmt = (v) => (typeof v === 'number' ? Number(v.toPrecision(4)) : v);

// One line-chart series: gaps (null) break the line.
function lineSeries(s, i, extra = {}) {
  return {
    type: 'line',
    name: s.name,
    data: s.data,
    color: s.color,
    showSymbol: s.symbols !== undefined ? s.symbols : s.data.length < 40,
    symbolSize: 5,
    connectNulls: false,
    lineStyle: { width: 1.6, type: s.dashed ? 'dashed' : 'solid' },
    markLine: s.markLine,
    z: 2,
    ...extra,
  };
}

// A dashed reference line's markLine: label at the plot's left end, above the
// line, clear of the icons and the legend.
export function refLines(lines, { color = '#c00', axis = 'yAxis' } = {}) {
  if (!lines.length) return undefined;
  return {
    symbol: 'none', silent: true, animation: false,
    label: { formatter: '{b}', position: axis === 'yAxis' ? 'insideStartTop' : 'insideEndTop',
      color, fontSize: 10, textBorderColor: '#fff', textBorderWidth: 2 },
    lineStyle: { color, type: 'dashed', width: 1 },
    data: lines.map((l) => ({ name: l.name, [axis]: l.value })),
  };
}

// series: [{name, data: [[x, y|null], ...], dashed?, color?}]; markLines:
// [{yAxis|xAxis: value, name}] (drawn with the first series).
export function lineOption({ xName, yName, series, xLog = false, yLog = false, xInverse = false,
  legend = true, markLines = [], xMin, xMax }) {
  const showLegend = legend && series.length > 0;
  const ymarks = markLines.filter((m) => m.yAxis !== undefined).map((m) => ({ name: m.name, value: m.yAxis }));
  const xmarks = markLines.filter((m) => m.xAxis !== undefined).map((m) => ({ name: m.name, value: m.xAxis }));
  const marks = [refLines(ymarks), refLines(xmarks, { axis: 'xAxis', color: '#555' })];
  return {
    animation: false,
    color: PALETTE,
    grid: { left: 64, right: 18, top: TOP, bottom: showLegend ? 74 : 48, containLabel: false },
    tooltip: { trigger: 'axis', valueFormatter: tooltipFmt },
    legend: showLegend ? { type: 'scroll', bottom: 2, left: 8, right: 8 } : undefined,
    toolbox: toolbox(),
    dataZoom: [{ type: 'inside', filterMode: 'none' }],
    xAxis: { type: xLog ? 'log' : 'value', name: xName, inverse: xInverse, scale: true, min: xMin, max: xMax,
      interval: xMin === 0 && xMax === 1 ? 0.2 : undefined, ...axisStyle },
    yAxis: { type: yLog ? 'log' : 'value', name: yName, scale: true, ...axisStyle, nameGap: 46 },
    series: series.map((s, i) => lineSeries(s, i, i === 0 && mergeMarks(marks) ? { markLine: mergeMarks(marks) } : {})),
  };
}

function mergeMarks(marks) {
  const m = marks.filter(Boolean);
  if (!m.length) return undefined;
  if (m.length === 1) return m[0];
  // one markLine per series: the horizontal lines' style, both sets of data
  return { ...m[0], data: [...m[0].data, ...m[1].data] };
}

// Small multiples of line charts on one canvas (one export holds the figure):
// cells [{title, series: [{name, data, color, dashed}], xName, yName, yMin,
// yMax, xMin, xMax, inset?: {series, xName, yName, title}}] laid out in `cols`
// columns; one legend (by series name) below all. Returns {option, height}.
export function gridOption({ cells, cols, width, cellHeight = 230, legend = true, colTitles = null,
  rowTitles = null, xLog = false }) {
  const left = rowTitles ? 44 : 8;
  const colW = (width - left - 8) / cols;
  const rows = Math.ceil(cells.length / cols);
  const head = TOP + (colTitles ? 18 : 0);
  const legendH = legend ? 30 : 0;
  const height = head + rows * cellHeight + legendH + 8;
  const grids = [];
  const xAxes = [];
  const yAxes = [];
  const series = [];
  const titles = [];
  const addCell = (c, x, y, w, h, isInset) => {
    const gi = grids.length;
    grids.push({ left: x, top: y, width: w, height: h, containLabel: false,
      ...(isInset ? { backgroundColor: 'rgba(255,255,255,0.92)', borderColor: '#999', borderWidth: 1, show: true } : {}) });
    xAxes.push({ gridIndex: gi, type: xLog ? 'log' : 'value', name: c.xName, scale: true, min: c.xMin, max: c.xMax,
      interval: c.xMin === 0 && c.xMax === 1 ? (isInset ? 0.5 : 0.25) : undefined,
      ...axisStyle, nameGap: isInset ? 16 : 22, nameTextStyle: { fontWeight: isInset ? 'normal' : 'bold', fontSize: isInset ? 9 : 11 },
      axisLabel: { fontSize: isInset ? 8 : 10, hideOverlap: true }, splitNumber: isInset ? 2 : 4 });
    yAxes.push({ gridIndex: gi, type: 'value', name: c.yName, scale: true, min: c.yMin, max: c.yMax, interval: c.yStep,
      ...axisStyle, nameGap: isInset ? 26 : 50, nameTextStyle: { fontWeight: isInset ? 'normal' : 'bold', fontSize: isInset ? 9 : 11 },
      axisLabel: { fontSize: isInset ? 8 : 10, hideOverlap: true }, splitNumber: isInset ? 2 : 4 });
    if (c.title) {
      titles.push({ text: c.title, left: x + w / 2, top: y - (isInset ? 13 : 16), textAlign: 'center',
        textStyle: { fontSize: isInset ? 9 : 11, fontWeight: isInset ? 'normal' : 'bold' } });
    }
    for (const s of c.series) {
      series.push(lineSeries(s, series.length, { xAxisIndex: gi, yAxisIndex: gi,
        markLine: s.markLine, showSymbol: isInset ? false : s.data.length < 25, symbolSize: 4 }));
    }
    if (c.marks) series.push({ type: 'line', data: [], xAxisIndex: gi, yAxisIndex: gi, markLine: c.marks, silent: true });
    if (c.empty) {
      titles.push({ text: c.empty, left: x + w / 2, top: y + h / 2 - 8, textAlign: 'center',
        textStyle: { fontSize: 11, fontWeight: 'normal', color: '#888' } });
    }
  };
  cells.forEach((c, i) => {
    const r = Math.floor(i / cols);
    const k = i % cols;
    const x = left + k * colW + 60;
    const y = head + r * cellHeight + 20;
    const w = colW - 72;
    const h = cellHeight - 62;
    addCell(c, x, y, w, h, false);
    if (c.inset) {
      const iw = Math.max(70, w * 0.42);
      const ih = Math.max(50, h * 0.42);
      addCell(c.inset, x + w - iw - 4, y + 16, iw, ih, true);
    }
  });
  (colTitles || []).forEach((t, k) => titles.push({ text: t, left: left + k * colW + colW / 2 + 20, top: TOP - 4,
    textAlign: 'center', textStyle: { fontSize: 12, fontWeight: 'bold', color: '#333' } }));
  (rowTitles || []).forEach((t, r) => titles.push({ text: t, left: 2, top: head + r * cellHeight + cellHeight / 2 - 20,
    textStyle: { fontSize: 11, fontWeight: 'bold', color: '#333', width: 42, overflow: 'break' } }));
  return {
    height,
    option: {
      animation: false,
      color: PALETTE,
      title: titles,
      grid: grids,
      xAxis: xAxes,
      yAxis: yAxes,
      tooltip: { trigger: 'axis', valueFormatter: tooltipFmt },
      legend: legend ? { type: 'scroll', bottom: 4, left: 8, right: 8 } : undefined,
      toolbox: toolbox(),
      dataZoom: [{ type: 'inside', filterMode: 'none', xAxisIndex: xAxes.map((_, i) => i) }],
      series,
    },
  };
}

// Colour maps. Signed velocities: diverging, centred on 0, stagnant white,
// fast dark (down blue, up red). Other fields: sequential, empty light.
const DIVERGING = ['#08306b', '#2171b5', '#6baed6', '#c6dbef', '#f7f7f7', '#fcbba1', '#fb6a4a', '#cb181d', '#67000d'];
const SEQUENTIAL = ['#ffffd9', '#c7e9b4', '#7fcdbb', '#41b6c4', '#1d91c0', '#225ea8', '#0c2c84'];
export function isSigned(name) {
  return name === 'vz' || name === 'vr';
}

// The highest bin row that holds grains in any of the docs (so an empty upper
// silo is not drawn), at least `minRows`.
export function filledRows(docs, minRows = 1) {
  let top = 0;
  for (const f of docs) {
    if (!f) continue;
    for (let iz = f.nz - 1; iz >= 0; iz--) {
      if (f.count[iz].some((c) => c > 0)) { top = Math.max(top, iz + 1); break; }
    }
  }
  return Math.max(minRows, top);
}

// Field maps of the half silo in true aspect, several on one canvas with one
// colour scale (and one colour bar). panels: [{doc, title}]; geometry for the
// unit choice: {R, Ds, z0}; units 'paper' (r/R, z/Ds) or 'si' (mm).
// zLines: [{z (m, absolute), label}]. Bins without grains are left blank.
// Each point is [r, z, value, ir, iz] in the plotted units.
export function fieldMapsOption({ panels, width, maxHeight = 760, units = 'paper', geometry, zLines = [],
  range = null, label = '', unit = '', name = 'vz', cols = null, groups = [] }) {
  const docs = panels.map((p) => p.doc).filter(Boolean);
  const ref = docs[0];
  const nz = filledRows(docs, Math.min(ref ? ref.nz : 1, 4));
  const nr = ref ? ref.nr : 1;
  const bin = ref ? ref.bin_size : 1;
  const z0 = ref ? ref.z0 : 0;
  const n = panels.length;
  const perRow = cols || n;
  const rowsN = Math.ceil(n / perRow);
  const gapX = 58;
  const left = 8;
  const barH = 58;
  const head = TOP + 22 + (groups.length ? 18 : 0);
  // plot width from the space, then capped by the height: true aspect (square bins)
  let pw = Math.max(40, (width - left - 16) / perRow - gapX);
  let ph = pw * nz / nr;
  const maxPh = (maxHeight - head - barH) / rowsN - 40;
  if (ph > maxPh) { ph = Math.max(60, maxPh); pw = ph * nr / nz; }
  const R = geometry.R || nr * bin;
  const Ds = geometry.Ds || 2 * R;
  const rs = units === 'paper' ? (x) => x / R : (x) => x * 1000;
  const zs = units === 'paper' ? (z) => (z - geometry.z0) / Ds : (z) => (z - geometry.z0) * 1000;
  const rName = units === 'paper' ? 'r/R' : 'r (mm)';
  const zName = units === 'paper' ? 'z/Ds' : 'z (mm)';
  let lo = Infinity;
  let hi = -Infinity;
  for (const f of docs) {
    for (let iz = 0; iz < f.nz; iz++) for (let ir = 0; ir < f.nr; ir++) {
      const v = f.values[iz][ir];
      if (v === null || !(f.count[iz][ir] > 0)) continue;
      lo = Math.min(lo, v);
      hi = Math.max(hi, v);
    }
  }
  if (range) [lo, hi] = range;
  if (!Number.isFinite(lo)) { lo = 0; hi = 1; }
  const signed = isSigned(name);
  if (signed) { const m = Math.max(Math.abs(lo), Math.abs(hi)) || 1e-12; lo = -m; hi = m; }
  if (lo === hi) hi = lo + 1e-12;
  const grids = [];
  const xAxes = [];
  const yAxes = [];
  const series = [];
  const titles = [];
  const xMax = rs(nr * bin);
  const zMin = zs(z0);
  const zMax = zs(z0 + nz * bin);
  const sym = [pw / nr + 0.7, ph / nz + 0.7];
  const usedW = perRow * (pw + gapX);
  const offset = Math.max(left, (width - usedW) / 2);
  panels.forEach((p, i) => {
    const r = Math.floor(i / perRow);
    const k = i % perRow;
    const x = offset + k * (pw + gapX) + 46;
    const y = head + r * (ph + 40 + (groups.length ? 18 : 0));
    grids.push({ left: x, top: y, width: pw, height: ph, show: true, borderColor: '#888', borderWidth: 1, backgroundColor: '#fbfbfb' });
    xAxes.push({ gridIndex: i, type: 'value', min: 0, max: xMax, name: rName, ...axisStyle, nameGap: 20,
      nameTextStyle: { fontSize: 10 }, axisLabel: { fontSize: 9, hideOverlap: true, showMaxLabel: false, formatter: tick }, splitNumber: 2, splitLine: { show: false } });
    yAxes.push({ gridIndex: i, type: 'value', min: zMin, max: zMax, name: k === 0 ? zName : '', ...axisStyle, nameGap: 32,
      nameTextStyle: { fontSize: 10 }, axisLabel: { fontSize: 9, hideOverlap: true, showMaxLabel: false, formatter: tick }, splitLine: { show: false } });
    titles.push({ text: p.title || '', left: x + pw / 2, top: y - 18, textAlign: 'center',
      textStyle: { fontSize: 11, fontWeight: 'bold', width: pw + gapX - 6, overflow: 'truncate' } });
    const data = [];
    const f = p.doc;
    if (f) {
      for (let iz = 0; iz < Math.min(f.nz, nz); iz++) for (let ir = 0; ir < f.nr; ir++) {
        const v = f.values[iz][ir];
        if (v === null || !(f.count[iz][ir] > 0)) continue;
        data.push([rs(f.r[ir]), zs(f.z[iz]), v, ir, iz]);
      }
    } else {
      titles.push({ text: p.empty || 'no data', left: x + pw / 2, top: y + ph / 2, textAlign: 'center',
        textStyle: { fontSize: 10, fontWeight: 'normal', color: '#888', width: pw, overflow: 'break' } });
    }
    const lines = zLines.filter((l) => l.z > z0 && l.z < z0 + nz * bin);
    series.push({
      type: 'scatter', name: p.title || `${i}`, xAxisIndex: i, yAxisIndex: i, data, symbol: 'rect',
      symbolSize: sym, progressive: 0, animation: false, itemStyle: { opacity: 1 },
      markLine: lines.length ? {
        symbol: 'none', silent: true, animation: false,
        lineStyle: { color: '#e00', width: 1.5, type: 'solid' },
        label: { formatter: '{b}', position: 'insideStartTop', color: '#c00', fontSize: 9, distance: 2,
          textBorderColor: '#fff', textBorderWidth: 2, show: k === 0 },
        data: lines.map((l) => ({ name: l.label, yAxis: zs(l.z) })),
      } : undefined,
    });
  });
  const fmt = (v) => num(v, 3);
  groups.forEach((g) => {
    const i0 = g.first;
    const r = Math.floor(i0 / perRow);
    const k0 = i0 % perRow;
    const span = Math.min(g.span, perRow - k0);
    const x0 = offset + k0 * (pw + gapX) + 46;
    const x1 = offset + (k0 + span - 1) * (pw + gapX) + 46 + pw;
    const y = head + r * (ph + 58);
    titles.push({ text: g.title, left: (x0 + x1) / 2, top: y - 36, textAlign: 'center',
      textStyle: { fontSize: 12, fontWeight: 'bold', color: '#17324d' } });
  });
  const height = head + rowsN * (ph + 40 + (groups.length ? 18 : 0)) + barH;
  return {
    height,
    option: {
      animation: false,
      title: titles,
      grid: grids,
      xAxis: xAxes,
      yAxis: yAxes,
      tooltip: {
        formatter: (q) => `${q.seriesName}<br>${rName} = ${fmt(q.value[0])}, ${zName} = ${fmt(q.value[1])}<br>` +
          `${label || name} = ${Number(q.value[2]).toPrecision(4)} ${unit}`,
      },
      toolbox: { right: 6, top: 2, itemSize: 14, feature: { restore: { title: 'restore' } } },
      visualMap: {
        type: 'continuous', min: lo, max: hi, dimension: 2, seriesIndex: series.map((_, i) => i),
        orient: 'horizontal', left: 'center', bottom: 6, itemWidth: 12, itemHeight: Math.min(300, Math.max(140, width * 0.4)),
        calculable: false, realtime: false,
        text: signed ? [`${fmt(hi)} ${unit} (${name === 'vz' ? 'up' : 'outward'})`, `${label || name} (${name === 'vz' ? 'down' : 'inward'}):  ${fmt(lo)}`]
          : [`${fmt(hi)} ${unit}`, `${label || name}:  ${fmt(lo)}`],
        textGap: 8, textStyle: { fontSize: 11 },
        inRange: { color: signed ? DIVERGING : SEQUENTIAL },
      },
      series,
    },
  };
}

export function colour(i) {
  return PALETTE[i % PALETTE.length];
}

// [min, max] over the bins that hold grains of several field documents.
export function fieldRange(docs) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const f of docs) {
    if (!f) continue;
    for (let iz = 0; iz < f.nz; iz++) {
      for (let ir = 0; ir < f.nr; ir++) {
        const v = f.values[iz][ir];
        if (v === null || !(f.count[iz][ir] > 0)) continue;
        lo = Math.min(lo, v);
        hi = Math.max(hi, v);
      }
    }
  }
  return [lo, hi];
}
