// WebHID trackers, page side: the "Trackers" panel.
//
// "Connect tracker…" calls `navigator.hid.requestDevice` with the filters
// of the Rust driver table (`App.hid_filters()`: every device a decoder
// exists for; today the Sony DualShock 4, whose reports are publicly
// documented, see src/hid/ds4.rs). Each `inputreport` goes to
// `handleReport(deviceInfo, reportId, dataView)`, which hands the bytes to
// the Rust decoder (`app.hid_report`: report → orientation, and position
// where the device gives one). The user picks the body part each tracker
// drives (the `assign.rs` rule: one tracker per part, one part per
// tracker) and may take the current reading as that part's T-pose
// ("Calibrate"); from the next solve the part's orientation in the
// performer frame is the tracker's, and the part is marked tracked.
//
// Headless Chromium has no HID device (and no permission prompt), so the
// browser test calls `handleReport` directly with the recorded report
// fixture (tests/fixtures/hid/ds4_usb.bin, the bytes the Rust tests read):
// the handler takes plain `(deviceInfo, reportId, DataView)` for that
// reason. Without `navigator.hid` (Firefox, Safari) the panel says so.
//
// Bad reports never stop the page: the Rust side returns an error naming
// the device and the report; it is counted (`status().hid.errors`, per
// device) and the last one is shown.
//
// `status().hid`: `{ available, devices: [{ device, reports, errors,
// orientation: [x,y,z,w], bone, lastError }], errors, lastError,
// appliedFrames }`.

/** Parts a tracker can drive (VRM 1.0 names). */
export const PARTS = ['head', 'chest', 'hips', 'leftUpperArm', 'leftLowerArm', 'leftHand', 'rightUpperArm', 'rightLowerArm', 'rightHand', 'leftUpperLeg', 'leftLowerLeg', 'leftFoot', 'rightUpperLeg', 'rightLowerLeg', 'rightFoot'];

const hex4 = (v) => v.toString(16).padStart(4, '0');

export class Trackers {
  constructor(app, show) {
    this.app = app;
    this.show = show;
    this.available = typeof navigator !== 'undefined' && 'hid' in navigator;
    this.filters = JSON.parse(app.constructor.hid_filters());
    this.devices = new Map(); // key → HIDDevice (real devices only)
    this.rows = new Map(); // key → panel row
    this.keys = new WeakMap(); // HIDDevice → key
    this.lastError = null;
    this.panel = this.buildPanel();
  }

  /**
   * The key of a device: `vvvv:pppp#n`, n counting the HIDDevices of that
   * id in the order they first reported. A plain `{ vendorId, productId }`
   * description (tests, tools) is device `#0` of its id unless it has `key`.
   */
  keyOf(info) {
    if (info.key) return info.key;
    const known = this.keys.get(info);
    if (known) return known;
    const base = `${hex4(info.vendorId)}:${hex4(info.productId)}`;
    let key = `${base}#0`;
    if (typeof HIDDevice !== 'undefined' && info instanceof HIDDevice) {
      let n = 0;
      while (this.rows.has(`${base}#${n}`)) n++;
      key = `${base}#${n}`;
      this.keys.set(info, key);
    }
    return key;
  }

  /**
   * One input report: `deviceInfo` is `{ vendorId, productId, productName?, key? }`
   * (a HIDDevice works), `reportId` the report id, `data` a DataView of the
   * report without its id (as `inputreport` gives it). Returns the reading
   * `{ device, orientation, positionM, timeS, buttons, battery }`, or null
   * when the report was refused (counted, named in `lastError`).
   */
  handleReport(deviceInfo, reportId, data) {
    const key = this.keyOf(deviceInfo);
    if (!this.rows.has(key)) this.addRow(key, deviceInfo);
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    try {
      return this.app.hid_report(key, deviceInfo.vendorId, deviceInfo.productId, reportId, bytes);
    } catch (e) {
      this.lastError = e.message;
      return null;
    }
  }

  /** Assigns tracker `key` to the VRM bone `bone` (or none for ''). */
  assign(key, bone) {
    if (bone) this.app.hid_assign(key, bone); else this.app.hid_unassign(key);
    // Another tracker may have lost that bone: refresh every row's choice.
    this.refresh();
  }

  calibrate(key) {
    this.app.hid_calibrate(key);
  }

  async connect() {
    if (!this.available) { this.show('WebHID is not available in this browser'); return; }
    let picked;
    try {
      picked = await navigator.hid.requestDevice({ filters: this.filters });
    } catch (e) {
      this.show(`no tracker: ${e.message}`);
      return;
    }
    for (const d of picked) {
      try {
        if (!d.opened) await d.open();
        // A DualShock 4 on Bluetooth sends the full report 0x11 (with the
        // motion sensors) only after its calibration feature report was
        // read; over USB report 0x01 always has them. Best effort.
        await d.receiveFeatureReport(0x05).catch(() => d.receiveFeatureReport(0x02)).catch(() => {});
        d.addEventListener('inputreport', (e) => this.handleReport(d, e.reportId, e.data));
        this.show(`tracker ${d.productName || 'HID device'} connected`);
      } catch (e) {
        this.show(`cannot open ${d.productName || 'the device'}: ${e.message}`);
      }
    }
  }

  buildPanel() {
    const aside = document.querySelector('aside');
    if (!aside) return null;
    const box = document.createElement('section');
    box.id = 'trackers';
    box.innerHTML = '<h2>Trackers</h2><button class="connect">Connect tracker…</button> <span class="note availability"></span><ul class="devices"></ul><div class="note last-error"></div>';
    const note = box.querySelector('.availability');
    const button = box.querySelector('.connect');
    if (this.available) {
      note.textContent = `WebHID: ${this.filters.length} device filters (DualShock 4)`;
    } else {
      note.textContent = 'This browser has no WebHID (navigator.hid): Firefox and Safari do not support it; use Chrome or Edge.';
      button.disabled = true;
    }
    button.addEventListener('click', () => this.connect());
    aside.insertBefore(box, document.getElementById('info'));
    return box;
  }

  addRow(key, info) {
    const li = document.createElement('li');
    li.dataset.device = key;
    const label = document.createElement('span');
    label.textContent = `${info.productName || 'tracker'} ${key} `;
    const select = document.createElement('select');
    select.setAttribute('aria-label', `body part of tracker ${key}`);
    for (const p of ['', ...PARTS]) {
      const o = document.createElement('option');
      o.value = p;
      o.textContent = p || '(no part)';
      select.append(o);
    }
    select.addEventListener('change', () => { try { this.assign(key, select.value); } catch (e) { this.show(e.message); } });
    const cal = document.createElement('button');
    cal.textContent = 'Calibrate (T-pose)';
    cal.addEventListener('click', () => { try { this.calibrate(key); this.show(`tracker ${key}: mounting set`); } catch (e) { this.show(e.message); } });
    const reading = document.createElement('span');
    reading.className = 'note reading';
    li.append(label, select, ' ', cal, ' ', reading);
    this.rows.set(key, { li, select, reading, device: info });
    this.panel?.querySelector('.devices').append(li);
  }

  /** Updates the panel from the status (cheap; called a few times a second). */
  refresh(st = this.status()) {
    for (const d of st.devices) {
      const row = this.rows.get(d.device);
      if (!row) continue;
      if (row.select.value !== (d.bone ?? '')) row.select.value = d.bone ?? '';
      const q = d.orientation ? d.orientation.map((v) => v.toFixed(3)).join(' ') : '–';
      row.reading.textContent = `${d.reports} reports${d.errors ? `, ${d.errors} bad` : ''}; q = ${q}`;
    }
    const err = this.panel?.querySelector('.last-error');
    if (err) err.textContent = st.lastError ? `last error: ${st.lastError}` : '';
  }

  status() {
    return { available: this.available, ...this.app.hid_status() };
  }
}

/** Builds the Trackers panel; returns the Trackers. */
export function setupHid(app, show) {
  const t = new Trackers(app, show);
  setInterval(() => { try { t.refresh(); } catch { /* the page shows errors elsewhere */ } }, 250);
  return t;
}
