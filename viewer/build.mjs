// Builds the viewer into static files for mocapnet-server (scripts/build-viewer.sh):
// src/main.js and its imports (three.js from node_modules) bundled into
// app.js, beside index.html and style.css. Usage: node build.mjs OUT_DIR
import { build } from 'esbuild';
import { copyFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error('usage: node build.mjs OUT_DIR');
  process.exit(2);
}
mkdirSync(out, { recursive: true });
await build({
  entryPoints: [join(here, 'src/main.js')],
  bundle: true,
  format: 'esm',
  // Minified for size (the readable sources are src/; three.js's come from npm).
  minify: true,
  target: 'es2020',
  outfile: join(out, 'app.js'),
  logLevel: 'warning',
});
for (const file of ['index.html', 'style.css']) copyFileSync(join(here, file), join(out, file));
console.log(`viewer: built into ${out}`);
