// The 3-D replay page of spherebot: a rolling shell, its gimbal and its
// pendulum, posed from the chart-free columns of a run (q_*, drive_angle,
// tilt), never from heading, lean, spin or swing, which jump at the pole.
//
// `spherebot view run.csv --out run.html` embeds the run as JSON in
// <script id="spherebot-data" type="application/json"> and this script (bundled
// with three.js by viewer/build.mjs) in the same page. The data format:
//   { version: 1, title, radius, length, notes: [..],
//     columns: ["t", "x", ...], rows: n,
//     data: base64 of little-endian float32, column-major (columns[k] holds
//           data[k*n .. (k+1)*n]),
//     waypoints: [[x, y], ...], arrival_radius }
// Required columns: t, x, y, q_w, q_x, q_y, q_z, drive_angle, tilt. Optional
// (readouts only): lean, tau_drive, tau_steer, contact_fx, contact_fy, contact_fz.
//
// Frames (docs/model.md): world Z up; the shell quaternion q rotates shell-frame
// vectors into the world; the gimbal R_G = R_S·Ry(−drive_angle); the
// pendulum R_P = R_G·Rx(tilt), its centre of mass at l along its −z.
//
// The test hook, window.spherebotView (see README, "3-D replay"):
//   ready, duration, radius, length, rows
//   seek(t)                 pose at time t (interpolated) and render now
//   time()                  the time shown
//   play(), pause(), playing()
//   setSpeed(s)
//   setFollow(on)           the camera follows the robot (orbit stays free)
//   overview()              frame the whole path (the initial camera)
//   setCamera(pos, target)  place the camera, follow off
//   setVisible(part, on)    part: shell, gimbal, pendulum (rod and bob), bob, path, waypoints, grid
//   camera                  { projectionMatrix, matrixWorldInverse } of the
//                           page's camera (three.js Matrix4, column-major .elements)
//   render()                render now

import {
  BufferGeometry,
  CylinderGeometry,
  Color,
  DirectionalLight,
  Float32BufferAttribute,
  GridHelper,
  Group,
  HemisphereLight,
  Line,
  LineBasicMaterial,
  LineLoop,
  Mesh,
  MeshBasicMaterial,
  MeshLambertMaterial,
  PerspectiveCamera,
  PlaneGeometry,
  RingGeometry,
  Scene,
  SphereGeometry,
  TorusGeometry,
  BoxGeometry,
  Vector3,
  WebGLRenderer,
  DoubleSide,
} from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const REQUIRED = ['t', 'x', 'y', 'q_w', 'q_x', 'q_y', 'q_z', 'drive_angle', 'tilt'];

function decode(spec) {
  const bin = atob(spec.data);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  const n = spec.rows;
  const all = new Float32Array(bytes.buffer);
  if (all.length !== n * spec.columns.length) {
    throw new Error(`spherebot view: data holds ${all.length} numbers, expected ${n}×${spec.columns.length}`);
  }
  const cols = {};
  spec.columns.forEach((name, k) => {
    cols[name] = all.subarray(k * n, (k + 1) * n);
  });
  for (const name of REQUIRED) {
    if (!cols[name]) throw new Error(`spherebot view: column ${name} missing from the embedded data`);
  }
  return { n, cols };
}

const STYLE = `
html, body { margin: 0; height: 100%; overflow: hidden; background: #dfe6ec;
  font: 13px/1.35 system-ui, sans-serif; color: #1d2733; }
canvas { display: block; }
.sb-panel { position: absolute; background: rgba(255,255,255,0.88); border-radius: 6px;
  box-shadow: 0 1px 4px rgba(0,0,0,0.2); padding: 6px 10px; }
#sb-info { top: 8px; left: 8px; min-width: 230px; }
#sb-info h1 { font-size: 14px; margin: 0 0 4px 0; }
#sb-info table { border-collapse: collapse; font-variant-numeric: tabular-nums; }
#sb-info td { padding: 0 6px 0 0; }
#sb-info td.v { text-align: right; }
#sb-notes { color: #8a4b00; max-width: 320px; font-size: 12px; }
#sb-bar { left: 8px; right: 8px; bottom: 8px; display: flex; gap: 10px; align-items: center; }
#sb-bar input[type=range] { flex: 1; }
#sb-bar button { min-width: 64px; }
#sb-help { top: 8px; right: 8px; font-size: 12px; color: #445; }
`;

function el(tag, attrs = {}, parent = null) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v);
  }
  if (parent) parent.appendChild(e);
  return e;
}

function lineFromPoints(points, material, loop = false) {
  const g = new BufferGeometry();
  g.setAttribute('position', new Float32BufferAttribute(points, 3));
  return loop ? new LineLoop(g, material) : new Line(g, material);
}

// The shell: a translucent sphere with meridians through the axle poles (±y
// in the shell frame) and parallels, one meridian red and the equator blue,
// so that spinning and turning both show.
function buildShell(R) {
  const g = new Group();
  const surface = new Mesh(
    new SphereGeometry(R, 48, 32),
    new MeshLambertMaterial({ color: 0x9fc3e6, transparent: true, opacity: 0.22, depthWrite: false, side: DoubleSide }),
  );
  surface.renderOrder = 2;
  g.add(surface);
  const seg = 96;
  const grey = new LineBasicMaterial({ color: 0x34506b });
  const red = new LineBasicMaterial({ color: 0xd62828 });
  const blue = new LineBasicMaterial({ color: 0x1d4ed8 });
  const nMer = 12;
  for (let k = 0; k < nMer; k++) {
    // Meridian k: the great circle through ±y at longitude θ about the axle.
    const th = (k * Math.PI) / nMer;
    const pts = [];
    for (let i = 0; i < seg; i++) {
      const a = (2 * Math.PI * i) / seg;
      const r = R * Math.cos(a);
      pts.push(r * Math.cos(th), R * Math.sin(a), r * Math.sin(th));
    }
    g.add(lineFromPoints(pts, k === 0 ? red : grey, true));
  }
  for (const lat of [-60, -30, 0, 30, 60]) {
    const b = (lat * Math.PI) / 180;
    const pts = [];
    for (let i = 0; i < seg; i++) {
      const a = (2 * Math.PI * i) / seg;
      pts.push(R * Math.cos(b) * Math.cos(a), R * Math.sin(b), R * Math.cos(b) * Math.sin(a));
    }
    g.add(lineFromPoints(pts, lat === 0 ? blue : grey, true));
  }
  return g;
}

// The gimbal: the axle (along y), a ring about the axle and the steer motor.
function buildGimbal(R) {
  const g = new Group();
  const metal = new MeshLambertMaterial({ color: 0x4b5563 });
  const axle = new Mesh(new CylinderGeometry(0.025 * R, 0.025 * R, 2 * R, 16), metal);
  g.add(axle); // CylinderGeometry's axis is y: the axle.
  const ring = new Mesh(new TorusGeometry(0.8 * R, 0.02 * R, 8, 64), new MeshLambertMaterial({ color: 0xf59e0b }));
  ring.rotation.y = Math.PI / 2; // the ring in the y–z plane, turning with the gimbal about y
  g.add(ring);
  const motor = new Mesh(new BoxGeometry(0.22 * R, 0.22 * R, 0.22 * R), new MeshLambertMaterial({ color: 0x374151 }));
  g.add(motor);
  return g;
}

// The pendulum: a rod from C to its centre of mass at l along −z, and a bob.
function buildPendulum(R, l) {
  const g = new Group();
  const rod = new Mesh(new CylinderGeometry(0.02 * R, 0.02 * R, l, 12), new MeshLambertMaterial({ color: 0x6b7280 }));
  rod.rotation.x = Math.PI / 2;
  rod.position.z = -l / 2;
  g.add(rod);
  const bobR = Math.max(0.02 * R, Math.min(0.2 * R, 0.9 * (R - l)));
  const bob = new Mesh(new SphereGeometry(bobR, 24, 16), new MeshLambertMaterial({ color: 0x16a34a }));
  bob.position.z = -l;
  g.add(bob);
  g.userData.bob = bob;
  return g;
}

function fmt(v, digits = 3) {
  return v === undefined || Number.isNaN(v) ? '—' : v.toFixed(digits);
}

function start() {
  const spec = JSON.parse(document.getElementById('spherebot-data').textContent);
  const { n, cols } = decode(spec);
  const R = spec.radius;
  const l = spec.length;
  const T = cols.t;
  const duration = T[n - 1];

  document.title = spec.title || 'spherebot run';
  el('style', { text: STYLE }, document.head);

  // Scene, world Z up.
  const scene = new Scene();
  scene.background = new Color(0xdfe6ec);
  scene.add(new HemisphereLight(0xffffff, 0x667788, 2.2));
  const sun = new DirectionalLight(0xffffff, 1.6);
  sun.position.set(-3, -5, 8);
  scene.add(sun);

  // Ground: a plane and a 1 m grid covering the path with a margin.
  let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
  for (let i = 0; i < n; i++) {
    x0 = Math.min(x0, cols.x[i]);
    x1 = Math.max(x1, cols.x[i]);
    y0 = Math.min(y0, cols.y[i]);
    y1 = Math.max(y1, cols.y[i]);
  }
  for (const [wx, wy] of spec.waypoints || []) {
    x0 = Math.min(x0, wx);
    x1 = Math.max(x1, wx);
    y0 = Math.min(y0, wy);
    y1 = Math.max(y1, wy);
  }
  const cx = (x0 + x1) / 2;
  const cy = (y0 + y1) / 2;
  const span = Math.max(x1 - x0, y1 - y0, 4 * R);
  const gridSize = 2 * Math.ceil(span / 2 + 2);
  const grid = new GridHelper(gridSize, gridSize, 0x7a8897, 0xaab4be);
  grid.rotation.x = Math.PI / 2; // GridHelper lies in x–z; turn it into the ground x–y
  grid.position.set(Math.round(cx), Math.round(cy), 0.001);
  scene.add(grid);
  const ground = new Mesh(new PlaneGeometry(gridSize, gridSize), new MeshLambertMaterial({ color: 0xf1f3f5 }));
  ground.position.set(Math.round(cx), Math.round(cy), 0);
  scene.add(ground);

  // The path trace: all of it faint, the part travelled bright.
  const pathPts = [];
  for (let i = 0; i < n; i++) pathPts.push(cols.x[i], cols.y[i], 0.004);
  const pathAll = lineFromPoints(pathPts, new LineBasicMaterial({ color: 0x9aa7b4 }));
  const pathDone = lineFromPoints(pathPts, new LineBasicMaterial({ color: 0xe8590c }));
  const paths = new Group();
  paths.add(pathAll, pathDone);
  scene.add(paths);

  // Waypoints: a ring of the arrival radius and a post, numbered by order in the panel.
  const waypoints = new Group();
  const arrival = spec.arrival_radius || 0.2;
  (spec.waypoints || []).forEach(([wx, wy]) => {
    const ring = new Mesh(
      new RingGeometry(arrival * 0.85, arrival, 48),
      new MeshBasicMaterial({ color: 0x7c3aed, side: DoubleSide }),
    );
    ring.position.set(wx, wy, 0.003);
    waypoints.add(ring);
    const post = new Mesh(new CylinderGeometry(0.015, 0.015, 0.5, 8), new MeshLambertMaterial({ color: 0x7c3aed }));
    post.rotation.x = Math.PI / 2;
    post.position.set(wx, wy, 0.25);
    waypoints.add(post);
  });
  scene.add(waypoints);

  // The robot: C carries the shell frame (quaternion q); the gimbal is the
  // shell frame turned by Ry(−drive_angle); the pendulum the gimbal turned by Rx(tilt).
  const robot = new Group();
  const shellFrame = new Group();
  const gimbalFrame = new Group();
  const pendulumFrame = new Group();
  robot.add(shellFrame);
  shellFrame.add(gimbalFrame);
  gimbalFrame.add(pendulumFrame);
  const shell = buildShell(R);
  const gimbal = buildGimbal(R);
  const pendulum = buildPendulum(R, l);
  shellFrame.add(shell);
  gimbalFrame.add(gimbal);
  pendulumFrame.add(pendulum);
  scene.add(robot);

  const parts = { shell, gimbal, pendulum, bob: pendulum.userData.bob, path: paths, waypoints, grid };

  // Renderer and camera.
  const renderer = new WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(window.innerWidth, window.innerHeight);
  document.body.appendChild(renderer.domElement);
  const camera = new PerspectiveCamera(45, window.innerWidth / window.innerHeight, 0.01, 500);
  camera.up.set(0, 0, 1);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;

  function overview() {
    const fov = (camera.fov * Math.PI) / 180;
    const dist = Math.max((0.5 * span + 0.6) / Math.tan(fov / 2), 3);
    const dir = new Vector3(-0.35, -1, 0.75).normalize();
    controls.target.set(cx, cy, 0);
    camera.position.set(cx + dir.x * dist, cy + dir.y * dist, dir.z * dist);
    camera.lookAt(controls.target);
    controls.update();
  }

  // UI.
  const info = el('div', { id: 'sb-info', class: 'sb-panel' }, document.body);
  el('h1', { text: spec.title || 'spherebot run' }, info);
  const table = el('table', {}, info);
  const readouts = {};
  for (const [key, label, unit] of [
    ['t', 't', 's'],
    ['x', 'x', 'm'],
    ['y', 'y', 'm'],
    ['lean', 'lean', 'rad'],
    ['tau_drive', 'tau_drive', 'N·m'],
    ['tau_steer', 'tau_steer', 'N·m'],
    ['fz', 'contact_fz', 'N'],
    ['ft', '|contact_f_xy|', 'N'],
    ['ratio', 'friction ratio', ''],
  ]) {
    const tr = el('tr', {}, table);
    el('td', { text: label }, tr);
    readouts[key] = el('td', { class: 'v', id: `sb-${key}`, text: '—' }, tr);
    el('td', { text: unit }, tr);
  }
  if ((spec.waypoints || []).length) {
    el('div', { text: `waypoints: ${spec.waypoints.map(([a, b], k) => `${k + 1}:(${a}, ${b})`).join(' ')}` }, info);
  }
  const notes = el('div', { id: 'sb-notes' }, info);
  for (const note of spec.notes || []) el('div', { text: note }, notes);

  el('div', { id: 'sb-help', class: 'sb-panel', text: 'drag: orbit · right-drag: pan · wheel: zoom' }, document.body);

  const bar = el('div', { id: 'sb-bar', class: 'sb-panel' }, document.body);
  const playBtn = el('button', { id: 'sb-play', text: 'play' }, bar);
  const slider = el('input', { id: 'sb-time', type: 'range', min: '0', max: String(duration), step: 'any', value: '0' }, bar);
  const speedSel = el('select', { id: 'sb-speed', title: 'playback speed' }, bar);
  for (const s of [0.1, 0.25, 0.5, 1, 2, 4]) {
    const o = el('option', { value: String(s), text: `${s}×` }, speedSel);
    if (s === 1) o.selected = true;
  }
  const followLabel = el('label', {}, bar);
  const followBox = el('input', { id: 'sb-follow', type: 'checkbox' }, followLabel);
  followLabel.appendChild(document.createTextNode(' follow'));
  const viewBtn = el('button', { id: 'sb-overview', text: 'overview' }, bar);

  // State.
  let t = 0;
  let playing = false;
  let speed = 1;
  let follow = false;
  let last = null;
  const prevC = new Vector3(cols.x[0], cols.y[0], R);

  function index(time) {
    // The last row with T[i] <= time (binary search), clamped.
    if (time <= T[0]) return 0;
    if (time >= T[n - 1]) return n - 1;
    let lo = 0;
    let hi = n - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (T[mid] <= time) lo = mid;
      else hi = mid;
    }
    return lo;
  }

  function sample(name, i, f) {
    const c = cols[name];
    if (!c) return undefined;
    return i + 1 < n ? c[i] + f * (c[i + 1] - c[i]) : c[i];
  }

  function pose(time) {
    t = Math.min(Math.max(time, 0), duration);
    const i = index(t);
    const f = i + 1 < n && T[i + 1] > T[i] ? (t - T[i]) / (T[i + 1] - T[i]) : 0;
    const C = new Vector3(sample('x', i, f), sample('y', i, f), R);
    robot.position.copy(C);
    // Quaternion: normalised linear interpolation on the shorter arc.
    const j = Math.min(i + 1, n - 1);
    const qa = [cols.q_x[i], cols.q_y[i], cols.q_z[i], cols.q_w[i]];
    let qb = [cols.q_x[j], cols.q_y[j], cols.q_z[j], cols.q_w[j]];
    if (qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3] < 0) qb = qb.map((v) => -v);
    const q = qa.map((v, k) => v + f * (qb[k] - v));
    shellFrame.quaternion.set(q[0], q[1], q[2], q[3]).normalize();
    gimbalFrame.rotation.set(0, -sample('drive_angle', i, f), 0);
    pendulumFrame.rotation.set(sample('tilt', i, f), 0, 0);
    pathDone.geometry.setDrawRange(0, i + 1);
    if (follow) {
      const d = C.clone().sub(prevC);
      camera.position.add(d);
      controls.target.add(d);
      controls.update();
    }
    prevC.copy(C);
    // Readouts.
    readouts.t.textContent = fmt(t, 2);
    readouts.x.textContent = fmt(C.x);
    readouts.y.textContent = fmt(C.y);
    readouts.lean.textContent = fmt(sample('lean', i, f));
    readouts.tau_drive.textContent = fmt(sample('tau_drive', i, f));
    readouts.tau_steer.textContent = fmt(sample('tau_steer', i, f));
    const fx = sample('contact_fx', i, f);
    const fy = sample('contact_fy', i, f);
    const fz = sample('contact_fz', i, f);
    const ft = fx === undefined || fy === undefined ? undefined : Math.hypot(fx, fy);
    readouts.fz.textContent = fmt(fz, 1);
    readouts.ft.textContent = fmt(ft, 1);
    readouts.ratio.textContent = ft === undefined || fz === undefined ? '—' : fmt(ft / fz, 3);
    slider.value = String(t);
  }

  function render() {
    renderer.render(scene, camera);
  }

  function setPlaying(on) {
    playing = on;
    if (playing && t >= duration) pose(0);
    playBtn.textContent = playing ? 'pause' : 'play';
    last = null;
  }

  playBtn.addEventListener('click', () => setPlaying(!playing));
  slider.addEventListener('input', () => {
    pose(parseFloat(slider.value));
    render();
  });
  speedSel.addEventListener('change', () => {
    speed = parseFloat(speedSel.value);
  });
  followBox.addEventListener('change', () => {
    follow = followBox.checked;
  });
  viewBtn.addEventListener('click', () => {
    follow = false;
    followBox.checked = false;
    overview();
    render();
  });
  window.addEventListener('resize', () => {
    camera.aspect = window.innerWidth / window.innerHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(window.innerWidth, window.innerHeight);
    render();
  });
  window.addEventListener('keydown', (e) => {
    if (e.key === ' ' && e.target === document.body) {
      e.preventDefault();
      setPlaying(!playing);
    }
  });

  function frame(now) {
    if (playing) {
      if (last !== null) {
        pose(t + ((now - last) / 1000) * speed);
        if (t >= duration) setPlaying(false);
      }
      last = now;
    }
    controls.update();
    render();
    requestAnimationFrame(frame);
  }

  overview();
  pose(0);
  render();
  requestAnimationFrame(frame);

  window.spherebotView = {
    ready: true,
    duration,
    radius: R,
    length: l,
    rows: n,
    seek(time) {
      pose(time);
      camera.updateMatrixWorld();
      render();
      return t;
    },
    time: () => t,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    playing: () => playing,
    setSpeed(s) {
      speed = s;
    },
    setFollow(on) {
      follow = !!on;
      followBox.checked = follow;
    },
    overview() {
      overview();
      camera.updateMatrixWorld();
      render();
    },
    setCamera(pos, target) {
      follow = false;
      followBox.checked = false;
      controls.target.set(target[0], target[1], target[2]);
      camera.position.set(pos[0], pos[1], pos[2]);
      camera.lookAt(controls.target);
      controls.update();
      camera.updateMatrixWorld();
      render();
    },
    setVisible(part, on) {
      if (!parts[part]) throw new Error(`spherebotView.setVisible: unknown part ${part}`);
      parts[part].visible = !!on;
      render();
    },
    camera,
    render,
  };
}

try {
  start();
} catch (e) {
  const box = document.createElement('pre');
  box.textContent = String(e && e.stack ? e.stack : e);
  box.style.cssText = 'color:#b00;padding:1em;white-space:pre-wrap';
  document.body.appendChild(box);
  throw e;
}
