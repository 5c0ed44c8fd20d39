// Unit checks of the dashboard's pure helpers (no browser): block size
// choice, z_view planes, grid bounds, CSV text, W/W_D from a summary, pairs.
import { readFileSync, readdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gunzipSync } from 'node:zlib';
import { toCsv, num } from '../../web/src/util.js';
import { defaultBlockSize, zViews, gridZ0, gridTop, pairs, seriesCsv } from '../../web/src/views.js';
import { overweightOf } from '../../web/src/jobs-common.js';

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
check(stale.length === 0, `web/dist matches web/src (run npm run build in web/)${stale.length ? `: stale ${stale.join(', ')}` : ''}`);
const vendored = readFileSync(join(web, 'dist', 'echarts.min.js'), 'utf8');
const pinned = JSON.parse(readFileSync(join(web, 'package-lock.json'), 'utf8')).packages['node_modules/echarts'].version;
check(vendored.includes(`"${pinned}"`) || vendored.includes(`'${pinned}'`), `web/dist/echarts.min.js is the pinned ECharts ${pinned}`);

console.log(`${checks} checks, ${failures} failed`);
process.exit(failures ? 1 : 0);
