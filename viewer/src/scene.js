// The 3D view: skeletons as bones and joints over a ground grid, an orbit
// camera (three's OrbitControls), drawn only when something changed so an
// idle page costs nothing.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
// Fat lines: WebGL draws plain lines one pixel wide whatever linewidth says.
import { LineMaterial } from 'three/examples/jsm/lines/LineMaterial.js';
import { LineSegments2 } from 'three/examples/jsm/lines/LineSegments2.js';
import { LineSegmentsGeometry } from 'three/examples/jsm/lines/LineSegmentsGeometry.js';

const kColors = [0x2e86de, 0xe67e22, 0x27ae60, 0x8e44ad, 0xc0392b, 0x16a085];

export class SkeletonView {
  constructor(container) {
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf4f5f7);
    // Millimetres, as the BVH: a 10 m grid of 0.5 m squares.
    this.grid = new THREE.GridHelper(10000, 20, 0x888888, 0xcccccc);
    this.scene.add(this.grid);
    this.camera = new THREE.PerspectiveCamera(45, 1, 10, 100000);
    this.camera.position.set(2500, 1800, 3500);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    this.people = [];  // one { lines, points } per skeleton drawn
    this.framed = false;
    new ResizeObserver(() => this.resize(container)).observe(container);
    this.resize(container);
  }

  resize(container) {
    const w = Math.max(1, container.clientWidth), h = Math.max(1, container.clientHeight);
    this.renderer.setSize(w, h);
    for (const person of this.people ?? []) person.lines.material.resolution.set(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  // Draws one skeleton per entry of `poses` ({ positions, bones }); the
  // first pose ever drawn places the grid under its feet and the camera on it.
  show(poses) {
    while (this.people.length < poses.length) this.people.push(this.makePerson(this.people.length));
    this.people.forEach((person, k) => {
      person.lines.visible = person.points.visible = k < poses.length;
      if (k < poses.length) this.update(person, poses[k]);
    });
    if (!this.framed && poses.length > 0) this.frame(poses[0].positions);
    this.render();
  }

  // Forgets the framing, so the next motion is framed anew.
  reset() {
    this.framed = false;
    this.show([]);
  }

  makePerson(k) {
    const color = kColors[k % kColors.length];
    const material = new LineMaterial({ color, linewidth: 4 });
    material.resolution.set(this.renderer.domElement.width, this.renderer.domElement.height);
    const lines = new LineSegments2(new LineSegmentsGeometry(), material);
    const points = new THREE.Points(new THREE.BufferGeometry(), new THREE.PointsMaterial({ color: 0x222222, size: 25 }));
    this.scene.add(lines, points);
    return { lines, points };
  }

  update(person, pose) {
    const joints = new Float32Array(pose.positions.flat());
    const bones = pose.bones.flatMap(([a, b]) => [...pose.positions[a], ...pose.positions[b]]);
    person.lines.geometry.setPositions(bones);
    person.points.geometry.setAttribute('position', new THREE.BufferAttribute(joints, 3));
    person.points.geometry.computeBoundingSphere();
  }

  frame(positions) {
    const ys = positions.map((p) => p[1]);
    const low = Math.min(...ys), high = Math.max(...ys);
    const root = positions[0];
    this.grid.position.set(root[0], low, root[2]);
    const target = new THREE.Vector3(root[0], (low + high) / 2, root[2]);
    this.controls.target.copy(target);
    const size = Math.max(1000, high - low);
    // From in front of the performer and a little above, as the filming camera (at the origin, looking along +Z) saw them.
    this.camera.position.set(target.x + size * 0.8, target.y + size * 0.35, target.z - size * 1.6);
    this.controls.update();
    this.framed = true;
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }
}
