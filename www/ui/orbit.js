// Mouse and keyboard camera, like any 3D viewer: left drag orbits, right or
// shift drag pans, wheel zooms; on the focused canvas the W/A/S/D keys orbit,
// Q/E zoom and F frames everything again.
export function setupOrbit(app, canvas) {
  let last = null;
  let panning = false;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    last = [e.clientX, e.clientY];
    panning = e.button === 2 || e.shiftKey;
    canvas.setPointerCapture(e.pointerId);
    canvas.focus();
  });
  canvas.addEventListener('pointerup', () => { last = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!last) return;
    const [dx, dy] = [e.clientX - last[0], e.clientY - last[1]];
    if (panning) app.pan(dx, dy); else app.orbit(dx, dy);
    last = [e.clientX, e.clientY];
  });
  canvas.addEventListener('wheel', (e) => { e.preventDefault(); app.zoom(-e.deltaY / 100); }, { passive: false });
  canvas.addEventListener('keydown', (e) => {
    const k = e.key.toLowerCase();
    const orbit = { a: [-20, 0], d: [20, 0], w: [0, -20], s: [0, 20] }[k];
    if (orbit) { app.orbit(...orbit); e.preventDefault(); }
    else if (k === 'q') { app.zoom(-1); e.preventDefault(); }
    else if (k === 'e') { app.zoom(1); e.preventDefault(); }
    else if (k === 'f') { app.reset_camera(); e.preventDefault(); }
  });
}
