// wavegate station: the operator's page. One WebSocket to the station (ws://<host>/ws)
// carries the frames (binary) and the state, events and command echoes (JSON); the page
// sends the operator's input and when it painted each frame. The protocol is documented in
// src/station/wire.rs. No build step, no library, nothing fetched from elsewhere.
'use strict';
(() => {
  const $ = (id) => document.getElementById(id);
  const now = () => performance.timeOrigin + performance.now();

  // What the tests (and a curious operator's console) can read.
  const W = {
    connected: false, hello: null, state: null, paintedState: null, lastCommand: null,
    framesPainted: 0, lastFrame: null, framesReceived: 0, reconnects: 0,
    inputsSent: 0, lastInput: null, events: [], overlays: {},
  };
  window.wavegate = W;

  // ---- Overlays ---------------------------------------------------------------------
  const OVERLAYS = ['edges', 'distance', 'nearest', 'rays', 'force', 'footprint', 'face'];
  for (const name of OVERLAYS) {
    const box = $('ov-' + name);
    W.overlays[name] = box.checked;
    box.addEventListener('change', () => { W.overlays[name] = box.checked; repaint(); });
  }
  // Sets overlays from an object such as {edges: false}; returns the overlays now.
  W.setOverlays = (changes) => {
    for (const [name, on] of Object.entries(changes)) {
      if (name in W.overlays) { W.overlays[name] = !!on; $('ov-' + name).checked = !!on; }
    }
    repaint();
    return W.overlays;
  };

  // Distance colour ramp: red at contact (0) through yellow and green to blue at d0.
  const RAMP = new Uint8Array(256 * 3);
  for (let i = 0; i < 256; i++) {
    const h = (i / 255) * 240, x = 1 - Math.abs(((h / 60) % 2) - 1);
    const [r, g, b] = h < 60 ? [1, x, 0] : h < 120 ? [x, 1, 0] : h < 180 ? [0, 1, x] : [0, x, 1];
    RAMP.set([r * 255, g * 255, b * 255], i * 3);
  }
  (() => {
    const c = $('ramp'), ctx = c.getContext('2d'), img = ctx.createImageData(c.width, c.height);
    for (let x = 0; x < c.width; x++) {
      const i = Math.round((x / (c.width - 1)) * 254);
      for (let y = 0; y < c.height; y++) {
        img.data.set([RAMP[i * 3], RAMP[i * 3 + 1], RAMP[i * 3 + 2], 255], (y * c.width + x) * 4);
      }
    }
    ctx.putImageData(img, 0, 0);
  })();

  // ---- The connection -----------------------------------------------------------------
  let ws = null;
  let backoff = 250;
  function connect() {
    ws = new WebSocket(`ws://${location.host}/ws`);
    ws.binaryType = 'arraybuffer';
    ws.onopen = () => { W.connected = true; backoff = 250; lastSent = null; showConnection(); };
    ws.onclose = () => {
      W.connected = false;
      showConnection();
      // Back off (0.25 s doubling to 4 s) and pick the stream up again.
      setTimeout(() => { W.reconnects++; connect(); }, backoff);
      backoff = Math.min(backoff * 2, 4000);
    };
    ws.onmessage = (ev) => (typeof ev.data === 'string' ? onText(ev.data) : onFrame(ev.data));
  }
  function showConnection() {
    const c = $('conn');
    c.textContent = W.connected ? 'connected' : 'reconnecting…';
    c.className = 'conn ' + (W.connected ? 'up' : 'down');
  }
  function sendJson(obj) {
    if (ws && ws.readyState === WebSocket.OPEN) { ws.send(JSON.stringify(obj)); return true; }
    return false;
  }

  // States by frame number, until their binary frame comes (the state is sent first).
  const states = new Map();

  function onText(text) {
    let m;
    try { m = JSON.parse(text); } catch (e) { return; }
    switch (m.type) {
      case 'hello':
        W.hello = m;
        W.events = Array.isArray(m.events) ? m.events.slice() : [];
        showHello();
        showEvents();
        break;
      case 'state':
        states.set(m.frame, m);
        if (states.size > 8) states.delete(states.keys().next().value);
        W.state = m;
        rumble(m.force ? m.force.magnitude : 0);
        break;
      case 'event':
        W.events.push(m);
        showEvents();
        break;
      case 'command':
        W.lastCommand = m;
        showCommand();
        break;
      default:
        break;
    }
  }

  function showHello() {
    const h = W.hello, replay = !h.commands;
    const mode = $('mode');
    mode.textContent = h.mode === 'replay' ? 'REPLAY' : replay ? 'VIEW ONLY' : 'LIVE';
    mode.className = 'badge mode' + (replay ? ' replay' : '');
    $('ramp-d0').textContent = `d0 = ${h.d0} ${h.units}`;
    showInput();
  }

  // ---- Frames -------------------------------------------------------------------------
  let pending = null; // the newest frame received and not yet painted
  let painted = null; // the frame on screen, for repaints when an overlay changes
  let rafQueued = false;

  function onFrame(buf) {
    if (!(buf instanceof ArrayBuffer) || buf.byteLength < 24) return;
    const v = new DataView(buf);
    if (v.getUint8(0) !== 1) return;
    const w = v.getUint16(2, true), h = v.getUint16(4, true), layers = v.getUint8(6);
    const n = w * h;
    const count = 1 + ((layers >> 1) & 1) + ((layers >> 2) & 1);
    if (!(layers & 1) || buf.byteLength !== 24 + count * n) return;
    let at = 24;
    const grey = new Uint8Array(buf, at, n); at += n;
    const edges = layers & 2 ? new Uint8Array(buf, at, n) : null; if (edges) at += n;
    const distance = layers & 4 ? new Uint8Array(buf, at, n) : null;
    const frame = Number(v.getBigUint64(8, true));
    W.framesReceived++;
    // A frame not yet painted is replaced: the page shows the newest, it never falls behind.
    pending = { frame, kind: v.getUint8(1), w, h, grey, edges, distance,
                arrived: v.getFloat64(16, true), state: states.get(frame) || null };
    if (!rafQueued) { rafQueued = true; requestAnimationFrame(paintPending); }
  }

  function paintPending() {
    rafQueued = false;
    const f = pending;
    pending = null;
    if (!f) return;
    paint(f);
    W.framesPainted++;
    W.lastFrame = f.frame;
    sendJson({ type: 'painted', frame: f.frame, t: now() });
  }

  function repaint() { if (painted) paint(painted); }

  const view = $('view'), vctx = view.getContext('2d');
  let image = null;

  function paint(f) {
    painted = f;
    W.paintedState = f.state; // the state of the frame on the canvas (W.state may be newer)
    if (view.width !== f.w || view.height !== f.h || !image) {
      view.width = f.w; view.height = f.h;
      image = vctx.createImageData(f.w, f.h);
      // As wide as the column allows, but the whole frame within the window's height.
      $('stack').style.width = `min(100%, calc((100vh - 150px) * ${f.w / f.h}))`;
    }
    const px = image.data, ov = W.overlays;
    const edges = ov.edges ? f.edges : null, dist = ov.distance ? f.distance : null;
    for (let i = 0, j = 0; i < f.grey.length; i++, j += 4) {
      let r = f.grey[i], g = r, b = r;
      if (dist && dist[i] < 255) {
        const k = dist[i] * 3;
        r = (r + RAMP[k]) >> 1; g = (g + RAMP[k + 1]) >> 1; b = (b + RAMP[k + 2]) >> 1;
      }
      if (edges && edges[i]) { r = 255; g = 0; b = 0; }
      px[j] = r; px[j + 1] = g; px[j + 2] = b; px[j + 3] = 255;
    }
    vctx.putImageData(image, 0, 0);
    drawVectors(f);
    showState(f);
  }

  // Vector overlays on a canvas of the displayed size (sharp lines), in image pixels.
  const vec = $('vectors'), gctx = vec.getContext('2d');
  function drawVectors(f) {
    const dpr = window.devicePixelRatio || 1;
    const cw = Math.max(1, Math.round(view.clientWidth * dpr));
    const ch = Math.max(1, Math.round(view.clientHeight * dpr));
    if (vec.width !== cw || vec.height !== ch) { vec.width = cw; vec.height = ch; }
    gctx.setTransform(1, 0, 0, 1, 0, 0);
    gctx.clearRect(0, 0, cw, ch);
    const s = f.state, ov = W.overlays;
    if (!s) return;
    const k = cw / f.w;
    gctx.setTransform(k, 0, 0, k, 0, 0);
    gctx.lineWidth = 1.5 / k * dpr;
    const o = s.overlay || {}, c = o.centre;
    const line = (a, b, colour) => {
      gctx.strokeStyle = colour; gctx.beginPath();
      gctx.moveTo(a.x, a.y); gctx.lineTo(b.x, b.y); gctx.stroke();
    };
    if (ov.rays && c && Array.isArray(o.rays)) {
      for (const p of o.rays) line(c, p, 'rgba(99, 179, 237, 0.45)');
    }
    if (ov.footprint && Array.isArray(o.footprint) && o.footprint.length > 1) {
      gctx.strokeStyle = '#f6e05e'; gctx.beginPath();
      o.footprint.forEach((p, i) => (i ? gctx.lineTo(p.x, p.y) : gctx.moveTo(p.x, p.y)));
      gctx.closePath(); gctx.stroke();
    }
    if (ov.nearest && c && o.nearest) {
      line(c, o.nearest, '#ed8936');
      gctx.fillStyle = '#ed8936'; gctx.beginPath();
      gctx.arc(o.nearest.x, o.nearest.y, 3 / k * dpr, 0, 2 * Math.PI); gctx.fill();
    }
    if (ov.force && c && o.force_tip) arrow(c, o.force_tip, '#ff4df0', k, dpr);
    if (ov.face && s.face) {
      const fb = s.face, known = s.person && s.person.name;
      const colour = known ? '#68d391' : '#f6ad55';
      gctx.strokeStyle = colour;
      gctx.strokeRect(fb.x, fb.y, fb.width, fb.height);
      gctx.fillStyle = colour;
      gctx.font = `${Math.round(13 * dpr / k)}px system-ui, sans-serif`;
      gctx.fillText(known ? s.person.name : 'UNKNOWN', fb.x, Math.max(10 / k, fb.y - 3 / k));
    }
  }
  function arrow(a, b, colour, k, dpr) {
    gctx.strokeStyle = colour; gctx.fillStyle = colour;
    gctx.lineWidth = 3 / k * dpr;
    gctx.beginPath(); gctx.moveTo(a.x, a.y); gctx.lineTo(b.x, b.y); gctx.stroke();
    const len = Math.hypot(b.x - a.x, b.y - a.y);
    if (len < 1) return;
    const ux = (b.x - a.x) / len, uy = (b.y - a.y) / len, hl = Math.min(len, 8 / k * dpr);
    gctx.beginPath(); gctx.moveTo(b.x, b.y);
    gctx.lineTo(b.x - hl * ux + hl * 0.5 * uy, b.y - hl * uy - hl * 0.5 * ux);
    gctx.lineTo(b.x - hl * ux - hl * 0.5 * uy, b.y - hl * uy + hl * 0.5 * ux);
    gctx.closePath(); gctx.fill();
  }

  // ---- Panels -------------------------------------------------------------------------
  const fmt = (x, d = 2) => (typeof x === 'number' && isFinite(x) ? x.toFixed(d) : '–');
  function showState(f) {
    const s = f.state;
    const badge = $('badge');
    const shown = s ? s.shown : ['real', 'concealed', 'predicted'][f.kind] || 'real';
    if (s && s.link === 'link-lost') {
      badge.textContent = 'LINK LOST'; badge.className = 'badge lost';
    } else if (shown === 'concealed') {
      badge.textContent = `CONCEALED ${s ? s.concealed_lines : '?'} lines`;
      badge.className = 'badge concealed';
    } else if (shown === 'predicted') {
      badge.textContent = 'PREDICTED'; badge.className = 'badge predicted';
    } else {
      badge.textContent = 'REAL'; badge.className = 'badge real';
    }
    $('l-frame').textContent = String(f.frame);
    if (!s) return;
    const force = s.force || {}, units = s.units || '';
    const m = Math.max(0, Math.min(1, force.magnitude || 0));
    $('gauge-bar').style.width = (m * 100).toFixed(1) + '%';
    $('f-mag').textContent = fmt(force.magnitude);
    $('f-x').textContent = fmt(force.fx);
    $('f-y').textContent = fmt(force.fy);
    $('f-clear').textContent = s.clearance == null ? 'none' : `${fmt(s.clearance, 1)} ${units}`;
    const p = s.packets || {}, recv = p.received || 0, lost = p.lost || 0;
    $('l-state').textContent = s.link || '–';
    $('l-recv').textContent = String(recv);
    $('l-lost').textContent = `${lost} (${fmt(recv + lost ? (100 * lost) / (recv + lost) : 0, 1)} %)`;
    $('l-late').textContent = String(p.late || 0);
    $('l-pred').textContent = String(s.frames ? s.frames.predicted : 0);
    $('l-lat').textContent = s.added_latency_ms == null ? '–' : `${fmt(s.added_latency_ms, 1)} ms`;
    const person = $('p-now');
    if (s.person) person.textContent = `${s.person.name} (${s.person.staff_id}, ${fmt(s.person.score)})`;
    else person.textContent = s.face ? 'UNKNOWN' : 'nobody';
  }

  function showEvents() {
    const list = $('p-events');
    list.textContent = '';
    for (const e of W.events.slice(-50).reverse()) {
      const li = document.createElement('li');
      const who = e.what === 'identified' ? `${e.name} (${e.staff_id})` : 'nobody';
      li.textContent = `${fmt(e.time, 1)} s · frame ${e.frame} · ${who}`;
      list.appendChild(li);
    }
  }

  function showCommand() {
    const c = W.lastCommand, r = $('c-reason');
    if (!c) return;
    r.textContent = c.stop ? `STOPPED: ${c.reason}` : `${c.reason.toUpperCase()} ${fmt(c.linear)} m/s ${fmt(c.angular)} rad/s`;
    r.className = c.stop ? 'stopped' : '';
    $('c-assist').textContent = fmt(c.assist);
  }

  // ---- Operator input -----------------------------------------------------------------
  const DRIVE = {
    ArrowUp: 'fwd', KeyW: 'fwd', ArrowDown: 'back', KeyS: 'back',
    ArrowLeft: 'left', KeyA: 'left', ArrowRight: 'right', KeyD: 'right',
  };
  const held = new Set(); // 'shift' and the DRIVE directions held now
  let stopLatched = false; // Space: stopped until every enable control is released
  let padSuppressed = false; // the page lost focus: the gamepad is ignored until it is back
  let seq = 0;
  let lastSent = null;
  let lastSentAt = 0;
  let current = { linear: 0, angular: 0, enable: false };

  window.addEventListener('keydown', (e) => {
    if (e.key === 'Shift') held.add('shift');
    else if (e.code === 'Space') stopLatched = true;
    else if (DRIVE[e.code]) held.add(DRIVE[e.code]);
    else return;
    e.preventDefault(); // no scrolling on arrows and space
    update();
  });
  window.addEventListener('keyup', (e) => {
    if (e.key === 'Shift') held.delete('shift');
    else if (DRIVE[e.code]) held.delete(DRIVE[e.code]);
    else return;
    update();
  });
  // Leaving the page releases everything: the robot must not drive on unseen.
  const releaseAll = () => { held.clear(); padSuppressed = true; update(true); };
  window.addEventListener('blur', releaseAll);
  document.addEventListener('visibilitychange', () => { if (document.hidden) releaseAll(); });
  window.addEventListener('focus', () => { padSuppressed = false; });

  const DEADZONE = 0.15;
  const dead = (x) => (Math.abs(x) < DEADZONE ? 0 : x);
  function gamepad() {
    if (!navigator.getGamepads) return null;
    for (const p of navigator.getGamepads()) if (p && p.connected) return p;
    return null;
  }

  function readInput() {
    const h = W.hello || { max_linear: 0, max_angular: 0 };
    let lin = (held.has('fwd') ? 1 : 0) - (held.has('back') ? 1 : 0);
    let ang = (held.has('left') ? 1 : 0) - (held.has('right') ? 1 : 0);
    let enable = held.has('shift');
    const pad = padSuppressed ? null : gamepad();
    if (pad) {
      // Left stick: up is forward, left is counter-clockwise; RB (button 5) enables.
      if (!lin) lin = -dead(pad.axes[1] || 0);
      if (!ang) ang = -dead(pad.axes[0] || 0);
      enable = enable || !!(pad.buttons[5] && pad.buttons[5].pressed);
    }
    if (!enable) stopLatched = false;
    enable = enable && !stopLatched;
    const clamp = (x) => Math.max(-1, Math.min(1, x));
    return enable
      ? { linear: clamp(lin) * h.max_linear, angular: clamp(ang) * h.max_angular, enable }
      : { linear: 0, angular: 0, enable: false };
  }

  // Sends the input when it changed, and every 50 ms while enabled (the station's watchdog
  // stops the robot when these stop coming).
  function update(force) {
    current = readInput();
    showInput();
    if (!W.hello || !W.hello.commands) return; // a replay: nothing goes anywhere
    const t = now();
    const changed = !lastSent || lastSent.linear !== current.linear ||
      lastSent.angular !== current.angular || lastSent.enable !== current.enable;
    if (!changed && !force && !(current.enable && t - lastSentAt >= 45)) return;
    const msg = { type: 'input', seq: seq + 1, linear: current.linear, angular: current.angular,
                  enable: current.enable, t };
    if (sendJson(msg)) {
      seq++;
      lastSent = current; lastSentAt = t;
      W.inputsSent++; W.lastInput = msg;
    }
  }
  setInterval(() => update(false), 25);

  function showInput() {
    const e = $('c-enable');
    if (W.hello && !W.hello.commands) {
      e.textContent = W.hello.mode === 'replay' ? 'REPLAY: no commands' : 'NO ROBOT: no commands';
      e.className = 'enable replay';
    } else {
      e.textContent = current.enable ? 'ENABLED (held)' : stopLatched ? 'STOP (space)' : 'RELEASED';
      e.className = 'enable ' + (current.enable ? 'on' : 'off');
    }
    $('c-lin').textContent = `${fmt(current.linear)} m/s`;
    $('c-ang').textContent = `${fmt(current.angular)} rad/s`;
  }

  // The gamepad rumbles in proportion to the force, where the browser can.
  let lastRumble = 0;
  function rumble(magnitude) {
    const pad = gamepad(), t = performance.now();
    if (!pad || !pad.vibrationActuator || !(magnitude > 0.02) || t - lastRumble < 100) return;
    lastRumble = t;
    const m = Math.min(1, magnitude);
    pad.vibrationActuator.playEffect('dual-rumble',
      { startDelay: 0, duration: 120, weakMagnitude: m, strongMagnitude: m }).catch(() => {});
  }

  connect();
})();
