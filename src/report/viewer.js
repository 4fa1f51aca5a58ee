// The report's viewer: a small WebGL 1 renderer of the scene, the cable
// and the gripper, a label overlay, and the step panels. Reads the data
// from <script id="data">; sets #status and document.title to OK once
// every pane has drawn, or to the error.
"use strict";

(function () {
  const statusEl = document.getElementById("status");
  function fail(msg) {
    statusEl.textContent = "ERROR: " + msg;
    statusEl.className = "error";
    document.title = "ERROR: " + msg;
  }
  window.onerror = function (msg, src, line) {
    fail(msg + " (line " + line + ")");
  };

  const DATA = JSON.parse(document.getElementById("data").textContent);
  const scene = DATA.scene;

  // ---- small matrix helpers (column-major 4x4) ----
  function mul(a, b) {
    const o = new Float32Array(16);
    for (let c = 0; c < 4; c++)
      for (let r = 0; r < 4; r++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        o[c * 4 + r] = s;
      }
    return o;
  }
  function perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2);
    const o = new Float32Array(16);
    o[0] = f / aspect; o[5] = f; o[10] = (far + near) / (near - far); o[11] = -1;
    o[14] = (2 * far * near) / (near - far);
    return o;
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function scale(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }
  function lookAt(eye, at, up) {
    const z = norm(sub(eye, at)), x = norm(cross(up, z)), y = cross(z, x);
    return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
      -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
  }
  // A pose {position, quaternion [w,x,y,z]} as a matrix, and applied to a point.
  function poseMatrix(p) {
    const [w, x, y, z] = p.quaternion, t = p.position;
    return new Float32Array([
      1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y), 0,
      2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x), 0,
      2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y), 0,
      t[0], t[1], t[2], 1]);
  }
  function apply(m, p) {
    return [m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12],
      m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
      m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14]];
  }

  // ---- meshes built here ----
  // A tube of radius r along the points: triangles with normals.
  function tube(points, r, sides) {
    const pos = [], nrm = [];
    const rings = [];
    let prevU = null;
    for (let i = 0; i < points.length; i++) {
      const a = points[Math.max(0, i - 1)], b = points[Math.min(points.length - 1, i + 1)];
      const t = norm(sub(b, a));
      let u = prevU ? sub(prevU, scale(t, dot(prevU, t))) : cross(t, Math.abs(t[2]) < 0.9 ? [0, 0, 1] : [1, 0, 0]);
      u = norm(u);
      const v = cross(t, u);
      prevU = u;
      const ring = [];
      for (let k = 0; k < sides; k++) {
        const ang = (2 * Math.PI * k) / sides;
        const n = add(scale(u, Math.cos(ang)), scale(v, Math.sin(ang)));
        ring.push([add(points[i], scale(n, r)), n]);
      }
      rings.push(ring);
    }
    for (let i = 0; i + 1 < rings.length; i++)
      for (let k = 0; k < sides; k++) {
        const k2 = (k + 1) % sides;
        for (const [ri, ki] of [[i, k], [i + 1, k], [i + 1, k2], [i, k], [i + 1, k2], [i, k2]]) {
          pos.push(...rings[ri][ki][0]);
          nrm.push(...rings[ri][ki][1]);
        }
      }
    return { pos, nrm };
  }
  // A unit sphere.
  const SPHERE = (function () {
    const pos = [], n = 10, m = 16;
    const pt = (i, j) => {
      const th = (Math.PI * i) / n, ph = (2 * Math.PI * j) / m;
      return [Math.sin(th) * Math.cos(ph), Math.sin(th) * Math.sin(ph), Math.cos(th)];
    };
    for (let i = 0; i < n; i++)
      for (let j = 0; j < m; j++)
        for (const [a, b] of [[i, j], [i + 1, j], [i + 1, j + 1], [i, j], [i + 1, j + 1], [i, j + 1]])
          pos.push(...pt(a, b));
    return { pos, nrm: pos.slice() };
  })();

  const VS = "attribute vec3 p; attribute vec3 n; uniform mat4 mvp; uniform mat4 model;" +
    "uniform vec3 off; uniform float sc; varying vec3 vn;" +
    "void main(){ vec4 w = model*vec4(p*sc+off,1.0); vn = mat3(model)*n; gl_Position = mvp*w; }";
  const FS = "precision mediump float; varying vec3 vn; uniform vec3 color; uniform float alpha; uniform float lit;" +
    "void main(){ vec3 n = normalize(vn); float d = 0.35*max(dot(n, normalize(vec3(-0.4,-0.8,1.0))),0.0)" +
    " + 0.25*max(dot(n, normalize(vec3(0.7,-0.3,0.5))),0.0) + 0.12*abs(n.x) + 0.45;" +
    " vec3 c = mix(color, color*d, lit); gl_FragColor = vec4(c, alpha); }";

  // ---- one pane: a run drawn in its own canvas with its panel ----
  function Pane(root, index) {
    this.root = root;
    this.canvas = root.querySelector("canvas.gl");
    this.overlay = root.querySelector("canvas.labels");
    this.select = root.querySelector("select");
    this.run = null;
    const gl = this.canvas.getContext("webgl", { antialias: true, preserveDrawingBuffer: true });
    if (!gl) throw new Error("no WebGL in this browser");
    this.gl = gl;
    const sh = (type, src) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const prog = gl.createProgram();
    gl.attachShader(prog, sh(gl.VERTEX_SHADER, VS));
    gl.attachShader(prog, sh(gl.FRAGMENT_SHADER, FS));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
    this.prog = prog;
    this.loc = {};
    for (const u of ["mvp", "model", "color", "alpha", "lit", "off", "sc"]) this.loc[u] = gl.getUniformLocation(prog, u);
    this.aP = gl.getAttribLocation(prog, "p");
    this.aN = gl.getAttribLocation(prog, "n");
    this.sceneMesh = this.buffer(scene.positions, scene.normals);
    const lines = [];
    for (const e of scene.edges) lines.push(...e.ends[0], ...e.ends[1]);
    this.edgeMesh = this.buffer(lines, lines.map(() => 0));
    const holes = [];
    for (const h of scene.holes)
      for (let k = 0; k < 4; k++) {
        const k2 = (k + 1) % 4;
        holes.push(...h.corners[k], ...h.corners[k2], ...h.bottom[k], ...h.bottom[k2], ...h.corners[k], ...h.bottom[k]);
      }
    this.holeMesh = this.buffer(holes, holes.map(() => 0));
    this.sphere = this.buffer(SPHERE.pos, SPHERE.nrm);
    const [lo, hi] = scene.bounds;
    this.home = scale(add(lo, hi), 0.5);
    this.target = this.home;
    this.radius = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
    this.az = -1.8; this.el = 0.5; this.dist = 0.9 * this.radius;
    this.drag(index);
    const triangles = [];
    for (let i = 0; i < scene.positions.length; i += 9) triangles.push(scene.positions.slice(i, i + 9));
    this.triangles = triangles;
  }
  Pane.prototype.buffer = function (pos, nrm) {
    const gl = this.gl, b = gl.createBuffer(), nb = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b); gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(pos), gl.STATIC_DRAW);
    gl.bindBuffer(gl.ARRAY_BUFFER, nb); gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(nrm), gl.STATIC_DRAW);
    return { b, nb, count: pos.length / 3 };
  };
  Pane.prototype.drag = function () {
    let last = null;
    this.canvas.addEventListener("mousedown", (e) => { last = [e.clientX, e.clientY]; });
    window.addEventListener("mouseup", () => { last = null; });
    window.addEventListener("mousemove", (e) => {
      if (!last) return;
      this.az -= (e.clientX - last[0]) * 0.01;
      this.el = Math.max(-1.5, Math.min(1.5, this.el + (e.clientY - last[1]) * 0.01));
      last = [e.clientX, e.clientY];
      this.draw();
    });
    this.canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.dist *= Math.exp(e.deltaY * 0.001);
      this.draw();
    });
  };
  Pane.prototype.mesh = function (m, mode, color, alpha, lit, model, off, sc) {
    const gl = this.gl, L = this.loc;
    gl.uniform3fv(L.color, color); gl.uniform1f(L.alpha, alpha); gl.uniform1f(L.lit, lit);
    gl.uniformMatrix4fv(L.model, false, model);
    gl.uniform3fv(L.off, off || [0, 0, 0]); gl.uniform1f(L.sc, sc || 1);
    gl.bindBuffer(gl.ARRAY_BUFFER, m.b); gl.vertexAttribPointer(this.aP, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, m.nb); gl.vertexAttribPointer(this.aN, 3, gl.FLOAT, false, 0, 0);
    gl.drawArrays(mode, 0, m.count);
  };
  // The point looked at: the scene's middle, or the gripper when following it.
  Pane.prototype.aim = function () {
    const st = this.step();
    if (follow.checked && st) {
      this.target = st.gripper;
      this.dist = Math.min(this.dist, 0.5 * this.radius);
    } else if (!follow.checked) {
      this.target = this.home;
    }
  };
  Pane.prototype.eye = function () {
    const c = Math.cos(this.el);
    return add(this.target, scale([c * Math.cos(this.az), c * Math.sin(this.az), Math.sin(this.el)], this.dist));
  };
  Pane.prototype.setRun = function (r) {
    this.run = r;
    this.env = poseMatrix(DATA.runs[r].environment);
    this.select.value = String(r);
  };
  Pane.prototype.step = function () {
    const run = DATA.runs[this.run];
    return run.steps.length ? run.steps[Math.min(current, run.steps.length - 1)] : null;
  };
  // Whether the segment from p toward the eye meets a scene triangle.
  Pane.prototype.hidden = function (p, eye) {
    const d = sub(eye, p), len = Math.hypot(d[0], d[1], d[2]), dir = scale(d, 1 / len);
    const o = add(p, scale(dir, 0.0015));
    for (const t of this.triangles) {
      const a = apply(this.env, [t[0], t[1], t[2]]), b = apply(this.env, [t[3], t[4], t[5]]), c = apply(this.env, [t[6], t[7], t[8]]);
      const e1 = sub(b, a), e2 = sub(c, a), h = cross(dir, e2), det = dot(e1, h);
      if (Math.abs(det) < 1e-12) continue;
      const s = sub(o, a), u = dot(s, h) / det;
      if (u < 0 || u > 1) continue;
      const q = cross(s, e1), v = dot(dir, q) / det;
      if (v < 0 || u + v > 1) continue;
      const tt = dot(e2, q) / det;
      if (tt > 1e-6 && tt < len) return true;
    }
    return false;
  };
  Pane.prototype.draw = function () {
    const gl = this.gl, w = this.canvas.width, h = this.canvas.height;
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.97, 0.97, 0.98, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(this.prog);
    gl.enableVertexAttribArray(this.aP); gl.enableVertexAttribArray(this.aN);
    this.aim();
    const eye = this.eye();
    const proj = perspective(0.6, w / h, this.radius * 0.02, this.radius * 10);
    const view = lookAt(eye, this.target, [0, 0, 1]);
    const mvp = mul(proj, view);
    this.mvp = mvp;
    gl.uniformMatrix4fv(this.loc.mvp, false, mvp);
    const I = poseMatrix({ position: [0, 0, 0], quaternion: [1, 0, 0, 0] });
    gl.enable(gl.POLYGON_OFFSET_FILL); gl.polygonOffset(1, 1);
    this.mesh(this.sceneMesh, gl.TRIANGLES, [0.72, 0.76, 0.84], 1, 1, this.env);
    gl.disable(gl.POLYGON_OFFSET_FILL);
    this.mesh(this.edgeMesh, gl.LINES, [0.2, 0.22, 0.3], 1, 0, this.env);
    this.mesh(this.holeMesh, gl.LINES, [0.85, 0.1, 0.1], 1, 0, this.env);
    const st = this.step();
    if (st) {
      const pts = [];
      for (let i = 0; i < st.cable.length; i += 3) pts.push([st.cable[i], st.cable[i + 1], st.cable[i + 2]]);
      const t = tube(pts, scene.cable_radius, 8);
      const tm = this.buffer(t.pos, t.nrm);
      this.mesh(tm, gl.TRIANGLES, [0.93, 0.45, 0.1], 1, 1, I);
      gl.deleteBuffer(tm.b); gl.deleteBuffer(tm.nb);
      // The ends: V_S green, V_E blue.
      this.mesh(this.sphere, gl.TRIANGLES, [0.1, 0.6, 0.2], 1, 1, I, pts[0], scene.cable_radius * 1.6);
      this.mesh(this.sphere, gl.TRIANGLES, [0.15, 0.3, 0.9], 1, 1, I, pts[pts.length - 1], scene.cable_radius * 1.6);
      gl.enable(gl.BLEND); gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA); gl.depthMask(false);
      this.mesh(this.sphere, gl.TRIANGLES, [0.35, 0.35, 0.4], 0.22, 1, I, st.gripper, scene.gripper_radius);
      gl.depthMask(true); gl.disable(gl.BLEND);
    }
    this.labels(eye, st);
  };
  Pane.prototype.labels = function (eye, st) {
    const cv = this.overlay, ctx = cv.getContext("2d");
    ctx.clearRect(0, 0, cv.width, cv.height);
    const named = new Set();
    if (st) for (const m of st.situation.matchAll(/\/([A-Z][0-9A-Za-z_]*)/g)) named.add(m[1]);
    const shown = { face: true, edge: showEdges.checked, vertex: showVertices.checked, hole: true };
    ctx.font = "11px sans-serif";
    for (const l of scene.labels) {
      const hot = named.has(l.name);
      if (!shown[l.kind] && !hot) continue;
      const p = apply(this.env, l.at);
      if (this.hidden(p, eye)) continue;
      const m = this.mvp, x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12], y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
      const wc = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
      if (wc <= 0) continue;
      const sx = (x / wc * 0.5 + 0.5) * cv.width, sy = (0.5 - y / wc * 0.5) * cv.height;
      ctx.font = (hot ? "bold 14px" : l.kind === "face" ? "12px" : "10px") + " sans-serif";
      const tw = ctx.measureText(l.name).width;
      ctx.fillStyle = hot ? "rgba(255,240,160,0.95)" : "rgba(255,255,255,0.75)";
      ctx.fillRect(sx - tw / 2 - 2, sy - 8, tw + 4, 15);
      ctx.fillStyle = hot ? "#a00" : l.kind === "hole" ? "#c00" : l.kind === "face" ? "#123" : "#556";
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(l.name, sx, sy);
    }
  };
  Pane.prototype.panel = function () {
    const run = DATA.runs[this.run], st = this.step(), q = (s) => this.root.querySelector(s);
    q(".runinfo").textContent = run.title + " — " + (run.success ? "success" : "failure: " + (run.failure || "?"));
    q(".runinfo").className = "runinfo " + (run.success ? "ok" : "bad");
    const n = run.steps.length;
    q(".stepno").textContent = st ? "step " + Math.min(current, n - 1) + " of " + n + " (" + st.kind + ")" : "no steps";
    q(".situation").textContent = st ? st.situation : "";
    q(".transition").textContent = st ? (st.transition || "–") : "";
    q(".motion").textContent = st ? st.motion + " → " + st.status : "";
    q(".expected").textContent = st && st.expected ? "program expects " + st.expected : "";
    const bars = q(".belief");
    bars.innerHTML = "";
    if (st && st.belief.length) {
      const rows = st.belief.map((b) => ["n" + b.node + " " + b.situation, b.probability]);
      if (st.outside !== null) rows.push(["outside the net", st.outside]);
      for (const [name, p] of rows) {
        const row = document.createElement("div");
        row.className = "bar";
        row.innerHTML = "<span class=fill></span><span class=text></span>";
        row.firstChild.style.width = (100 * p).toFixed(1) + "%";
        row.lastChild.textContent = name + "  " + p.toFixed(3);
        bars.appendChild(row);
      }
    } else {
      bars.textContent = run.strategy === "open_loop" ? "(open loop: no belief)" : "";
    }
    this.wrenchPlot(q("canvas.wrench"), run);
  };
  Pane.prototype.wrenchPlot = function (cv, run) {
    const ctx = cv.getContext("2d"), W = cv.width, H = cv.height, pad = 26;
    ctx.clearRect(0, 0, W, H);
    const n = run.steps.length;
    if (!n) return;
    const series = [[0, "#c33"], [1, "#393"], [2, "#33c"]];
    let lim = 0.1;
    for (const s of run.steps) for (let k = 0; k < 3; k++) lim = Math.max(lim, Math.abs(s.wrench[k]));
    const X = (i) => pad + (n > 1 ? (i / (n - 1)) * (W - pad - 6) : (W - pad) / 2);
    const Y = (v) => H / 2 - (v / lim) * (H / 2 - 10);
    ctx.strokeStyle = "#bbb"; ctx.beginPath(); ctx.moveTo(pad, Y(0)); ctx.lineTo(W - 4, Y(0)); ctx.stroke();
    ctx.fillStyle = "#444"; ctx.font = "10px sans-serif"; ctx.textAlign = "left";
    ctx.fillText("+" + lim.toFixed(2) + " N", 2, 10); ctx.fillText("-" + lim.toFixed(2) + " N", 2, H - 3);
    for (const [k, col] of series) {
      ctx.strokeStyle = col; ctx.beginPath();
      run.steps.forEach((s, i) => (i ? ctx.lineTo(X(i), Y(s.wrench[k])) : ctx.moveTo(X(i), Y(s.wrench[k]))));
      ctx.stroke();
    }
    ctx.fillText("Fx", W - 60, 10); ctx.fillStyle = "#393"; ctx.fillText("Fy", W - 42, 10); ctx.fillStyle = "#33c"; ctx.fillText("Fz", W - 24, 10);
    const c = Math.min(current, n - 1);
    ctx.strokeStyle = "#000"; ctx.beginPath(); ctx.moveTo(X(c), 2); ctx.lineTo(X(c), H - 2); ctx.stroke();
  };
  // The picture's pixels right after drawing: distinct colours (in 4-bit
  // steps) and pixels unlike the background.
  Pane.prototype.pixels = function () {
    const gl = this.gl, w = this.canvas.width, h = this.canvas.height, px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const seen = new Set();
    let other = 0;
    for (let i = 0; i < px.length; i += 4) {
      seen.add(((px[i] >> 4) << 8) | ((px[i + 1] >> 4) << 4) | (px[i + 2] >> 4));
      if (Math.abs(px[i] - 247) + Math.abs(px[i + 1] - 247) + Math.abs(px[i + 2] - 250) > 12) other++;
    }
    return { distinct: seen.size, other };
  };

  // ---- the page ----
  const showEdges = document.getElementById("show-edges");
  const showVertices = document.getElementById("show-vertices");
  const follow = document.getElementById("follow");
  const slider = document.getElementById("slider");
  const playBtn = document.getElementById("play");
  let current = 0, timer = null;
  const maxSteps = Math.max(1, ...DATA.runs.map((r) => r.steps.length));
  slider.max = String(maxSteps - 1);

  const params = new URLSearchParams(location.hash.slice(1));
  const wanted = (params.get("runs") || "").split(",").filter((s) => s !== "").map(Number);
  const paneCount = Math.min(2, DATA.runs.length);
  const template = document.getElementById("pane-template");
  const panes = [];
  for (let i = 0; i < paneCount; i++) {
    const node = template.content.firstElementChild.cloneNode(true);
    document.getElementById("panes").appendChild(node);
    const sel = node.querySelector("select");
    DATA.runs.forEach((r, j) => {
      const o = document.createElement("option");
      o.value = String(j); o.textContent = r.title;
      sel.appendChild(o);
    });
    const pane = new Pane(node, i);
    const pick = wanted[i] !== undefined ? wanted[i] : DATA.initial[i];
    const r = pick < DATA.runs.length ? pick : i;
    pane.setRun(r);
    sel.addEventListener("change", () => { pane.setRun(Number(sel.value)); refresh(); });
    panes.push(pane);
  }
  function refresh() {
    slider.value = String(current);
    document.getElementById("stepno").textContent = "step " + current;
    for (const p of panes) { p.draw(); p.panel(); }
  }
  slider.addEventListener("input", () => { current = Number(slider.value); refresh(); });
  showEdges.addEventListener("change", refresh);
  showVertices.addEventListener("change", refresh);
  follow.addEventListener("change", () => {
    if (!follow.checked) for (const p of panes) p.dist = 0.9 * p.radius;
    refresh();
  });
  if (params.get("follow") === "1") follow.checked = true;
  playBtn.addEventListener("click", () => {
    if (timer) { clearInterval(timer); timer = null; playBtn.textContent = "play"; return; }
    playBtn.textContent = "pause";
    timer = setInterval(() => { current = (current + 1) % maxSteps; refresh(); }, 900);
  });
  // "Show" buttons of the sweep's failure causes: that run in the first pane.
  for (const b of document.querySelectorAll("button[data-run]")) {
    b.addEventListener("click", () => {
      panes[0].setRun(Number(b.dataset.run)); current = 0; refresh();
      panes[0].root.scrollIntoView();
    });
  }
  current = Math.max(0, Math.min(maxSteps - 1, Number(params.get("step") || 0)));
  refresh();
  const px = panes.map((p) => p.pixels());
  const out = document.getElementById("pixels");
  out.dataset.distinct = px.map((p) => p.distinct).join(",");
  out.dataset.other = px.map((p) => p.other).join(",");
  out.textContent = "pixels: " + px.map((p) => p.distinct + " colours, " + p.other + " drawn").join("; ");
  if (!statusEl.classList.contains("error")) {
    statusEl.textContent = "OK";
    document.title = "OK " + DATA.title;
  }
})();
