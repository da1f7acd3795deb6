// lineart studio: the WebGL view of the cleaned mesh through lineart's camera (CAMERA.md), the
// SVG lineart draws for that camera laid over it pixel for pixel, the options panel and exports.
// Everything is served by the studio's own server: nothing is fetched from elsewhere.

const TOKEN = document.querySelector('meta[name="lineart-token"]').content;
const THREE = await import(new URL(`./vendor/three.module.min.js?token=${encodeURIComponent(TOKEN)}`, import.meta.url).href);

const $ = (id) => document.getElementById(id);
const IDLE_MS = 250;          // the drawing is asked for when the camera rests this long
const OPTION_MS = 120;        // ... or this long after an option changed

// ------------------------------------------------------------------ vector helpers (arrays of 3)
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const unit = (a) => mul(a, 1 / norm(a));
function rotate(v, axis, angle) {  // Rodrigues: v turned by angle (radians) about the unit axis
  const c = Math.cos(angle), s = Math.sin(angle);
  return add(add(mul(v, c), mul(cross(axis, v), s)), mul(axis, dot(axis, v) * (1 - c)));
}

// The camera frame of CAMERA.md: f = normalize(target - eye), r = normalize(f x up), u = r x f.
function frame(cam) {
  const f = unit(sub(cam.target, cam.eye));
  const r = unit(cross(f, cam.up));
  return { f, r, u: cross(r, f) };
}

// ------------------------------------------------------------------ server API
async function api(path, body, raw = false) {
  const init = { headers: { "X-Lineart-Token": TOKEN }, credentials: "same-origin" };
  if (body !== undefined) {
    init.method = "POST";
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const resp = await fetch(path, init);
  if (raw) return resp;
  let data = null;
  try { data = await resp.json(); } catch (e) { data = { error: `HTTP ${resp.status}` }; }
  return { status: resp.status, ok: resp.ok, data };
}

// ------------------------------------------------------------------ state
const state = {
  info: null, mesh: 0, meshInfo: null, camera: null, options: {}, fields: {},
  seq: 0, renders: 0, last: null, hiddenLayers: new Set(), radius: 1, worldUp: [0, 0, 1],
  timer: null, started: 0,
};
window.studio = { state, frame };  // for tests and the console

// ------------------------------------------------------------------ WebGL view
const canvas = $("gl"), stage = $("stage"), overlay = $("overlay");
const gl = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
gl.setPixelRatio(1);
gl.setClearColor(0xffffff, 1);
const scene = new THREE.Scene();
const material = new THREE.MeshLambertMaterial({ color: 0xa9b7c9, flatShading: true, side: THREE.DoubleSide });
let meshObject = null;
scene.add(new THREE.AmbientLight(0xffffff, 0.55));
const headlight = new THREE.DirectionalLight(0xffffff, 2.1);
scene.add(headlight);
const perspective = new THREE.PerspectiveCamera(30, 1, 0.1, 10);
const orthographic = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.1, 10);
let drawQueued = false;

// The camera, exactly as CAMERA.md: positions relative to the mesh centre the geometry was sent in.
function threeCamera(cam) {
  const c = state.meshInfo.centre;
  const eye = sub(cam.eye, c), target = sub(cam.target, c);
  const { f } = frame(cam);
  const depth = dot(mul(eye, -1), f);             // depth of the mesh centre
  const R = state.radius * 1.02;
  const far = depth + R;
  let tc;
  if (cam.fov_deg != null) {
    tc = perspective;
    tc.fov = cam.fov_deg;                         // vertical, degrees: three.js's convention too
    tc.aspect = cam.width / cam.height;
    tc.near = Math.max(depth - R, R * 1e-3);
    tc.far = Math.max(far, tc.near * 2);
  } else {
    tc = orthographic;
    const h = cam.ortho_height, w = h * cam.width / cam.height;
    tc.left = -w / 2; tc.right = w / 2; tc.top = h / 2; tc.bottom = -h / 2;
    tc.near = depth - R; tc.far = far;
  }
  tc.position.set(eye[0], eye[1], eye[2]);
  tc.up.set(cam.up[0], cam.up[1], cam.up[2]);
  tc.lookAt(target[0], target[1], target[2]);     // three.js: -z along f, x = f x up, y = r x f
  tc.updateProjectionMatrix();
  tc.updateMatrixWorld(true);
  headlight.position.copy(tc.position);
  const fr = frame(cam);                          // a light from the upper left of the viewer
  const lp = add(eye, add(mul(fr.r, -0.4 * R), mul(fr.u, 0.5 * R)));
  headlight.position.set(lp[0], lp[1], lp[2]);
  headlight.target.position.set(target[0], target[1], target[2]);
  headlight.target.updateMatrixWorld();
  return tc;
}

function draw() {
  drawQueued = false;
  if (!state.camera || !meshObject) return;
  gl.render(scene, threeCamera(state.camera));
}
function queueDraw() {
  if (!drawQueued) { drawQueued = true; requestAnimationFrame(draw); }
}

function layoutStage() {
  const cam = state.camera;
  if (!cam) return;
  gl.setSize(cam.width, cam.height, true);        // CSS pixels = camera pixels
  stage.style.width = `${cam.width}px`;
  stage.style.height = `${cam.height}px`;
  overlay.style.width = `${cam.width}px`;
  overlay.style.height = `${cam.height}px`;
  const box = $("viewport");
  const s = Math.min(1, (box.clientWidth - 20) / cam.width, (box.clientHeight - 40) / cam.height);
  state.scale = s > 0 ? s : 1;
  stage.style.transform = state.scale === 1 ? "" : `scale(${state.scale})`;
}
window.addEventListener("resize", () => { layoutStage(); queueDraw(); });

async function loadMesh(index) {
  state.mesh = index;
  state.meshInfo = state.info.meshes[index];
  const resp = await api(`/api/mesh/${index}`, undefined, true);
  if (!resp.ok) throw new Error(`mesh ${index}: HTTP ${resp.status}`);
  const buf = await resp.arrayBuffer();
  const head = new DataView(buf, 0, 12);
  const magic = String.fromCharCode(...new Uint8Array(buf, 0, 4));
  if (magic !== "LAM1") throw new Error("bad mesh data");
  const nv = head.getUint32(4, true), nf = head.getUint32(8, true);
  const positions = new Float32Array(buf, 12, nv * 3);
  const indices = new Uint32Array(buf, 12 + nv * 12, nf * 3);
  const geom = new THREE.BufferGeometry();
  geom.setAttribute("position", new THREE.BufferAttribute(positions, 3));
  geom.setIndex(new THREE.BufferAttribute(indices, 1));
  geom.computeBoundingSphere();
  if (meshObject) { scene.remove(meshObject); meshObject.geometry.dispose(); }
  meshObject = new THREE.Mesh(geom, material);
  meshObject.frustumCulled = false;
  scene.add(meshObject);
  const lo = state.meshInfo.bounds[0], hi = state.meshInfo.bounds[1];
  state.radius = 0.5 * norm(sub(hi, lo));
  state.worldUp = state.meshInfo.up;
}

// ------------------------------------------------------------------ camera controls
function setCamera(cam, { render = true } = {}) {
  state.camera = cam;
  const persp = cam.fov_deg != null;
  $("ortho").checked = !persp;
  $("fov-box").hidden = !persp;
  $("oh-box").hidden = persp;
  if (persp) $("fov").value = +cam.fov_deg.toPrecision(6);
  else $("ortho-height").value = +cam.ortho_height.toPrecision(6);
  $("width").value = cam.width;
  $("height").value = cam.height;
  layoutStage();
  queueDraw();
  overlay.classList.add("stale");
  if (render) scheduleRender(IDLE_MS);
}

function orbit(dx, dy) {       // pixels of drag -> turns about the world up and the image right
  const cam = state.camera;
  const k = Math.PI / Math.max(240, cam.height);
  const up = unit(state.worldUp);
  let off = sub(cam.eye, cam.target), camUp = cam.up.slice();
  off = rotate(off, up, -dx * k); camUp = rotate(camUp, up, -dx * k);
  const fr = frame({ eye: add(cam.target, off), target: cam.target, up: camUp });
  let off2 = rotate(off, fr.r, -dy * k), up2 = rotate(camUp, fr.r, -dy * k);
  const f2 = unit(mul(off2, -1));
  // keep the world up as the camera's up away from the poles (clean camera files)
  if (Math.abs(dot(f2, up)) < 0.995) up2 = up.slice();
  else if (Math.abs(dot(unit(mul(off, -1)), up)) < 0.995 && Math.abs(dot(f2, up)) > 0.9995) { off2 = off; up2 = camUp; }
  setCamera({ ...cam, eye: add(cam.target, off2), up: up2 });
}

function footprint(cam) {      // world size of one pixel at the target's depth
  if (cam.fov_deg == null) return cam.ortho_height / cam.height;
  const depth = norm(sub(cam.target, cam.eye));
  return depth * Math.tan(cam.fov_deg * Math.PI / 360) * 2 / cam.height;
}

function pan(dx, dy) {
  const cam = state.camera, fr = frame(cam), s = footprint(cam);
  const move = add(mul(fr.r, -dx * s), mul(fr.u, dy * s));
  setCamera({ ...cam, eye: add(cam.eye, move), target: add(cam.target, move) });
}

function zoom(factor) {        // > 1: away
  const cam = state.camera;
  if (cam.fov_deg == null) setCamera({ ...cam, ortho_height: cam.ortho_height * factor });
  else setCamera({ ...cam, eye: add(cam.target, mul(sub(cam.eye, cam.target), factor)) });
}
Object.assign(window.studio, { orbit, pan, zoom, setCamera });

const pointers = new Map();
let gesture = null;
stage.addEventListener("contextmenu", (e) => e.preventDefault());
stage.addEventListener("pointerdown", (e) => {
  stage.setPointerCapture(e.pointerId);
  pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
  gesture = { panning: e.button === 2 || e.button === 1 || e.shiftKey };
});
stage.addEventListener("pointermove", (e) => {
  const p = pointers.get(e.pointerId);
  if (!p || !state.camera) return;
  const s = state.scale || 1;
  if (pointers.size === 2) {   // pinch: zoom by the distance, pan by the midpoint
    const [a, b] = [...pointers.values()];
    const before = Math.hypot(a.x - b.x, a.y - b.y), mid0 = [(a.x + b.x) / 2, (a.y + b.y) / 2];
    p.x = e.clientX; p.y = e.clientY;
    const [c, d] = [...pointers.values()];
    const after = Math.hypot(c.x - d.x, c.y - d.y), mid1 = [(c.x + d.x) / 2, (c.y + d.y) / 2];
    if (after > 0 && before > 0) zoom(before / after);
    pan((mid1[0] - mid0[0]) / s, (mid1[1] - mid0[1]) / s);
    return;
  }
  const dx = (e.clientX - p.x) / s, dy = (e.clientY - p.y) / s;
  p.x = e.clientX; p.y = e.clientY;
  if (dx === 0 && dy === 0) return;
  if (gesture && (gesture.panning || e.shiftKey)) pan(dx, dy); else orbit(dx, dy);
});
const release = (e) => { pointers.delete(e.pointerId); if (!pointers.size) gesture = null; };
stage.addEventListener("pointerup", release);
stage.addEventListener("pointercancel", release);
stage.addEventListener("wheel", (e) => {
  e.preventDefault();
  if (state.camera) zoom(Math.exp(Math.max(-200, Math.min(200, e.deltaY)) * 0.0015));
}, { passive: false });

async function namedView(name) {
  const cam = state.camera;
  const r = await api("/api/view", { mesh: state.mesh, view: name, width: cam.width, height: cam.height,
    ortho: cam.fov_deg == null, fov_deg: cam.fov_deg ?? undefined });
  if (!r.ok) return showError(r.data.error, r.data.field);
  setCamera(r.data.camera);
}
window.studio.namedView = namedView;

function toggleOrtho(ortho) {
  const cam = state.camera, dist = norm(sub(cam.eye, cam.target)), fr = frame(cam);
  if (ortho && cam.fov_deg != null) {
    setCamera({ ...cam, fov_deg: null, ortho_height: 2 * dist * Math.tan(cam.fov_deg * Math.PI / 360) });
  } else if (!ortho && cam.fov_deg == null) {
    const fov = 30, d = cam.ortho_height / (2 * Math.tan(fov * Math.PI / 360));
    setCamera({ ...cam, fov_deg: fov, ortho_height: null, eye: sub(cam.target, mul(fr.f, d)) });
  }
}

// ------------------------------------------------------------------ options panel
function label(field) {   // the flag, but a checkbox on by default says what is on: "intersections", not "no intersections"
  const on = field.kind === "bool" && field.default === true;
  return (on ? field.name : field.flag.replace(/^--/, "")).replace(/[-_]/g, " ");
}
const hasConst = (field) => field.const != null;   // e.g. --hatch alone: the default spec

function buildPanel(groups) {
  const root = $("groups");
  root.textContent = "";
  for (const group of groups) {
    const box = document.createElement("details");
    box.open = ["lines", "curves", "tones"].includes(group.name);
    box.dataset.group = group.name;
    const sum = document.createElement("summary");
    sum.textContent = group.label;
    box.append(sum);
    for (const field of group.fields) box.append(buildField(field));
    root.append(box);
  }
}

function buildField(field) {
  state.fields[field.name] = field;
  const row = document.createElement("div");
  row.className = "field";
  row.dataset.name = field.name;
  const lab = document.createElement("label");
  const name = document.createElement("span");
  name.className = "name";
  name.textContent = label(field);
  lab.title = `${field.flag}: ${field.help}`;
  let input, extra = null;
  const kind = field.kind;
  if (kind === "bool") {
    input = document.createElement("input");
    input.type = "checkbox";
    input.checked = !!field.default;
    lab.append(input, name);
  } else {
    if (kind === "choice" || field.presets) {
      input = document.createElement("select");
      const def = document.createElement("option");
      def.value = "";
      def.textContent = field.default == null ? "(off)" : `${field.default} (default)`;
      input.append(def);
      for (const c of field.choices || field.presets) {
        if (c === field.default) continue;
        const o = document.createElement("option");
        o.value = c; o.textContent = c;
        input.append(o);
      }
      if (field.name === "style") {
        const o = document.createElement("option");
        o.value = "__file__"; o.textContent = "file…";
        input.append(o);
        extra = document.createElement("input");
        extra.type = "file"; extra.accept = ".toml"; extra.hidden = true;
        input.addEventListener("change", () => { extra.hidden = input.value !== "__file__"; });
        extra.addEventListener("change", async () => {
          const file = extra.files[0];
          row.uploaded = file ? { name: file.name, toml: await file.text() } : null;
          optionChanged();
        });
      }
    } else {
      input = document.createElement("input");
      if (kind === "int" || kind === "float") {
        input.type = "number";
        input.step = kind === "int" ? "1" : "any";
        if (field.minimum != null) input.min = field.minimum;
        if (field.maximum != null) input.max = field.maximum;
      } else {
        input.type = "text";
      }
      input.placeholder = field.default == null ? "" : String(field.default);
      if (hasConst(field)) {
        const on = document.createElement("input");
        on.type = "checkbox";
        on.className = "on";
        on.title = `turn ${field.flag} on`;
        lab.append(on);
        on.addEventListener("change", optionChanged);
        input.placeholder = "default";
      }
      if (kind === "vec3") input.placeholder = field.name === "light_camera" ? "-0.5,0.6,0.8" : "x,y,z";
      if (kind === "floats") input.placeholder = "a,b,...";
      if (kind === "widths") input.placeholder = "silhouette=1.5,crease=0.7";
    }
    const unitEl = document.createElement("span");
    unitEl.className = "unit";
    unitEl.textContent = field.unit === "degrees" ? "°" : field.unit;
    lab.append(name, input, unitEl);
  }
  input.className = (input.className + " value").trim();
  input.addEventListener("change", optionChanged);
  row.append(lab);
  if (extra) row.append(extra);
  if (field.kind === "vec3" && field.name === "light_camera") row.append(lightSphere(input));
  const help = document.createElement("div");
  help.className = "help";
  // a bool that is on by default: its flag turns it off, and its help says what that does
  help.textContent = field.kind === "bool" && field.default === true ? `unchecked (${field.flag}): ${field.help}` : field.help;
  const err = document.createElement("div");
  err.className = "err";
  row.append(help, err);
  return row;
}

// A light direction in the camera frame (x right, y up, z towards the viewer), dragged on a sphere.
function lightSphere(input) {
  const size = 110, c = document.createElement("canvas");
  c.width = size; c.height = size; c.className = "sphere";
  c.title = "drag to set the light direction (camera frame)";
  const ctx = c.getContext("2d");
  const parse = () => {
    const v = (input.value || input.placeholder).split(",").map(Number);
    return v.length === 3 && v.every(Number.isFinite) && norm(v) > 0 ? unit(v) : [-0.5, 0.6, 0.8];
  };
  const paint = () => {
    const L = parse(), r = size / 2 - 4;
    const img = ctx.createImageData(size, size);
    for (let j = 0; j < size; j++) for (let i = 0; i < size; i++) {
      const x = (i + 0.5 - size / 2) / r, y = (size / 2 - j - 0.5) / r, q = x * x + y * y;
      const k = 4 * (j * size + i);
      if (q > 1) { img.data[k + 3] = 0; continue; }
      const z = Math.sqrt(1 - q), d = Math.max(0, x * L[0] + y * L[1] + z * L[2]);
      const g = 40 + 200 * d;
      img.data[k] = g; img.data[k + 1] = g; img.data[k + 2] = g + 10; img.data[k + 3] = 255;
    }
    ctx.putImageData(img, 0, 0);
    ctx.beginPath();
    ctx.arc(size / 2 + L[0] * r, size / 2 - L[1] * r, 4, 0, 2 * Math.PI);
    ctx.strokeStyle = L[2] >= 0 ? "#d33" : "#36c"; ctx.lineWidth = 2; ctx.stroke();
  };
  const pick = (e) => {
    const rect = c.getBoundingClientRect(), r = (size / 2 - 4) * rect.width / size;
    let x = (e.clientX - rect.left - rect.width / 2) / r, y = -(e.clientY - rect.top - rect.height / 2) / r;
    const q = x * x + y * y;
    if (q > 1) { x /= Math.sqrt(q); y /= Math.sqrt(q); }
    const z = Math.sqrt(Math.max(0, 1 - x * x - y * y));
    input.value = [x, y, z].map((v) => +v.toFixed(3)).join(",");
    paint();
  };
  let dragging = false;
  c.addEventListener("pointerdown", (e) => { dragging = true; c.setPointerCapture(e.pointerId); pick(e); });
  c.addEventListener("pointermove", (e) => { if (dragging) pick(e); });
  c.addEventListener("pointerup", () => { if (dragging) { dragging = false; optionChanged(); } });
  input.addEventListener("input", paint);
  input.addEventListener("change", paint);
  paint();
  return c;
}

// The options that differ from their defaults, as the server expects them.
function collectOptions() {
  const out = {};
  for (const row of document.querySelectorAll("#groups .field")) {
    const field = state.fields[row.dataset.name];
    const input = row.querySelector(".value");
    let value;
    if (field.kind === "bool") {
      if (input.checked === !!field.default) continue;
      value = input.checked;
    } else if (hasConst(field)) {
      if (!row.querySelector(".on").checked) continue;
      value = input.value.trim() || true;
    } else {
      const text = input.value.trim();
      if (text === "") continue;
      if (field.name === "style" && text === "__file__") {
        if (!row.uploaded) continue;
        value = row.uploaded;
      } else if (field.kind === "int" || field.kind === "float") {
        value = Number(text);
        if (!Number.isFinite(value)) value = text;   // the server says what is wrong
      } else {
        value = text;
      }
    }
    out[field.name] = value;
  }
  return out;
}

function setOptions(options) {       // start values (from the command line)
  for (const [name, value] of Object.entries(options || {})) {
    const row = document.querySelector(`#groups .field[data-name="${name}"]`);
    if (!row) continue;
    const field = state.fields[name], input = row.querySelector(".value");
    if (field.presets && typeof value === "string" && !field.presets.includes(value)) {
      const o = document.createElement("option");     // a style file given on the command line
      o.value = value; o.textContent = value.split(/[\\/]/).pop();
      input.append(o);
    }
    if (field.kind === "bool") input.checked = !!value;
    else if (hasConst(field)) { row.querySelector(".on").checked = value !== false && value != null; if (typeof value === "string" && value !== field.const) input.value = value; }
    else if (field.kind === "widths") input.value = value.map(([layer, w]) => `${layer}=${w}`).join(",");
    else input.value = Array.isArray(value) ? value.join(",") : String(value);
    input.dispatchEvent(new Event("input"));
  }
}
window.studio.setOption = (name, value) => { setOptions({ [name]: value }); optionChanged(); };

function optionChanged() {
  overlay.classList.add("stale");
  scheduleRender(OPTION_MS);
}

// ------------------------------------------------------------------ rendering
function scheduleRender(ms) {
  clearTimeout(state.timer);
  state.timer = setTimeout(requestRender, ms);
}

function showError(message, field) {
  for (const row of document.querySelectorAll(".field.invalid")) {
    row.classList.remove("invalid");
    row.querySelector(".err").textContent = "";
  }
  const box = $("error");
  if (!message) { box.hidden = true; box.textContent = ""; return; }
  const row = field && document.querySelector(`#groups .field[data-name="${field}"]`);
  if (row) {
    row.classList.add("invalid");
    row.querySelector(".err").textContent = message;
    row.closest("details").open = true;
  }
  box.hidden = false;
  box.textContent = message;
}

function setStatus(kind, text) {
  document.body.dataset.state = kind;
  $("status-text").textContent = text;
}

let tick = null;
async function requestRender() {
  if (!state.camera) return;
  const seq = ++state.seq;
  const options = collectOptions();
  const camera = state.camera;
  state.started = performance.now();
  setStatus("busy", "drawing…");
  clearInterval(tick);
  tick = setInterval(() => {
    if (document.body.dataset.state === "busy") $("status-text").textContent = `drawing… ${((performance.now() - state.started) / 1000).toFixed(1)} s`;
  }, 200);
  let r;
  try {
    r = await api("/api/render", { mesh: state.mesh, camera, options });
  } catch (e) {
    if (seq === state.seq) { clearInterval(tick); setStatus("error", "server unreachable"); showError(String(e)); }
    return;
  }
  if (seq !== state.seq || r.status === 409) return;    // a newer request is on its way
  clearInterval(tick);
  if (!r.ok) {
    setStatus("error", "error");
    showError(r.data.error || `HTTP ${r.status}`, r.data.field);
    return;
  }
  showError(null);
  const d = r.data;
  state.last = { ...d, options, sentCamera: camera };
  overlay.innerHTML = d.svg;
  applyLayers(d.layers);
  overlay.classList.remove("stale");
  $("command").value = d.command;
  const took = `${d.seconds.toFixed(2)} s`;
  setStatus("idle", d.seconds === 0 ? "drawn (cached)" : `drawn in ${took}`);
  state.renders += 1;
  document.body.dataset.renders = String(state.renders);
}

function applyLayers(layers) {
  const box = $("layers");
  box.textContent = "";
  for (const layer of layers) {
    const lab = document.createElement("label");
    const cb = document.createElement("input");
    cb.type = "checkbox";
    cb.dataset.layer = layer.name;
    cb.checked = !state.hiddenLayers.has(layer.name);
    cb.addEventListener("change", () => {
      if (cb.checked) state.hiddenLayers.delete(layer.name); else state.hiddenLayers.add(layer.name);
      showLayers();
    });
    const count = document.createElement("span");
    count.className = "count";
    count.textContent = `(${layer.count})`;
    lab.append(cb, document.createTextNode(layer.name), count);
    box.append(lab);
  }
  showLayers();
}

function showLayers() {
  const svg = overlay.querySelector("svg");
  if (!svg) return;
  for (const g of svg.children) {
    if (g.tagName !== "g" || !g.id.startsWith("layer-")) continue;
    g.style.display = state.hiddenLayers.has(g.id.slice(6)) ? "none" : "";
  }
}
window.studio.setLayer = (name, visible) => {
  if (visible) state.hiddenLayers.delete(name); else state.hiddenLayers.add(name);
  const cb = document.querySelector(`#layers input[data-layer="${name}"]`);
  if (cb) cb.checked = visible;
  showLayers();
};

// ------------------------------------------------------------------ exports
function download(blob, filename) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = filename;
  document.body.append(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

function shownSvgText() {   // the server's bytes, less the layers turned off here
  const last = state.last;
  if (!state.hiddenLayers.size) return last.svg;
  const doc = new DOMParser().parseFromString(last.svg, "image/svg+xml");
  for (const g of [...doc.documentElement.children]) {
    if (g.tagName === "g" && g.id.startsWith("layer-") && state.hiddenLayers.has(g.id.slice(6))) g.remove();
  }
  return new XMLSerializer().serializeToString(doc);
}
window.studio.shownSvgText = shownSvgText;

async function exportKind(kind) {
  const last = state.last;
  if (!last) return;
  const stem = state.meshInfo.name.replace(/\.[^.]*$/, "");
  if (kind === "svg") return download(new Blob([shownSvgText()], { type: "image/svg+xml" }), `${stem}.svg`);
  const resp = await api("/api/export", { mesh: state.mesh, camera: last.sentCamera, options: last.options, kind }, true);
  if (!resp.ok) {
    let msg = `HTTP ${resp.status}`;
    try { msg = (await resp.json()).error || msg; } catch (e) { /* not JSON */ }
    return showError(msg);
  }
  const name = /filename="([^"]+)"/.exec(resp.headers.get("Content-Disposition") || "");
  download(await resp.blob(), name ? name[1] : `${stem}-${kind}`);
}
window.studio.exportKind = exportKind;

// ------------------------------------------------------------------ start
async function start() {
  const r = await api("/api/session");
  if (!r.ok) { setStatus("error", r.data.error); return; }
  state.info = r.data;
  if (location.search.includes("token=")) history.replaceState(null, "", location.pathname);
  const sel = $("mesh");
  r.data.meshes.forEach((m, i) => {
    const o = document.createElement("option");
    o.value = i; o.textContent = `${m.name} (${m.faces.toLocaleString()} faces)`;
    sel.append(o);
  });
  sel.hidden = r.data.meshes.length < 2;
  sel.addEventListener("change", async () => { await loadMesh(+sel.value); namedView("iso"); });
  for (const v of r.data.views) {
    const b = document.createElement("button");
    b.textContent = v;
    b.addEventListener("click", () => namedView(v));
    $("views").append(b);
  }
  $("ortho").addEventListener("change", (e) => toggleOrtho(e.target.checked));
  $("fov").addEventListener("change", (e) => {
    const v = Number(e.target.value);
    if (v > 0 && v < 180) setCamera({ ...state.camera, fov_deg: v });
  });
  $("ortho-height").addEventListener("change", (e) => {
    const v = Number(e.target.value);
    if (v > 0) setCamera({ ...state.camera, ortho_height: v });
  });
  for (const id of ["width", "height"]) {
    $(id).addEventListener("change", () => {
      const w = Math.round(Number($("width").value)), h = Math.round(Number($("height").value));
      const lim = state.info.limits;
      if (w >= 16 && h >= 16 && w <= lim.max_side && h <= lim.max_side && w * h <= lim.max_pixels) {
        setCamera({ ...state.camera, width: w, height: h });
      } else {
        showError(`image size must be 16 to ${lim.max_side} pixels a side and at most ${lim.max_pixels} pixels in all`);
      }
    });
  }
  $("export-svg").addEventListener("click", () => exportKind("svg"));
  $("export-final").addEventListener("click", () => exportKind("final"));
  $("export-png").addEventListener("click", () => exportKind("png"));
  $("export-pdf").addEventListener("click", () => exportKind("pdf"));
  $("export-dxf").addEventListener("click", () => exportKind("dxf"));
  $("export-camera").addEventListener("click", () => exportKind("camera"));
  $("copy-command").addEventListener("click", async () => {
    const t = $("command");
    try { await navigator.clipboard.writeText(t.value); } catch (e) { t.select(); document.execCommand("copy"); }
  });
  buildPanel(r.data.groups);
  setOptions(r.data.options);
  await loadMesh(0);
  setCamera(r.data.camera, { render: false });
  requestRender();
}

start().catch((e) => { setStatus("error", String(e)); showError(String(e)); });
