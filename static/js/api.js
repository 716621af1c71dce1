// Small helpers around the REST API: JSON requests and the service's 422 shape.

export class ApiError extends Error {
  constructor(status, detail) {
    super(typeof detail === 'string' ? detail : (detail || []).map((d) => d.msg).join('; '));
    this.status = status;
    this.detail = detail;
  }
  // [{path: ['scenario', 'q'], msg}] with the leading "body" dropped
  fields() {
    if (!Array.isArray(this.detail)) return [];
    return this.detail.map((d) => ({ path: (d.loc || []).filter((p) => p !== 'body'), msg: d.msg }));
  }
}

// The API token the user entered (SOCSIM_API_TOKEN on the server; empty when none is set),
// kept for this tab only.
export function apiToken() {
  const el = document.getElementById('api-token');
  return (el ? el.value : sessionStorage.getItem('socsim.token') || '').trim();
}

export async function api(method, path, body) {
  const headers = body === undefined ? {} : { 'Content-Type': 'application/json' };
  const token = apiToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  const res = await fetch(path, {
    method,
    headers,
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const type = res.headers.get('content-type') || '';
  const data = type.includes('json') ? await res.json() : await res.text();
  if (!res.ok) throw new ApiError(res.status, data && data.detail !== undefined ? data.detail : data);
  return data;
}

// base64 of little-endian typed arrays (docs/api.md, "Live sessions")
export function decode(b64, Type) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new Type(bytes.buffer);
}

export function wsUrl(path) {
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  return `${proto}//${location.host}${path}`;
}
