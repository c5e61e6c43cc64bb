//! `selftouch serve`: a static file server for the browser app (`www/`).
//!
//! - MIME types set from the extension (`application/wasm`, `text/javascript`,
//!   `model/gltf-binary`…), whatever the platform's MIME table says.
//! - Caching: wasm-bindgen's output names are not content-hashed, so every
//!   file is `Cache-Control: no-cache` and revalidated with `Last-Modified`
//!   (a rebuilt `www/pkg` is never served stale); files under `assets/`
//!   named with a hash (`name.<hex8+>.ext`) get `max-age=31536000, immutable`.
//! - `Cross-Origin-Opener-Policy: same-origin` and
//!   `Cross-Origin-Embedder-Policy: require-corp`: the page is cross-origin
//!   isolated, so `performance.now()` has 5 µs resolution (100 µs otherwise),
//!   which the per-frame solve times need.
//! - A missing `www/pkg` is reported at start and by any `/pkg/…` request.
//! - The remote-view relay ([`selftouch::server`]): `POST /api/rooms`,
//!   `/ws/rooms/{room}/publish?token=…`, `/ws/rooms/{room}/view`, stats.
//! - `--tls-cert FILE --tls-key FILE` (PEM) serve HTTPS and WSS with rustls,
//!   so viewers on other machines get the secure context WebXR and WebGPU
//!   need; without them, plain HTTP (put a TLS proxy in front).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::serve::ListenerExt as _;
use axum_server::tls_rustls::RustlsConfig;
use selftouch::server::{self, Relay, RelayConfig};
use tower_http::services::ServeDir;

use crate::args::{Args, Failure};

/// Usage line for `selftouch help`.
pub const USAGE: &str = concat!(
    "  serve [--port P] [--bind ADDR] [--root DIR] [--tls-cert PEM --tls-key PEM]\n                            serve the browser app and the remote-view relay (default 127.0.0.1:8080, root www/;\n                            --port 0 picks a free port; with a certificate and key, HTTPS/WSS)\n",
    "        [--vmc-port P [--vmc-bind ADDR]] [--vmc-send HOST:PORT]\n                            receive VMC on UDP P, stream it to pages (WebSocket /vmc/ws; /?vmc), latest at GET /vmc/latest;\n                            with --vmc-send, POST /vmc/pose (the page's retargeted avatar) goes out as VMC\n"
);

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), crate::args::Failure> {
    let known = [
        &["port", "bind", "root", "tls-cert", "tls-key"][..],
        &crate::vmc_glue::OPTIONS,
    ]
    .concat();
    let args = Args::parse(raw, &known)?;
    args.only(&known)?;
    let vmc = crate::vmc_glue::VmcOptions::parse(&args).map_err(Failure::Usage)?;
    if let Some(p) = args.positional().first() {
        return Err(Failure::usage(
            format!("serve takes no positional argument (got '{p}')"),
            USAGE,
        ));
    }
    let port: u16 = match args.value(&["port"]) {
        Some(p) => p
            .parse()
            .map_err(|_| Failure::Usage(format!("--port '{p}' is not a port number (0–65535)")))?,
        None => 8080,
    };
    let bind = args.value(&["bind"]).unwrap_or("127.0.0.1");
    let ip: std::net::IpAddr = bind
        .parse()
        .map_err(|_| Failure::Usage(format!("--bind '{bind}' is not an IP address")))?;
    let root = PathBuf::from(args.value(&["root"]).unwrap_or("www"));
    if !root.join("index.html").is_file() {
        return Err(format!(
            "{}: no index.html here (give the page's folder with --root)",
            root.display()
        )
        .into());
    }
    let tls = match (args.value(&["tls-cert"]), args.value(&["tls-key"])) {
        (Some(c), Some(k)) => Some((PathBuf::from(c), PathBuf::from(k))),
        (None, None) => None,
        _ => {
            return Err(Failure::Usage(
                "--tls-cert and --tls-key go together".into(),
            ))
        }
    };
    let pkg_built = root.join("pkg/selftouch_bg.wasm").is_file();
    if !pkg_built {
        eprintln!("selftouch serve: {}/pkg has not been built: run `npm run build:web` first (the page will say so too)", root.display());
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    Ok(runtime.block_on(serve(SocketAddr::new(ip, port), root, tls, vmc))?)
}

async fn serve(
    addr: SocketAddr,
    root: PathBuf,
    tls: Option<(PathBuf, PathBuf)>,
    vmc: crate::vmc_glue::VmcOptions,
) -> Result<(), String> {
    let relay = Relay::new(RelayConfig {
        tls: tls.is_some(),
        ..RelayConfig::default()
    });
    relay.spawn_reaper();
    let app = server::router(relay)
        .merge(crate::vmc_glue::router(vmc).await?)
        .fallback_service(ServeDir::new(&root).append_index_html_on_directories(true))
        .layer(middleware::from_fn_with_state(root.clone(), headers));
    let listener =
        std::net::TcpListener::bind(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?;
    let local = listener.local_addr().map_err(|e| e.to_string())?;
    let scheme = if tls.is_some() { "https" } else { "http" };
    // Tests read this line to find the port.
    println!(
        "selftouch serve: {scheme}://{local}/ (root {})",
        root.display()
    );
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    if let Some((cert, key)) = tls {
        let config = RustlsConfig::from_pem_file(&cert, &key)
            .await
            .map_err(|e| {
                format!(
                    "TLS: cannot load {} / {}: {e}",
                    cert.display(),
                    key.display()
                )
            })?;
        let handle = axum_server::Handle::new();
        let h = handle.clone();
        tokio::spawn(async move {
            let _ = tokio::signal::ctrl_c().await;
            h.graceful_shutdown(Some(std::time::Duration::from_secs(2)));
        });
        return axum_server::from_tcp_rustls(listener, config)
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?
            .handle(handle)
            .serve(app.into_make_service())
            .await
            .map_err(|e| format!("server error: {e}"));
    }
    listener.set_nonblocking(true).map_err(|e| e.to_string())?;
    let listener = tokio::net::TcpListener::from_std(listener)
        .map_err(|e| format!("cannot listen on {addr}: {e}"))?
        .tap_io(|tcp| {
            // Pose frames are small and latency matters: no Nagle delay.
            let _ = tcp.set_nodelay(true);
        });
    axum::serve(listener, app)
        .with_graceful_shutdown(async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await
        .map_err(|e| format!("server error: {e}"))
}

/// The MIME type of `path` from its extension, `None` to keep the default.
fn mime_of(path: &str) -> Option<&'static str> {
    let ext = path.rsplit_once('.').map(|(_, e)| e.to_ascii_lowercase())?;
    Some(match ext.as_str() {
        "wasm" => "application/wasm",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "html" => "text/html; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "json" => "application/json",
        "ts" => "text/plain; charset=utf-8",
        "glb" | "vrm" | "vrma" => "model/gltf-binary",
        "gltf" => "model/gltf+json",
        "bvh" => "text/plain; charset=utf-8",
        "png" => "image/png",
        "svg" => "image/svg+xml",
        _ => return None,
    })
}

/// Whether the file name carries a content hash (`name.0123abcd.ext`).
fn is_hashed(path: &str) -> bool {
    let name = path.rsplit('/').next().unwrap_or(path);
    let parts: Vec<&str> = name.split('.').collect();
    parts.len() >= 3
        && parts[parts.len() - 2].len() >= 8
        && parts[parts.len() - 2]
            .chars()
            .all(|c| c.is_ascii_hexdigit())
}

async fn headers(State(root): State<PathBuf>, req: Request, next: Next) -> Response {
    let path = req.uri().path().to_string();
    if path.starts_with("/pkg/") && !Path::new(&root).join("pkg").is_dir() {
        return (
            StatusCode::NOT_FOUND,
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            Body::from("www/pkg has not been built: run `npm run build:web`, then reload\n"),
        )
            .into_response();
    }
    let mut res = next.run(req).await;
    let ok = res.status().is_success();
    let h = res.headers_mut();
    let file = if path.ends_with('/') {
        format!("{path}index.html")
    } else {
        path.clone()
    };
    if ok {
        if let Some(m) = mime_of(&file) {
            h.insert(header::CONTENT_TYPE, HeaderValue::from_static(m));
        }
    }
    let cache = if is_hashed(&file) {
        "public, max-age=31536000, immutable"
    } else {
        "no-cache"
    };
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static(cache));
    h.insert(
        "cross-origin-opener-policy",
        HeaderValue::from_static("same-origin"),
    );
    h.insert(
        "cross-origin-embedder-policy",
        HeaderValue::from_static("require-corp"),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    res
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mime_and_cache_rules() {
        assert_eq!(mime_of("/pkg/selftouch_bg.wasm"), Some("application/wasm"));
        assert_eq!(mime_of("/main.js"), Some("text/javascript; charset=utf-8"));
        assert_eq!(mime_of("/README"), None);
        assert!(is_hashed("/assets/ogre.3fa9c0d1e2.glb"));
        assert!(!is_hashed("/pkg/selftouch_bg.wasm"));
        assert!(!is_hashed("/index.html"));
    }
}
