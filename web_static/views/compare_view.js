// The compare page (#/compare/{id},{id},...): several jobs' curves and final numbers side by side.
import { api } from '../api.js';
import { SmallMultiples, presentGroups, smoothingSetting, SERIES_COLORS } from '../train_charts.js';
import { $, fmtCell } from './format.js';
import { CHART_POINTS, FALLBACK_CHARTS } from './job_view.js';

export class CompareView {
  constructor(ids) {
    this.ids = ids;
    this.disposed = false;
    this.root = $('#compare');
    this.root.hidden = false;
    $('#job').hidden = true;
    $('#no-job').hidden = true;
    $('#compare-error').hidden = true;
    $('#compare-title').textContent = `Compare ${ids.map((i) => `#${i}`).join(' · ')}`;
    $('#compare-summary').replaceChildren();
    $('#compare-config').replaceChildren();
    this.charts = new SmallMultiples($('#compare-charts'), { xLabel: 'step · episode', smoothing: () => smoothingSetting.get() });
    this.load();
  }

  async load() {
    try {
      const compare = await api.compare(this.ids);
      const data = await Promise.all(compare.jobs.map(async (job, index) => {
        const [train, episodes] = await Promise.all([
          api.metrics(job.id, { kind: 'train', maxPoints: CHART_POINTS }).then((r) => r.metrics || []),
          api.metrics(job.id, { kind: 'episode' }).then((r) => r.metrics || []),
        ]);
        return { job, train, episodes, color: SERIES_COLORS[index % SERIES_COLORS.length] };
      }));
      if (this.disposed) return;
      this.compare = compare;
      this.data = data;
      this.renderTables();
      this.render();
    } catch (e) {
      if (this.disposed) return;
      $('#compare-error').hidden = false;
      $('#compare-error').textContent = `could not compare: ${e.message}`;
    }
  }

  label(d) { return `#${d.job.id} ${d.job.kind}`; }

  /** One chart per metric, one line per job: train metrics over steps, then per-episode metrics. */
  render() {
    if (!this.data) return;
    const keys = [];
    for (const d of this.data) {
      const charts = this.compare.charts[d.job.kind] || FALLBACK_CHARTS;
      for (const g of presentGroups(charts, d.train.map((m) => m.values))) {
        for (const k of g.keys) if (!keys.some((x) => x.key === k)) keys.push({ key: k, group: g.title, log: g.log });
      }
    }
    const panels = keys.map(({ key, group, log }) => ({
      title: key,
      note: `${group} · over steps`,
      log,
      source: { jobs: this.data.filter((d) => d.train.some((m) => typeof m.values?.[key] === 'number')).map((d) => d.job.id),
        keys: [key], kind: 'train' },
      lines: this.data.filter((d) => d.train.some((m) => typeof m.values?.[key] === 'number')).map((d) => ({
        label: this.label(d),
        color: d.color,
        xs: d.train.map((m) => m.step ?? m.seq),
        ys: d.train.map((m) => (typeof m.values?.[key] === 'number' ? m.values[key] : null)),
      })),
    }));
    for (const key of ['spl', 'success', 'soft_spl']) {
      const lines = this.data.filter((d) => d.episodes.length).map((d) => ({
        label: this.label(d),
        color: d.color,
        xs: d.episodes.map((_, i) => i + 1),
        ys: d.episodes.map((m) => (typeof m.values?.[key] === 'number' ? m.values[key] : null)),
      }));
      if (lines.length) panels.push({ title: `per episode: ${key}`, note: 'over episodes, in finishing order', log: false, lines });
    }
    this.charts.render(panels);
  }

  renderTables() {
    const head = (cells) => { const tr = document.createElement('tr'); for (const c of cells) { const th = document.createElement('th'); th.textContent = c; tr.append(th); } return tr; };
    const swatch = (d) => {
      const td = document.createElement('td');
      const s = document.createElement('span');
      s.className = 'compare-swatch';
      s.style.background = d.color;
      const a = document.createElement('a');
      a.href = `#/jobs/${d.job.id}`;
      a.textContent = this.label(d);
      td.append(s, a);
      return td;
    };
    const cell = (v) => { const td = document.createElement('td'); td.textContent = fmtCell(v); return td; };
    const summary = $('#compare-summary');
    summary.replaceChildren(head(['job', 'state', 'SR', 'SPL', 'SoftSPL', 'episodes', 'steps/s', 'last step']));
    for (const d of this.data) {
      const last = d.train.length ? d.train[d.train.length - 1] : null;
      const s = { ...(last?.values || {}), ...(d.job.summary || {}) };
      const tr = document.createElement('tr');
      tr.dataset.job = d.job.id;
      tr.append(swatch(d), cell(d.job.state), cell(s.success), cell(s.spl), cell(s.soft_spl), cell(s.episodes),
        cell(s.steps_per_s ?? s.images_per_s), cell(last?.step));
      summary.append(tr);
    }
    const config = $('#compare-config');
    const diff = this.compare.config_diff || {};
    config.replaceChildren(head(['field', ...this.data.map((d) => this.label(d))]));
    const fields = Object.keys(diff).sort();
    for (const f of fields) {
      const tr = document.createElement('tr');
      tr.dataset.field = f;
      tr.append(cell(f), ...this.data.map((d) => cell(diff[f][String(d.job.id)])));
      config.append(tr);
    }
    if (!fields.length) {
      const tr = document.createElement('tr');
      const td = cell('the configs are the same');
      td.colSpan = this.data.length + 1;
      tr.append(td);
      config.append(tr);
    }
  }

  dispose() {
    this.disposed = true;
    this.charts.dispose();
    this.root.hidden = true;
  }
}
