// Starts `skylit view … --no-open --port 0` as a child process and waits
// for the URL it prints; used by viewer-screenshot.mjs and
// viewer-bench.mjs. stop() sends SIGINT (Ctrl-C) and waits for the exit.

import { spawn } from 'node:child_process';
import { createInterface } from 'node:readline';

/**
 * @param {string[]} command the skylit command line, e.g. ['target/release/skylit', 'view', 'x.gml']
 * @returns {Promise<{url: string, stop: () => Promise<void>}>}
 */
export function serve(command, { timeoutMs = 15 * 60 * 1000 } = {}) {
  const [program, ...args] = command;
  const child = spawn(program, [...args, '--no-open', '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
  const exited = new Promise((resolve) => child.on('exit', resolve));
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => {
      child.kill('SIGINT');
      reject(new Error(`${program} printed no URL within ${timeoutMs / 1000} s`));
    }, timeoutMs);
    child.on('error', (e) => {
      clearTimeout(timer);
      reject(e);
    });
    child.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`${program} exited (${code}) before serving`));
    });
    createInterface({ input: child.stdout }).on('line', (line) => {
      const m = line.match(/http:\/\/\S+/);
      if (!m) return;
      clearTimeout(timer);
      resolve({
        url: m[0],
        stop: async () => {
          child.kill('SIGINT');
          await exited;
        },
      });
    });
  });
}
