// Type check of the wasm-bindgen declarations (`npm run check:types`, after
// `npm run build:web`): the page's use of the API, written in TypeScript.
import init, { App } from './pkg/selftouch.js';

export async function useApi(canvas: HTMLCanvasElement): Promise<string> {
  await init();
  const app: App = await App.new(canvas);
  const backend: string = app.backend();
  const bytes: Uint8Array = new Uint8Array(0);
  try { app.load_avatar(bytes, 'empty.glb'); } catch (e) { console.log((e as Error).message); }
  const info: unknown = app.load_preset_avatar('ogre');
  const json: string = app.calibrate();
  app.apply_calibration(json);
  app.load_preset_take('arm-raise');
  try { app.load_take(bytes, 'empty.bvh'); } catch (e) { console.log((e as Error).message); }
  app.set_method('egocentric');
  app.set_layout(8, false);
  app.set_overlays(false);
  app.set_element_overlays(true);
  app.seek(0);
  app.step(1 / 60);
  app.orbit(0.1, 0.0);
  app.pan(1, 1);
  app.zoom(1);
  app.reset_camera();
  app.resize(640, 480);
  app.frame();
  const times: Float32Array = app.solve_times();
  const contact: Float32Array = app.series('contact');
  const mean: number = app.time_method('direct', 1);
  const probe: unknown = app.contact_probe();
  const bvh: Uint8Array = app.export('bvh');
  const status: unknown = app.status();
  const presets: unknown = App.presets();
  // The live path (www/xr.js): flat typed arrays, no per-joint objects.
  app.xr_begin();
  const hand = new Float32Array(25 * 8);
  app.xr_frame(0, new Float32Array([0, 1.6, 0, 0, 0, 0, 1]), hand, new Float32Array(0), new Float32Array(0));
  app.xr_calibration_start();
  const step: unknown = app.xr_calibration_status();
  app.xr_calibration_skip();
  try { app.set_performer_calibration(app.xr_calibration_accept()); } catch (e) { console.log((e as Error).message); }
  app.xr_calibration_cancel();
  const doc: string = app.performer_calibration_document();
  const live: boolean = app.xr_active();
  const xrTimes: Float32Array = app.xr_solve_times();
  app.xr_end();
  return `${backend} ${String(info)} ${times.length} ${contact.length} ${mean} ${JSON.stringify(probe)} ${bvh.length} ${JSON.stringify(status)} ${JSON.stringify(presets)} ${JSON.stringify(step)} ${doc.length} ${live} ${xrTimes.length}`;
}
