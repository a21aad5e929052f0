// WebGL2 renderer of models read by glb.js. Each model becomes a mesh (its
// GL buffers and textures, a model matrix into the page's frame, its
// objects); a frame draws a list of meshes: one for a GLB, the selected
// tiles for a tileset. One draw call per glTF primitive (skylit writes one
// per atlas page and material), every image decoded and uploaded once with
// mipmaps, light maps as single-channel R8.
//
// Shading, as `skylit render` does it, in linear RGB:
//   with AO     base × (ambient × A + sun × max(0, n·s))
//   without AO  base × (ambient + sun × max(0, n·s))
//   AO only     A
// then × exposure (not for AO only) and sRGB-encoded. A is the occlusion
// texture (R channel) or, for per-vertex bakes, COLOR_0's R. The sun term
// is shadowed, as in the renderer, by a shadow map (an orthographic depth
// image along the sun over the bounding sphere of what is drawn, redrawn
// only when the sun or the set of meshes changes; 4-tap PCF). Left of the
// split line the look is "without AO".
//
// Picking draws the pixel under the cursor twice more into an offscreen
// RGBA8 target: first every mesh with its index + 1 in RGB (24 bits) and A
// in alpha, then the mesh found there alone with feature id + 1.

import { lookAlong, multiply, ortho } from './mat.js';

const LOC = { position: 0, normal: 1, uv0: 2, uv1: 3, color: 4, feature: 5 };
const NO_FEATURE = 0xffffffff; // + 1 wraps to 0: "no object"

export const LOOK = { ao: 0, noAo: 1, aoOnly: 2 };

const VERTEX = `#version 300 es
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec2 aUv0;
layout(location = 3) in vec2 aUv1;
layout(location = 4) in vec4 aColor;
layout(location = 5) in uint aFeature;
uniform mat4 uViewProjection;
uniform mat4 uModel;        // rigid: the mesh's frame into the page's
uniform mat4 uShadowMatrix;
out vec3 vNormal;
out vec3 vShadow;
out vec2 vUv0;
out vec2 vUv1;
out float vVertexAo;
flat out uint vFeature;
void main() {
  vec4 world = uModel * vec4(aPosition, 1.0);
  vNormal = mat3(uModel) * aNormal;
  vUv0 = aUv0;
  vUv1 = aUv1;
  vVertexAo = aColor.r;
  vFeature = aFeature;
  vShadow = (uShadowMatrix * world).xyz;
  gl_Position = uViewProjection * world;
}`;

const SHADOW_VERTEX = `#version 300 es
layout(location = 0) in vec3 aPosition;
uniform mat4 uLightViewProjection;
uniform mat4 uModel;
void main() {
  gl_Position = uLightViewProjection * uModel * vec4(aPosition, 1.0);
}`;

const SHADOW_FRAGMENT = `#version 300 es
precision mediump float;
void main() {}`;

const FRAGMENT = `#version 300 es
precision highp float;
precision highp int;
in vec3 vNormal;
in vec2 vUv0;
in vec2 vUv1;
in float vVertexAo;
in vec3 vShadow;
flat in uint vFeature;
uniform highp sampler2DShadow uShadowMap;
uniform bool uShadows;
uniform float uShadowTexel; // one texel of the shadow map, in its [0, 1] coordinates
uniform vec4 uBaseColor;
uniform sampler2D uBaseTexture;
uniform sampler2D uOcclusionTexture;
uniform int uBaseSet;       // -1: no texture, else TEXCOORD_n
uniform int uOcclusionSet;  // -1: A = 1, -2: A from COLOR_0, else TEXCOORD_n
uniform vec3 uSun;          // unit vector towards the sun
uniform float uAmbient;
uniform float uSunStrength;
uniform float uExposure;
uniform int uLook;
uniform float uSplitX;      // device pixels; left of it: without AO
uniform int uPick;          // 0: colour, 1: mesh id + 1 and A, 2: feature id + 1
uniform uint uPickId;       // the mesh's index
out vec4 outColor;

vec3 srgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

// 1 where the sun reaches the fragment, 0 in shadow (4 taps, each filtered 2×2)
float sunVisible(float cosine) {
  if (!uShadows) return 1.0;
  if (any(lessThan(vShadow, vec3(0.0))) || any(greaterThan(vShadow, vec3(1.0)))) return 1.0;
  // steeper light needs less bias; in depth units of the map (bounding sphere diameter)
  float bias = uShadowTexel * (0.5 + 1.5 * sqrt(1.0 - cosine * cosine) / max(cosine, 0.2));
  float z = vShadow.z - bias;
  float d = 0.5 * uShadowTexel;
  float v = texture(uShadowMap, vec3(vShadow.xy + vec2(-d, -d), z))
          + texture(uShadowMap, vec3(vShadow.xy + vec2(d, -d), z))
          + texture(uShadowMap, vec3(vShadow.xy + vec2(-d, d), z))
          + texture(uShadowMap, vec3(vShadow.xy + vec2(d, d), z));
  return 0.25 * v;
}

void main() {
  float ao = 1.0;
  if (uOcclusionSet == -2) ao = vVertexAo;
  else if (uOcclusionSet >= 0) ao = texture(uOcclusionTexture, uOcclusionSet == 0 ? vUv0 : vUv1).r;
  if (uPick != 0) {
    uint id = (uPick == 1 ? uPickId : vFeature) + 1u;
    outColor = vec4(float(id & 255u), float((id >> 8) & 255u), float((id >> 16) & 255u), 0.0) / 255.0;
    outColor.a = ao;
    return;
  }
  vec4 base = uBaseColor;
  if (uBaseSet >= 0) base *= texture(uBaseTexture, uBaseSet == 0 ? vUv0 : vUv1);
  vec3 n = normalize(gl_FrontFacing ? vNormal : -vNormal);
  float cosine = max(dot(n, uSun), 0.0);
  float direct = cosine > 0.0 ? uSunStrength * cosine * sunVisible(cosine) : 0.0;
  int look = gl_FragCoord.x < uSplitX ? 1 : uLook;
  vec3 c;
  if (look == 2) c = vec3(ao);
  else c = base.rgb * (uAmbient * (look == 1 ? 1.0 : ao) + direct) * uExposure;
  outColor = vec4(srgb(c), 1.0);
}`;

/** The renderer's settings; the defaults are `skylit render`'s. */
export function defaultSettings() {
  return {
    look: LOOK.ao,
    split: null, // fraction of the width left of which AO is off, or null
    sunAzimuthDeg: 200,
    sunElevationDeg: 45,
    ambient: 0.55,
    sunStrength: 0.6,
    shadows: true,
    exposure: 1,
    background: [0.52, 0.62, 0.78],
  };
}

/** The unit vector towards a sun at azimuth (clockwise from north) and elevation, glTF axes. */
export function sunDirection(azimuthDeg, elevationDeg) {
  const az = (azimuthDeg * Math.PI) / 180;
  const el = (Math.min(Math.max(elevationDeg, 1), 90) * Math.PI) / 180;
  // east, up, −north
  return [Math.sin(az) * Math.cos(el), Math.sin(el), -Math.cos(az) * Math.cos(el)];
}

export class Renderer {
  /** @param {HTMLCanvasElement} canvas */
  constructor(canvas) {
    const gl = canvas.getContext('webgl2', { antialias: true, alpha: false, powerPreference: 'high-performance' });
    if (!gl) throw new Error('this browser has no WebGL2');
    this.gl = gl;
    this.canvas = canvas;
    this.program = link(gl, VERTEX, FRAGMENT);
    this.uniforms = uniforms(gl, this.program);
    this.shadowProgram = link(gl, SHADOW_VERTEX, SHADOW_FRAGMENT);
    this.shadowUniforms = uniforms(gl, this.shadowProgram);
    this.shadow = null; // {texture, fbo, size, key, matrix}
    this.anisotropy = gl.getExtension('EXT_texture_filter_anisotropic');
    this.pickTarget = null;
  }

  /**
   * Uploads a model from glb.js: buffers and VAOs per primitive, then the
   * images (decoded in parallel, uploaded once each). Returns the mesh:
   * `{draws, textures, bytes, matrix, features, triangles}`, drawn with
   * the identity matrix until its owner sets `matrix` (f32, column-major,
   * into the page's frame).
   */
  async upload(model) {
    const gl = this.gl;
    const mesh = {
      draws: [],
      textures: [],
      buffers: [],
      bytes: 0,
      matrix: new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
      features: model.features,
      triangles: model.triangles,
    };
    const buffer = (target, data) => {
      const b = gl.createBuffer();
      gl.bindBuffer(target, b);
      gl.bufferData(target, data, gl.STATIC_DRAW);
      mesh.buffers.push(b);
      mesh.bytes += data.byteLength;
      return b;
    };
    // geometry
    for (const p of model.primitives) {
      const vao = gl.createVertexArray();
      gl.bindVertexArray(vao);
      const attribute = (loc, acc) => {
        if (!acc) return null;
        const b = buffer(gl.ARRAY_BUFFER, acc.array);
        gl.enableVertexAttribArray(loc);
        gl.vertexAttribPointer(loc, acc.size, glType(gl, acc.array), acc.normalized, 0, 0);
        return b;
      };
      const positions = attribute(LOC.position, p.positions);
      const has = {
        normal: !!attribute(LOC.normal, p.normals),
        uv0: !!attribute(LOC.uv0, p.uv0),
        uv1: !!attribute(LOC.uv1, p.uv1),
        color: !!attribute(LOC.color, p.colors),
        feature: !!p.featureIds,
      };
      let features = null;
      if (p.featureIds) {
        features = buffer(gl.ARRAY_BUFFER, p.featureIds);
        gl.enableVertexAttribArray(LOC.feature);
        gl.vertexAttribIPointer(LOC.feature, 1, gl.UNSIGNED_INT, 0, 0);
      }
      let indexType = null;
      let count = p.vertices;
      if (p.indices) {
        const indices = p.indices instanceof Uint8Array ? new Uint16Array(p.indices) : p.indices;
        buffer(gl.ELEMENT_ARRAY_BUFFER, indices);
        indexType = indices instanceof Uint32Array ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT;
        count = indices.length;
      }
      gl.bindVertexArray(null);
      mesh.draws.push({
        vao,
        count,
        indexType,
        has,
        material: model.materials[p.material] ?? {},
        // for readBack; float positions only
        positions: p.positions.array instanceof Float32Array && !p.positions.normalized ? positions : null,
        features,
        vertices: p.vertices,
      });
    }

    // textures: decode every image once, make one GL texture per glTF texture
    const usage = textureUsage(model);
    const bitmaps = await Promise.all(
      model.images.map((blob) =>
        createImageBitmap(blob, { colorSpaceConversion: 'none', premultiplyAlpha: 'none' }),
      ),
    );
    mesh.textures = model.textures.map((t, i) => {
      const bitmap = t.source === undefined ? null : bitmaps[t.source];
      if (!bitmap) return null;
      const kind = usage[i] ?? 'color';
      // the mip chain adds a third
      mesh.bytes += Math.ceil((bitmap.width * bitmap.height * (kind === 'occlusion' ? 1 : 4) * 4) / 3);
      return this.texture(bitmap, model.samplers[t.sampler] ?? {}, kind);
    });
    for (const b of bitmaps) b.close();
    for (const d of mesh.draws) {
      const pbr = d.material.pbrMetallicRoughness ?? {};
      d.baseColor = pbr.baseColorFactor ?? [1, 1, 1, 1];
      d.base = pbr.baseColorTexture ? mesh.textures[pbr.baseColorTexture.index] : null;
      d.baseSet = d.base ? (pbr.baseColorTexture.texCoord ?? 0) : -1;
      const occ = d.material.occlusionTexture;
      d.occlusion = occ ? mesh.textures[occ.index] : null;
      d.occlusionSet = d.occlusion ? (occ.texCoord ?? 0) : d.has.color ? -2 : -1;
      if ((d.baseSet === 1 && !d.has.uv1) || (d.baseSet === 0 && !d.has.uv0)) d.baseSet = -1;
      if ((d.occlusionSet === 1 && !d.has.uv1) || (d.occlusionSet === 0 && !d.has.uv0)) d.occlusionSet = -1;
    }
    return mesh;
  }

  /**
   * A mesh's float positions and feature ids, read back from the GPU (for
   * tests and scripts: the page keeps no copy of the geometry):
   * `[{positions: Float32Array, featureIds: Uint32Array, vertices}]`.
   */
  readBack(mesh) {
    const gl = this.gl;
    const out = [];
    for (const d of mesh.draws) {
      if (!d.positions || !d.features) continue;
      const positions = new Float32Array(3 * d.vertices);
      gl.bindBuffer(gl.ARRAY_BUFFER, d.positions);
      gl.getBufferSubData(gl.ARRAY_BUFFER, 0, positions);
      const featureIds = new Uint32Array(d.vertices);
      gl.bindBuffer(gl.ARRAY_BUFFER, d.features);
      gl.getBufferSubData(gl.ARRAY_BUFFER, 0, featureIds);
      out.push({ positions, featureIds, vertices: d.vertices });
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, null);
    return out;
  }

  /** Frees a mesh's GL buffers, vertex arrays and textures. */
  dispose(mesh) {
    const gl = this.gl;
    for (const d of mesh.draws) gl.deleteVertexArray(d.vao);
    for (const b of mesh.buffers) gl.deleteBuffer(b);
    for (const t of mesh.textures) if (t) gl.deleteTexture(t);
    mesh.draws = [];
    mesh.buffers = [];
    mesh.textures = [];
  }

  /** One GL texture: sRGB RGBA for colour, R8 for light maps; mipmapped. */
  texture(bitmap, sampler, usage) {
    const gl = this.gl;
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    if (usage === 'occlusion') {
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.R8, gl.RED, gl.UNSIGNED_BYTE, bitmap);
    } else {
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.SRGB8_ALPHA8, gl.RGBA, gl.UNSIGNED_BYTE, bitmap);
    }
    gl.generateMipmap(gl.TEXTURE_2D);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, sampler.magFilter === gl.NEAREST ? gl.NEAREST : gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, sampler.wrapS ?? gl.REPEAT);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, sampler.wrapT ?? gl.REPEAT);
    if (this.anisotropy) {
      const max = gl.getParameter(this.anisotropy.MAX_TEXTURE_MAX_ANISOTROPY_EXT);
      gl.texParameterf(gl.TEXTURE_2D, this.anisotropy.TEXTURE_MAX_ANISOTROPY_EXT, Math.min(8, max));
    }
    return t;
  }

  /** Matches the drawing buffer to the canvas's CSS size × device pixel ratio. */
  resize() {
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    const w = Math.max(1, Math.round(this.canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(this.canvas.clientHeight * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    return { w, h, dpr };
  }

  /**
   * The shadow map for the current sun: depth along the sun over the
   * bounding sphere of `bounds` (page frame); redrawn only when the sun or
   * `meshKey` (names the set of meshes) changes.
   */
  updateShadow(bounds, settings, meshes, meshKey) {
    const gl = this.gl;
    const key = `${settings.sunAzimuthDeg},${settings.sunElevationDeg},${meshKey}`;
    if (!settings.shadows || this.shadow?.key === key) return;
    if (!this.shadow) {
      const size = Math.min(4096, gl.getParameter(gl.MAX_TEXTURE_SIZE));
      const texture = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, texture);
      gl.texStorage2D(gl.TEXTURE_2D, 1, gl.DEPTH_COMPONENT24, size, size);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_COMPARE_MODE, gl.COMPARE_REF_TO_TEXTURE);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_COMPARE_FUNC, gl.LEQUAL);
      const fbo = gl.createFramebuffer();
      gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
      gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.TEXTURE_2D, texture, 0);
      this.shadow = { texture, fbo, size };
    }
    // the light's camera: on the bounding sphere, looking along −sun
    const { min, max } = bounds;
    const centre = [0, 1, 2].map((k) => (min[k] + max[k]) / 2);
    const radius = Math.max(1, 0.5 * Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]));
    const sun = sunDirection(settings.sunAzimuthDeg, settings.sunElevationDeg);
    const eye = centre.map((c, k) => c + sun[k] * radius * 1.01);
    const up = Math.abs(sun[1]) > 0.99 ? [0, 0, -1] : [0, 1, 0];
    const view = lookAlong(eye, sun.map((c) => -c), up);
    const lightViewProjection = multiply(ortho(-radius, radius, -radius, radius, 0, 2.02 * radius), view);
    // clip space [-1, 1] → shadow map [0, 1]
    const bias = new Float32Array([0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0.5, 0, 0.5, 0.5, 0.5, 1]);
    this.shadow.matrix = multiply(bias, lightViewProjection);
    this.shadow.key = key;

    gl.bindFramebuffer(gl.FRAMEBUFFER, this.shadow.fbo);
    gl.viewport(0, 0, this.shadow.size, this.shadow.size);
    gl.clear(gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);
    gl.useProgram(this.shadowProgram);
    gl.uniformMatrix4fv(this.shadowUniforms.uLightViewProjection, false, lightViewProjection);
    for (const mesh of meshes) {
      gl.uniformMatrix4fv(this.shadowUniforms.uModel, false, mesh.matrix);
      for (const d of mesh.draws) {
        gl.bindVertexArray(d.vao);
        if (d.indexType) gl.drawElements(gl.TRIANGLES, d.count, d.indexType, 0);
        else gl.drawArrays(gl.TRIANGLES, 0, d.count);
      }
    }
    gl.bindVertexArray(null);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  /**
   * Draws one frame of `meshes`; `scene` is `{bounds, key}`: the page-frame
   * box the shadow map covers and a name for the set of meshes.
   */
  draw(camera, settings, meshes, scene) {
    const gl = this.gl;
    this.updateShadow(scene.bounds, settings, meshes, scene.key);
    const { w, h } = this.resize();
    camera.aspect = w / h;
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, w, h);
    const bg = settings.background.map((c) => srgbEncode(c));
    gl.clearColor(bg[0], bg[1], bg[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    const splitX = settings.split === null ? -1 : settings.split * w;
    this.drawAll(camera, settings, meshes, { pick: 0, splitX });
  }

  drawAll(camera, settings, meshes, { pick, splitX }) {
    const gl = this.gl;
    const u = this.uniforms;
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);
    gl.disable(gl.BLEND);
    gl.useProgram(this.program);
    gl.uniformMatrix4fv(u.uViewProjection, false, camera.viewProjection());
    gl.uniform3fv(u.uSun, sunDirection(settings.sunAzimuthDeg, settings.sunElevationDeg));
    gl.uniform1f(u.uAmbient, settings.ambient);
    gl.uniform1f(u.uSunStrength, settings.sunStrength);
    gl.uniform1f(u.uExposure, settings.exposure);
    gl.uniform1i(u.uLook, settings.look);
    gl.uniform1f(u.uSplitX, splitX);
    gl.uniform1i(u.uPick, pick);
    gl.uniform1i(u.uBaseTexture, 0);
    gl.uniform1i(u.uOcclusionTexture, 1);
    gl.uniform1i(u.uShadowMap, 2);
    const shadows = settings.shadows && !pick && this.shadow;
    gl.uniform1i(u.uShadows, shadows ? 1 : 0);
    gl.activeTexture(gl.TEXTURE2);
    gl.bindTexture(gl.TEXTURE_2D, shadows ? this.shadow.texture : null);
    if (shadows) {
      gl.uniformMatrix4fv(u.uShadowMatrix, false, this.shadow.matrix);
      gl.uniform1f(u.uShadowTexel, 1 / this.shadow.size);
    } else {
      gl.uniformMatrix4fv(u.uShadowMatrix, false, new Float32Array(16));
    }
    meshes.forEach((mesh, index) => {
      gl.uniformMatrix4fv(u.uModel, false, mesh.matrix);
      gl.uniform1ui(u.uPickId, index);
      this.drawMesh(mesh);
    });
    gl.bindVertexArray(null);
  }

  drawMesh(mesh) {
    const gl = this.gl;
    const u = this.uniforms;
    for (const d of mesh.draws) {
      gl.bindVertexArray(d.vao);
      // constant values for attributes a primitive does not have
      if (!d.has.normal) gl.vertexAttrib3f(LOC.normal, 0, 1, 0);
      if (!d.has.uv0) gl.vertexAttrib2f(LOC.uv0, 0, 0);
      if (!d.has.uv1) gl.vertexAttrib2f(LOC.uv1, 0, 0);
      if (!d.has.color) gl.vertexAttrib4f(LOC.color, 1, 1, 1, 1);
      if (!d.has.feature) gl.vertexAttribI4ui(LOC.feature, NO_FEATURE, 0, 0, 0);
      gl.uniform4fv(u.uBaseColor, d.baseColor);
      gl.uniform1i(u.uBaseSet, d.baseSet);
      gl.uniform1i(u.uOcclusionSet, d.occlusionSet);
      gl.activeTexture(gl.TEXTURE0);
      gl.bindTexture(gl.TEXTURE_2D, d.base);
      gl.activeTexture(gl.TEXTURE1);
      gl.bindTexture(gl.TEXTURE_2D, d.occlusion);
      if (d.indexType) gl.drawElements(gl.TRIANGLES, d.count, d.indexType, 0);
      else gl.drawArrays(gl.TRIANGLES, 0, d.count);
    }
  }

  /**
   * What is under device pixel (x, y) (origin top left) among `meshes`:
   * `{mesh, feature, light}` with the mesh's index, or −1 for the
   * background, and feature −1 for an object-less surface.
   */
  pick(camera, settings, x, y, meshes) {
    const gl = this.gl;
    const { w, h } = this.resize();
    camera.aspect = w / h;
    const t = this.pickTarget?.w === w && this.pickTarget?.h === h ? this.pickTarget : this.makePickTarget(w, h);
    const px = Math.min(Math.max(Math.floor(x), 0), w - 1);
    const py = Math.min(Math.max(h - 1 - Math.floor(y), 0), h - 1);
    gl.bindFramebuffer(gl.FRAMEBUFFER, t.fbo);
    gl.viewport(0, 0, w, h);
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(px, py, 1, 1);
    const pass = (mode, list) => {
      gl.clearColor(0, 0, 0, 0);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      this.drawAll(camera, settings, list, { pick: mode, splitX: -1 });
      const out = new Uint8Array(4);
      gl.readPixels(px, py, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, out);
      return { id: (out[0] | (out[1] << 8) | (out[2] << 16)) - 1, alpha: out[3] };
    };
    // which mesh is in front there, then which of its objects: that mesh's
    // nearest fragment is the one that was in front of all
    const first = pass(1, meshes);
    const hit = { mesh: first.id, feature: -1, light: first.alpha / 255 };
    if (first.id >= 0 && first.id < meshes.length) hit.feature = pass(2, [meshes[first.id]]).id;
    gl.disable(gl.SCISSOR_TEST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return hit;
  }

  makePickTarget(w, h) {
    const gl = this.gl;
    if (this.pickTarget) {
      gl.deleteFramebuffer(this.pickTarget.fbo);
      gl.deleteTexture(this.pickTarget.color);
      gl.deleteRenderbuffer(this.pickTarget.depth);
    }
    const color = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, color);
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA8, w, h);
    const depth = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
    gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, w, h);
    const fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, color, 0);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    this.pickTarget = { fbo, color, depth, w, h };
    return this.pickTarget;
  }

  /** The drawn canvas as RGBA bytes, rows from the bottom (call right after draw). */
  readPixels() {
    const gl = this.gl;
    const { width: w, height: h } = this.canvas;
    const out = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, out);
    return { width: w, height: h, data: out };
  }
}

/** Whether each glTF texture is read as colour (sRGB) or as a light map (linear). */
function textureUsage(model) {
  const usage = [];
  for (const m of model.materials) {
    const occ = m.occlusionTexture;
    if (occ) usage[occ.index] = 'occlusion';
    const base = m.pbrMetallicRoughness?.baseColorTexture;
    if (base) usage[base.index] = 'color';
  }
  return usage;
}

function uniforms(gl, program) {
  const out = {};
  const count = gl.getProgramParameter(program, gl.ACTIVE_UNIFORMS);
  for (let i = 0; i < count; i++) {
    const name = gl.getActiveUniform(program, i).name;
    out[name] = gl.getUniformLocation(program, name);
  }
  return out;
}

function glType(gl, array) {
  if (array instanceof Float32Array) return gl.FLOAT;
  if (array instanceof Uint16Array) return gl.UNSIGNED_SHORT;
  if (array instanceof Uint8Array) return gl.UNSIGNED_BYTE;
  if (array instanceof Int16Array) return gl.SHORT;
  if (array instanceof Int8Array) return gl.BYTE;
  throw new Error('unsupported vertex attribute type');
}

function srgbEncode(c) {
  return c <= 0.0031308 ? c * 12.92 : 1.055 * Math.pow(c, 1 / 2.4) - 0.055;
}

function link(gl, vs, fs) {
  const compile = (type, src) => {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
    return s;
  };
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl.VERTEX_SHADER, vs));
  gl.attachShader(p, compile(gl.FRAGMENT_SHADER, fs));
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(`program: ${gl.getProgramInfoLog(p)}`);
  return p;
}
