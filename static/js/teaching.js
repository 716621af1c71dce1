// Teaching mode: one intersection stepped through the paper's Fig. 1 (cost intervals of a red
// approach from the interval model) and Fig. 2 (Algorithm 2). Every number comes from the
// model through /api/teaching; this page only explains them.
import { api } from './api.js';
import { COLORS } from './live.js';

function lane(g, cells, stop, y, px) {
  for (let k = 0; k < 14; k++) { g.fillStyle = '#e5e7eb'; g.fillRect(20 + k * px, y, px - 2, px - 2); }
  g.fillStyle = COLORS.red; g.fillRect(20 + stop * px - 3, y - 6, 3, px + 8);
  for (const c of cells) { g.fillStyle = COLORS.fast; g.fillRect(20 + c * px + 3, y + 3, px - 8, px - 8); }
  g.fillStyle = '#475569'; g.font = '11px system-ui';
  for (let k = 0; k < 14; k += 1) g.fillText(k, 20 + k * px + px / 3, y + px + 10);
}

function bars(g, costs, chosen, current, x0, y0, h) {
  const top = Math.max(...costs.map((c) => c[1]));
  costs.forEach(([lo, hi], a) => {
    const x = x0 + a * 60;
    g.strokeStyle = '#cbd5e1'; g.strokeRect(x, y0 - h, 24, h);
    g.fillStyle = a + 1 === chosen ? COLORS.chosen : COLORS.bar;
    g.fillRect(x, y0 - (hi / top) * h, 24, ((hi - lo) / top) * h);
    g.fillStyle = '#1f2937'; g.font = '12px system-ui';
    g.fillText(`${a + 1}${a + 1 === current ? ' (current)' : ''}`, x, y0 + 14);
    g.fillText(`[${lo}, ${hi}]`, x, y0 - (hi / top) * h - 4);
  });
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
    const [a, b] = data.fig1;
    this.steps = [
      { title: 'Fig. 1 (a): predicting one red approach', fig1: a,
        text: `The signal is red: cell ${a.stop_cell} is the first cell no vehicle may enter. The agent knows each vehicle's position ` +
          `but not its speed class, so it simulates every vehicle twice, with v_max = ${a.vmax[0]} and v_max = ${a.vmax[1]}, ` +
          `for ${a.horizon} s and counts the (vehicle, second) pairs at standstill. Vehicles in cells ${a.cells.join(', ')} give the cost interval ` +
          `[${a.cost[0]}, ${a.cost[1]}] vehicle-seconds of stopping.` },
      { title: 'Fig. 1 (b): the same approach, another arrangement', fig1: b,
        text: `Vehicles in cells ${b.cells.join(', ')}: the model gives [${b.cost[0]}, ${b.cost[1]}]. The two intervals overlap, ` +
          'so neither arrangement is certainly cheaper to keep waiting — that uncertainty is what Algorithm 2 respects.' },
      ...data.fig2.map((s) => ({ title: `Fig. 2 (${s.label}): Algorithm 2 with action ${s.current} running`, fig2: s,
        text: s.chosen === s.current
          ? `No candidate is certainly cheaper than action ${s.current} (every interval overlaps its cost [${s.costs[0].join(', ')}]), ` +
            `so the agent keeps action ${s.current}: it never switches on a guess.`
          : `Action ${s.chosen} is certainly cheaper than action ${s.current} (its upper bound ${s.costs[s.chosen - 1][1]} is below ` +
            `${s.costs[0][0]}), and possibly cheaper than action ${(s.possibly_below || []).join(', ')} as well, so the agent ` +
            `switches to action ${s.chosen}; the choice is ${s.certain ? 'certain' : 'uncertain (not certainly below every other)'}.` })),
    ];
    this.go(0);
    return this;
  }

  go(delta) {
    this.index = Math.max(0, Math.min(this.steps.length - 1, this.index + delta));
    const s = this.steps[this.index];
    this.el.innerHTML = `<h3>${this.index + 1} / ${this.steps.length}: ${s.title}</h3><canvas width="640" height="170"></canvas>` +
      `<p class="explain">${s.text}</p>`;
    const g = this.el.querySelector('canvas').getContext('2d');
    if (s.fig1) {
      lane(g, s.fig1.cells, s.fig1.stop_cell, 40, 40);
      g.fillStyle = '#1f2937'; g.font = '13px system-ui';
      g.fillText(`C = [${s.fig1.cost[0]}, ${s.fig1.cost[1]}]  (horizon ${s.fig1.horizon} s, V_max = [${s.fig1.vmax.join(', ')}])`, 20, 120);
    } else {
      bars(g, s.fig2.costs, s.fig2.chosen, s.fig2.current, 40, 140, 110);
      g.fillStyle = '#1f2937'; g.font = '13px system-ui';
      g.fillText(`chosen: action ${s.fig2.chosen}`, 260, 60);
    }
  }
}
