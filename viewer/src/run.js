// The run folder as the page sees it: config, summary, the downsampled trajectory and the MPC log
// (column-major, injected as JSON by caravan::WriteReplay), with lookups by time.
import {
  add, chainFK, gaitAt, lastAtOrBefore, makeHeightFunction, nlerp, rotate, sub, swingFoot, swingIntervals, twoLinkJoint,
  unitreeLegFK, unitreeLegIK,
} from './kinematics.js';

export const FEET = ['LF', 'RF', 'LH', 'RH'];
/// The same legs in Unitree's names, whose joints the full-body plant records.
export const UNITREE_LEGS = ['FL', 'FR', 'RL', 'RR'];
/// Trajectory columns of a leg's joint angles [hip, thigh, calf] (full-body plant runs only).
export const legJointColumns = (robot, f) => ['hip', 'thigh', 'calf'].map((part) => `${robot}.${UNITREE_LEGS[f]}_${part}_joint.q`);

function asVec3(v, fallback) {
  return Array.isArray(v) && v.length >= 3 ? [Number(v[0]), Number(v[1]), Number(v[2])] : fallback.slice();
}
function num(v, fallback) {
  const x = Number(v);
  return Number.isFinite(x) ? x : fallback;
}
const finiteVec = (v, n) => Array.isArray(v) && v.length === n && v.every((c) => typeof c === 'number' && Number.isFinite(c));

// An arm chain as WriteReplay ships it (from the preset's URDF), checked; null when unusable.
function armChain(raw) {
  if (!raw || typeof raw !== 'object' || !Array.isArray(raw.joints) || raw.joints.length === 0) return null;
  if (!finiteVec(raw.root?.p, 3) || !finiteVec(raw.root?.q, 4) || !finiteVec(raw.hand, 3)) return null;
  const joints = raw.joints.map((j) => (typeof j?.name === 'string' && finiteVec(j.p, 3) && finiteVec(j.q, 4) && finiteVec(j.axis, 3)
    ? { name: j.name, p: j.p, q: j.q, axis: j.axis, type: j.type === 'prismatic' ? 'prismatic' : 'revolute' } : null));
  if (joints.includes(null)) return null;
  return { root: { p: raw.root.p, q: raw.root.q }, joints, hand: raw.hand };
}

class Table {
  constructor(raw) {
    this.names = raw?.columns ?? [];
    this.columns = new Map();
    // JSON has no NaN: the writer stores missing values as null. Numeric columns become typed arrays.
    (raw?.data ?? []).forEach((col, i) => {
      const numeric = col.every((v) => v === null || typeof v === 'number');
      this.columns.set(this.names[i], numeric ? Float64Array.from(col, (v) => (v === null ? NaN : v)) : col);
    });
    this.t = this.columns.get('t') ?? [];
    this.length = this.t.length;
  }
  has(name) { return this.columns.has(name); }
  col(name) { return this.columns.get(name) ?? null; }
  /// Value of a numeric column at time t, linearly interpolated (NaN when the column is absent).
  at(name, t) {
    const c = this.col(name);
    if (!c || this.length === 0) return NaN;
    const i = lastAtOrBefore(this.t, t);
    if (i < 0) return c[0] ?? NaN;
    if (i >= this.length - 1) return c[this.length - 1] ?? NaN;
    const s = (t - this.t[i]) / (this.t[i + 1] - this.t[i] || 1);
    const a = c[i] ?? NaN, b = c[i + 1] ?? NaN;
    return a + (b - a) * s;
  }
}

// Gait segments as [{start_time, name, period, duty_factor, phase_offset}], from either spelling
// ({at, gait, duty} is the scenario loader's; a single gait or a name is one segment from 0).
function gaitSegments(g) {
  const list = Array.isArray(g) ? g : g ? [g] : [];
  return list.map((s) => (typeof s === 'string' ? { start_time: 0, name: s } : {
    start_time: num(s.start_time ?? s.at ?? s.start, 0),
    name: String(s.name ?? s.gait ?? 'gait'),
    period: num(s.period, 0.5),
    duty_factor: num(s.duty_factor ?? s.duty, 1),
    phase_offset: s.phase_offset ?? [0, 0, 0, 0],
  })).sort((a, b) => a.start_time - b.start_time);
}

export class Run {
  constructor(data) {
    this.config = data.config ?? {};
    this.summary = data.summary ?? null;
    this.traj = new Table(data.trajectory);
    this.mpc = new Table(data.mpc);
    const cfg = this.config;
    this.robots = (cfg.robots ?? []).map((r, i) => this.#robot(r, i));
    // Robots in the trajectory without a config entry still get drawn (with default sizes).
    for (let i = this.robots.length + 1; this.traj.has(`robot${i}.p.x`); ++i) this.robots.push(this.#robot({}, i - 1));
    this.robotCount = this.robots.length;
    const pl = cfg.payload ?? {};
    this.payload = {
      size: asVec3(pl.size, [1, 0.15, 0.15]),
      // Handles: payload.handles[i] ({p, q}) or robots[i].handle ([x, y, z], payload frame).
      handles: (Array.isArray(pl.handles) && pl.handles.length ? pl.handles.map((h) => h?.p ?? h?.position ?? h)
        : (cfg.robots ?? []).map((r) => r.handle ?? [0, 0, 0])).map((p) => ({ p: asVec3(p, [0, 0, 0]) })),
      mass: num(pl.mass, 0),
    };
    this.t0 = this.traj.length ? this.traj.t[0] : 0;
    this.t1 = this.traj.length ? this.traj.t[this.traj.length - 1] : num(cfg.duration, 0);
    this.duration = this.t1 - this.t0;
    this.height = makeHeightFunction(cfg.terrain ?? { kind: 'flat', height: 0 });
    this.mpcRate = num(cfg.mpc?.rate ?? cfg.mpc_rate, NaN);
    this.budgetMs = Number.isFinite(this.mpcRate) && this.mpcRate > 0 ? 1000 / this.mpcRate : NaN;
    this.clearance = num(cfg.plant?.swing_clearance ?? cfg.swing_clearance ?? cfg.swing_height, 0.08);
    this.disturbances = (cfg.disturbances ?? []).map((d) => ({
      body: String(d.body ?? 'payload'),
      start: num(d.start ?? d.start_time ?? d.at, 0),
      duration: num(d.duration, 0),
      force: asVec3(d.force, [0, 0, 0]),
    }));
    const f = this.summary?.failure;
    this.failure = f && typeof f === 'object' ? {
      time: num(f.time, this.t1), check: String(f.check ?? 'failure'), body: String(f.body ?? ''), message: String(f.message ?? ''),
    } : null;
    this.#findSwings();
    this.#findJoints(Array.isArray(data.arm_chains) ? data.arm_chains : []);
  }

  // How each robot is drawn: from the recorded joint angles where the run has them (the full-body
  // plant writes robot<i>.<joint>.q), else by inverse kinematics. Legs need all 12 leg joints; the
  // arm needs its chain (shipped by WriteReplay from the preset's URDF) and every joint of it.
  #findJoints(chains) {
    this.robots.forEach((rb, i) => {
      const legs = FEET.map((_, f) => legJointColumns(rb.name, f));
      rb.legJoints = legs.every((cols) => cols.every((c) => this.traj.has(c))) ? legs : null;
      const chain = armChain(chains[i]);
      rb.arm = chain && chain.joints.every((j) => this.traj.has(`${rb.name}.${j.name}.q`)) ? chain : null;
      rb.drawn = { legs: rb.legJoints ? 'joints' : 'ik', arm: rb.arm ? 'joints' : 'ik' };
    });
  }

  #robot(r, i) {
    const name = `robot${i + 1}`;
    const hips = Array.isArray(r.hips) && r.hips.length === 4 ? r.hips.map((h) => asVec3(h, [0, 0, 0]))
      : [[0.2, 0.08, 0], [0.2, -0.08, 0], [-0.2, 0.08, 0], [-0.2, -0.08, 0]];
    return {
      name, label: r.name && r.name !== name ? `${name} (${r.name})` : name,
      preset: String(r.preset ?? ''),
      hips, bodySize: asVec3(r.body_size, [0.5, 0.2, 0.15]),
      thigh: num(r.thigh_length, 0.25), calf: num(r.calf_length, 0.25), hipOffset: num(r.hip_offset, 0),
      shoulder: asVec3(r.shoulder, [0.2, 0, 0.1]), armReach: num(r.arm_reach, 0.4),
      gait: gaitSegments(r.gait), phaseShift: num(r.phase_shift, 0),
    };
  }

  #findSwings() {
    const t = this.traj.t;
    this.swings = this.robots.map((rb) => FEET.map((foot) => {
      const c = this.traj.col(`${rb.name}.${foot}.contact`);
      return c ? swingIntervals(t, c) : [];
    }));
  }

  bodyName(i) { return i === 0 ? 'payload' : `robot${i}`; }

  position(body, t) {
    return [this.traj.at(`${body}.p.x`, t), this.traj.at(`${body}.p.y`, t), this.traj.at(`${body}.p.z`, t)];
  }

  orientation(body, t) {
    const tr = this.traj;
    if (!tr.has(`${body}.q.w`)) return [1, 0, 0, 0];
    const i = Math.max(0, lastAtOrBefore(tr.t, t));
    const j = Math.min(tr.length - 1, i + 1);
    const q = (k) => ['w', 'x', 'y', 'z'].map((c) => tr.col(`${body}.q.${c}`)[k]);
    const s = j > i ? Math.min(1, Math.max(0, (t - tr.t[i]) / (tr.t[j] - tr.t[i]))) : 0;
    return nlerp(q(i), q(j), s);
  }

  vec(prefix, t) {
    return [this.traj.at(`${prefix}.x`, t), this.traj.at(`${prefix}.y`, t), this.traj.at(`${prefix}.z`, t)];
  }

  rowVec(prefix, k) {
    const x = this.traj.col(`${prefix}.x`), y = this.traj.col(`${prefix}.y`), z = this.traj.col(`${prefix}.z`);
    return x && y && z ? [x[k], y[k], z[k]] : [NaN, NaN, NaN];
  }

  /// Contact flag of robot r's foot f at time t (the row at or before t).
  contact(r, f, t) {
    const c = this.traj.col(`${this.robots[r].name}.${FEET[f]}.contact`);
    if (!c) return true;
    return c[Math.max(0, lastAtOrBefore(this.traj.t, t))] > 0.5;
  }

  /// World position of robot r's foot f at time t: where it stands in stance, on the swing spline
  /// between liftoff and touchdown otherwise. Also returns whether it is in stance.
  foot(r, f, t) {
    const rb = this.robots[r];
    const prefix = `${rb.name}.${FEET[f]}.p`;
    if (this.contact(r, f, t)) return { p: this.vec(prefix, t), stance: true };
    const sw = this.swings[r][f].find((s) => t >= s.t0 && (Number.isNaN(s.t1) || t <= s.t1));
    if (!sw) return { p: this.vec(prefix, t), stance: false };
    const p0 = sw.i0 >= 0 ? this.rowVec(prefix, sw.i0) : this.rowVec(prefix, 0);
    let p1, t1 = sw.t1;
    if (sw.i1 >= 0) {
      p1 = this.rowVec(prefix, sw.i1);
    } else {
      // The run ends in swing: land on the latest planned foothold, after the gait's swing time.
      const g = gaitAt(rb.gait, sw.t0);
      const swingTime = g ? num(g.period, 0.5) * (1 - num(g.duty_factor, 0.5)) : 0.2;
      t1 = sw.t0 + Math.max(0.05, swingTime);
      const fh = this.foothold(r, f, t);
      p1 = fh ?? this.rowVec(prefix, this.traj.length - 1);
    }
    if (p0.some(Number.isNaN) || p1.some(Number.isNaN)) return { p: this.vec(prefix, t), stance: false };
    const tau = (t - sw.t0) / Math.max(1e-6, t1 - sw.t0);
    return { p: swingFoot(p0, p1, tau, this.clearance), stance: false };
  }

  /// Planned foothold of robot r's foot f in the latest MPC row at or before t (null when none).
  foothold(r, f, t) {
    const k = lastAtOrBefore(this.mpc.t, t);
    if (k < 0) return null;
    const prefix = `${this.robots[r].name}.${FEET[f]}.foothold`;
    const cx = this.mpc.col(`${prefix}.x`), cy = this.mpc.col(`${prefix}.y`), cz = this.mpc.col(`${prefix}.z`);
    if (!cx || !cy || !cz) return null;
    const p = [cx[k], cy[k], cz[k]];
    return p.every((v) => typeof v === 'number' && Number.isFinite(v)) ? p : null;
  }

  gaitName(r, t) {
    const g = gaitAt(this.robots[r].gait, t);
    return g ? String(g.name ?? 'gait') : '-';
  }

  activeDisturbances(t) {
    return this.disturbances.filter((d) => t >= d.start && t < d.start + d.duration);
  }

  /// The disturbance force on `body` recorded at time t (zero when not recorded).
  disturbanceForce(body, t) {
    if (!this.traj.has(`${body}.disturbance.f.x`)) return [0, 0, 0];
    // Zero-order hold: a push starts and ends sharply, interpolation would smear it.
    const k = Math.max(0, lastAtOrBefore(this.traj.t, t));
    return this.rowVec(`${body}.disturbance.f`, k);
  }

  /// Extent of everything that moves, for sizing the terrain and the camera.
  bounds() {
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity, z0 = Infinity, z1 = -Infinity;
    const take = (xs, ys, zs) => {
      if (!xs || !ys) return;
      for (let k = 0; k < xs.length; ++k) {
        const x = xs[k], y = ys[k];
        if (!Number.isFinite(x) || !Number.isFinite(y)) continue;
        x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
        const z = zs ? zs[k] : NaN;
        if (Number.isFinite(z)) { z0 = Math.min(z0, z); z1 = Math.max(z1, z); }
      }
    };
    for (let i = 0; i <= this.robotCount; ++i) {
      const b = this.bodyName(i);
      take(this.traj.col(`${b}.p.x`), this.traj.col(`${b}.p.y`), this.traj.col(`${b}.p.z`));
    }
    if (!Number.isFinite(x0)) { x0 = -1; x1 = 1; y0 = -1; y1 = 1; }
    if (!Number.isFinite(z0)) { z0 = 0; z1 = 1; }
    const half = Math.max(this.payload.size[0], this.payload.size[1]) / 2;
    return { x0: x0 - half, x1: x1 + half, y0: y0 - half, y1: y1 + half, z0, z1 };
  }

  /// Recorded joint angles [hip, thigh, calf] of robot r's leg f at time t, interpolated; null when
  /// the run has none (the single-rigid-body plant).
  legAngles(r, f, t) {
    const cols = this.robots[r].legJoints?.[f];
    return cols ? cols.map((c) => this.traj.at(c, t)) : null;
  }

  /// Robot r's leg f from its recorded joint angles at time t, world frame: {hip, thigh, knee, foot}
  /// (the hip, thigh and calf joints and the foot centre); null when the run has no joint angles.
  legFromJoints(r, f, t) {
    const angles = this.legAngles(r, f, t);
    if (!angles) return null;
    const rb = this.robots[r];
    const p = this.position(rb.name, t), q = this.orientation(rb.name, t);
    const hip = add(p, rotate(q, rb.hips[f]));
    const lateral = f % 2 === 0 ? rb.hipOffset : -rb.hipOffset;   // left legs LF, LH at +y
    const leg = unitreeLegFK(angles, lateral, rb.thigh, rb.calf);
    return { hip, thigh: add(hip, rotate(q, leg.thigh)), knee: add(hip, rotate(q, leg.knee)), foot: add(hip, rotate(q, leg.foot)) };
  }

  /// Robot r's leg f by inverse kinematics to the foot point `pf` (world; the recorded foot, or
  /// when not finite a foot under the thigh joint at 0.9 of the leg's length): the Unitree leg's
  /// angles when pf is within reach, else a straight leg stretched to pf, knee back. Same shape as
  /// legFromJoints.
  legFromIK(r, f, t, pf) {
    const rb = this.robots[r];
    const p = this.position(rb.name, t), q = this.orientation(rb.name, t);
    const hip = add(p, rotate(q, rb.hips[f]));
    const lateral = f % 2 === 0 ? rb.hipOffset : -rb.hipOffset;
    const foot = pf.every(Number.isFinite) ? pf : add(hip, rotate(q, [0, lateral, -(rb.thigh + rb.calf) * 0.9]));
    const local = rotate([q[0], -q[1], -q[2], -q[3]], sub(foot, hip));   // hip to foot, body frame
    const ik = unitreeLegIK(local, lateral, rb.thigh, rb.calf);
    if (ik.reachable) {
      const leg = unitreeLegFK(ik.angles, lateral, rb.thigh, rb.calf);
      return { hip, thigh: add(hip, rotate(q, leg.thigh)), knee: add(hip, rotate(q, leg.knee)), foot };
    }
    const thigh = add(hip, rotate(q, [0, lateral, 0]));
    return { hip, thigh, knee: twoLinkJoint(thigh, foot, rb.thigh, rb.calf, rotate(q, [-1, 0, 0])), foot };
  }

  /// Robot r's leg f at time t as drawn: from the joint angles when the run has them, else by IK to
  /// the foot; `ground` is the recorded (or swing-spline) foot point, where ground forces act.
  leg(r, f, t) {
    const { p: ground, stance } = this.foot(r, f, t);
    const joints = this.legFromJoints(r, f, t);
    return { ...(joints ?? this.legFromIK(r, f, t, ground)), ground, stance, fromJoints: joints !== null };
  }

  /// Robot r's arm from its recorded joint angles at time t, world frame: the chain's base, every
  /// joint and the hand's grasp point (last); null when the run has no arm angles or no chain.
  armFromJoints(r, t) {
    const rb = this.robots[r];
    if (!rb.arm) return null;
    const angles = rb.arm.joints.map((j) => this.traj.at(`${rb.name}.${j.name}.q`, t));
    const p = this.position(rb.name, t), q = this.orientation(rb.name, t);
    return chainFK(rb.arm.root, rb.arm.joints, angles, rb.arm.hand).map((v) => add(p, rotate(q, v)));
  }

  /// Hand position of robot r (on the payload's handle), world frame.
  hand(r, t) {
    const h = this.payload.handles[r];
    const p0 = this.position('payload', t);
    if (!h) return this.position(this.robots[r].name, t);
    return add(p0, rotate(this.orientation('payload', t), h.p));
  }
}
