// What the browser tests share: their command line, their checks, each counted, so that a test
// ends by saying how many held (a failed check is a CheckFailed naming what was expected), and the
// station they run.

import { execFile, spawn } from "node:child_process";

/** `--name value` pairs as {name: value}; throws for a stray word or a flag without a value. */
export function parseArgs(argv) {
  const out = {};
  for (let i = 0; i < argv.length; i++) {
    const flag = argv[i];
    if (!flag.startsWith("--")) throw new Error(`unexpected argument '${flag}'`);
    const value = argv[i + 1];
    if (value === undefined || value.startsWith("--")) throw new Error(`${flag} needs a value`);
    out[flag.slice(2)] = value;
    i++;
  }
  return out;
}

export class CheckFailed extends Error {}

/** Runs the station binary to completion and resolves to its stdout; rejects with a CheckFailed
 * naming the command and everything it printed. */
export function runStation(stationPath, argv, log) {
  log(`running station ${argv.join(" ")}`);
  return new Promise((resolve, reject) => {
    execFile(stationPath, argv, { maxBuffer: 16 << 20 }, (error, stdout, stderr) => {
      if (error) reject(new CheckFailed(`station ${argv[0]} failed (${error.message}):\n${stdout}${stderr}`));
      else resolve(stdout);
    });
  });
}

let checks = 0;

/** Throws CheckFailed(message) unless `condition` holds. */
export function check(condition, message) {
  if (!condition) throw new CheckFailed(message);
  checks++;
}

/** How many checks (and waits) have held so far. */
export function checkCount() {
  return checks;
}

/** Polls `probe` until it returns a truthy value; fails with `what` (and the last value) on timeout. */
export async function waitFor(what, probe, timeoutMs = 15_000, intervalMs = 100) {
  const deadline = Date.now() + timeoutMs;
  let last;
  for (;;) {
    last = await probe();
    if (last && (typeof last !== "object" || last.ok !== false)) {
      checks++;
      return last;
    }
    if (Date.now() > deadline) {
      const detail = last && typeof last === "object" ? ` (last: ${JSON.stringify(last)})` : "";
      throw new CheckFailed(`timed out after ${timeoutMs / 1000} s waiting for ${what}${detail}`);
    }
    await new Promise((r) => setTimeout(r, intervalMs));
  }
}

/**
 * The real `station` as a child process, its stdout and stderr kept (`output`), killed with this
 * process whatever happens. `log` says what it starts.
 */
export class StationProcess {
  constructor(binary, log = () => {}) {
    this.binary = binary;
    this.log = log;
    this.child = null;
    this.output = "";
    process.on("exit", () => {
      if (this.running) this.child.kill("SIGKILL");
    });
    for (const signal of ["SIGINT", "SIGTERM"]) {
      process.on(signal, () => {
        if (this.child) this.child.kill("SIGKILL");
        process.exit(130);
      });
    }
  }

  get running() {
    return this.child !== null && this.child.exitCode === null && this.child.signalCode === null;
  }

  /** How it ended ("code 0", "SIGKILL"), or "running". */
  get ending() {
    if (this.running) return "running";
    return this.child?.signalCode ?? `code ${this.child?.exitCode}`;
  }

  /** Runs `binary ...argv`; resolves to its base URL once it prints its 'listening on' line. */
  start(argv, timeoutMs = 90_000) {
    this.log(`starting ${this.binary} ${argv.join(" ")}`);
    const child = spawn(this.binary, argv, { stdio: ["ignore", "pipe", "pipe"] });
    this.child = child;
    return new Promise((resolve, reject) => {
      let stdout = "";
      const timer = setTimeout(
        () => reject(new CheckFailed(`station printed no 'listening on' line within ${timeoutMs / 1000} s`)),
        timeoutMs,
      );
      child.stdout.on("data", (chunk) => {
        const text = chunk.toString();
        this.output += text;
        stdout += text;
        const match = stdout.match(/station: listening on (http:\/\/[^\s]+)/);
        if (match) {
          clearTimeout(timer);
          resolve(match[1].replace(/\/$/, ""));
        }
      });
      child.stderr.on("data", (chunk) => {
        this.output += chunk.toString();
      });
      child.on("error", (e) => {
        clearTimeout(timer);
        reject(new CheckFailed(`station could not start: ${e.message}`));
      });
      child.on("exit", (code, signal) => {
        clearTimeout(timer);
        this.output += `\n[station exited: ${signal ?? `code ${code}`}]\n`;
        reject(new CheckFailed(`station exited (${signal ?? `code ${code}`}) before listening`));
      });
    });
  }

  /** SIGTERM, then SIGKILL after 5 s; how it ended ("code 0" for a clean stop), null if it was not running. */
  async stop() {
    if (!this.running) return null;
    const child = this.child;
    const exited = new Promise((r) => child.once("exit", (code, signal) => r(signal ?? `code ${code}`)));
    child.kill("SIGTERM");
    const timeout = new Promise((r) => setTimeout(() => r("timeout"), 5000));
    const ended = await Promise.race([exited, timeout]);
    if (ended !== "timeout") return ended;
    child.kill("SIGKILL");
    await exited;
    return "no exit within 5 s of SIGTERM (killed)";
  }
}

/** The size, frame count, luminance mean and variance of a canvas on the page, sampled every
 * 4th pixel: for page.evaluate (self-contained, it runs in the page). */
export function canvasStats(id) {
  const canvas = document.getElementById(id);
  if (!canvas) return { ok: false, error: `no #${id}` };
  const context = canvas.getContext("2d");
  const data = context.getImageData(0, 0, canvas.width, canvas.height).data;
  let sum = 0;
  let sum2 = 0;
  let n = 0;
  for (let i = 0; i < data.length; i += 16) {
    const l = (data[i] + data[i + 1] + data[i + 2]) / 3;
    sum += l;
    sum2 += l * l;
    n++;
  }
  const mean = sum / n;
  return { frames: Number(canvas.dataset.frames || 0), variance: sum2 / n - mean * mean, mean,
           width: canvas.width, height: canvas.height };
}
