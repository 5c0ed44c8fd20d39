// The daemon's REST API as the pages use it: bearer token, problem+json
// errors as exceptions, conditional GETs for cheap polling.

const TOKEN_KEY = 'granary.token';

export function getToken() {
  return localStorage.getItem(TOKEN_KEY) || '';
}
export function setToken(token) {
  if (token) localStorage.setItem(TOKEN_KEY, token);
  else localStorage.removeItem(TOKEN_KEY);
}

// An HTTP error with the RFC 9457 problem document (or a synthetic one).
export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
  get errors() {
    return Array.isArray(this.problem.errors) ? this.problem.errors : [];
  }
  get type() {
    return this.problem.type || '';
  }
}

function headers(extra = {}) {
  const h = { Accept: 'application/json', ...extra };
  const token = getToken();
  if (token) h.Authorization = `Bearer ${token}`;
  return h;
}

async function problemOf(res) {
  const text = await res.text();
  try {
    const doc = JSON.parse(text);
    if (doc && typeof doc === 'object') return doc;
  } catch (e) {
    // not JSON: fall through
  }
  return { status: res.status, title: res.statusText, detail: text.slice(0, 300) };
}

// The daemon did not answer at all (stopped, restarting, network down): an
// ApiError of status 0 with a message a person can act on, instead of the
// browser's bare "Failed to fetch".
export const UNREACHABLE = 'The daemon is not answering (stopped or restarting?); retrying…';
async function send(path, opts) {
  try {
    return await fetch(path, opts);
  } catch (e) {
    if (e && e.name === 'AbortError') throw e;
    throw new ApiError(0, { title: 'daemon unreachable', detail: UNREACHABLE, unreachable: true });
  }
}

export async function request(method, path, body) {
  const opts = { method, headers: headers(body ? { 'Content-Type': 'application/json' } : {}) };
  if (body !== undefined) opts.body = JSON.stringify(body);
  const res = await send(path, opts);
  if (!res.ok) throw new ApiError(res.status, await problemOf(res));
  if (res.status === 204) return null;
  return res.json();
}

export const get = (path) => request('GET', path);
export const post = (path, body) => request('POST', path, body);
export const del = (path) => request('DELETE', path);

// GET with If-None-Match: returns {changed, doc}; doc is the cached one on 304
// (callers treat it as read-only). The cache keeps the latest paths only.
const etags = new Map();
const ETAG_PATHS = 400;
export async function poll(path) {
  const cached = etags.get(path);
  const h = headers(cached ? { 'If-None-Match': cached.etag } : {});
  const res = await send(path, { headers: h, cache: 'no-store' });
  if (res.status === 304 && cached) return { changed: false, doc: cached.doc };
  if (!res.ok) throw new ApiError(res.status, await problemOf(res));
  const doc = await res.json();
  const etag = res.headers.get('ETag');
  etags.delete(path);
  if (etag) etags.set(path, { etag, doc });
  if (etags.size > ETAG_PATHS) etags.delete(etags.keys().next().value);
  return { changed: true, doc };
}

// A result sub-resource: /jobs/{id}/results/{name}?params
export function resultPath(jobId, name, params = {}) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params)) {
    if (v !== undefined && v !== null && v !== '') q.set(k, String(v));
  }
  const qs = q.toString();
  return `/jobs/${encodeURIComponent(jobId)}/results/${name}${qs ? `?${qs}` : ''}`;
}

export function result(jobId, name, params) {
  return get(resultPath(jobId, name, params));
}

// A result view through poll(): {changed, doc}, 304 while the file (or, for a
// running job, the view) is unchanged.
export function pollResult(jobId, name, params) {
  return poll(resultPath(jobId, name, params));
}

// The file's bytes with the token, saved under `filename`: only when a token
// is set (a plain link cannot send it); otherwise the page uses a plain link
// and the daemon's Content-Disposition names the file.
export async function downloadBlob(path, filename) {
  const res = await send(path, { headers: headers({ Accept: '*/*' }) });
  if (!res.ok) throw new ApiError(res.status, await problemOf(res));
  const url = URL.createObjectURL(await res.blob());
  const a = document.createElement('a');
  a.href = url;
  a.download = filename;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

// Walks /jobs paging links up to `max` jobs.
export async function listJobs(params = {}, max = 200) {
  const q = new URLSearchParams({ limit: '50', ...params });
  let path = `/jobs?${q}`;
  const jobs = [];
  let matched = null;
  while (path && jobs.length < max) {
    const doc = await get(path);
    jobs.push(...(doc.jobs || []));
    if (matched === null && Number.isFinite(doc.numberMatched)) matched = doc.numberMatched;
    const next = (doc.links || []).find((l) => l.rel === 'next');
    path = next ? next.href : null;
  }
  return { jobs, numberMatched: matched ?? jobs.length };
}
