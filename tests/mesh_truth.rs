//! Truth detected on the performer body's mesh (`eval::mesh_truth`) on the
//! shared takes (`../shared/data/takes`, skipped when absent). Independent
//! reference: a T-pose (`dme_cmu_rest`, one frame of the CMU rest pose)
//! has no self-contact — arms out, legs apart — so at most the soles and
//! the floor may be detected; the pairs of every take are printed for the
//! design note.

use std::path::PathBuf;

use selftouch::build::fitted::fitted_body as performer_body;
use selftouch::eval::mesh_truth::detect_mesh;
use selftouch::eval::{EvalMesh, PairSide};
use selftouch::skeleton::map_humanoid;

#[test]
fn mesh_truth_on_the_shared_takes() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/takes");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        eprintln!("skipped: {} not found", dir.display());
        return;
    };
    let mut files: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    for f in files {
        let take = selftouch::io::read_takes_path(&f, &Default::default())
            .unwrap()
            .swap_remove(0);
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let map = map_humanoid(&take.skeleton, &take.humanoid_hints, None).unwrap();
        let pb = performer_body(&take.skeleton, &map).unwrap();
        let mesh = EvalMesh::new(&pb.avatar, &map).unwrap();
        let t = detect_mesh(&mesh, &take.skeleton, &take.frames, 6).unwrap();
        let measured = take.frames.len().div_ceil(6);
        let list: Vec<String> = t
            .pairs
            .iter()
            .map(|p| {
                format!(
                    "{} {}/{measured}",
                    p.label,
                    p.active.iter().filter(|&&x| x).count()
                )
            })
            .collect();
        eprintln!("{name}: {}", list.join(", "));
        if name == "dme_cmu_rest" {
            for p in &t.pairs {
                assert_eq!(
                    p.b,
                    PairSide::Floor,
                    "{name}: a T-pose touches itself: {}",
                    p.label
                );
            }
        }
    }
}
