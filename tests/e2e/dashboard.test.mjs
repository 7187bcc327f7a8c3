// Browser test of the dashboard (web_static/) against a running `segnav serve`.
// Env: SEGNAV_URL (server base URL, required), SEGNAV_TEST_OUT (folder for screenshots; default
// out/e2e), SEGNAV_TEST_EPISODES (episodes for the launched eval job; default 200, so that it is
// still running when the test stops it), SEGNAV_TOKEN (optional, appended as ?token=).
// Drives Debian's /usr/bin/chromium through playwright-core; no browser is downloaded.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const BASE = process.env.SEGNAV_URL;
const OUT = process.env.SEGNAV_TEST_OUT || path.resolve('out/e2e');
const EPISODES = Number(process.env.SEGNAV_TEST_EPISODES || 200);
const TOKEN = process.env.SEGNAV_TOKEN || '';
const CHROMIUM = process.env.SEGNAV_CHROMIUM || '/usr/bin/chromium';
const FRAME_TIMEOUT = 60_000;

let context;
let page;
let profile;
const pageErrors = [];

before(async () => {
  assert.ok(BASE, 'SEGNAV_URL must name the server, e.g. http://127.0.0.1:8080');
  fs.mkdirSync(OUT, { recursive: true });
  profile = fs.mkdtempSync(path.join(os.tmpdir(), 'segnav-chromium-'));
  context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1280, height: 800 },
  });
  page = context.pages()[0] || await context.newPage();
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') console.log(`[browser] ${m.text()}`); });
});

after(async () => {
  await context?.close();
  if (profile) fs.rmSync(profile, { recursive: true, force: true });
});

/** Summary of a canvas's pixels: how many are not fully transparent black, how many look like the
 *  map's path colour (saturated blue/cyan), and a cheap hash to see it change. */
function canvasStats(selector) {
  return page.evaluate((sel) => {
    const c = document.querySelector(sel);
    if (!c || !c.width || !c.height) return null;
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let nonBlank = 0, bluish = 0, hash = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] || d[i + 1] || d[i + 2]) nonBlank++;
      if (d[i + 2] > 150 && d[i + 2] > d[i] + 60) bluish++;
      if ((i & 63) === 0) hash = (hash * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) | 0;
    }
    return { nonBlank, bluish, hash, pixels: c.width * c.height };
  }, selector);
}

async function waitFor(what, fn, timeout, { failOnJobFailure = true } = {}) {
  const end = Date.now() + timeout;
  let last;
  while (Date.now() < end) {
    if (failOnJobFailure && (await page.locator('#job-state').textContent().catch(() => '')) === 'failed') {
      await page.screenshot({ path: path.join(OUT, 'dashboard-failure.png') }).catch(() => {});
      const err = await page.locator('#job-error').textContent().catch(() => '');
      const log = await page.locator('#log').textContent().catch(() => '');
      assert.fail(`the job failed while waiting for ${what}: ${err}\n--- job log ---\n${log.slice(-3000)}`);
    }
    last = await fn();
    if (last) return last;
    await page.waitForTimeout(250);
  }
  await page.screenshot({ path: path.join(OUT, 'dashboard-failure.png') }).catch(() => {});
  assert.fail(`timed out after ${timeout} ms waiting for ${what}`);
}

test('launch an eval job from the dashboard, watch it stream, stop it', { timeout: 180_000 }, async () => {
  const url = new URL(BASE);
  if (TOKEN) url.searchParams.set('token', TOKEN);
  await page.goto(url.href);
  await page.locator('#connection', { hasText: 'connected' }).waitFor({ timeout: 15_000 });

  // The launch form, built from /api/job-kinds.
  await page.click('#new-job');
  const form = page.locator('form#launch-form');
  await form.waitFor({ state: 'visible' });
  await page.locator('#launch-kind option[value="eval"]').waitFor({ state: 'attached' });
  await page.selectOption('#launch-kind', 'eval');
  await form.locator('#launch-fields .field').first().waitFor({ state: 'attached' });

  // An out-of-range value is reported next to its field, and nothing is launched.
  const bounded = form.locator('#launch-fields .field-integer input[max]').first();
  assert.equal(await bounded.count(), 1, 'the eval form has a bounded integer field');
  {
    const name = await bounded.getAttribute('name');
    const before = await bounded.inputValue();
    await bounded.fill(String(Number(await bounded.getAttribute('max')) + 1));
    await form.locator('button[type=submit]').click();
    await form.locator(`.field[data-field="${name}"] .field-error`).filter({ hasText: /\S/ }).waitFor({ timeout: 5_000 });
    assert.ok(await form.isVisible(), 'the form stays open on a field error');
    await bounded.fill(before);
  }
  // Enough episodes that the job is still running when the test stops it.
  const episodes = form.locator('[name="episodes"]');
  assert.equal(await episodes.count(), 1, 'the eval form has an episodes field');
  {
    const max = await episodes.getAttribute('max');
    await episodes.fill(String(max != null ? Math.min(EPISODES, Number(max)) : EPISODES));
  }
  // Two more image sensors, streamed by name: each gets a tile of its own.
  const streams = form.locator('[name="streams"]');
  assert.equal(await streams.count(), 1, 'the eval form has a streams field');
  await streams.fill('semantic, normal');
  await form.locator('button[type=submit]').click();
  await form.waitFor({ state: 'hidden', timeout: 15_000 });

  // The job page of the new job.
  await page.waitForFunction(() => /^#\/jobs\/\d+$/.test(location.hash), null, { timeout: 10_000 });
  const jobId = Number((await page.evaluate(() => location.hash)).split('/').pop());
  assert.ok(jobId > 0, 'opened the new job');
  await page.locator('#job-title', { hasText: `#${jobId}` }).waitFor();
  await page.locator(`.job-item[data-job-id="${jobId}"]`).waitFor();

  // A real RGB frame drawn into its canvas.
  const rgb = await waitFor('a non-blank RGB frame', async () => {
    const s = await canvasStats('canvas[data-stream=rgb]');
    return s && s.nonBlank > s.pixels * 0.1 ? s : null;
  }, FRAME_TIMEOUT);
  console.log(`rgb: ${rgb.nonBlank}/${rgb.pixels} pixels drawn`);
  for (const sensor of ['semantic', 'normal']) {
    const s = await waitFor(`a non-blank ${sensor} frame`, async () => {
      const v = await canvasStats(`canvas[data-stream=${sensor}]`);
      return v && v.nonBlank > v.pixels * 0.1 ? v : null;
    }, FRAME_TIMEOUT);
    assert.notEqual(s.hash, rgb.hash, `the ${sensor} tile is not the RGB frame`);
    assert.equal(await page.locator(`.tile[data-tile="${sensor}"] figcaption span:first-child`).textContent(), sensor);
  }

  // The trajectory map: drawn, and changing as the agent moves (or showing path-coloured pixels).
  const map1 = await waitFor('a non-blank map frame', async () => {
    const s = await canvasStats('canvas[data-stream=map]');
    return s && s.nonBlank > s.pixels * 0.1 ? s : null;
  }, FRAME_TIMEOUT);
  const map2 = await waitFor('the map to change (the path growing)', async () => {
    const s = await canvasStats('canvas[data-stream=map]');
    return s && s.hash !== map1.hash ? s : null;
  }, FRAME_TIMEOUT);
  console.log(`map: ${map2.nonBlank}/${map2.pixels} drawn, ${map2.bluish} path-coloured`);

  await page.screenshot({ path: path.join(OUT, 'dashboard-running.png') });

  // Stop it: its 200 paced episodes take minutes, so it is still running.
  // Where it runs: a local worker process.
  assert.match(await page.locator('[data-testid=job-executor]').textContent(), /^local process \d+$/);
  const stop = page.locator('#stop-job');
  assert.ok(await stop.isVisible(), 'Stop is offered while the job runs');
  await stop.click();
  await page.locator('#job-state', { hasText: /^stopped$/ }).waitFor({ timeout: 60_000 });
  const state = await page.locator('#job-state').textContent();
  console.log(`job #${jobId} ended ${state}`);
  await page.locator('#delete-job').waitFor({ state: 'visible' });
  assert.equal(await stop.isVisible(), false, 'Stop is hidden once the job has ended');
  const listed = await page.locator(`.job-item[data-job-id="${jobId}"]`).getAttribute('data-state');
  await page.locator(`.job-item[data-job-id="${jobId}"][data-state="${state}"]`).waitFor({ timeout: 10_000 })
    .catch(() => assert.fail(`jobs list shows ${listed}, job page ${state}`));

  // Open the log so that the screenshot shows it too.
  await page.locator('#log-panel > summary').click();
  await page.evaluate(() => document.querySelector('main').scrollTo(0, 0));
  await page.waitForTimeout(300);
  await page.screenshot({ path: path.join(OUT, 'dashboard.png') });
  // The page scrolls inside <main>; a tall viewport shows all of it at once.
  await page.setViewportSize({ width: 1280, height: 1900 });
  await page.waitForTimeout(300);
  await page.screenshot({ path: path.join(OUT, 'dashboard-tall.png') });

  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

/** JSON from the API (with the token when one is set). */
async function api(pathname, body) {
  const url = new URL(pathname, BASE);
  if (TOKEN) url.searchParams.set('token', TOKEN);
  const r = await fetch(url, body ? { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(body) } : {});
  assert.ok(r.ok, `${pathname}: HTTP ${r.status} ${await r.clone().text()}`);
  return (r.headers.get('content-type') || '').includes('json') ? r.json() : r.text();
}

test('the segmenter\'s goal mask streams next to the ground truth, with its IoU', { timeout: 240_000 }, async () => {
  // A tiny real segmenter, trained through the API: 32 generated frames, 4 steps.
  const trained = await api('/api/jobs', { kind: 'train-segmenter', config: {
    config_file: '', dataset: 'segmentation/e2e', dataset_frames: 32, dataset_scenes: 'train:1', steps: 4, batch: 4,
    threads: 1, dds: false } });
  let job = trained;
  for (const end = Date.now() + 120_000; Date.now() < end && !['succeeded', 'failed', 'stopped'].includes(job.state);) {
    await new Promise((r) => setTimeout(r, 500));
    job = await api(`/api/jobs/${trained.id}`);
  }
  const log = await api(`/api/jobs/${trained.id}/log`);
  assert.equal(job.state, 'succeeded', `train-segmenter ended ${job.state}\n${log.slice(-2000)}`);
  const registered = (await api('/api/checkpoints')).checkpoints.find((c) => c.job_id === trained.id);
  assert.ok(registered, 'the training job registered its checkpoint');

  // An eval job launched from the form: GoalReacher on the segmenter's masks.
  await page.setViewportSize({ width: 1280, height: 800 });
  await page.click('#new-job');
  const form = page.locator('form#launch-form');
  await form.waitFor({ state: 'visible' });
  await page.selectOption('#launch-kind', 'eval');
  await form.locator('[name="segmenter"]').waitFor({ state: 'attached' });
  // An agent's own options show with that agent only: the follower has no checkpoint or epsilon.
  const shown = (field) => form.locator(`.field[data-field="${field}"]`).isVisible();
  assert.equal(await form.locator('[name="agent"]').inputValue(), 'spf');
  assert.equal(await shown('checkpoint'), false);
  assert.equal(await shown('epsilon'), false);
  await form.locator('[name="agent"]').selectOption('lstde');
  assert.equal(await shown('epsilon'), true);
  assert.equal(await shown('stop_confidence'), false);
  await form.locator('[name="agent"]').selectOption('goalreacher');
  assert.equal(await shown('checkpoint'), true);
  // The checkpoint field offers the chosen agent's checkpoints only.
  assert.equal(await form.locator('[name="checkpoint"]').getAttribute('list'), 'launch-agent-checkpoints');
  const agentOffered = await form.locator('datalist#launch-agent-checkpoints option').evaluateAll((os) => os.map((o) => o.label));
  assert.ok(agentOffered.length > 0 && agentOffered.every((l) => l.startsWith('goalreacher · ')), JSON.stringify(agentOffered));
  assert.equal(await shown('stop_confidence'), true);
  assert.equal(await shown('epsilon'), false);
  // The Slurm placement fields mean nothing to this server's local executor: not in the form.
  assert.equal(await form.locator('.field[data-field="tasks_per_node"]').count(), 0);
  assert.equal(await form.locator('.field[data-field="time_limit"]').count(), 0);
  await form.locator('[name="goal_masks"]').selectOption('predicted');
  // The default checkpoint (the shipped GoalReacher, trained at 64×64) sets the camera fields.
  assert.equal(await form.locator('[name="width"]').inputValue(), '64');
  assert.equal(await form.locator('[name="height"]').inputValue(), '64');
  // The checkpoint fields offer the registered checkpoints.
  assert.equal(await form.locator('[name="segmenter"]').getAttribute('list'), 'launch-checkpoints');
  const offered = await form.locator('datalist#launch-checkpoints option')
    .evaluateAll((os) => os.map((o) => ({ value: o.value, label: o.label })));
  const option = offered.find((o) => o.value === registered.path);
  assert.ok(option, `${registered.path} not offered: ${JSON.stringify(offered)}`);
  assert.match(option.label, new RegExp(`^segmenter · job ${trained.id} · step 4$`));
  await form.locator('[name="segmenter"]').fill(option.value);
  await form.locator('[name="episodes"]').fill('6');
  await form.locator('[name="envs"]').fill('1');
  await form.locator('button[type=submit]').click();
  await form.waitFor({ state: 'hidden', timeout: 15_000 });
  await page.waitForFunction((id) => /^#\/jobs\/\d+$/.test(location.hash) && Number(location.hash.split('/').pop()) > id,
    trained.id, { timeout: 10_000 });

  const baseline = await waitFor('a baseline-mask frame', async () => {
    const visible = await page.locator('canvas[data-stream=baseline_mask]').isVisible();
    const s = visible ? await canvasStats('canvas[data-stream=baseline_mask]') : null;
    return s && s.nonBlank > s.pixels * 0.1 ? s : null;
  }, FRAME_TIMEOUT);
  console.log(`baseline_mask: ${baseline.nonBlank}/${baseline.pixels} pixels drawn`);
  await waitFor('the IoU of the goal masks', async () => /^IoU \d\.\d\d$/.test(await page.locator('#iou').textContent()), FRAME_TIMEOUT);
  assert.ok(await canvasStats('canvas[data-stream=goal_mask]'), 'the ground-truth mask is drawn too');
  await page.screenshot({ path: path.join(OUT, 'dashboard-baseline-mask.png') });
  await page.locator('#job-state', { hasText: /^succeeded$/ }).waitFor({ timeout: 120_000 });
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

test('SegDT\'s predicted mask streams beside the single-frame baseline, each with its IoU over the episode', { timeout: 240_000 }, async () => {
  // The shipped SegDT and segmenter checkpoints, SegDT acting on its own masks.
  const job = await api('/api/jobs', { kind: 'eval', config: {
    agent: 'segdt', checkpoint: 'models/checkpoints/segdt.pt', goal_masks: 'predicted',
    segmenter: 'models/checkpoints/segmenter.pt', width: 64, height: 64, episodes: 6, envs: 1, threads: 1,
    stream_fps: 15, steps_per_s: 10, dds: false } });
  await page.evaluate((id) => { location.hash = `#/jobs/${id}`; }, job.id);
  await page.locator('#job-title', { hasText: `#${job.id}` }).waitFor();

  const drawn = async (stream) => {
    const selector = `canvas[data-stream=${stream}]`;
    const visible = await page.locator(selector).isVisible();
    const s = visible ? await canvasStats(selector) : null;
    return s && s.nonBlank > s.pixels * 0.1 ? s : null;
  };
  const predicted = await waitFor('a predicted-mask frame', () => drawn('predicted_mask'), FRAME_TIMEOUT);
  const baseline = await waitFor('a baseline-mask frame', () => drawn('baseline_mask'), FRAME_TIMEOUT);
  console.log(`predicted_mask: ${predicted.nonBlank}/${predicted.pixels}, baseline_mask: ${baseline.nonBlank}/${baseline.pixels}`);
  // The two canvases show different tints (orange vs magenta), so their pixels differ.
  await waitFor('predicted and baseline canvases that differ', async () => {
    const [p, b] = [await canvasStats('canvas[data-stream=predicted_mask]'), await canvasStats('canvas[data-stream=baseline_mask]')];
    return p && b && p.hash !== b.hash;
  }, FRAME_TIMEOUT);
  await waitFor('both IoUs in the header', async () =>
    /^IoU pred \d\.\d\d · base \d\.\d\d$/.test(await page.locator('#iou').textContent()), FRAME_TIMEOUT);
  await waitFor('the episode means of both IoUs', async () =>
    /^episode mean IoU: SegDT \d\.\d\d · single-frame \d\.\d\d$/.test(await page.locator('#iou-mean').textContent()), FRAME_TIMEOUT);
  assert.ok(await canvasStats('#iou-chart'), 'the IoU trace is drawn');
  await page.screenshot({ path: path.join(OUT, 'dashboard-segdt-masks.png') });
  await page.locator('#job-state', { hasText: /^succeeded$/ }).waitFor({ timeout: 180_000 });
  // Every finished episode carries both per-episode IoUs.
  const metrics = await api(`/api/jobs/${job.id}/metrics?kind=episode`);
  const episodes = (metrics.metrics || metrics).filter((m) => m.kind === 'episode');
  assert.ok(episodes.length >= 1, 'episodes were stored');
  for (const e of episodes) {
    const v = e.values || e;
    assert.ok(v.baseline_iou == null || (v.baseline_iou >= 0 && v.baseline_iou <= 1), JSON.stringify(v));
    assert.ok(v.predicted_iou == null || (v.predicted_iou >= 0 && v.predicted_iou <= 1), JSON.stringify(v));
  }
  assert.ok(episodes.some((e) => (e.values || e).predicted_iou != null), 'some episode has a SegDT IoU');
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

/** Waits until job `id` has finished; fails naming its log when it did not succeed. */
async function finished(id, timeout = 120_000) {
  for (const end = Date.now() + timeout; Date.now() < end;) {
    const job = await api(`/api/jobs/${id}`);
    if (['succeeded', 'failed', 'stopped'].includes(job.state)) {
      assert.equal(job.state, 'succeeded', `job ${id} ended ${job.state}\n${(await api(`/api/jobs/${id}/log`)).slice(-2000)}`);
      return job;
    }
    await new Promise((r) => setTimeout(r, 300));
  }
  assert.fail(`job ${id} did not finish in ${timeout} ms`);
}

/** The labels of a chart card's legend (uPlot's), without the x axis and the faint raw series. */
function legendLabels(card) {
  return card.locator('.u-legend .u-series .u-label').evaluateAll((ls) =>
    ls.map((l) => l.textContent.trim()).filter((t, i) => i > 0 && !t.endsWith('(raw)')));
}

test('training curves are small multiples with counters as text, smoothed by the slider', { timeout: 180_000 }, async () => {
  const trained = await api('/api/jobs', { kind: 'train-segmenter', config: {
    config_file: '', dataset: 'segmentation/e2e', dataset_frames: 32, dataset_scenes: 'train:1', steps: 12, batch: 4,
    threads: 1, dds: false } });
  await finished(trained.id);
  await page.goto(`${BASE}/${TOKEN ? `?token=${TOKEN}` : ''}#/jobs/${trained.id}`);
  const losses = page.locator('#train-charts .small-multiple[data-chart=losses]');
  await losses.waitFor({ timeout: 30_000 });
  for (const chart of ['optimisation', 'throughput'])
    assert.equal(await page.locator(`#train-charts .small-multiple[data-chart=${chart}]`).count(), 1, `a ${chart} chart`);
  assert.ok((await legendLabels(losses)).includes('loss'), 'the loss is on the Losses chart');
  // Counters are text, not curves.
  assert.match(await page.locator('#train-counters').textContent(), /step 12/);
  for (const counter of ['step', 'total_steps', 'elapsed_s'])
    assert.ok(!(await legendLabels(losses)).includes(counter), `${counter} is not drawn`);
  // The smoothing slider redraws the smoothed lines.
  const canvas = '#train-charts .small-multiple[data-chart=losses] canvas';
  await page.locator('[data-testid=train-smoothing]').fill('0');
  await page.waitForTimeout(300);
  const raw = await canvasStats(canvas);
  await page.locator('[data-testid=train-smoothing]').fill('0.95');
  const smoothed = await waitFor('the smoothed loss drawn anew', async () => {
    const s = await canvasStats(canvas);
    return s && s.hash !== raw.hash ? s : null;
  }, 5_000, { failOnJobFailure: false });
  assert.ok(smoothed.nonBlank > 0);
  // The log-scale toggle rebuilds the chart on a log axis.
  await losses.locator('input[type=checkbox]').setChecked(false);
  await page.waitForTimeout(300);
  // Saved as PNG: the chart's canvas with its title, legend and smoothing around it, so larger.
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: 10_000 }),
    page.locator('[data-testid=save-png-losses]').click()]);
  assert.equal(download.suggestedFilename(), 'losses.png');
  const png = fs.readFileSync(await download.path());
  assert.equal(png.subarray(1, 4).toString(), 'PNG');
  const chartSize = await page.locator(canvas).evaluate((c) => [c.width, c.height]);
  assert.ok(png.readUInt32BE(16) > chartSize[0] && png.readUInt32BE(20) > chartSize[1],
    `the saved image (${png.readUInt32BE(16)}x${png.readUInt32BE(20)}) frames the ${chartSize} chart`);
  // ... and as SVG, drawn by the server from the store with the page's smoothing.
  const svgHref = await page.locator('[data-testid=save-svg-losses]').getAttribute('href');
  assert.match(svgHref, new RegExp(`^/api/plot\\?job=${trained.id}&metric=[^&]*loss[^&]*&kind=train&smoothing=0\\.95&format=svg`));
  const svg = await fetch(new URL(svgHref, BASE));
  assert.equal(svg.status, 200);
  assert.equal(svg.headers.get('content-type'), 'image/svg+xml');
  assert.match(await svg.text(), /<svg/);
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

test('two finished jobs compared: overlaid curves, a summary table and the config fields that differ', { timeout: 180_000 }, async () => {
  const config = { task: 'objectgoal', scenes: 'val:2', episodes: 4, width: 64, height: 64, envs: 2, threads: 1,
    stream_fps: 0, steps_per_s: 0, dds: false };
  const a = await api('/api/jobs', { kind: 'eval', config: { ...config, agent: 'spf' } });
  const b = await api('/api/jobs', { kind: 'eval', config: { ...config, agent: 'random' } });
  await finished(a.id);
  await finished(b.id);
  // Picked in the list, then the Compare button: the URL holds the selection.
  await page.goto(`${BASE}/${TOKEN ? `?token=${TOKEN}` : ''}#/jobs/${a.id}`);
  await page.locator(`[data-testid=pick-${a.id}]`).check();
  await page.locator(`[data-testid=pick-${b.id}]`).check();
  await page.locator('[data-testid=compare-jobs]').click();
  await page.waitForFunction((ids) => location.hash === `#/compare/${ids}`, `${a.id},${b.id}`, { timeout: 5_000 });
  const chart = page.locator('#compare-charts .small-multiple[data-chart=per-episode-spl]');
  await chart.waitFor({ timeout: 30_000 });
  assert.deepEqual(await legendLabels(chart), [`#${a.id} eval`, `#${b.id} eval`], 'one series per job');
  const canvas = '#compare-charts .small-multiple[data-chart=per-episode-spl] canvas';
  await page.locator('[data-testid=compare-smoothing]').fill('0');
  await page.waitForTimeout(300);
  const before = await canvasStats(canvas);
  assert.ok(before.nonBlank > 0, 'the overlay is drawn');
  await page.locator('[data-testid=compare-smoothing]').fill('0.9');
  await waitFor('the overlay smoothed', async () => (await canvasStats(canvas))?.hash !== before.hash, 5_000,
    { failOnJobFailure: false });
  // The summary has a row per job; the config diff names the agent and no field that is the same.
  assert.equal(await page.locator('#compare-summary tr[data-job]').count(), 2);
  const agent = page.locator('#compare-config tr[data-field=agent] td');
  assert.deepEqual(await agent.allTextContents(), ['agent', 'spf', 'random']);
  assert.equal(await page.locator('#compare-config tr[data-field=width]').count(), 0, 'equal fields are left out');
  await page.screenshot({ path: path.join(OUT, 'dashboard-compare.png') });
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

test('a finished episode replays from its stored trajectory: frames rendered again, the map marker moving', { timeout: 120_000 }, async () => {
  const job = await api('/api/jobs', { kind: 'eval', config: { agent: 'spf', task: 'objectgoal', scenes: 'val:1', episodes: 2,
    width: 64, height: 64, envs: 1, threads: 1, stream_fps: 0, steps_per_s: 0, dds: false } });
  await finished(job.id);
  const kept = await api(`/api/jobs/${job.id}/trajectories`);
  assert.equal(kept.trajectories.length, 2, JSON.stringify(kept));
  await page.goto(`${BASE}/${TOKEN ? `?token=${TOKEN}` : ''}#/jobs/${job.id}`);
  const row = page.locator('#episodes-body tr[data-episode]').first();
  await row.waitFor({ timeout: 30_000 });
  const episode = await row.getAttribute('data-episode');
  const scene = await row.getAttribute('data-scene');
  await row.click();
  const replay = page.locator('[data-testid=replay]');
  await replay.waitFor({ state: 'visible', timeout: 10_000 });
  const stored = await api(`/api/jobs/${job.id}/trajectory?${new URLSearchParams({ episode, scene })}`);
  const n = stored.poses.length;
  assert.ok(n >= 2, `a trajectory of ${n} steps`);
  const loaded = () => page.locator('[data-testid=replay-rgb]').evaluate((img) => img.complete && img.naturalWidth > 0);
  const pose = async () => JSON.parse(await replay.getAttribute('data-pose'));
  const near = (a, b) => a.length === b.length && a.every((v, i) => Math.abs(v - b[i]) < 1e-6);
  await waitFor('the first frame', loaded, 10_000, { failOnJobFailure: false });
  assert.ok(near(await pose(), stored.poses[0]), 'step 0 shows the first stored pose');
  const mapBytes = async (step) => {
    const q = new URLSearchParams({ episode, scene, step: String(step), sensor: 'map' });
    const r = await fetch(new URL(`/api/jobs/${job.id}/replay?${q}`, BASE));
    assert.equal(r.status, 200);
    return Buffer.from(await r.arrayBuffer());
  };
  const mapLoaded = () => page.locator('[data-testid=replay-map]').evaluate((img) => img.complete && img.naturalWidth > 0);
  await waitFor('the map', mapLoaded, 10_000, { failOnJobFailure: false });
  const firstSrc = await page.locator('[data-testid=replay-rgb]').getAttribute('src');
  await page.locator('[data-testid=replay-step]').fill(String(n - 1));
  await waitFor('the last pose', async () => near(await pose(), stored.poses[n - 1]), 5_000, { failOnJobFailure: false });
  await waitFor('the last frame', loaded, 10_000, { failOnJobFailure: false });
  assert.notEqual(await page.locator('[data-testid=replay-rgb]').getAttribute('src'), firstSrc, 'another frame was rendered');
  await waitFor('the last map', mapLoaded, 10_000, { failOnJobFailure: false });
  assert.match(await page.locator('[data-testid=replay-map]').getAttribute('src'), new RegExp(`step=${n - 1}&sensor=map`));
  assert.ok(!(await mapBytes(0)).equals(await mapBytes(n - 1)), 'the map marker moved');
  assert.match(await page.locator('[data-testid=replay-info]').textContent(), new RegExp(`^step ${n} / ${n}`));
  assert.match(await page.locator('[data-testid=replay-store]').textContent(), /2 episodes kept for replay \(the newest 200/);
  // Play runs from the start.
  await page.locator('[data-testid=replay-play]').click();
  await waitFor('playback advancing', async () => Number(await replay.getAttribute('data-step')) > 0, 5_000, { failOnJobFailure: false });
  await page.screenshot({ path: path.join(OUT, 'dashboard-replay.png') });

  // Download video: a render-video job renders the episode on the server, its progress shown; the
  // file arrives, and its first frame's RGB panel is the replay's first frame.
  await page.locator('[data-testid=replay-video]').click();
  const link = page.locator('[data-testid=replay-video-link]');
  await link.waitFor({ state: 'visible', timeout: 60_000 });
  assert.match(await page.locator('[data-testid=replay-video-status]').textContent(), new RegExp(`^${n} frames, rendered by job #\\d+`));
  const href = await link.getAttribute('href');
  const q = new URLSearchParams({ episode, scene, step: '0', sensor: 'rgb' });
  const psnr = await page.evaluate(async ({ href, first }) => {
    const video = document.createElement('video');
    video.muted = true;
    video.src = URL.createObjectURL(await (await fetch(href)).blob());
    await new Promise((ok, fail) => { video.onloadeddata = ok; video.onerror = () => fail(new Error(`video: ${video.error?.message}`)); });
    // Headless Chromium paints a video onto a canvas only once a seek has presented a frame.
    await new Promise((ok) => { video.onseeked = ok; video.currentTime = 0; });
    const image = new Image();
    image.src = first;
    await image.decode();
    const pixels = (source, sx, sy, sw, sh) => {
      const c = document.createElement('canvas');
      c.width = image.naturalWidth;
      c.height = image.naturalHeight;
      c.getContext('2d').drawImage(source, sx, sy, sw, sh, 0, 0, c.width, c.height);
      return c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    };
    // The RGB panel is the first of the video's square panels (64 x 64 frames), above a caption
    // strip an eighth of a panel high; its top rows carry the panel's label.
    const side = video.videoHeight - Math.max(20, Math.floor(video.videoHeight / 9));
    const a = pixels(video, 0, 0, side, side), b = pixels(image, 0, 0, image.naturalWidth, image.naturalHeight);
    let se = 0, count = 0;
    const skip = 4 * image.naturalWidth * Math.ceil(image.naturalHeight * 0.15);
    for (let i = skip; i < a.length; i += 4) for (let k = 0; k < 3; k++) { se += (a[i + k] - b[i + k]) ** 2; count++; }
    return 10 * Math.log10(255 ** 2 / (se / count));
  }, { href, first: `/api/jobs/${job.id}/replay?${q}` });
  assert.ok(psnr > 25, `the video's first frame matches the replay's (PSNR ${psnr.toFixed(1)} dB)`);
  // The render-video job's page links the file.
  const videoJob = (await page.locator('[data-testid=replay-video-status]').textContent()).match(/job #(\d+)/)[1];
  await page.goto(`${BASE}/${TOKEN ? `?token=${TOKEN}` : ''}#/jobs/${videoJob}`);
  const file = page.locator('[data-testid=videos] [data-testid=video-file]');
  await file.waitFor({ timeout: 10_000 });
  assert.equal(await file.getAttribute('href'), href);
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

test('an experiment job\'s page shows the paper\'s tables, ours with intervals beside the paper\'s numbers', { timeout: 180_000 }, async () => {
  const job = await api('/api/jobs', { kind: 'experiment', config: { name: 'segdt', episodes: 3, envs: 3, threads: 1 } });
  await finished(job.id, 150_000);
  await page.goto(`${BASE}/${TOKEN ? `?token=${TOKEN}` : ''}#/jobs/${job.id}`);
  const tables = page.locator('[data-testid=experiment] table[data-testid=experiment-table]');
  await tables.first().waitFor({ timeout: 30_000 });
  assert.equal(await tables.count(), 3, 'Tables 1-3');
  const first = tables.first();
  assert.deepEqual(await first.locator('thead tr').nth(1).locator('th').allTextContents(),
    ['', 'ours', 'paper', 'ours', 'paper', 'ours', 'paper']);
  // The RNN with ground-truth masks: ours as "mean [low, high]" linking to the job, the paper's 49.1.
  const row = first.locator('tbody tr', { hasText: 'RNN with GT segmentation' });
  const ours = row.locator('td.ours a').first();
  assert.match(await ours.textContent(), /^\d+\.\d \[\d+\.\d, \d+\.\d\]$/);
  assert.equal(await ours.getAttribute('href'), `#/jobs/${job.id}`);
  assert.match(await ours.getAttribute('title'), /goalreacher\.pt/);
  assert.equal((await row.locator('td.paper').first().textContent()).trim(), '49.1');
  // The tables leave the page as LaTeX (booktabs) and CSV.
  const latex = await (await fetch(new URL(await page.locator('[data-testid=experiment-latex]').getAttribute('href'), BASE))).text();
  assert.match(latex, /\\toprule/);
  assert.match(latex, /\nRNN with GT segmentation & \d+\.\d \[\d+\.\d, \d+\.\d\] & 49\.1 & /);
  const csv = await (await fetch(new URL(await page.locator('[data-testid=experiment-csv]').getAttribute('href'), BASE))).text();
  assert.match(csv, new RegExp(`^# Made by experiment job ${job.id} `));
  assert.match(csv, /\nTable 1[^,]*,RNN with GT segmentation,SR \(paper\),49\.1,49\.1,,\n/);
  await page.screenshot({ path: path.join(OUT, 'dashboard-experiment.png'), fullPage: true });
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

test('an experiment without page tables shows its results page\'s tables as tables, the paper\'s column muted', { timeout: 120_000 }, async () => {
  const job = await api('/api/jobs', { kind: 'experiment', config: {
    name: 'embodiment', part: 'navigation', scenes: 'val:1', episodes_per_scene: 1, envs: 1, threads: 1 } });
  await finished(job.id, 90_000);
  await page.goto(`${BASE}/${TOKEN ? `?token=${TOKEN}` : ''}#/jobs/${job.id}`);
  // The page the last test left shows SegDT's tables until this job's view replaces them.
  const table = page.locator('[data-testid=experiment] table[data-testid=experiment-table]', { hasText: "the paper's SPL" });
  await table.waitFor({ timeout: 30_000 });
  assert.equal(await page.locator('[data-testid=experiment] table[data-testid=experiment-table]').count(), 1, 'Table 2 alone');
  assert.deepEqual(await table.locator('thead th').allTextContents(),
    ['#', 'scene', 'episodes', 'SR', 'SPL', 'SoftSPL', "the paper's SPL (scene k)"]);
  assert.equal(await table.locator('thead th.paper').count(), 1);
  // One row per scene, then the mean; the paper's scene-1 SPL from models/papers/embodiment.json.
  const rows = table.locator('tbody tr');
  assert.equal(await rows.count(), 2);
  assert.match(await rows.first().locator('td').nth(1).textContent(), /^apt_/);
  assert.match(await rows.first().locator('td.paper').textContent(), /^0\.\d{3}$/);
  assert.equal(await rows.nth(1).locator('td').nth(1).textContent(), 'mean');
  assert.equal(await page.locator('[data-testid=experiment-markdown]').count(), 0);
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

test('an L-sTDE eval shows the layout panel live: the goal row of w as bars, D over the episode, sTDE on or off', { timeout: 240_000 }, async () => {
  // A tiny L-sTDE trained as a job, then evaluated with sTDE at epsilon 0 (active wherever D > 0).
  const trained = await api('/api/jobs', { kind: 'train-lstde', config: {
    config_file: '', setting: 'III', prior_scenes: 'train:2', envs: 2, rollout_steps: 16, dagger_steps: 32, ppo_steps: 0, threads: 1,
    stream_fps: 0, dds: false } });
  await finished(trained.id, 180_000);
  const { checkpoints } = await api('/api/checkpoints');
  const ckpt = checkpoints.find((c) => c.job_id === trained.id).path;
  const job = await api('/api/jobs', { kind: 'eval', config: {
    agent: 'lstde', checkpoint: ckpt, navigate: 'stde', epsilon: 0, task: 'objectnav', width: 64, height: 64,
    episodes: 4, envs: 1, threads: 1, stream_fps: 15, steps_per_s: 15, dds: false } });
  await page.goto(`${BASE}/${TOKEN ? `?token=${TOKEN}` : ''}#/jobs/${job.id}`);
  await page.locator('#job-title', { hasText: `#${job.id}` }).waitFor();
  await page.locator('[data-testid=layout-panel]').waitFor({ state: 'visible', timeout: FRAME_TIMEOUT });
  const bars = await waitFor('bars of the goal row', async () => {
    const n = await page.locator('#layout-bars .layout-bar').count();
    return n >= 6 ? n : null;
  }, FRAME_TIMEOUT);
  assert.ok(await page.locator('#layout-bars .layout-bar.goal').count() === 1, 'the goal\'s own category is marked');
  await waitFor('the layout gap over the episode', async () =>
    /^D \d+\.\d{3} at step \d+ of episode /.test(await page.locator('[data-testid=layout-gap]').textContent()), FRAME_TIMEOUT);
  await waitFor('sTDE shown active on a step with D > 0', async () =>
    (await page.locator('[data-testid=stde-badge]').textContent()) === 'sTDE active', FRAME_TIMEOUT);
  const trace = await canvasStats('#layout-gap-chart');
  assert.ok(trace && trace.nonBlank > 0, 'the D trace is drawn');
  // a's and a-bar's action distributions, one row per action, each with both numbers
  const actions = await waitFor('a and a-bar per action', async () => {
    const names = await page.locator('#layout-actions .name').allTextContents();
    return names.length === 4 ? names : null;
  }, FRAME_TIMEOUT);
  assert.deepEqual(actions, ['stop', 'forward', 'turn left', 'turn right']);
  const values = await page.locator('#layout-actions .cell .v').allTextContents();
  assert.equal(values.length, 8);
  for (const v of values) assert.match(v, /^\d\.\d{2}$/, 'a-bar is run every step in the job: no dashes');
  console.log(`layout panel: ${bars} bars, D trace ${trace.nonBlank} px`);
  await page.screenshot({ path: path.join(OUT, 'dashboard-lstde-layout.png') });
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});

test('the Scenes page shows a val-house scene: rendered views, the labelled map and its figures', { timeout: 120_000 }, async () => {
  const url = new URL(BASE);
  if (TOKEN) url.searchParams.set('token', TOKEN);
  await page.goto(url.href);
  await page.locator('[data-testid=nav-scenes]').click();
  await page.waitForFunction(() => location.hash === '#/scenes', null, { timeout: 5_000 });
  await page.locator('[data-testid=scenes]').waitFor({ state: 'visible' });
  await page.locator('[data-testid=scene-set] option[value="val-house"]').waitFor({ state: 'attached', timeout: 10_000 });
  await page.selectOption('[data-testid=scene-set]', 'val-house');
  await page.locator('[data-testid=scene-seed]').fill('100000');
  await page.locator('[data-testid=scene-show]').click();
  await page.waitForFunction(() => location.hash === '#/scenes/house_100000', null, { timeout: 5_000 });
  assert.equal(await page.locator('.topnav a.active').getAttribute('data-nav'), 'scenes');

  // The figures, as the server counts them.
  const info = await api('/api/scenes/info?id=house_100000');
  const roomsShown = page.locator('[data-testid=scene-rooms-count]');
  await waitFor('the room count', async () => /^\d+$/.test(await roomsShown.textContent()), 60_000, { failOnJobFailure: false });
  assert.equal(Number(await roomsShown.textContent()), info.rooms.length);
  assert.ok(info.rooms.length >= 6, `a house has 6 or more rooms, got ${info.rooms.length}`);
  assert.equal(await page.locator('[data-testid=scene-triangles]').textContent(), info.triangles.toLocaleString('en'));
  assert.equal(Number(await page.locator('[data-testid=scene-lights]').textContent()), info.lights.count);
  assert.equal(Number(await page.locator('[data-testid=scene-textures]').textContent()), info.textures);
  assert.equal(await page.locator('#scene-rooms tr').count(), info.rooms.length + 1, 'a row per room under the header');
  assert.ok(await page.locator('#scene-objects tr').count() > 1, 'objects per category listed');

  // The first views and the map, rendered by the server.
  const views = page.locator('#scene-views img');
  const shown = await views.count();
  assert.equal(shown, Math.min(6, info.views));
  const loaded = (sel) => page.locator(sel).evaluate((img) => img.complete && img.naturalWidth > 0);
  for (let k = 0; k < shown; k++) {
    await waitFor(`view ${k}`, () => loaded(`[data-testid=scene-view-${k}]`), 60_000, { failOnJobFailure: false });
    assert.equal(await page.locator(`[data-testid=scene-view-${k}]`).evaluate((img) => img.naturalWidth), 256);
  }
  await waitFor('the map', () => loaded('[data-testid=scene-map]'), 60_000, { failOnJobFailure: false });
  if (info.views > shown) {
    await page.locator('[data-testid=scene-more]').click();
    assert.equal(await views.count(), info.views);
  }
  await page.screenshot({ path: path.join(OUT, 'dashboard-scenes.png') });
  await page.locator('[data-testid=scene-map]').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(OUT, 'dashboard-scenes-map.png') });

  // An id that names no scene is reported on the page.
  await page.locator('[data-testid=scene-id]').fill('nowhere.glb');
  await page.locator('[data-testid=scene-show]').click();
  await page.locator('[data-testid=scenes-error]', { hasText: "no scene 'nowhere.glb'" }).waitFor({ timeout: 10_000 });
  assert.equal(await page.locator('#scene-views img').count(), 0, 'no views of a scene that is not there');

  // The launch form offers the house sets wherever it asks for scenes.
  await page.click('#new-job');
  await page.locator('#launch-kind option[value="eval"]').waitFor({ state: 'attached' });
  await page.selectOption('#launch-kind', 'eval');
  const scenesField = page.locator('#launch-fields input[name="scenes"]');
  assert.equal(await scenesField.getAttribute('list'), 'launch-scenes');
  const offered = await page.locator('#launch-scenes option').evaluateAll((os) => os.map((o) => o.value));
  for (const set of ['val-house', 'test-house', 'train-house', 'val-house-atypical']) assert.ok(offered.includes(set), `${set} offered`);
  await page.click('#launch-cancel');
  await page.locator('[data-testid=nav-jobs]').click();
  await page.locator('[data-testid=scenes]').waitFor({ state: 'hidden', timeout: 5_000 });
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});
