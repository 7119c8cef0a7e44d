// Kinematic tracking for pictures (paper §IV-B, DESIGN §5): swing feet as cubic splines between
// liftoff and touchdown, legs and the arm by two-link inverse kinematics, and, for runs of the
// full-body plant, the recorded joint angles through forward kinematics (Unitree legs, the arm's
// URDF chain). Pure functions on plain [x, y, z] arrays, so that node can test them without a
// browser.

export const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
export const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
export const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
export const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const norm = (a) => Math.sqrt(dot(a, a));
export const lerp3 = (a, b, s) => [a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s, a[2] + (b[2] - a[2]) * s];

/// Rotates v by the unit quaternion q = [w, x, y, z] (body to world).
export function rotate(q, v) {
  const [w, x, y, z] = q;
  const tx = 2 * (y * v[2] - z * v[1]);
  const ty = 2 * (z * v[0] - x * v[2]);
  const tz = 2 * (x * v[1] - y * v[0]);
  return [v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx)];
}

/// Hamilton product a b of quaternions [w, x, y, z] (b applied first, then a).
export function qmul(a, b) {
  return [
    a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
    a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
    a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
    a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
  ];
}

/// The rotation by `angle` [rad] about `axis` (normalized here) as a quaternion [w, x, y, z].
export function axisAngle(axis, angle) {
  const n = norm(axis) || 1;
  const s = Math.sin(angle / 2) / n;
  return [Math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s];
}

/// Normalized linear interpolation of two unit quaternions [w, x, y, z], taking the short way.
export function nlerp(a, b, s) {
  const sign = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < 0 ? -1 : 1;
  const q = [0, 1, 2, 3].map((i) => a[i] + (sign * b[i] - a[i]) * s);
  const n = Math.hypot(q[0], q[1], q[2], q[3]) || 1;
  return q.map((c) => c / n);
}

/// Cubic ease 3s^2 - 2s^3: zero slope at both ends.
export const smoothstep = (s) => {
  const u = Math.min(1, Math.max(0, s));
  return u * u * (3 - 2 * u);
};

/// Swing-foot position at normalized swing time tau in [0, 1] from the liftoff point p0 to the
/// touchdown point p1: cubic splines with zero velocity at both ends; in z two cubic pieces rise to
/// `clearance` above the higher end point at mid-swing and come down with zero vertical velocity.
export function swingFoot(p0, p1, tau, clearance) {
  const u = Math.min(1, Math.max(0, tau));
  const s = smoothstep(u);
  const x = p0[0] + (p1[0] - p0[0]) * s;
  const y = p0[1] + (p1[1] - p0[1]) * s;
  const apex = Math.max(p0[2], p1[2]) + clearance;
  const z = u < 0.5 ? p0[2] + (apex - p0[2]) * smoothstep(2 * u) : apex + (p1[2] - apex) * smoothstep(2 * u - 1);
  return [x, y, z];
}

/// Knee (or elbow) of a two-link chain from `root` to `tip` with link lengths l1, l2, bent towards
/// `bend` (a world direction; only its part orthogonal to root->tip counts). Out of reach, the chain
/// is drawn straight along root->tip with the links stretched in proportion, so the tip stays put.
export function twoLinkJoint(root, tip, l1, l2, bend) {
  const d = sub(tip, root);
  const L = norm(d);
  if (L < 1e-9) return add(root, scale(bend, l1 / (norm(bend) || 1)));
  const u = scale(d, 1 / L);
  if (L >= l1 + l2) return add(root, scale(d, l1 / (l1 + l2)));
  const a = (l1 * l1 - l2 * l2 + L * L) / (2 * L);
  const h = Math.sqrt(Math.max(0, l1 * l1 - a * a));
  let n = sub(bend, scale(u, dot(bend, u)));
  let nn = norm(n);
  if (nn < 1e-9) {  // bend parallel to the chain: any orthogonal direction will do
    n = Math.abs(u[2]) < 0.9 ? [-u[1], u[0], 0] : [0, -u[2], u[1]];
    nn = norm(n);
  }
  return add(add(root, scale(u, a)), scale(n, h / nn));
}

/// Forward kinematics of a Unitree leg (A1, Aliengo, Laikago): the hip joint turns about the
/// trunk's x axis (abduction, `hip`), the thigh joint sits `lateral` from it along the hip frame's
/// y (+hip_offset on the left legs, -hip_offset on the right ones), the thigh and calf joints turn
/// about y (`thigh`, `calf`; a positive thigh angle swings the leg backwards under the body, so
/// the knee points back), the calf joint is `l1` below the thigh joint and the foot `l2` below the
/// calf joint. Points relative to the hip joint, trunk axes: {thigh: the thigh joint, knee, foot}.
/// At hip 0, thigh a, calf -2a with l1 = l2 the foot is under the thigh joint at -(l1 + l2) cos a.
export function unitreeLegFK([hip, thigh, calf], lateral, l1, l2) {
  const ch = Math.cos(hip), sh = Math.sin(hip);
  const rx = (v) => [v[0], ch * v[1] - sh * v[2], sh * v[1] + ch * v[2]];   // Rx(hip) v
  const t = [0, lateral, 0];
  const k = [-l1 * Math.sin(thigh), lateral, -l1 * Math.cos(thigh)];    // Ry(thigh) (0, 0, -l1), hip frame
  const f = [k[0] - l2 * Math.sin(thigh + calf), lateral, k[2] - l2 * Math.cos(thigh + calf)];
  return { thigh: rx(t), knee: rx(k), foot: rx(f) };
}

/// Inverse of unitreeLegFK: the angles [hip, thigh, calf] that put the foot at `p` (relative to the
/// hip joint, trunk axes), foot below the thigh joint in the hip frame and knee back (calf <= 0).
/// `reachable` is false when no angles reach p; the angles then point the leg at p, stretched or
/// folded as far as it goes.
export function unitreeLegIK(p, lateral, l1, l2) {
  const ryz = Math.hypot(p[1], p[2]);
  const reachable0 = ryz >= Math.abs(lateral) - 1e-12;
  // In the hip frame the foot is at (x, lateral, z) with z = -sqrt(|p_yz|^2 - lateral^2).
  const z = -Math.sqrt(Math.max(0, ryz * ryz - lateral * lateral));
  const hip = Math.atan2(p[2], p[1]) - Math.atan2(z, lateral);
  // The sagittal two-link chain from the thigh joint to (x, z): X = -x, Z = -z, angles from -z.
  const X = -p[0], Z = -z;
  const L2 = X * X + Z * Z;
  const c = (L2 - l1 * l1 - l2 * l2) / (2 * l1 * l2);
  const calf = -Math.acos(Math.min(1, Math.max(-1, c)));
  const thigh = Math.atan2(X, Z) - Math.atan2(l2 * Math.sin(calf), l1 + l2 * Math.cos(calf));
  const wrap = (a) => Math.atan2(Math.sin(a), Math.cos(a));
  return { angles: [wrap(hip), wrap(thigh), calf], reachable: reachable0 && Math.abs(c) <= 1 + 1e-9 };
}

/// Forward kinematics of a serial chain (an arm as WriteReplay ships it from the URDF): `root`
/// {p, q} is the chain's base frame in the parent frame, each joint {p, q, axis, type} its origin
/// in the previous joint's frame (fixed joints folded in) and its axis there; `angles` one value per
/// joint (revolute [rad], prismatic [m]). Returns the origin of the base and of every joint, then
/// the tip `tip` (a point in the last joint's frame), all in the parent frame.
export function chainFK(root, joints, angles, tip) {
  let p = root.p, q = root.q;
  const points = [p];
  joints.forEach((j, k) => {
    p = add(p, rotate(q, j.p));
    q = qmul(q, j.q);
    points.push(p);
    const a = angles[k];
    if (j.type === 'prismatic') p = add(p, rotate(q, scale(j.axis, a)));
    else q = qmul(q, axisAngle(j.axis, a));
  });
  points.push(add(p, rotate(q, tip)));
  return points;
}

/// Liftoff/touchdown intervals of one foot from its contact flags: [{t0, t1, i0, i1}] where i0 is
/// the last stance row before the swing and i1 the first stance row after it (-1 when the run
/// ends in swing; t1 is then NaN). A foot in swing at the first row has i0 = -1.
export function swingIntervals(t, contact) {
  const out = [];
  let open = null;
  for (let k = 0; k < contact.length; ++k) {
    const c = contact[k] > 0.5;
    if (!c && open === null) open = { t0: k > 0 ? t[k - 1] : t[0], i0: k - 1 };
    if (c && open !== null) {
      out.push({ t0: open.t0, t1: t[k], i0: open.i0, i1: k });
      open = null;
    }
  }
  if (open !== null) out.push({ t0: open.t0, t1: NaN, i0: open.i0, i1: -1 });
  return out;
}

/// Index of the last element of the sorted array `a` that is <= x (-1 when x < a[0]).
export function lastAtOrBefore(a, x) {
  let lo = 0, hi = a.length - 1;
  if (hi < 0 || x < a[0]) return -1;
  if (x >= a[hi]) return hi;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (a[mid] <= x) lo = mid; else hi = mid;
  }
  return lo;
}

/// The gait segment of a robot in force at time t: the last with start_time <= t (else the first).
export function gaitAt(segments, t) {
  if (!Array.isArray(segments) || segments.length === 0) return null;
  let seg = segments[0];
  for (const s of segments) if (Number(s.start_time ?? 0) <= t) seg = s;
  return seg;
}

/// Terrain height z_g(x, y) for the config's terrain object: flat, the logistic ramp (17)
/// z = base + H / (1 + exp(-4 kappa (x - x_g) / H)), or a height field interpolated like the
/// library (Catmull-Rom, mirrored ghost nodes, border value held outside the grid).
export function makeHeightFunction(terrain) {
  const kind = terrain?.kind ?? 'flat';
  if (kind === 'ramp') {
    const H = Number(terrain.H ?? terrain.height ?? 1), kappa = Number(terrain.kappa ?? 1);
    const xg = Number(terrain.x_g ?? terrain.xg ?? 0), base = Number(terrain.base ?? 0);
    return (x) => {
      const e = -4 * kappa * (x - xg) / H;
      return e > 0 ? base + H * Math.exp(-e) / (1 + Math.exp(-e)) : base + H / (1 + Math.exp(e));
    };
  }
  if (kind === 'heightfield' || kind === 'height_field') {
    const [ox, oy] = terrain.origin ?? [0, 0];
    const h = Number(terrain.spacing ?? 1), nx = Number(terrain.nx), ny = Number(terrain.ny);
    const z = terrain.heights ?? [];
    const node = (ix, iy) => {
      // Ghost nodes mirror the inner ones: index -1 -> 1, nx -> nx - 2.
      if (ix < 0) ix = -ix; if (ix > nx - 1) ix = 2 * (nx - 1) - ix;
      if (iy < 0) iy = -iy; if (iy > ny - 1) iy = 2 * (ny - 1) - iy;
      ix = Math.min(nx - 1, Math.max(0, ix)); iy = Math.min(ny - 1, Math.max(0, iy));
      return Number(z[iy * nx + ix] ?? 0);
    };
    const cr = (p0, p1, p2, p3, s) => p1 + 0.5 * s * (p2 - p0 + s * (2 * p0 - 5 * p1 + 4 * p2 - p3 + s * (3 * (p1 - p2) + p3 - p0)));
    return (x, y) => {
      if (!(nx >= 2 && ny >= 2)) return 0;
      const gx = Math.min(nx - 1, Math.max(0, (x - ox) / h));
      const gy = Math.min(ny - 1, Math.max(0, (y - oy) / h));
      const ix = Math.min(nx - 2, Math.floor(gx)), iy = Math.min(ny - 2, Math.floor(gy));
      const sx = gx - ix, sy = gy - iy;
      const rows = [-1, 0, 1, 2].map((j) => cr(node(ix - 1, iy + j), node(ix, iy + j), node(ix + 1, iy + j), node(ix + 2, iy + j), sx));
      return cr(rows[0], rows[1], rows[2], rows[3], sy);
    };
  }
  const height = Number(terrain?.height ?? 0);
  return () => height;
}

/// Clips a convex polygon [[x, y], ...] by the half-plane a x + b y + c <= 0 (Sutherland-Hodgman).
export function clipPolygon(poly, a, b, c) {
  const out = [];
  const f = (p) => a * p[0] + b * p[1] + c;
  for (let i = 0; i < poly.length; ++i) {
    const p = poly[i], q = poly[(i + 1) % poly.length];
    const fp = f(p), fq = f(q);
    if (fp <= 0) out.push(p);
    if ((fp < 0 && fq > 0) || (fp > 0 && fq < 0)) {
      const s = fp / (fp - fq);
      out.push([p[0] + (q[0] - p[0]) * s, p[1] + (q[1] - p[1]) * s]);
    }
  }
  return out;
}

/// Clips the line a x + b y + c = 0 to the box [x0, x1] x [y0, y1]: its two end points, or null.
export function clipLineToBox(a, b, c, x0, x1, y0, y1) {
  const n2 = a * a + b * b;
  if (!(n2 > 0)) return null;
  const p = [-a * c / n2, -b * c / n2];   // the point of the line nearest the origin
  const d = [-b / Math.sqrt(n2), a / Math.sqrt(n2)];
  let s0 = -Infinity, s1 = Infinity;
  for (const [pi, di, lo, hi] of [[p[0], d[0], x0, x1], [p[1], d[1], y0, y1]]) {
    if (Math.abs(di) < 1e-12) {
      if (pi < lo || pi > hi) return null;
    } else {
      const ta = (lo - pi) / di, tb = (hi - pi) / di;
      s0 = Math.max(s0, Math.min(ta, tb));
      s1 = Math.min(s1, Math.max(ta, tb));
    }
  }
  if (!(s1 > s0)) return null;
  return [[p[0] + d[0] * s0, p[1] + d[1] * s0], [p[0] + d[0] * s1, p[1] + d[1] * s1]];
}

/// "Nice" tick positions covering [lo, hi], about `count` of them.
export function niceTicks(lo, hi, count = 5) {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / Math.max(1, count);
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) ?? 10 * mag;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) ticks.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  // A round step can leave a short axis with one label: ask for more until there are three.
  if (ticks.length < 3 && count < 64) return niceTicks(lo, hi, count * 2);
  return ticks;
}
