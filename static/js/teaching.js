// Teaching mode: one intersection stepped through the paper's Fig. 1 (a red approach predicted
// by the interval model, second by second, under both endpoint velocities V_max = 1 and 2) and
// Fig. 2 (Algorithm 2's comparisons, one at a time, then its choice). Every position, velocity,
// count and comparison comes from the model through /api/teaching (core.interval's kernels);
// this page only draws and explains them.
import { api } from './api.js';
import { COLORS } from './live.js';

const CELLS = 14;
const fmt = (c) => `[${c[0]}, ${c[1]}]`;
const list = (xs) => xs.join(', ');

function lane(g, step, stop, y, px, label, x0) {
  g.fillStyle = '#1f2937'; g.font = '12px system-ui';
  g.fillText(label, 4, y + px / 2 + 4);
  for (let k = 0; k < CELLS; k++) { g.fillStyle = '#e5e7eb'; g.fillRect(x0 + k * px, y, px - 2, px - 2); }
  g.fillStyle = COLORS.red; g.fillRect(x0 + stop * px - 3, y - 6, 3, px + 8);
  step.cells.forEach((c, k) => {
    const standing = step.velocity[k] === 0;
    g.fillStyle = COLORS.fast;
    g.fillRect(x0 + c * px + 3, y + 3, px - 8, px - 8);
    if (standing) { g.strokeStyle = COLORS.red; g.lineWidth = 3; g.strokeRect(x0 + c * px + 2, y + 2, px - 6, px - 6); g.lineWidth = 1; }
    g.fillStyle = standing ? COLORS.red : '#1f2937'; g.font = `${px < 30 ? 10 : 11}px system-ui`;
    g.fillText(px < 30 ? `${step.velocity[k]}` : `v=${step.velocity[k]}`, x0 + c * px + 2, y - 3);
  });
  g.fillStyle = '#475569'; g.font = '10px system-ui';
  for (let k = 0; k < CELLS; k++) g.fillText(k, x0 + k * px + px / 3, y + px + 10);
}

function bars(g, costs, { current, chosen, pair = [] }, x0, y0, h, step = 90) {
  const top = Math.max(...costs.map((c) => c[1]));
  costs.forEach(([lo, hi], a) => {
    const x = x0 + a * step;
    g.strokeStyle = pair.includes(a + 1) ? '#1f2937' : '#cbd5e1';
    g.lineWidth = pair.includes(a + 1) ? 2 : 1;
    g.strokeRect(x, y0 - h, 24, h);
    g.lineWidth = 1;
    g.fillStyle = a + 1 === chosen ? COLORS.chosen : COLORS.bar;
    g.fillRect(x, y0 - (hi / top) * h, 24, ((hi - lo) / top) * h);
    g.fillStyle = '#1f2937'; g.font = '12px system-ui';
    g.fillText(`${a + 1}${a + 1 === current ? ' (current)' : ''}`, x, y0 + 14);
    g.fillText(fmt([lo, hi]), x, y0 - (hi / top) * h - 4);
  });
}

// why a vehicle stands: the red stop line right ahead, or the vehicle in the next cell
function standingWhy(step, stop) {
  const out = [];
  step.cells.forEach((c, k) => {
    if (step.velocity[k] !== 0) return;
    out.push(c === stop - 1 ? `cell ${c} (at the red stop line)` : `cell ${c} (behind the vehicle in cell ${c + 1})`);
  });
  return out;
}

function fig1Steps(f) {
  const [lo, hi] = f.endpoints;   // V_max = 1 and 2
  const H = f.horizon;
  return lo.steps.map((s1, t) => {
    const s2 = hi.steps[t];
    const part = (e, s) => {
      const why = standingWhy(s, f.stop_cell);
      return `with V_max = ${e.vmax} the vehicles in cells ${list(s.cells)} get v = ${list(s.velocity)}` +
        (why.length ? `, so ${why.length} stand${why.length === 1 ? 's' : ''} still: ${list(why)}` : ', none stands still');
    };
    let text = `t = ${t}: ${part(lo, s1)}; ${part(hi, s2)}. Zero-velocity counts so far: ${s1.total} and ${s2.total}.`;
    if (t === 0) {
      text = `The signal stays red: cell ${f.stop_cell} is the first cell no vehicle may enter. The agent sees the vehicles ` +
        `in cells ${list(f.cells)} but not their speed classes, so it runs the cellular automaton twice, with every vehicle's ` +
        `V_max = ${lo.vmax} and with V_max = ${hi.vmax}, for t = 0 … ${H}, counting the vehicles at v = 0. ` + text;
    }
    if (t === H) {
      text += ` The counts are the bounds of the cost interval: C = ${fmt(f.cost)} vehicle-seconds of stopping` +
        (f.label === 'b' ? '. It overlaps the first arrangement\'s, so neither is certainly cheaper — the uncertainty Algorithm 2 respects.'
          : ', whatever the real speeds turn out to be.');
    }
    return { title: `Fig. 1 (${f.label}): vehicles in cells ${list(f.cells)}, t = ${t} of ${H}`, fig1: f, t,
      counts: [s1.total, s2.total], final: t === H, text };
  });
}

function fig2Steps(s) {
  const C = (a) => s.costs[a - 1];
  const head = `Fig. 2 (${s.label}): Algorithm 2 with action ${s.current} running`;
  const steps = [{ title: head, fig2: s, view: { current: s.current },
    text: `Action ${s.current} is running. The agent's model gives each action a cost interval: ` +
      `${s.costs.map((c, a) => `C(${a + 1}) = ${fmt(c)}`).join(', ')}. Algorithm 2 leaves action ${s.current} only for ` +
      'one that is certainly cheaper; it compares them one at a time.' }];
  let candidate = s.current;
  for (const c of s.trace) {
    const [a, b] = [C(c.action), C(c.against)];
    let text;
    if (c.kind === 'certainly') {
      text = `Is action ${c.action} certainly cheaper than action ${c.against}? ${fmt(a)} < ${fmt(b)} needs ${a[1]} < ${b[0]}: ` +
        (c.result ? `yes, so action ${c.action} becomes the candidate.`
          : `no. ${c.possibly ? `It is possibly cheaper (${a[0]} ≤ ${b[0]} and ${a[1]} ≤ ${b[1]}), but that is a guess, and Algorithm 2 does not switch on a guess.`
            : 'It is not even possibly cheaper.'}`);
      if (c.result) candidate = c.action;
    } else {
      text = `Action ${c.action} against the candidate ${c.against}: is it possibly cheaper? ${a[0]} ≤ ${b[0]} and ${a[1]} ≤ ${b[1]} ` +
        (c.result ? `holds, so action ${c.action} becomes the candidate.` : `does not hold; the candidate stays ${c.against}.`);
      if (c.result) candidate = c.action;
    }
    steps.push({ title: `${head}: action ${c.action} vs ${c.against}`, fig2: s,
      view: { current: s.current, pair: [c.action, c.against], candidate }, text });
  }
  const keep = s.chosen === s.current;
  const choice = keep ? `keep action ${s.current}` : `switch to action ${s.chosen}`;
  const certainty = s.certain ? 'The choice is certain: its interval is below every other one.'
    : `The choice is uncertain: ${keep ? `action ${s.current}` : `action ${s.chosen}`} is not certainly cheaper than every other action` +
      (s.possibly_below && s.possibly_below.length ? ` (only possibly cheaper than action ${list(s.possibly_below)}).` : '.');
  steps.push({ title: `${head}: the choice`, fig2: s, view: { current: s.current, chosen: s.chosen }, choice,
    text: (keep ? `No action is certainly cheaper than action ${s.current}, so the agent keeps action ${s.current}: it never switches on a guess. `
      : `Action ${s.chosen} is certainly cheaper than action ${s.current}, so the agent switches to action ${s.chosen}. `) + certainty });
  return steps;
}

export class Teaching {
  constructor(el) {
    this.el = el;
    this.index = 0;
    this.steps = [];
    document.getElementById('btn-teach-next').addEventListener('click', () => this.go(1));
    document.getElementById('btn-teach-prev').addEventListener('click', () => this.go(-1));
  }

  async load() {
    const data = await api('GET', '/api/teaching');
    this.steps = [...data.fig1.flatMap(fig1Steps), ...data.fig2.flatMap(fig2Steps)];
    this.go(0);
    return this;
  }

  go(delta) {
    this.index = Math.max(0, Math.min(this.steps.length - 1, this.index + delta));
    const s = this.steps[this.index];
    document.getElementById('btn-teach-prev').disabled = this.index === 0;
    document.getElementById('btn-teach-next').disabled = this.index === this.steps.length - 1;
    let extra = '';
    if (s.fig1) {
      extra = `<p class="counts">zero-velocity counts (V_max = 1, V_max = 2): <b id="teach-counts">(${s.counts.join(', ')})</b>` +
        `${s.final ? ` → C = ${fmt(s.fig1.cost)}` : ''}</p>`;
    } else if (s.choice) {
      extra = `<p class="counts">choice: <b id="teach-choice">${s.choice}</b></p>`;
    }
    this.el.innerHTML = `<h3>${this.index + 1} / ${this.steps.length}: ${s.title}</h3><canvas></canvas>` +
      `${extra}<p class="explain">${s.text}</p>`;
    // the drawing fits the page's width (down to a phone's): the whole lane, stop line included
    const canvas = this.el.querySelector('canvas');
    const W = Math.max(280, Math.min(720, this.el.clientWidth - 4)), H = 190, dpr = window.devicePixelRatio || 1;
    Object.assign(canvas.style, { width: `${W}px`, height: `${H}px` });
    canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr);
    const g = canvas.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    if (s.fig1) {
      const [e1, e2] = s.fig1.endpoints;
      const x0 = W < 500 ? 70 : 90, px = Math.min(40, Math.floor((W - x0 - 4) / CELLS));
      lane(g, e1.steps[s.t], s.fig1.stop_cell, 30, px, `V_max = ${e1.vmax}`, x0);
      lane(g, e2.steps[s.t], s.fig1.stop_cell, 120, px, `V_max = ${e2.vmax}`, x0);
    } else {
      const step = Math.min(90, Math.floor((W - 60) / s.fig2.costs.length));
      bars(g, s.fig2.costs, s.view, 20, 160, 120, step);
      if (s.view.candidate) {
        g.fillStyle = '#1f2937'; g.font = '13px system-ui';
        g.fillText(`candidate: action ${s.view.candidate}`, Math.min(340, W - 150), 16);
      }
    }
  }
}
