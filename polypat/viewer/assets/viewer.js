// polypat viewer: one self-contained page per result (three.js bundled in the page, no network).
// Reads the JSON header (#polypat-data) and the base64 buffers (#polypat-bin) the Python side wrote,
// draws the panels with their edges, colours them by the chosen mode, tells a panel's ID and
// metrics on hover / click, and, in a live page, follows an optimization through server-sent events.
// window.polypat exposes the state to scripts and tests (counts, timings, picking, colours).
(function () {
  "use strict";
  const t0 = performance.now();
  const $ = (id) => document.getElementById(id);
  const head = JSON.parse($("polypat-data").textContent);

  const phases = {};  // milliseconds spent in each loading step (window.polypat.stats.phases)
  let tPhase = t0;
  function phase(name) { const t = performance.now(); phases[name] = t - tPhase; tPhase = t; }
  function decode(text) {
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text.trim()).buffer;  // native, fast
    const bin = atob(text.trim());
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }
  const blob = decode($("polypat-bin").textContent);
  phase("decode");
  const TYPES = { f32: Float32Array, u32: Uint32Array, u8: Uint8Array, i32: Int32Array };
  function buffer(name, src, spec) {
    const b = (spec || head.buffers)[name];
    if (!b) return null;
    return new TYPES[b.dtype](src || blob, b.offset, b.length);
  }

  const pos = buffer("positions");       // (V, 3) vertex positions relative to head.offset
  const tri = buffer("triangles");       // (T, 3) fan triangulation of the panels
  const triFace = buffer("tri_face");    // (T,) panel of each triangle
  const edges = buffer("edges");         // (E, 2) polygon edges
  const nT = triFace.length, nF = head.n_faces;

  // ---------------------------------------------------------------- scene
  let canvas = $("view");
  // One WebGL context without antialiasing first: on a software renderer (no GPU: SwiftShader,
  // llvmpipe) it is the one kept, drawn at pixel ratio 1 (half while the view moves), since
  // antialiasing and context creation are slow there; with a GPU, a fresh canvas gets an
  // antialiased context (quick to make on a GPU).
  function rendererName(gl) {
    try {
      const ext = gl.getExtension("WEBGL_debug_renderer_info");
      return String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    } catch (e) { return ""; }
  }
  let renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  const software = /swiftshader|llvmpipe|software/i.test(rendererName(renderer.getContext()));
  if (!software) {
    renderer.dispose();
    renderer.forceContextLoss();
    const fresh = canvas.cloneNode(false);
    canvas.replaceWith(fresh);
    canvas = fresh;
    renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  }
  phase("context");
  const fullRatio = software ? 1 : Math.min(window.devicePixelRatio || 1, 2);
  const movingRatio = software ? 0.5 : fullRatio;
  renderer.setPixelRatio(fullRatio);
  renderer.setClearColor(0xfafafa, 1);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(35, 1, 1e-3, 1e7);
  camera.up.set(0, 0, 1);  // the data is Z-up (polypat's frame; Y-up files were turned on reading)
  const controls = new THREE.OrbitControls(camera, canvas);
  controls.enableDamping = false;
  controls.screenSpacePanning = true;
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a8a, 0.9));
  const key = new THREE.DirectionalLight(0xffffff, 1.6);
  camera.add(key);
  key.position.set(0.4, 0.6, 1.0);
  scene.add(camera);

  // non-indexed triangles: each panel's triangles carry the panel's colour (flat per panel)
  const tpos = new Float32Array(nT * 9);
  function fillPositions(P) {
    for (let t = 0; t < nT; t++) {
      for (let c = 0; c < 3; c++) {
        const v = tri[3 * t + c];
        tpos[9 * t + 3 * c] = P[3 * v];
        tpos[9 * t + 3 * c + 1] = P[3 * v + 1];
        tpos[9 * t + 3 * c + 2] = P[3 * v + 2];
      }
    }
  }
  fillPositions(pos);
  const geom = new THREE.BufferGeometry();
  const posAttr = new THREE.BufferAttribute(tpos, 3);
  geom.setAttribute("position", posAttr);
  const colAttr = new THREE.BufferAttribute(new Float32Array(nT * 9), 3);
  geom.setAttribute("color", colAttr);
  geom.computeVertexNormals();
  const material = new THREE.MeshLambertMaterial({
    vertexColors: true, side: THREE.DoubleSide,
    polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
  });
  const panels = new THREE.Mesh(geom, material);
  scene.add(panels);
  phase("panels");

  const epos = new Float32Array(edges.length * 3);
  function fillEdges(P) {
    for (let i = 0; i < edges.length; i++) {
      const v = edges[i];
      epos[3 * i] = P[3 * v]; epos[3 * i + 1] = P[3 * v + 1]; epos[3 * i + 2] = P[3 * v + 2];
    }
  }
  fillEdges(pos);
  const egeom = new THREE.BufferGeometry();
  egeom.setAttribute("position", new THREE.BufferAttribute(epos, 3));
  const lines = new THREE.LineSegments(egeom, new THREE.LineBasicMaterial({ color: 0x23232a }));
  scene.add(lines);

  let ghost = null;
  if (head.reference) {
    const rp = buffer("ref_positions"), rt = buffer("ref_triangles");
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(rp, 3));
    g.setIndex(new THREE.BufferAttribute(rt, 1));
    g.computeVertexNormals();
    ghost = new THREE.Mesh(g, new THREE.MeshLambertMaterial({
      color: 0x7f8c99, transparent: true, opacity: 0.22, depthWrite: false, side: THREE.DoubleSide,
      polygonOffset: true, polygonOffsetFactor: 4, polygonOffsetUnits: 8,  // behind panels lying on it
    }));
    ghost.renderOrder = 2;
    scene.add(ghost);
  }

  // ---------------------------------------------------------------- colours and legend
  const modes = head.modes;
  const srgb = new THREE.Color();
  let mode = null;
  function faceRGB(m, f) {
    const c = m.colors;
    return [c[3 * f], c[3 * f + 1], c[3 * f + 2]];
  }
  for (const m of modes) m.colors = buffer(m.buffer);
  // sRGB byte -> the linear value three.js expects in vertex colours (one table, not a call per corner)
  const LINEAR = new Float32Array(256);
  for (let i = 0; i < 256; i++) { srgb.setRGB(i / 255, 0, 0, THREE.SRGBColorSpace); LINEAR[i] = srgb.r; }
  function applyColors(m) {
    const out = colAttr.array, c = m.colors;
    for (let t = 0; t < nT; t++) {
      const f = 3 * triFace[t];
      const r = LINEAR[c[f]], g = LINEAR[c[f + 1]], b = LINEAR[c[f + 2]];
      for (let k = 9 * t, end = k + 9; k < end; k += 3) { out[k] = r; out[k + 1] = g; out[k + 2] = b; }
    }
    colAttr.needsUpdate = true;
  }
  function fmt(x) {
    if (x === null || x === undefined || Number.isNaN(x)) return "–";
    if (x === 0) return "0";
    const a = Math.abs(x);
    if (a >= 1e3 && a < 1e7) return Math.round(x).toLocaleString("en-US");  // 12,400 mm
    return a >= 1e-2 && a < 1e4 ? x.toPrecision(3).replace(/\.?0+$/, (s) => (s.includes(".") ? "" : s)) : x.toExponential(2);
  }
  function legend(m) {
    const el = $("legend");
    el.innerHTML = "";
    const title = document.createElement("div");
    title.className = "legend-title";
    title.textContent = m.label + (m.unit ? " (" + m.unit + ")" : "");
    el.appendChild(title);
    if (m.kind === "heat") {
      const bar = document.createElement("div");
      bar.className = "bar";
      const stops = head.heat.map((c, i) => `rgb(${c[0]},${c[1]},${c[2]}) ${(100 * i) / (head.heat.length - 1)}%`);
      bar.style.background = `linear-gradient(to right, ${stops.join(", ")})`;
      el.appendChild(bar);
      const ticks = document.createElement("div");
      ticks.className = "ticks";
      ticks.innerHTML = `<span>${fmt(m.vmin)}</span><span>${fmt((m.vmin + m.vmax) / 2)}</span><span>${fmt(m.vmax)}</span>`;
      el.appendChild(ticks);
    } else {
      for (const [label, c] of m.categories) {
        const row = document.createElement("div");
        row.className = "cat";
        row.innerHTML = `<i style="background:rgb(${c[0]},${c[1]},${c[2]})"></i><span></span>`;
        row.lastChild.textContent = label;
        el.appendChild(row);
      }
    }
    if (m.merit) {
      const merit = document.createElement("div");
      merit.className = "merit";
      merit.textContent = m.merit;
      el.appendChild(merit);
    }
  }
  function setMode(key) {
    const m = modes.find((x) => x.key === key);
    if (!m) throw new Error("unknown colour mode " + key);
    mode = m;
    applyColors(m);
    legend(m);
    for (const b of document.querySelectorAll("#modes button")) b.classList.toggle("on", b.dataset.mode === key);
    requestRender();
  }
  const modeBar = $("modes");
  for (const m of modes) {
    const b = document.createElement("button");
    b.textContent = m.label;
    b.dataset.mode = m.key;
    b.title = m.description || m.label;
    b.onclick = () => setMode(m.key);
    modeBar.appendChild(b);
  }

  // ---------------------------------------------------------------- panel info
  const fields = head.fields.map((f) => ({ ...f, data: f.buffer ? buffer(f.buffer) : null }));
  const ids = head.ids;
  function info(f) {
    const rows = [["panel", ids[f]]];
    for (const fl of fields) {
      if (fl.strings) rows.push([fl.label, fl.strings[fl.data ? fl.data[f] : f]]);
      else if (fl.data) rows.push([fl.label, fmt(fl.data[f]) + (fl.unit ? " " + fl.unit : "")]);
    }
    return rows;
  }
  function showInfo(f, pinned) {
    const el = $("info");
    if (f < 0) {
      el.innerHTML = pinned ? "" : '<div class="hint">hover or click a panel</div>';
      return;
    }
    el.innerHTML = "";
    for (const [k, v] of info(f)) {
      const row = document.createElement("div");
      row.className = "row";
      row.innerHTML = "<b></b><span></span>";
      row.firstChild.textContent = k;
      row.lastChild.textContent = v;
      el.appendChild(row);
    }
  }

  const ray = new THREE.Raycaster();
  const ndc = new THREE.Vector2();
  function pickAt(x, y) {  // client pixel coordinates -> panel index or -1
    const r = canvas.getBoundingClientRect();
    ndc.set(((x - r.left) / r.width) * 2 - 1, -((y - r.top) / r.height) * 2 + 1);
    ray.setFromCamera(ndc, camera);
    const hit = ray.intersectObject(panels, false)[0];
    return hit ? triFace[hit.faceIndex] : -1;
  }
  // the selected panel: its triangles again, drawn over it in a light tint
  const hl = new THREE.Mesh(new THREE.BufferGeometry(), new THREE.MeshBasicMaterial({
    color: 0xff7a00, transparent: true, opacity: 0.55, side: THREE.DoubleSide, depthTest: true,
    polygonOffset: true, polygonOffsetFactor: -1, polygonOffsetUnits: -1,
  }));
  scene.add(hl);
  function highlight(f) {
    const out = [];
    if (f >= 0) for (let t = 0; t < nT; t++) if (triFace[t] === f) for (let k = 0; k < 9; k++) out.push(tpos[9 * t + k]);
    hl.geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(out), 3));
    hl.visible = f >= 0;
    requestRender();
  }
  let selected = -1, hoverPending = false;
  canvas.addEventListener("pointermove", (ev) => {
    if (selected >= 0 || hoverPending) return;
    hoverPending = true;
    requestAnimationFrame(() => {  // (a click may have pinned a panel since)
      hoverPending = false;
      if (selected < 0) showInfo(pickAt(ev.clientX, ev.clientY), false);
    });
  });
  let down = null;
  canvas.addEventListener("pointerdown", (ev) => { down = [ev.clientX, ev.clientY]; });
  canvas.addEventListener("pointerup", (ev) => {
    if (!down || Math.hypot(ev.clientX - down[0], ev.clientY - down[1]) > 4) return;  // a drag, not a click
    selected = pickAt(ev.clientX, ev.clientY);
    showInfo(selected, true);
    highlight(selected);
    window.polypat.selected = selected;
    $("info").dataset.panel = selected >= 0 ? ids[selected] : "";
  });

  // ---------------------------------------------------------------- camera
  function fit() {
    geom.computeBoundingSphere();
    const s = geom.boundingSphere;
    const d = s.radius / Math.sin((camera.fov * Math.PI) / 360) * 1.05;
    const dir = new THREE.Vector3(1, -1, 0.9).normalize();
    controls.target.copy(s.center);
    camera.position.copy(s.center).addScaledVector(dir, d);
    camera.near = d / 1000; camera.far = d * 100;
    camera.updateProjectionMatrix();
    controls.update();
    requestRender();
  }
  $("fit").onclick = fit;
  if (ghost) {
    $("ghost").checked = true;
    $("ghost").onchange = (e) => { ghost.visible = e.target.checked; requestRender(); };
  } else {
    $("ghost-row").style.display = "none";
  }
  $("edges").onchange = (e) => { lines.visible = e.target.checked; requestRender(); };

  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    requestRender();
  }
  window.addEventListener("resize", resize);

  // render on demand; measureFps() renders continuously for a while and counts frames
  let pending = false;
  function frame() { pending = false; renderer.render(scene, camera); frames++; }
  function requestRender() { if (!pending) { pending = true; requestAnimationFrame(frame); } }
  let frames = 0;
  controls.addEventListener("change", requestRender);
  // a software renderer draws at half resolution while the view moves
  function moving(on) {
    renderer.setPixelRatio(on ? movingRatio : fullRatio);
    lines.visible = on ? false : $("edges").checked;  // edges return when the view rests
    requestRender();
  }
  if (movingRatio !== fullRatio) {
    controls.addEventListener("start", () => moving(true));
    controls.addEventListener("end", () => moving(false));
  }

  function screenOf(f) {  // a point inside panel f (its first triangle's centroid) in client pixels
    let t = 0;
    while (t < nT && triFace[t] !== f) t++;
    if (t === nT) return null;
    const c = new THREE.Vector3();
    for (let k = 0; k < 3; k++) c.add(new THREE.Vector3(tpos[9 * t + 3 * k], tpos[9 * t + 3 * k + 1], tpos[9 * t + 3 * k + 2]));
    c.divideScalar(3).project(camera);
    const r = canvas.getBoundingClientRect();
    return [r.left + ((c.x + 1) / 2) * r.width, r.top + ((1 - c.y) / 2) * r.height];
  }
  function pixelAt(x, y) {  // the drawn colour at client pixel (x, y), 0-255
    renderer.render(scene, camera);
    const gl = renderer.getContext();
    const r = canvas.getBoundingClientRect();
    const px = Math.round(((x - r.left) / r.width) * gl.drawingBufferWidth);
    const py = Math.round((1 - (y - r.top) / r.height) * gl.drawingBufferHeight);
    const out = new Uint8Array(4);
    gl.readPixels(px, py, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, out);
    return Array.from(out.slice(0, 3));
  }
  function measureFps(ms) {
    return new Promise((resolve) => {
      const start = performance.now(), f0 = frames;
      const dir = new THREE.Vector3();
      if (movingRatio !== fullRatio) moving(true);  // as while the user turns the view
      function spin() {
        const t = performance.now() - start;
        dir.copy(camera.position).sub(controls.target).applyAxisAngle(new THREE.Vector3(0, 0, 1), 0.02);
        camera.position.copy(controls.target).add(dir);
        camera.lookAt(controls.target);
        renderer.render(scene, camera);
        frames++;
        if (t < ms) requestAnimationFrame(spin);
        else { if (movingRatio !== fullRatio) moving(false); resolve(((frames - f0) * 1000) / t); }
      }
      requestAnimationFrame(spin);
    });
  }

  // ---------------------------------------------------------------- live optimization
  function liveUpdate(msg) {
    const spec = msg.buffers;
    const data = decode(msg.data);
    const P = buffer("positions", data, spec);
    fillPositions(P); fillEdges(P);
    posAttr.needsUpdate = true;
    egeom.attributes.position.needsUpdate = true;
    geom.computeVertexNormals();
    const planarity = modes.find((m) => m.key === "planarity");
    if (planarity && spec.color_planarity) {
      planarity.colors = buffer("color_planarity", data, spec);
      if (msg.planarity_range) [planarity.vmin, planarity.vmax] = msg.planarity_range;
      if (msg.final) planarity.merit = "max " + fmt(msg.planarity_max) + " mean edges";
    }
    if (mode) { applyColors(mode); legend(mode); }
    window.polypat.iterates.push({ iteration: msg.iteration, planarity_max: msg.planarity_max, final: !!msg.final });
    $("status").textContent = msg.final
      ? `finished: ${msg.message || ""}`
      : `iteration ${msg.iteration}: max planarity ${fmt(msg.planarity_max)}`;
    requestRender();
  }
  if (head.live) {
    const es = new EventSource(head.live.events);
    es.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      liveUpdate(msg);
      if (msg.final) { es.close(); window.polypat.finished = true; }
    };
    es.onerror = () => {
      if (!window.polypat.finished) $("status").textContent = "the run ended; this page keeps its last iterate";
      es.close();
    };
  }

  // ---------------------------------------------------------------- start
  $("title").textContent = head.title || "polypat";
  document.title = (head.title || "polypat") + " – polypat viewer";
  $("summary").textContent = head.summary || "";
  window.polypat = {
    stats: { panels: nF, triangles: nT, edges: edges.length / 2, loadMs: 0, software },
    modes: modes.map((m) => m.key),
    get mode() { return mode ? mode.key : null; },
    setMode, pickAt, screenOf, pixelAt, measureFps, fit,
    faceColor: (f) => faceRGB(mode, f),
    ids, selected: -1, iterates: [], finished: false, ready: false,
  };
  phase("edges and reference");
  resize();
  setMode(head.default_mode);
  fit();
  showInfo(-1, false);
  phase("colours");
  window.polypat.stats.phases = phases;
  requestAnimationFrame(() => {
    renderer.render(scene, camera);
    phase("first frame");
    window.polypat.stats.loadMs = performance.now() - t0;
    window.polypat.ready = true;
    $("status").textContent = head.live ? "waiting for the optimizer..." : "";
  });
})();
