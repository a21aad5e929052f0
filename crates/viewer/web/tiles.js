// A 3D Tiles 1.0/1.1 client for the page: reads a tileset.json, and on
// every frame chooses the tiles to draw, requests the missing ones and
// drops the least recently seen ones beyond a GPU-memory budget.
//
// Selection (each frame, from the root):
//   - a tile is skipped when its bounding volume is outside the view
//     frustum (volumes are turned into boxes in the page's frame once);
//   - its screen-space error is geometricError × canvas height (CSS px)
//     / (2 × distance to its box × tan(fovy / 2)), as CesiumJS computes it;
//   - a tile with children is refined while that error exceeds
//     MAX_SCREEN_SPACE_ERROR (16 px, CesiumJS's default
//     `maximumScreenSpaceError`); otherwise its content is drawn;
//   - REPLACE: the children's selection is drawn instead of the tile,
//     but while some of it is still loading the tile's own content (if it
//     has one and it is loaded) stands in; ADD: both are drawn.
// Content: glTF binary (.glb) only, read by glb.js; external tilesets,
// b3dm and other formats are reported as failed tiles. Loaded contents
// count their GPU bytes (buffers, textures with mips); past the budget
// (default 512 MiB, CesiumJS's default cache size) the loaded tiles not
// seen this frame go, least recently seen first.
//
// Transforms compose from the root in f64 (geo.js); each content's matrix
// into the page's frame is made f32 only at the end.

import { ecefToGeodetic, enuToEcef, IDENTITY, invertRigid, mul, PAGE_FROM_ENU, pageBox, volumeCentreEcef, Y_UP_TO_Z_UP } from './geo.js';
import { readGlb } from './glb.js';

/** Refine while a tile's screen-space error is above this (CSS pixels). */
export const MAX_SCREEN_SPACE_ERROR = 16;

/** Default GPU-memory budget of loaded tiles, bytes. */
export const DEFAULT_BUDGET_BYTES = 512 * 1024 * 1024;

/** Content requests in flight at once. */
export const MAX_REQUESTS = 6;

/** One tile of the tree. */
class Tile {
  constructor(json, parent, index, baseUrl) {
    this.index = index;
    this.parent = parent;
    this.json = json;
    this.geometricError = Number(json.geometricError ?? parent?.geometricError ?? 0);
    this.refine = (json.refine ?? parent?.refine ?? 'REPLACE').toUpperCase();
    this.volume = json.boundingVolume;
    if (!this.volume) throw new Error(`tile ${index} has no boundingVolume`);
    // the tile's frame → ECEF: the parent's composed with its own transform
    this.world = json.transform ? mul(parent ? parent.world : IDENTITY, json.transform) : parent ? parent.world : IDENTITY;
    // 1.1 allows several contents; the first is drawn (skylit writes one)
    const content = json.content ?? json.contents?.[0];
    const uri = content?.uri ?? content?.url; // `url`: 3D Tiles 1.0 drafts
    this.url = uri === undefined ? null : new URL(uri, baseUrl).href;
    this.children = [];
    this.box = null; // page-frame box, computed when first needed
    this.state = this.url ? 'unloaded' : 'empty'; // unloaded, loading, ready, failed, empty
    this.mesh = null;
    this.lastSeen = -1;
    this.distance = Infinity;
  }
}

export class Tileset {
  /**
   * @param {object} doc the parsed tileset.json
   * @param {string} url where it came from (content URIs are relative to it)
   * @param {{upload: (model) => Promise<object>, dispose: (mesh) => void, changed: () => void}} host
   */
  constructor(doc, url, host) {
    if (!doc?.root || !doc.asset) throw new Error(`${url}: not a 3D Tiles tileset (no asset or root)`);
    this.url = url;
    this.host = host;
    this.doc = doc;
    this.maxScreenSpaceError = MAX_SCREEN_SPACE_ERROR;
    this.budgetBytes = DEFAULT_BUDGET_BYTES;
    this.frame = 0;
    this.inFlight = 0;
    this.tiles = [];
    this.failures = [];
    this.counts = { requests: 0, loads: 0, evicted: 0, failed: 0, bytes: 0 }; // totals since the start
    this.times = { fetchMs: 0, parseMs: 0, uploadMs: 0 }; // summed over tiles (they overlap)
    this.selected = [];
    this.complete = false;

    // the tree, depth first
    const walk = (json, parent) => {
      const tile = new Tile(json, parent, this.tiles.length, url);
      this.tiles.push(tile);
      for (const c of json.children ?? []) tile.children.push(walk(c, tile));
      return tile;
    };
    this.root = walk(doc.root, null);

    // the page's frame: east-north-up at the centre of the root's volume
    const centre = ecefToGeodetic(volumeCentreEcef(this.root.volume, this.root.world));
    this.originGeodetic = centre;
    this.ecefToPageEnu = invertRigid(enuToEcef(centre[0], centre[1], centre[2]));
    this.bounds = this.boxOf(this.root);
  }

  /** Fetches and reads a tileset.json. */
  static async load(url, host) {
    const response = await fetch(url);
    if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
    return new Tileset(await response.json(), new URL(url, location.href).href, host);
  }

  /** A tile's box in the page's frame (glTF axes). */
  boxOf(tile) {
    if (!tile.box) tile.box = pageBox(tile.volume, { fromEcef: this.ecefToPageEnu, world: tile.world });
    return tile.box;
  }

  /** The f32 matrix of a content tile: glTF y-up content → tile frame → ECEF → page. */
  contentMatrix(tile) {
    const m = mul(mul(PAGE_FROM_ENU, mul(this.ecefToPageEnu, tile.world)), Y_UP_TO_Z_UP);
    return new Float32Array(m);
  }

  /**
   * Chooses this frame's tiles for `view` = `{eye, planes, heightPx,
   * tanHalfFovy}` and starts requests; returns the meshes to draw with
   * their tiles.
   */
  update(view) {
    this.frame++;
    const wanted = [];
    const out = [];
    this.complete = this.select(this.root, view, out, wanted);
    this.selected = out;
    // requests: nearest first
    wanted.sort((a, b) => a.distance - b.distance);
    for (const tile of wanted) {
      if (this.inFlight >= MAX_REQUESTS) break;
      if (tile.state === 'unloaded') this.request(tile);
    }
    this.evict();
    return out;
  }

  /**
   * Selects what `tile`'s subtree draws into `out`; pushes tiles to load
   * into `wanted`. Returns whether everything it selected is loaded.
   */
  select(tile, view, out, wanted) {
    const box = this.boxOf(tile);
    if (!inFrustum(box, view.planes)) return true;
    tile.lastSeen = this.frame;
    tile.distance = distanceToBox(view.eye, box);
    const sse = (tile.geometricError * view.heightPx) / (2 * Math.max(tile.distance, 1e-6) * view.tanHalfFovy);
    const drawSelf = () => {
      if (tile.state === 'empty' || tile.state === 'failed') return true;
      if (tile.state === 'ready') {
        out.push(tile);
        return true;
      }
      wanted.push(tile);
      return false;
    };
    if (tile.children.length === 0 || sse <= this.maxScreenSpaceError) return drawSelf();
    if (tile.refine === 'ADD') {
      let ready = drawSelf();
      for (const c of tile.children) ready = this.select(c, view, out, wanted) && ready;
      return ready;
    }
    // REPLACE: the children, or the tile itself while they load
    const below = [];
    let ready = true;
    for (const c of tile.children) ready = this.select(c, view, below, wanted) && ready;
    if (!ready && tile.state === 'ready') {
      out.push(tile);
      return false;
    }
    if (!ready && tile.state === 'unloaded') wanted.push(tile);
    out.push(...below);
    return ready;
  }

  request(tile) {
    tile.state = 'loading';
    this.inFlight++;
    this.counts.requests++;
    (async () => {
      const t0 = performance.now();
      const response = await fetch(tile.url);
      if (!response.ok) throw new Error(`HTTP ${response.status}`);
      const bytes = await response.arrayBuffer();
      const t1 = performance.now();
      const model = readGlb(bytes);
      const t2 = performance.now();
      const mesh = await this.host.upload(model);
      const t3 = performance.now();
      this.times.fetchMs += t1 - t0;
      this.times.parseMs += t2 - t1;
      this.times.uploadMs += t3 - t2;
      this.counts.bytes += bytes.byteLength;
      mesh.matrix = this.contentMatrix(tile);
      mesh.tile = tile;
      tile.mesh = mesh;
      tile.state = 'ready';
      this.counts.loads++;
    })()
      .catch((e) => {
        tile.state = 'failed';
        this.counts.failed++;
        this.failures.push(`${tile.url}: ${e.message ?? e}`);
        console.error(`tile ${tile.url}: ${e.message ?? e}`);
      })
      .finally(() => {
        this.inFlight--;
        this.host.changed();
      });
  }

  /** GPU bytes of the loaded tiles. */
  gpuBytes() {
    let n = 0;
    for (const t of this.tiles) if (t.mesh) n += t.mesh.bytes;
    return n;
  }

  /** Drops loaded tiles not seen this frame, least recently seen first, until within the budget. */
  evict() {
    let bytes = this.gpuBytes();
    if (bytes <= this.budgetBytes) return;
    const candidates = this.tiles.filter((t) => t.mesh && t.lastSeen < this.frame).sort((a, b) => a.lastSeen - b.lastSeen);
    for (const t of candidates) {
      if (bytes <= this.budgetBytes) break;
      bytes -= t.mesh.bytes;
      this.host.dispose(t.mesh);
      t.mesh = null;
      t.state = 'unloaded';
      this.counts.evicted++;
    }
  }

  /** Whether nothing is loading and the last selection was complete. */
  idle() {
    return this.inFlight === 0 && this.complete;
  }

  /** Facts for the panel and tests. */
  stats() {
    return {
      tiles: this.tiles.length,
      contents: this.tiles.filter((t) => t.url).length,
      loaded: this.tiles.filter((t) => t.mesh).length,
      drawn: this.selected.length,
      inFlight: this.inFlight,
      gpuBytes: this.gpuBytes(),
      budgetBytes: this.budgetBytes,
      maxScreenSpaceError: this.maxScreenSpaceError,
      ...this.counts,
      ...this.times,
    };
  }
}

/** Whether a box is at least partly inside the planes (each [a, b, c, d]: inside where a x + b y + c z + d ≥ 0). */
function inFrustum(box, planes) {
  for (const [a, b, c, d] of planes) {
    // the box corner furthest along the plane's normal
    const x = a >= 0 ? box.max[0] : box.min[0];
    const y = b >= 0 ? box.max[1] : box.min[1];
    const z = c >= 0 ? box.max[2] : box.min[2];
    if (a * x + b * y + c * z + d < 0) return false;
  }
  return true;
}

/** Distance from a point to a box (0 inside). */
function distanceToBox(p, box) {
  let s = 0;
  for (let k = 0; k < 3; k++) {
    const d = Math.max(box.min[k] - p[k], 0, p[k] - box.max[k]);
    s += d * d;
  }
  return Math.sqrt(s);
}

/** The six frustum planes of a projection × view matrix (column-major), normalised (Gribb and Hartmann). */
export function frustumPlanes(m) {
  const row = (r) => [m[r], m[4 + r], m[8 + r], m[12 + r]];
  const [r0, r1, r2, r3] = [row(0), row(1), row(2), row(3)];
  const planes = [];
  for (const [sign, r] of [
    [1, r0],
    [-1, r0],
    [1, r1],
    [-1, r1],
    [1, r2],
    [-1, r2],
  ]) {
    const p = r3.map((v, k) => v + sign * r[k]);
    const n = Math.hypot(p[0], p[1], p[2]) || 1;
    planes.push(p.map((v) => v / n));
  }
  return planes;
}
