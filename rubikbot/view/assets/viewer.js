// rubikbot view: replays a motion plan. The geometry (cubie poses after every turn, gripper poses at
// every step) was computed in Python (rubikbot/view/scene.py); this script only interpolates within a
// step and draws. World frame: +x away from the robot, +y to its left, +z up; units are cubie pitches.
const data = JSON.parse(document.getElementById("plan-data").textContent);
const threeSource = document.getElementById("three-module").textContent;
const THREE = await import(URL.createObjectURL(new Blob([threeSource], { type: "text/javascript" })));

const STICKER = { U: "#f4f4f0", R: "#c8102e", F: "#009b48", D: "#ffd500", L: "#ff6a13", B: "#0046ad" };
const KIND = { transit: "#98a2b3", reposition: "#b692f6", approach: "#53b1fd", close: "#f79009",
               open: "#fec84b", retreat: "#36bffa", turn: "#d92d20", reorient: "#12b76a", pretouch: "#ee46bc" };
const ARM = { left: "#7a5af8", right: "#ee46bc" };
const steps = data.steps;
const total = data.duration_s;
const $ = (id) => document.getElementById(id);

// ---- scene -------------------------------------------------------------------------------------
const canvas = $("scene");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0xe6e9ee);
const scene = new THREE.Scene();
const cameras = data.cameras;  // named default views; the first is the page's
let preset = Object.keys(cameras)[0];
const camera = new THREE.PerspectiveCamera(cameras[preset].fov, 1, 0.1, 2000);
camera.up.set(0, 0, 1);
scene.add(new THREE.AmbientLight(0xffffff, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.4);
sun.position.set(-4, -6, 10);
scene.add(sun);
const floor = new THREE.GridHelper(24, 24, 0xc3c8d0, 0xd5d9df);
floor.rotation.x = Math.PI / 2;
floor.position.z = -3.5;
scene.add(floor);

function roundedSquare(size, radius) {
  const s = size / 2, r = radius, shape = new THREE.Shape();
  shape.moveTo(-s + r, -s);
  shape.lineTo(s - r, -s); shape.quadraticCurveTo(s, -s, s, -s + r);
  shape.lineTo(s, s - r); shape.quadraticCurveTo(s, s, s - r, s);
  shape.lineTo(-s + r, s); shape.quadraticCurveTo(-s, s, -s, s - r);
  shape.lineTo(-s, -s + r); shape.quadraticCurveTo(-s, -s, -s + r, -s);
  return new THREE.ShapeGeometry(shape, 4);
}

const bodyGeometry = new THREE.BoxGeometry(0.97, 0.97, 0.97);
const bodyMaterial = new THREE.MeshLambertMaterial({ color: 0x16181d });
const stickerGeometry = roundedSquare(0.84, 0.1);
const stickerMaterials = Object.fromEntries(Object.entries(STICKER).map(
  ([face, colour]) => [face, new THREE.MeshLambertMaterial({ color: colour })]));
const Z = new THREE.Vector3(0, 0, 1);
const cubies = data.cubies.map((c) => {
  const group = new THREE.Group();
  group.add(new THREE.Mesh(bodyGeometry, bodyMaterial));
  for (const [normal, colour] of c.stickers) {
    const n = new THREE.Vector3(...normal);
    const sticker = new THREE.Mesh(stickerGeometry, stickerMaterials[colour]);
    sticker.position.copy(n).multiplyScalar(0.488);
    sticker.quaternion.setFromUnitVectors(Z, n);
    group.add(sticker);
  }
  scene.add(group);
  return group;
});

// A parallel-jaw gripper in its frame: x = heading h, y = pinch axis p, z = t; origin between the pads.
function makeGripper(accent) {
  const metal = new THREE.MeshLambertMaterial({ color: 0xaab0bb });
  const dark = new THREE.MeshLambertMaterial({ color: 0x3a3f4a });
  const pad = new THREE.MeshLambertMaterial({ color: 0x8a1c1c });
  const band = new THREE.MeshLambertMaterial({ color: accent });
  const root = new THREE.Group();
  const palm = new THREE.Mesh(new THREE.BoxGeometry(0.4, 4.8, 1.0), metal);
  palm.position.x = -1.65;
  root.add(palm);
  const wrist = new THREE.Mesh(new THREE.CylinderGeometry(0.5, 0.5, 0.9, 24), band);
  wrist.rotation.z = Math.PI / 2;
  wrist.position.x = -2.3;
  root.add(wrist);
  const forearm = new THREE.Mesh(new THREE.CylinderGeometry(0.4, 0.48, 2.6, 24), metal);
  forearm.rotation.z = Math.PI / 2;
  forearm.position.x = -4.05;
  root.add(forearm);
  const fingers = [1, -1].map((side) => {
    const finger = new THREE.Group();
    const bar = new THREE.Mesh(new THREE.BoxGeometry(2.0, 0.18, 0.7), dark);
    bar.position.set(-0.5, side * 0.17, 0);
    const tip = new THREE.Mesh(new THREE.BoxGeometry(0.9, 0.08, 0.9), pad);
    tip.position.set(0, side * 0.04, 0);
    finger.add(bar, tip);
    root.add(finger);
    return { finger, side };
  });
  scene.add(root);
  return { root, setJaw: (jaw) => fingers.forEach(({ finger, side }) => finger.position.set(0, side * jaw, 0)) };
}
const grippers = { left: makeGripper(ARM.left), right: makeGripper(ARM.right) };

// The robot from its URDF (when the plan carries joint trajectories): one group per link and per
// joint; the plan's trajectories set the arm joints, the gripper state the finger joints.
function decodeMesh(m) {
  const bytes = (b64) => Uint8Array.from(atob(b64), (c) => c.charCodeAt(0)).buffer;
  const q = new Uint16Array(bytes(m.vertices)), positions = new Float32Array(q.length);
  for (let i = 0; i < q.length; i++) positions[i] = m.min[i % 3] + (q[i] / 65535) * m.span[i % 3];
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
  geometry.setIndex(new THREE.BufferAttribute(m.wide ? new Uint32Array(bytes(m.indices)) : new Uint16Array(bytes(m.indices)), 1));
  geometry.computeVertexNormals();
  return geometry;
}
function makeBody(body, geometries) {
  const root = new THREE.Group(), links = {}, joints = {};
  const link = (name) => (links[name] ??= new THREE.Group());
  root.add(link(body.root));
  for (const j of body.joints) {
    const frame = new THREE.Group(), motion = new THREE.Group();
    frame.position.set(...j.position);
    frame.quaternion.set(...j.rotation);
    link(j.parent).add(frame);
    frame.add(motion);
    motion.add(link(j.child));
    joints[j.name] = { kind: j.kind, axis: new THREE.Vector3(...j.axis), motion };
  }
  const shapes = { box: (s) => new THREE.BoxGeometry(...s), sphere: (s) => new THREE.SphereGeometry(s[0], 16, 12),
                   cylinder: (s) => new THREE.CylinderGeometry(s[0], s[0], s[2], 20).rotateX(Math.PI / 2) };
  for (const v of body.visuals) {
    const geometry = v.shape === "mesh" ? geometries[v.mesh] : shapes[v.shape](v.size);
    const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color: new THREE.Color(...v.colour) }));
    mesh.position.set(...v.position);
    mesh.quaternion.set(...v.rotation);
    if (v.shape === "mesh") mesh.scale.set(...v.size);
    link(v.link).add(mesh);
  }
  const set = (name, q) => {
    const j = joints[name];
    if (!j) return;
    if (j.kind === "prismatic") j.motion.position.copy(j.axis).multiplyScalar(q);
    else if (j.kind === "revolute" || j.kind === "continuous") j.motion.quaternion.setFromAxisAngle(j.axis, q);
  };
  for (const [name, q] of Object.entries(body.fixed)) set(name, q);
  root.quaternion.set(...body.to_scene.rotation);
  root.position.set(...body.to_scene.position);
  root.scale.setScalar(body.to_scene.scale);
  scene.add(root);
  return { root, links, set };
}
const geometries = data.robot ? data.robot.meshes.map(decodeMesh) : [];  // shared by the bodies
const bodies = data.robot ? data.robot.bodies.map((body) => makeBody(body, geometries)) : [];
if (bodies.length) {
  for (const g of Object.values(grippers)) g.root.visible = false;
  floor.scale.setScalar(5);  // the floor the robot stands on
  floor.position.z = data.robot.bodies[0].to_scene.position[2];
}

function armAt(name, t) {  // the arm's joint values at plan time t (linear between trajectory samples)
  const track = data.robot.tracks[name];
  let k = track.segments.length - 1;
  while (k >= 0 && track.segments[k].t0 > t) k--;
  if (k < 0) return track.start;
  const s = track.segments[k], u = t - s.t0, n = s.times.length - 1;
  if (u >= s.times[n]) return s.positions[n];
  let i = 0;
  while (s.times[i + 1] < u) i++;
  const f = (u - s.times[i]) / (s.times[i + 1] - s.times[i]);
  return s.positions[i].map((a, c) => a + (s.positions[i + 1][c] - a) * f);
}
function poseRobot(t, jaws) {
  for (const [name, arm] of Object.entries(data.robot.arms)) {
    const body = bodies[arm.body];
    armAt(name, t).forEach((q, c) => body.set(data.robot.tracks[name].joints[c], q));
    const f = (jaws[name] - data.jaw.open) / (data.jaw.closed - data.jaw.open);
    for (const finger of arm.fingers) body.set(finger, arm.open + (arm.closed - arm.open) * f);
  }
}

// ---- poses at a time ---------------------------------------------------------------------------
function stepAt(t) {  // index of the step running at t (steps.length once the plan is over)
  if (t >= total) return steps.length;
  let lo = 0, hi = steps.length - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (steps[mid].t0 <= t) lo = mid; else hi = mid - 1; }
  return lo;
}
const ease = (f) => f * f * (3 - 2 * f);
const spinQuat = (spin, f) => new THREE.Quaternion().setFromAxisAngle(
  new THREE.Vector3(...spin.axis), THREE.MathUtils.degToRad(spin.angle * f));
const CLEAR = 4.2;  // an arm moving to or from home keeps this far from the cube's centre

function poseCubies(i, f) {
  const key = data.cube_keys[i < steps.length ? steps[i].key : data.cube_keys.length - 1];
  key.forEach((k, n) => { cubies[n].position.set(k[0], k[1], k[2]); cubies[n].quaternion.set(k[3], k[4], k[5], k[6]); });
  const spin = i < steps.length ? steps[i].spin : null;
  if (!spin) return;
  const q = spinQuat(spin, f);
  for (const n of spin.cubies) { cubies[n].position.applyQuaternion(q); cubies[n].quaternion.premultiply(q); }
}

function poseGripper(name, i, f) {
  const track = data.grippers[name], g = grippers[name];
  const a = track[i], b = track[Math.min(i + 1, track.length - 1)], step = steps[i];
  const pos = new THREE.Vector3(a[0], a[1], a[2]);
  const quat = new THREE.Quaternion(a[3], a[4], a[5], a[6]);
  if (step && step.spin && step.gripper === name) {
    const q = spinQuat(step.spin, f);
    pos.applyQuaternion(q); quat.premultiply(q);
  } else if (step && step.gripper === name) {
    pos.lerp(new THREE.Vector3(b[0], b[1], b[2]), f);
    quat.slerp(new THREE.Quaternion(b[3], b[4], b[5], b[6]), f);
    if ((step.kind === "transit" || step.kind === "reposition") && pos.length() < CLEAR) pos.setLength(CLEAR);
  }
  g.root.position.copy(pos);
  g.root.quaternion.copy(quat);
  const jaw = step && step.gripper === name ? a[7] + (b[7] - a[7]) * f : a[7];
  g.setJaw(jaw);
  return jaw;
}

// ---- camera: orbit about the cube --------------------------------------------------------------
const view = { ...cameras[preset].orbit };
function placeCamera() {
  const az = THREE.MathUtils.degToRad(view.azimuth), el = THREE.MathUtils.degToRad(view.elevation);
  const target = new THREE.Vector3(...cameras[preset].target);
  camera.position.set(Math.cos(el) * Math.cos(az), Math.cos(el) * Math.sin(az), Math.sin(el))
    .multiplyScalar(view.distance).add(target);
  camera.lookAt(target);
}
let drag = null;
canvas.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY }; canvas.setPointerCapture(e.pointerId); });
canvas.addEventListener("pointerup", () => { drag = null; });
canvas.addEventListener("pointermove", (e) => {
  if (!drag) return;
  view.azimuth -= (e.clientX - drag.x) * 0.4;
  view.elevation = THREE.MathUtils.clamp(view.elevation + (e.clientY - drag.y) * 0.4, -80, 85);
  drag = { x: e.clientX, y: e.clientY };
  draw();
});
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  view.distance = THREE.MathUtils.clamp(view.distance * Math.exp(e.deltaY * 0.001), 6, 300);
  draw();
}, { passive: false });
function usePreset(name) {
  preset = name in cameras ? name : preset;
  $("view").value = preset;
  Object.assign(view, cameras[preset].orbit);
  draw();
}
canvas.addEventListener("dblclick", () => usePreset(preset));
for (const name of Object.keys(cameras)) $("view").append(new Option(name, name));
$("view").addEventListener("change", (e) => usePreset(e.target.value));
$("view-label").hidden = Object.keys(cameras).length < 2;

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (!w || !h) return;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
new ResizeObserver(() => { resize(); draw(); }).observe(canvas);

// ---- page: turns, totals, strip, controls ------------------------------------------------------
const fmt = (s) => `${Math.floor(s / 60)}:${(s % 60).toFixed(1).padStart(4, "0")}`;
const turnChips = data.turns.map((turn) => {
  const chip = document.createElement("span");
  chip.textContent = turn;
  $("turns").append(chip);
  return chip;
});
const turnsBefore = [];  // turns finished before each step starts
steps.reduce((n, s, i) => { turnsBefore[i] = n; return n + (s.kind === "turn"); }, 0);

const s = data.summary;
const rows = [["face turns", s.turns], ["motions", s.motions], ["primitive arm moves", s.primitive_moves],
              ["estimated time", `${s.estimated_time_s.toFixed(1)} s (${(s.estimated_time_s / 60).toFixed(1)} min)`]];
$("totals").innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("") +
  Object.entries(s.by_kind).sort((a, b) => b[1] - a[1]).map(([k, v]) =>
    `<tr><td class="kind"><span class="swatch" style="background:${KIND[k]}"></span>${k}</td><td>${v.toFixed(1)} s</td></tr>`).join("");
$("legend").innerHTML = Object.keys(KIND).filter((k) => k in s.by_kind)
  .map((k) => `<span style="--c:${KIND[k]}">${k}</span>`).join("");

for (const [name, colour] of Object.entries(ARM)) {
  document.querySelector(`#lane-${name}`).parentElement.querySelector(".who").style.setProperty("--c", colour);
}
const blocks = steps.map((step) => {
  const block = document.createElement("div");
  block.style.left = `${(100 * step.t0) / total}%`;
  block.style.width = `${(100 * (step.t1 - step.t0)) / total}%`;
  block.style.background = KIND[step.kind];
  block.title = step.text;
  $(`lane-${step.gripper}`).append(block);
  return block;
});
for (const lane of document.querySelectorAll(".lane")) {
  lane.addEventListener("click", (e) => {
    const r = lane.getBoundingClientRect();
    seek(((e.clientX - r.left) / r.width) * total);
  });
}

let time = 0, playing = false, lastFrame = null, shown = -1;
function draw() {
  const i = stepAt(time);
  const f = i < steps.length ? ease((time - steps[i].t0) / Math.max(steps[i].t1 - steps[i].t0, 1e-9)) : 0;
  poseCubies(i, f);
  const jaws = {};
  for (const name of Object.keys(grippers)) jaws[name] = poseGripper(name, i, f);
  if (bodies.length) poseRobot(time, jaws);
  placeCamera();
  renderer.render(scene, camera);
  $("scrub").value = total ? (1000 * time) / total : 0;
  const lane = $("lane-left");
  $("cursor").style.left = `${lane.offsetLeft + (lane.offsetWidth * time) / (total || 1)}px`;
  if (i !== shown) showStep(i);
}
function showStep(i) {
  if (shown >= 0 && shown < steps.length) blocks[shown].classList.remove("now");
  shown = i;
  const done = i < steps.length ? turnsBefore[i] : data.turns.length;
  const now = i < steps.length && steps[i].kind === "turn" ? done : -1;
  turnChips.forEach((chip, k) => { chip.className = k === now ? "now" : k < done ? "done" : ""; });
  if (i < steps.length) {
    blocks[i].classList.add("now");
    $("step-no").textContent = `${i + 1} / ${steps.length}`;
    const { text, grasp } = steps[i];  // the grasp id is kept on one line
    const [before, after] = grasp && text.includes(grasp) ? text.split(grasp) : [text, null];
    const id = Object.assign(document.createElement("span"), { className: "id", textContent: grasp });
    $("action").replaceChildren(before, ...(after === null ? [] : [id, after]));
  } else {
    $("step-no").textContent = `end / ${steps.length}`;
    $("action").textContent = data.turns.length ? "done: the cube is solved" : "done";
  }
  document.body.dataset.step = String(i);
}
function tick(now) {
  if (!playing) return;
  if (lastFrame !== null) time = Math.min(total, time + ((now - lastFrame) / 1000) * Number($("speed").value));
  lastFrame = now;
  $("clock").textContent = `${fmt(time)} of ${fmt(total)}`;
  draw();
  if (time >= total) setPlaying(false); else requestAnimationFrame(tick);
}
function setPlaying(on) {
  playing = on && total > 0;
  if (playing && time >= total) time = 0;
  $("play-icon").setAttribute("d", playing ? "M3 2h4v12H3zM9 2h4v12H9z" : "M4 2v12l10-6z");
  lastFrame = null;
  if (playing) requestAnimationFrame(tick);
}
function seek(t) {
  time = THREE.MathUtils.clamp(Number.isFinite(t) ? t : 0, 0, total);
  $("clock").textContent = `${fmt(time)} of ${fmt(total)}`;
  draw();
}
function stepBy(delta) {
  const i = stepAt(time);
  const atStart = i < steps.length && time <= steps[i].t0 + 1e-9;
  const target = delta < 0 ? (atStart || i === steps.length ? i - 1 : i) : i + 1;
  setPlaying(false);
  seek(target <= 0 ? 0 : target >= steps.length ? total : steps[target].t0);
}
// a clicked button gives the focus back, so that space always means play / pause
for (const b of document.querySelectorAll("button")) b.addEventListener("click", () => b.blur());
$("play").addEventListener("click", () => setPlaying(!playing));
$("back").addEventListener("click", () => stepBy(-1));
$("fwd").addEventListener("click", () => stepBy(1));
function showGrippers(on) {
  $("show-grippers").checked = on;
  if (bodies.length) for (const b of bodies) b.root.visible = on;
  else for (const g of Object.values(grippers)) g.root.visible = on;
  draw();
}
$("show-grippers").addEventListener("change", (e) => showGrippers(e.target.checked));
$("scrub").addEventListener("input", (e) => { setPlaying(false); seek((e.target.value / 1000) * total); });
document.addEventListener("keydown", (e) => {
  if (e.target.tagName === "SELECT") return;
  if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
  if (e.key === "ArrowLeft") stepBy(-1);
  if (e.key === "ArrowRight") stepBy(1);
  if (e.key === "g") showGrippers(!$("show-grippers").checked);
});

// #t=SECONDS, #t=end or #step=N (1-based) open the page at that moment; #grippers=0 hides them.
function fromHash() {
  const params = new URLSearchParams(location.hash.slice(1));
  showGrippers(params.get("grippers") !== "0");
  if (params.has("view")) usePreset(params.get("view"));
  if (params.get("t") === "end") seek(total);
  else if (params.has("t")) seek(Number(params.get("t")));
  else if (params.has("step")) seek(steps[THREE.MathUtils.clamp(Number(params.get("step")) - 1, 0, steps.length - 1)]?.t0 ?? 0);
  else seek(0);
}
window.addEventListener("hashchange", fromHash);
resize();
fromHash();
window.rubikbotView = {
  seek, get time() { return time; }, total, steps: steps.length,
  // where a robot link is in the scene now (for tests and the console)
  linkPosition: (name, body = 0) => bodies.length
    ? (scene.updateMatrixWorld(), bodies[body].links[name].getWorldPosition(new THREE.Vector3()).toArray()) : null,
};
document.body.dataset.ready = "1";
