// HTTP side of docs/api.md: JSON fetches, the error shape, and the optional ?token=T of the page URL.
// Everything that talks to /api goes through here so that auth and errors are handled in one place.

const pageParams = new URLSearchParams(window.location.search);
export const token = pageParams.get('token') || '';

/** An error answer from the server: {error: {code, message, field?}} plus the HTTP status. */
export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field || null;
  }
}

/** Raised when the server could not be reached at all (down, restarting). */
export class NetworkError extends Error {}

async function request(method, path, body) {
  const headers = {};
  if (token) headers.Authorization = `Bearer ${token}`;
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  let res;
  try {
    res = await fetch(path, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
      cache: 'no-store',
    });
  } catch (e) {
    throw new NetworkError(`${method} ${path}: ${e.message}`);
  }
  if (res.status === 204) return null;
  const type = res.headers.get('content-type') || '';
  if (!res.ok) {
    let err = null;
    if (type.includes('json')) {
      try { err = (await res.json()).error; } catch { /* fall through to the status line */ }
    }
    throw new ApiError(res.status, err?.code || 'http_' + res.status,
      err?.message || `${method} ${path}: HTTP ${res.status}`, err?.field);
  }
  if (type.includes('json')) return res.json();
  return res.text();
}

export const api = {
  health: () => request('GET', '/api/health'),
  jobKinds: () => request('GET', '/api/job-kinds'),
  jobs: () => request('GET', '/api/jobs'),
  job: (id) => request('GET', `/api/jobs/${id}`),
  createJob: (kind, config) => request('POST', '/api/jobs', { kind, config }),
  stopJob: (id) => request('POST', `/api/jobs/${id}/stop`),
  deleteJob: (id) => request('DELETE', `/api/jobs/${id}`),
  metrics: (id, { since = 0, kind, maxPoints } = {}) => {
    const q = new URLSearchParams({ since: String(since) });
    if (kind) q.set('kind', kind);
    if (maxPoints) q.set('max_points', String(maxPoints));
    return request('GET', `/api/jobs/${id}/metrics?${q}`);
  },
  trajectories: (id) => request('GET', `/api/jobs/${id}/trajectories`),
  trajectory: (id, scene, episode) =>
    request('GET', `/api/jobs/${id}/trajectory?${new URLSearchParams({ scene, episode })}`),
  compare: (ids) => request('GET', `/api/compare?jobs=${ids.join(',')}`),
  log: (id) => request('GET', `/api/jobs/${id}/log`),
  videos: (id) => request('GET', `/api/jobs/${id}/videos`),
  checkpoints: () => request('GET', '/api/checkpoints'),
  scenes: () => request('GET', '/api/scenes'),
  sceneInfo: (id) => request('GET', `/api/scenes/info?${new URLSearchParams({ id })}`),
};

/** Image URLs of the Scenes page (PNG; GET needs no token). */
export const sceneViewUrl = (id, index, width, height) =>
  `/api/scenes/view?${new URLSearchParams({ id, index: String(index), width: String(width), height: String(height) })}`;
export const sceneMapUrl = (id) => `/api/scenes/map?${new URLSearchParams({ id })}`;

/** ws:// or wss:// URL of a job's live stream, with the token as a query parameter (browsers cannot
 *  set headers on a WebSocket). */
export function jobSocketUrl(id) {
  const proto = window.location.protocol === 'https:' ? 'wss:' : 'ws:';
  const q = token ? `?token=${encodeURIComponent(token)}` : '';
  return `${proto}//${window.location.host}/ws/jobs/${id}${q}`;
}

export const FINISHED_STATES = new Set(['succeeded', 'failed', 'stopped', 'cancelled']);
export const isFinished = (job) => FINISHED_STATES.has(job?.state);
