// The live station page: camera streams, scene/task/seed, episode start and stop with a chosen
// driver, instruction and goal, teleop demo collection, the policy panel (checkpoint,
// conditioning, inference time, alignment per step, nearest gallery goal, training curves), the
// control lock and the event log.

import {
  ApiError,
  type Command,
  type Conditioning,
  type ControlEvent,
  type Goal,
  type GoalRef,
  type Health,
  type ChainedPlan,
  type ChooseTaskEvent,
  type EpisodeEndedEvent,
  type MetricsLine,
  type PlanEvent,
  type PolicyInfo,
  type PolicyTelemetry,
  type Scene,
  type ServerEvent,
  type StatusEvent,
  type SubGoal,
  type Task,
  type WelcomeEvent,
  getJson,
  adoptTokenFromUrl,
  identity,
  query,
  storeOpenedNotice,
} from "./api.js";
import { lineChart } from "./charts.js";
import { EventLog, byId, el, fillSelect, fmt, fmtPercent, isTextEntry, showNotice } from "./dom.js";
import { CameraView, parseFrame } from "./frames.js";
import { Teleop } from "./teleop.js";

adoptTokenFromUrl();

const kCameras = ["over_shoulder", "wrist"] as const;
const kPingPeriodMs = 2000;
const kHealthPeriodMs = 10000;

const log = new EventLog(byId("log"), byId("error-banner"));

const ui = {
  connection: byId("connection"),
  health: byId("health"),
  scene: byId<HTMLSelectElement>("scene"),
  task: byId<HTMLSelectElement>("task"),
  seed: byId<HTMLInputElement>("seed"),
  seedCurrent: byId("seed-current"),
  taskSet: byId("task-set"),
  reset: byId<HTMLButtonElement>("reset"),
  instruction: byId<HTMLInputElement>("instruction"),
  paraphrases: byId<HTMLDataListElement>("paraphrases"),
  policyName: byId("policy-name"),
  driverPolicy: byId<HTMLInputElement>("driver-policy"),
  policyOptions: byId("policy-options"),
  policy: byId<HTMLSelectElement>("policy"),
  policyAbout: byId("policy-about"),
  conditioningLanguage: byId<HTMLInputElement>("conditioning-language"),
  conditioningGoal: byId<HTMLInputElement>("conditioning-goal"),
  goalTask: byId("goal-task"),
  policyState: byId("policy-state"),
  policyDriving: byId("policy-driving"),
  policyConditioning: byId("policy-conditioning"),
  policyInference: byId("policy-inference"),
  policyNearest: byId("policy-nearest"),
  policyPlan: byId("policy-plan"),
  alignmentChart: byId("alignment-chart"),
  trainingChart: byId("training-chart"),
  trainingOf: byId("training-of"),
  goalSelected: byId("goal-selected"),
  start: byId<HTMLButtonElement>("start"),
  stop: byId<HTMLButtonElement>("stop"),
  startWhy: byId("start-why"),
  startSummary: byId("start-summary"),
  fromHere: byId<HTMLInputElement>("start-from-here"),
  chooser: byId("task-chooser"),
  chooserQuestion: byId("task-chooser-q"),
  chooserList: byId("task-chooser-list"),
  runUnscored: byId<HTMLButtonElement>("run-unscored"),
  chooserCancel: byId<HTMLButtonElement>("chooser-cancel"),
  resultStrip: byId("result-strip"),
  stageKeys: byId("stage-keys"),
  demoBar: byId("demo-bar"),
  saveDemo: byId<HTMLButtonElement>("save-demo"),
  discardDemo: byId<HTMLButtonElement>("discard-demo"),
  rerecordDemo: byId<HTMLButtonElement>("rerecord-demo"),
  goalNone: byId<HTMLButtonElement>("goal-none"),
  goalCurrent: byId<HTMLButtonElement>("goal-current"),
  gallery: byId("goal-gallery"),
  mode: byId("mode"),
  episodeInfo: byId("episode-info"),
  step: byId("step"),
  stepProgress: byId<HTMLProgressElement>("step-progress"),
  simTime: byId("sim-time"),
  ee: byId("ee"),
  gripper: byId("gripper"),
  viewers: byId("viewers"),
  announcer: byId("announcer"),
  storageBanner: byId("storage-banner"),
  progressSummary: byId("progress-summary"),
  checklist: byId("checklist"),
  controlHolder: byId("control-holder"),
  takeControl: byId<HTMLButtonElement>("take-control"),
  releaseControl: byId<HTMLButtonElement>("release-control"),
  helloForm: byId<HTMLFormElement>("hello-form"),
  operatorName: byId<HTMLInputElement>("operator-name"),
  token: byId<HTMLInputElement>("token"),
  speedTranslation: byId<HTMLInputElement>("speed-translation"),
  speedTranslationValue: byId<HTMLOutputElement>("speed-translation-value"),
  speedRotation: byId<HTMLInputElement>("speed-rotation"),
  speedRotationValue: byId<HTMLOutputElement>("speed-rotation-value"),
  gripperCmd: byId("gripper-cmd"),
  gamepad: byId("gamepad"),
  stage: byId("stage"),
  rtt: byId("rtt"),
  cmdLatency: byId("cmd-latency"),
  captureLatency: byId("capture-latency"),
  serverLatency: byId("server-latency"),
  transitLatency: byId("transit-latency"),
  renderFps: byId("render-fps"),
};

// --- state ---------------------------------------------------------------------------------

const state = {
  socket: null as WebSocket | null,
  connected: false,
  reconnectDelayMs: 500,
  welcome: null as WelcomeEvent | null,
  control: null as ControlEvent | null,
  status: null as StatusEvent | null,
  health: null as Health | null,
  scenes: [] as Scene[],
  /** Tasks of the scene in the picker. */
  tasks: [] as Task[],
  tasksScene: "",
  goals: [] as Goal[],
  goal: null as GoalRef | null,
  /** The thumbnail shown for a "current view" goal (the frame when it was chosen). */
  currentGoalThumb: null as string | null,
  /** The task whose instruction is in the instruction box. */
  instructionTask: "",
  teleopSeq: 0,
  /** Send time (performance.now) of teleop commands not yet seen applied in a frame. */
  teleopSent: new Map<number, number>(),
  /** A reset this page sent, until the station's status shows it (or it times out). */
  pendingReset: null as { scene: string; task: string | undefined; untilMs: number } | null,
  cmdLatency: null as number | null,
  rtt: null as number | null,
  /** The checkpoints the station loaded (`/api/policies`). */
  policies: [] as PolicyInfo[],
  /** The policy telemetry of the running or the last policy episode, and its step limit. */
  telemetry: null as PolicyTelemetry | null,
  telemetryStepLimit: 0,
  telemetryInstruction: "",
  /** The checkpoint whose training curve is drawn. */
  trainingOf: "",
  /** The last start command sent, to send again with the task a choose_task answer names. */
  lastStart: null as StartCommand | null,
  /** Whether the episode under way runs without an automatic score. */
  unscored: false,
  /** Every scene's tasks, fetched once each: a scene's first listing costs the server a model
   * load (up to 0.7 s), which a switch of scene should not wait for. */
  tasksOf: new Map<string, Promise<Task[]>>(),
};

type StartCommand = Command & { type: "start" };

/** The gallery shows every task's goal, then at most this many recent episodes' ends. */
const kRecentEpisodeGoals = 4;

const views = new Map<string, CameraView>();
for (const camera of kCameras) {
  const view = new CameraView(camera, byId<HTMLCanvasElement>(`cam-${camera}`));
  view.onError = (message) => log.error(message);
  views.set(camera, view);
}
views.get("over_shoulder")!.onDrawn = (header) => {
  // command-to-frame latency: the first frame whose cmd_seq covers a command shows its effect
  const now = performance.now();
  for (const [seq, sentAt] of state.teleopSent) {
    if (seq > header.cmd_seq) continue;
    if (seq === header.cmd_seq) state.cmdLatency = now - sentAt;
    state.teleopSent.delete(seq);
  }
};

// --- connection ----------------------------------------------------------------------------

function setConnection(text: string, stateName: "connecting" | "open" | "closed"): void {
  ui.connection.textContent = text;
  ui.connection.dataset["state"] = stateName;
}

function connect(): void {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
  setConnection("connecting", "connecting");
  const socket = new WebSocket(url);
  socket.binaryType = "arraybuffer";
  state.socket = socket;
  socket.addEventListener("open", () => {
    state.connected = true;
    state.reconnectDelayMs = 500;
    setConnection("connected", "open");
    log.add("ok", `connected to ${url}`);
    if (identity.name || identity.token) sendHello();
    ping();
    refreshButtons();
  });
  socket.addEventListener("message", (e) => onMessage(e.data as ArrayBuffer | string));
  socket.addEventListener("close", (e) => {
    if (state.socket !== socket) return;
    state.connected = false;
    state.socket = null;
    state.control = null;
    setConnection(`disconnected, retrying`, "closed");
    log.add("warn", `connection closed (${e.code}${e.reason ? ` ${e.reason}` : ""}); retrying in ${(state.reconnectDelayMs / 1000).toFixed(1)} s`);
    refreshButtons();
    window.setTimeout(connect, state.reconnectDelayMs);
    state.reconnectDelayMs = Math.min(state.reconnectDelayMs * 2, 5000);
  });
}

/** Sends a command; false (and logged) when there is no connection. */
function send(command: Command): boolean {
  const socket = state.socket;
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    if (command.type !== "ping" && command.type !== "teleop") {
      log.error(`not connected: '${command.type}' not sent`);
    }
    return false;
  }
  socket.send(JSON.stringify(command));
  return true;
}

function ping(): void {
  send({ type: "ping", t: Date.now() });
}

function sendHello(): void {
  const hello: Command = { type: "hello" };
  if (identity.token) hello.token = identity.token;
  if (identity.name) hello.name = identity.name;
  send(hello);
}

function onMessage(data: ArrayBuffer | string): void {
  if (typeof data !== "string") {
    try {
      const frame = parseFrame(data);
      views.get(frame.header.camera)?.push(frame);
    } catch (e) {
      log.error(`bad frame: ${(e as Error).message}`);
    }
    return;
  }
  let event: ServerEvent;
  try {
    event = JSON.parse(data) as ServerEvent;
  } catch {
    log.error(`event is not JSON: ${data.slice(0, 120)}`);
    return;
  }
  switch (event.type) {
    case "welcome":
      onWelcome(event);
      break;
    case "control":
      state.control = event;
      renderControl();
      refreshButtons();
      break;
    case "status":
      onStatus(event);
      break;
    case "choose_task":
      showChooser(event);
      break;
    case "episode_started":
      hideChooser();
      ui.resultStrip.hidden = true;
      state.unscored = !event.scored;
      log.add(
        "ok",
        `episode started: ${event.driver || "?"} ${event.kind || ""} of ${event.task || ui.task.value}, ` +
          `seed ${event.seed}` +
          (event.conditioning === "goal"
            ? `, conditioned on the goal of ${event.goal_task}`
            : event.instruction ? `: "${event.instruction}"` : ""),
      );
      announce(`${event.driver} episode started`);
      if (event.driver === "teleop") focusStage();
      break;
    case "episode_ended": {
      showResult(event);
      const outcome = !event.scored
        ? "unscored"
        : event.success ? "success" : `partial ${fmtPercent(event.partial ?? 0)}`;
      const inference = event.policy?.mean_inference_ms;
      const text =
        `episode ended (${event.reason}) after ${event.steps} steps: ${outcome}` +
        (event.saved ? ", saved" : ", not saved") +
        (inference !== null && inference !== undefined ? `; inference ${fmt(inference, 2)} ms/step` : "");
      if (event.error) log.error(`${text}: ${event.error}`);
      else log.add(event.success ? "ok" : "info", text);
      announce(text);
      break;
    }
    case "recorded":
      log.add("ok", `recorded ${event.task} (${event.driver}, ${event.success ? "success" : "no success"})`, {
        href: `episodes.html#${encodeURIComponent(event.id)}`,
        label: event.id,
      });
      void loadGoals();
      break;
    case "error":
      if (event.command === "reset") state.pendingReset = null;
      log.error(event.command ? `${event.command}: ${event.message}` : event.message);
      break;
    case "pong":
      state.rtt = Date.now() - event.t;
      break;
    case "job":
    case "arena":
      // the evaluation queue's and the arena's progress: the Evaluate and Arena pages show it
      break;
    default:
      log.add("warn", `unknown event '${(event as { type: string }).type}'`);
  }
}

function onWelcome(event: WelcomeEvent): void {
  state.welcome = event;
  log.add(
    "info",
    `welcome: viewer ${event.viewer}, scene ${event.scene}, stream ${event.stream.width}x${event.stream.height} at ${event.stream.fps} fps` +
      (event.token_required ? ", token required to take control" : ""),
  );
  showTokenField(event.token_required);
  void loadHealth();
  // the speed sliders never exceed what the server accepts
  const maxT = event.limits.max_translation_m;
  const maxR = event.limits.max_rotation_rad;
  if (maxT > 0) ui.speedTranslation.max = String(Math.min(0.05, maxT));
  if (maxR > 0) ui.speedRotation.max = String(Math.min(0.25, maxR));
  renderSpeeds();
}

function showTokenField(required: boolean): void {
  for (const node of ui.helloForm.querySelectorAll<HTMLElement>(".token-row")) node.hidden = !required;
}

// --- status --------------------------------------------------------------------------------

// stays up for as long as the station cannot save episodes, and goes when it can again
function showRecordingProblem(problem: string | null): void {
  const shown = !ui.storageBanner.hidden;
  if (problem === null) {
    if (shown) log.add("info", "recording works again");
    ui.storageBanner.hidden = true;
    return;
  }
  ui.storageBanner.querySelector("[data-message]")!.textContent =
    `Episodes cannot be saved: ${problem}. Nothing can be recorded until there is room.`;
  if (!shown) log.add("error", `recording stopped: ${problem}`);
  ui.storageBanner.hidden = false;
}

function onStatus(status: StatusEvent): void {
  const previous = state.status;
  state.status = status;
  if (status.scene !== previous?.scene) renderPolicyList();
  if (!previous || previous.mode !== status.mode) announce(`mode ${status.mode}`);
  ui.mode.textContent = status.mode;
  ui.mode.dataset["mode"] = status.mode;
  ui.step.textContent = status.episode
    ? `${status.episode.step} / ${status.episode.step_limit}`
    : String(status.step);
  ui.stepProgress.max = status.episode?.step_limit ?? 1;
  ui.stepProgress.value = status.episode?.step ?? 0;
  ui.simTime.textContent = `${fmt(status.time_s, 1)} s`;
  showRecordingProblem(status.recording_problem ?? null);
  ui.ee.textContent = status.ee.map((v) => fmt(v, 3)).join("  ");
  ui.ee.dataset["ee"] = JSON.stringify(status.ee);
  ui.gripper.textContent = fmt(status.gripper, 2);
  // viewers may be missing from status; health has it too
  const viewers = status.viewers ?? state.health?.viewers;
  ui.viewers.textContent = viewers === undefined ? "\u2014" : String(viewers);
  ui.renderFps.textContent = status.render_fps === undefined ? "\u2014" : `${fmt(status.render_fps, 1)} fps`;
  ui.seedCurrent.textContent = String(status.seed);
  // the station's own scene and task, for tests and for the picker's owner
  ui.seedCurrent.dataset["scene"] = status.scene;
  ui.seedCurrent.dataset["task"] = status.task;
  const episode = status.episode;
  ui.episodeInfo.textContent = episode
    ? `${episode.driver} ${episode.kind}${episode.goal ? " + goal" : ""}: "${episode.instruction}"`
    : "none";
  ui.episodeInfo.dataset["driver"] = episode?.driver ?? "";
  ui.demoBar.hidden = !(episode && episode.driver === "teleop");
  ui.stageKeys.hidden = ui.demoBar.hidden;
  if (!episode) teleop.syncGripper(status.gripper);

  if (episode && !episode.scored) renderUnscored();
  else renderChecklist(status.progress?.sub_goals ?? [], status.progress);
  renderPolicyPanel(status);

  // follow the station's scene and task, unless the operator is choosing one or the reset this
  // page sent is not applied yet
  const pending = state.pendingReset;
  if (pending) {
    const applied = status.scene === pending.scene && (!pending.task || status.task === pending.task);
    if (applied || performance.now() > pending.untilMs) state.pendingReset = null;
    else {
      refreshButtons();
      return;
    }
  }
  if (status.scene !== ui.scene.value && document.activeElement !== ui.scene) {
    ui.scene.value = status.scene;
  }
  if (status.scene !== state.tasksScene) {
    // the tasks first: the goal thumbnails render slowly and load after them
    void loadTasks(status.scene, status.task).then(() => loadGoals(status.scene));
  } else if (status.task !== ui.task.value && document.activeElement !== ui.task) {
    ui.task.value = status.task;
  }
  if (status.task !== state.instructionTask && state.tasksScene === status.scene) {
    prefillInstruction(status.task);
  }
  if (previous && previous.seed !== status.seed && !episode) teleop.resetGripper();
  ui.goalTask.textContent = goalTask() || "\u2014";
  refreshButtons();
}

function renderChecklist(
  subGoals: SubGoal[],
  progress: { success: boolean; partial: number } | null | undefined,
): void {
  ui.progressSummary.textContent = progress
    ? `${progress.success ? "done" : "not yet"} · ${fmtPercent(progress.partial)}`
    : "";
  ui.progressSummary.dataset["success"] = String(progress?.success ?? false);
  const key = JSON.stringify(subGoals);
  if (ui.checklist.dataset["key"] === key) return;
  ui.checklist.dataset["key"] = key;
  ui.checklist.replaceChildren(
    ...subGoals.map((g) =>
      el(
        "li",
        { "data-met": String(g.met), class: g.met ? "met" : "unmet" },
        el("span", { class: "mark", "aria-hidden": "true" }, g.met ? "\u2713" : "\u25CB"),
        el("span", { class: "visually-hidden" }, g.met ? "met: " : "not met: "),
        g.description,
        ...(!g.met && g.why_not ? [el("span", { class: "why-not" }, ` \u2014 ${g.why_not}`)] : []),
      ),
    ),
  );
  if (subGoals.length === 0) ui.checklist.append(el("li", { class: "hint" }, "no task selected"));
}

/** An unscored episode has no task it meant, so no sub-goals to check. */
function renderUnscored(): void {
  ui.progressSummary.textContent = "unscored";
  ui.progressSummary.dataset["success"] = "false";
  if (ui.checklist.dataset["key"] === "unscored") return;
  ui.checklist.dataset["key"] = "unscored";
  ui.checklist.replaceChildren(
    el("li", { class: "hint" }, "unscored: the sentence names no task, so only a human score judges it"),
  );
}

const kEndedBecause: Record<string, string> = {
  success: "the task is done",
  step_limit: "the step limit",
  stopped: "Stop",
  discarded: "Discard",
  finished: "the driver finishing",
  error: "an error",
  stalled: "the physics stalled",
};

/** The outcome over the camera, until the next episode starts. */
function showResult(event: EpisodeEndedEvent): void {
  const outcome = !event.scored ? "unscored" : event.success ? "success" : "failure";
  const headline = { unscored: "Unscored", success: "Success", failure: "No success" }[outcome];
  const parts = [
    `${event.steps} step${event.steps === 1 ? "" : "s"}`,
    `ended by ${kEndedBecause[event.reason] ?? event.reason}`,
    event.scored ? `automatic score ${fmtPercent(event.partial ?? 0)}` : "no automatic score",
    event.saved ? "saved" : "not saved",
  ];
  ui.resultStrip.dataset["outcome"] = outcome;
  ui.resultStrip.dataset["id"] = event.id ?? "";
  ui.resultStrip.replaceChildren(
    el("strong", {}, headline),
    ` ${event.task}${event.from_here ? " (from here)" : ""} \u00b7 ${parts.join(" \u00b7 ")}`,
    ...(event.error ? [el("span", { class: "why-not" }, ` \u2014 ${event.error}`)] : []),
  );
  ui.resultStrip.hidden = false;
}

function renderControl(): void {
  const control = state.control;
  const you = control?.you ?? false;
  let text = "nobody holds control";
  if (control && control.holder !== null) {
    text = you ? `you hold control (viewer ${control.holder})` : `viewer ${control.holder} holds control`;
  }
  ui.controlHolder.textContent = text;
  ui.controlHolder.dataset["you"] = String(you);
  ui.controlHolder.dataset["holder"] = control?.holder === null || !control ? "" : String(control.holder);
}

/** True when this client may send world-changing commands (holds the lock, or nobody does). */
function mayCommand(): boolean {
  const control = state.control;
  return state.connected && (!control || control.holder === null || control.you);
}

function refreshButtons(): void {
  const episode = state.status?.episode ?? null;
  const may = mayCommand();
  ui.start.disabled = !may || episode !== null || !ui.task.value;
  ui.startWhy.textContent = !state.connected
    ? "not connected"
    : !may
      ? "another viewer holds control"
      : episode !== null
        ? "an episode is running"
        : !ui.task.value
          ? `loading the tasks of ${ui.scene.value || "the scene"}\u2026`
          : "";
  renderStartSummary();
  ui.stop.disabled = !may || episode === null;
  ui.reset.disabled = !may;
  ui.scene.disabled = !may || episode !== null;
  ui.task.disabled = !may || episode !== null;
  for (const button of [ui.saveDemo, ui.discardDemo, ui.rerecordDemo]) {
    button.disabled = !may || episode?.driver !== "teleop";
  }
  const you = state.control?.you ?? false;
  ui.takeControl.disabled = !state.connected || you;
  ui.releaseControl.disabled = !state.connected || !you;
}

function announce(text: string): void {
  ui.announcer.textContent = text;
}

// --- scenes, tasks, goals ------------------------------------------------------------------


/** "2 checkpoints and 1 remote policy loaded": what the driver choice offers. */
function policiesLoaded(policies: PolicyInfo[]): string {
  const remote = policies.filter((p) => p.mode === "remote").length;
  const local = policies.length - remote;
  const parts: string[] = [];
  if (local > 0) parts.push(`${local} checkpoint${local === 1 ? "" : "s"}`);
  if (remote > 0) parts.push(`${remote} remote polic${remote === 1 ? "y" : "ies"}`);
  return `${parts.join(" and ")} loaded`;
}

function formatUptime(seconds: number): string {
  if (seconds < 120) return `${Math.round(seconds)} s`;
  if (seconds < 7200) return `${Math.round(seconds / 60)} min`;
  return `${(seconds / 3600).toFixed(1)} h`;
}

async function loadHealth(): Promise<void> {
  try {
    const health = await getJson<Health>("/api/health");
    state.health = health;
    const parts = [health.scene];
    if (health.stream) parts.push(`${health.stream.width}x${health.stream.height}@${health.stream.fps}`);
    if (Number.isFinite(health.viewers)) parts.push(`${health.viewers} viewer${health.viewers === 1 ? "" : "s"}`);
    if (Number.isFinite(health.uptime_s)) parts.push(`up ${formatUptime(health.uptime_s)}`);
    ui.health.textContent = parts.join(" \u00b7 ");
    if (health.storage) showRecordingProblem(health.storage.ok ? null : health.storage.problem);
    showNotice(byId("store-banner"), storeOpenedNotice(health.store_opened));
    ui.health.title = `EGL: ${health.egl || "unknown"}\nrecordings: ${health.recordings}`;
    const ids = health.policies ?? (health.policy ? [health.policy] : []);
    if (ids.join("\n") !== state.policies.map((p) => p.id).join("\n")) void loadPolicies();
    showTokenField(health.token_required || (state.welcome?.token_required ?? false));
  } catch (e) {
    ui.health.textContent = "health unknown";
    log.error((e as Error).message);
  }
}

// --- policies ------------------------------------------------------------------------------

async function loadPolicies(): Promise<void> {
  try {
    state.policies = await getJson<PolicyInfo[]>("/api/policies");
  } catch (e) {
    log.error((e as Error).message);
    state.policies = [];
  }
  renderPolicyList();
  void loadTrainingCurve();
}

/** The scene on screen: the station's, as its last status said. */
function sceneOnScreen(): string | undefined {
  return state.status?.scene ?? state.health?.scene;
}

/** The checkpoints that can drive the scene on screen: its own, and remote ones (any scene). */
function policiesOfScene(scene: string | undefined): PolicyInfo[] {
  return state.policies.filter((p) => p.scene === null || p.scene === scene);
}

/** The policy picker lists the scene's checkpoints only; with none, Policy cannot be chosen. */
function renderPolicyList(scene = sceneOnScreen()): void {
  const usable = policiesOfScene(scene);
  const loaded = usable.length > 0;
  ui.driverPolicy.disabled = !loaded;
  ui.policy.dataset["scene"] = scene ?? "";
  ui.policyName.textContent = loaded
    ? policiesLoaded(usable)
    : state.policies.length > 0
      ? `none for scene ${scene ?? "?"} (loaded for ${[...new Set(state.policies.map((p) => p.scene))].join(", ")})`
      : "none loaded";
  if (!loaded && ui.driverPolicy.checked) byId<HTMLInputElement>("driver-teleop").checked = true;
  fillSelect(
    ui.policy,
    usable.map((p) => ({
      value: p.id,
      label: `${p.id} \u00b7 ${p.method} \u00b7 ${p.mode} \u00b7 ${p.conditionings.join(" + ")}`,
    })),
  );
  renderPolicyOptions();
}

function selectedPolicy(): PolicyInfo | undefined {
  return state.policies.find((p) => p.id === ui.policy.value);
}

function selectedConditioning(): Conditioning {
  return ui.conditioningGoal.checked ? "goal" : "language";
}

/** The task whose goal state conditions a goal episode: the gallery's task goal, else the task. */
function goalTask(): string {
  return state.goal?.source === "task" ? state.goal.id : ui.task.value;
}

function renderPolicyOptions(): void {
  const policy = selectedPolicy();
  ui.policyOptions.hidden = !(ui.driverPolicy.checked && policy);
  ui.policy.dataset["method"] = policy?.method ?? "";
  if (!policy) {
    ui.policyAbout.textContent = "";
    return;
  }
  const language = policy.conditionings.includes("language");
  const goal = policy.conditionings.includes("goal");
  ui.conditioningLanguage.disabled = !language;
  ui.conditioningGoal.disabled = !goal;
  if (ui.conditioningGoal.checked && !goal) ui.conditioningLanguage.checked = true;
  if (ui.conditioningLanguage.checked && !language) ui.conditioningGoal.checked = true;
  const origin =
    policy.mode === "remote"
      ? `${policy.method} served at ${policy.url ?? "?"}, `
      : `${policy.method} (${policy.mode} mode) on scene ${policy.scene}, ${policy.step} training steps, `;
  ui.policyAbout.textContent =
    origin +
    `takes ${policy.conditionings.join(" and ")}` +
    (policy.alignment ? "; shows its alignment and nearest goal" : "; no phi, so no alignment");
  ui.goalTask.textContent = goalTask() || "\u2014";
}

async function loadTrainingCurve(): Promise<void> {
  const policy = selectedPolicy() ?? state.policies[0];
  if (!policy) return;
  state.trainingOf = policy.id;
  ui.trainingOf.textContent = policy.id;
  if (!policy.metrics_url) {
    const why = policy.mode === "remote"
      ? `served at ${policy.url ?? "?"}: its training is not known here`
      : `no ${policy.id}.metrics.jsonl beside the checkpoint`;
    ui.trainingChart.replaceChildren(el("p", { class: "hint" }, why));
    return;
  }
  let lines: MetricsLine[];
  try {
    lines = await getJson<MetricsLine[]>(policy.metrics_url);
  } catch (e) {
    log.error((e as Error).message);
    return;
  }
  if (state.trainingOf !== policy.id) return;
  const steps = lines.map((l) => l.step);
  const value = (key: keyof MetricsLine) => lines.map((l) => (typeof l[key] === "number" ? (l[key] as number) : null));
  const last = lines[lines.length - 1];
  ui.trainingChart.replaceChildren(
    lineChart([{ label: "loss", colour: "#8a5a00", values: value("loss"), xs: steps }], {
      label: `training loss of ${policy.id} per step`,
      height: 80,
      xMax: policy.steps,
    }),
    lineChart(
      [
        { label: "temporal acc", colour: "#1f5fa8", values: value("accuracy_temporal"), xs: steps },
        { label: "task acc", colour: "#1d7a3a", values: value("accuracy_task"), xs: steps },
      ],
      { label: `contrastive accuracy of ${policy.id} per step`, height: 80, yMin: 0, yMax: 1, xMax: policy.steps },
    ),
    el("p", { class: "hint" }, last ? `${lines.length} log lines; at step ${last.step}: loss ${fmt(last.loss, 3)}` : "no log lines yet"),
  );
}

/** A chained plan: every clause, which is under way, and when and why each one ended. */
function renderPlan(plan: ChainedPlan | null): void {
  const key = plan ? `${plan.kind}:${plan.instruction}:${plan.events.length}` : "";
  if (ui.policyPlan.dataset["key"] === key) return;
  ui.policyPlan.dataset["key"] = key;
  ui.policyPlan.dataset["kind"] = plan?.kind ?? "";
  if (!plan) {
    ui.policyPlan.textContent = "\u2014 (one clause)";
    ui.policyPlan.dataset["clauses"] = "0";
    return;
  }
  if (plan.kind === "waypoints") {
    renderWaypoints(plan);
    return;
  }
  const taken = plan.events.filter((e) => e.clause >= 0).map((e) => e.text);
  const ended = new Map<string, PlanEvent>();
  for (const e of plan.events) if (e.left) ended.set(e.left, e);
  const current = plan.events.length > 0 ? plan.events[plan.events.length - 1] : null;
  const clauses = plan.stages.flat();
  const items = clauses.map((clause) => {
    const end = ended.get(clause);
    const now = current !== null && current.clause >= 0 && current.text === clause;
    const status = end
      ? `${end.reason === "done" ? "done" : "left at its step limit"}, step ${end.step}`
      : now ? `now, since step ${current.step}` : taken.includes(clause) ? "begun" : "to do";
    return el(
      "li",
      { "data-status": end ? end.reason : now ? "now" : "to do", "data-testid": "plan-clause" },
      el("span", { class: "plan-clause" }, `\u201C${clause}\u201D`),
      el("span", { class: "hint" }, ` \u2014 ${status}`),
    );
  });
  ui.policyPlan.dataset["clauses"] = String(clauses.length);
  ui.policyPlan.dataset["current"] = current && current.clause >= 0 ? current.text : "";
  ui.policyPlan.replaceChildren(el("ol", { class: "plan" }, ...items));
}

/** A goal's route: each target headed for in turn, and why it was left. */
function renderWaypoints(plan: ChainedPlan): void {
  const left: Record<string, string> = { reached: "reached", replanned: "replanned away", straight: "left for the goal" };
  const items = plan.events.map((e, i) => {
    const next = plan.events[i + 1];
    const status = next ? `${left[next.reason] ?? next.reason}, step ${next.step}` : `now, since step ${e.step}`;
    return el(
      "li",
      { "data-status": next ? next.reason : "now", "data-testid": "plan-clause" },
      el("span", { class: "plan-clause" }, e.text),
      el("span", { class: "hint" }, ` \u2014 ${status}`),
    );
  });
  const current = plan.events.length > 0 ? plan.events[plan.events.length - 1] : null;
  ui.policyPlan.dataset["clauses"] = String(plan.events.length);
  ui.policyPlan.dataset["current"] = current?.text ?? "";
  ui.policyPlan.replaceChildren(
    el("p", { class: "hint" }, "heading for the goal by way of:"),
    el("ol", { class: "plan" }, ...items),
  );
}

/** The policy panel: which checkpoint drives, its conditioning, inference time, alignment. */
function renderPolicyPanel(status: StatusEvent): void {
  const live = status.episode?.policy ?? null;
  if (live) {
    state.telemetry = live;
    state.telemetryStepLimit = status.episode?.step_limit ?? 0;
    state.telemetryInstruction = status.episode?.instruction ?? "";
  }
  const t = state.telemetry;
  ui.policyState.textContent = live ? "driving" : t ? "last episode" : "idle";
  ui.policyState.dataset["driving"] = String(live !== null);
  if (!t) return;
  const method = state.policies.find((p) => p.id === t.checkpoint)?.method ?? t.method;
  ui.policyDriving.textContent = `${t.checkpoint} (${method})`;
  ui.policyDriving.dataset["checkpoint"] = t.checkpoint;
  ui.policyConditioning.textContent =
    t.conditioning === "goal"
      ? `goal: ${t.goal_task ?? "?"}`
      : `language: \u201C${state.telemetryInstruction}\u201D`;
  ui.policyConditioning.dataset["conditioning"] = t.conditioning;
  ui.policyInference.textContent =
    t.inference_ms === null
      ? "\u2014"
      : `${fmt(t.inference_ms, 2)} ms/step (mean ${fmt(t.mean_inference_ms, 2)}, max ${fmt(t.max_inference_ms, 2)})`;
  ui.policyInference.dataset["ms"] = String(t.inference_ms ?? "");
  ui.policyNearest.textContent = t.nearest_goal
    ? `${t.nearest_goal} (${fmt(t.nearest_goal_similarity, 2)})`
    : t.gallery_goals === 0 ? "\u2014 (no psi)" : "\u2014";
  ui.policyNearest.dataset["task"] = t.nearest_goal ?? "";
  renderPlan(t.plan ?? null);
  const key = `${t.checkpoint}:${t.alignment.length}:${live === null}`;
  if (ui.alignmentChart.dataset["key"] === key) return;
  ui.alignmentChart.dataset["key"] = key;
  const hasPhi = t.alignment.some((a) => a !== null);
  if (!hasPhi && t.alignment.length > 0) {
    ui.alignmentChart.replaceChildren(el("p", { class: "hint" }, `${method} has no phi: no alignment to plot`));
    return;
  }
  ui.alignmentChart.replaceChildren(
    lineChart([{ label: "\u03c6(s)\u00b7z", colour: "#6a3d9a", values: t.alignment }], {
      label: `alignment of ${t.checkpoint} per step`,
      yMin: -1,
      yMax: 1,
      xMax: state.telemetryStepLimit,
    }),
  );
}

async function loadScenes(): Promise<void> {
  try {
    state.scenes = await getJson<Scene[]>("/api/scenes");
    fillSelect(
      ui.scene,
      state.scenes.map((s) => ({ value: s.name, label: `${s.name} (${s.tasks} tasks)` })),
      state.status?.scene ?? state.health?.scene,
    );
  } catch (e) {
    log.error((e as Error).message);
  }
}

function tasksOfScene(scene: string): Promise<Task[]> {
  let tasks = state.tasksOf.get(scene);
  if (!tasks) {
    tasks = getJson<Task[]>(`/api/tasks${query({ scene })}`);
    tasks.catch(() => state.tasksOf.delete(scene));  // asked again next time
    state.tasksOf.set(scene, tasks);
  }
  return tasks;
}

/** Fetches every scene's tasks in turn, in the background, so that a switch finds them. */
async function prefetchTasks(): Promise<void> {
  for (const scene of state.scenes) {
    try {
      await tasksOfScene(scene.name);
    } catch {
      // loadTasks reports it when the scene is picked
    }
  }
}

async function loadTasks(scene: string, select?: string): Promise<Task[]> {
  state.tasksScene = scene;
  try {
    const tasks = await tasksOfScene(scene);
    if (state.tasksScene !== scene) return tasks;
    state.tasks = tasks;
    fillSelect(
      ui.task,
      tasks.map((t) => ({ value: t.id, label: t.compositional ? `${t.id} (compositional)` : t.id })),
      select ?? state.status?.task,
    );
    const task = select ?? state.status?.task;
    if (task) prefillInstruction(task);
    if (tasks.length === 0) ui.taskSet.textContent = `scene ${scene} has no tasks`;
    refreshButtons();
    return tasks;
  } catch (e) {
    state.tasksScene = "";
    log.error((e as Error).message);
    return [];
  }
}

function prefillInstruction(taskId: string): void {
  const task = state.tasks.find((t) => t.id === taskId);
  if (!task) return;
  state.instructionTask = taskId;
  ui.instruction.value = task.instruction;
  ui.paraphrases.replaceChildren(
    ...[task.instruction, ...task.paraphrases].map((p) => el("option", { value: p })),
  );
  ui.taskSet.textContent = `${task.set}, ${task.step_limit} steps, ${task.sub_goals.length} sub-goal${task.sub_goals.length === 1 ? "" : "s"}`;
}

async function loadGoals(scene = state.status?.scene ?? ui.scene.value): Promise<void> {
  if (!scene) return;
  try {
    const goals = await getJson<Goal[]>(`/api/goals${query({ scene })}`);
    state.goals = goals;
    renderGallery();
  } catch (e) {
    log.error((e as Error).message);
  }
}

function goalRefOf(goal: Goal): GoalRef {
  // the start command names a gallery goal by its task id or episode id
  if (goal.source === "task") return { source: "task", id: goal.task };
  return { source: "episode", id: goal.id.replace(/^episode:/, "") };
}

function sameGoal(a: GoalRef | null, b: GoalRef | null): boolean {
  if (!a || !b) return a === b;
  if (a.source !== b.source) return false;
  return a.source === "current" || (a as { id: string }).id === (b as { id: string }).id;
}

/** Sets each thumbnail's image one after another, so that their slow renders never hold up a
 * request the page needs (a browser keeps few connections to a host, the server two workers). */
let thumbnailRound = 0;
function loadThumbnailsInTurn(images: HTMLImageElement[]): void {
  const round = ++thumbnailRound;
  const next = (i: number): void => {
    if (round !== thumbnailRound || i >= images.length) return;
    const img = images[i]!;
    const done = () => next(i + 1);
    img.addEventListener("load", done, { once: true });
    img.addEventListener("error", done, { once: true });
    img.src = img.dataset["src"] ?? "";
  };
  next(0);
}

/** The scene's task goals, then the few most recent episodes' ends (the list is newest first). */
function galleryGoals(): Goal[] {
  const tasks = state.goals.filter((g) => g.source === "task");
  const episodes = state.goals.filter((g) => g.source !== "task").slice(0, kRecentEpisodeGoals);
  return [...tasks, ...episodes];
}

function renderGallery(): void {
  const images: HTMLImageElement[] = [];
  const items = galleryGoals().map((goal) => {
    const ref = goalRefOf(goal);
    const pressed = sameGoal(state.goal, ref);
    const label = goal.source === "task" ? `task ${goal.task}` : `episode of ${goal.task}`;
    const button = el(
      "button",
      {
        type: "button",
        class: "thumb",
        "aria-pressed": String(pressed),
        "data-goal-id": goal.id,
        "data-testid": "goal-thumb",
        "data-source": goal.source,
        title: `${label}: "${goal.instruction}"`,
      },
      el("img", { "data-src": goal.url, alt: "", width: 72, height: 72 }),
      el("span", { class: "thumb-label" }, goal.source === "task" ? goal.task : `recent: ${goal.task}`),
    );
    button.setAttribute("aria-label", `Goal: ${label}, "${goal.instruction}"`);
    button.addEventListener("click", () => selectGoal(ref, `${label}`));
    const img = button.querySelector("img")!;
    img.addEventListener("error", () => button.classList.add("broken"), { once: true });
    images.push(img);
    return el("li", {}, button);
  });
  if (state.goal?.source === "current" && state.currentGoalThumb) {
    items.unshift(
      el(
        "li",
        {},
        el(
          "button",
          { type: "button", class: "thumb", "aria-pressed": "true", "aria-label": "Goal: current view", disabled: true },
          el("img", { src: state.currentGoalThumb, alt: "", width: 72, height: 72 }),
          el("span", { class: "thumb-label" }, "current view"),
        ),
      ),
    );
  }
  ui.gallery.replaceChildren(...items);
  loadThumbnailsInTurn(images);
  if (items.length === 0) ui.gallery.append(el("li", { class: "hint" }, "no goal images for this scene"));
  ui.goalNone.setAttribute("aria-pressed", String(state.goal === null));
  ui.goalCurrent.setAttribute("aria-pressed", String(state.goal?.source === "current"));
}

/** A picked goal is what conditions the episode: a policy switches to goal conditioning
 * (where it takes goals), and no goal switches it back to language. */
function selectGoal(goal: GoalRef | null, label: string): void {
  state.goal = goal;
  ui.goalSelected.textContent = label;
  ui.goalSelected.dataset["source"] = goal?.source ?? "";
  if (goal && !ui.conditioningGoal.disabled) ui.conditioningGoal.checked = true;
  if (!goal && !ui.conditioningLanguage.disabled) ui.conditioningLanguage.checked = true;
  ui.goalTask.textContent = goalTask() || "\u2014";
  renderGallery();
  renderStartSummary();
}

// --- commands ------------------------------------------------------------------------------

function seedValue(): number | undefined {
  const text = ui.seed.value.trim();
  if (text === "") return undefined;
  const seed = Number(text);
  if (!Number.isInteger(seed) || seed < 0) {
    log.error(`seed '${text}' is not a non-negative integer`);
    return NaN;
  }
  return seed;
}

function reset(scene: string, task: string | undefined): void {
  const seed = seedValue();
  if (Number.isNaN(seed)) return;
  const command: Command = { type: "reset", scene };
  if (task) command.task = task;
  if (seed !== undefined) command.seed = seed;
  if (send(command)) {
    state.pendingReset = { scene, task, untilMs: performance.now() + 15000 };
    log.add("info", `reset: ${scene}${task ? ` / ${task}` : ""}${seed !== undefined ? `, seed ${seed}` : ", next seed"}`);
    teleop.resetGripper();
  }
}

function selectedDriver(): string {
  return document.querySelector<HTMLInputElement>('input[name="driver"]:checked')?.value ?? "teleop";
}

/** Where the episode begins: from a reset of the seed (the box's, else the one in use) unless
 * the operator asks for here; false when the seed box holds no seed. */
function startFrom(command: StartCommand): boolean {
  if (ui.fromHere.checked) {
    command.from = "here";
    return true;
  }
  const seed = seedValue();
  if (Number.isNaN(seed)) return false;
  command.from = "reset";
  if (seed !== undefined) command.seed = seed;
  return true;
}

function sendStart(command: StartCommand, what: string): void {
  hideChooser();
  state.lastStart = command;
  if (send(command)) {
    log.add("info", `start ${what}${command.from === "here" ? ", from here" : ""}`);
    if (command.driver === "teleop") focusStage(true);
  }
}

function start(): void {
  const driver = selectedDriver();
  if (driver === "policy") return startPolicy();
  const command: StartCommand = { type: "start", driver };
  const instruction = ui.instruction.value.trim();
  if (instruction) command.instruction = instruction;
  if (state.goal) command.goal = state.goal;
  if (!startFrom(command)) return;
  sendStart(command, `${driver}${instruction ? `: "${instruction}"` : ""}${state.goal ? ` with goal ${state.goal.source}` : ""}`);
}

function startPolicy(): void {
  const policy = selectedPolicy();
  if (!policy) {
    log.error("no checkpoint selected");
    return;
  }
  const conditioning = selectedConditioning();
  const command: StartCommand = { type: "start", driver: "policy", policy: policy.id, conditioning };
  const instruction = ui.instruction.value.trim();
  // a goal episode is labelled with its goal task's instruction
  if (conditioning === "language" && instruction) command.instruction = instruction;
  if (conditioning === "goal") command.goal_task = goalTask();
  if (!startFrom(command)) return;
  sendStart(command, `policy ${policy.id} on ` +
    (conditioning === "goal" ? `the goal of ${command.goal_task}` : `"${instruction}"`));
}

/** Whether the scene's tasks say this sentence (an instruction or a paraphrase), as the station
 * matches it: case, spacing and a final full stop aside. */
function isTaskSentence(text: string): boolean {
  const norm = (s: string) => s.trim().replace(/\s+/g, " ").replace(/[.!]+$/, "").toLowerCase();
  const wanted = norm(text);
  return state.tasks.some((t) => norm(t.instruction) === wanted || t.paraphrases.some((p) => norm(p) === wanted));
}

/** Exactly what Start will run: driver, what conditions it, and where it begins. */
function renderStartSummary(): void {
  const driver = selectedDriver();
  const instruction = ui.instruction.value.trim();
  const task = ui.task.value;
  const seed = ui.seed.value.trim() || String(state.status?.seed ?? "?");
  const where = ui.fromHere.checked ? "from where the world is now" : `from a fresh reset of seed ${seed}`;
  let what: string;
  let asks = false;
  if (driver === "policy") {
    const policy = selectedPolicy();
    if (selectedConditioning() === "goal") {
      what = `policy ${policy?.id ?? "?"} heads for the goal of task ${goalTask() || "?"}`;
      if (state.goal && state.goal.source !== "task") what += " (a policy takes a task's goal; this picture is not one)";
    } else {
      what = `policy ${policy?.id ?? "?"} reads \u201C${instruction || "?"}\u201D`;
      asks = instruction !== "" && !isTaskSentence(instruction);
    }
  } else {
    what = driver === "expert" ? `the scripted expert does ${task || "?"}` : `a teleop demo of ${task || "?"}`;
    if (instruction) what += `, labelled \u201C${instruction}\u201D`;
    if (state.goal) what += `, with goal image ${ui.goalSelected.textContent}`;
    asks = instruction !== "" && !isTaskSentence(instruction);
  }
  const text = `Start: ${what}, ${where}.` + (asks ? " No task says this sentence: Start asks which task it is." : "");
  // every status redraws it: a live region written again is announced again
  if (ui.startSummary.textContent === text) return;
  ui.startSummary.textContent = text;
  ui.startSummary.dataset["asks"] = String(asks);
}

// --- the task a sentence means -------------------------------------------------------------

function showChooser(event: ChooseTaskEvent): void {
  const command = state.lastStart;
  ui.chooserQuestion.textContent =
    `\u201C${event.instruction}\u201D is no task's instruction in scene ${event.scene}. ` +
    `Which task is it? (nearest first, by ${event.candidates[0]?.ranked_by ?? "?"})`;
  ui.chooserList.replaceChildren(
    ...event.candidates.map((c) => {
      const button = el(
        "button",
        { type: "button", class: "small", "data-task": c.task, "data-testid": "choose-task", title: c.instruction },
        c.task,
      );
      button.addEventListener("click", () => {
        if (command) sendStart({ ...command, task: c.task }, `"${event.instruction}" as task ${c.task}`);
      });
      return el("li", {}, button, el("span", { class: "hint" }, ` \u201C${c.instruction}\u201D \u00b7 ${fmt(c.similarity, 2)}`));
    }),
  );
  ui.runUnscored.onclick = () => {
    if (command) sendStart({ ...command, unscored: true }, `"${event.instruction}" unscored`);
  };
  ui.chooser.hidden = false;
  ui.chooser.dataset["instruction"] = event.instruction;
  log.add("warn", `"${event.instruction}" names no task: choose its task or run it unscored`);
  ui.chooserList.querySelector<HTMLButtonElement>("button")?.focus();
}

function hideChooser(): void {
  ui.chooser.hidden = true;
  ui.chooser.dataset["instruction"] = "";
}

/** Moves focus to the camera view so the teleop keys act; never out of a text field unasked. */
function focusStage(force = false): void {
  if (!force && isTextEntry(document.activeElement)) return;
  ui.stage.focus({ preventScroll: true });
}

function demoCommand(type: "save_demo" | "discard_demo" | "rerecord_demo"): void {
  if (state.status?.episode?.driver !== "teleop") {
    log.add("warn", `${type.replace("_", " ")}: no teleop demo is running`);
    return;
  }
  if (send({ type })) log.add("info", type.replace("_", " "));
}

const teleop = new Teleop({
  send(action) {
    const seq = ++state.teleopSeq;
    if (send({ type: "teleop", seq, action })) {
      state.teleopSent.set(seq, performance.now());
      // forget commands the stream never acknowledged
      if (state.teleopSent.size > 100) state.teleopSent.delete(state.teleopSent.keys().next().value!);
    }
  },
  canSend() {
    const driver = state.status?.episode?.driver;
    return mayCommand() && (driver === undefined || driver === "teleop");
  },
  speeds() {
    return {
      translation_m: Number(ui.speedTranslation.value),
      rotation_rad: Number(ui.speedRotation.value),
    };
  },
  onDemoKey(key) {
    if (state.status?.episode?.driver !== "teleop") return;
    demoCommand(key === "save" ? "save_demo" : key === "discard" ? "discard_demo" : "rerecord_demo");
  },
  onGripper(open) {
    ui.gripperCmd.textContent = open ? "open" : "closed";
    ui.gripperCmd.dataset["open"] = String(open);
  },
  onHeld(codes) {
    for (const cell of document.querySelectorAll<HTMLElement>("[data-keys]")) {
      const keys = (cell.dataset["keys"] ?? "").split(" ");
      cell.classList.toggle("held", keys.some((k) => codes.has(k)));
    }
  },
});
teleop.onGamepad = (name) => {
  ui.gamepad.textContent = name ?? "none";
  if (name) log.add("info", `gamepad connected: ${name}`);
};

function renderSpeeds(): void {
  ui.speedTranslationValue.textContent = `${Number(ui.speedTranslation.value).toFixed(3)} m`;
  ui.speedRotationValue.textContent = `${Number(ui.speedRotation.value).toFixed(2)} rad`;
}

function renderStats(): void {
  for (const [camera, view] of views) {
    const s = view.stats();
    // an idle station sends a frame now and then: its rate is not a fault
    const idle = state.status?.mode === "idle" && !state.status.episode;
    const text =
      s.frames === 0
        ? "no frames yet"
        : idle
          ? `idle: nothing moves · ${s.width}x${s.height}`
          : `${s.fps} fps · ${s.width}x${s.height} · seq ${s.last?.seq ?? "—"}` +
            (s.dropped ? ` · ${s.dropped} skipped` : "");
    const node = byId(`stats-${camera}`);
    node.textContent = text;
    node.dataset["fps"] = String(s.fps);
    node.dataset["idle"] = String(idle);
    if (camera === "over_shoulder") {
      const ms = (v: number | null) => (v === null ? "—" : `${Math.round(v)} ms`);
      ui.captureLatency.textContent = ms(s.captureToDrawMs);
      ui.serverLatency.textContent = ms(s.serverMs);
      ui.transitLatency.textContent = ms(s.transitMs);
    }
  }
  ui.rtt.textContent = state.rtt === null ? "—" : `${Math.round(state.rtt)} ms`;
  ui.cmdLatency.textContent = state.cmdLatency === null ? "—" : `${Math.round(state.cmdLatency)} ms`;
}

// --- wiring --------------------------------------------------------------------------------

/** A scene picked: everything of the old scene goes at once, before the new one's tasks come. */
function showSceneLoading(scene: string): void {
  state.pendingReset = { scene, task: undefined, untilMs: performance.now() + 15000 };
  state.tasks = [];
  state.goals = [];
  state.goal = null;
  fillSelect(ui.task, []);
  ui.instruction.value = "";
  state.instructionTask = "";
  ui.paraphrases.replaceChildren();
  ui.taskSet.textContent = `loading the tasks of ${scene}\u2026`;
  ui.health.textContent = [scene, ...ui.health.textContent.split(" \u00b7 ").slice(1)].join(" \u00b7 ");
  selectGoal(null, "none (language only)");
  renderPolicyList(scene);
  refreshButtons();
}

ui.scene.addEventListener("change", async () => {
  const scene = ui.scene.value;
  showSceneLoading(scene);
  const tasks = await loadTasks(scene);
  const first = tasks[0]?.id;
  reset(scene, first);
  void loadGoals(scene);
});
ui.task.addEventListener("change", () => {
  prefillInstruction(ui.task.value);
  reset(ui.scene.value, ui.task.value);
});
ui.reset.addEventListener("click", () => reset(ui.scene.value, ui.task.value || undefined));
for (const radio of document.querySelectorAll<HTMLInputElement>('input[name="driver"], input[name="conditioning"]')) {
  radio.addEventListener("change", () => {
    renderPolicyOptions();
    renderStartSummary();
  });
}
// language conditioning reads the instruction: a picked goal no longer applies
ui.conditioningLanguage.addEventListener("change", () => {
  if (ui.conditioningLanguage.checked && state.goal) selectGoal(null, "none (language only)");
});
ui.instruction.addEventListener("input", () => {
  hideChooser();
  renderStartSummary();
});
ui.seed.addEventListener("input", renderStartSummary);
ui.fromHere.addEventListener("change", renderStartSummary);
ui.chooserCancel.addEventListener("click", () => {
  hideChooser();
  log.add("info", "start cancelled: no task chosen");
});
ui.policy.addEventListener("change", () => {
  renderPolicyOptions();
  void loadTrainingCurve();
});
ui.start.addEventListener("click", start);
ui.stop.addEventListener("click", () => {
  if (send({ type: "stop" })) log.add("info", "stop");
});
ui.saveDemo.addEventListener("click", () => demoCommand("save_demo"));
ui.discardDemo.addEventListener("click", () => demoCommand("discard_demo"));
ui.rerecordDemo.addEventListener("click", () => demoCommand("rerecord_demo"));
ui.goalNone.addEventListener("click", () => selectGoal(null, "none (language only)"));
ui.goalCurrent.addEventListener("click", () => {
  state.currentGoalThumb = views.get("over_shoulder")!.snapshot();
  selectGoal({ source: "current" }, "current view");
});
ui.takeControl.addEventListener("click", () => {
  if (send({ type: "take_control" })) log.add("info", "take control");
});
ui.releaseControl.addEventListener("click", () => {
  if (send({ type: "release_control" })) log.add("info", "release control");
});
ui.operatorName.value = identity.name;
ui.token.value = identity.token;
ui.helloForm.addEventListener("submit", (e) => {
  e.preventDefault();
  identity.name = ui.operatorName.value.trim();
  identity.token = ui.token.value;
  sendHello();
  log.add("info", `hello as ${identity.name || "(no name)"}${identity.token ? " with token" : ""}`);
});
ui.speedTranslation.addEventListener("input", renderSpeeds);
ui.speedRotation.addEventListener("input", renderSpeeds);
ui.instruction.addEventListener("keydown", (e) => {
  // Enter in the instruction box starts, as in a one-line form
  if (e.key === "Enter" && !ui.start.disabled) {
    e.preventDefault();
    start();
  }
});
window.addEventListener("unhandledrejection", (e) => {
  const reason = e.reason instanceof ApiError || e.reason instanceof Error ? e.reason.message : String(e.reason);
  log.error(reason);
});

renderSpeeds();
renderControl();
refreshButtons();
teleop.start();
void loadHealth().then(loadScenes).then(prefetchTasks);
connect();
window.setInterval(ping, kPingPeriodMs);
window.setInterval(renderStats, 500);
window.setInterval(() => void loadHealth(), kHealthPeriodMs);
