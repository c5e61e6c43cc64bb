//! The `selftouch` command line.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("--version") | Some("-V") => println!("selftouch {}", env!("CARGO_PKG_VERSION")),
        _ => {
            println!("selftouch {}: self-contact retargeting of avatars", env!("CARGO_PKG_VERSION"));
            println!("usage: selftouch <command> [options]   (commands arrive with the foundation work)");
        }
    }
}
