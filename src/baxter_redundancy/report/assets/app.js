// baxter-redundancy report: 3D views (three.js) and canvas plots at one time cursor.
// Reads the JSON in <script id="report-data">; computes no kinematics (capsule end points come
// precomputed from baxter_redundancy.geometry.link_capsules). Frame: Baxter's body frame {B}, z up.
import * as THREE from 'three';
import { OrbitControls } from 'three-orbit';

const R = JSON.parse(document.getElementById('report-data').textContent);
const state = { run: 0, frame: 0, playing: false, speed: 1, search: 0, sm: 0, smIndex: 0, renders: 0 };
window.reportState = state;
const COLORS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#8c564b', '#e377c2', '#17becf'];
const ARM_COLOR = { left: 0x3b78c2, right: 0xc24b3b };
const OTHER_ARM_COLOR = 0x2a8f86;  // teal: apart from the grey body and the orange obstacles
const PLAN_COLOR = 0x9467bd, STOP_COLOR = 0xe08a00;  // a planned run's elbow path and its stops

function el(tag, attrs = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'text') e.textContent = v; else if (k.startsWith('on')) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
  }
  for (const c of kids) e.append(c);
  return e;
}

// ------------------------------------------------------------------ 3D viewer
class Viewer {
  constructor(parent, w = 560, h = 460) {
    this.canvas = el('canvas', { class: 'view3d', width: w, height: h });
    parent.append(this.canvas);
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setSize(w, h, false);
    this.renderer.setClearColor(0xf7f7f4);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, w / h, 0.01, 30);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(2.6, -1.6, 1.6);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.target.set(0.5, 0, 0.3);
    this.controls.addEventListener('change', () => this.render());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x666655, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4); sun.position.set(2, -3, 4); this.scene.add(sun);
    const grid = new THREE.GridHelper(3, 15, 0xbbbbbb, 0xdddddd); grid.rotation.x = Math.PI / 2; grid.position.z = -0.9;
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.25));  // {B}: x red, y green, z blue
    this.dynamic = new THREE.Group(); this.scene.add(this.dynamic);
    this.capsules = []; this.shapes = [];
    this.cyl = new THREE.CylinderGeometry(1, 1, 1, 18, 1, true);
    this.ball = new THREE.SphereGeometry(1, 18, 12);
  }
  clear() {
    this.dynamic.clear(); this.capsules = []; this.shapes = [];
  }
  addCapsule(radius, color, opacity = 1) {
    const mat = new THREE.MeshStandardMaterial({ color, roughness: 0.55, metalness: 0.1, transparent: opacity < 1, opacity });
    const g = new THREE.Group();
    const body = new THREE.Mesh(this.cyl, mat), e1 = new THREE.Mesh(this.ball, mat), e2 = new THREE.Mesh(this.ball, mat);
    e1.scale.setScalar(radius); e2.scale.setScalar(radius);
    g.add(body, e1, e2); this.dynamic.add(g);
    const c = { body, e1, e2, radius };
    this.capsules.push(c);
    return c;
  }
  static place(c, a, b) {
    const A = new THREE.Vector3(...a), B = new THREE.Vector3(...b), d = B.clone().sub(A), L = d.length();
    c.e1.position.copy(A); c.e2.position.copy(B);
    c.body.position.copy(A).add(B).multiplyScalar(0.5);
    c.body.scale.set(c.radius, Math.max(L, 1e-6), c.radius);
    if (L > 1e-9) c.body.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.divideScalar(L));
  }
  addShape(s) {
    const mat = new THREE.MeshStandardMaterial({ color: s.color || '#888888', roughness: 0.6, transparent: true, opacity: 0.85 });
    let obj;
    if (s.kind === 'sphere') { obj = new THREE.Mesh(this.ball, mat); obj.scale.setScalar(s.radius); }
    else if (s.kind === 'box') {
      obj = new THREE.Mesh(new THREE.BoxGeometry(...s.size), mat);
      if (s.rotation) {
        const r = s.rotation, m = new THREE.Matrix4();
        m.set(r[0][0], r[0][1], r[0][2], 0, r[1][0], r[1][1], r[1][2], 0, r[2][0], r[2][1], r[2][2], 0, 0, 0, 0, 1);
        obj.quaternion.setFromRotationMatrix(m);
      }
    } else if (s.kind === 'capsule') {
      const c = this.addCapsule(s.radius, s.color || '#888888', 0.85);
      this.shapes.push({ s, capsule: c });
      this.placeShape(this.shapes[this.shapes.length - 1], 0);
      return;
    } else return;
    this.dynamic.add(obj);
    const entry = { s, obj };
    this.shapes.push(entry);
    this.placeShape(entry, 0);
  }
  placeShape(e, k) {
    const s = e.s;
    if (s.kind === 'capsule') {
      const a = s.as ? s.as[Math.min(k, s.as.length - 1)] : s.a, b = s.bs ? s.bs[Math.min(k, s.bs.length - 1)] : s.b;
      Viewer.place(e.capsule, a, b);
    } else {
      const c = s.centers ? s.centers[Math.min(k, s.centers.length - 1)] : s.center;
      e.obj.position.set(...c);
    }
  }
  addLine(points, color, dashed = false) {
    const g = new THREE.BufferGeometry().setFromPoints(points.map((p) => new THREE.Vector3(...p)));
    const mat = dashed ? new THREE.LineDashedMaterial({ color, dashSize: 0.015, gapSize: 0.01 }) : new THREE.LineBasicMaterial({ color });
    const line = new THREE.Line(g, mat);
    if (dashed) line.computeLineDistances();
    this.dynamic.add(line);
    return line;
  }
  addMarker(color, r = 0.012) {
    const m = new THREE.Mesh(this.ball, new THREE.MeshBasicMaterial({ color }));
    m.scale.setScalar(r); this.dynamic.add(m); return m;
  }
  fit(points) {  // aim at the middle of the points, from the front right, far enough to see them all
    const box = new THREE.Box3();
    for (const p of points) box.expandByPoint(new THREE.Vector3(...p));
    if (box.isEmpty()) return;
    const c = box.getCenter(new THREE.Vector3()), r = Math.max(0.3, box.getSize(new THREE.Vector3()).length() / 2);
    const d = r / Math.sin((this.camera.fov * Math.PI) / 360);
    this.controls.target.copy(c);
    this.camera.position.copy(c).add(new THREE.Vector3(0.75, -0.5, 0.45).normalize().multiplyScalar(d * 0.85));
    this.controls.update();
  }
  render() { this.renderer.render(this.scene, this.camera); state.renders++; }
}

function armPoints(arm, every = 10) {
  const pts = [];
  for (let k = 0; k < arm.a.length; k += every) { pts.push(...arm.a[k], ...arm.b[k]); }
  return pts;
}
function shapePoints(s) {
  const c = s.center || s.a || (s.centers || s.as || [[0, 0, 0]])[0], r = s.radius || Math.max(...(s.size || [0])) / 2;
  return [c.map((v) => v - r), c.map((v) => v + r)];
}

// an arm drawn from precomputed capsule ends: arm.a[k][i], arm.b[k][i] (frame k, capsule i)
class ArmView {
  constructor(viewer, arm, opacity = 1) {
    this.arm = arm;
    const color = ARM_COLOR[arm.side] ?? OTHER_ARM_COLOR;  // Baxter's sides, else any robot's arm
    this.caps = arm.radius.map((r) => viewer.addCapsule(r, color, opacity));
  }
  set(k) {
    const n = this.arm.a.length, f = Math.max(0, Math.min(n - 1, k));
    this.caps.forEach((c, i) => Viewer.place(c, this.arm.a[f][i], this.arm.b[f][i]));
  }
}

// ------------------------------------------------------------------ 2D plots (canvas)
function niceTicks(lo, hi, n = 5) {
  if (!(hi > lo)) { hi = lo + 1; }
  const span = hi - lo, step0 = span / n, mag = 10 ** Math.floor(Math.log10(step0));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0) || mag * 10;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-12 * span; v += step) out.push(+v.toPrecision(12));
  return out;
}
function fmt(v) { const a = Math.abs(v); return a !== 0 && (a < 1e-3 || a >= 1e4) ? v.toExponential(1) : +v.toPrecision(4) + ''; }

// spec: {title, x:[...], series:[{y, color, label, dash}], hlines:[{y, color, label}], vlines:[{x, label}],
//        ylim:[lo, hi], bars:{edges, counts}, logy, xlabel}
class Plot {
  constructor(parent, spec, w = 520, h = 170) {
    this.spec = spec;
    this.canvas = el('canvas', { class: 'plot', width: w, height: h });
    parent.append(this.canvas);
    this.cursor = null;
    this.draw();
  }
  range() {
    const s = this.spec;
    let xs = s.x, lo = Infinity, hi = -Infinity;
    if (s.bars) { xs = s.bars.edges; for (const c of s.bars.counts) if (c > 0) { const v = s.logy ? Math.log10(c) : c; lo = Math.min(lo, v); hi = Math.max(hi, v); } lo = s.logy ? Math.floor(lo) : 0; }
    for (const se of s.series || []) for (const v of se.y) if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    for (const l of s.hlines || []) { lo = Math.min(lo, l.y); hi = Math.max(hi, l.y); }
    if (s.ylim) [lo, hi] = s.ylim;
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const pad = 0.06 * (hi - lo);
    return { x0: xs[0], x1: xs[xs.length - 1], y0: s.ylim ? lo : lo - pad, y1: s.ylim ? hi : hi + pad };
  }
  draw() {
    const s = this.spec, c = this.canvas, g = c.getContext('2d'), W = c.width, H = c.height;
    const L = 56, Rm = 10, T = 20, B = 30, r = this.range();
    const X = (x) => L + ((x - r.x0) / (r.x1 - r.x0 || 1)) * (W - L - Rm);
    const Y = (y) => H - B - ((y - r.y0) / (r.y1 - r.y0)) * (H - T - B);
    this.X = X;
    g.clearRect(0, 0, W, H); g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    g.font = '11px sans-serif'; g.fillStyle = '#222'; g.fillText(s.title || '', L, 13);
    g.strokeStyle = '#e3e3e3'; g.lineWidth = 1; g.fillStyle = '#555';
    for (const v of niceTicks(r.y0, r.y1, 4)) { g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(W - Rm, Y(v)); g.stroke(); g.fillText(s.logy ? '1e' + v : fmt(v), 4, Y(v) + 4); }
    for (const v of niceTicks(r.x0, r.x1, 6)) { g.beginPath(); g.moveTo(X(v), T); g.lineTo(X(v), H - B); g.stroke(); g.fillText(fmt(v), X(v) - 8, H - B + 13); }
    g.fillText(s.xlabel || '', W - Rm - 60, H - 3);
    g.save(); g.beginPath(); g.rect(L, T, W - L - Rm, H - T - B); g.clip();
    if (s.bars) {
      g.fillStyle = '#4a7fb5';
      s.bars.counts.forEach((n, i) => {
        if (n <= 0) return;
        const v = s.logy ? Math.log10(n) : n, x0 = X(s.bars.edges[i]), x1 = X(s.bars.edges[i + 1]);
        g.fillRect(x0, Y(v), Math.max(1, x1 - x0 - 0.5), Y(r.y0) - Y(v));
      });
    }
    for (const l of s.hlines || []) { g.strokeStyle = l.color || '#999'; g.setLineDash([5, 4]); g.beginPath(); g.moveTo(L, Y(l.y)); g.lineTo(W - Rm, Y(l.y)); g.stroke(); g.setLineDash([]); }
    for (const v of s.vlines || []) { g.strokeStyle = v.color || '#e08a00'; g.beginPath(); g.moveTo(X(v.x), T); g.lineTo(X(v.x), H - B); g.stroke(); }
    for (const se of s.series || []) {
      g.strokeStyle = se.color; g.lineWidth = se.width || 1.4; g.setLineDash(se.dash ? [4, 3] : []); g.beginPath();
      let pen = false;
      se.y.forEach((v, i) => { if (v === null || !isFinite(v)) { pen = false; return; } const px = X(s.x[i]), py = Y(v); if (pen) g.lineTo(px, py); else g.moveTo(px, py); pen = true; });
      g.stroke(); g.setLineDash([]);
    }
    g.restore();
    g.font = '10px sans-serif'; let lx = L + g.measureText(s.title || '').width * 1.15 + 16;
    for (const se of (s.series || []).filter((q) => q.label)) { g.fillStyle = se.color; g.fillRect(lx, 6, 10, 3); g.fillStyle = '#333'; g.fillText(se.label, lx + 13, 11); lx += 18 + g.measureText(se.label).width; }
    this.base = g.getImageData(0, 0, W, H);
    this.bounds = { L, T, B, H, W, Rm };
  }
  setCursor(x) {
    const g = this.canvas.getContext('2d'), b = this.bounds;
    g.putImageData(this.base, 0, 0);
    g.strokeStyle = '#000'; g.lineWidth = 1; g.beginPath(); g.moveTo(this.X(x), b.T); g.lineTo(this.X(x), b.H - b.B); g.stroke();
    this.cursor = x;
  }
  onClick(f) {  // f(x): a click on the plot moves the cursor there
    this.canvas.addEventListener('click', (ev) => {
      const rect = this.canvas.getBoundingClientRect(), px = ((ev.clientX - rect.left) / rect.width) * this.canvas.width, r = this.range(), b = this.bounds;
      f(r.x0 + ((px - b.L) / (b.W - b.L - b.Rm)) * (r.x1 - r.x0));
    });
  }
}

// ------------------------------------------------------------------ runs
function nearest(xs, x) { let lo = 0, hi = xs.length - 1; while (hi - lo > 1) { const m = (lo + hi) >> 1; if (xs[m] <= x) lo = m; else hi = m; } return x - xs[lo] <= xs[hi] - x ? lo : hi; }

function runsSection(main) {
  const sec = el('section', { id: 'runs' }, el('h2', { text: 'Runs: the motion and its plots at one time cursor' }));
  main.append(sec);
  const pick = el('select', { id: 'run-select' });
  R.runs.forEach((r, i) => pick.append(el('option', { value: i, text: `${r.name}${r.summary.ok ? '' : ' (FAILED)'}` })));
  const play = el('button', { id: 'play', text: 'play' });
  const speed = el('select', { id: 'speed' });
  [0.25, 0.5, 1, 2, 4].forEach((v) => speed.append(el('option', { value: v, text: `${v}x`, ...(v === 1 ? { selected: '' } : {}) })));
  const slider = el('input', { id: 'time', type: 'range', min: 0, max: 1, value: 0, step: 1 });
  const label = el('span', { id: 'time-label', class: 'mono' });
  sec.append(el('div', { class: 'controls' }, 'run ', pick, play, ' speed ', speed, slider, label));
  const row = el('div', { class: 'row' }); sec.append(row);
  const left = el('div', { class: 'col' }), right = el('div', { class: 'col plots' }); row.append(left, right);
  const viewer = new Viewer(left);
  const info = el('div', { class: 'info mono', id: 'run-info' }); left.append(info);
  let arms = [], marker = null, plots = [], shapes = [];

  function load(i) {
    state.run = i; state.frame = 0;
    const r = R.runs[i];
    viewer.clear(); right.innerHTML = '';
    arms = r.arms.map((a) => new ArmView(viewer, a, a.static ? 0.45 : 1));
    r.scene.forEach((s) => viewer.addShape(s));
    viewer.addLine(r.path_desired, 0x111111, true);
    viewer.addLine(r.path_actual, 0x2ca02c);
    marker = viewer.addMarker(0x111111);
    // a planned run's plan: its elbow path (purple) and its stops for reconfiguration (orange balls)
    state.plan = null;
    if (r.plan) {
      // drawn over the arm (the elbow path runs inside the arm's own capsules)
      const overlay = (o) => { o.material.depthTest = false; o.renderOrder = 10; return o; };
      const line = overlay(viewer.addLine(r.plan.elbow, PLAN_COLOR));
      const stops = r.plan.stops.map((st) => { const m = overlay(viewer.addMarker(STOP_COLOR, 0.03)); m.position.set(...st.elbow); return m; });
      const pos = line.geometry.attributes.position;
      state.plan = { elbow: Array.from({ length: pos.count }, (_, i) => [pos.getX(i), pos.getY(i), pos.getZ(i)]), stops: stops.map((m) => m.position.toArray()) };
    }
    viewer.fit([...r.arms.flatMap((a) => armPoints(a)), ...r.scene.flatMap(shapePoints), ...(r.plan ? r.plan.elbow : [])]);
    const t = r.t, lim = r.limits, ev = r.events.map((e) => ({ x: e.t }));
    plots = [new Plot(right, { title: 'manipulability w(t)', x: t, series: [{ y: r.series.w, color: COLORS[0] }], vlines: ev, xlabel: 't (s)' })];
    if (r.series.clearance) plots.push(new Plot(right, { title: 'clearance: min link-obstacle distance (m)', x: t, series: [{ y: r.series.clearance, color: COLORS[1] }], hlines: [{ y: 0, color: '#d62728' }], vlines: ev, xlabel: 't (s)' }));
    const frac = (v, lo, hi) => v.map((x) => (x - lo) / (hi - lo));
    plots.push(new Plot(right, { title: 'joint angles in their limits: (q - lower) / (upper - lower)', x: t, ylim: [-0.05, 1.05], hlines: [{ y: 0, color: '#d62728' }, { y: 1, color: '#d62728' }], series: r.series.q.map((q, j) => ({ y: frac(q, lim.lower[j], lim.upper[j]), color: COLORS[j], label: lim.joint_names[j].split('_')[1] })), vlines: ev, xlabel: 't (s)' }));
    plots.push(new Plot(right, { title: 'joint speeds against their limits: qdot / limit', x: t, ylim: [-1.05, 1.05], hlines: [{ y: -1, color: '#d62728' }, { y: 1, color: '#d62728' }], series: r.series.qdot.map((q, j) => ({ y: q.map((v) => v / lim.velocity[j]), color: COLORS[j] })), vlines: ev, xlabel: 't (s)' }));
    plots.forEach((p) => p.onClick((x) => setFrame(nearest(t, x))));
    const s = r.summary, evs = r.events.length ? r.events.map((e) => `t=${e.t}s ${e.kind}${e.joint >= 0 ? ' j' + (e.joint + 1) : ''}`).join('; ') : 'none';
    info.textContent = `k1 = ${s.k1}  min w = ${s.min_w}  max path error = ${s.max_path_error_mm} mm` + (s.min_clearance_mm !== null ? `  min clearance = ${s.min_clearance_mm} mm` : '') + `  ${s.ok ? 'ok' : 'FAILED (' + s.reason + ')'}\nevents: ${evs}\n${!r.arms[1] ? `${r.arms[0].side} arm drawn ${r.arms[0].drawn === 'joint origins' ? 'through its joint origins' : 'from its capsules'}` : r.arms[1].static ? `${r.arms[1].side} arm (light) rests at its ${r.arms[1].static} pose (a run records one arm)` : `${r.arms[1].side} arm: run ${r.arms[1].run}`}; dashed: desired tool path, green: actual` + (r.plan ? `; purple: planned elbow path, orange: its ${r.plan.stops.length} stop(s)${r.plan.stops.map((st) => ` t=${st.t}s for ${st.duration}s`).join(',')}` : '') + `; ${s.shown} of ${s.samples} samples shown`;
    slider.max = t.length - 1;
    setFrame(0);
  }
  function setFrame(k) {
    const r = R.runs[state.run];
    k = Math.max(0, Math.min(r.t.length - 1, k | 0)); state.frame = k;
    arms.forEach((a) => a.set(k));
    viewer.shapes.forEach((e) => viewer.placeShape(e, k));
    marker.position.set(...r.path_desired[k]);
    plots.forEach((p) => p.setCursor(r.t[k]));
    slider.value = k; label.textContent = ` t = ${r.t[k].toFixed(2)} s / ${r.t[r.t.length - 1].toFixed(2)} s`;
    state.t = r.t[k]; state.tool = r.arms[0].b[k][r.arms[0].b[k].length - 1];
    state.tool2 = r.arms[1] ? r.arms[1].b[Math.min(k, r.arms[1].b.length - 1)][6] : null;
    state.shapes = viewer.shapes.map((e) => (e.obj ? e.obj.position.toArray() : e.capsule.e1.position.toArray()));
    viewer.render();
  }
  let last = null, clock = 0;
  function tick(now) {
    if (!state.playing) return;
    const r = R.runs[state.run];
    if (last !== null) clock += ((now - last) / 1000) * state.speed;
    last = now;
    const t1 = r.t[r.t.length - 1];
    if (clock > t1) clock = 0;  // loop
    setFrame(nearest(r.t, r.t[0] + clock));
    requestAnimationFrame(tick);
  }
  play.addEventListener('click', () => {
    state.playing = !state.playing; play.textContent = state.playing ? 'pause' : 'play';
    if (state.playing) { const r = R.runs[state.run]; clock = r.t[state.frame] - r.t[0]; last = null; requestAnimationFrame(tick); }
  });
  speed.addEventListener('change', () => { state.speed = +speed.value; });
  slider.addEventListener('input', () => setFrame(+slider.value));
  pick.addEventListener('change', () => load(+pick.value));
  load(0);
}

// ------------------------------------------------------------------ search
function searchSection(main) {
  const S = R.search;
  const sec = el('section', { id: 'search' }, el('h2', { text: `Global search: ${S.cases.toLocaleString('en')} configurations (${S.step_deg} deg grid, ${S.mode})` }));
  main.append(sec);
  const row = el('div', { class: 'row' }); sec.append(row);
  const left = el('div', { class: 'col' }), right = el('div', { class: 'col plots' }); row.append(left, right);
  const buttons = el('div', { class: 'controls' }); left.append(buttons);
  const viewer = new Viewer(left, 560, 420);
  const info = el('div', { class: 'info mono', id: 'search-info' }); left.append(info);
  let view = null;
  function show(i) {
    state.search = i; viewer.clear();
    const p = S.postures[i]; view = new ArmView(viewer, p.arm); view.set(0);
    if (i === 0) viewer.fit(S.postures.flatMap((q) => armPoints(q.arm)));
    info.textContent = `${p.label}: w = ${p.w}, W = d(6) w = ${p.volume}\nq (deg) = [${p.q_deg.join(', ')}]` + (i === 1 && S.singularity ? `\n${S.singularity}` : '');
    viewer.render();
  }
  S.postures.forEach((p, i) => buttons.append(el('button', { id: `posture-${p.label}`, text: `${p.label} posture (w = ${p.w})`, onclick: () => show(i) })));
  const h = S.histogram;
  new Plot(right, { title: `histogram of w over the grid (log count); mean ${S.mean_w}, grid max ${S.grid_max}`, x: [h.edges[0], h.edges[h.edges.length - 1]], bars: h, logy: true, xlabel: 'w' }, 520, 200);
  const maps = el('div', { class: 'maps' }); right.append(maps);
  S.joint_maps.forEach((m) => new Plot(maps, { title: `${m.joint}: best / worst w with the joint fixed`, x: m.deg, series: [{ y: m.best, color: '#2ca02c', label: 'best' }, { y: m.worst, color: '#d62728', label: 'worst' }], xlabel: 'deg' }, 256, 140));
  show(0);
}

// ------------------------------------------------------------------ self-motion
function selfmotionSection(main) {
  const M = R.selfmotion;
  const sec = el('section', { id: 'selfmotion' }, el('h2', { text: 'IK: the self-motion manifold of one tool pose (the hand stays put, the arm moves)' }));
  main.append(sec);
  const pick = el('select', { id: 'sm-select' });
  M.components.forEach((c, i) => pick.append(el('option', { value: i, text: `${c.label} (${c.postures} postures)` })));
  const slider = el('input', { id: 'sm-slider', type: 'range', min: 0, max: 1, value: 0, step: 1 });
  const label = el('span', { class: 'mono', id: 'sm-label' });
  sec.append(el('div', { class: 'controls' }, 'component ', pick, ' posture ', slider, label));
  const row = el('div', { class: 'row' }); sec.append(row);
  const left = el('div', { class: 'col' }), right = el('div', { class: 'col plots' }); row.append(left, right);
  const viewer = new Viewer(left, 560, 420);
  let view = null, plot = null;
  function load(i) {
    state.sm = i; viewer.clear(); right.innerHTML = '';
    const c = M.components[i];
    view = new ArmView(viewer, c.arm);
    viewer.fit(armPoints(c.arm, 5));
    plot = new Plot(right, { title: 'w along the self-motion', x: c.s, series: [{ y: c.w, color: COLORS[0] }], xlabel: 's (rad, joint-space arc length)' }, 520, 200);
    plot.onClick((x) => setIndex(nearest(c.s, x)));
    slider.max = c.s.length - 1;
    setIndex(0);
  }
  function setIndex(k) {
    const c = M.components[state.sm];
    k = Math.max(0, Math.min(c.s.length - 1, k | 0)); state.smIndex = k;
    view.set(k); plot.setCursor(c.s[k]); slider.value = k;
    label.textContent = ` s = ${c.s[k].toFixed(3)} rad, w = ${c.w[k]}, q (deg) = [${c.q_deg[k].join(', ')}]`;
    state.smTool = c.arm.b[k][6]; state.smElbow = c.arm.b[k][3];
    viewer.render();
  }
  slider.addEventListener('input', () => setIndex(+slider.value));
  pick.addEventListener('change', () => load(+pick.value));
  load(0);
}

const main = document.getElementById('main'), nav = document.getElementById('nav');
if (R.runs.length) { runsSection(main); nav.append(el('a', { href: '#runs', text: 'runs' })); }
if (R.search) { searchSection(main); nav.append(el('a', { href: '#search', text: 'search' })); }
if (R.selfmotion) { selfmotionSection(main); nav.append(el('a', { href: '#selfmotion', text: 'self-motion' })); }
if (R.thesis.length) nav.append(el('a', { href: '#thesis', text: 'beside the thesis' }));
state.ready = performance.now();
document.body.dataset.ready = '1';
