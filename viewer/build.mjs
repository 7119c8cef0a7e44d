#!/usr/bin/env node
// Builds the replay template: bundles src/main.js with three.js (from node_modules, pinned by
// package-lock.json) into one minified script with esbuild, inlines it into src/index.html, and
// optionally writes the result as a C++ source that caravan_io compiles in (so `caravan run` needs
// no file next to the binary). The template keeps the marker @@CARAVAN_DATA@@ where
// caravan::WriteReplay puts the run's data, and a Content-Security-Policy that lets only its own
// inline script and style run (by their SHA-256 hashes).
//
//   node build.mjs --out build/replay_template.html [--cpp build/replay_template_data.cpp]
// (scripts/bundle_viewer DIR runs it with DIR/replay_template.html and DIR/replay_template_data.cpp)
import { spawnSync } from 'node:child_process';
import crypto from 'node:crypto';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const DATA_MARKER = '@@CARAVAN_DATA@@';
const BUNDLE_MARKER = '/*@@CARAVAN_BUNDLE@@*/';
const CSP_MARKER = '@@CARAVAN_CSP@@';

// The page's Content-Security-Policy (issue 12, item 5), as a <meta> since replay.html is opened
// from file:// where there are no headers and 'self' means nothing useful. Nothing loads by
// default; scripts and styles run only when their text hashes to one of the page's own inline
// <script> and <style> elements, so inline event handlers (onerror=...), injected <script>
// elements, style attributes in markup, eval, remote scripts, images, fonts, frames and fetch()
// are all refused; the page needs none of them (it draws with WebGL and 2D canvases, and its data
// is inline), so images stay 'none' too rather than data:/blob:. WriteReplay fills only the JSON
// data block, which is not script (its type is application/json), so the hashes computed here hold
// for every page written from the template.
// frame-ancestors, report-uri and sandbox are left out: a <meta> policy ignores them, with a
// console error.
function contentSecurityPolicy(html) {
  const hashes = (re) => {
    const list = [];
    for (const m of html.matchAll(re)) list.push(`'sha256-${crypto.createHash('sha256').update(m[1], 'utf8').digest('base64')}'`);
    return list;
  };
  // Inline classic scripts: <script> with no src and no type (or a JavaScript type).
  const scripts = hashes(/<script(?![^>]*\b(?:src|type)=)[^>]*>([\s\S]*?)<\/script>/gi);
  const styles = hashes(/<style[^>]*>([\s\S]*?)<\/style>/gi);
  if (scripts.length !== 1) throw new Error(`the page must hold exactly one inline script, found ${scripts.length}`);
  return [
    "default-src 'none'",
    `script-src ${scripts.join(' ')}`,
    `style-src ${styles.length ? styles.join(' ') : "'none'"}`,
    "img-src 'none'",
    "connect-src 'none'",
    "base-uri 'none'",
    "form-action 'none'",
  ].join('; ');
}

function parseArgs(argv) {
  const args = { out: null, cpp: null };
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i] === '--out') args.out = argv[++i];
    else if (argv[i] === '--cpp') args.cpp = argv[++i];
    else throw new Error(`unknown argument ${argv[i]}`);
  }
  if (!args.out) throw new Error('usage: build.mjs --out TEMPLATE.html [--cpp TEMPLATE.cpp]');
  return args;
}

// node_modules comes from `npm ci` in scripts/setup; when it is missing or older than the lock file
// it is installed here (needs the network), so that the bundle never uses packages the lock does not
// pin. Only scripts/bundle_viewer (run by scripts/setup) calls this script: the build never does.
function ensureDependencies() {
  const installed = path.join(here, 'node_modules', '.package-lock.json');
  const lock = path.join(here, 'package-lock.json');
  const stale = !fs.existsSync(installed) || fs.statSync(lock).mtimeMs > fs.statSync(installed).mtimeMs + 1000;
  const missing = ['three', 'esbuild'].some((p) => !fs.existsSync(path.join(here, 'node_modules', p, 'package.json')));
  if (!missing && !stale) return;
  console.log('viewer: installing the pinned npm packages (npm ci)');
  const npm = process.platform === 'win32' ? 'npm.cmd' : 'npm';
  const r = spawnSync(npm, ['ci', '--no-audit', '--no-fund', '--loglevel=error'], { cwd: here, stdio: 'inherit' });
  if (r.status !== 0) throw new Error('npm ci failed in viewer/: run scripts/setup');
}

function writeIfChanged(file, text) {
  fs.mkdirSync(path.dirname(path.resolve(file)), { recursive: true });
  if (fs.existsSync(file) && fs.readFileSync(file, 'utf8') === text) return;
  fs.writeFileSync(file, text);
}

// The template as C++ raw string literals of at most 12000 UTF-16 units each (ISO C++ only
// promises 65536 characters per literal; -Wpedantic warns past it), cut between characters.
function cppSource(html) {
  if (html.includes('\r') || html.includes('\0')) throw new Error('template holds CR or NUL bytes');
  const delim = 'caravan';
  if (html.includes(`)${delim}"`)) throw new Error('raw-string delimiter occurs in the template');
  const chunks = [];
  for (let i = 0; i < html.length;) {
    let j = Math.min(html.length, i + 12000);
    const code = html.charCodeAt(j - 1);
    if (j < html.length && code >= 0xd800 && code <= 0xdbff) --j;  // keep surrogate pairs whole
    chunks.push(html.slice(i, j));
    i = j;
  }
  const body = chunks.map((c) => `    R"${delim}(${c})${delim}"`).join(',\n');
  return `// Generated by viewer/build.mjs from viewer/src and three.js; do not edit.\n` +
    `// The replay page template that caravan::WriteReplay fills with a run's data.\n` +
    `#include <cstddef>\n\n` +
    `namespace caravan::replay_detail {\n\n` +
    `extern const char* const kTemplateChunks[];\n` +
    `extern const std::size_t kTemplateChunkCount;\n\n` +
    `const char* const kTemplateChunks[] = {\n${body}};\n` +
    `const std::size_t kTemplateChunkCount = ${chunks.length};\n\n` +
    `}  // namespace caravan::replay_detail\n`;
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  ensureDependencies();
  const esbuild = await import('esbuild');
  const result = await esbuild.build({
    entryPoints: [path.join(here, 'src', 'main.js')],
    bundle: true,
    minify: true,
    format: 'iife',
    target: 'es2020',
    write: false,
    legalComments: 'eof',   // keeps three.js's MIT notice
    charset: 'ascii',
    logLevel: 'warning',
  });
  let js = result.outputFiles[0].text;
  // Inside <script>, "</script" would end the element early (it can only occur in strings).
  js = js.replace(/<\/(script)/gi, '<\\/$1');
  const page = fs.readFileSync(path.join(here, 'src', 'index.html'), 'utf8');
  if (page.split(BUNDLE_MARKER).length !== 2) throw new Error(`src/index.html must hold ${BUNDLE_MARKER} once`);
  const withScript = page.replace(BUNDLE_MARKER, () => js);
  if (withScript.split(DATA_MARKER).length !== 2) throw new Error(`the template must hold ${DATA_MARKER} exactly once`);
  if (withScript.split(CSP_MARKER).length !== 2) throw new Error(`src/index.html must hold ${CSP_MARKER} once`);
  // The policy goes in the <head>, ahead of every script and style it covers.
  const at = withScript.indexOf(CSP_MARKER);
  const before = withScript.slice(0, at);
  if (!before.includes('<head>') || /<(script|style)\b/i.test(before)) {
    throw new Error(`${CSP_MARKER} must come in <head>, before any <script> or <style>`);
  }
  const html = withScript.replace(CSP_MARKER, () => contentSecurityPolicy(withScript));
  writeIfChanged(args.out, html);
  if (args.cpp) writeIfChanged(args.cpp, cppSource(html));
  console.log(`viewer: ${args.out} (${(html.length / 1024).toFixed(0)} KiB)`);
}

main().catch((e) => {
  console.error(`viewer/build.mjs: ${e.message}`);
  process.exit(1);
});
