// The station's JSON events for the pages that watch the evaluation queue and the arena: one
// WebSocket to /ws, reconnected with a backoff, whose camera frames (binary messages) are
// dropped unread, with a pill in the header that says whether it is connected.

import { type ServerEvent } from "./api.js";

export type ConnectionState = "connecting" | "open" | "closed";

/** The station's events, for a page that shows no cameras. */
export class StationEvents {
  private static readonly kMaxDelayMs = 5000;

  /** Every JSON event, parsed; the page picks the types it shows. */
  onEvent: (event: ServerEvent) => void = () => {};
  /** On every (re)connection: what changed while it was closed is to be fetched again. */
  onOpen: () => void = () => {};
  /** When it closes (it retries by itself). */
  onClose: () => void = () => {};

  private socket: WebSocket | null = null;
  private delayMs = 500;

  constructor(private readonly pill: HTMLElement | null = null) {}

  get connected(): boolean {
    return this.socket?.readyState === WebSocket.OPEN;
  }

  start(): void {
    const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
    this.show("connecting", "connecting");
    const socket = new WebSocket(url);
    socket.binaryType = "arraybuffer";
    this.socket = socket;
    socket.addEventListener("open", () => {
      this.delayMs = 500;
      this.show("open", "connected");
      this.onOpen();
    });
    socket.addEventListener("message", (e) => {
      if (typeof e.data !== "string") return;
      let event: ServerEvent;
      try {
        event = JSON.parse(e.data) as ServerEvent;
      } catch {
        return;
      }
      this.onEvent(event);
    });
    socket.addEventListener("close", () => {
      if (this.socket !== socket) return;
      this.socket = null;
      this.show("closed", "disconnected, retrying");
      this.onClose();
      window.setTimeout(() => this.start(), this.delayMs);
      this.delayMs = Math.min(this.delayMs * 2, StationEvents.kMaxDelayMs);
    });
  }

  private show(state: ConnectionState, text: string): void {
    if (!this.pill) return;
    this.pill.dataset["state"] = state;
    this.pill.textContent = text;
    this.pill.title =
      state === "open" ? "progress arrives as it happens" : "not connected: the page asks the station every few seconds";
  }
}
