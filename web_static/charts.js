// Live line charts on uPlot (window.uPlot, loaded from /vendor/uplot/ by index.html). If uPlot did
// not load the dashboard still works; the chart boxes say why they are empty.

const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();

/**
 * A line chart that fills its container and follows its size. series: [{label, color, width?,
 * scale?, fmt?}], scales: uPlot scale options (e.g. {frac: {range: [0, 1]}}), axes: [{scale, side?, fmt?}]
 * for the y axes. setData(xs, ...ys) redraws at most once per animation frame.
 */
export class LineChart {
  constructor(container, { series, scales = {}, yAxes = [{ scale: 'y' }], xLabel = '', xFmt } = {}) {
    this.container = container;
    this.plot = null;
    this.data = null;
    this.queued = false;
    if (!window.uPlot) {
      container.classList.add('chart-missing');
      container.textContent = 'charts unavailable (uPlot not loaded from /vendor/uplot/)';
      return;
    }
    const text = css('--muted') || '#8b93a7';
    const grid = css('--grid') || '#2a2f3a';
    const axis = (o) => ({
      stroke: text,
      grid: { stroke: grid, width: 1 },
      ticks: { stroke: grid, width: 1 },
      font: '11px system-ui, sans-serif',
      size: 42,
      ...o,
    });
    const opts = {
      width: Math.max(100, container.clientWidth),
      height: Math.max(80, container.clientHeight),
      cursor: { drag: { x: false, y: false }, points: { size: 6 } },
      legend: { live: true },
      scales: { x: { time: false }, ...scales },
      series: [
        { label: xLabel, value: (u, v) => (v == null ? '—' : xFmt ? xFmt(v) : String(v)) },
        ...series.map((s) => ({
          label: s.label,
          stroke: s.color,
          width: s.width ?? 2,
          scale: s.scale || 'y',
          points: { show: false },
          spanGaps: true,
          value: (u, v) => (v == null ? '—' : s.fmt ? s.fmt(v) : fmtNum(v)),
        })),
      ],
      axes: [
        axis({ values: xFmt ? (u, vals) => vals.map(xFmt) : undefined }),
        ...yAxes.map((a, i) => axis({
          scale: a.scale,
          side: a.side ?? (i === 0 ? 3 : 1),
          grid: i === 0 ? { stroke: grid, width: 1 } : { show: false },
          size: i === 0 ? 46 : 54,
          values: a.fmt ? (u, vals) => vals.map(a.fmt) : undefined,
        })),
      ],
    };
    this.plot = new window.uPlot(opts, [[], ...series.map(() => [])], container);
    // Off the plot, the legend shows the newest values instead of dashes.
    this.hover = false;
    this.plot.over.addEventListener('mouseenter', () => { this.hover = true; });
    this.plot.over.addEventListener('mouseleave', () => { this.hover = false; setTimeout(() => this.showLatest(), 0); });
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
  }

  resize() {
    if (!this.plot) return;
    const legend = this.container.querySelector('.u-legend');
    const lh = legend ? legend.offsetHeight : 0;
    const w = Math.max(100, this.container.clientWidth);
    const h = Math.max(60, this.container.clientHeight - lh);
    if (w !== this.plot.width || h !== this.plot.height) this.plot.setSize({ width: w, height: h });
  }

  setData(...columns) {
    if (!this.plot) return;
    this.data = columns;
    if (this.queued) return;
    this.queued = true;
    requestAnimationFrame(() => {
      this.queued = false;
      this.plot.setData(this.data);
      this.showLatest();
      this.resize();
    });
  }

  showLatest() {
    if (!this.plot || this.hover) return;
    const n = this.plot.data[0]?.length || 0;
    if (n) this.plot.setLegend({ idx: n - 1 });
  }

  dispose() {
    this.resizeObserver?.disconnect();
    this.plot?.destroy();
    this.plot = null;
    this.container.textContent = '';
    this.container.classList.remove('chart-missing');
  }
}

export function fmtNum(v) {
  if (v == null || Number.isNaN(v)) return '—';
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a >= 10000) return v.toExponential(2);
  if (a >= 100) return v.toFixed(0);
  if (a >= 1) return v.toFixed(2);
  if (a >= 0.001) return v.toFixed(3);
  return v.toExponential(2);
}
