//! Closed mesh shells: a stack of rings around an axis closed by a pole at
//! each end (a genus-0 closed 2-manifold with outward-facing triangles), and
//! the checks that prove it (edge manifoldness, signed volume).
//!
//! Ring convention: with the shell's frame `axis`, `reference` and
//! `binormal = axis × reference`, ring vertex `j` sits at angle
//! `θ_j = 2πj/n` measured from `reference` toward `binormal`
//! (counter-clockwise seen from the end the axis points to). Rings are
//! ordered along the axis, start pole first; with that order the triangle
//! winding below faces outward (counter-clockwise seen from outside, as glTF
//! expects).

use glam::{Vec2, Vec3};

/// An orthonormal frame for building one shell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShellFrame {
    /// Origin (s = 0 on the axis), model space, metres.
    pub origin: Vec3,
    /// Unit axis direction.
    pub axis: Vec3,
    /// Unit direction of angle 0, perpendicular to `axis`.
    pub reference: Vec3,
}

impl ShellFrame {
    /// A frame with `reference` made perpendicular to `axis` (Gram–Schmidt).
    ///
    /// Precondition: `axis` is non-zero and not parallel to `reference`.
    pub fn new(origin: Vec3, axis: Vec3, reference: Vec3) -> Self {
        let axis = axis.normalize();
        let reference = (reference - axis * axis.dot(reference)).normalize();
        Self {
            origin,
            axis,
            reference,
        }
    }

    /// `axis × reference`: the direction of angle +90°.
    pub fn binormal(&self) -> Vec3 {
        self.axis.cross(self.reference)
    }

    /// The point at axial coordinate `s` (metres) and in-plane offset
    /// `offset` = (along `reference`, along `binormal`), metres.
    pub fn point(&self, s: f32, offset: Vec2) -> Vec3 {
        self.origin + self.axis * s + self.reference * offset.x + self.binormal() * offset.y
    }

    /// Local coordinates of `p`: (axial s, along reference, along binormal).
    pub fn local(&self, p: Vec3) -> Vec3 {
        let d = p - self.origin;
        Vec3::new(
            d.dot(self.axis),
            d.dot(self.reference),
            d.dot(self.binormal()),
        )
    }

    /// A ring of `n` points at axial `s`; `offset(θ)` gives the in-plane
    /// offset for angle `θ` (radians, from `reference` toward `binormal`).
    pub fn ring(&self, s: f32, n: usize, offset: impl Fn(f32) -> Vec2) -> Vec<Vec3> {
        (0..n)
            .map(|j| self.point(s, offset(ring_angle(j, n))))
            .collect()
    }
}

/// Angle of ring vertex `j` of `n`, radians: `2πj/n`.
pub fn ring_angle(j: usize, n: usize) -> f32 {
    std::f32::consts::TAU * j as f32 / n as f32
}

/// One shell's geometry: positions and a triangle list indexing them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShellMesh {
    /// Vertex positions, model space, metres.
    pub positions: Vec<Vec3>,
    /// Triangle list into `positions`.
    pub indices: Vec<u32>,
}

/// Closes a stack of rings into a shell: `pole_start`, then the rings in
/// order, then `pole_end`. Vertex order: start pole, ring 0 … ring k−1, end
/// pole.
///
/// # Panics
/// If there are no rings, a ring has fewer than 3 points, or ring sizes differ.
pub fn loft(rings: &[Vec<Vec3>], pole_start: Vec3, pole_end: Vec3) -> ShellMesh {
    assert!(!rings.is_empty(), "a shell needs at least one ring");
    let n = rings[0].len();
    assert!(
        n >= 3 && rings.iter().all(|r| r.len() == n),
        "rings must share a size of at least 3"
    );
    let mut positions = Vec::with_capacity(rings.len() * n + 2);
    positions.push(pole_start);
    for r in rings {
        positions.extend_from_slice(r);
    }
    positions.push(pole_end);
    let v = |i: usize, j: usize| (1 + i * n + (j % n)) as u32;
    let last = (positions.len() - 1) as u32;
    let mut indices = Vec::with_capacity(6 * n * rings.len());
    for j in 0..n {
        indices.extend_from_slice(&[0, v(0, j + 1), v(0, j)]);
    }
    for i in 0..rings.len() - 1 {
        for j in 0..n {
            indices.extend_from_slice(&[v(i, j), v(i, j + 1), v(i + 1, j + 1)]);
            indices.extend_from_slice(&[v(i, j), v(i + 1, j + 1), v(i + 1, j)]);
        }
    }
    let k = rings.len() - 1;
    for j in 0..n {
        indices.extend_from_slice(&[last, v(k, j), v(k, j + 1)]);
    }
    ShellMesh { positions, indices }
}

/// Axial stations and radius scales for a rounded end cap of radius `r`:
/// `count` rings from near the pole to the equator, as
/// (axial offset from the cap's centre toward the pole, radius scale in 0..1].
/// The pole itself (offset `r`, scale 0) is not included.
pub fn cap_stations(r: f32, count: usize) -> Vec<(f32, f32)> {
    (1..=count)
        .map(|i| {
            let a = std::f32::consts::FRAC_PI_2 * i as f32 / count as f32;
            (r * a.cos(), a.sin())
        })
        .collect()
}

/// A tapered capsule: a tube along `frame.axis` from `s = 0` (radius `r0`)
/// to `s = length` (radius `r1`), its cross-section an ellipse scaled by
/// `ellipse` (along reference, along binormal; `(1, 1)` for a circle), and
/// hemispherical caps of radius `r0` behind `s = 0` and `r1` beyond
/// `s = length`. `n_around` points per ring, about one body ring per
/// `spacing_m`, `n_cap` rings per cap.
///
/// Identity: the poles are at `s = −r0` and `s = length + r1` on the axis.
#[allow(clippy::too_many_arguments)] // plain numbers read better than a one-use struct here
pub fn tapered_capsule(
    frame: &ShellFrame,
    length: f32,
    r0: f32,
    r1: f32,
    ellipse: Vec2,
    n_around: usize,
    spacing_m: f32,
    n_cap: usize,
) -> ShellMesh {
    let mut rings = Vec::new();
    let circle =
        |scale: f32| move |t: f32| Vec2::new(t.cos() * ellipse.x, t.sin() * ellipse.y) * scale;
    for (off, k) in cap_stations(r0, n_cap) {
        rings.push(frame.ring(-off, n_around, circle(r0 * k)));
    }
    let n_body = ((length / spacing_m).ceil() as usize).max(1);
    for i in 1..n_body {
        let u = i as f32 / n_body as f32;
        rings.push(frame.ring(u * length, n_around, circle(r0 + (r1 - r0) * u)));
    }
    for (off, k) in cap_stations(r1, n_cap).into_iter().rev() {
        rings.push(frame.ring(length + off, n_around, circle(r1 * k)));
    }
    loft(
        &rings,
        frame.point(-r0, Vec2::ZERO),
        frame.point(length + r1, Vec2::ZERO),
    )
}

/// Signed volume enclosed by a closed triangle mesh, m³: `Σ v0·(v1×v2)/6`.
/// Positive when the triangles face outward (counter-clockwise from outside).
pub fn signed_volume(positions: &[Vec3], indices: &[u32]) -> f64 {
    indices
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| positions[i as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Checks that a triangle list is a closed, consistently oriented 2-manifold
/// at its edges: every directed edge appears exactly once and its reverse
/// exactly once (so every undirected edge is shared by exactly two triangles
/// traversing it in opposite directions), and no triangle is degenerate in
/// its indices. Returns a description of the first violation.
pub fn check_closed_manifold(indices: &[u32]) -> Result<(), String> {
    if indices.len() % 3 != 0 {
        return Err(format!("{} indices is not a multiple of 3", indices.len()));
    }
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(indices.len());
    for (k, t) in indices.chunks_exact(3).enumerate() {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(format!("triangle {k} repeats a vertex: {t:?}"));
        }
        for e in 0..3 {
            edges.push((t[e], t[(e + 1) % 3]));
        }
    }
    edges.sort_unstable();
    for w in edges.windows(2) {
        if w[0] == w[1] {
            return Err(format!(
                "directed edge {:?} used twice (inconsistent orientation or non-manifold)",
                w[0]
            ));
        }
    }
    for &(a, b) in &edges {
        if edges.binary_search(&(b, a)).is_err() {
            return Err(format!(
                "edge ({a}, {b}) has no opposite half-edge (open boundary)"
            ));
        }
    }
    Ok(())
}

/// Area-weighted vertex normals (unit; `+Y` for a vertex no triangle touches).
pub fn vertex_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        acc[a] += n;
        acc[b] += n;
        acc[c] += n;
    }
    acc.into_iter()
        .map(|n| n.try_normalize().unwrap_or(Vec3::Y))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capsule_is_closed_outward_and_has_the_right_volume() {
        // A capsule of radius 0.1 and length 0.5 has volume πr²L + 4/3πr³
        // = 0.015708 + 0.004189 = 0.019897 m³; a 32-gon inscribed polygon
        // loses about 0.6 % of the area, the 8-ring caps a little more.
        let f = ShellFrame::new(Vec3::new(1.0, 2.0, 3.0), Vec3::X, Vec3::Y);
        let m = tapered_capsule(&f, 0.5, 0.1, 0.1, Vec2::ONE, 32, 0.05, 8);
        check_closed_manifold(&m.indices).unwrap();
        let v = signed_volume(&m.positions, &m.indices);
        let exact = std::f64::consts::PI * 0.01 * 0.5 + 4.0 / 3.0 * std::f64::consts::PI * 0.001;
        assert!(
            v > 0.0 && (v - exact).abs() / exact < 0.03,
            "volume {v} vs {exact}"
        );
        // Poles at s = -r0 and s = L + r1.
        assert!(m.positions[0].abs_diff_eq(Vec3::new(0.9, 2.0, 3.0), 1e-6));
        assert!(m
            .positions
            .last()
            .unwrap()
            .abs_diff_eq(Vec3::new(1.6, 2.0, 3.0), 1e-6));
    }

    #[test]
    fn reversed_winding_is_caught() {
        let f = ShellFrame::new(Vec3::ZERO, Vec3::Y, Vec3::Z);
        let m = tapered_capsule(&f, 0.2, 0.05, 0.03, Vec2::ONE, 8, 0.05, 3);
        let mut flipped = m.indices.clone();
        for t in flipped.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        // Still a closed manifold, but the volume is negative.
        check_closed_manifold(&flipped).unwrap();
        assert!(signed_volume(&m.positions, &flipped) < 0.0);
        // Flipping one triangle only breaks orientation consistency.
        let mut one = m.indices.clone();
        one.swap(1, 2);
        assert!(check_closed_manifold(&one).is_err());
        // Dropping a triangle opens the shell.
        assert!(check_closed_manifold(&m.indices[3..]).is_err());
    }

    #[test]
    fn normals_point_outward_on_a_capsule() {
        let f = ShellFrame::new(Vec3::ZERO, Vec3::Y, Vec3::Z);
        let m = tapered_capsule(&f, 0.3, 0.05, 0.05, Vec2::ONE, 12, 0.05, 4);
        let n = vertex_normals(&m.positions, &m.indices);
        for (p, n) in m.positions.iter().zip(&n) {
            // Outward: away from the nearest point of the axis segment.
            let c = Vec3::new(0.0, p.y.clamp(0.0, 0.3), 0.0);
            assert!(n.dot(*p - c) > 0.0, "normal {n} at {p}");
        }
    }
}
