// The Leaderboard page: the arena's judged comparisons fitted by Bradley-Terry with ties, overall
// and per scene. Each policy's strength with its 95% interval drawn as a small bar on an axis the
// tables share, its comparisons, wins-losses-ties, automatic success of its arena episodes and
// mean human score; the method, and the same tables as Markdown. A verdict anywhere (the
// WebSocket's `arena` events) brings the tables up to date.

import { type Board, type BoardRow, type Leaderboard, adoptTokenFromUrl, errorText, getJson, query } from "./api.js";
import { EventLog, byId, el, fillSelect, fmt, fmtPercent, svg } from "./dom.js";
import { StationEvents } from "./events.js";

adoptTokenFromUrl();

const log = new EventLog(el("ol"), byId("error-banner"));

const ui = {
  status: byId("board-status"),
  scene: byId<HTMLSelectElement>("board-scene"),
  markdown: byId<HTMLAnchorElement>("board-markdown"),
  method: byId("board-method"),
  boards: byId("boards"),
  empty: byId("boards-empty"),
};

const kBarWidth = 180;
const kBarHeight = 18;
const kBarPad = 6;

const state = {
  seq: 0,
  reloadTimer: 0,
};

/** The strength axis every bar shares: -extent to +extent, at least 1, in steps of 0.5. */
function extentOf(boards: Board[]): number {
  let most = 1;
  for (const board of boards) {
    for (const row of board.policies) most = Math.max(most, Math.abs(row.interval[0]), Math.abs(row.interval[1]));
  }
  return Math.ceil(most * 2) / 2;
}

function xOf(value: number, extent: number): number {
  const clamped = Math.max(-extent, Math.min(extent, value));
  return kBarPad + ((clamped + extent) / (2 * extent)) * (kBarWidth - 2 * kBarPad);
}

/** The axis over the bars: -extent, 0 and +extent. */
function axis(extent: number): SVGSVGElement {
  const label = (value: number, anchor: string) =>
    svg("text", { x: xOf(value, extent), y: 10, "text-anchor": anchor, class: "axis" },
      value === 0 ? "0" : `${value > 0 ? "+" : "\u2212"}${Math.abs(value)}`);
  return svg(
    "svg",
    { class: "interval-axis", width: kBarWidth, height: 12, viewBox: `0 0 ${kBarWidth} 12`, "aria-hidden": "true" },
    label(-extent, "start"),
    label(0, "middle"),
    label(extent, "end"),
  );
}

/** A policy's strength as a dot on its 95% interval, with the board's mean (0) marked. */
function intervalBar(row: BoardRow, extent: number): SVGSVGElement {
  const [lo, hi] = row.interval;
  const zero = xOf(0, extent);
  return svg(
    "svg",
    {
      class: "interval-bar",
      width: kBarWidth,
      height: kBarHeight,
      viewBox: `0 0 ${kBarWidth} ${kBarHeight}`,
      role: "img",
      "aria-label": `strength ${fmt(row.strength, 2)}, 95% interval ${fmt(lo, 2)} to ${fmt(hi, 2)}`,
      "data-testid": "interval-bar",
    },
    svg("title", {}, `strength ${fmt(row.strength, 2)} \u00B1 ${fmt(row.standard_error, 2)}; 95% interval ${fmt(lo, 2)} to ${fmt(hi, 2)}`),
    svg("line", { x1: kBarPad, x2: kBarWidth - kBarPad, y1: kBarHeight / 2, y2: kBarHeight / 2, class: "track" }),
    svg("line", { x1: zero, x2: zero, y1: 2, y2: kBarHeight - 2, class: "zero" }),
    svg("rect", {
      x: xOf(lo, extent),
      y: kBarHeight / 2 - 3,
      width: Math.max(1, xOf(hi, extent) - xOf(lo, extent)),
      height: 6,
      rx: 3,
      class: "interval",
    }),
    svg("circle", { cx: xOf(row.strength, extent), cy: kBarHeight / 2, r: 4, class: "strength" }),
  );
}

function boardTable(title: string, key: string, board: Board, extent: number): HTMLElement {
  const about =
    `${board.comparisons} comparison${board.comparisons === 1 ? "" : "s"}` +
    (board.tie_parameter > 0 ? ` \u00B7 tie parameter \u03BD ${fmt(board.tie_parameter, 2)}` : "") +
    (board.comparisons > 0 && !board.converged ? " \u00B7 the fit did not converge" : "");
  const table = el(
    "table",
    { class: "data board-table", "data-testid": "board-table", "data-board": key, "data-comparisons": board.comparisons },
    el("caption", { class: "visually-hidden" }, `${title}: ${about}`),
    el(
      "thead",
      {},
      el(
        "tr",
        {},
        el("th", { scope: "col", class: "num" }, "#"),
        el("th", { scope: "col" }, "Policy"),
        el("th", { scope: "col", class: "num" }, "Strength"),
        el("th", { scope: "col", class: "interval-col" }, el("span", { class: "visually-hidden" }, "95% interval"), axis(extent)),
        el("th", { scope: "col", class: "num" }, "Comparisons"),
        el("th", { scope: "col", class: "num", title: "wins, losses and ties" }, "W-L-T"),
        el("th", { scope: "col", class: "num" }, "Automatic success"),
        el("th", { scope: "col", class: "num", title: "0 to 100" }, "Mean human score"),
      ),
    ),
    el(
      "tbody",
      {},
      ...board.policies.map((row, i) =>
        el(
          "tr",
          {
            "data-testid": "board-row",
            "data-policy": row.policy,
            "data-strength": row.strength,
            "data-comparisons": row.comparisons,
          },
          el("td", { class: "num" }, String(i + 1)),
          el("th", { scope: "row" }, row.policy),
          el("td", { class: "num mono", "data-testid": "board-strength", title: `standard error ${fmt(row.standard_error, 2)}` },
            `${row.strength >= 0 ? "+" : "\u2212"}${fmt(Math.abs(row.strength), 2)}`,
            el("span", { class: "hint" }, ` \u00B1${fmt(1.96 * row.standard_error, 2)}`)),
          el("td", { class: "interval-col" }, intervalBar(row, extent)),
          el("td", { class: "num", "data-testid": "board-comparisons" }, String(row.comparisons)),
          el("td", { class: "num mono", "data-testid": "board-wlt" }, `${row.wins}-${row.losses}-${row.ties}`),
          el("td", { class: "num", title: `${Math.round(row.automatic_success_rate * row.episodes)} of ${row.episodes} episodes` },
            `${fmtPercent(row.automatic_success_rate)} of ${row.episodes}`),
          el("td", { class: "num" }, fmt(row.mean_human_score, 1)),
        ),
      ),
    ),
  );
  return el(
    "section",
    { class: "panel board", "aria-label": title, "data-testid": "board", "data-board": key },
    el("h2", {}, title, " ", el("span", { class: "tag", "data-testid": "board-about" }, about)),
    board.policies.length
      ? el("div", { class: "table-scroll" }, table)
      : el("p", { class: "hint" }, "No judged comparisons."),
  );
}

function render(board: Leaderboard): void {
  ui.method.textContent = `Method: ${board.method}.`;
  const scenes = Object.keys(board.scenes).sort();
  if (!ui.scene.value) {
    fillSelect(ui.scene, [{ value: "", label: "every scene" }, ...scenes.map((s) => ({ value: s, label: s }))]);
  }
  const shown = ui.scene.value ? scenes.filter((s) => s === ui.scene.value) : scenes;
  const boards = [board.overall, ...shown.map((s) => board.scenes[s]).filter((b): b is Board => b !== undefined)];
  const extent = extentOf(boards);
  const sections: HTMLElement[] = [];
  // with a scene picked, "overall" is that scene's board: shown once
  if (!ui.scene.value) sections.push(boardTable("Overall", "overall", board.overall, extent));
  for (const s of shown) {
    const b = board.scenes[s];
    if (b) sections.push(boardTable(`Scene ${s}`, s, b, extent));
  }
  ui.boards.replaceChildren(...sections);
  ui.empty.hidden = board.overall.comparisons > 0;
  ui.boards.hidden = board.overall.comparisons === 0;
  ui.boards.dataset["comparisons"] = String(board.overall.comparisons);
  ui.status.textContent =
    `${board.overall.comparisons} judged comparison${board.overall.comparisons === 1 ? "" : "s"} \u00B7 ` +
    `updated ${new Date().toTimeString().slice(0, 8)}`;
}

async function load(): Promise<void> {
  const seq = ++state.seq;
  const scene = ui.scene.value;
  ui.markdown.href = `/api/leaderboard${query({ scene, format: "markdown" })}`;
  try {
    const board = await getJson<Leaderboard>(`/api/leaderboard${query({ scene })}`);
    if (seq === state.seq) render(board);
  } catch (e) {
    log.error(errorText(e));
  }
}

/** Another load soon: verdicts in a burst load the board once. */
function reloadSoon(): void {
  window.clearTimeout(state.reloadTimer);
  state.reloadTimer = window.setTimeout(() => void load(), 300);
}

ui.scene.addEventListener("change", () => void load());
window.addEventListener("unhandledrejection", (e) => {
  log.error(e.reason instanceof Error ? e.reason.message : String(e.reason));
});

const events = new StationEvents(byId("connection"));
events.onEvent = (event) => {
  if (event.type === "arena" && event.comparison.state === "judged") reloadSoon();
};
events.onOpen = () => reloadSoon();

void load().then(() => events.start());
