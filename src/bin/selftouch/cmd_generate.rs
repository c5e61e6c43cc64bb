//! `selftouch generate [--out DIR]`: writes the generated assets (default `assets/`).

use std::path::Path;

use crate::args::Args;

/// Runs the subcommand on its arguments.
pub fn run(raw: &[String]) -> Result<(), crate::args::Failure> {
    let a = Args::parse(raw, &["out", "o"])?;
    a.only(&["out", "o"])?;
    if !a.positional().is_empty() {
        return Err(crate::args::Failure::Usage(format!(
            "generate takes no positional argument (got '{}')",
            a.positional()[0]
        )));
    }
    let out = a.value(&["out", "o"]).unwrap_or("assets");
    let files = selftouch::generate::write_assets(Path::new(out)).map_err(|e| e.to_string())?;
    let total: u64 = files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    println!(
        "wrote {} files ({:.2} MB) to {out}",
        files.len(),
        total as f64 / 1e6
    );
    Ok(())
}
