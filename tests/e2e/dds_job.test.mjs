// DDS telemetry of a real eval job, end to end: `segnav serve` runs the job, `segnav telemetry
// echo` subscribes. A subscriber started before the job and one that joins when half of the
// episodes are done both receive every episode sample, equal to the store's; a job with DDS off
// publishes nothing.
// usage: SEGNAV_BINARY=build/backend/segnav node --test tests/e2e/dds_job.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const binary = process.env.SEGNAV_BINARY;
const episodes = Number(process.env.SEGNAV_DDS_EPISODES || 200);
const domain = 100 + Math.floor(Math.random() * 100);  // parallel runs do not collide
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function startServer(data) {
  return new Promise((resolve, reject) => {
    const child = spawn(binary, ['serve', '--host', '127.0.0.1', '--port', '0', '--data', data], { stdio: ['ignore', 'pipe', 'inherit'] });
    let out = '';
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/serving (http:\/\/127\.0\.0\.1:\d+)\//);
      if (m) resolve({ child, url: m[1] });
    });
    child.on('exit', (code) => reject(new Error(`segnav serve exited (${code}): ${out}`)));
  });
}

// `segnav telemetry echo` as a subscriber: collects its JSON lines; `ready` resolves once it is on
// the domain (its stderr says so), so a job started after it cannot come and go unseen.
function subscribe(job, count, timeout) {
  const child = spawn(binary, ['telemetry', 'echo', '--domain', String(domain), '--job', String(job), '--topic', 'episode',
                               '--count', String(count), '--timeout', String(timeout)], { stdio: ['ignore', 'pipe', 'pipe'] });
  let errors = '';
  const ready = new Promise((resolve, reject) => {
    child.stderr.on('data', (d) => {
      process.stderr.write(d);
      errors += d;
      if (errors.includes('telemetry echo: listening')) resolve();
    });
    child.on('exit', (code) => reject(new Error(`telemetry echo exited (${code}) before listening: ${errors}`)));
  });
  ready.catch(() => {});  // awaited where it matters; a subscriber nobody waits for fails by its samples
  const samples = [];
  let buffer = '';
  child.stdout.on('data', (d) => {
    buffer += d;
    let nl;
    while ((nl = buffer.indexOf('\n')) >= 0) {
      const line = buffer.slice(0, nl).trim();
      buffer = buffer.slice(nl + 1);
      if (line) samples.push(JSON.parse(line));
    }
  });
  const done = new Promise((resolve) => child.on('exit', () => resolve(samples)));
  return { child, samples, done, ready };
}

async function api(url, path, body) {
  const res = await fetch(url + path, body ? { method: 'POST', body: JSON.stringify(body) } : undefined);
  const text = await res.text();
  assert.ok(res.ok, `${path}: ${res.status} ${text}`);
  return JSON.parse(text);
}

async function waitFor(predicate, ms, what) {
  const end = Date.now() + ms;
  while (Date.now() < end) {
    const v = await predicate();
    if (v) return v;
    await sleep(200);
  }
  throw new Error(`timed out waiting for ${what}`);
}

function episodeKey(values) {
  return values.episode_id;
}

test('episode samples reach an early and a late subscriber, equal to the store', { timeout: 240000 }, async () => {
  const data = mkdtempSync(join(tmpdir(), 'segnav-dds-'));
  const { child: server, url } = await startServer(data);
  try {
    // The job id is known before it starts: the first job of a fresh data folder is 1.
    const early = subscribe(1, episodes, 200);
    await early.ready;
    const job = await api(url, '/api/jobs', {
      // Paced (vector steps of 4 environments) so the job outlives the late joiner's discovery by ~10 s.
      kind: 'eval', config: { episodes, steps_per_s: 25, stream_fps: 0, width: 64, height: 64, dds: true, dds_domain: domain },
    });
    assert.equal(job.id, 1);
    await waitFor(async () => (await api(url, `/api/jobs/1/metrics?kind=episode`)).metrics.length >= episodes / 2, 120000, 'half of the episodes');
    const late = subscribe(1, episodes, 120);
    const finished = await waitFor(async () => {
      const j = await api(url, '/api/jobs/1');
      return ['succeeded', 'failed', 'stopped'].includes(j.state) ? j : null;
    }, 180000, 'the job to finish');
    assert.equal(finished.state, 'succeeded', JSON.stringify(finished));
    const [a, b] = await Promise.all([early.done, late.done]);
    const stored = (await api(url, '/api/jobs/1/metrics?kind=episode')).metrics.map((m) => m.values);
    assert.equal(stored.length, episodes);
    for (const [name, got] of [['early', a], ['late', b]]) {
      assert.equal(got.length, episodes, `${name} subscriber got ${got.length} of ${episodes}`);
      const byId = new Map(got.map((s) => [s.episode_id, s]));
      for (const v of stored) {
        const s = byId.get(episodeKey(v));
        assert.ok(s, `${name}: missing ${v.episode_id}`);
        assert.equal(s.scene, v.scene_id);
        assert.equal(s.goal_category, v.goal_category);
        assert.equal(s.success, v.success === 1 || v.success === true);
        assert.equal(s.steps, v.steps);
        assert.equal(s.collisions, v.collisions);
        for (const k of ['spl', 'soft_spl', 'dts', 'path_length']) assert.ok(Math.abs(s[k] - v[k]) < 1e-5, `${name} ${k}`);
      }
    }
  } finally {
    server.kill('SIGTERM');
    await new Promise((r) => server.on('exit', r));
    rmSync(data, { recursive: true, force: true });
  }
});

test('a job with DDS disabled publishes nothing', { timeout: 120000 }, async () => {
  const data = mkdtempSync(join(tmpdir(), 'segnav-dds-off-'));
  const { child: server, url } = await startServer(data);
  try {
    const watcher = subscribe(1, 1, 15);
    await watcher.ready;
    await api(url, '/api/jobs', { kind: 'eval', config: { episodes: 10, steps_per_s: 0, stream_fps: 0, width: 64, height: 64, dds: false, dds_domain: domain } });
    await waitFor(async () => (await api(url, '/api/jobs/1')).state === 'succeeded', 60000, 'the job to succeed');
    const got = await watcher.done;
    assert.equal(got.length, 0, `received ${got.length} samples from a job with dds off`);
  } finally {
    server.kill('SIGTERM');
    await new Promise((r) => server.on('exit', r));
    rmSync(data, { recursive: true, force: true });
  }
});
