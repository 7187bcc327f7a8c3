// segnav dashboard: the jobs list (polled), the launch form, and one page at a time (a job, a
// comparison, the scenes), each a view of its own in views/. Talks only to the API of docs/api.md.
import { api, ApiError, NetworkError } from './api.js';
import { LaunchForm } from './form.js';
import { ScenesPage } from './scenes.js';
import { smoothingSetting } from './train_charts.js';
import { $, STATE_ICON, fmtAgo, parseTime, configGist } from './views/format.js';
import { conn } from './views/shell.js';
import { JobView, pageHooks } from './views/job_view.js';
import { CompareView } from './views/compare_view.js';

const POLL_MS = 2000;
const POLL_MAX_MS = 15000;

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

Object.assign(pageHooks, { go: (id) => router.go(id), poll: () => poll(), list });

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
