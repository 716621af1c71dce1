// Decision glyphs: what each controller family records per action, drawn in a frame beside
// each intersection on one scale shared by all intersections (and both sides of a comparison).
//
//   interval  soc2, socm, soc2m  the cost interval C(α) = [lo, hi], vehicle-seconds of stopping
//   number    soc                eq. 12's cost (lo = hi), vehicle-seconds
//   pressure  maxpressure        the pressure (vehicles upstream − downstream) = −cost; either sign
//   counter   sotl               the red signal's counter κ (vehicle-seconds approaching) = −cost, ≥ 0,
//                                 against the threshold θ
//   none      fixed              a fixed cycle decides nothing: no glyph
//
// drawGlyph() returns the rectangles it filled so that the browser tests can check that every
// mark stays inside its frame.

export const COLORS = {
  fast: '#2563eb', slow: '#9333ea', green: '#16a34a', setup: '#f59e0b', red: '#dc2626',
  road: '#e2e8f0', box: '#cbd5e1', bar: '#64748b', chosen: '#15803d', uncertain: '#c2410c',
  frame: '#94a3b8', frameFill: 'rgba(255,255,255,0.88)', pick: '#0891b2', ink: '#1f2937', head: '#111827',
};

export const FAMILIES = {
  fixed: 'none', maxpressure: 'pressure', sotl: 'counter', soc: 'number', soc2: 'interval', socm: 'interval',
  soc2m: 'interval',
};

export function family(controller) { return FAMILIES[controller] || 'interval'; }

export const FAMILY_INFO = {
  interval: { what: 'cost interval C(α)', unit: 'veh·s', column: (a) => `C(${a})`,
    help: 'each action\'s cost interval C(α) = [low, high] in vehicle-seconds of stopping predicted by the interval model' },
  number: { what: 'cost C(α) (eq. 12)', unit: 'veh·s', column: (a) => `C(${a})`,
    help: 'each action\'s cost from the queue model (eq. 12), vehicle-seconds; one number, no interval' },
  pressure: { what: 'pressure', unit: 'veh', column: (a) => `pressure ${a}`,
    help: 'each action\'s (stage\'s) pressure: vehicles upstream − downstream, summed over the movements it shows green; up positive, down negative from the middle line; the largest is served' },
  counter: { what: 'counter κ', unit: 'veh·s', column: (a) => `κ(${a})`,
    help: 'each signal\'s counter κ: vehicle-seconds approaching while it is red; the dashed line is the threshold θ at which it asks for green' },
  none: { what: 'no decision glyph', unit: '', column: null,
    help: 'a fixed cycle decides nothing: no glyph' },
};

// the value a family shows for action a of intersection i: [from, to] in its own units (NaN: none)
export function values(fam, run, nA, i, a) {
  const lo = run.dec_lo[nA * i + a], hi = run.dec_hi[nA * i + a];
  if (fam === 'pressure' || fam === 'counter') return [-hi, -lo];
  return [lo, hi];
}

// a "nice" scale at least x: 1, 2, 2.5, 5 × 10^k
export function niceCeil(x) {
  if (!(x > 0)) return 1;
  const k = Math.pow(10, Math.floor(Math.log10(x)));
  for (const m of [1, 2, 2.5, 5, 10]) if (m * k >= x - 1e-9) return m * k;
  return 10 * k;
}

// One scale per family, shared by every intersection and by both sides of a comparison; it grows
// at once and shrinks only when the values fall well below it (no jitter from frame to frame).
export class Scales {
  constructor() { this.s = {}; }
  reset() { this.s = {}; }
  update(fam, maxAbs, floor = 0) {
    const want = niceCeil(Math.max(maxAbs, floor));
    const cur = this.s[fam];
    if (cur === undefined || want > cur || want < cur / 4) this.s[fam] = want;
    return this.s[fam];
  }
  get(fam) { return this.s[fam] || 1; }
}

// the largest magnitude a family shows in a run (the decisions made since `since` only)
export function maxAbs(fam, run, nA, since) {
  let m = 0;
  for (let i = 0; i < run.dec_t.length; i++) {
    if (run.dec_t[i] < since) continue;
    for (let a = 0; a < nA; a++) {
      for (const v of values(fam, run, nA, i, a)) if (Number.isFinite(v)) m = Math.max(m, Math.abs(v));
    }
  }
  return m;
}

export const fmtNum = (x) => {
  if (x === null || x === undefined || !Number.isFinite(x)) return '–';
  const r = Math.abs(x) >= 100 ? Math.round(x) : Math.round(x * 10) / 10;
  return String(r).replace('-', '−');
};

// The frame of intersection i's glyph, in canvas CSS pixels: in the block north-east of the box,
// clear of the roads and the signal heads; as wide as two actions' bars need per two actions.
export function glyphFrame(hello, i, px) {
  const [cx, cy] = hello.int_xy[i];
  const half = hello.actions.length / 2;
  // the free block north-east of the box (its links eastwards and northwards: uneven blocks differ)
  const [rw, rh] = hello.glyph_room ? hello.glyph_room[i] : [hello.link_cells, hello.link_cells];
  const w = Math.min((rw - 4) * px, Math.max(28, Math.min(84 * half, 0.5 * half * rw * px)));
  const h = Math.min((rh - 4) * px, Math.max(28, Math.min(66, 0.45 * rh * px)));
  if (w < 18 || h < 18) return null;                  // too small to read: no glyph
  return [cx * px + 2.5 * px + 2, cy * px - 2.5 * px - 2 - h, w, h];
}

// Draw one intersection's glyph, one bar per action (stage); returns {frame, marks (rectangles
// [x, y, w, h]), labels, ...} or null.
export function drawGlyph(g, ctx) {
  const { hello, run, i, px, fam, scale, theta, since } = ctx;
  if (fam === 'none') return null;
  const frame = glyphFrame(hello, i, px);
  if (!frame) return null;
  const [fx, fy, fw, fh] = frame;
  const nA = hello.actions.length;
  const marks = [], shown = [];     // the rectangles filled and the values they show: [action, from, to]
  g.fillStyle = COLORS.frameFill;
  g.fillRect(fx, fy, fw, fh);
  g.lineWidth = 1;
  g.strokeStyle = COLORS.frame;
  const fresh = run.dec_t[i] >= 0 && run.dec_t[i] >= since;
  if (!fresh) g.setLineDash([3, 3]);
  g.strokeRect(fx + 0.5, fy + 0.5, fw - 1, fh - 1);
  g.setLineDash([]);
  const labelH = fh >= 28 ? 9 : 0;
  const pad = fh >= 40 ? 3 : 2, gap = 3;
  const top = fy + pad + (fh >= 40 ? 7 : 2), bottom = fy + fh - pad - labelH;   // the bars' area (room for the ? at the top)
  const areaH = Math.max(4, bottom - top);
  const bw = (fw - 2 * pad - (nA - 1) * gap) / nA;
  const chosen = run.dec_chosen[i];
  // labels of the actions (stages) under their bars, each within its bar's width (a smaller font
  // where a name is long: "NS-left"); the chosen one green
  const labels = [];              // [action, name, x, y, width] as drawn
  if (labelH) {
    g.textAlign = 'center';
    g.textBaseline = 'bottom';
    hello.actions.forEach((name, a) => {
      let size = fh >= 40 ? 10 : 8;
      g.font = `${size}px system-ui, sans-serif`;
      const wide = g.measureText(name).width;
      if (wide > bw + gap - 1) size = Math.max(6, Math.floor(size * (bw + gap - 1) / wide));
      g.font = `${size}px system-ui, sans-serif`;
      const x = fx + pad + a * (bw + gap) + bw / 2;
      g.fillStyle = fresh && a === chosen ? COLORS.chosen : '#475569';
      g.fillText(name, x, fy + fh - 1);
      labels.push([a, name, x, fy + fh - 1, g.measureText(name).width]);
    });
    g.textAlign = 'start';
    g.textBaseline = 'alphabetic';
  }
  const held = run.sig_held_until ? run.sig_held_until[i] : -1;
  if (held >= 0 && fh >= 40) {                 // the minimum green refuses any switch: say until when
    g.fillStyle = '#475569';
    g.font = '8px system-ui, sans-serif';
    g.textBaseline = 'top';
    g.fillText(`min green → ${held}`, fx + pad, fy + 1);
    g.textBaseline = 'alphabetic';
  }
  if (!fresh) return { i, frame, marks, labels, fam, scale, held };
  const signed = fam === 'pressure';
  const base = signed ? top + areaH / 2 : bottom;                 // the zero line
  const half = signed ? areaH / 2 : areaH;
  const y = (v) => base - Math.max(-1, Math.min(1, v / scale)) * half;
  if (signed) {
    g.strokeStyle = '#cbd5e1';
    g.beginPath(); g.moveTo(fx + pad, base + 0.5); g.lineTo(fx + fw - pad, base + 0.5); g.stroke();
  }
  if (fam === 'counter' && Number.isFinite(theta) && theta <= scale) {
    g.strokeStyle = COLORS.red;
    g.setLineDash([2, 2]);
    const yt = Math.round(y(theta)) + 0.5;
    g.beginPath(); g.moveTo(fx + pad, yt); g.lineTo(fx + fw - pad, yt); g.stroke();
    g.setLineDash([]);
  }
  for (let a = 0; a < nA; a++) {
    let [v0, v1] = values(fam, run, nA, i, a);
    if (!Number.isFinite(v0) || !Number.isFinite(v1)) continue;
    if (fam === 'number' || fam === 'counter' || signed) { v1 = (v0 + v1) / 2; v0 = 0; }   // a bar from zero
    if (!signed) { v0 = Math.max(0, v0); v1 = Math.max(0, v1); }
    const x = fx + pad + a * (bw + gap);
    let ya = y(Math.max(v0, v1)), yb = y(Math.min(v0, v1));
    if (yb - ya < 2) {                                              // a point or a zero: 2 px, inside the area
      const mid = Math.max(top + 1, Math.min(bottom - 1, (ya + yb) / 2));
      ya = mid - 1; yb = mid + 1;
    }
    g.fillStyle = a === chosen ? COLORS.chosen : COLORS.bar;
    g.fillRect(x, ya, bw, yb - ya);
    marks.push([x, ya, bw, yb - ya]);
    shown.push([a, v0, v1]);
    if (Math.max(Math.abs(v0), Math.abs(v1)) > scale) {            // beyond the scale: an arrow at the edge
      g.fillStyle = COLORS.ink;
      const ye = v1 > 0 ? top : bottom;
      g.beginPath(); g.moveTo(x + bw / 2, ye + (v1 > 0 ? -3 : 3)); g.lineTo(x, ye); g.lineTo(x + bw, ye); g.fill();
    }
  }
  if (!run.dec_certain[i]) {
    g.fillStyle = COLORS.uncertain;
    g.font = `bold ${fh >= 40 ? 10 : 8}px system-ui, sans-serif`;
    g.textBaseline = 'top';
    g.fillText('?', fx + fw - pad - 5, fy + 1);
    g.textBaseline = 'alphabetic';
  }
  return { i, frame, marks, labels, shown, fam, scale, base, held };
}

// one line of the legend for a family on a scale
export function legendText(fam, scale, theta) {
  const info = FAMILY_INFO[fam];
  if (fam === 'none') return 'fixed cycle: it decides nothing, so no decision glyph is drawn.';
  const sc = fam === 'pressure' ? `frame: −${fmtNum(scale)} … +${fmtNum(scale)} ${info.unit}`
    : `frame height: ${fmtNum(scale)} ${info.unit}`;
  const extra = fam === 'counter' && Number.isFinite(theta) ? `, dashed: θ = ${fmtNum(theta)}` : '';
  const unc = fam === 'interval' ? '; <b class="unc">?</b> uncertain choice' : '';
  return `glyph: ${info.help} (${sc}${extra}); one bar per stage (action), labelled under it; ` +
    `<b class="chosen">green</b>: chosen${unc}; "min green → t": the signal refuses any switch until second t ` +
    '(the agents decide nothing meanwhile); dashed frame: no decision yet by this controller.';
}
