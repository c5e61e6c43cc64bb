//! The relay load benchmark behind `selftouch bench-relay`: one performer
//! publishing at a fixed rate to one room, `N` viewers on loopback, and the
//! figures: delivered frames per second, added latency percentiles (send →
//! receive, both ends in this process, same clock), server memory.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use futures_util::{SinkExt as _, StreamExt as _};
use glam::{Quat, Vec3};
use tokio_tungstenite::tungstenite::Message;

use super::client;
use crate::remote::{self, AvatarDescription, Frame, Hello, Kind, Message as Wire};
use crate::skeleton::Pose;
use crate::solve::PerformerFrame;

/// What to run.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Viewers that read everything.
    pub viewers: usize,
    /// Viewers that connect and never read (to show they cost no memory).
    pub stalled: usize,
    /// Publishing time, seconds.
    pub seconds: f64,
    /// Performer frame rate, Hz.
    pub rate_hz: f64,
    /// Joints per frame (55: the VRM humanoid).
    pub joints: usize,
}

/// What was measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchReport {
    /// Reading viewers.
    pub viewers: usize,
    /// Stalled viewers.
    pub stalled: usize,
    /// Bytes per pose frame.
    pub frame_bytes: usize,
    /// Frames the performer sent.
    pub frames_sent: u64,
    /// Performer rate achieved, Hz.
    pub publish_hz: f64,
    /// Frames the relay accepted.
    pub frames_accepted: u64,
    /// Pose frames received, all reading viewers together, per second.
    pub delivered_per_s: f64,
    /// Mean over reading viewers of the frames each received per second.
    pub per_viewer_hz_mean: f64,
    /// The slowest reading viewer's rate, Hz.
    pub per_viewer_hz_min: f64,
    /// Fraction of accepted frames that reading viewers received (1 = none skipped).
    pub delivered_fraction: f64,
    /// Frames skipped by the relay for busy viewers (relay stats).
    pub skipped_for_slow_viewers: u64,
    /// Added latency, send → receive, milliseconds: p50, p95, p99, max.
    pub latency_ms: [f64; 4],
    /// Server resident memory before any viewer, MiB.
    pub rss_idle_mib: f64,
    /// Server resident memory at the end of publishing, MiB.
    pub rss_loaded_mib: f64,
    /// Server peak resident memory (VmHWM), MiB.
    pub rss_peak_mib: f64,
    /// (loaded − idle) / (viewers + stalled), KiB.
    pub rss_per_viewer_kib: f64,
}

fn frame_bytes(seq: u16, t: f64, joints: usize) -> Vec<u8> {
    let pose = Pose {
        local_rotations: (0..joints)
            .map(|j| Quat::from_rotation_y((t as f32) + j as f32 * 0.1))
            .collect(),
        root_translation: Vec3::new(0.0, 1.0, (t as f32).sin()),
    };
    Frame {
        seq,
        message: Wire::Performer(PerformerFrame::tracked(pose, t)),
    }
    .to_bytes()
    .expect("finite synthetic pose")
}

fn percentile(sorted: &[u32], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i] as f64 / 1000.0
}

/// Runs the benchmark against the relay at `addr`; `server_rss_kib` reads
/// the server's resident memory (`(VmRSS, VmHWM)` in KiB) when known.
pub async fn run(
    addr: SocketAddr,
    opts: &BenchOptions,
    server_rss_kib: impl Fn() -> Option<(u64, u64)>,
) -> Result<BenchReport, String> {
    let ticket = client::create_room(addr).await?;
    let rss_idle = server_rss_kib().map_or(f64::NAN, |r| r.0 as f64);
    let epoch = Instant::now();
    let n_frames = (opts.seconds * opts.rate_hz).ceil() as usize + 1;
    let sent_at_us: Arc<Vec<AtomicU64>> = Arc::new((0..65536).map(|_| AtomicU64::new(0)).collect());
    let stop = Arc::new(AtomicBool::new(false));
    let latencies = Arc::new(Mutex::new(Vec::<u32>::with_capacity(
        n_frames * opts.viewers,
    )));
    let received = Arc::new(Mutex::new(Vec::<u64>::new()));

    // Viewers, connected in batches (the accept queue is finite).
    let mut tasks = Vec::new();
    let mut stalled = Vec::new();
    for i in 0..opts.viewers + opts.stalled {
        let ws = client::viewer(addr, &ticket.room)
            .await
            .map_err(|e| e.message)?;
        if i >= opts.viewers {
            stalled.push(ws);
            continue;
        }
        let (sent_at_us, stop, latencies, received) = (
            sent_at_us.clone(),
            stop.clone(),
            latencies.clone(),
            received.clone(),
        );
        tasks.push(tokio::spawn(async move {
            let mut ws = ws;
            let mut mine = Vec::with_capacity(n_frames);
            let mut count = 0u64;
            loop {
                let next = tokio::time::timeout(Duration::from_millis(200), ws.next()).await;
                let msg = match next {
                    Ok(Some(Ok(m))) => m,
                    Ok(_) => break,
                    Err(_) if stop.load(Relaxed) => break,
                    Err(_) => continue,
                };
                if let Message::Binary(b) = msg {
                    if let Ok(h) = remote::validate(&b) {
                        if h.kind == Kind::Performer {
                            let now = epoch.elapsed().as_micros() as u64;
                            let at = sent_at_us[h.seq as usize].load(Relaxed);
                            count += 1;
                            if at > 0 && now >= at {
                                mine.push((now - at).min(u32::MAX as u64) as u32);
                            }
                        }
                    }
                }
            }
            latencies.lock().expect("not poisoned").extend(mine);
            received.lock().expect("not poisoned").push(count);
        }));
    }
    // Wait until the relay has them all.
    let want = opts.viewers + opts.stalled;
    for _ in 0..200 {
        if client::room_stats(addr, &ticket.room).await?.viewers == want {
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }

    let mut publisher = client::publisher(addr, &ticket.room, &ticket.token)
        .await
        .map_err(|e| e.message)?;
    let hello = Frame {
        seq: 0,
        message: Wire::Hello(Hello::avatar(&AvatarDescription {
            asset: "bench".into(),
            joint_names: (0..opts.joints).map(|j| format!("j{j}")).collect(),
        })),
    };
    publisher
        .send(Message::Binary(
            hello.to_bytes().map_err(|e| e.to_string())?.into(),
        ))
        .await
        .map_err(|e| e.to_string())?;
    let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let start = Instant::now();
    let mut sent = 0u64;
    let mut rss_loaded = f64::NAN;
    let mut bytes_len = 0;
    while start.elapsed().as_secs_f64() < opts.seconds {
        tick.tick().await;
        let seq = (sent + 1) as u16;
        let bytes = frame_bytes(seq, start.elapsed().as_secs_f64(), opts.joints);
        bytes_len = bytes.len();
        sent_at_us[seq as usize].store(epoch.elapsed().as_micros() as u64, Relaxed);
        publisher
            .send(Message::Binary(bytes.into()))
            .await
            .map_err(|e| e.to_string())?;
        sent += 1;
        if rss_loaded.is_nan() && start.elapsed().as_secs_f64() >= 0.9 * opts.seconds {
            rss_loaded = server_rss_kib().map_or(f64::NAN, |r| r.0 as f64);
        }
    }
    let publish_s = start.elapsed().as_secs_f64();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let stats = client::room_stats(addr, &ticket.room).await?;
    let peak = server_rss_kib().map_or(f64::NAN, |r| r.1 as f64);
    stop.store(true, Relaxed);
    let _ = publisher.close(None).await;
    for t in tasks {
        let _ = t.await;
    }
    drop(stalled);

    let mut lat = std::mem::take(&mut *latencies.lock().expect("not poisoned"));
    lat.sort_unstable();
    let counts = received.lock().expect("not poisoned").clone();
    let total: u64 = counts.iter().sum();
    let accepted = stats.frames_accepted.saturating_sub(1); // minus the hello
    let mib = |k: f64| k / 1024.0;
    Ok(BenchReport {
        viewers: opts.viewers,
        stalled: opts.stalled,
        frame_bytes: bytes_len,
        frames_sent: sent,
        publish_hz: sent as f64 / publish_s,
        frames_accepted: accepted,
        delivered_per_s: total as f64 / publish_s,
        per_viewer_hz_mean: total as f64 / publish_s / opts.viewers.max(1) as f64,
        per_viewer_hz_min: counts.iter().copied().min().unwrap_or(0) as f64 / publish_s,
        delivered_fraction: total as f64 / (accepted as f64 * opts.viewers.max(1) as f64),
        skipped_for_slow_viewers: stats.skipped_for_slow_viewers,
        latency_ms: [
            percentile(&lat, 0.50),
            percentile(&lat, 0.95),
            percentile(&lat, 0.99),
            percentile(&lat, 1.0),
        ],
        rss_idle_mib: mib(rss_idle),
        rss_loaded_mib: mib(rss_loaded),
        rss_peak_mib: mib(peak),
        rss_per_viewer_kib: (rss_loaded - rss_idle) / (opts.viewers + opts.stalled).max(1) as f64,
    })
}
