// The viewer page: the live sessions of this server (followed as their
// frames are estimated) and dropped files (played back), drawn by one 3D
// view. window.mocapnetViewer exposes what is drawn, for the browser tests
// (viewer/tests/) and for anyone curious in the console.
import { listSessions, skeletonHierarchy, followSession } from './api.js';
import { parseBvh } from './bvh.js';
import { droppedFiles, loadFiles } from './files.js';
import { drawKeypoints } from './keypoints2d.js';
import { Player } from './player.js';
import { SkeletonView } from './scene.js';

const $ = (id) => document.getElementById(id);
const view = new SkeletonView($('view'));
const state = { mode: 'idle', positions: [], frame: -1, frames: 0, session: null, events: 0 };
let stopFollowing = null;
let motion = null;  // the played file: { skeleton, rows, frameTime, keypoints, width, height }
let liveSkeleton = null;

function status(text) {
  $('status').textContent = text;
}

// Draws the poses of one moment and remembers them for jointPositions().
function showPoses(skeleton, rows) {
  const bones = skeleton.bones();
  const poses = rows.filter(Boolean).map((row) => ({ positions: skeleton.positions(row), bones }));
  state.positions = poses.map((p) => p.positions);
  view.show(poses);
}

// --- live sessions ---------------------------------------------------------

function sessionLabel(id, frames, s) {
  return `${id.slice(0, 8)}… ${frames} frames, ${s.fps} fps, ${s.people}`;
}

async function refreshSessions() {
  const list = $('sessions');
  try {
    const sessions = await listSessions();
    list.replaceChildren(...sessions.map((s) => {
      const item = document.createElement('li');
      const button = document.createElement('button');
      button.textContent = sessionLabel(s.session, s.frames, s);
      button.dataset.session = s.session;
      button.onclick = () => follow(s.session);
      if (s.session === state.session) button.classList.add('current');
      item.append(button);
      return item;
    }));
    if (sessions.length === 0) list.innerHTML = '<li class="empty">no open sessions (stream with mocapnet-client stream)</li>';
  } catch (e) {
    list.innerHTML = '';
    status(`sessions: ${e.message}`);
  }
}

async function follow(id) {
  stop();
  liveSkeleton ??= parseBvh(await skeletonHierarchy(), 'GET /v1/skeleton').skeleton;
  Object.assign(state, { mode: 'live', session: id, frame: -1, frames: 0, events: 0 });
  view.reset();
  $('download').href = `/v1/sessions/${id}/bvh`;
  $('download').hidden = false;
  $('player').hidden = true;
  status(`following ${id.slice(0, 8)}…`);
  let session = null;
  stopFollowing = followSession(id, {
    onSession: (s) => {
      session = s;
      status(`following ${id.slice(0, 8)}…: ${s.frames} frames so far, people ${s.people}`);
    },
    onFrame: (f) => {
      // The list's entry counts the frames as they come, not only at the next listing.
      const entry = document.querySelector(`button[data-session="${id}"]`);
      if (entry && session) entry.textContent = sessionLabel(id, f.frame + 1, session);
      if (session) status(`following ${id.slice(0, 8)}…: ${f.frame + 1} frames so far, people ${session.people}`);
      // "main": one row (null while nobody is seen); "all": one per person.
      const rows = f.people ? f.people.map((p) => p.row) : [f.row];
      state.frame = f.frame;
      state.frames = f.frame + 1;
      state.events++;
      if (rows.some(Boolean)) showPoses(liveSkeleton, rows);
      $('frame').textContent = `frame ${f.frame}`;
    },
    onStatus: status,
  });
  refreshSessions();
}

function stop() {
  if (stopFollowing) stopFollowing();
  stopFollowing = null;
  state.session = null;
}

// --- files -----------------------------------------------------------------

const player = new Player((index) => {
  showPoses(motion.skeleton, [motion.rows[index]]);
  state.frame = index;
  $('scrub').value = index;
  $('frame').textContent = `frame ${index} / ${motion.rows.length - 1}`;
  // The BVH's first frame is the T-pose; keypoint frame k is BVH frame k + 1.
  if (motion.keypoints) {
    const k = Math.max(0, index - 1);
    drawKeypoints($('keypoints'), motion.keypoints[Math.min(k, motion.keypoints.length - 1)], motion.width, motion.height);
  }
});

async function openFiles(files) {
  stop();
  const size = { width: Number($('width').value), height: Number($('height').value), fps: Number($('fps').value) };
  Object.assign(state, { mode: 'converting', frame: -1, frames: 0 });
  status(`reading ${files.length} file(s)…`);
  try {
    const loaded = await loadFiles(files, size);
    const parsed = parseBvh(loaded.bvh, loaded.name);
    motion = { ...parsed, keypoints: loaded.keypoints, ...size };
    Object.assign(state, { mode: 'file', frames: parsed.rows.length });
    $('keypoints').hidden = !loaded.keypoints;
    $('player').hidden = false;
    $('scrub').max = Math.max(0, parsed.rows.length - 1);
    const blob = new Blob([loaded.bvh], { type: 'application/x-bvh' });
    $('download').href = URL.createObjectURL(blob);
    $('download').download = loaded.name.replace(/\.[^.]*$/, '') + '.bvh';
    $('download').hidden = false;
    view.reset();
    player.load(parsed.rows.length, parsed.frameTime);
    $('play').textContent = player.playing ? 'pause' : 'play';
    status(`${loaded.name}: ${parsed.rows.length} frames`);
  } catch (e) {
    state.mode = 'error';
    status(e.message);
  }
}

// --- controls --------------------------------------------------------------

$('play').onclick = () => {
  player.playing = !player.playing;
  $('play').textContent = player.playing ? 'pause' : 'play';
};
$('scrub').oninput = (e) => {
  player.playing = false;
  $('play').textContent = 'play';
  player.seek(Number(e.target.value));
};
$('speed').onchange = (e) => (player.speed = Number(e.target.value));
$('refresh').onclick = refreshSessions;
$('follow-form').onsubmit = (e) => {
  e.preventDefault();
  const id = $('follow-id').value.trim();
  if (id) follow(id);
};
$('open').onchange = (e) => openFiles([...e.target.files]);
const drop = $('drop');
for (const type of ['dragenter', 'dragover']) {
  document.addEventListener(type, (e) => {
    e.preventDefault();
    drop.classList.add('over');
  });
}
document.addEventListener('dragleave', () => drop.classList.remove('over'));
document.addEventListener('drop', async (e) => {
  e.preventDefault();
  drop.classList.remove('over');
  openFiles(await droppedFiles(e.dataTransfer));
});

window.mocapnetViewer = {
  // World positions (millimetres) of every joint of every skeleton drawn now.
  jointPositions: () => state.positions.map((person) => person.map((p) => p.slice())),
  // What the page is doing: mode (idle, live, converting, file, error), frame, frames, session, events received.
  state: () => ({ ...state, positions: undefined, status: $('status').textContent }),
  follow,
  refreshSessions,
  seek: (index) => player.seek(index),
};

refreshSessions();
// A session opened elsewhere shows up without a reload.
setInterval(refreshSessions, 5000);
