// VMC into the page (and back out), page side.
//
// `selftouch serve --vmc-port P` receives VMC (OSC over UDP: SlimeVR,
// mocopi, XR Animator, Warudo, VirtualMotionCapture…) and streams each
// frame to pages on the WebSocket `/vmc/ws`, in the remote view's wire
// format (src/remote: one hello with the performer skeleton and its
// calibration, then one performer frame per VMC frame). The page feeds
// those bytes to `app.remote_receive`, the same performer-frame path a
// remote performer takes (jitter buffer → Session::solve → every avatar
// view), so the avatars follow the VMC performer.
//
// The "VMC" button is shown only when the server says VMC is on
// (`GET /vmc/latest` → `enabled`); `/?vmc` starts at once. With
// `serve --vmc-send HOST:PORT` the page also posts the retargeted avatar's
// bones (`app.vmc_avatar_pose()`, canonical VRM rotations) to
// `POST /vmc/pose` at most 30 times a second, one request at a time, and
// the server sends them on as VMC bundles.
//
// `status().vmc`: `{ enabled, connected, state, frames, lastSequence,
// tracking: { hands, fingers, feet, head }, malformed, lastError,
// latencyMs, sendTo, sent, sendErrors }` (`frames` = performer frames
// received; `lastSequence` = their wire sequence number; `latencyMs` =
// median UDP receipt at the server → arrival here, from the hello's epoch;
// `server`: what the server counted, polled from `/vmc/latest` once a
// second while connected: `{ packets, badPackets, unknownBones, badValues,
// lastError, warnings, dropped }` — malformed OSC is named there with the
// sender and byte offset, bad values with the message and bone).

/** Most pose posts per second. */
export const SEND_HZ = 30;

const wsUrl = (path) => `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}${path}`;

/** The 7 tracking bits of a performer frame (src/remote docs, byte 14). */
function trackingOf(bytes) {
  const b = bytes[14];
  const bit = (i) => (b & (1 << i)) !== 0;
  return { hands: [bit(0), bit(1)], fingers: [bit(2), bit(3)], feet: [bit(4), bit(5)], head: bit(6) };
}

export class VmcLink {
  constructor(app, show, info) {
    this.app = app;
    this.show = show;
    this.enabled = info?.enabled === true;
    this.sendTo = info?.send ?? null;
    this.ws = null;
    this.connected = false;
    this.state = this.enabled ? 'off' : 'disabled';
    this.frames = 0;
    this.lastSequence = null;
    this.tracking = null;
    this.malformed = 0;
    this.lastError = null;
    this.sent = 0;
    this.sendErrors = 0;
    this.lastSendMs = -Infinity;
    this.inFlight = false;
    this.retry = 500;
    this.closed = false;
    this.server = null;
    this.polling = false;
    this.lastPollMs = -Infinity;
  }

  /** Reads the server's counters (at most once a second, one at a time). */
  poll() {
    const now = performance.now();
    if (this.polling || now - this.lastPollMs < 1000) return;
    this.polling = true;
    this.lastPollMs = now;
    fetch('/vmc/latest', { cache: 'no-store' })
      .then((r) => r.json())
      .then((l) => {
        this.server = {
          packets: l.stats?.packets ?? 0,
          badPackets: l.stats?.bad_packets ?? 0,
          unknownBones: l.stats?.unknown_bones ?? 0,
          badValues: l.stats?.bad_values ?? 0,
          lastError: l.last_error ?? null,
          warnings: (l.warnings || []).slice(-3),
          dropped: l.ws?.dropped ?? 0,
          frames: l.ws?.frames ?? 0,
        };
      })
      .catch(() => { /* the stream's own state says whether the server is there */ })
      .finally(() => { this.polling = false; });
  }

  /** Opens the stream (again after a drop, backing off up to 5 s). */
  start() {
    if (!this.enabled || this.ws) return;
    this.closed = false;
    const ws = new WebSocket(wsUrl('/vmc/ws'));
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    this.state = 'connecting';
    ws.onopen = () => { this.connected = true; this.state = 'live'; this.retry = 500; };
    ws.onmessage = (e) => { if (typeof e.data !== 'string') this.receive(new Uint8Array(e.data)); };
    ws.onclose = (e) => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.connected = false;
      if (e.code === 1008) this.lastError = `server dropped this page: ${e.reason}`;
      if (this.closed) { this.state = 'off'; return; }
      this.state = 'reconnecting';
      setTimeout(() => this.start(), this.retry);
      this.retry = Math.min(5000, this.retry * 2);
    };
  }

  stop() {
    this.closed = true;
    if (this.ws) this.ws.close();
  }

  receive(bytes) {
    try {
      this.app.remote_receive(bytes, performance.now());
      if (bytes.length >= 30 && bytes[3] === 2) {
        this.frames++;
        this.lastSequence = bytes[4] | (bytes[5] << 8);
        this.tracking = trackingOf(bytes);
      }
    } catch (e) {
      // A bad frame is counted and named; the stream goes on.
      this.malformed++;
      this.lastError = `VMC frame ${this.frames + this.malformed}: ${e.message}`;
    }
  }

  /** After each page frame: post the retargeted pose when due. */
  afterFrame() {
    if (this.connected) this.poll();
    if (!this.sendTo || !this.connected || this.inFlight) return;
    const now = performance.now();
    if (now - this.lastSendMs < 1000 / SEND_HZ) return;
    let body;
    try {
      body = JSON.stringify(this.app.vmc_avatar_pose());
    } catch (e) {
      this.lastError = `VMC send: ${e.message}`;
      return;
    }
    this.lastSendMs = now;
    this.inFlight = true;
    fetch('/vmc/pose', { method: 'POST', headers: { 'content-type': 'application/json' }, body })
      .then(async (res) => {
        if (res.ok) this.sent++;
        else { this.sendErrors++; this.lastError = `POST /vmc/pose: ${res.status} ${(await res.text()).slice(0, 200)}`; }
      })
      .catch((e) => { this.sendErrors++; this.lastError = `POST /vmc/pose: ${e.message}`; })
      .finally(() => { this.inFlight = false; });
  }

  status(remote) {
    return {
      enabled: this.enabled,
      connected: this.connected,
      state: this.state,
      frames: this.frames,
      lastSequence: this.lastSequence,
      tracking: this.tracking,
      malformed: this.malformed,
      lastError: this.lastError,
      latencyMs: remote?.latencyMs ?? null,
      playout: remote?.playout ?? null,
      sendTo: this.sendTo,
      sent: this.sent,
      sendErrors: this.sendErrors,
      server: this.server,
    };
  }
}

/**
 * Asks the server whether VMC is on; shows the "VMC" button if so and
 * starts at once with `/?vmc`. Resolves to the VmcLink (disabled on a
 * static host or without `--vmc-port`).
 */
export async function setupVmc(app, show) {
  let info = null;
  try {
    const res = await fetch('/vmc/latest', { cache: 'no-store' });
    if (res.ok && (res.headers.get('content-type') || '').includes('json')) info = await res.json();
  } catch { /* a static host: no VMC */ }
  const link = new VmcLink(app, show, info);
  if (!link.enabled) return link;
  const header = document.querySelector('header');
  const button = document.createElement('button');
  button.id = 'vmc';
  button.textContent = 'VMC';
  button.title = `drive the performer from the VMC stream the server receives on UDP ${info.port}${link.sendTo ? `; the retargeted avatar goes out to ${link.sendTo}` : ''}`;
  button.setAttribute('aria-pressed', 'false');
  button.addEventListener('click', () => {
    if (link.ws) { link.stop(); button.setAttribute('aria-pressed', 'false'); show('VMC stopped'); return; }
    link.start();
    button.setAttribute('aria-pressed', 'true');
    show(`VMC: following the stream on UDP ${info.port}`);
  });
  header?.insertBefore(button, document.getElementById('backend'));
  if (new URLSearchParams(location.search).has('vmc')) button.click();
  return link;
}
