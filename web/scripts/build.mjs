// Builds web/dist, the files granaryd serves at /: the sources as they are,
// Apache ECharts from node_modules (the version pinned in package-lock.json),
// and a gzip copy of each file for clients that accept it.
import { copyFileSync, mkdirSync, readdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gzipSync } from 'node:zlib';

const root = join(dirname(fileURLToPath(import.meta.url)), '..');
const src = join(root, 'src');
const dist = join(root, 'dist');

rmSync(dist, { recursive: true, force: true });
mkdirSync(dist, { recursive: true });
const files = readdirSync(src).filter((f) => /\.(html|js|css|svg)$/.test(f));
for (const f of files) copyFileSync(join(src, f), join(dist, f));
copyFileSync(join(root, 'node_modules/echarts/dist/echarts.min.js'), join(dist, 'echarts.min.js'));
// ECharts is Apache-2.0: its licence and notice travel with the copy.
copyFileSync(join(root, 'node_modules/echarts/LICENSE'), join(dist, 'echarts.LICENSE.txt'));
copyFileSync(join(root, 'node_modules/echarts/NOTICE'), join(dist, 'echarts.NOTICE.txt'));
const version = JSON.parse(readFileSync(join(root, 'node_modules/echarts/package.json'), 'utf8')).version;
for (const f of [...files, 'echarts.min.js']) {
  // mtime-free gzip (no name, fixed level) so a rebuild gives the same bytes
  writeFileSync(join(dist, `${f}.gz`), gzipSync(readFileSync(join(dist, f)), { level: 9 }));
}
console.log(`web/dist: ${files.length} files + echarts ${version}, each with a .gz copy`);
