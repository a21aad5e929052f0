// A small static file server for the CesiumJS checks and pictures
// (cesium-test.mjs, cesium-screenshot.mjs): loopback only, GET and HEAD,
// a fixed table of mounts (URL prefix → folder). A path is decoded once,
// must stay inside its mount after `..` and links are resolved, and must
// be a regular file; everything else is 404. Files are streamed.
//
// It serves CesiumJS's built files from node_modules and a tileset's
// folder side by side; `skylit view`'s own server never serves
// node_modules.

import { createReadStream, promises as fs } from 'node:fs';
import { createServer } from 'node:http';
import path from 'node:path';

const TYPES = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.json': 'application/json',
  '.glb': 'model/gltf-binary',
  '.gltf': 'model/gltf+json',
  '.png': 'image/png',
  '.jpg': 'image/jpeg',
  '.jpeg': 'image/jpeg',
  '.svg': 'image/svg+xml',
  '.wasm': 'application/wasm',
  '.ktx2': 'image/ktx2',
  '.xml': 'application/xml',
  '.txt': 'text/plain; charset=utf-8',
};

/**
 * The file a URL path names under `mounts` ({prefix: folder}, longest
 * prefix first), or null.
 */
async function resolve(mounts, urlPath) {
  let decoded;
  try {
    decoded = decodeURIComponent(urlPath);
  } catch {
    return null;
  }
  if (decoded.includes('\0') || decoded.includes('\\')) return null;
  for (const [prefix, folder] of mounts) {
    if (!decoded.startsWith(prefix)) continue;
    const root = await fs.realpath(folder);
    const file = path.resolve(root, `.${path.posix.sep}${decoded.slice(prefix.length)}`);
    if (file !== root && !file.startsWith(root + path.sep)) return null;
    try {
      const real = await fs.realpath(file);
      if (!real.startsWith(root + path.sep)) return null;
      const stat = await fs.stat(real);
      return stat.isFile() ? { file: real, size: stat.size } : null;
    } catch {
      return null;
    }
  }
  return null;
}

/**
 * Serves `mounts` (an object of URL prefix → folder; prefixes start and
 * end with `/`) on 127.0.0.1 and a free port.
 * @returns {Promise<{url: string, requests: string[], close: () => Promise<void>}>}
 *   `requests` lists every path asked for with its status.
 */
export function serveStatic(mounts) {
  const table = Object.entries(mounts).sort((a, b) => b[0].length - a[0].length);
  const requests = [];
  const server = createServer(async (req, res) => {
    const urlPath = new URL(req.url, 'http://localhost').pathname;
    const found = req.method === 'GET' || req.method === 'HEAD' ? await resolve(table, urlPath) : null;
    requests.push(`${found ? 200 : 404} ${urlPath}`);
    if (!found) {
      res.writeHead(404, { 'Content-Type': 'text/plain' });
      res.end('404 Not Found\n');
      return;
    }
    res.writeHead(200, {
      'Content-Type': TYPES[path.extname(found.file).toLowerCase()] ?? 'application/octet-stream',
      'Content-Length': found.size,
      'Cache-Control': 'no-store',
    });
    if (req.method === 'HEAD') res.end();
    else createReadStream(found.file).pipe(res);
  });
  return new Promise((ok, fail) => {
    server.on('error', fail);
    server.listen(0, '127.0.0.1', () => {
      const { port } = server.address();
      ok({
        url: `http://127.0.0.1:${port}/`,
        requests,
        close: () =>
          new Promise((done) => {
            server.closeAllConnections?.();
            server.close(() => done());
          }),
      });
    });
  });
}
