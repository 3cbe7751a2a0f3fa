// Inline SVG bar charts of /api/stats: one chart per scene, one group of horizontal bars per
// task under its name, one bar per driver (automatic success rate), each labelled with its
// driver and its count, with a marker for the human-scored rate.

import type { Stat } from "./api.js";
import { el, svg } from "./dom.js";

/** Bar fill per driver; each passes 3:1 against the white background. */
const kDriverColours: Record<string, string> = {
  teleop: "#1f5fa8",
  expert: "#8a5a00",
  policy: "#1d7a3a",
};
const kOtherColour = "#6a3d9a";

function colourOf(driver: string): string {
  return kDriverColours[driver] ?? kOtherColour;
}

const kLabelWidth = 190;
const kBarWidth = 300;
const kValueWidth = 96;
const kBarHeight = 12;
const kBarGap = 3;
const kGroupGap = 8;
/** Driver names longer than this are cut (with an ellipsis) to fit the label column. */
const kMaxDriverChars = 30;

function shortDriver(driver: string): string {
  return driver.length > kMaxDriverChars ? `${driver.slice(0, kMaxDriverChars - 1)}\u2026` : driver;
}

/** Renders every scene's chart into `container`, replacing what was there. */
export function renderStats(container: HTMLElement, stats: Stat[]): void {
  container.replaceChildren();
  if (stats.length === 0) {
    container.append(el("p", { class: "hint" }, "No episodes recorded yet."));
    return;
  }
  const drivers = [...new Set(stats.map((s) => s.driver))].sort();
  container.append(legend(drivers));
  const scenes = [...new Set(stats.map((s) => s.scene))].sort();
  for (const scene of scenes) container.append(sceneChart(scene, stats.filter((s) => s.scene === scene)));
}

function legend(drivers: string[]): HTMLElement {
  return el(
    "ul",
    { class: "legend", "aria-label": "Drivers" },
    ...drivers.map((d) =>
      el(
        "li",
        {},
        el("span", { class: "swatch", style: `background:${colourOf(d)}`, "aria-hidden": "true" }),
        d === "expert" ? "expert (scripted, not a policy)" : d,
      ),
    ),
  );
}

function sceneChart(scene: string, stats: Stat[]): HTMLElement {
  const tasks = [...new Set(stats.map((s) => s.task))].sort();
  const rows: { task: string; stat: Stat; first: boolean }[] = [];
  for (const task of tasks) {
    const ofTask = stats.filter((s) => s.task === task).sort((a, b) => a.driver.localeCompare(b.driver));
    ofTask.forEach((stat, i) => rows.push({ task, stat, first: i === 0 }));
  }
  const width = kLabelWidth + kBarWidth + kValueWidth;
  const axisHeight = 16;
  let y = axisHeight;
  const parts: SVGElement[] = [];
  // grid lines at 0, 25, 50, 75 and 100 %
  for (let i = 0; i <= 4; i++) {
    const x = kLabelWidth + (kBarWidth * i) / 4;
    parts.push(svg("line", { x1: x, x2: x, y1: axisHeight - 2, y2: "100%", class: "grid" }));
    parts.push(svg("text", { x, y: 11, class: "axis", "text-anchor": "middle" }, `${i * 25}%`));
  }
  const description: string[] = [];
  rows.forEach((row, index) => {
    // a task's name heads its group: each bar's own label is its driver
    if (row.first) {
      if (index > 0) y += kGroupGap;
      parts.push(svg("text", { x: 0, y: y + kBarHeight - 2, class: "label task", "data-testid": "stat-task" }, row.task));
      y += kBarHeight + kBarGap;
    }
    const { stat } = row;
    const barY = y;
    const w = Math.max(0, Math.min(1, stat.rate)) * kBarWidth;
    const title = `${stat.task}, ${stat.driver}: ${stat.successes}/${stat.episodes} successful (${Math.round(stat.rate * 100)}%), mean partial ${Math.round(stat.mean_partial * 100)}%` +
      (stat.human_scored > 0 ? `; human: ${stat.human_successes}/${stat.human_scored}` : "");
    description.push(title);
    // the row's title is the tooltip of its driver label and count
    const bar: SVGElement[] = [svg("title", {}, title)];
    bar.push(
      svg(
        "text",
        { x: kLabelWidth - 10, y: barY + kBarHeight - 2, class: "label", "text-anchor": "end", "data-testid": "stat-driver" },
        shortDriver(stat.driver),
      ),
      svg(
        "rect",
        {
          x: kLabelWidth,
          y: barY,
          width: kBarWidth,
          height: kBarHeight,
          class: "track",
        },
      ),
      svg(
        "rect",
        {
          x: kLabelWidth,
          y: barY,
          width: w.toFixed(1),
          height: kBarHeight,
          fill: colourOf(stat.driver),
          "data-task": stat.task,
          "data-driver": stat.driver,
          "data-rate": stat.rate,
          "data-testid": "stat-bar",
        },
        svg("title", {}, title),
      ),
    );
    if (stat.human_scored > 0) {
      const hx = kLabelWidth + (stat.human_successes / stat.human_scored) * kBarWidth;
      const cy = barY + kBarHeight / 2;
      bar.push(
        svg("path", {
          d: `M${hx.toFixed(1)} ${cy - 6} l6 6 l-6 6 l-6 -6 z`,
          class: "human-mark",
        }, svg("title", {}, `human: ${stat.human_successes}/${stat.human_scored}`)),
      );
    }
    bar.push(
      svg(
        "text",
        { x: kLabelWidth + kBarWidth + 6, y: barY + kBarHeight - 2, class: "value", "data-testid": "stat-value" },
        `${stat.successes}/${stat.episodes} ${Math.round(stat.rate * 100)}%`,
      ),
    );
    parts.push(svg("g", { "data-testid": "stat-row", "data-task": stat.task, "data-driver": stat.driver }, ...bar));
    y += kBarHeight + kBarGap;
  });
  const height = y + 4;
  const chart = svg(
    "svg",
    {
      viewBox: `0 0 ${width} ${height}`,
      width,
      height,
      role: "img",
      "aria-label": `Success rate per task and driver in scene ${scene}`,
      class: "chart",
      "data-scene": scene,
    },
    svg("title", {}, `Success rate per task and driver, scene ${scene}`),
    svg("desc", {}, description.join(". ")),
    ...parts,
  );
  return el("figure", { class: "chart-figure" }, el("figcaption", {}, scene), chart);
}

// --- line charts -------------------------------------------------------------------------

/** One line of a line chart. */
export interface LineSeries {
  label: string;
  colour: string;
  /** y of each point; null (or a non-finite number) leaves a gap. */
  values: (number | null)[];
  /** x of each point; the index when absent. */
  xs?: number[];
}

export interface LineChartOptions {
  /** What the chart shows, for its accessible name. */
  label: string;
  width?: number;
  height?: number;
  /** A fixed y range (e.g. -1..1 for a cosine); else the data's. */
  yMin?: number;
  yMax?: number;
  /** The x axis ends here at least (e.g. the step limit). */
  xMax?: number;
  yDecimals?: number;
}

const kPlotLeft = 34;
const kPlotRight = 6;
const kPlotTop = 12;
const kPlotBottom = 14;

/**
 * A small inline-SVG line chart: one path per series (`data-series`, with `data-points`, the
 * number of points drawn), the y range at the left, the x range below, a legend at the top.
 */
export function lineChart(series: LineSeries[], options: LineChartOptions): SVGSVGElement {
  const width = options.width ?? 300;
  const height = options.height ?? 110;
  const decimals = options.yDecimals ?? 2;
  const points = series.map((s) =>
    s.values
      .map((v, i) => ({ x: s.xs?.[i] ?? i, y: v }))
      .filter((p): p is { x: number; y: number } => p.y !== null && Number.isFinite(p.y)),
  );
  const all = points.flat();
  let yMin = options.yMin ?? Math.min(...all.map((p) => p.y));
  let yMax = options.yMax ?? Math.max(...all.map((p) => p.y));
  if (!Number.isFinite(yMin) || !Number.isFinite(yMax)) [yMin, yMax] = [0, 1];
  if (yMax - yMin < 1e-9) [yMin, yMax] = [yMin - 0.5, yMax + 0.5];
  const xMin = all.length ? Math.min(0, ...all.map((p) => p.x)) : 0;
  const xMax = Math.max(options.xMax ?? 1, ...all.map((p) => p.x), xMin + 1);
  const plotWidth = width - kPlotLeft - kPlotRight;
  const plotHeight = height - kPlotTop - kPlotBottom;
  const sx = (x: number) => kPlotLeft + ((x - xMin) / (xMax - xMin)) * plotWidth;
  const sy = (y: number) => kPlotTop + (1 - (y - yMin) / (yMax - yMin)) * plotHeight;

  const parts: SVGElement[] = [];
  for (const y of [yMin, (yMin + yMax) / 2, yMax]) {
    parts.push(svg("line", { x1: kPlotLeft, x2: width - kPlotRight, y1: sy(y).toFixed(1), y2: sy(y).toFixed(1), class: "grid" }));
    parts.push(svg("text", { x: kPlotLeft - 3, y: (sy(y) + 3).toFixed(1), class: "axis", "text-anchor": "end" }, y.toFixed(decimals)));
  }
  if (yMin < 0 && yMax > 0) {
    parts.push(svg("line", { x1: kPlotLeft, x2: width - kPlotRight, y1: sy(0).toFixed(1), y2: sy(0).toFixed(1), class: "grid", "stroke-dasharray": "3 2" }));
  }
  parts.push(svg("text", { x: kPlotLeft, y: height - 3, class: "axis" }, String(Math.round(xMin))));
  parts.push(svg("text", { x: width - kPlotRight, y: height - 3, class: "axis", "text-anchor": "end" }, String(Math.round(xMax))));
  const description: string[] = [];
  series.forEach((s, index) => {
    const drawn = points[index] ?? [];
    // a gap (null) starts a new sub-path
    let d = "";
    let pen = false;
    s.values.forEach((v, i) => {
      if (v === null || !Number.isFinite(v)) {
        pen = false;
        return;
      }
      d += `${pen ? "L" : "M"}${sx(s.xs?.[i] ?? i).toFixed(1)} ${sy(v).toFixed(1)}`;
      pen = true;
    });
    parts.push(svg("path", {
      d: d || "M0 0",
      class: "series",
      stroke: s.colour,
      "data-series": s.label,
      "data-points": drawn.length,
      visibility: d ? "visible" : "hidden",
    }));
    parts.push(svg("text", { x: width - kPlotRight - 70 * (series.length - 1 - index), y: 9, class: "legend", fill: s.colour, "text-anchor": "end" }, s.label));
    const last = drawn[drawn.length - 1];
    description.push(`${s.label}: ${drawn.length} points${last ? `, last ${last.y.toFixed(decimals)} at ${last.x}` : ""}`);
  });
  return svg(
    "svg",
    {
      viewBox: `0 0 ${width} ${height}`,
      width,
      height,
      role: "img",
      "aria-label": options.label,
      class: "line-chart",
    },
    svg("title", {}, options.label),
    svg("desc", {}, description.join(". ")),
    ...parts,
  );
}
