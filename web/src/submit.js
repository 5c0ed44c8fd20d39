// The submit form: presets, the scene's main parameters (silo shorthand),
// one run or a sweep over W/W_D, and the validator's 400 errors shown beside
// the field each one points at (errors[].pointer).
import { post } from './api.js';
import { el, clear } from './util.js';
import { explain } from './jobs-common.js';
import { PRESETS } from './presets.js';
import { remember, unstash } from './scenes.js';

// [pointer in the scene, label, kind, unit]; kind: text | int | real
const GROUPS = [
  { title: 'Run', pointer: '', fields: [
    ['/name', 'Name', 'text', ''],
    ['/seed', 'Random seed', 'int', ''],
  ] },
  { title: 'Silo', pointer: '/silo', fields: [
    ['/silo/silo_diameter', 'Silo diameter Ds', 'real', 'm'],
    ['/silo/orifice_diameter', 'Orifice diameter D', 'real', 'm'],
    ['/silo/grain_diameter', 'Grain diameter d', 'real', 'm'],
    ['/silo/grain_count', 'Grain count (or fill height)', 'int', 'grains'],
    ['/silo/fill_height', 'Fill height (or grain count)', 'real', 'm'],
    ['/silo/overweight', 'Overweight W/W_D (0 = free)', 'real', 'W_D'],
    ['/silo/bulk_density', 'Bulk density (for W_D)', 'real', 'kg/m³'],
  ] },
  { title: 'Material (grains and walls)', pointer: '/silo/material', fields: [
    ['/silo/material/youngs_modulus', 'Young modulus Y', 'real', 'Pa'],
    ['/silo/material/poisson_ratio', 'Poisson ratio ν', 'real', ''],
    ['/silo/material/density', 'Grain density ρ', 'real', 'kg/m³'],
    ['/silo/material/restitution', 'Restitution e', 'real', ''],
    ['/silo/material/friction', 'Friction μ', 'real', ''],
  ] },
  { title: 'Stages', pointer: '/silo', fields: [
    ['/silo/settle_ke', 'Settled below KE per grain', 'real', 'J'],
    ['/silo/settle_max_time', 'Settle time limit', 'real', 's'],
    ['/silo/discharge_max_time', 'Discharge time limit', 'real', 's'],
    ['/silo/stall_time', 'Stall time (clogged)', 'real', 's'],
  ] },
  { title: 'Outputs and numerics', pointer: '/outputs', fields: [
    ['/outputs/fields/every', 'Field snapshot every', 'int', 'steps'],
    ['/outputs/fields/bin_size', 'Bin size', 'real', 'm'],
    ['/outputs/series_interval', 'Series interval', 'real', 's'],
    ['/numerics/dt', 'Time step dt', 'real', 's'],
  ] },
];

function getAt(obj, pointer) {
  return pointer.split('/').slice(1).reduce((o, k) => (o == null ? undefined : o[k]), obj);
}
function setAt(obj, pointer, value) {
  const keys = pointer.split('/').slice(1);
  let o = obj;
  keys.slice(0, -1).forEach((k) => { if (typeof o[k] !== 'object' || o[k] === null) o[k] = {}; o = o[k]; });
  o[keys[keys.length - 1]] = value;
}

export function mount(view, params = new URLSearchParams()) {
  const inputs = new Map(); // pointer -> {input, wrap, error}
  const groupErrors = new Map(); // pointer -> element
  const general = el('div', { class: 'errors', id: 'submit-errors', role: 'alert' });
  const preview = el('pre', { class: 'json', id: 'scene-preview' });
  const presetSel = el('select', { id: 'preset', onchange: () => applyPreset(presetSel.value) },
    ...PRESETS.map((p) => el('option', { value: p.id }, p.title)));
  const processSel = el('select', { id: 'process', onchange: updateProcess },
    el('option', { value: 'silo-discharge' }, 'One run (silo-discharge)'),
    el('option', { value: 'silo-sweep' }, 'Sweep over W/W_D (silo-sweep)'));
  const overweights = el('input', { id: 'overweights', type: 'text', placeholder: '0, 4, 20, 35, 114',
    oninput: updatePreview });
  const priority = el('input', { id: 'priority', type: 'number', step: '1', value: '0', oninput: updatePreview });
  // "json": the scene typed as a document (general form with walls, stages,
  // explicit grains...), for what the silo shorthand cannot say.
  const sourceSel = el('select', { id: 'scene-source', onchange: updateSource },
    el('option', { value: 'form' }, 'Form (silo shorthand)'),
    el('option', { value: 'json' }, 'Scene JSON (any scene)'));
  const sceneText = el('textarea', { id: 'scene-json', rows: '18', spellcheck: 'false',
    style: 'font-family: monospace; font-size: 12px', oninput: updatePreview });
  const jsonWrap = fieldWrap('#/inputs/scene', 'Scene document (JSON)', sceneText);
  const sweepWrap = fieldWrap('#/inputs/overweights', 'Overweights W/W_D (comma-separated)', overweights);
  const prioWrap = fieldWrap('#/inputs/priority', 'Priority (higher runs first)', priority);
  inputs.set('#/inputs/overweights', sweepWrap);
  inputs.set('#/inputs/priority', prioWrap);
  const jsonSet = el('fieldset', { id: 'scene-json-set', hidden: true }, el('legend', {}, 'Scene'), jsonWrap.wrap);
  const formSets = [];

  function fieldWrap(pointer, label, input, unit = '') {
    const error = el('span', { class: 'error', dataset: { errorFor: pointer } });
    const wrap = el('label', { class: 'field', dataset: { pointer } },
      el('span', {}, unit ? `${label} (${unit})` : label), input, error);
    return { input, wrap: wrap, error };
  }

  const form = el('form', { class: 'scene', id: 'submit-form', novalidate: true, onsubmit: onSubmit });
  form.append(el('fieldset', {}, el('legend', {}, 'Preset and process'),
    el('div', { class: 'fields' },
      el('label', { class: 'field' }, el('span', {}, 'Preset'), presetSel),
      el('label', { class: 'field' }, el('span', {}, 'Process'), processSel),
      el('label', { class: 'field' }, el('span', {}, 'Scene from'), sourceSel),
      sweepWrap.wrap, prioWrap.wrap)), jsonSet);
  for (const g of GROUPS) {
    const gerr = el('div', { class: 'error', dataset: { errorFor: g.pointer } });
    if (g.pointer && !groupErrors.has(g.pointer)) groupErrors.set(g.pointer, gerr);
    const fs = el('fieldset', { dataset: { pointer: g.pointer } }, el('legend', {}, g.title), gerr);
    const grid = el('div', { class: 'fields' });
    for (const [pointer, label, kind, unit] of g.fields) {
      const input = el('input', {
        name: pointer, type: kind === 'text' ? 'text' : 'text', inputmode: kind === 'text' ? 'text' : 'decimal',
        oninput: updatePreview, 'aria-label': label,
      });
      input.dataset.kind = kind;
      const f = fieldWrap(pointer, label, input, unit);
      inputs.set(pointer, f);
      grid.append(f.wrap);
    }
    fs.append(grid);
    formSets.push(fs);
    form.append(fs);
  }
  const submitBtn = el('button', { type: 'submit', id: 'submit-button' }, 'Submit');
  form.append(el('div', { class: 'controls' }, submitBtn,
    el('span', { class: 'muted' }, 'Empty fields take the scene format\'s defaults.')));

  view.append(el('h2', {}, 'Submit a silo discharge'), general, form,
    el('details', {}, el('summary', {}, 'Request body'), preview));

  let extra = {}; // preset parts the form does not show (kept as they are)
  function applyPreset(id) {
    const p = PRESETS.find((x) => x.id === id) || PRESETS[0];
    extra = JSON.parse(JSON.stringify(p.scene));
    for (const [pointer, f] of inputs) {
      if (pointer.startsWith('#')) continue;
      const v = getAt(p.scene, pointer);
      f.input.value = v === undefined ? '' : String(v);
    }
    processSel.value = p.process;
    sceneText.value = '';
    if (sourceSel.value === 'json') sceneText.value = JSON.stringify(buildFormScene(), null, 2);
    overweights.value = (p.overweights || []).join(', ');
    updateProcess();
  }
  function updateSource() {
    const json = sourceSel.value === 'json';
    if (json && !sceneText.value.trim()) sceneText.value = JSON.stringify(buildFormScene(), null, 2);
    jsonSet.hidden = !json;
    formSets.forEach((fs) => { fs.hidden = json; });
    updatePreview();
  }
  function updateProcess() {
    sweepWrap.wrap.hidden = processSel.value !== 'silo-sweep';
    updatePreview();
  }

  // The scene from the form; a value that is not a number is sent as typed,
  // so the daemon's validator (the one authority) names the field.
  function buildScene() {
    if (sourceSel.value !== 'json') return buildFormScene();
    try {
      return JSON.parse(sceneText.value);
    } catch (e) {
      throw new Error(`the scene is not valid JSON: ${e.message}`);
    }
  }
  function buildFormScene() {
    const scene = JSON.parse(JSON.stringify(extra));
    for (const [pointer] of inputs) {
      if (pointer.startsWith('#')) continue;
      const keys = pointer.split('/').slice(1);
      let o = scene;
      for (const k of keys.slice(0, -1)) o = o && o[k];
      if (o && typeof o === 'object') delete o[keys[keys.length - 1]];
    }
    for (const [pointer, f] of inputs) {
      if (pointer.startsWith('#')) continue;
      const raw = f.input.value.trim();
      if (raw === '') continue;
      const kind = f.input.dataset.kind;
      const n = Number(raw);
      setAt(scene, pointer, kind !== 'text' && raw !== '' && Number.isFinite(n) ? n : raw);
    }
    if (processSel.value === 'silo-sweep' && scene.silo) delete scene.silo.overweight;
    for (const k of ['material']) {
      if (scene.silo && scene.silo[k] && !Object.keys(scene.silo[k]).length) delete scene.silo[k];
    }
    return scene;
  }
  function buildBody() {
    const inputsDoc = { scene: buildScene() };
    const pr = priority.value.trim();
    if (pr !== '') inputsDoc.priority = Number.isFinite(Number(pr)) ? Number(pr) : pr;
    if (processSel.value === 'silo-sweep') {
      inputsDoc.overweights = overweights.value.split(/[\s,;]+/).filter(Boolean)
        .map((s) => (Number.isFinite(Number(s)) ? Number(s) : s));
    }
    return { inputs: inputsDoc };
  }
  function updatePreview() {
    try {
      preview.textContent = JSON.stringify(buildBody(), null, 2);
    } catch (e) {
      preview.textContent = e.message;
    }
  }

  function clearErrors() {
    clear(general);
    for (const f of [...inputs.values(), jsonWrap]) { f.wrap.classList.remove('invalid'); f.error.textContent = ''; }
    for (const g of groupErrors.values()) g.textContent = '';
  }
  // Shows one error beside its field: the exact pointer, else the closest
  // enclosing group, else in the box at the top.
  function showError(pointer, detail) {
    const p = String(pointer || '');
    const scenePtr = p.startsWith('#/inputs/scene') ? p.slice('#/inputs/scene'.length) : null;
    if (scenePtr !== null && sourceSel.value === 'json') {
      jsonWrap.wrap.classList.add('invalid');
      jsonWrap.error.textContent += `${jsonWrap.error.textContent ? '; ' : ''}${scenePtr || '/'}: ${detail}`;
      return true;
    }
    let f = inputs.get(p) || (scenePtr !== null ? inputs.get(scenePtr) : null);
    if (!f && p.startsWith('#/inputs/overweights')) f = inputs.get('#/inputs/overweights');
    if (f) {
      f.wrap.classList.add('invalid');
      f.error.textContent = detail;
      f.input.focus();
      return true;
    }
    if (scenePtr !== null) {
      let best = '';
      for (const gp of groupErrors.keys()) if (scenePtr.startsWith(gp) && gp.length > best.length) best = gp;
      if (best) {
        groupErrors.get(best).textContent = `${scenePtr}: ${detail}`;
        return true;
      }
    }
    return false;
  }

  async function onSubmit(ev) {
    ev.preventDefault();
    clearErrors();
    let body;
    try {
      body = buildBody();
    } catch (e) {
      showError('#/inputs/scene', e.message);
      general.append(el('div', {}, e.message));
      return;
    }
    submitBtn.disabled = true;
    try {
      const doc = await post(`/processes/${processSel.value}/execution`, body);
      remember(doc.jobID, processSel.value, body);
      location.hash = `#/run/${encodeURIComponent(doc.jobID)}`;
    } catch (e) {
      const errors = e.errors || [];
      general.append(el('strong', {}, e.status ? `${e.status} ${e.problem.title || ''}` : 'Error'),
        el('div', {}, e.problem && e.problem.detail ? e.problem.detail : explain(e)));
      for (const err of errors) {
        const placed = showError(err.pointer, err.detail);
        general.append(el('div', { class: 'error-item', dataset: { pointer: err.pointer || '' } },
          `${err.pointer || ''}: ${err.detail || ''}${placed ? '' : ' (not a form field)'}`));
      }
    } finally {
      submitBtn.disabled = false;
    }
  }

  applyPreset(PRESETS[0].id);
  // "Edit and resubmit" from a run page: its scene in the JSON box.
  const from = params.get('from');
  const entry = from ? unstash() : null;
  if (entry && entry.inputs && entry.inputs.scene) {
    sourceSel.value = 'json';
    processSel.value = entry.processID === 'silo-sweep' ? 'silo-sweep' : 'silo-discharge';
    overweights.value = (entry.inputs.overweights || []).join(', ');
    priority.value = entry.inputs.priority !== undefined ? String(entry.inputs.priority) : '0';
    updateSource();
    sceneText.value = JSON.stringify(entry.inputs.scene, null, 2);
    updateProcess();
    general.before(el('p', { class: 'note', id: 'resubmit-note' },
      `The scene of run ${entry.from || from}, to edit and submit as a new run.`));
  } else if (from) {
    general.before(el('p', { class: 'note' }, `The scene of run ${from} is not known here; start from a preset.`));
  }
  return () => {};
}
