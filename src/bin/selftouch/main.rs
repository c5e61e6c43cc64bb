//! The `selftouch` command line: one module per subcommand over the library.

mod args;
mod cmd_bench;
#[cfg(feature = "server")]
mod cmd_bench_relay;
mod cmd_calibrate;
mod cmd_generate;
mod cmd_inspect;
mod cmd_retarget;
#[cfg(feature = "server")]
mod cmd_serve;

use std::process::ExitCode;

const USAGE: &str = "\
selftouch: self-contact retargeting of avatars (Delahaye, Herbelin & Boulic)

usage: selftouch <command> [options]

commands:
  --version                 print the version
  generate [--out assets/]  write the generated avatars, takes and ground truth
  help                      this text
";

#[cfg(feature = "server")]
const SERVE_USAGE: &str = cmd_serve::USAGE;
#[cfg(not(feature = "server"))]
const SERVE_USAGE: &str = "  serve [--port P] [--bind ADDR] [--root DIR] [--tls-cert PEM --tls-key PEM]\n                            serve the browser app (needs a build with --features server)\n";

fn main() -> ExitCode {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let (cmd, rest) = match raw.split_first() {
        Some((c, r)) => (c.as_str(), r),
        None => ("help", &[][..]),
    };
    let result: Result<(), String> = match cmd {
        "--version" | "-V" | "version" => {
            println!("selftouch {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        "help" | "--help" | "-h" => {
            print!("{USAGE}");
            print!("{}", cmd_inspect::USAGE);
            print!("{}", cmd_calibrate::USAGE);
            print!("{}", cmd_retarget::USAGE);
            print!("{}", cmd_bench::USAGE);
            print!("{SERVE_USAGE}");
            #[cfg(feature = "server")]
            print!("{}", cmd_bench_relay::USAGE);
            Ok(())
        }
        "inspect" => cmd_inspect::run(rest),
        "generate" => cmd_generate::run(rest),
        "calibrate" => cmd_calibrate::run(rest),
        "retarget" => cmd_retarget::run(rest),
        "bench" => cmd_bench::run(rest),
        #[cfg(feature = "server")]
        "serve" => cmd_serve::run(rest),
        #[cfg(feature = "server")]
        "bench-relay" => cmd_bench_relay::run(rest),
        #[cfg(not(feature = "server"))]
        "bench-relay" => Err("bench-relay needs a build with --features server".into()),
        #[cfg(not(feature = "server"))]
        "serve" => Err("this selftouch was built without the web server: build it with `cargo build --features server` (or run `npm run serve:web`)".into()),
        other => Err(format!("unknown command '{other}'\n\n{USAGE}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("selftouch: {msg}");
            ExitCode::from(2)
        }
    }
}
