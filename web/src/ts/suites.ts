// The Episodes page's suite view: the `station eval` runs kept in the store, one run's chart and
// table in the paper's shape (per set, with the reference method against each baseline; per
// task, method and conditioning), and two checkpoints compared task by task. Every count is a
// button that lists its episodes in the episodes table (through `onCell`).

import {
  type Conditioning,
  type EpisodeList,
  type EpisodeSummary,
  type Health,
  type SuiteCell,
  type SuiteList,
  type SuiteRun,
  type SuiteTable,
  getJson,
  query,
} from "./api.js";
import { byId, el, fillSelect, fmtPercent } from "./dom.js";

/** The episodes behind one count of a table: what the episodes list shows once it is clicked. */
export interface CellEpisodes {
  /** Which count, as the `data-key` of its buttons. */
  key: string;
  run: string;
  /** What the filter chip names: "open_drawer · tra · language". */
  label: string;
  /** The list query that holds them all: the run, and the scene and task they share, if any. */
  scene: string | null;
  task: string | null;
  /** The outcomes' episode ids, in the run's order. */
  ids: string[];
}

/** The most `GET /api/episodes` lists at once. */
const kPageSize = 1000;

/**
 * The cell's episodes as the store lists them (newest first), paging through the run's list
 * until every id is found; ids the store does not hold are left out.
 */
export async function listCellEpisodes(cell: CellEpisodes): Promise<EpisodeSummary[]> {
  const wanted = new Set(cell.ids);
  const found: EpisodeSummary[] = [];
  for (let offset = 0; ; offset += kPageSize) {
    const list = await getJson<EpisodeList>(
      `/api/episodes${query({ suite_run: cell.run, scene: cell.scene, task: cell.task, limit: kPageSize, offset })}`,
    );
    for (const episode of list.episodes) if (wanted.has(episode.id)) found.push(episode);
    if (list.episodes.length < kPageSize || found.length >= wanted.size) return found;
  }
}

// --- helpers -------------------------------------------------------------------------------

const kConditionings: Conditioning[] = ["language", "goal"];

/** Which cell of which run; the same count in two tables shares it. */
function cellKey(run: string, set: string, task: string, method: string, conditioning: string): string {
  return [run, set, task, method, conditioning].join("|");
}

/** The cells by (set, task, method, conditioning); set cells have task "". */
function indexCells(cells: readonly SuiteCell[]): Map<string, SuiteCell> {
  return new Map(cells.map((c) => [cellKey("", c.set, c.task ?? "", c.method, c.conditioning), c]));
}

/** The tasks of `cells` grouped by set, both in order of first appearance. */
function tasksBySet(cells: readonly SuiteCell[]): { set: string; tasks: string[] }[] {
  const groups: { set: string; tasks: string[] }[] = [];
  for (const c of cells) {
    if (!c.task) continue;
    let group = groups.find((g) => g.set === c.set);
    if (!group) groups.push((group = { set: c.set, tasks: [] }));
    if (!group.tasks.includes(c.task)) group.tasks.push(c.task);
  }
  return groups;
}

/** "0.0123", "1": Fisher's p to three significant digits, as the markdown table writes it. */
function fmtP(p: number): string {
  return Number.isFinite(p) ? String(Number(p.toPrecision(3))) : "\u2014";
}

/** `run · method` of the comparison selects, parsed back; run ids have no "/". */
function parsePick(value: string): { run: string; method: string } | null {
  const slash = value.indexOf("/");
  return slash > 0 ? { run: value.slice(0, slash), method: value.slice(slash + 1) } : null;
}

function checkpointsText(run: { checkpoints: SuiteRun["checkpoints"] }, method?: string): string {
  return run.checkpoints
    .filter((c) => method === undefined || c.method === method)
    .map((c) => (method === undefined ? `${c.id} (${c.method}, step ${c.step})` : `${c.id}, step ${c.step}`))
    .join("; ");
}

/** The table's colgroups and two header rows: one group per conditioning, `sub` under each. */
function groupedHead(first: string, conditionings: readonly string[], sub: readonly string[]): Node[] {
  return [
    el("colgroup", {}, el("col", {})),
    ...conditionings.map((c) => el("colgroup", { span: sub.length, "data-conditioning": c })),
    el(
      "thead",
      {},
      el(
        "tr",
        {},
        el("th", { scope: "col", rowspan: 2 }, first),
        ...conditionings.map((c) => el("th", { scope: "colgroup", colspan: sub.length }, c)),
      ),
      el("tr", {}, ...conditionings.flatMap(() => sub.map((s) => el("th", { scope: "col" }, s)))),
    ),
  ];
}

/**
 * One tbody per set: a row naming the set across `width` columns, then a row per task of
 * `testid` whose cells after the task's name are `cellsOf(set, task)`.
 */
function setBodies(
  groups: readonly { set: string; tasks: string[] }[],
  width: number,
  testid: string,
  cellsOf: (set: string, task: string) => HTMLTableCellElement[],
): HTMLTableSectionElement[] {
  return groups.map(({ set, tasks }) =>
    el(
      "tbody",
      { "data-set": set },
      el("tr", { class: "set-row" }, el("th", { scope: "rowgroup", colspan: width }, set)),
      ...tasks.map((task) =>
        el(
          "tr",
          { "data-testid": testid, "data-set": set, "data-task": task },
          el("th", { scope: "row" }, task),
          ...cellsOf(set, task),
        ),
      ),
    ),
  );
}

// --- the view ------------------------------------------------------------------------------

/**
 * The suite view of the Episodes page: owns the elements `suite-*` and `compare-*`. `load()`
 * fetches the runs; a count's button calls `onCell` with its episodes (null when pressed again);
 * `setActive` marks the count the episodes table shows.
 */
export class SuiteView {
  /** Called with the episodes of a clicked count, or null when its button is pressed again. */
  onCell: (cell: CellEpisodes | null) => void = () => {};
  onError: (message: string) => void = () => {};
  /** A run whose table cannot be read: listed, not shown. */
  onWarn: (message: string) => void = () => {};

  private readonly ui = {
    root: byId("suites"),
    run: byId<HTMLSelectElement>("suite-run"),
    about: byId("suite-about"),
    none: byId("suite-none"),
    store: byId("suite-store"),
    body: byId("suite-body"),
    chart: byId<HTMLImageElement>("suite-chart"),
    chartError: byId("suite-chart-error"),
    sets: byId<HTMLTableElement>("suite-sets"),
    tasks: byId<HTMLTableElement>("suite-tasks"),
    compareA: byId<HTMLSelectElement>("compare-a"),
    compareB: byId<HTMLSelectElement>("compare-b"),
    compare: byId<HTMLTableElement>("compare-table"),
    compareEmpty: byId("compare-empty"),
    markdown: byId("suite-markdown"),
  };
  private runs: SuiteRun[] = [];
  private readonly tables = new Map<string, Promise<SuiteTable>>();
  private active: string | null = null;
  // a later render wins over one whose tables are still loading
  private runSeq = 0;
  private compareSeq = 0;

  constructor() {
    this.ui.run.addEventListener("change", () => void this.showRun(this.ui.run.value));
    this.ui.compareA.addEventListener("change", () => void this.showCompare());
    this.ui.compareB.addEventListener("change", () => void this.showCompare());
    this.ui.chart.addEventListener("load", () => {
      this.ui.chartError.hidden = true;
    });
    this.ui.chart.addEventListener("error", () => {
      if (!this.ui.chart.getAttribute("src")) return;
      this.ui.chartError.hidden = false;
      this.onError(`the chart of run ${this.ui.chart.dataset["run"] ?? ""} did not load`);
    });
  }

  /**
   * (Re)loads the list of runs and shows the selected one, or `prefer` where it is a readable
   * run (`episodes.html?run=ID`); resolves to the readable runs.
   */
  async load(prefer?: string): Promise<SuiteRun[]> {
    this.tables.clear();
    let listing: SuiteList;
    try {
      listing = await getJson<SuiteList>("/api/suites");
    } catch (e) {
      this.onError((e as Error).message);
      return [];
    }
    this.runs = listing.runs.filter((r): r is SuiteRun => r.error === undefined);
    for (const r of listing.runs) {
      if (r.error !== undefined) this.onWarn(`evaluation run ${r.run_id} is unreadable: ${r.error}`);
    }
    fillSelect(
      this.ui.run,
      listing.runs.map((r) =>
        r.error === undefined
          ? { value: r.run_id, label: `${r.run_id} · ${r.methods.join(", ")} · ${r.episodes} episodes` }
          : { value: r.run_id, label: `${r.run_id} (unreadable)`, disabled: true },
      ),
      this.runs.some((r) => r.run_id === prefer) ? prefer : this.ui.run.value || this.runs[0]?.run_id,
    );
    const none = this.runs.length === 0;
    this.ui.none.hidden = !none;
    this.ui.body.hidden = none;
    this.ui.run.disabled = none;
    if (none) {
      void this.showStore();
      return [];
    }
    this.fillCompareSelects(prefer);
    await Promise.all([this.showRun(this.ui.run.value), this.showCompare()]);
    return this.runs;
  }

  /** Marks `key`'s buttons pressed (the count the episodes table shows), or none. */
  setActive(key: string | null): void {
    this.active = key;
    for (const button of this.ui.root.querySelectorAll<HTMLButtonElement>("button[data-key]")) {
      button.setAttribute("aria-pressed", String(button.dataset["key"] === key));
    }
  }

  private tableOf(run: string): Promise<SuiteTable> {
    let table = this.tables.get(run);
    if (!table) {
      table = getJson<SuiteTable>(`/api/suites/${encodeURIComponent(run)}`);
      table.catch(() => this.tables.delete(run));
      this.tables.set(run, table);
    }
    return table;
  }

  private async showStore(): Promise<void> {
    try {
      this.ui.store.textContent = (await getJson<Health>("/api/health")).recordings;
    } catch {
      this.ui.store.textContent = "<this store>";
    }
  }

  // --- one run: chart, per set, per task ---------------------------------------------------

  private async showRun(run: string): Promise<void> {
    const seq = ++this.runSeq;
    if (!run) return;
    try {
      const table = await this.tableOf(run);
      if (seq === this.runSeq) this.renderRun(table);
    } catch (e) {
      this.onError((e as Error).message);
    }
  }

  private renderRun(table: SuiteTable): void {
    const r = table.request;
    const last = r.first_seed + r.seeds - 1;
    this.ui.about.textContent =
      `suite ${r.suite.join(", ")} · seeds ${r.first_seed}\u2013${last} · instructions ${r.instructions} · ` +
      `${table.episodes} episodes · ${checkpointsText(table)}`;
    this.ui.root.dataset["run"] = table.run_id;
    this.ui.chart.dataset["run"] = table.run_id;
    this.ui.chart.alt =
      `Success per set and method of run ${table.run_id}, one panel per conditioning, with ` +
      `Wilson 95% intervals; the numbers are in the tables beside it.`;
    this.ui.chart.src = `/api/suites/${encodeURIComponent(table.run_id)}/chart.svg`;
    this.renderSets(table);
    this.renderTasks(table);
    this.ui.markdown.textContent = table.markdown;
    this.setActive(this.active);
  }

  /** Per set and conditioning: each method's count, and the reference against each baseline. */
  private renderSets(table: SuiteTable): void {
    const cells = indexCells(table.sets);
    const baselines = table.methods.filter(
      (m) => m !== table.reference && table.comparisons.some((c) => c.baseline === m),
    );
    const rows: { set: string; conditioning: Conditioning }[] = [];
    for (const c of table.sets) {
      if (!rows.some((r) => r.set === c.set && r.conditioning === c.conditioning)) {
        rows.push({ set: c.set, conditioning: c.conditioning });
      }
    }
    this.ui.sets.replaceChildren(
      el(
        "caption",
        {},
        "Per set: successes / episodes and rate",
        baselines.length
          ? `; p of ${table.reference} against each baseline (Fisher's exact test, two-sided; * p < 0.05)`
          : "",
      ),
      el(
        "thead",
        {},
        el(
          "tr",
          {},
          el("th", { scope: "col" }, "Set"),
          el("th", { scope: "col" }, "Conditioning"),
          ...table.methods.map((m) => el("th", { scope: "col" }, m)),
          ...baselines.map((b) => el("th", { scope: "col" }, `p, ${table.reference} vs ${b}`)),
        ),
      ),
      el(
        "tbody",
        {},
        ...rows.map(({ set, conditioning }) =>
          el(
            "tr",
            { "data-testid": "suite-set-row", "data-set": set, "data-conditioning": conditioning },
            el(
              "th",
              { scope: "row" },
              set,
              table.sets.some((c) => c.set === set && c.conditioning === conditioning && c.tasks_unequal)
                ? el(
                    "span",
                    {
                      "data-testid": "suite-set-unequal",
                      title: "Its tasks have unequal episodes: the row pools them, each task weighted by its episodes",
                    },
                    " \u2020",
                  )
                : null,
            ),
            el("th", { scope: "row", class: "sub" }, conditioning),
            ...table.methods.map((m) =>
              this.countCell(table, set, "", m, conditioning, cells.get(cellKey("", set, "", m, conditioning))),
            ),
            ...baselines.map((b) => {
              const c = table.comparisons.find(
                (x) => x.set === set && x.conditioning === conditioning && x.baseline === b,
              );
              if (!c) return el("td", { class: "num" }, "\u2014");
              return el(
                "td",
                {
                  class: `num${c.significant ? " significant" : ""}`,
                  "data-testid": "suite-p",
                  "data-baseline": b,
                  title:
                    `${table.reference} ${c.reference.successes}/${c.reference.episodes} against ` +
                    `${b} ${c.baseline_result.successes}/${c.baseline_result.episodes}`,
                },
                fmtP(c.p_value),
                c.significant ? el("span", { "aria-hidden": "true" }, " *") : null,
                c.significant ? el("span", { class: "visually-hidden" }, ", significant") : null,
              );
            }),
          ),
        ),
      ),
    );
  }

  /** The paper's shape: task rows grouped by set, method columns grouped by conditioning. */
  private renderTasks(table: SuiteTable): void {
    const cells = indexCells(table.tasks);
    const width = 1 + table.conditionings.length * table.methods.length;
    this.ui.tasks.replaceChildren(
      el(
        "caption",
        {},
        "Per task: successes / episodes and rate of each method; a count's tooltip has its Wilson " +
          "95% interval and mean partial success, and the count lists its episodes",
      ),
      ...groupedHead("Task", table.conditionings, table.methods),
      ...setBodies(tasksBySet(table.tasks), width, "suite-task-row", (set, task) =>
        table.conditionings.flatMap((c) =>
          table.methods.map((m) => this.countCell(table, set, task, m, c, cells.get(cellKey("", set, task, m, c)))),
        ),
      ),
    );
  }

  /**
   * A count as a button that lists its episodes: "k/n" and the rate over a bar of it; the Wilson
   * interval and mean partial in its tooltip (and, for screen readers, in its text).
   */
  private countCell(
    table: SuiteTable,
    set: string,
    task: string,
    method: string,
    conditioning: string,
    cell: SuiteCell | undefined,
  ): HTMLTableCellElement {
    if (!cell) return el("td", { class: "count-cell missing" }, "\u2014");
    const key = cellKey(table.run_id, set, task, method, conditioning);
    const [low, high] = cell.wilson95;
    const name = `${task || set} · ${method} · ${conditioning}`;
    const button = el(
      "button",
      {
        type: "button",
        class: "cell-button",
        style: `--rate: ${cell.success_rate}`,
        "data-testid": "suite-cell",
        "data-key": key,
        "data-run": table.run_id,
        "data-set": set,
        "data-task": task,
        "data-method": method,
        "data-conditioning": conditioning,
        "data-successes": cell.successes,
        "data-episodes": cell.episodes,
        "aria-pressed": String(key === this.active),
        title:
          `${name}: ${cell.successes} of ${cell.episodes} successful (${fmtPercent(cell.success_rate)}), ` +
          `Wilson 95% interval ${fmtPercent(low)}\u2013${fmtPercent(high)}, mean partial ` +
          `${fmtPercent(cell.mean_partial)}. List its episodes.`,
      },
      el("span", { class: "count", "data-testid": "suite-cell-count" }, `${cell.successes}/${cell.episodes}`),
      el("span", { class: "rate" }, fmtPercent(cell.success_rate)),
      el("span", { class: "visually-hidden" }, `, Wilson 95% ${fmtPercent(low)} to ${fmtPercent(high)}`),
    );
    button.addEventListener("click", () => {
      if (this.active === key) {
        this.setActive(null);
        this.onCell(null);
        return;
      }
      this.setActive(key);
      this.onCell(this.episodesOf(table, key, name, set, task, method, conditioning));
    });
    return el("td", { class: "count-cell" }, button);
  }

  private episodesOf(
    table: SuiteTable,
    key: string,
    label: string,
    set: string,
    task: string,
    method: string,
    conditioning: string,
  ): CellEpisodes {
    const outcomes = table.outcomes.filter(
      (o) => o.set === set && (!task || o.task === task) && o.method === method && o.conditioning === conditioning,
    );
    const only = (values: string[]) => (new Set(values).size === 1 ? (values[0] ?? null) : null);
    return {
      key,
      run: table.run_id,
      label,
      scene: only(outcomes.map((o) => o.scene)),
      task: only(outcomes.map((o) => o.task)),
      ids: outcomes.map((o) => o.episode_id).filter((id) => id !== ""),
    };
  }

  // --- two checkpoints, task by task -------------------------------------------------------

  private fillCompareSelects(prefer?: string): void {
    const options = this.runs.flatMap((r) =>
      r.methods.map((m) => {
        const checkpoints = checkpointsText(r, m);
        return { value: `${r.run_id}/${m}`, label: `${r.run_id} · ${m}${checkpoints ? ` (${checkpoints})` : ""}` };
      }),
    );
    // first time: A the newest run's reference (its first method), B its next method, else the
    // same method in the run before, else A again; the preferred run stands for the newest
    const at = Math.max(0, this.runs.findIndex((r) => r.run_id === prefer));
    const newest = this.runs[at];
    const previous = this.runs[at + 1];
    const first = newest?.methods[0];
    let a = "";
    let b = "";
    if (newest && first) {
      a = `${newest.run_id}/${first}`;
      const second = newest.methods[1];
      b = second ? `${newest.run_id}/${second}` : previous?.methods.includes(first) ? `${previous.run_id}/${first}` : a;
    }
    fillSelect(this.ui.compareA, options, this.ui.compareA.value || a);
    fillSelect(this.ui.compareB, options, this.ui.compareB.value || b);
  }

  private async showCompare(): Promise<void> {
    const seq = ++this.compareSeq;
    const a = parsePick(this.ui.compareA.value);
    const b = parsePick(this.ui.compareB.value);
    if (!a || !b) {
      this.ui.compare.hidden = true;
      this.ui.compareEmpty.hidden = false;
      return;
    }
    try {
      const [ta, tb] = await Promise.all([this.tableOf(a.run), this.tableOf(b.run)]);
      if (seq === this.compareSeq) this.renderCompare(ta, a.method, tb, b.method);
    } catch (e) {
      this.onError((e as Error).message);
    }
  }

  /** Task rows (grouped by set) of A's and B's counts and B − A, per conditioning. */
  private renderCompare(ta: SuiteTable, ma: string, tb: SuiteTable, mb: string): void {
    const ofA = ta.tasks.filter((c) => c.method === ma);
    const ofB = tb.tasks.filter((c) => c.method === mb);
    const groups = tasksBySet([...ofA, ...ofB]);
    const conditionings = kConditionings.filter((k) => [...ofA, ...ofB].some((c) => c.conditioning === k));
    const cellsA = indexCells(ofA);
    const cellsB = indexCells(ofB);
    const name = (t: SuiteTable, m: string) => {
      const checkpoints = checkpointsText(t, m);
      return `${t.run_id} · ${m}${checkpoints ? ` (${checkpoints})` : ""}`;
    };
    this.ui.compare.hidden = groups.length === 0;
    this.ui.compareEmpty.hidden = groups.length > 0;
    this.ui.compare.dataset["a"] = `${ta.run_id}/${ma}`;
    this.ui.compare.dataset["b"] = `${tb.run_id}/${mb}`;
    const width = 1 + conditionings.length * 3;
    this.ui.compare.replaceChildren(
      el(
        "caption",
        {},
        `A: ${name(ta, ma)}; B: ${name(tb, mb)}. Successes / episodes and rate per task; ` +
          "B \u2212 A in percentage points",
      ),
      ...groupedHead("Task", conditionings, ["A", "B", "B \u2212 A"]),
      ...setBodies(groups, width, "compare-row", (set, task) =>
        conditionings.flatMap((c) => {
          const ca = cellsA.get(cellKey("", set, task, ma, c));
          const cb = cellsB.get(cellKey("", set, task, mb, c));
          const side = (cell: HTMLTableCellElement, which: string) => {
            cell.dataset["side"] = which;
            return cell;
          };
          return [
            side(this.countCell(ta, set, task, ma, c, ca), "a"),
            side(this.countCell(tb, set, task, mb, c, cb), "b"),
            diffCell(ca, cb),
          ];
        }),
      ),
    );
    this.setActive(this.active);
  }
}

/** B − A in percentage points, signed; a dash when either side has no episodes. */
function diffCell(a: SuiteCell | undefined, b: SuiteCell | undefined): HTMLTableCellElement {
  if (!a || !b || a.episodes === 0 || b.episodes === 0) {
    return el("td", { class: "num", "data-testid": "compare-diff" }, "\u2014");
  }
  const points = Math.round((b.success_rate - a.success_rate) * 100);
  const text = points > 0 ? `+${points}` : points < 0 ? `\u2212${-points}` : "0";
  return el(
    "td",
    {
      class: `num${points > 0 ? " diff-up" : points < 0 ? " diff-down" : ""}`,
      "data-testid": "compare-diff",
      "data-diff": points,
      title: `B ${fmtPercent(b.success_rate)} \u2212 A ${fmtPercent(a.success_rate)}`,
    },
    `${text} pts`,
  );
}
