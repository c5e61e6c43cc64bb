//! The `selftouch` command line: one module per subcommand over the library.

mod args;
mod cmd_bench;
#[cfg(feature = "server")]
mod cmd_bench_relay;
mod cmd_calibrate;
mod cmd_eval;
mod cmd_generate;
mod cmd_inspect;
mod cmd_retarget;
#[cfg(feature = "server")]
mod cmd_serve;
mod load;
#[cfg(feature = "server")]
mod vmc_glue;

use std::process::ExitCode;

use args::{wants_help, Failure};

const USAGE: &str = "\
selftouch: self-contact retargeting of avatars (Delahaye, Herbelin & Boulic)

usage: selftouch <command> [options]

commands:
  --version                 print the version
  generate [--out assets/]  write the generated avatars, takes and ground truth
  help                      this text
  COMMAND --help            that command's usage

exit codes: 0 done, 1 the work failed (a file that cannot be read, mapped or solved), 2 a usage error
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
    if cmd != "help" && !cmd.starts_with('-') && wants_help(rest) {
        return match usage_of(cmd) {
            Some(u) => {
                print!("{u}");
                ExitCode::SUCCESS
            }
            None => {
                eprintln!("selftouch: unknown command '{cmd}'\n\n{USAGE}");
                ExitCode::from(2)
            }
        };
    }
    let result: Result<(), Failure> = match cmd {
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
            print!("{}", cmd_eval::USAGE);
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
        "eval" => cmd_eval::run(rest),
        #[cfg(feature = "server")]
        "serve" => cmd_serve::run(rest),
        #[cfg(feature = "server")]
        "bench-relay" => cmd_bench_relay::run(rest),
        #[cfg(not(feature = "server"))]
        "bench-relay" => Err(Failure::Usage("bench-relay needs a build with --features server".into())),
        #[cfg(not(feature = "server"))]
        "serve" => Err(Failure::Usage("this selftouch was built without the web server: build it with `cargo build --features server` (or run `npm run serve:web`)".into())),
        other => Err(Failure::Usage(format!("unknown command '{other}'\n\n{USAGE}"))),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("selftouch: {}", f.message());
            ExitCode::from(f.exit_code())
        }
    }
}

/// The usage lines of subcommand `cmd`, `None` when unknown.
fn usage_of(cmd: &str) -> Option<&'static str> {
    Some(match cmd {
        "inspect" => cmd_inspect::USAGE,
        "calibrate" => cmd_calibrate::USAGE,
        "retarget" => cmd_retarget::USAGE,
        "bench" => cmd_bench::USAGE,
        "eval" => cmd_eval::USAGE,
        "generate" => {
            "  generate [--out assets/]  write the generated avatars, takes and ground truth\n"
        }
        "serve" => SERVE_USAGE,
        #[cfg(feature = "server")]
        "bench-relay" => cmd_bench_relay::USAGE,
        _ => return None,
    })
}
