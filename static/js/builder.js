// The scenario builder: every Scenario field (defaults and ranges from /api/scenario), the
// controller's parameters (from /api/controllers), and the API's messages beside each field.
import { api } from './api.js';

const LABELS = {
  grid: 'grid (rows × cols)', link_cells: 'link (cells)', q: 'q (veh/h per entry)', slow_fraction: 'f (slow share)',
  p_fast: 'p fast', p_slow: 'p slow', v_max: 'v_max (cells/s)', duration_s: 'duration (s)', seed: 'seed',
  controller: 'controller', detection: 'detection', setup_time_s: 'setup time τ (s)', min_green_s: 'min green (s)',
  entry: 'blocked entry', demand: 'q applies to',
};
const SKIP = new Set(['controller_params', 'record_decisions']);

export class Builder {
  constructor(form) {
    this.form = form;
    this.fields = [];
    this.controllers = [];
  }

  async load() {
    const [schema, controllers] = await Promise.all([api('GET', '/api/scenario'), api('GET', '/api/controllers')]);
    this.fields = schema.fields.filter((f) => !SKIP.has(f.name));
    this.controllers = controllers;
    this.render();
    return this;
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
      let input;
      if (field.choices) {
        input = document.createElement('select');
        for (const c of field.choices) input.append(new Option(c, c, false, c === field.default));
      } else {
        input = document.createElement('input');
        if (field.name === 'grid') {
          input.value = `${field.default[0]}x${field.default[1]}`;
        } else {
          input.type = 'number';
          input.value = field.default;
          if (field.minimum !== undefined) { input.min = field.minimum; input.max = field.maximum; }
          input.step = Number.isInteger(field.default) && !['q'].includes(field.name) ? 1 : 'any';
        }
        if (field.minimum !== undefined) input.title = `${field.minimum} … ${field.maximum} ${field.unit || ''}`;
      }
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
    const spec = this.controllers.find((c) => c.name === this.form.elements.controller.value);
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
        for (const c of p.choices) input.append(new Option(c, c, false, c === p.default));
        Object.assign(input, { id: `p-${p.name}`, title: p.description });
        input.dataset.choice = '1';
      } else {
        input = document.createElement('input');
        Object.assign(input, { type: 'number', id: `p-${p.name}`, value: p.default, min: p.minimum, max: p.maximum,
          step: p.integer ? 1 : 'any', title: `${p.description}: ${p.minimum} … ${p.maximum}` });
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
        const m = el.value.trim().toLowerCase().split('x').map((s) => Number(s.trim()));
        out.grid = m.length === 2 && m.every(Number.isFinite) ? m : el.value;
      } else if (field.choices) {
        out[field.name] = el.value;
      } else {
        out[field.name] = el.value === '' ? el.value : Number(el.value);
      }
    }
    for (const el of this.form.querySelectorAll('[data-param]')) {
      out.controller_params[el.dataset.param] = el.dataset.choice ? el.value : Number(el.value);
    }
    return out;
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
