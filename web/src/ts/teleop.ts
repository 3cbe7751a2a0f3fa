// Keyboard and gamepad teleoperation: held keys and stick deflections become one end-effector
// delta per 100 ms tick, scaled by the operator's speed settings.

import { isActivatable, isTextEntry } from "./dom.js";

/** Per-step magnitudes: metres for translation, radians for rotation. */
export interface TeleopSpeeds {
  translation_m: number;
  rotation_rad: number;
}

export type DemoKey = "save" | "discard" | "rerecord";

export interface TeleopHooks {
  /** Sends one teleop action [dx, dy, dz, droll, dpitch, dyaw, gripper]. */
  send(action: number[]): void;
  /** False while teleop commands would be refused (another driver runs, no connection). */
  canSend(): boolean;
  speeds(): TeleopSpeeds;
  /** The demo shortcuts: Enter, Backspace, Shift+R. */
  onDemoKey(key: DemoKey): void;
  /** The gripper toggled; true = open. */
  onGripper(open: boolean): void;
  /** The held keys changed (for the key-help highlighting). */
  onHeld(codes: ReadonlySet<string>): void;
}

/** Unit direction per key code in the action's (x, y, z, yaw) axes. */
const kKeyAxes: Record<string, [number, number, number, number]> = {
  KeyW: [1, 0, 0, 0],
  KeyS: [-1, 0, 0, 0],
  KeyA: [0, 1, 0, 0],
  KeyD: [0, -1, 0, 0],
  KeyR: [0, 0, 1, 0],
  KeyF: [0, 0, -1, 0],
  KeyQ: [0, 0, 0, 1],
  KeyE: [0, 0, 0, -1],
};

/** Commands resend period while input is held, ms (docs/api.md: every 100 ms). */
export const kTeleopPeriodMs = 100;
/** After a gripper toggle, keep stepping this long so the fingers get to move, ms. */
const kGripperSettleMs = 1200;
const kStickDeadzone = 0.15;

export class Teleop {
  private readonly held = new Set<string>();
  private gripperOpen = true;
  private gripperSettleUntil = 0;
  private lastSentAt = 0;
  private stick: [number, number, number, number] = [0, 0, 0, 0];
  private padButtonDown = false;
  private padLoop = 0;
  private timer = 0;
  private gamepadName: string | null = null;
  onGamepad: ((name: string | null) => void) | null = null;

  constructor(private readonly hooks: TeleopHooks) {}

  start(): void {
    window.addEventListener("keydown", (e) => this.keyDown(e));
    window.addEventListener("keyup", (e) => this.keyUp(e));
    // a key released while the window was not focused never sends keyup
    window.addEventListener("blur", () => this.releaseAll());
    window.addEventListener("gamepadconnected", () => this.startGamepad());
    window.addEventListener("gamepaddisconnected", () => this.startGamepad());
    this.startGamepad();
    this.timer = window.setInterval(() => this.tick(), kTeleopPeriodMs);
  }

  stop(): void {
    window.clearInterval(this.timer);
    cancelAnimationFrame(this.padLoop);
  }

  get gripperIsOpen(): boolean {
    return this.gripperOpen;
  }

  /** Adopts the measured gripper state while the operator is not commanding it. */
  syncGripper(measuredOpen: number): void {
    if (performance.now() - this.lastSentAt < 1500) return;
    const open = measuredOpen > 0.5;
    if (open !== this.gripperOpen) {
      this.gripperOpen = open;
      this.hooks.onGripper(open);
    }
  }

  /** After a reset the gripper starts open. */
  resetGripper(): void {
    this.gripperOpen = true;
    this.hooks.onGripper(true);
  }

  toggleGripper(): void {
    this.gripperOpen = !this.gripperOpen;
    this.gripperSettleUntil = performance.now() + kGripperSettleMs;
    this.hooks.onGripper(this.gripperOpen);
    this.tick();
  }

  private keyDown(e: KeyboardEvent): void {
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    if (isTextEntry(e.target)) return;
    if (e.code === "Enter" || e.code === "NumpadEnter") {
      if (isActivatable(e.target) || e.repeat) return;
      e.preventDefault();
      this.hooks.onDemoKey("save");
      return;
    }
    if (e.code === "Backspace") {
      if (e.repeat) return;
      e.preventDefault();
      this.hooks.onDemoKey("discard");
      return;
    }
    if (e.code === "KeyR" && e.shiftKey) {
      if (e.repeat) return;
      e.preventDefault();
      this.hooks.onDemoKey("rerecord");
      return;
    }
    if (e.code === "Space") {
      if (isActivatable(e.target)) return;
      e.preventDefault();
      if (!e.repeat) this.toggleGripper();
      return;
    }
    if (e.code in kKeyAxes) {
      e.preventDefault();
      if (!this.held.has(e.code)) {
        this.held.add(e.code);
        this.hooks.onHeld(this.held);
        // the first press moves at once; holding resends on the tick
        if (this.held.size === 1) this.tick();
      }
    }
  }

  private keyUp(e: KeyboardEvent): void {
    if (this.held.delete(e.code)) this.hooks.onHeld(this.held);
  }

  private releaseAll(): void {
    if (this.held.size === 0) return;
    this.held.clear();
    this.hooks.onHeld(this.held);
  }

  /** The combined unit-scale input in (x, y, z, yaw), each in [-1, 1]. */
  private input(): [number, number, number, number] {
    const sum: [number, number, number, number] = [...this.stick];
    for (const code of this.held) {
      const axes = kKeyAxes[code];
      if (!axes) continue;
      for (let i = 0; i < 4; i++) sum[i] = (sum[i] ?? 0) + (axes[i] ?? 0);
    }
    return sum.map((v) => Math.max(-1, Math.min(1, v))) as [number, number, number, number];
  }

  private tick(): void {
    const [x, y, z, yaw] = this.input();
    const moving = x !== 0 || y !== 0 || z !== 0 || yaw !== 0;
    const now = performance.now();
    if (!moving && now > this.gripperSettleUntil) return;
    if (now - this.lastSentAt < kTeleopPeriodMs * 0.5) return;
    if (!this.hooks.canSend()) return;
    const { translation_m: t, rotation_rad: r } = this.hooks.speeds();
    this.lastSentAt = now;
    this.hooks.send([x * t, y * t, z * t, 0, 0, yaw * r, this.gripperOpen ? 1 : 0]);
  }

  // --- gamepad: polled every animation frame while one is connected ----------------------

  private startGamepad(): void {
    cancelAnimationFrame(this.padLoop);
    const pad = this.firstPad();
    const name = pad ? pad.id : null;
    if (name !== this.gamepadName) {
      this.gamepadName = name;
      this.onGamepad?.(name);
    }
    if (!pad) {
      this.stick = [0, 0, 0, 0];
      return;
    }
    const poll = () => {
      this.pollGamepad();
      this.padLoop = requestAnimationFrame(poll);
    };
    this.padLoop = requestAnimationFrame(poll);
  }

  private firstPad(): Gamepad | null {
    if (!navigator.getGamepads) return null;
    for (const pad of navigator.getGamepads()) if (pad && pad.connected) return pad;
    return null;
  }

  private pollGamepad(): void {
    const pad = this.firstPad();
    if (!pad) {
      this.stick = [0, 0, 0, 0];
      return;
    }
    const axis = (i: number) => {
      const v = pad.axes[i] ?? 0;
      return Math.abs(v) < kStickDeadzone ? 0 : (v - Math.sign(v) * kStickDeadzone) / (1 - kStickDeadzone);
    };
    // standard mapping: left stick (0, 1), right stick (2, 3); up is negative
    this.stick = [-axis(1), -axis(0), -axis(3), -axis(2)];
    const button = pad.buttons[0]?.pressed ?? false;
    if (button && !this.padButtonDown) this.toggleGripper();
    this.padButtonDown = button;
  }
}
