// The jobs page: submit a sweep (base scenario from the builder), follow it with Server-Sent
// Events as a progress bar, then its results with 95 % intervals and the runner's figure.
import { api, ApiError } from './api.js';

const MEASURES = ['avg_delay_s', 'avg_stopped_s', 'throughput_veh_h', 'switches_per_intersection_h'];

function parseValues(field, text) {
  return text.split(',').map((s) => s.trim()).filter((s) => s !== '')
    .map((s) => (['controller', 'detection'].includes(field) ? s : Number(s)));
}

// runs of a point that gridlocked (gridlock_s defined), and from which second on at the earliest
function gridlockCell(p) {
  const iv = p.measures.gridlock_s || { n: 0 };
  const cls = iv.n > 0 ? ' class="gridlock"' : '';
  const since = iv.n > 0 && iv.mean !== null ? ` (mean from ${Math.round(iv.mean)} s)` : '';
  return `<td${cls} data-gridlocked="${iv.n}">${iv.n} of ${p.n}${since}</td>`;
}

export class JobsPage {
  constructor(builder) {
    this.builder = builder;
    this.list = document.getElementById('jobs');
    document.getElementById('job-form').addEventListener('submit', (ev) => { ev.preventDefault(); this.submit(); });
  }

  // the latest jobs already on the server, oldest first so that the newest ends on top
  async load() {
    const page = await api('GET', '/api/jobs?limit=10');
    for (const job of (page.data || []).slice().reverse()) this.follow(job);
    return this;
  }

  async submit() {
    const form = document.getElementById('job-form');
    this.builder.clearErrors();
    document.getElementById('job-error').textContent = '';
    const field = document.getElementById('job-vary-field').value;
    const body = { scenario: this.builder.scenario(), vary: { [field]: parseValues(field, document.getElementById('job-vary-values').value) },
      runs: Number(document.getElementById('job-runs').value) };
    try {
      const job = await api('POST', '/api/jobs', body);
      this.follow(job);
    } catch (err) {
      if (!(err instanceof ApiError)) throw err;
      const rest = [];
      for (const { path, msg } of err.fields()) {
        const el = form.querySelector(`.error[data-error="${path[0]}"]`) ||
          document.querySelector(`.error[data-error="${path.join('.')}"]`);
        if (el) el.textContent = msg; else rest.push(msg);
      }
      document.getElementById('job-error').textContent = rest.join('; ') || (err.fields().length ? '' : err.message);
    }
  }

  follow(job) {
    const box = document.createElement('div');
    box.className = 'job';
    box.dataset.job = job.id;
    box.innerHTML = `<b>job ${job.id}</b> · ${job.points} points × ${job.runs} runs · <span class="job-status">${job.status}</span>
      <div><progress max="1" value="0"></progress> <span class="job-pct">0 %</span></div><div class="job-results"></div>`;
    this.list.prepend(box);
    const source = new EventSource(`/api/jobs/${job.id}/events`);
    const update = (ev) => {
      const data = JSON.parse(ev.data);
      box.querySelector('progress').value = data.progress;
      box.querySelector('.job-pct').textContent = `${Math.round(100 * data.progress)} %`;
      box.querySelector('.job-status').textContent = data.status + (data.error ? `: ${data.error}` : '');
      if (ev.type === 'end') { source.close(); this.results(job.id, box); }
    };
    source.addEventListener('progress', update);
    source.addEventListener('end', update);
  }

  async results(id, box) {
    const res = await api('GET', `/api/jobs/${id}/results`);
    const varied = res.points.length ? Object.keys(res.points[0].values) : [];
    const head = `<tr>${varied.map((v) => `<th>${v}</th>`).join('')}<th>n</th>${MEASURES.map((m) => `<th>${m} (95 % CI)</th>`).join('')}<th title="runs in which no vehicle moved for 300 s while vehicles were in the network (gridlock_s)">gridlocked runs</th></tr>`;
    const fmt = (x) => (x === null || x === undefined ? '–' : Number(x).toFixed(1));
    const rows = res.points.map((p) => `<tr>${varied.map((v) => `<td>${p.values[v]}</td>`).join('')}<td>${p.n}</td>` +
      MEASURES.map((m) => { const iv = p.measures[m] || {}; return `<td>${fmt(iv.mean)} [${fmt(iv.ci_lo)}, ${fmt(iv.ci_hi)}]</td>`; }).join('') +
      gridlockCell(p) + '</tr>').join('');
    const out = box.querySelector('.job-results');
    out.innerHTML = `<table class="results"><thead>${head}</thead><tbody>${rows}</tbody></table>`;
    const fig = await fetch(`/api/jobs/${id}/figure.png`);
    if (fig.ok) {
      const img = document.createElement('img');
      img.alt = `figure of job ${id}`;
      img.src = URL.createObjectURL(await fig.blob());
      out.append(img);
    }
  }
}
