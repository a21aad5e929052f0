// Placing 3D Tiles in the page's frame, in f64 (JS numbers): WGS 84
// geodetic → ECEF, the east-north-up frame at a point, column-major 4×4
// matrices as plain arrays (mat.js's are Float32Array, for WebGL), and the
// page-frame box of a bounding volume.
//
// The page's frame is the east-north-up frame at the centre of the root
// tile's bounding volume, with glTF's axes (x east, y up, z −north) so that
// camera.js works unchanged. A content tile's matrix into it is
//   PAGE_FROM_ENU · ecefToPage · world(tile) · Y_UP_TO_Z_UP
// composed here in f64 and only then made f32: the ECEF translations (about
// 6.4e6 m) cancel, and what WebGL gets is metres from the page's origin.

const WGS84_A = 6378137.0;
const WGS84_F = 1 / 298.257223563;
const WGS84_E2 = WGS84_F * (2 - WGS84_F);

/** Identity. */
export const IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];

/** glTF's y-up content into the z-up frame of its tile (3D Tiles' convention): (x, y, z) → (x, −z, y). */
export const Y_UP_TO_Z_UP = [1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1];

/** East-north-up into the page's glTF axes: (e, n, u) → (e, u, −n). */
export const PAGE_FROM_ENU = [1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1];

/** ECEF of longitude, latitude (radians) and height above the ellipsoid (m). */
export function geodeticToEcef(lon, lat, h) {
  const sinLat = Math.sin(lat);
  const cosLat = Math.cos(lat);
  const n = WGS84_A / Math.sqrt(1 - WGS84_E2 * sinLat * sinLat);
  return [(n + h) * cosLat * Math.cos(lon), (n + h) * cosLat * Math.sin(lon), (n * (1 - WGS84_E2) + h) * sinLat];
}

/** The east-north-up frame at a geodetic point → ECEF (a rigid 4×4). */
export function enuToEcef(lon, lat, h) {
  const o = geodeticToEcef(lon, lat, h);
  const [sl, cl, sp, cp] = [Math.sin(lon), Math.cos(lon), Math.sin(lat), Math.cos(lat)];
  const east = [-sl, cl, 0];
  const north = [-sp * cl, -sp * sl, cp];
  const up = [cp * cl, cp * sl, sp];
  return [...east, 0, ...north, 0, ...up, 0, ...o, 1];
}

/** a × b (column-major). */
export function mul(a, b) {
  const m = new Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      m[c * 4 + r] = s;
    }
  }
  return m;
}

/** The inverse of a rigid matrix (rotation and translation). */
export function invertRigid(m) {
  const out = [m[0], m[4], m[8], 0, m[1], m[5], m[9], 0, m[2], m[6], m[10], 0, 0, 0, 0, 1];
  for (let r = 0; r < 3; r++) out[12 + r] = -(out[r] * m[12] + out[4 + r] * m[13] + out[8 + r] * m[14]);
  return out;
}

/** m × [x, y, z, 1], the first three components. */
export function apply(m, p) {
  return [0, 1, 2].map((r) => m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
}

/** The largest factor by which m stretches a length (for sphere radii). */
function maxScale(m) {
  return Math.max(Math.hypot(m[0], m[1], m[2]), Math.hypot(m[4], m[5], m[6]), Math.hypot(m[8], m[9], m[10]));
}

/** The box {min, max} around points. */
function boxOf(points) {
  const min = [Infinity, Infinity, Infinity];
  const max = [-Infinity, -Infinity, -Infinity];
  for (const p of points) {
    for (let k = 0; k < 3; k++) {
      min[k] = Math.min(min[k], p[k]);
      max[k] = Math.max(max[k], p[k]);
    }
  }
  return { min, max };
}

/** Samples per side of a region: its corners, and between them enough to catch the ellipsoid's bulge. */
const REGION_SAMPLES = 5;

/**
 * The page-frame box (glTF axes) around a 3D Tiles bounding volume.
 * `region` ignores transforms (it is geodetic); `box` and `sphere` are in
 * the tile's frame, `toPage` takes that frame to the page's ENU (z up).
 */
export function pageBox(volume, toPage) {
  const points = [];
  if (volume.region) {
    const [w, s, e, n, lo, hi] = volume.region;
    const east = e < w ? e + 2 * Math.PI : e; // a region across the antimeridian
    for (let i = 0; i < REGION_SAMPLES; i++) {
      for (let j = 0; j < REGION_SAMPLES; j++) {
        const lon = w + ((east - w) * i) / (REGION_SAMPLES - 1);
        const lat = s + ((n - s) * j) / (REGION_SAMPLES - 1);
        for (const h of [lo, hi]) points.push(apply(toPage.fromEcef, geodeticToEcef(lon, lat, h)));
      }
    }
  } else if (volume.box) {
    const b = volume.box;
    const m = mul(toPage.fromEcef, toPage.world);
    for (let i = 0; i < 8; i++) {
      const sx = i & 1 ? 1 : -1;
      const sy = i & 2 ? 1 : -1;
      const sz = i & 4 ? 1 : -1;
      const p = [0, 1, 2].map((k) => b[k] + sx * b[3 + k] + sy * b[6 + k] + sz * b[9 + k]);
      points.push(apply(m, p));
    }
  } else if (volume.sphere) {
    const m = mul(toPage.fromEcef, toPage.world);
    const c = apply(m, volume.sphere);
    const r = volume.sphere[3] * maxScale(m);
    points.push([c[0] - r, c[1] - r, c[2] - r], [c[0] + r, c[1] + r, c[2] + r]);
  } else {
    throw new Error('a bounding volume is neither region, box nor sphere');
  }
  // ENU (z up) → the page's glTF axes
  return boxOf(points.map((p) => apply(PAGE_FROM_ENU, p)));
}

/** The geodetic centre of a bounding volume, for the page's origin: [lon, lat, h] or an ECEF point. */
export function volumeCentreEcef(volume, world) {
  if (volume.region) {
    const [w, s, e, n, lo, hi] = volume.region;
    const east = e < w ? e + 2 * Math.PI : e;
    return geodeticToEcef((w + east) / 2, (s + n) / 2, (lo + hi) / 2);
  }
  const c = volume.box ?? volume.sphere;
  if (!c) throw new Error('a bounding volume is neither region, box nor sphere');
  return apply(world, c);
}

/** Longitude, latitude (radians) and height of an ECEF point (Bowring's iteration, sub-millimetre). */
export function ecefToGeodetic([x, y, z]) {
  const lon = Math.atan2(y, x);
  const p = Math.hypot(x, y);
  let lat = Math.atan2(z, p * (1 - WGS84_E2));
  let h = 0;
  for (let i = 0; i < 6; i++) {
    const s = Math.sin(lat);
    const n = WGS84_A / Math.sqrt(1 - WGS84_E2 * s * s);
    h = p / Math.cos(lat) - n;
    lat = Math.atan2(z, p * (1 - (WGS84_E2 * n) / (n + h)));
  }
  return [lon, lat, h];
}
