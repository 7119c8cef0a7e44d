// The 3D scene: terrain with ditches and allowed regions, the payload and every robot (body box,
// legs and arm from the recorded joint angles of a full-body run, else legs by IK to the recorded
// feet and the arm to its handle), force arrows and the latest plan's footholds.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { FEET } from './run.js';
import { add, clipLineToBox, clipPolygon, rotate, sub, twoLinkJoint } from './kinematics.js';

export const PAYLOAD_COLOR = '#2ca02c';
export const ROBOT_COLORS = ['#1f77b4', '#ff7f0e', '#9467bd', '#8c564b', '#e377c2', '#17becf', '#bcbd22', '#7f7f7f'];
export const DISTURBANCE_COLOR = '#e6007e';
const GRF_COLOR = '#c9a100';
const HAND_COLOR = '#00a5a5';
/// Arrow length per newton [m/N]: a 25 kg robot's weight on two feet is ~0.3 m per foot.
export const FORCE_SCALE = 0.0025;

export const robotColor = (i) => ROBOT_COLORS[i % ROBOT_COLORS.length];

const v3 = (a) => new THREE.Vector3(a[0], a[1], a[2]);
const finite3 = (a) => a.every(Number.isFinite);

/// A cylinder from a to b (unit cylinder along y, scaled and rotated).
class Segment {
  constructor(parent, radius, material) {
    this.mesh = new THREE.Mesh(Segment.geometry, material);
    this.mesh.castShadow = true;
    this.radius = radius;
    parent.add(this.mesh);
  }
  set(a, b) {
    const d = sub(b, a);
    const len = Math.hypot(d[0], d[1], d[2]);
    this.mesh.visible = len > 1e-6 && finite3(a) && finite3(b);
    if (!this.mesh.visible) return;
    this.mesh.position.set((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2);
    this.mesh.quaternion.setFromUnitVectors(Segment.up, new THREE.Vector3(d[0] / len, d[1] / len, d[2] / len));
    this.mesh.scale.set(this.radius, len, this.radius);
  }
}
Segment.geometry = new THREE.CylinderGeometry(1, 1, 1, 10);
Segment.up = new THREE.Vector3(0, 1, 0);

/// An arrow with a shaft and a cone head, from `tail` along `vec` (world, already scaled).
class Arrow {
  constructor(parent, color, radius) {
    const mat = new THREE.MeshStandardMaterial({ color, roughness: 0.5, metalness: 0.0 });
    this.group = new THREE.Group();
    this.shaft = new THREE.Mesh(Arrow.shaft, mat);
    this.head = new THREE.Mesh(Arrow.head, mat);
    this.group.add(this.shaft, this.head);
    this.radius = radius;
    parent.add(this.group);
  }
  set(tail, vec) {
    const len = Math.hypot(vec[0], vec[1], vec[2]);
    this.group.visible = len > 0.01 && finite3(tail) && finite3(vec);
    if (!this.group.visible) return;
    const dir = new THREE.Vector3(vec[0] / len, vec[1] / len, vec[2] / len);
    const headLen = Math.min(0.35 * len, 6 * this.radius);
    this.group.position.set(tail[0], tail[1], tail[2]);
    this.group.quaternion.setFromUnitVectors(Segment.up, dir);
    this.shaft.scale.set(this.radius, len - headLen, this.radius);
    this.shaft.position.set(0, (len - headLen) / 2, 0);
    this.head.scale.set(this.radius * 2.6, headLen, this.radius * 2.6);
    this.head.position.set(0, len - headLen / 2, 0);
  }
}
Arrow.shaft = new THREE.CylinderGeometry(1, 1, 1, 8);
Arrow.head = new THREE.ConeGeometry(1, 1, 12);

export class Scene3D {
  constructor(container, run) {
    this.run = run;
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = THREE.PCFShadowMap;
    this.renderer.domElement.id = 'scene-canvas';
    container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color('#dfe8f0');
    THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 500);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = false;

    this.bounds = run.bounds();
    this.#lights();
    this.#terrain();
    this.#bodies();
    this.#frameCamera();
  }

  #lights() {
    this.scene.add(new THREE.HemisphereLight('#ffffff', '#8a8170', 1.6));
    const sun = new THREE.DirectionalLight('#ffffff', 1.8);
    sun.castShadow = true;
    sun.shadow.mapSize.set(2048, 2048);
    const b = this.bounds;
    const span = Math.max(b.x1 - b.x0, b.y1 - b.y0) / 2 + 2;
    Object.assign(sun.shadow.camera, { left: -span, right: span, top: span, bottom: -span, near: 0.1, far: 60 });
    sun.shadow.bias = -0.0005;
    this.sun = sun;
    this.sunOffset = new THREE.Vector3(-3, -5, 12);
    this.scene.add(sun, sun.target);
  }

  #terrain() {
    const run = this.run;
    const b = this.bounds;
    const margin = 3;
    const x0 = b.x0 - margin, x1 = b.x1 + margin, y0 = b.y0 - margin, y1 = b.y1 + margin;
    this.terrainBox = { x0, x1, y0, y1 };
    const cfg = run.config;
    const kind = cfg.terrain?.kind ?? 'flat';
    // Vertex spacing: fine enough for ditch edges and the height field, capped in vertex count.
    let res = kind === 'heightfield' ? Math.min(0.05, Number(cfg.terrain.spacing ?? 0.05) / 2) : 0.04;
    while (((x1 - x0) / res + 1) * ((y1 - y0) / res + 1) > 250000) res *= 1.25;
    const nx = Math.max(2, Math.ceil((x1 - x0) / res) + 1), ny = Math.max(2, Math.ceil((y1 - y0) / res) + 1);
    const geo = new THREE.PlaneGeometry(x1 - x0, y1 - y0, nx - 1, ny - 1);
    const pos = geo.attributes.position;
    const colors = new Float32Array(pos.count * 3);
    const ground = new THREE.Color('#c8c2b2'), ground2 = new THREE.Color('#bdb6a4');
    const ditchColor = new THREE.Color('#2b1d12'), regionColor = new THREE.Color('#8fc98f');
    const ditches = (cfg.ditches ?? []).map((d) => ({ a: +d.a, b: +d.b, c: +d.c, w: +d.width, n: Math.hypot(+d.a, +d.b) }));
    const regions = (cfg.regions ?? []).map((r) => (r.faces ?? []).map((f) => ({ a: f.a ?? [0, 0, 0], b: +(f.b ?? 0) })));
    const c = new THREE.Color();
    for (let k = 0; k < pos.count; ++k) {
      const x = pos.getX(k) + (x0 + x1) / 2, y = pos.getY(k) + (y0 + y1) / 2;
      const z = run.height(x, y);
      pos.setXYZ(k, x, y, z);
      // A checker of 1 m squares so that motion over flat ground is visible.
      c.copy((Math.floor(x) + Math.floor(y)) % 2 === 0 ? ground : ground2);
      if (regions.some((faces) => faces.length && faces.every((f) => f.a[0] * x + f.a[1] * y + f.a[2] * z + f.b <= 0))) c.lerp(regionColor, 0.75);
      if (ditches.some((d) => d.n > 0 && Math.abs(d.a * x + d.b * y + d.c) / d.n < d.w / 2)) c.copy(ditchColor);
      colors.set([c.r, c.g, c.b], 3 * k);
    }
    geo.setAttribute('color', new THREE.BufferAttribute(colors, 3));
    geo.computeVertexNormals();
    const mesh = new THREE.Mesh(geo, new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.95, metalness: 0 }));
    mesh.name = 'terrain';
    mesh.receiveShadow = true;
    this.scene.add(mesh);

    // Crisp outlines: ditch edges and region boundaries, draped on the terrain.
    const lift = 0.004;
    const drape = (p, q, color) => {
      const n = Math.max(2, Math.ceil(Math.hypot(q[0] - p[0], q[1] - p[1]) / 0.05));
      const pts = [];
      for (let i = 0; i <= n; ++i) {
        const x = p[0] + (q[0] - p[0]) * i / n, y = p[1] + (q[1] - p[1]) * i / n;
        pts.push(new THREE.Vector3(x, y, run.height(x, y) + lift));
      }
      const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), new THREE.LineBasicMaterial({ color }));
      this.scene.add(line);
    };
    for (const d of ditches) {
      if (!(d.n > 0)) continue;
      for (const side of [-1, 1]) {
        const seg = clipLineToBox(d.a, d.b, d.c + side * d.w / 2 * d.n, x0, x1, y0, y1);
        if (seg) drape(seg[0], seg[1], '#7a2e0e');
      }
    }
    for (const faces of regions) {
      let poly = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
      const zref = run.height((x0 + x1) / 2, (y0 + y1) / 2);
      for (const f of faces) poly = clipPolygon(poly, f.a[0], f.a[1], f.a[2] * zref + f.b);
      for (let i = 0; i < poly.length; ++i) drape(poly[i], poly[(i + 1) % poly.length], '#2f7d32');
    }
  }

  #bodies() {
    const run = this.run;
    const [sx, sy, sz] = run.payload.size;
    this.payload = new THREE.Mesh(new THREE.BoxGeometry(sx, sy, sz),
      new THREE.MeshStandardMaterial({ color: PAYLOAD_COLOR, roughness: 0.6 }));
    this.payload.name = 'payload';
    this.payload.castShadow = true;
    this.scene.add(this.payload);

    const legMat = new THREE.MeshStandardMaterial({ color: '#3c3c3c', roughness: 0.7 });
    const footMat = new THREE.MeshStandardMaterial({ color: '#111111', roughness: 0.8 });
    const footGeo = new THREE.SphereGeometry(1, 12, 8);
    this.robots = run.robots.map((rb, i) => {
      const color = robotColor(i);
      const body = new THREE.Mesh(new THREE.BoxGeometry(...rb.bodySize), new THREE.MeshStandardMaterial({ color, roughness: 0.55 }));
      body.name = rb.name;
      body.castShadow = true;
      this.scene.add(body);
      const legRadius = Math.max(0.012, 0.09 * Math.min(rb.bodySize[1], rb.bodySize[2]));
      const armMat = new THREE.MeshStandardMaterial({ color: new THREE.Color(color).lerp(new THREE.Color('#333333'), 0.35), roughness: 0.6 });
      const legs = FEET.map((footName) => {
        const foot = new THREE.Mesh(footGeo, footMat);
        foot.name = `${rb.name}.${footName}.foot`;   // for tests
        foot.scale.setScalar(legRadius * 1.5);
        foot.castShadow = true;
        this.scene.add(foot);
        return { hipLink: new Segment(this.scene, legRadius, legMat), thigh: new Segment(this.scene, legRadius, legMat), calf: new Segment(this.scene, legRadius * 0.8, legMat), foot };
      });
      // The arm: two links by IK, or the chain's links (base, joints, hand) from the joint angles.
      const armLinks = rb.arm ? rb.arm.joints.length + 1 : 2;
      const arm = Array.from({ length: armLinks }, (_, k) => new Segment(this.scene, legRadius * (k < armLinks / 2 ? 1.1 : 0.9), armMat));
      const grf = FEET.map(() => new Arrow(this.scene, GRF_COLOR, 0.008));
      const handArrow = new Arrow(this.scene, HAND_COLOR, 0.01);
      const marker = new THREE.MeshBasicMaterial({ color, transparent: true, opacity: 0.75, depthWrite: false });
      const footholds = FEET.map(() => {
        const m = new THREE.Mesh(new THREE.RingGeometry(0.025, 0.045, 20), marker);
        this.scene.add(m);
        return m;
      });
      return { body, legs, arm, grf, handArrow, footholds };
    });
    this.disturbanceArrows = new Map();
    const bodiesWithPush = new Set(run.disturbances.map((d) => d.body));
    for (let i = 0; i <= run.robotCount; ++i) {
      const b = run.bodyName(i);
      if (bodiesWithPush.has(b) || run.traj.has(`${b}.disturbance.f.x`)) this.disturbanceArrows.set(b, new Arrow(this.scene, DISTURBANCE_COLOR, 0.02));
    }
  }

  #frameCamera() {
    const p = this.run.position('payload', this.run.t0);
    const b = this.bounds;
    const span = Math.max(2.5, Math.min(12, Math.max(b.x1 - b.x0, b.y1 - b.y0) * 0.6));
    const target = finite3(p) ? v3(p) : new THREE.Vector3(0, 0, 0.5);
    this.controls.target.copy(target);
    this.camera.position.copy(target).add(new THREE.Vector3(0.2 * span, -1.05 * span, 0.5 * span));
    this.lastTarget = target.clone();
    this.controls.update();
  }

  resize() {
    const w = Math.max(1, this.container.clientWidth), h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = `${w}px`;
    this.renderer.domElement.style.height = `${h}px`;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  /// Poses everything at time t.
  update(t) {
    const run = this.run;
    const p0 = run.position('payload', t), q0 = run.orientation('payload', t);
    if (finite3(p0)) {
      this.payload.position.set(...p0);
      this.payload.quaternion.set(q0[1], q0[2], q0[3], q0[0]);
      // The camera follows the payload: the orbit offset the user chose is kept.
      const target = v3(p0);
      const delta = target.clone().sub(this.lastTarget);
      this.camera.position.add(delta);
      this.controls.target.add(delta);
      this.lastTarget.copy(target);
      this.sun.position.copy(target).add(this.sunOffset);
      this.sun.target.position.copy(target);
    }
    run.robots.forEach((rb, i) => {
      const view = this.robots[i];
      const p = run.position(rb.name, t), q = run.orientation(rb.name, t);
      view.body.visible = finite3(p);
      if (!view.body.visible) return;
      view.body.position.set(...p);
      view.body.quaternion.set(q[1], q[2], q[3], q[0]);
      FEET.forEach((foot, f) => {
        // From the recorded joint angles (full-body plant), else by IK to the recorded foot.
        const leg = view.legs[f];
        const pose = run.leg(i, f, t);
        leg.hipLink.set(pose.hip, pose.thigh);
        leg.thigh.set(pose.thigh, pose.knee);
        leg.calf.set(pose.knee, pose.foot);
        leg.foot.visible = finite3(pose.foot);
        if (leg.foot.visible) leg.foot.position.set(...pose.foot);
        const force = pose.stance ? run.vec(`${rb.name}.${foot}.f`, t) : [0, 0, 0];
        view.grf[f].set(finite3(pose.ground) ? pose.ground : pose.foot, force.map((v) => v * FORCE_SCALE));
        const fh = run.foothold(i, f, t);
        const marker = view.footholds[f];
        marker.visible = fh !== null;
        if (fh) marker.position.set(fh[0], fh[1], fh[2] + 0.006);
      });
      // The arm: from its joint angles (full-body plant), else shoulder on the body to the hand on
      // its handle, elbow up.
      let points = run.armFromJoints(i, t);
      if (!points) {
        const shoulder = add(p, rotate(q, rb.shoulder));
        const link = Math.max(0.05, rb.armReach * 0.55);
        const handle = run.hand(i, t);
        points = [shoulder, twoLinkJoint(shoulder, handle, link, link, [0, 0, 1]), handle];
      }
      view.arm.forEach((segment, k) => {
        if (k + 1 < points.length) segment.set(points[k], points[k + 1]);
        else segment.mesh.visible = false;
      });
      const hand = points[points.length - 1];
      // The payload receives -hand.f (the trajectory records the wrench on the robot).
      const fHand = run.vec(`${rb.name}.hand.f`, t).map((v) => -v * FORCE_SCALE);
      view.handArrow.set(hand, fHand);
    });
    for (const [body, arrow] of this.disturbanceArrows) {
      const f = run.disturbanceForce(body, t);
      const p = run.position(body, t);
      // Drawn pushing: the head stops just short of the body's centre, outside its box.
      const vec = f.map((v) => v * FORCE_SCALE);
      const len = Math.hypot(vec[0], vec[1], vec[2]);
      const gap = len > 0 ? this.#extentAlong(body, vec.map((v) => v / len), t) / len : 0;
      arrow.set(sub(p, vec.map((v) => v * (1 + gap))), vec);
    }
  }

  // Distance from a body's centre to its box's surface along the world direction d [m].
  #extentAlong(body, d, t) {
    const rb = this.run.robots.find((r) => r.name === body);
    const size = body === 'payload' ? this.run.payload.size : rb ? rb.bodySize : [0.2, 0.2, 0.2];
    const q = this.run.orientation(body, t);
    const dB = rotate([q[0], -q[1], -q[2], -q[3]], d);   // d in the body frame
    const reach = (Math.abs(dB[0]) * size[0] + Math.abs(dB[1]) * size[1] + Math.abs(dB[2]) * size[2]) / 2;
    return Math.min(reach, Math.max(...size) / 2) + 0.03;
  }

  render() {
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
  }
}
