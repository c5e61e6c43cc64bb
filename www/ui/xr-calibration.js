// The guided performer calibration (issue 9 item 3): a panel listing the
// seven steps with a progress indicator. Each step says what to do and what
// it measures, shows the hold progress (the posture must be held still for
// a second) or what is still missing, and moves on by itself when the Rust
// CalibrationFlow accepts it. The finished calibration is used at once,
// kept in IndexedDB (the avatar cache of ui/calibration.js, under the key
// below) and can be downloaded as the shared versioned calibration JSON.
import { cachedCalibration, storeCalibration } from './calibration.js';
import { showError, showInfo, errorText } from './messages.js';

/** IndexedDB key of the live performer's calibration. */
export const PERFORMER_KEY = 'performer:live';

/** Per step (CalibrationStep, snake_case): title and what it measures. */
export const STEPS = [
  ['stand_straight', 'Stand straight', 'Stand straight and look ahead. Measures your height, eye height and sacrum height.'],
  ['arms_out', 'Arms out', 'Hold both arms out to the sides, palms down. Measures arm span and shoulder width; your finger lengths come from the hand tracking.'],
  ['palm_on_chest', 'Palm on chest', 'Put one palm flat on your chest. Measures the depth of your chest.'],
  ['palm_on_belly', 'Palm on belly', 'Put one palm flat on your belly. Measures the depth of your belly.'],
  ['hands_on_hips', 'Hands on hips', 'Put both hands on your hips. Measures the width of your hips.'],
  ['hand_on_forearm', 'Hand on forearm', 'Hold one arm forward and lay the other hand on its forearm. Measures the forearm\u2019s thickness.'],
  ['fingertip_to_fingertip', 'Fingertip to fingertip', 'Touch your index fingertips together. Scales the finger surfaces so they touch when yours do.'],
];

/** Gives the app the stored performer calibration, if any; returns whether one was used. */
export async function restorePerformerCalibration(app) {
  const json = await cachedCalibration(PERFORMER_KEY);
  if (!json) return false;
  try { app.set_performer_calibration(json); return true; } catch (e) { console.warn(`stored performer calibration refused: ${errorText(e)}`); return false; }
}

/** The panel in `#xr-calibration`; `show(status)` every frame. */
export class CalibrationPanel {
  constructor(app) {
    this.app = app;
    this.root = document.getElementById('xr-calibration');
    this.list = this.root.querySelector('ol');
    this.list.replaceChildren(...STEPS.map(([id, title]) => {
      const li = document.createElement('li');
      li.dataset.step = id;
      li.textContent = title;
      return li;
    }));
    this.title = this.root.querySelector('.step-title');
    this.text = this.root.querySelector('.step-text');
    this.need = this.root.querySelector('.step-need');
    this.hold = this.root.querySelector('progress.hold');
    this.overall = this.root.querySelector('progress.overall');
    this.result = this.root.querySelector('.result');
    this.accepted = false;
    this.lastJson = null;
    const on = (sel, f) => this.root.querySelector(sel).addEventListener('click', () => { try { f(); } catch (e) { showError(errorText(e)); } });
    on('button.start', () => this.start());
    on('button.skip', () => app.xr_calibration_skip());
    on('button.cancel', () => { app.xr_calibration_cancel(); this.render(null); });
    on('button.export', () => this.download());
  }

  start() {
    this.app.xr_calibration_start();
    this.accepted = false;
    this.result.textContent = '';
    showInfo('Calibration: follow the steps; hold each posture still for a second.');
  }

  /** Downloads the live performer's calibration document (the avatars' versioned format). */
  download() {
    const json = this.app.performer_calibration_document();
    const url = URL.createObjectURL(new Blob([json], { type: 'application/json' }));
    const a = document.createElement('a');
    a.href = url;
    a.download = 'performer-calibration.json';
    a.click();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  /** Updates from `status` (the app's status JSON). */
  show(status) {
    const c = status.xr?.calibration ?? null;
    this.root.querySelector('button.start').disabled = !status.xr?.active;
    if (c && c.done && !this.accepted) {
      this.accepted = true;
      try {
        this.lastJson = this.app.xr_calibration_accept();
        storeCalibration(PERFORMER_KEY, this.lastJson);
        const cal = JSON.parse(this.lastJson);
        this.result.textContent = `Calibrated: height ${cal.height_m.toFixed(2)} m, arm span ${cal.arm_span_m.toFixed(2)} m, hips ${(cal.hip_width_m * 100).toFixed(0)} cm (stored; Export downloads it)`;
        showInfo('Calibration finished and stored');
      } catch (e) { showError(errorText(e)); }
      this.app.xr_calibration_cancel();
    }
    this.render(c);
  }

  render(c) {
    this.root.classList.toggle('running', !!c);
    const index = c ? c.index : -1;
    for (const [i, li] of [...this.list.children].entries()) {
      li.className = !c ? '' : i < index ? 'done' : i === index ? 'current' : '';
    }
    if (!c) {
      this.title.textContent = 'Not running';
      this.text.textContent = 'Enter XR, then start: seven short postures fit the performer to your body.';
      this.need.textContent = '';
      this.hold.value = 0;
      this.overall.value = 0;
      return;
    }
    const step = STEPS[Math.min(index, STEPS.length - 1)];
    this.title.textContent = c.done ? 'Done' : `Step ${index + 1} of ${c.count}: ${step[1]}`;
    this.text.textContent = c.done ? 'Calibration finished.' : step[2];
    this.need.textContent = c.holding ? 'Hold still…' : c.need;
    this.hold.value = c.progress;
    this.overall.value = (index + (c.done ? 0 : c.progress)) / c.count;
  }
}
