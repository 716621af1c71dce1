// The jobs page: submit a sweep (base scenario from the builder, every field checked at once),
// follow the jobs that are still running with Server-Sent Events as a progress bar, show each
// job's base scenario, its results with 95 % intervals under readable names, the runner's
// figure, and cancel / remove / CSV / PNG buttons.
import { api, ApiError } from './api.js';
import { checkNumber } from './builder.js';

export const MEASURES = {
  avg_delay_s: 'average delay (s)',
  avg_stopped_s: 'average stopped time (s)',
  throughput_veh_h: 'throughput (veh/h)',
  switches_per_intersection_h: 'switches per intersection-hour',
};
const NAMES = ['controller', 'detection'];
const RUNNING = new Set(['queued', 'running']);
const HIDDEN_KEY = 'socsim.hiddenJobs';

const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);

// the values typed for the varied field, each checked: {values, errors}
export function parseValues(field, text, builder) {
  const items = text.split(',').map((s) => s.trim()).filter((s) => s !== '');
  const errors = [];
  if (!items.length) errors.push(`vary.${field}: give at least one value, comma-separated (got ${JSON.stringify(text)})`);
  if (NAMES.includes(field)) {
    const allowed = field === 'controller' ? builder.controllers.map((c) => c.name) : (builder.field(field)?.choices || []);
    for (const s of items) if (!allowed.includes(s)) errors.push(`vary.${field}: ${JSON.stringify(s)} is not one of ${allowed.join(', ')}`);
    return { values: items, errors };
  }
  const spec = builder.field(field) || { minimum: -Infinity, maximum: Infinity };
  for (const s of items) {
    const msg = checkNumber(field, s, spec);
    if (msg) errors.push(`vary.${msg}`);
  }
  return { values: items.map(Number), errors };
}

function baseText(sc, vary, runs) {
  const g = sc.grid ? `${sc.grid[0]}×${sc.grid[1]}` : '?';
  const parts = [`${g} grid`, `link ${sc.link_cells} cells`, `q ${sc.q} veh/h`, `f ${sc.slow_fraction}`,
    `${sc.controller} · ${sc.detection}`, `${sc.duration_s} s`, `seed ${sc.seed}${runs > 1 ? ` … ${sc.seed + runs - 1}` : ''}`];
  const params = Object.entries(sc.controller_params || {}).map(([k, v]) => `${k} ${v}`).join(', ');
  const v = Object.entries(vary || {}).map(([k, vals]) => `<b>${esc(k)}</b> = ${vals.map(esc).join(', ')}`).join('; ');
  return `base: ${parts.map(esc).join(', ')}${params ? ` (${esc(params)})` : ''}${v ? ` — varied: ${v}` : ''}`;
}

export class JobsPage {
  constructor(builder) {
    this.builder = builder;
    this.list = document.getElementById('jobs');
    this.sources = new Map();   // job id → its EventSource (running jobs only)
    document.getElementById('job-form').addEventListener('submit', (ev) => { ev.preventDefault(); this.submit(); });
    document.getElementById('job-runs').addEventListener('input', () => this.checkRuns());
    window.addEventListener('pagehide', () => { for (const s of this.sources.values()) s.close(); });
  }

  hidden() { try { return new Set(JSON.parse(localStorage.getItem(HIDDEN_KEY) || '[]')); } catch { return new Set(); } }

  // the latest jobs already on the server, oldest first so that the newest ends on top
  async load() {
    const page = await api('GET', '/api/jobs?limit=10');
    const hidden = this.hidden();
    for (const job of (page.data || []).slice().reverse()) if (!hidden.has(job.id)) this.show(job);
    this.checkRuns();
    return this;
  }

  // runs < 3: allowed, but flagged (no or a very wide interval)
  checkRuns() {
    const el = document.querySelector('.error[data-error="runs"]');
    const runs = Number(document.getElementById('job-runs').value);
    el.classList.toggle('warn', Number.isInteger(runs) && runs >= 1 && runs < 3);
    if (Number.isInteger(runs) && runs >= 1 && runs < 3) {
      el.textContent = runs === 1 ? 'runs: 1 run gives no interval; 3 or more are needed for a 95 % interval'
        : 'runs: 2 runs give a very wide 95 % interval (t = 12.7); 3 or more are recommended';
    } else if (el.classList.contains('warn') || el.textContent.startsWith('runs: 2') || el.textContent.startsWith('runs: 1')) {
      el.textContent = '';
    }
  }

  validate(field) {
    const errors = this.builder.validate();
    const parsed = parseValues(field, document.getElementById('job-vary-values').value, this.builder);
    for (const msg of parsed.errors) errors.push({ key: 'vary', msg });
    const runsText = document.getElementById('job-runs').value;
    const max = this.builder.service.max_runs_per_job ?? 100000;
    const msg = checkNumber('runs', runsText, { minimum: 1, maximum: max, integer: true });
    if (msg) errors.push({ key: 'runs', msg });
    return { errors, values: parsed.values };
  }

  async submit() {
    const form = document.getElementById('job-form');
    this.builder.clearErrors();
    document.getElementById('job-error').textContent = '';
    const field = document.getElementById('job-vary-field').value;
    const { errors, values } = this.validate(field);
    if (errors.length) {
      const byKey = {};
      for (const e of errors) (byKey[e.key] = byKey[e.key] || []).push(e.msg);
      const rest = [];
      for (const [key, msgs] of Object.entries(byKey)) {
        const el = form.querySelector(`.error[data-error="${key}"]`) || document.querySelector(`.error[data-error="${key}"]`);
        if (el) { el.classList.remove('warn'); el.textContent = msgs.join('; '); } else rest.push(...msgs);
      }
      document.getElementById('job-error').textContent = `${errors.length} problem${errors.length > 1 ? 's' : ''} to fix before submitting` +
        (rest.length ? `: ${rest.join('; ')}` : ' (beside the fields)');
      return;
    }
    this.checkRuns();
    const body = { scenario: this.builder.scenario(), vary: { [field]: values }, runs: Number(document.getElementById('job-runs').value) };
    try {
      const job = await api('POST', '/api/jobs', body);
      this.show(job);
    } catch (err) {
      if (!(err instanceof ApiError)) throw err;
      const rest = [];
      for (const { path, msg } of err.fields()) {
        const el = form.querySelector(`.error[data-error="${path[0]}"]`) ||
          document.querySelector(`.error[data-error="${path.join('.')}"]`);
        if (el) { el.classList.remove('warn'); el.textContent = msg; } else rest.push(msg);
      }
      document.getElementById('job-error').textContent = rest.join('; ') || (err.fields().length ? '' : err.message);
    }
  }

  // one job's card; an event stream only while it is queued or running
  show(job) {
    const box = document.createElement('div');
    box.className = 'job';
    box.dataset.job = job.id;
    const total = job.total_runs ?? job.points * job.runs;
    box.innerHTML = `<div class="job-head"><b>job ${job.id}</b> · ${job.points} points × ${job.runs} runs = ${total} runs · ` +
      `<span class="job-status">${job.status}</span><span class="job-actions">` +
      `<button type="button" class="job-cancel" title="stop this job (runs already finished stay stored)">Cancel</button>` +
      `<a class="button job-csv" href="/api/jobs/${job.id}/results?format=csv" download="job-${job.id}.csv" title="one row per run">CSV</a>` +
      `<a class="button job-png" href="/api/jobs/${job.id}/figure.png" download="job-${job.id}.png" title="the runner's figure">PNG</a>` +
      `<button type="button" class="job-remove" title="remove this card from the page (the job stays on the server)">Remove</button></span></div>` +
      `<p class="job-base hint">${baseText(job.scenario || {}, job.vary, job.runs)}</p>` +
      `<div class="job-progress"><progress max="1" value="${job.progress || 0}"></progress> <span class="job-pct">${Math.round(100 * (job.progress || 0))} %</span></div>` +
      '<div class="job-warn"></div><div class="job-results"></div>';
    this.list.prepend(box);
    box.querySelector('.job-cancel').addEventListener('click', () => this.cancel(job.id, box));
    box.querySelector('.job-remove').addEventListener('click', () => this.remove(job.id, box));
    this.status(box, job);
    if (RUNNING.has(job.status)) this.follow(job, box);
    else this.results(job.id, box, job);
  }

  status(box, data) {
    box.querySelector('progress').value = data.progress || 0;
    box.querySelector('.job-pct').textContent = `${Math.round(100 * (data.progress || 0))} %`;
    box.querySelector('.job-status').textContent = data.status + (data.error ? `: ${data.error}` : '') +
      (data.detail ? ` (${data.detail})` : '');
    box.dataset.status = data.status;
    box.querySelector('.job-cancel').hidden = !RUNNING.has(data.status);
    box.querySelector('.job-remove').hidden = RUNNING.has(data.status);
    const anyRun = (data.done_runs ?? 0) > 0 || data.progress > 0;
    box.querySelector('.job-csv').hidden = !anyRun;
    box.querySelector('.job-png').hidden = !anyRun;
  }

  follow(job, box) {
    const source = new EventSource(`/api/jobs/${job.id}/events`);
    this.sources.set(job.id, source);
    const update = (ev) => {
      const data = JSON.parse(ev.data);
      this.status(box, data);
      if (ev.type === 'end') {
        source.close();
        this.sources.delete(job.id);
        this.results(job.id, box, data);
      }
    };
    source.addEventListener('progress', update);
    source.addEventListener('end', update);
  }

  async cancel(id, box) {
    try {
      const job = await api('DELETE', `/api/jobs/${id}`);
      this.status(box, { ...job, status: job.status === 'cancelled' ? 'cancelled' : 'cancelling' });
    } catch (err) {
      box.querySelector('.job-warn').textContent = err.message;
    }
  }

  remove(id, box) {
    const hidden = this.hidden();
    hidden.add(id);
    localStorage.setItem(HIDDEN_KEY, JSON.stringify([...hidden].slice(-500)));
    this.sources.get(id)?.close();
    box.remove();
  }

  async results(id, box, job) {
    if ((job.done_runs ?? 1) === 0) return;
    let res;
    try {
      res = await api('GET', `/api/jobs/${id}/results`);
    } catch {
      return;
    }
    const varied = res.points.length ? Object.keys(res.points[0].values) : [];
    const level = Math.round(100 * (res.level || 0.95));
    const head = `<tr>${varied.map((v) => `<th>${esc(v)}</th>`).join('')}<th title="finished runs of the point">n</th>` +
      Object.entries(MEASURES).map(([m, label]) => `<th title="${m}: mean [${level} % interval]">${label}</th>`).join('') +
      '<th title="runs in which no vehicle moved for 300 s while vehicles were in the network (gridlock_s)">gridlocked runs</th></tr>';
    const fmt = (x) => (x === null || x === undefined ? '–' : Number(x).toFixed(1).replace('-', '−'));
    let negative = false;
    const rows = res.points.map((p) => `<tr>${varied.map((v) => `<td>${esc(p.values[v])}</td>`).join('')}<td>${p.n}</td>` +
      Object.keys(MEASURES).map((m) => {
        const iv = p.measures[m] || {};
        const neg = iv.ci_lo !== null && iv.ci_lo !== undefined && iv.ci_lo < 0 && iv.mean >= 0;
        negative ||= neg;
        return `<td${neg ? ' class="wide"' : ''}>${fmt(iv.mean)} <span class="ci">[${fmt(iv.ci_lo)}, ${fmt(iv.ci_hi)}]</span></td>`;
      }).join('') + gridlockCell(p) + '</tr>').join('');
    const minN = Math.min(...res.points.map((p) => p.n));
    const warn = [];
    if (minN < 3) warn.push(`${minN === 1 ? 'one run per point: no interval can be computed' : `only ${minN} runs per point: the ${level} % intervals are very wide`} — submit with 3 or more runs for a usable interval.`);
    if (negative) warn.push('Some intervals reach below 0 although the measure cannot: an artefact of too few runs, not a result.');
    box.querySelector('.job-warn').innerHTML = warn.map((w) => `<p class="note-box warn">${w}</p>`).join('');
    const out = box.querySelector('.job-results');
    out.innerHTML = `<p class="hint">Each cell: the mean over the runs and its ${level} % Student-t interval in brackets.</p>` +
      `<div class="scroll-x"><table class="results"><thead>${head}</thead><tbody>${rows}</tbody></table></div>`;
    const fig = await fetch(`/api/jobs/${id}/figure.png`);
    if (fig.ok) {
      const url = URL.createObjectURL(await fig.blob());
      const a = document.createElement('a');
      a.href = url;
      a.target = '_blank';
      a.title = 'open the figure at full size';
      const img = document.createElement('img');
      img.alt = `figure of job ${id}`;
      img.src = url;
      a.append(img);
      out.append(a);
    }
  }
}

// runs of a point that gridlocked (gridlock_s defined), and from which second on at the earliest
function gridlockCell(p) {
  const iv = p.measures.gridlock_s || { n: 0 };
  const cls = iv.n > 0 ? ' class="gridlock"' : '';
  const since = iv.n > 0 && iv.mean !== null ? ` (mean from ${Math.round(iv.mean)} s)` : '';
  return `<td${cls} data-gridlocked="${iv.n}">${iv.n} of ${p.n}${since}</td>`;
}
