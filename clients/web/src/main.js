// Sightline web viewer: the session list, and for one session (?session=NAME) the mesh map in
// 3-D, the trajectory as a line, the live pose as a camera frustum and a health panel, fed by the
// server's HTTP gateway (docs/http.md): JSON, PLY and server-sent events.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { PLYLoader } from 'three/addons/loaders/PLYLoader.js';

const params = new URLSearchParams(location.search);
const sessionName = params.get('session');
const api = 'api/v1';
// WebGL in software (SwiftShader, e.g. a browser without a GPU) draws far fewer triangles per
// second: there the viewer turns antialiasing off and asks for a smaller map.
const SOFTWARE_GL = (() => {
  const gl = document.createElement('canvas').getContext('webgl2');
  const info = gl && gl.getExtension('WEBGL_debug_renderer_info');
  const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : '';
  gl?.getExtension('WEBGL_lose_context')?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(name);
})();
// Above this many triangles the viewer asks the server for a decimated map.
const MAX_TRIANGLES = SOFTWARE_GL ? 120000 : 300000;

// What the browser tests (tests/browser) and curious users can read from the console.
const state = { softwareGl: SOFTWARE_GL, poses: 0, triangles: 0, meshLoads: 0, trajectoryPoints: 0, frames: 0, fps: 0, error: null };
window.sightlineViewer = state;

const $ = (id) => document.getElementById(id);

function showError(message) {
  state.error = message;
  const box = $('error');
  box.textContent = message;
  box.hidden = false;
}

// The sign-in form, shown when the server asks for a token (401). The token goes to the server
// once; it answers with an HttpOnly cookie that every later request (and EventSource) carries.
function showLogin() {
  const form = $('login');
  if (!form.hidden) return;
  form.hidden = false;
  $('login-token').focus();
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    const response = await fetch(`${api}/login`, {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ token: $('login-token').value.trim() }),
    });
    if (response.ok) location.reload();
    else $('login-error').textContent = (await response.json()).error;
  });
}

class HttpError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

async function getJson(path) {
  const response = await fetch(path, { headers: { Accept: 'application/json' } });
  let body = null;
  try { body = await response.json(); } catch { /* not JSON */ }
  if (response.status === 401) showLogin();
  if (!response.ok) throw new HttpError(response.status, body && body.error ? body.error : `${response.status} ${response.statusText}`);
  return body;
}

function fmt(value, digits = 1, unit = '') {
  return Number.isFinite(value) ? `${value.toFixed(digits)}${unit}` : '–';
}

async function listSessions() {
  const list = $('session-list');
  try {
    const { sessions } = await getJson(`${api}/sessions`);
    list.replaceChildren();
    if (!sessions.length) list.innerHTML = '<li class="muted">no sessions yet</li>';
    for (const s of sessions) {
      const li = document.createElement('li');
      const a = document.createElement('a');
      a.href = `?session=${encodeURIComponent(s.name)}`;
      a.dataset.session = s.name;
      if (s.name === sessionName) a.className = 'current';
      a.textContent = s.name;
      const meta = document.createElement('span');
      meta.className = 'meta';
      meta.textContent = `${s.state} · ${s.stats.frames_received} frames`;
      a.append(meta);
      li.append(a);
      list.append(li);
    }
  } catch (e) {
    list.innerHTML = '';
    if (e.status !== 401) showError(`cannot list sessions: ${e.message}`);
  }
}

async function showWhoami() {
  try {
    const me = await getJson(`${api}/whoami`);
    $('whoami').textContent = me.auth ? `${me.name} · tenant ${me.tenant} · ${me.scopes}` : 'development server (no tokens)';
  } catch { /* the sign-in form is up */ }
}

// The 3-D view. The session's world frame is its first sensor frame (x right, y down, z
// forward); the scene shows it with y up.
class MapView {
  constructor(host, camera) {
    this.renderer = new THREE.WebGLRenderer({ antialias: !SOFTWARE_GL, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(SOFTWARE_GL ? 1 : Math.min(window.devicePixelRatio, 2));
    host.append(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf4f5f7);
    this.camera = new THREE.PerspectiveCamera(60, 1, 0.01, 200);
    this.camera.position.set(2.5, 3, 3.5);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.2);
    sun.position.set(3, 6, 2);
    this.scene.add(sun);
    this.scene.add(new THREE.GridHelper(10, 20, 0xb0b6bf, 0xd9dce1));
    this.world = new THREE.Group();
    this.world.rotation.x = Math.PI;  // sensor y down -> scene y up
    this.scene.add(this.world);
    this.world.add(new THREE.AxesHelper(0.3));
    this.material = new THREE.MeshLambertMaterial({ color: 0x9fb8c8, side: THREE.DoubleSide });
    this.mesh = null;
    this.path = [];
    this.pathGeometry = new THREE.BufferGeometry();
    this.pathLine = new THREE.Line(this.pathGeometry, new THREE.LineBasicMaterial({ color: 0xd03a2f }));
    this.world.add(this.pathLine);
    this.frustum = this.makeFrustum(camera);
    this.frustum.visible = false;
    this.world.add(this.frustum);
    this.framed = false;
    window.addEventListener('resize', () => this.resize());
    this.resize();
    // Renders only when something changed (the orbit moved or still glides, new data): an idle
    // viewer costs no CPU, which matters with software WebGL and a 2-core server beside it.
    this.dirty = true;
    this.controls.addEventListener('change', () => { this.dirty = true; });
    let last = performance.now(), frames = 0;
    const loop = (now) => {
      const moved = this.controls.update();
      if (moved || this.dirty) {
        this.dirty = false;
        this.renderer.render(this.scene, this.camera);
        state.frames++;
        frames++;
      }
      if (now - last >= 1000) {
        state.fps = (frames * 1000) / (now - last);
        frames = 0;
        last = now;
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  resize() {
    const host = this.renderer.domElement.parentElement;
    const w = host.clientWidth || 800, h = host.clientHeight || 600;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // A wire frustum of the sensor's field of view, 0.3 m deep.
  makeFrustum(camera) {
    const w = camera.width || 64, h = camera.height || 64;
    const fx = camera.fx || w, fy = camera.fy || h;
    const cx = camera.cx ?? (w - 1) / 2, cy = camera.cy ?? (h - 1) / 2;
    const d = 0.3;
    const corner = (u, v) => new THREE.Vector3(((u - cx) / fx) * d, ((v - cy) / fy) * d, d);
    const c = [corner(0, 0), corner(w, 0), corner(w, h), corner(0, h)];
    const o = new THREE.Vector3();
    const points = [o, c[0], o, c[1], o, c[2], o, c[3], c[0], c[1], c[1], c[2], c[2], c[3], c[3], c[0]];
    const geometry = new THREE.BufferGeometry().setFromPoints(points);
    return new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: 0x1565c0 }));
  }

  setMesh(geometry) {
    if (this.mesh) {
      this.world.remove(this.mesh);
      this.mesh.geometry.dispose();
    }
    if (!geometry.hasAttribute('normal')) geometry.computeVertexNormals();
    geometry.computeBoundingBox();
    this.mesh = new THREE.Mesh(geometry, this.material);
    this.world.add(this.mesh);
    this.dirty = true;
    if (!this.framed && geometry.boundingBox && !geometry.boundingBox.isEmpty()) this.frame(geometry.boundingBox);
  }

  // Points the orbit at the map's centre, from above and behind.
  frame(box) {
    this.world.updateMatrixWorld(true);
    const centre = box.getCenter(new THREE.Vector3()).applyMatrix4(this.world.matrixWorld);
    const size = box.getSize(new THREE.Vector3()).length();
    this.controls.target.copy(centre);
    this.camera.position.copy(centre).add(new THREE.Vector3(0.6, 0.8, 0.9).multiplyScalar(Math.max(size, 1)));
    this.camera.updateProjectionMatrix();
    this.framed = true;
    this.dirty = true;
  }

  setPath(poses) {
    this.path = poses.map((p) => new THREE.Vector3(...p.position));
    this.pathGeometry.setFromPoints(this.path);
    state.trajectoryPoints = this.path.length;
    this.dirty = true;
  }

  addPose(pose) {
    this.path.push(new THREE.Vector3(...pose.position));
    this.pathGeometry.dispose();
    this.pathGeometry = new THREE.BufferGeometry().setFromPoints(this.path);
    this.pathLine.geometry = this.pathGeometry;
    state.trajectoryPoints = this.path.length;
    this.setRobot(pose);
  }

  setRobot(pose) {
    const [w, x, y, z] = pose.quaternion;
    this.frustum.position.set(...pose.position);
    this.frustum.quaternion.set(x, y, z, w);
    this.frustum.material.color.set(pose.health.tracked ? 0x1565c0 : 0xb3261e);
    this.frustum.visible = true;
    this.dirty = true;
  }
}

function showHealth(stats, session) {
  const h = stats.last_health || {};
  $('h-state').textContent = session.state;
  $('h-rate').textContent = fmt(stats.rate_hz, 1, ' Hz');
  $('h-icp').textContent = `${fmt(h.icp_ms, 2, ' ms')} (median ${fmt(stats.icp_ms_median, 2)})`;
  $('h-iterations').textContent = h.iterations ?? '–';
  $('h-inliers').textContent = h.samples ? `${h.inliers} (${fmt(100 * h.inlier_ratio, 0, ' %')})` : `${h.inliers ?? '–'}`;
  const deg = $('h-degeneracy');
  deg.textContent = `${fmt(h.min_eigen_ratio, 4)}${h.degenerate ? ' degenerate' : ''}`;
  deg.className = h.degenerate ? 'bad' : '';
  $('h-frames').textContent = `${stats.frames_registered} / ${stats.frames_failed}`;
  $('h-queue').textContent = stats.queue_depth;
  $('h-path').textContent = fmt(stats.path_length_m, 2, ' m');
  $('h-map').textContent = `${stats.mesh_triangles.toLocaleString()} triangles`;
}

async function openSession(name) {
  $('title').textContent = name;
  $('hint').hidden = false;
  let session;
  try {
    session = await getJson(`${api}/sessions/${encodeURIComponent(name)}`);
  } catch (e) {
    if (e.status !== 401) showError(e.message);
    return;
  }
  $('health').hidden = false;
  const view = new MapView($('canvas-host'), session.sensor.camera || {});
  showHealth(session.stats, session);
  const base = `${api}/sessions/${encodeURIComponent(name)}`;

  let loading = false, pending = false, loadedPieces = -1, lastLoad = 0;
  const loader = new PLYLoader();
  async function loadMesh(triangles) {
    if (loading) { pending = true; return; }
    loading = true;
    try {
      const decimate = triangles > MAX_TRIANGLES ? Math.ceil(triangles / MAX_TRIANGLES) : 0;
      const response = await fetch(`${base}/mesh.ply${decimate ? `?decimate=${decimate}` : ''}`);
      if (!response.ok) throw new Error(`mesh: ${response.status}`);
      const geometry = loader.parse(await response.arrayBuffer());
      view.setMesh(geometry);
      state.triangles = geometry.index ? geometry.index.count / 3 : 0;
      state.meshLoads++;
      lastLoad = performance.now();
    } catch (e) {
      showError(`cannot load the map: ${e.message}`);
    } finally {
      loading = false;
      if (pending) { pending = false; setTimeout(() => loadMesh(triangles), 2000); }
    }
  }
  // New map pieces arrive with keyframes; reload at most every 2 s.
  function maybeReload(stats) {
    if (stats.mesh_pieces === loadedPieces) return;
    if (performance.now() - lastLoad < 2000 && loadedPieces >= 0) return;
    loadedPieces = stats.mesh_pieces;
    loadMesh(stats.mesh_triangles);
  }

  try {
    const trajectory = await getJson(`${base}/trajectory`);
    view.setPath(trajectory.poses);
    if (trajectory.poses.length) view.setRobot(trajectory.poses[trajectory.poses.length - 1]);
  } catch (e) {
    showError(`cannot load the trajectory: ${e.message}`);
  }
  maybeReload(session.stats);

  const events = new EventSource(`${base}/events`);
  const connection = $('connection');
  events.onopen = () => { connection.textContent = 'live'; };
  events.onerror = () => { connection.textContent = session.state === 'closed' ? '' : 'reconnecting…'; };
  events.addEventListener('pose', (e) => {
    const pose = JSON.parse(e.data);
    state.poses++;
    $('pose-count').textContent = state.poses;
    $('h-seq').textContent = pose.seq;
    view.addPose(pose);
  });
  events.addEventListener('stats', (e) => {
    const stats = JSON.parse(e.data);
    showHealth(stats, session);
    maybeReload(stats);
  });
  events.addEventListener('revoked', (e) => {
    events.close();
    connection.textContent = '';
    showError(`live updates stopped: ${JSON.parse(e.data).error}`);
  });
  events.addEventListener('closed', () => {
    session.state = 'closed';
    $('h-state').textContent = 'closed';
    connection.textContent = 'session closed';
    events.close();
  });
}

showWhoami();
listSessions();
setInterval(listSessions, 5000);
if (sessionName) openSession(sessionName);
else $('hint').textContent = 'Pick a session on the left.';
