// Formatting shared by the dashboard's views: numbers, times, a job's executor and config gist.
import { fmtNum } from '../charts.js';

export const $ = (sel, root = document) => root.querySelector(sel);
export const STATE_ICON = { queued: '◌', running: '●', succeeded: '✓', failed: '✗', stopped: '■' };

export const fmt3 = (v) => (v == null || Number.isNaN(v) ? '—' : Number(v).toFixed(3));
export const fmtPct = (v) => (v == null || Number.isNaN(v) ? '—' : `${(100 * v).toFixed(1)}%`);

export function parseTime(s) {
  if (!s) return null;
  const t = Date.parse(s);
  return Number.isNaN(t) ? null : t;
}
export function fmtDuration(ms) {
  if (ms == null || ms < 0) return '';
  const s = Math.round(ms / 1000);
  if (s < 60) return `${s}s`;
  if (s < 3600) return `${Math.floor(s / 60)}m ${String(s % 60).padStart(2, '0')}s`;
  return `${Math.floor(s / 3600)}h ${String(Math.floor(s / 60) % 60).padStart(2, '0')}m`;
}
export function fmtAgo(t) {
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
export function executorLine(x) {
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

export function configGist(job) {
  const c = job.config || {};
  const parts = [];
  for (const k of ['agent', 'algo', 'policy', 'task', 'scenes', 'split']) if (c[k] != null && c[k] !== '') parts.push(String(c[k]));
  return parts.join(' · ');
}

export const fmtCell = (v) => (v == null ? '—' : typeof v === 'number' ? (Number.isInteger(v) ? String(v) : fmtNum(v)) : typeof v === 'object' ? JSON.stringify(v) : String(v));
