// The server's API as the page uses it (proto/openapi.yaml). Every call is
// to the page's own origin: the page needs nothing from other hosts.

// The JSON of a reply, or an Error carrying the server's error message
// ({"error": {"code", "message"}}).
async function json(reply) {
  const body = await reply.json().catch(() => null);
  if (!reply.ok) throw new Error(body?.error?.message ?? `HTTP ${reply.status}`);
  return body;
}

export async function listSessions() {
  return (await json(await fetch('/v1/sessions'))).sessions;
}

// The canonical skeleton's BVH hierarchy (the rows of the live stream use it).
export async function skeletonHierarchy() {
  return (await json(await fetch('/v1/skeleton'))).hierarchy;
}

// Frames of keypoints (OpenPose documents or {"body": ...} persons) to a BVH
// file's text, through POST /v1/bvh.
export async function convertToBvh(frames, width, height, fps) {
  const reply = await fetch('/v1/bvh', {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ width, height, fps, frames }),
  });
  if (!reply.ok) await json(reply);
  return reply.text();
}

// Follows a session's events (GET /v1/sessions/{id}/events): `onFrame` gets
// each frame event's data, `onStatus` a line for people. Returns a function
// that stops following.
export function followSession(id, { onSession, onFrame, onStatus }) {
  const source = new EventSource(`/v1/sessions/${encodeURIComponent(id)}/events`);
  source.addEventListener('session', (e) => onSession(JSON.parse(e.data)));
  source.addEventListener('frame', (e) => onFrame(JSON.parse(e.data)));
  source.addEventListener('skipped', (e) => onStatus(`skipped ${JSON.parse(e.data).frames} frames (the page fell behind)`));
  source.addEventListener('end', () => {
    onStatus('the session ended');
    source.close();
  });
  // EventSource reconnects by itself; a missing session (404) closes it for good.
  source.onerror = () => onStatus(source.readyState === EventSource.CLOSED ? 'the session is gone' : 'reconnecting...');
  return () => source.close();
}
