// Playback of a motion (a file's BVH rows): play/pause, scrub, speed. The
// clock is the page's animation frame time, so speed and frame time agree
// whatever the display's refresh rate.
export class Player {
  // `show(index)` draws frame `index`; called whenever it changes.
  constructor(show) {
    this.show = show;
    this.frames = 0;
    this.frameTime = 1 / 30;
    this.index = 0;
    this.speed = 1;
    this.playing = false;
    this.clock = 0;  // seconds into the motion
    this.last = null;
    requestAnimationFrame((t) => this.tick(t));
  }

  load(frames, frameTime) {
    this.frames = frames;
    this.frameTime = frameTime > 0 ? frameTime : 1 / 30;
    this.seek(0);
    this.playing = frames > 1;
  }

  seek(index) {
    this.index = Math.max(0, Math.min(this.frames - 1, Math.round(index)));
    this.clock = this.index * this.frameTime;
    if (this.frames > 0) this.show(this.index);
  }

  tick(now) {
    if (this.last !== null && this.playing && this.frames > 1) {
      this.clock = (this.clock + ((now - this.last) / 1000) * this.speed) % (this.frames * this.frameTime);
      const index = Math.floor(this.clock / this.frameTime);
      if (index !== this.index) {
        this.index = index;
        this.show(index);
      }
    }
    this.last = now;
    requestAnimationFrame((t) => this.tick(t));
  }
}
