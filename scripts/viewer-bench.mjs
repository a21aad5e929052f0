#!/usr/bin/env node
// Load and frame times of the viewer in headless Chromium. Chromium here
// renders WebGL2 in software (SwiftShader on the CPU), so the numbers are
// pessimistic: a GPU draws the same frames many times faster.
//
// Usage:
//   node scripts/viewer-bench.mjs [--size WxH] [--frames N] -- SKYLIT view MODEL...
// Prints one JSON line: model stats, load times (fetch, parse, upload,
// first frame; page start to ready), ms per frame with and without AO,
// split, a sun change (shadow map redrawn too) and the pick time.

import { openViewer } from './viewer-browser.mjs';
import { serve } from './viewer-serve.mjs';

const argv = process.argv.slice(2);
const dash = argv.indexOf('--');
if (dash < 0 || dash === argv.length - 1) {
  console.error('usage: node scripts/viewer-bench.mjs [--size WxH] [--frames N] -- SKYLIT view MODEL...');
  process.exit(2);
}
const options = argv.slice(0, dash);
const option = (name, fallback) => {
  const i = options.indexOf(name);
  return i >= 0 ? options[i + 1] : fallback;
};
const [width, height] = option('--size', '1280x800').split('x').map(Number);
const frames = Number(option('--frames', '20'));

const server = await serve(argv.slice(dash + 1));
try {
  const { page, stats, problems, close } = await openViewer(server.url, { width, height, timeoutMs: 300000 });
  try {
    const timing = await page.evaluate((n) => {
      const s = window.skylit;
      const out = { ao: s.bench(n) };
      s.setAo(false);
      out.noAo = s.bench(n);
      s.setAo(true);
      s.setSplit(0.5);
      out.split = s.bench(n);
      s.setSplit(null);
      s.resetView();
      const t = performance.now();
      for (let i = 0; i < n; i++) s.pick(innerWidth / 2 + i, innerHeight / 2);
      out.pick = (performance.now() - t) / n;
      // a sun change redraws the shadow map as well
      const gl = s.viewer.renderer.gl;
      const one = new Uint8Array(4);
      const t2 = performance.now();
      for (let i = 0; i < n; i++) {
        s.setSun(200 + i, 45);
        s.draw();
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, one);
      }
      out.sunChange = (performance.now() - t2) / n;
      return out;
    }, frames);
    console.log(JSON.stringify({ size: `${width}x${height}`, frames, stats, msPerFrame: timing, problems }));
  } finally {
    await close();
  }
} finally {
  await server.stop();
}
