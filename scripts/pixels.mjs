// Pixel statistics shared by the headless browser checks: frames are
// {width, height, data} with RGBA bytes.

/** Relative luminance weights of sRGB bytes, as a plain mean of encoded values. */
export const luminance = (d, i) => 0.2126 * d[i] + 0.7152 * d[i + 1] + 0.0722 * d[i + 2];

/** Mean luminance of a frame's pixels. */
export function meanLuminance(f) {
  let sum = 0;
  for (let i = 0; i < f.data.length; i += 4) sum += luminance(f.data, i);
  return sum / (f.data.length / 4);
}

/** Mean |a − b| over RGB of the pixels with x in [x0, x1), and the share that differ by more than 2 per channel on average. */
export function difference(a, b, x0 = 0, x1 = a.width) {
  let sum = 0;
  let changed = 0;
  let n = 0;
  for (let y = 0; y < a.height; y++) {
    for (let x = x0; x < x1; x++) {
      const i = 4 * (y * a.width + x);
      const d = Math.abs(a.data[i] - b.data[i]) + Math.abs(a.data[i + 1] - b.data[i + 1]) + Math.abs(a.data[i + 2] - b.data[i + 2]);
      sum += d / 3;
      if (d > 6) changed++;
      n++;
    }
  }
  return { mean: sum / n, changed: changed / n };
}

/** The share of pixels that differ from `rgb` by more than `tolerance` in some channel. */
export function shareNot(f, rgb, tolerance = 2) {
  let n = 0;
  for (let i = 0; i < f.data.length; i += 4) {
    if (Math.abs(f.data[i] - rgb[0]) > tolerance || Math.abs(f.data[i + 1] - rgb[1]) > tolerance || Math.abs(f.data[i + 2] - rgb[2]) > tolerance) n++;
  }
  return n / (f.data.length / 4);
}

/** The most frequent colour of a frame (the background, where the model covers less than half). */
export function commonest(f) {
  const counts = new Map();
  let best = 0;
  let colour = 0;
  for (let i = 0; i < f.data.length; i += 4) {
    const key = (f.data[i] << 16) | (f.data[i + 1] << 8) | f.data[i + 2];
    const c = (counts.get(key) ?? 0) + 1;
    counts.set(key, c);
    if (c > best) {
      best = c;
      colour = key;
    }
  }
  return [colour >> 16, (colour >> 8) & 255, colour & 255];
}
