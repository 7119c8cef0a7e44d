// Time-series plots on plain <canvas> 2D with a cursor synced to the player. The static part
// (axes, ticks, curves, legend) is drawn once per size into an offscreen canvas; each frame only
// copies it and draws the cursor and the values under it.
import { lastAtOrBefore, niceTicks } from './kinematics.js';

const PAD = { left: 52, right: 10, top: 20, bottom: 22 };

function formatTick(v, step) {
  let digits = -Math.floor(Math.log10(step || 1) + 1e-9);
  if (Math.abs(step * 10 ** digits - Math.round(step * 10 ** digits)) > 1e-6) ++digits;  // steps of 2.5
  digits = Math.max(0, Math.min(8, digits));
  return v.toFixed(digits);
}

function formatValue(v) {
  if (!Number.isFinite(v)) return '-';
  const a = Math.abs(v);
  if (a >= 100) return v.toFixed(0);
  if (a >= 10) return v.toFixed(1);
  if (a >= 0.01 || a === 0) return v.toFixed(3);
  return v.toExponential(1);
}

export class TimePlot {
  /// spec: {title, unit, series: [{label, color, t, y, dash?}], hlines: [{y, label, color}],
  ///        bands: [{t0, t1, color, label}], t0, t1}
  constructor(container, spec, onSeek) {
    this.spec = spec;
    this.onSeek = onSeek;
    this.canvas = document.createElement('canvas');
    this.canvas.className = 'plot';
    this.canvas.setAttribute('aria-label', spec.title);
    container.appendChild(this.canvas);
    this.cache = document.createElement('canvas');
    this.size = [0, 0, 1];
    this.cursor = spec.t0;
    this.#range();
    const seek = (ev) => {
      const r = this.canvas.getBoundingClientRect();
      const x = ev.clientX - r.left;
      const w = r.width - PAD.left - PAD.right;
      if (w <= 0) return;
      this.onSeek?.(spec.t0 + Math.min(1, Math.max(0, (x - PAD.left) / w)) * (spec.t1 - spec.t0));
    };
    this.canvas.addEventListener('pointerdown', (ev) => { this.drag = true; this.canvas.setPointerCapture?.(ev.pointerId); seek(ev); });
    this.canvas.addEventListener('pointermove', (ev) => { if (this.drag) seek(ev); });
    this.canvas.addEventListener('pointerup', () => { this.drag = false; });
  }

  #range() {
    let lo = Infinity, hi = -Infinity;
    for (const s of this.spec.series) {
      for (let k = 0; k < s.y.length; ++k) {
        const v = s.y[k];
        if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
      }
    }
    for (const h of this.spec.hlines ?? []) if (Number.isFinite(h.y)) { lo = Math.min(lo, h.y); hi = Math.max(hi, h.y); }
    if (this.spec.zero) { lo = Math.min(lo, 0); hi = Math.max(hi, 0); }
    if (!Number.isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-9) { const m = Math.max(1e-3, Math.abs(lo) * 0.1); lo -= m; hi += m; }
    const pad = 0.06 * (hi - lo);
    this.y0 = lo - pad;
    this.y1 = hi + pad;
  }

  #layout() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(50, Math.round(this.canvas.clientWidth));
    const h = Math.max(40, Math.round(this.canvas.clientHeight));
    if (this.size[0] === w && this.size[1] === h && this.size[2] === dpr) return false;
    this.size = [w, h, dpr];
    for (const c of [this.canvas, this.cache]) { c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); }
    return true;
  }

  X(t) { const { t0, t1 } = this.spec; return PAD.left + (t - t0) / (t1 - t0 || 1) * (this.size[0] - PAD.left - PAD.right); }
  Y(v) { return PAD.top + (this.y1 - v) / (this.y1 - this.y0) * (this.size[1] - PAD.top - PAD.bottom); }

  #drawStatic() {
    const [w, h, dpr] = this.size;
    const g = this.cache.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    g.fillStyle = '#ffffff';
    g.fillRect(0, 0, w, h);
    const { t0, t1 } = this.spec;
    const xl = PAD.left, xr = w - PAD.right, yt = PAD.top, yb = h - PAD.bottom;
    for (const b of this.spec.bands ?? []) {
      g.fillStyle = b.color;
      g.fillRect(this.X(Math.max(t0, b.t0)), yt, this.X(Math.min(t1, b.t1)) - this.X(Math.max(t0, b.t0)), yb - yt);
    }
    g.font = '10px sans-serif';
    g.strokeStyle = '#e3e3e3';
    g.fillStyle = '#555';
    g.lineWidth = 1;
    const xt = niceTicks(t0, t1, Math.max(2, Math.floor((xr - xl) / 70)));
    const yticks = niceTicks(this.y0, this.y1, Math.max(2, Math.floor((yb - yt) / 28)));
    g.textAlign = 'center';
    g.textBaseline = 'top';
    for (const v of xt) {
      const x = Math.round(this.X(v)) + 0.5;
      g.beginPath(); g.moveTo(x, yt); g.lineTo(x, yb); g.stroke();
      g.fillText(formatTick(v, xt[1] - xt[0]), x, yb + 4);
    }
    g.textAlign = 'right';
    g.textBaseline = 'middle';
    for (const v of yticks) {
      const y = Math.round(this.Y(v)) + 0.5;
      g.beginPath(); g.moveTo(xl, y); g.lineTo(xr, y); g.stroke();
      g.fillText(formatTick(v, yticks[1] - yticks[0]), xl - 4, y);
    }
    g.strokeStyle = '#888';
    g.strokeRect(xl + 0.5, yt + 0.5, xr - xl, yb - yt);
    g.save();
    g.beginPath(); g.rect(xl, yt, xr - xl, yb - yt); g.clip();
    for (const hl of this.spec.hlines ?? []) {
      if (!Number.isFinite(hl.y)) continue;
      g.strokeStyle = hl.color; g.setLineDash([5, 4]); g.lineWidth = 1.2;
      const y = this.Y(hl.y);
      g.beginPath(); g.moveTo(xl, y); g.lineTo(xr, y); g.stroke();
      g.setLineDash([]);
      // The label sits under the line, left, away from the legend on the title row.
      g.fillStyle = hl.color; g.textAlign = 'left'; g.textBaseline = 'top';
      g.fillText(hl.label, xl + 4, y + 2);
    }
    for (const s of this.spec.series) {
      g.strokeStyle = s.color;
      g.lineWidth = 1.4;
      g.setLineDash(s.dash ?? []);
      g.beginPath();
      let pen = false;
      for (let k = 0; k < s.t.length; ++k) {
        const v = s.y[k];
        if (!Number.isFinite(v)) { pen = false; continue; }
        const x = this.X(s.t[k]), y = this.Y(v);
        if (pen) g.lineTo(x, y); else g.moveTo(x, y);
        pen = true;
      }
      g.stroke();
      g.setLineDash([]);
    }
    g.restore();
    g.fillStyle = '#222';
    g.font = 'bold 11px sans-serif';
    g.textAlign = 'left';
    g.textBaseline = 'top';
    const title = `${this.spec.title}${this.spec.unit ? ` [${this.spec.unit}]` : ''}`;
    g.fillText(title, xl, 4);
    this.titleEnd = xl + g.measureText(title).width;
  }

  /// Redraws at time t (cheap: the static layer is cached).
  draw(t) {
    if (this.#layout()) this.#drawStatic();
    this.cursor = t;
    const [w, h, dpr] = this.size;
    const g = this.canvas.getContext('2d');
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.drawImage(this.cache, 0, 0);
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    const cx = this.X(t);
    g.strokeStyle = '#d62728';
    g.lineWidth = 1.2;
    g.beginPath(); g.moveTo(cx, PAD.top); g.lineTo(cx, h - PAD.bottom); g.stroke();
    // Legend with the values at the cursor: right-aligned on the title row, or inside the plot's
    // top edge when the row is too short for both.
    g.font = '10px sans-serif';
    g.textBaseline = 'top';
    const entries = this.spec.series.map((s) => {
      const k = lastAtOrBefore(s.t, t);
      const v = k >= 0 ? s.y[k] : NaN;
      const text = `${s.label} ${formatValue(v)}`;
      return { text, color: s.color, w: g.measureText(text).width + 20 };
    });
    const total = entries.reduce((a, e) => a + e.w, 0);
    const inside = w - PAD.right - total < (this.titleEnd ?? 0) + 8;
    const y = inside ? PAD.top + 3 : 5;
    let x = w - PAD.right - (inside ? 4 : 0) - total;
    if (inside) {
      g.fillStyle = 'rgba(255, 255, 255, 0.85)';
      g.fillRect(x - 4, y - 2, total + 4, 14);
    }
    g.textAlign = 'left';
    for (const e of entries) {
      g.fillStyle = e.color;
      g.fillRect(x, y + 3, 9, 3);
      g.fillText(e.text, x + 12, y);
      x += e.w;
    }
  }
}
