// Opens the skylit viewer in Debian's headless Chromium through
// playwright-core (never a browser download): WebGL2 through SwiftShader,
// a fresh profile folder per run, removed again on close. Shared by
// viewer-test.mjs, viewer-screenshot.mjs and viewer-bench.mjs.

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
 * Opens `url` and waits until the viewer is ready.
 * @returns {Promise<{page, stats, problems: string[], close: () => Promise<void>}>}
 *   `problems` collects console errors, page errors and failed requests.
 */
export async function openViewer(url, { width = 1200, height = 750, timeoutMs = 60000 } = {}) {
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
    await page.waitForFunction(() => window.skylit?.ready);
    const stats = await page.evaluate(() => window.skylit.ready);
    stats.untilReadyMs = Date.now() - t0;
    return { page, stats, problems, close };
  } catch (e) {
    await close();
    throw e;
  }
}

/** Fetches a frame from the page: {width, height, data: Uint8Array RGBA, rows bottom-up}. */
export async function frame(page) {
  const f = await page.evaluate(() => window.skylit.frame());
  return { width: f.width, height: f.height, data: Buffer.from(f.data, 'base64') };
}
