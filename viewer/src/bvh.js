// BVH: reading the hierarchy and motion the server writes (core/include/mocapnet/bvh.h),
// and the forward kinematics that turn one motion row into joint positions.
//
// The live stream sends bare rows (132 channels in the skeleton's channel
// order, GET /v1/skeleton), files carry their own hierarchy: both go
// through the same `Skeleton`, so a row draws the same whichever way it came.

// A joint: its parent's index (-1 for the root), its offset from the parent
// (millimetres), and its channels ("Xposition", "Zrotation", ...) with the
// index of the first one in a motion row.
export class Skeleton {
  constructor(joints) {
    this.joints = joints;
    this.channelCount = joints.reduce((n, j) => n + j.channels.length, 0);
  }

  // World positions ([x, y, z] per joint, end sites included) of one row.
  // Rotations compose in the order the channels are listed (BVH's rule:
  // the first listed is the outermost), so "Zrotation Xrotation Yrotation"
  // is Rz * Rx * Ry.
  positions(row) {
    const world = new Array(this.joints.length);
    for (let i = 0; i < this.joints.length; i++) {
      const joint = this.joints[i];
      let translation = joint.offset.slice();
      let rotation = identity();
      joint.channels.forEach((channel, k) => {
        const value = row ? Number(row[joint.firstChannel + k]) || 0 : 0;
        const axis = channel[0].toLowerCase();
        if (channel.endsWith('position')) translation['xyz'.indexOf(axis)] += value;
        else rotation = multiply(rotation, axisRotation(axis, value));
      });
      if (joint.parent < 0) {
        world[i] = { origin: translation, basis: rotation };
      } else {
        const parent = world[joint.parent];
        world[i] = { origin: add(parent.origin, apply(parent.basis, translation)), basis: multiply(parent.basis, rotation) };
      }
    }
    return world.map((w) => w.origin);
  }

  // Pairs of joint indices to draw as bones.
  bones() {
    return this.joints.filter((j) => j.parent >= 0).map((j) => [j.parent, this.joints.indexOf(j)]);
  }
}

// A parsed BVH file: its skeleton, its rows and the seconds per frame.
export function parseBvh(text, source = 'BVH') {
  const tokens = text.split(/\s+/).filter((t) => t.length > 0);
  let at = 0;
  const fail = (what) => {
    throw new Error(`${source}: ${what} (token ${at + 1}: '${tokens[at] ?? 'end of file'}')`);
  };
  const expect = (word) => {
    if (tokens[at] !== word) fail(`expected '${word}'`);
    at++;
  };
  const number = () => {
    const v = Number(tokens[at]);
    if (!Number.isFinite(v)) fail('expected a number');
    at++;
    return v;
  };
  const joints = [];
  let channelCount = 0;
  // One JOINT / ROOT / End Site block and its children, depth first.
  const readJoint = (name, parent, endSite) => {
    expect('{');
    expect('OFFSET');
    const joint = { name, parent, offset: [number(), number(), number()], channels: [], firstChannel: channelCount };
    joints.push(joint);
    const index = joints.length - 1;
    if (!endSite) {
      expect('CHANNELS');
      const n = number();
      for (let k = 0; k < n; k++) joint.channels.push(tokens[at++]);
      channelCount += n;
    }
    while (tokens[at] === 'JOINT' || tokens[at] === 'End') {
      if (tokens[at] === 'End') {
        at += 2;  // "End Site"
        readJoint(`${name}/End`, index, true);
      } else {
        at++;
        readJoint(tokens[at++], index, false);
      }
    }
    expect('}');
  };
  expect('HIERARCHY');
  expect('ROOT');
  readJoint(tokens[at++], -1, false);
  const skeleton = new Skeleton(joints);
  if (at >= tokens.length) return { skeleton, rows: [], frameTime: 1 / 30 };
  expect('MOTION');
  expect('Frames:');
  const frames = number();
  expect('Frame');
  expect('Time:');
  const frameTime = number();
  const rows = [];
  for (let f = 0; f < frames; f++) {
    const row = new Float64Array(channelCount);
    for (let c = 0; c < channelCount; c++) row[c] = number();
    rows.push(row);
  }
  return { skeleton, rows, frameTime };
}

// --- 3x3 matrices as arrays of 9 numbers, row-major -------------------------

function identity() {
  return [1, 0, 0, 0, 1, 0, 0, 0, 1];
}

function axisRotation(axis, degrees) {
  const r = (degrees * Math.PI) / 180, c = Math.cos(r), s = Math.sin(r);
  if (axis === 'x') return [1, 0, 0, 0, c, -s, 0, s, c];
  if (axis === 'y') return [c, 0, s, 0, 1, 0, -s, 0, c];
  return [c, -s, 0, s, c, 0, 0, 0, 1];
}

function multiply(a, b) {
  const out = new Array(9);
  for (let i = 0; i < 3; i++) {
    for (let j = 0; j < 3; j++) out[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  }
  return out;
}

function apply(m, v) {
  return [m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2], m[6] * v[0] + m[7] * v[1] + m[8] * v[2]];
}

function add(a, b) {
  return [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
}
