#!/usr/bin/env node
// The README's picture of a `skylit tiles` tileset in CesiumJS: the city
// twice, split in the middle, left as CesiumJS shows it by itself, right
// with skylit's occlusion shader (scripts/cesium/skylit-occlusion.js), on
// the bare WGS 84 ellipsoid (no imagery, no terrain, no network), taken in
// headless Chromium (software WebGL, so it takes a while).
//
// Usage:
//   node scripts/cesium-screenshot.mjs TILESET_DIR OUT.png [--size WxH] [--no-globe]
// e.g.
//   target/release/skylit tiles examples/district.gml -o out/tiles --tile-size 128 --rays 128
//   node scripts/cesium-screenshot.mjs out/tiles docs/images/tiles-cesium.png

import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serveStatic } from './static-serve.mjs';
import { openPage } from './viewer-browser.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const [dir, out] = args;
if (!dir || !out) {
  console.error('usage: node scripts/cesium-screenshot.mjs TILESET_DIR OUT.png [--size WxH] [--no-globe]');
  process.exit(2);
}
const sizeAt = args.indexOf('--size');
const [width, height] = (sizeAt >= 0 ? args[sizeAt + 1] : '1200x750').split('x').map(Number);
const globe = args.includes('--no-globe') ? 0 : 1;

const server = await serveStatic({
  '/': path.join(here, 'cesium'),
  '/cesium/': path.join(here, '..', 'node_modules', 'cesium', 'Build', 'Cesium'),
  '/tiles/': dir,
});
try {
  const { page, problems, close } = await openPage(`${server.url}index.html?split=1&globe=${globe}&msaa=4`, {
    width,
    height,
    hook: 'cesiumTest',
    timeoutMs: 600000,
  });
  try {
    await page.evaluate(() => window.cesiumTest.frame());
    await page.screenshot({ path: out });
    if (problems.length) throw new Error(problems.join('; '));
    console.log(`wrote ${out}`);
  } finally {
    await close();
  }
} finally {
  await server.close();
}
