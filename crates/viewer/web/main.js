// The page: asks /view.json what to show, then either fetches one GLB,
// reads it (glb.js) and uploads it (renderer.js), or streams a 3D Tiles
// tileset (tiles.js); frames it (camera.js), wires the panel and navigation
// (controls.js), and exposes `window.skylit`, a small hook that tests and
// scripts drive.

import { Camera } from './camera.js';
import { Controls } from './controls.js';
import { readGlb } from './glb.js';
import { LOOK, Renderer, defaultSettings } from './renderer.js';
import { frustumPlanes, Tileset } from './tiles.js';

const $ = (id) => document.getElementById(id);

/** While tiles stream in, frames are drawn at most this often (ms). */
const STREAM_FRAME_MS = 250;

/** One GLB: one mesh, always drawn. */
class GlbSource {
  constructor(model, mesh) {
    this.name = model.name;
    this.bounds = model.bounds;
    this.mesh = mesh;
  }

  /** The meshes to draw this frame and the box their shadow map covers. */
  frame() {
    return { meshes: [this.mesh], bounds: this.bounds, key: 'glb' };
  }

  idle() {
    return true;
  }
}

/** A tileset: the tiles its selection chooses for the camera, each frame. */
class TilesetSource {
  constructor(tileset, name) {
    this.tileset = tileset;
    this.name = name;
    this.bounds = tileset.bounds;
  }

  frame(camera, heightPx) {
    const view = {
      eye: camera.eye(),
      planes: frustumPlanes(camera.viewProjection()),
      heightPx,
      tanHalfFovy: Math.tan(camera.fovy / 2),
    };
    const tiles = this.tileset.update(view);
    // the shadow map covers what is drawn (the whole city would leave it too coarse)
    let bounds = null;
    for (const t of tiles) {
      const b = this.tileset.boxOf(t);
      bounds = bounds
        ? { min: bounds.min.map((v, k) => Math.min(v, b.min[k])), max: bounds.max.map((v, k) => Math.max(v, b.max[k])) }
        : { min: [...b.min], max: [...b.max] };
    }
    // the shadow map is redrawn when the set of tiles changes, but not for
    // every tile that arrives while others still load (in software
    // rendering each redraw of the 4096² map costs more than a frame)
    if (this.tileset.inFlight === 0 || !this.shadow) {
      this.shadow = { bounds: bounds ?? this.bounds, key: tiles.map((t) => t.index).join(',') };
    }
    return { meshes: tiles.map((t) => t.mesh), ...this.shadow };
  }

  idle() {
    return this.tileset.idle();
  }
}

class Viewer {
  constructor(source, renderer) {
    this.source = source;
    this.renderer = renderer;
    this.settings = defaultSettings();
    this.camera = new Camera(source.bounds);
    this.meshes = [];
    this.idleWaiters = [];
    const canvas = renderer.canvas;
    this.camera.aspect = (canvas.clientWidth || 1) / (canvas.clientHeight || 1);
    this.camera.home();
    this.controls = new Controls(canvas, this.camera, {
      changed: () => this.requestFrame(),
      click: (x, y) => this.showPick(this.pick(x, y)),
      mode: (fly) => $('fly').setAttribute('aria-pressed', String(fly)),
      togglePanel: () => {
        $('panel').hidden = !$('panel').hidden;
      },
    });
    this.pending = false;
    window.addEventListener('resize', () => this.requestFrame());
  }

  requestFrame() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame((t) => {
      this.pending = false;
      const moving = this.controls.tick(t);
      this.draw();
      if (moving) this.requestFrame();
    });
  }

  draw() {
    const { w, h } = this.renderer.resize();
    this.camera.aspect = w / h;
    const scene = this.source.frame(this.camera, this.renderer.canvas.clientHeight || h);
    this.meshes = scene.meshes;
    const t = performance.now();
    this.renderer.draw(this.camera, this.settings, scene.meshes, scene);
    this.lastDraw = performance.now();
    this.frames = (this.frames ?? 0) + 1;
    this.drawMs = (this.drawMs ?? 0) + (this.lastDraw - t);
    const line = $('split-line');
    line.hidden = this.settings.split === null;
    if (this.settings.split !== null) line.style.left = `${this.settings.split * 100}%`;
    if (this.source.tileset) this.showTileStats();
    if (this.source.idle()) {
      for (const resolve of this.idleWaiters.splice(0)) resolve();
    }
  }

  /**
   * A tile loaded (or failed): choose again at once, so that the next
   * requests go out, but draw at most every STREAM_FRAME_MS while tiles
   * still arrive (in software rendering a frame costs more than a tile).
   */
  tileArrived() {
    const { w, h } = this.renderer.resize();
    this.camera.aspect = w / h;
    this.source.frame(this.camera, this.renderer.canvas.clientHeight || h);
    if (this.source.idle()) {
      this.requestFrame();
      return;
    }
    if (this.streamTimer) return;
    const wait = Math.max(0, STREAM_FRAME_MS - (performance.now() - (this.lastDraw ?? 0)));
    this.streamTimer = setTimeout(() => {
      this.streamTimer = null;
      this.requestFrame();
    }, wait);
  }

  /** Resolves once a frame has drawn everything its selection wants (at once for a GLB). */
  whenIdle() {
    return new Promise((resolve) => {
      this.idleWaiters.push(resolve);
      this.requestFrame();
    });
  }

  showTileStats() {
    const s = this.source.tileset.stats();
    $('stats').textContent =
      `${s.drawn} of ${s.contents} tiles drawn · ${s.loaded} loaded (${(s.gpuBytes / 2 ** 20).toFixed(1)} of ` +
      `${Math.round(s.budgetBytes / 2 ** 20)} MiB) · ${s.inFlight} loading · ${s.evicted} dropped` +
      (s.failed ? ` · ${s.failed} failed` : '');
  }

  /** The object and light under CSS pixel (x, y) of the canvas, or null. */
  pick(x, y) {
    const dpr = this.renderer.canvas.width / (this.renderer.canvas.clientWidth || 1);
    const hit = this.renderer.pick(this.camera, this.settings, x * dpr, y * dpr, this.meshes);
    if (hit.mesh < 0 || hit.feature < 0) return null;
    const mesh = this.meshes[hit.mesh];
    const f = mesh.features;
    const skyView = f.skyViews[hit.feature];
    return {
      feature: hit.feature,
      id: f.ids[hit.feature] ?? `feature ${hit.feature}`,
      type: f.types[hit.feature] ?? '',
      light: Math.round(hit.light * 1000) / 1000,
      skyView: skyView === null || skyView === undefined ? null : Math.round(skyView * 1000) / 1000,
      tile: mesh.tile ? new URL(mesh.tile.url).pathname : null,
    };
  }

  showPick(p) {
    const box = $('pick');
    box.replaceChildren();
    if (!p) {
      const hint = document.createElement('p');
      hint.className = 'hint';
      hint.textContent = 'No object there.';
      box.append(hint);
      return;
    }
    const dl = document.createElement('dl');
    const rows = [
      ['gml:id', p.id],
      ['type', p.type],
      ['light A', p.light.toFixed(3)],
    ];
    if (p.skyView !== null) rows.push(['mean A', p.skyView.toFixed(3)]);
    if (p.tile) rows.push(['tile', p.tile.replace(/^\/tileset\//, '')]);
    for (const [k, v] of rows) {
      const dt = document.createElement('dt');
      dt.textContent = k;
      const dd = document.createElement('dd');
      dd.textContent = v;
      dd.dataset.field = k;
      dl.append(dt, dd);
    }
    box.append(dl);
  }

  set(changes) {
    Object.assign(this.settings, changes);
    this.syncPanel();
    this.requestFrame();
  }

  /** Puts the settings into the panel's inputs (after a hook call). */
  syncPanel() {
    const s = this.settings;
    const name = Object.keys(LOOK).find((k) => LOOK[k] === s.look);
    for (const r of document.querySelectorAll('input[name=look]')) r.checked = r.value === name;
    $('split').checked = s.split !== null;
    if (s.split !== null) $('split-pos').value = String(Math.round(s.split * 100));
    $('sun-az').value = String(s.sunAzimuthDeg);
    $('sun-el').value = String(s.sunElevationDeg);
    $('exposure').value = String(Math.log2(s.exposure));
    $('sun-az-out').textContent = `${Math.round(s.sunAzimuthDeg)}°`;
    $('sun-el-out').textContent = `${Math.round(s.sunElevationDeg)}°`;
    $('exposure-out').textContent = s.exposure.toFixed(2);
    $('shadows').checked = s.shadows;
  }

  wirePanel() {
    for (const r of document.querySelectorAll('input[name=look]')) {
      r.addEventListener('change', () => this.set({ look: LOOK[r.value] }));
    }
    const split = () => this.set({ split: $('split').checked ? Number($('split-pos').value) / 100 : null });
    $('split').addEventListener('change', split);
    $('split-pos').addEventListener('input', () => {
      $('split').checked = true;
      split();
    });
    $('sun-az').addEventListener('input', (e) => this.set({ sunAzimuthDeg: Number(e.target.value) }));
    $('sun-el').addEventListener('input', (e) => this.set({ sunElevationDeg: Number(e.target.value) }));
    $('exposure').addEventListener('input', (e) => this.set({ exposure: 2 ** Number(e.target.value) }));
    $('shadows').addEventListener('change', (e) => this.set({ shadows: e.target.checked }));
    $('reset').addEventListener('click', () => {
      this.camera.home();
      this.requestFrame();
    });
    $('fly').addEventListener('click', () => this.controls.setFly(!this.controls.fly));
    this.syncPanel();
  }

  /** Centre of the highest vertices of the object with gml:id `id` among the drawn meshes (page frame, glTF axes), or null. */
  featureTop(id) {
    let top = -Infinity;
    const points = [];
    for (const mesh of this.meshes) {
      const f = mesh.features.ids.indexOf(id);
      if (f < 0) continue;
      const m = mesh.matrix;
      for (const p of this.renderer.readBack(mesh)) {
        const pos = p.positions;
        for (let v = 0; v < p.vertices; v++) {
          if (p.featureIds[v] !== f) continue;
          const [x0, y0, z0] = [pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]];
          const q = [0, 1, 2].map((r) => m[r] * x0 + m[4 + r] * y0 + m[8 + r] * z0 + m[12 + r]);
          if (q[1] > top + 0.01) {
            top = q[1];
            points.length = 0;
          }
          if (q[1] > top - 0.01) points.push(q);
        }
      }
    }
    if (points.length === 0) return null;
    const c = [0, 0, 0];
    for (const q of points) for (let k = 0; k < 3; k++) c[k] += q[k] / points.length;
    return c;
  }
}

function base64(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) {
    s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  }
  return btoa(s);
}

function fail(error) {
  const status = $('status');
  status.hidden = false;
  status.className = 'error';
  status.textContent = `Cannot show the model: ${error.message ?? error}`;
  console.error(error);
}

/** Loads one GLB; resolves with the viewer and load timings. */
async function startGlb(url, renderer) {
  const t0 = performance.now();
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  const bytes = await response.arrayBuffer();
  const t1 = performance.now();
  const model = readGlb(bytes);
  const t2 = performance.now();
  const mesh = await renderer.upload(model);
  renderer.gl.finish();
  const t3 = performance.now();
  const viewer = new Viewer(new GlbSource(model, mesh), renderer);
  viewer.wirePanel();
  viewer.draw();
  renderer.gl.finish();
  const t4 = performance.now();
  const stats = {
    glbBytes: bytes.byteLength,
    triangles: model.triangles,
    drawCalls: mesh.draws.length,
    textures: mesh.textures.filter(Boolean).length,
    features: model.features.ids.length,
    fetchMs: t1 - t0,
    parseMs: t2 - t1,
    uploadMs: t3 - t2,
    firstFrameMs: t4 - t3,
    loadMs: t4 - t0,
    sincePageStartMs: t4,
  };
  $('stats').textContent =
    `${stats.triangles.toLocaleString('en')} triangles · ${stats.drawCalls} draw calls · ` +
    `${stats.textures} textures · ${stats.features} objects · loaded in ${Math.round(stats.loadMs)} ms`;
  return { viewer, stats };
}

/** Opens a tileset and streams it until the first view is complete; resolves with the viewer and timings. */
async function startTileset(url, name, renderer) {
  const t0 = performance.now();
  let viewer = null;
  const tileset = await Tileset.load(url, {
    upload: (model) => renderer.upload(model),
    dispose: (mesh) => renderer.dispose(mesh),
    changed: () => viewer?.tileArrived(),
  });
  const budget = Number(new URLSearchParams(location.search).get('budget-mib'));
  if (budget > 0) tileset.budgetBytes = budget * 2 ** 20;
  const t1 = performance.now();
  viewer = new Viewer(new TilesetSource(tileset, name), renderer);
  viewer.wirePanel();
  await viewer.whenIdle();
  renderer.gl.finish();
  const t2 = performance.now();
  const meshes = viewer.meshes;
  const stats = {
    tileset: tileset.stats(),
    frames: viewer.frames,
    drawMs: viewer.drawMs,
    triangles: meshes.reduce((n, m) => n + m.triangles, 0),
    drawCalls: meshes.reduce((n, m) => n + m.draws.length, 0),
    textures: meshes.reduce((n, m) => n + m.textures.filter(Boolean).length, 0),
    features: meshes.reduce((n, m) => n + m.features.ids.length, 0),
    tilesetMs: t1 - t0,
    loadMs: t2 - t0,
    sincePageStartMs: t2,
  };
  return { viewer, stats };
}

/** Loads what the server shows and starts the viewer; resolves with load timings. */
async function start(hook) {
  const response = await fetch('/view.json');
  if (!response.ok) throw new Error(`/view.json: HTTP ${response.status}`);
  const shown = await response.json();
  const renderer = new Renderer($('view'));
  const { viewer, stats } =
    shown.kind === 'tileset' ? await startTileset(shown.url, shown.name, renderer) : await startGlb(shown.url, renderer);
  $('model-name').textContent = viewer.source.name;
  $('status').hidden = true;
  const tileset = viewer.source.tileset ?? null;

  Object.assign(hook, {
    viewer,
    stats,
    /** The tileset's counts (tiles, loaded, drawn, GPU bytes, …), or null for a GLB. */
    tiles: () => tileset?.stats() ?? null,
    /** Resolves when everything the current view selects is drawn. */
    idle: () => viewer.whenIdle(),
    /** The tileset's GPU-memory budget in bytes; applied on the next frame. */
    setBudget: (bytes) => {
      if (tileset) tileset.budgetBytes = bytes;
      viewer.requestFrame();
    },
    setMaxScreenSpaceError: (px) => {
      if (tileset) tileset.maxScreenSpaceError = px;
      viewer.requestFrame();
    },
    setLook: (name) => {
      if (!(name in LOOK)) throw new Error(`look ${name}: one of ${Object.keys(LOOK)}`);
      viewer.set({ look: LOOK[name] });
    },
    setAo: (on) => viewer.set({ look: on ? LOOK.ao : LOOK.noAo }),
    setAoOnly: (on) => viewer.set({ look: on ? LOOK.aoOnly : LOOK.ao }),
    setSplit: (fraction) => viewer.set({ split: fraction === null ? null : Math.min(Math.max(fraction, 0), 1) }),
    setSun: (azimuthDeg, elevationDeg) => viewer.set({ sunAzimuthDeg: azimuthDeg, sunElevationDeg: elevationDeg }),
    setExposure: (factor) => viewer.set({ exposure: factor }),
    setShadows: (on) => viewer.set({ shadows: on }),
    resetView: () => {
      viewer.camera.home();
      viewer.requestFrame();
    },
    draw: () => viewer.draw(),
    /** Draws now and returns the canvas: RGBA bytes in base64, rows bottom-up. */
    frame: () => {
      viewer.draw();
      const { width, height, data } = renderer.readPixels();
      return { width, height, data: base64(data) };
    },
    pick: (x, y) => {
      const p = viewer.pick(x, y);
      viewer.showPick(p);
      return p;
    },
    project: (p) => viewer.camera.project(p, renderer.canvas.clientWidth, renderer.canvas.clientHeight),
    featureTop: (id) => viewer.featureTop(id),
    /** Mean milliseconds per frame over `frames` synchronous frames. */
    bench: (frames = 20) => {
      const one = new Uint8Array(4);
      const gl = renderer.gl;
      viewer.draw();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, one);
      const t = performance.now();
      for (let i = 0; i < frames; i++) {
        viewer.camera.orbit(0.01, 0);
        viewer.draw();
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, one);
      }
      return (performance.now() - t) / frames;
    },
  });
  return stats;
}

const hook = {};
hook.ready = start(hook).catch((e) => {
  fail(e);
  throw e;
});
window.skylit = hook;
