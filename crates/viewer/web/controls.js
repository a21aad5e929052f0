// Navigation: mouse, touch and keys drive the camera.
//
// Orbit mode (default): left drag orbits, right drag / shift+drag pans,
// wheel zooms, two fingers pinch-zoom and pan. Walk/fly mode (F): drag
// looks around, W A S D (or arrows) walk along the ground, Q / E go down
// and up, Shift runs, wheel moves ahead. R resets the view, H hides the
// panel. A click that did not drag picks.

const DRAG_PX = 4; // movement below which a press counts as a click

export class Controls {
  /**
   * @param {HTMLCanvasElement} canvas
   * @param {import('./camera.js').Camera} camera
   * @param {{changed: () => void, click: (x: number, y: number) => void}} on
   */
  constructor(canvas, camera, on) {
    this.canvas = canvas;
    this.camera = camera;
    this.on = on;
    this.fly = false;
    this.pointers = new Map();
    this.keys = new Set();
    this.lastTime = null;
    this.pressAt = null;
    canvas.addEventListener('pointerdown', (e) => this.down(e));
    canvas.addEventListener('pointermove', (e) => this.move(e));
    canvas.addEventListener('pointerup', (e) => this.up(e));
    canvas.addEventListener('pointercancel', (e) => this.up(e, true));
    canvas.addEventListener('wheel', (e) => this.wheel(e), { passive: false });
    canvas.addEventListener('contextmenu', (e) => e.preventDefault());
    window.addEventListener('keydown', (e) => this.key(e, true));
    window.addEventListener('keyup', (e) => this.key(e, false));
    window.addEventListener('blur', () => this.keys.clear());
  }

  down(e) {
    // take the focus from a slider or button, so that arrow keys walk again
    if (document.activeElement instanceof HTMLElement) document.activeElement.blur();
    this.canvas.setPointerCapture(e.pointerId);
    this.pointers.set(e.pointerId, { x: e.clientX, y: e.clientY, button: e.button, shift: e.shiftKey });
    this.pressAt = this.pointers.size === 1 ? { x: e.clientX, y: e.clientY, moved: false } : null;
    this.pinch = this.pointers.size === 2 ? this.twoFinger() : null;
  }

  move(e) {
    const p = this.pointers.get(e.pointerId);
    if (!p) return;
    const dx = e.clientX - p.x;
    const dy = e.clientY - p.y;
    p.x = e.clientX;
    p.y = e.clientY;
    if (this.pressAt && Math.hypot(e.clientX - this.pressAt.x, e.clientY - this.pressAt.y) > DRAG_PX) {
      this.pressAt.moved = true;
    }
    const h = this.canvas.clientHeight || 1;
    if (this.pointers.size === 2) {
      // pinch: distance ratio zooms, midpoint motion pans
      const now = this.twoFinger();
      if (this.pinch && now.distance > 0) {
        this.camera.zoom(this.pinch.distance / now.distance);
        this.camera.pan((now.x - this.pinch.x) / h / this.camera.aspect, (now.y - this.pinch.y) / h);
      }
      this.pinch = now;
    } else if (this.fly) {
      this.camera.look(dx * 0.004, dy * 0.004);
    } else if (p.button === 2 || p.button === 1 || p.shift || e.shiftKey) {
      this.camera.pan(dx / h / this.camera.aspect, dy / h);
    } else {
      this.camera.orbit(dx * 0.006, dy * 0.006);
    }
    this.on.changed();
  }

  up(e, cancelled = false) {
    if (!this.pointers.has(e.pointerId)) return;
    this.pointers.delete(e.pointerId);
    if (!cancelled && this.pressAt && !this.pressAt.moved && this.pointers.size === 0) {
      const r = this.canvas.getBoundingClientRect();
      this.on.click(e.clientX - r.left, e.clientY - r.top);
    }
    this.pressAt = null;
    this.pinch = this.pointers.size === 2 ? this.twoFinger() : null;
  }

  twoFinger() {
    const [a, b] = [...this.pointers.values()];
    return { x: (a.x + b.x) / 2, y: (a.y + b.y) / 2, distance: Math.hypot(a.x - b.x, a.y - b.y) };
  }

  wheel(e) {
    e.preventDefault();
    const lines = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;
    const delta = Math.max(-200, Math.min(200, e.deltaY * lines));
    if (this.fly) this.camera.move((-delta / 100) * this.speed() * 0.25, 0, 0);
    else this.camera.zoom(Math.exp(delta * 0.0015));
    this.on.changed();
  }

  key(e, pressed) {
    const k = e.key.toLowerCase();
    // arrows belong to a focused slider or button; letters are always ours
    const input = e.target instanceof HTMLElement && e.target.closest('input, button, select, textarea');
    if (input && (k.startsWith('arrow') || e.target.type === 'text')) return;
    if (pressed && !e.repeat && !e.ctrlKey && !e.metaKey) {
      if (k === 'f') {
        this.setFly(!this.fly);
        return;
      }
      if (k === 'r') {
        this.camera.home();
        this.on.changed();
        return;
      }
      if (k === 'h') {
        this.on.togglePanel?.();
        return;
      }
    }
    if (!MOVES[k]) return;
    e.preventDefault();
    if (pressed) this.keys.add(k);
    else this.keys.delete(k);
    this.shift = e.shiftKey;
    this.lastTime = null;
    this.on.changed();
  }

  setFly(on) {
    this.fly = on;
    this.on.mode?.(on);
    this.on.changed();
  }

  /** Metres per second of walking: a tenth of the model per second. */
  speed() {
    return Math.max(2, this.camera.size * 0.1) * (this.shift ? 4 : 1);
  }

  /** Applies held keys for the time since the last frame; true while any is held. */
  tick(now) {
    if (this.keys.size === 0) {
      this.lastTime = null;
      return false;
    }
    const dt = this.lastTime === null ? 1 / 60 : Math.min((now - this.lastTime) / 1000, 0.1);
    this.lastTime = now;
    let [ahead, right, up] = [0, 0, 0];
    for (const k of this.keys) {
      const m = MOVES[k];
      ahead += m[0];
      right += m[1];
      up += m[2];
    }
    // in orbit mode the same keys move the orbit's centre over the ground
    const s = this.speed() * dt;
    this.camera.move(ahead * s, right * s, up * s);
    return true;
  }
}

/** Key → [ahead, right, up]. */
const MOVES = {
  w: [1, 0, 0],
  arrowup: [1, 0, 0],
  s: [-1, 0, 0],
  arrowdown: [-1, 0, 0],
  a: [0, -1, 0],
  arrowleft: [0, -1, 0],
  d: [0, 1, 0],
  arrowright: [0, 1, 0],
  q: [0, 0, -1],
  e: [0, 0, 1],
};
