// Replaying a finished episode: its stored camera poses (GET /api/jobs/{id}/trajectory) drive a
// scrubber; each step's RGB and goal mask are rendered again by the server from the stored pose
// (GET /api/jobs/{id}/replay), with the scene's top-down map, the path so far and the agent's pose.
import { api } from './api.js';
import { renderEpisodeVideo } from './videos.js';

const $ = (sel, root = document) => root.querySelector(sel);
const ACTIONS = ['stop', 'forward', 'left', 'right', 'look up', 'look down'];

export class ReplayPanel {
  constructor(root, jobId) {
    this.root = root;
    this.jobId = jobId;
    this.trajectory = null;
    this.timer = null;
    this.step = 0;
    this.slider = $('#replay-step', root);
    this.slider.oninput = () => { this.stop(); this.show(Number(this.slider.value)); };
    $('#replay-play', root).onclick = () => (this.timer ? this.stop() : this.play());
    $('#replay-close', root).onclick = () => this.close();
    $('#replay-video', root).onclick = () => this.downloadVideo();
  }

  /** Renders the open episode as an MP4 on the server (a render-video job) and offers the file. */
  async downloadVideo() {
    const t = this.trajectory;
    if (!t) return;
    const status = $('#replay-video-status', this.root);
    const link = $('#replay-video-link', this.root);
    const button = $('#replay-video', this.root);
    link.hidden = true;
    button.disabled = true;
    try {
      const v = await renderEpisodeVideo(this.jobId, t.scene_id, t.episode_id, (text) => { status.textContent = text; });
      if (this.trajectory !== t) return;
      status.textContent = `${v.frames} frames, rendered by job #${v.job}:`;
      link.href = v.url;
      link.download = v.file;
      link.textContent = `download ${v.file}`;
      link.hidden = false;
    } catch (e) {
      status.textContent = `no video: ${e.message}`;
    } finally {
      button.disabled = false;
    }
  }

  async open(sceneId, episodeId) {
    this.stop();
    this.root.hidden = false;
    $('#replay-title', this.root).textContent = `episode ${episodeId} · ${sceneId}`;
    $('#replay-info', this.root).textContent = 'loading…';
    const store = await api.trajectories(this.jobId).catch(() => null);
    if (store) {
      $('#replay-store', this.root).textContent = `${store.trajectories.length} episodes kept for replay (the newest ${store.cap} of this job${store.dropped ? `; ${store.dropped} older dropped` : ''})`;
    }
    try {
      this.trajectory = await api.trajectory(this.jobId, sceneId, episodeId);
    } catch (e) {
      this.trajectory = null;
      $('#replay-info', this.root).textContent = `no replay: ${e.message}`;
      return;
    }
    this.slider.max = String(this.trajectory.poses.length - 1);
    this.slider.value = '0';
    this.show(0);
    this.root.scrollIntoView({ block: 'nearest' });
  }

  url(sensor, step) {
    const t = this.trajectory;
    const q = new URLSearchParams({ episode: t.episode_id, scene: t.scene_id, step: String(step), sensor });
    return `/api/jobs/${this.jobId}/replay?${q}`;
  }

  show(step) {
    const t = this.trajectory;
    if (!t) return;
    this.step = step;
    this.slider.value = String(step);
    $('#replay-rgb', this.root).src = this.url('rgb', step);
    $('#replay-mask', this.root).src = this.url('goal_mask', step);
    const p = t.poses[step];
    this.root.dataset.step = String(step);
    this.root.dataset.pose = JSON.stringify(p);
    const action = ACTIONS[t.actions?.[step]] ?? String(t.actions?.[step] ?? '');
    const iou = t.predicted_iou?.[step] ?? t.baseline_iou?.[step];
    $('#replay-info', this.root).textContent = `step ${step + 1} / ${t.poses.length} · x ${p[0].toFixed(2)} z ${p[2].toFixed(2)} · yaw ${(p[3] * 180 / Math.PI).toFixed(0)}° · then ${action}` +
      (iou != null && iou >= 0 ? ` · IoU ${iou.toFixed(2)}` : '') + (step === t.poses.length - 1 ? (t.success ? ' · succeeded' : ' · failed') : '');
    $('#replay-map', this.root).src = this.url('map', step);
  }

  play() {
    if (!this.trajectory) return;
    if (this.step >= this.trajectory.poses.length - 1) this.show(0);
    $('#replay-play', this.root).textContent = 'Pause';
    this.timer = setInterval(() => {
      if (this.step >= this.trajectory.poses.length - 1) { this.stop(); return; }
      this.show(this.step + 1);
    }, 150);
  }

  stop() {
    clearInterval(this.timer);
    this.timer = null;
    $('#replay-play', this.root).textContent = 'Play';
  }

  close() {
    this.stop();
    this.trajectory = null;
    this.root.hidden = true;
    $('#replay-video-status', this.root).textContent = '';
    $('#replay-video-link', this.root).hidden = true;
  }
}
