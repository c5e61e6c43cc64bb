//! Draw order of blended (translucent) meshes: back to front from the eye,
//! by the distance of each mesh's centre (pure, no GPU).
//!
//! Sorting whole meshes is the usual approximation: it is exact for meshes
//! whose depth ranges do not overlap (a veil in front of a body, glasses in
//! front of eyes) and stable otherwise (equal distances keep their order).

use glam::Vec3;

/// Fills `order` with the indices `0..centres_ws.len()` sorted back to
/// front: the centre farthest from `eye_ws` first. Ties keep index order;
/// a non-finite distance sorts last (drawn on top, where it is most visible
/// that something is off, rather than hidden).
///
/// Identity: for any permutation, `|c[order[k]] − eye| ≥ |c[order[k+1]] − eye|`.
pub fn back_to_front(eye_ws: Vec3, centres_ws: &[Vec3], order: &mut Vec<usize>) {
    order.clear();
    order.extend(0..centres_ws.len());
    let key = |i: usize| {
        let d = centres_ws[i].distance_squared(eye_ws);
        if d.is_finite() {
            d
        } else {
            f32::NEG_INFINITY
        }
    };
    order.sort_by(|&a, &b| key(b).total_cmp(&key(a)));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn farthest_first_ties_stable() {
        // Eye at the origin; distances 3, 1, 2, 1: order 0, 2, then the two
        // at distance 1 in index order (1 before 3).
        let c = [
            Vec3::new(0.0, 0.0, -3.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let mut order = Vec::new();
        back_to_front(Vec3::ZERO, &c, &mut order);
        assert_eq!(order, vec![0, 2, 1, 3]);
    }

    #[test]
    fn moving_the_eye_reverses_two_meshes() {
        // Two panels on the z axis: seen from +z the one at z = −1 is
        // behind (drawn first); seen from −z it is in front (drawn last).
        let c = [Vec3::new(0.0, 1.0, -1.0), Vec3::new(0.0, 1.0, 1.0)];
        let mut order = Vec::new();
        back_to_front(Vec3::new(0.0, 1.0, 5.0), &c, &mut order);
        assert_eq!(order, vec![0, 1]);
        back_to_front(Vec3::new(0.0, 1.0, -5.0), &c, &mut order);
        assert_eq!(order, vec![1, 0]);
    }

    #[test]
    fn non_finite_centres_go_last_and_empty_is_empty() {
        let c = [Vec3::NAN, Vec3::X, Vec3::splat(5.0)];
        let mut order = vec![7, 7];
        back_to_front(Vec3::ZERO, &c, &mut order);
        assert_eq!(order, vec![2, 1, 0]);
        back_to_front(Vec3::ZERO, &[], &mut order);
        assert!(order.is_empty());
    }
}
