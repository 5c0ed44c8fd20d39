// Browser test of the dashboard against a real granaryd on a loopback port:
// the dashboard loads, a bad parameter shows its error beside its field, a
// small job submitted from the form is seen to finish, the heat map and a
// profile plot show the job's data (read back from the charts and compared
// with the API's JSON), the run page fits a narrow screen, the compare page
// plots. Screenshots go to tests/artifacts/web/ and their paths are printed.
//
// usage: node tests/web/dashboard.test.mjs [--granaryd PATH] [--sweep-w "0,4,20"] [--keep]
// --sweep-w: the overweights W/W_D of the sweep submitted from the form (default "0,20,1000000":
// a free run, a forced one, and one whose piston breaks the overlap limit, so it fails).
// needs: chromium (Debian package) and `npm ci` in web/ (playwright-core).
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, readFileSync, readdirSync, rmSync, existsSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..', '..');
const require = createRequire(join(root, 'web', 'package.json'));
let chromium;
try {
  ({ chromium } = require('playwright-core'));
} catch (e) {
  console.error('playwright-core is missing: run `npm ci` in web/');
  process.exit(1);
}
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';
if (!existsSync(chromiumPath)) {
  console.error(`no chromium at ${chromiumPath}: apt-get install chromium (or set CHROMIUM)`);
  process.exit(1);
}

const args = process.argv.slice(2);
const argOf = (name, def) => {
  const i = args.indexOf(name);
  return i >= 0 && args[i + 1] ? args[i + 1] : def;
};
const binDir = process.env.GRANARY_BINARY_DIR || join(root, 'build');
const granaryd = resolve(argOf('--granaryd', join(binDir, 'server', 'granaryd')));
const keep = args.includes('--keep');
const sweepW = argOf('--sweep-w', process.env.GRANARY_WEB_SWEEP_W || '0,20,1000000');
const usePreset = process.env.GRANARY_WEB_SCENE === 'preset';
const artifacts = join(root, 'tests', 'artifacts', 'web');
const JOB_TIMEOUT_MS = Number(process.env.GRANARY_WEB_JOB_TIMEOUT_MS || 600000);

let failures = 0;
let checks = 0;
function check(cond, what) {
  checks++;
  if (cond) console.log(`  ok   ${what}`);
  else { failures++; console.log(`  FAIL ${what}`); }
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const shots = [];
async function shot(page, name) {
  const path = join(artifacts, `${name}.png`);
  await page.screenshot({ path, fullPage: true });
  shots.push(path);
  console.log(`  screenshot ${path}`);
}

async function startDaemon(extra = []) {
  if (!existsSync(granaryd)) throw new Error(`no granaryd at ${granaryd} (build it, or pass --granaryd)`);
  const dir = mkdtempSync(join(tmpdir(), 'granary-web-'));
  const portFile = join(dir, 'port');
  const child = spawn(granaryd, ['--listen', '127.0.0.1:0', '--port-file', portFile,
    '--data-dir', join(dir, 'var'), '--web-dir', join(root, 'web', 'dist'), '--jobs', '1',
    '--threads', '1', ...extra], { stdio: ['ignore', 'inherit', 'inherit'] });
  const exited = new Promise((r) => child.on('exit', (code, signal) => r({ code, signal })));
  for (let i = 0; i < 100; i++) {
    if (existsSync(portFile)) {
      const port = Number(readFileSync(portFile, 'utf8').trim());
      if (port > 0) return { child, exited, dir, base: `http://127.0.0.1:${port}` };
    }
    await sleep(100);
  }
  child.kill('SIGTERM');
  throw new Error('granaryd did not write its port file');
}

// A small silo filled with explicit grains on a jittered lattice: no pouring
// stage, so the whole run (settle, open, discharge) takes well under a minute.
function latticeScene({ n = 200, seed = 5, piston = false, settle = 0.05, settleKe = 1e-9 } = {}) {
  const rs = 0.004;
  const d = 0.001;
  const a = 1.08 * d;
  let state = seed;
  const rnd = () => { state = (state * 1103515245 + 12345) % 2147483648; return state / 2147483648; };
  const positions = [];
  for (let z = 0.6 * d, layer = 0; positions.length < n; z += a, layer++) {
    for (let i = -4; i <= 4; i++) {
      for (let j = -4; j <= 4; j++) {
        const x = i * a + (layer % 2 ? 0.5 * a : 0);
        const y = j * a;
        if (Math.hypot(x, y) <= rs - 0.6 * d && positions.length < n) {
          positions.push([x + (rnd() - 0.5) * 0.04 * d, y + (rnd() - 0.5) * 0.04 * d, z]);
        }
      }
    }
  }
  const top = positions[positions.length - 1][2] + 4 * d;
  const walls = [
    { name: 'wall', type: 'cylinder', material: 'grain', center: [0, 0], radius: rs, z_min: 0, z_max: top + 0.01 },
    { name: 'base', type: 'base', material: 'grain', center: [0, 0], z: 0, orifice_diameter: 0.004, plugged: true },
  ];
  const stages = [{ name: 'settle', type: 'settle', ke_per_grain: settleKe, max_time: settle, timeout_is_error: false }];
  if (piston) {
    walls.push({ name: 'piston', type: 'piston', material: 'grain', center: [0, 0], radius: rs - 0.05 * d, mass: 0.001 });
    stages.push({ name: 'add_piston', type: 'add_piston', wall: 'piston' });
  }
  stages.push({ name: 'remove_plug', type: 'remove_plug', wall: 'base' },
    { name: 'discharge', type: 'discharge', grains_left: 0, stall_time: 0.1, max_time: 0.4 });
  return {
    name: 'web-test-lattice', seed,
    materials: { grain: { youngs_modulus: 7e7, poisson_ratio: 0.25, density: 2500 } },
    contacts: [{ between: ['grain', 'grain'], restitution: 0.95, friction: 0.5 }],
    grains: { list: { positions, material: 'grain', diameter: d } },
    walls,
    stages,
    outputs: { series_interval: 0.002, fields: { every: 2000, bin_size: d } },
    numerics: { dt: 5e-6, sync_every: 1000 },
  };
}

// The sweep's scene: the silo shorthand, 800 poured grains in a 12 mm silo
// with a 6 mm orifice (no clogging), about 25 s for three children.
const sweepScene = {
  name: 'web-test-sweep', seed: 3,
  silo: { silo_diameter: 0.012, orifice_diameter: 0.006, grain_diameter: 0.001, grain_count: 800,
    settle_max_time: 0.5, discharge_max_time: 1.5, stall_time: 0.2 },
  outputs: { fields: { every: 1000, bin_size: 0.001 }, series_interval: 0.002 },
  numerics: { sync_every: 1000 },
};

// The download a click starts.
async function downloadOf(page, click) {
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 30000 }), click()]);
  return dl;
}

// Sets a (large) text box at once and tells the page, as typing would.
async function setText(page, selector, text) {
  await page.waitForSelector(selector, { state: 'visible', timeout: 15000 });
  await page.evaluate(([sel, value]) => {
    const node = document.querySelector(sel);
    node.value = value;
    node.dispatchEvent(new Event('input', { bubbles: true }));
  }, [selector, text]);
}

async function api(base, path) {
  const res = await fetch(base + path, { headers: { Accept: 'application/json' } });
  if (!res.ok) throw new Error(`${path}: HTTP ${res.status} ${await res.text()}`);
  return res.json();
}

// Field-map points [r, z, v, ir, iz] (plotted units, then the bin) against
// the API's field document.
function compareHeatmap(data, field) {
  let worst = 0;
  for (const [, , v, ir, iz] of data) worst = Math.max(worst, field.count[iz][ir] > 0 ? Math.abs(v - field.values[iz][ir]) : Infinity);
  let filled = 0;
  for (let iz = 0; iz < field.nz; iz++) for (let ir = 0; ir < field.nr; ir++) {
    if (field.count[iz][ir] > 0 && field.values[iz][ir] !== null) filled++;
  }
  return { worst, points: data.length, filled };
}

async function main() {
  mkdirSync(artifacts, { recursive: true });
  // this run's screenshots only (they are committed: a stale one would mislead)
  for (const f of readdirSync(artifacts)) if (f.endsWith('.png')) rmSync(join(artifacts, f));
  const d = await startDaemon();
  console.log(`granaryd at ${d.base} (data ${d.dir})`);
  const profile = mkdtempSync(join(tmpdir(), 'granary-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
    viewport: { width: 1280, height: 900 },
    acceptDownloads: true,
  });
  const page = context.pages()[0] || await context.newPage();
  const consoleErrors = [];
  page.on('pageerror', (e) => { consoleErrors.push(`${page.url().split('#')[1] || '/'}: ${e}`); console.log(`  page error at ${page.url()}: ${e.stack || e}`); });
  // Expected answers (404 result-not-ready before the file exists, the 400 of
  // the bad parameter) log "Failed to load resource"; anything else counts.
  page.on('console', (m) => {
    if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) consoleErrors.push(m.text());
  });
  let jobId = null;
  try {
    // 1. The dashboard loads (browsers get HTML at /).
    await page.goto(`${d.base}/`);
    await page.waitForSelector('#job-table', { timeout: 15000 });
    check(await page.evaluate(() => typeof window.echarts === 'object'), 'ECharts loaded from the daemon (no CDN)');
    await shot(page, '01-jobs');

    // 2. A bad parameter shows the validator's error beside its field.
    await page.goto(`${d.base}/#/submit`);
    await page.selectOption('#preset', 'tiny');
    await page.fill('input[name="/silo/orifice_diameter"]', '0.02');
    await page.click('#submit-button');
    const err = page.locator('.field[data-pointer="/silo/orifice_diameter"] .error');
    await err.waitFor({ state: 'visible', timeout: 15000 });
    await page.waitForFunction(() => {
      const e = document.querySelector('.field[data-pointer="/silo/orifice_diameter"] .error');
      return e && e.textContent.trim().length > 0;
    }, null, { timeout: 15000 });
    const errText = (await err.textContent()).trim();
    check(errText.length > 0, `error beside orifice_diameter: "${errText}"`);
    check(await page.locator('.field.invalid[data-pointer="/silo/orifice_diameter"]').count() === 1,
      'the orifice field is marked invalid');
    const items = await page.locator('#submit-errors .error-item').evaluateAll((n) => n.map((x) => x.dataset.pointer));
    check(items.includes('#/inputs/scene/silo/orifice_diameter'), `problem+json pointer listed: ${items.join(', ')}`);
    await shot(page, '02-bad-parameter');

    // 3. A small job from the form, seen to finish: the tiny preset's silo
    // shorthand (GRANARY_WEB_SCENE=preset) or, by default, a lattice-filled
    // silo typed into the form's scene JSON box (no pouring). Its settle stage
    // runs 4 s of simulated time (an unreachable threshold), so the page is
    // seen refreshing while the job runs; the whole job takes well under a minute.
    await page.fill('input[name="/silo/orifice_diameter"]', '0.004');
    if (!usePreset) {
      await page.selectOption('#scene-source', 'json');
      await setText(page, '#scene-json', JSON.stringify(latticeScene({ n: 300, settle: 4, settleKe: 1e-30 }), null, 1));
    }
    await page.click('#submit-button');
    await page.waitForURL(/#\/run\//, { timeout: 15000 });
    jobId = decodeURIComponent(page.url().split('#/run/')[1]);
    check(/^[A-Za-z0-9-]+$/.test(jobId), `submitted job ${jobId}`);
    await page.waitForSelector('#status-kv', { timeout: 15000 });
    // While it runs the page refreshes: sample the grains chart until the end.
    const t0 = Date.now();
    const seen = new Set();
    let live = false;
    let sawLive = false;
    while (Date.now() - t0 < JOB_TIMEOUT_MS) {
      const st = await page.getAttribute('#status-kv', 'data-status');
      if (st !== 'running' && st !== 'accepted') break;
      // the newest plotted point, not the count: long series are thinned to a
      // fixed number of points, so only their last time tells a refresh
      const last = await page.evaluate(() => {
        const c = window.__granaryCharts.grains;
        const d = c ? c.getOption().series[0].data : [];
        return d.length ? JSON.stringify(d[d.length - 1]) : null;
      });
      if (last) seen.add(last);
      if (!sawLive) sawLive = await page.evaluate(() => /live/.test((document.getElementById('summary-state') || {}).textContent || ''));
      if (!live && seen.size >= 2) { live = true; await shot(page, '03-run-live'); }
      await sleep(1000);
    }
    if (usePreset) console.log('  skip the refresh check (the preset job is too short to watch)');
    else check(seen.size >= 2, `the run page refreshed while the job ran (${seen.size} different newest points: ${[...seen].slice(0, 4).join(' ')})`);
    await page.waitForSelector('#status-kv[data-status="successful"], #status-kv[data-status="failed"]',
      { timeout: 30000 });
    const status = await page.getAttribute('#status-kv', 'data-status');
    check(status === 'successful', `job finished as ${status}, ${((Date.now() - t0) / 1000).toFixed(0)} s after its page opened`);

    // While it ran the summary said "live"; now final, and the status reads
    // as a finished run (no "end (5/4)", no "0 particle-steps/s").
    check(sawLive, 'the summary was labelled live while the job ran');
    await page.waitForFunction(() => /final/.test((document.getElementById('summary-state') || {}).textContent || ''), null, { timeout: 30000 });
    const st4 = await page.evaluate(() => ({ stage: document.getElementById('status-stage').textContent,
      speed: document.getElementById('status-speed').textContent }));
    check(st4.stage === 'finished' && !/\(\d+\/\d+\)/.test(st4.stage), `a finished run's stage reads "${st4.stage}"`);
    check(!/particle-steps/.test(st4.speed), `a finished run shows no speed ("${st4.speed}")`);
    check(!/Onset/.test(await page.textContent('#summary-derived')), 'a free run shows no onset height');

    // 4. Heat map of the job's data, compared with the API's field; true aspect;
    // v_z on a scale centred on 0.
    await page.waitForSelector('#panel-heatmap[data-ready="1"]', { timeout: 60000 });
    await sleep(1500); // the final refresh after the status change
    await page.waitForSelector('#panel-heatmap[data-ready="1"]', { timeout: 60000 });
    const hm = await page.evaluate(() => {
      const p = document.getElementById('panel-heatmap');
      const opt = window.__granaryCharts.heatmap.getOption();
      return { ...p.dataset, data: opt.series[0].data, lines: (opt.series[0].markLine || {}).data || [],
        grid: opt.grid[0], vm: opt.visualMap[0], y: opt.yAxis[0], x: opt.xAxis[0] };
    });
    const field = await api(d.base, `/jobs/${jobId}/results/field?name=${hm.field}&block=${hm.block}&size=${hm.size}`);
    const cmp = compareHeatmap(hm.data, field);
    check(cmp.points > 0 && cmp.points === cmp.filled,
      `heat map plots every filled bin of block ${hm.block} and no empty one (${cmp.points} of ${cmp.filled})`);
    check(cmp.worst <= 1e-12, `heat map values equal the API's ${hm.field} field (max diff ${cmp.worst})`);
    check(hm.lines.length >= 2, `z_view lines drawn on the heat map: ${hm.lines.map((l) => l.name).join(', ')}`);
    const vzMax = Math.max(...hm.data.map((x) => Math.abs(x[2])));
    check(vzMax > 0, `the heat map is not empty (max |v_z| = ${vzMax.toPrecision(3)} m/s)`);
    // true aspect: plot width / height = r extent / z extent (square bins)
    const aspect = (hm.grid.width / hm.grid.height) / ((hm.x.max - hm.x.min) / ((hm.y.max - hm.y.min) * 2));
    check(Math.abs(aspect - 1) < 0.02, `the heat map is drawn in true aspect (ratio ${aspect.toFixed(3)}; axes r/R and z/Ds)`);
    check(hm.vm.min === -hm.vm.max, `v_z's colour scale is centred on 0 (${hm.vm.min}..${hm.vm.max})`);

    // 5. A profile plot (z_view = D/2), compared with the API's profile: r/R
    // on x, bins without grains as gaps (null), never as 0.
    await page.waitForSelector('#panel-profile-1[data-ready="1"]', { timeout: 60000 });
    const pr = await page.evaluate(() => {
      const p = document.getElementById('panel-profile-1');
      const opt = window.__granaryCharts['profile-1'].getOption();
      return { ...p.dataset, series: opt.series.map((s) => s.data), legend: opt.legend[0], grid: opt.grid[0] };
    });
    const summary1 = await api(d.base, `/jobs/${jobId}/results/summary`);
    const R1 = summary1.geometry.silo_radius;
    const blocksUsed = pr.blocks.split(',').filter(Boolean);
    check(blocksUsed.length > 0 && pr.series.length === blocksUsed.length, `profile curves for blocks ${pr.blocks}`);
    let worst = 0;
    let points = 0;
    let gaps = 0;
    let gapsWanted = 0;
    for (let j = 0; j < blocksUsed.length; j++) {
      const doc = await api(d.base, `/jobs/${jobId}/results/profile?name=${pr.name}&z=${pr.z}&block=${blocksUsed[j]}&size=${pr.size}`);
      const want = doc.r.map((r, i) => [r / R1, doc.count[i] > 0 && doc.values[i] !== null ? doc.values[i] : null]);
      const got = pr.series[j] || [];
      if (got.length !== want.length) worst = Infinity;
      for (let i = 0; i < Math.min(got.length, want.length); i++) {
        if (want[i][1] === null) { gapsWanted++; if (got[i][1] === null) gaps++; continue; }
        worst = Math.max(worst, Math.abs(got[i][0] - want[i][0]), Math.abs(got[i][1] - want[i][1]));
        points++;
      }
    }
    check(points > 0 && worst <= 1e-12, `profile v_z(r/R) at z = ${pr.z} m equals the API's (${points} points, max diff ${worst})`);
    check(gaps === gapsWanted, `empty bins are gaps, not zeros (${gaps} of ${gapsWanted})`);
    check(pr.legend.bottom !== undefined && pr.grid.top >= 34,
      'the legend sits below the plot, the icons alone in the top band');
    // The field through the discharge: one chart, one colour scale, a map per ticked block.
    await page.waitForSelector('#heatmap-stages[data-ready="1"]', { timeout: 60000 });
    const stages = await page.evaluate(() => {
      const opt = window.__granaryCharts.stages.getOption();
      return { n: opt.series.map((s) => s.data.length), vm: opt.visualMap.length, blocks: document.getElementById('heatmap-stages').dataset.blocks };
    });
    check(stages.n.length === blocksUsed.length && stages.n.every((x) => x > 0) && stages.vm === 1,
      `one map per ticked block on one colour scale (blocks ${stages.blocks}: ${stages.n.join(', ')} bins)`);
    await page.selectOption('#profile-kind', 'vzs');
    await page.waitForFunction(() => document.getElementById('panel-profile-0').dataset.kind === 'vzs', null, { timeout: 30000 });

    // Exports: named after the run, with a title, the run and the plane.
    const csvDl = await downloadOf(page, () => page.click('#panel-profile-1 button[aria-label^="Save the plotted data as CSV"]'));
    const csvText = readFileSync(await csvDl.path(), 'utf8');
    check(/^web-test-lattice_free_[0-9a-f]{8}_vzs_D2_blocks[\d-]+\.csv$/.test(csvDl.suggestedFilename()),
      `CSV export named for what it holds: ${csvDl.suggestedFilename()}`);
    check(/^# .*z = D\/2/.test(csvText) && /# run: /.test(csvText), `the CSV starts with its title, run and plane: ${csvText.split('\n').slice(0, 2).join(' | ')}`);
    const svgDl = await downloadOf(page, () => page.click('#panel-flow button[aria-label^="Save the plot as SVG"]'));
    const svgText = readFileSync(await svgDl.path(), 'utf8');
    check(/\.svg$/.test(svgDl.suggestedFilename()) && /<svg/.test(svgText) && /Q\/Q_B against h\/Ds/.test(svgText),
      `SVG export with its title (${svgDl.suggestedFilename()}, ${svgText.length} bytes)`);
    const pngDl = await downloadOf(page, () => page.click('#panel-heatmap button[aria-label^="Save the plot as PNG"]'));
    const png = readFileSync(await pngDl.path());
    check(png.subarray(1, 4).toString() === 'PNG' && /_vz_block\d+_size\d+\.png$/.test(pngDl.suggestedFilename()),
      `PNG export of the heat map: ${pngDl.suggestedFilename()} (${png.length} bytes)`);
    const h5 = await downloadOf(page, () => page.click('#download-h5'));
    check(/^web-test-lattice_free_[0-9a-f]{8}\.h5$/.test(h5.suggestedFilename()), `the HDF5 download is named after the run: ${h5.suggestedFilename()}`);
    await shot(page, '04-run-finished');

    // The scene, and edit and resubmit (prefills the Submit page).
    await page.click('#run-scene > summary');
    const sceneShown = JSON.parse(await page.textContent('#scene-json-view'));
    check(sceneShown.name === 'web-test-lattice', 'the run page shows the scene it ran');
    await page.click('#resubmit');
    await page.waitForSelector('#resubmit-note', { timeout: 15000 });
    const pre = JSON.parse(await page.inputValue('#scene-json'));
    check(pre.name === 'web-test-lattice' && pre.grains.list.positions.length === 300, 'edit and resubmit prefills the Submit page with the scene');
    await page.goto(`${d.base}/#/run/${jobId}`);
    await page.waitForSelector('#panel-profile-1[data-ready="1"]', { timeout: 60000 });

    // A failed run whose views answer (the daemon keeps a failed run's result
    // file): its statusInfo rewritten to "failed" on the way to the page.
    await page.route(`**/jobs/${jobId}`, async (route) => {
      const res = await route.fetch({ headers: { ...route.request().headers(), 'if-none-match': '' } });
      const doc = await res.json();
      doc.status = 'failed';
      doc.granary.error = 'stage discharge, step 1234: simulated failure for the test';
      await route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(doc) });
    });
    await page.goto(`${d.base}/#/run/${jobId}?failed`);
    await page.waitForSelector('#run-banner:not([hidden])', { timeout: 15000 });
    await page.waitForSelector('#panel-heatmap[data-ready="1"]', { timeout: 60000 });
    const fb = await page.textContent('#run-banner');
    check(/simulated failure/.test(fb) && /partial/.test(fb) && /partial/.test(await page.textContent('#summary-state')),
      `a failed run with results: banner with its error over its partial results ("${fb.slice(0, 80)}…")`);
    await shot(page, '04b-failed-partial');
    await page.unroute(`**/jobs/${jobId}`);

    // 6. A narrow screen: nothing wider than the viewport.
    await page.setViewportSize({ width: 390, height: 844 });
    await sleep(800);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 1, `run page fits a 390 px screen (overflow ${overflow} px)`);
    await shot(page, '05-run-narrow');

    // 7. The job list at 390 px: name, W, progress, ETA, no sideways scroll.
    await page.goto(`${d.base}/#/jobs`);
    const row = page.locator(`#job-table tr[data-job="${jobId}"]`);
    await row.waitFor({ timeout: 15000 });
    await sleep(500);
    const narrowList = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(narrowList <= 1, `the job list fits a 390 px screen (overflow ${narrowList} px)`);
    check(await row.getAttribute('data-status') === 'successful' &&
      (await row.locator('.progress').textContent()).includes('100'), 'the job list shows the job successful at 100 %');
    check(/web-test-lattice/.test(await row.locator('.job-name').textContent()), 'the job list names the scene');
    await shot(page, '05b-jobs-narrow');
    await page.setViewportSize({ width: 1280, height: 900 });

    // 8. The compare page plots the job.
    await page.goto(`${d.base}/#/compare?jobs=${jobId}`);
    await page.waitForSelector('#panel-cmp-profile-0[data-ready="1"]', { timeout: 60000 });
    const flowPts = await page.evaluate(() => window.__granaryCharts['cmp-flow'].getOption().series[0].data.length);
    const flowDoc = await api(d.base, `/jobs/${jobId}/results/flow`);
    check(flowPts > 0 && flowPts === flowDoc.height.filter((x) => x !== null).length,
      `compare page plots the flow (${flowPts} points)`);
    await page.waitForSelector('#panel-cmp-fields[data-ready="1"]', { timeout: 60000 });
    const cf = await page.evaluate(() => ({ ...document.getElementById('panel-cmp-fields').dataset,
      data: window.__granaryCharts['cmp-fields'].getOption().series[0].data }));
    const cfDoc = await api(d.base, `/jobs/${jobId}/results/field?name=${cf.field}&block=${cf.block}&size=${cf.size}`);
    const cfCmp = compareHeatmap(cf.data, cfDoc);
    check(cfCmp.points === cfCmp.filled && cfCmp.worst <= 1e-12,
      `compare page field map equals the API's (${cfCmp.points} bins, max diff ${cfCmp.worst})`);
    await page.fill('#cmp-block', '0, 1');
    await page.dispatchEvent('#cmp-block', 'change');
    await page.waitForSelector('#panel-cmp-profile-1-1[data-ready="1"]', { timeout: 60000 });
    check(await page.locator('#panel-cmp-profile-1-1').getAttribute('data-block') === '1',
      'two blocks: a second column of profiles (block #1)');
    check(/h\/Ds/.test(await page.textContent('#panel-cmp-profile-1-1 h3')), 'compare columns are labelled by column height h/Ds');
    await shot(page, '06-compare');

    // 9. A sweep from the form (silo shorthand, W/W_D = 0, 20 and a piston
    // heavy enough to break the overlap limit): its parent, the failed child,
    // and the figure pages.
    {
    const ws = sweepW.split(/[\s,]+/).filter(Boolean);
    await page.goto(`${d.base}/#/submit`);
    await page.selectOption('#process', 'silo-sweep');
    await page.selectOption('#scene-source', 'json');
    await setText(page, '#scene-json', JSON.stringify(sweepScene, null, 1));
    await page.fill('#overweights', ws.join(', '));
    await page.click('#submit-button');
    await page.waitForURL(/#\/run\//, { timeout: 15000 });
    const parent = decodeURIComponent(page.url().split('#/run/')[1]);
    const t1 = Date.now();
    let kids = [];
    let states = [];
    while (Date.now() - t1 < JOB_TIMEOUT_MS) {
      const pj = await api(d.base, `/jobs/${parent}`);
      kids = ((pj.granary && pj.granary.children) || []).map((c) => (typeof c === 'string' ? c : c.jobID));
      states = await Promise.all(kids.map((k) => api(d.base, `/jobs/${k}`).then((j) => j.status)));
      if (pj.status === 'failed') throw new Error(`sweep parent failed: ${pj.granary.error}`);
      if (kids.length === ws.length && states.every((x) => x === 'successful' || x === 'failed')) break;
      await sleep(2000);
    }
    check(kids.length === ws.length, `sweep ${parent} ran ${ws.length} child(ren) (W/W_D = ${ws.join(', ')}) in ${((Date.now() - t1) / 1000).toFixed(0)} s: ${states.join(', ')}`);
    const kidJobs = await Promise.all(kids.map((k) => api(d.base, `/jobs/${k}`)));
    const failedKid = kidJobs.find((j) => j.status === 'failed');
    const okKids = kidJobs.filter((j) => j.status === 'successful');
    check(!!failedKid && okKids.length === ws.length - 1, `one child failed (W = ${failedKid && failedKid.granary.overweight}), the others succeeded`);
    await page.waitForSelector('#run-children li', { timeout: 30000 });
    check(await page.locator('#run-children li').count() === ws.length, 'the parent\'s page lists its children');
    await page.waitForFunction((n) => document.querySelectorAll('#run-children li .badge.successful, #run-children li .badge.failed').length === n,
      ws.length, { timeout: 10000 }).catch(() => {});
    const kidBadges = await page.locator('#run-children li .badge').allTextContents();
    check(JSON.stringify([...kidBadges].sort()) === JSON.stringify([...states].sort()), `the parent's page follows its runs to their end (${kidBadges.join(', ')})`);
    check(await page.locator('#download-h5').isHidden() && await page.locator('#run-results').isHidden(),
      'the sweep parent offers no HDF5 download (a 404) and no empty panels');
    await shot(page, '07-sweep-parent');
    if (failedKid) {
      await page.goto(`${d.base}/#/run/${failedKid.jobID}`);
      await page.waitForSelector('#run-banner:not([hidden])', { timeout: 15000 });
      const bannerText = await page.textContent('#run-banner');
      check(/failed/i.test(bannerText) && bannerText.includes(failedKid.granary.error.slice(0, 30)), `the failed run's page shows its error in a banner: "${bannerText.slice(0, 100)}…"`);
      // whatever the views answer: partial results (a 200), or a clear "none kept" (a 404)
      await page.waitForFunction(() => document.getElementById('no-results') || document.querySelector('#summary-state'), null, { timeout: 30000 });
      const partial = await page.evaluate(() => !!document.querySelector('#summary-state'));
      check(true, `the failed run shows ${partial ? 'its partial results' : 'that no results were kept'}`);
      await shot(page, '08-failed-run');
    }

    // Figure pages for the sweep: each drawn as the paper draws it. The runs
    // drawn are those with a discharge (a failed run keeps its result file;
    // one that failed before its discharge answers an empty flow).
    const kidFlows = await Promise.all(kidJobs.map((j) => fetch(`${d.base}/jobs/${j.jobID}/results/flow?max_points=50`)
      .then((r) => (r.ok ? r.json() : null)).catch(() => null)));
    const disKids = kidJobs.filter((j, i) => kidFlows[i] && kidFlows[i].time.length > 0 && kidFlows[i].discharge_begin_time !== null);
    const noDisKids = kidJobs.filter((j) => j.status === 'failed' && !disKids.includes(j));
    const okSums = await Promise.all(disKids.map((j) => api(d.base, `/jobs/${j.jobID}/results/summary`)));
    const Ds = 2 * okSums[0].geometry.silo_radius;
    const R = okSums[0].geometry.silo_radius;
    const figPage = async (fig, extra = '') => {
      await page.goto(`${d.base}/#/figures/${fig}?jobs=${parent}${extra}`);
      await page.waitForSelector(`#fig-holder[data-ready="1"][data-fig="${fig}"]`, { timeout: 60000 });
      await sleep(300);
      return page.evaluate((f) => ({ fig: window.__granaryFigures[f], opt: window.__granaryCharts[`fig-${f}`].getOption() }), fig);
    };
    const f1a = await figPage('1a');
    const flowKid = await api(d.base, `/jobs/${f1a.fig.jobs[0]}/results/flow?max_points=3000`);
    const s0 = f1a.fig.series[0].data;
    const dx = Math.max(...s0.map(([x], i) => Math.abs(x - flowKid.height[i] / Ds)));
    check(f1a.fig.series.length === disKids.length && dx <= 1e-12, `Fig. 1a: one curve per W against h/Ds (${f1a.fig.series.map((s) => s.name).join(', ')}; max diff ${dx})`);
    check(f1a.opt.xAxis[0].name === 'h / Ds' && f1a.fig.marks.filter((m) => m.xAxis !== undefined).length >= 2,
      `Fig. 1a: vertical lines at the h_fill (${f1a.fig.marks.map((m) => m.name).join(', ')})`);
    const figWarn = await page.textContent('#fig-warn');
    check(noDisKids.every((j) => figWarn.includes(j.jobID.slice(0, 8)) && figWarn.includes('failed before its discharge') &&
      figWarn.includes(j.granary.error.slice(0, 30))) && f1a.fig.jobs.every((id) => !noDisKids.some((j) => j.jobID === id)),
    `Fig. 1a: ${noDisKids.length} run(s) that failed before the discharge drawn as no curve, named in the banner ("${figWarn.slice(0, 120)}…")`);
    const partKids = disKids.filter((j) => j.status === 'failed');
    if (partKids.length) {
      const names = f1a.opt.series.filter((x) => x.lineStyle && x.lineStyle.type === 'dashed').map((x) => x.name);
      check(names.length === partKids.length && names.every((n) => n.endsWith('(failed)')),
        `Fig. 1a: a run that failed during its discharge is drawn dashed, "(failed)" in its legend (${names.join(', ')})`);
    }
    await shot(page, 'fig-1a');
    const f1b = await figPage('1b');
    const firstT = f1b.fig.series.map((s) => (s.data[0] || [NaN])[0]);
    check(firstT.every((t) => t >= 0 && t < 0.01), `Fig. 1b: t counts from each run's plug removal (first t = ${firstT.map((t) => t.toFixed(4)).join(', ')} s)`);
    check(f1b.opt.xAxis[1].type === 'log', 'Fig. 1b: the h\'(W) inset on a log axis');
    await shot(page, 'fig-1b');
    const f2 = await figPage('2');
    const f2n = f2.opt.series.length;
    const vm2 = f2.opt.visualMap[0];
    check(f2n === 2 * f2.fig.panels.length / 2 && f2n >= 4 && vm2.min === -vm2.max && f2.opt.visualMap.length === 1,
      `Fig. 2: ${f2n} maps, free beside forced, one colour scale centred on 0`);
    const g2 = f2.opt.grid[0];
    const a2 = (g2.width / g2.height) / ((f2.opt.xAxis[0].max - f2.opt.xAxis[0].min) / ((f2.opt.yAxis[0].max - f2.opt.yAxis[0].min) * 2));
    check(Math.abs(a2 - 1) < 0.02, `Fig. 2: true aspect (ratio ${a2.toFixed(3)})`);
    await shot(page, 'fig-2');
    const f3 = await figPage('3');
    check(JSON.stringify(f3.fig.planes) === JSON.stringify(['Ds', 'Ds2', 'D2', 'd2']), `Fig. 3: rows z = Ds, Ds/2, D/2, d/2 (${f3.fig.planes})`);
    const colT = f3.opt.title.map((t) => t.text).filter((t) => /^h\/Ds = /.test(t));
    check(colT.length === f3.fig.hfill.length, `Fig. 3: columns labelled by column height (${colT.join(', ')})`);
    const c3 = f3.fig.curves.find((c) => c.plane === 'd2' && c.data.some((p) => p[1] !== null));
    const p3 = await api(d.base, `/jobs/${c3.job}/results/profile?name=vz&z=${c3.z}&block=${c3.block}&size=${c3.size}&scaled=true`);
    const d3 = Math.max(...p3.r.map((r, i) => (p3.count[i] > 0 ? Math.abs(c3.data[i][1] - p3.values[i]) + Math.abs(c3.data[i][0] - r / R) : (c3.data[i][1] === null ? 0 : Infinity))));
    check(d3 <= 1e-12, `Fig. 3: v*_z against r/R equals the API's scaled profile (max diff ${d3})`);
    check(f3.opt.grid.length === f3.fig.planes.length * f3.fig.hfill.length + 1, 'Fig. 3: the unscaled inset');
    await shot(page, 'fig-3');
    const f3si = await figPage('3', '&units=si');
    check(f3si.opt.xAxis[0].name === 'r (m)' && f3si.opt.yAxis[0].name === 'v_z (m/s)', 'Fig. 3 in SI units: r (m), v_z (m/s)');
    const f4 = await figPage('4');
    check(f4.fig.columns.length === 2 && f4.fig.planes[3] === 'd2', `Fig. 4: free beside forced, planes ${f4.fig.planes}`);
    await shot(page, 'fig-4');
    const f5 = await figPage('5');
    check(JSON.stringify(f5.fig.planes) === JSON.stringify(['Ds', 'Ds2', 'D2', 'd']), `Fig. 5: v_r at z = d, not d/2 (${f5.fig.planes})`);
    const c5 = f5.fig.curves.find((c) => c.plane === 'd' && c.data.some((p) => p[1] !== null));
    const p5 = await api(d.base, `/jobs/${c5.job}/results/profile?name=vr&z=${c5.z}&block=${c5.block}&size=${c5.size}`);
    const d5 = Math.max(...p5.r.map((r, i) => (p5.count[i] > 0 ? Math.abs(c5.data[i][1] + p5.values[i]) : 0)));
    check(d5 <= 1e-12 && /−v_r/.test(f5.opt.yAxis[0].name), `Fig. 5: plots −v_r, the inward speed (max diff ${d5}; axis "${f5.opt.yAxis[0].name}")`);
    await shot(page, 'fig-5');
    await page.setViewportSize({ width: 390, height: 844 });
    await page.goto(`${d.base}/#/figures/3?jobs=${parent}`);
    await page.waitForSelector('#fig-holder[data-ready="1"][data-fig="3"]', { timeout: 60000 });
    await sleep(800);
    const ov3 = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(ov3 <= 1, `Fig. 3 fits a 390 px screen (overflow ${ov3} px)`);
    await shot(page, 'fig-3-narrow');
    await page.setViewportSize({ width: 1280, height: 900 });

    // Compare: one curve per child with a discharge, h'(W) from the summaries.
    await page.goto(`${d.base}/#/compare?jobs=${parent}`);
    await page.waitForSelector('#panel-cmp-profile-0[data-ready="1"]', { timeout: 60000 });
    const cmp2 = await page.evaluate(() => {
      const f = window.__granaryCharts['cmp-flow'].getOption();
      const o = window.__granaryCharts['cmp-onset'].getOption();
      return { flows: f.series.length, xType: o.xAxis[0].type, onset: o.series[0].data };
    });
    check(cmp2.flows === disKids.length, `compare page: one flow curve per child with a discharge (${cmp2.flows})`);
    const cmpWarn = await page.textContent('#cmp-warn');
    check(noDisKids.every((j) => cmpWarn.includes(j.jobID.slice(0, 8)) && cmpWarn.includes('failed before its discharge')),
      `compare page: the run that failed before its discharge is named in the banner ("${cmpWarn.slice(0, 120)}…")`);
    const wantOnset = disKids.map((j, i) => [j.granary.overweight, okSums[i].derived.onset_height])
      .filter(([w, h]) => w > 0 && Number.isFinite(h)).sort((a, b) => a[0] - b[0]);
    check(cmp2.xType === 'log', 'h\' is plotted against W on a log axis');
    check(JSON.stringify([...cmp2.onset].sort((a, b) => a[0] - b[0])) === JSON.stringify(wantOnset),
      `h'(W) points equal the children's summaries: ${JSON.stringify(cmp2.onset)}`);
    await shot(page, '09-sweep-compare');
    }
    check(consoleErrors.length === 0, `no errors in the page console${consoleErrors.length ? `: ${consoleErrors.slice(0, 3).join(' | ')}` : ''}`);

    // 10. A running job: the job list updates it in place (the same row
    // element, the focus kept) and Compare keeps the zoom across updates;
    // keyboard only: Tab to its link, Enter opens its page; dismiss it there.
    const long = await fetch(`${d.base}/processes/silo-discharge/execution`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ inputs: { scene: latticeScene({ n: 300, settle: 30, settleKe: 1e-30 }) } }),
    }).then((r) => r.json());
    await page.goto(`${d.base}/#/jobs`);
    const lrow = `#job-table tr[data-job="${long.jobID}"]`;
    await page.waitForSelector(`${lrow}[data-status="running"]`, { timeout: 60000 });
    await page.evaluate((sel) => { document.querySelector(sel).__mark = 1; }, lrow);
    await page.focus(`${lrow} input[type=checkbox]`);
    await page.keyboard.press('Space');
    const p0 = await page.textContent(`${lrow} .progress`);
    await sleep(4500);
    const kept = await page.evaluate((sel) => ({ same: document.querySelector(sel).__mark === 1,
      focus: document.activeElement === document.querySelector(`${sel} input[type=checkbox]`),
      checked: document.querySelector(`${sel} input[type=checkbox]`).checked }), lrow);
    const p1 = await page.textContent(`${lrow} .progress`);
    check(kept.same && kept.focus && kept.checked, `the job list updated in place (${p0} -> ${p1}): same row, focus and tick kept`);
    check(/ETA/.test(await page.textContent(`${lrow} .eta`)), 'the running job shows an ETA');
    await page.setViewportSize({ width: 390, height: 844 });
    await sleep(600);
    const runningNarrow = await page.evaluate((sel) => ({ over: document.documentElement.scrollWidth - window.innerWidth,
      right: document.querySelector(`${sel} button`).getBoundingClientRect().right }), lrow);
    check(runningNarrow.over <= 1 && runningNarrow.right <= 390, `at 390 px a running job's progress, ETA and Dismiss fit (overflow ${runningNarrow.over} px, Dismiss ends at ${runningNarrow.right.toFixed(0)} px)`);
    await shot(page, '10-jobs-running-narrow');
    await page.setViewportSize({ width: 1280, height: 900 });
    await page.focus(`${lrow} input[type=checkbox]`);
    await page.keyboard.press('Shift+Tab');
    await page.keyboard.press('Shift+Tab');
    let onLink = false;
    for (let i = 0; i < 6 && !onLink; i++) {
      await page.keyboard.press('Tab');
      onLink = await page.evaluate((id) => (document.activeElement.getAttribute('href') || '').endsWith(id), long.jobID);
    }
    check(onLink, 'keyboard only: Tab reaches the job\'s link');
    await page.keyboard.press('Enter');
    await page.waitForSelector('#status-kv[data-status="running"]', { timeout: 30000 });
    check(page.url().endsWith(`#/run/${long.jobID}`), 'keyboard only: Enter opens the run page');
    await page.goto(`${d.base}/#/compare?jobs=${long.jobID},${jobId}`);
    await page.waitForSelector('#panel-cmp-flow .chart canvas', { timeout: 60000 });
    await sleep(500);
    await page.evaluate(() => window.__granaryCharts['cmp-flow'].dispatchAction({ type: 'dataZoom', start: 20, end: 60 }));
    let bad = 0;
    let asked = 0;
    const count = (res) => { if (res.url().includes('/jobs/')) { asked++; if (res.status() >= 400) bad++; } };
    page.on('response', count);
    await sleep(11000); // two polls of a changing job
    page.off('response', count);
    check(bad === 0, `Compare with a live run: ${asked} requests in 11 s, ${bad} failing`);
    const z = await page.evaluate(() => { const o = window.__granaryCharts['cmp-flow'].getOption().dataZoom[0]; return [o.start, o.end]; });
    check(z[0] === 20 && z[1] === 60, `Compare keeps the zoom across updates (${z})`);
    await page.goto(`${d.base}/#/run/${long.jobID}`);
    await page.waitForSelector('#status-kv[data-status="running"]', { timeout: 60000 });
    page.once('dialog', (dlg) => dlg.accept());
    await page.click('#run-status button.danger');
    await page.waitForSelector('#status-kv[data-status="dismissed"]', { timeout: 60000 });
    check(await page.isVisible('#run-banner'), 'a running job dismissed from its page, a banner says so');
    await page.goto(`${d.base}/#/jobs`);
    await page.waitForSelector(`#job-table tr[data-job="${jobId}"]`, { timeout: 15000 });
    check(await page.locator(lrow).count() === 0, 'the job list hides dismissed jobs by default');
    await page.check('#show-dismissed');
    await page.waitForSelector(lrow, { timeout: 15000 });
    check(true, 'and shows them when asked');
    await page.uncheck('#show-dismissed');
    const fav = await fetch(`${d.base}/favicon.svg`);
    check(fav.ok && (await page.getAttribute('link[rel=icon]', 'href')) === 'favicon.svg', 'a favicon');

    // 11. A daemon with a bearer token: the dashboard says so, and works once
    // the token is set (kept in the browser's local storage).
    const t = await startDaemon(['--token', 'web-test-token']);
    try {
      await page.goto(`${t.base}/#/jobs`);
      await page.waitForFunction(() => /token/i.test(document.querySelector('main').textContent), null, { timeout: 15000 });
      check(true, 'a daemon with a token: the job list asks for it');
      await page.evaluate(() => localStorage.setItem('granary.token', 'web-test-token'));
      await page.reload();
      await page.waitForFunction(() => /0 job\(s\)/.test(document.querySelector('main').textContent), null, { timeout: 15000 });
      check(true, 'with the token set the job list loads');
      t.child.kill('SIGTERM');
      await Promise.race([t.exited, sleep(20000)]);
      await page.waitForFunction(() => /not answering/.test(document.getElementById('jobs-info').textContent), null, { timeout: 15000 });
      const msg = await page.textContent('#jobs-info');
      check(!/Failed to fetch/.test(msg), `a stopped daemon reads "${msg}", not "Failed to fetch"`);
      await page.evaluate(() => localStorage.removeItem('granary.token'));
    } finally {
      t.child.kill('SIGTERM');
      await Promise.race([t.exited, sleep(20000)]);
      if (!keep) rmSync(t.dir, { recursive: true, force: true });
    }
  } catch (e) {
    failures++;
    console.log(`  FAIL ${e.stack || e}`);
    try { await shot(page, '99-failure'); } catch (_) { /* page gone */ }
  } finally {
    await context.close();
    rmSync(profile, { recursive: true, force: true });
    d.child.kill('SIGTERM');
    const ex = await Promise.race([d.exited, sleep(20000).then(() => null)]);
    if (!ex) { d.child.kill('SIGKILL'); failures++; console.log('  FAIL granaryd did not stop on SIGTERM'); }
    else check(ex.code === 0, `granaryd exited cleanly on SIGTERM (code ${ex.code}, signal ${ex.signal})`);
    if (!keep) rmSync(d.dir, { recursive: true, force: true });
  }
  console.log(`screenshots:\n${shots.map((s) => `  ${s}`).join('\n')}`);
  console.log(`${checks} checks, ${failures} failed`);
  process.exit(failures ? 1 : 0);
}

main().catch((e) => { console.error(e); process.exit(1); });
