// segnav dashboard: the jobs list (polled), the launch form, and one job page at a time with its live
// stream, charts, episode table and log. Talks only to the API of docs/api.md.
import { api, ApiError, NetworkError, isFinished } from './api.js';
import { JobStream, FrameView } from './stream.js';
import { LineChart, fmtNum } from './charts.js';
import { LaunchForm } from './form.js';
import { ReplayPanel } from './replay.js';
import { VideosCard } from './videos.js';
import { chartPng, saveBlob, fileSlug } from './chart_export.js';
import { ScenesPage } from './scenes.js';
import { SmallMultiples, presentGroups, countersText, smoothingSetting, SERIES_COLORS } from './train_charts.js';

const POLL_MS = 2000;
const POLL_MAX_MS = 15000;
const MAX_TABLE_ROWS = 1000;
const MAX_LOG_LINES = 5000;
const STREAMS = ['rgb', 'depth', 'goal_mask', 'map', 'predicted_mask', 'baseline_mask'];

const $ = (sel, root = document) => root.querySelector(sel);
const COLORS = { sr: '#3fb950', spl: '#58a6ff', softspl: '#d2a8ff', sps: '#f0883e' };
// Charts of a kind that declares none: counters and clocks are text, every other number a chart.
const FALLBACK_CHARTS = { x_label: 'step', groups: [], counters: ['step', 'update', 'updates', 'total_steps', 'env_steps',
  'elapsed_s', 'eta_s', 'episodes', 'rnn_episodes', 'phase'] };
// Train metrics fetched for charts: the server keeps every row and sends this many, evenly spaced.
const CHART_POINTS = 2000;

// The job kinds' schemas (charts, fields), fetched once.
const kinds = {
  promise: null,
  get() {
    this.promise ??= api.jobKinds().then((r) => r.kinds || []).catch(() => { this.promise = null; return []; });
    return this.promise;
  },
  async charts(name) { return (await this.get()).find((k) => k.name === name)?.charts || null; },
};
const STATE_ICON = { queued: '◌', running: '●', succeeded: '✓', failed: '✗', stopped: '■' };

const fmt3 = (v) => (v == null || Number.isNaN(v) ? '—' : Number(v).toFixed(3));
const fmtPct = (v) => (v == null || Number.isNaN(v) ? '—' : `${(100 * v).toFixed(1)}%`);

function parseTime(s) {
  if (!s) return null;
  const t = Date.parse(s);
  return Number.isNaN(t) ? null : t;
}
function fmtDuration(ms) {
  if (ms == null || ms < 0) return '';
  const s = Math.round(ms / 1000);
  if (s < 60) return `${s}s`;
  if (s < 3600) return `${Math.floor(s / 60)}m ${String(s % 60).padStart(2, '0')}s`;
  return `${Math.floor(s / 3600)}h ${String(Math.floor(s / 60) % 60).padStart(2, '0')}m`;
}
function fmtAgo(t) {
  if (t == null) return '';
  const s = Math.max(0, Math.round((Date.now() - t) / 1000));
  if (s < 60) return `${s}s ago`;
  if (s < 3600) return `${Math.floor(s / 60)}m ago`;
  if (s < 86400) return `${Math.floor(s / 3600)}h ago`;
  return new Date(t).toLocaleDateString();
}
/** The config keys worth a glance, in this order, for the list and the job header. */
/** Where the job runs, as its executor reports it: a Slurm job's id, state with reason, nodes,
 * requeues and restarts after lost ranks; a local job's process id. */
function executorLine(x) {
  if (!x || !x.executor) return '';
  if (x.executor !== 'slurm') return x.pid ? `local process ${x.pid}` : 'local';
  const state = (x.slurm_state || '').toLowerCase();
  const reason = x.reason && x.reason !== 'None' ? ` (${x.reason})` : '';
  return [
    `Slurm job ${x.slurm_job_id}`,
    `${state}${reason}`,
    x.nodes ? `nodes ${x.nodes}` : '',
    x.world_size ? `${x.world_size} rank${x.world_size === 1 ? '' : 's'}` : '',
    `requeues ${x.requeues ?? 0}`,
    x.max_restarts != null ? `restarts ${x.rank_restarts ?? 0}/${x.max_restarts}` : '',
  ].filter(Boolean).join(' · ');
}

function configGist(job) {
  const c = job.config || {};
  const parts = [];
  for (const k of ['agent', 'algo', 'policy', 'task', 'scenes', 'split']) if (c[k] != null && c[k] !== '') parts.push(String(c[k]));
  return parts.join(' · ');
}

// ---------------------------------------------------------------- connection indicator

const conn = {
  apiOk: null,
  ws: 'none', // none | open | reconnecting | closed
  render() {
    const node = $('#connection');
    let state;
    if (this.apiOk === null) state = 'connecting';
    else if (!this.apiOk || this.ws === 'reconnecting') state = 'reconnecting';
    else state = 'connected';
    node.dataset.state = state;
    node.textContent = state === 'connected' ? '● connected' : state === 'reconnecting' ? 'reconnecting…' : 'connecting…';
    node.title = state === 'connected' ? 'API reachable' + (this.ws === 'open' ? ', live stream open' : '')
      : 'the server cannot be reached; retrying with backoff';
  },
};

// ---------------------------------------------------------------- jobs list

const list = {
  jobs: [],
  items: new Map(),
  render(jobs) {
    this.jobs = jobs;
    const ul = $('#job-list');
    $('#job-list-empty').hidden = jobs.length > 0;
    const keep = new Set();
    let prev = null;
    for (const job of jobs) {
      keep.add(job.id);
      let li = this.items.get(job.id);
      if (!li) {
        li = document.createElement('li');
        li.className = 'job-item';
        li.dataset.jobId = job.id;
        li.innerHTML = `<input type="checkbox" class="job-pick" aria-label="compare job ${job.id}" data-testid="pick-${job.id}">
          <a class="job-link" href="#/jobs/${job.id}">
            <span class="job-icon"></span>
            <span class="job-name"></span>
            <span class="job-when"></span>
            <span class="job-gist"></span>
            <span class="job-metrics"></span>
          </a>`;
        $('.job-pick', li).addEventListener('change', () => this.renderPicks());
        this.items.set(job.id, li);
      }
      this.fill(li, job);
      const want = prev ? prev.nextSibling : ul.firstChild;
      if (want !== li) ul.insertBefore(li, want);
      prev = li;
    }
    for (const [id, li] of this.items) if (!keep.has(id)) { li.remove(); this.items.delete(id); }
    this.markActive();
    this.renderPicks();
  },
  picked() {
    return [...this.items].filter(([, li]) => $('.job-pick', li).checked).map(([id]) => id).sort((a, b) => a - b);
  },
  renderPicks() {
    const n = this.picked().length;
    const button = $('#compare-jobs');
    button.disabled = n < 2;
    button.textContent = n >= 2 ? `Compare ${n}` : 'Compare';
  },
  fill(li, job) {
    li.dataset.state = job.state;
    $('.job-icon', li).textContent = STATE_ICON[job.state] || '?';
    $('.job-icon', li).title = job.state;
    $('.job-name', li).textContent = `#${job.id} ${job.kind}`;
    $('.job-when', li).textContent = fmtAgo(parseTime(job.created_at));
    $('.job-gist', li).textContent = configGist(job) || job.state;
    const s = job.summary || {};
    const total = job.config?.episodes;
    const parts = [];
    if (s.success != null) parts.push(`SR ${(100 * s.success).toFixed(0)}%`);
    if (s.spl != null) parts.push(`SPL ${Number(s.spl).toFixed(2)}`);
    if (s.episodes != null) parts.push(`ep ${s.episodes}${total ? '/' + total : ''}`);
    $('.job-metrics', li).textContent = parts.length ? parts.join('  ') : job.state;
  },
  markActive() {
    for (const [id, li] of this.items) li.classList.toggle('active', id === router.id);
  },
};

let pollDelay = POLL_MS;
let pollTimer = null;
let healthShown = false;

async function poll() {
  clearTimeout(pollTimer);
  try {
    const { jobs } = await api.jobs();
    if (conn.apiOk === false) healthShown = false; // the server came back: it may be a new version
    conn.apiOk = true;
    pollDelay = POLL_MS;
    list.render(jobs || []);
    const running = jobs.filter((j) => j.state === 'running').length;
    const queued = jobs.filter((j) => j.state === 'queued').length;
    if (!healthShown) {
      healthShown = true;
      api.health().then((h) => { serverVersion = h.version ? `v${h.version}` : ''; showServerInfo(running, queued); }).catch(() => {});
    }
    showServerInfo(running, queued);
    if (view) {
      const j = jobs.find((x) => x.id === view.job.id);
      if (j) view.updateJob(j, 'poll');
      else if (!view.deleting) view.gone();
    }
    if (!router.id && !router.autoOpened && jobs.length) {
      router.autoOpened = true;
      router.go(jobs[0].id, true);
    }
    router.autoOpened = true;
  } catch (e) {
    if (!(e instanceof NetworkError || (e instanceof ApiError && e.status >= 500))) console.warn(e);
    conn.apiOk = false;
    pollDelay = Math.min(pollDelay * 2, POLL_MAX_MS);
  }
  conn.render();
  pollTimer = setTimeout(poll, pollDelay);
}

let serverVersion = '';
function showServerInfo(running, queued) {
  const parts = [];
  if (serverVersion) parts.push(serverVersion);
  parts.push(`${running} running`, `${queued} queued`);
  $('#server-info').textContent = parts.join(' · ');
}

// ---------------------------------------------------------------- one job page

class JobView {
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
    this.layoutTrace = [];
    this.layoutEpisode = null;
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
        router.go(null);
        poll();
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
    list.markActive();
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
        const li = list.items.get(this.job.id);
        const j = list.jobs.find((x) => x.id === this.job.id);
        if (li && j) { j.summary = v; list.fill(li, j); }
      }
    } else if (m.kind === 'experiment') {
      this.renderExperiment(v);
    } else if (m.kind === 'video') {
      if (!fromHistory) this.videos.refresh();
    } else if (m.kind === 'train') {
      this.train.push(m);
      $('#card-train').hidden = false;
    } else if (m.kind === 'layout') {
      this.showLayout(v);
    } else if (m.kind === 'step' || m.kind == null) {
      if (v.iou != null) $('#iou').textContent = `IoU ${Number(v.iou).toFixed(2)}`;
    }
  }

  /** L-sTDE's layout reading of the streamed environment: w's goal row as bars (the goal's own
   *  category marked), the layout gap D over the current episode, whether sTDE is acting, and the
   *  action distributions of a and of a-bar (what the experience alone would do) side by side. */
  showLayout(v) {
    const panel = $('#layout-panel');
    panel.hidden = false;
    const goal = String(v.goal ?? '');
    const sorted = Object.entries(v.goal_row || {}).sort((a, b) => b[1] - a[1]);
    const row = sorted.slice(0, 10);
    const own = sorted.find(([name]) => name === goal);
    if (own && !row.includes(own)) row.splice(9, 1, own);  // the goal's own category always shows
    const top = row.length ? row[0][1] : 1;
    const bars = row.map(([name, w]) => {
      const div = document.createElement('div');
      div.className = 'layout-bar' + (name === goal ? ' goal' : '');
      const label = document.createElement('span');
      label.textContent = name;
      const track = document.createElement('div');
      const fill = document.createElement('div');
      fill.className = 'fill';
      fill.style.width = `${Math.max(1, (100 * w) / Math.max(top, 1e-9)).toFixed(1)}%`;
      track.append(fill);
      const value = document.createElement('span');
      value.className = 'v';
      value.textContent = Number(w).toFixed(3);
      div.append(label, track, value);
      return div;
    });
    $('#layout-bars').replaceChildren(...bars);
    this.showActionDistributions(v.a || {}, v.abar || {});
    if (this.layoutEpisode !== v.episode_id) { this.layoutEpisode = v.episode_id; this.layoutTrace = []; }
    this.layoutTrace.push([Number(v.step) || 0, Number(v.gap) || 0]);
    if (this.layoutTrace.length > 600) this.layoutTrace.shift();
    const gap = Number(v.gap) || 0;
    $('#layout-gap-value').textContent = `D ${gap.toFixed(3)} at step ${v.step} of episode ${v.episode_id}`;
    $('#layout-note').textContent = `env ${v.env}`;
    const badge = $('#stde-badge');
    badge.textContent = v.stde_active ? 'sTDE active' : 'sTDE off';
    badge.classList.toggle('on', !!v.stde_active);
    const canvas = $('#layout-gap-chart');
    const ctx = canvas.getContext('2d');
    const W = canvas.width, H = canvas.height;
    ctx.clearRect(0, 0, W, H);
    const pts = this.layoutTrace;
    const maxX = Math.max(1, ...pts.map((p) => p[0])), maxY = Math.max(1e-6, ...pts.map((p) => p[1]));
    ctx.strokeStyle = '#e0703a';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    pts.forEach(([x, y], i) => {
      const px = (x / maxX) * (W - 4) + 2, py = H - 2 - (y / maxY) * (H - 12);
      if (i) ctx.lineTo(px, py); else ctx.moveTo(px, py);
    });
    ctx.stroke();
    ctx.fillStyle = '#888';
    ctx.font = '10px sans-serif';
    ctx.fillText(`D (max ${maxY.toFixed(2)})`, 4, 10);
  }

  /** One row per action: a's probability beside a-bar's (empty where a-bar was not run). */
  showActionDistributions(a, abar) {
    const cells = [];
    const text = (t, cls) => { const d = document.createElement('div'); d.className = cls; d.textContent = t; return d; };
    cells.push(text('action', 'head'), text('a', 'head'), text('ā (experience)', 'head'));
    const bar = (p, cls) => {
      const cell = document.createElement('div');
      cell.className = 'cell';
      const track = document.createElement('div');
      if (p != null) {
        const fill = document.createElement('div');
        fill.className = 'fill ' + cls;
        fill.style.width = `${Math.max(1, 100 * Number(p)).toFixed(1)}%`;
        track.append(fill);
      }
      cell.append(track, text(p == null ? '—' : Number(p).toFixed(2), 'v'));
      return cell;
    };
    // The action space's order (the JSON object arrives with its keys sorted by name).
    const order = ['stop', 'forward', 'turn_left', 'turn_right', 'look_up', 'look_down'];
    const names = Object.keys(a).sort((x, y) => order.indexOf(x) - order.indexOf(y));
    for (const name of names) {
      cells.push(text(name.replace('_', ' '), 'name'), bar(a[name], 'a'), bar(abar[name], 'abar'));
      cells[cells.length - 3].dataset.action = name;
    }
    $('#layout-actions').replaceChildren(...cells);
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

  /** An experiment job's tables: ours (mean [95 % interval], percent) beside the paper's, per cell. */
  renderExperiment(result) {
    const pct = (v) => (v == null ? '—' : (100 * v).toFixed(1));
    const box = $('#experiment-tables');
    box.replaceChildren();
    $('#experiment').hidden = false;
    for (const [id, format, ext] of [['#experiment-csv', 'csv', 'csv'], ['#experiment-latex', 'latex', 'tex']]) {
      $(id).href = `/api/jobs/${this.job.id}/tables?format=${format}`;
      $(id).download = `experiment_${this.job.id}.${ext}`;
    }
    $('#experiment-note').textContent = `${result.experiment} · ${result.episodes} episodes${result.episodes_file ? ` from ${result.episodes_file}` : ''} · percent; ours with 95 % intervals (scenes resampled)`;
    const el = (tag, text, cls) => { const e = document.createElement(tag); if (text != null) e.textContent = text; if (cls) e.className = cls; return e; };
    for (const table of result.tables || []) {
      box.append(el('h3', table.title, 'experiment-title'));
      const t = el('table', null, 'episodes experiment-table');
      t.dataset.testid = 'experiment-table';
      const h1 = el('tr');
      const h2 = el('tr');
      h1.append(el('th', ''));
      h2.append(el('th', ''));
      for (const c of table.columns) {
        const th = el('th', c);
        th.colSpan = 2;
        h1.append(th);
        h2.append(el('th', 'ours', 'r'), el('th', 'paper', 'r'));
      }
      const head = el('thead');
      head.append(h1, h2);
      const body = el('tbody');
      for (const row of table.rows) {
        const tr = el('tr');
        const name = el('td', row.name);
        if (row.checkpoints) name.append(el('div', row.checkpoints, 'experiment-ckpt'));
        tr.append(name);
        for (const cell of row.cells) {
          const ours = el('td', null, 'r mono ours');
          const m = cell.ours;
          if (m && m.mean != null) {
            const a = el('a', `${pct(m.mean)} [${pct(m.low)}, ${pct(m.high)}]`);
            a.href = `#/jobs/${this.job.id}`;
            a.title = `job #${this.job.id}${row.checkpoints ? ` · ${row.checkpoints}` : ''}`;
            ours.append(a);
          } else {
            ours.textContent = '—';
          }
          tr.append(ours, el('td', pct(cell.paper), 'r mono paper'));
        }
        body.append(tr);
      }
      t.append(head, body);
      box.append(t);
    }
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

// ---------------------------------------------------------------- compare: #/compare/{id},{id},...

const fmtCell = (v) => (v == null ? '—' : typeof v === 'number' ? (Number.isInteger(v) ? String(v) : fmtNum(v)) : typeof v === 'object' ? JSON.stringify(v) : String(v));

class CompareView {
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

// ---------------------------------------------------------------- routing: #/jobs/{id}, #/compare/{ids}, #/scenes/{id}

let view = null;
let compareView = null;
const scenesPage = new ScenesPage($('#scenes'), (id) => {
  const hash = `#/scenes/${encodeURIComponent(id)}`;
  if (window.location.hash === hash) scenesPage.show(id);  // the same scene again: no hashchange
  else window.location.hash = hash;
});

/** The top bar's links: Scenes on the Scenes page, Jobs elsewhere. */
function markNav(page) {
  for (const a of document.querySelectorAll('.topnav a')) a.classList.toggle('active', a.dataset.nav === page);
}

const router = {
  id: null,
  autoOpened: false,
  parse() {
    const s = window.location.hash.match(/^#\/scenes(?:\/(.+))?$/);
    if (s) return { scenes: s[1] ? decodeURIComponent(s[1]) : null };
    const c = window.location.hash.match(/^#\/compare\/(\d+(?:,\d+)+)$/);
    if (c) return { compare: c[1].split(',').map(Number) };
    const m = window.location.hash.match(/^#\/jobs\/(\d+)$/);
    return m ? Number(m[1]) : null;
  },
  go(id, replace = false) {
    const hash = id == null ? '#/' : `#/jobs/${id}`;
    if (replace) history.replaceState(null, '', hash);
    else if (window.location.hash !== hash) { window.location.hash = hash; return; } // hashchange opens it
    this.open(id);
  },
  async open(id) {
    if (id === this.id && view) return;
    view?.dispose();
    view = null;
    compareView?.dispose();
    compareView = null;
    const scenes = id && typeof id === 'object' && 'scenes' in id;
    markNav(scenes ? 'scenes' : 'jobs');
    if (!scenes) scenesPage.close();
    if (id && typeof id === 'object') {
      this.id = null;
      list.markActive();
      if (scenes) {
        $('#job').hidden = true;
        $('#no-job').hidden = true;
        scenesPage.open(id.scenes);
      } else {
        compareView = new CompareView(id.compare);
      }
      return;
    }
    this.id = id;
    list.markActive();
    $('#job-error').hidden = true;
    if (id == null) {
      $('#job').hidden = true;
      $('#no-job').hidden = false;
      return;
    }
    let job = list.jobs.find((j) => j.id === id);
    if (!job) {
      try {
        job = await api.job(id);
      } catch (e) {
        if (this.id !== id) return;
        $('#job').hidden = true;
        $('#no-job').hidden = false;
        $('#no-job .empty-title').textContent = e instanceof ApiError && e.status === 404 ? `Job #${id} not found` : `Could not load job #${id}`;
        return;
      }
      if (this.id !== id) return;
    }
    $('#no-job .empty-title').textContent = 'No job selected';
    view = new JobView(job);
  },
};

window.addEventListener('hashchange', () => router.open(router.parse()));

// ---------------------------------------------------------------- start

const launch = new LaunchForm($('#launch-dialog'), (job) => {
  list.render([job, ...list.jobs.filter((j) => j.id !== job.id)]);
  router.go(job.id);
  poll();
});
$('#new-job').addEventListener('click', () => launch.open());
$('#compare-jobs').addEventListener('click', () => {
  const ids = list.picked();
  if (ids.length >= 2) window.location.hash = `#/compare/${ids.join(',')}`;
});
for (const box of document.querySelectorAll('.smoothing')) {
  smoothingSetting.bind($('.smoothing-input', box), $('.smoothing-value', box), () => {
    for (const other of document.querySelectorAll('.smoothing-input')) other.value = String(smoothingSetting.get());
    for (const other of document.querySelectorAll('.smoothing-value')) other.textContent = smoothingSetting.get().toFixed(2);
    view?.refreshTrain();
    compareView?.render();
  });
}

conn.render();
router.autoOpened = router.parse() != null;
router.open(router.parse());
poll();
