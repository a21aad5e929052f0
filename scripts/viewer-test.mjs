#!/usr/bin/env node
// Headless checks of `skylit view` on the example city, one GLB or its
// tileset from `skylit tiles` (run by crates/cli/tests/view.rs, which
// starts the server):
//   - the page loads the model without console errors and draws it;
//   - pixels change measurably between AO on and off, AO darkens;
//   - the split view shows without AO on the left, with AO on the right;
//   - AO only is grey;
//   - clicking the tower's roof shows gml:id "tower", the sky shows nothing;
//   - zooming changes the view and R resets it; F, W, E walk and climb;
//   - with --tileset: tiles load and are drawn, the pick names its tile and
//     the object's mean light from the property table, a view away from
//     the city culls the tiles, a larger screen-space error threshold draws
//     fewer, a budget of 0 bytes drops the tiles out of view and keeps the
//     drawn ones, and the full view comes back.
//
// Usage: node scripts/viewer-test.mjs URL [--tileset]
// Prints one line per check and a JSON summary; exit status 1 on failure.

import { difference, luminance } from './pixels.mjs';
import { frame, openViewer } from './viewer-browser.mjs';

const url = process.argv[2];
const tileset = process.argv.includes('--tileset');
if (!url) {
  console.error('usage: node scripts/viewer-test.mjs URL [--tileset]');
  process.exit(2);
}

let failed = 0;
function check(ok, what, detail = '') {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? `: ${detail}` : ''}`);
  if (!ok) failed++;
}

/** Background colour the page clears to, sRGB bytes (renderer.js's default). */
const BACKGROUND = [0.52, 0.62, 0.78].map((c) => Math.round(255 * (c <= 0.0031308 ? c * 12.92 : 1.055 * c ** (1 / 2.4) - 0.055)));

const isBackground = (d, i) => Math.abs(d[i] - BACKGROUND[0]) <= 2 && Math.abs(d[i + 1] - BACKGROUND[1]) <= 2 && Math.abs(d[i + 2] - BACKGROUND[2]) <= 2;

const { page, stats, problems, close } = await openViewer(url);
const summary = { stats };
try {
  const ao = await frame(page);
  let drawn = 0;
  let lumAo = 0;
  for (let i = 0; i < ao.data.length; i += 4) {
    if (!isBackground(ao.data, i)) drawn++;
    lumAo += luminance(ao.data, i);
  }
  const share = drawn / (ao.width * ao.height);
  summary.drawnShare = share;
  if (tileset) {
    const t = stats.tileset;
    check(
      t && t.loaded > 1 && t.drawn === t.loaded && t.failed === 0 && t.gpuBytes > 0,
      'tiles load and are drawn',
      JSON.stringify(t),
    );
  }
  check(stats.triangles > 0 && stats.features > 0, 'model read', `${stats.triangles} triangles, ${stats.features} objects, ${stats.drawCalls} draw calls`);
  check(share > 0.1, 'the city is drawn (non-background pixels)', `${(100 * share).toFixed(1)} % of the canvas`);

  // AO on / off
  await page.evaluate(() => window.skylit.setAo(false));
  const flat = await frame(page);
  let lumFlat = 0;
  for (let i = 0; i < flat.data.length; i += 4) lumFlat += luminance(flat.data, i);
  const onOff = difference(ao, flat);
  summary.aoOnOff = onOff;
  check(onOff.mean > 1 && onOff.changed > 0.05, 'pixels change between AO on and off', `mean |Δ| ${onOff.mean.toFixed(2)}, ${(100 * onOff.changed).toFixed(1)} % of pixels`);
  check(lumAo < lumFlat, 'AO only darkens', `mean luminance ${(lumAo / (ao.data.length / 4)).toFixed(1)} with, ${(lumFlat / (flat.data.length / 4)).toFixed(1)} without`);

  // split at the middle: left as without AO, right as with AO
  await page.evaluate(() => {
    window.skylit.setAo(true);
    window.skylit.setSplit(0.5);
  });
  const split = await frame(page);
  const mid = Math.round(split.width / 2);
  const leftFlat = difference(split, flat, 0, mid - 2);
  const rightAo = difference(split, ao, mid + 2, split.width);
  const leftAo = difference(split, ao, 0, mid - 2);
  const rightFlat = difference(split, flat, mid + 2, split.width);
  summary.split = { leftFlat, rightAo, leftAo, rightFlat };
  check(leftFlat.mean < 0.5 && rightAo.mean < 0.5, 'split: left half is without AO, right half with AO', `mean |Δ| ${leftFlat.mean.toFixed(2)} / ${rightAo.mean.toFixed(2)}`);
  check(leftAo.changed > 0.02 && rightFlat.changed > 0.02, 'split: both halves differ from the other look', `${(100 * leftAo.changed).toFixed(1)} % / ${(100 * rightFlat.changed).toFixed(1)} %`);
  const line = await page.evaluate(() => !document.getElementById('split-line').hidden);
  check(line, 'split line shown');

  // AO only: grey
  await page.evaluate(() => {
    window.skylit.setSplit(null);
    window.skylit.setLook('aoOnly');
  });
  // (antialiased edges blend grey with the blue background: a small share)
  const colouredShare = (f) => {
    let coloured = 0;
    let model = 0;
    for (let i = 0; i < f.data.length; i += 4) {
      if (isBackground(f.data, i)) continue;
      model++;
      if (Math.abs(f.data[i] - f.data[i + 1]) > 1 || Math.abs(f.data[i + 1] - f.data[i + 2]) > 1) coloured++;
    }
    return coloured / Math.max(model, 1);
  };
  const grey = colouredShare(await frame(page));
  const colour = colouredShare(ao);
  check(grey < 0.02 && colour > 0.5, 'AO only is grey', `${(100 * grey).toFixed(2)} % coloured pixels, ${(100 * colour).toFixed(0)} % with AO`);
  await page.evaluate(() => window.skylit.setLook('ao'));

  // picking: the tower's roof, clicked with the mouse through the page's own projection
  const target = await page.evaluate(() => {
    const top = window.skylit.featureTop('tower');
    return top && window.skylit.project(top);
  });
  check(!!target, 'the tower is in the model and in view', JSON.stringify(target));
  if (target) {
    await page.mouse.click(target[0], target[1]);
    const shown = await page.evaluate(() => ({
      id: document.querySelector('#pick [data-field="gml:id"]')?.textContent,
      type: document.querySelector('#pick [data-field="type"]')?.textContent,
      light: Number(document.querySelector('#pick [data-field="light A"]')?.textContent),
      mean: Number(document.querySelector('#pick [data-field="mean A"]')?.textContent),
      tile: document.querySelector('#pick [data-field="tile"]')?.textContent,
    }));
    summary.pick = shown;
    // the property table's area-weighted mean over the tower's walls and roof
    check(shown.mean > 0.3 && shown.mean < 1, "the pick shows the object's mean light from the property table", String(shown.mean));
    if (tileset) check(/^content\/.*\.glb$/.test(shown.tile ?? ''), 'the pick names its tile', String(shown.tile));
    check(shown.id === 'tower' && shown.type === 'Building', 'click on the tower roof shows gml:id tower', JSON.stringify(shown));
    // an open flat roof, the highest in the city, sees the whole sky
    check(shown.light > 0.9 && shown.light <= 1, 'light under the cursor on the open roof is about 1', String(shown.light));
  }
  const sky = await page.evaluate(() => window.skylit.pick(2, 2));
  check(sky === null, 'a click on the sky picks nothing', JSON.stringify(sky));

  // navigation: the wheel zooms, R resets to the framed view
  const home = await frame(page);
  await page.mouse.move(400, 400);
  await page.mouse.wheel(0, -600);
  await page.waitForTimeout(100);
  const zoomed = await frame(page);
  const z = difference(home, zoomed);
  check(z.changed > 0.05, 'the wheel zooms', `${(100 * z.changed).toFixed(1)} % of pixels changed`);
  await page.keyboard.press('r');
  const reset = await frame(page);
  const r = difference(home, reset);
  check(r.mean < 0.01, 'R resets the view', `mean |Δ| ${r.mean.toFixed(3)}`);

  // walk/fly: F switches the mode, held W walks ahead, E climbs
  await page.keyboard.press('f');
  const fly = await page.evaluate(() => document.getElementById('fly').getAttribute('aria-pressed'));
  const eye0 = await page.evaluate(() => window.skylit.viewer.camera.eye());
  await page.keyboard.down('w');
  await page.keyboard.down('e');
  // software rendering draws few frames a second: wait for the walk, not for a time
  await page
    .waitForFunction(
      (e0) => {
        const e = window.skylit.viewer.camera.eye();
        return Math.hypot(e[0] - e0[0], e[2] - e0[2]) > 5 && e[1] > e0[1];
      },
      eye0,
      { timeout: 30000, polling: 50 },
    )
    .catch(() => {});
  await page.keyboard.up('w');
  await page.keyboard.up('e');
  const eye1 = await page.evaluate(() => window.skylit.viewer.camera.eye());
  const walked = Math.hypot(eye1[0] - eye0[0], eye1[2] - eye0[2]);
  check(fly === 'true' && walked > 5 && eye1[1] > eye0[1], 'F, W and E walk ahead and climb', `${walked.toFixed(1)} m ahead, ${(eye1[1] - eye0[1]).toFixed(1)} m up`);
  await page.keyboard.press('f');
  await page.keyboard.press('r');

  if (tileset) await tileChecks();

  check(problems.length === 0, 'no console errors, failed requests or HTTP errors', problems.join('; '));
} finally {
  await close();
}
console.log(JSON.stringify(summary));
if (failed) {
  console.log(`viewer-test: ${failed} check(s) failed`);
  process.exit(1);
}
console.log('viewer-test: all checks passed');

/** Streaming: culling, the screen-space error threshold, the memory budget. */
async function tileChecks() {
  const tiles = () => page.evaluate(() => window.skylit.tiles());
  const settle = () => page.evaluate(() => window.skylit.idle());
  await page.evaluate(() => window.skylit.resetView());
  await settle();
  const home = await tiles();

  // looking up into the sky: every tile is outside the frustum
  await page.evaluate(() => {
    const c = window.skylit.viewer.camera;
    c.look(0, -c.pitch - 1.2);
  });
  await frame(page);
  const up = await tiles();
  check(up.drawn < home.drawn, 'tiles outside the view are culled', `${up.drawn} drawn looking up, ${home.drawn} at home`);
  await page.evaluate(() => window.skylit.resetView());

  // a huge error threshold: the root is not refined (and has no content)
  await page.evaluate(() => window.skylit.setMaxScreenSpaceError(1e9));
  await frame(page);
  const coarse = await tiles();
  check(coarse.drawn < home.drawn, 'a larger screen-space error threshold draws fewer tiles', `${coarse.drawn} drawn at 1e9 px, ${home.drawn} at 16 px`);
  await page.evaluate(() => window.skylit.setMaxScreenSpaceError(16));

  // budget 0: zoomed in on part of the city, only the drawn tiles stay
  await page.evaluate(() => {
    window.skylit.setBudget(0);
    window.skylit.viewer.camera.zoom(0.15);
  });
  await settle();
  const tight = await tiles();
  check(
    tight.evicted > 0 && tight.loaded === tight.drawn && tight.drawn > 0 && tight.drawn < home.drawn,
    'past the budget the tiles out of view are dropped, the drawn ones kept',
    `${tight.evicted} dropped, ${tight.loaded} loaded, ${tight.drawn} drawn`,
  );

  // the default budget and the home view again: everything comes back
  await page.evaluate(() => {
    window.skylit.setBudget(512 * 2 ** 20);
    window.skylit.resetView();
  });
  await settle();
  const back = await tiles();
  check(back.drawn === home.drawn && back.loaded === home.drawn, 'the dropped tiles are loaded again', `${back.drawn} drawn, ${back.requests} requests in all`);
  summary.tiles = { home, up, coarse, tight, back };
}
