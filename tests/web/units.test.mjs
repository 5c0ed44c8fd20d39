// Unit checks of the dashboard's pure helpers (no browser): block size
// choice, z_view planes, grid bounds, CSV text, W/W_D from a summary, pairs.
import { readFileSync, readdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gunzipSync } from 'node:zlib';
import { toCsv, num, niceRange } from '../../web/src/util.js';
import { defaultBlockSize, zViews, gridZ0, gridTop, pairs, seriesCsv, gapPairs, figurePlanes, columnHeight, runProblem } from '../../web/src/views.js';
import { overweightOf, stageText, speedText, smoothEta } from '../../web/src/jobs-common.js';

let checks = 0;
let failures = 0;
function check(cond, what) {
  checks++;
  if (!cond) failures++;
  console.log(`  ${cond ? 'ok  ' : 'FAIL'} ${what}`);
}
const close = (a, b, tol = 1e-12) => Math.abs(a - b) <= tol * Math.max(1, Math.abs(b));

check(defaultBlockSize(300000) === 10000, 'the paper\'s 10 000-grain blocks for a large packing');
check(defaultBlockSize(14000) === 2000, 'a fifth of a small packing, rounded down to a round number');
check(defaultBlockSize(300) === 50, '50-grain blocks for 300 grains');
check(defaultBlockSize(null) === 10000, 'the paper\'s size while the packing is unknown');

const summary = {
  geometry: { silo_radius: 0.015, orifice_radius: 0.0075, base_z: 0, grain_diameter: 0.001 },
  packing: { piston_mass: 114 * 2 * Math.PI * 0.015 ** 3 * 1500, bulk_density: 1500 },
  fields: { z0: 0.001, nz: 400, bin_size: 0.001 },
};
const zv = zViews(summary);
check(zv.length === 4 && close(zv[0].h, 0.0005) && close(zv[1].h, 0.0075) && close(zv[2].h, 0.015) &&
  close(zv[3].h, 0.03), `z_view = d/2, D/2, Ds/2, Ds: ${zv.map((v) => v.h).join(', ')}`);
check(zViews({}).length === 0, 'no z_view without a geometry');
check(gridZ0(summary) === 0.001 && close(gridTop(summary), 0.401), 'grid bottom and top from the summary');
check(gridTop({}) === Infinity, 'unknown grid top is unbounded');
check(close(overweightOf(summary), 114), `W/W_D from the piston mass: ${overweightOf(summary)}`);
check(overweightOf({ packing: {}, geometry: {} }) === null, 'no W/W_D without a piston mass');

check(toCsv(['a', 'b'], [[1, null], ['x,y', 'q"t']]) === 'a,b\n1,\n"x,y","q""t"\n', 'CSV quoting and empty cells');
check(JSON.stringify(pairs([1, 2, 3], [4, null, 6])) === '[[1,4],[3,6]]', 'pairs skip nulls');
const csv = seriesCsv({ series: [{ name: 's', data: [[1, 2], [3, 4]] }] }, 'x', 'y');
check(csv.header.join() === 'series,x,y' && csv.rows.length === 2, 'plotted series as CSV rows');
check(num(1234.5678) === '1235' && num(null) === '–' && num(1e-5) === '1.000e-5', 'number formatting');

// Empty bins (count 0) and missing values are gaps, never zeros.
check(JSON.stringify(gapPairs([1, 2, 3, 4], [5, 0, null, 7], [2, 0, 1, 3], (x) => x / 2)) === '[[0.5,5],[1,null],[1.5,null],[2,7]]',
  'gapPairs: count 0 and null become gaps, x scaled');
// Fig. 5 reads v_r at z = d, the others at d/2.
check(figurePlanes(summary, { radial: true })[0].key === 'd' && close(figurePlanes(summary, { radial: true })[0].h, 0.001) &&
  figurePlanes(summary)[0].key === 'd2', 'Fig. 5 plane z = d, Figs. 3-4 z = d/2');
// h = N (pi/6) d^3 / (phi pi R^2): 1000 grains of 1 mm at 0.6 in R = 5 mm: 11.1 mm
check(close(columnHeight({ packing: { solid_fraction: 0.6 }, geometry: { grain_diameter: 0.001, silo_radius: 0.005 } }, 1000),
  1000 * (Math.PI / 6) * 1e-9 / (0.6 * Math.PI * 25e-6)), 'column height of a number of grains');
const nr = niceRange(-0.0123, 1.02);
check(nr.min === -0.25 && nr.max === 1.25 && nr.step === 0.25, `round axis bounds: ${JSON.stringify(nr)}`);
// A finished run reads "finished", not the engine's one-past-the-end "end (5/4)".
const done = { status: 'successful', granary: { stage: 'end', stage_index: 4, nstages: 4, particle_steps_per_s: 0 } };
check(stageText(done) === 'finished' && speedText(done) === '–', `finished run: "${stageText(done)}", speed "${speedText(done)}"`);
check(stageText({ status: 'running', granary: { stage: 'discharge', stage_index: 3, nstages: 4 } }) === 'discharge (4/4)', 'running stage with its number');
check(stageText({ status: 'running', granary: { stage: 'end', stage_index: 4, nstages: 4 } }) === 'end', 'no "(5/4)" even while running');
// The ETA moves a fraction of the way to a new report and at most a quarter
// of itself (+5 s): 25 s then a report of 562 s two seconds later reads 34 s.
const job = (eta) => ({ jobID: 'x', status: 'running', granary: { eta_s: eta } });
smoothEta(job(25), 0);
const e2 = smoothEta(job(562), 2000);
check(close(e2, 23 + 0.25 * 23 + 5), `ETA 25 s then 562 s reads ${e2.toFixed(1)} s, not 562`);
let e = e2;
for (let t = 4000; t <= 60000; t += 2000) e = smoothEta(job(562 - t / 1000), t);
check(e > 400 && e < 562, `and converges on a steady report within a minute (${e.toFixed(0)} s)`);

// The served files are the sources as they are (npm run build after an edit).
const web = join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'web');
const stale = readdirSync(join(web, 'src')).filter((f) => {
  const src = readFileSync(join(web, 'src', f));
  try {
    return !src.equals(readFileSync(join(web, 'dist', f))) ||
      !src.equals(gunzipSync(readFileSync(join(web, 'dist', `${f}.gz`))));
  } catch (e) {
    return true;
  }
});
// The failed-runs banner: a run with no discharge is named with its error.
const failedJob = { jobID: 'f', status: 'failed', granary: { error: 'stage settle_piston: overlap' } };
check(runProblem({ job: failedJob, summary: {}, discharged: false, partial: true }) === 'failed before its discharge: stage settle_piston: overlap',
  'a run that failed before its discharge: "failed before its discharge: <error>"');
check(/^failed during its discharge: stage settle_piston: overlap — what it measured is drawn dashed$/.test(runProblem({ job: failedJob, summary: {}, discharged: true, partial: true })),
  'a run that failed during its discharge: drawn dashed, said so');
check(runProblem({ job: { jobID: 's', status: 'successful' }, summary: {}, discharged: true, partial: false }) === null,
  'a successful run with a discharge: nothing in the banner');
check(runProblem({ job: { jobID: 'd', status: 'dismissed' }, summary: { outcome: { status: 'interrupted' } }, discharged: true, partial: true }).startsWith('interrupted during its discharge'),
  'an interrupted run: "interrupted during its discharge"');

check(stale.length === 0, `web/dist matches web/src (run npm run build in web/)${stale.length ? `: stale ${stale.join(', ')}` : ''}`);
const vendored = readFileSync(join(web, 'dist', 'echarts.min.js'), 'utf8');
const pinned = JSON.parse(readFileSync(join(web, 'package-lock.json'), 'utf8')).packages['node_modules/echarts'].version;
check(vendored.includes(`"${pinned}"`) || vendored.includes(`'${pinned}'`), `web/dist/echarts.min.js is the pinned ECharts ${pinned}`);

console.log(`${checks} checks, ${failures} failed`);
process.exit(failures ? 1 : 0);
