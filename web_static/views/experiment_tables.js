// An experiment job's tables on its page: ours (mean [95 % interval], percent) beside the paper's.
import { $ } from './format.js';

/** An experiment job's tables: ours (mean [95 % interval], percent) beside the paper's, per cell. */
export function renderExperimentTables(jobId, result) {
  const pct = (v) => (v == null ? '—' : (100 * v).toFixed(1));
  const box = $('#experiment-tables');
  box.replaceChildren();
  $('#experiment').hidden = false;
  for (const [id, format, ext] of [['#experiment-csv', 'csv', 'csv'], ['#experiment-latex', 'latex', 'tex']]) {
    $(id).href = `/api/jobs/${jobId}/tables?format=${format}`;
    $(id).download = `experiment_${jobId}.${ext}`;
  }
  const el = (tag, text, cls) => { const e = document.createElement(tag); if (text != null) e.textContent = text; if (cls) e.className = cls; return e; };
  if (!result.tables && result.result_tables) {
    // An experiment without page tables (L-sTDE, the embodiment paper): its results page's tables
    // as data, numbers as the page prints them, the paper's columns muted.
    $('#experiment-note').textContent = `${result.experiment} · as its results page shows it`;
    for (const table of result.result_tables) box.append(...resultTable(table, el));
    return;
  }
  if (!result.tables) {
    // A job recorded before its tables were data: the results page's section as written.
    $('#experiment-note').textContent = `${result.experiment} · as its results page shows it`;
    const pre = el('pre', result.markdown || '', 'experiment-markdown mono');
    pre.dataset.testid = 'experiment-markdown';
    box.append(pre);
    return;
  }
  $('#experiment-note').textContent = `${result.experiment} · ${result.episodes} episodes${result.episodes_file ? ` from ${result.episodes_file}` : ''} · percent; ours with 95 % intervals (scenes resampled)`;
  for (const table of result.tables || []) {
    box.append(el('h3', table.title, 'experiment-title'));
    const t = el('table', null, 'episodes experiment-table');
    t.dataset.testid = 'experiment-table';
    const h1 = el('tr');
    const h2 = el('tr');
    h1.append(el('th', ''));
    h2.append(el('th', ''));
    for (const c of table.columns) {
      const th = el('th', c);
      th.colSpan = 2;
      h1.append(th);
      h2.append(el('th', 'ours', 'r'), el('th', 'paper', 'r'));
    }
    const head = el('thead');
    head.append(h1, h2);
    const body = el('tbody');
    for (const row of table.rows) {
      const tr = el('tr');
      const name = el('td', row.name);
      if (row.checkpoints) name.append(el('div', row.checkpoints, 'experiment-ckpt'));
      tr.append(name);
      for (const cell of row.cells) {
        const ours = el('td', null, 'r mono ours');
        const m = cell.ours;
        if (m && m.mean != null) {
          const a = el('a', `${pct(m.mean)} [${pct(m.low)}, ${pct(m.high)}]`);
          a.href = `#/jobs/${jobId}`;
          a.title = `job #${jobId}${row.checkpoints ? ` · ${row.checkpoints}` : ''}`;
          ours.append(a);
        } else {
          ours.textContent = '—';
        }
        tr.append(ours, el('td', pct(cell.paper), 'r mono paper'));
      }
      body.append(tr);
    }
    t.append(head, body);
    box.append(t);
  }
}

/** One results-page table (models/core/result_tables.h's data): its title and caption, then the table. */
function resultTable(table, el) {
  const title = el('h3', table.title, 'experiment-title');
  const caption = el('div', table.caption.replace(/^[\s:,.]+/, '').replace(/[`*]/g, ''), 'experiment-ckpt');
  const t = el('table', null, 'episodes experiment-table');
  t.dataset.testid = 'experiment-table';
  const head = el('tr');
  head.append(el('th', table.row_header));
  for (const c of table.columns) head.append(el('th', c.name, c.paper ? 'r paper' : 'r'));
  const thead = el('thead');
  thead.append(head);
  const body = el('tbody');
  for (const row of table.rows) {
    const tr = el('tr');
    const privileged = row.privileged && row.privileged.length ? ` [${row.privileged.join(', ')}]` : '';
    tr.append(el('td', `${row.name}${privileged}`.replace(/[`*]/g, '')));
    row.cells.forEach((cell, k) => {
      const paper = table.columns[k] && table.columns[k].paper;
      tr.append(el('td', (cell.text || '').replace(/[`*]/g, ''), `r mono ${paper ? 'paper' : 'ours'}`));
    });
    body.append(tr);
  }
  t.append(thead, body);
  return [title, caption, t];
}
