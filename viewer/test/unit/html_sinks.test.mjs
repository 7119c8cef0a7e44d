// The page's sources never parse strings as HTML (issue 12, item 5): robot and scenario names and
// the description come from a scenario file that anyone may have written, so they go into the page
// as text (textContent, createElement, new Option). Comments are skipped; the CSP in build.mjs
// would still stop an inline handler, this keeps the code from relying on it.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const src = path.join(path.dirname(fileURLToPath(import.meta.url)), '..', '..', 'src');
const SINKS = /\b(innerHTML|outerHTML|insertAdjacentHTML|document\.write(ln)?|srcdoc|createContextualFragment|DOMParser|setHTMLUnsafe|parseHTMLUnsafe)\b|\beval\s*\(|\bnew\s+Function\s*\(|\bsetAttribute\s*\(\s*['"](on\w+|style|src|href)['"]/;

test('viewer sources use no HTML-parsing sinks', () => {
  const found = [];
  for (const file of fs.readdirSync(src).filter((f) => f.endsWith('.js'))) {
    fs.readFileSync(path.join(src, file), 'utf8').split('\n').forEach((line, k) => {
      const code = line.replace(/\/\/.*$/, '');
      if (SINKS.test(code)) found.push(`${file}:${k + 1}: ${line.trim()}`);
    });
  }
  assert.deepEqual(found, []);
});
