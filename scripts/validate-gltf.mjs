#!/usr/bin/env node
// Validate glTF / GLB files with the Khronos glTF validator (npm `gltf-validator`, pinned in package.json).
//
//   node scripts/validate-gltf.mjs FILE...
//
// Prints, per file, the number of errors, warnings, infos and hints and every message with its JSON
// pointer. Exits 1 when any file has an error or cannot be read, 2 on a usage error.
import { readFile } from 'node:fs/promises';
import { basename } from 'node:path';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
let validator;
try {
  validator = require('gltf-validator');
} catch {
  console.error('validate-gltf: the npm package gltf-validator is missing; run `npm ci` in the repository root');
  process.exit(2);
}

const SEVERITY = ['error', 'warning', 'info', 'hint'];
const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node scripts/validate-gltf.mjs FILE...');
  process.exit(2);
}

let failed = false;
for (const file of files) {
  let report;
  try {
    const bytes = new Uint8Array(await readFile(file));
    report = await validator.validateBytes(bytes, { uri: basename(file), maxIssues: 1000 });
  } catch (e) {
    console.log(`${file}: validation failed: ${e}`);
    failed = true;
    continue;
  }
  const i = report.issues;
  console.log(
    `${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`,
  );
  for (const m of i.messages) {
    console.log(`  ${SEVERITY[m.severity] ?? m.severity} ${m.code} at ${m.pointer ?? '-'}: ${m.message}`);
  }
  if (i.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
