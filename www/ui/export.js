// Export buttons: the retargeted take as BVH, GLB or VRMA, downloaded.
import { showError, showInfo, errorText } from './messages.js';

const MIME = { bvh: 'text/plain', glb: 'model/gltf-binary', vrma: 'model/gltf-binary' };

export function setupExport(app) {
  for (const b of document.querySelectorAll('#export button')) {
    b.addEventListener('click', () => {
      const format = b.dataset.format;
      try {
        const bytes = app.export(format);
        const s = app.status();
        const name = `${s.take ? s.take.name : 'take'}-on-${s.avatar ? s.avatar.name : 'avatar'}-${s.method}.${format}`;
        const url = URL.createObjectURL(new Blob([bytes], { type: MIME[format] }));
        const a = document.createElement('a');
        a.href = url;
        a.download = name;
        a.click();
        setTimeout(() => URL.revokeObjectURL(url), 1000);
        showInfo(`Exported ${name} (${(bytes.length / 1024).toFixed(0)} KiB)`);
      } catch (e) {
        showError(errorText(e));
      }
    });
  }
}
