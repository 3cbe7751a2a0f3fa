// The station's REST and WebSocket contract (docs/api.md) as TypeScript types, and the
// small fetch layer every page shares.

/** `GET /api/health`. */
export interface Health {
  ok: boolean;
  scene: string;
  uptime_s: number;
  viewers: number;
  egl: string;
  stream: StreamInfo;
  token_required: boolean;
  /** The first loaded checkpoint's id (see `policies`). */
  policy: string | null;
  /** Ids of every loaded checkpoint, in --policy order. */
  policies: string[];
  recordings: string;
  /** Whether the recordings folder can take another episode (docs/api.md). */
  storage?: { ok: boolean; free_bytes: number; problem: string | null; last_failure: string | null };
  connections?: number;
  warnings?: string[];
  /** What opening the recordings found (docs/api.md). */
  store_opened?: StoreOpened;
}

/** `store_opened` of `GET /api/health`: how the index was brought in line with the folder. */
export interface StoreOpened {
  indexed: number;
  removed: number;
  temporaries_deleted: number;
  unreadable: string[];
  database_recovered: string | null;
}

/** What a person should know of how the store was opened, or null when it was unremarkable. */
export function storeOpenedNotice(opened: StoreOpened | undefined): string | null {
  if (!opened) return null;
  const parts: string[] = [];
  if (opened.database_recovered) {
    parts.push(`The episode index was rebuilt from the files: ${opened.database_recovered}.`);
  }
  if (opened.unreadable.length > 0) {
    const n = opened.unreadable.length;
    const shown = opened.unreadable.slice(0, 3).join("; ");
    const what = n === 1 ? "1 file is not a readable episode" : `${n} files are not readable episodes`;
    parts.push(`${what}; left out of the index: ${shown}${n > 3 ? "; ..." : ""}`);
  }
  return parts.length ? parts.join(" ") : null;
}

export type Conditioning = "language" | "goal";

/** One entry of `GET /api/policies`: a checkpoint the station loaded. */
export interface PolicyInfo {
  id: string;
  /** The driver name its episodes are recorded with, `policy:<id>` (`remote:<id>` for a remote one). */
  driver: string;
  path?: string;
  /** A checkpoint's method, or `remote:openvla` / `remote:octo` for a policy served elsewhere. */
  method: string;
  /** `state`, `pixels`, or `remote`. */
  mode: string;
  /** The scene it was trained on; null for a remote policy (any scene). */
  scene: string | null;
  /** A remote policy's server. */
  url?: string;
  conditionings: Conditioning[];
  /** Whether the method has phi, so alignment and the nearest goal are shown. */
  alignment: boolean;
  step: number;
  steps: number;
  tasks: string[];
  episodes: number;
  created_at: string;
  metrics: string | null;
  metrics_url: string | null;
  /** The checkpoint's own metadata (config, vocabulary, data fingerprint, ...). */
  checkpoint: Record<string, unknown>;
}

/** One line of `GET /api/policies/{id}/metrics`; terms a method lacks are absent. */
export interface MetricsLine {
  step: number;
  loss: number;
  learning_rate: number;
  samples_per_s: number;
  elapsed_s: number;
  bc_language?: number;
  bc_goal?: number;
  nce_temporal?: number;
  nce_task?: number;
  accuracy_temporal?: number;
  accuracy_task?: number;
  awr_weight?: number;
}

export interface StreamInfo {
  width: number;
  height: number;
  fps: number;
}

/** One entry of `GET /api/scenes`. */
export interface Scene {
  name: string;
  objects: string[];
  tasks: number;
}

/** One entry of `GET /api/tasks?scene=S`. */
export interface Task {
  id: string;
  scene: string;
  set: string;
  compositional: boolean;
  instruction: string;
  paraphrases: string[];
  step_limit: number;
  sub_goals: string[];
}

/** One entry of `GET /api/goals?scene=S`. */
export interface Goal {
  id: string;
  source: "task" | "episode";
  scene: string;
  task: string;
  instruction: string;
  url: string;
}

export interface SubGoal {
  description: string;
  met: boolean;
  /** When not met: why, as far as the predicate can tell. */
  why_not?: string;
}

export type ScoreLabel = "success" | "partial" | "fail";

export interface HumanScore {
  label: ScoreLabel;
  note: string;
  scorer: string;
  scored_at: string;
}

/** How an episode started: a staged start's tasks, an arm start, DART noise. */
export interface EpisodeStart {
  /** Tasks whose goals the start set up; empty for an ordinary start. */
  staged_tasks: string[];
  /** The scripted expert set them up by doing those tasks, rather than by placing objects. */
  staged_by_expert: boolean;
  /** The expert put things down at spots drawn from the seed. */
  random_placement: boolean;
  arm_started_away: boolean;
  /** Metres of DART noise the recorded actions were executed with; 0 for none. */
  action_noise_m: number;
}

/** An episode as `GET /api/episodes` lists it. */
export interface EpisodeSummary {
  id: string;
  scene: string;
  task: string;
  instruction: string;
  driver: string;
  checkpoint: string | null;
  /** How a policy episode was conditioned; null for teleop and expert episodes. */
  conditioning: Conditioning | null;
  kind: "demo" | "eval";
  /** The `station eval` run the episode belongs to; null for episodes of no run. */
  suite_run: string | null;
  seed: number;
  started_at: string;
  wall_s: number;
  steps: number;
  /**
   * False for an unscored episode (run from a sentence that is no task's instruction): it has
   * no automatic score, and `success` and `partial` are null. Absent means scored.
   */
  scored?: boolean;
  success: boolean | null;
  partial: number | null;
  sub_goals: SubGoal[];
  /** Which version of the success predicates gave `success` and `partial`. */
  predicate_version: number;
  /** The score recorded with the episode, when `success` is a later rescore. */
  recorded_score: { predicate_version: number; success: boolean; partial: number } | null;
  error: string | null;
  has_goal_image: boolean;
  cameras: string[];
  frame_width: number;
  frame_height: number;
  /** Control steps per second; frame i of the replay video is at i / control_hz s. */
  control_hz?: number;
  /** The physics engine that simulated it. */
  physics: "mujoco" | "bullet";
  /** How the episode started and its actions ran (episode file attribute `start`). */
  start: EpisodeStart;
  human: HumanScore | null;
}

export interface EpisodeList {
  episodes: EpisodeSummary[];
  count: number;
}

/** `GET /api/episodes/{id}`: the summary plus the trajectory (T steps, T+1 states). */
export interface EpisodeDetail extends EpisodeSummary {
  actions: number[][];
  proprio: number[][];
  rewards: number[];
  sub_goals_met: number[][];
  step_wall_s: number[];
  human_scores: HumanScore[];
  /** A policy's chained plan or waypoint route, as it ran; null where it read its conditioning
   * whole. */
  plan: ChainedPlan | null;
}

/** `POST /api/episodes/{id}/scores` answers with the stored score. */
export interface StoredScore extends HumanScore {
  episode_id: string;
}

/** One entry of `GET /api/stats`. */
export interface Stat {
  scene: string;
  task: string;
  driver: string;
  episodes: number;
  successes: number;
  rate: number;
  mean_partial: number;
  human_scored: number;
  human_successes: number;
}

// --- evaluation runs (`station eval`, kept in the store) --------------------------------------

/** A checkpoint an evaluation run drove: one arm of its comparison. */
export interface SuiteCheckpoint {
  id: string;
  /** The arm's name in the table: "tra", "lcbc", ... */
  method: string;
  scene: string;
  step: number;
  path: string;
}

/** One entry of `GET /api/suites`: a run whose table the store keeps. */
export interface SuiteRun {
  run_id: string;
  /** The suite names and SCENE:TASK items it was asked for. */
  suite: string[];
  first_seed: number;
  seeds: number;
  /** Which instructions the language-conditioned episodes read ("task", "paraphrases", ...). */
  instructions: string;
  conditionings: Conditioning[];
  methods: string[];
  checkpoints: SuiteCheckpoint[];
  episodes: number;
  error?: undefined;
}

/** An entry of `GET /api/suites` whose table could not be read. */
export interface SuiteRunError {
  run_id: string;
  error: string;
}

/** `GET /api/suites`: newest first. */
export interface SuiteList {
  runs: (SuiteRun | SuiteRunError)[];
}

/**
 * Success of one method with one conditioning on one task, or on a whole set when `task` is
 * absent (or empty).
 */
export interface SuiteCell {
  /** The paper's evaluation set: "A one-step", "B task concatenation", ... or "training". */
  set: string;
  task?: string;
  method: string;
  conditioning: Conditioning;
  episodes: number;
  successes: number;
  /** successes / episodes, in [0, 1]. */
  success_rate: number;
  /** Wilson 95% interval of the success rate, [low, high] in [0, 1]. */
  wilson95: [number, number];
  /** Mean partial success in [0, 1]. */
  mean_partial: number;
  /**
   * A set's cell only: its tasks have unequal episodes (an unfinished run, or runs of several
   * seed ranges combined), so its rate and Fisher test weigh each task by its episodes.
   */
  tasks_unequal?: boolean;
}

/** Fisher's exact test (two-sided) of the reference method against a baseline on one set. */
export interface SuiteComparison {
  set: string;
  conditioning: Conditioning;
  baseline: string;
  reference: { successes: number; episodes: number };
  baseline_result: { successes: number; episodes: number };
  p_value: number;
  /** p < 0.05. */
  significant: boolean;
}

/** One evaluated episode of a run; `episode_id` is an episode of the same store. */
export interface SuiteOutcome {
  scene: string;
  task: string;
  set: string;
  method: string;
  checkpoint: string;
  conditioning: Conditioning;
  seed: number;
  success: boolean;
  partial: number;
  steps: number;
  episode_id: string;
}

/** What `station eval` was asked for. */
export interface SuiteRequest {
  run_id: string;
  suite: string[];
  /** Checkpoint paths, absolute. */
  checkpoints: string[];
  conditionings: Conditioning[];
  first_seed: number;
  seeds: number;
  instructions: string;
  mode: string;
}

/** `GET /api/suites/{run}`: the run's table in the paper's shape, with every outcome. */
export interface SuiteTable {
  run_id: string;
  /** The method every other is tested against. */
  reference: string;
  /** In order of first appearance, the reference first. */
  methods: string[];
  /** Language before goal, those present only. */
  conditionings: Conditioning[];
  /** By set, task, conditioning, method. */
  tasks: SuiteCell[];
  /** By set, conditioning, method. */
  sets: SuiteCell[];
  /** By set, conditioning, baseline. */
  comparisons: SuiteComparison[];
  request: SuiteRequest;
  episodes: number;
  checkpoints: SuiteCheckpoint[];
  outcomes: SuiteOutcome[];
  /** The table as `station eval` printed it. */
  markdown: string;
}

// --- the evaluation queue (`/api/jobs`) --------------------------------------------------

export type JobState = "queued" | "evaluating" | "completed" | "failed" | "cancelled";

/** What `POST /api/jobs` takes (the record's `request` is it, normalised, without `submitted_by`). */
export interface JobRequest {
  /** A suite name (`compositional`, `one-step`, `training`) or `SCENE:TASK,...`. */
  suite: string;
  /** Ids of `GET /api/policies`. */
  policies: string[];
  /** Specs of policies served elsewhere that passed `POST /api/policies/test`. */
  remote_policies?: string[];
  /** "A-B", both included; the server's default is 1000-1019. */
  seeds: string;
  conditioning: Conditioning | "both";
  /** The tasks' own sentences, their paraphrases, or a sentence per line of a task. */
  instructions: "task" | "paraphrases" | { task: string; instruction: string }[];
  physics: "mujoco" | "bullet";
  submitted_by?: string;
}

/** What `POST /api/policies/test` found of a remote policy. */
export interface ConnectionTest {
  ok: boolean;
  spec: string;
  name: string;
  protocol?: string;
  latency_ms?: number;
  action?: number[];
  error?: string;
}

/** One job of the queue, as `GET /api/jobs/{id}` and the `job` event give it. */
export interface JobRecord {
  /** "job-000001". */
  id: string;
  state: JobState;
  request: JobRequest;
  submitted_by: string;
  /** ISO 8601 UTC; "" until it happens. */
  submitted_at: string;
  started_at: string;
  ended_at: string;
  /** Episodes planned, done so far, and successful so far. */
  episodes: number;
  done: number;
  successes: number;
  /** Seconds left, estimated from this attempt's episodes; null before the first has ended. */
  eta_s: number | null;
  attempts: number;
  /** Why it failed (the end of `station eval`'s output); "" otherwise. */
  error: string;
  /** Its suite run: the Episodes page's suite view shows it (`episodes.html?run=ID`). */
  run_id: string;
  where: "local" | "slurm";
}

/** `GET /api/jobs`: newest first. */
export interface JobList {
  jobs: JobRecord[];
  count: number;
}

// --- the arena (`/api/arena`) and its leaderboard -----------------------------------------

export type ComparisonState = "running" | "ready" | "judged" | "failed";
export type Side = "A" | "B";
export type Preference = Side | "tie";

/** What the automatic score said of one side's episode. */
export interface SideOutcome {
  success: boolean;
  partial: number;
  steps: number;
  error: string;
}

export interface Verdict {
  score_a: number;
  score_b: number;
  preference: Preference;
  note: string;
  evaluator: string;
  judged_at: string;
}

/**
 * A blind A/B comparison. Until it is judged the server leaves out `assignment` and `episodes`
 * (which name the policies); a page must not show either before the verdict.
 */
export interface Comparison {
  /** "cmp-000001". */
  id: string;
  state: ComparisonState;
  scene: string;
  task: string;
  conditioning: Conditioning;
  /** What both were told (language); "" for a goal comparison. */
  instruction: string;
  seed: number;
  evaluator: string;
  created_at: string;
  /** Filled in once both episodes have run. */
  automatic: Partial<Record<Side, SideOutcome>>;
  error: string;
  assignment?: Record<Side, string>;
  episodes?: Record<Side, string>;
  verdict?: Verdict;
}

export interface ComparisonList {
  comparisons: Comparison[];
  count: number;
}

/** What `POST /api/arena` takes. */
export interface ComparisonRequest {
  scene: string;
  task: string;
  conditioning: Conditioning;
  instruction?: string;
  seed?: number;
  evaluator: string;
}

/** What `POST /api/arena/{id}/verdict` takes. */
export interface VerdictRequest {
  score_a: number;
  score_b: number;
  preference: Preference;
  note: string;
  evaluator: string;
}

/** One policy of a leaderboard, strongest first. */
export interface BoardRow {
  policy: string;
  /** Bradley-Terry log-strength, centred (the board's strengths sum to 0). */
  strength: number;
  standard_error: number;
  /** strength +- 1.96 standard errors. */
  interval: [number, number];
  comparisons: number;
  wins: number;
  losses: number;
  ties: number;
  /** Of its arena episodes, in [0, 1]. */
  automatic_success_rate: number;
  episodes: number;
  /** The evaluators' 0-100 scores of its episodes, averaged. */
  mean_human_score: number;
}

export interface Board {
  comparisons: number;
  converged: boolean;
  /** Davidson's tie parameter nu; 0 when no comparison was a tie. */
  tie_parameter: number;
  policies: BoardRow[];
}

/** `GET /api/leaderboard[?scene=S]`. */
export interface Leaderboard {
  method: string;
  overall: Board;
  scenes: Record<string, Board>;
}

// --- WebSocket -----------------------------------------------------------------------------

/** The JSON header of a binary frame message. */
export interface FrameHeader {
  camera: string;
  seq: number;
  width: number;
  height: number;
  sim_step: number;
  sim_time_s: number;
  ee: [number, number, number];
  gripper: number;
  cmd_seq: number;
  captured_ms: number;
  sent_ms: number;
}

export interface WelcomeEvent {
  type: "welcome";
  viewer: number;
  token_required: boolean;
  scene: string;
  stream: StreamInfo;
  limits: { max_translation_m: number; max_rotation_rad: number };
}

export interface ControlEvent {
  type: "control";
  holder: number | null;
  you: boolean;
}

/** What status says of the policy driving an episode. */
export interface PolicyTelemetry {
  checkpoint: string;
  method: string;
  conditioning: Conditioning;
  goal_task: string | null;
  /** Policy::act of the last step, and the episode's mean and maximum, ms. */
  inference_ms: number | null;
  mean_inference_ms: number | null;
  max_inference_ms: number | null;
  /** Alignment and nearest-goal work of the last step beside the inference, ms. */
  telemetry_ms: number | null;
  /** phi(s_t) . z per step so far (cosine); null where the method has no phi. */
  alignment: (number | null)[];
  nearest_goal: string | null;
  nearest_goal_similarity: number | null;
  gallery_goals: number;
  /** A composite instruction carried out clause by clause, or a goal reached by way of
   * waypoints; null when read whole or headed for straight. */
  plan: ChainedPlan | null;
}

/** One switch of a plan: from `left` to `text` (clause -1: none left) before `step`. A
 * chained instruction's reasons are start, done and step limit; a goal's waypoints' start,
 * reached, replanned and straight (to the goal itself). */
export interface PlanEvent {
  step: number;
  clause: number;
  text: string;
  reason: "start" | "done" | "step limit" | "reached" | "replanned" | "straight";
  left: string;
  score: number;
}

/** The clauses of a composite instruction (stages in order, a stage's clauses in any order),
 * or a goal's waypoints (the latest path's, then "the goal"; instruction ""). */
export interface ChainedPlan {
  kind: "clauses" | "waypoints";
  instruction: string;
  stages: string[][];
  events: PlanEvent[];
}

/** What a plan was acting on at `step` (the frame before action `step`): the latest switch at
 * or before it, or null before the first. */
export function planAt(plan: ChainedPlan, step: number): PlanEvent | null {
  let at: PlanEvent | null = null;
  for (const e of plan.events) {
    if (e.step > step) break;
    at = e;
  }
  return at;
}

export interface LiveEpisode {
  driver: string;
  kind: string;
  task: string;
  instruction: string;
  step: number;
  step_limit: number;
  goal: boolean;
  /** False: run without an automatic score (its sentence named no task). */
  scored: boolean;
  /** Whether it began where the world was left rather than from a reset. */
  from_here: boolean;
  policy: PolicyTelemetry | null;
}

export interface StatusEvent {
  type: "status";
  scene: string;
  task: string;
  seed: number;
  step: number;
  time_s: number;
  mode: "idle" | "teleop" | "expert" | "policy";
  ee: [number, number, number];
  gripper: number;
  render_fps?: number;
  viewers?: number;
  episode: LiveEpisode | null;
  progress: { success: boolean; partial: number; sub_goals: SubGoal[] } | null;
  /** Why an episode started now could not be saved (a full recordings folder); null when it could. */
  recording_problem?: string | null;
}

export interface EpisodeStartedEvent {
  type: "episode_started";
  driver: string;
  kind: string;
  task: string;
  instruction: string;
  seed: number;
  scored: boolean;
  from_here: boolean;
  checkpoint: string | null;
  conditioning: Conditioning | null;
  goal_task: string | null;
}

export interface EpisodeEndedEvent {
  type: "episode_ended";
  reason: string;
  saved: boolean;
  id: string | null;
  driver: string;
  task: string;
  instruction: string;
  scored: boolean;
  from_here: boolean;
  /** Null for an unscored episode. */
  success: boolean | null;
  partial: number | null;
  steps: number;
  error: string | null;
  policy: {
    checkpoint: string;
    conditioning: Conditioning;
    goal_task: string | null;
    inferences: number;
    mean_inference_ms: number | null;
    max_inference_ms: number | null;
  } | null;
}

export interface RecordedEvent {
  type: "recorded";
  id: string;
  task: string;
  driver: string;
  success: boolean;
}

export interface ErrorEvent {
  type: "error";
  message: string;
  command: string | null;
}

export interface PongEvent {
  type: "pong";
  t: number;
}

/** The answer to a start whose sentence is no task's instruction: nothing started; the
 * scene's tasks, nearest the sentence first, for the operator to say which it is. */
export interface ChooseTaskEvent {
  type: "choose_task";
  instruction: string;
  scene: string;
  candidates: { task: string; instruction: string; similarity: number; ranked_by: string }[];
}

/** Every change of an evaluation job, its progress included. */
export interface JobEvent {
  type: "job";
  job: JobRecord;
}

/** Every change of an arena comparison, as `GET /api/arena/{id}` shows it (blind until judged). */
export interface ArenaEvent {
  type: "arena";
  comparison: Comparison;
}

export type ServerEvent =
  | WelcomeEvent
  | JobEvent
  | ArenaEvent
  | ChooseTaskEvent
  | ControlEvent
  | StatusEvent
  | EpisodeStartedEvent
  | EpisodeEndedEvent
  | RecordedEvent
  | ErrorEvent
  | PongEvent;

/** What the start command's goal names: a gallery entry, or the current view. */
export type GoalRef =
  | { source: "task"; id: string }
  | { source: "episode"; id: string }
  | { source: "current" };

export type Command =
  | { type: "hello"; token?: string; name?: string }
  | { type: "take_control" }
  | { type: "release_control" }
  | { type: "reset"; scene?: string; task?: string; seed?: number }
  | { type: "teleop"; seq: number; action: number[] }
  | {
      type: "start";
      driver: string;
      instruction?: string;
      goal?: GoalRef;
      policy?: string;
      conditioning?: Conditioning;
      goal_task?: string;
      /** The task the sentence is, where it is no task's instruction (a choose_task answer). */
      task?: string;
      /** Run without an automatic score (the other choose_task answer). */
      unscored?: boolean;
      /** "reset" (the default): from the seed's start; "here": where the world is. */
      from?: "reset" | "here";
      seed?: number;
    }
  | { type: "stop" }
  | { type: "save_demo" }
  | { type: "discard_demo" }
  | { type: "rerecord_demo" }
  | { type: "ping"; t: number };

// --- REST ----------------------------------------------------------------------------------

/** A failed request, with the server's `error` message when it sent one. */
export class ApiError extends Error {
  constructor(
    readonly status: number,
    message: string,
    /** The server's own `error` text alone (what a form shows), or "" when it sent none. */
    readonly detail = "",
  ) {
    super(message);
    this.name = "ApiError";
  }
}

/** What a form shows of a failed request: the server's reason where it gave one. */
export function errorText(e: unknown): string {
  if (e instanceof ApiError) return e.detail || e.message;
  return e instanceof Error ? e.message : String(e);
}

const TOKEN_KEY = "tra.token";
const NAME_KEY = "tra.name";

/** The operator's token and name, kept in localStorage so both pages share them. */
export const identity = {
  get token(): string {
    return localStorage.getItem(TOKEN_KEY) ?? "";
  },
  set token(value: string) {
    localStorage.setItem(TOKEN_KEY, value);
  },
  get name(): string {
    return localStorage.getItem(NAME_KEY) ?? "";
  },
  set name(value: string) {
    localStorage.setItem(NAME_KEY, value);
  },
};

/** Whether the station wants a token on what changes something (`GET /api/health`). */
/** The scenes that have tasks, and the one the station shows now (else the first of them). */
export async function scenesWithTasks(): Promise<{ scenes: Scene[]; current: string | undefined }> {
  const [scenes, health] = await Promise.all([
    getJson<Scene[]>("/api/scenes"),
    getJson<Health>("/api/health").catch(() => null),
  ]);
  const withTasks = scenes.filter((s) => s.tasks > 0);
  return { scenes: withTasks, current: health?.scene ?? withTasks[0]?.name };
}

export async function tokenRequired(): Promise<boolean> {
  return (await getJson<Health>("/api/health")).token_required;
}

/**
 * Takes the `?token=` of the URL the station printed into the stored identity, once, and drops
 * it from the address bar so that it is not bookmarked or passed on with a link.
 */
export function adoptTokenFromUrl(): void {
  const url = new URL(window.location.href);
  const token = url.searchParams.get("token");
  if (token === null) return;
  identity.token = token;
  url.searchParams.delete("token");
  window.history.replaceState(null, "", url.toString());
}

async function request<T>(method: string, path: string, body?: unknown): Promise<T> {
  const headers: Record<string, string> = {};
  // the station wants the JSON content type on whatever changes something, a bodiless DELETE too
  if (body !== undefined || method !== "GET") headers["Content-Type"] = "application/json";
  if (method !== "GET" && identity.token) headers["Authorization"] = `Bearer ${identity.token}`;
  let response: Response;
  try {
    response = await fetch(path, {
      method,
      headers,
      body: body === undefined ? null : JSON.stringify(body),
      cache: "no-store",
    });
  } catch (e) {
    throw new ApiError(0, `${method} ${path}: ${(e as Error).message}`);
  }
  const text = await response.text();
  let parsed: unknown = null;
  if (text) {
    try {
      parsed = JSON.parse(text);
    } catch {
      if (response.ok) throw new ApiError(response.status, `${method} ${path}: answer is not JSON`);
    }
  }
  if (!response.ok) {
    const detail =
      parsed && typeof parsed === "object" && "error" in parsed ? String((parsed as { error: unknown }).error) : "";
    const error = detail || text || response.statusText;
    throw new ApiError(response.status, `${method} ${path}: ${response.status} ${error}`, detail);
  }
  return parsed as T;
}

/** GET a JSON resource; throws ApiError naming the path and the server's message. */
export function getJson<T>(path: string): Promise<T> {
  return request<T>("GET", path);
}

/** POST a JSON body (with the bearer token when one is stored). */
export function postJson<T>(path: string, body: unknown): Promise<T> {
  return request<T>("POST", path, body);
}

/** DELETE a resource (with the bearer token when one is stored); the answer's JSON. */
export function deleteJson<T>(path: string): Promise<T> {
  return request<T>("DELETE", path);
}

/** A query string from the fields that are set, e.g. `?scene=drawer&success=true`. */
export function query(params: Record<string, string | number | undefined | null>): string {
  const search = new URLSearchParams();
  for (const [key, value] of Object.entries(params)) {
    if (value !== undefined && value !== null && value !== "") search.set(key, String(value));
  }
  const text = search.toString();
  return text ? `?${text}` : "";
}

export function frameUrl(episode: string, camera: string, index: number | "last"): string {
  return `/api/episodes/${encodeURIComponent(episode)}/frames/${encodeURIComponent(camera)}/${index}.jpg`;
}
