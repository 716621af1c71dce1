// Wiring of the dashboard: pages, the scenario builder, the live (and compare) session and its
// controls, the side panel, the jobs page and the teaching mode.
import { api, ApiError } from './api.js';
import { Builder } from './builder.js';
import { family, maxAbs, Scales } from './glyphs.js';
import { Charts, LiveClient, LiveView } from './live.js';
import { colourLegend, historyHtml, legendsHtml, measuresHtml, QueueWatch, queueNote, summaryHtml } from './panel.js';
import { JobsPage } from './jobs.js';
import { Preparing } from './prepare.js';
import { Teaching } from './teaching.js';

const $ = (id) => document.getElementById(id);
const state = {
  client: null, views: [], charts: null, mode: 'live', builder: null, teaching: null, sides: [], scales: new Scales(),
  pick: null, running: false, builderOpen: false, lastHistory: null, finished: false,
};
window.socsim = state;   // for the browser tests and the curious

const WIDE = () => window.innerWidth > 820;

function showPage() {
  const page = (location.hash || '#live').slice(1);
  state.mode = ['live', 'compare', 'jobs', 'teaching'].includes(page) ? page : 'live';
  for (const a of document.querySelectorAll('nav a')) a.classList.toggle('active', a.dataset.page === state.mode);
  const live = ['live', 'compare'].includes(state.mode);
  $('page-live').hidden = !live;
  $('page-jobs').hidden = state.mode !== 'jobs';
  $('page-teaching').hidden = state.mode !== 'teaching';
  $('btn-start').textContent = state.mode === 'compare' ? 'Start comparison' : 'Start live';
  if (state.mode === 'compare') $('compare-row')?.removeAttribute('hidden'); else $('compare-row')?.setAttribute('hidden', '');
  if (state.mode === 'teaching' && !state.teaching) state.teaching = new Teaching($('teaching')).load();
  showBuilder();
  layout();
}

// the scenario form: beside the page on Jobs and before a live start; while a live session
// runs it folds away (the Scenario button opens it over the page) so that the run fits the screen
function showBuilder() {
  const live = ['live', 'compare'].includes(state.mode);
  const folded = live && state.running;
  $('builder-panel').hidden = state.mode === 'teaching' || (folded && !state.builderOpen);
  $('builder-panel').classList.toggle('drawer', folded);
  $('btn-builder').hidden = !folded;
  $('btn-builder-close').hidden = !folded;
  $('main').classList.toggle('running', folded);
}

function addCompareField(builder) {
  const row = document.createElement('div');
  row.className = 'field';
  row.id = 'compare-row';
  row.hidden = true;
  const select = document.createElement('select');
  select.id = 'f-compare';
  const other = builder.live.compare_with || 'fixed';
  for (const c of builder.controllers) select.append(new Option(c.name, c.name, false, c.name === other));
  row.innerHTML = '<label for="f-compare" title="the right side of the comparison: the same scenario, seed and demand with this controller">compare with (right)</label>';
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
  // every bad field at once, before anything is sent
  const errors = builder.validate();
  if (errors.length) {
    const rest = builder.showList(errors);
    state.builderOpen = true;
    showBuilder();
    $('live-error').textContent = `${errors.length} field${errors.length > 1 ? 's need' : ' needs'} a change: ` +
      `${errors.map((e) => e.key.split('.').pop()).join(', ')}${rest.length ? ` — ${rest.join('; ')}` : ''}`;
    return;
  }
  const body = { scenario: builder.scenario(), speed: speedValue() };
  if (state.mode === 'compare') body.compare = { controller: $('f-compare').value };
  let session;
  try {
    session = await api('POST', '/api/live', body);
  } catch (err) {
    if (!(err instanceof ApiError)) throw err;
    state.builderOpen = true;
    showBuilder();
    $('live-error').textContent = builder.showErrors(err).join('; ') || `the service refused: ${err.fields().map((f) => f.msg).join('; ')}`;
    return;
  }
  if (state.client) state.client.close();
  connect(session);
}

// the name of side k: its controller, and in a comparison which side it is
function sideName(k) {
  const s = state.sides[k];
  return state.sides.length === 2 ? `${k === 0 ? 'left' : 'right'} · ${s.controller}` : s.controller;
}

function connect(session) {
  const client = new LiveClient(session.id);
  Object.assign(state, { client, session, pick: null, lastHistory: null, finished: false, running: true, builderOpen: false });
  state.scales.reset();
  const n = session.scenarios.length;
  state.sides = session.scenarios.map((s) => ({ controller: s.controller, detection: s.detection, q: s.q,
    slow_fraction: s.slow_fraction, since: 0, params: s.controller_params || {} }));
  state.prepare?.hide();
  $('views').innerHTML = '';
  // while the session waits for its kernels (its status message): "Preparing the simulator…" over the views
  state.prepare = new Preparing($('views'));
  $('notes').innerHTML = '';
  $('history').innerHTML = '<p class="hint">Click an intersection (its box or its glyph) for its decisions, live.</p>';
  $('live-empty').hidden = true;
  $('stage').hidden = false;
  const sides = n === 2 ? ['left', 'right'] : [''];
  state.views = session.scenarios.map((_, k) => new LiveView($('views'), k, sides[k], {
    onPick: (i, run) => pick(i, run),
    getState: (k2) => viewState(k2),
  }));
  state.charts = new Charts($('chart-delay'), $('chart-queue'), n);
  state.watch = new QueueWatch(n);
  state.charts.names = state.sides.map((_, k) => sideName(k));
  $('whatif-side-row').hidden = n !== 2;
  $('whatif-side').value = '0';
  for (const id of ['btn-pause', 'btn-step']) $(id).disabled = false;
  showBuilder();
  layout();
  state.charts.build();
  updateLabels();
  client.addEventListener('hello', (ev) => { for (const v of state.views) v.setup(ev.detail); layout(); });
  client.addEventListener('frame', (ev) => { if (state.prepare.visible) state.prepare.hide(); onFrame(ev.detail); });
  client.addEventListener('status', (ev) => { if (state.client === client) { state.prepare.onStatus(ev.detail); layout(); } });
  client.addEventListener('history', (ev) => {
    Object.assign(state, { lastHistory: ev.detail, historyPending: false, historyAsOf: state.lastT });
    renderHistory();
  });
  client.addEventListener('error', (ev) => { $('live-error').textContent = ev.detail.msg; });
  client.addEventListener('ack', () => { $('live-error').textContent = ''; });
  client.addEventListener('end', (ev) => {
    state.prepare.hide();
    $('status').textContent = `session ended (${ev.detail.reason})`;
    for (const id of ['btn-pause', 'btn-step']) $(id).disabled = true;
  });
  client.addEventListener('close', (ev) => {
    if (state.client !== client) return;
    for (const id of ['btn-pause', 'btn-step']) $(id).disabled = true;
    $('status').textContent = ev.detail.code === 4401 ? 'disconnected: the live view needs the API token' : 'disconnected';
  });
  $('status').textContent = `session ${session.id}`;
}

function viewState(k) {
  const side = state.sides[k];
  const fam = family(side.controller);
  const theta = fam === 'counter' ? Number(side.params.theta ?? state.builder.paramDefault('sotl', 'theta')) : NaN;
  return { since: side.since, scale: state.scales.get(fam), theta, selected: state.pick ? state.pick.i : null };
}

function onFrame(f) {
  const prevT = state.lastT ?? 0;
  state.lastT = f.t;
  // what changed since the last frame: a controller, a detection, the demand → the labels follow, the charts mark it
  f.runs.forEach((r, k) => {
    const s = state.sides[k];
    const changes = [];
    if (r.controller !== s.controller) changes.push(`${s.controller} → ${r.controller}`);
    if (r.detection !== s.detection) changes.push(`detection ${r.detection}`);
    if (r.q !== s.q) changes.push(`q ${r.q}`);
    if (r.slow_fraction !== s.slow_fraction) changes.push(`f ${r.slow_fraction}`);
    if (!changes.length) return;
    const side = f.runs.length === 2 ? `${k ? 'right' : 'left'}: ` : '';
    if (r.controller !== s.controller) {
      s.since = prevT;            // decisions from here on are the new controller's
      s.params = {};              // a what-if controller starts with its defaults
    }
    Object.assign(s, { controller: r.controller, detection: r.detection, q: r.q, slow_fraction: r.slow_fraction });
    // q and f are common to both sides: mark them once
    const common = changes.filter((c) => c.startsWith('q ') || c.startsWith('f '));
    const own = changes.filter((c) => !common.includes(c));
    if (own.length) state.charts.mark(prevT, `${side}${own.join(', ')}`);
    if (common.length && k === 0) state.charts.mark(prevT, common.join(', '));
    // the form shows what runs: the left (or only) side in the builder, the right one in "compare with"
    if (k === 0) state.builder.set({ q: r.q, slow_fraction: r.slow_fraction, controller: r.controller, detection: r.detection });
    else setControl('f-compare', r.controller);
  });
  // one shared scale per glyph family (every intersection, both sides)
  const byFam = {};
  f.runs.forEach((r, k) => {
    const fam = family(r.controller);
    const nA = state.client.hello.actions.length;
    byFam[fam] = Math.max(byFam[fam] || 0, maxAbs(fam, r, nA, state.sides[k].since));
  });
  for (const [fam, m] of Object.entries(byFam)) {
    const theta = fam === 'counter' ? viewState(f.runs.findIndex((r) => family(r.controller) === fam)).theta : 0;
    state.scales.update(fam, m, Number.isFinite(theta) ? theta * 1.25 : 0);
  }
  for (const v of state.views) v.draw(f);
  state.charts.add(f);
  state.watch.add(f);
  updateLabels();
  $('live-clock').textContent = `t = ${f.t} s of ${state.session.scenarios[0].duration_s} s${f.paused ? ' (paused)' : ''}${f.finished ? ' (finished)' : ''}`;
  $('btn-pause').textContent = f.paused ? 'Resume' : 'Pause';
  state.paused = f.paused;
  const names = state.sides.map((_, k) => sideName(k));
  $('measures').innerHTML = measuresHtml(f, names, state.sides.map((s) => s.since));
  const notes = queueNote(state.watch.growing(), f.runs, names, state.builder.paramDefault('soc', 'saturation_flow_veh_s'),
    state.client.hello.actions.length);
  if (f.finished && !state.finished) {
    state.finished = true;
    for (const id of ['btn-pause', 'btn-step']) $(id).disabled = true;
    state.summary = summaryHtml(f, names);
  }
  const html = (state.summary || '') + notes;
  if ($('notes').dataset.html !== html) { $('notes').innerHTML = html; $('notes').dataset.html = html; layout(); }
  if (state.pick && (!state.historyPending || performance.now() - state.historyAt > 3000) && f.t !== state.historyT && performance.now() - (state.historyAt || 0) > 300) requestHistory();
}

// series names, view titles, legends, the what-if form and the builder follow the running state
function updateLabels() {
  const names = state.sides.map((_, k) => sideName(k));
  state.charts.setNames(names);
  state.views.forEach((v, k) => {
    const s = state.sides[k];
    const t = `${names[k]} · ${s.detection} · q ${s.q} veh/h · f ${s.slow_fraction}`;
    if (v.title.textContent !== t) v.title.textContent = t;
  });
  const legends = legendsHtml(state.sides, names, state.scales, state.views.map((_, k) => viewState(k).theta));
  if ($('legends').dataset.html !== legends) { $('legends').innerHTML = legends; $('legends').dataset.html = legends; }
  // the what-if controls show what runs (unless the user is on them)
  const s0 = state.sides[0];
  setControl('whatif-q', s0.q); $('whatif-q-out').value = $('whatif-q').value;
  setControl('whatif-f', s0.slow_fraction); $('whatif-f-out').value = $('whatif-f').value;
  const opts = $('whatif-side').options;
  state.sides.forEach((s, k) => { if (opts[k]) opts[k].textContent = `${k ? 'right' : 'left'} (${s.controller})`; });
  const cur = state.sides[side() ?? 0];
  setControl('whatif-controller', cur.controller);
  setControl('whatif-detection', cur.detection);
}

function setControl(id, value) {
  const el = $(id);
  if (el && document.activeElement !== el && el.value !== String(value)) el.value = value;
}

function pick(i, run) {
  state.pick = { i, run };
  state.lastHistory = null;
  $('history').innerHTML = `<h3>Intersection ${i} <span class="asof">loading…</span></h3>`;
  requestHistory();
  if (state.client.last) for (const v of state.views) v.draw(state.client.last);
}

function requestHistory() {
  if (!state.pick || !state.client) return;
  state.historyPending = true;
  state.historyAt = performance.now();
  state.historyT = state.lastT;
  state.client.send({ cmd: 'history', intersection: state.pick.i, run: state.pick.run, limit: 60 });
}

function renderHistory() {
  const msg = state.lastHistory;
  if (!msg || !state.pick || msg.intersection !== state.pick.i || msg.run !== state.pick.run) return;
  const s = state.sides[msg.run];
  const scroll = $('history').querySelector('.scroll-x')?.scrollTop;
  $('history').innerHTML = historyHtml(msg, { actions: state.client.hello.actions, controller: s.controller,
    side: state.sides.length === 2 ? (msg.run ? 'right' : 'left') : '', since: s.since, asOf: state.historyAsOf });
  $('btn-history-close').addEventListener('click', () => {
    state.pick = null;
    $('history').innerHTML = '<p class="hint">Click an intersection for its decisions.</p>';
    if (state.client.last) for (const v of state.views) v.draw(state.client.last);
  });
  if (scroll) $('history').querySelector('.scroll-x').scrollTop = scroll;
}

// Fit the running view to the window: at ≥ 821 px the canvas(es) and both charts in one screen,
// below it one column that is never wider than the window.
function layout() {
  const stage = $('stage');
  if (stage.hidden || $('page-live').hidden) return;
  const compare = state.views.length === 2;
  stage.classList.toggle('compare', compare);
  const gap = 10, titleH = 26;
  if (WIDE()) {
    const top = stage.getBoundingClientRect().top;
    const h = Math.max(360, Math.floor(window.innerHeight - top - 12));
    stage.style.height = `${h}px`;
    const w = stage.clientWidth;
    const chartH = Math.max(110, Math.min(170, Math.round((h - 360) / 2.2)));
    if (compare) {
      const chartsH = chartH + 78;
      const viewsW = w - Math.max(360, Math.round(0.31 * w)) - gap;
      for (const v of state.views) v.fit((viewsW - gap) / 2 - 8, h - chartsH - titleH - gap - 10);
      state.charts?.resize((viewsW - gap) / 2 - 2, chartH);
    } else {
      const v = state.views[0];
      if (v) v.fit(Math.max(200, w - 460 - gap) - 8, h - titleH - 10);
      const sideW = w - (v ? (v.cssW || 600) + 8 : 600) - gap;
      state.charts?.resize((sideW - gap) / 2 - 2, chartH);
    }
  } else {
    stage.style.height = '';
    for (const v of state.views) v.fit(v.el.clientWidth - 8, Infinity);
    state.charts?.resize($('charts').clientWidth - 2, 160);
  }
}

// the side (simulation index) what-if controller / detection changes go to: 0 left, 1 right; null: the only one
function side() { return state.views.length === 2 ? Number($('whatif-side').value) : null; }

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
  const q = builder.field('q');
  if (q) { $('whatif-q').max = q.maximum; $('whatif-q').title = `q: ${q.minimum} … ${q.maximum} veh/h per entry`; }
  const lq = builder.live.scenario.q ?? q?.default;
  $('whatif-q').value = lq; $('whatif-q-out').value = lq;
  if (builder.live.speed) $('speed').value = String(builder.live.speed);
  $('empty-legend').innerHTML = colourLegend();
  await new JobsPage(builder).load();
  window.addEventListener('hashchange', showPage);
  window.addEventListener('resize', layout);
  showPage();

  $('api-token').value = sessionStorage.getItem('socsim.token') || '';
  $('api-token').addEventListener('change', () => sessionStorage.setItem('socsim.token', $('api-token').value.trim()));
  $('btn-start').addEventListener('click', start);
  $('btn-builder').addEventListener('click', () => { state.builderOpen = !state.builderOpen; showBuilder(); });
  $('btn-builder-close').addEventListener('click', () => { state.builderOpen = false; showBuilder(); });
  $('btn-pause').addEventListener('click', () => send({ cmd: state.paused ? 'resume' : 'pause' }));
  $('btn-step').addEventListener('click', () => send({ cmd: 'step', n: 1 }));
  $('speed').addEventListener('change', () => send({ cmd: 'speed', value: speedValue() }));
  $('whatif-q').addEventListener('input', () => { $('whatif-q-out').value = $('whatif-q').value; });
  $('whatif-q').addEventListener('change', () => send({ cmd: 'set', q: Number($('whatif-q').value) }));
  $('whatif-f').addEventListener('input', () => { $('whatif-f-out').value = $('whatif-f').value; });
  $('whatif-f').addEventListener('change', () => send({ cmd: 'set', slow_fraction: Number($('whatif-f').value) }));
  // q and f above are common to both simulations of a comparison; controller and detection go to the chosen side
  $('whatif-side').addEventListener('change', () => { if (state.sides.length) updateLabels(); });
  $('whatif-controller').addEventListener('change', () => send(sideCmd({ cmd: 'set', controller: $('whatif-controller').value })));
  $('whatif-detection').addEventListener('change', () => send(sideCmd({ cmd: 'set', detection: $('whatif-detection').value })));
  $('status').textContent = 'ready';
}

main().catch((err) => { $('status').textContent = `error: ${err.message}`; console.error(err); });
