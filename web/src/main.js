// Dashboard entry: hash routes (#/jobs, #/submit, #/run/<id>, #/compare?jobs=a,b,
// #/figures/<1a|1b|2|3|4|5>?jobs=a,b),
// the token dialog and the banner. Each page module exports
// mount(view, params) -> unmount function, so its timers stop on navigation.
import { getToken, setToken } from './api.js';
import * as jobList from './joblist.js';
import * as submit from './submit.js';
import * as runPage from './runpage.js';
import * as compare from './compare.js';
import * as figures from './figures.js';

const view = document.getElementById('view');
let unmount = null;

function parseHash() {
  const h = location.hash.replace(/^#\/?/, '');
  const [path, query = ''] = h.split('?');
  const parts = path.split('/').filter(Boolean).map(decodeURIComponent);
  return { parts, params: new URLSearchParams(query) };
}

export function banner(text, isError = false) {
  const b = document.getElementById('banner');
  b.textContent = text || '';
  b.hidden = !text;
  b.classList.toggle('error', !!isError);
}

async function route() {
  if (unmount) {
    try { unmount(); } catch (e) { console.error(e); }
    unmount = null;
  }
  banner('');
  view.replaceChildren();
  const { parts, params } = parseHash();
  const page = parts[0] || 'jobs';
  for (const a of document.querySelectorAll('[data-nav]')) {
    a.classList.toggle('active', a.dataset.nav === page);
  }
  let mod = jobList;
  let args = params;
  if (page === 'submit') mod = submit;
  else if (page === 'compare') mod = compare;
  else if (page === 'figures') {
    mod = figures;
    args = { fig: parts[1] || '1a', params };
  } else if (page === 'run' && parts[1]) {
    mod = runPage;
    args = { id: parts[1], params };
  }
  unmount = mod.mount(view, args) || null;
}

document.getElementById('token-button').addEventListener('click', () => {
  const t = prompt('Bearer token for this daemon (empty: none)', getToken());
  if (t !== null) {
    setToken(t.trim());
    route();
  }
});

// "Skip to the page" (the first Tab stop): focus the page without a new route.
document.querySelector('a.skip').addEventListener('click', (ev) => {
  ev.preventDefault();
  view.focus();
});

window.addEventListener('hashchange', route);
window.addEventListener('load', route);
