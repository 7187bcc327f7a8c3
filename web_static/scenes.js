// The Scenes page (#/scenes/{id}): pick a scene set and a seed, or type a generated id or a file
// under DATA/scenes, and see the scene as the server renders it: a few views (one per room), the
// top-down map with its rooms named, and its figures (GET /api/scenes, /api/scenes/info, /view, /map).
import { api, sceneViewUrl, sceneMapUrl } from './api.js';

const $ = (sel, root = document) => root.querySelector(sel);
// The first views load with the page, the rest of a large house on request: the server renders
// them one after another on the thread that also answers every other request.
const FIRST_VIEWS = 6;
const VIEW_SIZE = 256;

const el = (tag, attrs = {}, text = '') => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== '') e.textContent = text;
  return e;
};

/** The id a set's template gives for one seed ("house_{seed}_atypical" → "house_100000_atypical"). */
export const sceneIdOf = (set, seed) => set.id_template.replace('{seed}', String(seed));

export class ScenesPage {
  constructor(root, onPick) {
    this.root = root;
    this.onPick = onPick;  // called with the id the form asks for; the router opens it
    this.catalogue = null;
    this.request = 0;      // answers of an older pick are dropped
    this.setSelect = $('#scene-set', root);
    this.seedInput = $('#scene-seed', root);
    this.idInput = $('#scene-id', root);
    this.setSelect.addEventListener('change', () => { this.fillSeed(); this.idInput.value = ''; });
    this.seedInput.addEventListener('input', () => { this.idInput.value = ''; });
    $('#scene-pick', root).addEventListener('submit', (ev) => { ev.preventDefault(); this.pick(); });
    $('#scene-more', root).addEventListener('click', () => this.renderViews(this.info, Infinity));
  }

  async loadCatalogue() {
    if (this.catalogue) return this.catalogue;
    const catalogue = await api.scenes();
    this.setSelect.replaceChildren(...catalogue.sets.map((s) =>
      el('option', { value: s.name }, `${s.name} (${s.count} ${s.house ? 'houses' : 'apartments'})`)));
    $('#scene-files', this.root).replaceChildren(...catalogue.files.map((f) => el('option', { value: f })));
    $('#scene-files-note', this.root).textContent = catalogue.files.length
      ? `${catalogue.files.length}${catalogue.files_truncated ? '+' : ''} scene files under DATA/scenes` : 'no scene files under DATA/scenes';
    this.catalogue = catalogue;
    this.fillSeed();
    return catalogue;
  }

  set() { return this.catalogue?.sets.find((s) => s.name === this.setSelect.value); }

  fillSeed() {
    const set = this.set();
    if (!set) return;
    this.seedInput.min = String(set.first_seed);
    this.seedInput.max = String(set.first_seed + set.count - 1);
    this.seedInput.value = String(set.first_seed);
    this.seedInput.title = `seeds ${set.first_seed}…${set.first_seed + set.count - 1}`;
  }

  pick() {
    const typed = this.idInput.value.trim();
    const set = this.set();
    const seed = Number(this.seedInput.value);
    if (!typed && (!set || !Number.isInteger(seed) || seed < 0)) {
      this.showError('pick a set and a whole seed, or type a scene id or file');
      return;
    }
    this.onPick(typed || sceneIdOf(set, seed));
  }

  /** Shows the page; with an id, that scene (the form follows it when a set holds it). */
  async open(id) {
    this.root.hidden = false;
    this.showError('');
    try {
      await this.loadCatalogue();
    } catch (e) {
      this.showError(`could not list the scenes: ${e.message}`);
      return;
    }
    if (id) await this.show(id);
  }

  close() {
    this.request++;
    this.root.hidden = true;
  }

  syncForm(id) {
    const m = id.match(/^(apt|house)_(\d+)(_atypical)?$/);
    const set = m && this.catalogue.sets.find((s) => sceneIdOf(s, m[2]) === id &&
      Number(m[2]) >= s.first_seed && Number(m[2]) < s.first_seed + s.count);
    if (set) {
      this.setSelect.value = set.name;
      this.fillSeed();
      this.seedInput.value = m[2];
      this.idInput.value = '';
    } else {
      this.idInput.value = id;
    }
  }

  async show(id) {
    const request = ++this.request;
    this.syncForm(id);
    $('#scenes-title', this.root).textContent = `Scene ${id}`;
    this.root.dataset.loaded = '';
    let info;
    try {
      info = await api.sceneInfo(id);
    } catch (e) {
      if (request !== this.request) return;
      this.clear();
      this.showError(e.message);
      return;
    }
    if (request !== this.request) return;
    this.info = { ...info, id };
    this.renderFigures(info);
    this.renderViews(this.info, FIRST_VIEWS);
    $('#scene-map', this.root).src = sceneMapUrl(id);
    this.root.dataset.loaded = id;
  }

  clear() {
    this.info = null;
    for (const k of this.root.querySelectorAll('.kpi-value[data-figure]')) k.textContent = '—';
    for (const k of this.root.querySelectorAll('.kpi-note[data-figure]')) k.textContent = '';
    $('#scene-views', this.root).replaceChildren();
    $('#scene-more', this.root).hidden = true;
    $('#scene-map', this.root).removeAttribute('src');
    $('#scene-objects', this.root).replaceChildren();
    $('#scene-rooms', this.root).replaceChildren();
  }

  showError(message) {
    const e = $('#scenes-error', this.root);
    e.hidden = !message;
    e.textContent = message || '';
  }

  renderFigures(info) {
    const objects = Object.entries(info.objects_per_category || {}).sort((a, b) => b[1] - a[1]);
    const figures = {
      rooms: info.rooms.length,
      objects: objects.reduce((n, [, c]) => n + c, 0),
      triangles: info.triangles.toLocaleString('en'),
      lights: info.lights.count,
      windows: info.lights.count ? `${info.lights.windows} windows` : 'none: the fixed light',
      textures: info.textures,
      texture_bytes: info.textures ? `${(info.texture_bytes / 1048576).toFixed(1)} MiB` : 'flat colours',
    };
    for (const [k, v] of Object.entries(figures)) $(`[data-figure="${k}"]`, this.root).textContent = String(v);
    const row = (cells) => { const tr = el('tr'); for (const c of cells) tr.append(el('td', {}, String(c))); return tr; };
    const head = (cells) => { const tr = el('tr'); for (const c of cells) tr.append(el('th', {}, c)); return tr; };
    $('#scene-objects', this.root).replaceChildren(head(['category', 'objects']), ...objects.map(([c, n]) => row([c, n])));
    const size = (r) => `${(r.max_xz[0] - r.min_xz[0]).toFixed(1)} × ${(r.max_xz[1] - r.min_xz[1]).toFixed(1)} m`;
    $('#scene-rooms', this.root).replaceChildren(head(['room', 'kind', 'size']),
      ...info.rooms.map((r) => row([r.name, r.kind.replace(/_/g, ' '), size(r)])));
    $('#scene-warnings', this.root).textContent = (info.warnings || []).join('\n');
  }

  renderViews(info, limit) {
    if (!info) return;
    const shown = Math.min(info.views, limit);
    const figures = [];
    for (let k = 0; k < shown; k++) {
      const img = el('img', { src: sceneViewUrl(info.id, k, VIEW_SIZE, VIEW_SIZE), width: VIEW_SIZE, height: VIEW_SIZE,
        alt: `view ${k} of ${info.id}`, 'data-testid': `scene-view-${k}` });
      const figure = el('figure');
      figure.append(img, el('figcaption', {}, info.rooms[k]?.name || 'the whole scene'));
      figures.push(figure);
    }
    $('#scene-views', this.root).replaceChildren(...figures);
    $('#scene-views-note', this.root).textContent = `${shown} of ${info.views}, from near each room's centre at 1.2 m`;
    const more = $('#scene-more', this.root);
    more.hidden = shown >= info.views;
    more.textContent = `Show all ${info.views}`;
  }
}
