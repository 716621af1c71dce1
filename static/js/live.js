// The live view: a WebSocket client of /api/live/{id}, a top-down canvas per simulation
// (vehicles by class, signal heads by state, each intersection's cost intervals as bars) and
// the charts of average delay and queues over time.
import uPlot from '../vendor/uPlot.esm.js';
import { apiToken, decode, wsUrl } from './api.js';

export const COLORS = { fast: '#2563eb', slow: '#d97706', green: '#16a34a', setup: '#f59e0b', red: '#dc2626',
  road: '#e5e7eb', box: '#cbd5e1', bar: '#64748b', chosen: '#16a34a', uncertain: '#f59e0b' };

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
  // one canvas for run `runIndex` of a session
  constructor(container, client, runIndex, onPick) {
    this.client = client;
    this.run = runIndex;
    this.onPick = onPick;
    this.el = document.createElement('div');
    this.el.className = 'view';
    this.title = document.createElement('h3');
    this.canvas = document.createElement('canvas');
    this.canvas.dataset.run = runIndex;
    this.measures = document.createElement('div');
    this.measures.className = 'measures';
    this.legend = document.createElement('div');
    this.legend.className = 'measures legend';
    this.el.append(this.title, this.canvas, this.measures, this.legend);
    container.append(this.el);
    this.canvas.addEventListener('click', (ev) => this.pick(ev));
  }

  setup(hello) {
    this.legend.innerHTML = `<span><i style="background:${COLORS.fast}"></i>fast</span><span><i style="background:${COLORS.slow}"></i>slow</span>` +
      `<span><i style="background:${COLORS.green}"></i>green</span><span><i style="background:${COLORS.setup}"></i>setup</span>` +
      `<span><i style="background:${COLORS.red}"></i>red</span><span>bars: cost interval per action (${hello.actions.join(', ')}); ` +
      `<b style="color:${COLORS.chosen}">▲</b> chosen, <b style="color:${COLORS.uncertain}">?</b> uncertain</span>`;
    const xy = hello.cell_xy;
    let w = 0, h = 0;
    for (let k = 0; k < xy.length; k += 2) { w = Math.max(w, xy[k] + 1); h = Math.max(h, xy[k + 1] + 1); }
    this.cellsW = w; this.cellsH = h;
    const px = Math.max(1, Math.floor(Math.min(900 / w, 900 / h) * 4) / 4);
    this.px = px;
    this.canvas.width = Math.ceil(w * px);
    this.canvas.height = Math.ceil(h * px);
    // the roads once, into an offscreen canvas
    this.background = document.createElement('canvas');
    this.background.width = this.canvas.width;
    this.background.height = this.canvas.height;
    const g = this.background.getContext('2d');
    g.fillStyle = '#fff';
    g.fillRect(0, 0, w * px, h * px);
    g.fillStyle = COLORS.road;
    for (let k = 0; k < xy.length; k += 2) g.fillRect(xy[k] * px, xy[k + 1] * px, px, px);
    g.fillStyle = COLORS.box;
    for (const [cx, cy] of hello.int_xy) g.fillRect((cx - 1) * px, (cy - 1) * px, 2 * px, 2 * px);
    this.hello = hello;
  }

  draw(frame) {
    const hello = this.hello;
    const run = frame.runs[this.run];
    if (!hello || !run) return;
    const g = this.canvas.getContext('2d');
    const px = this.px, xy = hello.cell_xy;
    g.drawImage(this.background, 0, 0);
    // vehicles, by class
    for (let k = 0; k < run.veh_cell.length; k++) {
      const c = run.veh_cell[k];
      g.fillStyle = run.veh_cls[k] ? COLORS.slow : COLORS.fast;
      g.fillRect(xy[2 * c] * px, xy[2 * c + 1] * px, px, px);
    }
    // signal heads: one per approach, just before the stop line
    const head = Math.max(px * 1.2, 3);
    for (let a = 0; a < hello.appr_cell.length; a++) {
      const i = a >> 2, c = hello.appr_cell[a];
      const state = run.sig_setup[i] > 0 ? 'setup' : (run.sig_action[i] === hello.appr_axis[a] ? 'green' : 'red');
      g.fillStyle = COLORS[state];
      g.fillRect(xy[2 * c] * px + px / 2 - head / 2, xy[2 * c + 1] * px + px / 2 - head / 2, head, head);
    }
    // cost intervals above each intersection: one bar per action, scaled to that intersection
    const barH = Math.max(14, Math.min(40, 14 * px)), barW = Math.max(3, Math.min(10, 3 * px));
    g.font = `${Math.max(9, Math.min(13, 4 * px))}px system-ui`;
    const nA = hello.actions.length;   // dec_lo, dec_hi: [intersection × action]
    for (let i = 0; i < hello.int_xy.length; i++) {
      if (run.dec_t[i] < 0) continue;
      const [cx, cy] = hello.int_xy[i];
      const x0 = cx * px + 2 * px, y0 = cy * px - 2 * px;
      let top = 0;
      for (let a = 0; a < nA; a++) { const hi = run.dec_hi[nA * i + a]; if (Number.isFinite(hi)) top = Math.max(top, hi); }
      for (let a = 0; a < nA; a++) {
        const lo = run.dec_lo[nA * i + a], hi = run.dec_hi[nA * i + a];
        const x = x0 + a * (barW + 2);
        g.strokeStyle = '#cbd5e1';
        g.strokeRect(x, y0 - barH, barW, barH);
        if (!Number.isFinite(lo) || !Number.isFinite(hi)) continue;
        const s = top > 0 ? barH / top : 0;
        const yLo = y0 - lo * s, yHi = y0 - hi * s;
        g.fillStyle = run.dec_chosen[i] === a ? COLORS.chosen : COLORS.bar;
        g.fillRect(x, yHi, barW, Math.max(2, yLo - yHi));
      }
      // the chosen action marked below its bar; uncertain decisions flagged
      const xc = x0 + run.dec_chosen[i] * (barW + 2) + barW / 2;
      g.fillStyle = COLORS.chosen;
      g.beginPath(); g.moveTo(xc, y0 + 1); g.lineTo(xc - 3, y0 + 6); g.lineTo(xc + 3, y0 + 6); g.fill();
      if (!run.dec_certain[i]) { g.fillStyle = COLORS.uncertain; g.fillText('?', x0 + nA * (barW + 2) + 1, y0 - barH / 2); }
    }
    const m = run.measures;
    this.title.textContent = `${run.controller} · ${run.detection} · q ${run.q} veh/h · f ${run.slow_fraction}`;
    this.measures.textContent = `t ${frame.t} s · vehicles ${m.vehicles_in_network} (+${m.vehicles_in_entry_queues} queued) · ` +
      `halted ${m.halted_vehicles} · avg delay ${m.avg_delay_s ?? '–'} s · switches ${m.switches} · ` +
      `uncertain ${m.uncertain_decision_share === null ? '–' : (100 * m.uncertain_decision_share).toFixed(1) + ' %'}` +
      (m.gridlock_s === null || m.gridlock_s === undefined ? '' : ` · ⚠ gridlock since ${m.gridlock_s} s`);
  }

  pick(ev) {
    if (!this.hello) return;
    const rect = this.canvas.getBoundingClientRect();
    const x = (ev.clientX - rect.left) * (this.canvas.width / rect.width) / this.px;
    const y = (ev.clientY - rect.top) * (this.canvas.height / rect.height) / this.px;
    let best = -1, bestD = Infinity;
    this.hello.int_xy.forEach(([cx, cy], i) => {
      const d = Math.hypot(cx - x, cy - y);
      if (d < bestD) { bestD = d; best = i; }
    });
    if (best >= 0 && bestD < this.hello.link_cells / 2) this.onPick(best, this.run);
  }
}

export class Charts {
  // average delay and queue lengths over simulated time, one line per simulation
  constructor(delayEl, queueEl, names) {
    const width = Math.max(300, delayEl.clientWidth || 400);
    const palette = ['#2563eb', '#dc2626'];
    this.t = [];
    this.delay = names.map(() => []);
    this.halted = names.map(() => []);
    this.queued = names.map(() => []);
    delayEl.innerHTML = '';
    queueEl.innerHTML = '';
    this.delayPlot = new uPlot({ title: 'average delay per vehicle (s)', width, height: 200, scales: { x: { time: false } },
      series: [{ label: 't (s)' }, ...names.map((n, k) => ({ label: n, stroke: palette[k] }))] },
    [this.t, ...this.delay], delayEl);
    this.queuePlot = new uPlot({ title: 'queues (vehicles)', width, height: 200, scales: { x: { time: false } },
      series: [{ label: 't (s)' },
        ...names.flatMap((n, k) => [{ label: `${n} halted`, stroke: palette[k] },
          { label: `${n} entry queues`, stroke: palette[k], dash: [4, 4] }])] },
    [this.t, ...this.halted.flatMap((h, k) => [h, this.queued[k]])], queueEl);
  }

  add(frame) {
    if (this.t.length && frame.t <= this.t[this.t.length - 1]) return;
    this.t.push(frame.t);
    frame.runs.forEach((run, k) => {
      this.delay[k].push(run.measures.avg_delay_s);
      this.halted[k].push(run.measures.halted_vehicles);
      this.queued[k].push(run.measures.vehicles_in_entry_queues);
    });
    if (this.t.length > 2000) for (const arr of [this.t, ...this.delay, ...this.halted, ...this.queued]) arr.shift();
    this.delayPlot.setData([this.t, ...this.delay]);
    this.queuePlot.setData([this.t, ...this.halted.flatMap((h, k) => [h, this.queued[k]])]);
  }
}

// a record's number as the table shows it (the rows carry the float32 values as recorded)
const num = (x) => (x === null ? '–' : `${+x.toFixed(3)}`);

export function historyTable(msg, actions) {
  const rows = msg.rows.slice().reverse().map((r) => {
    const cost = actions.map((a) => { const [lo, hi] = r.cost[a]; return lo === null ? '–' : (lo === hi ? num(lo) : `[${num(lo)}, ${num(hi)}]`); });
    const win = actions.map((a) => num(r.window[a]));
    return `<tr><td>${r.t}</td><td>${r.current}</td>${cost.map((c) => `<td>${c}</td>`).join('')}` +
      `${win.map((c) => `<td>${c}</td>`).join('')}<td>${r.chosen}</td>` +
      `<td class="${r.certain ? '' : 'uncertain'}">${r.certain ? 'certain' : 'uncertain'}</td></tr>`;
  }).join('');
  return `<h3>Intersection ${msg.intersection} (simulation ${msg.run + 1}): last ${msg.rows.length} decisions</h3>` +
    `<table><thead><tr><th>t (s)</th><th>current</th>${actions.map((a) => `<th>C(${a})</th>`).join('')}` +
    `${actions.map((a) => `<th>T(${a})</th>`).join('')}<th>chosen</th><th></th></tr></thead><tbody>${rows}</tbody></table>`;
}
