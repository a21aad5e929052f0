#!/usr/bin/env node
// Opens `skylit view` at URL in headless Chromium, waits until the model
// is drawn and prints the viewer's model statistics (triangles, objects,
// draw calls) as one JSON line; exit status 1 on console or page errors.
// Used by crates/cli/tests/view.rs to count draw calls.
//
// Usage: node scripts/viewer-stats.mjs URL

import { openViewer } from './viewer-browser.mjs';

const url = process.argv[2];
if (!url) {
  console.error('usage: node scripts/viewer-stats.mjs URL');
  process.exit(2);
}
const { stats, problems, close } = await openViewer(url, { width: 320, height: 200 });
await close();
console.log(JSON.stringify({ stats, problems }));
if (problems.length > 0) process.exitCode = 1;
