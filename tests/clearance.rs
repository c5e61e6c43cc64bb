//! The solver's arm clearance on the generated ogre (kept cheap for debug
//! CI): the hold of `shush` (frames 100..250), mesh metrics every 10th
//! frame. The generated shush's performer brings its right elbow and
//! forearm through its own chest (every avatar, `direct` too: 24 % of the
//! hand and forearm vertices inside); on the big-bellied ogre the elbow
//! sinks 19 cm into the belly and back. With the clearance the elbow must
//! come out of the body entirely and the forearm must go in far less deep
//! (what is left of it is the hand end: the ogre's hand, placed on its lips
//! finger up, sits at its throat — the swivel leaves the wrist where it is).

mod solve_support;

use selftouch::eval::{evaluate, EvalOptions, EvalRecord};
use selftouch::solve::Method;
use solve_support::{project_avatar, project_take};

/// (share of the region's vertices inside, deepest cm) of `region` in `r`.
fn region(r: &EvalRecord, region: &str) -> (f32, f32) {
    r.penetration_by_region
        .iter()
        .filter(|x| x.region == region)
        .fold((0.0, 0.0), |(s, m), x| (s + x.share, f32::max(m, x.max_cm)))
}

#[test]
fn the_ogre_shush_elbow_comes_out_of_the_body() {
    let prepared = project_take("shush", 100..250, 10);
    let ogre = project_avatar("ogre");
    let run = |clearance| {
        evaluate(
            &prepared,
            &ogre,
            &EvalOptions {
                method: Method::Egocentric,
                offline: false,
                clearance,
            },
        )
        .unwrap()
    };
    let (on, off) = (run(true), run(false));
    let (elbow_on, elbow_off) = (region(&on, "elbow_r"), region(&off, "elbow_r"));
    let (fore_on, fore_off) = (region(&on, "forearm_r"), region(&off, "forearm_r"));
    eprintln!(
        "elbow_r {elbow_off:?} -> {elbow_on:?}; forearm_r {fore_off:?} -> {fore_on:?}; all {} % / {:?} cm -> {} % / {:?} cm",
        off.penetration_ratio.unwrap() * 100.0,
        off.penetration_max_cm,
        on.penetration_ratio.unwrap() * 100.0,
        on.penetration_max_cm
    );
    // Without the clearance (main, live, the whole take: elbow 8.7 % of the
    // hand+forearm vertices, 19 cm deep) the test can fail.
    assert!(elbow_off.0 > 0.03 && elbow_off.1 > 10.0, "{elbow_off:?}");
    assert!(elbow_on.0 < 0.002, "elbow still inside: {elbow_on:?}");
    assert!(
        fore_on.1 < 0.6 * fore_off.1,
        "forearm {fore_off:?} -> {fore_on:?}"
    );
    assert!(on.penetration_ratio.unwrap() < 0.7 * off.penetration_ratio.unwrap());
}
