#!/usr/bin/env node
// Validates a .glb or .gltf file with the Khronos glTF validator
// (npm package gltf-validator; install with `npm ci` in the repo root).
//
// Usage: node scripts/validate-gltf.mjs FILE [--json]
//
// Prints the issue counts and every message; with --json, prints the whole
// report as JSON instead. External resources (buffers, images) are loaded
// only from FILE's own folder: URIs that resolve elsewhere, or through a
// symbolic link elsewhere, are refused.
//
// Exit status: 0 when the report has no errors, 1 when it has errors,
// 2 when the file could not be read or validated at all.

import { readFile, realpath } from 'node:fs/promises';
import path from 'node:path';
import validator from 'gltf-validator';

const SEVERITY = ['error', 'warning', 'info', 'hint'];

function usage(message) {
    console.error(`validate-gltf: ${message}`);
    console.error('usage: node scripts/validate-gltf.mjs FILE.glb|FILE.gltf [--json]');
    process.exit(2);
}

// Loads `uri` relative to `folder`, refusing anything outside it.
async function loadBeside(folder, uri) {
    if (/^[a-z][a-z0-9+.-]*:/i.test(uri)) {
        throw new Error(`refusing non-relative URI ${uri}`);
    }
    const target = path.resolve(folder, decodeURIComponent(uri));
    const real = await realpath(target);
    const relative = path.relative(folder, real);
    if (relative === '' || relative.startsWith('..') || path.isAbsolute(relative)) {
        throw new Error(`refusing ${uri}: outside ${folder}`);
    }
    return new Uint8Array(await readFile(real));
}

async function main() {
    const args = process.argv.slice(2);
    const json = args.includes('--json');
    const files = args.filter((a) => a !== '--json');
    if (files.length !== 1) usage('expected exactly one file');
    const file = files[0];

    let bytes;
    let folder;
    try {
        bytes = new Uint8Array(await readFile(file));
        folder = await realpath(path.dirname(path.resolve(file)));
    } catch (e) {
        usage(`cannot read ${file}: ${e.message}`);
    }

    let report;
    try {
        report = await validator.validateBytes(bytes, {
            uri: path.basename(file),
            maxIssues: 0,
            writeTimestamp: false,
            externalResourceFunction: (uri) => loadBeside(folder, uri),
        });
    } catch (e) {
        console.error(`validate-gltf: ${file}: validator failed: ${e}`);
        process.exit(2);
    }

    const issues = report.issues;
    if (json) {
        console.log(JSON.stringify(report, null, 2));
    } else {
        console.log(`${file}: glTF validator ${report.validatorVersion}`);
        for (const m of issues.messages) {
            const where = m.pointer ? ` at ${m.pointer}` : m.offset !== undefined ? ` at byte ${m.offset}` : '';
            console.log(`  ${SEVERITY[m.severity] ?? m.severity}: ${m.code}${where}: ${m.message}`);
        }
        console.log(
            `errors: ${issues.numErrors}, warnings: ${issues.numWarnings}, ` +
            `infos: ${issues.numInfos}, hints: ${issues.numHints}`
        );
    }
    // exitCode, not exit(): a report larger than the pipe's buffer is
    // still being written, and exit() would cut it off
    process.exitCode = issues.numErrors > 0 ? 1 : 0;
}

main();
