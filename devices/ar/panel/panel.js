// hitl AR panel: plays the headset's role in a browser (devices/ar/PROTOCOL.md, version 1).
// It speaks the same JSON messages as a HoloLens app, one per WebSocket text frame: intents out
// (voice, gesture, gaze, heartbeat), feedback in (task, holograms, state, ack, heartbeat).
// Coordinates are the headset's world H (right-handed, y up, m); the view is a top view of H
// (x to the right, forward = -z up), and a click gazes straight down at that point.
"use strict";

(function () {
  const VERSION = 1;
  const session = "panel-" + Math.random().toString(16).slice(2, 10);
  let seq = 0;
  let ws = null;
  const st = {
    connected: false,
    task: null,
    holograms: [],
    state: null,
    lastRobotHeartbeat: 0,
    gaze: null, // [x, z] in H of the last click
    gazed: null, // marker id under the last click (the panel's own view; the bridge resolves too)
    view: null, // {cx, cz, scale}
    received: {},
  };
  const $ = (id) => document.getElementById(id);
  const canvas = $("scene");
  const ctx = canvas.getContext("2d");
  const COLORS = { green: "#16a34a", yellow: "#eab308", red: "#dc2626", white: "#e5e7eb" };

  function now() {
    return performance.now() / 1000;
  }

  function send(type, body) {
    if (!ws || ws.readyState !== WebSocket.OPEN) return false;
    seq += 1;
    ws.send(JSON.stringify(Object.assign({ v: VERSION, type, seq, t: now(), session }, body)));
    return true;
  }

  function log(text, bad) {
    const li = document.createElement("li");
    li.textContent = text;
    if (bad) li.className = "bad";
    const ol = $("log");
    ol.insertBefore(li, ol.firstChild);
    while (ol.children.length > 8) ol.removeChild(ol.lastChild);
  }

  // ---------------------------------------------------------------- intents
  function say(keyword) {
    keyword = String(keyword || "").trim().toLowerCase();
    if (!/^[a-z][a-z0-9_]{0,31}$/.test(keyword)) {
      log("not a keyword: " + keyword, true);
      return;
    }
    if (send("voice", { keyword, confidence: 1.0 })) log("#" + seq + " voice " + keyword);
  }

  function gesture(name) {
    if (send("gesture", { gesture: name })) log("#" + seq + " gesture " + name);
  }

  function gazeAt(x, z) {
    let top = 1.0;
    for (const h of st.holograms) if (h.kind === "marker") top = Math.max(top, h.position[1] + 1);
    st.gaze = [x, z];
    st.gazed = markerAt(x, z);
    $("gaze").textContent = st.gazed || "nothing";
    send("gaze", { origin: [x, top, z], direction: [0, -1, 0] });
    draw();
  }

  function markerAt(x, z) {
    let best = null;
    for (const h of st.holograms) {
      if (h.kind !== "marker") continue;
      const d = Math.hypot(h.position[0] - x, h.position[2] - z);
      if (d <= h.radius && (best === null || d < best.d)) best = { d, id: h.id };
    }
    return best ? best.id : null;
  }

  // ------------------------------------------------------------------- view
  function fitView() {
    const pts = [];
    for (const h of st.holograms) {
      if (h.kind === "marker") pts.push(h.position);
      if (h.position) pts.push(h.position);
    }
    if (st.state) pts.push(st.state.ee_position);
    if (!pts.length) pts.push([0, 0, 0]);
    let x0 = Infinity, x1 = -Infinity, z0 = Infinity, z1 = -Infinity;
    for (const p of pts) {
      x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]);
      z0 = Math.min(z0, p[2]); z1 = Math.max(z1, p[2]);
    }
    const span = Math.max(x1 - x0, z1 - z0, 0.5) + 0.4;
    const scale = Math.min(canvas.width, canvas.height) / span;
    st.view = { cx: (x0 + x1) / 2, cz: (z0 + z1) / 2, scale };
  }

  function toScreen(x, z) {
    const v = st.view;
    return [canvas.width / 2 + (x - v.cx) * v.scale, canvas.height / 2 + (z - v.cz) * v.scale];
  }

  function fromScreen(sx, sy) {
    const v = st.view;
    return [v.cx + (sx - canvas.width / 2) / v.scale, v.cz + (sy - canvas.height / 2) / v.scale];
  }

  function arrow(ox, oy, dx, dy, color) {
    ctx.strokeStyle = color;
    ctx.fillStyle = color;
    ctx.lineWidth = 4;
    ctx.beginPath();
    ctx.moveTo(ox, oy);
    ctx.lineTo(ox + dx, oy + dy);
    ctx.stroke();
    const len = Math.hypot(dx, dy);
    if (len < 1) return;
    const ux = dx / len, uy = dy / len;
    const hx = ox + dx, hy = oy + dy;
    ctx.beginPath();
    ctx.moveTo(hx, hy);
    ctx.lineTo(hx - 12 * ux + 6 * uy, hy - 12 * uy - 6 * ux);
    ctx.lineTo(hx - 12 * ux - 6 * uy, hy - 12 * uy + 6 * ux);
    ctx.closePath();
    ctx.fill();
  }

  function draw() {
    if (!st.view) fitView();
    const v = st.view;
    ctx.fillStyle = "#0f172a";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    // a 10 cm grid
    ctx.strokeStyle = "#1e293b";
    ctx.lineWidth = 1;
    const step = 0.1 * v.scale;
    const [gx, gy] = toScreen(0, 0);
    for (let x = gx % step; x < canvas.width; x += step) {
      ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, canvas.height); ctx.stroke();
    }
    for (let y = gy % step; y < canvas.height; y += step) {
      ctx.beginPath(); ctx.moveTo(0, y); ctx.lineTo(canvas.width, y); ctx.stroke();
    }
    ctx.font = "13px system-ui, sans-serif";
    const expected = new Set();
    if (st.task) for (const e of st.task.expect) for (const t of e.targets) expected.add(t);
    for (const h of st.holograms) {
      if (h.kind !== "marker") continue;
      const [sx, sy] = toScreen(h.position[0], h.position[2]);
      ctx.beginPath();
      ctx.arc(sx, sy, Math.max(4, h.radius * v.scale), 0, 2 * Math.PI);
      ctx.fillStyle = h.id === st.gazed ? "#f59e0b" : expected.has(h.id) ? "#3b82f6" : "#475569";
      ctx.fill();
      ctx.fillStyle = "#f8fafc";
      ctx.fillText(h.label || h.id, sx + 8, sy - 8);
    }
    for (const h of st.holograms) {
      if (h.kind === "arrow") {
        const [sx, sy] = toScreen(h.origin[0], h.origin[2]);
        arrow(sx, sy, h.vector[0] * v.scale, h.vector[2] * v.scale, COLORS[h.color] || "#fff");
      } else if (h.kind === "text" || h.kind === "scale") {
        const text = h.kind === "text" ? h.text : scaleText(h);
        const [sx, sy] = h.position ? toScreen(h.position[0], h.position[2]) : [12, 24];
        ctx.fillStyle = "#000a";
        const w = ctx.measureText(text).width + 12;
        ctx.fillRect(sx - 6, sy - 16, w, 22);
        ctx.fillStyle = "#fef08a";
        ctx.fillText(text, sx, sy);
      }
    }
    if (st.state) {
      const p = st.state.ee_position;
      const [sx, sy] = toScreen(p[0], p[2]);
      ctx.beginPath();
      ctx.arc(sx, sy, 7, 0, 2 * Math.PI);
      ctx.fillStyle = "#e879f9";
      ctx.fill();
      ctx.fillStyle = "#f8fafc";
      ctx.fillText("EE", sx + 9, sy + 14);
    }
    if (st.gaze) {
      const [sx, sy] = toScreen(st.gaze[0], st.gaze[1]);
      ctx.strokeStyle = "#f59e0b";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(sx, sy, 10, 0, 2 * Math.PI);
      ctx.moveTo(sx - 14, sy); ctx.lineTo(sx + 14, sy);
      ctx.moveTo(sx, sy - 14); ctx.lineTo(sx, sy + 14);
      ctx.stroke();
    }
  }

  function scaleText(h) {
    const target = h.target === null || h.target === undefined ? "" : " / " + h.target + " " + h.unit;
    return "scale " + h.value.toFixed(1) + " " + h.unit + target;
  }

  // ------------------------------------------------------------ feedback in
  function renderTask() {
    const t = st.task;
    $("task-name").textContent = t.task;
    $("task-state").textContent = t.state;
    const ph = $("task-phase");
    ph.textContent = t.phase;
    ph.className = "pill " + t.phase;
    $("prompt").textContent = t.prompt || (t.phase === "acting" ? "The robot is moving…" : "");
    const ex = $("expect");
    ex.textContent = "";
    for (const e of t.expect) {
      const span = document.createElement("span");
      span.textContent = e.kind + " " + e.value + (e.targets.length ? " on " + e.targets.join("|") : "");
      ex.appendChild(span);
    }
    document.body.dataset.task = t.task;
    document.body.dataset.state = t.state;
    document.body.dataset.phase = t.phase;
  }

  function renderForce() {
    const a = st.holograms.find((h) => h.kind === "arrow");
    const bar = $("force-bar");
    if (!a) {
      bar.dataset.color = "white";
      $("force-value").textContent = "-";
      $("force-fill").style.width = "0";
      return;
    }
    const range = Math.max(a.target ? 2 * a.target : 20, Math.abs(a.value) * 1.1, 1);
    bar.dataset.color = a.color;
    bar.dataset.value = String(a.value);
    $("force-value").textContent =
      a.value.toFixed(2) + " N" + (a.target !== null && a.target !== undefined ? " (target " + a.target + " N)" : "");
    $("force-fill").style.width = Math.min(100, (100 * Math.abs(a.value)) / range) + "%";
    if (a.target !== null && a.target !== undefined) {
      $("force-target").style.left = (100 * a.target) / range + "%";
      const tol = a.tolerance || 0;
      $("force-band").style.left = (100 * (a.target - tol)) / range + "%";
      $("force-band").style.width = (200 * tol) / range + "%";
    }
  }

  function renderHolograms() {
    const s = st.holograms.find((h) => h.kind === "scale");
    $("scale-value").textContent = s ? scaleText(s) : "-";
    const t = st.holograms.find((h) => h.kind === "text");
    $("text-panel").textContent = t ? t.text : "";
    renderForce();
  }

  function onMessage(ev) {
    let m;
    try {
      m = JSON.parse(ev.data);
    } catch (e) {
      log("unparsable feedback", true);
      return;
    }
    if (!m || m.v !== VERSION || typeof m.type !== "string") {
      log("feedback of another version", true);
      return;
    }
    st.received[m.type] = (st.received[m.type] || 0) + 1;
    switch (m.type) {
      case "task":
        st.task = m;
        renderTask();
        draw();
        break;
      case "holograms": {
        const ids = (l) => l.filter((h) => h.kind === "marker").map((h) => h.id + h.position).join();
        const changed = ids(m.items) !== ids(st.holograms);
        st.holograms = m.items;
        if (changed) st.view = null;
        renderHolograms();
        draw();
        break;
      }
      case "state":
        st.state = m;
        draw();
        break;
      case "ack":
        log("#" + m.ack + (m.ok ? " ok" : " rejected: " + m.reason), !m.ok);
        break;
      case "heartbeat":
        st.lastRobotHeartbeat = now();
        break;
    }
  }

  // ------------------------------------------------------------- connection
  function connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    ws = new WebSocket(proto + "//" + location.host + "/ws");
    ws.onopen = () => {
      st.connected = true;
      $("status").textContent = "connected";
      $("status").className = "pill on";
      document.body.dataset.connected = "true";
      send("heartbeat", {});
    };
    ws.onclose = () => {
      st.connected = false;
      $("status").textContent = "disconnected";
      $("status").className = "pill off";
      document.body.dataset.connected = "false";
      setTimeout(connect, 1000);
    };
    ws.onmessage = onMessage;
  }

  setInterval(() => {
    send("heartbeat", {});
    const age = now() - st.lastRobotHeartbeat;
    $("robot-link").textContent = age < 2 ? "robot: alive" : "robot: no heartbeat";
  }, 200);

  document.querySelectorAll("button[data-keyword]").forEach((b) =>
    b.addEventListener("click", () => say(b.dataset.keyword))
  );
  $("voice-form").addEventListener("submit", (e) => {
    e.preventDefault();
    say($("voice-text").value);
    $("voice-text").value = "";
  });
  $("tap").addEventListener("click", () => gesture("tap"));
  $("hold").addEventListener("click", () => gesture("hold"));
  canvas.addEventListener("click", (e) => {
    if (!st.view) fitView();
    const r = canvas.getBoundingClientRect();
    const sx = ((e.clientX - r.left) * canvas.width) / r.width;
    const sy = ((e.clientY - r.top) * canvas.height) / r.height;
    const [x, z] = fromScreen(sx, sy);
    gazeAt(x, z);
  });

  $("session").textContent = session;
  // for tests and scripting: where a marker is on the page, and what the panel has seen
  window.hitlPanel = {
    session,
    state: st,
    markerOnPage(id) {
      const h = st.holograms.find((x) => x.kind === "marker" && x.id === id);
      if (!h) return null;
      if (!st.view) fitView();
      const [sx, sy] = toScreen(h.position[0], h.position[2]);
      const r = canvas.getBoundingClientRect();
      return [r.left + (sx * r.width) / canvas.width, r.top + (sy * r.height) / canvas.height];
    },
  };
  draw();
  connect();
})();
