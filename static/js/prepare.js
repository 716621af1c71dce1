// "Preparing the simulator for first use": while a live session waits for the kernels of its
// controller (the session says so: {"type": "status", "state": "compiling", ...}), an overlay over
// the views instead of an empty canvas, with the warm-up's progress from GET /api/health, polled
// about once a second while that controller compiles; it goes when the frames start.
import { api } from './api.js';

const PREFIX = 'Preparing the simulator for first use';
const POLL_MS = 1000;

// "compiling soc2m (about 40 s left)"; "compiling soc2m, then fixed (...)" while another comes first
export function prepareText(controller, compiling, etaS) {
  const what = !compiling || compiling === controller ? controller : `${compiling}, then ${controller}`;
  const left = Number.isFinite(etaS) ? ` (about ${Math.max(1, Math.round(etaS))} s left)` : '';
  return `${PREFIX}: compiling ${what}${left}`;
}

export class Preparing {
  constructor(container) {
    this.container = container;
    this.el = document.createElement('div');
    this.el.className = 'prepare';
    this.el.id = 'prepare';
    this.el.hidden = true;
    this.el.setAttribute('role', 'status');
    this.el.innerHTML = '<div class="prepare-card"><p id="prepare-text"></p>' +
      '<progress id="prepare-bar" max="1" aria-label="compiled so far"></progress>' +
      '<p class="hint">The simulator\'s kernels are compiled once on this machine; later runs start at once.</p></div>';
    this.text = this.el.querySelector('#prepare-text');
    this.bar = this.el.querySelector('#prepare-bar');
    this.timer = null;
    this.controller = null;
    this.polls = 0;           // health answers read (the tests look at it)
  }

  // the views are built again at every start: the overlay goes back into their container
  attach() { if (this.el.parentNode !== this.container) this.container.append(this.el); }

  get visible() { return !this.el.hidden; }

  // a status message of the session: compiling (show, poll) or running (the frames follow)
  onStatus(msg) {
    if (msg.state === 'running') { this.starting(); return; }
    if (msg.state !== 'compiling') return;
    this.controller = msg.controller;
    this.render(prepareText(msg.controller, msg.compiling, msg.eta_s), msg.done);
    this.attach();
    this.el.hidden = false;
    this.container.classList.add('preparing');
    if (!this.timer) this.poll();
  }

  render(text, done) {
    if (this.text.textContent !== text) this.text.textContent = text;
    if (Number.isFinite(done)) this.bar.value = Math.max(0, Math.min(1, done));
    else this.bar.removeAttribute('value');   // indeterminate: nobody knows how far it is
  }

  // the kernels are there: the first frame is on its way
  starting() {
    this.stop();
    if (!this.el.hidden) this.render(`${PREFIX}: ready, starting…`, 1);
  }

  hide() {
    this.stop();
    this.el.hidden = true;
    this.container.classList.remove('preparing');
  }

  stop() {
    clearTimeout(this.timer);
    this.timer = null;
  }

  // GET /api/health while the controller is pending there; stops when it is ready (or not the
  // warm-up's to compile: the session compiles it itself and its own message stays)
  async poll() {
    this.timer = -1;
    let again = false;
    try {
      const { kernels } = await api('GET', '/api/health');
      this.polls++;
      const pending = kernels && kernels.pending && kernels.pending[this.controller];
      if (this.timer === null) return;                   // hidden meanwhile
      if (pending) {
        this.render(prepareText(this.controller, kernels.controller, pending.eta_s), pending.done);
        again = true;
      } else if (kernels && kernels.ready.includes(this.controller)) {
        this.starting();
      }
    } catch (err) {
      again = this.timer !== null;                       // the service is busy: try again
    }
    if (again && this.timer !== null) this.timer = setTimeout(() => this.poll(), POLL_MS);
    else this.timer = null;
  }
}
