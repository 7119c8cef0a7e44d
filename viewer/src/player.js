// The player: play/pause, speed 0.25x-4x, a time slider and keyboard shortcuts
// (space play/pause, left/right step 0.1 s or 1 s with shift, +/- speed, Home/End).
export const SPEEDS = [0.25, 0.5, 1, 2, 4];

export class Player {
  constructor(run, draw) {
    this.run = run;
    this.drawFn = draw;
    this.time = run.t0;
    this.speed = 1;
    this.playing = false;
    this.dirty = true;
    this.last = null;
    this.slider = document.getElementById('slider');
    this.button = document.getElementById('play');
    this.speedSelect = document.getElementById('speed');
    this.timeLabel = document.getElementById('time');
    this.slider.min = String(run.t0);
    this.slider.max = String(run.t1);
    this.slider.step = '0.001';
    this.speedSelect.replaceChildren(...SPEEDS.map((s) => new Option(`${s}x`, String(s), s === 1, s === 1)));
    this.slider.addEventListener('input', () => this.seek(Number(this.slider.value)));
    this.button.addEventListener('click', () => { this.toggle(); this.button.blur(); });
    this.speedSelect.addEventListener('change', () => { this.setSpeed(Number(this.speedSelect.value)); this.speedSelect.blur(); });
    window.addEventListener('keydown', (ev) => this.#key(ev));
    const loop = (now) => {
      if (this.playing) {
        const dt = this.last === null ? 0 : Math.min(0.1, (now - this.last) / 1000);
        this.time += dt * this.speed;
        if (this.time >= run.t1) {
          this.time = run.t1;
          this.pause();
        }
        this.dirty = true;
      }
      this.last = now;
      if (this.dirty) this.#draw();
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  #key(ev) {
    if (ev.target instanceof HTMLInputElement && ev.target.type === 'text') return;
    const step = ev.shiftKey ? 1 : 0.1;
    switch (ev.key) {
      case ' ': this.toggle(); break;
      case 'ArrowRight': this.seek(this.time + step); break;
      case 'ArrowLeft': this.seek(this.time - step); break;
      case '+': case '=': this.setSpeed(SPEEDS[Math.min(SPEEDS.length - 1, SPEEDS.indexOf(this.speed) + 1)]); break;
      case '-': case '_': this.setSpeed(SPEEDS[Math.max(0, SPEEDS.indexOf(this.speed) - 1)]); break;
      case 'Home': this.seek(this.run.t0); break;
      case 'End': this.seek(this.run.t1); break;
      default: return;
    }
    ev.preventDefault();
  }

  #draw() {
    this.dirty = false;
    this.slider.value = String(this.time);
    this.timeLabel.textContent = `${(this.time - this.run.t0).toFixed(2)} / ${this.run.duration.toFixed(2)} s`;
    this.button.textContent = this.playing ? 'Pause' : 'Play';
    this.drawFn(this.time);
  }

  requestDraw() { this.dirty = true; }

  /// Moves to time t (clamped to the run) and redraws at once, so a screenshot right after sees it.
  seek(t) {
    this.time = Math.min(this.run.t1, Math.max(this.run.t0, Number(t) || 0));
    this.#draw();
  }

  play() {
    if (this.time >= this.run.t1) this.time = this.run.t0;
    this.playing = true;
    this.last = null;
    this.dirty = true;
  }

  pause() {
    this.playing = false;
    this.dirty = true;
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }

  setSpeed(s) {
    const v = SPEEDS.includes(Number(s)) ? Number(s) : 1;
    this.speed = v;
    this.speedSelect.value = String(v);
  }
}
