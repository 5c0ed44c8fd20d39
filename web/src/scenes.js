// The scene a job ran: from the daemon when it says (statusInfo `inputs` or
// `granary.scene`, or GET /jobs/{id}/inputs), else from this browser's record
// of what it submitted (local storage, keyed by job id; a sweep's children
// inherit their parent's). Used to show a run's scene and to edit and resubmit it.
import { get, ApiError } from './api.js';

const KEY = 'granary.submitted';
const MAX = 300;

function table() {
  try {
    const t = JSON.parse(localStorage.getItem(KEY) || '{}');
    return t && typeof t === 'object' ? t : {};
  } catch (e) {
    return {};
  }
}

// Remembers the request body of a job submitted from this browser.
export function remember(jobID, processID, body) {
  const t = table();
  t[jobID] = { processID, inputs: body.inputs, at: Date.now() };
  const ids = Object.keys(t).sort((a, b) => t[b].at - t[a].at);
  for (const id of ids.slice(MAX)) delete t[id];
  try { localStorage.setItem(KEY, JSON.stringify(t)); } catch (e) { /* full: not essential */ }
}

function fromStatus(job) {
  if (!job) return null;
  if (job.inputs && typeof job.inputs === 'object' && job.inputs.scene) return job.inputs;
  const g = job.granary || {};
  if (g.scene && typeof g.scene === 'object') return { scene: g.scene };
  return null;
}

const inputsKnown = { value: true };
// {inputs, processID, source} or null. source: 'daemon' | 'browser'.
export async function inputsOf(job) {
  const direct = fromStatus(job);
  if (direct) return { inputs: direct, processID: job.processID, source: 'daemon' };
  if (inputsKnown.value) {
    try {
      const doc = await get(`/jobs/${encodeURIComponent(job.jobID)}/inputs`);
      const inputs = doc && (doc.inputs || doc);
      if (inputs && inputs.scene) return { inputs, processID: job.processID, source: 'daemon' };
    } catch (e) {
      // a daemon without the route answers 404 not-found: stop asking it
      if (e instanceof ApiError && e.status === 404 && e.type.indexOf('no-such-job') < 0) inputsKnown.value = false;
    }
  }
  const t = table();
  const own = t[job.jobID];
  if (own) return { inputs: own.inputs, processID: own.processID, source: 'browser' };
  const parent = job.granary && job.granary.parent;
  if (parent && t[parent]) {
    // a child: the parent's scene with this child's overweight
    const inputs = JSON.parse(JSON.stringify(t[parent].inputs));
    const w = job.granary.overweight;
    if (inputs.scene && inputs.scene.silo && Number.isFinite(w)) inputs.scene.silo.overweight = w;
    delete inputs.overweights;
    return { inputs, processID: 'silo-discharge', source: 'browser', fromParent: parent };
  }
  return null;
}

// The scene's name without a request: from the statusInfo or this browser's record.
export function sceneNameOf(job) {
  if (!job) return '';
  const g = job.granary || {};
  if (typeof g.scene_name === 'string' && g.scene_name) return g.scene_name;
  const direct = fromStatus(job);
  if (direct && direct.scene && direct.scene.name) return String(direct.scene.name);
  const t = table();
  const own = t[job.jobID] || (g.parent ? t[g.parent] : null);
  return own && own.inputs && own.inputs.scene && own.inputs.scene.name ? String(own.inputs.scene.name) : '';
}

// A job to resubmit, read by the Submit page (#/submit?from=<id>).
export function stash(entry) {
  sessionStorage.setItem('granary.resubmit', JSON.stringify(entry));
}
export function unstash() {
  const s = sessionStorage.getItem('granary.resubmit');
  sessionStorage.removeItem('granary.resubmit');
  try { return s ? JSON.parse(s) : null; } catch (e) { return null; }
}
