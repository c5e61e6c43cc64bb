//! VMC into the page, end to end over loopback (`--features server`): a
//! real `selftouch serve --vmc-port 0` process, a UDP sender replaying the
//! recorded OSC datagrams of `tests/fixtures/vmc/stream.bin` (see
//! `tests/vmc.rs` for what they hold) into its VMC port, and WebSocket
//! clients on `/vmc/ws`:
//! - a good client gets the hello (the performer skeleton and calibration)
//!   then one performer frame per VMC frame, in order, whose pose is the
//!   one [`VmcPerformer`] computes from the same datagrams;
//! - a hostile client (sends data on the receive-only socket) is closed
//!   with 1008 and counted;
//! - a slow client (tiny receive buffer, never reads, so never answers the
//!   server's pings) is dropped while the good client keeps receiving
//!   every frame the server broadcast.
//!
//! Every wait is bounded; the server is killed at the end (also on panic).
#![cfg(feature = "server")]

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use futures_util::{SinkExt as _, StreamExt as _};
use selftouch::generate::morphology::Morphology;
use selftouch::generate::skeleton::BodyLayout;
use selftouch::remote::{Frame, HelloSubject, Message as Wire};
use selftouch::server::client::{self, Socket};
use selftouch::skeleton::map_humanoid;
use selftouch::vmc::{VmcAssembler, VmcPerformer};
use tokio_tungstenite::tungstenite::Message;

const LIMIT: Duration = Duration::from_secs(10);

/// The server process, killed on drop.
struct Server {
    child: Child,
    http: SocketAddr,
    udp: SocketAddr,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `selftouch serve --port 0 --vmc-port 0` on 127.0.0.1 and reads
/// both ports from its first lines.
fn serve() -> Server {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("www");
    let mut child = Command::new(env!("CARGO_BIN_EXE_selftouch"))
        .args(["serve", "--bind", "127.0.0.1", "--port", "0"])
        .args(["--vmc-port", "0", "--vmc-bind", "127.0.0.1", "--root"])
        .arg(&root)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn selftouch serve");
    let out = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(|l| l.ok()) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let (mut http, mut udp) = (None, None);
    let deadline = Instant::now() + Duration::from_secs(60);
    while http.is_none() || udp.is_none() {
        let line = rx
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("serve prints its addresses within 60 s");
        let addr = |after: &str| -> Option<SocketAddr> {
            let rest = &line[line.find(after)? + after.len()..];
            rest.split(['/', ' ']).next()?.parse().ok()
        };
        if line.contains("VMC in on") {
            udp = addr("udp://");
        } else if line.contains("http://") {
            http = addr("http://");
        }
    }
    Server {
        child,
        http: http.unwrap(),
        udp: udp.unwrap(),
    }
}

/// The fixture's datagrams (u32 big-endian length, then the bytes).
fn fixture_datagrams() -> Vec<Vec<u8>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/vmc/stream.bin");
    let bytes = std::fs::read(&path).expect("tests/fixtures/vmc/stream.bin");
    let mut out = Vec::new();
    let mut i = 0;
    while i + 4 <= bytes.len() {
        let n = u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
        out.push(bytes[i + 4..i + 4 + n].to_vec());
        i += 4 + n;
    }
    assert_eq!(i, bytes.len(), "fixture framing");
    out
}

async fn next_binary(ws: &mut Socket) -> Vec<u8> {
    loop {
        let msg = tokio::time::timeout(LIMIT, ws.next())
            .await
            .expect("a message within 10 s")
            .expect("the socket is open")
            .expect("no socket error");
        if let Message::Binary(b) = msg {
            return b.to_vec();
        }
    }
}

async fn latest(addr: SocketAddr) -> serde_json::Value {
    let (code, body) = client::http(addr, "GET", "/vmc/latest").await.unwrap();
    assert_eq!(code, 200, "{body}");
    serde_json::from_str(&body).unwrap()
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

#[test]
fn fixture_datagrams_reach_a_page_client_in_order_and_posed() {
    let server = serve();
    let datagrams = fixture_datagrams();
    // What the server should compute: the same assembler and converter on
    // the same performer skeleton, here in the test.
    let layout = BodyLayout::new(&Morphology::preset("performer").unwrap());
    let (skeleton, hints) = layout.skeleton();
    let map = map_humanoid(&skeleton, &hints, None).unwrap();
    let mut perf = VmcPerformer::new(skeleton.clone(), &map).unwrap();
    let mut asm = VmcAssembler::new();
    let mut expected = Vec::new();
    for d in &datagrams {
        let _ = asm.push_packet(d, |f| expected.push(perf.frame(f, 0.0)));
    }
    assert_eq!(expected.len(), 2, "the fixture holds two frames");
    runtime().block_on(async {
        let url = format!("ws://{}/vmc/ws", server.http);
        let (mut ws, _) = tokio::time::timeout(LIMIT, tokio_tungstenite::connect_async(url))
            .await
            .unwrap()
            .unwrap();
        let hello = Frame::read(&next_binary(&mut ws).await).unwrap();
        let Wire::Hello(h) = hello.message else {
            panic!("first message is not a hello")
        };
        assert_eq!(h.subject, HelloSubject::Performer);
        let d = h.performer_of().unwrap();
        assert_eq!(d.skeleton.names, skeleton.names);
        assert!(d.epoch_unix_ms.is_some());
        let udp = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        const ROUNDS: usize = 20;
        let mut latencies_ms = Vec::new();
        let mut seqs = Vec::new();
        for round in 0..ROUNDS {
            for (k, d) in datagrams.iter().enumerate() {
                let t = Instant::now();
                udp.send_to(d, server.udp).await.unwrap();
                // Datagrams 0 and 5 end a frame (the bundle's OK, the lone OK).
                if k == 0 || k == 5 {
                    let f = Frame::read(&next_binary(&mut ws).await).unwrap();
                    latencies_ms.push(t.elapsed().as_secs_f64() * 1000.0);
                    seqs.push(f.seq);
                    let Wire::Performer(pf) = f.message else {
                        panic!("not a performer frame")
                    };
                    let want = &expected[if k == 0 { 0 } else { 1 }];
                    assert_eq!(pf.tracking, want.tracking, "round {round} datagram {k}");
                    let worst = pf
                        .pose
                        .local_rotations
                        .iter()
                        .zip(&want.pose.local_rotations)
                        .map(|(a, b)| a.angle_between(*b))
                        .fold(0.0, f32::max);
                    // The wire's 48-bit rotations are within 1.6e-4 rad.
                    assert!(worst < 2e-4, "round {round}: {worst} rad");
                    assert!(pf
                        .pose
                        .root_translation
                        .abs_diff_eq(want.pose.root_translation, 1e-5));
                }
            }
        }
        // Hello is 0, then one number per frame, in order.
        let want: Vec<u16> = (1..=2 * ROUNDS as u16).collect();
        assert_eq!(seqs, want);
        latencies_ms.sort_by(f64::total_cmp);
        println!(
            "UDP send → WebSocket receive over loopback, {} frames: median {:.2} ms, max {:.2} ms",
            latencies_ms.len(),
            latencies_ms[latencies_ms.len() / 2],
            latencies_ms.last().unwrap()
        );
        let l = latest(server.http).await;
        assert_eq!(l["ws"]["frames"], 2 * ROUNDS as u64, "{l}");
        assert_eq!(l["ws"]["last_sequence"], 2 * ROUNDS as u64);
        assert_eq!(l["ws"]["connected"], 1);
        // The fixture's malformed parts were counted, not fatal.
        assert!(l["stats"]["unknown_bones"].as_u64().unwrap() >= ROUNDS as u64);
        assert!(l["stats"]["bad_values"].as_u64().unwrap() >= ROUNDS as u64);
    });
}

#[test]
fn hostile_and_slow_clients_are_dropped_and_the_good_one_keeps_up() {
    let server = serve();
    let frame = fixture_datagrams().swap_remove(0); // a whole frame (ends with OK)
    runtime().block_on(async {
        let url = format!("ws://{}/vmc/ws", server.http);
        // Clients are numbered by the server in connection order: 1 hostile,
        // 2 slow, 3 good.
        // Hostile: sends a binary message on the receive-only socket.
        let (mut bad, _) = tokio_tungstenite::connect_async(url.clone()).await.unwrap();
        next_binary(&mut bad).await; // the hello
        bad.send(Message::Binary(vec![0u8; 64].into()))
            .await
            .unwrap();
        let closed = tokio::time::timeout(LIMIT, async {
            while let Some(m) = bad.next().await {
                match m {
                    Ok(Message::Close(Some(c))) => return Some(u16::from(c.code)),
                    Ok(_) => {}
                    Err(_) => return None,
                }
            }
            None
        })
        .await
        .expect("closed within 10 s");
        assert_eq!(closed, Some(1008u16));
        // Slow: a 4 KB receive buffer, handshake done, then never read.
        let sock = tokio::net::TcpSocket::new_v4().unwrap();
        sock.set_recv_buffer_size(4096).unwrap();
        let tcp = sock.connect(server.http).await.unwrap();
        let (slow, _) = tokio_tungstenite::client_async(url.clone(), tcp)
            .await
            .unwrap();
        // The server numbers a client when its upgrade task runs, which may
        // come after the next handshake: wait until it counted the slow one.
        let t = Instant::now();
        while latest(server.http).await["ws"]["clients"] != 2 {
            assert!(
                t.elapsed() < LIMIT,
                "the server never counted the slow client"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        // Good: reads everything in its own task until told to stop.
        let (mut good, _) = tokio_tungstenite::connect_async(url).await.unwrap();
        next_binary(&mut good).await;
        let (stop_tx, mut stop_rx) = tokio::sync::oneshot::channel::<()>();
        let reader = tokio::spawn(async move {
            let mut seqs = Vec::new();
            loop {
                tokio::select! {
                    _ = &mut stop_rx => break,
                    m = good.next() => match m {
                        Some(Ok(Message::Binary(b))) => seqs.push(Frame::read(&b).unwrap().seq),
                        Some(Ok(_)) => {}
                        _ => break,
                    },
                }
            }
            seqs
        });
        // Blast frames until the slow client is dropped (bounded).
        let udp = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let t0 = Instant::now();
        let mut sent = 0u32;
        let dropped = loop {
            // About 250 frames a second (VMC senders send 30–120): the
            // good client must keep within the queue on a busy machine.
            for _ in 0..10 {
                for _ in 0..5 {
                    udp.send_to(&frame, server.udp).await.unwrap();
                    sent += 1;
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            let l = latest(server.http).await;
            if l["ws"]["dropped"].as_u64().unwrap() >= 2 {
                break l;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(40),
                "slow client not dropped after {sent} frames: {l}"
            );
        };
        println!(
            "slow client dropped after {sent} datagrams sent in {:.1} s: {}",
            t0.elapsed().as_secs_f64(),
            dropped["ws"]["last_drop"]
        );
        assert!(
            dropped["ws"]["last_drop"]
                .as_str()
                .is_some_and(|r| r.starts_with("client 2: ")),
            "the slow client (the second) was dropped"
        );
        // A few more frames, then the good client's view: every frame
        // broadcast, consecutive numbers.
        for _ in 0..20 {
            udp.send_to(&frame, server.udp).await.unwrap();
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
        let l = latest(server.http).await;
        let broadcast = l["ws"]["frames"].as_u64().unwrap();
        // Fails if the reader ended early (the good client was dropped).
        stop_tx
            .send(())
            .expect("the good client is still connected");
        let seqs = reader.await.unwrap();
        println!(
            "{sent} datagrams sent, {broadcast} frames broadcast, {} received by the good client",
            seqs.len()
        );
        assert_eq!(seqs.len() as u64, broadcast);
        assert!(seqs.windows(2).all(|w| w[1] == w[0].wrapping_add(1)));
        drop(slow);
    });
}
