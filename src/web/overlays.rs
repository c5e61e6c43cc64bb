//! What the page draws over an avatar view so the method can be seen at
//! work: the coarse surface elements of its egocentric body
//! ([`PosedBody`]: trunk/palm/sole triangles, limb and finger capsules, the
//! head sphere) as translucent surfaces, its target points, the
//! retro-projection vectors of the egocentric method and the contacts.
//!
//! Pure: it turns a posed body, its per-target distances
//! ([`TargetDistances`]) and optionally a retro-projection ([`Retargeted`])
//! into plain [`Overlays`] (positions and colours); the renderer never sees
//! the solver's types.
//!
//! Colours (see [`contact_color`]): a target is lit green when its signed
//! distance to its nearest element is within 0..=1 cm, red when negative
//! (inside the element: penetration), amber fading to grey up to 10 cm. An
//! element takes the colour of the closest target that has it as nearest
//! element when that target touches or penetrates it, otherwise a faint
//! neutral blue. A retro-projection vector goes from the closest point of the
//! target's dominant element (largest λ_ij) to the retro-projected target
//! `p'_j`, drawn for targets within 10 cm of the avatar's body.

use glam::Vec3;

use super::session::metrics::TargetDistances;
use crate::egocentric::layout::{
    CAPSULE_BASE, CAPSULE_COUNT, ELEMENT_COUNT, HEAD, TARGET_COUNT, TRIANGLE_COUNT,
};
use crate::egocentric::{PosedBody, Retargeted, NO_ELEMENT};
use crate::render::overlay::{
    contact_color, CONTACT_FAR_M, CONTACT_LIT_M, CONTACT_RGBA, PENETRATION_RGBA,
};
use crate::render::Overlays;
use crate::surface::SurfacePrimitive;

/// Colour of an element nothing touches (linear RGBA, faint).
pub const ELEMENT_RGBA: [f32; 4] = [0.35, 0.6, 1.0, 0.12];
/// Opacity of an element in contact or penetrated.
pub const ELEMENT_HIT_ALPHA: f32 = 0.45;
/// Quads around a capsule or the head sphere.
pub const SEGMENTS: usize = 12;
/// Radius of a target point, metres; of a penetrating one.
pub const TARGET_RADIUS_M: f32 = 0.008;
/// Radius of a penetrating target point, metres.
pub const PENETRATING_RADIUS_M: f32 = 0.016;

/// The colour of element `i` given the distances: see the module docs.
/// `None` for an element no target is nearest to within contact.
fn element_state(distances: &TargetDistances, posed: &PosedBody, i: usize) -> Option<f32> {
    let mut best: Option<f32> = None;
    for j in 0..TARGET_COUNT {
        let d = distances.distance_m[j];
        if posed.has_target(j)
            && d.is_finite()
            && distances.element[j] as usize == i
            && d <= CONTACT_LIT_M
        {
            best = Some(best.map_or(d, |b: f32| b.min(d)));
        }
    }
    best
}

fn element_color(state: Option<f32>) -> [f32; 4] {
    match state {
        Some(d) if d < 0.0 => with_alpha(PENETRATION_RGBA, ELEMENT_HIT_ALPHA),
        Some(_) => with_alpha(CONTACT_RGBA, ELEMENT_HIT_ALPHA),
        None => ELEMENT_RGBA,
    }
}

fn with_alpha(mut c: [f32; 4], a: f32) -> [f32; 4] {
    c[3] = a;
    c
}

/// Closest point of element `i` of `posed` to `p` (world, metres).
fn closest_on_element(posed: &PosedBody, i: usize, p: Vec3) -> Vec3 {
    if i < TRIANGLE_COUNT {
        posed.triangles[i].project(p).point
    } else if i == HEAD {
        posed.head.project(p).point
    } else {
        posed.capsules[i - CAPSULE_BASE].project(p).point
    }
}

/// Adds the body overlays of one view to `out`, every position moved by
/// `shift_ws` (the view's place in the scene, metres): surfaces of the
/// present elements (triangles in layout order, then capsules, then the
/// head), one point per present target, and — when `retargeted` is given —
/// one arrow per valid retro-projected target within 10 cm of the body.
pub fn add_body_overlays(
    out: &mut Overlays,
    posed: &PosedBody,
    distances: &TargetDistances,
    retargeted: Option<&Retargeted>,
    shift_ws: Vec3,
) {
    for i in 0..ELEMENT_COUNT {
        if !posed.has_element(i) {
            continue;
        }
        let rgba = element_color(element_state(distances, posed, i));
        if i < TRIANGLE_COUNT {
            let t = &posed.triangles[i];
            out.add_triangle_surface(t.a + shift_ws, t.b + shift_ws, t.c + shift_ws, rgba);
        } else if i == HEAD {
            out.add_sphere_surface(
                posed.head.center() + shift_ws,
                posed.head.radius(),
                rgba,
                SEGMENTS,
            );
        } else {
            debug_assert!(i - CAPSULE_BASE < CAPSULE_COUNT);
            let c = &posed.capsules[i - CAPSULE_BASE];
            out.add_capsule_surface(
                c.a() + shift_ws,
                c.b() + shift_ws,
                c.radius(),
                rgba,
                SEGMENTS,
            );
        }
    }
    for j in 0..TARGET_COUNT {
        if !posed.has_target(j) {
            continue;
        }
        let d = distances.distance_m[j];
        let radius = if d < 0.0 {
            PENETRATING_RADIUS_M
        } else {
            TARGET_RADIUS_M
        };
        out.points
            .push((posed.targets_ws[j] + shift_ws, radius, contact_color(d)));
    }
    let Some(r) = retargeted else {
        return;
    };
    for j in 0..TARGET_COUNT {
        let i = r.dominant[j];
        let near = r.nearest_distance[j];
        if !r.is_valid(j)
            || i == NO_ELEMENT
            || !posed.has_element(i as usize)
            || !(near < CONTACT_FAR_M)
        {
            continue;
        }
        let to = r.position_ws[j];
        let from = closest_on_element(posed, i as usize, to);
        out.add_arrow(from + shift_ws, to + shift_ws, contact_color(near), 0.012);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::web::demo::{demo_take, DEFAULT_TAKE};
    use crate::web::session::Session;

    fn solved(method: &str) -> Session {
        let mut s = Session::new();
        s.load_preset_avatar("ogre").unwrap();
        s.set_take(demo_take(DEFAULT_TAKE).unwrap()).unwrap();
        s.set_method(method).unwrap();
        s.seek(30).unwrap();
        s.solve(&|| 0.0).unwrap();
        s
    }

    #[test]
    fn every_present_element_and_target_is_drawn_at_its_place() {
        let s = solved("egocentric");
        let posed = s.view_posed(1).unwrap();
        let d = *s.view_distances(1).unwrap();
        let shift = Vec3::new(2.0, 0.0, 0.0);
        let mut o = Overlays::default();
        add_body_overlays(&mut o, posed, &d, None, shift);
        // Triangles come first, one surface each, in layout order, shifted.
        for i in 0..TRIANGLE_COUNT {
            let t = &posed.triangles[i];
            assert_eq!(o.surfaces[i].0, [t.a + shift, t.b + shift, t.c + shift]);
        }
        // One point per present target, at the target plus the shift.
        assert_eq!(o.points.len(), posed.target_present.count_ones() as usize);
        let first = (0..TARGET_COUNT).find(|&j| posed.has_target(j)).unwrap();
        assert_eq!(o.points[0].0, posed.targets_ws[first] + shift);
        // Capsule and sphere vertices lie at their radius from the (shifted) element:
        // the surfaces after the triangles belong to capsules in order, the head last.
        let head = posed.head;
        let last = o.surfaces.last().unwrap().0;
        for v in last {
            assert!(((v - shift - head.center()).length() - head.radius()).abs() < 1e-4);
        }
        // No retro-projection given: no arrows (lines).
        assert!(o.lines.is_empty());
    }

    #[test]
    fn touching_and_penetrated_elements_are_coloured() {
        let s = solved("egocentric");
        let posed = s.view_posed(1).unwrap();
        let mut d = TargetDistances::default();
        let j = (0..TARGET_COUNT).find(|&j| posed.has_target(j)).unwrap();
        // Target j 2 cm inside triangle 3: triangle 3 turns red, its point is red and larger.
        d.distance_m[j] = -0.02;
        d.element[j] = 3;
        let mut o = Overlays::default();
        add_body_overlays(&mut o, posed, &d, None, Vec3::ZERO);
        assert_eq!(
            o.surfaces[3].1,
            with_alpha(PENETRATION_RGBA, ELEMENT_HIT_ALPHA)
        );
        assert_eq!(o.surfaces[4].1, ELEMENT_RGBA);
        assert_eq!(o.points[0].1, PENETRATING_RADIUS_M);
        assert_eq!(o.points[0].2, PENETRATION_RGBA);
        // 5 mm from it: a lit contact (green); 3 cm: not lit, element neutral.
        d.distance_m[j] = 0.005;
        o.clear();
        add_body_overlays(&mut o, posed, &d, None, Vec3::ZERO);
        assert_eq!(o.surfaces[3].1, with_alpha(CONTACT_RGBA, ELEMENT_HIT_ALPHA));
        assert_eq!(o.points[0].2, CONTACT_RGBA);
        d.distance_m[j] = 0.03;
        o.clear();
        add_body_overlays(&mut o, posed, &d, None, Vec3::ZERO);
        assert_eq!(o.surfaces[3].1, ELEMENT_RGBA);
    }

    #[test]
    fn retro_projection_vectors_end_at_the_retro_projected_targets() {
        let s = solved("egocentric");
        let posed = s.view_posed(1).unwrap();
        let d = *s.view_distances(1).unwrap();
        let r = s
            .view_retargeted(1)
            .expect("egocentric view retro-projects");
        assert!(s.view_retargeted(0).is_none(), "the direct view does not");
        let mut o = Overlays::default();
        add_body_overlays(&mut o, posed, &d, Some(r), Vec3::ZERO);
        let drawn: Vec<usize> = (0..TARGET_COUNT)
            .filter(|&j| {
                r.is_valid(j)
                    && r.dominant[j] != NO_ELEMENT
                    && r.nearest_distance[j] < CONTACT_FAR_M
            })
            .collect();
        assert!(
            !drawn.is_empty(),
            "the arm-raise take has targets near the body"
        );
        // Each arrow is a shaft (from the element's surface to p'_j) and four head strokes
        // starting at p'_j; zero-length shafts add nothing.
        let shafts: Vec<_> = o.lines.iter().step_by(5).collect();
        assert!(shafts.len() <= drawn.len() && !shafts.is_empty());
        for (from, to, _) in shafts {
            assert!(drawn
                .iter()
                .any(|&j| (*to - r.position_ws[j]).length() < 1e-6));
            // The start lies on an element: at most the element's own size from the target.
            assert!((*to - *from).length() < 0.5);
        }
    }
}
