// Per-frame metrics: the last solve time and a plot of solve time over the take.
export class Metrics {
  constructor(app) {
    this.app = app;
    this.now = document.getElementById('solve-now');
    this.plot = document.getElementById('plot');
    this.contacts = document.getElementById('contacts');
    this.lastDraw = 0;
  }
  show(status, tMs) {
    this.now.textContent = `${status.solveMicros.toFixed(1)} µs (${status.method})`;
    this.contacts.textContent = status.contacts.length ? String(status.contacts.length) : 'none until the solver lands';
    if (tMs - this.lastDraw < 250) return; // the plot needs no 60 Hz
    this.lastDraw = tMs;
    const times = this.app.solve_times();
    const ctx = this.plot.getContext('2d');
    const { width: w, height: h } = this.plot;
    ctx.fillStyle = '#111';
    ctx.fillRect(0, 0, w, h);
    let max = 1;
    for (const t of times) if (t > max) max = t;
    ctx.fillStyle = '#6ab0ff';
    const bw = w / Math.max(1, times.length);
    times.forEach((t, i) => { if (!Number.isNaN(t)) ctx.fillRect(i * bw, h - (t / max) * (h - 12), Math.max(1, bw - 0.5), (t / max) * (h - 12)); });
    ctx.fillStyle = '#fff';
    ctx.fillRect((status.frame + 0.5) * bw, 0, 1, h);
    ctx.fillStyle = '#aab';
    ctx.font = '10px sans-serif';
    ctx.fillText(`max ${max.toFixed(0)} µs`, 4, 10);
  }
}
