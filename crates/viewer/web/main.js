// The page: fetches /model.glb, reads it (glb.js), uploads it (renderer.js),
// frames it (camera.js), wires the panel and navigation (controls.js), and
// exposes `window.skylit`, a small hook that tests and scripts drive.

import { Camera } from './camera.js';
import { Controls } from './controls.js';
import { readGlb } from './glb.js';
import { LOOK, Renderer, defaultSettings } from './renderer.js';

const $ = (id) => document.getElementById(id);

class Viewer {
  constructor(model, renderer) {
    this.model = model;
    this.renderer = renderer;
    this.settings = defaultSettings();
    this.camera = new Camera(model.bounds);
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
    this.renderer.draw(this.camera, this.settings);
    const line = $('split-line');
    line.hidden = this.settings.split === null;
    if (this.settings.split !== null) line.style.left = `${this.settings.split * 100}%`;
  }

  /** The object and light under CSS pixel (x, y) of the canvas, or null. */
  pick(x, y) {
    const dpr = this.renderer.canvas.width / (this.renderer.canvas.clientWidth || 1);
    const hit = this.renderer.pick(this.camera, this.settings, x * dpr, y * dpr);
    if (hit.feature < 0) return null;
    const f = this.model.features;
    return {
      feature: hit.feature,
      id: f.ids[hit.feature] ?? `feature ${hit.feature}`,
      type: f.types[hit.feature] ?? '',
      light: Math.round(hit.light * 1000) / 1000,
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
    for (const [k, v] of [
      ['gml:id', p.id],
      ['type', p.type],
      ['light A', p.light.toFixed(3)],
    ]) {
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

  /** Centre of the highest vertices of the object with gml:id `id` (glTF axes), or null. */
  featureTop(id) {
    const f = this.model.features.ids.indexOf(id);
    if (f < 0) return null;
    let top = -Infinity;
    const points = [];
    for (const p of this.model.primitives) {
      if (!p.featureIds) continue;
      const pos = p.positions.array;
      for (let v = 0; v < p.vertices; v++) {
        if (p.featureIds[v] !== f) continue;
        const y = pos[3 * v + 1];
        if (y > top + 0.01) {
          top = y;
          points.length = 0;
        }
        if (y > top - 0.01) points.push([pos[3 * v], y, pos[3 * v + 2]]);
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

/** Loads the model and starts the viewer; resolves with load timings. */
async function start(hook) {
  const t0 = performance.now();
  const response = await fetch('/model.glb');
  if (!response.ok) throw new Error(`/model.glb: HTTP ${response.status}`);
  const bytes = await response.arrayBuffer();
  const t1 = performance.now();
  const model = readGlb(bytes);
  const t2 = performance.now();
  const renderer = new Renderer($('view'));
  await renderer.upload(model);
  const t3 = performance.now();
  const viewer = new Viewer(model, renderer);
  viewer.wirePanel();
  viewer.draw();
  renderer.gl.finish();
  const t4 = performance.now();

  $('model-name').textContent = model.name;
  $('status').hidden = true;
  const stats = {
    glbBytes: bytes.byteLength,
    triangles: model.triangles,
    drawCalls: renderer.draws.length,
    textures: renderer.textures.filter(Boolean).length,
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

  Object.assign(hook, {
    viewer,
    stats,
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
