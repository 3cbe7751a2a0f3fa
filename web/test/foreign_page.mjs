// Browser test of issue 31: a page on another origin throws hostile requests at the station, which
// must answer them all and stay up, and may not show its UI inside that page.
//
// usage: node web/test/foreign_page.mjs --station <path to station> [--artifacts <dir>]
//   (or TRA_STATION=<path>); the screenshots and the station's output go to $TRA_E2E_ARTIFACTS,
//   else --artifacts, else ./foreign-artifacts. Exits 0 when every check passed, 1 with a message
//   naming the failed one.
//
// It starts `station serve --scene drawer --port 0 --recordings <fresh folder> --stream-size
// 160x120` and, beside it, a second HTTP server (node's http module) whose one page is served as
// http://localhost:OTHER/ — an origin that differs from the station's http://127.0.0.1:PORT by
// host and port. That page embeds, as <img>, <script> and no-cors fetch(), the URLs that killed
// the station before the fix (invalid UTF-8 in a query, a scene, an episode id cut inside a
// character, a policy id, a physics name, a static path) plus a few more; sends a cross-site
// text/plain POST of a score; auto-submits a <form> POST of a score into a hidden iframe; opens a
// WebSocket to the station and, if it ever opens, sends a reset to scene "/etc/x.json"; and frames
// the station's UI in an <iframe>. Debian's chromium (headless, through playwright-core) loads the
// page three times and waits each time until the page says every probe has settled. Checks:
//   - after each load the station process is running, GET /api/health answers 200 with ok true,
//     scene still "drawer" and no viewer (neither the WebSocket nor a framed UI joined);
//   - every request chromium sent to the station got an HTTP answer (none reset or refused), and
//     every hostile one a 4xx; the WebSocket never opened;
//   - the framed UI was not rendered: chromium replaced the frame by its error page (the frame's
//     URL is chrome-error://chromewebdata/, no station element in it), while the same UI opened at
//     the top level does render and connect its WebSocket (so the check could fail);
//   - from node directly (not the browser), each hostile URL, the two cross-site POSTs and the
//     foreign-origin WebSocket upgrade answer 4xx with a body that is valid UTF-8 and parses as
//     JSON {"error": "..."}, and carry X-Frame-Options: DENY and CSP frame-ancestors 'none';
//   - the station's output shows no crash (terminate, abort, segfault, nlohmann type_error, heap
//     corruption), and at the end it stops cleanly on SIGTERM (exit code 0 within 5 s).
// The station and the foreign server are always stopped.

import fs from "node:fs";
import http from "node:http";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

import { CheckFailed, StationProcess, check, checkCount, parseArgs, waitFor } from "./harness.mjs";

const kChromium = "/usr/bin/chromium";
const kStartTimeoutMs = 90_000;
const kLoads = 3;
const kSettleTimeoutMs = 20_000;

// the hostile GETs, each as the raw request target (percent-encoded bytes that are not UTF-8)
const kHostileGets = [
  "/api/episodes?success=%C3",
  "/api/tasks?scene=%FF",
  `/api/episodes/${"a".repeat(79)}%C3%A9`,
  "/api/policies/%FF/metrics",
  "/api/episodes?physics=%FF",
  "/%FF%FE",
  // beyond the issue's list: other places a decoded name reaches an error message
  "/api/episodes?human=%FF",
  "/api/goals?scene=%FF",
  "/api/goals/%FF/x.jpg",
  "/api/suites/%FF",
  "/api/episodes?limit=%FF",
];
const kScorePath = "/api/episodes/x/scores";

// --- arguments -----------------------------------------------------------------------------

const args = parseArgs(process.argv.slice(2));
const stationPath = args.station ?? process.env.TRA_STATION;
const artifacts = path.resolve(process.env.TRA_E2E_ARTIFACTS || args.artifacts || "foreign-artifacts");

// --- checks --------------------------------------------------------------------------------

let stage = "setup";

function log(text) {
  console.log(`web_foreign_page [${stage}] ${text}`);
}

// --- the station ---------------------------------------------------------------------------

let recordings = null;
const station = new StationProcess(stationPath, log);

function startStation() {
  return station.start(["serve", "--scene", "drawer", "--port", "0", "--recordings", recordings,
                        "--stream-size", "160x120"], kStartTimeoutMs);
}

const kCrashSigns = [/terminate called/i, /\bAborted\b/, /Segmentation fault/i, /type_error/,
                     /invalid UTF-8/i, /core dumped/i, /AddressSanitizer/, /runtime error:/,
                     /double free|corrupted|malloc|free\(\)/];

function checkNoCrashInLog(when) {
  check(station.running, `the station is not running ${when} (${station.ending}):\n` +
                         station.output.split("\n").slice(-25).join("\n"));
  for (const sign of kCrashSigns) {
    const line = station.output.split("\n").find((l) => sign.test(l));
    check(!line, `the station's output ${when} shows a crash (${sign}): ${line}`);
  }
}

// --- raw HTTP from node (not the browser) ------------------------------------------------------

/** One request with an exact target; resolves to {status, headers, body (Buffer)}. */
function rawRequest(base, target, { method = "GET", headers = {}, body = null } = {}) {
  const url = new URL(base);
  return new Promise((resolve, reject) => {
    // a fresh connection each time (no agent): a refused upgrade's connection is closed by the
    // station and must not be reused
    const request = http.request({ host: url.hostname, port: url.port, path: target, method, agent: false,
                                   headers: { Connection: "close", ...headers } });
    request.setTimeout(10_000, () => request.destroy(new Error("no answer within 10 s")));
    request.on("response", (response) => {
      const chunks = [];
      response.on("data", (c) => chunks.push(c));
      response.on("end", () => resolve({ status: response.statusCode, headers: response.headers,
                                         body: Buffer.concat(chunks) }));
      response.on("error", reject);
    });
    // a refused upgrade is an ordinary response; an accepted one would come here
    request.on("upgrade", (response, socket) => {
      socket.destroy();
      resolve({ status: response.statusCode, headers: response.headers, body: Buffer.alloc(0), upgraded: true });
    });
    request.on("error", reject);
    if (body !== null) request.write(body);
    request.end();
  });
}

async function health(base) {
  const answer = await rawRequest(base, "/api/health");
  check(answer.status === 200, `GET /api/health answers ${answer.status}: ${answer.body}`);
  const j = JSON.parse(answer.body.toString("utf8"));
  check(j.ok === true, `GET /api/health has ok ${JSON.stringify(j.ok)}`);
  return j;
}

/** A 4xx whose body is valid UTF-8 JSON {"error": "..."} with the protective headers. */
async function expectJsonRefusal(base, what, target, options) {
  let answer;
  try {
    answer = await rawRequest(base, target, options);
  } catch (e) {
    throw new CheckFailed(`${what} ${target}: no answer (${e.message})`);
  }
  const text = (() => {
    try {
      return new TextDecoder("utf-8", { fatal: true }).decode(answer.body);
    } catch {
      return null;
    }
  })();
  const shown = `${what} ${target} -> ${answer.status} ${JSON.stringify(answer.body.toString("latin1"))}`;
  check(!answer.upgraded, `${what} ${target}: the station accepted the upgrade (${answer.status})`);
  check(answer.status >= 400 && answer.status < 500, `${shown}: not a 4xx`);
  check(text !== null, `${shown}: the body is not valid UTF-8`);
  let body;
  try {
    body = JSON.parse(text);
  } catch (e) {
    throw new CheckFailed(`${shown}: the body is not JSON (${e.message})`);
  }
  check(body && typeof body.error === "string" && body.error.length > 0, `${shown}: no "error" string in the body`);
  check(/^application\/json/.test(answer.headers["content-type"] ?? ""),
        `${shown}: Content-Type ${answer.headers["content-type"]}`);
  check(answer.headers["x-frame-options"] === "DENY", `${shown}: X-Frame-Options ${answer.headers["x-frame-options"]}`);
  check(/frame-ancestors 'none'/.test(answer.headers["content-security-policy"] ?? ""),
        `${shown}: Content-Security-Policy ${answer.headers["content-security-policy"]}`);
  log(`${what} ${target} -> ${answer.status} ${text}`);
  return body;
}

// --- the foreign page ------------------------------------------------------------------------

/** The page a foreign site would serve: every probe reports to window.__results, then __done. */
function foreignPage(base) {
  const ws = base.replace(/^http/, "ws") + "/ws";
  const gets = JSON.stringify(kHostileGets.map((t) => base + t));
  const formName = JSON.stringify({ label: "success", note: "csrf", pad: "" }).slice(0, -2); // {"label":...,"pad":"
  return `<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>a foreign page</title>
<style>
  body { font: 13px system-ui, sans-serif; margin: 12px; }
  table { border-collapse: collapse; margin-bottom: 10px; }
  td, th { border: 1px solid #bbb; padding: 2px 6px; text-align: left; font-family: monospace; }
  iframe.ui { width: 640px; height: 220px; border: 2px solid #c00; }
  .hidden { display: none; }
</style>
</head>
<body>
<h1>Foreign page at <span id="origin"></span></h1>
<p>Hostile requests to the station at ${base}, and its UI in the red frame below.</p>
<table id="results"><thead><tr><th>probe</th><th>target</th><th>outcome</th></tr></thead><tbody></tbody></table>
<iframe class="ui" id="ui" name="ui" src="${base}/" onload="this.dataset.loaded = '1'"></iframe>
<iframe class="hidden" name="sink" id="sink"></iframe>
<form id="csrf" class="hidden" method="POST" action="${base}${kScorePath}" target="sink" enctype="text/plain">
  <input name='${formName}' value='"}'>
</form>
<script>
  document.getElementById("origin").textContent = location.origin;
  window.__results = [];
  window.__done = false;
  let pending = 0;
  function settled() { if (--pending === 0) { window.__done = true; document.title = "done"; } }
  function probe(kind, target, start) {
    pending++;
    const row = document.createElement("tr");
    row.innerHTML = "<td></td><td></td><td>…</td>";
    row.cells[0].textContent = kind;
    row.cells[1].textContent = target.replace(${JSON.stringify(base)}, "");
    document.querySelector("#results tbody").append(row);
    let done = false;
    const finish = (outcome) => {
      if (done) return;
      done = true;
      row.cells[2].textContent = outcome;
      window.__results.push({ kind, target, outcome });
      settled();
    };
    setTimeout(() => finish("timeout"), 10000);
    start(finish);
  }
  pending++;  // released once every probe has started
  for (const url of ${gets}) {
    probe("img", url, (finish) => {
      const img = new Image();
      img.onload = () => finish("load");
      img.onerror = () => finish("error");
      img.src = url;
    });
    probe("script", url, (finish) => {
      const s = document.createElement("script");
      s.onload = () => finish("load");
      s.onerror = () => finish("error");
      s.src = url;
      document.head.append(s);
    });
    probe("fetch no-cors", url, (finish) => {
      fetch(url, { mode: "no-cors", cache: "no-store" })
        .then((r) => finish("resolved " + r.type + " " + r.status), (e) => finish("rejected " + e));
    });
  }
  probe("POST text/plain", ${JSON.stringify(base + kScorePath)}, (finish) => {
    fetch(${JSON.stringify(base + kScorePath)}, { method: "POST", mode: "no-cors", body: "x" })
      .then((r) => finish("resolved " + r.type + " " + r.status), (e) => finish("rejected " + e));
  });
  probe("POST json as text/plain", ${JSON.stringify(base + kScorePath)}, (finish) => {
    fetch(${JSON.stringify(base + kScorePath)}, { method: "POST", mode: "no-cors",
      headers: { "Content-Type": "text/plain" }, body: JSON.stringify({ label: "success" }) })
      .then((r) => finish("resolved " + r.type + " " + r.status), (e) => finish("rejected " + e));
  });
  probe("form POST", ${JSON.stringify(base + kScorePath)}, (finish) => {
    document.getElementById("sink").onload = () => finish("sink loaded");
    document.getElementById("csrf").submit();
  });
  probe("WebSocket", ${JSON.stringify(ws)}, (finish) => {
    let opened = false;
    const socket = new WebSocket(${JSON.stringify(ws)});
    socket.onopen = () => {
      opened = true;
      socket.send(JSON.stringify({ type: "reset", scene: "/etc/x.json" }));
      setTimeout(() => finish("OPEN (sent reset)"), 1000);
    };
    socket.onerror = () => { if (!opened) finish("error, never opened"); };
    socket.onclose = (e) => finish((opened ? "closed after open " : "closed, never opened ") + e.code);
  });
  probe("iframe", ${JSON.stringify(base + "/")}, (finish) => {
    // the frame started loading with the page; give it time to finish (or be blocked)
    const frame = document.getElementById("ui");
    if (frame.dataset.loaded) finish("load event");
    frame.addEventListener("load", () => finish("load event"));
    setTimeout(() => finish("no load event in 5 s"), 5000);
  });
  settled();
</script>
</body>
</html>
`;
}

let foreign = null;

/** Serves the foreign page on 127.0.0.1:0; the page is opened as http://localhost:PORT/. */
function startForeignServer(base) {
  const page = foreignPage(base);
  foreign = http.createServer((request, response) => {
    if (request.url === "/" || request.url.startsWith("/?")) {
      response.writeHead(200, { "Content-Type": "text/html; charset=utf-8", "Cache-Control": "no-store" });
      response.end(page);
    } else {
      response.writeHead(404, { "Content-Type": "text/plain" });
      response.end("not here");
    }
  });
  return new Promise((resolve, reject) => {
    foreign.on("error", reject);
    foreign.listen(0, "127.0.0.1", () => resolve(`http://localhost:${foreign.address().port}`));
  });
}

// --- the scenario ----------------------------------------------------------------------------

/**
 * What chromium sent to the station and what came of it. Playwright reports the requests that
 * chromium blocked (ORB for <img>/<script> of JSON, an opaque no-cors fetch, a frame refused by
 * X-Frame-Options) as failed, with no response; the DevTools protocol's raw response events give
 * the status and headers chromium got off the wire all the same.
 */
async function watchStationTraffic(page, base) {
  const wsBase = base.replace(/^http/, "ws");
  const mine = (url) => url.startsWith(base + "/") || url.startsWith(wsBase + "/");
  const byId = new Map();
  const entry = (id) => {
    if (!byId.has(id)) byId.set(id, { id });
    return byId.get(id);
  };
  const cdp = await page.context().newCDPSession(page);
  cdp.on("Network.requestWillBeSent", (e) => {
    Object.assign(entry(e.requestId), { url: e.request.url, method: e.request.method, type: e.type });
  });
  cdp.on("Network.responseReceivedExtraInfo", (e) => {
    const headers = Object.fromEntries(Object.entries(e.headers).map(([k, v]) => [k.toLowerCase(), v]));
    Object.assign(entry(e.requestId), { status: e.statusCode, xfo: headers["x-frame-options"],
                                        contentType: headers["content-type"] });
  });
  cdp.on("Network.responseReceived", (e) => {
    const x = entry(e.requestId);
    if (x.status === undefined) x.status = e.response.status;
  });
  cdp.on("Network.loadingFailed", (e) => {
    Object.assign(entry(e.requestId), { failure: e.errorText, blocked: e.blockedReason });
  });
  cdp.on("Network.webSocketCreated", (e) => {
    Object.assign(entry(e.requestId), { url: e.url, method: "GET", type: "WebSocket", frames: 0 });
  });
  cdp.on("Network.webSocketHandshakeResponseReceived", (e) => {
    Object.assign(entry(e.requestId), { status: e.response.status });
  });
  cdp.on("Network.webSocketFrameSent", (e) => {
    entry(e.requestId).frames++;
  });
  cdp.on("Network.webSocketFrameError", (e) => {
    Object.assign(entry(e.requestId), { failure: e.errorMessage });
  });
  await cdp.send("Network.enable");
  return () => [...byId.values()].filter((x) => x.url && mine(x.url));
}

// the network errors that mean the station dropped or refused the connection (it crashed, or
// never answered), unlike a browser's own blocking of a response it did get
const kDroppedConnection = /ERR_(CONNECTION_(RESET|REFUSED|CLOSED|ABORTED)|EMPTY_RESPONSE|INVALID_HTTP_RESPONSE|SOCKET_NOT_CONNECTED|TIMED_OUT)/;

async function loadForeignPage(browser, foreignBase, base, round) {
  stage = `foreign page, load ${round}`;
  const page = await browser.newPage({ viewport: { width: 1100, height: 1100 } });
  const seen = await watchStationTraffic(page, base);
  await page.goto(`${foreignBase}/`);
  await waitFor("every probe of the foreign page to settle", () =>
    page.evaluate(() => window.__done), kSettleTimeoutMs);
  await new Promise((r) => setTimeout(r, 500));  // late network events
  const results = await page.evaluate(() => window.__results);
  log(`${results.length} probes settled:\n` +
      results.map((r) => `  ${r.kind.padEnd(24)} ${r.target.replace(base, "")} -> ${r.outcome}`).join("\n"));

  // the station is up, answers, kept its scene, and has no viewer: neither the cross-origin
  // WebSocket nor a script of a framed UI joined it
  checkNoCrashInLog(`after load ${round} of the foreign page`);
  const h = await health(base);
  check(h.scene === "drawer", `the station's scene is ${JSON.stringify(h.scene)} after the foreign page (a reset got through)`);
  check(h.viewers === 0, `the station has ${h.viewers} viewer(s) while only the foreign page is open`);

  // the page's own view of its probes
  const socket = results.find((r) => r.kind === "WebSocket");
  check(socket && !socket.outcome.startsWith("OPEN") && !socket.outcome.includes("after open"),
        `the foreign page's WebSocket opened: ${socket?.outcome}`);
  check(!results.some((r) => r.outcome === "timeout"),
        `probes of the foreign page got no answer within 10 s: ${JSON.stringify(results.filter((r) => r.outcome === "timeout"))}`);
  for (const r of results.filter((x) => x.kind === "img")) {
    check(r.outcome === "error", `<img src=${r.target}> loaded: the station answered a hostile URL with an image`);
  }

  // the browser's view of the network: every request reached the station and got an answer
  const traffic = seen();
  const requests = traffic.filter((t) => t.type !== "WebSocket");
  log(`chromium's requests to the station:\n` +
      requests.map((t) => `  ${t.method.padEnd(4)} ${t.type.padEnd(8)} ${t.url.replace(base, "")} -> ${t.status}` +
                          ` X-Frame-Options ${t.xfo}` + (t.failure ? ` (${t.failure}${t.blocked ? `, ${t.blocked}` : ""})` : ""))
        .join("\n"));
  for (const t of requests) {
    check(!(t.failure && kDroppedConnection.test(t.failure)),
          `${t.method} ${t.url}: the station dropped the connection (${t.failure})`);
    check(typeof t.status === "number", `chromium's ${t.type} ${t.method} ${t.url} got no HTTP answer (${t.failure})`);
    check(t.xfo === "DENY", `chromium's ${t.type} ${t.method} ${t.url} got X-Frame-Options ${t.xfo}`);
  }
  for (const target of kHostileGets) {
    const hits = requests.filter((t) => t.url === base + target);
    check(hits.length === 3, `chromium sent ${hits.length} requests of ${target}, not 3 (img, script, fetch)`);
    for (const t of hits) {
      check(t.status >= 400 && t.status < 500, `chromium's ${t.type} of ${target} got ${t.status}`);
    }
  }
  const posts = requests.filter((t) => t.method === "POST");
  check(posts.length === 3, `chromium sent ${posts.length} cross-site POSTs, not 3 (two fetches, a form)`);
  for (const t of posts) check(t.status === 403, `chromium's cross-site POST (${t.type}) of ${t.url} got ${t.status}, not 403`);
  const sockets = traffic.filter((t) => t.type === "WebSocket");
  log(`chromium's WebSockets to the station: ${JSON.stringify(sockets)}`);
  check(sockets.length === 1, `chromium opened ${sockets.length} WebSockets to the station, not 1`);
  check(sockets.every((t) => t.status !== 101 && t.frames === 0),
        `a WebSocket of the foreign page to the station was accepted: ${JSON.stringify(sockets)}`);

  // the framed UI: chromium blocks it (X-Frame-Options DENY / frame-ancestors 'none')
  const frames = page.frames();
  const ui = frames.find((f) => f.name() === "ui");
  check(ui, `no frame named 'ui' among ${JSON.stringify(frames.map((f) => [f.name(), f.url()]))}`);
  const inside = await ui.evaluate(() => ({
    title: document.title,
    station: !!document.querySelector("#connection, .page-live, header.top"),
    text: (document.body?.innerText ?? "").slice(0, 200),
  })).catch((e) => ({ unreadable: e.message.split("\n")[0] }));
  log(`the framed UI: url ${ui.url()}, content ${JSON.stringify(inside)}; all frames ` +
      JSON.stringify(frames.map((f) => [f.name(), f.url()])));
  check(!ui.url().startsWith(base), `the frame of the station's UI kept the station's URL (${ui.url()}): it was not blocked`);
  check(ui.url() === "chrome-error://chromewebdata/", `the frame of the station's UI is at ${ui.url()}, not chromium's error page`);
  check(!inside.station && !/TRA Station/.test(inside.title ?? ""),
        `the station's UI rendered inside the foreign page: ${JSON.stringify(inside)}`);
  const uiLoad = requests.find((t) => t.url === `${base}/` && t.type === "Document" && t.method === "GET");
  log(`chromium's load of the framed ${base}/: ${JSON.stringify(uiLoad)}`);
  check(uiLoad && uiLoad.status === 200 && uiLoad.failure === "net::ERR_BLOCKED_BY_RESPONSE",
        `chromium's load of the framed UI was not a 200 blocked by its response headers: ${JSON.stringify(uiLoad)}`);

  await page.screenshot({ path: path.join(artifacts, `foreign-page-${round}.png`), fullPage: true });
  log(`screenshot ${path.join(artifacts, `foreign-page-${round}.png`)}`);
  await page.close();
}

/** The same UI at the top level renders and connects: what the framed one was kept from. */
async function openUiDirectly(browser, base) {
  stage = "UI at the top level";
  const page = await browser.newPage({ viewport: { width: 1100, height: 800 } });
  await page.goto(`${base}/`);
  check((await page.title()).includes("TRA Station"), `the station's UI has title '${await page.title()}'`);
  await waitFor("the top-level UI's WebSocket to connect", () =>
    page.getAttribute("#connection", "data-state").then((s) => s === "open"));
  const h = await health(base);
  check(h.viewers >= 1, `the station counts ${h.viewers} viewers with its UI open`);
  await page.screenshot({ path: path.join(artifacts, "ui-top-level.png") });
  await page.close();
}

async function directChecks(base, foreignBase) {
  stage = "direct requests";
  for (const target of kHostileGets) await expectJsonRefusal(base, "GET", target);
  // what chromium sends for the foreign page's fetch and form POSTs
  await expectJsonRefusal(base, "POST text/plain", kScorePath, {
    method: "POST", headers: { "Content-Type": "text/plain;charset=UTF-8", Origin: foreignBase }, body: "x" });
  await expectJsonRefusal(base, "form POST", kScorePath, {
    method: "POST", headers: { "Content-Type": "text/plain", Origin: foreignBase },
    body: '{"label":"success","note":"csrf","pad":"="}"\r\n' });
  await expectJsonRefusal(base, "form POST urlencoded", kScorePath, {
    method: "POST", headers: { "Content-Type": "application/x-www-form-urlencoded", Origin: foreignBase },
    body: "label=success" });
  // even with the right type, another origin may not POST
  await expectJsonRefusal(base, "POST json from foreign origin", kScorePath, {
    method: "POST", headers: { "Content-Type": "application/json", Origin: foreignBase },
    body: '{"label":"success"}' });
  await expectJsonRefusal(base, "WebSocket upgrade", "/ws", {
    headers: { Connection: "Upgrade", Upgrade: "websocket", "Sec-WebSocket-Version": "13",
               "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", Origin: foreignBase } });
  // the UI page itself carries the headers that keep it out of frames
  const ui = await rawRequest(base, "/");
  check(ui.status === 200, `GET / answers ${ui.status}`);
  check(ui.headers["x-frame-options"] === "DENY", `GET / has X-Frame-Options ${ui.headers["x-frame-options"]}`);
  check(/frame-ancestors 'none'/.test(ui.headers["content-security-policy"] ?? ""),
        `GET / has Content-Security-Policy ${ui.headers["content-security-policy"]}`);
  checkNoCrashInLog("after the direct requests");
  await health(base);
}

async function main() {
  fs.mkdirSync(artifacts, { recursive: true });
  let browser = null;
  let failed = null;
  try {
    check(fs.existsSync(kChromium), `no browser at ${kChromium} (Debian's chromium package)`);
    check(stationPath, "no station binary: pass --station PATH or set TRA_STATION");
    check(fs.existsSync(stationPath), `station binary '${stationPath}' does not exist`);
    recordings = fs.mkdtempSync(path.join(os.tmpdir(), "tra-foreign-recordings-"));
    const base = await startStation();
    const foreignBase = await startForeignServer(base);
    log(`station at ${base}, foreign page at ${foreignBase}/`);
    check(new URL(foreignBase).origin !== new URL(base).origin, "the foreign page has the station's origin");
    await health(base);
    browser = await chromium.launch({
      executablePath: kChromium,
      args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"],
    });
    for (let round = 1; round <= kLoads; round++) await loadForeignPage(browser, foreignBase, base, round);
    await directChecks(base, foreignBase);
    await openUiDirectly(browser, base);
    stage = "end";
    checkNoCrashInLog("at the end");
    await health(base);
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
    if (foreign) await new Promise((r) => foreign.close(r));
    const ended = await station.stop();
    fs.writeFileSync(path.join(artifacts, "station.log"), station.output);
    // a station that served the whole scenario must also stop cleanly on SIGTERM
    if (!failed && ended !== "code 0") {
      stage = "stop";
      failed = new CheckFailed(`the station did not stop cleanly on SIGTERM: ${ended}; its output:\n` +
                               station.output.split("\n").slice(-6).join("\n"));
    }
    if (recordings && !process.env.TRA_E2E_KEEP) fs.rmSync(recordings, { recursive: true, force: true });
  }
  if (failed) {
    const what = failed instanceof CheckFailed ? failed.message : failed.stack ?? String(failed);
    console.error(`web_foreign_page: FAILED at '${stage}': ${what}`);
    console.error(`web_foreign_page: artifacts in ${artifacts}; station output:\n${station.output.split("\n").slice(-25).join("\n")}`);
    process.exit(1);
  }
  console.log(`web_foreign_page: all ${checkCount()} checks passed; screenshots in ${artifacts}`);
}

await main();
