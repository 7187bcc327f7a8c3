// The launch form, built from GET /api/job-kinds: one input per FIELD of the chosen kind, defaults
// filled in. enum -> select, boolean -> checkbox, integer/number -> number input with min/max,
// list -> comma-separated text, string -> text. Errors (ours or the server's 400 with `field`) are shown next to the field.
// Fields that name a checkpoint offer the ones training jobs registered (GET /api/checkpoints);
// fields that name scenes (scenes, dataset_scenes, prior_scenes, ...) offer the scene sets and the
// scene files under DATA/scenes (GET /api/scenes), while still taking any text (e.g. "val-house:5").
import { api, ApiError } from './api.js';

const el = (tag, attrs = {}, ...children) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v === true ? '' : v);
  }
  e.append(...children);
  return e;
};

const CHECKPOINT_FIELDS = new Set(['checkpoint', 'resume', 'segmenter']);
const CHECKPOINT_LIST = 'launch-checkpoints';
// The checkpoint field of a kind with an agent offers that agent's checkpoints only.
const AGENT_CHECKPOINT_LIST = 'launch-agent-checkpoints';
const SCENE_FIELD = /(^|_)scenes$/;
const SCENE_LIST = 'launch-scenes';

export class LaunchForm {
  /** dialog: the <dialog>; onLaunched(job) is called after a 201. */
  constructor(dialog, onLaunched) {
    this.dialog = dialog;
    this.form = dialog.querySelector('form#launch-form');
    this.kindSelect = this.form.querySelector('#launch-kind');
    this.kindDesc = this.form.querySelector('#launch-kind-desc');
    this.fieldsBox = this.form.querySelector('#launch-fields');
    this.formError = this.form.querySelector('#launch-error');
    this.submit = this.form.querySelector('button[type=submit]');
    this.onLaunched = onLaunched;
    this.kinds = [];
    this.checkpoints = [];
    this.scenes = { sets: [], files: [] };
    this.kindSelect.addEventListener('change', () => this.renderFields());
    this.form.addEventListener('submit', (ev) => { ev.preventDefault(); this.send(); });
    this.form.querySelector('#launch-cancel').addEventListener('click', () => this.dialog.close());
    this.form.querySelector('#launch-reset').addEventListener('click', () => this.renderFields());
  }

  async open() {
    this.formError.textContent = '';
    this.dialog.showModal();
    try {
      const answer = await api.jobKinds();
      this.kinds = answer.kinds || [];
      this.executor = answer.executor || 'local';
    } catch (e) {
      this.formError.textContent = `Could not load job kinds: ${e.message}`;
      return;
    }
    try {
      this.checkpoints = (await api.checkpoints()).checkpoints || [];
    } catch {
      this.checkpoints = [];  // the fields stay plain text inputs
    }
    try {
      this.scenes = await api.scenes();
    } catch {
      this.scenes = { sets: [], files: [] };
    }
    const current = this.kindSelect.value;
    this.kindSelect.replaceChildren(...this.kinds.map((k) => el('option', { value: k.name, text: k.name })));
    if (this.kinds.some((k) => k.name === current)) this.kindSelect.value = current;
    this.renderFields();
    this.kindSelect.focus();
  }

  kind() { return this.kinds.find((k) => k.name === this.kindSelect.value); }

  /** The kind's fields that mean something here: a Slurm placement field only under the Slurm executor. */
  fields() { return (this.kind()?.fields || []).filter((f) => !f.executor || f.executor === this.executor); }

  renderFields() {
    const kind = this.kind();
    this.formError.textContent = '';
    this.kindDesc.textContent = kind?.description || '';
    const list = el('datalist', { id: CHECKPOINT_LIST }, ...this.checkpointOptions(this.checkpoints));
    const agentList = el('datalist', { id: AGENT_CHECKPOINT_LIST });
    const scenes = el('datalist', { id: SCENE_LIST },
      ...(this.scenes.sets || []).map((s) => el('option', { value: s.name, label: `${s.count} ${s.house ? 'houses' : 'apartments'}${s.atypical ? ', atypical' : ''}` })),
      ...(this.scenes.files || []).map((f) => el('option', { value: f, label: 'file under DATA/scenes' })));
    this.fieldsBox.replaceChildren(...this.fields().map((f) => this.fieldRow(f)), list, agentList, scenes);
    const checkpoint = this.fieldsBox.querySelector('input[data-field="checkpoint"]');
    if (checkpoint) this.fillCamera(checkpoint.value);
    for (const f of this.fields())
      if (f.shown_when) {
        const control = this.input(f.shown_when.field);
        control?.addEventListener('change', () => this.showRelevant());
      }
    this.showRelevant();
  }

  input(name) { return this.fieldsBox.querySelector(`[data-field="${CSS.escape(name)}"]:is(input, select)`); }

  checkpointOptions(rows) {
    return rows.map((c) => el('option', { value: c.path, label: `${c.kind} · ${c.job_id == null ? (c.role || 'reference') : `job ${c.job_id}`} · step ${c.step}` }));
  }

  /** The checkpoint field beside an agent lists the checkpoints of that agent's model (a learned
   *  agent's name is its model's), reference files first as the server sends them. */
  fillAgentCheckpoints() {
    const agent = this.input('agent')?.value;
    const list = this.fieldsBox.querySelector(`datalist#${AGENT_CHECKPOINT_LIST}`);
    if (!list || !agent) return;
    list.replaceChildren(...this.checkpointOptions(this.checkpoints.filter((c) => c.kind === agent || c.method === agent)));
  }

  /** A field that matters only with some value of another (an agent's own options) shows only then. */
  showRelevant() {
    this.fillAgentCheckpoints();
    for (const f of this.fields()) {
      if (!f.shown_when) continue;
      const row = this.fieldsBox.querySelector(`.field[data-field="${CSS.escape(f.name)}"]`);
      const value = this.input(f.shown_when.field)?.value;
      if (row) row.hidden = !f.shown_when.values.includes(value);
    }
  }

  fieldRow(f) {
    const id = `f-${f.name}`;
    let input;
    if (f.type === 'enum') {
      input = el('select', { id, name: f.name },
        ...(f.choices || []).map((c) => el('option', { value: c, text: c })));
      if (f.default != null) input.value = String(f.default);
    } else if (f.type === 'boolean') {
      input = el('input', { id, name: f.name, type: 'checkbox' });
      input.checked = !!f.default;
    } else if (f.type === 'integer' || f.type === 'number') {
      input = el('input', {
        id, name: f.name, type: 'number', inputmode: f.type === 'integer' ? 'numeric' : 'decimal',
        step: f.type === 'integer' ? '1' : 'any', min: f.min, max: f.max,
      });
      if (f.default != null) input.value = String(f.default);
    } else if (f.type === 'list') {
      input = el('input', { id, name: f.name, type: 'text', spellcheck: 'false', autocomplete: 'off',
        placeholder: `${f.items} values, comma-separated` });
      if (Array.isArray(f.default)) input.value = f.default.join(', ');
    } else {
      input = el('input', { id, name: f.name, type: 'text', spellcheck: 'false', autocomplete: 'off',
        list: f.name === 'checkpoint' && this.kind()?.fields.some((k) => k.name === 'agent') ? AGENT_CHECKPOINT_LIST
          : CHECKPOINT_FIELDS.has(f.name) ? CHECKPOINT_LIST : SCENE_FIELD.test(f.name) ? SCENE_LIST : undefined });
      if (f.default != null) input.value = String(f.default);
    }
    input.dataset.field = f.name;
    input.dataset.type = f.type;
    input.addEventListener('input', () => this.setFieldError(f.name, ''));
    if (f.name === 'checkpoint') input.addEventListener('change', () => this.fillCamera(input.value));
    const range = (f.min != null || f.max != null) ? ` [${f.min ?? '−∞'}, ${f.max ?? '∞'}]` : '';
    const label = el('label', { for: id, class: 'field-name' }, f.name,
      range ? el('span', { class: 'field-range', text: range }) : '');
    const row = el('div', { class: `field field-${f.type}`, 'data-field': f.name },
      label, input,
      el('div', { class: 'field-hint', text: f.description || '' }),
      el('div', { class: 'field-error', id: `err-${f.name}`, role: 'alert', 'data-testid': `error-${f.name}` }));
    return row;
  }

  /** A checkpoint trained with a camera of its own sets the form's width and height to it. */
  fillCamera(path) {
    // Reference checkpoints are listed with absolute paths; the field may name one relative to the server.
    const camera = this.checkpoints.find((c) => c.path === path || c.path.endsWith(`/${path}`))?.camera;
    if (!camera) return;
    for (const name of ['width', 'height']) {
      const input = this.fieldsBox.querySelector(`input[data-field="${name}"]`);
      if (input && camera[name] != null) input.value = String(camera[name]);
    }
  }

  setFieldError(name, message) {
    const row = this.fieldsBox.querySelector(`.field[data-field="${CSS.escape(name)}"]`);
    if (!row) return false;
    row.classList.toggle('invalid', !!message);
    row.querySelector('.field-error').textContent = message;
    return true;
  }

  /** Reads the inputs into a config object; returns {config, errors: {name: message}}. */
  collect() {
    const config = {};
    const errors = {};
    for (const f of this.kind()?.fields || []) {
      const input = this.input(f.name);
      if (!input || input.closest('.field')?.hidden) continue;  // a hidden field takes its default
      if (f.type === 'boolean') { config[f.name] = input.checked; continue; }
      const raw = input.value.trim();
      if (f.type === 'list') {
        const items = raw === '' ? [] : raw.split(',').map((x) => x.trim()).filter((x) => x !== '');
        const numeric = f.items === 'integer' || f.items === 'number';
        const values = numeric ? items.map(Number) : items;
        if (numeric && values.some((v) => !Number.isFinite(v) || (f.items === 'integer' && !Number.isInteger(v)))) {
          errors[f.name] = `must be ${f.items === 'integer' ? 'integers' : 'numbers'}, comma-separated`;
        } else {
          config[f.name] = values;
        }
        continue;
      }
      if (f.type === 'integer' || f.type === 'number') {
        if (raw === '') continue; // the server fills in the default
        const v = Number(raw);
        if (!Number.isFinite(v) || (f.type === 'integer' && !Number.isInteger(v))) {
          errors[f.name] = `must be ${f.type === 'integer' ? 'an integer' : 'a number'}`;
        } else if ((f.min != null && v < f.min) || (f.max != null && v > f.max)) {
          errors[f.name] = `must be in [${f.min ?? '−∞'}, ${f.max ?? '∞'}]`;
        } else {
          config[f.name] = v;
        }
        continue;
      }
      config[f.name] = raw;
    }
    return { config, errors };
  }

  async send() {
    const kind = this.kind();
    if (!kind) return;
    this.formError.textContent = '';
    for (const f of kind.fields) this.setFieldError(f.name, '');
    const { config, errors } = this.collect();
    if (Object.keys(errors).length) {
      for (const [name, msg] of Object.entries(errors)) this.setFieldError(name, msg);
      this.fieldsBox.querySelector('.field.invalid :is(input, select)')?.focus();
      return;
    }
    this.submit.disabled = true;
    try {
      const job = await api.createJob(kind.name, config);
      this.dialog.close();
      this.onLaunched(job);
    } catch (e) {
      if (e instanceof ApiError && e.field) {
        const name = e.field.replace(/^config\./, '');
        if (name === 'kind') {
          this.formError.textContent = e.message;
        } else if (!this.setFieldError(name, e.message)) {
          this.formError.textContent = e.message;
        } else {
          this.fieldsBox.querySelector(`[data-field="${CSS.escape(name)}"]:is(input, select)`)?.focus();
        }
      } else if (e instanceof ApiError && e.status === 401) {
        this.formError.textContent = `${e.message}: open the dashboard with ?token=YOUR_TOKEN in its URL`;
      } else {
        this.formError.textContent = e.message;
      }
    } finally {
      this.submit.disabled = false;
    }
  }
}
