// The shared remote view, page side.
//
// Performer: the "Share" button or `/?share` creates a room on the relay of
// `selftouch serve` (POST /api/rooms), publishes on its WebSocket (hello
// first on every connection, then one performer frame per solved frame) and
// shows the viewer link. The address becomes `/?share=ROOM#TOKEN`, so a
// reload resumes the same room (the token stays in the fragment: never sent
// to a server). Without a relay (a plain static host) or with
// `/?share=local`, frames go over a BroadcastChannel to other tabs of this
// browser instead (`/?share=ROOM&local`, viewer link `/?view=ROOM&local`).
//
// Viewer: `/?view=ROOM` subscribes to the room's view socket (falls back to
// the BroadcastChannel when there is no relay); `&local` uses the
// BroadcastChannel only. Frames go to the wasm app's jitter buffer; the
// page's own avatar (pick a preset or open a file) is retargeted from them.
// The overlay says "waiting for the performer", "performer left",
// "stalled" (buffer ran dry) or nothing (live).

const RELAY_ROOMS = '/api/rooms';
const CHANNEL = (room) => `selftouch-room-${room}`;
/** Largest WebSocket send backlog before a frame is skipped, bytes. */
const MAX_BACKLOG = 64 * 1024;
/** A BroadcastChannel performer silent this long is taken as gone, ms. */
const LOCAL_SILENCE_MS = 3000;

const wsUrl = (path) => `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}${path}`;
const pageUrl = (query, hash = '') => `${location.origin}${location.pathname}${query}${hash}`;

function randomRoom() {
  const b = new Uint8Array(16);
  crypto.getRandomValues(b);
  return btoa(String.fromCharCode(...b)).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
}

/** What the address asks for: `{ role, room, local, token, fresh }` or null. */
export function remoteRequest(loc = location) {
  const q = new URLSearchParams(loc.search);
  const local = q.has('local');
  if (q.has('view')) return { role: 'viewer', room: q.get('view'), local };
  if (q.has('share')) {
    const v = q.get('share');
    if (v === '' || v === 'local') return { role: 'performer', room: null, local: v === 'local', fresh: true };
    return { role: 'performer', room: v, local, token: loc.hash.slice(1) || null, fresh: false };
  }
  return null;
}

function overlay() {
  let el = document.getElementById('remote-overlay');
  if (!el) {
    el = document.createElement('div');
    el.id = 'remote-overlay';
    el.setAttribute('role', 'status');
    document.getElementById('view').append(el);
  }
  return el;
}

/** Sharing from this page. */
export class Performer {
  constructor(app, show) {
    this.app = app;
    this.show = show;
    this.room = null;
    this.transport = null;
    this.viewerUrl = null;
    this.shareUrl = null;
    this.ws = null;
    this.bc = null;
    this.state = 'connecting';
    this.skipped = 0;
    this.retry = 500;
    this.closed = false;
  }

  /** Starts (or resumes, from `req`) publishing. */
  async start(req) {
    let ticket = null;
    if (!req.local && req.fresh) {
      try {
        const res = await fetch(RELAY_ROOMS, { method: 'POST' });
        if (res.status === 201) ticket = await res.json();
        else this.show(`no relay here (POST ${RELAY_ROOMS}: ${res.status}); sharing with tabs of this browser`);
      } catch (e) {
        this.show(`no relay here (${e.message}); sharing with tabs of this browser`);
      }
    } else if (!req.local && req.token) {
      ticket = { room: req.room, token: req.token, publish_path: `/ws/rooms/${req.room}/publish?token=${encodeURIComponent(req.token)}` };
    }
    if (ticket) {
      this.transport = 'relay';
      this.room = ticket.room;
      this.viewerUrl = pageUrl(`?view=${ticket.room}`);
      this.shareUrl = pageUrl(`?share=${ticket.room}`, `#${ticket.token}`);
      this.publishPath = ticket.publish_path;
      this.connect();
    } else {
      this.transport = 'local';
      this.room = req.room || randomRoom();
      this.viewerUrl = pageUrl(`?view=${this.room}&local`);
      this.shareUrl = pageUrl(`?share=${this.room}&local`);
      this.openChannel();
    }
    history.replaceState(null, '', this.shareUrl);
    addEventListener('pagehide', () => this.close());
    this.panel();
  }

  connect() {
    if (this.closed) return;
    const ws = new WebSocket(wsUrl(this.publishPath));
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    this.state = 'connecting';
    ws.onopen = () => {
      try {
        ws.send(this.app.remote_hello());
        this.state = 'live';
        this.retry = 500;
      } catch (e) {
        this.state = 'error';
        this.show(`cannot share: ${e.message}`);
      }
    };
    ws.onclose = () => {
      if (this.ws !== ws || this.closed) return;
      this.state = 'reconnecting';
      setTimeout(() => this.connect(), this.retry);
      this.retry = Math.min(5000, this.retry * 2);
    };
  }

  openChannel() {
    this.bc = new BroadcastChannel(CHANNEL(this.room));
    const hello = () => { try { this.bc.postMessage(this.app.remote_hello()); } catch (e) { this.show(`cannot share: ${e.message}`); } };
    this.bc.onmessage = (e) => { if (e.data && e.data.type === 'hello?') hello(); };
    hello();
    this.bc.postMessage({ type: 'status', publisher: true });
    this.state = 'live';
  }

  /** After each solved frame: send it. */
  afterFrame() {
    if (this.state !== 'live') return;
    try {
      if (this.ws) {
        if (this.ws.readyState !== WebSocket.OPEN) return;
        if (this.ws.bufferedAmount > MAX_BACKLOG) { this.skipped++; return; }
        this.ws.send(this.app.remote_frame());
      } else if (this.bc) {
        this.bc.postMessage(this.app.remote_frame());
      }
    } catch (e) {
      this.state = 'error';
      this.show(`sharing stopped: ${e.message}`);
    }
  }

  close() {
    if (this.closed) return;
    this.closed = true;
    this.state = 'closed';
    if (this.bc) { this.bc.postMessage({ type: 'status', publisher: false }); this.bc.close(); }
    if (this.ws) this.ws.close();
  }

  panel() {
    const box = document.getElementById('share-panel');
    if (!box) return;
    box.hidden = false;
    const input = box.querySelector('input');
    input.value = this.viewerUrl;
    box.querySelector('.via').textContent = this.transport === 'relay' ? 'via the relay' : 'tabs of this browser only (BroadcastChannel)';
    box.querySelector('button').onclick = async () => {
      input.select();
      try { await navigator.clipboard.writeText(this.viewerUrl); this.show('viewer link copied'); } catch { document.execCommand?.('copy'); }
    };
  }

  status(r) {
    return { role: 'performer', room: this.room, transport: this.transport, viewerUrl: this.viewerUrl, shareUrl: this.shareUrl, framesSent: r.framesSent, framesReceived: 0, latencyMs: null, state: this.state, skipped: this.skipped };
  }
}

/** Watching a room. */
export class Viewer {
  constructor(app, show) {
    this.app = app;
    this.show = show;
    this.left = false;
    this.errors = 0;
    this.lastFrameMs = null;
    this.transport = null;
    this.retry = 500;
    this.lastError = null;
  }

  start(req) {
    this.room = req.room;
    this.el = overlay();
    if (req.local) this.openChannel(); else this.connect(true);
  }

  receive(data) {
    const now = performance.now();
    try {
      this.app.remote_receive(new Uint8Array(data), now);
      this.lastFrameMs = now;
      this.left = false;
    } catch (e) {
      this.errors++;
      this.lastError = e.message;
    }
  }

  onStatus(msg) {
    if (msg && msg.type === 'status') this.left = !msg.publisher;
  }

  connect(first) {
    const ws = new WebSocket(wsUrl(`/ws/rooms/${this.room}/view`));
    ws.binaryType = 'arraybuffer';
    let opened = false;
    ws.onopen = () => { opened = true; this.transport = 'relay'; this.retry = 500; };
    ws.onmessage = (e) => {
      if (typeof e.data === 'string') { try { this.onStatus(JSON.parse(e.data)); } catch { /* not ours */ } } else this.receive(e.data);
    };
    ws.onclose = () => {
      if (first && !opened) { this.show('no relay here: watching tabs of this browser'); this.openChannel(); return; }
      this.left = true;
      setTimeout(() => this.connect(false), this.retry);
      this.retry = Math.min(5000, this.retry * 2);
    };
  }

  openChannel() {
    this.transport = 'local';
    this.bc = new BroadcastChannel(CHANNEL(this.room));
    this.bc.onmessage = (e) => {
      if (e.data instanceof Uint8Array || e.data instanceof ArrayBuffer) this.receive(e.data);
      else this.onStatus(e.data);
    };
    this.bc.postMessage({ type: 'hello?' });
  }

  state(r) {
    if (this.transport === 'local' && this.lastFrameMs !== null && performance.now() - this.lastFrameMs > LOCAL_SILENCE_MS) this.left = true;
    if (this.left) return 'left';
    if (!r.performer || r.playout === 'empty') return 'waiting';
    return r.playout === 'stalled' ? 'stalled' : 'live';
  }

  /** After each frame: the overlay. */
  afterFrame() {
    const r = this.app.remote_status();
    const st = this.state(r);
    const text = { waiting: 'Waiting for the performer…', left: 'The performer left — waiting for them to come back', stalled: 'Stalled: no frames, holding the last pose', live: '' }[st];
    if (this.el.textContent !== text) this.el.textContent = text;
    this.el.dataset.state = st;
    this.el.hidden = st === 'live';
  }

  status(r) {
    return { role: 'viewer', room: this.room, transport: this.transport, framesSent: 0, framesReceived: r.framesReceived, latencyMs: r.latencyMs, state: this.state(r), malformed: r.malformed, pageErrors: this.errors, lastError: this.lastError, playout: r.playout, jitter: r.jitter };
  }
}

/** Starts what the address asks for; resolves to the Performer / Viewer or null. */
export async function startRemote(app, show, req = remoteRequest()) {
  if (!req) return null;
  if (req.role === 'viewer') {
    const v = new Viewer(app, show);
    v.start(req);
    return v;
  }
  const p = new Performer(app, show);
  await p.start(req);
  return p;
}
