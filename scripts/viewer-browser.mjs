// Opens the skylit viewer in Debian's headless Chromium through
// playwright-core (never a browser download): WebGL2 through SwiftShader,
// a fresh profile folder per run, removed again on close. Shared by
// viewer-test.mjs, viewer-screenshot.mjs, viewer-bench.mjs and the CesiumJS
// scripts (cesium-test.mjs, cesium-screenshot.mjs).

import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

/** The flags the viewer's tests run Chromium with (issue 6). */
export const CHROMIUM_FLAGS = [
  '--headless',
  '--no-sandbox',
  '--use-angle=swiftshader',
  '--enable-unsafe-swiftshader',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
];

/** Debian's chromium: $SKYLIT_CHROMIUM, else /usr/bin/chromium. */
export function chromiumPath() {
  const p = process.env.SKYLIT_CHROMIUM || '/usr/bin/chromium';
  if (!existsSync(p)) throw new Error(`no chromium at ${p} (apt-get install chromium, or set SKYLIT_CHROMIUM)`);
  return p;
}

/**
 * Opens `url` in a fresh headless Chromium and waits until `hook` (the
 * name of a global the page sets, with a `ready` promise) is ready.
 * @returns {Promise<{page, stats, problems: string[], close: () => Promise<void>}>}
 *   `stats` is what `ready` resolved with; `problems` collects console
 *   errors, page errors and failed requests.
 */
export async function openPage(url, { width = 1200, height = 750, timeoutMs = 60000, hook = 'skylit' } = {}) {
  const profile = mkdtempSync(path.join(tmpdir(), 'skylit-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath(),
    headless: true,
    args: CHROMIUM_FLAGS,
    viewport: { width, height },
    deviceScaleFactor: 1,
  });
  const close = async () => {
    await context.close().catch(() => {});
    rmSync(profile, { recursive: true, force: true });
  };
  try {
    const page = context.pages()[0] ?? (await context.newPage());
    page.setDefaultTimeout(timeoutMs);
    const problems = [];
    page.on('console', (m) => {
      if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
    });
    page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
    page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
    page.on('response', (r) => {
      if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`);
    });
    const t0 = Date.now();
    await page.goto(url, { waitUntil: 'load' });
    await page.waitForFunction((name) => window[name]?.ready, hook);
    const stats = await page.evaluate((name) => window[name].ready, hook);
    stats.untilReadyMs = Date.now() - t0;
    return { page, stats, problems, close };
  } catch (e) {
    await close();
    throw e;
  }
}

/** Opens the skylit viewer at `url` and waits until it is ready (see openPage). */
export function openViewer(url, options = {}) {
  return openPage(url, { ...options, hook: 'skylit' });
}

/** Fetches a frame from the page: {width, height, data: Uint8Array RGBA, rows bottom-up}. */
export async function frame(page) {
  const f = await page.evaluate(() => window.skylit.frame());
  return { width: f.width, height: f.height, data: Buffer.from(f.data, 'base64') };
}
