//! Checks that `selftouch::shared_data_dir()` finds the shared conformance
//! data beside the clone (`../shared/data`), the way every data test will.

/// When `../shared/data` exists, `shared_data_dir()` must point at it: the
/// folder holds `MANIFEST.md` (the shared data's index), so finding that file
/// proves the path is the real data folder and not some other directory.
#[test]
fn shared_data_dir_points_at_the_manifest() {
    let Some(dir) = selftouch::shared_data_dir() else {
        println!("skipped: ../shared/data is not beside the repository");
        return;
    };
    assert!(dir.is_dir(), "{} is not a folder", dir.display());
    assert!(
        dir.join("MANIFEST.md").is_file(),
        "{} has no MANIFEST.md: not the shared data folder",
        dir.display()
    );
}

/// The path is the one the README documents: `<repository>/../shared/data`.
#[test]
fn shared_data_dir_is_beside_the_repository() {
    let expected_present = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .is_dir();
    assert_eq!(selftouch::shared_data_dir().is_some(), expected_present);
    if let Some(dir) = selftouch::shared_data_dir() {
        assert!(
            dir.ends_with("shared/data"),
            "unexpected path {}",
            dir.display()
        );
    }
}
