// Signal heads, one per movement (issue 16): beside each approach's stop line, off the road on the
// right of the travel direction, up to three small discs, from the road outwards as the driver
// sees them left to right: left turn, straight, right turn. A head is green when its
// intersection's current stage (action) shows its movement green (the hello's stage_mv), red
// otherwise, and amber, like every head of the intersection, during setup time (all red). Large
// enough, a head carries a white arrow of its movement. On the two-phase grid every movement of a
// served approach is green together, so its three heads are.
import { COLORS } from './glyphs.js';

export const TURN_NAMES = ['straight', 'left', 'right'];

// movements per intersection as stage_mv numbers them (3 per approach column: 12 on the grid)
export function movementWidth(hello) {
  return hello.stage_mv.length / Math.max(1, hello.n_intersections * hello.actions.length);
}

// whether stage `s` of intersection i shows movement mv green
export function shows(hello, i, s, mv) {
  return hello.stage_mv[(i * hello.actions.length + s) * movementWidth(hello) + mv] === 1;
}

// the heads of a network, once per hello, as the server computed them (hello.head_*:
// core.network.drawing.signal_heads): where each stands and which way its arrow points
export function movementHeads(hello) {
  const out = [], v = hello.head_vec;
  for (let h = 0; h < hello.head_int.length; h++) {
    out.push({ i: hello.head_int[h], a: hello.head_appr[h], turn: hello.head_turn[h], mv: hello.head_mv[h],
      rank: hello.head_rank[h], cell: hello.head_cell[h], out: [v[6 * h], v[6 * h + 1]],
      travel: [v[6 * h + 2], v[6 * h + 3]], exit: [v[6 * h + 4], v[6 * h + 5]] });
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
    const c = h.cell, [ox, oy] = h.out, off = px + h.rank * step;
    const x = (xy[2 * c] + 0.5) * px + ox * off, y = (xy[2 * c + 1] + 0.5) * px + oy * off;
    const state = headState(hello, run, h);
    g.fillStyle = COLORS[state];
    g.strokeStyle = COLORS.head;
    g.beginPath();
    g.arc(x, y, r, 0, 2 * Math.PI);
    g.fill();
    g.stroke();
    const [vx, vy] = h.travel, [ux, uy] = h.exit;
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
