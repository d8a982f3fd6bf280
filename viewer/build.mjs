// Bundle and minify the replay page's script with the parts of three.js it
// uses into ../target/viewer/viewer.js (outside git), three.js's licence
// notice at the top. `spherebot view` embeds that file in every page.
// Usage: node build.mjs [output path]   (scripts/build-viewer.sh runs it)
import { build } from 'esbuild';
import { readFileSync, statSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const out = resolve(process.argv[2] || resolve(here, '../target/viewer/viewer.js'));
const threePkg = JSON.parse(readFileSync(resolve(here, 'node_modules/three/package.json'), 'utf8'));
const licence = readFileSync(resolve(here, 'node_modules/three/LICENSE'), 'utf8').trim();
const banner =
  `/*! spherebot 3-D replay page. Contains three.js ${threePkg.version} (https://threejs.org), under this licence:\n\n` +
  `${licence.replaceAll('*/', '* /')}\n*/`;

await build({
  entryPoints: [resolve(here, 'src/main.js')],
  bundle: true,
  minify: true,
  format: 'iife',
  target: ['es2020'],
  legalComments: 'none', // the one notice is the banner, with the full licence text
  banner: { js: banner },
  outfile: out,
  logLevel: 'warning',
});
console.log(`build-viewer: wrote ${out} (${statSync(out).size} bytes)`);
