// L-sTDE's layout panel on a job page: w's goal row as bars, the layout gap D over the episode,
// whether sTDE acts, and a's and a-bar's action distributions side by side.
import { $ } from './format.js';

export class LayoutPanel {
  constructor() {
    this.layoutEpisode = null;
    this.layoutTrace = [];
  }

  /** L-sTDE's layout reading of the streamed environment: w's goal row as bars (the goal's own
   *  category marked), the layout gap D over the current episode, whether sTDE is acting, and the
   *  action distributions of a and of a-bar (what the experience alone would do) side by side. */
  show(v) {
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
}
