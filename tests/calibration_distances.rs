//! How far the calibrated coarse surface (with its skin heights) lies from
//! the mesh, on the project's generated avatars and on every shared avatar
//! (`calibrate::mesh_distances`; limits and method in its docs and
//! `docs/skin.md`).

use selftouch::calibrate::distances::{CheckKind, MEDIAN_LIMIT, P95_LIMIT};
use selftouch::calibrate::{calibrate_avatar, mesh_distances, FitSource};
use selftouch::generate::{generate, Morphology};
use selftouch::skeleton::map_humanoid;

/// The generated presets are smooth closed shells the fit was designed on:
/// every kind lies on the mesh within the limits (median ≤ 1 cm, p95 ≤
/// 3 cm), except the head sphere, which cannot follow an egg-shaped head
/// (median 1.5 cm here; measured 1.2 cm on the man). The reference is the
/// generator's own mesh.
#[test]
fn generated_presets_lie_on_their_mesh() {
    for name in ["man", "woman", "child", "ogre"] {
        let g = generate(&Morphology::preset(name).unwrap(), name).unwrap();
        let map = map_humanoid(&g.avatar.skeleton, &g.avatar.humanoid_hints, None).unwrap();
        let cal = calibrate_avatar(&g.avatar, &map).unwrap();
        let d = mesh_distances(&g.avatar, &map, &cal).unwrap();
        print!("{}", d.table());
        for k in &d.kinds {
            let (m, p) = match k.kind {
                CheckKind::Head => (0.015, P95_LIMIT),
                _ => (MEDIAN_LIMIT, P95_LIMIT),
            };
            for s in [k.mesh_to_surface, k.surface_to_mesh].into_iter().flatten() {
                assert!(
                    s.median <= m && s.p95 <= p,
                    "{name} {}: median {:.1} mm, p95 {:.1} mm",
                    k.kind.name(),
                    s.median * 1e3,
                    s.p95 * 1e3
                );
            }
        }
    }
}

/// Every shared avatar (`avatars/`, `conformance/`, `wild/avatars/`) that
/// maps and was fitted to a mesh: the table is printed, and each kind is
/// held to the bound it reaches today (docs/skin.md, "after"), so that a
/// change that moves the surface off a real mesh fails here. The issue's
/// target (median ≤ 1 cm, p95 ≤ 3 cm everywhere) is the ignored test below.
#[test]
fn shared_avatars_stay_near_their_mesh() {
    let Some(files) = shared_avatars() else {
        println!("skipped: no shared data directory (../shared/data)");
        return;
    };
    let mut measured = 0;
    for f in files {
        let Some((name, d, human)) = measure(&f) else {
            continue;
        };
        print!("{}", d.table());
        measured += 1;
        // Today's worst (docs/skin.md): the Knight (5.6 m tall, low-poly,
        // its armour the mesh), the debug robot (rigid boxes) and, since it
        // maps, the stylised three-finger robot's palms (median 200 mm,
        // p95 266 mm: its palm elements are not on its hands).
        let (median, p95) = (0.21, 0.45);
        for k in &d.kinds {
            for s in [k.mesh_to_surface, k.surface_to_mesh].into_iter().flatten() {
                assert!(
                    s.median <= median && s.p95 <= p95,
                    "{name} {}: median {:.1} mm, p95 {:.1} mm",
                    k.kind.name(),
                    s.median * 1e3,
                    s.p95 * 1e3
                );
            }
        }
        // The trunk of a skinned, human-sized body whose trunk was all fitted
        // (not the Knight, 5.6 m; not the robot's rigid boxes; not a sphere)
        // lies on the mesh within the limit on the median.
        let trunk = &d.kinds[0];
        if human && trunk.fell_back == 0 {
            for s in [trunk.mesh_to_surface, trunk.surface_to_mesh]
                .into_iter()
                .flatten()
            {
                assert!(
                    s.median <= MEDIAN_LIMIT,
                    "{name} trunk median {:.1} mm",
                    s.median * 1e3
                );
            }
        }
    }
    assert!(measured >= 8, "{measured} avatars measured");
}

/// The target on every shared avatar: every kind with median ≤ 1 cm
/// and p95 ≤ 3 cm. Not met yet (docs/skin.md says where and why).
#[test]
#[ignore]
fn shared_avatars_lie_on_their_mesh() {
    let Some(files) = shared_avatars() else {
        println!("skipped: no shared data directory (../shared/data)");
        return;
    };
    let mut failures = Vec::new();
    for f in files {
        if let Some((name, d, _)) = measure(&f) {
            failures.extend(d.failures().into_iter().map(|x| format!("{name}: {x}")));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn shared_avatars() -> Option<Vec<std::path::PathBuf>> {
    let dir = selftouch::shared_data_dir()?;
    let mut files: Vec<_> = ["avatars", "avatars/conformance", "wild/avatars"]
        .iter()
        .filter_map(|d| std::fs::read_dir(dir.join(d)).ok())
        .flatten()
        .map(|f| f.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    Some(files)
}

/// Reads, maps, calibrates and measures `f`: its name, the distances and
/// whether it is a skinned human-sized body (1.2–2.2 m, no rigid mesh);
/// `None` (with the reason printed) when it does not map or was not fitted
/// to a mesh.
fn measure(f: &std::path::Path) -> Option<(String, selftouch::calibrate::MeshDistances, bool)> {
    let a = selftouch::io::read_avatar_path(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    let Ok(map) = map_humanoid(&a.skeleton, &a.humanoid_hints, None) else {
        println!("not humanoid, skipped: {}", f.display());
        return None;
    };
    let cal = calibrate_avatar(&a, &map).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    if cal.source != FitSource::Mesh {
        println!(
            "not fitted to a mesh, skipped: {} ({})",
            f.display(),
            cal.notes.join("; ")
        );
        return None;
    }
    let d = mesh_distances(&a, &map, &cal).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    let human = (1.2..2.2).contains(&cal.standing_height)
        && a.meshes
            .iter()
            .all(|m| !matches!(m.binding, selftouch::avatar::MeshBinding::Rigid { .. }));
    Some((
        f.file_name().unwrap().to_string_lossy().into_owned(),
        d,
        human,
    ))
}
