// Timeline: play/pause, scrub, speed, and the keyboard (space, arrows,
// Home/End, [ and ] for speed).
export class Timeline {
  constructor(app) {
    this.app = app;
    this.playing = true;
    this.speed = 1;
    this.play = document.getElementById('play');
    this.scrub = document.getElementById('scrub');
    this.label = document.getElementById('frame-label');
    this.play.addEventListener('click', () => this.toggle());
    this.scrub.addEventListener('input', () => { this.pause(); this.app.seek(Number(this.scrub.value)); });
    document.getElementById('speed').addEventListener('change', (e) => { this.speed = Number(e.target.value); });
    window.addEventListener('keydown', (e) => {
      if (e.target instanceof HTMLInputElement && e.target.type !== 'range') return;
      if (e.target instanceof HTMLSelectElement) return;
      if (e.code === 'Space') { e.preventDefault(); this.toggle(); }
      else if (e.code === 'ArrowRight') { e.preventDefault(); this.stepFrames(1); }
      else if (e.code === 'ArrowLeft') { e.preventDefault(); this.stepFrames(-1); }
      else if (e.code === 'Home') { e.preventDefault(); this.pause(); this.app.seek(0); }
      else if (e.code === 'End') { e.preventDefault(); this.pause(); const n = this.app.status().frameCount; if (n) this.app.seek(n - 1); }
      else if (e.key === '[' || e.key === ']') { e.preventDefault(); this.changeSpeed(e.key === ']' ? 1 : -1); }
    });
  }
  changeSpeed(dir) {
    const sel = document.getElementById('speed');
    const i = Math.min(sel.options.length - 1, Math.max(0, sel.selectedIndex + dir));
    sel.selectedIndex = i;
    this.speed = Number(sel.value);
  }
  toggle() { this.playing ? this.pause() : this.resume(); }
  pause() { this.playing = false; this.play.textContent = '▶'; }
  resume() { this.playing = true; this.play.textContent = '⏸'; }
  stepFrames(n) {
    this.pause();
    const s = this.app.status();
    if (s.frameCount === 0) return;
    this.app.seek(((s.frame + n) % s.frameCount + s.frameCount) % s.frameCount);
  }
  /** Advances by `dtS` seconds of wall time when playing. */
  tick(dtS) { if (this.playing) this.app.step(dtS * this.speed); }
  /** Shows `status`'s frame. */
  show(status) {
    this.scrub.max = String(Math.max(0, status.frameCount - 1));
    if (document.activeElement !== this.scrub) this.scrub.value = String(status.frame);
    this.label.textContent = `${status.frame} / ${status.frameCount}`;
  }
}
