// Playback: play, pause, step, seek and speed, at the clip's own frame rate (looping).

export class Player {
  /** onFrame(frame) is called whenever the frame changes. */
  constructor(onFrame) {
    this.onFrame = onFrame;
    this.frames = 0;
    this.frameTime = 1 / 30;
    this.speed = 1;
    this.frame = 0;
    this.playing = false;
    this.time = 0;       // seconds into the clip, while playing
    this.last = null;    // the previous animation frame's timestamp
  }

  setClip(frames, frameTime) {
    this.frames = frames;
    this.frameTime = frameTime > 0 ? frameTime : 1 / 30;
    this.seek(0);
  }

  play() {
    if (this.playing || this.frames < 2) return;
    this.playing = true;
    this.time = this.frame * this.frameTime;
    this.last = null;
    requestAnimationFrame((t) => this.#tick(t));
  }

  pause() {
    this.playing = false;
  }

  toggle() {
    if (this.playing) this.pause();
    else this.play();
  }

  step(delta) {
    this.pause();
    this.seek(this.frame + delta);
  }

  seek(frame) {
    const F = Math.max(1, this.frames);
    const f = ((Math.round(frame) % F) + F) % F;
    this.time = f * this.frameTime;
    if (f !== this.frame || frame === 0) {
      this.frame = f;
      this.onFrame(f);
    }
  }

  #tick(t) {
    if (!this.playing) return;
    if (this.last !== null) {
      this.time += (Math.min(0.25, (t - this.last) / 1000)) * this.speed;
      const duration = this.frames * this.frameTime;
      if (this.time >= duration) this.time %= duration;
      const f = Math.min(this.frames - 1, Math.floor(this.time / this.frameTime));
      if (f !== this.frame) {
        this.frame = f;
        this.onFrame(f);
      }
    }
    this.last = t;
    requestAnimationFrame((next) => this.#tick(next));
  }
}
