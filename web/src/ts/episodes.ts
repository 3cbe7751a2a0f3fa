// The episodes page: the filtered table of recorded episodes, per-episode replay with the
// recorded action, proprio and sub-goals of each step, human scoring, success charts, and the
// suite view of evaluation runs (suites.ts), whose counts filter the table to their episodes.

import {
  type ChainedPlan,
  type EpisodeDetail,
  type EpisodeList,
  type EpisodeStart,
  type EpisodeSummary,
  type Health,
  type HumanScore,
  type Scene,
  type ScoreLabel,
  type Stat,
  type StoredScore,
  type Task,
  getJson,
  adoptTokenFromUrl,
  identity,
  planAt,
  postJson,
  query,
  storeOpenedNotice,
} from "./api.js";
import { renderStats } from "./charts.js";
import { EventLog, byId, el, fillSelect, fmt, fmtPercent, fmtTime, showNotice } from "./dom.js";
import { Replay } from "./replay.js";
import { type CellEpisodes, SuiteView, listCellEpisodes } from "./suites.js";

adoptTokenFromUrl();

const log = new EventLog(byId("log"), byId("error-banner"));

const ui = {
  listStatus: byId("list-status"),
  filters: byId<HTMLFormElement>("filters"),
  scene: byId<HTMLSelectElement>("f-scene"),
  task: byId<HTMLSelectElement>("f-task"),
  driver: byId<HTMLSelectElement>("f-driver"),
  kind: byId<HTMLSelectElement>("f-kind"),
  success: byId<HTMLSelectElement>("f-success"),
  human: byId<HTMLSelectElement>("f-human"),
  instructionFilter: byId<HTMLInputElement>("f-instruction"),
  suiteRun: byId<HTMLSelectElement>("f-suite-run"),
  cellFilter: byId("cell-filter"),
  cellFilterLabel: byId("cell-filter-label"),
  cellFilterCount: byId("cell-filter-count"),
  cellFilterClear: byId<HTMLButtonElement>("cell-filter-clear"),
  tablePanel: byId("table-panel"),
  body: byId<HTMLTableSectionElement>("episodes-body"),
  empty: byId("episodes-empty"),
  charts: byId("charts"),
  detailEmpty: byId("detail-empty"),
  detailBody: byId("detail-body"),
  task_: byId("d-task"),
  instruction: byId("d-instruction"),
  meta: byId("d-meta"),
  error: byId("d-error"),
  videoLink: byId<HTMLAnchorElement>("video-link"),
  goalLink: byId<HTMLAnchorElement>("goal-link"),
  stepIndex: byId("step-index"),
  stepVectors: byId<HTMLTableSectionElement>("step-vectors"),
  stepReward: byId("step-reward"),
  stepWall: byId("step-wall"),
  stepChecklist: byId("step-checklist"),
  stepPlanBox: byId("step-plan-box"),
  stepPlan: byId("step-plan"),
  autoScore: byId("auto-score"),
  humanScores: byId("human-scores"),
  scoreForm: byId<HTMLFormElement>("score-form"),
  scoreNote: byId<HTMLTextAreaElement>("score-note"),
  scorer: byId<HTMLInputElement>("scorer"),
  scoreStatus: byId("score-status"),
  saveScore: byId<HTMLButtonElement>("save-score"),
};

const replay = new Replay({
  frames: byId("replay-frames"),
  scrubber: byId<HTMLInputElement>("scrubber"),
  play: byId<HTMLButtonElement>("play"),
  stepBack: byId<HTMLButtonElement>("step-back"),
  stepForward: byId<HTMLButtonElement>("step-forward"),
  speed: byId<HTMLSelectElement>("speed"),
  label: byId("frame-label"),
  recorded: byId<HTMLInputElement>("recorded-frames"),
  source: byId("replay-source"),
});
replay.onError = (message) => log.error(message);
replay.onStep = (index) => renderStep(index);

const suites = new SuiteView();
suites.onError = (message) => log.error(message);
suites.onWarn = (message) => log.add("warn", message);

const state = {
  episodes: [] as EpisodeSummary[],
  selected: null as EpisodeDetail | null,
  loadingId: "",
  /** A count of the suite view the table shows the episodes of, instead of the filters'. */
  cell: null as CellEpisodes | null,
  // a later list request wins over one still in flight
  listSeq: 0,
};

// --- filters and table ---------------------------------------------------------------------

async function loadFilterOptions(): Promise<void> {
  try {
    const scenes = await getJson<Scene[]>("/api/scenes");
    fillSelect(ui.scene, [{ value: "", label: "any" }, ...scenes.map((s) => ({ value: s.name, label: s.name }))]);
  } catch (e) {
    log.error((e as Error).message);
  }
  await loadTaskOptions();
}

async function loadTaskOptions(): Promise<void> {
  try {
    const tasks = await getJson<Task[]>(`/api/tasks${query({ scene: ui.scene.value })}`);
    const ids = [...new Set(tasks.map((t) => t.id))].sort();
    fillSelect(ui.task, [{ value: "", label: "any" }, ...ids.map((id) => ({ value: id, label: id }))]);
  } catch (e) {
    log.error((e as Error).message);
  }
}

function filterQuery(): string {
  return query({
    scene: ui.scene.value,
    task: ui.task.value,
    driver: ui.driver.value,
    kind: ui.kind.value,
    success: ui.success.value,
    human: ui.human.value,
    suite_run: ui.suiteRun.value,
    instruction: ui.instructionFilter.value.trim(),
  });
}

function plural(n: number, what: string): string {
  return `${n} ${what}${n === 1 ? "" : "s"}`;
}

async function loadEpisodes(): Promise<void> {
  const seq = ++state.listSeq;
  ui.listStatus.textContent = "loading";
  try {
    const cell = state.cell;
    if (cell) {
      const episodes = await listCellEpisodes(cell);
      if (seq !== state.listSeq) return;
      state.episodes = episodes;
      renderTable();
      const missing = cell.ids.length - episodes.length;
      ui.cellFilterCount.textContent = ` \u00B7 ${cell.run}, ${plural(episodes.length, "episode")}` +
        (missing > 0 ? ` (${missing} of its ${cell.ids.length} not in the store)` : "");
      ui.listStatus.textContent = `${plural(episodes.length, "episode")} of ${cell.label}`;
      return;
    }
    const list = await getJson<EpisodeList>(`/api/episodes${filterQuery()}`);
    if (seq !== state.listSeq) return;
    state.episodes = list.episodes;
    renderTable();
    ui.listStatus.textContent = plural(list.count, "episode") +
      (list.episodes.length < list.count ? `, ${list.episodes.length} shown` : "");
  } catch (e) {
    if (seq !== state.listSeq) return;
    ui.listStatus.textContent = "episodes unavailable";
    log.error((e as Error).message);
  }
}

/** Narrows the table to a count's episodes (instead of the filters), or null: to the filters. */
function setCell(cell: CellEpisodes | null): void {
  state.cell = cell;
  suites.setActive(cell?.key ?? null);
  ui.cellFilter.hidden = !cell;
  ui.cellFilter.dataset["key"] = cell?.key ?? "";
  ui.cellFilterLabel.textContent = cell?.label ?? "";
  ui.cellFilterCount.textContent = "";
}

/** setCell, then the list; a count's list is scrolled into view. */
async function showCell(cell: CellEpisodes | null): Promise<void> {
  setCell(cell);
  await loadEpisodes();
  if (cell && state.cell === cell) ui.tablePanel.scrollIntoView({ block: "nearest" });
}

/** The runs; `prefer` (a run id) is shown in the suite view and picked in the Run filter. */
async function loadSuites(prefer?: string): Promise<void> {
  const runs = await suites.load(prefer);
  const offered = runs.some((r) => r.run_id === prefer);
  fillSelect(
    ui.suiteRun,
    [{ value: "", label: "any" }, ...runs.map((r) => ({ value: r.run_id, label: r.run_id }))],
    offered ? prefer : undefined,
  );
  const label = ui.suiteRun.closest("label");
  if (label) label.hidden = runs.length === 0 && ui.suiteRun.value === "";
  if (prefer && !offered) log.add("warn", `no readable evaluation run '${prefer}' in this store (yet)`);
}

function humanText(human: HumanScore | null): string {
  return human ? human.label : "\u2014";
}

/** False only for an episode the server says is unscored; a summary without the field is scored. */
function isScored(ep: EpisodeSummary): boolean {
  return ep.scored !== false;
}

const kUnscoredTitle = "run from a sentence that is no task's instruction: no automatic score";

const kConditioningTitles: Record<string, string> = {
  language: "the policy read the instruction",
  goal: "the policy was given a goal image",
};

function renderTable(): void {
  const rows = state.episodes.map((ep) => {
    const selected = state.selected?.id === ep.id;
    const open = el(
      "button",
      { type: "button", class: "link", "data-testid": "open-episode", "aria-label": `Open episode ${ep.id}: ${ep.task}, ${fmtTime(ep.started_at)}` },
      fmtTime(ep.started_at),
    );
    open.addEventListener("click", () => void select(ep.id));
    const row = el(
      "tr",
      {
        "data-testid": "episode-row",
        "data-id": ep.id,
        "data-task": ep.task,
        "data-success": String(ep.success),
        "data-scored": String(isScored(ep)),
        class: selected ? "selected" : "",
        "aria-selected": String(selected),
      },
      el("td", {}, open),
      el("td", { title: `simulated by ${ep.physics === "bullet" ? "Bullet" : "MuJoCo"}` },
        ep.physics === "bullet" ? `${ep.scene} (Bullet)` : ep.scene),
      el("td", {}, ep.task),
      el("td", { "data-testid": "instruction-cell", class: "instruction-cell", title: ep.instruction },
        el("span", { class: "ellipsis" }, ep.instruction)),
      el("td", {}, ep.driver),
      el("td", {
        "data-testid": "conditioning-cell",
        title: ep.conditioning ? kConditioningTitles[ep.conditioning] : "teleop and the expert read no conditioning",
      }, ep.conditioning ?? "\u2014"),
      el("td", { title: ep.suite_run ? `evaluation run ${ep.suite_run}` : undefined }, ep.kind),
      el("td", { class: "num" }, String(ep.steps)),
      isScored(ep)
        ? el("td", { "data-testid": "success-cell", class: ep.success ? "yes" : "no" }, ep.error ? "error" : ep.success ? "yes" : "no")
        : el("td", { "data-testid": "success-cell", class: "unscored", title: kUnscoredTitle }, ep.error ? "error" : "unscored"),
      isScored(ep)
        ? el("td", { "data-testid": "partial-cell", class: "num" }, fmtPercent(ep.partial))
        : el("td", { "data-testid": "partial-cell", class: "num unscored", title: kUnscoredTitle }, "unscored"),
      el("td", { "data-testid": "human-cell", class: ep.human ? `human-${ep.human.label}` : "" }, humanText(ep.human)),
    );
    row.addEventListener("click", (e) => {
      if (!(e.target as HTMLElement).closest("button")) void select(ep.id);
    });
    return row;
  });
  ui.body.replaceChildren(...rows);
  ui.empty.hidden = rows.length > 0;
}

async function loadStats(): Promise<void> {
  try {
    renderStats(ui.charts, await getJson<Stat[]>("/api/stats"));
  } catch (e) {
    log.error((e as Error).message);
  }
}

// --- detail: replay, step data, scores -----------------------------------------------------

async function select(id: string): Promise<void> {
  state.loadingId = id;
  try {
    const episode = await getJson<EpisodeDetail>(`/api/episodes/${encodeURIComponent(id)}`);
    if (state.loadingId !== id) return;
    state.selected = episode;
    if (location.hash.slice(1) !== encodeURIComponent(id)) {
      history.replaceState(null, "", `#${encodeURIComponent(id)}`);
    }
    renderDetail(episode);
    for (const row of ui.body.querySelectorAll<HTMLTableRowElement>("tr")) {
      const on = row.dataset["id"] === id;
      row.classList.toggle("selected", on);
      row.setAttribute("aria-selected", String(on));
    }
  } catch (e) {
    log.error((e as Error).message);
  }
}

// " · staged: put_sushi_on_plate (by the expert) · arm started away · noise 0.01 m", or ""
function startText(start: EpisodeStart): string {
  const parts: string[] = [];
  if (start.staged_tasks.length > 0) {
    parts.push(`staged: ${start.staged_tasks.join(", ")}${start.staged_by_expert ? " (by the expert)" : ""}`);
  }
  if (start.random_placement) parts.push("random placement");
  if (start.arm_started_away) parts.push("arm started away");
  if (start.action_noise_m > 0) parts.push(`noise ${start.action_noise_m} m`);
  return parts.map((p) => ` · ${p}`).join("");
}

function renderDetail(ep: EpisodeDetail): void {
  ui.detailEmpty.hidden = true;
  ui.detailBody.hidden = false;
  ui.detailBody.dataset["id"] = ep.id;
  ui.task_.textContent = `${ep.scene} / ${ep.task}`;
  ui.instruction.textContent = `\u201C${ep.instruction}\u201D`;
  ui.meta.textContent =
    `${ep.id} · ${ep.driver}${ep.conditioning ? ` (${ep.conditioning})` : ""} ${ep.kind}` +
    `${ep.suite_run ? ` of run ${ep.suite_run}` : ""} · seed ${ep.seed} · ` +
    `${fmtTime(ep.started_at)} · ${ep.steps} steps in ${fmt(ep.wall_s, 1)} s` +
    startText(ep.start);
  ui.error.hidden = !ep.error;
  ui.error.textContent = ep.error ? `error: ${ep.error}` : "";
  const base = `/api/episodes/${encodeURIComponent(ep.id)}`;
  ui.videoLink.href = `${base}/video`;
  ui.goalLink.hidden = !ep.has_goal_image;
  ui.goalLink.href = `${base}/goal.jpg`;
  const recorded = ep.recorded_score
    ? ` (rescored; recorded by v${ep.recorded_score.predicate_version}: ` +
      `${ep.recorded_score.success ? "success" : "no success"}, partial ${fmtPercent(ep.recorded_score.partial)})`
    : "";
  ui.autoScore.textContent = isScored(ep)
    ? `${ep.success ? "success" : "no success"}, partial ${fmtPercent(ep.partial)}` +
      ` · predicates v${ep.predicate_version}${recorded}`
    : `unscored: the instruction is no task's, so no success predicate applies${recorded}`;
  ui.autoScore.dataset["success"] = String(ep.success);
  ui.autoScore.dataset["scored"] = String(isScored(ep));
  renderHumanScores(ep.human_scores ?? []);
  ui.scoreStatus.textContent = "";
  ui.scoreNote.value = "";
  for (const radio of ui.scoreForm.querySelectorAll<HTMLInputElement>('input[name="label"]')) {
    radio.checked = false;
  }
  replay.load(ep);
}

function renderHumanScores(scores: HumanScore[]): void {
  ui.humanScores.replaceChildren(
    ...scores.map((s) =>
      el(
        "li",
        { "data-testid": "human-score", "data-label": s.label },
        el("strong", { class: `human-${s.label}` }, s.label),
        ` by ${s.scorer || "anonymous"} at ${fmtTime(s.scored_at)}`,
        s.note ? el("span", { class: "note" }, `: ${s.note}`) : null,
      ),
    ),
  );
  if (scores.length === 0) ui.humanScores.append(el("li", { class: "hint" }, "no human score yet"));
}

const kAxes = ["x", "y", "z", "roll", "pitch", "yaw", "gripper"];

/** The step's action and proprio side by side, one row per axis. */
function renderVectors(action: readonly number[] | undefined, proprio: readonly number[] | undefined): void {
  const cell = (kind: string, values: readonly number[] | undefined, i: number) =>
    el("td", { class: "num", "data-kind": kind }, values ? fmt(values[i], 3) : "\u2014");
  ui.stepVectors.replaceChildren(
    ...kAxes.map((axis, i) =>
      el("tr", {}, el("th", { scope: "row" }, axis), cell("action", action, i), cell("proprio", proprio, i)),
    ),
  );
}

function renderStep(index: number): void {
  const ep = state.selected;
  if (!ep) return;
  ui.stepIndex.textContent = `${index} / ${ep.steps}`;
  // frame i shows the state before action i; the last frame has no action
  renderVectors(ep.actions[index], ep.proprio[index]);
  ui.stepReward.textContent = index < ep.rewards.length ? fmt(ep.rewards[index], 2) : "\u2014";
  ui.stepWall.textContent = index < ep.step_wall_s.length ? `${fmt((ep.step_wall_s[index] ?? 0) * 1000, 0)} ms` : "\u2014";
  const met = ep.sub_goals_met[index] ?? [];
  ui.stepChecklist.replaceChildren(
    ...ep.sub_goals.map((g, k) => {
      const on = (met[k] ?? 0) > 0;
      return el(
        "li",
        { "data-met": String(on), class: on ? "met" : "unmet" },
        el("span", { class: "mark", "aria-hidden": "true" }, on ? "\u2713" : "\u25CB"),
        el("span", { class: "visually-hidden" }, on ? "met: " : "not met: "),
        g.description,
      );
    }),
  );
  renderPlanAt(ep.plan ?? null, index);
}

const kSwitchedBecause: Record<string, string> = {
  start: "from the start",
  done: "after its predecessor was done",
  "step limit": "after its predecessor ran out of steps",
  reached: "after the last waypoint was reached",
  replanned: "replanned",
  straight: "straight for the goal",
};

/** The clause or waypoint a plan was acting on at frame `index`, since when and why. */
function renderPlanAt(plan: ChainedPlan | null, index: number): void {
  ui.stepPlanBox.hidden = !plan;
  if (!plan) return;
  const at = planAt(plan, index);
  ui.stepPlan.dataset["current"] = at && at.clause >= 0 ? at.text : "";
  if (!at) {
    ui.stepPlan.textContent = "not begun";
  } else if (at.clause < 0) {
    ui.stepPlan.textContent = `nothing left, since step ${at.step} (${at.left}: ${at.reason})`;
  } else {
    const what = plan.kind === "clauses" ? `\u201C${at.text}\u201D` : at.text;
    ui.stepPlan.textContent = `${what}, since step ${at.step} (${kSwitchedBecause[at.reason] ?? at.reason})`;
  }
}

async function saveScore(): Promise<void> {
  const ep = state.selected;
  if (!ep) return;
  const label = ui.scoreForm.querySelector<HTMLInputElement>('input[name="label"]:checked')?.value as
    | ScoreLabel
    | undefined;
  if (!label) {
    ui.scoreStatus.textContent = "choose success, partial or fail";
    log.error("score: choose success, partial or fail");
    return;
  }
  const scorer = ui.scorer.value.trim();
  identity.name = scorer;
  ui.saveScore.disabled = true;
  ui.scoreStatus.textContent = "saving";
  try {
    const stored = await postJson<StoredScore>(`/api/episodes/${encodeURIComponent(ep.id)}/scores`, {
      label,
      note: ui.scoreNote.value,
      scorer,
    });
    ui.scoreStatus.textContent = `saved: ${stored.label}`;
    log.add("ok", `scored ${ep.id}: ${stored.label}`);
    const scores = [...(ep.human_scores ?? []), stored];
    ep.human_scores = scores;
    ep.human = stored;
    renderHumanScores(scores);
    const summary = state.episodes.find((e) => e.id === ep.id);
    if (summary) summary.human = stored;
    renderTable();
    void loadStats();
  } catch (e) {
    ui.scoreStatus.textContent = "not saved";
    log.error((e as Error).message);
  } finally {
    ui.saveScore.disabled = false;
  }
}

// --- wiring --------------------------------------------------------------------------------

// Refresh keeps a count's filter; changing a filter goes back to the filters
ui.filters.addEventListener("submit", (e) => {
  e.preventDefault();
  void loadEpisodes();
  void loadSuites();
});
for (const select_ of [ui.task, ui.driver, ui.kind, ui.success, ui.human, ui.suiteRun]) {
  select_.addEventListener("change", () => void showCell(null));
}
// the instruction filter lists again once typing pauses (Enter refreshes at once)
let instructionTimer = 0;
ui.instructionFilter.addEventListener("input", () => {
  window.clearTimeout(instructionTimer);
  instructionTimer = window.setTimeout(() => void showCell(null), 300);
});
ui.scene.addEventListener("change", () => {
  setCell(null);
  void loadTaskOptions().then(loadEpisodes);
});
suites.onCell = (cell) => void showCell(cell);
ui.cellFilterClear.addEventListener("click", () => {
  // the chip goes away: focus goes to the table it narrowed
  byId("episodes-table").focus();
  void showCell(null);
});
ui.scoreForm.addEventListener("submit", (e) => {
  e.preventDefault();
  void saveScore();
});
ui.scorer.value = identity.name;
window.addEventListener("hashchange", () => {
  const id = decodeURIComponent(location.hash.slice(1));
  if (id && id !== state.selected?.id) void select(id);
});
// arrow keys step the replay when focus is on the frames or the transport, not in a field
byId("replay-frames").tabIndex = 0;
byId("replay-frames").addEventListener("keydown", (e) => {
  if (e.key === "ArrowLeft") replay.show(replay.current - 1);
  else if (e.key === "ArrowRight") replay.show(replay.current + 1);
  else if (e.key === " ") replay.toggle();
  else return;
  e.preventDefault();
});
window.addEventListener("unhandledrejection", (e) => {
  log.error(e.reason instanceof Error ? e.reason.message : String(e.reason));
});

// what opening the store found (unreadable files, a rebuilt index), in a banner
async function loadStoreNotice(): Promise<void> {
  try {
    const health = await getJson<Health>("/api/health");
    showNotice(byId("store-banner"), storeOpenedNotice(health.store_opened));
  } catch (e) {
    log.error((e as Error).message);
  }
}

async function main(): Promise<void> {
  void loadStoreNotice();
  // `?run=ID` (the Evaluate page's link to a job's results): that run's table, and its episodes
  const run = new URLSearchParams(location.search).get("run");
  if (run) {
    await loadSuites(run);
    byId("suites").scrollIntoView({ block: "start" });
  } else {
    void loadSuites();
  }
  await loadFilterOptions();
  await loadEpisodes();
  void loadStats();
  const id = decodeURIComponent(location.hash.slice(1));
  if (id) await select(id);
}
void main();
