// The live view: a WebSocket client of /api/live/{id}, a top-down canvas per simulation
// (vehicles by class on their cells, turning ones on their box paths; a signal head per movement
// by state; each intersection's last decision as a glyph of its controller's family, one bar per
// stage; the clicked intersection ringed, values on hover) and the charts of average delay and
// queues over time with every what-if change marked.
import uPlot from '../vendor/uPlot.esm.js';
import { apiToken, decode, wsUrl } from './api.js';
import { COLORS, drawGlyph, family, FAMILY_INFO, fmtNum, glyphFrame, values } from './glyphs.js';
import { drawHeads, movementHeads } from './heads.js';

export { COLORS };

// the wire dtypes of base64 arrays (docs/api.md, "Messages from the server")
const TYPED = { i1: Int8Array, u1: Uint8Array, i2: Int16Array, i4: Int32Array, f4: Float32Array };

// replace every base64 array of `obj` named in `fields` (field → type, from the hello's layout) by its typed array
function decodeFields(obj, fields) {
  for (const [name, type] of Object.entries(fields)) {
    if (TYPED[type] && typeof obj[name] === 'string') obj[name] = decode(obj[name], TYPED[type]);
  }
}

export class LiveClient extends EventTarget {
  constructor(id) {
    super();
    this.id = id;
    this.hello = null;
    this.frames = 0;
    this.last = null;   // the latest frame, decoded
    this.ws = new WebSocket(wsUrl(`/api/live/${id}`));
    // with SOCSIM_API_TOKEN set the server waits for the token as the first message (docs/api.md)
    const token = apiToken();
    this.ws.onopen = () => { if (token) this.ws.send(JSON.stringify({ cmd: 'auth', token })); };
    this.ws.onmessage = (ev) => this.onMessage(JSON.parse(ev.data));
    this.ws.onclose = (ev) => this.dispatchEvent(new CustomEvent('close', { detail: { code: ev.code, reason: ev.reason } }));
  }

  // hello and frames are decoded by the layout the hello carries (app/live/frames.py): the
  // arrays under their wire names (veh_cell, dec_lo, ...) become typed arrays
  onMessage(msg) {
    if (msg.type === 'hello') {
      this.hello = msg;
      decodeFields(msg, msg.layout.hello);
    } else if (msg.type === 'frame') {
      if (!this.hello) return;
      this.frames++;
      decodeFields(msg, this.hello.layout.frame);
      for (const run of msg.runs) decodeFields(run, this.hello.layout.run);
      this.last = msg;
    }
    this.dispatchEvent(new CustomEvent(msg.type, { detail: msg }));
  }

  send(cmd) {
    if (this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(cmd));
  }

  close() { this.ws.close(); }
}

export class LiveView {
  // one canvas for run `runIndex` of a session; `side` names it ("left", "right" or "")
  constructor(container, runIndex, side, { onPick, getState }) {
    this.run = runIndex;
    this.side = side;
    this.onPick = onPick;
    this.getState = getState;     // () => ({ since, scale, theta, selected })
    this.glyphs = [];
    this.heads = [];      // the signal heads drawn last: {i, a, turn, mv, x, y, r, state, probe} (heads.js)
    this.el = document.createElement('div');
    this.el.className = 'view';
    this.title = document.createElement('h3');
    this.box = document.createElement('div');
    this.box.className = 'canvas-box';
    this.canvas = document.createElement('canvas');
    this.canvas.dataset.run = runIndex;
    this.tip = document.createElement('div');
    this.tip.className = 'tip';
    this.tip.hidden = true;
    this.box.append(this.canvas, this.tip);
    this.el.append(this.title, this.box);
    container.append(this.el);
    this.canvas.addEventListener('click', (ev) => this.pick(ev));
    this.canvas.addEventListener('mousemove', (ev) => this.hover(ev));
    this.canvas.addEventListener('mouseleave', () => { this.tip.hidden = true; this.hovered = null; });
  }

  setup(hello) {
    this.hello = hello;
    this.movements = movementHeads(hello);
    const xy = hello.cell_xy;
    let w = 0, h = 0;
    for (let k = 0; k < xy.length; k += 2) { w = Math.max(w, xy[k] + 1); h = Math.max(h, xy[k + 1] + 1); }
    this.cellsW = w; this.cellsH = h;
    if (this.fitW) this.fit(this.fitW, this.fitH);
  }

  // size the canvas to fit maxW × maxH CSS pixels (maxH Infinity: the width decides)
  fit(maxW, maxH) {
    this.fitW = maxW; this.fitH = maxH;
    if (!this.hello) return;
    const px = Math.max(0.5, Math.min(maxW / this.cellsW, maxH / this.cellsH));
    if (px === this.px) return;
    this.px = px;
    const dpr = window.devicePixelRatio || 1;
    this.cssW = Math.floor(this.cellsW * px);
    this.cssH = Math.floor(this.cellsH * px);
    Object.assign(this.canvas.style, { width: `${this.cssW}px`, height: `${this.cssH}px` });
    this.canvas.width = Math.round(this.cssW * dpr);
    this.canvas.height = Math.round(this.cssH * dpr);
    this.dpr = dpr;
    // the roads once, into an offscreen canvas
    this.background = document.createElement('canvas');
    this.background.width = this.canvas.width;
    this.background.height = this.canvas.height;
    const g = this.background.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = '#fff';
    g.fillRect(0, 0, this.cssW, this.cssH);
    g.fillStyle = COLORS.road;
    const xy = this.hello.cell_xy;
    for (let k = 0; k < xy.length; k += 2) g.fillRect(xy[k] * px, xy[k + 1] * px, px + 0.3, px + 0.3);
    g.fillStyle = COLORS.box;
    for (const cells of this.hello.int_cells) {           // each junction's own cells (the grid's box: four)
      for (const c of cells) g.fillRect(xy[2 * c] * px, xy[2 * c + 1] * px, px + 0.3, px + 0.3);
    }
    if (this.lastFrame) this.draw(this.lastFrame);
  }

  draw(frame) {
    const hello = this.hello;
    const run = frame.runs[this.run];
    if (!hello || !run || !this.px) return;
    this.lastFrame = frame;
    const st = this.getState(this.run);
    const g = this.canvas.getContext('2d');
    const px = this.px, xy = hello.cell_xy;
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.drawImage(this.background, 0, 0);
    g.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    // vehicles, by class: squares on their cells
    for (let k = 0; k < run.veh_cell.length; k++) {
      const c = run.veh_cell[k];
      g.fillStyle = run.veh_cls[k] ? COLORS.slow : COLORS.fast;
      g.fillRect(xy[2 * c] * px, xy[2 * c + 1] * px, Math.max(px, 1), Math.max(px, 1));
    }
    // signal heads, one per movement, beside each approach's stop line (heads.js)
    this.heads = drawHeads(g, hello, run, this.movements, px);
    // each intersection's last decision, in its family's glyph, on the shared scale
    const fam = family(run.controller);
    this.family = fam;
    this.glyphs = [];
    for (let i = 0; i < hello.int_xy.length; i++) {
      const out = drawGlyph(g, { hello, run, i, px, fam, scale: st.scale, theta: st.theta, since: st.since });
      if (out) this.glyphs.push(out);
    }
    // the clicked intersection, ringed
    if (st.selected !== null && st.selected !== undefined) {
      const [cx, cy] = hello.int_xy[st.selected];
      g.strokeStyle = COLORS.pick;
      g.lineWidth = 2.5;
      const rr = Math.max(2.6 * px, 9);
      g.beginPath(); g.arc(cx * px, cy * px, rr, 0, 2 * Math.PI); g.stroke();
      const f = glyphFrame(hello, st.selected, px);
      if (f && fam !== 'none') g.strokeRect(f[0] - 1.5, f[1] - 1.5, f[2] + 3, f[3] + 3);
      g.lineWidth = 1;
    }
    if (this.hovered !== null && this.hovered !== undefined) this.showTip(this.hovered);
  }

  // the intersection under a mouse event: in its glyph frame, or within half a link of its centre
  at(ev) {
    if (!this.hello || !this.px) return null;
    const rect = this.canvas.getBoundingClientRect();
    const x = ev.clientX - rect.left, y = ev.clientY - rect.top;
    for (const gl of this.glyphs) {
      const [fx, fy, fw, fh] = gl.frame;
      if (x >= fx && x <= fx + fw && y >= fy && y <= fy + fh) return gl.i;
    }
    let best = null, bestD = Infinity;
    this.hello.int_xy.forEach(([cx, cy], i) => {
      const d = Math.hypot(cx - x / this.px, cy - y / this.px);
      if (d < bestD) { bestD = d; best = i; }
    });
    return bestD < this.hello.link_cells / 2 ? best : null;
  }

  pick(ev) {
    const i = this.at(ev);
    if (i !== null) this.onPick(i, this.run);
  }

  hover(ev) {
    const i = this.at(ev);
    this.hovered = i;
    if (i === null) { this.tip.hidden = true; return; }
    const rect = this.canvas.getBoundingClientRect();
    this.tipAt = [ev.clientX - rect.left, ev.clientY - rect.top];
    this.showTip(i);
  }

  showTip(i) {
    const run = this.lastFrame && this.lastFrame.runs[this.run];
    if (!run) return;
    this.tip.innerHTML = tipHtml(this.hello, run, i, this.getState(this.run).since, this.side);
    this.tip.hidden = false;
    const [x, y] = this.tipAt || [0, 0];
    const w = this.tip.offsetWidth, h = this.tip.offsetHeight;
    this.tip.style.left = `${Math.max(0, Math.min(x + 12, this.cssW - w))}px`;
    this.tip.style.top = `${Math.max(0, y + 14 + h > this.cssH ? y - h - 8 : y + 14)}px`;
  }
}

// the values of intersection i's last decision, for the hover tip
export function tipHtml(hello, run, i, since, side) {
  const fam = family(run.controller), info = FAMILY_INFO[fam], nA = hello.actions.length;
  const who = `${side ? `${side} · ` : ''}${run.controller}`;
  const head = `<b>intersection ${i}</b> · ${who}`;
  const t = run.dec_t[i];
  const stage = hello.actions[run.sig_action[i]];
  const held = run.sig_held_until ? run.sig_held_until[i] : -1;
  const now = run.sig_setup[i] > 0 ? `setting up ${stage} (all red)`
    : `serving ${stage}${held >= 0 ? `, minimum green until t = ${held} s (no switch before)` : ''}`;
  if (fam === 'none') return `${head}<br>fixed cycle: ${now}`;
  if (t < 0 || t < since) return `${head}<br>${now}; no decision by ${run.controller} yet`;
  const lines = hello.actions.map((name, a) => {
    const [v0, v1] = values(fam, run, nA, i, a);
    const v = fam === 'interval' ? (v0 === v1 ? fmtNum(v0) : `[${fmtNum(v0)}, ${fmtNum(v1)}]`) : fmtNum(v1);
    const win = run.dec_win[nA * i + a];
    const w = fam === 'interval' || fam === 'number' ? ` · T(${name}) = ${fmtNum(win)} s` : '';
    return `${info.column(name)} = ${v} ${info.unit}${w}${a === run.dec_chosen[i] ? ' ← chosen' : ''}`;
  });
  const unc = fam === 'interval' ? (run.dec_certain[i] ? ' (certain)' : ' (uncertain)') : '';
  return `${head}<br>${now}; decided at t = ${t} s${unc}<br>${lines.join('<br>')}`;
}

const PALETTE = ['#2563eb', '#dc2626'];

export class Charts {
  // average delay and queue lengths over simulated time, one line per simulation; `names()`
  // gives the series names now (they follow the running controllers), marks the changes
  constructor(delayEl, queueEl, n) {
    this.els = [delayEl, queueEl];
    this.n = n;
    this.t = [];
    this.delay = Array.from({ length: n }, () => []);
    this.halted = Array.from({ length: n }, () => []);
    this.queued = Array.from({ length: n }, () => []);
    this.marks = [];        // [{t, text}]: every what-if change
    this.names = Array.from({ length: n }, () => '');
    this.width = 300;
    this.height = 160;
  }

  labels() {
    return {
      delay: this.names.map((nm) => nm),
      queue: this.names.flatMap((nm) => [`${nm} halted`, `${nm} entry queues`]),
    };
  }

  // (re)build both plots: at start, when a series' name changes, when the size changes
  build() {
    const markPlugin = {
      hooks: {
        draw: (u) => {
          const g = u.ctx;
          g.save();
          for (const m of this.marks) {
            const x = Math.round(u.valToPos(m.t, 'x', true));
            if (!(x >= u.bbox.left && x <= u.bbox.left + u.bbox.width)) continue;
            g.strokeStyle = '#0f172a';
            g.setLineDash([4, 3]);
            g.lineWidth = 1;
            g.beginPath(); g.moveTo(x, u.bbox.top); g.lineTo(x, u.bbox.top + u.bbox.height); g.stroke();
            g.setLineDash([]);
            g.fillStyle = '#0f172a';
            g.font = `${Math.round(10 * devicePixelRatio)}px system-ui, sans-serif`;
            g.fillText(m.text, x + 3, u.bbox.top + 11 * devicePixelRatio);
          }
          g.restore();
        },
      },
    };
    const common = (title) => ({ title, width: this.width, height: this.height, plugins: [markPlugin],
      scales: { x: { time: false } }, axes: [{ label: 't (s)', size: 34, labelSize: 14 }, { size: 46 }],
      legend: { live: true } });
    const lab = this.labels();
    for (const el of this.els) el.innerHTML = '';
    this.delayPlot = new uPlot({ ...common('average delay per vehicle (s)'),
      series: [{ label: 't (s)' }, ...lab.delay.map((label, k) => ({ label, stroke: PALETTE[k], width: 1.5 }))] },
    [this.t, ...this.delay], this.els[0]);
    this.queuePlot = new uPlot({ ...common('queues (vehicles)'),
      series: [{ label: 't (s)' }, ...lab.queue.map((label, j) => ({ label, stroke: PALETTE[j >> 1], width: 1.5,
        dash: j & 1 ? [5, 4] : undefined }))] },
    [this.t, ...this.halted.flatMap((h, k) => [h, this.queued[k]])], this.els[1]);
  }

  setNames(names) {
    if (names.join('\n') === this.names.join('\n')) return;
    this.names = names.slice();
    this.build();
  }

  resize(width, height) {
    width = Math.max(200, Math.floor(width));
    if (width === this.width && height === this.height && this.delayPlot) return;
    this.width = width; this.height = height;
    this.build();
  }

  mark(t, text) {
    this.marks.push({ t, text });
    this.delayPlot?.redraw(false);
    this.queuePlot?.redraw(false);
  }

  add(frame) {
    if (this.t.length && frame.t <= this.t[this.t.length - 1]) return;
    this.t.push(frame.t);
    frame.runs.forEach((run, k) => {
      this.delay[k].push(run.measures.avg_delay_s);
      this.halted[k].push(run.measures.halted_vehicles);
      this.queued[k].push(run.measures.vehicles_in_entry_queues);
    });
    if (this.t.length > 3000) for (const arr of [this.t, ...this.delay, ...this.halted, ...this.queued]) arr.shift();
    this.delayPlot.setData([this.t, ...this.delay]);
    this.queuePlot.setData([this.t, ...this.halted.flatMap((h, k) => [h, this.queued[k]])]);
  }
}
