// ECharts panels: a titled box with PNG and CSV export, a line-chart and a
// heat-map option builder. Every chart is registered in window.__granaryCharts
// under its id, so tests (and curious users in the console) can read back
// exactly what is plotted.
import { el, download, toCsv, safeName } from './util.js';

const registry = (window.__granaryCharts = window.__granaryCharts || {});
const PALETTE = ['#1f77b4', '#ff7f0e', '#9467bd', '#d62728', '#2ca02c', '#8c564b', '#e377c2',
  '#17becf', '#bcbd22', '#7f7f7f'];

// A panel holding one chart. csv() returns {header, rows} of the plotted data.
export function chartPanel(id, title, { height = 320, csv = null, note = '' } = {}) {
  const box = el('div', { class: 'chart', style: `height:${height}px`, dataset: { chart: id } });
  const status = el('span', { class: 'chart-status' });
  const panel = el('section', { class: 'panel', id: `panel-${id}` },
    el('header', {},
      el('h3', {}, title),
      status,
      el('span', { class: 'spacer' }),
      el('button', { type: 'button', class: 'small', title: 'Save the plot as PNG',
        onclick: () => savePng() }, 'PNG'),
      el('button', { type: 'button', class: 'small', title: 'Save the plotted data as CSV',
        onclick: () => saveCsv() }, 'CSV')),
    note ? el('p', { class: 'note' }, note) : null,
    box);
  let chart = null;
  const api = {
    panel,
    id,
    setStatus(text, isError = false) {
      status.textContent = text || '';
      status.classList.toggle('error', !!isError);
    },
    set(option) {
      if (!chart) {
        chart = window.echarts.init(box, null, { renderer: 'canvas' });
        registry[id] = chart;
        new ResizeObserver(() => chart && chart.resize()).observe(box);
      }
      chart.setOption(option, { notMerge: true });
      api.setStatus('');
    },
    // Sets the plot's height (px), e.g. to keep a tall silo's bins readable.
    setHeight(px) {
      box.style.height = `${Math.round(px)}px`;
      if (chart) chart.resize();
    },
    get chart() {
      return chart;
    },
    dispose() {
      if (chart) chart.dispose();
      chart = null;
      if (registry[id]) delete registry[id];
    },
  };
  function savePng() {
    if (!chart) return;
    download(`${safeName(id)}.png`,
      chart.getDataURL({ type: 'png', pixelRatio: 2, backgroundColor: '#fff' }));
  }
  function saveCsv() {
    if (!csv) return;
    const data = csv();
    if (data) download(`${safeName(id)}.csv`, toCsv(data.header, data.rows));
  }
  return api;
}

const axisStyle = {
  nameLocation: 'middle',
  nameGap: 32,
  nameTextStyle: { fontWeight: 'bold' },
  splitLine: { lineStyle: { color: '#eee' } },
};

// series: [{name, data: [[x, y], ...], dashed?}]
export function lineOption({ xName, yName, series, xLog = false, yLog = false, xInverse = false,
  legend = true, markLines = [] }) {
  return {
    animation: false,
    color: PALETTE,
    grid: { left: 64, right: 16, top: legend ? 40 : 16, bottom: 48, containLabel: false },
    tooltip: { trigger: 'axis', valueFormatter: (v) => (typeof v === 'number' ? v.toPrecision(4) : v) },
    legend: legend ? { type: 'scroll', top: 4, left: 8, right: 96 } : undefined,
    toolbox: { right: 8, feature: { dataZoom: { yAxisIndex: 'none' }, restore: {} } },
    dataZoom: [{ type: 'inside', filterMode: 'none' }],
    xAxis: { type: xLog ? 'log' : 'value', name: xName, inverse: xInverse, scale: true, ...axisStyle },
    yAxis: { type: yLog ? 'log' : 'value', name: yName, scale: true, ...axisStyle, nameGap: 48 },
    series: series.map((s, i) => ({
      type: 'line',
      name: s.name,
      data: s.data,
      showSymbol: s.data.length < 40,
      symbolSize: 5,
      connectNulls: false,
      lineStyle: { width: 1.6, type: s.dashed ? 'dashed' : 'solid' },
      markLine: i === 0 && markLines.length ? {
        symbol: 'none', silent: true, label: { formatter: '{b}' },
        lineStyle: { color: '#c00', type: 'dashed' },
        data: markLines,
      } : undefined,
    })),
  };
}

// field: the API's field document; zLines: [{z (m), label}]. Bins with no
// grain over the selection are left blank rather than drawn as 0.
// range: [min, max] of the colour scale (shared by small multiples), else the data's.
export function heatmapOption(field, { zLines = [], title = '', range = null, compact = false } = {}) {
  const mm = (m) => (m * 1000).toFixed(1);
  const rLabels = field.r.map(mm);
  const zLabels = field.z.map(mm);
  const data = [];
  let lo = Infinity;
  let hi = -Infinity;
  for (let iz = 0; iz < field.nz; iz++) {
    for (let ir = 0; ir < field.nr; ir++) {
      const v = field.values[iz][ir];
      const c = field.count[iz][ir];
      if (v === null || !(c > 0)) continue;
      data.push([ir, iz, v]);
      lo = Math.min(lo, v);
      hi = Math.max(hi, v);
    }
  }
  if (range && Number.isFinite(range[0]) && Number.isFinite(range[1])) [lo, hi] = range;
  if (!Number.isFinite(lo)) { lo = 0; hi = 1; }
  if (lo === hi) { hi = lo + 1e-12; }
  const rows = zLines
    .map((l) => ({ ...l, iz: Math.floor((l.z - field.z0) / field.bin_size) }))
    .filter((l) => l.iz >= 0 && l.iz < field.nz);
  return {
    animation: false,
    title: title ? { text: title, left: 'center', textStyle: { fontSize: 12 } } : undefined,
    tooltip: {
      formatter: (p) => `r = ${rLabels[p.value[0]]} mm, z = ${zLabels[p.value[1]]} mm<br>` +
        `${field.name} = ${Number(p.value[2]).toPrecision(4)} ${field.unit}`,
    },
    grid: { left: compact ? 52 : 64, right: compact ? 72 : 96, top: title ? 28 : 12, bottom: 48 },
    xAxis: { type: 'category', data: rLabels, name: 'r (mm)', ...axisStyle, splitArea: { show: false } },
    yAxis: { type: 'category', data: zLabels, name: 'z (mm)', ...axisStyle, nameGap: 44 },
    visualMap: {
      type: 'continuous', min: lo, max: hi, calculable: true, orient: 'vertical', right: 4,
      top: 'middle', itemHeight: compact ? 140 : 200, itemWidth: compact ? 12 : 20,
      text: [`${field.name} (${field.unit})`, ''],
      precision: 4,
      inRange: { color: ['#313695', '#4575b4', '#74add1', '#abd9e9', '#e0f3f8', '#ffffbf',
        '#fee090', '#fdae61', '#f46d43', '#d73027', '#a50026'] },
    },
    series: [{
      type: 'heatmap',
      name: field.name,
      data,
      progressive: 0,
      markLine: rows.length ? {
        symbol: 'none', silent: true,
        lineStyle: { color: '#e00', width: 2, type: 'solid' },
        label: { formatter: '{b}', position: 'insideEndTop', color: '#e00' },
        data: rows.map((l) => ({ name: l.label, yAxis: zLabels[l.iz] })),
      } : undefined,
    }],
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
