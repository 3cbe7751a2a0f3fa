// Browser test of the Evaluate, Arena and Leaderboard pages, against the real `station serve`.
//
// usage: node web/test/evaluate.mjs --station <path to station> [--artifacts <dir>]
//   (or TRA_STATION=<path>); screenshots of each stage go to $TRA_E2E_ARTIFACTS, else --artifacts,
//   else ./evaluate-artifacts. Exits 0 when every check passed, 1 with a message naming the
//   failed one. TRA_E2E_KEEP=1 keeps the recordings and checkpoint folders.
//
// It makes two tiny checkpoints of the drawer scene (`station demos`, two per training task, then
// `station train` of TRA and of LCBC, 100 small-batch steps each), starts `station serve --scene
// drawer --port 0 --recordings <fresh> --stream-size 160x120 --policy <tra> --policy <lcbc>`,
// drives Debian's chromium through playwright-core and checks:
// - every page links to the five pages, the one shown marked current;
// - Evaluate: a job the form leaves unsaid (no policy) is refused by the page, one the station
//   refuses (goal conditioning for LCBC) shows the station's reason and queues nothing; a job of
//   two tasks, seeds 1000-1001, language, both policies is queued from the form and its row's
//   progress rises, live, through the episodes to completed, its counts those of GET /api/jobs;
//   a long job is cancelled from its row (GET /api/jobs agrees) while a job queued behind it,
//   whose checkpoint is then missing, fails with `station eval`'s reason shown under its row,
//   and Retry, with the checkpoint back, completes it; the first job's Results link opens the
//   Episodes page's suite view on its run, its per-task table and its episodes;
// - a remote policy: `station policy-serve <tra> --protocol openpi` is tested from the form (a
//   port nothing listens on says why it failed and offers nothing; the server answers with its
//   latency and is offered, checked), and a job of it alone completes;
// - Arena: goal conditioning is refused (one policy takes it); two language comparisons are
//   started from the form (the sentence prefilled with the task's instruction, one edited), and
//   until each is judged neither the page's HTML (text, URLs, titles, alt text, the list of past
//   comparisons) nor any URL it requested names a checkpoint or an episode of either comparison;
//   both review videos load and play; the scores (range and number) and the preference are
//   submitted, stored (GET /api/arena/ID has the verdict and the assignment) and the reveal
//   shows who was who;
// - Leaderboard: after the first verdict it shows one comparison, both policies and the winner's
//   win; after the second, two comparisons, a tie, and strengths that changed; its Markdown link
//   answers the same counts. The station is always killed.

import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

import { CheckFailed, runStation as runStationWith, StationProcess, check, checkCount, parseArgs, waitFor } from "./harness.mjs";

const kChromium = "/usr/bin/chromium";
const kPolicies = ["evtest-tra", "evtest-lcbc"];
const kJobTasks = ["open_drawer", "close_drawer"];
const kPages = ["live", "episodes", "evaluate", "arena", "leaderboard"];
const kEpisodeWaitMs = 240_000;

const args = parseArgs(process.argv.slice(2));
const stationPath = args.station ?? process.env.TRA_STATION;
const artifacts = path.resolve(process.env.TRA_E2E_ARTIFACTS || args.artifacts || "evaluate-artifacts");

let stage = "setup";

function log(text) {
  console.log(`web_evaluate [${stage}] ${text}`);
}

const station = new StationProcess(stationPath, log);
let recordings = null;
let workDir = null;

/** Runs the station binary to completion (harness.mjs's runStation with this test's binary and log). */
function runStation(argv) {
  return runStationWith(stationPath, argv, log);
}

/** Two tiny checkpoints of the drawer scene, TRA and LCBC, from the same few demos: their paths. */
async function makeCheckpoints() {
  check(stationPath, "no station binary: pass --station PATH or set TRA_STATION");
  check(fs.existsSync(stationPath), `station binary '${stationPath}' does not exist`);
  workDir = fs.mkdtempSync(path.join(os.tmpdir(), "tra-evaluate-"));
  const demos = path.join(workDir, "demos");
  await runStation(["demos", "--scene", "drawer", "--tasks", "training", "--episodes-per-task", "2",
                    "--no-frames", "--out", demos]);
  const paths = [];
  for (const id of kPolicies) {
    const checkpoint = path.join(workDir, `${id}.pt`);
    await runStation(["train", "--method", id.split("-")[1], "--data", demos, "--steps", "100", "--batch", "32",
                      "--warmup", "0", "--log-every", "50", "--threads", "1", "--out", checkpoint]);
    check(fs.existsSync(checkpoint), `station train wrote no ${checkpoint}`);
    paths.push(checkpoint);
  }
  return paths;
}

// --- page helpers --------------------------------------------------------------------------

async function screenshot(page, name) {
  const file = path.join(artifacts, `${name}.png`);
  await page.screenshot({ path: file, fullPage: true });
  log(`screenshot ${file}`);
}

async function apiJson(page, url) {
  const response = await page.request.get(url);
  check(response.ok(), `GET ${url} answers ${response.status()}: ${await response.text()}`);
  return response.json();
}

async function expectNoErrorBanner(page) {
  const visible = await page.isVisible("#error-banner");
  const message = visible ? await page.textContent("#error-banner [data-message]") : "";
  check(!visible, `the page shows an error: ${message}`);
}

/** The five pages' links in the header, and which is marked current. */
async function checkNav(page, current) {
  const nav = await page.$$eval("header nav a", (links) =>
    links.map((a) => ({ id: a.dataset.testid, href: a.getAttribute("href"), current: a.getAttribute("aria-current") })));
  check(JSON.stringify(nav.map((n) => n.id)) === JSON.stringify(kPages.map((p) => `nav-${p}`)),
        `the ${current} page's navigation is ${JSON.stringify(nav)}`);
  const marked = nav.filter((n) => n.current === "page").map((n) => n.id);
  check(marked.length === 1 && marked[0] === `nav-${current}`, `the ${current} page marks ${JSON.stringify(marked)} current`);
}

const jobRow = (id) => `tbody[data-testid=job][data-id="${id}"] [data-testid=job-row]`;

/** A job's row as the page shows it. */
function readJobRow(page, id) {
  return page.$eval(jobRow(id), (tr) => ({
    state: tr.dataset.state,
    done: Number(tr.dataset.done),
    episodes: Number(tr.dataset.episodes),
    successes: Number(tr.dataset.successes),
    progress: tr.querySelector("[data-testid=job-progress-text]")?.textContent.trim(),
    bar: tr.querySelector("progress")?.value,
    eta: tr.querySelector("[data-testid=job-eta]")?.textContent.trim(),
    successesText: tr.querySelector("[data-testid=job-successes]")?.textContent.trim(),
  })).catch(() => null);
}

/** Fills the Evaluate form: tasks of the drawer scene, seeds, conditioning, policies, name. */
async function fillJobForm(page, { tasks, first, last, conditioning, policies, name = "web test" }) {
  await page.check("#suite-kind-tasks");
  for (const box of await page.$$("[data-testid=job-task]")) {
    const value = await box.getAttribute("value");
    if (tasks.includes(value)) await box.check();
    else await box.uncheck();
  }
  for (const box of await page.$$("[data-testid=job-policy]")) {
    const value = await box.getAttribute("value");
    if (policies.includes(value)) await box.check();
    else await box.uncheck();
  }
  await page.fill("#seed-first", String(first));
  await page.fill("#seed-last", String(last));
  await page.check(`#job-conditioning-${conditioning}`);
  await page.fill("#job-name", name);
}

/** Submits the form and returns the id of the job it queued (from the page's status line). */
async function submitJob(page, before) {
  await page.click("#job-submit");
  const status = await waitFor("the form to say which job it queued", () =>
    page.textContent("#job-status").then((t) => {
      const m = /queued (job-\d+)/.exec(t);
      return m && m[1] !== before ? m[1] : null;
    }), 15_000);
  await waitFor(`the row of ${status} in the queue`, () => page.$(jobRow(status)));
  return status;
}

// --- Evaluate ------------------------------------------------------------------------------

async function evaluate(page, base, checkpoints) {
  stage = "evaluate page";
  await page.goto(`${base}/evaluate.html`);
  await checkNav(page, "evaluate");
  await waitFor("the WebSocket connected", () =>
    page.getAttribute("#connection", "data-state").then((s) => s === "open"));
  await waitFor("the drawer scene's tasks offered", () =>
    page.$$eval("[data-testid=job-task]", (boxes) => boxes.map((b) => b.value)).then((v) =>
      kJobTasks.every((t) => v.includes(t)) ? v : null));
  const offered = await waitFor("both policies offered", () =>
    page.$$eval("[data-testid=job-policy]", (boxes) => boxes.map((b) => b.value)).then((v) =>
      kPolicies.every((p) => v.includes(p)) ? v : null));
  log(`policies offered: ${offered.join(", ")}`);

  stage = "evaluate refused";
  // what the form can tell by itself: no policy chosen
  await fillJobForm(page, { tasks: ["open_drawer"], first: 1000, last: 1001, conditioning: "language", policies: [] });
  await page.click("#job-submit");
  await waitFor("the form to ask for a policy", () =>
    page.textContent("#job-error").then((t) => /Policies: choose at least one/.test(t)), 5_000);
  // what only the station knows: LCBC takes no goal
  await fillJobForm(page, { tasks: ["open_drawer"], first: 1000, last: 1001, conditioning: "goal", policies: kPolicies });
  await page.click("#job-submit");
  const refusal = await waitFor("the station's reason shown by the form", () =>
    page.textContent("#job-error").then((t) => (/does not take goal conditioning/.test(t) ? t : null)), 10_000);
  log(`refused: ${refusal}`);
  check(refusal.includes("evtest-lcbc"), `the refusal does not name the policy: '${refusal}'`);
  check((await page.getAttribute("#policies-field", "aria-invalid")) === "true",
        "the refusal does not mark the policies as what to fix");
  check((await apiJson(page, `${base}/api/jobs`)).count === 0, "a refused job was queued");
  await screenshot(page, "01-evaluate-refused");

  stage = "evaluate job";
  await fillJobForm(page, { tasks: kJobTasks, first: 1000, last: 1001, conditioning: "language", policies: kPolicies });
  const planned = kJobTasks.length * 2 * kPolicies.length;
  const summary = await page.textContent("#job-summary");
  check(summary.includes(`${planned} episodes`), `the form's summary says '${summary}', not ${planned} episodes`);
  const job = await submitJob(page, null);
  check(await page.isHidden("#job-error"), "the form still shows an error after a job was queued");
  log(`queued ${job}`);
  // the row follows the job live: every distinct progress the page showed, in order
  const seen = [];
  let midShot = false;
  const deadline = Date.now() + kEpisodeWaitMs;
  for (;;) {
    const row = await readJobRow(page, job);
    const last = seen[seen.length - 1];
    if (row && (!last || last.done !== row.done || last.state !== row.state || (last.eta !== row.eta && row.eta !== "estimating"))) {
      seen.push(row);
      if (!midShot && row.state === "evaluating" && row.done > 0 && row.done < row.episodes) {
        midShot = true;
        await screenshot(page, "02-evaluate-progress");
      }
    }
    if (row?.state === "completed" || row?.state === "failed") break;
    check(Date.now() < deadline, `${job} did not complete within ${kEpisodeWaitMs / 1000} s: ${JSON.stringify(seen)}`);
    await page.waitForTimeout(100);
  }
  log(`progress shown: ${seen.map((r) => `${r.state} ${r.progress} ${r.eta}`).join(" | ")}`);
  const final = seen[seen.length - 1];
  if (final.state !== "completed") {
    const ended = await apiJson(page, `${base}/api/jobs/${job}`);
    throw new CheckFailed(`${job} ended ${final.state}: ${ended.error}`);
  }
  check(final.episodes === planned && final.done === planned && final.progress === `${planned} / ${planned}` &&
        final.bar === planned, `the completed row shows ${JSON.stringify(final)}`);
  const dones = seen.map((r) => r.done);
  check(dones.every((d, i) => i === 0 || d >= dones[i - 1]), `the progress went back: ${dones.join(", ")}`);
  const between = dones.filter((d) => d > 0 && d < planned);
  check(between.length >= 2, `the page showed no live progress between 0 and ${planned}: ${dones.join(", ")}`);
  check(seen.some((r) => r.state === "evaluating" && /^\d+ (s|min)/.test(r.eta)),
        `the page never showed a time left: ${JSON.stringify(seen.map((r) => r.eta))}`);
  const record = await apiJson(page, `${base}/api/jobs/${job}`);
  check(record.state === "completed" && record.done === planned && record.episodes === planned,
        `GET /api/jobs/${job} says ${record.state} ${record.done}/${record.episodes}`);
  check(final.successes === record.successes &&
        final.successesText.startsWith(String(record.successes)),
        `the row shows ${final.successesText} successes, the record ${record.successes}`);
  const results = await page.getAttribute(`${jobRow(job)} [data-testid=job-results]`, "href");
  check(results === `episodes.html?run=${record.run_id}`, `the results link of ${job} is '${results}'`);
  await expectNoErrorBanner(page);
  await screenshot(page, "03-evaluate-completed");

  stage = "evaluate cancel";
  // a long job, cancelled from its row while a job queued behind it has lost its checkpoint
  await fillJobForm(page, { tasks: ["open_drawer"], first: 1000, last: 1019, conditioning: "language", policies: [kPolicies[0]] });
  const long = await submitJob(page, job);
  await waitFor(`${long} evaluating`, () => readJobRow(page, long).then((r) => r?.state === "evaluating"), 30_000);
  await fillJobForm(page, { tasks: ["open_drawer"], first: 1000, last: 1000, conditioning: "language", policies: [kPolicies[1]] });
  const behind = await submitJob(page, long);
  check((await readJobRow(page, behind)).state === "queued", `${behind} is not queued behind ${long}`);
  check((await page.textContent(`${jobRow(behind)} [data-testid=job-eta]`)).trim() === "waiting",
        "a queued job does not say it is waiting");
  const lcbc = checkpoints[1];
  fs.renameSync(lcbc, `${lcbc}.away`);
  let failedError;
  try {
    await page.click(`${jobRow(long)} [data-testid=job-cancel]`);
    await waitFor(`${long} cancelled on the page`, () => readJobRow(page, long).then((r) => r?.state === "cancelled"), 30_000);
    const listed = (await apiJson(page, `${base}/api/jobs`)).jobs.find((j) => j.id === long);
    check(listed?.state === "cancelled", `GET /api/jobs says ${long} is ${listed?.state}`);
    check(await page.isVisible(`${jobRow(long)} [data-testid=job-retry]`), `the cancelled ${long} offers no Retry`);
    check(!(await page.$(`${jobRow(long)} [data-testid=job-cancel]`)), `the cancelled ${long} still offers Cancel`);
    await waitFor(`${behind} failed on the page`, () => readJobRow(page, behind).then((r) => r?.state === "failed"), 60_000);
    failedError = await waitFor(`the error of ${behind} under its row`, () =>
      page.textContent(`tbody[data-id="${behind}"] [data-testid=job-error-text]`).catch(() => null));
  } finally {
    fs.renameSync(`${lcbc}.away`, lcbc);
  }
  const failed = await apiJson(page, `${base}/api/jobs/${behind}`);
  check(failed.state === "failed" && failed.error && failedError.trim() === failed.error.trim(),
        `the page shows '${failedError}' as the error of ${behind}, the record '${failed.error}'`);
  log(`${behind} failed: ${failed.error}`);
  await expectNoErrorBanner(page);
  await screenshot(page, "04-evaluate-cancelled-failed");

  stage = "evaluate retry";
  await page.click(`${jobRow(behind)} [data-testid=job-retry]`);
  await waitFor(`${behind} completed after Retry`, () =>
    readJobRow(page, behind).then((r) => {
      if (r?.state === "failed") throw new CheckFailed(`${behind} failed again after Retry: ${JSON.stringify(r)}`);
      return r?.state === "completed" ? r : { ok: false, ...r };
    }), kEpisodeWaitMs, 200);
  const retried = await apiJson(page, `${base}/api/jobs/${behind}`);
  check(retried.state === "completed" && retried.attempts === 2, `GET /api/jobs/${behind} after Retry: ${retried.state}, attempt ${retried.attempts}`);
  check(/attempt 2/.test(await page.textContent(jobRow(behind))), `the row of ${behind} does not say attempt 2`);
  check(!(await page.$(`tbody[data-id="${behind}"] [data-testid=job-error-row]`)), "the retried job still shows its old error");
  await expectNoErrorBanner(page);
  await screenshot(page, "05-evaluate-retried");

  stage = "job results";
  await page.click(`${jobRow(job)} [data-testid=job-results]`);
  await page.waitForURL(/episodes\.html\?run=/);
  await checkNav(page, "episodes");
  await waitFor(`the suite view on run ${record.run_id}`, () =>
    page.getAttribute("#suites", "data-run").then((r) => (r === record.run_id ? r : { ok: false, r })), 15_000);
  const tasks = await waitFor("the run's per-task table with both tasks", () =>
    page.$$eval("[data-testid=suite-task-row]", (rows) => rows.map((r) => r.dataset.task)).then((t) =>
      (kJobTasks.every((k) => t.includes(k)) ? t : { ok: false, t })));
  const table = await apiJson(page, `${base}/api/suites/${record.run_id}`);
  const counts = await page.$$eval("#suite-tasks [data-testid=suite-cell]", (buttons) =>
    buttons.map((b) => ({ task: b.dataset.task, method: b.dataset.method, count: b.textContent })));
  check(counts.length === table.tasks.length, `the per-task table shows ${counts.length} counts, the run has ${table.tasks.length}`);
  check(table.episodes === planned, `the run's table has ${table.episodes} episodes, not ${planned}`);
  check((await page.inputValue("#f-suite-run")) === record.run_id, "the Run filter is not set to the job's run");
  const runIds = table.outcomes.map((o) => o.episode_id).sort();
  await waitFor(`the episodes table listing the ${runIds.length} episodes of the run`, () =>
    page.$$eval("[data-testid=episode-row]", (rows) => rows.map((r) => r.dataset.id).sort()).then((ids) =>
      (JSON.stringify(ids) === JSON.stringify(runIds) ? ids : { ok: false, ids })));
  log(`results of ${job}: tasks ${tasks.join(", ")}; ${counts.map((c) => `${c.task} ${c.method} ${c.count}`).join("; ")}`);
  await expectNoErrorBanner(page);
  await page.locator("#suites").scrollIntoViewIfNeeded();
  await screenshot(page, "06-job-results");
}

// --- A remote policy, tested and queued from the page ----------------------------------------

/** `station policy-serve CKPT --protocol openpi` on a free port: the child and its port. */
function serveOpenpi(checkpoint) {
  const child = spawn(stationPath, ["policy-serve", checkpoint, "--protocol", "openpi", "--port", "0"]);
  return new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new CheckFailed(`policy-serve did not listen:\n${out}`)), 60_000);
    child.stdout.on("data", (chunk) => {
      out += chunk;
      const m = /listening on http:\/\/[0-9.]+:(\d+)/.exec(out);
      if (m) {
        clearTimeout(timer);
        resolve({ child, port: Number(m[1]) });
      }
    });
    child.on("exit", (code) => reject(new CheckFailed(`policy-serve exited (${code}):\n${out}`)));
  });
}

async function remotePolicy(page, base, checkpoint) {
  stage = "evaluate remote";
  const { child, port } = await serveOpenpi(checkpoint);
  try {
    await page.goto(`${base}/evaluate.html`);
    await page.click("#remote-box summary");
    await page.selectOption("#remote-protocol", "openpi");
    // nothing listens on the next port: the page says so, and offers nothing to queue
    await page.fill("#remote-url", `ws://127.0.0.1:${port + 1}`);
    await page.fill("#remote-name", "gone");
    await page.click("#remote-test");
    const refused = await waitFor("the failed connection test", () =>
      page.textContent("#remote-result").then((t) => (t.startsWith("No:") ? t : null)), 30_000);
    check(/remote policy 'gone'/.test(refused), `the failed test says '${refused}'`);
    check((await page.$$("[data-testid=job-remote]")).length === 0, "a remote policy that failed its test was offered");

    await page.fill("#remote-url", `ws://127.0.0.1:${port}`);
    await page.fill("#remote-name", "pi");
    await page.click("#remote-test");
    const passed = await waitFor("the passed connection test", () =>
      page.textContent("#remote-result").then((t) => (/answered a 7-D action in \d+ ms/.test(t) ? t : null)), 30_000);
    log(passed);
    const spec = `openpi:ws://127.0.0.1:${port},name=pi`;
    check(await page.isChecked(`[data-testid=job-remote][value="${spec}"]`), "the tested remote policy is not offered, checked");
    await screenshot(page, "05b-evaluate-remote");

    // a job of the remote policy alone
    await fillJobForm(page, { tasks: ["open_drawer"], first: 1000, last: 1000, conditioning: "language", policies: [] });
    const job = await submitJob(page, null);
    const done = await waitFor(`${job} of the remote policy completed`, () =>
      apiJson(page, `${base}/api/jobs/${job}`).then((j) => {
        if (j.state === "failed") throw new CheckFailed(`${job} failed: ${j.error}`);
        return j.state === "completed" ? j : null;
      }), kEpisodeWaitMs, 500);
    check(JSON.stringify(done.remote_policies) === JSON.stringify([spec]), `${job} ran ${JSON.stringify(done.remote_policies)}`);
    check(done.episodes === 1 && done.done === 1, `${job} planned ${done.episodes} and did ${done.done} episodes, not 1`);
  } finally {
    child.kill("SIGKILL");
  }
}

// --- Arena and Leaderboard -----------------------------------------------------------------

/** The page as it is: its HTML (text, attributes, title), its address, for the blindness check. */
async function snapshot(page, what) {
  return { what, html: await page.content(), url: page.url() };
}

/** Runs one comparison from the Arena page; returns its id and the snapshots before the verdict. */
async function compare(page, base, requested, { task, instruction, scores, preference, note, shot }) {
  stage = `arena ${task}`;
  if (!page.url().includes("arena.html")) await page.click("[data-testid=nav-arena]");
  await page.waitForURL(/arena\.html/);
  await waitFor("the drawer scene's tasks in the Arena form", () =>
    page.$$eval("#arena-task option", (os) => os.map((o) => o.value)).then((v) => (v.includes(task) ? v : null)));
  await page.selectOption("#arena-task", task);
  await page.check("#arena-language");
  const tasks = await apiJson(page, `${base}/api/tasks?scene=drawer`);
  const own = tasks.find((t) => t.id === task).instruction;
  check((await page.inputValue("#arena-instruction")) === own,
        `the sentence is '${await page.inputValue("#arena-instruction")}', not ${task}'s instruction '${own}'`);
  if (instruction) await page.fill("#arena-instruction", instruction);
  await page.fill("#arena-name", "arena tester");
  const before = new Set((await apiJson(page, `${base}/api/arena`)).comparisons.map((c) => c.id));
  requested.length = 0;
  await page.click("#arena-start");
  const id = await waitFor("the new comparison in the panel", () =>
    page.getAttribute("#comparison", "data-id").then((i) => (i && !before.has(i) ? i : null)), 15_000);
  const snapshots = [];
  const state = await page.getAttribute("#comparison", "data-state");
  if (state === "running") {
    check(await page.isVisible("[data-testid=cmp-running]"), "a running comparison does not say it runs");
    snapshots.push(await snapshot(page, "running"));
    await screenshot(page, `${shot}a-arena-running`);
  }
  await waitFor(`${id} ready to judge`, async () => {
    const s = await page.getAttribute("#comparison", "data-state");
    if (s === "failed") {
      const record = await apiJson(page, `${base}/api/arena/${id}`);
      throw new CheckFailed(`${id} failed: '${record.error}' (the page says '${await page.textContent("#cmp-failed")}')`);
    }
    return s === "ready";
  }, kEpisodeWaitMs, 250);
  check(await page.isVisible("[data-testid=verdict-form]"), "the verdict form is not shown for a ready comparison");
  const videos = await waitFor("both review videos loaded", () =>
    page.evaluate(() => ["A", "B"].map((side) => {
      const v = document.getElementById(`video-${side}`);
      return { side, src: v.getAttribute("src"), readyState: v.readyState, duration: v.duration, width: v.videoWidth };
    })).then((vs) => (vs.every((v) => v.readyState >= 2 && v.duration > 0 && v.width > 0) ? vs : { ok: false, vs })),
    30_000, 200);
  for (const v of videos) {
    check(v.src === `/api/arena/${id}/${v.side}/video`, `video ${v.side} plays '${v.src}'`);
  }
  log(`videos: ${JSON.stringify(videos)}`);
  await page.click("[data-testid=play-both]");
  await waitFor("both videos playing", () =>
    page.evaluate(() => ["A", "B"].map((s) => document.getElementById(`video-${s}`).currentTime)).then((t) =>
      (t.every((x) => x > 0.3) ? t : { ok: false, t })), 20_000, 100);
  const about = await page.textContent("#cmp-about");
  check(about.includes(instruction ?? own), `the comparison does not say the sentence: '${about}'`);
  snapshots.push(await snapshot(page, "ready"));
  await page.fill("#score-A", String(scores[0]));
  await page.dispatchEvent("#score-A", "change");
  check((await page.inputValue("#score-A-range")) === String(scores[0]), "the number did not move the range of A");
  await page.$eval("#score-B-range", (r, v) => {
    r.value = String(v);
    r.dispatchEvent(new Event("input", { bubbles: true }));
  }, scores[1]);
  check((await page.inputValue("#score-B")) === String(scores[1]), "the range did not move the number of B");
  await page.check(`[data-testid=prefer-${preference}]`);
  await page.fill("#verdict-note", note);
  snapshots.push(await snapshot(page, "scored"));
  await screenshot(page, `${shot}b-arena-ready`);
  const requestsBefore = [...requested];
  await page.click("#verdict-submit");
  await waitFor("the reveal", () => page.isVisible("[data-testid=reveal]"), 15_000);

  const judged = await apiJson(page, `${base}/api/arena/${id}`);
  check(judged.state === "judged", `GET /api/arena/${id} is ${judged.state}`);
  const v = judged.verdict;
  check(v && v.score_a === scores[0] && v.score_b === scores[1] && v.preference === preference && v.note === note &&
        v.evaluator === "arena tester", `GET /api/arena/${id} has the verdict ${JSON.stringify(v)}`);
  check(judged.assignment && [judged.assignment.A, judged.assignment.B].sort().join() === [...kPolicies].sort().join(),
        `the assignment of ${id} is ${JSON.stringify(judged.assignment)}`);
  check(judged.episodes?.A && judged.episodes?.B, `GET /api/arena/${id} names no episodes: ${JSON.stringify(judged.episodes)}`);
  const revealed = await page.$$eval("[data-testid=reveal-row]", (rows) =>
    rows.map((r) => ({ side: r.dataset.side, policy: r.querySelector("[data-testid=reveal-policy]").textContent.trim(),
                       success: r.querySelector("[data-testid=reveal-success]").textContent.trim() })));
  for (const side of ["A", "B"]) {
    const row = revealed.find((r) => r.side === side);
    check(row?.policy === judged.assignment[side], `the reveal says ${side} was '${row?.policy}', the record ${judged.assignment[side]}`);
    const auto = judged.automatic[side];
    const want = auto.error ? `error: ${auto.error}` : auto.success ? "success" : "no success";
    check(row.success === want, `the reveal says ${side}'s automatic score was '${row.success}', the record '${want}'`);
  }
  log(`${id}: A was ${judged.assignment.A}, B ${judged.assignment.B}; automatic ${JSON.stringify(judged.automatic)}`);
  await expectNoErrorBanner(page);
  await screenshot(page, `${shot}c-arena-judged`);
  return { id, judged, snapshots, requests: requestsBefore };
}

/** Nothing the page showed or asked for before the verdict names a policy or an episode. */
function checkBlind(result, secrets) {
  for (const s of result.snapshots) {
    for (const secret of secrets) {
      check(!s.html.includes(secret), `before the verdict of ${result.id} the page (${s.what}) contains '${secret}'`);
      check(!s.url.includes(secret), `before the verdict of ${result.id} the address (${s.what}) contains '${secret}'`);
    }
  }
  for (const url of result.requests) {
    for (const secret of secrets) {
      check(!url.includes(secret), `before the verdict of ${result.id} the page requested ${url}, which names '${secret}'`);
    }
  }
  log(`${result.id}: none of ${secrets.length} ids in ${result.snapshots.length} snapshots and ${result.requests.length} requests`);
}

/** The Leaderboard page's overall board, after it shows `comparisons`. */
async function readBoard(page, comparisons) {
  await page.click("[data-testid=nav-leaderboard]");
  await page.waitForURL(/leaderboard\.html/);
  await checkNav(page, "leaderboard");
  await waitFor(`the leaderboard with ${comparisons} comparisons`, () =>
    page.getAttribute("[data-testid=board-table][data-board=overall]", "data-comparisons").catch(() => null)
      .then((n) => (n === String(comparisons) ? n : { ok: false, n })), 15_000);
  const rows = await page.$$eval("[data-testid=board-table][data-board=overall] [data-testid=board-row]", (trs) =>
    trs.map((tr) => ({ policy: tr.dataset.policy, strength: Number(tr.dataset.strength),
                       comparisons: Number(tr.dataset.comparisons),
                       wlt: tr.querySelector("[data-testid=board-wlt]").textContent.trim(),
                       bars: tr.querySelectorAll("[data-testid=interval-bar]").length })));
  check(await page.$("[data-testid=board-table][data-board=drawer]"), "the leaderboard has no table of the drawer scene");
  check((await page.textContent("#board-method")).includes("Bradley-Terry"), "the leaderboard does not say its method");
  const markdownHref = await page.getAttribute("#board-markdown", "href");
  const markdown = await page.request.get(new URL(markdownHref, page.url()).toString());
  const text = await markdown.text();
  check(markdown.ok() && text.includes("# Arena leaderboard") && text.includes(`## overall (${comparisons} comparisons)`),
        `the Markdown link ${markdownHref} answers ${markdown.status()}: ${text.slice(0, 200)}`);
  return rows;
}

async function arena(page, base) {
  stage = "arena page";
  const requested = [];
  page.on("request", (r) => requested.push(r.url()));
  await page.click("[data-testid=nav-arena]");
  await page.waitForURL(/arena\.html/);
  await checkNav(page, "arena");
  await waitFor("the WebSocket connected", () =>
    page.getAttribute("#connection", "data-state").then((s) => s === "open"));

  stage = "arena refused";
  await waitFor("the Arena form's tasks", () => page.$$eval("#arena-task option", (os) => os.length > 0));
  await page.check("#arena-goal");
  const eligible = await page.textContent("#arena-eligible");
  check(/Only 1 policy of drawer takes goal/.test(eligible), `the form does not say one policy takes goal: '${eligible}'`);
  await page.click("#arena-start");
  const refused = await waitFor("the station's refusal shown by the form", () =>
    page.textContent("#arena-error").then((t) => (/needs two/.test(t) ? t : null)), 10_000);
  log(`refused: ${refused}`);
  check((await apiJson(page, `${base}/api/arena`)).count === 0, "a refused comparison was started");
  await screenshot(page, "07-arena-refused");

  const first = await compare(page, base, requested, {
    task: "open_drawer", instruction: "pull the drawer open", scores: [80, 35], preference: "A",
    note: "A pulled the handle", shot: "08",
  });
  checkBlind(first, [...kPolicies, first.judged.episodes.A, first.judged.episodes.B]);

  stage = "leaderboard 1";
  const board1 = await readBoard(page, 1);
  const winner = first.judged.assignment.A;
  const loser = first.judged.assignment.B;
  check(board1.length === 2 && board1[0].policy === winner && board1[0].wlt === "1-0-0" &&
        board1[1].policy === loser && board1[1].wlt === "0-1-0" && board1.every((r) => r.comparisons === 1 && r.bars === 1),
        `after one verdict for ${winner} the leaderboard shows ${JSON.stringify(board1)}`);
  check(board1[0].strength > board1[1].strength, `the winner is not the stronger: ${JSON.stringify(board1)}`);
  await screenshot(page, "09-leaderboard-1");

  const second = await compare(page, base, requested, {
    task: "close_drawer", instruction: null, scores: [40, 40], preference: "tie", note: "", shot: "10",
  });
  // the first comparison is judged by now: the page must still name none of its policies
  checkBlind(second, [...kPolicies, first.judged.episodes.A, first.judged.episodes.B,
                      second.judged.episodes.A, second.judged.episodes.B]);
  check(second.snapshots.some((s) => s.html.includes("hidden while you judge")),
        "the list of past comparisons does not say it hides the judged one's policies");
  const past = await page.$$eval("[data-testid=past-row]", (rows) => rows.map((r) => `${r.dataset.id}:${r.dataset.state}`));
  check(past.includes(`${first.id}:judged`) && past.includes(`${second.id}:judged`),
        `the past comparisons are ${JSON.stringify(past)}`);
  check((await page.textContent(`[data-testid=past-row][data-id="${first.id}"]`)).includes(first.judged.assignment.A),
        "after the verdict, the past comparisons do not show the first one's policies");

  stage = "leaderboard 2";
  const board2 = await readBoard(page, 2);
  check(board2.length === 2 && board2.every((r) => r.comparisons === 2 && r.bars === 1),
        `after two verdicts the leaderboard shows ${JSON.stringify(board2)}`);
  const of = (board, p) => board.find((r) => r.policy === p);
  check(of(board2, winner).wlt === "1-0-1" && of(board2, loser).wlt === "0-1-1",
        `after a win and a tie the leaderboard shows ${JSON.stringify(board2)}`);
  check(kPolicies.some((p) => Math.abs(of(board2, p).strength - of(board1, p).strength) > 1e-6),
        `the strengths did not change with the second verdict: ${JSON.stringify({ board1, board2 })}`);
  log(`strengths: ${board1.map((r) => `${r.policy} ${r.strength.toFixed(3)}`).join(", ")} -> ` +
      `${board2.map((r) => `${r.policy} ${r.strength.toFixed(3)}`).join(", ")}`);
  await expectNoErrorBanner(page);
  await screenshot(page, "11-leaderboard-2");
}

async function main() {
  fs.mkdirSync(artifacts, { recursive: true });
  let browser = null;
  let failed = null;
  let page = null;
  const pageErrors = [];
  try {
    check(fs.existsSync(kChromium), `no browser at ${kChromium} (Debian's chromium package)`);
    stage = "checkpoints";
    const checkpoints = await makeCheckpoints();
    stage = "setup";
    recordings = fs.mkdtempSync(path.join(os.tmpdir(), "tra-evaluate-recordings-"));
    const base = await station.start(["serve", "--scene", "drawer", "--port", "0", "--recordings", recordings,
                                      "--stream-size", "160x120", ...checkpoints.flatMap((c) => ["--policy", c])]);
    log(`station at ${base}`);
    browser = await chromium.launch({
      executablePath: kChromium,
      args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
             "--autoplay-policy=no-user-gesture-required"],
    });
    page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
    page.on("pageerror", (e) => pageErrors.push(`[${stage}] ${e.message}`));
    page.on("console", (m) => {
      // the refusals the test asks for are 400s, which chromium logs as failed loads
      if (m.type() === "error" && !(stage.endsWith("refused") && /status of 400/.test(m.text()))) {
        pageErrors.push(`[${stage}] console: ${m.text()}`);
      }
    });
    stage = "live page";
    await page.goto(`${base}/`);
    await checkNav(page, "live");
    await evaluate(page, base, checkpoints);
    await remotePolicy(page, base, checkpoints[0]);
    await arena(page, base);
    check(pageErrors.length === 0, `the pages logged errors: ${pageErrors.join(" | ")}`);
  } catch (e) {
    failed = e;
    if (page) await page.screenshot({ path: path.join(artifacts, "failure.png"), fullPage: true }).catch(() => {});
  } finally {
    if (browser) await browser.close().catch(() => {});
    await station.stop();
    fs.writeFileSync(path.join(artifacts, "station.log"), station.output);
    if (recordings && !process.env.TRA_E2E_KEEP) fs.rmSync(recordings, { recursive: true, force: true });
    if (workDir && !process.env.TRA_E2E_KEEP) fs.rmSync(workDir, { recursive: true, force: true });
  }
  if (failed) {
    const what = failed instanceof CheckFailed ? failed.message : failed.stack ?? String(failed);
    console.error(`web_evaluate: FAILED at '${stage}': ${what}`);
    if (pageErrors.length) console.error(`web_evaluate: page errors: ${pageErrors.join(" | ")}`);
    console.error(`web_evaluate: artifacts in ${artifacts}; station output:\n${station.output.split("\n").slice(-25).join("\n")}`);
    process.exit(1);
  }
  console.log(`web_evaluate: all ${checkCount()} checks passed; screenshots in ${artifacts}`);
}

await main();
