// Browser end-to-end test of the station's web UI, against the real `station serve`.
//
// usage: node web/test/e2e.mjs --station <path to station> [--artifacts <dir>]
//   (or TRA_STATION=<path>); screenshots of each stage go to $TRA_E2E_ARTIFACTS, else --artifacts,
//   else ./e2e-artifacts. Exits 0 when every check passed, 1 with a message naming the failed one.
//
// It first makes a tiny TRA checkpoint (`station demos`, two per training task, and `station
// train`, 150 small-batch steps), evaluates it into a fresh recordings folder (`station eval
// --suite drawer:open_drawer,drawer:close_drawer --seeds 1000-1001 --recordings <it>`), then
// starts `station serve --scene drawer --port 0 --recordings <that folder> --stream-size 320x240
// --policy <checkpoint>`, drives Debian's chromium through playwright-core and checks: frames
// arrive on both canvases; picking open_drawer selects it on the station; a teleop demo starts;
// held keys move the end effector by more than 1 cm; Enter saves the demo and it is recorded; a
// policy episode on "open the drawer" shows its checkpoint, inference time and alignment chart,
// and ends; the episodes page lists the demo with its instruction and conditioning (and the
// composite episode's typed sentence), every bar of its chart is labelled with its driver and
// count; a human score is stored and survives a reload; the human and instruction filters keep
// and drop rows; the replay's review video moves to the scrubber's step and plays with the step
// table following it, and the recorded frames change with the scrubber; the suite view offers
// the eval run, its per-task table shows both tasks with the k/n of the run's outcomes, its
// chart loads, a count narrows the episodes table to exactly its episodes (and the chip clears
// it), the Run filter lists the run's episodes, and the comparison of two checkpoints (the run's
// tra as A and B) shows each task's counts with a difference of 0. The station is always killed.

import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

import { CheckFailed, runStation as runStationWith, StationProcess, canvasStats, check, checkCount, parseArgs, waitFor } from "./harness.mjs";

const kChromium = "/usr/bin/chromium";
const kStartTimeoutMs = 90_000;
const kTask = "open_drawer";
const kPolicy = "e2e-tra";
const kSuiteTasks = ["open_drawer", "close_drawer"];
const kSuiteSeeds = [1000, 1001];

// --- arguments -----------------------------------------------------------------------------

const args = parseArgs(process.argv.slice(2));
const stationPath = args.station ?? process.env.TRA_STATION;
const artifacts = path.resolve(process.env.TRA_E2E_ARTIFACTS || args.artifacts || "e2e-artifacts");

// --- checks --------------------------------------------------------------------------------

let stage = "setup";

function log(text) {
  console.log(`web_e2e [${stage}] ${text}`);
}

// --- the station ---------------------------------------------------------------------------

const station = new StationProcess(stationPath, log);
let recordings = null;
let checkpointDir = null;

/** Runs the station binary to completion (harness.mjs's runStation with this test's binary and log). */
function runStation(argv) {
  return runStationWith(stationPath, argv, log);
}

/** A tiny TRA checkpoint of the drawer scene: a few demos, 150 small-batch steps. */
async function makeCheckpoint() {
  check(stationPath, "no station binary: pass --station PATH or set TRA_STATION");
  check(fs.existsSync(stationPath), `station binary '${stationPath}' does not exist`);
  checkpointDir = fs.mkdtempSync(path.join(os.tmpdir(), "tra-e2e-policy-"));
  const demos = path.join(checkpointDir, "demos");
  await runStation(["demos", "--scene", "drawer", "--tasks", "training", "--episodes-per-task", "2",
                    "--no-frames", "--out", demos]);
  const checkpoint = path.join(checkpointDir, `${kPolicy}.pt`);
  await runStation(["train", "--method", "tra", "--data", demos, "--steps", "150", "--batch", "32",
                    "--warmup", "0", "--log-every", "25", "--threads", "1", "--out", checkpoint]);
  check(fs.existsSync(checkpoint), `station train wrote no ${checkpoint}`);
  return checkpoint;
}

/** `station eval` of the checkpoint on the suite into the recordings folder; its run id. */
async function evalCheckpoint(checkpoint) {
  const out = path.join(checkpointDir, "eval-run");
  const stdout = await runStation([
    "eval", "--suite", kSuiteTasks.map((t) => `drawer:${t}`).join(","),
    "--seeds", `${kSuiteSeeds[0]}-${kSuiteSeeds[kSuiteSeeds.length - 1]}`, "--policy", checkpoint,
    "--workers", "1", "--video", "policy", "--out", out, "--recordings", recordings]);
  const match = stdout.match(/^# station eval (\S+)/m);
  check(match, `station eval printed no '# station eval RUN' table header:\n${stdout}`);
  const kept = path.join(recordings, "suites", `${match[1]}.json`);
  check(fs.existsSync(kept), `station eval kept no table of run ${match[1]} in the store (${kept})`);
  log(`evaluated run ${match[1]}:\n${stdout}`);
  return match[1];
}

function startStation(checkpoint) {
  return station.start(["serve", "--scene", "drawer", "--port", "0", "--recordings", recordings,
                        "--stream-size", "320x240", "--clause-steps", "10", "--policy", checkpoint],
                       kStartTimeoutMs);
}

// --- page probes ---------------------------------------------------------------------------

/** The luminance of every pixel of a loaded <img>, at its natural size. */
function imageLuma(selector) {
  const img = document.querySelector(selector);
  if (!img || !img.complete || img.naturalWidth === 0) return null;
  const canvas = document.createElement("canvas");
  canvas.width = img.naturalWidth;
  canvas.height = img.naturalHeight;
  const context = canvas.getContext("2d");
  context.drawImage(img, 0, 0);
  const data = context.getImageData(0, 0, canvas.width, canvas.height).data;
  const luma = [];
  for (let i = 0; i < data.length; i += 4) luma.push(Math.round((data[i] + data[i + 1] + data[i + 2]) / 3));
  return { index: img.dataset.index, width: canvas.width, height: canvas.height, luma };
}

/** How many pixels differ by more than `threshold` grey levels. */
function changedPixels(a, b, threshold = 16) {
  let changed = 0;
  for (let i = 0; i < a.length; i++) if (Math.abs(a[i] - b[i]) > threshold) changed++;
  return changed;
}

function distance(a, b) {
  return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

async function readEe(page) {
  const text = await page.getAttribute("#ee", "data-ee");
  return text ? JSON.parse(text) : null;
}

async function screenshot(page, name) {
  const file = path.join(artifacts, `${name}.png`);
  await page.screenshot({ path: file, fullPage: true });
  log(`screenshot ${file}`);
}

/** GET a JSON resource of the station from node (beside the page's own requests). */
async function apiJson(page, url) {
  const response = await page.request.get(url);
  check(response.ok(), `GET ${url} answers ${response.status()}: ${await response.text()}`);
  return response.json();
}

/** The episode ids of the rows of the episodes table, sorted. */
function tableIds(page) {
  return page.$$eval("[data-testid=episode-row]", (rows) => rows.map((r) => r.dataset.id).sort());
}

async function expectNoErrorBanner(page) {
  const visible = await page.isVisible("#error-banner");
  const message = visible ? await page.textContent("#error-banner [data-message]") : "";
  check(!visible, `the page shows an error: ${message}`);
}

// --- the scenario --------------------------------------------------------------------------

async function run(browser, base, runId) {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(e.message));
  page.on("console", (m) => {
    if (m.type() === "error") pageErrors.push(`console: ${m.text()}`);
  });

  stage = "token from the URL";
  // the URL an off-loopback station prints carries its token: the page keeps it and drops it
  // from the address bar
  await page.goto(`${base}/?token=e2e-token`);
  const adopted = await page.evaluate(() => ({ token: localStorage.getItem("tra.token"), url: location.href }));
  check(adopted.token === "e2e-token", `the page did not keep the URL's token: ${JSON.stringify(adopted)}`);
  check(!adopted.url.includes("token"), `the token stayed in the address bar: ${adopted.url}`);
  await page.evaluate(() => localStorage.removeItem("tra.token"));

  stage = "live page";
  await page.goto(`${base}/`);
  await waitFor("the WebSocket to connect", () =>
    page.getAttribute("#connection", "data-state").then((s) => s === "open"));
  for (const camera of ["over_shoulder", "wrist"]) {
    const stats = await waitFor(`frames on the ${camera} canvas (not blank)`, async () => {
      const s = await page.evaluate(canvasStats, `cam-${camera}`);
      return s.frames >= 3 && s.variance > 20 ? s : { ok: false, ...s };
    }, 30_000);
    log(`${camera}: ${stats.frames} frames, ${stats.width}x${stats.height}, luminance variance ${stats.variance.toFixed(0)}`);
  }
  check((await page.evaluate(canvasStats, "cam-over_shoulder")).width === 320,
        "over_shoulder frames are not 320 wide (--stream-size 320x240)");
  await waitFor("a frame rate shown for over_shoulder", () =>
    page.getAttribute("#stats-over_shoulder", "data-fps").then((f) => Number(f) > 0));
  await waitFor("a ping round trip shown", () =>
    page.textContent("#rtt").then((t) => /\d+ ms/.test(t)), 10_000);
  await waitFor("a status event (ee shown)", () => readEe(page));
  await screenshot(page, "01-live");

  stage = "pick task";
  await waitFor(`task ${kTask} offered`, () =>
    page.$$eval("#task option", (os, t) => os.some((o) => o.value === t), kTask));
  await waitFor("the task picker enabled", () => page.isEnabled("#task"));
  await page.selectOption("#task", kTask);
  await waitFor(`the station to select ${kTask}`, () =>
    page.getAttribute("#seed-current", "data-task").then((t) => t === kTask), 20_000);
  const instruction = await page.inputValue("#instruction");
  check(instruction.length > 0, "the instruction box is empty after picking a task");
  await waitFor("the sub-goal checklist of the task", () =>
    page.$$eval("#checklist li[data-met]", (li) => li.length > 0));

  stage = "teleop demo";
  await page.check("#driver-teleop");
  await waitFor("Start enabled", () => page.isEnabled("#start"));
  await page.click("#start");
  await waitFor("the teleop demo to run", () =>
    page.getAttribute("#episode-info", "data-driver").then((d) => d === "teleop"), 15_000);
  check(await page.isVisible("#demo-bar"), "the demo bar (save / discard / re-record) is not shown");
  const focused = await page.evaluate(() => document.activeElement?.id);
  check(focused === "stage", `Start left focus on '${focused}', not on the camera view`);
  await screenshot(page, "02-demo-started");

  const ee0 = await readEe(page);
  check(Array.isArray(ee0) && ee0.length === 3, `no end-effector position shown (${JSON.stringify(ee0)})`);
  await page.keyboard.down("KeyW");
  await page.keyboard.down("KeyR");
  let moved;
  try {
    moved = await waitFor("the end effector to move more than 1 cm while W and R are held", async () => {
      const ee = await readEe(page);
      const d = distance(ee, ee0);
      return d > 0.01 ? { ee, d } : { ok: false, ee, d };
    }, 20_000, 200);
    await page.waitForTimeout(600);
  } finally {
    await page.keyboard.up("KeyW");
    await page.keyboard.up("KeyR");
  }
  log(`ee moved ${(moved.d * 100).toFixed(1)} cm: ${JSON.stringify(ee0)} -> ${JSON.stringify(moved.ee)}`);
  check(moved.ee[0] > ee0[0], `W (forward, +x) did not increase x: ${ee0[0]} -> ${moved.ee[0]}`);
  await page.keyboard.press("Space");
  check((await page.getAttribute("#gripper-cmd", "data-open")) === "false", "Space did not close the gripper command");
  await page.waitForTimeout(800);
  await page.keyboard.press("Space");
  check((await page.getAttribute("#gripper-cmd", "data-open")) === "true", "Space did not reopen the gripper command");
  await page.waitForTimeout(400);
  const steps = await page.textContent("#step");
  check(/^[1-9]\d* \//.test(steps.trim()), `the demo recorded no steps (step shows '${steps}')`);
  await screenshot(page, "03-moved");

  stage = "save demo";
  await page.keyboard.press("Enter");
  const recorded = await waitFor("a 'recorded' event in the log", () =>
    page.$$eval("#log a[href^='episodes.html#']", (links) => links.map((a) => a.getAttribute("href")).pop()),
    60_000, 250);
  const id = decodeURIComponent(recorded.split("#")[1]);
  log(`recorded episode ${id}`);
  await waitFor("the demo to end on the live page", () =>
    page.getAttribute("#episode-info", "data-driver").then((d) => d === ""));
  await expectNoErrorBanner(page);
  await screenshot(page, "04-saved");
  check(pageErrors.length === 0, `the live page logged errors: ${pageErrors.join(" | ")}`);

  stage = "policies by scene";
  // the picker offers the checkpoints of the scene on screen: none on another scene
  const sceneShown = (name) => () =>
    page.getAttribute("#seed-current", "data-scene").then((s) => s === name);
  const switched = Date.now();
  await page.selectOption("#scene", "semantic_generalization");
  // the picker shows the new scene's tasks at once: the goal thumbnails render later, in turn
  await waitFor("the new scene's tasks in the picker within a second", () =>
    page.$$eval("#task option", (os) => os.some((o) => o.value === "put_sushi_in_bowl")), 1_000, 25);
  const tasksAfterMs = Date.now() - switched;
  const thumbs = await page.$$eval("#goal-gallery img", (imgs) => ({
    total: imgs.length, loaded: imgs.filter((i) => i.complete && i.naturalWidth > 0).length }));
  log(`scene switch: tasks shown after ${tasksAfterMs} ms, ${thumbs.loaded} of ${thumbs.total} goal thumbnails loaded then`);
  check((await page.inputValue("#instruction")) !== instruction,
        `the old scene's instruction '${instruction}' stayed in the box`);
  await waitFor("the station on scene semantic_generalization", sceneShown("semantic_generalization"), 30_000);
  await waitFor("the Policy driver disabled where no checkpoint was trained", () =>
    page.isDisabled("#driver-policy"));
  const none = await page.textContent("#policy-name");
  check(/none for scene semantic_generalization/.test(none) && /loaded for drawer/.test(none),
        `the policy line does not say none fits this scene: '${none}'`);
  await waitFor("the scene's tasks in the picker", () =>
    page.$$eval("#task option", (os) => os.some((o) => o.value === "put_sushi_in_bowl")));
  await screenshot(page, "04b-no-policy-for-scene");
  await page.selectOption("#scene", "drawer");
  await waitFor("the station back on scene drawer", sceneShown("drawer"), 30_000);
  await page.selectOption("#task", kTask);
  await waitFor("the task reset", () =>
    page.getAttribute("#seed-current", "data-task").then((t) => t === kTask));

  stage = "policy episode";
  await waitFor("the Policy driver enabled (a checkpoint is loaded)", () => page.isEnabled("#driver-policy"));
  await page.check("#driver-policy");
  await waitFor("the policy options shown", () => page.isVisible("#policy-options"));
  await waitFor(`checkpoint ${kPolicy} offered`, () =>
    page.$$eval("#policy option", (os, id) => os.some((o) => o.value === id), kPolicy));
  await page.selectOption("#policy", kPolicy);
  const about = await page.textContent("#policy-about");
  check(/tra \(state mode\)/.test(about) && /language and goal/.test(about),
        `the checkpoint's method, mode and conditionings are not shown: '${about}'`);
  await page.check("#conditioning-language");
  await waitFor("the training curve of the checkpoint", () =>
    page.getAttribute("#training-chart path[data-series=loss]", "data-points").then((n) => Number(n) >= 2));
  await page.fill("#instruction", "open the drawer");
  await waitFor("Start enabled", () => page.isEnabled("#start"));
  await page.click("#start");
  await waitFor(`the policy ${kPolicy} to drive`, () =>
    page.getAttribute("#episode-info", "data-driver").then((d) => d === `policy:${kPolicy}`), 30_000);
  const points = await waitFor("the alignment chart to plot steps", () =>
    page.getAttribute("#alignment-chart path[data-series]", "data-points").then((n) => (Number(n) >= 3 ? Number(n) : null)),
    30_000, 200);
  const inference = await waitFor("the inference time per step shown", () =>
    page.textContent("#policy-inference").then((t) => (/\d+\.\d+ ms\/step/.test(t) ? t : null)));
  check((await page.getAttribute("#policy-driving", "data-checkpoint")) === kPolicy,
        "the policy panel does not name the checkpoint that drives");
  check((await page.getAttribute("#policy-conditioning", "data-conditioning")) === "language",
        "the policy panel does not show the language conditioning");
  check((await page.textContent("#policy-conditioning")).includes("open the drawer"),
        "the policy panel does not show the instruction");
  log(`policy driving: ${points} steps plotted, inference ${inference}, nearest goal ` +
      `${await page.textContent("#policy-nearest")}`);
  await screenshot(page, "05-policy-driving");
  await waitFor("the policy episode to end", () =>
    page.getAttribute("#episode-info", "data-driver").then((d) => d === ""), 60_000, 50);
  const endedAt = Date.now();
  const strip = await waitFor("the result strip over the camera within a second of the end", async () => {
    if (!(await page.isVisible("#result-strip"))) return null;
    return { outcome: await page.getAttribute("#result-strip", "data-outcome"), text: await page.textContent("#result-strip") };
  }, 1_000, 25);
  check(["success", "failure"].includes(strip.outcome) && /\d+ steps? · ended by/.test(strip.text),
        `the result strip does not say the outcome, steps and why: ${JSON.stringify(strip)}`);
  log(`result strip after ${Date.now() - endedAt} ms: ${strip.text}`);
  await waitFor("the policy episode recorded", () =>
    page.$$eval("#log li", (items, id) => items.some((li) => li.textContent.includes(`policy:${id}`) &&
                                                               li.textContent.includes("recorded")), kPolicy),
    30_000, 250);
  check((await page.textContent("#policy-state")).trim() === "last episode",
        "the policy panel does not keep the last episode after it ended");
  await expectNoErrorBanner(page);
  await screenshot(page, "06-policy-ended");

  stage = "start from the seed's start";
  // a demo moves the arm and is thrown away; the next Start begins from the seed's start again
  await page.check("#driver-teleop");
  await page.click("#start");
  await waitFor("a teleop demo", () => page.getAttribute("#episode-info", "data-driver").then((d) => d === "teleop"));
  // the seed this Start reset to (the policy episode's end may have moved the seed in use on)
  const demoSeed = (await page.textContent("#seed-current")).trim();
  const eeDemoStart = await readEe(page);
  await page.keyboard.down("KeyR");
  await waitFor("the arm moved up", () => readEe(page).then((ee) => (distance(ee, eeDemoStart) > 0.01 ? ee : null)), 20_000, 100);
  await page.keyboard.up("KeyR");
  await page.click("#discard-demo");
  await waitFor("the demo discarded", () => page.getAttribute("#episode-info", "data-driver").then((d) => d === ""));
  check(/fresh reset of seed/.test(await page.textContent("#start-summary")),
        `Start does not say it resets: '${await page.textContent("#start-summary")}'`);
  await page.click("#start");
  await waitFor("the next demo", () => page.getAttribute("#episode-info", "data-driver").then((d) => d === "teleop"));
  // the status that shows the reset may reach the seed line a moment after the arm: both are waited for
  const eeStart = await waitFor(`the end effector back at the start of seed '${demoSeed}', and that seed in use`, () =>
    readEe(page).then(async (ee) => {
      const seed = (await page.textContent("#seed-current")).trim();
      return distance(ee, eeDemoStart) < 1e-4 && seed === demoSeed ? ee : { ok: false, ee, seed };
    }), 5_000, 50);
  log(`started again at ${JSON.stringify(eeStart)} (seed ${demoSeed} starts at ${JSON.stringify(eeDemoStart)})`);
  await page.click("#discard-demo");
  await waitFor("the demo discarded", () => page.getAttribute("#episode-info", "data-driver").then((d) => d === ""));

  stage = "goal from the gallery";
  // picking a task's goal makes the policy goal-conditioned on it, and Start runs exactly that
  await page.check("#driver-policy");
  await page.selectOption("#policy", kPolicy);
  await page.check("#conditioning-language");
  const goalThumb = '[data-testid=goal-thumb][data-goal-id="task:close_drawer"]';
  await waitFor("the close_drawer goal in the gallery", () => page.$(goalThumb), 30_000);
  await page.click(goalThumb);
  check(await page.isChecked("#conditioning-goal"), "picking a gallery goal left the policy on language");
  const summary = await page.textContent("#start-summary");
  check(/goal of task close_drawer/.test(summary), `Start does not say it runs the goal: '${summary}'`);
  await page.click("#start");
  await waitFor("a goal-conditioned episode of the picked goal", async () => {
    const c = await page.getAttribute("#policy-conditioning", "data-conditioning");
    const text = await page.textContent("#policy-conditioning");
    const driving = await page.getAttribute("#policy-state", "data-driving");
    return c === "goal" && text.includes("close_drawer") && driving === "true" ? text : { ok: false, c, text, driving };
  }, 30_000, 100);
  await screenshot(page, "06a-goal-from-gallery");
  await page.click("#stop");
  await waitFor("the goal episode stopped", () => page.getAttribute("#episode-info", "data-driver").then((d) => d === ""), 15_000);
  await page.click("#goal-none");
  check(await page.isChecked("#conditioning-language"), "No goal did not bring language back");

  stage = "a sentence no task says";
  // the station asks which task it is; run unscored, the episode keeps no automatic score
  await page.check("#driver-teleop");
  await page.fill("#instruction", "wiggle the arm a little");
  check((await page.getAttribute("#start-summary", "data-asks")) === "true",
        "Start does not warn that the sentence names no task");
  const beforeUnscored = await page.$$eval("#log a[href^='episodes.html#']", (links) => links.map((a) => a.getAttribute("href")).pop());
  await page.click("#start");
  await waitFor("the page asks which task it is", () => page.isVisible("#task-chooser"), 5_000);
  const choices = await page.$$eval("[data-testid=choose-task]", (bs) => bs.map((b) => b.dataset.task));
  check(choices.length === 3 && choices.includes("open_drawer"), `the chooser offers ${JSON.stringify(choices)}`);
  check((await page.getAttribute("#episode-info", "data-driver")) === "", "an episode started before the task was chosen");
  await screenshot(page, "06c-which-task");
  await page.click("#run-unscored");
  await waitFor("the unscored demo running", () => page.getAttribute("#episode-info", "data-driver").then((d) => d === "teleop"));
  check((await page.textContent("#progress-summary")).trim() === "unscored", "the sub-goals do not say unscored");
  check(await page.isVisible("#stage-keys"), "the teleop keys are not shown beside the camera during a demo");
  await page.keyboard.down("KeyW");
  await page.waitForTimeout(800);
  await page.keyboard.up("KeyW");
  await page.keyboard.press("Enter");
  const unscoredHref = await waitFor("the unscored demo recorded", () =>
    page.$$eval("#log a[href^='episodes.html#']", (links) => links.map((a) => a.getAttribute("href")).pop())
      .then((href) => (href && href !== beforeUnscored ? href : null)), 30_000, 100);
  const unscored = await apiJson(page, `${base}/api/episodes/${unscoredHref.split("#")[1]}`);
  check(unscored.scored === false && unscored.success === null && unscored.partial === null &&
        unscored.instruction === "wiggle the arm a little",
        `the unscored demo is stored with a score: ${JSON.stringify({ scored: unscored.scored, success: unscored.success, instruction: unscored.instruction })}`);
  check((await page.getAttribute("#result-strip", "data-outcome")) === "unscored", "the result strip does not say unscored");
  await page.check("#driver-policy");

  stage = "composite instruction";
  // split into two clauses, carried out one after the other; the station runs with
  // --clause-steps 10, so the second clause is under way by step 10 even if the first never ends
  await page.selectOption("#policy", kPolicy);
  await page.check("#conditioning-language");
  await page.fill("#instruction", "open the drawer and then close the drawer");
  await waitFor("Start enabled", () => page.isEnabled("#start"));
  const lastRecorded = () =>
    page.$$eval("#log a[href^='episodes.html#']", (links) => links.map((a) => a.getAttribute("href")).pop());
  const beforeComposite = await lastRecorded();
  await page.click("#start");
  // no task says the composite sentence: it runs as the task the operator names
  await waitFor("the page asks which task the composite sentence is", () => page.isVisible("#task-chooser"), 5_000);
  await page.click('[data-testid=choose-task][data-task="close_drawer"]');
  await waitFor("the plan's two clauses shown", () =>
    page.getAttribute("#policy-plan", "data-clauses").then((n) => n === "2"), 30_000, 200);
  await waitFor("the first clause under way", () =>
    page.getAttribute("#policy-plan", "data-current").then((c) => c === "open the drawer"), 30_000, 100);
  await waitFor("the plan moved on to the second clause", () =>
    page.getAttribute("#policy-plan", "data-current").then((c) => c === "close the drawer"), 60_000, 200);
  const ended = await page.$$eval("#policy-plan li", (items) =>
    items.map((li) => `${li.dataset.status}: ${li.textContent}`));
  check(ended.length === 2 && /^(done|step limit): /.test(ended[0]) && /^now: /.test(ended[1]),
        `the plan does not show the first clause ended and the second under way: ${ended.join(" | ")}`);
  log(`plan: ${ended.join(" | ")}`);
  await screenshot(page, "06b-policy-plan");
  await waitFor("the composite episode to end", () =>
    page.getAttribute("#episode-info", "data-driver").then((d) => d === ""), 90_000, 250);
  const compositeId = decodeURIComponent((await waitFor("the composite episode recorded", () =>
    lastRecorded().then((href) => (href && href !== beforeComposite ? href : null)), 30_000, 250)).split("#")[1]);
  const compositeRecord = await apiJson(page, `${base}/api/episodes/${encodeURIComponent(compositeId)}`);
  check(compositeRecord.task === "close_drawer" &&
        compositeRecord.instruction === "open the drawer and then close the drawer",
        `the composite episode is recorded as ${compositeRecord.task}: "${compositeRecord.instruction}", not as the task chosen`);
  await expectNoErrorBanner(page);
  await page.check("#driver-teleop");
  check(pageErrors.length === 0, `the live page logged errors: ${pageErrors.join(" | ")}`);

  stage = "episodes page";
  await page.click("[data-testid=nav-episodes]");
  await page.waitForURL(/episodes\.html/);
  const row = `[data-testid=episode-row][data-id="${id}"]`;
  await waitFor(`episode ${id} in the table`, () => page.$(row), 15_000);
  const cells = await page.$$eval(`${row} td`, (tds) => tds.map((td) => td.textContent.trim()));
  log(`row: ${cells.join(" | ")}`);
  const headers = await page.$$eval("#episodes-table thead th", (ths) => ths.map((th) => th.textContent.trim()));
  const column = (name) => {
    const i = headers.indexOf(name);
    check(i >= 0, `the episodes table has no ${name} column: ${headers.join(" | ")}`);
    return i;
  };
  check(cells[column("Task")] === kTask, `the row's task is '${cells[column("Task")]}', not ${kTask}`);
  check(cells[column("Driver")] === "teleop", `the row's driver is '${cells[column("Driver")]}', not teleop`);
  check(cells[column("Kind")] === "demo", `the row's kind is '${cells[column("Kind")]}', not demo`);
  check(Number(cells[column("Steps")]) > 0, `the row shows ${cells[column("Steps")]} steps`);
  // the Instruction and Conditioning columns say what each episode ran: a typed sentence is
  // not its task's, a policy read language, teleop nothing
  const rowCells = (episode) => page.$eval(`[data-testid=episode-row][data-id="${episode}"]`, (tr) => {
    const instruction = tr.querySelector("[data-testid=instruction-cell]");
    const text = instruction?.querySelector(".ellipsis");
    return {
      instruction: instruction?.textContent.trim(), title: instruction?.getAttribute("title"),
      cut: text ? text.scrollWidth > text.clientWidth : null,
      conditioning: tr.querySelector("[data-testid=conditioning-cell]")?.textContent.trim(),
    };
  });
  const demo = await apiJson(page, `${base}/api/episodes/${encodeURIComponent(id)}`);
  const demoCells = await rowCells(id);
  check(demoCells.instruction === demo.instruction && demoCells.title === demo.instruction && demo.instruction,
        `the demo's Instruction cell shows '${demoCells.instruction}' (title '${demoCells.title}'), not '${demo.instruction}'`);
  check(demo.conditioning === null && demoCells.conditioning === "\u2014",
        `the teleop demo's Conditioning cell shows '${demoCells.conditioning}' (the row's is ${demo.conditioning})`);
  await waitFor(`the composite episode ${compositeId} in the table`, () =>
    page.$(`[data-testid=episode-row][data-id="${compositeId}"]`));
  const compositeCells = await rowCells(compositeId);
  const composite = "open the drawer and then close the drawer";
  check(compositeCells.instruction === composite && compositeCells.title === composite,
        `the composite episode's Instruction cell shows '${compositeCells.instruction}', not '${composite}'`);
  check(compositeCells.cut === true, "the long instruction is not ellipsised in its cell");
  check(compositeCells.conditioning === "language",
        `the language-conditioned episode's Conditioning cell shows '${compositeCells.conditioning}'`);
  // every bar of the success chart carries its driver and its count, a 0% bar included
  const stats = await apiJson(page, `${base}/api/stats`);
  await waitFor("a success-rate bar for the task and teleop", () =>
    page.$(`[data-testid=stat-bar][data-task="${kTask}"][data-driver="teleop"]`));
  const bars = await page.$$eval("[data-testid=stat-row]", (gs) => gs.map((g) => ({
    task: g.dataset.task, driver: g.dataset.driver, bar: g.querySelector("[data-testid=stat-bar]") !== null,
    label: g.querySelector("[data-testid=stat-driver]")?.textContent.trim() ?? "",
    value: g.querySelector("[data-testid=stat-value]")?.textContent.trim() ?? "",
  })));
  check(bars.length === stats.length && bars.length === (await page.$$("[data-testid=stat-bar]")).length,
        `the chart has ${bars.length} labelled bars, /api/stats ${stats.length} entries`);
  for (const stat of stats) {
    const shown = bars.find((b) => b.task === stat.task && b.driver === stat.driver);
    check(shown && shown.bar && shown.label === stat.driver &&
          shown.value.startsWith(`${stat.successes}/${stat.episodes} `),
          `the bar of ${stat.task}, ${stat.driver} (${stat.successes}/${stat.episodes}) is labelled ` +
          `'${shown?.label}' '${shown?.value}'`);
  }
  log(`chart bars: ${bars.map((b) => `${b.task} ${b.label} ${b.value}`).join(", ")}`);
  await screenshot(page, "07-episodes");

  stage = "score";
  await page.click(`${row} [data-testid=open-episode]`);
  await waitFor("the replay panel of the episode", () =>
    page.getAttribute("#detail-body", "data-id").then((d) => d === id));
  await page.check("[data-testid=score-partial]");
  await page.fill("#score-note", "e2e: moved forward and up, drawer untouched");
  await page.fill("#scorer", "web-e2e");
  await page.click("#save-score");
  await waitFor("the score to be saved", () =>
    page.textContent("#score-status").then((t) => (t === "saved: partial" ? t : { ok: false, t })));
  await page.reload();
  await waitFor("the episode reopened from the URL", () =>
    page.getAttribute("#detail-body", "data-id").then((d) => d === id));
  await waitFor("the stored score in the table after a reload", () =>
    page.textContent(`${row} [data-testid=human-cell]`).then((t) => t?.trim() === "partial"));
  const scores = await page.$$eval("[data-testid=human-score]", (li) => li.map((l) => l.textContent));
  check(scores.some((s) => s.includes("partial") && s.includes("web-e2e")),
        `the human scores list lacks the stored score: ${JSON.stringify(scores)}`);
  // a scored episode (no "scored" field, or true) shows its automatic score; one with
  // "scored": false shows "unscored" in Success and Partial, never no / 0%
  const auto = (await page.textContent("#auto-score")).trim();
  check(demo.scored !== false && /^(success|no success), partial \d+%/.test(auto),
        `the scored demo's automatic score reads '${auto}'`);
  const listed = (await apiJson(page, `${base}/api/episodes`)).episodes;
  const scoreCells = await page.$$eval("[data-testid=episode-row]", (rows) => rows.map((r) => ({
    id: r.dataset.id,
    success: r.querySelector("[data-testid=success-cell]")?.textContent.trim(),
    partial: r.querySelector("[data-testid=partial-cell]")?.textContent.trim(),
  })));
  for (const ep of listed) {
    const shown = scoreCells.find((c) => c.id === ep.id);
    const want = ep.scored === false
      ? { success: ep.error ? "error" : "unscored", partial: "unscored" }
      : { success: ep.error ? "error" : ep.success ? "yes" : "no", partial: `${Math.round(ep.partial * 100)}%` };
    check(shown && shown.success === want.success && shown.partial === want.partial,
          `episode ${ep.id} (scored ${ep.scored}) shows Success '${shown?.success}', Partial ` +
          `'${shown?.partial}', not '${want.success}', '${want.partial}'`);
  }
  log(`score cells: ${listed.filter((e) => e.scored === false).length} of ${listed.length} rows unscored`);
  await screenshot(page, "08-scored");

  stage = "human filter";
  await page.selectOption("[data-testid=filter-human]", "partial");
  await waitFor("the partial-scored episode under the human filter 'partial'", () => page.$(row));
  await page.selectOption("[data-testid=filter-human]", "fail");
  await waitFor("the episode gone under the human filter 'fail'", () =>
    page.$(row).then((r) => (r === null ? true : null)));
  await page.selectOption("[data-testid=filter-human]", "");
  await waitFor("the episode back with no human filter", () => page.$(row));
  // the instruction filter: a case-insensitive part of the text keeps a row, another drops it
  const compositeRow = `[data-testid=episode-row][data-id="${compositeId}"]`;
  await page.fill("[data-testid=filter-instruction]", "no such words at all");
  await waitFor("the episode gone under an instruction filter it does not contain", () =>
    page.$(row).then((r) => (r === null ? true : null)));
  await page.fill("[data-testid=filter-instruction]", "AND THEN Close");
  await waitFor("the composite episode kept by 'AND THEN Close', the demo dropped", async () =>
    (await page.$(compositeRow)) !== null && (await page.$(row)) === null);
  const fragment = demo.instruction.slice(1, -1).toUpperCase();
  await page.fill("[data-testid=filter-instruction]", fragment);
  await waitFor(`the demo kept by the instruction filter '${fragment}'`, () => page.$(row));
  await page.fill("[data-testid=filter-instruction]", "");
  await waitFor("the whole list back with no instruction filter", async () =>
    (await page.$(compositeRow)) !== null && (await page.$(row)) !== null);

  stage = "replay";
  const last = Number(await page.getAttribute("#scrubber", "max"));
  check(last > 0, `the scrubber spans no frames (max ${last})`);
  check(demo.control_hz > 0, `the episode's row has no control rate (control_hz ${demo.control_hz})`);
  // the review video: frame i at i / control_hz s, its pixels at that time, once the seek is done
  const videoAt = (index) => page.$eval("[data-testid=replay-video]", (v, want) => {
    if (v.readyState < 2 || v.seeking || Math.abs(v.currentTime - want) > 0.01) {
      return { ok: false, time: v.currentTime, ready: v.readyState, seeking: v.seeking, error: v.error?.message };
    }
    const canvas = document.createElement("canvas");
    canvas.width = v.videoWidth;
    canvas.height = v.videoHeight;
    const context = canvas.getContext("2d");
    context.drawImage(v, 0, 0);
    const data = context.getImageData(0, 0, canvas.width, canvas.height).data;
    const luma = [];
    for (let i = 0; i < data.length; i += 4) luma.push(Math.round((data[i] + data[i + 1] + data[i + 2]) / 3));
    return { time: v.currentTime, width: canvas.width, height: canvas.height, luma };
  }, index / demo.control_hz);
  const stepShown = () => page.textContent("#step-index").then((t) => t.trim());
  await waitFor("the replay to show the review video", () =>
    page.getAttribute("#replay-frames", "data-source").then((s) => (s === "video" ? s : { ok: false, s })));
  check(await page.isVisible("[data-testid=replay-video]"), "the review video is not shown");
  const videoFirst = await waitFor("the review video at frame 0", () => videoAt(0));
  check(videoFirst.width === 320 && videoFirst.height === 240,
        `the review video is ${videoFirst.width}x${videoFirst.height}, not 320x240`);
  await page.focus("#scrubber");
  await page.keyboard.press("End");
  const videoEnd = await waitFor(`the review video at frame ${last} (${last / demo.control_hz} s) after the scrubber`,
    () => videoAt(last));
  const videoChanged = changedPixels(videoFirst.luma, videoEnd.luma);
  log(`review video at ${videoFirst.time.toFixed(3)} s vs ${videoEnd.time.toFixed(3)} s: ${videoChanged} pixels changed`);
  check(videoChanged >= 50, `the review video did not change when the scrubber moved (${videoChanged} pixels differ)`);
  check((await stepShown()) === `${last} / ${last}`, `the step table shows '${await stepShown()}', not step ${last}`);
  check((await page.getAttribute("[data-testid=replay-wrist]", "data-index")) === String(last),
        "the wrist camera's recorded frame does not follow the scrubber");
  await page.click("#step-back");
  await waitFor(`the review video back at frame ${last - 1}`, () => videoAt(last - 1));
  check((await stepShown()) === `${last - 1} / ${last}`, `the step table shows '${await stepShown()}' after a step back`);
  // playing: the video runs and the step table follows it, step by step, to the end
  await page.focus("#scrubber");
  await page.keyboard.press("Home");
  await waitFor("the review video back at frame 0", () => videoAt(0));
  await page.evaluate(() => {
    const video = document.querySelector("[data-testid=replay-video]");
    window.__stepsSeen = [];
    new MutationObserver(() => window.__stepsSeen.push({
      step: document.getElementById("step-index").textContent.trim(), time: video.currentTime, paused: video.paused,
    })).observe(document.getElementById("step-index"), { childList: true, characterData: true, subtree: true });
  });
  await page.click("#play");
  await waitFor("the replay to play to the end and stop", () =>
    page.getAttribute("#play", "aria-pressed").then((p) => p === "false"), (last / demo.control_hz) * 1000 + 15_000);
  const seen = await page.evaluate(() => window.__stepsSeen);
  const played = seen.filter((s) => !s.paused).map((s) => ({ ...s, step: Number(s.step.split(" / ")[0]) }));
  log(`steps shown while the video played: ${played.map((s) => `${s.step}@${s.time.toFixed(2)}s`).join(" ")}`);
  check(played.length >= Math.min(3, last) && played.every((s, i) => i === 0 || s.step > played[i - 1].step),
        `the step table did not follow the playing video step by step: ${JSON.stringify(seen)}`);
  check(played.every((s) => Math.abs(Math.floor(s.time * demo.control_hz) - s.step) <= 1),
        `the step table is out of step with the video: ${JSON.stringify(played)}`);
  check((await stepShown()) === `${last} / ${last}` && (await page.inputValue("#scrubber")) === String(last),
        `after playing, the step table shows '${await stepShown()}' and the scrubber ${await page.inputValue("#scrubber")}`);
  await expectNoErrorBanner(page);
  await screenshot(page, "09-replay");
  // the recorded frames of every camera, on request: they follow the scrubber as the video does
  await page.check("[data-testid=recorded-frames]");
  await waitFor("the replay to show the recorded frames", () =>
    page.getAttribute("#replay-frames", "data-source").then((s) => (s === "frames" ? s : { ok: false, s })));
  check(!(await page.isVisible("[data-testid=replay-video]")), "the review video stays shown over the recorded frames");
  const image = "[data-testid=replay-over_shoulder]";
  await page.focus("#scrubber");
  await page.keyboard.press("Home");
  const first = await waitFor("frame 0 of the replay", () =>
    page.evaluate(imageLuma, image).then((s) => (s && s.index === "0" ? s : null)));
  await page.keyboard.press("End");
  const end = await waitFor(`frame ${last} after moving the scrubber`, () =>
    page.evaluate(imageLuma, image).then((s) => (s && s.index === String(last) ? s : null)));
  check(first.luma.length === end.luma.length, `replay frames differ in size (${first.width}x${first.height}, ${end.width}x${end.height})`);
  const changed = changedPixels(first.luma, end.luma);
  log(`frame 0 vs frame ${last}: ${changed} of ${first.luma.length} pixels changed`);
  check(changed >= 50, `the replay frame did not change when the scrubber moved (${changed} pixels differ)`);
  check((await page.textContent("#frame-label")).trim() === `${last} / ${last}`, "the frame label does not follow the scrubber");
  await page.click("#step-back");
  await waitFor("step back to show the previous frame", () =>
    page.getAttribute(image, "data-index").then((i) => i === String(last - 1)));
  const action = await page.$$eval("#step-vectors td[data-kind=action]", (tds) => tds.map((t) => t.textContent));
  check(action.length === 7 && action.every((t) => /^-?\d/.test(t)),
        `the step's recorded action is not shown: ${JSON.stringify(action)}`);
  const video = await page.request.get(`${base}/api/episodes/${encodeURIComponent(id)}/video`);
  check(video.ok() && /^video\//.test(video.headers()["content-type"] ?? ""),
        `the video link answers ${video.status()} ${video.headers()["content-type"]}`);
  await expectNoErrorBanner(page);
  await screenshot(page, "09c-replay-recorded-frames");
  await page.uncheck("[data-testid=recorded-frames]");
  await waitFor("the review video back", () =>
    page.getAttribute("#replay-frames", "data-source").then((s) => (s === "video" ? s : { ok: false, s })));
  check(pageErrors.length === 0, `the pages logged errors: ${pageErrors.join(" | ")}`);

  stage = "replay of a plan";
  // the composite episode's recording keeps its plan: the replay names the clause of each frame
  await page.goto(`${base}/episodes.html#${encodeURIComponent(compositeId)}`);
  await waitFor("the composite episode opened", () =>
    page.getAttribute("#detail-body", "data-id").then((d) => d === compositeId), 15_000);
  check(await page.isVisible("#step-plan"), "the replay of a chained episode shows no plan");
  const firstClause = await page.getAttribute("#step-plan", "data-current");
  check(firstClause === "open the drawer", `frame 0's clause is '${firstClause}', not 'open the drawer'`);
  const recordedPlan = (await apiJson(page, `${base}/api/episodes/${encodeURIComponent(compositeId)}`)).plan;
  const second = recordedPlan?.events.find((e) => e.text === "close the drawer");
  check(second, `the recorded plan never moved on to 'close the drawer': ${JSON.stringify(recordedPlan)}`);
  await page.$eval("#scrubber", (s, step) => {
    s.value = String(step);
    s.dispatchEvent(new Event("input"));
  }, second.step);
  await waitFor(`frame ${second.step}'s clause`, () =>
    page.getAttribute("#step-plan", "data-current").then((c) => (c === "close the drawer" ? c : { ok: false, c })));
  const planText = await page.textContent("#step-plan");
  check(planText.includes(`since step ${second.step}`), `the replay does not say since when: '${planText}'`);
  log(`replayed plan at frame ${second.step}: ${planText}`);
  await screenshot(page, "09b-replay-plan");

  stage = "suite view";
  const listing = await apiJson(page, `${base}/api/suites`);
  check(listing.runs.some((r) => r.run_id === runId && !r.error),
        `GET /api/suites does not list run ${runId}: ${JSON.stringify(listing)}`);
  const table = await apiJson(page, `${base}/api/suites/${runId}`);
  const method = table.reference;
  check(table.methods.includes(method), `run ${runId} has no episodes of its reference ${method}`);
  const planned = kSuiteTasks.length * kSuiteSeeds.length * table.conditionings.length * table.methods.length;
  check(table.outcomes.length === planned && table.episodes === planned,
        `run ${runId} has ${table.outcomes.length} outcomes (episodes ${table.episodes}), not ${planned}`);
  check(table.outcomes.every((o) => o.episode_id), "an outcome of the run names no episode");
  // what every count must say, from the outcomes themselves
  const expected = new Map();
  for (const o of table.outcomes) {
    const key = `${o.task}|${o.method}|${o.conditioning}`;
    const cell = expected.get(key) ?? { successes: 0, episodes: 0, ids: [] };
    cell.successes += o.success ? 1 : 0;
    cell.episodes++;
    cell.ids.push(o.episode_id);
    expected.set(key, cell);
  }
  await waitFor(`run ${runId} offered in the suite view`, () =>
    page.$$eval("#suite-run option", (os, r) => os.some((o) => o.value === r), runId));
  await page.selectOption("#suite-run", runId);
  await waitFor("the per-task table to show both tasks", () =>
    page.$$eval("[data-testid=suite-task-row]", (rows) => rows.map((r) => r.dataset.task)).then((tasks) =>
      (kSuiteTasks.every((t) => tasks.includes(t)) ? tasks : { ok: false, tasks })));
  check((await page.getAttribute("#suites", "data-run")) === runId, `the suite view does not show run ${runId}`);
  const counts = await page.$$eval("#suite-tasks [data-testid=suite-cell]", (buttons) => buttons.map((b) => ({
    key: `${b.dataset.task}|${b.dataset.method}|${b.dataset.conditioning}`,
    count: b.querySelector("[data-testid=suite-cell-count]").textContent.trim(),
  })));
  check(counts.length === expected.size, `the per-task table has ${counts.length} counts, the run ${expected.size} cells`);
  for (const [key, cell] of expected) {
    const shown = counts.find((c) => c.key === key);
    check(shown && shown.count === `${cell.successes}/${cell.episodes}`,
          `the count of ${key} shows '${shown?.count}', the run's outcomes ${cell.successes}/${cell.episodes}`);
  }
  log(`per-task counts: ${counts.map((c) => `${c.key} ${c.count}`).join(", ")}`);
  check((await page.$$("[data-testid=suite-set-row]")).length > 0, "the per-set table has no rows");
  check((await page.$$("[data-testid=suite-set-unequal]")).length === 0,
        "a finished run of one seed range marks a set as pooling tasks of unequal episodes");
  const chart = await waitFor("the run's chart to load", () =>
    page.$eval("#suite-chart", (img) => (img.complete && img.naturalWidth > 0
      ? { src: img.getAttribute("src"), width: img.naturalWidth } : null)));
  check(chart.src.includes(runId), `the chart shown is ${chart.src}, not run ${runId}'s`);
  await screenshot(page, "10-suite");

  stage = "suite cell";
  const conditioning = table.conditionings[0];
  const cellKey = `${kTask}|${method}|${conditioning}`;
  const cell = `#suite-tasks [data-testid=suite-cell][data-task="${kTask}"][data-method="${method}"]` +
               `[data-conditioning="${conditioning}"]`;
  const cellIds = [...expected.get(cellKey).ids].sort();
  check(cellIds.length === kSuiteSeeds.length, `the cell ${cellKey} has ${cellIds.length} episodes, not one per seed`);
  const allRows = (await tableIds(page)).length;
  await page.click(cell);
  await waitFor(`the episodes table narrowed to the ${cellIds.length} episodes of ${cellKey}`, () =>
    tableIds(page).then((ids) => (JSON.stringify(ids) === JSON.stringify(cellIds) ? ids : { ok: false, ids, cellIds })));
  check(await page.isVisible("[data-testid=cell-filter]"), "no chip names the cell the table is narrowed to");
  const chip = await page.textContent("[data-testid=cell-filter]");
  check(chip.includes(kTask) && chip.includes(method) && chip.includes(conditioning) &&
        chip.includes(`${cellIds.length} episodes`), `the chip says '${chip.trim()}'`);
  check((await page.getAttribute(cell, "aria-pressed")) === "true", "the clicked count is not shown pressed");
  await screenshot(page, "11-suite-cell");
  await page.click("[data-testid=cell-filter-clear]");
  await waitFor("the whole list back after clearing the chip", async () =>
    !(await page.isVisible("[data-testid=cell-filter]")) && (await tableIds(page)).length === allRows);
  check((await page.getAttribute(cell, "aria-pressed")) === "false", "the count stays pressed after clearing");

  stage = "run filter";
  const runIds = table.outcomes.map((o) => o.episode_id).sort();
  await waitFor(`run ${runId} offered in the Run filter`, () =>
    page.$$eval("#f-suite-run option", (os, r) => os.some((o) => o.value === r), runId));
  check(await page.isVisible("[data-testid=filter-suite-run]"), "the Run filter is hidden though the store has a run");
  await page.selectOption("[data-testid=filter-suite-run]", runId);
  await waitFor(`the table filtered to the ${runIds.length} episodes of run ${runId}`, () =>
    tableIds(page).then((ids) => (JSON.stringify(ids) === JSON.stringify(runIds) ? true : { ok: false, ids })));
  await page.selectOption("[data-testid=filter-suite-run]", "");
  await waitFor("the whole list back with no Run filter", () =>
    tableIds(page).then((ids) => ids.length === allRows));

  stage = "compare";
  const pick = `${runId}/${method}`;
  await page.selectOption("#compare-a", pick);
  await page.selectOption("#compare-b", pick);
  await waitFor("the comparison of A and B to show both tasks", async () => {
    const a = await page.getAttribute("#compare-table", "data-a");
    const b = await page.getAttribute("#compare-table", "data-b");
    const tasks = await page.$$eval("[data-testid=compare-row]", (rows) => rows.map((r) => r.dataset.task));
    return a === pick && b === pick && kSuiteTasks.every((t) => tasks.includes(t)) ? tasks : { ok: false, a, b, tasks };
  });
  const compared = await page.$$eval("[data-testid=compare-row]", (rows) => rows.flatMap((row) =>
    [...row.querySelectorAll("[data-testid=suite-cell]")].map((b) => ({
      key: `${b.dataset.task}|${b.dataset.method}|${b.dataset.conditioning}`,
      side: b.closest("td").dataset.side,
      count: b.querySelector("[data-testid=suite-cell-count]").textContent.trim(),
    }))));
  for (const task of kSuiteTasks) {
    for (const c of table.conditionings) {
      const want = expected.get(`${task}|${method}|${c}`);
      for (const side of ["a", "b"]) {
        const shown = compared.find((x) => x.key === `${task}|${method}|${c}` && x.side === side);
        check(shown && shown.count === `${want.successes}/${want.episodes}`,
              `the comparison's ${side.toUpperCase()} of ${task}, ${c} shows '${shown?.count}', ` +
              `the run's outcomes ${want.successes}/${want.episodes}`);
      }
    }
  }
  const diffs = await page.$$eval("[data-testid=compare-row] [data-testid=compare-diff]", (tds) => tds.map((t) => t.textContent.trim()));
  check(diffs.length === kSuiteTasks.length * table.conditionings.length && diffs.every((d) => d === "0 pts"),
        `a checkpoint against itself differs: ${JSON.stringify(diffs)}`);
  const other = table.conditionings[table.conditionings.length - 1];
  const otherIds = [...expected.get(`close_drawer|${method}|${other}`).ids].sort();
  await page.click(`[data-testid=compare-row][data-task=close_drawer] td[data-side=b] ` +
                   `[data-testid=suite-cell][data-conditioning="${other}"]`);
  await waitFor(`the table narrowed to B's close_drawer, ${other} episodes`, () =>
    tableIds(page).then((ids) => (JSON.stringify(ids) === JSON.stringify(otherIds) ? ids : { ok: false, ids, otherIds })));
  await page.locator("#suites").scrollIntoViewIfNeeded();
  await screenshot(page, "12-suite-compare");
  await page.click("[data-testid=cell-filter-clear]");
  await expectNoErrorBanner(page);
  check(pageErrors.length === 0, `the suite view logged errors: ${pageErrors.join(" | ")}`);
}

async function main() {
  fs.mkdirSync(artifacts, { recursive: true });
  let browser = null;
  let failed = null;
  try {
    check(fs.existsSync(kChromium), `no browser at ${kChromium} (Debian's chromium package)`);
    stage = "checkpoint";
    const checkpoint = await makeCheckpoint();
    stage = "eval";
    recordings = fs.mkdtempSync(path.join(os.tmpdir(), "tra-e2e-recordings-"));
    const runId = await evalCheckpoint(checkpoint);
    stage = "setup";
    const base = await startStation(checkpoint);
    log(`station at ${base}`);
    browser = await chromium.launch({
      executablePath: kChromium,
      args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"],
    });
    await run(browser, base, runId);
  } catch (e) {
    failed = e;
    if (browser) {
      for (const context of browser.contexts()) {
        for (const page of context.pages()) {
          await page.screenshot({ path: path.join(artifacts, "failure.png"), fullPage: true }).catch(() => {});
        }
      }
    }
  } finally {
    if (browser) await browser.close().catch(() => {});
    await station.stop();
    fs.writeFileSync(path.join(artifacts, "station.log"), station.output);
    if (recordings && !process.env.TRA_E2E_KEEP) fs.rmSync(recordings, { recursive: true, force: true });
    if (checkpointDir && !process.env.TRA_E2E_KEEP) fs.rmSync(checkpointDir, { recursive: true, force: true });
  }
  if (failed) {
    const what = failed instanceof CheckFailed ? failed.message : failed.stack ?? String(failed);
    console.error(`web_e2e: FAILED at '${stage}': ${what}`);
    console.error(`web_e2e: artifacts in ${artifacts}; station output:\n${station.output.split("\n").slice(-25).join("\n")}`);
    process.exit(1);
  }
  console.log(`web_e2e: all ${checkCount()} checks passed; screenshots in ${artifacts}`);
}

await main();
