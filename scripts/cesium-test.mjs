#!/usr/bin/env node
// Headless checks of a `skylit tiles` tileset in CesiumJS (npm `cesium`,
// its built files served from node_modules with the tileset by
// static-serve.mjs; no network: no Ion, no imagery, no terrain), run by
// crates/cli/tests/view.rs:
//   - CesiumJS loads the tileset without errors and draws it;
//   - a pick at the centre finds a city object with its gml_id, type and
//     sky_view from the EXT_structural_metadata table;
//   - with --expect LON0,LAT0,LON1,LAT1,H0,H1 (the input's box in degrees
//     and metres above the ellipsoid, from PROJ): the tileset's bounding
//     sphere is centred in that box, within 5 % of the box's size of its
//     centre, and the surface under the pick lies in the box;
//   - with --point NAME=ID,LON,LAT,H (PROJ's position of a point on the
//     surface of object ID; NAME roof or canyon): looking straight down,
//     the pick where Cesium projects it finds ID, the surface there is
//     within 1 m of it, and the light map as Cesium samples it (A drawn
//     unlit) is brighter on the roof than in the canyon;
//   - CesiumJS as it is does not use the occlusion texture: replacing its
//     value by 1 changes no pixel;
//   - with skylit's occlusion shader (cesium/skylit-occlusion.js, the
//     README's snippet) the pixels differ measurably and are darker.
//
// Usage: node scripts/cesium-test.mjs TILESET_DIR [--size WxH] [--expect LON0,LAT0,LON1,LAT1,H0,H1]
//          [--point NAME=ID,LON,LAT,H]...
// Prints one line per check and a JSON summary; exit status 1 on failure.

import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { commonest, difference, meanLuminance, shareNot } from './pixels.mjs';
import { serveStatic } from './static-serve.mjs';
import { openPage } from './viewer-browser.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const dir = args[0];
if (!dir) {
  console.error('usage: node scripts/cesium-test.mjs TILESET_DIR [--size WxH]');
  process.exit(2);
}
const sizeAt = args.indexOf('--size');
const [width, height] = (sizeAt >= 0 ? args[sizeAt + 1] : '800x500').split('x').map(Number);
const expectAt = args.indexOf('--expect');
const expected = expectAt >= 0 ? args[expectAt + 1].split(',').map(Number) : null;
const points = [];
for (let k = 0; k < args.length; k++) {
  if (args[k] !== '--point') continue;
  const m = /^(roof|canyon)=([^,]+),([^,]+),([^,]+),([^,]+)$/.exec(args[k + 1] ?? '');
  if (!m || [m[3], m[4], m[5]].some((v) => !Number.isFinite(Number(v)))) {
    console.error('--point takes roof|canyon=ID,LON,LAT,H');
    process.exit(2);
  }
  points.push({ name: m[1], id: m[2], lon: Number(m[3]), lat: Number(m[4]), h: Number(m[5]) });
}
if (expected && (expected.length !== 6 || expected.some((v) => !Number.isFinite(v)))) {
  console.error('--expect takes LON0,LAT0,LON1,LAT1,H0,H1');
  process.exit(2);
}

let failed = 0;
function check(ok, what, detail = '') {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? `: ${detail}` : ''}`);
  if (!ok) failed++;
}

const server = await serveStatic({
  '/': path.join(here, 'cesium'),
  '/cesium/': path.join(here, '..', 'node_modules', 'cesium', 'Build', 'Cesium'),
  '/tiles/': dir,
});
const summary = {};
try {
  const { page, stats, problems, close } = await openPage(`${server.url}index.html?globe=0&sky=0`, {
    width,
    height,
    hook: 'cesiumTest',
    timeoutMs: 240000,
  });
  summary.stats = stats;
  try {
    const frame = async (mode) => {
      await page.evaluate((m) => window.cesiumTest.show(m), mode);
      const f = await page.evaluate(() => window.cesiumTest.frame());
      return { width: f.width, height: f.height, data: Buffer.from(f.data, 'base64') };
    };
    check(stats.loads > 0 && stats.failures.length === 0, 'CesiumJS loads the tileset', `${stats.loads} tiles loaded, failures: ${JSON.stringify(stats.failures)}`);

    const plain = await frame('plain');
    const background = commonest(plain);
    const drawn = shareNot(plain, background);
    summary.drawnShare = drawn;
    check(drawn > 0.1, 'the city is drawn (non-background pixels)', `${(100 * drawn).toFixed(1)} % of the canvas, background ${background}`);

    const picked = await page.evaluate(() => window.cesiumTest.pick());
    summary.pick = picked;
    check(
      typeof picked?.gml_id === 'string' && picked.gml_id.length > 0 && typeof picked.type === 'string' && typeof picked.sky_view === 'number',
      'a pick finds a city object with its properties',
      JSON.stringify(picked),
    );

    if (expected) placement(expected, await page.evaluate(() => window.cesiumTest.place()), picked, summary);

    if (points.length) probes(await page.evaluate((p) => window.cesiumTest.probe(p), points), summary);

    const one = await frame('occlusion-one');
    const own = difference(plain, one);
    summary.cesiumOwnOcclusion = own;
    check(own.mean < 0.05, 'CesiumJS as it is ignores the occlusion texture', `mean |Δ| ${own.mean.toFixed(3)}, ${(100 * own.changed).toFixed(2)} % of pixels`);

    const snippet = await frame('snippet');
    const d = difference(plain, snippet);
    const [lumPlain, lumSnippet] = [meanLuminance(plain), meanLuminance(snippet)];
    summary.snippet = { ...d, lumPlain, lumSnippet };
    check(d.mean > 1 && d.changed > 0.05, 'with the occlusion shader the pixels differ', `mean |Δ| ${d.mean.toFixed(2)}, ${(100 * d.changed).toFixed(1)} % of pixels`);
    check(lumSnippet < lumPlain, 'the occlusion shader only darkens', `mean luminance ${lumSnippet.toFixed(1)} with, ${lumPlain.toFixed(1)} without`);

    const again = await frame('plain');
    const r = difference(plain, again);
    check(r.mean < 0.05, 'without the shader the first picture comes back', `mean |Δ| ${r.mean.toFixed(3)}`);
    check(problems.length === 0, 'no console errors, failed requests or HTTP errors', problems.join('; '));
  } finally {
    await close();
  }
} finally {
  await server.close();
}
const outside = server.requests.filter((r) => !r.startsWith('200 '));
check(outside.length === 0, 'every request was for a file that is there', outside.join(', '));
console.log(JSON.stringify(summary));
if (!expected) console.log('note: no --expect, the bounding sphere not checked');
if (!points.length) console.log('note: no --point, the light map and the objects\' places not checked');
if (failed) {
  console.log(`cesium-test: ${failed} check(s) failed`);
  process.exit(1);
}
console.log('cesium-test: all checks passed');

/** Metres between two points given in degrees (a local flat approximation, fine over a city). */
function metres(a, b) {
  const r = 6371000;
  const rad = Math.PI / 180;
  const dx = (b.lon - a.lon) * rad * r * Math.cos(((a.lat + b.lat) / 2) * rad);
  const dy = (b.lat - a.lat) * rad * r;
  return Math.hypot(dx, dy);
}

/** The tiles sit where PROJ puts the input. */
function placement([lon0, lat0, lon1, lat1, h0, h1], place, picked, summary) {
  const inBox = (p, slack) =>
    p && p.lon >= lon0 && p.lon <= lon1 && p.lat >= lat0 && p.lat <= lat1 && p.h >= h0 - slack && p.h <= h1 + slack;
  const centre = { lon: (lon0 + lon1) / 2, lat: (lat0 + lat1) / 2 };
  const size = metres({ lon: lon0, lat: lat0 }, { lon: lon1, lat: lat1 });
  const off = metres(centre, place.centre);
  summary.placement = { place, boxCentre: centre, boxDiagonalM: size, centreOffM: off, pickAt: picked?.at ?? null };
  check(
    inBox(place.centre, 0) && off <= 0.05 * size,
    "the tileset's bounding sphere is centred on the input's position",
    `centre ${place.centre.lon.toFixed(6)}, ${place.centre.lat.toFixed(6)}, h ${place.centre.h.toFixed(1)} m; ${off.toFixed(1)} m from the box centre (diagonal ${size.toFixed(0)} m)`,
  );
  const at = picked?.at;
  check(
    inBox(at, 0.5),
    'the surface under the pick lies in the input box',
    at ? `${at.lon.toFixed(6)}, ${at.lat.toFixed(6)}, h ${at.h.toFixed(2)} m (heights ${h0}–${h1} m)` : 'no position',
  );
}

/** At a lit roof and in a street canyon, where PROJ puts them: Cesium finds the right object there, on the surface, and the baked light. */
function probes(points, summary) {
  // Cesium writes its unlit output sRGB-encoded: the light map's A is linear
  const linear = (c) => (c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4);
  for (const p of points) p.a = p.light === null || p.light === undefined ? null : linear(p.light);
  summary.probes = points;
  for (const p of points) {
    check(
      p.seen && p.picked === p.id && p.offM !== null && p.offM < 1,
      `the ${p.name} is where PROJ puts it`,
      `${p.lon}, ${p.lat}, h ${p.h}: picked ${p.picked}, surface ${p.offM?.toFixed(3)} m away`,
    );
  }
  const roof = points.find((p) => p.name === 'roof');
  const canyon = points.find((p) => p.name === 'canyon');
  if (roof && canyon) {
    check(
      roof.a > 0.9 && canyon.a < 0.5,
      'the baked light is brighter on the open roof than in the street canyon',
      `A ${roof.a?.toFixed(2)} on the roof, ${canyon.a?.toFixed(2)} in the canyon`,
    );
  }
}
