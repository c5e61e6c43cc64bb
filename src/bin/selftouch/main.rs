//! The `selftouch` command line: one module per subcommand over the library.

mod args;
mod cmd_calibrate;
mod cmd_inspect;
mod cmd_bench;
mod cmd_generate;
mod cmd_retarget;

use std::process::ExitCode;

const USAGE: &str = "\
selftouch: self-contact retargeting of avatars (Delahaye, Herbelin & Boulic)

usage: selftouch <command> [options]

commands:
  --version                 print the version
  generate [--out assets/]  write the generated avatars, takes and ground truth
  help                      this text
";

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
            Ok(())
        }
        "inspect" => cmd_inspect::run(rest),
        "generate" => cmd_generate::run(rest),
        "calibrate" => cmd_calibrate::run(rest),
        "retarget" => cmd_retarget::run(rest),
        "bench" => cmd_bench::run(rest),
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
