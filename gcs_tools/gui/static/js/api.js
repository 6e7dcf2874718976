// REST calls to the page's own server: JSON both ways, the token (when there is one) on every request.
const TOKEN = document.querySelector('meta[name="minirotor-token"]')?.content || "";

export function wsUrl() {
  const u = new URL("ws", location.href);
  u.protocol = location.protocol === "https:" ? "wss:" : "ws:";
  u.search = TOKEN ? "?token=" + encodeURIComponent(TOKEN) : "";
  return u.toString();
}

export async function call(method, path, body) {
  const headers = {"Accept": "application/json"};
  if (TOKEN) headers["X-Minirotor-Token"] = TOKEN;
  const init = {method, headers};
  if (body !== undefined) {
    headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let resp;
  try {
    resp = await fetch(path, init);
  } catch (e) {
    return {ok: false, error: "the GUI server does not answer (" + e.message + ")"};
  }
  let data;
  try { data = await resp.json(); } catch (e) { data = {ok: false, error: "HTTP " + resp.status}; }
  if (!resp.ok && data.ok === undefined) data.ok = false;
  return data;
}
