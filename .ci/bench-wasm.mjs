// Runs the embed wasm (built by .ci/bench-wasm.sh into DIR/pkg) like
// `selftouch bench --json`: per method × avatar preset, the default take
// solved live frame by frame, one warm-up pass then the measured one; the
// solve time of each frame is the avatar's solve as the Solver measures it
// (performance.now(); `status().solveMicros`, the same span as the native
// bench's), in µs. Prints a JSON array of {method, avatar, frames, median_us,
// p95_us}, plus encode_median_us: the performer's encoding, paid once per
// frame whatever the number of avatars (not in the native records).
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { join, resolve } from 'node:path';

const dir = resolve(process.argv[2] ?? 'target/bench-wasm');
const require = createRequire(import.meta.url);
const { Solver } = require(join(dir, 'pkg', 'selftouch.js'));

const PRESETS = ['man', 'woman', 'child', 'ogre', 'performer'];
const METHODS = ['egocentric', 'direct', 'scaled-ik'];
const take = readFileSync('assets/takes/hand_on_belly.bvh');
const performerCal = readFileSync(join(dir, 'setups', 'take-performer.calibration.json'), 'utf8');

// Same as cmd_bench.rs: the element at round((n − 1)·q) of the sorted times.
function percentile(sorted, q) {
  if (sorted.length === 0) return 0;
  const k = Math.round((sorted.length - 1) * q);
  return sorted[Math.min(k, sorted.length - 1)];
}

const records = [];
for (const method of METHODS) {
  for (const preset of PRESETS) {
    const s = new Solver();
    s.loadPerformer(take, 'hand_on_belly.bvh', performerCal);
    s.loadAvatar(
      readFileSync(`assets/avatars/${preset}.glb`),
      `${preset}.glb`,
      readFileSync(join(dir, 'setups', `${preset}.calibration.json`), 'utf8'),
    );
    s.setMethod(method);
    const frames = s.takeInfo().frames;
    const times = [];
    const encode = [];
    for (let pass = 0; pass < 2; pass++) {
      s.reset();
      for (let i = 0; i < frames; i++) {
        s.solveTakeFrame(i);
        if (pass === 1) {
          const st = s.status();
          times.push(st.solveMicros);
          encode.push(st.encodeMicros);
        }
      }
    }
    times.sort((a, b) => a - b);
    encode.sort((a, b) => a - b);
    records.push({
      method,
      avatar: preset,
      frames: times.length,
      median_us: percentile(times, 0.5),
      p95_us: percentile(times, 0.95),
      encode_median_us: percentile(encode, 0.5),
    });
    s.free();
  }
}
console.log(JSON.stringify(records, null, 2));
