// Per-frame metrics of the selected method: contact error, penetration and
// solve time now, and a plot of the three over the take (direct dashed).
const COLORS = { contact: '#5fd68a', penetration: '#ff6b6b', solve: '#6ab0ff' };

function cm(m) { return m === null || m === undefined || Number.isNaN(m) ? '–' : `${(m * 100).toFixed(1)} cm`; }

export class Metrics {
  constructor(app) {
    this.app = app;
    this.now = document.getElementById('metrics-now');
    this.plot = document.getElementById('plot');
    this.contacts = document.getElementById('contacts');
    this.lastDraw = -1e9;
  }

  show(status, tMs) {
    const direct = status.directView ? ` · direct ${status.directSolveMicros.toFixed(0)} µs` : '';
    this.now.textContent = `${status.method}: contact ${cm(status.contactErrorM)}, penetration ${cm(status.penetrationM)}, solve ${status.solveMicros.toFixed(0)} µs${direct}`;
    this.contacts.textContent = status.contacts.length
      ? status.contacts.map((c) => `${c.target} → ${c.element} ${cm(c.distance_m)}${c.direct_distance_m === undefined || c.direct_distance_m === null ? '' : ` (direct ${cm(c.direct_distance_m)})`}`).join('; ')
      : 'none on this frame';
    if (tMs - this.lastDraw < 250) return; // the plot needs no 60 Hz
    this.lastDraw = tMs;
    this.draw(status);
  }

  draw(status) {
    const ctx = this.plot.getContext('2d');
    const { width: w, height: h } = this.plot;
    ctx.fillStyle = '#111';
    ctx.fillRect(0, 0, w, h);
    const series = (name) => this.app.series(name);
    const max = (arr) => arr.reduce((m, v) => (Number.isFinite(v) && v > m ? v : m), 0);
    const contact = series('contact'), pen = series('penetration'), solve = series('solve');
    const dContact = status.directView ? series('direct-contact') : [];
    const dPen = status.directView ? series('direct-penetration') : [];
    const mMax = Math.max(0.01, max(contact), max(pen), max(dContact), max(dPen));
    const sMax = Math.max(1, max(solve));
    const n = Math.max(1, status.frameCount);
    const x = (i) => ((i + 0.5) / n) * w;
    // solve time: bars in the lower third
    ctx.fillStyle = '#2a4a70';
    solve.forEach((t, i) => { if (Number.isFinite(t)) { const bh = (t / sMax) * (h / 3); ctx.fillRect(x(i) - w / n / 2, h - bh, Math.max(1, w / n - 0.5), bh); } });
    const line = (arr, color, dash) => {
      ctx.strokeStyle = color;
      ctx.setLineDash(dash ? [3, 3] : []);
      ctx.beginPath();
      let pen = false;
      arr.forEach((v, i) => {
        if (!Number.isFinite(v)) { pen = false; return; }
        const y = h - 4 - (v / mMax) * (h - 16);
        if (pen) ctx.lineTo(x(i), y); else ctx.moveTo(x(i), y);
        pen = true;
      });
      ctx.stroke();
    };
    line(dContact, COLORS.contact, true);
    line(dPen, COLORS.penetration, true);
    line(contact, COLORS.contact, false);
    line(pen, COLORS.penetration, false);
    ctx.setLineDash([]);
    ctx.fillStyle = '#fff';
    ctx.fillRect(x(status.frame), 0, 1, h);
    ctx.font = '10px sans-serif';
    ctx.fillStyle = COLORS.contact; ctx.fillText(`contact (max ${(mMax * 100).toFixed(1)} cm)`, 4, 10);
    ctx.fillStyle = COLORS.penetration; ctx.fillText('penetration', 130, 10);
    ctx.fillStyle = COLORS.solve; ctx.fillText(`solve (max ${sMax.toFixed(0)} µs)`, 200, 10);
  }
}
