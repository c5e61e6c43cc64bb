//! `selftouch eval --truth DIR` end to end, on the shared take
//! `opencollar_oc_stand_boy03` (read from `../shared/data`, skipped when
//! absent) and the generated child: with the folder, the records' truth is
//! the hand-made file of `tests/truth`; without it, the truth is detected
//! on the performer's body mesh; a broken file in the folder stops the run
//! with an error naming the file and the field.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn eval(take: &Path, truth: Option<&Path>) -> (bool, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_selftouch"));
    c.current_dir(root()).args(["eval", "--takes"]).arg(take);
    c.args([
        "--avatars",
        "assets/avatars/child.glb",
        "--methods",
        "direct",
    ]);
    c.args(["--json", "--jobs", "1", "--stride", "12"]);
    if let Some(t) = truth {
        c.arg("--truth").arg(t);
    }
    let out = c.output().expect("the selftouch binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn truth_folder_end_to_end() {
    let take = root().join("../shared/data/takes/opencollar_oc_stand_boy03.bvh");
    if !take.is_file() {
        eprintln!("skipped: {} not found", take.display());
        return;
    }
    let (ok, out, err) = eval(&take, Some(Path::new("tests/truth")));
    assert!(ok, "{err}");
    let recs: serde_json::Value = serde_json::from_str(&out).unwrap();
    let r = &recs[0];
    assert_eq!(r["truth"], "hand-made", "{r}");
    // Frames 1..=99 hold the contact; every 12th frame is measured.
    assert_eq!(r["contact_frames"], 99, "{r}");
    assert!(r["contact_recall"].is_number(), "{r}");

    let (ok, out, err) = eval(&take, None);
    assert!(ok, "{err}");
    let recs: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(recs[0]["truth"], "mesh", "{}", recs[0]);

    let dir = std::env::temp_dir().join(format!("selftouch-truth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good =
        std::fs::read_to_string(root().join("tests/truth/opencollar_oc_stand_boy03.contacts.json"))
            .unwrap();
    let bad = good.replacen("\"tolerance_m\"", "\"tolerence_m\"", 1);
    assert_ne!(bad, good);
    let file = dir.join("opencollar_oc_stand_boy03.contacts.json");
    std::fs::write(&file, bad).unwrap();
    let (ok, _, err) = eval(&take, Some(&dir));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!ok, "a broken truth file must fail the run");
    assert!(
        err.contains("opencollar_oc_stand_boy03.contacts.json"),
        "{err}"
    );
    assert!(err.contains("spans[0].tolerence_m"), "{err}");
}
