// The page's kinematics and run lookups in node (no browser): swing splines, two-link IK, the
// Unitree leg's and the arm chain's forward kinematics from joint angles, liftoff and touchdown
// detection, terrain heights, clipping, and the Run model on tiny data sets.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  add, axisAngle, chainFK, clipLineToBox, clipPolygon, gaitAt, lastAtOrBefore, makeHeightFunction, niceTicks, norm, nlerp,
  qmul, rotate, sub, swingFoot, swingIntervals, twoLinkJoint, unitreeLegFK, unitreeLegIK,
} from '../../src/kinematics.js';
import { FEET, Run, legJointColumns } from '../../src/run.js';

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

// A small deterministic generator, so that a failure can be reproduced.
function random(seed) {
  let x = seed >>> 0;
  return (lo, hi) => {
    x = (Math.imul(x, 1664525) + 1013904223) >>> 0;
    return lo + (hi - lo) * (x / 2 ** 32);
  };
}

test('Unitree leg FK: at hip 0, thigh 0.6, calf -1.2 the foot is under the thigh joint, knee back', () => {
  for (const [l1, l2, lateral] of [[0.25, 0.25, 0.037], [0.2, 0.2, -0.083], [0.25, 0.25, 0]]) {
    const leg = unitreeLegFK([0, 0.6, -1.2], lateral, l1, l2);
    close3(leg.thigh, [0, lateral, 0]);
    close3(leg.foot, [0, lateral, -(l1 + l2) * Math.cos(0.6)], 1e-12);
    // A positive thigh angle swings the thigh backwards: the knee is behind the thigh joint.
    close3(leg.knee, [-l1 * Math.sin(0.6), lateral, -l1 * Math.cos(0.6)], 1e-12);
    close(norm(sub(leg.knee, leg.thigh)), l1);
    close(norm(sub(leg.foot, leg.knee)), l2);
  }
  // Unequal links: the height is still -(l1 + l2) cos(0.6), the foot (l2 - l1) sin(0.6) ahead.
  const uneven = unitreeLegFK([0, 0.6, -1.2], 0.05, 0.2, 0.3);
  close3(uneven.foot, [0.1 * Math.sin(0.6), 0.05, -0.5 * Math.cos(0.6)], 1e-12);
  // Zero angles: the leg hangs straight down from the thigh joint.
  close3(unitreeLegFK([0, 0, 0], 0.08, 0.2, 0.2).foot, [0, 0.08, -0.4], 1e-12);
  // Abduction turns the whole leg about the trunk's x axis: positive hip moves the foot to +y and
  // the thigh joint up on a left leg (+y offset).
  const h = 0.3;
  const abducted = unitreeLegFK([h, 0.6, -1.2], 0.08, 0.25, 0.25);
  const z = -0.5 * Math.cos(0.6);
  close3(abducted.thigh, [0, 0.08 * Math.cos(h), 0.08 * Math.sin(h)], 1e-12);
  close3(abducted.foot, [0, 0.08 * Math.cos(h) - z * Math.sin(h), 0.08 * Math.sin(h) + z * Math.cos(h)], 1e-12);
  assert.ok(abducted.foot[1] > 0.08, 'positive hip angle swings the foot outwards on a left leg');
});

test('Unitree leg IK inverts FK: FK(IK(p)) = p where p is reachable, and says when it is not', () => {
  const rnd = random(7);
  for (let k = 0; k < 500; ++k) {
    const l1 = rnd(0.15, 0.3), l2 = rnd(0.15, 0.3), lateral = rnd(-0.1, 0.1);
    // Any angles give a reachable point, also with the foot above the thigh joint or the knee forward.
    const p = unitreeLegFK([rnd(-1.2, 1.2), rnd(-2.5, 2.5), rnd(-2.8, 2.8)], lateral, l1, l2).foot;
    const ik = unitreeLegIK(p, lateral, l1, l2);
    assert.ok(ik.reachable, `p = ${p} should be reachable`);
    assert.ok(ik.angles[2] <= 0, 'the knee points back (calf <= 0)');
    close3(unitreeLegFK(ik.angles, lateral, l1, l2).foot, p, 1e-9);
  }
  // In the usual branch (foot below the thigh joint, knee back) IK gives back the very angles.
  for (let k = 0; k < 200; ++k) {
    const q = [rnd(-0.6, 0.6), rnd(-0.5, 1.5), rnd(-2.5, -0.2)];
    const leg = unitreeLegFK(q, 0.083, 0.2, 0.2);
    const zHip = [0, -Math.sin(q[0]), Math.cos(q[0])];   // the hip frame's z axis
    if (sub(leg.foot, leg.thigh).reduce((a, v, i) => a + v * zHip[i], 0) >= -1e-3) continue;
    close3(unitreeLegIK(leg.foot, 0.083, 0.2, 0.2).angles, q, 1e-9);
  }
  // Out of reach: beyond the stretched leg, or inside the cylinder the thigh offset sweeps.
  assert.equal(unitreeLegIK([0, 0.08, -0.45], 0.08, 0.2, 0.2).reachable, false);
  assert.equal(unitreeLegIK([0.3, 0.01, -0.01], 0.08, 0.2, 0.2).reachable, false);
  assert.equal(unitreeLegIK([0, 0.08, -0.02], 0.08, 0.25, 0.2).reachable, false);   // closer than l1 - l2
  const stretched = unitreeLegIK([0, 0.08, -0.6], 0.08, 0.2, 0.2);
  close3(stretched.angles, [0, 0, 0], 1e-12);   // pointed at p, straight
});

test('chain FK composes origins, rotations and joint axes', () => {
  close3(rotate(qmul(axisAngle([0, 0, 1], Math.PI / 2), axisAngle([1, 0, 0], Math.PI / 2)), [0, 1, 0]), [0, 0, 1]);
  // A planar arm: base 0.1 up, joint 1 about z, joint 2 about y at 0.3 along x, hand 0.2 further.
  const root = { p: [0, 0, 0.1], q: [1, 0, 0, 0] };
  const joints = [
    { name: 'a', type: 'revolute', p: [0, 0, 0.05], q: [1, 0, 0, 0], axis: [0, 0, 1] },
    { name: 'b', type: 'revolute', p: [0.3, 0, 0], q: [1, 0, 0, 0], axis: [0, 1, 0] },
  ];
  const zero = chainFK(root, joints, [0, 0], [0.2, 0, 0]);
  assert.equal(zero.length, 4);
  close3(zero[3], [0.5, 0, 0.15]);
  const bent = chainFK(root, joints, [Math.PI / 2, Math.PI / 2], [0.2, 0, 0]);
  close3(bent[2], [0, 0.3, 0.15]);           // joint 1 turned the rest of the arm to +y
  close3(bent[3], [0, 0.3, 0.15 - 0.2]);      // joint 2 about (turned) y pointed the hand down
  // A joint origin's rotation turns what follows it.
  const turned = chainFK(root, [{ ...joints[0], q: axisAngle([0, 0, 1], -Math.PI / 2) }, joints[1]], [0, 0], [0.2, 0, 0]);
  close3(turned[3], [0, -0.5, 0.15]);
  // A prismatic joint slides along its axis.
  const slide = chainFK(root, [{ name: 's', type: 'prismatic', p: [0, 0, 0], q: [1, 0, 0, 0], axis: [1, 0, 0] }], [0.25], [0, 0, 0]);
  close3(slide[2], [0.25, 0, 0.1]);
});

// A one-robot run of 3 rows; `joints` adds the full-body plant's joint columns (angles q, torques
// tau, grasp error, planned contacts) with the legs at (hip 0, thigh 0.6, calf -1.2) and the
// robot turned 90 degrees about z.
function fullBodyRun({ joints = true, armChain = true, dropColumn = null } = {}) {
  const t = [0, 0.1, 0.2];
  const yaw = [Math.SQRT1_2, 0, 0, Math.SQRT1_2];
  const columns = ['t', 'payload.p.x', 'payload.p.y', 'payload.p.z', 'robot1.p.x', 'robot1.p.y', 'robot1.p.z',
    'robot1.q.w', 'robot1.q.x', 'robot1.q.y', 'robot1.q.z'];
  const data = [t, [0, 0, 0], [0, 0, 0], [0.8, 0.8, 0.8], [1, 1, 1], [2, 2, 2], [0.4, 0.4, 0.4], ...yaw.map((c) => [c, c, c])];
  for (const f of FEET) {
    columns.push(`robot1.${f}.contact`, `robot1.${f}.p.x`, `robot1.${f}.p.y`, `robot1.${f}.p.z`);
    data.push([1, 1, 1], [5, 5, 5], [5, 5, 5], [0, 0, 0]);   // recorded feet far away: IK would go there
  }
  if (joints) {
    FEET.forEach((_, f) => legJointColumns('robot1', f).forEach((c, k) => {
      const q = [0, 0.6, -1.2][k];
      columns.push(c, c.replace(/\.q$/, '.tau'));
      data.push([q, q, q], [1, 1, 1]);
    }));
    ['joint1', 'joint2'].forEach((j, k) => { columns.push(`robot1.${j}.q`); data.push(k === 0 ? [0, 0, 0] : [0, Math.PI / 2, Math.PI]); });
  }
  const keep = columns.map((c) => c !== dropColumn);
  const chain = {
    root: { p: [0.1, 0, 0.1], q: [1, 0, 0, 0] },
    joints: [{ name: 'joint1', type: 'revolute', p: [0, 0, 0.05], q: [1, 0, 0, 0], axis: [0, 0, 1] },
      { name: 'joint2', type: 'revolute', p: [0, 0, 0.05], q: [1, 0, 0, 0], axis: [0, 1, 0] }],
    hand: [0.3, 0, 0],
  };
  return new Run({
    config: { robots: [{ hips: [[0.2, 0.05, 0], [0.2, -0.05, 0], [-0.2, 0.05, 0], [-0.2, -0.05, 0]], hip_offset: 0.08, thigh_length: 0.25, calf_length: 0.25, handle: [0, 0, 0] }] },
    trajectory: { columns: columns.filter((_, i) => keep[i]), data: data.filter((_, i) => keep[i]) },
    arm_chains: armChain ? [chain] : undefined,
  });
}

test('Run draws a full-body run from its joint angles and a single-rigid-body run by IK', () => {
  const run = fullBodyRun();
  assert.deepEqual(run.robots[0].drawn, { legs: 'joints', arm: 'joints' });
  const yaw = [Math.SQRT1_2, 0, 0, Math.SQRT1_2];
  const body = [1, 2, 0.4];
  FEET.forEach((_, f) => {
    const leg = run.leg(0, f, 0.05);
    assert.equal(leg.fromJoints, true);
    const hip = add(body, rotate(yaw, run.robots[0].hips[f]));
    close3(leg.hip, hip);
    const lateral = f % 2 === 0 ? 0.08 : -0.08;
    // Under the thigh joint, which the 90 degree yaw puts at -x for +y: not at the recorded foot.
    close3(leg.thigh, add(hip, [-lateral, 0, 0]), 1e-12);
    close3(leg.foot, add(hip, [-lateral, 0, -0.5 * Math.cos(0.6)]), 1e-12);
    close3(leg.ground, [5, 5, 0]);
  });
  // The arm: joint2 interpolated to pi/4 at t = 0.05 tips the hand (0.3 along x) down by 45 degrees.
  const arm = run.armFromJoints(0, 0.05);
  assert.equal(arm.length, 4);
  close3(arm[0], add(body, rotate(yaw, [0.1, 0, 0.1])), 1e-12);
  close3(arm[3], add(body, rotate(yaw, [0.1 + 0.3 * Math.SQRT1_2, 0, 0.2 - 0.3 * Math.SQRT1_2])), 1e-12);

  // Without the joint columns: IK to the recorded feet, and the arm to its handle.
  const srbd = fullBodyRun({ joints: false });
  assert.deepEqual(srbd.robots[0].drawn, { legs: 'ik', arm: 'ik' });
  assert.equal(srbd.legAngles(0, 0, 0.05), null);
  assert.equal(srbd.armFromJoints(0, 0.05), null);
  const leg = srbd.leg(0, 0, 0.05);
  assert.equal(leg.fromJoints, false);
  close3(leg.foot, [5, 5, 0]);   // out of reach: the leg is drawn stretched to the recorded foot
  // One leg joint or arm joint missing: that part falls back to IK.
  assert.equal(fullBodyRun({ dropColumn: 'robot1.RR_calf_joint.q' }).robots[0].drawn.legs, 'ik');
  assert.deepEqual(fullBodyRun({ dropColumn: 'robot1.joint2.q' }).robots[0].drawn, { legs: 'joints', arm: 'ik' });
  assert.deepEqual(fullBodyRun({ armChain: false }).robots[0].drawn, { legs: 'joints', arm: 'ik' });
});

test('IK legs reach the recorded foot with the Unitree leg when it is in reach', () => {
  const run = new Run({
    config: { robots: [{ hips: [[0.2, 0.05, 0], [0.2, -0.05, 0], [-0.2, 0.05, 0], [-0.2, -0.05, 0]], hip_offset: 0.08, thigh_length: 0.25, calf_length: 0.25 }] },
    trajectory: {
      columns: ['t', 'robot1.p.x', 'robot1.p.y', 'robot1.p.z', 'robot1.LF.contact', 'robot1.LF.p.x', 'robot1.LF.p.y', 'robot1.LF.p.z'],
      data: [[0, 1], [0, 0], [0, 0], [0.4, 0.4], [1, 1], [0.25, 0.25], [0.15, 0.15], [0, 0]],
    },
  });
  const leg = run.leg(0, 0, 0.5);
  assert.equal(leg.fromJoints, false);
  close3(leg.foot, [0.25, 0.15, 0]);
  close(norm(sub(leg.thigh, leg.hip)), 0.08);
  close(norm(sub(leg.knee, leg.thigh)), 0.25, 1e-9);
  close(norm(sub(leg.foot, leg.knee)), 0.25, 1e-9);
  assert.ok(leg.knee[0] < (leg.thigh[0] + leg.foot[0]) / 2, 'the knee points back');
});
