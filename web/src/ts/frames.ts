// Binary camera frames from /ws: parsing the message and drawing the newest JPEG of each
// camera on its canvas, with frame rate and latency statistics.

import type { FrameHeader } from "./api.js";

/** A parsed frame message: header plus the JPEG bytes (a view into the message). */
export interface Frame {
  header: FrameHeader;
  jpeg: Uint8Array;
}

/**
 * Splits a frame message: u32 little-endian header length N, N bytes of UTF-8 JSON, then the
 * JPEG. Throws naming what is wrong with a malformed message.
 */
export function parseFrame(message: ArrayBuffer): Frame {
  if (message.byteLength < 4) throw new Error(`frame of ${message.byteLength} bytes has no header length`);
  const headerLength = new DataView(message).getUint32(0, true);
  if (4 + headerLength > message.byteLength) {
    throw new Error(`frame header length ${headerLength} exceeds the ${message.byteLength}-byte message`);
  }
  const text = new TextDecoder().decode(new Uint8Array(message, 4, headerLength));
  const header = JSON.parse(text) as FrameHeader;
  if (typeof header.camera !== "string") throw new Error("frame header has no camera");
  return { header, jpeg: new Uint8Array(message, 4 + headerLength) };
}

/** Counts events over a sliding one-second window. */
class RateMeter {
  private readonly times: number[] = [];

  tick(now: number): void {
    this.times.push(now);
    this.trim(now);
  }

  rate(now: number): number {
    this.trim(now);
    return this.times.length;
  }

  private trim(now: number): void {
    while (this.times.length > 0 && now - (this.times[0] ?? now) > 1000) this.times.shift();
  }
}

/** An exponential moving average that starts at its first sample. */
class Smoothed {
  private current: number | null = null;

  constructor(private readonly alpha = 0.2) {}

  add(sample: number): void {
    this.current = this.current === null ? sample : this.current + this.alpha * (sample - this.current);
  }

  get value(): number | null {
    return this.current;
  }
}

/** Statistics of one camera's stream, as shown beside its canvas. */
export interface CameraStats {
  fps: number;
  /** Capture (server clock) to drawn (client clock), ms; assumes the clocks agree. */
  captureToDrawMs: number | null;
  /** Capture to queued for sending, on the server, ms. */
  serverMs: number | null;
  /** Queued for sending (server clock) to drawn (client clock), ms. */
  transitMs: number | null;
  frames: number;
  dropped: number;
  width: number;
  height: number;
  last: FrameHeader | null;
}

/**
 * Draws one camera's frames on a canvas. Decoding is asynchronous; while one frame decodes,
 * only the newest arriving frame is kept, so a slow tab shows fewer frames, never old ones.
 */
export class CameraView {
  private decoding = false;
  private pending: Frame | null = null;
  private readonly meter = new RateMeter();
  private readonly captureToDraw = new Smoothed();
  private readonly server = new Smoothed();
  private readonly transit = new Smoothed();
  private frames = 0;
  private dropped = 0;
  private last: FrameHeader | null = null;
  /** Called after each drawn frame. */
  onDrawn: ((header: FrameHeader, drawnAtMs: number) => void) | null = null;
  onError: ((message: string) => void) | null = null;

  constructor(
    readonly camera: string,
    private readonly canvas: HTMLCanvasElement,
  ) {}

  push(frame: Frame): void {
    if (this.decoding) {
      if (this.pending) this.dropped++;
      this.pending = frame;
      return;
    }
    void this.draw(frame);
  }

  private async draw(frame: Frame): Promise<void> {
    this.decoding = true;
    try {
      const blob = new Blob([frame.jpeg as BlobPart], { type: "image/jpeg" });
      const bitmap = await createImageBitmap(blob);
      const { canvas } = this;
      if (canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
        canvas.width = bitmap.width;
        canvas.height = bitmap.height;
      }
      const context = canvas.getContext("2d");
      context?.drawImage(bitmap, 0, 0);
      bitmap.close();
      const now = Date.now();
      const { header } = frame;
      this.frames++;
      this.last = header;
      this.meter.tick(performance.now());
      if (Number.isFinite(header.captured_ms)) this.captureToDraw.add(now - header.captured_ms);
      if (Number.isFinite(header.sent_ms) && Number.isFinite(header.captured_ms)) {
        this.server.add(header.sent_ms - header.captured_ms);
      }
      if (Number.isFinite(header.sent_ms)) this.transit.add(now - header.sent_ms);
      canvas.dataset["frames"] = String(this.frames);
      canvas.dataset["seq"] = String(header.seq);
      this.onDrawn?.(header, now);
    } catch (e) {
      this.onError?.(`${this.camera} frame: ${(e as Error).message}`);
    } finally {
      this.decoding = false;
    }
    const next = this.pending;
    this.pending = null;
    if (next) void this.draw(next);
  }

  stats(): CameraStats {
    return {
      fps: this.meter.rate(performance.now()),
      captureToDrawMs: this.captureToDraw.value,
      serverMs: this.server.value,
      transitMs: this.transit.value,
      frames: this.frames,
      dropped: this.dropped,
      width: this.canvas.width,
      height: this.canvas.height,
      last: this.last,
    };
  }

  /** The current picture as a JPEG data URL (for the "current view" goal thumbnail). */
  snapshot(): string | null {
    return this.frames > 0 ? this.canvas.toDataURL("image/jpeg", 0.8) : null;
  }
}
