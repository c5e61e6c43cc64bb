//! The `#[wasm_bindgen]` class `Solver` over [`SolverCore`] (feature
//! `embed`, wasm32 only). Every method that can fail throws a JS `Error`
//! whose message is the [`crate::error::Error`]'s (where, then what).
//!
//! ```js
//! const s = new Solver();
//! s.loadPerformer(bvhBytes, "take.bvh");          // or a GLB/VRM rig, + calibration JSON
//! s.loadAvatar(vrmBytes, "avatar.vrm");           // calibrated from its mesh
//! s.setMethod("egocentric");
//! s.solveFrame(rotationsXYZW, rootXYZ, timeS);    // or s.solveTakeFrame(i)
//! const q = s.avatarRotations();                  // Float32Array, 4 per joint
//! const names = s.avatarJointNames();             // the file's node names
//! const st = s.status();                          // {solveMicros, contacts, degraded, …}
//! ```

use js_sys::{Array, Float32Array, Function, Object, Reflect};
use wasm_bindgen::prelude::*;

use super::{CharacterInfo, Options, SolverCore, StatusInfo, TakeInfo};

fn js_err(e: impl std::fmt::Display) -> JsValue {
    js_sys::Error::new(&e.to_string()).into()
}

/// `performance.now()` when the host has it (browsers, workers, Node ≥ 16),
/// else `Date.now()`; milliseconds.
fn clock() -> impl Fn() -> f64 {
    let perf = Reflect::get(&js_sys::global(), &JsValue::from_str("performance"))
        .ok()
        .filter(|p| p.is_object());
    let now = perf.as_ref().and_then(|p| {
        Reflect::get(p, &JsValue::from_str("now"))
            .ok()
            .and_then(|f| f.dyn_into::<Function>().ok())
    });
    move || match (&perf, &now) {
        (Some(p), Some(f)) => f.call0(p).ok().and_then(|v| v.as_f64()).unwrap_or(0.0),
        _ => js_sys::Date::now(),
    }
}

fn names(list: &[String]) -> Array {
    list.iter().map(|s| JsValue::from_str(s)).collect()
}

// Plain JS objects built by hand (no serde at the JS boundary: it keeps
// serde-wasm-bindgen's serializer and deserializer out of the package).

fn object(fields: &[(&str, JsValue)]) -> JsValue {
    let o = Object::new();
    for (k, v) in fields {
        // Setting a data property on a fresh plain object cannot fail.
        let _ = Reflect::set(&o, &JsValue::from_str(k), v);
    }
    o.into()
}

fn character_js(c: &CharacterInfo) -> JsValue {
    object(&[
        ("name", c.name.as_str().into()),
        ("joints", (c.joints as f64).into()),
        ("bodySource", c.body_source.as_str().into()),
        ("standingHeightM", c.standing_height_m.into()),
    ])
}

fn take_js(t: &TakeInfo) -> JsValue {
    object(&[
        ("name", t.name.as_str().into()),
        ("frames", (t.frames as f64).into()),
        ("frameTimeS", t.frame_time_s.into()),
    ])
}

fn status_js(s: &StatusInfo) -> JsValue {
    let contacts: Array = s
        .contacts
        .iter()
        .map(|c| {
            object(&[
                ("target", c.target.as_str().into()),
                ("element", c.element.as_str().into()),
                ("distanceM", c.distance_m.into()),
            ])
        })
        .collect();
    object(&[
        ("method", s.method.as_str().into()),
        ("solveMicros", s.solve_micros.into()),
        ("encodeMicros", s.encode_micros.into()),
        ("iterations", s.iterations.into()),
        ("fingerIterations", s.finger_iterations.into()),
        ("contacts", contacts.into()),
        ("degraded", names(&s.degraded).into()),
    ])
}

/// `{fingers, filter, footLock, warmStart}`: booleans, missing or
/// `undefined` ones keep their default (true); anything else is an error.
fn options_of_js(v: &JsValue) -> Result<Options, JsValue> {
    const FIELDS: [&str; 4] = ["fingers", "filter", "footLock", "warmStart"];
    if v.is_undefined() || v.is_null() {
        return Ok(Options::default());
    }
    if !v.is_object() || Array::is_array(v) {
        return Err(js_err(
            "options: expected an object {fingers, filter, footLock, warmStart}",
        ));
    }
    for k in Object::keys(v.unchecked_ref::<Object>()).iter() {
        let k = k.as_string().unwrap_or_default();
        if !FIELDS.contains(&k.as_str()) {
            return Err(js_err(format!(
                "options: unknown field `{k}`, expected one of `fingers`, `filter`, `footLock`, `warmStart`"
            )));
        }
    }
    let mut flags = [true; 4];
    for (flag, k) in flags.iter_mut().zip(FIELDS) {
        let x = Reflect::get(v, &JsValue::from_str(k)).unwrap_or(JsValue::UNDEFINED);
        if x.is_undefined() {
            continue;
        }
        *flag = x
            .as_bool()
            .ok_or_else(|| js_err(format!("options.{k}: expected a boolean")))?;
    }
    Ok(Options {
        fingers: flags[0],
        filter: flags[1],
        foot_lock: flags[2],
        warm_start: flags[3],
    })
}

/// The selftouch solver: one performer retargeted onto one avatar.
#[wasm_bindgen]
pub struct Solver {
    core: SolverCore,
}

impl Default for Solver {
    fn default() -> Self {
        Self::new()
    }
}

#[wasm_bindgen]
impl Solver {
    /// An empty solver (method egocentric, live, every switch on).
    #[wasm_bindgen(constructor)]
    pub fn new() -> Solver {
        Solver {
            core: SolverCore::new(),
        }
    }

    /// Loads the performer: a take (BVH, VRMA, GLB/VRM with an animation) or
    /// a rig (GLB/VRM), with an optional calibration JSON. Returns
    /// `{name, joints, bodySource, standingHeightM}`.
    #[wasm_bindgen(js_name = loadPerformer)]
    pub fn load_performer(
        &mut self,
        bytes: &[u8],
        name: &str,
        calibration_json: Option<String>,
    ) -> Result<JsValue, JsValue> {
        let info = self
            .core
            .load_performer(bytes, name, calibration_json.as_deref())
            .map_err(js_err)?;
        Ok(character_js(&info))
    }

    /// Loads the avatar (GLB/VRM/glTF bytes), calibrated from its mesh unless
    /// a calibration JSON is given. Returns `{name, joints, bodySource,
    /// standingHeightM}`.
    #[wasm_bindgen(js_name = loadAvatar)]
    pub fn load_avatar(
        &mut self,
        bytes: &[u8],
        name: &str,
        calibration_json: Option<String>,
    ) -> Result<JsValue, JsValue> {
        let info = self
            .core
            .load_avatar(bytes, name, calibration_json.as_deref())
            .map_err(js_err)?;
        Ok(character_js(&info))
    }

    /// Loads a take for the performer. Returns `{name, frames, frameTimeS}`.
    #[wasm_bindgen(js_name = loadTake)]
    pub fn load_take(&mut self, bytes: &[u8], name: &str) -> Result<JsValue, JsValue> {
        let info = self.core.load_take(bytes, name).map_err(js_err)?;
        Ok(take_js(&info))
    }

    /// `"egocentric"`, `"direct"` or `"scaled-ik"`.
    #[wasm_bindgen(js_name = setMethod)]
    pub fn set_method(&mut self, name: &str) -> Result<(), JsValue> {
        self.core.set_method(name).map_err(js_err)
    }

    /// Live switches `{fingers, filter, footLock, warmStart}` (booleans;
    /// missing ones default to true; unknown fields are an error).
    #[wasm_bindgen(js_name = setOptions)]
    pub fn set_options(&mut self, options: JsValue) -> Result<(), JsValue> {
        let o = options_of_js(&options)?;
        self.core.set_options(o);
        Ok(())
    }

    /// Solves one live frame: `rotations` x, y, z, w per performer joint,
    /// `root` x, y, z (metres), `timeS` seconds.
    #[wasm_bindgen(js_name = solveFrame)]
    pub fn solve_frame(
        &mut self,
        rotations: &[f32],
        root: &[f32],
        time_s: f64,
    ) -> Result<(), JsValue> {
        self.core
            .solve_frame(rotations, root, time_s, &clock())
            .map_err(js_err)
    }

    /// Solves one live frame received as remote-view wire bytes (a
    /// performer frame, `selftouch::remote`; tracking bits honoured).
    #[wasm_bindgen(js_name = solveWireFrame)]
    pub fn solve_wire_frame(&mut self, bytes: &[u8]) -> Result<(), JsValue> {
        self.core.solve_wire_frame(bytes, &clock()).map_err(js_err)
    }

    /// Solves frame `index` of the loaded take (live; play in order).
    #[wasm_bindgen(js_name = solveTakeFrame)]
    pub fn solve_take_frame(&mut self, index: usize) -> Result<(), JsValue> {
        self.core.solve_take_frame(index, &clock()).map_err(js_err)
    }

    /// Solves the whole take with look-ahead; returns the frame count. Read
    /// the frames with `offlineFrame(i)` then `avatarRotations()`.
    #[wasm_bindgen(js_name = solveTakeOffline)]
    pub fn solve_take_offline(&mut self) -> Result<usize, JsValue> {
        self.core.solve_take_offline().map_err(js_err)
    }

    /// Makes offline frame `index` the output.
    #[wasm_bindgen(js_name = offlineFrame)]
    pub fn offline_frame(&mut self, index: usize) -> Result<(), JsValue> {
        self.core.offline_frame(index).map_err(js_err)
    }

    /// Forgets the temporal history.
    pub fn reset(&mut self) {
        self.core.reset();
    }

    /// The avatar's local rotations (x, y, z, w per joint, raw node space).
    #[wasm_bindgen(js_name = avatarRotations)]
    pub fn avatar_rotations(&self) -> Float32Array {
        Float32Array::from(self.core.avatar_rotations())
    }

    /// The avatar root joint's translation (x, y, z, metres).
    #[wasm_bindgen(js_name = avatarRoot)]
    pub fn avatar_root(&self) -> Float32Array {
        Float32Array::from(&self.core.avatar_root()[..])
    }

    /// The avatar's joint (node) names, in output order.
    #[wasm_bindgen(js_name = avatarJointNames)]
    pub fn avatar_joint_names(&self) -> Array {
        names(self.core.avatar_joint_names())
    }

    /// The glTF node index of each avatar joint, in output order (for
    /// loaders that rename nodes: three.js `gltf.parser.associations`).
    #[wasm_bindgen(js_name = avatarJointNodes)]
    pub fn avatar_joint_nodes(&self) -> js_sys::Uint32Array {
        let v: Vec<u32> = self
            .core
            .avatar_joint_nodes()
            .iter()
            .map(|&n| n as u32)
            .collect();
        js_sys::Uint32Array::from(&v[..])
    }

    /// The performer's joint names, in input order.
    #[wasm_bindgen(js_name = performerJointNames)]
    pub fn performer_joint_names(&self) -> Array {
        names(self.core.performer_joint_names())
    }

    /// The loaded take `{name, frames, frameTimeS}`, or `undefined`.
    #[wasm_bindgen(js_name = takeInfo)]
    pub fn take_info(&self) -> JsValue {
        self.core
            .take_info()
            .map_or(JsValue::UNDEFINED, |t| take_js(&t))
    }

    /// The last solve: `{method, solveMicros, encodeMicros, iterations, fingerIterations,
    /// contacts: [{target, element, distanceM}], degraded: [names]}`.
    pub fn status(&self) -> JsValue {
        status_js(self.core.status())
    }
}
