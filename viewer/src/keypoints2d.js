// The 2D keypoints of a dropped file, drawn beside the 3D view: what the
// detector saw, to compare with what the networks made of it.

// BODY25's bones (OpenPose's pose_keypoints_2d order).
const kBody25Bones = [
  [1, 8], [1, 2], [2, 3], [3, 4], [1, 5], [5, 6], [6, 7], [8, 9], [9, 10], [10, 11], [8, 12], [12, 13], [13, 14],
  [1, 0], [0, 15], [15, 17], [0, 16], [16, 18], [14, 19], [19, 20], [14, 21], [11, 22], [22, 23], [11, 24],
];

// The people of one frame as arrays of [x, y, confidence] (pixels).
export function framePeople(frame) {
  const people = Array.isArray(frame?.people) ? frame.people : frame?.body ? [frame] : [];
  return people.map((p) => {
    const flat = p.pose_keypoints_2d ?? p.body ?? [];
    const points = [];
    for (let i = 0; i + 2 < flat.length; i += 3) points.push([flat[i], flat[i + 1], flat[i + 2]]);
    return points;
  });
}

// Draws `frame`'s people into `canvas`, the image (width x height pixels)
// fitted into it.
export function drawKeypoints(canvas, frame, width, height) {
  const ctx = canvas.getContext('2d');
  const scale = Math.min(canvas.width / width, canvas.height / height);
  ctx.fillStyle = '#1d1f24';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.save();
  ctx.translate((canvas.width - width * scale) / 2, (canvas.height - height * scale) / 2);
  ctx.scale(scale, scale);
  ctx.strokeStyle = '#555';
  ctx.strokeRect(0, 0, width, height);
  ctx.lineWidth = 3 / scale;
  for (const points of framePeople(frame)) {
    const seen = (i) => points[i] && points[i][2] > 0;
    ctx.strokeStyle = '#5dade2';
    for (const [a, b] of kBody25Bones) {
      if (!seen(a) || !seen(b)) continue;
      ctx.beginPath();
      ctx.moveTo(points[a][0], points[a][1]);
      ctx.lineTo(points[b][0], points[b][1]);
      ctx.stroke();
    }
    ctx.fillStyle = '#f5b041';
    points.forEach((p, i) => {
      if (seen(i)) ctx.fillRect(p[0] - 4 / scale, p[1] - 4 / scale, 8 / scale, 8 / scale);
    });
  }
  ctx.restore();
}
