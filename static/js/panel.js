// The live page's side panel: the measures of each side, the legends, the clicked intersection's
// decisions (live, "as of t"), the entry-queue note and the finished run's summary.
import { COLORS, family, FAMILY_INFO, fmtNum, legendText } from './glyphs.js';

const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);
const int = (x) => (x === null || x === undefined ? '–' : Number(x).toLocaleString('en-US').replace(/,/g, ' '));
const pct = (x) => (x === null || x === undefined ? '–' : `${(100 * x).toFixed(1)} %`);

export const HELP = {
  avg_delay_s: 'average delay per vehicle generated so far: time in the system − the free-flow time of the distance covered, '
    + 'at the class\'s mean free-flow speed (1.8 cells/s fast, 1.2 slow). A vehicle that happens not to slow down at random '
    + 'is ahead of that mean schedule, so in the first seconds, before the signals have stopped anyone, the average can dip '
    + 'slightly below 0 s; it is shown as it is.',
  avg_stopped_s: 'average time at velocity 0 per vehicle generated so far',
  vehicles: 'vehicles in the network; in brackets those waiting at the entries to get in',
  halted_vehicles: 'vehicles in the network at velocity 0 now',
  generated: 'vehicles generated so far / left the network',
  switches: 'signal switches so far, all intersections',
  uncertain: 'the share of decisions an interval agent took without being certain (its interval overlapped another); '
    + 'only the interval controllers soc2, socm and soc2m can be uncertain. The service counts the whole run, so after a '
    + 'controller change the share includes the previous controller\'s decisions.',
  gridlock: 'the first second after which no vehicle moved for 300 s while vehicles were in the network',
};

// the measures of every side, one column per side
export function measuresHtml(frame, names, since) {
  const runs = frame.runs;
  const head = runs.length > 1 ? `<tr><th></th>${names.map((n) => `<th>${esc(n)}</th>`).join('')}</tr>` : '';
  const row = (label, help, cells) => `<tr><th title="${esc(help)}">${label} <span class="help">?</span></th>${cells.map((c) => `<td>${c}</td>`).join('')}</tr>`;
  const cells = (fn) => runs.map((r, k) => fn(r.measures, r, k));
  const delay = (m) => {
    if (m.avg_delay_s === null) return '–';
    const neg = m.avg_delay_s < 0 ? ' <span class="note" title="' + esc(HELP.avg_delay_s) + '">(ahead of schedule)</span>' : '';
    return `${fmtNum(m.avg_delay_s)} s${neg}`;
  };
  const unc = (m, r, k) => {
    if (family(r.controller) !== 'interval') return `<span class="note">– (${esc(r.controller)} is never uncertain)</span>`;
    const s = since[k];
    return pct(m.uncertain_decision_share) + (s > 0 ? ` <span class="note">(whole run, incl. before t = ${s} s)</span>` : '');
  };
  const rows = [
    row('avg delay', HELP.avg_delay_s, cells(delay)),
    row('avg stopped', HELP.avg_stopped_s, cells((m) => (m.avg_stopped_s === null ? '–' : `${fmtNum(m.avg_stopped_s)} s`))),
    row('vehicles', HELP.vehicles, cells((m) => `${int(m.vehicles_in_network)} (+${int(m.vehicles_in_entry_queues)} waiting)`)),
    row('halted', HELP.halted_vehicles, cells((m) => int(m.halted_vehicles))),
    row('generated / left', HELP.generated, cells((m) => `${int(m.vehicles_generated)} / ${int(m.vehicles_completed)}`)),
    row('switches', HELP.switches, cells((m) => int(m.switches))),
    row('uncertain', HELP.uncertain, cells(unc)),
  ];
  if (runs.some((r) => r.measures.gridlock_s !== null && r.measures.gridlock_s !== undefined)) {
    rows.push(row('gridlock', HELP.gridlock, cells((m) => (m.gridlock_s === null ? 'none' : `<b class="bad">since ${m.gridlock_s} s</b>`))));
  }
  return `<table class="kv">${head}<tbody>${rows.join('')}</tbody></table>`;
}

export function colourLegend() {
  const sw = (c, t, cls = '') => `<span><i class="${cls}" style="background:${c}"></i>${t}</span>`;
  return `<div class="swatches">${sw(COLORS.fast, 'fast vehicle')}${sw(COLORS.slow, 'slow vehicle')}` +
    `${sw(COLORS.green, 'signal green', 'disc')}${sw(COLORS.setup, 'setup (all red)', 'disc')}${sw(COLORS.red, 'red', 'disc')}` +
    `<span><i class="ring"></i>clicked</span>` +
    '<span class="heads-legend" title="a signal head per movement beside each stop line, from the road outwards: left turn, ' +
    'straight, right turn; green when the current stage shows that movement green">heads: left · straight · right</span></div>';
}

// the glyph legends of the running controllers (one per family in use)
export function legendsHtml(runs, names, scales, thetas) {
  const seen = new Map();
  runs.forEach((r, k) => {
    const fam = family(r.controller);
    const key = `${fam}`;
    if (!seen.has(key)) seen.set(key, { fam, who: [], theta: thetas[k] });
    seen.get(key).who.push(names[k]);
  });
  const parts = [...seen.values()].map(({ fam, who, theta }) =>
    `<p class="glyph-legend" data-family="${fam}"><b>${who.map(esc).join(', ')}</b> — ${legendText(fam, scales.get(fam), theta)}</p>`);
  return colourLegend() + parts.join('');
}

// the clicked intersection's decisions (newest first) since its side's last controller change
export function historyHtml(msg, ctx) {
  const { actions, controller, side, since, asOf } = ctx;
  const fam = family(controller), info = FAMILY_INFO[fam];
  const rows = msg.rows.filter((r) => r.t >= since).reverse();
  const hidden = msg.rows.length - rows.length;
  const showCost = fam !== 'none';
  const showWin = fam === 'interval' || fam === 'number';
  const cost = (r, a) => {
    const [lo, hi] = r.cost[a];
    if (lo === null) return '–';
    if (fam === 'pressure' || fam === 'counter') return fmtNum(-hi);
    return lo === hi ? fmtNum(lo) : `[${fmtNum(lo)}, ${fmtNum(hi)}]`;
  };
  const span = 1 + (showCost ? actions.length : 0) + (showWin ? actions.length : 0) + (fam === 'interval' ? 1 : 0);
  const heldRow = (r) => `<tr class="held"><td>${r.t}</td><td>${r.current}</td>` +
    `<td colspan="${span}">minimum green until t = ${r.held_until} s: no switch before, no decision</td></tr>`;
  const refused = (r) => (r.held_until !== null && r.held_until !== undefined && r.chosen !== r.current
    ? ` <span class="hint" title="the signal refuses any switch until the minimum green has passed">(refused: minimum green until t = ${r.held_until} s)</span>` : '');
  const body = rows.map((r) => (r.chosen === null ? heldRow(r) : `<tr><td>${r.t}</td><td>${r.current}</td>` +
    (showCost ? actions.map((a) => `<td>${cost(r, a)}</td>`).join('') : '') +
    (showWin ? actions.map((a) => `<td>${fmtNum(r.window[a])}</td>`).join('') : '') +
    `<td class="${r.chosen !== r.current ? 'switch' : ''}">${r.chosen}${refused(r)}</td>` +
    (fam === 'interval' ? `<td class="${r.certain ? '' : 'uncertain'}">${r.certain ? 'certain' : 'uncertain'}</td>` : '') +
    '</tr>')).join('');
  const unit = info.unit ? ` (${info.unit})` : '';
  const head = '<tr><th>t (s)</th><th title="the action running before the decision">current</th>' +
    (showCost ? actions.map((a) => `<th title="${esc(info.help)}">${info.column(a)}${unit}</th>`).join('') : '') +
    (showWin ? actions.map((a) => `<th title="time window T(α) of the action, seconds">T(${a}) (s)</th>`).join('') : '') +
    '<th title="the action chosen (highlighted when it is a switch)">chosen</th>' +
    (fam === 'interval' ? '<th title="certain: the chosen interval is below every other one">decision</th>' : '') + '</tr>';
  const who = `${side ? `${side} · ` : ''}${controller}`;
  const note = hidden > 0 ? `<p class="hint">${hidden} earlier decisions, by the controller before t = ${since} s, are not shown.</p>` : '';
  const empty = rows.length ? '' : `<p class="hint">No decision by ${esc(controller)} yet${fam === 'none' ? ' (a fixed cycle only follows its plan)' : ''}.</p>`;
  return `<h3>Intersection ${msg.intersection} · ${esc(who)} <span class="asof">as of t = ${asOf} s</span>` +
    `<button type="button" class="close" id="btn-history-close" title="close">×</button></h3>` +
    `<p class="hint">its last ${rows.filter((r) => r.chosen !== null).length} decisions, newest first` +
    `${rows.some((r) => r.chosen === null) ? ', and the minimum greens held without one' : ''}; ${esc(info.help)}.</p>${note}${empty}` +
    (rows.length ? `<div class="scroll-x"><table class="decisions"><thead>${head}</thead><tbody>${body}</tbody></table></div>` : '');
}

// entry queues that keep growing: the demand is above what the signals let in
export class QueueWatch {
  constructor(n) { this.samples = Array.from({ length: n }, () => []); }

  add(frame) {
    frame.runs.forEach((r, k) => {
      const s = this.samples[k];
      if (s.length && s[s.length - 1][0] >= frame.t) return;      // paused or finished: nothing new
      s.push([frame.t, r.measures.vehicles_in_entry_queues, r.measures.vehicles_generated]);
      while (s.length > 2 && frame.t - s[1][0] >= 300) s.shift();   // the last 5 to 10 minutes
    });
  }

  // per side: {queued, growth, span} when the queues grew by 20+ vehicles over the last 5–10 min,
  // or {queued} when they hold 50+ vehicles and 5 % of the demand (a run seen only at its end)
  growing() {
    return this.samples.map((s) => {
      if (!s.length) return null;
      const [t0, q0] = s[0], [t1, q1, gen] = s[s.length - 1];
      if (t1 - t0 >= 300 && q1 >= 20 && q1 - q0 >= 20) return { queued: q1, growth: q1 - q0, span: t1 - t0 };
      if (q1 >= 50 && q1 >= 0.05 * gen) return { queued: q1, growth: null };
      return null;
    });
  }
}

// (m: the stages of an intersection; each movement is green in one of them, an approach in one of two on
// the two-phase grid)
export function queueNote(growing, runs, names, saturation, m = 2) {
  const parts = growing.map((g, k) => (g ? `<b>${esc(names[k])}</b>: ${int(g.queued)} vehicles wait to enter` +
    (g.growth === null ? '' : ` (+${int(g.growth)} in the last ${Math.round(g.span / 60)} min)`) : null))
    .filter(Boolean);
  if (!parts.length) return '';
  const q = runs[0].q;
  const s = saturation || 0.2361;
  const how = growing.some((g) => g && g.growth !== null) ? 'growing' : 'long';
  return `<div class="note-box warn" id="queue-note"><b>Entry queues are ${how}.</b> ${parts.join('; ')}. ` +
    `The demand q = ${fmtNum(q)} veh/h per entry is more than the signals let in: an approach discharges at most ` +
    `${s.toFixed(3)} veh/s while green (the saturation flow measured from this model, ${fmtNum(s * 3600)} veh/h) and is green ` +
    (m === 2 ? `at most half of the time, so about ${fmtNum(s * 1800)} veh/h at best`
      : `while a stage showing its front vehicle's movement runs, one of ${m} (1/${m} of the time with equal greens), ` +
        `so about ${fmtNum(s * 3600 / m)} veh/h`) + ', less the setup time. Lower q with the ' +
    'what-if slider, or try another controller.</div>';
}

export function summaryHtml(frame, names) {
  const cols = frame.runs.map((r, k) => {
    const m = r.measures;
    return `<li><b>${esc(names[k])}</b>: average delay ${fmtNum(m.avg_delay_s)} s per vehicle (stopped ${fmtNum(m.avg_stopped_s)} s); ` +
      `${int(m.vehicles_generated)} vehicles generated, ${int(m.vehicles_completed)} left the network, ` +
      `${int(m.vehicles_in_network + m.vehicles_in_entry_queues)} still in it or waiting; ${int(m.switches)} switches` +
      (family(r.controller) === 'interval' ? `; ${pct(m.uncertain_decision_share)} of the decisions uncertain` : '') +
      (m.gridlock_s === null ? '' : `; <b class="bad">gridlocked from t = ${m.gridlock_s} s</b>`) + '.</li>';
  });
  return `<div class="note-box done" id="summary"><b>Finished at t = ${frame.t} s.</b><ul>${cols.join('')}</ul>` +
    '<p class="hint">Change the scenario and press Start for another run; the Jobs page repeats it over several seeds with 95 % intervals.</p></div>';
}
