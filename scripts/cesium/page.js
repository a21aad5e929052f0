// The CesiumJS page of cesium-test.mjs and cesium-screenshot.mjs: a
// CesiumWidget without network (no Ion, no imagery, no terrain: the bare
// WGS 84 ellipsoid), a fixed date and time for the sun, the tileset at
// /tiles/tileset.json, frames rendered on demand. `window.cesiumTest`:
//   ready          resolves when every tile the view wants is loaded
//   show(mode)     'plain' (Cesium as it is), 'snippet' (skylit-occlusion.js),
//                  'occlusion-one' (the texture's value replaced by 1:
//                  what Cesium itself does with it)
//   frame()        renders and returns {width, height, data: base64 RGBA, rows bottom-up}
//   pick()         gml_id, type and sky_view of the object at the centre,
//                  and where its surface is there (lon, lat in degrees, h)
//   place()        the tileset's bounding sphere: centre (lon, lat in
//                  degrees, h) and radius
//   probe(points)  looking straight down, the light map as Cesium samples
//                  it ('light': A drawn unlit as grey) where each point
//                  [{lon, lat, h}] (degrees, metres) lands on screen: the
//                  gml_id picked there, the light (0–1, 3 × 3 pixels) and
//                  the distance from the point to the surface picked there
// Query: ?globe=0 hides the ellipsoid, ?sky=0 the sky; ?msaa=N sets the
// multisampling (default 1); ?split=1 shows the tileset twice, left as it
// is, right with the snippet.

import { skylitOcclusion } from './skylit-occlusion.js';

const Cesium = window.Cesium;
const params = new URLSearchParams(location.search);
const split = params.get('split') === '1';

const widget = new Cesium.CesiumWidget('globe', {
  baseLayer: false,
  terrainProvider: new Cesium.EllipsoidTerrainProvider(),
  skyBox: false,
  useDefaultRenderLoop: false,
  shadows: false,
  // software WebGL (SwiftShader) in the tests: 4× MSAA, the default, makes
  // every frame several times slower; the picture asks for it with ?msaa=4
  msaaSamples: Number(params.get('msaa') ?? 1),
  contextOptions: { webgl: { preserveDrawingBuffer: true, alpha: false } },
});
const scene = widget.scene;
scene.globe.show = params.get('globe') !== '0';
scene.globe.baseColor = Cesium.Color.fromCssColorString('#6f8f6a');
scene.fog.enabled = false;
// the sky's shader is most of a frame in software WebGL; the model's
// lighting does not depend on it (the environment map has its own)
scene.skyAtmosphere.show = params.get('sky') !== '0';
widget.clock.shouldAnimate = false;
// Berlin, 21 June, 12:00 CEST: the sun high in the south
widget.clock.currentTime = Cesium.JulianDate.fromIso8601('2024-06-21T10:00:00Z');

const SHADERS = {
  plain: undefined,
  snippet: skylitOcclusion(Cesium),
  light: new Cesium.CustomShader({
    lightingModel: Cesium.LightingModel.UNLIT,
    fragmentShaderText: `
void fragmentMain(FragmentInput fsInput, inout czm_modelMaterial material) {
  material.diffuse = vec3(material.occlusion);
}`,
  }),
  'occlusion-one': new Cesium.CustomShader({
    fragmentShaderText: `
void fragmentMain(FragmentInput fsInput, inout czm_modelMaterial material) {
  material.occlusion = 1.0;
}`,
  }),
};

let loads = 0;
let failures = [];

async function addTileset(shader, direction) {
  const tileset = await Cesium.Cesium3DTileset.fromUrl('/tiles/tileset.json', { maximumScreenSpaceError: 16 });
  tileset.customShader = shader;
  tileset.splitDirection = direction;
  tileset.tileLoad.addEventListener(() => loads++);
  tileset.tileFailed.addEventListener((e) => failures.push(`${e.url}: ${e.message}`));
  scene.primitives.add(tileset);
  return tileset;
}

const nextTask = () => new Promise((r) => setTimeout(r, 0));

/** Renders until every tileset has loaded what the view wants (and a few frames more). */
async function settle(tilesets, maxFrames = 2000) {
  let calm = 0;
  for (let i = 0; i < maxFrames && calm < 3; i++) {
    widget.render();
    await nextTask();
    calm = tilesets.every((t) => t.tilesLoaded) ? calm + 1 : 0;
  }
  if (calm < 3) throw new Error('the tileset did not finish loading');
}

/** Renders a frame and reads it back: {width, height, pixels: RGBA, rows bottom-up}. */
function render() {
  widget.render();
  // the widget's own context (getContext returns the one it made); read
  // straight after the render
  const gl = scene.canvas.getContext('webgl2') ?? scene.canvas.getContext('webgl');
  const { drawingBufferWidth: w, drawingBufferHeight: h } = gl;
  const pixels = new Uint8Array(w * h * 4);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  return { width: w, height: h, pixels };
}

async function start() {
  const main = await addTileset(SHADERS.plain, split ? Cesium.SplitDirection.LEFT : Cesium.SplitDirection.NONE);
  const tilesets = [main];
  if (split) {
    tilesets.push(await addTileset(SHADERS.snippet, Cesium.SplitDirection.RIGHT));
    scene.splitPosition = 0.5;
    for (const id of ['line', 'left', 'right']) document.getElementById(id).hidden = false;
  }
  // from the south-west, 35° down, as skylit render frames a city
  const sphere = main.boundingSphere;
  const home = new Cesium.HeadingPitchRange(Cesium.Math.toRadians(45), Cesium.Math.toRadians(-35), sphere.radius * 2.3);
  widget.camera.viewBoundingSphere(sphere, home);
  widget.camera.lookAtTransform(Cesium.Matrix4.IDENTITY);
  await settle(tilesets);
  const facts = { loads, failures, radius: sphere.radius, tiles: tilesets.length };

  window.cesiumTest.show = async (mode) => {
    if (!(mode in SHADERS)) throw new Error(`mode ${mode}: one of ${Object.keys(SHADERS)}`);
    main.customShader = SHADERS[mode];
    await settle(tilesets);
  };
  window.cesiumTest.frame = () => {
    const { width: w, height: h, pixels: data } = render();
    let s = '';
    for (let i = 0; i < data.length; i += 0x8000) s += String.fromCharCode.apply(null, data.subarray(i, i + 0x8000));
    return { width: w, height: h, data: btoa(s) };
  };
  const degrees = (cartesian) => {
    const c = Cesium.Cartographic.fromCartesian(cartesian);
    return c ? { lon: Cesium.Math.toDegrees(c.longitude), lat: Cesium.Math.toDegrees(c.latitude), h: c.height } : null;
  };
  const featureAt = (x, y) => {
    const f = scene.pick(new Cesium.Cartesian2(x, y));
    return f instanceof Cesium.Cesium3DTileFeature ? f : null;
  };
  window.cesiumTest.pick = () => {
    widget.render();
    const [x, y] = [scene.canvas.clientWidth / 2, scene.canvas.clientHeight / 2];
    const f = featureAt(x, y);
    if (!f) return null;
    const at = scene.pickPositionSupported ? scene.pickPosition(new Cesium.Cartesian2(x, y)) : undefined;
    return {
      gml_id: f.getProperty('gml_id'),
      type: f.getProperty('type'),
      sky_view: f.getProperty('sky_view'),
      at: at ? degrees(at) : null,
    };
  };
  window.cesiumTest.place = () => ({ centre: degrees(main.boundingSphere.center), radius: main.boundingSphere.radius });
  window.cesiumTest.probe = async (points) => {
    // straight down over the city, the light map drawn unlit
    const sphere = main.boundingSphere;
    widget.camera.viewBoundingSphere(sphere, new Cesium.HeadingPitchRange(0, -Cesium.Math.PI_OVER_TWO, sphere.radius * 1.6));
    widget.camera.lookAtTransform(Cesium.Matrix4.IDENTITY);
    main.customShader = SHADERS.light;
    await settle(tilesets);
    const { width: w, height: h, pixels } = render();
    const [cw, ch] = [scene.canvas.clientWidth, scene.canvas.clientHeight];
    const out = points.map((p) => {
      const world = Cesium.Cartesian3.fromDegrees(p.lon, p.lat, p.h);
      const win = Cesium.SceneTransforms.worldToWindowCoordinates(scene, world);
      if (!win) return { ...p, seen: false };
      const f = featureAt(win.x, win.y);
      const at = scene.pickPositionSupported ? scene.pickPosition(win) : undefined;
      // the mean of the 3 × 3 pixels there; CSS pixels from the top, rows from the bottom
      const [px, py] = [Math.round((win.x * w) / cw), h - 1 - Math.round((win.y * h) / ch)];
      let [sum, n] = [0, 0];
      for (let dy = -1; dy <= 1; dy++) {
        for (let dx = -1; dx <= 1; dx++) {
          const [x, y] = [px + dx, py + dy];
          if (x < 0 || y < 0 || x >= w || y >= h) continue;
          sum += pixels[4 * (y * w + x)] / 255;
          n++;
        }
      }
      return {
        ...p,
        seen: true,
        window: [win.x, win.y],
        picked: f ? f.getProperty('gml_id') : null,
        light: n ? sum / n : null,
        offM: at ? Cesium.Cartesian3.distance(at, world) : null,
      };
    });
    main.customShader = SHADERS.plain;
    widget.camera.viewBoundingSphere(sphere, home);
    widget.camera.lookAtTransform(Cesium.Matrix4.IDENTITY);
    await settle(tilesets);
    return out;
  };
  window.cesiumTest.facts = () => ({ ...facts, loads, failures });
  return facts;
}

window.cesiumTest = {};
window.cesiumTest.ready = start();
