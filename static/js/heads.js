// Signal heads, one per movement (issue 16): beside each approach's stop line, off the road on the
// right of the travel direction, up to three small discs, from the road outwards as the driver
// sees them left to right: left turn, straight, right turn. A head is green when its
// intersection's current stage (action) shows its movement green (the hello's stage_mv), red
// otherwise, and amber, like every head of the intersection, during setup time (all red). Large
// enough, a head carries a white arrow of its movement. On the two-phase grid every movement of a
// served approach is green together, so its three heads are.
import { COLORS } from './glyphs.js';

export const N_MOVEMENTS = 12;                        // μ = 3 d + τ (core.network)
export const TURN_NAMES = ['straight', 'left', 'right'];
// per travel direction d (S-, N-, E-, W-bound), canvas x east, y south: the unit vector of travel,
// the side the heads stand on (the right of travel) and the direction after each turn τ
const TRAVEL = [[0, 1], [0, -1], [1, 0], [-1, 0]];
const OUTWARD = [[-1, 0], [1, 0], [0, 1], [0, -1]];
const TURNED = [[0, 2, 3], [1, 3, 2], [2, 1, 0], [3, 0, 1]];     // core.network.TURNED
const RANK = [1, 0, 2];                               // τ → place from the road outwards: left, straight, right

// whether stage `s` of intersection i shows movement mv green
export function shows(hello, i, s, mv) {
  return hello.stage_mv[(i * hello.actions.length + s) * N_MOVEMENTS + mv] === 1;
}

// the heads of a network, once per hello: every movement some stage of its intersection shows green
export function movementHeads(hello) {
  const nA = hello.actions.length, out = [];
  for (let a = 0; a < hello.appr_cell.length; a++) {
    const i = a >> 2, d = a & 3;
    for (const turn of [1, 0, 2]) {
      const mv = 3 * d + turn;
      let any = false;
      for (let s = 0; s < nA && !any; s++) any = shows(hello, i, s, mv);
      if (any) out.push({ i, a, d, turn, mv, rank: RANK[turn] });
    }
  }
  return out;
}

// a head's state in a run now: 'setup' (amber), 'green' or 'red'
export function headState(hello, run, head) {
  if (run.sig_setup[head.i] > 0) return 'setup';
  return shows(hello, head.i, run.sig_action[head.i], head.mv) ? 'green' : 'red';
}

// draw the heads; returns what was drawn: {i, a, turn, mv, x, y, r, state, probe} in CSS pixels,
// `probe` a point of the disc in its state's colour (clear of the arrow and the ring: the tests read it)
export function drawHeads(g, hello, run, heads, px) {
  const xy = hello.cell_xy;
  const r = Math.max(1.8, Math.min(5, 0.42 * px));
  const step = Math.max(px, 2 * r + 1);
  const arrows = r >= 3.5;
  const out = [];
  g.lineWidth = 1;
  for (const h of heads) {
    const c = hello.appr_cell[h.a], [ox, oy] = OUTWARD[h.d], off = px + h.rank * step;
    const x = (xy[2 * c] + 0.5) * px + ox * off, y = (xy[2 * c + 1] + 0.5) * px + oy * off;
    const state = headState(hello, run, h);
    g.fillStyle = COLORS[state];
    g.strokeStyle = COLORS.head;
    g.beginPath();
    g.arc(x, y, r, 0, 2 * Math.PI);
    g.fill();
    g.stroke();
    const [vx, vy] = TRAVEL[h.d], [ux, uy] = TRAVEL[TURNED[h.d][h.turn]];
    let probe = [x, y];
    if (arrows) {
      drawArrow(g, x, y, r, [vx, vy], [ux, uy]);
      // beside the arrow: a straight one's side, a turn's other side
      probe = h.turn === 0 ? [x - 0.25 * r * vx - 0.5 * r * vy, y - 0.25 * r * vy + 0.5 * r * vx]
        : [x - 0.5 * r * ux, y - 0.5 * r * uy];
    }
    out.push({ i: h.i, a: h.a, turn: h.turn, mv: h.mv, x, y, r, state, probe });
  }
  return out;
}

// a white arrow in a head of radius r at (x, y): from behind along the travel direction v to the
// centre, then out along the direction after the movement u (straight: u = v)
function drawArrow(g, x, y, r, [vx, vy], [ux, uy]) {
  const tip = [x + 0.5 * r * ux, y + 0.5 * r * uy];
  g.strokeStyle = '#fff';
  g.lineWidth = Math.max(1, 0.25 * r);
  g.beginPath();
  g.moveTo(x - 0.5 * r * vx, y - 0.5 * r * vy);
  g.lineTo(x, y);
  g.lineTo(tip[0], tip[1]);
  g.moveTo(tip[0] - 0.3 * r * (ux - uy), tip[1] - 0.3 * r * (uy + ux));
  g.lineTo(tip[0], tip[1]);
  g.lineTo(tip[0] - 0.3 * r * (ux + uy), tip[1] - 0.3 * r * (uy - ux));
  g.stroke();
  g.lineWidth = 1;
}
