// Browser test of `station serve --stream-size` (issue 34): a stream larger than the scene's
// 640 x 480 offscreen buffer reaches the Live page at the size asked, and a size beyond the limit
// is refused before the station listens.
//
// usage: node web/test/stream_size.mjs --station <path to station> [--artifacts <dir>]
//   (or TRA_STATION=<path>). Starts `station serve --scene drawer --port 0 --recordings <fresh>
//   --stream-size 1280x720 --fps 5`, drives Debian's chromium through playwright-core and checks
//   that frames arrive on the over_shoulder canvas at 1280 x 720 (the canvas takes each decoded
//   frame's size) and on the wrist canvas at 640 x 360, not blank; then that `station serve
//   --stream-size 4000x4000` exits non-zero naming --stream-size and its limit without ever
//   listening. Exits 0 when every check passed, 1 with a message naming the failed one.

import { execFile } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

import { CheckFailed, StationProcess, canvasStats, check, checkCount, parseArgs, waitFor } from "./harness.mjs";

const kChromium = "/usr/bin/chromium";

const args = parseArgs(process.argv.slice(2));
const stationPath = args.station ?? process.env.TRA_STATION;
const artifacts = path.resolve(process.env.TRA_E2E_ARTIFACTS || args.artifacts || "stream-size-artifacts");

let stage = "setup";

function log(text) {
  console.log(`web_stream_size [${stage}] ${text}`);
}


/** Runs the station binary to its end: its exit code (null if killed) and everything it printed. */
function runStation(argv, timeoutMs = 60_000) {
  log(`running station ${argv.join(" ")}`);
  return new Promise((resolve) => {
    execFile(stationPath, argv, { timeout: timeoutMs }, (error, stdout, stderr) => {
      resolve({ code: error ? error.code ?? null : 0, output: `${stdout}${stderr}` });
    });
  });
}

async function live(browser, base) {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(e.message));
  await page.goto(`${base}/`);
  await waitFor("the WebSocket to connect", () =>
    page.getAttribute("#connection", "data-state").then((s) => s === "open"));
  for (const [camera, width, height] of [["over_shoulder", 1280, 720], ["wrist", 640, 360]]) {
    const stats = await waitFor(`${width}x${height} frames on the ${camera} canvas (not blank)`, async () => {
      const s = await page.evaluate(canvasStats, `cam-${camera}`);
      return s.frames >= 2 && s.width === width && s.height === height && s.variance > 20 ? s : { ok: false, ...s };
    }, 60_000);
    log(`${camera}: ${stats.frames} frames, ${stats.width}x${stats.height}, luminance variance ${stats.variance.toFixed(0)}`);
  }
  await page.screenshot({ path: path.join(artifacts, "01-live-1280x720.png") });
  check(pageErrors.length === 0, `the live page logged errors: ${pageErrors.join(" | ")}`);
}

async function main() {
  fs.mkdirSync(artifacts, { recursive: true });
  const station = new StationProcess(stationPath, log);
  let recordings = null;
  let browser = null;
  let failed = null;
  try {
    check(stationPath, "no station binary: pass --station PATH or set TRA_STATION");
    check(fs.existsSync(stationPath), `station binary '${stationPath}' does not exist`);
    check(fs.existsSync(kChromium), `no browser at ${kChromium} (Debian's chromium package)`);
    recordings = fs.mkdtempSync(path.join(os.tmpdir(), "tra-stream-size-"));

    stage = "refused";
    const refused = await runStation(["serve", "--scene", "drawer", "--port", "0", "--recordings", recordings,
                                      "--stream-size", "4000x4000"]);
    check(refused.code !== 0 && refused.code !== null,
          `station serve --stream-size 4000x4000 did not exit with an error (code ${refused.code}):\n${refused.output}`);
    check(refused.output.includes("--stream-size 4000x4000: at most 1920x1080"),
          `the refusal does not name --stream-size and its limit:\n${refused.output}`);
    check(!refused.output.includes("listening on"), `the station listened before refusing:\n${refused.output}`);

    stage = "live 1280x720";
    const base = await station.start(["serve", "--scene", "drawer", "--port", "0", "--recordings", recordings,
                                      "--stream-size", "1280x720", "--fps", "5"]);
    check(station.output.includes("stream 1280x720"), `the station does not say it streams 1280x720:\n${station.output}`);
    browser = await chromium.launch({
      executablePath: kChromium,
      args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"],
    });
    await live(browser, base);
    check(!/live view: /.test(station.output), `the live view logged errors:\n${station.output}`);
  } catch (e) {
    failed = e;
  } finally {
    if (browser) await browser.close().catch(() => {});
    await station.stop();
    fs.writeFileSync(path.join(artifacts, "station.log"), station.output);
    if (recordings) fs.rmSync(recordings, { recursive: true, force: true });
  }
  if (failed) {
    const what = failed instanceof CheckFailed ? failed.message : failed.stack ?? String(failed);
    console.error(`web_stream_size: FAILED at '${stage}': ${what}`);
    console.error(`web_stream_size: station output:\n${station.output.split("\n").slice(-25).join("\n")}`);
    process.exit(1);
  }
  console.log(`web_stream_size: all ${checkCount()} checks passed; screenshot in ${artifacts}`);
}

await main();
