// Episode videos: the job page's list of a job's videos (GET /api/jobs/{id}/videos: an eval's
// record_videos, a render-video job's file), and rendering one stored episode as a video in a
// short render-video job, with its progress, for the replay panel's Download video button.
import { api, isFinished } from './api.js';

const $ = (sel, root = document) => root.querySelector(sel);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export class VideosCard {
  constructor(root, jobId) {
    this.root = root;
    this.jobId = jobId;
    this.root.hidden = true;
    $('#videos-list', root).replaceChildren();
  }

  async refresh() {
    const r = await api.videos(this.jobId).catch(() => null);
    const videos = r?.videos || [];
    this.root.hidden = !videos.length;
    $('#videos-note', this.root).textContent = videos.length ? `${videos.length} file${videos.length > 1 ? 's' : ''}` : '';
    $('#videos-list', this.root).replaceChildren(...videos.map((v) => {
      const li = document.createElement('li');
      const a = document.createElement('a');
      a.href = v.url;
      a.download = v.name;
      a.textContent = v.name;
      a.dataset.testid = 'video-file';
      li.append(a, ` · ${(v.bytes / 1024).toFixed(0)} KB`);
      return li;
    }));
  }
}

/**
 * Renders `episode` of `scene` of job `jobId` as an MP4 in a render-video job; `onStatus(text)` hears
 * its progress. Resolves with {job, url, file, frames} when the file is ready; rejects with the
 * job's error.
 */
export async function renderEpisodeVideo(jobId, scene, episode, onStatus) {
  const job = await api.createJob('render-video', { job: jobId, scene, episode, dds: false });
  onStatus(`rendering in job #${job.id}…`);
  let since = 0;
  for (;;) {
    await sleep(300);
    const [state, progress] = await Promise.all([api.job(job.id), api.metrics(job.id, { since, kind: 'progress' })]);
    const last = progress.metrics?.[progress.metrics.length - 1];
    if (last) {
      since = last.seq;
      onStatus(`rendering ${last.values.frames} / ${last.values.total} frames (job #${job.id})`);
    }
    if (!isFinished(state)) continue;
    if (state.state !== 'succeeded') throw new Error(`video job #${job.id} ${state.state}${state.error ? `: ${state.error}` : ''}`);
    const made = (await api.metrics(job.id, { kind: 'video' })).metrics?.[0]?.values;
    if (!made) throw new Error(`video job #${job.id} reported no video`);
    return { job: job.id, url: made.url, file: made.file, frames: made.frames };
  }
}
