// What the browser tests share: their command line and their checks, each counted, so that a
// test ends by saying how many held. A failed check is a CheckFailed naming what was expected.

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
