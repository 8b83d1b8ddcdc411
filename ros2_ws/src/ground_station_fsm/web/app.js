// The phone page of phone_bridge: pair, tilt (or drag the joystick) to fly in the pilot
// frame {C}. Protocol: docs/PHONE.md (version 1). No build step, no dependencies.
'use strict';

const PROTOCOL = 1;
const CONTROL_HZ = 20;                       // controls sent per second while pilot
const DEG = Math.PI / 180;
const $ = (id) => document.getElementById(id);

const app = {
  ws: null, paired: false, role: 'viewer', seq: 0, retry: 0, limits: null,
  token: '', tilt: null, neutral: null, motion: false, motionSeen: false,
  joystick: [0, 0], history: [], last: null,
};

// ------------------------------------------------------------------ pairing

function tokenFromUrl() {
  const hash = new URLSearchParams(location.hash.slice(1));
  return hash.get('token') || '';
}

function clientName() {
  const ua = navigator.userAgent;
  const m = ua.match(/\(([^;)]+)/);
  return ((m ? m[1] : 'browser') + ' ' + Math.random().toString(36).slice(2, 6)).slice(0, 40);
}
const NAME = clientName();

function connect() {
  const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
  const ws = new WebSocket(`${scheme}://${location.host}/ws`);
  app.ws = ws;
  setConn('connecting', 'warn');
  ws.onopen = () => {
    app.retry = 0;
    setConn('connected', 'warn');
    send({ type: 'hello', token: app.token, protocol: PROTOCOL, client: NAME });
  };
  ws.onmessage = (event) => {
    let msg;
    try { msg = JSON.parse(event.data); } catch (e) { return; }
    handle(msg);
  };
  ws.onclose = (event) => {
    app.paired = false;
    setConn(event.reason ? `offline: ${event.reason}` : 'offline', 'bad');
    if (event.code === 1008) {           // policy: wrong token; ask again
      showPair(event.reason || 'refused');
      return;
    }
    app.retry = Math.min(app.retry + 1, 5);
    setTimeout(connect, 500 * app.retry);
  };
}

function send(msg) {
  if (app.ws && app.ws.readyState === WebSocket.OPEN) app.ws.send(JSON.stringify(msg));
}

function handle(msg) {
  switch (msg.type) {
    case 'ack':
      if (msg.of === 'hello') {
        app.paired = true;
        app.limits = msg.limits;
        setRole(msg.role);
        setConn('paired', 'ok');
        $('pair').hidden = true;
        $('fly').hidden = false;
        sessionStorage.setItem('vaa-token', app.token);
      } else if (msg.of === 'takeover') {
        setRole(msg.role);
      }
      break;
    case 'role':
      setRole(msg.role, msg.pilot);
      break;
    case 'error':
      if (!app.paired) $('pair-error').textContent = `${msg.field ? msg.field + ': ' : ''}${msg.reason}`;
      else $('message').textContent = `bridge: ${msg.field ? msg.field + ': ' : ''}${msg.reason}`;
      break;
    case 'state':
      showState(msg);
      break;
  }
}

function showPair(why) {
  $('pair').hidden = false;
  $('fly').hidden = true;
  $('pair-error').textContent = why || '';
}

function setConn(text, kind) {
  const el = $('conn');
  el.textContent = text;
  el.className = `pill ${kind}`;
}

function setRole(role, pilot) {
  app.role = role;
  const el = $('role');
  el.textContent = role === 'pilot' ? 'you fly' : `view only${pilot ? ' (' + pilot + ')' : ''}`;
  el.className = `pill ${role === 'pilot' ? 'ok' : 'warn'}`;
  $('takeover').hidden = role === 'pilot';
  document.querySelectorAll('[data-button]').forEach((b) => { b.disabled = role !== 'pilot'; });
}

// ------------------------------------------------------------------ inputs

function screenAngle() {
  if (screen.orientation && typeof screen.orientation.angle === 'number') return screen.orientation.angle;
  return typeof window.orientation === 'number' ? window.orientation : 0;
}

function wrap180(a) { return ((a + 540) % 360) - 180; }

// Device orientation (deg) -> tilt {forward, right, twist} (rad) relative to the neutral pose,
// in the screen's frame: forward = the top edge of the screen tipped away from the pilot.
function tiltFrom(o, n) {
  const db = o.beta - n.beta, dg = o.gamma - n.gamma, da = wrap180((o.alpha || 0) - (n.alpha || 0));
  let f, r;
  switch (((screenAngle() % 360) + 360) % 360) {
    case 90: f = dg; r = db; break;
    case 180: f = db; r = -dg; break;
    case 270: f = -dg; r = -db; break;
    default: f = -db; r = dg;
  }
  const clamp = (x) => Math.max(-89, Math.min(89, x));
  return { forward: clamp(f) * DEG, right: clamp(r) * DEG, twist: -da * DEG };
}

function onOrientation(event) {
  if (event.beta === null || event.gamma === null) return;
  const o = { alpha: event.alpha, beta: event.beta, gamma: event.gamma };
  app.motionSeen = true;
  app.last = o;
  if (!app.neutral) app.neutral = o;
  app.tilt = tiltFrom(o, app.neutral);
}

async function enableMotion() {
  if (app.motion) {                       // toggle off: back to the joystick
    app.motion = false;
    app.tilt = null;
    $('motion').textContent = 'Enable tilt';
    return;
  }
  if (typeof DeviceOrientationEvent === 'undefined') {
    $('message').textContent = 'no motion sensors here: use the joystick';
    return;
  }
  if (typeof DeviceOrientationEvent.requestPermission === 'function') {
    try {
      const answer = await DeviceOrientationEvent.requestPermission();
      if (answer !== 'granted') { $('message').textContent = 'motion sensors refused: use the joystick'; return; }
    } catch (e) { $('message').textContent = `motion sensors: ${e}`; return; }
  }
  window.addEventListener('deviceorientation', onOrientation);
  app.motion = true;
  app.neutral = null;
  $('motion').textContent = 'Tilt on';
  setTimeout(() => {
    if (app.motion && !app.motionSeen) $('message').textContent = 'no orientation events: use the joystick';
  }, 1500);
}

function zeroTilt() {
  app.neutral = app.last;
  if (app.last) app.tilt = tiltFrom(app.last, app.neutral);
}

function setupJoystick() {
  const pad = $('pad'), knob = $('knob');
  let active = null;
  const move = (event) => {
    const box = pad.getBoundingClientRect();
    const radius = box.width / 2;
    let x = (event.clientX - box.left - radius) / radius;
    let y = (event.clientY - box.top - radius) / radius;
    const n = Math.hypot(x, y);
    if (n > 1) { x /= n; y /= n; }
    app.joystick = [-y, x];                   // up on screen = forward, right = right
    knob.style.transform = `translate(${x * radius * 0.8}px, ${y * radius * 0.8}px)`;
  };
  pad.addEventListener('pointerdown', (e) => { active = e.pointerId; pad.setPointerCapture(e.pointerId); move(e); });
  pad.addEventListener('pointermove', (e) => { if (e.pointerId === active) move(e); });
  const release = (e) => {
    if (e.pointerId !== active) return;
    active = null;
    app.joystick = [0, 0];
    knob.style.transform = '';
  };
  pad.addEventListener('pointerup', release);
  pad.addEventListener('pointercancel', release);
}

function springBack(id) {          // sliders return to zero when let go
  const el = $(id);
  const reset = () => { el.value = 0; };
  el.addEventListener('pointerup', reset);
  el.addEventListener('touchend', reset);
  el.addEventListener('blur', reset);
}

function control() {
  const lim = app.limits || { max_speed: 1, max_climb: 0.5, max_yaw_rate: 1 };
  const msg = { type: 'control', seq: ++app.seq, t: Date.now(),
                up: Number($('climb').value) * lim.max_climb,
                yaw_lock: $('yaw-lock').checked };
  if (app.motion && app.tilt) {
    msg.tilt = { forward: app.tilt.forward, right: app.tilt.right };
    if (!msg.yaw_lock) msg.tilt.twist = app.tilt.twist;
  } else {
    msg.velocity = { forward: app.joystick[0] * lim.max_speed, right: app.joystick[1] * lim.max_speed };
  }
  const yawBar = Number($('yaw').value);
  if (!msg.yaw_lock && yawBar !== 0) msg.yaw_rate = yawBar * lim.max_yaw_rate;
  return msg;
}

function tick() {
  if (app.paired && app.role === 'pilot' && document.visibilityState === 'visible') send(control());
  drawTilt();
}

// ------------------------------------------------------------------ display

const fmt = (v, d = 2) => (v === null || v === undefined ? '-' : v.map((x) => (x === null ? '-' : x.toFixed(d))).join(' '));

function showState(s) {
  const fsm = s.fsm;
  $('fsm').textContent = fsm ? `${fsm.state} ${fsm.name}` : 'FSM -';
  $('fsm').className = `pill ${fsm ? 'ok' : 'bad'}`;
  if (fsm && fsm.message) $('message').textContent = fsm.message;
  const v = s.vehicle;
  $('armed').textContent = v ? (v.armed ? (v.failsafe ? `armed, failsafe ${v.failsafe}` : 'armed') : 'disarmed') : 'vehicle -';
  $('armed').className = `pill ${v ? (v.failsafe ? 'bad' : v.armed ? 'warn' : '') : 'bad'}`;
  const e = s.estimate;
  $('pos').textContent = e ? fmt(e.position_ned, 1) : '-';
  $('vel').textContent = e ? fmt(e.velocity_c.slice(0, 2)) : '-';
  $('att').textContent = e ? fmt(e.rpy.map((x) => x / DEG), 0) : '-';
  $('want').textContent = s.desired ? fmt(s.desired.velocity_c.slice(0, 2)) : '-';
  const l = s.link;
  $('link').textContent = l ? `${l.up ? 'up' : 'DOWN'} ${l.mocap_rate === null ? '-' : l.mocap_rate.toFixed(0)} Hz` : '-';
  $('link').title = l ? `radio ${l.up ? 'up' : 'down'}, Vicon relayed at ${l.mocap_rate} Hz, ${l.lost} messages lost` : '';
  if (s.pilot !== undefined && app.role !== 'pilot') setRole('viewer', s.pilot);
  app.history.push({ t: performance.now() / 1000, want: s.desired ? s.desired.velocity_c : null,
                     have: e ? e.velocity_c : null });
  while (app.history.length && app.history[0].t < performance.now() / 1000 - 10) app.history.shift();
  drawPlot();
}

function drawTilt() {
  const c = $('tilt'), g = c.getContext('2d'), w = c.width, r = w / 2 - 8;
  g.clearRect(0, 0, w, w);
  g.strokeStyle = '#3b4a5c'; g.lineWidth = 3;
  g.beginPath(); g.arc(w / 2, w / 2, r, 0, 2 * Math.PI); g.stroke();
  const lim = app.limits || { full_tilt: 0.5, deadzone: 0.05 };
  g.beginPath(); g.arc(w / 2, w / 2, r * lim.deadzone / lim.full_tilt, 0, 2 * Math.PI); g.stroke();
  let f = 0, rt = 0, text = 'joystick';
  if (app.motion && app.tilt) {
    f = app.tilt.forward / lim.full_tilt; rt = app.tilt.right / lim.full_tilt;
    text = `fwd ${(app.tilt.forward / DEG).toFixed(0)}°  right ${(app.tilt.right / DEG).toFixed(0)}°`;
  } else {
    [f, rt] = app.joystick;
  }
  const n = Math.hypot(f, rt); if (n > 1) { f /= n; rt /= n; }
  g.fillStyle = '#4aa3ff';
  g.beginPath(); g.arc(w / 2 + rt * r, w / 2 - f * r, 14, 0, 2 * Math.PI); g.fill();
  $('tilt-text').textContent = text;
}

function drawPlot() {
  const c = $('plot'), g = c.getContext('2d'), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const lim = (app.limits && app.limits.max_speed) || 1;
  const now = performance.now() / 1000;
  const y = (v) => H / 2 - (v / (lim * 1.2)) * (H / 2 - 4);
  g.strokeStyle = '#2a3747'; g.beginPath(); g.moveTo(0, H / 2); g.lineTo(W, H / 2); g.stroke();
  const series = [['want', 0, '#e3a33b'], ['have', 0, '#4aa3ff'], ['want', 1, '#a0722a'], ['have', 1, '#2f6aa5']];
  for (const [key, axis, color] of series) {
    g.strokeStyle = color; g.lineWidth = axis === 0 ? 3 : 2; g.beginPath();
    let started = false;
    for (const p of app.history) {
      if (!p[key]) { started = false; continue; }
      const x = W - ((now - p.t) / 10) * W;
      if (!started) { g.moveTo(x, y(p[key][axis])); started = true; } else g.lineTo(x, y(p[key][axis]));
    }
    g.stroke();
  }
  g.fillStyle = '#93a4b5'; g.font = '18px system-ui';
  g.fillText('forward: desired (orange) / actual (blue), right: darker; 10 s', 8, 20);
}

// ------------------------------------------------------------------ start

function start() {
  $('pair-form').addEventListener('submit', (event) => {
    event.preventDefault();
    app.token = $('token').value.trim();
    $('pair-error').textContent = '';
    if (app.ws) app.ws.onclose = null, app.ws.close();
    connect();
  });
  $('motion').addEventListener('click', enableMotion);
  $('zero').addEventListener('click', zeroTilt);
  $('takeover').addEventListener('click', () => send({ type: 'takeover' }));
  $('yaw-lock').addEventListener('change', () => { $('yaw').disabled = $('yaw-lock').checked; });
  document.querySelectorAll('[data-button]').forEach((b) => {
    b.addEventListener('click', () => send({ type: 'button', name: b.dataset.button }));
  });
  setupJoystick();
  springBack('climb');
  springBack('yaw');
  setInterval(tick, 1000 / CONTROL_HZ);
  app.token = tokenFromUrl() || sessionStorage.getItem('vaa-token') || '';
  $('token').value = app.token;
  if (app.token) connect();
}

start();
