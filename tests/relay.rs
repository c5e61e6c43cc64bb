//! The relay over loopback (`--features server`): each test starts a relay
//! on 127.0.0.1:0 in-process, talks to it with real WebSocket and HTTP
//! clients, and reads the relay's own stats. Every wait is bounded.

use std::time::{Duration, Instant};

use futures_util::{SinkExt as _, StreamExt as _};
use glam::{Quat, Vec3};
use selftouch::remote::{self, AvatarDescription, Frame, Hello, Kind, Message as Wire};
use selftouch::server::client::{self, Socket};
use selftouch::server::{RelayConfig, RoomStats};
use selftouch::solve::PerformerFrame;
use selftouch::Pose;
use tokio_tungstenite::tungstenite::Message;

const LIMIT: Duration = Duration::from_secs(30);

fn pose_frame(seq: u16, joints: usize) -> Vec<u8> {
    let pose = Pose {
        local_rotations: (0..joints)
            .map(|j| Quat::from_rotation_z(0.01 * (seq as f32 + j as f32)))
            .collect(),
        root_translation: Vec3::new(0.0, 1.0, seq as f32 * 0.001),
    };
    Frame {
        seq,
        message: Wire::Performer(PerformerFrame::tracked(pose, seq as f64 / 90.0)),
    }
    .to_bytes()
    .unwrap()
}

fn hello_frame() -> Vec<u8> {
    Frame {
        seq: 0,
        message: Wire::Hello(Hello::avatar(&AvatarDescription {
            asset: "assets/avatars/ogre.glb".into(),
            joint_names: vec!["hips".into(); 3],
        })),
    }
    .to_bytes()
    .unwrap()
}

/// The next binary message, skipping text status messages (returned too).
async fn next_binary(ws: &mut Socket, texts: &mut Vec<String>) -> Vec<u8> {
    loop {
        let msg = tokio::time::timeout(Duration::from_secs(10), ws.next())
            .await
            .expect("a message within 10 s")
            .expect("the socket is open")
            .expect("no socket error");
        match msg {
            Message::Binary(b) => return b.to_vec(),
            Message::Text(t) => texts.push(t.as_str().to_string()),
            _ => {}
        }
    }
}

/// Polls the room's stats until `done` holds (at most 10 s).
async fn stats_until(
    addr: std::net::SocketAddr,
    room: &str,
    done: impl Fn(&RoomStats) -> bool,
) -> RoomStats {
    let t0 = Instant::now();
    loop {
        let s = client::room_stats(addr, room).await.unwrap();
        if done(&s) {
            return s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "stats never reached the condition: {s:#?}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn fast() -> RelayConfig {
    RelayConfig {
        max_frames_per_s: 1e6,
        burst_frames: 1e6,
        ..RelayConfig::default()
    }
}

async fn bin(ws: &mut Socket, b: Vec<u8>) {
    ws.send(Message::Binary(b.into())).await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn publish_reaches_two_viewers_in_order() {
    tokio::time::timeout(LIMIT, async {
        let (_relay, addr) = client::spawn_relay(fast()).await.unwrap();
        let t = client::create_room(addr).await.unwrap();
        assert_eq!(t.room.len(), 22);
        assert!(
            t.viewer_url.ends_with(&format!("/?view={}", t.room)),
            "{}",
            t.viewer_url
        );
        let mut viewers = [
            client::viewer(addr, &t.room).await.unwrap(),
            client::viewer(addr, &t.room).await.unwrap(),
        ];
        stats_until(addr, &t.room, |s| s.viewers == 2).await;
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        bin(&mut p, hello_frame()).await;
        const N: u16 = 60;
        for seq in 1..=N {
            bin(&mut p, pose_frame(seq, 55)).await;
            tokio::time::sleep(Duration::from_millis(3)).await;
        }
        for v in &mut viewers {
            let mut texts = Vec::new();
            // The hello comes first, byte for byte.
            assert_eq!(next_binary(v, &mut texts).await, hello_frame());
            let mut last = 0u16;
            let mut got = 0;
            while last != N {
                let b = next_binary(v, &mut texts).await;
                let h = remote::validate(&b).unwrap();
                assert_eq!(h.kind, Kind::Performer);
                assert!(
                    remote::seq_delta(h.seq, last) > 0,
                    "{} after {last}: out of order",
                    h.seq
                );
                assert_eq!(b, pose_frame(h.seq, 55), "relayed unchanged");
                last = h.seq;
                got += 1;
            }
            // The one-slot buffer may skip under load, but a loopback viewer
            // at 3 ms spacing keeps most frames.
            assert!(got > N / 2, "only {got} of {N}");
            // Status: `false` at connection (unless the publisher came first),
            // then `true`.
            assert_eq!(
                texts.last().map(String::as_str),
                Some(r#"{"type":"status","publisher":true}"#)
            );
            assert!(texts.len() <= 2, "{texts:?}");
        }
        // A late viewer gets the hello, then the newest frame.
        let mut late = client::viewer(addr, &t.room).await.unwrap();
        let mut texts = Vec::new();
        assert_eq!(next_binary(&mut late, &mut texts).await, hello_frame());
        assert_eq!(next_binary(&mut late, &mut texts).await, pose_frame(N, 55));
        assert_eq!(texts, [r#"{"type":"status","publisher":true}"#]);
        let s = client::room_stats(addr, &t.room).await.unwrap();
        assert_eq!(
            (s.frames_in, s.frames_accepted),
            (N as u64 + 1, N as u64 + 1)
        );
        assert_eq!(s.dropped, Default::default());
    })
    .await
    .expect("bounded");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wrong_token_and_second_publisher_are_refused() {
    tokio::time::timeout(LIMIT, async {
        let (_relay, addr) = client::spawn_relay(RelayConfig::default()).await.unwrap();
        let t = client::create_room(addr).await.unwrap();
        let e = client::publisher(addr, &t.room, "not-the-token")
            .await
            .unwrap_err();
        assert_eq!(e.status, Some(403), "{}", e.message);
        let e = client::publisher(addr, &t.room, "").await.unwrap_err();
        assert_eq!(e.status, Some(403));
        // The room id is not the token.
        let e = client::publisher(addr, &t.room, &t.room).await.unwrap_err();
        assert_eq!(e.status, Some(403));
        let e = client::viewer(addr, "no-such-room").await.unwrap_err();
        assert_eq!(e.status, Some(404));
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        let e = client::publisher(addr, &t.room, &t.token)
            .await
            .unwrap_err();
        assert_eq!(e.status, Some(409));
        let s = client::room_stats(addr, &t.room).await.unwrap();
        assert_eq!((s.publishers_refused, s.publish_sessions), (4, 1));
        // The refused attempts published nothing; the real publisher works.
        bin(&mut p, pose_frame(1, 3)).await;
        stats_until(addr, &t.room, |s| s.frames_accepted == 1).await;
        let (code, _) = client::http(addr, "GET", "/api/rooms/nope/stats")
            .await
            .unwrap();
        assert_eq!(code, 404);
    })
    .await
    .expect("bounded");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversize_and_malformed_frames_are_dropped_and_the_connection_survives() {
    tokio::time::timeout(LIMIT, async {
        let cfg = RelayConfig {
            max_frame_bytes: 1000,
            ..fast()
        };
        let (_relay, addr) = client::spawn_relay(cfg).await.unwrap();
        let t = client::create_room(addr).await.unwrap();
        let mut v = client::viewer(addr, &t.room).await.unwrap();
        stats_until(addr, &t.room, |s| s.viewers == 1).await;
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        // 200 joints: 30 + 1200 bytes > 1000.
        bin(&mut p, pose_frame(1, 200)).await;
        let mut v2 = pose_frame(2, 3);
        v2[2] = 2; // wire version 2
        bin(&mut p, v2).await;
        bin(&mut p, vec![0xde, 0xad, 0xbe, 0xef]).await;
        let mut trunc = pose_frame(3, 3);
        trunc.pop();
        bin(&mut p, trunc).await;
        p.send(Message::Text("hello?".into())).await.unwrap();
        let mut nan = pose_frame(4, 3);
        nan[18..22].copy_from_slice(&f32::NAN.to_le_bytes());
        bin(&mut p, nan).await;
        // A viewer talking is ignored, not fatal.
        v.send(Message::Binary(vec![1, 2, 3].into())).await.unwrap();
        // The same publisher connection still delivers.
        bin(&mut p, pose_frame(5, 3)).await;
        let mut texts = Vec::new();
        assert_eq!(next_binary(&mut v, &mut texts).await, pose_frame(5, 3));
        let s = stats_until(addr, &t.room, |s| {
            s.frames_in == 7 && s.viewer_messages_ignored == 1
        })
        .await;
        assert_eq!(s.dropped.oversize, 1);
        assert_eq!(
            s.dropped.malformed, 5,
            "version, junk, truncated, text, NaN: {s:#?}"
        );
        assert_eq!(s.dropped.rate, 0);
        assert_eq!(s.frames_accepted, 1);
        let last = s.last_error.unwrap();
        assert!(last.contains("remote frame byte 18"), "{last}");
        // A message past the WebSocket cap (2 × 1 MiB) closes only that
        // connection; the relay serves the next publisher.
        let _ = p.send(Message::Binary(vec![0u8; 3 << 20].into())).await;
        let closed = tokio::time::timeout(Duration::from_secs(10), async {
            loop {
                match p.next().await {
                    None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                    _ => {}
                }
            }
        })
        .await;
        assert!(
            closed.is_ok(),
            "the relay closes a connection past its message cap"
        );
        stats_until(addr, &t.room, |s| !s.publisher_online).await;
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        bin(&mut p, pose_frame(6, 3)).await;
        assert_eq!(next_binary(&mut v, &mut texts).await, pose_frame(6, 3));
    })
    .await
    .expect("bounded");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rate_limit_drops_the_excess() {
    tokio::time::timeout(LIMIT, async {
        let cfg = RelayConfig {
            max_frames_per_s: 50.0,
            burst_frames: 10.0,
            ..RelayConfig::default()
        };
        let (_relay, addr) = client::spawn_relay(cfg).await.unwrap();
        let t = client::create_room(addr).await.unwrap();
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        let frame = pose_frame(1, 55);
        let t0 = Instant::now();
        for _ in 0..200 {
            bin(&mut p, frame.clone()).await;
        }
        let s = stats_until(addr, &t.room, |s| s.frames_in == 200).await;
        let elapsed = t0.elapsed().as_secs_f64();
        assert_eq!(s.frames_accepted + s.dropped.rate, 200);
        // A token bucket of 10 + 50/s cannot pass more than 10 + 50·t (+1
        // for rounding) in the t seconds the frames took to arrive.
        let bound = 10.0 + 50.0 * elapsed + 1.0;
        assert!(
            (s.frames_accepted as f64) <= bound,
            "{} accepted in {elapsed:.3} s",
            s.frames_accepted
        );
        assert!(s.frames_accepted >= 10, "the burst passes");
        assert!(s.dropped.rate > 0);
    })
    .await
    .expect("bounded");
}

fn rss_kib() -> u64 {
    selftouch::server::proc_status_kb("VmRSS").unwrap_or(0)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_viewer_that_stops_reading_does_not_grow_the_server() {
    tokio::time::timeout(Duration::from_secs(120), async {
        let (_relay, addr) = client::spawn_relay(fast()).await.unwrap();
        let t = client::create_room(addr).await.unwrap();
        let _stalled = client::viewer(addr, &t.room).await.unwrap();
        let mut reader = client::viewer(addr, &t.room).await.unwrap();
        stats_until(addr, &t.room, |s| s.viewers == 2).await;
        // 1024 joints: 6174-byte frames; 4000 of them are 24.7 MB, more than
        // loopback socket buffers hold, so the stalled viewer's sends block.
        let mut frame = pose_frame(0, 1024);
        let frame_len = frame.len();
        assert_eq!(frame_len, 30 + 6 * 1024);
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        let reading = tokio::spawn(async move {
            let mut texts = Vec::new();
            loop {
                let b = next_binary(&mut reader, &mut texts).await;
                if remote::validate(&b).unwrap().seq == 4000 {
                    return;
                }
            }
        });
        let rss_before = rss_kib();
        const N: u16 = 4000;
        for seq in 1..=N {
            frame[4..6].copy_from_slice(&seq.to_le_bytes());
            bin(&mut p, frame.clone()).await;
        }
        reading.await.unwrap();
        let s = stats_until(addr, &t.room, |s| s.frames_accepted == N as u64).await;
        let rss_after = rss_kib();
        let stalled = &s.per_viewer[0];
        println!(
            "stalled viewer: sent {} skipped {} queued {} buffered {} B; RSS {} → {} KiB while {} MB passed",
            stalled.sent, stalled.skipped, stalled.queued_frames, stalled.bytes_buffered,
            rss_before, rss_after, N as usize * frame_len / 1_000_000
        );
        // The stalled viewer's socket filled: the relay skipped frames
        // instead of queueing them, and holds at most the frame being
        // written plus the one waiting.
        assert!(stalled.skipped > 0, "{stalled:?}");
        assert!(stalled.sent + stalled.skipped <= N as u64);
        assert!(stalled.queued_frames <= 1);
        assert!(stalled.bytes_buffered <= 2 * frame_len, "{stalled:?}");
        // Memory: had the relay queued what the stalled viewer missed, RSS
        // would have grown by ≥ skipped × frame size; allow a quarter of it.
        let missed_kib = stalled.skipped * frame_len as u64 / 1024;
        assert!(missed_kib > 4096, "the test pushes enough to matter: {missed_kib} KiB");
        assert!(
            rss_after.saturating_sub(rss_before) < missed_kib / 4,
            "RSS grew {} KiB, missed frames are {missed_kib} KiB",
            rss_after.saturating_sub(rss_before)
        );
    })
    .await
    .expect("bounded");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_viewer_is_disconnected_and_the_publisher_status_reaches_viewers() {
    tokio::time::timeout(LIMIT, async {
        let cfg = RelayConfig {
            viewer_stall_s: 0.3,
            ..fast()
        };
        let (_relay, addr) = client::spawn_relay(cfg).await.unwrap();
        let t = client::create_room(addr).await.unwrap();
        let _stalled = client::viewer(addr, &t.room).await.unwrap();
        let mut v = client::viewer(addr, &t.room).await.unwrap();
        stats_until(addr, &t.room, |s| s.viewers == 2).await;
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        bin(&mut p, hello_frame()).await;
        let mut frame = pose_frame(0, 1024);
        // The good viewer reads every frame up to the last one, whose number
        // the publisher announces before sending it.
        let (last_tx, last_rx) = tokio::sync::watch::channel(u16::MAX);
        let drain = tokio::spawn(async move {
            let mut texts = Vec::new();
            loop {
                let b = next_binary(&mut v, &mut texts).await;
                if remote::validate(&b).unwrap().seq == *last_rx.borrow() {
                    break;
                }
            }
            (v, texts)
        });
        // Frames go out in batches until the relay has cut the stalled
        // viewer off: how many it takes depends on how much the loopback
        // socket buffers absorb and on the machine's load, so the test does
        // not guess a count (at most 100 batches, well below u16::MAX).
        let mut seq = 0u16;
        for _ in 0..100 {
            for _ in 0..500 {
                seq += 1;
                frame[4..6].copy_from_slice(&seq.to_le_bytes());
                bin(&mut p, frame.clone()).await;
            }
            if client::room_stats(addr, &t.room)
                .await
                .unwrap()
                .viewers_stalled_out
                == 1
            {
                break;
            }
        }
        seq += 1;
        last_tx.send(seq).unwrap();
        frame[4..6].copy_from_slice(&seq.to_le_bytes());
        bin(&mut p, frame.clone()).await;
        let (mut v, mut texts) = drain.await.unwrap();
        let s = stats_until(addr, &t.room, |s| s.viewers_stalled_out == 1).await;
        assert_eq!(s.viewers, 1);
        // The performer leaves, then comes back with a new hello.
        p.close(None).await.unwrap();
        let t0 = Instant::now();
        while !texts.iter().any(|t| t.contains("\"publisher\":false")) {
            assert!(t0.elapsed() < Duration::from_secs(10));
            if let Ok(Some(Ok(Message::Text(t)))) =
                tokio::time::timeout(Duration::from_secs(1), v.next()).await
            {
                texts.push(t.as_str().to_string());
            }
        }
        let mut p = client::publisher(addr, &t.room, &t.token).await.unwrap();
        bin(&mut p, hello_frame()).await;
        assert_eq!(next_binary(&mut v, &mut texts).await, hello_frame());
        assert_eq!(
            texts.last().unwrap(),
            r#"{"type":"status","publisher":true}"#
        );
    })
    .await
    .expect("bounded");
}
