// Dropped files: a BVH plays as it is; OpenPose JSON (one file per frame, a
// whole folder, or one file of {"frames": [...]}) and CSV go through
// POST /v1/bvh first. Returns what the player needs: the BVH text and, for
// keypoints, the frames to draw beside it.
import { convertToBvh } from './api.js';

// Files of a drop, folders walked (the browser gives a folder's entries
// through webkitGetAsEntry; a plain <input type=file multiple> gives files).
export async function droppedFiles(dataTransfer) {
  const entries = [...(dataTransfer.items ?? [])].map((item) => item.webkitGetAsEntry?.()).filter(Boolean);
  if (entries.length === 0) return [...dataTransfer.files];
  const files = [];
  const walk = async (entry) => {
    if (entry.isFile) files.push(await new Promise((ok, fail) => entry.file(ok, fail)));
    else {
      const reader = entry.createReader();
      for (let batch; (batch = await new Promise((ok, fail) => reader.readEntries(ok, fail))).length > 0;) {
        for (const child of batch) await walk(child);
      }
    }
  };
  for (const entry of entries) await walk(entry);
  return files;
}

// `files` to { bvh, keypoints: frames or null, name }; errors name the file.
export async function loadFiles(files, { width, height, fps }) {
  if (files.length === 0) throw new Error('no files were dropped');
  const bvh = files.find((f) => f.name.toLowerCase().endsWith('.bvh'));
  if (bvh) return { bvh: await bvh.text(), keypoints: null, name: bvh.name };
  const csv = files.find((f) => f.name.toLowerCase().endsWith('.csv'));
  const frames = csv ? csvFrames(await csv.text(), csv.name, width, height) : await jsonFrames(files);
  const text = await convertToBvh(frames, width, height, fps);
  return { bvh: text, keypoints: frames, name: csv ? csv.name : files.length === 1 ? files[0].name : `${files.length} files` };
}

// OpenPose writes one <name>_<frame number>_keypoints.json per frame: sorted
// by name they are in frame order. A single file may also hold a request's
// {"frames": [...]}.
async function jsonFrames(files) {
  const json = files.filter((f) => f.name.toLowerCase().endsWith('.json')).sort((a, b) => a.name.localeCompare(b.name));
  if (json.length === 0) throw new Error(`${files[0].name}: not a BVH, CSV or JSON file`);
  const frames = [];
  for (const file of json) {
    let doc;
    try {
      doc = JSON.parse(await file.text());
    } catch (e) {
      throw new Error(`${file.name}: not JSON (${e.message})`);
    }
    if (Array.isArray(doc.frames)) frames.push(...doc.frames);
    else if (Array.isArray(doc.people)) frames.push(doc);
    else throw new Error(`${file.name}: neither an OpenPose document ("people") nor a request ("frames")`);
  }
  return frames;
}

// BODY25's point names as MocapNET's CSV spells them (2DX_<name>, 2DY_<name>,
// visible_<name>; proto/examples/mocapnet1.csv), in BODY25 order.
const kCsvBody25 = ['head', 'neck', 'rshoulder', 'relbow', 'rhand', 'lshoulder', 'lelbow', 'lhand', 'hip', 'rhip',
  'rknee', 'rfoot', 'lhip', 'lknee', 'lfoot', 'endsite_eye.r', 'endsite_eye.l', 'rear', 'lear', 'endsite_toe1-2.l',
  'endsite_toe5-3.l', 'lheel', 'endsite_toe1-2.r', 'endsite_toe5-3.r', 'rheel'];

// A MocapNET CSV (one row per frame) as frames of BODY25 persons in pixels:
// MocapNET writes x and y as fractions of the image (0..1), so values that
// all lie within [0, 1] are scaled to the width x height given.
export function csvFrames(text, name, width, height) {
  const lines = text.split(/\r?\n/).filter((l) => l.trim().length > 0);
  if (lines.length < 2) throw new Error(`${name}: a header and at least one row are needed`);
  const header = lines[0].split(',').map((h) => h.trim());
  const column = (prefix, point) => header.indexOf(`${prefix}${point}`);
  const columns = kCsvBody25.map((p) => [column('2DX_', p), column('2DY_', p), column('visible_', p)]);
  if (columns[1][0] < 0 || columns[8][0] < 0) {
    throw new Error(`${name}: no 2DX_neck / 2DX_hip columns (MocapNET's BODY25 CSV is read here; convert others with mocapnet convert)`);
  }
  const rows = lines.slice(1).map((line, r) => {
    const cells = line.split(',').map(Number);
    const body = columns.flatMap(([x, y, v]) => (x < 0 ? [0, 0, 0] : [cells[x], cells[y], v < 0 ? 1 : cells[v]]));
    if (body.some((v) => !Number.isFinite(v))) throw new Error(`${name}: row ${r + 2} has a value that is not a number`);
    return body;
  });
  const fractions = rows.every((body) => body.every((v, i) => i % 3 === 2 || (v >= 0 && v <= 1)));
  return rows.map((body) => ({
    body: fractions ? body.map((v, i) => (i % 3 === 0 ? v * width : i % 3 === 1 ? v * height : v)) : body,
  }));
}
