// One job's page: its header, live stream, KPIs, charts, episode table, replays, videos,
// layout panel, experiment tables and log.
import { api, NetworkError, isFinished } from '../api.js';
import { JobStream, FrameView } from '../stream.js';
import { LineChart } from '../charts.js';
import { ReplayPanel } from '../replay.js';
import { VideosCard } from '../videos.js';
import { chartPng, saveBlob, fileSlug } from '../chart_export.js';
import { SmallMultiples, presentGroups, countersText, smoothingSetting, SERIES_COLORS } from '../train_charts.js';
import { $, fmt3, fmtPct, parseTime, fmtDuration, fmtAgo, executorLine, configGist } from './format.js';
import { conn, kinds } from './shell.js';
import { LayoutPanel } from './layout_panel.js';
import { renderExperimentTables } from './experiment_tables.js';

const MAX_TABLE_ROWS = 1000;
const MAX_LOG_LINES = 5000;
const STREAMS = ['rgb', 'depth', 'goal_mask', 'map', 'predicted_mask', 'baseline_mask'];
const COLORS = { sr: '#3fb950', spl: '#58a6ff', softspl: '#d2a8ff', sps: '#f0883e' };
// Charts of a kind that declares none: counters and clocks are text, every other number a chart.
export const FALLBACK_CHARTS = { x_label: 'step', groups: [], counters: ['step', 'update', 'updates', 'total_steps', 'env_steps',
  'elapsed_s', 'eta_s', 'episodes', 'rnn_episodes', 'phase'] };
// Train metrics fetched for charts: the server keeps every row and sends this many, evenly spaced.
export const CHART_POINTS = 2000;


// What the job page asks of the page around it (app.js sets these): open another job (null: none),
// poll the jobs list now, and the list itself (a new summary shows in its row).
export const pageHooks = { go: () => {}, poll: () => {}, list: null };

export class JobView {
  constructor(job) {
    this.job = job;
    this.root = $('#job');
    this.episodes = [];     // episode metric values, in seq order
    this.summaries = [];    // summary metrics
    this.train = [];        // train metrics
    this.seen = new Set();  // metric seqs already applied
    this.cum = { s: 0, p: 0, q: 0, d: 0, xs: [], sr: [], spl: [], sspl: [] };
    this.pendingRows = [];  // episode rows from history, added to the table in one go
    this.syncing = 0;
    this.buffer = [];       // live messages held back while history loads
    this.logLines = [];
    this.disposed = false;
    this.stopping = false;
    this.deleting = false;

    this.frames = {};
    for (const tile of this.root.querySelectorAll('.tile[data-sensor]')) tile.remove();  // the last job's sensor tiles
    for (const s of STREAMS) {
      const canvas = $(`canvas[data-stream="${s}"]`, this.root);
      this.frames[s] = new FrameView(canvas, { smooth: s !== 'map' });
      canvas.closest('.frame-box').classList.remove('has-frame');
    }
    $('#mask-pair').dataset.count = '0';
    for (const s of ['predicted_mask', 'baseline_mask']) $(`canvas[data-stream="${s}"]`).hidden = true;
    $('#masks-wait').hidden = false;
    $('#iou').textContent = 'IoU —';
    this.iouTrace = null;
    $('#iou-trace').hidden = true;
    $('#layout-panel').hidden = true;
    this.layout = new LayoutPanel();  // L-sTDE jobs only
    for (const m of this.root.querySelectorAll('.tile-meta')) m.textContent = '';
    this.frameTimes = [];
    this.lastLatency = null;

    $('#episodes-body').replaceChildren();
    $('#experiment').hidden = true;
    $('#experiment-tables').replaceChildren();
    this.replay = new ReplayPanel($('#replay'), job.id);
    this.replay.close();
    this.videos = new VideosCard($('#videos'), job.id);
    this.videos.refresh();
    $('#episodes-body').onclick = (e) => {
      const row = e.target.closest('tr[data-episode]');
      if (row) this.replay.open(row.dataset.scene, row.dataset.episode);
    };
    $('#episodes-empty').hidden = false;
    $('#episodes-count').textContent = '';
    $('#log').textContent = '';
    $('#log-count').textContent = '';
    $('#config').textContent = JSON.stringify(job.config || {}, null, 2);
    $('#card-train').hidden = job.kind !== 'train';
    this.root.hidden = false;
    $('#no-job').hidden = true;

    const pct = (v) => (v == null ? '—' : v.toFixed(2));
    this.qualityChart = new LineChart($('#chart-quality'), {
      xLabel: 'episode',
      series: [
        { label: 'SR', color: COLORS.sr, fmt: fmt3 },
        { label: 'SPL', color: COLORS.spl, fmt: fmt3 },
        { label: 'SoftSPL', color: COLORS.softspl, fmt: fmt3 },
      ],
      scales: { y: { range: [0, 1] } },
      yAxes: [{ scale: 'y', fmt: pct }],
    });
    this.spsChart = new LineChart($('#chart-sps'), {
      xLabel: 'time',
      xFmt: (v) => (v < 60 ? `${Number(v.toPrecision(3))}s` : fmtDuration(v * 1000)),
      series: [{ label: 'steps/s', color: COLORS.sps, fmt: (v) => v.toFixed(0) }],
      scales: { y: { range: (u, min, max) => [0, Math.max(1, max * 1.1)] } },
    });
    this.charts = null;  // the kind's chart groups (GET /api/job-kinds), loaded below
    this.trainCharts = new SmallMultiples($('#train-charts'), { smoothing: () => smoothingSetting.get() });
    $('#train-counters').textContent = '';
    kinds.charts(job.kind).then((c) => {
      if (this.disposed) return;
      this.charts = c || FALLBACK_CHARTS;
      this.trainCharts.xLabel = this.charts.x_label || 'step';
      $('#train-x').textContent = `over ${this.trainCharts.xLabel}`;
      if (this.train.length) this.refreshTrain();
    });

    this.bindButtons();
    this.renderHeader();
    this.renderKpis();
    this.clock = setInterval(() => { this.renderTime(); this.renderLive(); }, 1000);

    this.stream = new JobStream(job.id, {
      onText: (msg) => this.onText(msg),
      onFrame: (h, jpeg) => this.onFrame(h, jpeg),
      onStatus: (s) => {
        conn.ws = s;
        conn.render();
        if (s === 'open' && this.hadSocket) this.sync(); // reconnected: fetch what we missed
        if (s === 'open') this.hadSocket = true;
        this.renderLive();
      },
    }, () => !isFinished(this.job) && !this.disposed);
    this.sync();
  }

  bindButtons() {
    const save = (chart, title, note, legend) => async () => {
      const blob = await chartPng(chart, { title: `${title} · job #${this.job.id}`, note, legend });
      saveBlob(blob, `job-${this.job.id}-${fileSlug(title)}.png`);
    };
    $('#save-quality').onclick = save(this.qualityChart, 'Success, SPL, SoftSPL', 'cumulative means over the finished episodes, unsmoothed',
      [{ label: 'SR', color: COLORS.sr }, { label: 'SPL', color: COLORS.spl }, { label: 'SoftSPL', color: COLORS.softspl }]);
    $('#save-sps').onclick = save(this.spsChart, 'Throughput', 'environment steps per second over time, unsmoothed',
      [{ label: 'steps/s', color: COLORS.sps }]);
    const stop = $('#stop-job');
    const del = $('#delete-job');
    stop.onclick = async () => {
      this.stopping = true;
      this.renderHeader();
      try {
        const j = await api.stopJob(this.job.id);
        if (j && j.id) this.updateJob(j, 'stop');
      } catch (e) {
        this.stopping = false;
        this.showError(`stop failed: ${e.message}`);
        this.renderHeader();
      }
    };
    let armed = null;
    del.textContent = 'Delete';
    del.classList.remove('btn-danger');
    del.onclick = async () => {
      if (!armed) {
        del.textContent = 'Click again to delete';
        del.classList.add('btn-danger');
        armed = setTimeout(() => { armed = null; del.textContent = 'Delete'; del.classList.remove('btn-danger'); }, 3000);
        return;
      }
      clearTimeout(armed);
      armed = null;
      this.deleting = true;
      try {
        await api.deleteJob(this.job.id);
        pageHooks.go(null);
        pageHooks.poll();
      } catch (e) {
        this.deleting = false;
        del.textContent = 'Delete';
        this.showError(`delete failed: ${e.message}`);
      }
    };
  }

  showError(msg) {
    const e = $('#job-error');
    e.hidden = !msg;
    e.textContent = msg || '';
  }

  updateJob(job, source) {
    const prevState = this.job.state;
    // The poll may be a little behind the stream; a finished state never goes back.
    if (source === 'poll' && isFinished(this.job) && !isFinished(job)) return;
    this.job = { ...this.job, ...job };
    if (job.state !== prevState) this.stopping = false;
    if (source !== 'summary' && job.summary && !this.summaries.length && !this.episodes.length) this.renderKpis();
    this.renderHeader();
  }

  gone() {
    this.showError('This job no longer exists on the server.');
  }

  renderHeader() {
    const j = this.job;
    // A finished job streams nothing: say so instead of "waiting" in boxes that got no frame.
    for (const w of this.root.querySelectorAll('.frame-box:not(.mask-pair) .frame-wait')) {
      w.dataset.wait ??= w.textContent;
      w.textContent = isFinished(j) ? 'no live frames: the job has ended' : w.dataset.wait;
    }
    $('#job-title').textContent = `${j.kind} #${j.id}`;
    const badge = $('#job-state');
    badge.textContent = this.stopping && !isFinished(j) ? 'stopping…' : j.state;
    badge.dataset.state = j.state;
    $('#job-dot').dataset.state = j.state;
    const gist = configGist(j);
    const total = j.config?.episodes;
    $('#job-sub').textContent = [gist, total ? `${total} episodes` : '', j.exit_status != null ? `exit ${j.exit_status}` : '']
      .filter(Boolean).join(' · ');
    $('#job-executor').textContent = executorLine(j.executor);
    const stop = $('#stop-job');
    stop.hidden = !(j.state === 'queued' || j.state === 'running');
    stop.disabled = this.stopping;
    stop.textContent = this.stopping ? 'Stopping…' : 'Stop';
    $('#delete-job').hidden = !isFinished(j);
    if (j.error) this.showError(String(j.error));
    this.renderTime();
    pageHooks.list.markActive();
  }

  renderTime() {
    const j = this.job;
    const created = parseTime(j.created_at);
    const started = parseTime(j.started_at);
    const finished = parseTime(j.finished_at);
    let text = '';
    if (j.state === 'queued') text = `queued ${fmtAgo(created)}`;
    else if (started && finished) text = `ran ${fmtDuration(finished - started)}, finished ${fmtAgo(finished)}`;
    else if (started) text = `running for ${fmtDuration(Date.now() - started)}`;
    else if (finished) text = `finished ${fmtAgo(finished)}`;
    $('#job-time').textContent = text;
  }

  renderLive() {
    const now = performance.now();
    this.frameTimes = this.frameTimes.filter((t) => now - t < 2000);
    const node = $('#live-info');
    if (conn.ws === 'open' && !isFinished(this.job)) {
      const fps = this.frameTimes.length / 2;
      const lat = this.lastLatency != null && this.frameTimes.length ? ` · ${Math.max(0, Math.round(this.lastLatency * 1000))} ms` : '';
      node.textContent = `live · ${fps.toFixed(fps < 10 ? 1 : 0)} frames/s${lat}`;
      node.dataset.state = 'live';
    } else if (conn.ws === 'reconnecting') {
      node.textContent = 'stream reconnecting…';
      node.dataset.state = 'warn';
    } else {
      node.textContent = isFinished(this.job) ? 'finished' : '';
      node.dataset.state = '';
    }
  }

  // --- history + live merge ------------------------------------------------

  async sync() {
    this.syncing++;
    const id = this.job.id;
    try {
      let since = 0;
      for (const q of this.seen) if (q > since) since = q;
      const [episode, summary, train, experiment, log] = await Promise.all([
        this.fetchAll(id, 'episode', since),
        this.fetchAll(id, 'summary', since),
        api.metrics(id, { since, kind: 'train', maxPoints: CHART_POINTS }).then((r) => r.metrics || []),
        this.fetchAll(id, 'experiment', since),
        api.log(id).catch(() => null),
      ]);
      if (this.disposed) return;
      for (const m of [...episode, ...summary, ...train, ...experiment].sort((a, b) => a.seq - b.seq)) this.applyMetric(m, true);
      if (this.pendingRows.length) { this.addEpisodeRows(this.pendingRows); this.pendingRows = []; }
      this.renderKpis();
      if (typeof log === 'string') this.setLog(log);
    } catch (e) {
      if (!this.disposed && !(e instanceof NetworkError)) this.showError(`could not load history: ${e.message}`);
    } finally {
      this.syncing--;
    }
    if (this.disposed || this.syncing) return;
    const held = this.buffer;
    this.buffer = [];
    const fetched = new Set(this.logLines.slice(-Math.max(1, held.length * 2)));
    for (const msg of held) {
      if (msg.type === 'log' && fetched.has(msg.line)) continue; // already in the fetched log
      this.onText(msg);
    }
    this.refreshCharts();
  }

  async fetchAll(id, kind, since) {
    const out = [];
    for (let page = 0; page < 100; page++) {
      const r = await api.metrics(id, { since, kind });
      const ms = r.metrics || [];
      out.push(...ms);
      if (!ms.length || r.next == null || r.next <= since) break;
      since = r.next;
    }
    return out;
  }

  onText(msg) {
    if (this.disposed) return;
    if (this.syncing && (msg.type === 'metric' || msg.type === 'log')) { this.buffer.push(msg); return; }
    switch (msg.type) {
      case 'hello':
      case 'state':
        if (msg.job) this.updateJob(msg.job, msg.type);
        this.renderLive();
        break;
      case 'metric':
        if (msg.metric) { this.applyMetric(msg.metric, false); this.chartsDirty(); }
        break;
      case 'log':
        this.appendLog(String(msg.line ?? ''));
        break;
      case 'rewind':
        // The job restarted from a state saved at msg.step: its curves continue from there.
        this.train = this.train.filter((m) => m.step <= msg.step);
        this.chartsDirty();
        break;
      default:
        break;
    }
  }

  applyMetric(m, fromHistory) {
    if (m.seq != null) {
      if (this.seen.has(m.seq)) return;
      this.seen.add(m.seq);
    }
    const v = m.values || {};
    if (m.kind === 'episode') {
      this.episodes.push(v);
      this.accumulate(v);
      if (fromHistory) this.pendingRows.push(v);
      else { this.addEpisodeRows([v]); this.renderKpis(); }
    } else if (m.kind === 'summary') {
      this.summaries.push(m);
      this.job.summary = v;
      if (!fromHistory) {
        this.renderKpis();
        const li = pageHooks.list.items.get(this.job.id);
        const j = pageHooks.list.jobs.find((x) => x.id === this.job.id);
        if (li && j) { j.summary = v; pageHooks.list.fill(li, j); }
      }
    } else if (m.kind === 'experiment') {
      renderExperimentTables(this.job.id, v);
    } else if (m.kind === 'video') {
      if (!fromHistory) this.videos.refresh();
    } else if (m.kind === 'train') {
      this.train.push(m);
      $('#card-train').hidden = false;
    } else if (m.kind === 'layout') {
      this.layout.show(v);
    } else if (m.kind === 'step' || m.kind == null) {
      if (v.iou != null) $('#iou').textContent = `IoU ${Number(v.iou).toFixed(2)}`;
    }
  }

  /** Running means over finished episodes, kept incrementally (histories can be long). */
  accumulate(v) {
    const c = this.cum;
    c.s += Number(v.success) || 0;
    c.p += Number(v.spl) || 0;
    c.q += Number(v.soft_spl ?? v.spl) || 0;
    c.d += Number(v.dts) || 0;
    const n = c.xs.length + 1;
    c.xs.push(n); c.sr.push(c.s / n); c.spl.push(c.p / n); c.sspl.push(c.q / n);
  }

  cumulativeLast() {
    const c = this.cum;
    const n = c.xs.length;
    return n ? { episodes: n, success: c.s / n, spl: c.p / n, soft_spl: c.q / n, dts: c.d / n } : null;
  }

  /** Adds rows (oldest first in vs) on top of the table, newest first, keeping at most MAX_TABLE_ROWS. */
  addEpisodeRows(vs) {
    const frag = document.createDocumentFragment();
    for (const v of vs.slice(-MAX_TABLE_ROWS).reverse()) frag.append(this.episodeRow(v));
    const body = $('#episodes-body');
    body.prepend(frag);
    while (body.rows.length > MAX_TABLE_ROWS) body.deleteRow(body.rows.length - 1);
    $('#episodes-empty').hidden = this.episodes.length > 0;
    const n = this.episodes.length;
    $('#episodes-count').textContent = n ? `${n} finished${n > MAX_TABLE_ROWS ? `, newest ${MAX_TABLE_ROWS} shown` : ''}` : '';
  }

  episodeRow(v) {
    const tr = document.createElement('tr');
    if (v.episode_id != null) {
      tr.dataset.episode = String(v.episode_id);
      tr.dataset.scene = String(v.scene_id ?? '');
    }
    const ok = Number(v.success) > 0;
    tr.className = ok ? 'ok' : 'fail';
    const cells = [
      [v.episode_id ?? '', 'mono'],
      [v.scene_id ?? '', ''],
      [v.goal_category ?? v.goal ?? '', ''],
      [ok ? '✓' : '✗', 'c ' + (ok ? 'yes' : 'no')],
      [fmt3(v.spl), 'r mono'],
      [fmt3(v.soft_spl), 'r mono'],
      [v.dts == null ? '—' : Number(v.dts).toFixed(2), 'r mono'],
      [v.steps ?? '—', 'r mono'],
      [v.collisions ?? '—', 'r mono'],
    ];
    for (const [text, cls] of cells) {
      const td = document.createElement('td');
      td.textContent = String(text);
      if (cls) td.className = cls;
      tr.append(td);
    }
    return tr;
  }

  renderKpis() {
    const s = this.summaries.length ? this.summaries[this.summaries.length - 1].values
      : (this.cumulativeLast() || this.job.summary || {});
    $('#kpi-sr').textContent = fmtPct(s.success);
    $('#kpi-sr-label').textContent = this.srSource();
    $('#kpi-spl').textContent = fmt3(s.spl);
    $('#kpi-softspl').textContent = fmt3(s.soft_spl);
    $('#kpi-dts').textContent = s.dts == null ? '—' : `${Number(s.dts).toFixed(2)} m`;
    const total = this.job.config?.episodes;
    const n = s.episodes ?? this.episodes.length;
    $('#kpi-episodes').textContent = n == null ? '—' : `${n}${total ? `\u2009/\u2009${total}` : ''}`;
    const sps = s.steps_per_s ?? this.latestTrainSps();
    $('#kpi-sps').textContent = sps == null ? '—' : Number(sps).toFixed(0);
  }

  /** What the SR tile's number is: training rollouts say whose actions they are. */
  srSource() {
    const last = this.train.length ? this.train[this.train.length - 1].values || {} : null;
    if (!last || this.summaries.length) return 'SR';
    if (last.phase === 'dagger' && typeof last.beta === 'number')
      return last.beta > 0 ? `SR (mixed with teacher, β = ${last.beta.toFixed(2)})` : 'SR (policy, DAgger)';
    if (last.phase === 'ppo') return 'SR (policy)';
    if (last.phase === 'offline') return 'SR';
    if (last.phase === 'online') return 'SR (SegDT\'s own envs)';
    return 'SR (training rollouts)';
  }

  latestTrainSps() {
    for (let i = this.train.length - 1; i >= 0; i--) {
      const v = this.train[i].values || {};
      const x = v.steps_per_s ?? v.sps ?? v.fps;
      if (x != null) return x;
    }
    return null;
  }

  /** Live metrics can come in bursts: recompute the chart columns at most every 250 ms. */
  chartsDirty() {
    if (this.chartTimer) return;
    this.chartTimer = setTimeout(() => { this.chartTimer = null; if (!this.disposed) this.refreshCharts(); }, 250);
  }

  refreshCharts() {
    // Quality: cumulative means over finished episodes; the server's summaries when there are no
    // per-episode metrics (e.g. a job that only reports aggregates).
    if (this.episodes.length) {
      const c = this.cum;
      this.qualityChart.setData(c.xs, c.sr, c.spl, c.sspl);
    } else if (this.summaries.length) {
      const s = this.summaries.map((m) => m.values);
      this.qualityChart.setData(s.map((v, i) => v.episodes ?? i + 1), s.map((v) => v.success), s.map((v) => v.spl),
        s.map((v) => v.soft_spl));
    } else {
      this.qualityChart.setData([], [], [], []);
    }

    // Throughput over wall time since the job started.
    const t0 = (parseTime(this.job.started_at) ?? parseTime(this.job.created_at) ?? 0) / 1000;
    const pts = [];
    for (const m of this.summaries) if (m.values?.steps_per_s != null) pts.push([m.time, m.values.steps_per_s]);
    for (const m of this.train) {
      const v = m.values || {};
      const x = v.steps_per_s ?? v.sps ?? v.fps;
      if (x != null) pts.push([m.time, x]);
    }
    pts.sort((a, b) => a[0] - b[0]);
    const base = t0 || (pts.length ? pts[0][0] : 0);
    this.spsChart.setData(pts.map((p) => Math.max(0, p[0] - base)), pts.map((p) => p[1]));

    if (this.train.length) this.refreshTrain();
  }

  refreshTrain() {
    if (!this.charts) return;  // the kind's groups are still loading
    const values = this.train.map((m) => m.values || {});
    const xs = this.train.map((m) => m.step ?? m.seq);
    const panels = presentGroups(this.charts, values).map((g) => ({
      title: g.title,
      note: g.note,
      log: g.log,
      source: { jobs: [this.job.id], keys: g.keys, kind: 'train' },
      lines: g.keys.map((k, i) => ({
        label: k,
        color: SERIES_COLORS[i % SERIES_COLORS.length],
        xs,
        ys: values.map((v) => (typeof v[k] === 'number' ? v[k] : null)),
      })),
    }));
    this.trainCharts.render(panels);
    $('#train-counters').textContent = countersText(this.charts, values[values.length - 1]);
    $('#kpi-sr-label').textContent = this.srSource();
  }

  // --- frames ------------------------------------------------------------------

  onFrame(header, jpeg) {
    if (this.disposed) return;
    const view = this.frames[header.stream] || this.addSensorTile(header.stream);
    if (!view) return;
    view.push(header, jpeg);
    const box = view.canvas.closest('.frame-box');
    if (header.stream === 'predicted_mask' || header.stream === 'baseline_mask') {
      if (view.canvas.hidden) {
        view.canvas.hidden = false;
        const n = ['predicted_mask', 'baseline_mask'].filter((s) => !this.frames[s].canvas.hidden).length;
        $('#mask-pair').dataset.count = String(n);
        $('#masks-wait').hidden = true;
        $('#masks-title').textContent = n === 2 ? 'Predicted · baseline' : header.stream === 'predicted_mask' ? 'Predicted mask' : 'Baseline mask';
        view.resize();
      }
      if (header.iou != null) this.addIou(header);
    } else {
      box.classList.add('has-frame');
    }
    const meta = $(`.tile-meta[data-meta="${header.stream}"]`, this.root);
    if (meta) meta.textContent = [header.episode, header.step != null ? `step ${header.step}` : ''].filter(Boolean).join(' · ');
    if (header.stream === 'rgb') {
      this.frameTimes.push(performance.now());
      if (typeof header.t === 'number') this.lastLatency = Date.now() / 1000 - header.t;
    }
  }

  /** A tile for an image sensor the job streams by name (the eval job's `streams`: semantic, normal, ...). */
  addSensorTile(stream) {
    if (!/^[a-z_]+$/.test(stream)) return null;
    const tile = document.createElement('figure');
    tile.className = 'tile';
    tile.dataset.tile = stream;
    tile.dataset.sensor = '';
    const caption = document.createElement('figcaption');
    const title = document.createElement('span');
    title.textContent = stream.replace(/_/g, ' ');
    const meta = document.createElement('span');
    meta.className = 'tile-meta';
    meta.dataset.meta = stream;
    caption.append(title, meta);
    const box = document.createElement('div');
    box.className = 'frame-box';
    const canvas = document.createElement('canvas');
    canvas.dataset.stream = stream;
    canvas.dataset.testid = `stream-${stream}`;
    box.append(canvas);
    tile.append(caption, box);
    const frames = $('.frames', this.root);
    frames.insertBefore(tile, $('.tile-masks', frames));
    this.frames[stream] = new FrameView(canvas, { smooth: stream !== 'semantic' && stream !== 'instance' });
    return this.frames[stream];
  }

  // --- goal-mask IoU over the episode ----------------------------------------------

  /** One frame's IoU (predicted_mask or baseline_mask header): the trace restarts with each episode. */
  addIou(header) {
    const key = `${header.scene ?? ''}/${header.episode ?? ''}`;
    if (!this.iouTrace || this.iouTrace.key !== key) this.iouTrace = { key, predicted_mask: [], baseline_mask: [] };
    this.iouTrace[header.stream].push(Number(header.iou));
    const latest = (s) => this.iouTrace[s].at(-1);
    const mean = (s) => this.iouTrace[s].reduce((a, b) => a + b, 0) / this.iouTrace[s].length;
    const both = this.iouTrace.predicted_mask.length && this.iouTrace.baseline_mask.length;
    $('#iou').textContent = both
      ? `IoU pred ${latest('predicted_mask').toFixed(2)} · base ${latest('baseline_mask').toFixed(2)}`
      : `IoU ${Number(header.iou).toFixed(2)}`;
    const parts = ['predicted_mask', 'baseline_mask'].filter((s) => this.iouTrace[s].length)
      .map((s) => `${s === 'predicted_mask' ? 'SegDT' : 'single-frame'} ${mean(s).toFixed(2)}`);
    $('#iou-mean').textContent = `episode mean IoU: ${parts.join(' · ')}`;
    $('#iou-trace').hidden = false;
    this.drawIou();
  }

  drawIou() {
    const canvas = $('#iou-chart');
    const ctx = canvas.getContext('2d');
    const w = canvas.width, h = canvas.height;
    ctx.clearRect(0, 0, w, h);
    ctx.strokeStyle = 'rgba(128,128,128,0.35)';
    ctx.beginPath();
    ctx.moveTo(0, h / 2); ctx.lineTo(w, h / 2);
    ctx.stroke();
    const n = Math.max(2, this.iouTrace.predicted_mask.length, this.iouTrace.baseline_mask.length);
    for (const [stream, colour] of [['baseline_mask', '#c800c8'], ['predicted_mask', '#ffaa00']]) {
      const ys = this.iouTrace[stream];
      if (!ys.length) continue;
      ctx.strokeStyle = colour;
      ctx.lineWidth = 2;
      ctx.beginPath();
      ys.forEach((y, i) => {
        const px = (i / (n - 1)) * (w - 2) + 1, py = h - 1 - y * (h - 2);
        if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
      });
      ctx.stroke();
    }
  }

  // --- log -------------------------------------------------------------------------

  setLog(text) {
    const lines = text.split('\n');
    if (lines.length && lines[lines.length - 1] === '') lines.pop();
    this.logLines = lines.slice(-MAX_LOG_LINES);
    const pre = $('#log');
    pre.textContent = this.logLines.length ? this.logLines.join('\n') + '\n' : '';
    this.renderLogCount();
    pre.scrollTop = pre.scrollHeight;
  }

  appendLog(line) {
    const pre = $('#log');
    const atBottom = pre.scrollHeight - pre.scrollTop - pre.clientHeight < 24;
    this.logLines.push(line);
    if (this.logLines.length > MAX_LOG_LINES * 1.2) {
      this.logLines = this.logLines.slice(-MAX_LOG_LINES);
      pre.textContent = this.logLines.join('\n') + '\n';
    } else {
      pre.append(line + '\n');
    }
    this.renderLogCount();
    if (atBottom) pre.scrollTop = pre.scrollHeight;
  }

  renderLogCount() {
    const n = this.logLines.length;
    const last = n ? this.logLines[n - 1] : '';
    $('#log-count').textContent = n ? `${n} lines · ${last.length > 90 ? last.slice(0, 90) + '…' : last}` : 'empty';
  }

  dispose() {
    this.disposed = true;
    clearInterval(this.clock);
    clearTimeout(this.chartTimer);
    this.stream.close();
    for (const f of Object.values(this.frames)) f.dispose();
    this.qualityChart.dispose();
    this.spsChart.dispose();
    this.trainCharts.dispose();
    this.replay?.close();
    conn.ws = 'none';
    conn.render();
  }
}
