#!/usr/bin/env node
// The replay in a real browser (Debian's headless Chromium through playwright-core; no browser is
// downloaded). For a short push run (a real `caravan run` when the tool is built, else the
// synthetic fixture) and a 3-robot run: the page loads from file:// with no network and no console
// errors, the player seeks into the push, the WebGL canvas is not blank, and the scene holds one
// body per robot. The screenshot is saved for the README. A run whose robot names, scenario name
// and description are markup shows them as text and runs none of it, and the page's
// Content-Security-Policy refuses inline handlers, injected scripts and any load (issue 12, item 5).
// A short run on the full-body plant is drawn from its joint angles, where MuJoCo measured it.
//
//   node browser_test.mjs --write-replay BIN --build-dir B --source-dir S --work DIR
//                         [--chromium /usr/bin/chromium] [--screenshot OUT.png] [--caravan BIN]
//                         [--full-push]   (the push scenario at its full length, for the README picture)
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';
import { countColor, decodePng, pixelStats } from './png.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));

function parseArgs(argv) {
  const a = { writeReplay: null, buildDir: null, sourceDir: path.resolve(here, '..', '..'), work: null, chromium: '', screenshot: null, caravan: null, fullPush: false };
  for (let i = 0; i < argv.length; ++i) {
    const key = argv[i], value = argv[i + 1];
    if (key === '--full-push') { a.fullPush = true; continue; }
    const map = { '--write-replay': 'writeReplay', '--build-dir': 'buildDir', '--source-dir': 'sourceDir', '--work': 'work', '--chromium': 'chromium', '--screenshot': 'screenshot', '--caravan': 'caravan' };
    if (!(key in map)) throw new Error(`unknown argument ${key}`);
    a[map[key]] = value;
    ++i;
  }
  a.work ??= path.join(a.buildDir ?? fs.mkdtempSync('/tmp/caravan-viewer-'), 'viewer-browser-test');
  if (!a.chromium || !fs.existsSync(a.chromium)) a.chromium = ['/usr/bin/chromium', '/usr/bin/chromium-browser'].find((p) => fs.existsSync(p)) ?? '';
  return a;
}

const args = parseArgs(process.argv.slice(2));

function run(cmd, argv, opts = {}) {
  const r = spawnSync(cmd, argv, { encoding: 'utf8', maxBuffer: 64 << 20, ...opts });
  if (r.error) throw r.error;
  return r;
}

// The caravan tool, if it has been built: --caravan, $CARAVAN_BIN, or the usual build locations.
function findCaravan() {
  const candidates = [args.caravan, process.env.CARAVAN_BIN];
  if (args.buildDir) candidates.push(...['apps/caravan', 'caravan', 'bin/caravan'].map((p) => path.join(args.buildDir, p)));
  return candidates.find((p) => p && fs.existsSync(p) && fs.statSync(p).isFile()) ?? null;
}

// A real run of a shipped scenario, shortened to `end(yaml)` seconds by rewriting its top-level
// duration: `caravan run SHORT.yaml --out DIR`. null when the scenario is not there.
function realRun(caravan, scenarioName, end, out) {
  const scenario = path.join(args.sourceDir, 'scenarios', `${scenarioName}.yaml`);
  if (!fs.existsSync(scenario)) return null;
  let yaml = fs.readFileSync(scenario, 'utf8');
  const duration = end(yaml)?.toFixed(2);
  if (duration === undefined) {
    // the scenario's own length
  } else if (/^duration:/m.test(yaml)) {
    yaml = yaml.replace(/^duration:.*$/m, `duration: ${duration}`);
  } else {
    yaml += `\nduration: ${duration}\n`;
  }
  const short = path.join(args.work, `${scenarioName}_short.yaml`);
  fs.writeFileSync(short, yaml);
  fs.rmSync(out, { recursive: true, force: true });
  const r = run(caravan, ['run', short, '--out', out], { timeout: 480000 });
  if (!fs.existsSync(path.join(out, 'trajectory.csv'))) {
    throw new Error(`caravan run ${short} --out ${out} wrote no trajectory.csv (exit ${r.status}):\n${r.stdout}\n${r.stderr}`);
  }
  return out;
}

// The push run ends 0.6 s after the push.
function afterPush(yaml) {
  const at = yaml.indexOf('disturbances:');
  const dist = at >= 0 ? yaml.slice(at) : '';
  const start = Number((dist.match(/\bat:\s*([0-9.]+)/) ?? [])[1] ?? 3.2);
  const length = Number((dist.match(/\bduration:\s*([0-9.]+)/) ?? [])[1] ?? 0.8);
  return start + length + 0.6;
}

let browser;
const runs = {};

before(async () => {
  fs.mkdirSync(args.work, { recursive: true });
  assert.ok(args.writeReplay && fs.existsSync(args.writeReplay), `--write-replay ${args.writeReplay} not found`);
  assert.ok(args.chromium && fs.existsSync(args.chromium), 'Chromium not found (scripts/setup installs it)');
  const fixtures = path.join(args.work, 'fixtures');
  const gen = run(process.execPath, [path.join(here, 'fixtures', 'make_run.mjs'), fixtures, '--duration', '8']);
  assert.equal(gen.status, 0, gen.stderr);
  const caravan = findCaravan();
  runs.kind = caravan ? `real (${caravan})` : 'synthetic';
  const pushEnd = args.fullPush ? () => undefined : afterPush;
  runs.push = (caravan && realRun(caravan, 'push', pushEnd, path.join(args.work, 'push_real'))) || path.join(fixtures, 'push2');
  runs.team3 = (caravan && realRun(caravan, 'team3', () => 2.0, path.join(args.work, 'team3_real'))) || path.join(fixtures, 'team3');
  console.log(`# runs: ${runs.kind}: ${runs.push}, ${runs.team3}`);
  const w = run(args.writeReplay, [runs.push, runs.team3]);
  assert.equal(w.status, 0, `WriteReplay failed: ${w.stderr}`);

  browser = await chromium.launch({
    executablePath: args.chromium,
    headless: true,
    // Software WebGL (no GPU here) and nothing that phones home.
    args: ['--no-sandbox', '--disable-gpu', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--disable-dev-shm-usage'],
  });
});

after(async () => {
  await browser?.close();
});

// Opens a replay from disk with every non-file request blocked and recorded. Content-Security-
// Policy violations are problems too (they show that the policy blocks something the page needs).
async function openReplay(dir) {
  const context = await browser.newContext({ viewport: { width: 1440, height: 860 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const problems = [];
  const network = [];
  page.on('console', (msg) => { if (msg.type() === 'error') problems.push(`console: ${msg.text()}`); });
  page.on('pageerror', (err) => problems.push(`page error: ${err.message}`));
  await page.exposeFunction('__cspViolation', (v) => problems.push(`CSP violation: ${v}`));
  await page.addInitScript(() => {
    document.addEventListener('securitypolicyviolation',
      (e) => window.__cspViolation(`${e.violatedDirective} blocked ${e.blockedURI || 'inline'} (${e.sample})`));
  });
  await context.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith('file:')) return route.continue();
    network.push(url);
    return route.abort();
  });
  const file = path.join(dir, 'replay.html');
  await page.goto(pathToFileURL(file).href);
  await page.waitForFunction(() => window.caravanReplay && window.caravanReplay.ready === true, null, { timeout: 60000 });
  return { context, page, problems, network };
}

const robotBodies = (page) => page.evaluate(() => {
  const names = [];
  window.caravanReplay.scene.traverse((o) => { if (o.isMesh && /^robot\d+$/.test(o.name)) names.push(o.name); });
  return names.sort();
});

async function canvasStats(page) {
  const png = await page.locator('#scene-canvas').screenshot();
  const img = decodePng(png);
  return { ...pixelStats(img), img };
}

test('push replay loads offline, renders the push and holds one body per robot', async () => {
  const config = JSON.parse(fs.readFileSync(path.join(runs.push, 'config.json'), 'utf8'));
  const push = (config.disturbances ?? [])[0];
  assert.ok(push, 'the push run has a disturbance in config.json');
  const { context, page, problems, network } = await openReplay(runs.push);
  try {
    const state = await page.evaluate(() => ({ robots: window.caravanReplay.robotCount, t0: window.caravanReplay.t0, t1: window.caravanReplay.t1 }));
    assert.equal(state.robots, config.robots.length);
    const start = Number(push.at ?? push.start ?? push.start_time);
    assert.ok(state.t1 > start, `the push run ended at ${state.t1} s, before the push at ${start} s`);
    const tPush = Math.min(state.t1, start + Math.min(0.3, Number(push.duration) / 2));
    await page.evaluate((t) => window.caravanReplay.seek(t), tPush);
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    assert.ok(Math.abs((await page.evaluate(() => window.caravanReplay.time)) - tPush) < 1e-9);

    const stats = await canvasStats(page);
    console.log(`# canvas ${stats.img.width}x${stats.img.height}: luminance variance ${stats.variance.toFixed(1)}, ${stats.colors} colours`);
    assert.ok(stats.variance > 100, `the 3D canvas looks blank (variance ${stats.variance})`);
    assert.ok(stats.colors > 50, `the 3D canvas has only ${stats.colors} colours`);
    // The disturbance arrow (magenta) is on screen during the push.
    const magenta = countColor(stats.img, [230, 0, 126], 60);
    assert.ok(magenta > 30, `no disturbance arrow visible (${magenta} magenta pixels)`);

    assert.deepEqual(await robotBodies(page), config.robots.map((_, i) => `robot${i + 1}`).sort());
    const status = await page.locator('#status').textContent();
    assert.match(status, new RegExp(`push on ${push.body}`), `status line: ${status}`);

    // The player runs and pauses; the keyboard toggles it.
    await page.evaluate(() => window.caravanReplay.seek(window.caravanReplay.t0));
    await page.keyboard.press('Space');
    await page.waitForFunction(() => window.caravanReplay.time > window.caravanReplay.t0 + 0.2, null, { timeout: 20000 });
    await page.keyboard.press('Space');
    assert.equal(await page.evaluate(() => window.caravanReplay.playing), false);
    await page.keyboard.press('+');
    assert.equal(await page.evaluate(() => window.caravanReplay.speed), 2);

    // The picture for the README: the push in action (just before a failure, if the run failed).
    const summaryFile = path.join(runs.push, 'summary.json');
    const summary = fs.existsSync(summaryFile) ? JSON.parse(fs.readFileSync(summaryFile, 'utf8')) : {};
    const failureTime = Number(summary.failure?.time ?? Infinity);
    const tShot = Math.max(start, Math.min(tPush, failureTime - 0.02));
    await page.evaluate((t) => { window.caravanReplay.setSpeed(1); window.caravanReplay.seek(t); }, tShot);
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    if (args.screenshot) {
      fs.mkdirSync(path.dirname(path.resolve(args.screenshot)), { recursive: true });
      await page.screenshot({ path: args.screenshot });
      console.log(`# screenshot: ${args.screenshot}`);
    }
    assert.deepEqual(network, [], 'the page asked for the network');
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

// A short run of the push scenario on the full-body plant (MuJoCo), when the caravan tool is built:
// null otherwise (the synthetic fixtures have no joint angles).
function fullBodyRun() {
  const caravan = findCaravan();
  const scenario = path.join(args.sourceDir, 'scenarios', 'push.yaml');
  if (!caravan || !fs.existsSync(scenario)) return null;
  const yaml = fs.readFileSync(scenario, 'utf8').replace(/^duration:.*$/m, 'duration: 0.8');
  const file = path.join(args.work, 'push_mujoco.yaml');
  fs.writeFileSync(file, yaml);
  const out = path.join(args.work, 'push_mujoco');
  fs.rmSync(out, { recursive: true, force: true });
  const r = run(caravan, ['run', file, '--plant', 'mujoco', '--out', out], { timeout: 480000 });
  assert.ok(fs.existsSync(path.join(out, 'trajectory.csv')), `caravan run ${file} --plant mujoco failed (exit ${r.status}):\n${r.stdout}\n${r.stderr}`);
  const w = run(args.writeReplay, [out]);
  assert.equal(w.status, 0, `WriteReplay failed: ${w.stderr}`);
  return out;
}

// The full-body plant records joint angles: the page draws legs and arms from them (not by IK),
// and the drawn feet and hands land where the simulator measured them, which checks the Unitree
// leg conventions and the arm's chain against MuJoCo. A single-rigid-body run is drawn by IK.
test('a full-body run is drawn from its joint angles, a single-rigid-body run by IK', async (t) => {
  const dir = fullBodyRun();
  if (!dir) {
    t.skip('the caravan tool is not built: no full-body run');
    return;
  }
  const { context, page, problems, network } = await openReplay(dir);
  try {
    const seen = await page.evaluate(() => {
      const r = window.caravanReplay, run = r.run;
      const times = [0.25, 0.5, 0.75].map((s) => r.t0 + s * (r.t1 - r.t0));
      const out = { drawn: run.robots.map((rb) => rb.drawn), feet: [], hands: [] };
      for (const t of times) {
        r.seek(t);
        run.robots.forEach((rb, i) => {
          ['LF', 'RF', 'LH', 'RH'].forEach((foot, f) => {
            const mesh = r.scene.getObjectByName(`${rb.name}.${foot}.foot`);
            out.feet.push({
              name: `${rb.name}.${foot} at ${t.toFixed(3)}`,
              drawn: mesh ? [mesh.position.x, mesh.position.y, mesh.position.z] : null,
              fk: run.legFromJoints(i, f, t).foot,
              recorded: run.vec(`${rb.name}.${foot}.p`, t),
            });
          });
          out.hands.push({ name: `${rb.name} at ${t.toFixed(3)}`, fk: run.armFromJoints(i, t).at(-1), handle: run.hand(i, t) });
        });
      }
      return out;
    });
    for (const d of seen.drawn) assert.deepEqual(d, { legs: 'joints', arm: 'joints' });
    const dist = (a, b) => Math.hypot(...a.map((v, i) => v - b[i]));
    for (const f of seen.feet) {
      assert.ok(f.drawn && dist(f.drawn, f.fk) < 1e-9, `${f.name}: the foot is drawn at ${f.drawn}, not at its FK ${f.fk}`);
      // The simulator records the contact point: the foot sphere's centre less its radius (~2.7 cm).
      assert.ok(Math.hypot(f.fk[0] - f.recorded[0], f.fk[1] - f.recorded[1]) < 0.01, `${f.name}: FK ${f.fk} vs recorded ${f.recorded}`);
      const up = f.fk[2] - f.recorded[2];
      assert.ok(up > 0 && up < 0.04, `${f.name}: FK foot ${up} m above the recorded contact point`);
    }
    for (const h of seen.hands) assert.ok(dist(h.fk, h.handle) < 0.01, `${h.name}: FK hand ${h.fk} vs handle ${h.handle}`);
    const stats = await canvasStats(page);
    assert.ok(stats.variance > 100, `the 3D canvas looks blank (variance ${stats.variance})`);
    assert.deepEqual(network, []);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
  const srbd = await openReplay(runs.push);
  try {
    const drawn = await srbd.page.evaluate(() => window.caravanReplay.run.robots.map((rb) => rb.drawn));
    for (const d of drawn) assert.deepEqual(d, { legs: 'ik', arm: 'ik' });
    assert.deepEqual(srbd.problems, []);
  } finally {
    await srbd.context.close();
  }
});

test('3-robot replay shows three robots', async () => {
  const { context, page, problems, network } = await openReplay(runs.team3);
  try {
    assert.equal(await page.evaluate(() => window.caravanReplay.robotCount), 3);
    assert.deepEqual(await robotBodies(page), ['robot1', 'robot2', 'robot3']);
    await page.evaluate(() => window.caravanReplay.seek((window.caravanReplay.t0 + window.caravanReplay.t1) / 2));
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(r)));
    const stats = await canvasStats(page);
    assert.ok(stats.variance > 100, `the 3D canvas looks blank (variance ${stats.variance})`);
    assert.deepEqual(network, []);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

test('a failed run shows its failure from the failure time on', async () => {
  const failed = [runs.push, runs.team3, path.join(args.work, 'fixtures', 'team3')].find((dir) => {
    const f = path.join(dir, 'summary.json');
    return fs.existsSync(f) && JSON.parse(fs.readFileSync(f, 'utf8')).failure;
  });
  const summary = JSON.parse(fs.readFileSync(path.join(failed, 'summary.json'), 'utf8'));
  if (!fs.existsSync(path.join(failed, 'replay.html'))) assert.equal(run(args.writeReplay, [failed]).status, 0);
  const { context, page, problems } = await openReplay(failed);
  try {
    const failure = page.locator('#failure');
    await page.evaluate((t) => window.caravanReplay.seek(t - 0.05), summary.failure.time);
    assert.equal(await failure.isVisible(), false);
    await page.evaluate((t) => window.caravanReplay.seek(t), summary.failure.time);
    assert.equal(await failure.isVisible(), true);
    assert.match(await failure.textContent(), /^FAILED at /);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

// Scenario strings that are markup, in the robot names, the scenario's name and its description:
// shown as text, never parsed (issue 12, item 5). The scenario name cannot hold a slash (it names
// the run folder), so the closing tags go into the robot names and the description.
const MARKUP = {
  name: '<img src=x onerror="window.__pwned=1"> <!-- push',
  description: '</script><script>window.__pwned=2</script> <img src=x onerror="window.__pwned=3"> <!--',
  robots: ['<img src=x onerror="window.__pwned=4">', '<script>window.__pwned=5</script></script><!--'],
};

// A push run whose scenario carries MARKUP: a real 0.3 s `caravan run` when the tool is built (the
// strings go through the scenario loader and config.json), else the synthetic push run with
// MARKUP written into its config.json.
function markupRun() {
  const out = path.join(args.work, 'markup');
  fs.rmSync(out, { recursive: true, force: true });
  const caravan = findCaravan();
  const scenario = path.join(args.sourceDir, 'scenarios', 'push.yaml');
  if (caravan && fs.existsSync(scenario)) {
    // JSON strings are YAML double-quoted scalars.
    let yaml = fs.readFileSync(scenario, 'utf8')
      .replace(/^name:.*$/m, `name: ${JSON.stringify(MARKUP.name)}`)
      .replace(/^description:.*(\n[ \t]+.*)*/m, `description: ${JSON.stringify(MARKUP.description)}`)
      .replace(/^duration:.*$/m, 'duration: 0.3');
    let i = 0;
    yaml = yaml.replace(/^(\s*- \{)(preset:)/gm, (_, a, b) => `${a}name: ${JSON.stringify(MARKUP.robots[i++])}, ${b}`);
    assert.equal(i, MARKUP.robots.length, 'push.yaml has two robots written as {preset: ...}');
    const file = path.join(args.work, 'markup.yaml');
    fs.writeFileSync(file, yaml);
    const r = run(caravan, ['run', file, '--out', out], { timeout: 480000 });
    assert.ok(fs.existsSync(path.join(out, 'trajectory.csv')), `caravan run ${file} failed (exit ${r.status}):\n${r.stdout}\n${r.stderr}`);
  } else {
    fs.cpSync(path.join(args.work, 'fixtures', 'push2'), out, { recursive: true });
    const config = JSON.parse(fs.readFileSync(path.join(out, 'config.json'), 'utf8'));
    config.name = MARKUP.name;
    config.description = MARKUP.description;
    config.robots.forEach((r, k) => { r.name = MARKUP.robots[k]; });
    fs.writeFileSync(path.join(out, 'config.json'), JSON.stringify(config, null, 2));
  }
  const config = JSON.parse(fs.readFileSync(path.join(out, 'config.json'), 'utf8'));
  assert.equal(config.name, MARKUP.name, 'config.json keeps the scenario name');
  assert.deepEqual(config.robots.map((r) => r.name), MARKUP.robots, 'config.json keeps the robot names');
  const w = run(args.writeReplay, [out]);
  assert.equal(w.status, 0, `WriteReplay failed: ${w.stderr}`);
  return out;
}

// Lets image loads fail (and their onerror handlers run, if any were created) before looking.
const settle = (page) => page.evaluate(() => new Promise((r) => setTimeout(() => requestAnimationFrame(() => r()), 300)));

test('names and descriptions that are markup are shown as text and run nothing', async () => {
  const dir = markupRun();
  const { context, page, problems, network } = await openReplay(dir);
  try {
    await page.evaluate(() => window.caravanReplay.seek(window.caravanReplay.t1));
    await settle(page);
    const seen = await page.evaluate(() => ({
      pwned: window.__pwned,
      images: document.querySelectorAll('img').length,
      scripts: Array.from(document.scripts, (s) => s.id || s.type || 'script'),
      handlers: Array.from(document.querySelectorAll('*')).filter((el) => Array.from(el.attributes).some((a) => /^on/i.test(a.name))).length,
      title: document.getElementById('title').textContent,
      titleTip: document.getElementById('title').title,
      documentTitle: document.title,
      legend: document.getElementById('legend').textContent,
      status: document.getElementById('status').textContent,
      names: window.caravanReplay.run.robots.map((r) => r.label),
    }));
    assert.equal(seen.pwned, undefined, 'a script from the scenario ran');
    assert.equal(seen.images, 0, 'the data made <img> elements');
    assert.deepEqual(seen.scripts, ['caravan-data', 'script'], 'the data made <script> elements');
    assert.equal(seen.handlers, 0, 'the data made elements with event handler attributes');
    assert.equal(seen.title, MARKUP.name);
    assert.equal(seen.titleTip, MARKUP.description);
    assert.equal(seen.documentTitle, `Caravan replay: ${MARKUP.name}`);
    for (const name of MARKUP.robots) assert.ok(seen.legend.includes(name), `legend ${JSON.stringify(seen.legend)} lacks ${name}`);
    assert.deepEqual(seen.names, MARKUP.robots.map((n, k) => `robot${k + 1} (${n})`));
    assert.deepEqual(network, []);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});

// Defence in depth: even markup that did reach the DOM could not run, load or send anything.
test('the page policy blocks inline handlers, injected scripts and remote loads', async () => {
  const { context, page, problems, network } = await openReplay(runs.team3);
  try {
    const csp = await page.evaluate(() => document.querySelector('meta[http-equiv="Content-Security-Policy"]')?.content ?? null);
    assert.ok(csp, 'replay.html has no Content-Security-Policy <meta>');
    assert.match(csp, /default-src 'none'/);
    assert.match(csp, /script-src 'sha256-[A-Za-z0-9+/]+=*'(;|$)/);
    assert.doesNotMatch(csp, /unsafe-inline|unsafe-eval|unsafe-hashes/);
    assert.match(csp, /connect-src 'none'/);
    await page.evaluate(() => {
      const box = document.createElement('div');
      box.innerHTML = '<img src="data:," onerror="window.__pwned=11"><img src="https://example.com/x.png">';
      document.body.append(box);
      const s = document.createElement('script');
      s.textContent = 'window.__pwned = 12';
      document.body.append(s);
      fetch('https://example.com/').catch(() => {});
    });
    await settle(page);
    assert.equal(await page.evaluate(() => window.__pwned), undefined);
    assert.deepEqual(network, [], 'the policy let the page ask for the network');
    // The violations this provoked, and nothing else.
    const blocked = problems.filter((p) => p.startsWith('CSP violation')).map((p) => p.replace(/ \(.*$/, ''));
    assert.ok(blocked.some((p) => /script-src.* blocked inline/.test(p)), `no script-src violation: ${blocked}`);
    assert.ok(blocked.some((p) => /img-src.* blocked https:/.test(p)), `no img-src violation: ${blocked}`);
    assert.ok(blocked.some((p) => /connect-src.* blocked https:/.test(p)), `no connect-src violation: ${blocked}`);
    const other = problems.filter((p) => !/Content Security Policy|CSP violation|Failed to fetch/i.test(p));
    assert.deepEqual(other, []);
  } finally {
    await context.close();
  }
});
