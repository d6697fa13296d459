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

// The error for a refused request: the operator token named when that is what is missing or wrong.
export async function refusal(response, what) {
  let detail = await response.text();
  try {
    detail = JSON.parse(detail).detail ?? detail;
  } catch { /* not JSON: the text as it came */ }
  if (typeof detail !== 'string') detail = JSON.stringify(detail);
  if (response.status === 401) return new Error(`${what} refused: this server needs its access token (open the page with ?token=…)`);
  if (response.status === 403) return new Error(`${what} refused: wrong access token`);
  return new Error(`${what} refused: HTTP ${response.status} ${detail.slice(0, 300)}`);
}
