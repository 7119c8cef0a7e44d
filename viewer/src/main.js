// Entry point of the replay page: reads the run data that caravan::WriteReplay injected, builds
// the scene, the plots and the player, and exposes window.caravanReplay for tests.
import { Run } from './run.js';
import { Scene3D, PAYLOAD_COLOR, DISTURBANCE_COLOR, robotColor } from './scene.js';
import { TimePlot } from './plots.js';
import { Player } from './player.js';

function showError(message) {
  const el = document.getElementById('error');
  if (el) {
    el.textContent = message;
    el.hidden = false;
  }
}

function readData() {
  const el = document.getElementById('caravan-data');
  const text = el ? el.textContent.trim() : '';
  if (!text || text.startsWith('@@CARAVAN')) throw new Error('this page holds no run data: open the replay.html that `caravan replay RUN_DIR` writes');
  return JSON.parse(text);
}

function bandsFor(run) {
  return run.disturbances.map((d) => ({ t0: d.start, t1: d.start + d.duration, color: 'rgba(230, 0, 126, 0.10)' }))
    .concat(run.failure ? [{ t0: run.failure.time, t1: run.t1 + 1, color: 'rgba(214, 39, 40, 0.12)' }] : []);
}

function makePlots(run, container, seek) {
  const tr = run.traj;
  const t = tr.t;
  const common = { t0: run.t0, t1: run.t1, bands: bandsFor(run) };
  const negated = (name) => { const c = tr.col(name); return c ? c.map((v) => -v) : new Float64Array(t.length).fill(NaN); };
  const col = (name) => tr.col(name) ?? new Float64Array(t.length).fill(NaN);
  const plots = [];
  for (const axis of ['x', 'y']) {
    plots.push(new TimePlot(container, {
      ...common, title: `Hand force on the payload, ${axis}`, unit: 'N', zero: true,
      series: run.robots.map((rb, i) => ({ label: rb.name, color: robotColor(i), t, y: negated(`${rb.name}.hand.f.${axis}`) })),
    }, seek));
  }
  plots.push(new TimePlot(container, {
    ...common, title: 'y position of every body', unit: 'm',
    series: [{ label: 'payload', color: PAYLOAD_COLOR, t, y: col('payload.p.y') }]
      .concat(run.robots.map((rb, i) => ({ label: rb.name, color: robotColor(i), t, y: col(`${rb.name}.p.y`) }))),
  }, seek));
  if (tr.has('payload.ref.p.x')) {
    const e = ['x', 'y', 'z'].map((a) => { const p = col(`payload.p.${a}`), r = col(`payload.ref.p.${a}`); return p.map((v, k) => v - r[k]); });
    const n = e[0].map((_, k) => Math.hypot(e[0][k], e[1][k], e[2][k]));
    plots.push(new TimePlot(container, {
      ...common, title: 'Payload tracking error p - p*', unit: 'm', zero: true,
      series: [{ label: '|e|', color: '#222', t, y: n }, { label: 'x', color: '#d62728', t, y: e[0] },
        { label: 'y', color: '#2ca02c', t, y: e[1] }, { label: 'z', color: '#1f77b4', t, y: e[2] }],
    }, seek));
  }
  const total = run.mpc.col('time.total_ms');
  if (total) {
    plots.push(new TimePlot(container, {
      ...common, title: 'MPC solve time per step', unit: 'ms', zero: true,
      series: [{ label: 'total', color: '#6a3d9a', t: run.mpc.t, y: total }],
      hlines: Number.isFinite(run.budgetMs) ? [{ y: run.budgetMs, label: `real-time budget ${run.budgetMs.toFixed(1)} ms (${run.mpcRate} Hz)`, color: '#d62728' }] : [],
    }, seek));
  }
  return plots;
}

function statusText(run, t) {
  const parts = [`t = ${t.toFixed(3)} s`];
  parts.push(run.robots.map((rb, i) => `${rb.name}: ${run.gaitName(i, t)}`).join(', '));
  for (const d of run.activeDisturbances(t)) {
    parts.push(`push on ${d.body}: ${Math.hypot(...d.force).toFixed(0)} N`);
  }
  return parts.join('  |  ');
}

const OUTCOMES = ['completed', 'failed', 'interrupted'];

// The legend: a coloured symbol and a label per entry, as DOM nodes (the labels hold robot names).
function legendNodes(run) {
  const entries = [
    [PAYLOAD_COLOR, '\u25A0', 'payload'],
    ...run.robots.map((rb, i) => [robotColor(i), '\u25A0', rb.label]),
    ['#c9a100', '\u27F6', 'ground force'],
    ['#00a5a5', '\u27F6', 'hand force on payload'],
    [DISTURBANCE_COLOR, '\u27F6', 'disturbance'],
    [null, '\u25EF', 'planned footholds'],
  ];
  const nodes = [];
  entries.forEach(([color, symbol, label], k) => {
    if (k > 0) nodes.push(document.createTextNode('\u00A0\u00A0 '));
    const swatch = document.createElement('span');
    swatch.textContent = symbol;
    if (color) swatch.style.color = color;  // CSSOM, which the page's CSP allows (style attributes it does not)
    nodes.push(swatch, document.createTextNode(` ${label}`));
  });
  return nodes;
}

function start() {
  let run;
  try {
    run = new Run(readData());
  } catch (e) {
    showError(`Cannot read the run data: ${e.message}`);
    throw e;
  }
  // Every string from the run (scenario and robot names, the description) goes into the page as
  // text, never as markup: a name like <img onerror=...> must show as itself (issue 12, item 5).
  const name = run.config.name == null ? null : String(run.config.name);
  document.title = `Caravan replay: ${name ?? 'run'}`;
  const title = document.getElementById('title');
  title.textContent = name ?? 'Caravan run';
  if (run.config.description != null) title.title = String(run.config.description);
  const outcome = String(run.summary?.outcome ?? 'no summary');
  const outcomeEl = document.getElementById('outcome');
  outcomeEl.textContent = outcome;
  outcomeEl.className = 'outcome';
  if (OUTCOMES.includes(outcome)) outcomeEl.classList.add(outcome);
  document.getElementById('legend').replaceChildren(...legendNodes(run));

  const view = document.getElementById('view');
  const scene = new Scene3D(view, run);
  const plotBox = document.getElementById('plots');
  let player;
  const plots = makePlots(run, plotBox, (t) => player.seek(t));
  const status = document.getElementById('status');
  const failureEl = document.getElementById('failure');

  const draw = (t) => {
    scene.update(t);
    scene.render();
    for (const p of plots) p.draw(t);
    status.textContent = statusText(run, t);
    const f = run.failure;
    if (f && t >= f.time - 1e-9) {
      failureEl.textContent = `FAILED at ${f.time.toFixed(3)} s: ${f.message || `${f.check}${f.body ? ` (${f.body})` : ''}`}`;
      failureEl.title = failureEl.textContent;
      failureEl.hidden = false;
    } else {
      failureEl.hidden = true;
    }
  };
  player = new Player(run, draw);
  const resize = () => { scene.resize(); draw(player.time); };
  window.addEventListener('resize', resize);
  scene.controls.addEventListener('change', () => player.requestDraw());
  resize();

  window.caravanReplay = {
    ready: true,
    robotCount: run.robotCount,
    duration: run.duration,
    t0: run.t0,
    t1: run.t1,
    get time() { return player.time; },
    get playing() { return player.playing; },
    get speed() { return player.speed; },
    seek: (t) => player.seek(t),
    play: () => player.play(),
    pause: () => player.pause(),
    setSpeed: (s) => player.setSpeed(s),
    scene: scene.scene,
    camera: scene.camera,
    controls: scene.controls,
    run,
  };
  document.body.dataset.ready = 'true';
}

window.addEventListener('error', (e) => showError(`Error: ${e.message}`));
if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
else start();
