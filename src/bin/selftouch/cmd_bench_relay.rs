//! `selftouch bench-relay`: the relay's load benchmark on loopback. For
//! each viewer count it starts `selftouch serve --port 0` as a child process
//! (so the memory read from `/proc/{pid}/status` is the server's alone),
//! runs [`selftouch::server::bench::run`] against it, stops it, and prints
//! one line of figures (or JSON with `--json`).

use std::io::{BufRead as _, BufReader};
use std::net::SocketAddr;
use std::process::{Command, Stdio};

use crate::args::{Args, Failure};
use selftouch::server::bench::{self, BenchOptions};
use selftouch::server::proc_status_kb_of;

/// Usage line.
pub const USAGE: &str = "  bench-relay [--viewers 50,200] [--seconds 5] [--rate 90] [--joints 55] [--stalled 0] [--root www] [--json]\n                            relay load on loopback: one performer, N viewers; frames/s, latency, server memory\n";

const OPTS: [&str; 6] = ["viewers", "seconds", "rate", "joints", "stalled", "root"];

fn parse<T: std::str::FromStr>(args: &Args, name: &str, default: T) -> Result<T, Failure> {
    match args.value(&[name]) {
        Some(v) => v
            .parse()
            .map_err(|_| Failure::Usage(format!("--{name} '{v}' is not a number"))),
        None => Ok(default),
    }
}

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), crate::args::Failure> {
    let args = Args::parse(raw, &OPTS)?;
    let mut known = OPTS.to_vec();
    known.push("json");
    args.only(&known)?;
    let counts: Vec<usize> = args
        .value(&["viewers"])
        .unwrap_or("50,200")
        .split(',')
        .map(|v| {
            v.trim()
                .parse()
                .map_err(|_| Failure::Usage(format!("--viewers: '{v}' is not a count")))
        })
        .collect::<Result<_, _>>()?;
    let seconds: f64 = parse(&args, "seconds", 5.0)?;
    let rate_hz: f64 = parse(&args, "rate", 90.0)?;
    let joints: usize = parse(&args, "joints", 55)?;
    let stalled: usize = parse(&args, "stalled", 0)?;
    if !(0.1..=60.0).contains(&seconds) || !(1.0..=1000.0).contains(&rate_hz) {
        return Err(Failure::Usage(
            "--seconds must be in 0.1–60 and --rate in 1–1000 (a bounded benchmark)".into(),
        ));
    }
    if counts.iter().any(|&n| n == 0 || n > 2000) || joints > 1024 {
        return Err(Failure::Usage(
            "--viewers counts must be in 1–2000 and --joints ≤ 1024".into(),
        ));
    }
    let root = args.value(&["root"]).unwrap_or("www").to_string();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    let json = args.flag("json");
    let mut reports = Vec::new();
    for viewers in counts {
        let exe = std::env::current_exe().map_err(|e| e.to_string())?;
        let mut child = Command::new(exe)
            .args(["serve", "--port", "0", "--root", &root])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start the server: {e}"))?;
        let pid = child.id().to_string();
        let mut line = String::new();
        let stdout = child.stdout.take().ok_or("no server stdout")?;
        BufReader::new(stdout)
            .read_line(&mut line)
            .map_err(|e| e.to_string())?;
        let addr: Result<SocketAddr, String> = line
            .split("http://")
            .nth(1)
            .and_then(|r| r.split('/').next())
            .and_then(|a| a.parse().ok())
            .ok_or_else(|| format!("the server did not start: '{}'", line.trim()));
        let result = addr.and_then(|addr| {
            let opts = BenchOptions {
                viewers,
                stalled,
                seconds,
                rate_hz,
                joints,
            };
            runtime.block_on(bench::run(addr, &opts, || {
                Some((
                    proc_status_kb_of(&pid, "VmRSS")?,
                    proc_status_kb_of(&pid, "VmHWM")?,
                ))
            }))
        });
        let _ = child.kill();
        let _ = child.wait();
        let r = result?;
        if !json {
            println!(
                "viewers {:4} (+{} stalled): sent {} frames at {:.1} Hz ({} B), delivered {:.0} frames/s \
                 ({:.1} Hz per viewer, min {:.1}; {:.1} % of frames, {} skipped), latency p50 {:.2} ms \
                 p95 {:.2} ms p99 {:.2} ms max {:.2} ms, server RSS {:.1} MiB idle → {:.1} MiB \
                 ({:.0} KiB per viewer), peak {:.1} MiB",
                r.viewers,
                r.stalled,
                r.frames_sent,
                r.publish_hz,
                r.frame_bytes,
                r.delivered_per_s,
                r.per_viewer_hz_mean,
                r.per_viewer_hz_min,
                100.0 * r.delivered_fraction,
                r.skipped_for_slow_viewers,
                r.latency_ms[0],
                r.latency_ms[1],
                r.latency_ms[2],
                r.latency_ms[3],
                r.rss_idle_mib,
                r.rss_loaded_mib,
                r.rss_per_viewer_kib,
                r.rss_peak_mib
            );
        }
        reports.push(r);
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&reports).map_err(|e| e.to_string())?
        );
    }
    Ok(())
}
