#!/usr/bin/env node
// The README's picture of the viewer: the example city split in the
// middle, left without and right with the baked sky light, as the page
// shows it in headless Chromium (software WebGL, so a few seconds).
//
// Usage:
//   node scripts/viewer-screenshot.mjs OUT.png [--size WxH] [--split F] -- SKYLIT VIEW-ARGS...
// e.g.
//   node scripts/viewer-screenshot.mjs docs/images/viewer-split.png -- \
//     target/release/skylit view examples/district.gml --texel-size 0.5 --rays 128
//
// The skylit command is started with `--no-open --port 0` added and
// stopped with Ctrl-C when the picture is taken.

import { openViewer } from './viewer-browser.mjs';
import { serve } from './viewer-serve.mjs';

const argv = process.argv.slice(2);
const dash = argv.indexOf('--');
if (dash < 1 || dash === argv.length - 1) {
  console.error('usage: node scripts/viewer-screenshot.mjs OUT.png [--size WxH] [--split F] -- SKYLIT view ARGS...');
  process.exit(2);
}
const [out, ...options] = argv.slice(0, dash);
const command = argv.slice(dash + 1);
const option = (name, fallback) => {
  const i = options.indexOf(name);
  return i >= 0 ? options[i + 1] : fallback;
};
const [width, height] = option('--size', '1200x750').split('x').map(Number);
const split = Number(option('--split', '0.5'));

const server = await serve(command);
try {
  const { page, problems, close } = await openViewer(server.url, { width, height });
  try {
    await page.evaluate((f) => {
      window.skylit.setSplit(f);
      window.skylit.draw();
    }, split);
    // wait for the frame the split asked for, then take the page as shown
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await page.screenshot({ path: out });
    if (problems.length) throw new Error(problems.join('; '));
    console.log(`wrote ${out}`);
  } finally {
    await close();
  }
} finally {
  await server.stop();
}
