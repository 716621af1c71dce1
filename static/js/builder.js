// The scenario builder: every Scenario field (defaults and ranges from /api/scenario, the live
// defaults from live-defaults.json), the controller's parameters (from /api/controllers), every
// field checked here at once before anything is sent, and the API's messages beside each field.
import { api } from './api.js';

const LABELS = {
  grid: 'grid (rows × cols)', link_cells: 'link (cells)', q: 'q (veh/h per entry)', slow_fraction: 'f (slow share)',
  p_fast: 'p fast (braking)', p_slow: 'p slow (braking)', v_max: 'v_max (cells/s)', duration_s: 'duration (s)', seed: 'seed',
  controller: 'controller', detection: 'detection', setup_time_s: 'setup time τ (s)', min_green_s: 'min green (s)',
  entry: 'blocked entry', demand: 'q applies to', turn_left: 'left turns (share)', turn_right: 'right turns (share)',
  turn_gap_cells: 'turn gap (cells)', pocket_cells: 'left-turn pocket (cells)', keep_clear: "don't block the box",
};
const HELP = {
  grid: 'west–east streets × north–south streets; each crossing is an intersection',
  link_cells: 'cells per road link between two intersections (one cell ≈ 7.5 m)',
  q: 'arrivals per hour at every network entry (or for the whole network, see "q applies to")',
  slow_fraction: 'share of slow vehicles among the arrivals',
  p_fast: 'random braking probability of a fast vehicle each second (the Nagel–Schreckenberg p): 0 never brakes',
  p_slow: 'random braking probability of a slow vehicle each second; a high p makes it slow on average',
  v_max: 'top speed of both classes, cells per second',
  duration_s: 'simulated time of the run',
  seed: 'random seed; the same seed gives the same arrivals',
  controller: 'who sets the signals',
  detection: 'what the controller sees: rvd road-side detectors, vsn a vehicular sensor network',
  setup_time_s: 'all-red time τ between two greens',
  min_green_s: 'shortest green before a switch',
  entry: 'a vehicle arriving at a blocked entry: queues outside (queue) or is not generated (drop)',
  demand: 'per_entry: q at every entry; network: q for the whole network, split over the entries',
  turn_left: 'share of vehicles turning left at each intersection they reach (0: straight routes, the paper\'s grid)',
  turn_right: 'share of vehicles turning right at each intersection; left + right at most 1',
  turn_gap_cells: 'a turning vehicle yields while a conflicting priority vehicle is this close to its stop line',
  pocket_cells: 'a lane of its own for the left turns, this many cells before each stop line (0: one shared lane)',
  keep_clear: 'cell: a vehicle enters the box if the first cell after it is free (the paper\'s grid); room: also if the vehicles of its movement already in the box leave room for it',
};
const SKIP = new Set(['controller_params', 'record_decisions', 'network']);  // network: the API's and CLI's for now
const INTEGER = new Set(['grid', 'link_cells', 'v_max', 'duration_s', 'seed', 'setup_time_s', 'min_green_s',
  'turn_gap_cells', 'pocket_cells']);

const shown = (s) => JSON.stringify(String(s));
// the option that leaves a reading to the defaults rule (core/readings.py)
const byNetwork = (paper, physical) => `by the network (${paper} on the paper's grid, ${physical} beyond)`;
const fmtLimit = (x) => (Math.abs(x) >= 1e6 ? x.toExponential(0) : String(x));

// one number field: the same sentences as the service's ("q: must be between 0 and 3600 veh/h (got -5)")
export function checkNumber(name, text, { minimum, maximum, unit, integer }) {
  const raw = String(text).trim();
  const where = `${fmtLimit(minimum)} and ${fmtLimit(maximum)}${unit ? ` ${unit}` : ''}`;
  if (raw === '') return `${name}: a number between ${where} is needed (got nothing)`;
  const x = Number(raw);
  if (!Number.isFinite(x)) return `${name}: must be a number (got ${shown(raw)})`;
  if (integer && !Number.isInteger(x)) return `${name}: must be a whole number between ${where} (got ${raw})`;
  if (x < minimum || x > maximum) return `${name}: must be between ${where} (got ${raw})`;
  return null;
}

export class Builder {
  constructor(form) {
    this.form = form;
    this.fields = [];
    this.controllers = [];
    this.service = {};
    this.live = { scenario: {} };
  }

  async load() {
    const [schema, controllers, live] = await Promise.all([api('GET', '/api/scenario'), api('GET', '/api/controllers'),
      fetch('live-defaults.json').then((r) => (r.ok ? r.json() : {})).catch(() => ({}))]);
    this.service = schema.service || {};          // the service's own limits, when it sends them
    this.fields = schema.fields.filter((f) => !SKIP.has(f.name)).map((f) => ({ ...f, maximum: this.limitOf(f) }));
    this.controllers = controllers;
    this.live = { scenario: {}, ...live };
    this.render();
    return this;
  }

  // a field's largest value on this service: the tighter of the model's and the service's limit
  limitOf(f) {
    const cap = { grid: this.service.max_grid, duration_s: this.service.max_duration_s }[f.name];
    return cap !== undefined && f.maximum !== undefined ? Math.min(f.maximum, cap) : f.maximum;
  }

  field(name) { return this.fields.find((f) => f.name === name); }

  controller(name) { return this.controllers.find((c) => c.name === name); }

  // a controller parameter's default (e.g. sotl's θ, soc's saturation flow)
  paramDefault(controller, name) {
    const p = (this.controller(controller)?.params || []).find((x) => x.name === name);
    return p ? p.default : undefined;
  }

  render() {
    const f = this.form;
    f.innerHTML = '';
    for (const field of this.fields) {
      const row = document.createElement('div');
      row.className = 'field';
      const label = document.createElement('label');
      label.textContent = LABELS[field.name] || field.name;
      label.htmlFor = `f-${field.name}`;
      // a reading the defaults rule decides (field.physical): unset by default, so the network decides
      const value = this.live.scenario[field.name] ?? (field.physical ? '' : field.default);
      let input;
      if (field.choices) {
        input = document.createElement('select');
        if (field.physical) input.append(new Option(byNetwork(field.default, field.physical), '', false, value === ''));
        for (const c of field.choices) input.append(new Option(c, c, false, c === value));
      } else {
        input = document.createElement('input');
        if (field.name === 'grid') {
          input.value = `${value[0]}x${value[1]}`;
          input.inputMode = 'text';
        } else {   // text, not type=number: the page can then echo exactly what was typed ("abc", "1e")
          input.type = 'text';
          input.value = value;
          input.inputMode = INTEGER.has(field.name) ? 'numeric' : 'decimal';
          input.autocomplete = 'off';
        }
      }
      const range = field.minimum !== undefined ? ` (${fmtLimit(field.minimum)} … ${fmtLimit(field.maximum)}${field.unit ? ` ${field.unit}` : ''})` : '';
      label.title = input.title = `${HELP[field.name] || field.name}${range}`;
      input.id = `f-${field.name}`;
      input.name = field.name;
      const err = document.createElement('span');
      err.className = 'error';
      err.dataset.error = `scenario.${field.name}`;
      row.append(label, input, err);
      f.append(row);
    }
    const params = document.createElement('fieldset');
    params.id = 'controller-params';
    f.append(params);
    f.elements.controller.addEventListener('change', () => this.renderParams());
    this.renderParams();
  }

  renderParams() {
    const box = this.form.querySelector('#controller-params');
    const spec = this.controller(this.form.elements.controller.value);
    box.innerHTML = `<legend>${spec ? spec.name : ''} parameters</legend>`;
    if (!spec) return;
    const desc = document.createElement('p');
    desc.className = 'hint';
    desc.textContent = spec.description;
    box.append(desc);
    for (const p of spec.params) {
      const row = document.createElement('div');
      row.className = 'field';
      row.innerHTML = `<label for="p-${p.name}" title="${p.description}">${p.name}${p.unit ? ` (${p.unit})` : ''}</label>`;
      let input;
      if (p.choices) {  // a named option (a reading the paper leaves open)
        input = document.createElement('select');
        if (p.physical) input.append(new Option(byNetwork(p.default, p.physical), '', false, true));
        for (const c of p.choices) input.append(new Option(c, c, false, !p.physical && c === p.default));
        Object.assign(input, { id: `p-${p.name}`, title: p.description });
        input.dataset.choice = '1';
      } else {
        input = document.createElement('input');
        Object.assign(input, { type: 'text', inputMode: p.integer ? 'numeric' : 'decimal', autocomplete: 'off', id: `p-${p.name}`,
          value: p.default, title: `${p.description}: ${p.minimum} … ${p.maximum}${p.unit ? ` ${p.unit}` : ''}` });
      }
      input.dataset.param = p.name;
      const err = document.createElement('span');
      err.className = 'error';
      err.dataset.error = `scenario.controller_params.${p.name}`;
      row.append(input, err);
      box.append(row);
    }
  }

  // the scenario as the API takes it; values are sent as typed so that the API judges them
  scenario() {
    const out = { controller_params: {} };
    for (const field of this.fields) {
      const el = this.form.elements[field.name];
      if (field.name === 'grid') {
        const m = el.value.trim().toLowerCase().split(/[x×*, ]+/).map((s) => Number(s.trim()));
        out.grid = m.length === 2 && m.every(Number.isFinite) ? m : el.value;
      } else if (field.choices) {
        if (el.value !== '') out[field.name] = el.value;   // '': the defaults rule decides
      } else {
        out[field.name] = el.value === '' ? el.value : Number(el.value);
      }
    }
    for (const el of this.form.querySelectorAll('[data-param]')) {
      if (el.dataset.choice && el.value === '') continue;   // the defaults rule decides
      out.controller_params[el.dataset.param] = el.dataset.choice ? el.value : Number(el.value);
    }
    return out;
  }

  // every bad field at once, as [{key: 'scenario.q', msg}], in the service's words
  validate() {
    const errors = [];
    const add = (key, msg) => { if (msg) errors.push({ key, msg }); };
    for (const field of this.fields) {
      if (field.choices || field.minimum === undefined) continue;
      const el = this.form.elements[field.name];
      if (field.name === 'grid') {
        const raw = el.value.trim();
        const parts = raw.toLowerCase().split(/[x×*, ]+/);
        const max = field.maximum;
        if (parts.length !== 2 || parts.some((s) => s === '' || !Number.isInteger(Number(s)))) {
          add('scenario.grid', `grid: must be rows x cols, two whole numbers such as 4x4 (got ${shown(raw)})`);
        } else if (parts.some((s) => Number(s) < field.minimum || Number(s) > max)) {
          add('scenario.grid', `grid: rows and columns must be between ${field.minimum} and ${max}` +
            `${this.service.max_grid !== undefined ? ' on this service' : ''} (got ${raw})`);
        }
        continue;
      }
      add(`scenario.${field.name}`, checkNumber(field.name, el.value,
        { ...field, integer: INTEGER.has(field.name) }));
    }
    const vmax = Number(this.form.elements.v_max?.value);
    for (const name of ['p_fast', 'p_slow']) {
      const el = this.form.elements[name];
      if (el && Number(el.value) >= vmax && !errors.some((e) => e.key === `scenario.${name}`)) {
        add(`scenario.${name}`, `${name}: must be below v_max = ${vmax}, or vehicles would never move (got ${el.value})`);
      }
    }
    const spec = this.controller(this.form.elements.controller.value);
    for (const p of spec ? spec.params : []) {
      if (p.choices) continue;
      const el = this.form.querySelector(`[data-param="${p.name}"]`);
      if (el) add(`scenario.controller_params.${p.name}`, checkNumber(p.name, el.value, { ...p, integer: p.integer }));
    }
    return errors;
  }

  // show client-side errors beside their fields; returns the ones no field showed
  showList(errors) {
    const rest = [];
    for (const { key, msg } of errors) {
      const el = document.querySelector(`.error[data-error="${key}"]`);
      if (el) el.textContent = msg; else rest.push(msg);
    }
    return rest;
  }

  // mirror the running session in the form (what-if changes): the form shows what runs
  set(values) {
    for (const [name, v] of Object.entries(values)) {
      const el = this.form.elements[name];
      if (!el || el.value === String(v) || document.activeElement === el) continue;
      el.value = v;
      if (name === 'controller') this.renderParams();
    }
  }

  clearErrors(root = document) {
    for (const el of root.querySelectorAll('.error[data-error]')) el.textContent = '';
  }

  // show an ApiError's messages beside their fields; returns the messages nobody showed
  showErrors(err, prefix = []) {
    const rest = [];
    for (const { path, msg } of err.fields()) {
      const key = path.join('.');
      const el = document.querySelector(`.error[data-error="${key}"]`) ||
        document.querySelector(`.error[data-error="${[...prefix, ...path].join('.')}"]`);
      if (el) el.textContent = msg; else rest.push(msg);
    }
    if (!err.fields().length) rest.push(err.message);
    return rest;
  }
}
