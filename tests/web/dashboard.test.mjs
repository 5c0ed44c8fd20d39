// Browser test of the dashboard against a real granaryd on a loopback port:
// the dashboard loads, a bad parameter shows its error beside its field, a
// small job submitted from the form is seen to finish, the heat map and a
// profile plot show the job's data (read back from the charts and compared
// with the API's JSON), the run page fits a narrow screen, the compare page
// plots. Screenshots go to tests/artifacts/web/ and their paths are printed.
//
// usage: node tests/web/dashboard.test.mjs [--granaryd PATH] [--sweep-w "0,4,20"] [--keep]
// --sweep-w: the overweights W/W_D of the sweep submitted from the form (default "0,4").
// needs: chromium (Debian package) and `npm ci` in web/ (playwright-core).
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, readFileSync, rmSync, existsSync } from 'node:fs';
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
const sweepW = argOf('--sweep-w', process.env.GRANARY_WEB_SWEEP_W || '0,4');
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

// Heat-map points [ir, iz, v] against the API's field document.
function compareHeatmap(data, field) {
  let worst = 0;
  for (const [ir, iz, v] of data) worst = Math.max(worst, Math.abs(v - field.values[iz][ir]));
  let filled = 0;
  for (let iz = 0; iz < field.nz; iz++) for (let ir = 0; ir < field.nr; ir++) {
    if (field.count[iz][ir] > 0 && field.values[iz][ir] !== null) filled++;
  }
  return { worst, points: data.length, filled };
}

async function main() {
  mkdirSync(artifacts, { recursive: true });
  const d = await startDaemon();
  console.log(`granaryd at ${d.base} (data ${d.dir})`);
  const profile = mkdtempSync(join(tmpdir(), 'granary-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
    viewport: { width: 1280, height: 900 },
  });
  const page = context.pages()[0] || await context.newPage();
  const consoleErrors = [];
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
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
      if (!live && seen.size >= 2) { live = true; await shot(page, '03-run-live'); }
      await sleep(1000);
    }
    if (usePreset) console.log('  skip the refresh check (the preset job is too short to watch)');
    else check(seen.size >= 2, `the run page refreshed while the job ran (${seen.size} different newest points: ${[...seen].slice(0, 4).join(' ')})`);
    await page.waitForSelector('#status-kv[data-status="successful"], #status-kv[data-status="failed"]',
      { timeout: 30000 });
    const status = await page.getAttribute('#status-kv', 'data-status');
    check(status === 'successful', `job finished as ${status}, ${((Date.now() - t0) / 1000).toFixed(0)} s after its page opened`);

    // 4. Heat map of the job's data, compared with the API's field.
    await page.waitForSelector('#panel-heatmap[data-ready="1"]', { timeout: 60000 });
    await sleep(1500); // the final refresh after the status change
    await page.waitForSelector('#panel-heatmap[data-ready="1"]', { timeout: 60000 });
    const hm = await page.evaluate(() => {
      const p = document.getElementById('panel-heatmap');
      const opt = window.__granaryCharts.heatmap.getOption();
      return { ...p.dataset, data: opt.series[0].data, lines: (opt.series[0].markLine || {}).data || [] };
    });
    const field = await api(d.base, `/jobs/${jobId}/results/field?name=${hm.field}&block=${hm.block}&size=${hm.size}`);
    const cmp = compareHeatmap(hm.data, field);
    check(cmp.points > 0 && cmp.points === cmp.filled,
      `heat map plots every filled bin of block ${hm.block} (${cmp.points} of ${cmp.filled})`);
    check(cmp.worst <= 1e-12, `heat map values equal the API's ${hm.field} field (max diff ${cmp.worst})`);
    check(hm.lines.length >= 2, `z_view lines drawn on the heat map: ${hm.lines.map((l) => l.name).join(', ')}`);
    const vzMax = Math.max(...hm.data.map((x) => Math.abs(x[2])));
    check(vzMax > 0, `the heat map is not empty (max |v_z| = ${vzMax.toPrecision(3)} m/s)`);

    // 5. A profile plot (z_view = D/2), compared with the API's profile.
    await page.waitForSelector('#panel-profile-1[data-ready="1"]', { timeout: 60000 });
    const pr = await page.evaluate(() => {
      const p = document.getElementById('panel-profile-1');
      const opt = window.__granaryCharts['profile-1'].getOption();
      return { ...p.dataset, series: opt.series.map((s) => s.data) };
    });
    const blocksUsed = pr.blocks.split(',').filter(Boolean);
    check(blocksUsed.length > 0 && pr.series.length === blocksUsed.length, `profile curves for blocks ${pr.blocks}`);
    let worst = 0;
    let points = 0;
    for (let j = 0; j < blocksUsed.length; j++) {
      const doc = await api(d.base, `/jobs/${jobId}/results/profile?name=${pr.name}&z=${pr.z}&block=${blocksUsed[j]}&size=${pr.size}`);
      const want = doc.r.map((r, i) => [r, doc.values[i]]).filter((x) => x[1] !== null);
      const got = pr.series[j] || [];
      if (got.length !== want.length) worst = Infinity;
      for (let i = 0; i < Math.min(got.length, want.length); i++) {
        worst = Math.max(worst, Math.abs(got[i][0] - want[i][0]), Math.abs(got[i][1] - want[i][1]));
        points++;
      }
    }
    check(points > 0 && worst <= 1e-12, `profile v_z(r) at z = ${pr.z} m equals the API's (${points} points, max diff ${worst})`);
    // The field through the discharge: one map per ticked block, one colour scale.
    await page.waitForSelector('#heatmap-stages .panel[data-ready="1"]', { timeout: 60000 });
    const stages = await page.evaluate(() => [...document.querySelectorAll('#heatmap-stages .panel')].map((p) => {
      const id = p.dataset.chart || p.querySelector('[data-chart]').dataset.chart;
      const opt = window.__granaryCharts[id].getOption();
      return { block: p.dataset.block, n: opt.series[0].data.length, min: opt.visualMap[0].min, max: opt.visualMap[0].max };
    }));
    check(stages.length === blocksUsed.length && stages.every((x) => x.n > 0),
      `one heat map per ticked block (${stages.map((x) => `#${x.block}: ${x.n} bins`).join(', ')})`);
    check(stages.every((x) => x.min === stages[0].min && x.max === stages[0].max), 'the block heat maps share one colour scale');
    await page.selectOption('#profile-kind', 'vzs');
    await page.waitForFunction(() => document.getElementById('panel-profile-0').dataset.kind === 'vzs', null, { timeout: 30000 });
    await shot(page, '04-run-finished');

    // 6. A narrow screen: nothing wider than the viewport.
    await page.setViewportSize({ width: 390, height: 844 });
    await sleep(800);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 1, `run page fits a 390 px screen (overflow ${overflow} px)`);
    await shot(page, '05-run-narrow');
    await page.setViewportSize({ width: 1280, height: 900 });

    // 7. The job list shows the finished job with its status and progress.
    await page.goto(`${d.base}/#/jobs`);
    const row = page.locator(`#job-table tr[data-job="${jobId}"]`);
    await row.waitFor({ timeout: 15000 });
    check(await row.getAttribute('data-status') === 'successful' &&
      (await row.locator('.progress').textContent()).includes('100'), 'the job list shows the job successful at 100 %');
    await shot(page, '05b-jobs');

    // 8. The compare page plots the job.
    await page.goto(`${d.base}/#/compare?jobs=${jobId}`);
    await page.waitForSelector('#panel-cmp-profile-0[data-ready="1"]', { timeout: 60000 });
    const flowPts = await page.evaluate(() => window.__granaryCharts['cmp-flow'].getOption().series[0].data.length);
    const flowDoc = await api(d.base, `/jobs/${jobId}/results/flow`);
    check(flowPts > 0 && flowPts === flowDoc.rate.filter((x) => x !== null).length,
      `compare page plots the flow (${flowPts} points)`);
    // Its field map of block 0 is the API's field; two blocks give two columns of profiles.
    await page.waitForSelector('#panel-cmp-field-0[data-ready="1"]', { timeout: 60000 });
    const cf = await page.evaluate(() => ({ ...document.getElementById('panel-cmp-field-0').dataset,
      data: window.__granaryCharts['cmp-field-0'].getOption().series[0].data }));
    const cfDoc = await api(d.base, `/jobs/${jobId}/results/field?name=${cf.field}&block=${cf.block}&size=${cf.size}`);
    const cfCmp = compareHeatmap(cf.data, cfDoc);
    check(cfCmp.points === cfCmp.filled && cfCmp.worst <= 1e-12,
      `compare page field map equals the API's (${cfCmp.points} bins, max diff ${cfCmp.worst})`);
    await page.fill('#cmp-block', '0, 1');
    await page.dispatchEvent('#cmp-block', 'change');
    await page.waitForSelector('#panel-cmp-profile-1-1[data-ready="1"]', { timeout: 60000 });
    check(await page.locator('#panel-cmp-profile-1-1').getAttribute('data-block') === '1',
      'two blocks: a second column of profiles (block #1)');
    await shot(page, '06-compare');

    // 9. A sweep from the form; its compare page: one curve per child, and
    // h' against W on a log axis equal to the children's summaries.
    // The tiny preset's silo shorthand; by default one free child (W = 0),
    // --sweep-w "0,4,20" for forced ones.
    {
    const ws = sweepW.split(/[\s,]+/).filter(Boolean);
    await page.goto(`${d.base}/#/submit`);
    await page.selectOption('#preset', 'tiny');
    await page.selectOption('#process', 'silo-sweep');
    await page.fill('#overweights', ws.join(', '));
    await page.click('#submit-button');
    await page.waitForURL(/#\/run\//, { timeout: 15000 });
    const parent = decodeURIComponent(page.url().split('#/run/')[1]);
    const t1 = Date.now();
    let kids = [];
    while (Date.now() - t1 < JOB_TIMEOUT_MS) {
      const pj = await api(d.base, `/jobs/${parent}`);
      kids = ((pj.granary && pj.granary.children) || []).map((c) => (typeof c === 'string' ? c : c.jobID));
      const states = await Promise.all(kids.map((k) => api(d.base, `/jobs/${k}`).then((j) => j.status)));
      if (pj.status === 'failed' || states.includes('failed')) throw new Error(`sweep failed: ${pj.status} ${states}`);
      if (kids.length === ws.length && states.every((st) => st === 'successful')) break;
      await sleep(2000);
    }
    check(kids.length === ws.length, `sweep ${parent} ran ${ws.length} child(ren) (W/W_D = ${ws.join(', ')}) in ${((Date.now() - t1) / 1000).toFixed(0)} s`);
    await page.waitForSelector('#run-children li', { timeout: 30000 });
    check(await page.locator('#run-children li').count() === ws.length, 'the parent\'s page lists its children');
    await page.goto(`${d.base}/#/compare?jobs=${parent}`);
    await page.waitForSelector('#panel-cmp-profile-0[data-ready="1"]', { timeout: 60000 });
    const cmp2 = await page.evaluate(() => {
      const f = window.__granaryCharts['cmp-flow'].getOption();
      const o = window.__granaryCharts['cmp-onset'].getOption();
      return { flows: f.series.length, xType: o.xAxis[0].type, onset: o.series[0].data };
    });
    check(cmp2.flows === ws.length, `compare page: one flow curve per child (${cmp2.flows})`);
    const sums = await Promise.all(kids.map(async (k) => [await api(d.base, `/jobs/${k}`), await api(d.base, `/jobs/${k}/results/summary`)]));
    // W = 0 has no place on a log axis: the free run is left out.
    const wantOnset = sums.filter(([j, s]) => j.granary.overweight > 0 && Number.isFinite(s.derived.onset_height))
      .map(([j, s]) => [j.granary.overweight, s.derived.onset_height]).sort((a, b) => a[0] - b[0]);
    const gotOnset = [...cmp2.onset].sort((a, b) => a[0] - b[0]);
    check(cmp2.xType === 'log', 'h\' is plotted against W on a log axis');
    check(JSON.stringify(gotOnset) === JSON.stringify(wantOnset),
      `h'(W) points equal the children's summaries: ${JSON.stringify(gotOnset)}`);
    await shot(page, '07-sweep-compare');
    }
    check(consoleErrors.length === 0, `no errors in the page console${consoleErrors.length ? `: ${consoleErrors.slice(0, 3).join(' | ')}` : ''}`);

    // 10. Dismissing a running job from its page (the confirm dialog accepted).
    const long = await fetch(`${d.base}/processes/silo-discharge/execution`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ inputs: { scene: latticeScene({ n: 300, settle: 30, settleKe: 1e-30 }) } }),
    }).then((r) => r.json());
    await page.goto(`${d.base}/#/run/${long.jobID}`);
    await page.waitForSelector('#status-kv[data-status="running"]', { timeout: 60000 });
    page.once('dialog', (dlg) => dlg.accept());
    await page.click('#run-status button.danger');
    await page.waitForSelector('#status-kv[data-status="dismissed"]', { timeout: 60000 });
    check(true, 'a running job dismissed from its page');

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
