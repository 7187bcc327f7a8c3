// Training charts as small multiples: one chart per group of metrics that mean the same kind of
// thing (the job kind's schema declares the groups: GET /api/job-kinds -> kinds[].charts), each
// line drawn raw (faint) and smoothed with an exponential moving average, a log-scale toggle per
// chart, and the counters (step, episodes, elapsed ...) as text. The same panels overlay several
// jobs on the compare page.
import { LineChart, fmtNum } from './charts.js';
import { chartPng, plotUrl, saveBlob, fileSlug } from './chart_export.js';

export const SERIES_COLORS = ['#58a6ff', '#f0883e', '#3fb950', '#d2a8ff', '#ff7b72', '#e3b341', '#79c0ff', '#a5d6ff',
  '#56d4dd', '#db61a2', '#8b949e', '#bf8700'];

/** TensorBoard's smoothing: an EMA with weight `alpha` in [0, 1), debiased at the start; nulls stay null. */
export function ema(values, alpha) {
  if (!(alpha > 0)) return values.slice();
  const out = new Array(values.length);
  let last = 0;
  let n = 0;
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    if (v == null || Number.isNaN(v)) { out[i] = null; continue; }
    last = alpha * last + (1 - alpha) * v;
    n++;
    out[i] = last / (1 - alpha ** n);
  }
  return out;
}

/**
 * The chart groups with the keys the metrics hold, in the schema's order, then an "Other" group
 * for numeric keys no group names (counters excluded). `values`: an array of metric value objects.
 */
export function presentGroups(charts, values) {
  const numeric = new Set();
  for (const v of values) for (const [k, x] of Object.entries(v || {})) if (typeof x === 'number') numeric.add(k);
  const named = new Set(charts?.counters || []);
  const groups = [];
  for (const g of charts?.groups || []) {
    for (const k of g.keys) named.add(k);
    const keys = g.keys.filter((k) => numeric.has(k));
    if (keys.length) groups.push({ ...g, keys });
  }
  const other = [...numeric].filter((k) => !named.has(k)).sort();
  if (other.length) groups.push({ title: 'Other', keys: other, log: false, note: 'keys the job kind does not group' });
  return groups;
}

/** "step 1,200 · phase ppo · elapsed 3m 02s": the counters of the newest values. */
export function countersText(charts, latest) {
  const parts = [];
  for (const k of charts?.counters || []) {
    const v = latest?.[k];
    if (v == null) continue;
    if (k === 'elapsed_s' || k === 'eta_s') parts.push(`${k === 'eta_s' ? 'eta' : 'elapsed'} ${duration(v)}`);
    else parts.push(`${k} ${typeof v === 'number' ? v.toLocaleString('en-US', { maximumFractionDigits: 2 }) : v}`);
  }
  return parts.join(' · ');
}

function duration(s) {
  s = Math.round(s);
  if (s < 60) return `${s}s`;
  if (s < 3600) return `${Math.floor(s / 60)}m ${String(s % 60).padStart(2, '0')}s`;
  return `${Math.floor(s / 3600)}h ${String(Math.floor(s / 60) % 60).padStart(2, '0')}m`;
}

const slug = (s) => s.toLowerCase().replace(/[^a-z0-9]+/g, '-');
const stepFmt = (v) => (v >= 1e6 ? `${(v / 1e6).toFixed(1)}M` : v >= 1e3 ? `${(v / 1e3).toFixed(0)}k` : String(v));

/** Lines with their own x values on one x axis: the union of the xs, gaps as nulls. */
function align(lines) {
  const xs = [...new Set(lines.flatMap((l) => l.xs))].sort((a, b) => a - b);
  const index = new Map(xs.map((x, i) => [x, i]));
  const columns = lines.map((l) => {
    const col = new Array(xs.length).fill(null);
    l.xs.forEach((x, i) => { col[index.get(x)] = l.ys[i]; });
    return col;
  });
  return { xs, columns };
}

/**
 * Panels in `container`, each {title, note, log, lines: [{label, color, xs, ys}]}. render() keeps a
 * panel's chart while its lines stay the same and rebuilds it when they change or its scale is
 * toggled. smoothing(): the EMA weight to draw with.
 */
export class SmallMultiples {
  constructor(container, { xLabel = 'step', smoothing = () => 0 } = {}) {
    this.container = container;
    this.xLabel = xLabel;
    this.smoothing = smoothing;
    this.panels = new Map(); // title -> {card, chartBox, chart, signature, log}
  }

  render(panels) {
    this.last = panels;
    const keep = new Set();
    for (const p of panels) {
      keep.add(p.title);
      let entry = this.panels.get(p.title);
      if (!entry) entry = this.addPanel(p);
      entry.note.textContent = p.note || '';
      const signature = p.lines.map((l) => `${l.label}|${l.color}`).join(',') + (entry.log ? '|log' : '');
      if (!entry.chart || entry.signature !== signature) {
        entry.chart?.dispose();
        entry.signature = signature;
        entry.chart = new LineChart(entry.chartBox, {
          xLabel: this.xLabel,
          xFmt: stepFmt,
          series: p.lines.flatMap((l) => [
            { label: `${l.label} (raw)`, color: `${l.color}55`, width: 1, fmt: fmtNum },
            { label: l.label, color: l.color, width: 2, fmt: fmtNum },
          ]),
          scales: { y: entry.log ? { distr: 3 } : { auto: true } },
          yAxes: [{ scale: 'y', fmt: fmtNum }],
        });
      }
      const alpha = this.smoothing();
      const { xs, columns } = align(p.lines.map((l) => ({
        xs: l.xs,
        // A log scale cannot show zero or negative values.
        ys: entry.log ? l.ys.map((v) => (v > 0 ? v : null)) : l.ys,
      })));
      entry.chart.setData(xs, ...columns.flatMap((c) => [c, ema(c, alpha)]));
      entry.lines = p.lines;
      // SVG: the server draws the same lines from the store where the panel says which they are.
      const svg = entry.card.querySelector('[data-save=svg]');
      svg.hidden = !p.source;
      if (p.source) {
        svg.href = plotUrl({ ...p.source, smoothing: alpha, log: entry.log, title: p.title });
        svg.download = `${fileSlug(p.title)}.svg`;
      }
      this.container.append(entry.card); // keeps the panels in the order given
    }
    for (const [title, entry] of this.panels) {
      if (keep.has(title)) continue;
      entry.chart?.dispose();
      entry.card.remove();
      this.panels.delete(title);
    }
  }

  addPanel(p) {
    const card = document.createElement('div');
    card.className = 'card chart-card small-multiple';
    card.dataset.chart = slug(p.title);
    card.innerHTML = `<div class="card-head"><span class="sm-title"></span> <span class="card-note"></span>
      <span class="chart-save"><button class="btn btn-small" type="button" data-save="png">PNG</button>
      <a class="btn btn-small" data-save="svg" hidden>SVG</a></span>
      <label class="log-toggle"><input type="checkbox"> log</label></div><div class="chart"></div>`;
    card.querySelector('.sm-title').textContent = p.title;
    const entry = { card, chartBox: card.querySelector('.chart'), note: card.querySelector('.card-note'), chart: null,
      signature: '', log: !!p.log };
    const png = card.querySelector('[data-save=png]');
    png.dataset.testid = `save-png-${slug(p.title)}`;
    png.addEventListener('click', () => this.savePng(p.title));
    card.querySelector('[data-save=svg]').dataset.testid = `save-svg-${slug(p.title)}`;
    const toggle = card.querySelector('input');
    toggle.checked = entry.log;
    toggle.dataset.testid = `log-${slug(p.title)}`;
    toggle.addEventListener('change', () => { entry.log = toggle.checked; if (this.last) this.render(this.last); });
    this.panels.set(p.title, entry);
    return entry;
  }

  /** Saves a panel as PNG: its chart with the title, the legend and the smoothing used. */
  async savePng(title) {
    const entry = this.panels.get(title);
    if (!entry?.chart) return;
    const alpha = this.smoothing();
    const note = [entry.note.textContent, alpha > 0 ? `faint: raw; solid: EMA smoothing ${alpha.toFixed(2)}` : 'raw values',
      entry.log ? 'log scale' : ''].filter(Boolean).join(' · ');
    const blob = await chartPng(entry.chart, { title, note, legend: (entry.lines || []).map((l) => ({ label: l.label, color: l.color })) });
    this.lastSaved = { title, bytes: blob.size };
    saveBlob(blob, `${fileSlug(title)}.png`);
  }

  dispose() {
    for (const entry of this.panels.values()) entry.chart?.dispose();
    this.panels.clear();
    this.container.replaceChildren();
  }
}

/** The smoothing slider's weight, kept across pages. */
export const smoothingSetting = {
  key: 'segnav.smoothing',
  get() {
    const stored = localStorage.getItem(this.key);
    const v = stored == null ? NaN : Number(stored);
    return Number.isFinite(v) ? Math.min(0.99, Math.max(0, v)) : 0.6;
  },
  set(v) { localStorage.setItem(this.key, String(v)); },
  /** Wires an <input type=range> (and its value label) to the setting; onChange() redraws. */
  bind(input, label, onChange) {
    input.value = String(this.get());
    const show = () => { label.textContent = Number(input.value).toFixed(2); };
    show();
    input.addEventListener('input', () => { this.set(Number(input.value)); show(); onChange(); });
  },
};
