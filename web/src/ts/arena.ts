// The Arena page: blind A/B comparisons. The evaluator picks a scene, a task and a sentence (or
// the task's goal); the station draws two of the scene's policies, runs both from the same seed,
// and the page shows their review videos side by side, named only "A" and "B", for a score of
// each and a preference. Only the verdict reveals which policy was which, and what the automatic
// score said. Until then nothing on the page (text, URLs, titles, alt text) names a policy or an
// episode: the videos come from /api/arena/ID/{A,B}/video, and the list of past comparisons
// hides their policies while one awaits a verdict.

import {
  scenesWithTasks,
  type Comparison,
  type ComparisonList,
  type ComparisonRequest,
  type Conditioning,
  type PolicyInfo,
  type Preference,
  type Side,
  type Task,
  type VerdictRequest,
  adoptTokenFromUrl,
  errorText,
  getJson,
  identity,
  postJson,
  query,
  tokenRequired,
} from "./api.js";
import { EventLog, byId, el, fillSelect, fmtDuration, fmtPercent, fmtTime } from "./dom.js";
import { StationEvents } from "./events.js";

adoptTokenFromUrl();

// the page has no event log: errors go to the banner
const log = new EventLog(el("ol"), byId("error-banner"));

const kSides: Side[] = ["A", "B"];

const ui = {
  status: byId("arena-status"),
  form: byId<HTMLFormElement>("arena-form"),
  scene: byId<HTMLSelectElement>("arena-scene"),
  task: byId<HTMLSelectElement>("arena-task"),
  language: byId<HTMLInputElement>("arena-language"),
  goal: byId<HTMLInputElement>("arena-goal"),
  instructionBox: byId("instruction-box"),
  instruction: byId<HTMLInputElement>("arena-instruction"),
  paraphrases: byId<HTMLDataListElement>("arena-paraphrases"),
  seed: byId<HTMLInputElement>("arena-seed"),
  name: byId<HTMLInputElement>("arena-name"),
  token: byId<HTMLInputElement>("arena-token"),
  eligible: byId("arena-eligible"),
  error: byId("arena-error"),
  start: byId<HTMLButtonElement>("arena-start"),
  startStatus: byId("arena-start-status"),
  panel: byId("comparison"),
  cmpId: byId("cmp-id"),
  cmpState: byId("cmp-state"),
  empty: byId("cmp-empty"),
  body: byId("cmp-body"),
  about: byId("cmp-about"),
  running: byId("cmp-running"),
  runningText: byId("cmp-running-text"),
  failed: byId("cmp-failed"),
  review: byId("cmp-review"),
  goalFigure: byId("goal-figure"),
  goalImage: byId<HTMLImageElement>("goal-image"),
  videos: { A: byId<HTMLVideoElement>("video-A"), B: byId<HTMLVideoElement>("video-B") },
  playBoth: byId<HTMLButtonElement>("play-both"),
  videoStatus: byId("video-status"),
  verdictForm: byId<HTMLFormElement>("verdict-form"),
  ranges: { A: byId<HTMLInputElement>("score-A-range"), B: byId<HTMLInputElement>("score-B-range") },
  scores: { A: byId<HTMLInputElement>("score-A"), B: byId<HTMLInputElement>("score-B") },
  note: byId<HTMLTextAreaElement>("verdict-note"),
  verdictError: byId("verdict-error"),
  verdictSubmit: byId<HTMLButtonElement>("verdict-submit"),
  verdictStatus: byId("verdict-status"),
  reveal: byId("reveal"),
  revealVerdict: byId("reveal-verdict"),
  revealBody: byId("reveal-body"),
  pastBlind: byId("past-blind"),
  pastBody: byId("past-body"),
  pastEmpty: byId("past-empty"),
};

const state = {
  policies: [] as PolicyInfo[],
  tasks: [] as Task[],
  comparisons: new Map<string, Comparison>(),
  /** The comparison the panel shows. */
  current: null as string | null,
  /** The comparison whose videos (and verdict form) are loaded, so that a re-render keeps them. */
  loaded: null as string | null,
  /** When the WebSocket last brought each comparison's record (performance.now() ms). */
  eventAt: new Map<string, number>(),
};

/** Whether a record a request sent at `sentAt` answered with is still the latest one can know:
 * every change is an event too, so one that came since is as new or newer. */
function fresh(c: Comparison, sentAt: number): boolean {
  return (state.eventAt.get(c.id) ?? -Infinity) <= sentAt;
}

// --- the form ------------------------------------------------------------------------------

function conditioning(): Conditioning {
  return ui.goal.checked ? "goal" : "language";
}

async function loadScenes(): Promise<void> {
  try {
    const { scenes, current } = await scenesWithTasks();
    fillSelect(ui.scene, scenes.map((s) => ({ value: s.name, label: s.name })), current);
  } catch (e) {
    log.error(errorText(e));
  }
  await loadTasks();
}

async function loadTasks(): Promise<void> {
  const scene = ui.scene.value;
  if (!scene) return;
  try {
    state.tasks = await getJson<Task[]>(`/api/tasks${query({ scene })}`);
  } catch (e) {
    state.tasks = [];
    log.error(errorText(e));
  }
  fillSelect(ui.task, state.tasks.map((t) => ({ value: t.id, label: t.id })));
  fillInstruction();
  refreshEligible();
}

/** The sentence box gets the task's instruction; its paraphrases are offered beside it. */
function fillInstruction(): void {
  const task = state.tasks.find((t) => t.id === ui.task.value);
  ui.instruction.value = task?.instruction ?? "";
  ui.paraphrases.replaceChildren(...(task?.paraphrases ?? []).map((p) => el("option", { value: p })));
}

async function loadPolicies(): Promise<void> {
  try {
    state.policies = await getJson<PolicyInfo[]>("/api/policies");
  } catch (e) {
    log.error(errorText(e));
  }
  refreshEligible();
}

/** How many of the scene's policies take the conditioning: counted, never named. */
function refreshEligible(): void {
  const scene = ui.scene.value;
  const c = conditioning();
  const n = state.policies.filter((p) => (p.scene === null || p.scene === scene) && p.conditionings.includes(c)).length;
  ui.eligible.textContent =
    n >= 2
      ? `${n} policies of ${scene} take ${c} conditioning; a comparison draws two of them.`
      : `${n === 0 ? "No policy" : "Only 1 policy"} of ${scene} takes ${c} conditioning; a comparison needs two.`;
  ui.eligible.dataset["eligible"] = String(n);
  ui.eligible.classList.toggle("warn-text", n < 2);
  ui.instructionBox.classList.toggle("off", c !== "language");
  ui.instruction.disabled = c !== "language";
}

function showFormError(message: string | null): void {
  ui.error.hidden = message === null;
  ui.error.textContent = message ?? "";
}

async function startComparison(): Promise<void> {
  const request: ComparisonRequest = {
    scene: ui.scene.value,
    task: ui.task.value,
    conditioning: conditioning(),
    evaluator: ui.name.value.trim(),
  };
  if (request.conditioning === "language") {
    const sentence = ui.instruction.value.trim();
    if (!sentence) {
      showFormError("Language: write the sentence both policies are told.");
      return;
    }
    request.instruction = sentence;
  }
  const seed = ui.seed.value.trim();
  if (seed !== "") {
    if (!/^\d+$/.test(seed)) {
      showFormError("Seed: a whole number from 0, or empty for a random one.");
      return;
    }
    request.seed = Number(seed);
  }
  if (!ui.token.hidden) identity.token = ui.token.value;
  identity.name = request.evaluator;
  showFormError(null);
  ui.start.disabled = true;
  ui.startStatus.textContent = "starting";
  try {
    const sentAt = performance.now();
    const comparison = await postJson<Comparison>("/api/arena", request);
    if (fresh(comparison, sentAt)) upsert(comparison);
    open(comparison.id);
    ui.startStatus.textContent = `started ${comparison.id}`;
    ui.panel.focus();
  } catch (e) {
    ui.startStatus.textContent = "";
    showFormError(`The station did not start it: ${errorText(e)}`);
  } finally {
    ui.start.disabled = false;
  }
}

// --- the comparison ------------------------------------------------------------------------

/** While the panel shows a comparison that awaits its verdict, no policy is named anywhere. */
function blind(): boolean {
  const c = state.current ? state.comparisons.get(state.current) : undefined;
  return c !== undefined && (c.state === "running" || c.state === "ready");
}

function aboutText(c: Comparison): string {
  const told = c.conditioning === "language" ? `language: \u201C${c.instruction}\u201D` : "goal: the task's goal state";
  return `${c.scene} / ${c.task} \u00B7 ${told} \u00B7 seed ${c.seed}` +
    `${c.evaluator ? ` \u00B7 for ${c.evaluator}` : ""} \u00B7 ${fmtTime(c.created_at)}`;
}

function open(id: string | null): void {
  state.current = id;
  const hash = id ? `#${encodeURIComponent(id)}` : "";
  if (location.hash !== hash) history.replaceState(null, "", `${location.pathname}${location.search}${hash}`);
  renderCurrent();
  renderPast();
}

function renderCurrent(): void {
  const c = state.current ? state.comparisons.get(state.current) : undefined;
  ui.empty.hidden = c !== undefined;
  ui.body.hidden = c === undefined;
  ui.cmpId.textContent = c?.id ?? "";
  ui.cmpState.textContent = c?.state ?? "";
  ui.cmpState.className = c ? `job-state state-${c.state}` : "job-state";
  ui.panel.dataset["state"] = c?.state ?? "";
  ui.panel.dataset["id"] = c?.id ?? "";
  if (!c) {
    unloadVideos();
    return;
  }
  ui.about.textContent = aboutText(c);
  ui.running.hidden = c.state !== "running";
  ui.failed.hidden = c.state !== "failed";
  ui.failed.textContent = c.state === "failed" ? `The comparison failed: ${c.error || "no reason given"}` : "";
  const watchable = c.state === "ready" || c.state === "judged";
  ui.review.hidden = !watchable;
  if (watchable) loadVideos(c);
  else unloadVideos();
  ui.verdictForm.hidden = c.state !== "ready";
  ui.reveal.hidden = c.state !== "judged";
  if (c.state === "judged") renderReveal(c);
  tick();
}

function unloadVideos(): void {
  if (state.loaded === null) return;
  state.loaded = null;
  for (const side of kSides) {
    ui.videos[side].removeAttribute("src");
    ui.videos[side].load();
  }
  ui.goalImage.removeAttribute("src");
}

/** The two review videos (and the goal) of `c`, once; the verdict form starts afresh. */
function loadVideos(c: Comparison): void {
  if (state.loaded === c.id) return;
  state.loaded = c.id;
  const base = `/api/arena/${encodeURIComponent(c.id)}`;
  for (const side of kSides) {
    const video = ui.videos[side];
    video.dataset["loaded"] = "false";
    video.src = `${base}/${side}/video`;
    video.load();
  }
  ui.goalFigure.hidden = c.conditioning !== "goal";
  if (c.conditioning === "goal") ui.goalImage.src = `${base}/A/goal.jpg`;
  else ui.goalImage.removeAttribute("src");
  ui.videoStatus.textContent = "loading the videos";
  for (const side of kSides) setScore(side, 50);
  for (const radio of ui.verdictForm.querySelectorAll<HTMLInputElement>("input[name=preference]")) radio.checked = false;
  ui.note.value = "";
  ui.verdictError.hidden = true;
  ui.verdictStatus.textContent = "";
}

function refreshVideoStatus(): void {
  const loaded = kSides.filter((s) => ui.videos[s].dataset["loaded"] === "true");
  const broken = kSides.filter((s) => ui.videos[s].dataset["loaded"] === "error");
  if (broken.length) {
    ui.videoStatus.textContent = `video ${broken.join(" and ")} did not load`;
  } else if (loaded.length === 2) {
    ui.videoStatus.textContent =
      `A ${fmtDuration(ui.videos.A.duration)}, B ${fmtDuration(ui.videos.B.duration)}; ` +
      "both from the same start";
  } else {
    ui.videoStatus.textContent = "loading the videos";
  }
}

function setScore(side: Side, value: number): void {
  const v = Math.max(0, Math.min(100, Math.round(value)));
  ui.ranges[side].value = String(v);
  ui.scores[side].value = String(v);
}

function scoreOf(side: Side): number | null {
  const text = ui.scores[side].value.trim();
  if (!/^\d+$/.test(text)) return null;
  const v = Number(text);
  return v >= 0 && v <= 100 ? v : null;
}

async function submitVerdict(): Promise<void> {
  const id = state.current;
  if (!id) return;
  const a = scoreOf("A");
  const b = scoreOf("B");
  const preference = ui.verdictForm.querySelector<HTMLInputElement>("input[name=preference]:checked")?.value;
  const problem =
    a === null || b === null
      ? `Score ${a === null ? "A" : "B"}: a whole number from 0 to 100.`
      : !preference
        ? "Which did better: choose A, B or tie."
        : null;
  ui.verdictError.hidden = problem === null;
  ui.verdictError.textContent = problem ?? "";
  if (problem !== null || a === null || b === null || !preference) return;
  if (!ui.token.hidden) identity.token = ui.token.value;
  const verdict: VerdictRequest = {
    score_a: a,
    score_b: b,
    preference: preference as Preference,
    note: ui.note.value,
    evaluator: ui.name.value.trim(),
  };
  ui.verdictSubmit.disabled = true;
  ui.verdictStatus.textContent = "saving";
  try {
    const sentAt = performance.now();
    const judged = await postJson<Comparison>(`/api/arena/${encodeURIComponent(id)}/verdict`, verdict);
    if (fresh(judged, sentAt)) upsert(judged);
    ui.verdictStatus.textContent = "";
    ui.reveal.focus();
  } catch (e) {
    ui.verdictStatus.textContent = "";
    ui.verdictError.hidden = false;
    ui.verdictError.textContent = `The verdict was not stored: ${errorText(e)}`;
  } finally {
    ui.verdictSubmit.disabled = false;
  }
}

function renderReveal(c: Comparison): void {
  const v = c.verdict;
  const preferred = v ? (v.preference === "tie" ? "a tie" : `${v.preference} (${c.assignment?.[v.preference] ?? "?"})`) : "?";
  ui.revealVerdict.textContent = v
    ? `${v.evaluator || "Someone"} judged ${preferred}, scores A ${v.score_a} and B ${v.score_b}` +
      `${v.note ? `: \u201C${v.note}\u201D` : ""} (${fmtTime(v.judged_at)}).`
    : "";
  ui.revealBody.replaceChildren(
    ...kSides.map((side) => {
      const outcome = c.automatic[side];
      const episode = c.episodes?.[side];
      return el(
        "tr",
        { "data-testid": "reveal-row", "data-side": side, "data-policy": c.assignment?.[side] ?? "" },
        el("th", { scope: "row", class: "side-name" }, side),
        el("td", { "data-testid": "reveal-policy" }, el("strong", {}, c.assignment?.[side] ?? "?")),
        el("td", { class: "num" }, v ? String(side === "A" ? v.score_a : v.score_b) : "\u2014"),
        el(
          "td",
          { class: outcome?.success ? "yes" : "no", "data-testid": "reveal-success" },
          outcome ? (outcome.error ? `error: ${outcome.error}` : outcome.success ? "success" : "no success") : "\u2014",
        ),
        el("td", { class: "num" }, outcome ? fmtPercent(outcome.partial) : "\u2014"),
        el("td", { class: "num" }, outcome ? String(outcome.steps) : "\u2014"),
        el("td", {}, episode ? el("a", { href: `episodes.html#${encodeURIComponent(episode)}` }, "open") : "\u2014"),
      );
    }),
  );
}

// --- the list ------------------------------------------------------------------------------

function preferredText(c: Comparison): string {
  if (!c.verdict) return "\u2014";
  return c.verdict.preference === "tie" ? "tie" : c.verdict.preference;
}

function renderPast(): void {
  const list = [...state.comparisons.values()].sort((a, b) => (a.id < b.id ? 1 : -1));
  const hide = blind();
  ui.pastBlind.hidden = !hide || !list.some((c) => c.assignment);
  ui.pastEmpty.hidden = list.length > 0;
  ui.pastBody.replaceChildren(
    ...list.map((c) => {
      const openButton = el(
        "button",
        { type: "button", class: "link", "data-testid": "open-comparison", "aria-label": `Open comparison ${c.id}` },
        c.id,
      );
      openButton.addEventListener("click", () => {
        open(c.id);
        ui.panel.scrollIntoView({ block: "nearest" });
      });
      const policies = !c.assignment ? (c.state === "failed" ? "\u2014" : "hidden until judged")
        : hide ? "hidden while you judge" : `${c.assignment.A} \u00B7 ${c.assignment.B}`;
      return el(
        "tr",
        {
          "data-testid": "past-row",
          "data-id": c.id,
          "data-state": c.state,
          class: c.id === state.current ? "selected" : "",
          "aria-current": c.id === state.current ? "true" : undefined,
        },
        el("td", {}, openButton),
        el("td", {}, fmtTime(c.created_at)),
        el("td", {}, `${c.scene} / ${c.task}`),
        el("td", { title: c.instruction ? `\u201C${c.instruction}\u201D` : undefined }, c.conditioning),
        el("td", {}, el("span", { class: `job-state state-${c.state}` }, c.state)),
        el("td", {}, c.verdict?.evaluator || c.evaluator || "\u2014"),
        el("td", { class: "num" }, c.verdict ? String(c.verdict.score_a) : "\u2014"),
        el("td", { class: "num" }, c.verdict ? String(c.verdict.score_b) : "\u2014"),
        el("td", {}, preferredText(c)),
        el("td", { class: c.assignment && !hide ? "" : "hint" }, policies),
      );
    }),
  );
  const running = list.find((c) => c.state === "running");
  const waiting = list.filter((c) => c.state === "ready").length;
  ui.status.textContent =
    (running ? `${running.id} running` : "none running") + (waiting ? ` \u00B7 ${waiting} awaiting a verdict` : "");
}

function upsert(c: Comparison): void {
  const before = state.comparisons.get(c.id);
  state.comparisons.set(c.id, c);
  if (c.id === state.current) {
    if (before?.state === "running" && c.state === "ready") ui.startStatus.textContent = `${c.id} is ready to judge`;
    if (c.state === "judged" || c.state === "failed") ui.startStatus.textContent = "";
    renderCurrent();
  }
  renderPast();
}

async function loadComparisons(): Promise<void> {
  try {
    const sentAt = performance.now();
    const list = await getJson<ComparisonList>("/api/arena");
    for (const c of list.comparisons) if (fresh(c, sentAt)) state.comparisons.set(c.id, c);
    renderCurrent();
    renderPast();
  } catch (e) {
    log.error(errorText(e));
  }
}

// the running comparison's time so far
function tick(): void {
  const c = state.current ? state.comparisons.get(state.current) : undefined;
  if (!c || c.state !== "running") return;
  const elapsed = (Date.now() - new Date(c.created_at).getTime()) / 1000;
  ui.runningText.textContent = `running A, then B, from seed ${c.seed} \u00B7 ${fmtDuration(elapsed)} so far`;
}

// --- wiring --------------------------------------------------------------------------------

ui.form.addEventListener("submit", (e) => {
  e.preventDefault();
  void startComparison();
});
ui.scene.addEventListener("change", () => void loadTasks());
ui.task.addEventListener("change", () => fillInstruction());
for (const radio of [ui.language, ui.goal]) radio.addEventListener("change", () => refreshEligible());
ui.verdictForm.addEventListener("submit", (e) => {
  e.preventDefault();
  void submitVerdict();
});
for (const side of kSides) {
  ui.ranges[side].addEventListener("input", () => setScore(side, Number(ui.ranges[side].value)));
  ui.scores[side].addEventListener("input", () => {
    const v = scoreOf(side);
    if (v !== null) ui.ranges[side].value = String(v);
  });
  ui.scores[side].addEventListener("change", () => {
    const v = Number(ui.scores[side].value);
    if (Number.isFinite(v) && ui.scores[side].value.trim() !== "") setScore(side, v);
  });
  const video = ui.videos[side];
  video.addEventListener("loadedmetadata", () => {
    video.dataset["loaded"] = "true";
    refreshVideoStatus();
  });
  video.addEventListener("error", () => {
    if (!video.getAttribute("src")) return;
    video.dataset["loaded"] = "error";
    refreshVideoStatus();
  });
}
ui.playBoth.addEventListener("click", () => {
  for (const side of kSides) {
    ui.videos[side].currentTime = 0;
    void ui.videos[side].play().catch(() => {});
  }
});
ui.name.value = identity.name;
ui.token.value = identity.token;
window.addEventListener("hashchange", () => {
  const id = decodeURIComponent(location.hash.slice(1));
  if (id && id !== state.current && state.comparisons.has(id)) open(id);
});
window.addEventListener("unhandledrejection", (e) => {
  log.error(e.reason instanceof Error ? e.reason.message : String(e.reason));
});

const events = new StationEvents(byId("connection"));
events.onEvent = (event) => {
  if (event.type !== "arena") return;
  state.eventAt.set(event.comparison.id, performance.now());
  upsert(event.comparison);
};
events.onOpen = () => void loadComparisons();

async function main(): Promise<void> {
  tokenRequired()
    .then((required) => {
      for (const node of ui.form.querySelectorAll<HTMLElement>(".token-row")) node.hidden = !required;
    })
    .catch((e: unknown) => log.error(errorText(e)));
  await Promise.all([loadScenes(), loadPolicies(), loadComparisons()]);
  // the comparison the address names, else the newest that awaits its episodes or a verdict
  const asked = decodeURIComponent(location.hash.slice(1));
  const pending = [...state.comparisons.values()]
    .sort((a, b) => (a.id < b.id ? 1 : -1))
    .find((c) => c.state === "running" || c.state === "ready");
  open(state.comparisons.has(asked) ? asked : (pending?.id ?? null));
  events.start();
  window.setInterval(tick, 1000);
  // without the WebSocket, a running comparison is asked after every few seconds
  window.setInterval(() => {
    const c = state.current ? state.comparisons.get(state.current) : undefined;
    if (!events.connected && c?.state === "running") {
      const sentAt = performance.now();
      getJson<Comparison>(`/api/arena/${encodeURIComponent(c.id)}`)
        .then((latest) => {
          if (fresh(latest, sentAt)) upsert(latest);
        })
        .catch((e: unknown) => log.error(errorText(e)));
    }
  }, 2500);
}
void main();
