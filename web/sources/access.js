// Who may do what (README "Security"): the operator token a deployment may ask for, read once from
// the page's ?token= and removed from the address bar (so it is not bookmarked, shared or sent as a
// Referer), kept in this module's memory only, and sent as `Authorization: Bearer` where the server
// asks for it (opening a session, a still). A session's own token lives on its LiveSampleSource.
let operatorToken = null;

export function takeOperatorToken(loc = location, hist = history) {
  const url = new URL(loc.href);
  if (!url.searchParams.has('token')) return;
  operatorToken = url.searchParams.get('token') || null;
  url.searchParams.delete('token');
  hist.replaceState(hist.state, '', url.pathname + url.search + url.hash);
}

export function bearer(token) {
  return token ? { Authorization: `Bearer ${token}` } : {};
}

export const operatorHeaders = () => bearer(operatorToken);

// What the server said, in words: its detail, or a validation error's fields and messages (a 422
// lists them: "scale: Input should be less than or equal to 16"), never its raw JSON.
export function detailInWords(detail) {
  if (typeof detail === 'string') return detail;
  if (Array.isArray(detail)) {
    return detail.map((e) => {
      const where = (e.loc || []).filter((p) => p !== 'body').join('.');
      return where ? `${where}: ${e.msg}` : String(e.msg ?? '');
    }).join('; ');
  }
  return JSON.stringify(detail);
}

// The error for a refused request: the operator token named when that is what is missing or wrong.
// It carries the HTTP status and, where the server gave one, its Retry-After in seconds.
export async function refusal(response, what) {
  let detail = await response.text();
  try {
    detail = JSON.parse(detail).detail ?? detail;
  } catch { /* not JSON: the text as it came */ }
  detail = detailInWords(detail);
  let error;
  if (response.status === 401) error = new Error(`${what} refused: this server needs its access token (open the page with ?token=…)`);
  else if (response.status === 403) error = new Error(`${what} refused: wrong access token`);
  else error = new Error(`${what} refused (HTTP ${response.status}): ${detail.slice(0, 300)}`);
  const retryAfter = Number(response.headers.get('Retry-After'));
  return Object.assign(error, { status: response.status, detail, retryAfter: Number.isFinite(retryAfter) && retryAfter > 0 ? retryAfter : null });
}
