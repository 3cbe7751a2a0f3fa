// Replay of a recorded episode: the frames of every camera at one step, a scrubber, play and
// pause at a chosen speed (base rate = the 5 Hz control rate), and single steps.

import { type EpisodeDetail, frameUrl } from "./api.js";
import { el } from "./dom.js";

/** Recorded frames per second at 1x: the control rate. */
export const kBaseFps = 5;
/** Frames fetched ahead of the one shown while playing. */
const kPreload = 6;

export interface ReplayElements {
  frames: HTMLElement;
  scrubber: HTMLInputElement;
  play: HTMLButtonElement;
  stepBack: HTMLButtonElement;
  stepForward: HTMLButtonElement;
  speed: HTMLSelectElement;
  label: HTMLElement;
}

export class Replay {
  private episode: EpisodeDetail | null = null;
  private images = new Map<string, HTMLImageElement>();
  private index = 0;
  private playing = false;
  private timer = 0;
  private readonly preloaded = new Map<string, HTMLImageElement>();
  /** Called whenever the shown step changes. */
  onStep: ((index: number) => void) | null = null;
  onError: ((message: string) => void) | null = null;

  constructor(private readonly ui: ReplayElements) {
    ui.scrubber.addEventListener("input", () => {
      this.pause();
      this.show(Number(ui.scrubber.value));
    });
    ui.play.addEventListener("click", () => this.toggle());
    ui.stepBack.addEventListener("click", () => {
      this.pause();
      this.show(this.index - 1);
    });
    ui.stepForward.addEventListener("click", () => {
      this.pause();
      this.show(this.index + 1);
    });
    ui.speed.addEventListener("change", () => {
      if (this.playing) this.schedule();
    });
  }

  /** The last frame index (T for an episode of T steps). */
  get lastIndex(): number {
    return this.episode ? this.episode.steps : 0;
  }

  get current(): number {
    return this.index;
  }

  load(episode: EpisodeDetail): void {
    this.pause();
    this.episode = episode;
    this.preloaded.clear();
    this.images.clear();
    const aspect = episode.frame_width > 0 && episode.frame_height > 0
      ? `${episode.frame_width} / ${episode.frame_height}`
      : "4 / 3";
    this.ui.frames.replaceChildren(
      ...episode.cameras.map((camera) => {
        const img = el("img", {
          alt: `${camera} camera, recorded`,
          "data-testid": `replay-${camera}`,
          "data-camera": camera,
          width: episode.frame_width || 320,
          height: episode.frame_height || 240,
          style: `aspect-ratio: ${aspect}`,
        });
        img.addEventListener("error", () => {
          if (img.getAttribute("src")) this.onError?.(`${camera} frame ${img.dataset["index"]} did not load`);
        });
        this.images.set(camera, img);
        return el("figure", { class: `replay-camera cam-${camera}` }, img, el("figcaption", {}, camera));
      }),
    );
    this.ui.scrubber.max = String(this.lastIndex);
    this.ui.scrubber.disabled = this.lastIndex === 0;
    this.show(0);
  }

  show(index: number): void {
    if (!this.episode) return;
    const clamped = Math.max(0, Math.min(this.lastIndex, Math.round(index)));
    this.index = clamped;
    for (const [camera, img] of this.images) {
      img.src = frameUrl(this.episode.id, camera, clamped);
      img.dataset["index"] = String(clamped);
    }
    this.ui.scrubber.value = String(clamped);
    this.ui.scrubber.setAttribute("aria-valuetext", `step ${clamped} of ${this.lastIndex}`);
    this.ui.label.textContent = `${clamped} / ${this.lastIndex}`;
    this.ui.stepBack.disabled = clamped === 0;
    this.ui.stepForward.disabled = clamped === this.lastIndex;
    this.onStep?.(clamped);
  }

  play(): void {
    if (!this.episode || this.lastIndex === 0) return;
    if (this.index >= this.lastIndex) this.show(0);
    this.playing = true;
    this.ui.play.textContent = "Pause";
    this.ui.play.setAttribute("aria-pressed", "true");
    this.schedule();
  }

  toggle(): void {
    if (this.playing) this.pause();
    else this.play();
  }

  pause(): void {
    this.playing = false;
    window.clearTimeout(this.timer);
    this.ui.play.textContent = "Play";
    this.ui.play.setAttribute("aria-pressed", "false");
  }

  private schedule(): void {
    window.clearTimeout(this.timer);
    const speed = Number(this.ui.speed.value) || 1;
    const periodMs = 1000 / (kBaseFps * speed);
    this.preload();
    this.timer = window.setTimeout(() => {
      if (!this.playing) return;
      if (this.index >= this.lastIndex) {
        this.pause();
        return;
      }
      this.show(this.index + 1);
      // the next tick waits for this frame, so slow loading slows playback instead of skipping
      void this.loaded().then(() => {
        if (this.playing) this.schedule();
      });
    }, periodMs);
  }

  private loaded(): Promise<void> {
    return Promise.all(
      [...this.images.values()].map((img) =>
        img.complete ? Promise.resolve() : img.decode().catch(() => undefined),
      ),
    ).then(() => undefined);
  }

  private preload(): void {
    if (!this.episode) return;
    for (let i = this.index + 1; i <= Math.min(this.lastIndex, this.index + kPreload); i++) {
      for (const camera of this.images.keys()) {
        const url = frameUrl(this.episode.id, camera, i);
        if (this.preloaded.has(url)) continue;
        const img = new Image();
        img.src = url;
        this.preloaded.set(url, img);
      }
    }
    // keep the cache small
    if (this.preloaded.size > 200) {
      const keys = [...this.preloaded.keys()].slice(0, this.preloaded.size - 200);
      for (const key of keys) this.preloaded.delete(key);
    }
  }
}
