// The page's kinematics and run lookups in node (no browser): swing splines, two-link IK, liftoff
// and touchdown detection, terrain heights, clipping, and the Run model on a tiny data set.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  clipLineToBox, clipPolygon, gaitAt, lastAtOrBefore, makeHeightFunction, niceTicks, norm, nlerp, rotate, sub,
  swingFoot, swingIntervals, twoLinkJoint,
} from '../../src/kinematics.js';
import { Run } from '../../src/run.js';

const close = (a, b, tol = 1e-9) => assert.ok(Math.abs(a - b) <= tol, `${a} != ${b}`);
const close3 = (a, b, tol = 1e-9) => a.forEach((v, i) => close(v, b[i], tol));

test('swing foot starts and ends at the contact points with zero velocity and peaks at the clearance', () => {
  const p0 = [0, 0, 0.1], p1 = [0.3, 0.1, 0.0];
  close3(swingFoot(p0, p1, 0, 0.08), p0);
  close3(swingFoot(p0, p1, 1, 0.08), p1);
  close(swingFoot(p0, p1, 0.5, 0.08)[2], 0.1 + 0.08);
  const h = 1e-6;
  for (const tau of [0, 1]) {
    const a = swingFoot(p0, p1, Math.max(0, tau - h), 0.08), b = swingFoot(p0, p1, Math.min(1, tau + h), 0.08);
    assert.ok(norm(sub(b, a)) / h < 1e-4, `velocity at tau = ${tau}`);
  }
  // Never below the lower end point, monotone in x.
  let x = -Infinity;
  for (let k = 0; k <= 100; ++k) {
    const p = swingFoot(p0, p1, k / 100, 0.08);
    assert.ok(p[2] >= 0 - 1e-12);
    assert.ok(p[0] >= x);
    x = p[0];
  }
});

test('two-link joint keeps both link lengths and bends towards the requested side', () => {
  const hip = [0, 0, 0.45], foot = [0.05, 0, 0.0];
  const knee = twoLinkJoint(hip, foot, 0.25, 0.25, [-1, 0, 0]);
  close(norm(sub(knee, hip)), 0.25);
  close(norm(sub(foot, knee)), 0.25);
  assert.ok(knee[0] < (hip[0] + foot[0]) / 2, 'knee points backwards');
  // Out of reach: straight, the tip stays where it is.
  const far = [0, 0, -0.6];
  const k2 = twoLinkJoint([0, 0, 0], far, 0.25, 0.25, [-1, 0, 0]);
  close3(k2, [0, 0, -0.3]);
  // Bend parallel to the chain still gives a valid joint.
  const k3 = twoLinkJoint([0, 0, 0], [0, 0, -0.3], 0.25, 0.25, [0, 0, 1]);
  close(norm(k3), 0.25);
});

test('swing intervals are found from the contact flags', () => {
  const t = [0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
  const c = [1, 1, 0, 0, 1, 1, 0];
  assert.deepEqual(swingIntervals(t, c), [
    { t0: 0.1, t1: 0.4, i0: 1, i1: 4 },
    { t0: 0.5, t1: NaN, i0: 5, i1: -1 },
  ]);
  assert.deepEqual(swingIntervals(t, [1, 1, 1, 1, 1, 1, 1]), []);
});

test('lookups by time', () => {
  const a = [0, 1, 2, 3];
  assert.equal(lastAtOrBefore(a, -1), -1);
  assert.equal(lastAtOrBefore(a, 0), 0);
  assert.equal(lastAtOrBefore(a, 1.5), 1);
  assert.equal(lastAtOrBefore(a, 9), 3);
  const segs = [{ start_time: 0, name: 'stand' }, { start_time: 2, name: 'trot' }];
  assert.equal(gaitAt(segs, 1.9).name, 'stand');
  assert.equal(gaitAt(segs, 2).name, 'trot');
});

test('terrain heights: flat, the logistic ramp (17) and a height field', () => {
  close(makeHeightFunction({ kind: 'flat', height: 0.2 })(3, 4), 0.2);
  const ramp = makeHeightFunction({ kind: 'ramp', H: 1.6, kappa: 0.8, x_g: 2, base: 0.1 });
  close(ramp(2, 0), 0.1 + 0.8);
  close(ramp(-1e6, 0), 0.1);
  close(ramp(1e6, 0), 1.7);
  const h = 1e-6;
  close((ramp(2 + h, 0) - ramp(2 - h, 0)) / (2 * h), 0.8, 1e-6);  // slope kappa at x_g
  const field = makeHeightFunction({ kind: 'heightfield', origin: [1, 2], spacing: 0.5, nx: 3, ny: 2, heights: [0, 1, 2, 3, 4, 5] });
  close(field(1, 2), 0);
  close(field(1.5, 2), 1);
  close(field(2, 2.5), 5);
  close(field(-10, -10), 0);   // border value held outside
  close(field(10, 10), 5);
});

test('region polygons and ditch lines are clipped to the terrain box', () => {
  const box = [[0, 0], [4, 0], [4, 4], [0, 4]];
  const strip = clipPolygon(clipPolygon(box, 1, 0, -1), -1, 0, 0.5);  // 0.5 <= x <= 1
  const xs = strip.map((p) => p[0]);
  close(Math.min(...xs), 0.5);
  close(Math.max(...xs), 1);
  const seg = clipLineToBox(1, 0, -2, 0, 4, 0, 4);  // x = 2
  close3([...seg[0], 0], [2, 0, 0]);
  close3([...seg[1], 0], [2, 4, 0]);
  assert.equal(clipLineToBox(1, 0, -9, 0, 4, 0, 4), null);
});

test('ticks are round and cover the range', () => {
  assert.deepEqual(niceTicks(0, 8, 4), [0, 2, 4, 6, 8]);
  const t = niceTicks(-0.013, 0.021, 5);
  assert.ok(t.length >= 3 && t[0] >= -0.013 && t[t.length - 1] <= 0.021);
});

test('quaternion helpers', () => {
  const qz = [Math.cos(Math.PI / 4), 0, 0, Math.sin(Math.PI / 4)];  // 90 deg about z
  close3(rotate(qz, [1, 0, 0]), [0, 1, 0]);
  const half = nlerp([1, 0, 0, 0], qz, 0.5);
  close(Math.hypot(...half), 1);
  close3(rotate(half, [1, 0, 0]), [Math.SQRT1_2, Math.SQRT1_2, 0]);
  close3(nlerp([1, 0, 0, 0], [-1, 0, 0, 0], 0.5), [1, 0, 0, 0]);  // the short way round
});

test('Run finds swings, footholds, handles and gaits in the loader spelling', () => {
  const t = [0, 0.1, 0.2, 0.3, 0.4];
  const columns = ['t', 'payload.p.x', 'payload.p.y', 'payload.p.z', 'robot1.p.x', 'robot1.p.y', 'robot1.p.z',
    'robot1.LF.contact', 'robot1.LF.p.x', 'robot1.LF.p.y', 'robot1.LF.p.z'];
  const data = [t, [0, 0, 0, 0, 0], [0, 0, 0, 0, 0], [0.8, 0.8, 0.8, 0.8, 0.8], [-1, -1, -1, -1, -1], [0, 0, 0, 0, 0],
    [0.4, 0.4, 0.4, 0.4, 0.4], [1, 0, 0, 1, 1], [0, 0.1, 0.2, 0.3, 0.3], [0, 0, 0, 0, 0], [0, 0.05, 0.05, 0, 0]];
  const run = new Run({
    config: {
      robots: [{ handle: [-0.9, 0, 0], gait: [{ at: 0, gait: 'stand', period: 0.5, duty: 1 }, { at: 0.05, gait: 'trot', period: 0.5, duty: 0.6 }] }],
      plant: { swing_clearance: 0.1 }, mpc: { rate: 50 },
      disturbances: [{ body: 'robot1', at: 0.1, duration: 0.2, force: [0, 50, 0] }],
    },
    summary: { outcome: 'failed', failure: { check: 'fallen', body: 'robot1', time: 0.4, message: 'fell' } },
    trajectory: { columns, data },
    mpc: { columns: ['t', 'robot1.LF.foothold.x', 'robot1.LF.foothold.y', 'robot1.LF.foothold.z', 'time.total_ms'], data: [[0, 0.2], [null, 0.3], [null, 0], [null, 0], [1, 2]] },
  });
  assert.equal(run.robotCount, 1);
  close(run.budgetMs, 20);
  assert.equal(run.gaitName(0, 0.01), 'stand');
  assert.equal(run.gaitName(0, 0.2), 'trot');
  assert.equal(run.activeDisturbances(0.15).length, 1);
  assert.equal(run.failure.check, 'fallen');
  close3(run.hand(0, 0.2), [-0.9, 0, 0.8]);
  // Swing from t = 0 (last stance row) to 0.3 (touchdown row) between the recorded end points.
  const mid = run.foot(0, 0, 0.15);
  assert.equal(mid.stance, false);
  close3(mid.p, [0.15, 0, 0.1]);  // the recorded mid-swing 0.05 is replaced by the spline
  assert.deepEqual(run.foot(0, 0, 0.35), { p: [0.3, 0, 0], stance: true });
  assert.equal(run.foothold(0, 0, 0.1), null);   // null in JSON means none
  close3(run.foothold(0, 0, 0.25), [0.3, 0, 0]);
});
