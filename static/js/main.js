// Wiring of the dashboard: pages, the scenario builder, the live (and compare) session and
// its controls, the jobs page and the teaching mode.
import { api, ApiError } from './api.js';
import { Builder } from './builder.js';
import { Charts, historyTable, LiveClient, LiveView } from './live.js';
import { JobsPage } from './jobs.js';
import { Teaching } from './teaching.js';

const $ = (id) => document.getElementById(id);
const state = { client: null, views: [], charts: null, mode: 'live', builder: null, teaching: null };
window.socsim = state;   // for the browser tests and the curious

function showPage() {
  const page = (location.hash || '#live').slice(1);
  state.mode = page;
  for (const a of document.querySelectorAll('nav a')) a.classList.toggle('active', a.dataset.page === page);
  $('page-live').hidden = !['live', 'compare'].includes(page);
  $('page-jobs').hidden = page !== 'jobs';
  $('page-teaching').hidden = page !== 'teaching';
  $('builder-panel').hidden = page === 'teaching';
  $('btn-start').textContent = page === 'compare' ? 'Start comparison' : 'Start live';
  if (page === 'compare') $('compare-row')?.removeAttribute('hidden'); else $('compare-row')?.setAttribute('hidden', '');
  if (page === 'teaching' && !state.teaching) state.teaching = new Teaching($('teaching')).load();
}

function addCompareField(builder) {
  const row = document.createElement('div');
  row.className = 'field';
  row.id = 'compare-row';
  row.hidden = true;
  const select = document.createElement('select');
  select.id = 'f-compare';
  for (const c of builder.controllers) select.append(new Option(c.name, c.name, false, c.name === 'soc2m'));
  row.innerHTML = '<label for="f-compare">compare with</label>';
  const err = document.createElement('span');
  err.className = 'error';
  err.dataset.error = 'compare.controller';
  row.append(select, err);
  builder.form.prepend(row);
}

async function start() {
  const builder = state.builder;
  builder.clearErrors();
  $('live-error').textContent = '';
  const body = { scenario: builder.scenario(), speed: speedValue() };
  if (state.mode === 'compare') body.compare = { controller: $('f-compare').value };
  let session;
  try {
    session = await api('POST', '/api/live', body);
  } catch (err) {
    if (!(err instanceof ApiError)) throw err;
    $('live-error').textContent = builder.showErrors(err).join('; ');
    return;
  }
  if (state.client) state.client.close();
  connect(session);
}

function connect(session) {
  const client = new LiveClient(session.id);
  state.client = client;
  state.session = session;
  $('views').innerHTML = '';
  $('history').hidden = true;
  state.views = session.scenarios.map((_, k) => new LiveView($('views'), client, k, (i, run) => client.send({ cmd: 'history', intersection: i, run })));
  state.charts = new Charts($('chart-delay'), $('chart-queue'), session.scenarios.map((s) => s.controller));
  const sc = session.scenarios[0];
  $('whatif-q').value = sc.q; $('whatif-q-out').value = sc.q;
  $('whatif-f').value = sc.slow_fraction; $('whatif-f-out').value = sc.slow_fraction;
  // compare mode: controller and detection changes go to the side chosen here (q and f to both)
  $('whatif-side-row').hidden = session.scenarios.length !== 2;
  $('whatif-side').value = '0';
  state.sides = session.scenarios.map((s) => ({ controller: s.controller, detection: s.detection }));
  showSide();
  for (const id of ['btn-pause', 'btn-step']) $(id).disabled = false;
  client.addEventListener('hello', (ev) => { for (const v of state.views) v.setup(ev.detail); });
  client.addEventListener('frame', (ev) => {
    const f = ev.detail;
    state.sides = f.runs.map((r) => ({ controller: r.controller, detection: r.detection }));
    for (const v of state.views) v.draw(f);
    state.charts.add(f);
    $('live-clock').textContent = `t = ${f.t} s${f.paused ? ' (paused)' : ''}${f.finished ? ' (finished)' : ''}`;
    $('btn-pause').textContent = f.paused ? 'Resume' : 'Pause';
    state.paused = f.paused;
  });
  client.addEventListener('history', (ev) => {
    $('history').hidden = false;
    $('history').innerHTML = historyTable(ev.detail, client.hello.actions);
  });
  client.addEventListener('error', (ev) => { $('live-error').textContent = ev.detail.msg; });
  client.addEventListener('ack', () => { $('live-error').textContent = ''; });
  client.addEventListener('end', (ev) => { $('status').textContent = `session ended (${ev.detail.reason})`; });
  client.addEventListener('close', (ev) => {
    if (state.client !== client) return;
    $('status').textContent = ev.detail.code === 4401 ? 'disconnected: the live view needs the API token' : 'disconnected';
  });
  $('status').textContent = `session ${session.id}`;
}

// the side (simulation index) what-if controller / detection changes go to: 0 left, 1 right; null: the only one
function side() { return state.views.length === 2 ? Number($('whatif-side').value) : null; }

function showSide() {
  const s = state.sides && state.sides[side() ?? 0];
  if (!s) return;
  $('whatif-controller').value = s.controller;
  $('whatif-detection').value = s.detection;
}

function sideCmd(cmd) { return side() === null ? cmd : { ...cmd, run: side() }; }

function speedValue() {
  const v = $('speed').value;
  return v === 'max' ? 'max' : Number(v);
}

function send(cmd) { if (state.client) state.client.send(cmd); }

async function main() {
  const builder = await new Builder($('builder')).load();
  state.builder = builder;
  addCompareField(builder);
  for (const c of builder.controllers) $('whatif-controller').append(new Option(c.name, c.name));
  await new JobsPage(builder).load();
  window.addEventListener('hashchange', showPage);
  showPage();

  $('api-token').value = sessionStorage.getItem('socsim.token') || '';
  $('api-token').addEventListener('change', () => sessionStorage.setItem('socsim.token', $('api-token').value.trim()));
  $('btn-start').addEventListener('click', start);
  $('btn-pause').addEventListener('click', () => send({ cmd: state.paused ? 'resume' : 'pause' }));
  $('btn-step').addEventListener('click', () => send({ cmd: 'step', n: 1 }));
  $('speed').addEventListener('change', () => send({ cmd: 'speed', value: speedValue() }));
  $('whatif-q').addEventListener('input', () => { $('whatif-q-out').value = $('whatif-q').value; });
  $('whatif-q').addEventListener('change', () => send({ cmd: 'set', q: Number($('whatif-q').value) }));
  $('whatif-f').addEventListener('input', () => { $('whatif-f-out').value = $('whatif-f').value; });
  $('whatif-f').addEventListener('change', () => send({ cmd: 'set', slow_fraction: Number($('whatif-f').value) }));
  // q and f above are common to both simulations of a comparison; controller and detection go to the chosen side
  $('whatif-side').addEventListener('change', showSide);
  $('whatif-controller').addEventListener('change', () => send(sideCmd({ cmd: 'set', controller: $('whatif-controller').value })));
  $('whatif-detection').addEventListener('change', () => send(sideCmd({ cmd: 'set', detection: $('whatif-detection').value })));
  $('status').textContent = 'ready';
}

main().catch((err) => { $('status').textContent = `error: ${err.message}`; console.error(err); });
