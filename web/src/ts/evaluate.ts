// The Evaluate page: a form that queues a `station eval` job (a suite, or tasks of a scene; the
// policies, seeds, conditioning, instructions and physics), and the queue, whose rows follow each
// job's progress live from the WebSocket's `job` events: a progress bar, successes so far, the
// time left, Cancel and Retry, a failed job's error, and a completed job's results in the Episodes
// page's suite view (`episodes.html?run=ID`).

import {
  type ConnectionTest,
  scenesWithTasks,
  type Conditioning,
  type JobList,
  type JobRecord,
  type JobRequest,
  type PolicyInfo,
  type Task,
  adoptTokenFromUrl,
  deleteJson,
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

const log = new EventLog(byId("log"), byId("error-banner"));

const ui = {
  queueStatus: byId("queue-status"),
  form: byId<HTMLFormElement>("job-form"),
  kindTasks: byId<HTMLInputElement>("suite-kind-tasks"),
  kindNamed: byId<HTMLInputElement>("suite-kind-named"),
  tasksBox: byId("suite-tasks-box"),
  namedBox: byId("suite-named-box"),
  scene: byId<HTMLSelectElement>("job-scene"),
  tasks: byId("job-tasks"),
  tasksAll: byId<HTMLButtonElement>("tasks-all"),
  tasksNone: byId<HTMLButtonElement>("tasks-none"),
  suite: byId<HTMLSelectElement>("job-suite"),
  suiteAbout: byId("suite-about"),
  policies: byId("job-policies"),
  policiesNone: byId("policies-none"),
  remotes: byId("job-remotes"),
  remoteProtocol: byId<HTMLSelectElement>("remote-protocol"),
  remoteUrl: byId<HTMLInputElement>("remote-url"),
  remoteName: byId<HTMLInputElement>("remote-name"),
  remoteTest: byId<HTMLButtonElement>("remote-test"),
  remoteResult: byId("remote-result"),
  seedFirst: byId<HTMLInputElement>("seed-first"),
  seedLast: byId<HTMLInputElement>("seed-last"),
  seedCount: byId("seed-count"),
  ownBox: byId("own-instructions-box"),
  own: byId<HTMLTextAreaElement>("own-instructions"),
  physics: byId<HTMLSelectElement>("job-physics"),
  name: byId<HTMLInputElement>("job-name"),
  token: byId<HTMLInputElement>("job-token"),
  summary: byId("job-summary"),
  error: byId("job-error"),
  submit: byId<HTMLButtonElement>("job-submit"),
  status: byId("job-status"),
  table: byId<HTMLTableElement>("jobs-table"),
  empty: byId("jobs-empty"),
};

const kSuiteAbout: Record<string, string> = {
  compositional:
    "the paper's table: set A's three one-step tasks of the drawer scene and the compositional tasks " +
    "of sets B, C and D, scene by scene",
  "one-step": "set A alone: the drawer scene's three one-step tasks",
  training: "every single-step task of every scene",
};

const state = {
  policies: [] as PolicyInfo[],
  tasks: [] as Task[],
  jobs: new Map<string, JobRecord>(),
  /** When each job's record arrived (ms): its time left counts down from there. */
  receivedAt: new Map<string, number>(),
  /** Jobs whose Cancel or Retry is under way. */
  acting: new Set<string>(),
  /** When the WebSocket last brought each job's record (performance.now() ms). */
  eventAt: new Map<string, number>(),
};

/**
 * Shows a record a request answered with, unless the WebSocket brought one of the job since the
 * request went out: that one is as new or newer (every change of a job is an event, so the
 * latest always comes that way), and the answer may have been overtaken on its way.
 */
function upsertAnswer(job: JobRecord, sentAt: number): void {
  const latest = state.jobs.get(job.id);
  // overtaken: the row is drawn again from the latest record (a busy button comes back)
  upsert(latest && (state.eventAt.get(job.id) ?? -Infinity) > sentAt ? latest : job);
}

// --- the form ------------------------------------------------------------------------------

function checkedValues(container: HTMLElement): string[] {
  return [...container.querySelectorAll<HTMLInputElement>("input[type=checkbox]:checked")].map((i) => i.value);
}

function radioValue(name: string): string {
  return document.querySelector<HTMLInputElement>(`input[name="${name}"]:checked`)?.value ?? "";
}

async function loadScenes(): Promise<void> {
  try {
    const { scenes, current } = await scenesWithTasks();
    fillSelect(ui.scene, scenes.map((s) => ({ value: s.name, label: `${s.name} (${s.tasks} tasks)` })), current);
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
  ui.tasks.replaceChildren(
    ...state.tasks.map((t) =>
      el(
        "label",
        { class: "task-check", title: t.instruction },
        el("input", { type: "checkbox", name: "task", value: t.id, "data-testid": "job-task" }),
        " ",
        el("span", { class: "task-id" }, t.id),
        " ",
        el("span", { class: "tag" }, `${t.set} \u00B7 \u201C${t.instruction}\u201D`),
      ),
    ),
  );
  if (state.tasks.length === 0) ui.tasks.append(el("p", { class: "hint" }, "This scene has no tasks."));
  refreshSummary();
}

async function loadPolicies(): Promise<void> {
  try {
    state.policies = await getJson<PolicyInfo[]>("/api/policies");
  } catch (e) {
    state.policies = [];
    log.error(errorText(e));
  }
  ui.policiesNone.hidden = state.policies.length > 0;
  ui.policies.replaceChildren(
    ...state.policies.map((p) =>
      el(
        "label",
        { class: "policy-check" },
        el("input", { type: "checkbox", name: "policy", value: p.id, "data-testid": "job-policy" }),
        " ",
        el("strong", {}, p.id),
        " ",
        el(
          "span",
          { class: "tag" },
          `${p.method} \u00B7 ${p.scene ? `scene ${p.scene}` : "any scene"} \u00B7 ${p.conditionings.join(" and ")}`,
        ),
      ),
    ),
  );
  refreshSummary();
}

/** The sentences of "my sentences", one `task: sentence` a line; throws naming a bad line. */
function ownInstructions(): { task: string; instruction: string }[] {
  const lines = ui.own.value.split("\n").map((l) => l.trim()).filter((l) => l !== "");
  if (lines.length === 0) throw new Error("Instructions: write at least one line as task: sentence.");
  return lines.map((line, i) => {
    const colon = line.indexOf(":");
    const task = colon > 0 ? line.slice(0, colon).trim() : "";
    const instruction = colon > 0 ? line.slice(colon + 1).trim() : "";
    if (!task || !instruction) {
      throw new Error(`Instructions, line ${i + 1} ('${line}'): write it as task: sentence.`);
    }
    return { task, instruction };
  });
}

function suiteText(): string {
  if (ui.kindNamed.checked) return ui.suite.value;
  return checkedValues(ui.tasks).map((t) => `${ui.scene.value}:${t}`).join(",");
}

/** Tests the remote policy the form names; one that answers joins the policies, checked. */
async function testRemote(): Promise<void> {
  const url = ui.remoteUrl.value.trim();
  const name = ui.remoteName.value.trim();
  if (!url) {
    ui.remoteResult.textContent = "Give the server's URL, e.g. ws://gpu:8000 or http://gpu:9000.";
    return;
  }
  const spec = `${ui.remoteProtocol.value}:${url}${name ? `,name=${name}` : ""}`;
  if (!ui.token.hidden && ui.token.value) identity.token = ui.token.value;
  ui.remoteTest.disabled = true;
  ui.remoteResult.textContent = `Testing ${spec} ...`;
  try {
    const result = await postJson<ConnectionTest>("/api/policies/test", { remote: spec });
    if (!result.ok) {
      ui.remoteResult.textContent = `No: ${result.error ?? "it did not answer"}`;
      return;
    }
    ui.remoteResult.textContent =
      `${result.name} answered a 7-D action in ${Math.round(result.latency_ms ?? 0)} ms; it is added above.`;
    if (!checkedValues(ui.remotes).includes(spec) &&
        !Array.from(ui.remotes.querySelectorAll<HTMLInputElement>("input")).some((i) => i.value === spec)) {
      ui.remotes.append(
        el(
          "label",
          { class: "policy-check" },
          el("input", { type: "checkbox", name: "remote", value: spec, checked: "", "data-testid": "job-remote" }),
          " ",
          el("strong", {}, result.name),
          " ",
          el("span", { class: "tag" }, `remote \u00B7 ${result.protocol ?? ""} \u00B7 ${Math.round(result.latency_ms ?? 0)} ms`),
        ),
      );
    }
    refreshSummary();
  } catch (e) {
    ui.remoteResult.textContent = `No: ${errorText(e)}`;
  } finally {
    ui.remoteTest.disabled = false;
  }
}

/** The request the form says, or an Error naming what to fix first. */
function formRequest(): JobRequest {
  const suite = suiteText();
  if (!suite) throw new Error("Suite: choose at least one task of the scene, or a named suite.");
  const policies = checkedValues(ui.policies);
  const remotes = checkedValues(ui.remotes);
  if (policies.length + remotes.length === 0) throw new Error("Policies: choose at least one.");
  const first = ui.seedFirst.value.trim();
  const last = ui.seedLast.value.trim();
  if (!first || !last) throw new Error("Seeds: give the first and the last.");
  const instructions = radioValue("job-instructions");
  return {
    suite,
    policies,
    remote_policies: remotes,
    seeds: `${first}-${last}`,
    conditioning: radioValue("job-conditioning") as Conditioning | "both",
    instructions: instructions === "own" ? ownInstructions() : (instructions as "task" | "paraphrases"),
    physics: ui.physics.value as "mujoco" | "bullet",
    submitted_by: ui.name.value.trim(),
  };
}

function seedCount(): number | null {
  const first = Number(ui.seedFirst.value);
  const last = Number(ui.seedLast.value);
  if (!Number.isInteger(first) || !Number.isInteger(last) || ui.seedFirst.value === "" || last < first) return null;
  return last - first + 1;
}

function plural(n: number, one: string, many = `${one}s`): string {
  return `${n} ${n === 1 ? one : many}`;
}

/** What the form will queue, in a line; the episodes where the page can count them. */
function refreshSummary(): void {
  const seeds = seedCount();
  ui.seedCount.textContent = seeds === null ? "" : plural(seeds, "seed");
  const conditioning = radioValue("job-conditioning");
  const conditionings = conditioning === "both" ? ["language", "goal"] : [conditioning];
  const chosen = state.policies.filter((p) => checkedValues(ui.policies).includes(p.id));
  const remotes = checkedValues(ui.remotes).length;
  const tasks = checkedValues(ui.tasks);
  let episodes: number | null = null;
  if (ui.kindTasks.checked && seeds !== null) {
    // each policy runs the tasks of its own scene, with the conditionings it takes
    episodes = chosen.reduce((sum, p) => {
      if (p.scene !== null && p.scene !== ui.scene.value) return sum;
      return sum + tasks.length * seeds * conditionings.filter((c) => p.conditionings.includes(c as Conditioning)).length;
    }, 0);
    // a remote policy runs every task; the station knows which conditionings its protocol takes
    if (remotes > 0) episodes = null;
  }
  const what = ui.kindNamed.checked ? `suite ${ui.suite.value}` : plural(tasks.length, `task`) + ` of ${ui.scene.value}`;
  ui.summary.textContent =
    `${what} \u00D7 ${seeds === null ? "?" : plural(seeds, "seed")} \u00B7 ${plural(chosen.length + remotes, "policy", "policies")} ` +
    `\u00B7 ${conditioning === "both" ? "language and goal" : conditioning}` +
    (episodes !== null ? ` \u2192 ${plural(episodes, "episode")}` : " \u2192 the station plans its episodes");
  ui.suiteAbout.textContent = kSuiteAbout[ui.suite.value] ?? "";
}

function refreshSuiteKind(): void {
  const named = ui.kindNamed.checked;
  for (const input of ui.tasksBox.querySelectorAll<HTMLInputElement | HTMLSelectElement | HTMLButtonElement>(
    "input, select, button",
  )) {
    input.disabled = named;
  }
  ui.suite.disabled = !named;
  ui.tasksBox.classList.toggle("off", named);
  ui.namedBox.classList.toggle("off", !named);
  refreshSummary();
}

// the field a server's refusal names ("'seeds': ...", "scene 'drawer': unknown task ...")
function fieldOf(message: string): string | null {
  const named = /^'(\w+)'/.exec(message);
  if (named?.[1]) return named[1];
  if (/unknown task|no such suite|several scenes|scene '/.test(message)) return "suite";
  if (/--policy|checkpoint|trained on scene|polic/.test(message)) return "policies";
  return null;
}

/** Shows what is wrong with the form (null: nothing), and marks the field `reason` names. */
function showFormError(message: string | null, reason = message): void {
  ui.error.hidden = message === null;
  ui.error.textContent = message ?? "";
  const field = reason === null ? null : fieldOf(reason);
  for (const node of ui.form.querySelectorAll<HTMLElement>("[data-field]")) {
    if (node.dataset["field"] === field) node.setAttribute("aria-invalid", "true");
    else node.removeAttribute("aria-invalid");
  }
}

async function submitJob(): Promise<void> {
  let request: JobRequest;
  try {
    request = formRequest();
  } catch (e) {
    showFormError((e as Error).message);
    return;
  }
  if (!ui.token.hidden) identity.token = ui.token.value;
  identity.name = ui.name.value.trim();
  showFormError(null);
  ui.submit.disabled = true;
  ui.status.textContent = "queueing";
  try {
    const sentAt = performance.now();
    const job = await postJson<JobRecord>("/api/jobs", request);
    upsertAnswer(job, sentAt);
    ui.status.textContent = `queued ${job.id}: ${plural(job.episodes, "episode")}`;
    log.add("ok", `queued ${job.id} (${plural(job.episodes, "episode")})`);
  } catch (e) {
    ui.status.textContent = "";
    showFormError(`The station refused the job: ${errorText(e)}`, errorText(e));
  } finally {
    ui.submit.disabled = false;
  }
}

// --- the queue -----------------------------------------------------------------------------

/** "drawer: open_drawer, close_drawer" of "drawer:open_drawer,drawer:close_drawer". */
function suiteLabel(suite: string): string {
  const byScene = new Map<string, string[]>();
  const named: string[] = [];
  for (const item of suite.split(",").filter((s) => s !== "")) {
    const colon = item.indexOf(":");
    if (colon < 0) {
      named.push(item);
      continue;
    }
    const scene = item.slice(0, colon);
    byScene.set(scene, [...(byScene.get(scene) ?? []), item.slice(colon + 1)]);
  }
  return [...named, ...[...byScene].map(([scene, tasks]) => `${scene}: ${tasks.join(", ")}`)].join("; ");
}

function instructionsLabel(instructions: JobRequest["instructions"]): string {
  if (typeof instructions === "string") return instructions === "task" ? "task instructions" : "paraphrases";
  return plural(instructions.length, "own sentence");
}

/** Seconds left now: the record's estimate less the time since it arrived. */
function timeLeft(job: JobRecord): number | null {
  if (job.eta_s === null) return null;
  const since = (Date.now() - (state.receivedAt.get(job.id) ?? Date.now())) / 1000;
  return Math.max(0, job.eta_s - since);
}

function etaText(job: JobRecord): string {
  if (job.state === "queued") return "waiting";
  if (job.state !== "evaluating") return "\u2014";
  const left = timeLeft(job);
  return left === null ? "estimating" : fmtDuration(left);
}

function successesText(job: JobRecord): string {
  if (job.done === 0) return job.state === "queued" ? "\u2014" : "0";
  return `${job.successes} (${fmtPercent(job.successes / job.done)})`;
}

function stateTitle(job: JobRecord): string {
  const parts = [`submitted ${fmtTime(job.submitted_at)}`];
  if (job.started_at) parts.push(`started ${fmtTime(job.started_at)}`);
  if (job.ended_at) parts.push(`ended ${fmtTime(job.ended_at)}`);
  if (job.attempts > 1) parts.push(`attempt ${job.attempts}`);
  parts.push(job.where === "slurm" ? "runs on Slurm" : "runs on this machine");
  return parts.join(", ");
}

function actionsOf(job: JobRecord): HTMLElement {
  const cell = el("td", { class: "job-actions" });
  const busy = state.acting.has(job.id);
  if (job.state === "queued" || job.state === "evaluating") {
    const cancel = el(
      "button",
      { type: "button", class: "small", "data-action": "cancel", "data-testid": "job-cancel", disabled: busy,
        "aria-label": `Cancel ${job.id}` },
      busy ? "Cancelling\u2026" : "Cancel",
    );
    cancel.addEventListener("click", () => void act(job.id, "cancel"));
    cell.append(cancel);
  }
  if (job.state === "failed" || job.state === "cancelled") {
    const retry = el(
      "button",
      { type: "button", class: "small", "data-action": "retry", "data-testid": "job-retry", disabled: busy,
        "aria-label": `Retry ${job.id}`, title: "queue it again; it goes on from the episodes it recorded" },
      busy ? "Retrying\u2026" : "Retry",
    );
    retry.addEventListener("click", () => void act(job.id, "retry"));
    cell.append(retry);
  }
  if (job.state === "completed") {
    cell.append(
      el(
        "a",
        { href: `episodes.html${query({ run: job.run_id })}`, "data-action": "results", "data-testid": "job-results",
          title: `run ${job.run_id} in the Episodes page's suite view` },
        "Results",
      ),
    );
  }
  return cell;
}

/** A job's rows: the job, and under it a failed job's error. */
function jobBody(job: JobRecord): HTMLTableSectionElement {
  const r = job.request;
  const last = job.episodes > 0 ? job.episodes : 1;
  const body = el(
    "tbody",
    { "data-testid": "job", "data-id": job.id, "data-state": job.state },
    el(
      "tr",
      {
        "data-testid": "job-row",
        "data-id": job.id,
        "data-state": job.state,
        "data-done": job.done,
        "data-episodes": job.episodes,
        "data-successes": job.successes,
      },
      el(
        "th",
        { scope: "row", class: "job-id" },
        el("span", { class: "mono" }, job.id),
        el("span", { class: "hint", title: `submitted ${fmtTime(job.submitted_at)}` },
          `${job.submitted_by || "\u2014"} \u00B7 ${fmtTime(job.submitted_at).slice(11)}`),
      ),
      el(
        "td",
        { title: stateTitle(job) },
        el("span", { class: `job-state state-${job.state}`, "data-testid": "job-state" }, job.state),
        job.attempts > 1 ? el("span", { class: "tag" }, ` attempt ${job.attempts}`) : null,
      ),
      el(
        "td",
        { class: "job-what" },
        el("span", { class: "job-suite", title: r.suite }, suiteLabel(r.suite)),
        el(
          "span",
          { class: "hint" },
          `seeds ${r.seeds.replace("-", "\u2013")} \u00B7 ${r.conditioning === "both" ? "language + goal" : r.conditioning} ` +
            `\u00B7 ${instructionsLabel(r.instructions)}${r.physics === "bullet" ? " \u00B7 Bullet" : ""} ` +
            `\u00B7 ${r.policies.join(", ")}`,
        ),
      ),
      el(
        "td",
        { class: "job-progress" },
        el("progress", { max: last, value: Math.min(job.done, last), "aria-label": `${job.id}: ${job.done} of ${job.episodes} episodes` }),
        el("span", { class: "mono", "data-testid": "job-progress-text" }, `${job.done} / ${job.episodes}`),
      ),
      el("td", { class: "num", "data-testid": "job-successes", title: "successful episodes so far" }, successesText(job)),
      el("td", { "data-testid": "job-eta", "data-field": "eta" }, etaText(job)),
      actionsOf(job),
    ),
  );
  if (job.state === "failed" && job.error) {
    body.append(
      el(
        "tr",
        { class: "job-error-row", "data-testid": "job-error-row" },
        el("td", { colspan: 7 }, el("strong", {}, "failed: "), el("pre", { class: "job-error", "data-testid": "job-error-text" }, job.error)),
      ),
    );
  }
  return body;
}

/** Shows a job's latest record in its place (newest first), focus kept on its button. */
function upsert(job: JobRecord): void {
  const before = state.jobs.get(job.id);
  state.jobs.set(job.id, job);
  if (before !== job) state.receivedAt.set(job.id, Date.now());
  if (before && before.state !== job.state) {
    const level = job.state === "failed" ? "warn" : job.state === "completed" ? "ok" : "info";
    log.add(level, `${job.id}: ${job.state}${job.state === "failed" && job.error ? `: ${job.error.split("\n").pop()}` : ""}`);
  }
  const body = jobBody(job);
  const old = ui.table.querySelector<HTMLTableSectionElement>(`tbody[data-id="${CSS.escape(job.id)}"]`);
  if (old) {
    const focused = old.contains(document.activeElement)
      ? (document.activeElement as HTMLElement).dataset["action"]
      : undefined;
    old.replaceWith(body);
    if (focused) body.querySelector<HTMLElement>(`[data-action="${focused}"]`)?.focus();
  } else {
    const after = [...ui.table.tBodies].find((b) => (b.dataset["id"] ?? "") < job.id);
    ui.table.insertBefore(body, after ?? null);
  }
  refreshQueueStatus();
}

function refreshQueueStatus(): void {
  const jobs = [...state.jobs.values()];
  ui.empty.hidden = jobs.length > 0;
  const running = jobs.find((j) => j.state === "evaluating");
  const queued = jobs.filter((j) => j.state === "queued").length;
  ui.queueStatus.textContent =
    (running ? `${running.id} evaluating, ${running.done} / ${running.episodes}` : "nothing evaluating") +
    (queued ? ` \u00B7 ${queued} queued` : "");
}

async function loadJobs(): Promise<void> {
  try {
    const sentAt = performance.now();
    const list = await getJson<JobList>("/api/jobs");
    for (const job of [...list.jobs].reverse()) {
      const known = state.jobs.get(job.id);
      if (!known || known.state !== job.state || known.done !== job.done || known.eta_s !== job.eta_s) {
        upsertAnswer(job, sentAt);
      }
    }
    refreshQueueStatus();
  } catch (e) {
    log.error(errorText(e));
  }
}

async function act(id: string, action: "cancel" | "retry"): Promise<void> {
  if (!ui.token.hidden && ui.token.value) identity.token = ui.token.value;
  state.acting.add(id);
  const job = state.jobs.get(id);
  if (job) upsert(job);
  try {
    const sentAt = performance.now();
    const updated =
      action === "cancel"
        ? await deleteJson<JobRecord>(`/api/jobs/${encodeURIComponent(id)}`)
        : await postJson<JobRecord>(`/api/jobs/${encodeURIComponent(id)}/retry`, {});
    state.acting.delete(id);
    upsertAnswer(updated, sentAt);
    log.add("ok", action === "cancel" ? `cancelled ${id}` : `queued ${id} again`);
  } catch (e) {
    state.acting.delete(id);
    const latest = state.jobs.get(id);
    if (latest) upsert(latest);
    log.error(`${action === "cancel" ? "cancel" : "retry"} ${id}: ${errorText(e)}`);
  }
}

// the time left of an evaluating job counts down between its records
function tick(): void {
  for (const job of state.jobs.values()) {
    if (job.state !== "evaluating") continue;
    const cell = ui.table.querySelector(`tbody[data-id="${CSS.escape(job.id)}"] [data-field=eta]`);
    if (cell) cell.textContent = etaText(job);
  }
}

// --- wiring --------------------------------------------------------------------------------

ui.form.addEventListener("submit", (e) => {
  e.preventDefault();
  void submitJob();
});
ui.form.addEventListener("change", (e) => {
  const target = e.target as HTMLElement;
  if (target === ui.scene) {
    void loadTasks();
    return;
  }
  if (target.matches("input[name=suite-kind]")) refreshSuiteKind();
  if (target.matches("input[name=job-instructions]")) ui.ownBox.hidden = radioValue("job-instructions") !== "own";
  refreshSummary();
});
ui.form.addEventListener("input", () => refreshSummary());
ui.tasksAll.addEventListener("click", () => {
  for (const box of ui.tasks.querySelectorAll<HTMLInputElement>("input[type=checkbox]")) box.checked = true;
  refreshSummary();
});
ui.tasksNone.addEventListener("click", () => {
  for (const box of ui.tasks.querySelectorAll<HTMLInputElement>("input[type=checkbox]")) box.checked = false;
  refreshSummary();
});
ui.name.value = identity.name;
ui.token.value = identity.token;
window.addEventListener("unhandledrejection", (e) => {
  log.error(e.reason instanceof Error ? e.reason.message : String(e.reason));
});

const events = new StationEvents(byId("connection"));
events.onEvent = (event) => {
  if (event.type !== "job") return;
  state.eventAt.set(event.job.id, performance.now());
  upsert(event.job);
};
events.onOpen = () => void loadJobs();

async function main(): Promise<void> {
  ui.remoteTest.addEventListener("click", () => void testRemote());
  ui.remotes.addEventListener("change", refreshSummary);
  refreshSuiteKind();
  tokenRequired()
    .then((required) => {
      for (const node of ui.form.querySelectorAll<HTMLElement>(".token-row")) node.hidden = !required;
    })
    .catch((e: unknown) => log.error(errorText(e)));
  await Promise.all([loadScenes(), loadPolicies(), loadJobs()]);
  events.start();
  window.setInterval(tick, 1000);
  // without the WebSocket, the queue is asked every few seconds
  window.setInterval(() => {
    if (!events.connected) void loadJobs();
  }, 3000);
}
void main();
