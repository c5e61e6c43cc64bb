//! `selftouch serve --vmc-port P [--vmc-send ADDR]`: VMC in and out beside
//! the static server (kept in this file so `cmd_serve.rs` only gains a few
//! lines).
//!
//! - `--vmc-port P` receives VMC on UDP `P` (`--vmc-bind` address, default
//!   `0.0.0.0`: VMC senders usually run on another machine of the LAN) and
//!   poses each frame on the generated `performer` skeleton (joint `i` is
//!   `HumanBone::ALL[i]`, identity rest rotations, T-pose facing +Z).
//!   `GET /vmc/latest` returns the latest performer frame as JSON (below).
//!   The relay's room API will forward these frames to the page over
//!   WebSocket; until then the page or a tool polls this endpoint.
//! - `--vmc-send HOST:PORT` enables `POST /vmc/pose`: a JSON body
//!   `{"time_s": 1.5, "hips_position_m": [x, y, z], "rotations": {"leftUpperArm": [x, y, z, w], …}}`
//!   (normalised local rotations per VRM 1.0 bone name, right-handed,
//!   identity = canonical T-pose; the hips position in metres above the
//!   floor) is sent as VMC bundles to that address.
//!
//! `GET /vmc/latest` body: `{"enabled", "port", "stats": {…}, "warnings":
//! [last 16], "last_error", "sender", "frame": null | {"sequence", "time_s",
//! "tracking": {"hands", "fingers", "feet", "head"}, "bones": {vrmName:
//! {"rotation": [x,y,z,w], "position_m": [x,y,z]}}, "pose":
//! {"local_rotations": [[x,y,z,w]…], "root_translation": [x,y,z]}}}`.

use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex};

use axum::extract::State;
use axum::http::StatusCode;
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::{json, Value};

use selftouch::generate::morphology::Morphology;
use selftouch::generate::skeleton::BodyLayout;
use selftouch::skeleton::rest::CanonicalPose;
use selftouch::skeleton::{map_humanoid, HumanBone, HUMAN_BONE_COUNT};
use selftouch::vmc::udp::{VmcReceiver, VmcSender};
use selftouch::vmc::{VmcFrame, VmcPerformer, VmcPoseEncoder, VmcStats};

use crate::args::Args;

/// Options `serve` takes for VMC.
pub const OPTIONS: [&str; 3] = ["vmc-port", "vmc-bind", "vmc-send"];

/// Parsed VMC options.
#[derive(Clone, Debug, Default)]
pub struct VmcOptions {
    port: Option<u16>,
    bind: Option<IpAddr>,
    send: Option<SocketAddr>,
}

impl VmcOptions {
    /// Reads `--vmc-port`, `--vmc-bind`, `--vmc-send`.
    pub fn parse(args: &Args) -> Result<Self, String> {
        let port = args
            .value(&["vmc-port"])
            .map(|p| {
                p.parse::<u16>()
                    .map_err(|_| format!("--vmc-port '{p}' is not a port number (0–65535)"))
            })
            .transpose()?;
        let bind = args
            .value(&["vmc-bind"])
            .map(|b| {
                b.parse::<IpAddr>()
                    .map_err(|_| format!("--vmc-bind '{b}' is not an IP address"))
            })
            .transpose()?;
        let send = args
            .value(&["vmc-send"])
            .map(|a| {
                use std::net::ToSocketAddrs;
                a.to_socket_addrs()
                    .ok()
                    .and_then(|mut it| it.next())
                    .ok_or_else(|| format!("--vmc-send '{a}' is not HOST:PORT"))
            })
            .transpose()?;
        if bind.is_some() && port.is_none() {
            return Err("--vmc-bind needs --vmc-port".into());
        }
        Ok(Self { port, bind, send })
    }
}

#[derive(Default)]
struct Live {
    port: Option<u16>,
    frame: Option<Value>,
    stats: VmcStats,
    warnings: Vec<String>,
    last_error: Option<String>,
    sender: Option<String>,
}

struct Out {
    sender: VmcSender,
    encoder: VmcPoseEncoder,
    canonical: CanonicalPose,
}

#[derive(Clone)]
struct VmcState {
    live: Arc<Mutex<Live>>,
    out: Option<Arc<tokio::sync::Mutex<Out>>>,
}

fn frame_json(vmc: &VmcFrame, perf: &mut VmcPerformer) -> Value {
    let pf = perf.frame(vmc, 0.0);
    let bones: serde_json::Map<String, Value> = HumanBone::ALL
        .iter()
        .filter_map(|b| {
            vmc.bones[b.index()].map(|p| {
                (
                    b.name().to_string(),
                    json!({"rotation": p.rotation.to_array(), "position_m": p.position_m.to_array()}),
                )
            })
        })
        .collect();
    let t = pf.tracking;
    json!({
        "sequence": vmc.sequence,
        "time_s": pf.time_s,
        "tracking": {"hands": t.hands, "fingers": t.fingers, "feet": t.feet, "head": t.head},
        "bones": bones,
        "pose": {
            "local_rotations": pf.pose.local_rotations.iter().map(|q| q.to_array()).collect::<Vec<_>>(),
            "root_translation": pf.pose.root_translation.to_array(),
        },
    })
}

/// The `/vmc/*` routes, starting the UDP receiver task when `--vmc-port`
/// was given. Errors name the address that could not be bound.
pub async fn router(opts: VmcOptions) -> Result<Router, String> {
    let layout = BodyLayout::new(&Morphology::preset("performer").ok_or("no performer preset")?);
    let (skeleton, hints) = layout.skeleton();
    let map = map_humanoid(&skeleton, &hints, None).map_err(|e| e.to_string())?;
    let live = Arc::new(Mutex::new(Live::default()));
    if let Some(port) = opts.port {
        let ip = opts.bind.unwrap_or(IpAddr::from([0, 0, 0, 0]));
        let mut rx = VmcReceiver::bind(SocketAddr::new(ip, port))
            .await
            .map_err(|e| e.to_string())?;
        let local = rx.local_addr().map_err(|e| e.to_string())?;
        println!("selftouch serve: VMC in on udp://{local} (latest frame at /vmc/latest)");
        live.lock().map_err(|_| "lock")?.port = Some(local.port());
        let mut perf = VmcPerformer::new(skeleton.clone(), &map).map_err(|e| e.to_string())?;
        let live2 = live.clone();
        tokio::spawn(async move {
            loop {
                let r = rx.recv_frame().await;
                let Ok(mut l) = live2.lock() else { return };
                match r {
                    Ok(f) => l.frame = Some(frame_json(&f, &mut perf)),
                    Err(e) => l.last_error = Some(e.to_string()),
                }
                l.stats = rx.stats();
                for w in rx.take_warnings() {
                    if l.warnings.len() >= 16 {
                        l.warnings.remove(0);
                    }
                    l.warnings.push(w.to_string());
                }
                if let Some(e) = rx.last_error() {
                    l.last_error = Some(e.to_string());
                }
                l.sender = rx.last_sender().map(|s| s.to_string());
            }
        });
    }
    let out = match opts.send {
        Some(addr) => {
            let sender = VmcSender::new(addr).await.map_err(|e| e.to_string())?;
            println!("selftouch serve: VMC out to udp://{addr} (POST /vmc/pose)");
            let encoder = VmcPoseEncoder::new(&skeleton, &map).map_err(|e| e.to_string())?;
            Some(Arc::new(tokio::sync::Mutex::new(Out {
                sender,
                encoder,
                canonical: CanonicalPose::t_pose(1.0),
            })))
        }
        None => None,
    };
    let state = VmcState { live, out };
    Ok(Router::new()
        .route("/vmc/latest", get(latest))
        .route("/vmc/pose", post(send_pose))
        .with_state(state))
}

async fn latest(State(s): State<VmcState>) -> Json<Value> {
    let Ok(l) = s.live.lock() else {
        return Json(json!({"enabled": false, "last_error": "state lock poisoned"}));
    };
    Json(json!({
        "enabled": l.port.is_some(),
        "port": l.port,
        "stats": l.stats,
        "warnings": l.warnings,
        "last_error": l.last_error,
        "sender": l.sender,
        "frame": l.frame,
    }))
}

fn quat4(v: &Value) -> Option<glam::Quat> {
    let a = v.as_array()?;
    let f: Option<Vec<f32>> = a.iter().map(|x| x.as_f64().map(|x| x as f32)).collect();
    let f = f.filter(|f| f.len() == 4)?;
    let q = glam::Quat::from_xyzw(f[0], f[1], f[2], f[3]);
    (q.is_finite() && q.length() > 1e-3).then(|| q.normalize())
}

async fn send_pose(
    State(s): State<VmcState>,
    Json(body): Json<Value>,
) -> (StatusCode, Json<Value>) {
    let bad = |m: String| (StatusCode::BAD_REQUEST, Json(json!({"error": m})));
    let Some(out) = s.out else {
        return (
            StatusCode::CONFLICT,
            Json(json!({"error": "start serve with --vmc-send HOST:PORT to send VMC"})),
        );
    };
    let mut out = out.lock().await;
    let c = &mut out.canonical;
    c.local = vec![glam::Quat::IDENTITY; HUMAN_BONE_COUNT];
    if let Some(rot) = body.get("rotations").and_then(Value::as_object) {
        for (name, v) in rot {
            let Some(b) = HumanBone::from_vrm1_name(name) else {
                return bad(format!("rotations: '{name}' is not a VRM 1.0 bone name"));
            };
            let Some(q) = quat4(v) else {
                return bad(format!(
                    "rotations.{name}: expected [x, y, z, w], finite, non-zero"
                ));
            };
            c.local[b.index()] = q;
        }
    }
    if let Some(h) = body.get("hips_position_m") {
        let v: Option<Vec<f32>> = h.as_array().map(|a| {
            a.iter()
                .filter_map(|x| x.as_f64().map(|x| x as f32))
                .collect()
        });
        match v.filter(|v| v.len() == 3 && v.iter().all(|x| x.is_finite())) {
            Some(v) => c.hips_position = glam::Vec3::new(v[0], v[1], v[2]),
            None => return bad("hips_position_m: expected [x, y, z], finite".into()),
        }
    }
    let time_s = body.get("time_s").and_then(Value::as_f64).unwrap_or(0.0);
    let canonical = out.canonical.clone();
    let Out {
        sender, encoder, ..
    } = &mut *out;
    let packets = encoder.encode_canonical(&canonical, time_s).to_vec();
    match sender.send_packets(&packets).await {
        Ok(n) => (
            StatusCode::OK,
            Json(
                json!({"sent_bytes": n, "packets": packets.len(), "to": sender.target().to_string()}),
            ),
        ),
        Err(e) => (
            StatusCode::BAD_GATEWAY,
            Json(json!({"error": e.to_string()})),
        ),
    }
}
