// What every page shares: the connection indicator and the job kinds' schemas.
import { api } from '../api.js';
import { $ } from './format.js';

// The job kinds' schemas (charts, fields), fetched once.
export const kinds = {
  promise: null,
  get() {
    this.promise ??= api.jobKinds().then((r) => r.kinds || []).catch(() => { this.promise = null; return []; });
    return this.promise;
  },
  async charts(name) { return (await this.get()).find((k) => k.name === name)?.charts || null; },
};

export const conn = {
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
