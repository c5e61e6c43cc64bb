//! One evaluation of one take on one avatar (kept cheap for debug CI): the
//! hold of `hand_on_belly` (frames 90..170, the hand reaches the belly at
//! 108) on the ogre, mesh metrics every 8th frame. The ogre's belly sticks
//! out far beyond the performer's, so `direct` (the performer's rotations)
//! drives the hand into it: egocentric must recall more of the contact and
//! penetrate less.

use std::path::Path;

use selftouch::eval::{
    evaluate, read_contacts, EvalOptions, PerformerSource, PreparedAvatar, PreparedTake,
};
use selftouch::generate::{generate, Morphology};
use selftouch::solve::Method;

#[test]
fn egocentric_beats_direct_on_the_ogre() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let take_path = root.join("takes/hand_on_belly.bvh");
    let (first, last) = (90usize, 170usize);
    let mut take = selftouch::io::read_takes_path(&take_path, &Default::default())
        .unwrap()
        .swap_remove(0);
    let text = std::fs::read_to_string(root.join("takes/hand_on_belly.contacts.json")).unwrap();
    let mut truth = read_contacts(&text, take.frames.len()).unwrap();
    take.frames = take.frames[first..last].to_vec();
    truth.frame_count = last - first;
    for p in &mut truth.pairs {
        p.active = p.active[first..last].to_vec();
        p.location_a = p.location_a[first..last].to_vec();
        p.location_b = p.location_b[first..last].to_vec();
    }
    assert!(truth.contact_frames() > 40, "the hold is in the window");
    let performer = selftouch::io::read_avatar_path(&root.join("avatars/performer.glb")).unwrap();
    let generated = generate(&Morphology::preset("performer").unwrap(), "performer").unwrap();
    let prepared = PreparedTake::new(
        take,
        Some(truth),
        PerformerSource::Avatar {
            avatar: &performer,
            generated: Some(&generated),
        },
        8,
    )
    .unwrap();
    assert!(
        prepared.notes.is_empty(),
        "the performer avatar is the take's rig: {:?}",
        prepared.notes
    );
    let ogre = selftouch::io::read_avatar_path(&root.join("avatars/ogre.glb")).unwrap();
    let ogre = PreparedAvatar::new("ogre", ogre).unwrap();
    assert!(ogre.mesh.labels_from_file);
    let run = |method| {
        evaluate(
            &prepared,
            &ogre,
            &EvalOptions {
                method,
                offline: false,
                clearance: false,
            },
        )
        .unwrap()
    };
    let ego = run(Method::Egocentric);
    let direct = run(Method::Direct);
    eprintln!("egocentric: {ego:?}\ndirect: {direct:?}");
    let recall = |r: &selftouch::eval::EvalRecord| r.contact_recall.unwrap();
    let pen = |r: &selftouch::eval::EvalRecord| r.penetration_ratio.unwrap();
    assert!(
        recall(&ego) > recall(&direct),
        "recall {} vs {}",
        recall(&ego),
        recall(&direct)
    );
    assert!(
        pen(&ego) < pen(&direct),
        "penetration {} vs {}",
        pen(&ego),
        pen(&direct)
    );
    assert!(
        ego.penetration_max_cm.unwrap() < direct.penetration_max_cm.unwrap(),
        "deepest {:?} vs {:?}",
        ego.penetration_max_cm,
        direct.penetration_max_cm
    );
    // Direct transfers the captured rotations: (almost) no distortion.
    assert!(
        direct.distortion_deg.unwrap() < 0.5,
        "{:?}",
        direct.distortion_deg
    );
    assert_eq!(ego.frames, last - first);
    assert_eq!(ego.mesh_frames, (last - first).div_ceil(8));
}
