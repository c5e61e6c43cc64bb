// Type check of the wasm-bindgen declarations (`npm run check:types`, after
// `npm run build:web`): the page's use of the API, written in TypeScript.
import init, { App } from './pkg/selftouch.js';

export async function useApi(canvas: HTMLCanvasElement): Promise<string> {
  await init();
  const app: App = await App.new(canvas);
  const backend: string = app.backend();
  const info: unknown = app.load_preset_avatar('ogre');
  app.load_preset_take('arm-raise');
  const bytes: Uint8Array = new Uint8Array(0);
  try { app.load_avatar(bytes, 'empty.glb'); } catch (e) { console.log((e as Error).message); }
  app.set_method('direct');
  app.seek(0);
  app.step(1 / 60);
  app.orbit(0.1, 0.0);
  app.zoom(1);
  app.resize(640, 480);
  app.frame();
  const times: Float32Array = app.solve_times();
  const bvh: Uint8Array = app.export('bvh');
  const status: unknown = app.status();
  const presets: unknown = App.presets();
  return `${backend} ${String(info)} ${times.length} ${bvh.length} ${JSON.stringify(status)} ${JSON.stringify(presets)}`;
}
