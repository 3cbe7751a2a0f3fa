// Small DOM helpers shared by the pages: typed lookups that fail loudly, element building,
// number formatting and the event log.

/** The element with this id; throws naming the id when the page lacks it. */
export function byId<T extends HTMLElement = HTMLElement>(id: string): T {
  const element = document.getElementById(id);
  if (!element) throw new Error(`page has no element #${id}`);
  return element as T;
}

type Attributes = Record<string, string | number | boolean | undefined | null>;
type Child = Node | string | null | undefined | false;

/** Builds an element: `el("td", {class: "num"}, "12")`. Boolean true sets an empty attribute. */
export function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attributes: Attributes = {},
  ...children: Child[]
): HTMLElementTagNameMap[K] {
  const element = document.createElement(tag);
  setAttributes(element, attributes);
  for (const child of children) {
    if (child === null || child === undefined || child === false) continue;
    element.append(child);
  }
  return element;
}

const SVG_NS = "http://www.w3.org/2000/svg";

/** Builds an SVG element, the same way as `el`. */
export function svg<K extends keyof SVGElementTagNameMap>(
  tag: K,
  attributes: Attributes = {},
  ...children: Child[]
): SVGElementTagNameMap[K] {
  const element = document.createElementNS(SVG_NS, tag);
  setAttributes(element, attributes);
  for (const child of children) {
    if (child === null || child === undefined || child === false) continue;
    element.append(child);
  }
  return element;
}

function setAttributes(element: Element, attributes: Attributes): void {
  for (const [name, value] of Object.entries(attributes)) {
    if (value === undefined || value === null || value === false) continue;
    element.setAttribute(name, value === true ? "" : String(value));
  }
}

/** Replaces a select's options, keeping the selected value when it is still offered. */
export function fillSelect(
  select: HTMLSelectElement,
  options: { value: string; label: string; disabled?: boolean }[],
  selected?: string,
): void {
  const keep = selected ?? select.value;
  select.replaceChildren(
    ...options.map((o) =>
      el("option", { value: o.value, disabled: o.disabled ?? false }, o.label),
    ),
  );
  if (options.some((o) => o.value === keep)) select.value = keep;
}

/** A number with a fixed count of decimals, or an em dash when it is missing. */
export function fmt(value: number | null | undefined, decimals = 3): string {
  if (value === null || value === undefined || !Number.isFinite(value)) return "\u2014";
  return value.toFixed(decimals);
}

/** A vector as space-separated signed numbers. */
export function fmtVector(values: readonly number[] | null | undefined, decimals = 3): string {
  if (!values) return "\u2014";
  return values.map((v) => (v >= 0 ? "\u2007" : "") + fmt(v, decimals)).join(" ");
}

/** An ISO 8601 UTC time as local `YYYY-MM-DD HH:MM:SS`. */
export function fmtTime(iso: string): string {
  const date = new Date(iso);
  if (Number.isNaN(date.getTime())) return iso;
  const pad = (n: number) => String(n).padStart(2, "0");
  return (
    `${date.getFullYear()}-${pad(date.getMonth() + 1)}-${pad(date.getDate())} ` +
    `${pad(date.getHours())}:${pad(date.getMinutes())}:${pad(date.getSeconds())}`
  );
}

/** Seconds as "12 s", "3 min 05 s" or "1 h 02 min"; an em dash when missing. */
export function fmtDuration(seconds: number | null | undefined): string {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "\u2014";
  const s = Math.max(0, Math.round(seconds));
  if (s < 60) return `${s} s`;
  const pad = (n: number) => String(n).padStart(2, "0");
  if (s < 3600) return `${Math.floor(s / 60)} min ${pad(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${pad(Math.floor((s % 3600) / 60))} min`;
}

export function fmtPercent(fraction: number | null | undefined): string {
  if (fraction === null || fraction === undefined || !Number.isFinite(fraction)) return "\u2014";
  return `${Math.round(fraction * 100)}%`;
}

/** True when keyboard shortcuts must leave this key to the focused element. */
export function isTextEntry(target: EventTarget | null): boolean {
  if (!(target instanceof HTMLElement)) return false;
  if (target.isContentEditable) return true;
  if (target instanceof HTMLTextAreaElement || target instanceof HTMLSelectElement) return true;
  if (target instanceof HTMLInputElement) {
    return !["button", "checkbox", "radio", "range", "submit", "reset", "color"].includes(
      target.type,
    );
  }
  return false;
}

/** True when the focused element acts on Enter or Space itself (buttons, links, controls). */
export function isActivatable(target: EventTarget | null): boolean {
  if (!(target instanceof HTMLElement)) return false;
  return (
    isTextEntry(target) ||
    target instanceof HTMLButtonElement ||
    target instanceof HTMLAnchorElement ||
    target instanceof HTMLInputElement ||
    target.getAttribute("role") === "button"
  );
}

export type LogLevel = "info" | "ok" | "warn" | "error";

/**
 * The event log: a `role="log"` list, newest entry last, capped in length. Errors are also
 * shown in a banner until the next error or until dismissed.
 */
export class EventLog {
  private static readonly kMaxEntries = 300;

  constructor(
    private readonly list: HTMLElement,
    private readonly banner: HTMLElement | null = null,
  ) {
    if (banner) {
      banner.addEventListener("click", (e) => {
        if ((e.target as HTMLElement).closest("button")) banner.hidden = true;
      });
    }
  }

  add(level: LogLevel, text: string, link?: { href: string; label: string }): void {
    const time = new Date();
    const stamp = time.toTimeString().slice(0, 8);
    const item = el(
      "li",
      { class: `log-${level}`, "data-level": level },
      el("time", { datetime: time.toISOString() }, stamp),
      " ",
      level === "error" ? el("strong", {}, "error: ") : null,
      text,
      link ? " " : null,
      link ? el("a", { href: link.href }, link.label) : null,
    );
    const atBottom = this.list.scrollTop + this.list.clientHeight >= this.list.scrollHeight - 4;
    this.list.append(item);
    while (this.list.childElementCount > EventLog.kMaxEntries) this.list.firstElementChild?.remove();
    if (atBottom) this.list.scrollTop = this.list.scrollHeight;
    if (level === "error" && this.banner) {
      const message = this.banner.querySelector("[data-message]");
      if (message) message.textContent = text;
      this.banner.hidden = false;
    }
  }

  error(text: string): void {
    this.add("error", text);
  }
}

/**
 * Shows `text` in a dismissable banner (its `[data-message]` and a button), or hides it for
 * null. Once dismissed it stays hidden for the page's life.
 */
export function showNotice(banner: HTMLElement, text: string | null): void {
  if (!banner.dataset["wired"]) {
    banner.dataset["wired"] = "1";
    banner.addEventListener("click", (e) => {
      if (!(e.target as HTMLElement).closest("button")) return;
      banner.hidden = true;
      banner.dataset["dismissed"] = "1";
    });
  }
  if (text === null || banner.dataset["dismissed"]) {
    banner.hidden = true;
    return;
  }
  const message = banner.querySelector("[data-message]");
  if (message) message.textContent = text;
  banner.hidden = false;
}
