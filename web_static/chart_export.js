// Saving a chart as an image: PNG composed in the browser from the chart's canvas (uPlot draws
// the axes there) with the title, the legend and the smoothing drawn around it; SVG from the
// server (GET /api/plot), which draws the same lines from the job store as `segnav plot` does.

const css = (name, fallback) => getComputedStyle(document.documentElement).getPropertyValue(name).trim() || fallback;

/**
 * A PNG blob of `chart` (a LineChart) with `title`, `note` (what was smoothed and how) and a legend
 * of `legend` entries [{label, color}] above the plot.
 */
export function chartPng(chart, { title, note, legend }) {
  const plot = chart?.plot;
  if (!plot) return Promise.reject(new Error('the chart has not drawn yet'));
  const source = plot.ctx.canvas;
  const ratio = source.width / Math.max(1, plot.width);
  const font = 12 * ratio;
  const pad = 10 * ratio;
  const measure = document.createElement('canvas').getContext('2d');
  measure.font = `${font}px system-ui, sans-serif`;
  // Legend rows: swatch + label, wrapped to the plot's width.
  const rows = [[]];
  let x = 0;
  for (const item of legend) {
    const w = 18 * ratio + measure.measureText(item.label).width + 14 * ratio;
    if (x + w > source.width - 2 * pad && rows[rows.length - 1].length) { rows.push([]); x = 0; }
    rows[rows.length - 1].push({ ...item, x });
    x += w;
  }
  const head = pad + font * 1.4 + (note ? font * 1.3 : 0) + rows.length * font * 1.5 + pad / 2;
  const canvas = document.createElement('canvas');
  canvas.width = source.width + 2 * pad;
  canvas.height = source.height + head + pad;
  const ctx = canvas.getContext('2d');
  ctx.fillStyle = css('--panel', '#161b22');
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = css('--text', '#e6edf3');
  ctx.font = `600 ${font * 1.2}px system-ui, sans-serif`;
  let y = pad + font * 1.1;
  ctx.fillText(title, pad, y);
  ctx.font = `${font}px system-ui, sans-serif`;
  if (note) {
    y += font * 1.3;
    ctx.fillStyle = css('--muted', '#8b93a7');
    ctx.fillText(note, pad, y);
  }
  for (const row of rows) {
    y += font * 1.5;
    for (const item of row) {
      ctx.fillStyle = item.color;
      ctx.fillRect(pad + item.x, y - font * 0.45, 14 * ratio, 3 * ratio);
      ctx.fillStyle = css('--text', '#e6edf3');
      ctx.fillText(item.label, pad + item.x + 18 * ratio, y);
    }
  }
  ctx.drawImage(source, pad, head);
  return new Promise((resolve, reject) => canvas.toBlob((b) => (b ? resolve(b) : reject(new Error('PNG encoding failed'))), 'image/png'));
}

/** The server-drawn figure of `keys` of `jobs`' metrics of `kind` (GET /api/plot). */
export function plotUrl({ jobs, keys, kind = 'train', smoothing = 0, log = false, title, format = 'svg' }) {
  const q = new URLSearchParams({ job: jobs.join(','), metric: keys.join(','), kind, smoothing: String(smoothing), format });
  if (log) q.set('log', '1');
  if (title) q.set('title', title);
  return `/api/plot?${q}`;
}

/** Saves `blob` as a file named `name` (an object URL clicked through a temporary link). */
export function saveBlob(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}

export const fileSlug = (s) => s.toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '') || 'chart';
