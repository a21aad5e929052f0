// The camera: a target point, a heading and a pitch, and a distance; the
// eye sits `distance` behind the target. Orbiting turns around the
// target, looking around (walk/fly mode) turns around the eye. Axes are
// glTF's: x east, y up, z south (−north).

import { add, cross, dot, lookAlong, multiply, normalize, perspective, scale, sub, transform } from './mat.js';

const UP = [0, 1, 0];
const DEG = Math.PI / 180;

/** The framing `skylit render` uses: from the south-west, 35° down. */
export const HOME_HEADING = 45 * DEG;
export const HOME_PITCH = 35 * DEG;

export class Camera {
  /** @param {{min: number[], max: number[]}} bounds model box, glTF axes */
  constructor(bounds) {
    this.bounds = bounds;
    this.fovy = 40 * DEG;
    this.aspect = 1.6;
    this.size = Math.max(1, Math.hypot(...sub(bounds.max, bounds.min)));
    this.home();
  }

  /** Heading (clockwise from north) and pitch (down) → unit view direction. */
  forward() {
    const c = Math.cos(this.pitch);
    return [Math.sin(this.heading) * c, -Math.sin(this.pitch), -Math.cos(this.heading) * c];
  }

  right() {
    return normalize(cross(this.forward(), UP));
  }

  eye() {
    return sub(this.target, scale(this.forward(), this.distance));
  }

  /** Frames the whole model from the south-west, as close as it fits. */
  home() {
    const { min, max } = this.bounds;
    this.target = scale(add(min, max), 0.5);
    this.heading = HOME_HEADING;
    this.pitch = HOME_PITCH;
    // the smallest distance at which every box corner is inside the frustum
    const f = this.forward();
    const r = this.right();
    const u = cross(r, f);
    const ty = Math.tan(this.fovy / 2);
    const tx = ty * this.aspect;
    let d = 0;
    for (let i = 0; i < 8; i++) {
      const c = sub([i & 1 ? max[0] : min[0], i & 2 ? max[1] : min[1], i & 4 ? max[2] : min[2]], this.target);
      const z = dot(c, f);
      d = Math.max(d, Math.abs(dot(c, r)) / tx - z, Math.abs(dot(c, u)) / ty - z);
    }
    this.distance = Math.max(d * 1.05, 1);
  }

  /** Turns around the target (radians). */
  orbit(dHeading, dPitch) {
    this.heading += dHeading;
    this.pitch = clampPitch(this.pitch + dPitch);
  }

  /** Turns the view around the eye (walk/fly mode). */
  look(dHeading, dPitch) {
    const eye = this.eye();
    this.heading += dHeading;
    this.pitch = clampPitch(this.pitch + dPitch);
    this.target = add(eye, scale(this.forward(), this.distance));
  }

  /** Moves target and eye by screen fractions (drag pan). */
  pan(dxFrac, dyFrac) {
    const h = 2 * Math.tan(this.fovy / 2) * this.distance;
    const r = this.right();
    const u = cross(r, this.forward());
    this.target = add(this.target, add(scale(r, -dxFrac * h * this.aspect), scale(u, dyFrac * h)));
  }

  /** Moves towards the target by a factor of the distance (wheel, pinch). */
  zoom(factor) {
    const min = this.size * 1e-4;
    this.distance = Math.min(Math.max(this.distance * factor, min), this.size * 20);
  }

  /** Walk/fly: moves eye and target, metres along heading, right and up. */
  move(ahead, right, up) {
    const h = [Math.sin(this.heading), 0, -Math.cos(this.heading)];
    const r = [Math.cos(this.heading), 0, Math.sin(this.heading)];
    this.target = add(this.target, add(add(scale(h, ahead), scale(r, right)), [0, up, 0]));
  }

  /** Near and far planes that hold the model from where the eye is. */
  clip() {
    const eye = this.eye();
    const { min, max } = this.bounds;
    let far = 1;
    for (let i = 0; i < 8; i++) {
      const c = [i & 1 ? max[0] : min[0], i & 2 ? max[1] : min[1], i & 4 ? max[2] : min[2]];
      far = Math.max(far, Math.hypot(...sub(c, eye)));
    }
    far *= 1.1;
    return { near: Math.max(far / 20000, 0.05), far };
  }

  /** Projection × view for the current aspect. */
  viewProjection() {
    const { near, far } = this.clip();
    const view = lookAlong(this.eye(), this.forward(), UP);
    return multiply(perspective(this.fovy, this.aspect, near, far), view);
  }

  /** Where point `p` (glTF axes) lands, in CSS pixels of a w×h canvas; null behind the eye. */
  project(p, w, h) {
    const c = transform(this.viewProjection(), p);
    if (c[3] <= 0) return null;
    return [((c[0] / c[3]) * 0.5 + 0.5) * w, (0.5 - (c[1] / c[3]) * 0.5) * h];
  }
}

function clampPitch(p) {
  return Math.min(Math.max(p, -89 * DEG), 89.5 * DEG);
}
