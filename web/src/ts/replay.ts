// Replay of a recorded episode: its review video (the over_shoulder view at 320 x 240, GET
// /api/episodes/ID/video) beside the recorded frames of the other cameras, or the recorded
// frames of every camera (the "recorded frames" toggle, and where an episode has no video); a
// scrubber, play and pause at a chosen speed (1x = the control rate), and single steps. The
// video is stepped by its clock: frame i (the state before action i) is at i / control_hz s.

import { type EpisodeDetail, frameUrl } from "./api.js";
import { el } from "./dom.js";

/** Recorded frames per second at 1x: the control rate, where an episode does not say its own. */
export const kBaseFps = 5;
/** Frames fetched ahead of the one shown while playing. */
const kPreload = 6;
/** The camera the review video shows (the station's ReviewVideoOptions::camera). */
const kVideoCamera = "over_shoulder";
/** A seek lands this far past a step's time (s), so rounding never shows the frame before. */
const kSeekPastS = 0.001;

export interface ReplayElements {
  frames: HTMLElement;
  scrubber: HTMLInputElement;
  play: HTMLButtonElement;
  stepBack: HTMLButtonElement;
  stepForward: HTMLButtonElement;
  speed: HTMLSelectElement;
  label: HTMLElement;
  /** Checked: the recorded frames of every camera instead of the review video. */
  recorded: HTMLInputElement;
  /** Says what the pane shows: the video, the recorded frames, or why not the video. */
  source: HTMLElement;
}

/** The review video of the episode shown: loading, playable, or absent (404, undecodable). */
type VideoState = "loading" | "ready" | "none";

export class Replay {
  private episode: EpisodeDetail | null = null;
  private images = new Map<string, HTMLImageElement>();
  private figures = new Map<string, HTMLElement>();
  private video: HTMLVideoElement | null = null;
  private videoFigure: HTMLElement | null = null;
  private videoState: VideoState = "none";
  private index = 0;
  private playing = false;
  private timer = 0;
  private frameRequest = 0;
  /** The "recorded frames" toggle as the viewer set it (it shows checked where no video is). */
  private preferFrames = false;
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
      if (this.video) this.video.playbackRate = this.speed;
      if (this.playing && !this.usesVideo) this.schedule();
    });
    ui.recorded.addEventListener("change", () => {
      this.preferFrames = ui.recorded.checked;
      this.pause();
      this.layout();
      this.show(this.index);
    });
  }

  /** The last frame index (T for an episode of T steps). */
  get lastIndex(): number {
    return this.episode ? this.episode.steps : 0;
  }

  get current(): number {
    return this.index;
  }

  /** True when the pane plays the review video rather than the recorded frames. */
  get usesVideo(): boolean {
    return this.video !== null && this.videoState !== "none" && !this.preferFrames;
  }

  /** Control steps per second: the video's seconds per frame index. */
  private get controlHz(): number {
    const hz = this.episode?.control_hz;
    return hz !== undefined && hz > 0 ? hz : kBaseFps;
  }

  private get speed(): number {
    return Number(this.ui.speed.value) || 1;
  }

  load(episode: EpisodeDetail): void {
    this.pause();
    this.dropVideo();
    this.episode = episode;
    this.preloaded.clear();
    this.images.clear();
    this.figures.clear();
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
        const figure = el("figure", { class: `replay-camera cam-${camera}` }, img, el("figcaption", {}, camera));
        this.figures.set(camera, figure);
        return figure;
      }),
    );
    this.loadVideo(episode);
    this.ui.scrubber.max = String(this.lastIndex);
    this.ui.scrubber.disabled = this.lastIndex === 0;
    this.layout();
    this.show(0);
  }

  /** Starts loading the episode's review video, first in the pane; an error falls back. */
  private loadVideo(episode: EpisodeDetail): void {
    const video = el("video", {
      "data-testid": "replay-video",
      "aria-label": `${kVideoCamera} camera, review video`,
      class: "replay-video",
      width: 320,
      height: 240,
      preload: "auto",
      muted: true,
      playsinline: true,
    });
    video.muted = true;
    video.addEventListener("loadeddata", () => {
      if (video !== this.video) return;
      this.videoState = "ready";
      this.layout();
    });
    video.addEventListener("error", () => {
      if (video !== this.video) return;
      // no video (404) or none this browser decodes: the recorded frames stand in
      const wasPlaying = this.playing;
      this.pause();
      this.videoState = "none";
      this.layout();
      this.show(this.index);
      if (wasPlaying) this.play();
    });
    // the step table follows the video while it plays; rAF where the tab is shown, else these
    video.addEventListener("timeupdate", () => this.follow());
    video.addEventListener("ended", () => this.follow());
    video.src = `/api/episodes/${encodeURIComponent(episode.id)}/video`;
    this.video = video;
    this.videoState = "loading";
    this.videoFigure = el("figure", { class: "replay-camera replay-video-figure" }, video,
      el("figcaption", {}, `${kVideoCamera} · review video`));
    this.ui.frames.prepend(this.videoFigure);
  }

  /** Stops the shown episode's video loading or playing. */
  private dropVideo(): void {
    if (!this.video) return;
    const video = this.video;
    this.video = null;
    this.videoFigure = null;
    this.videoState = "none";
    video.pause();
    video.removeAttribute("src");
    video.load();
  }

  /** Shows the video or the over_shoulder frames, says which, and sets the toggle. */
  private layout(): void {
    const video = this.usesVideo;
    if (this.videoFigure) this.videoFigure.hidden = !video;
    const videoCamera = this.figures.get(kVideoCamera);
    if (videoCamera) videoCamera.hidden = video;
    const available = this.videoState !== "none";
    this.ui.recorded.disabled = !available;
    this.ui.recorded.checked = !video;
    this.ui.frames.dataset["source"] = video ? "video" : "frames";
    const ep = this.episode;
    const size = ep && ep.frame_width > 0 ? ` ${ep.frame_width} × ${ep.frame_height}` : "";
    const v = this.video;
    this.ui.source.textContent = video
      ? this.videoState === "loading" || !v ? "review video (loading)" : `review video ${v.videoWidth} \u00D7 ${v.videoHeight}`
      : available ? `recorded frames${size}` : `no review video: recorded frames${size}`;
  }

  /** Shows frame `index` (clamped to 0..T): the video seeks to it, the frames load. */
  show(index: number): void {
    this.showStep(index, true);
  }

  // `seek`: move the video to the step; false where the step is the video's own position
  private showStep(index: number, seek: boolean): void {
    if (!this.episode) return;
    const clamped = Math.max(0, Math.min(this.lastIndex, Math.round(index)));
    this.index = clamped;
    const video = this.usesVideo;
    for (const [camera, img] of this.images) {
      if (video && camera === kVideoCamera) continue;
      img.src = frameUrl(this.episode.id, camera, clamped);
      img.dataset["index"] = String(clamped);
    }
    if (this.video) {
      this.video.dataset["index"] = String(clamped);
      if (seek && video) this.video.currentTime = clamped / this.controlHz + kSeekPastS;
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
    if (this.usesVideo && this.video) {
      const video = this.video;
      video.playbackRate = this.speed;
      video.play().catch((e: unknown) => {
        // a pause before playback began rejects too, as does a video found missing (the frames
        // play instead): only a refusal of the video still meant to play counts
        if (video !== this.video || !this.playing || !this.usesVideo) return;
        this.pause();
        this.onError?.(`the review video does not play: ${(e as Error).message}`);
      });
      this.followEachFrame();
    } else {
      this.schedule();
    }
  }

  toggle(): void {
    if (this.playing) this.pause();
    else this.play();
  }

  pause(): void {
    const wasPlaying = this.playing;
    this.playing = false;
    window.clearTimeout(this.timer);
    window.cancelAnimationFrame(this.frameRequest);
    this.ui.play.textContent = "Play";
    this.ui.play.setAttribute("aria-pressed", "false");
    if (this.video && !this.video.paused) this.video.pause();
    // a video stopped between two steps goes back to the step the table shows
    if (wasPlaying && this.usesVideo) this.show(this.index);
  }

  /** The step the playing video is at: the table, scrubber and other cameras follow it. */
  private follow(): void {
    const video = this.video;
    if (!this.playing || !video || !this.usesVideo) return;
    const at = Math.floor(video.currentTime * this.controlHz + 1e-6);
    if (at !== this.index) this.showStep(at, false);
    if (video.ended || at >= this.lastIndex) {
      this.pause();
      this.show(this.lastIndex);
    }
  }

  private followEachFrame(): void {
    window.cancelAnimationFrame(this.frameRequest);
    this.frameRequest = window.requestAnimationFrame(() => {
      this.follow();
      if (this.playing && this.usesVideo) this.followEachFrame();
    });
  }

  private schedule(): void {
    window.clearTimeout(this.timer);
    const periodMs = 1000 / (this.controlHz * this.speed);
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
        if (this.usesVideo && camera === kVideoCamera) continue;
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
