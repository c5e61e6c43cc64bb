//! The triangle parts of the fit: face, trunk grid, palms, soles, and the
//! final outward re-winding and triangle reports (method in the parent
//! module's docs).

use glam::Vec3;

use super::{pick, rms, Fitter, B, HEAD, MIN_VERTICES, TRUNK_FIT};
use crate::calibrate::parts::{line_hits, quantile};
use crate::calibrate::FitSource;
use crate::egocentric::layout::{self, BodyPart, ANCHORS, ELEMENTS};
use crate::error::Result;
use crate::geometry::TriangleBvh;
use crate::skeleton::rest::RestFrames;
use crate::skeleton::{Digit, HumanBone, Side};

impl Fitter<'_> {
    pub(super) fn face(&mut self, c: Vec3, r: f32) {
        let tris = self.soup.triangles_of(&HEAD);
        let (f, l, up) = (self.forward, self.left, Vec3::Y);
        let front = |o: Vec3| {
            line_hits(&self.soup.positions, &tris, o, f)
                .into_iter()
                .reduce(f32::max)
                .map(|t| o + f * t)
        };
        let on_sphere = |o: Vec3| o + f * (r * r - (o - c).length_squared()).max(0.0).sqrt();
        let nose = (0..9)
            .filter_map(|s| front(c - up * (r * (0.05 + 0.07 * s as f32))))
            .max_by(|a, b| a.dot(f).total_cmp(&b.dot(f)));
        let mut placed = vec![(layout::ANCHOR_NOSE, nose, c - up * (0.3 * r))];
        for side in Side::BOTH {
            let sx = side.sign();
            let o = c + l * (sx * 0.65 * r) + up * (0.1 * r);
            placed.push((layout::anchor_temple(side), front(o), o));
            let o = c + l * (sx * 0.55 * r) - up * (0.6 * r);
            placed.push((layout::anchor_jaw(side), front(o), o));
        }
        for (k, hit, o) in placed {
            match hit {
                Some(p) => self.set_anchor_ws(k, p),
                None => {
                    self.set_anchor_ws(k, on_sphere(o));
                    self.anchor_fitted[k] = false;
                    self.notes.push(format!(
                        "face anchor {} missed the head mesh: placed on the head sphere",
                        ANCHORS[k].name
                    ));
                }
            }
        }
    }

    pub(super) fn trunk(&mut self) {
        let before = (
            self.body.anchor_offset_ls.clone(),
            self.anchor_fitted.clone(),
        );
        let tris = self.soup.triangles_of(&TRUNK_FIT);
        let (f, l) = (self.forward, self.left);
        let positions = std::mem::take(&mut self.soup.positions);
        let hits = |o: Vec3, d: Vec3| line_hits(&positions, &tris, o, d);
        let mut missed = Vec::new();
        for side in Side::BOTH {
            let sx = side.sign();
            let levels = (0..5)
                .map(|lvl| (layout::anchor_front(lvl, side), lvl == 0, 1.0))
                .chain((0..4).map(|lvl| (layout::anchor_back(lvl, side), lvl == 0, -1.0)));
            for (k, shoulder, out) in levels.collect::<Vec<_>>() {
                let p = self.anchor_ws(k);
                let j = self.body.anchor_joint[k] as usize;
                let centre = self.pos(j) + Vec3::Y * (p.y - self.pos(j).y);
                let mut x = (p - centre).dot(l);
                if !shoulder {
                    let w = hits(centre, l * sx)
                        .into_iter()
                        .reduce(f32::max)
                        .unwrap_or(-1.0);
                    if w > 0.0 && 0.8 * w > 0.5 * x.abs() && 0.8 * w < 2.0 * x.abs() {
                        x = sx * 0.8 * w;
                    }
                }
                let depths: Vec<f32> = (0..4)
                    .filter_map(|s| {
                        hits(centre + l * (x * s as f32 / 3.0), f * out)
                            .into_iter()
                            .reduce(f32::max)
                    })
                    .collect();
                if depths.len() < 2 {
                    missed.push(ANCHORS[k].name);
                    continue;
                }
                // Front levels below the shoulder: the outermost hit (see
                // the module docs of `fit`; a mean over the band cuts a
                // round belly behind its centre). Shoulder level and back:
                // the mean.
                let depth = if out > 0.0 && !shoulder {
                    depths.iter().copied().fold(f32::NEG_INFINITY, f32::max)
                } else {
                    depths.iter().sum::<f32>() / depths.len() as f32
                };
                let old = (p - centre).dot(f * out);
                if !(depth.is_finite() && depth.abs() < 4.0 * old.abs().max(0.05)) {
                    missed.push(ANCHORS[k].name);
                    continue;
                }
                self.set_anchor_ws(k, centre + l * x + f * (out * depth));
            }
        }
        self.soup.positions = positions;
        // Most anchors off the mesh: it does not cover a torso (a ball, a
        // prop skinned to the spine); the few that hit something are
        // outliers, and the whole trunk stays anthropometric.
        if 2 * missed.len() > layout::ANCHOR_COUNT_TRUNK {
            (self.body.anchor_offset_ls, self.anchor_fitted) = before;
            self.notes.push(format!(
                "{} of {} trunk anchors off the torso mesh: the trunk stays anthropometric",
                missed.len(),
                layout::ANCHOR_COUNT_TRUNK
            ));
            return;
        }
        if !missed.is_empty() {
            self.notes.push(format!(
                "trunk anchors off the torso mesh (anthropometric): {}",
                missed.join(", ")
            ));
        }
    }

    pub(super) fn palms(&mut self) -> Result<()> {
        let frames = RestFrames::new(self.skeleton, self.map)?;
        for side in Side::BOTH {
            let hand = pick(side, B::LeftHand);
            let Some(hj) = self.joint_of(hand) else {
                continue;
            };
            let n_ls = frames.canonical_rest(hand).inverse() * Vec3::NEG_Y;
            let n = self.world[hj]
                .transform_vector3(n_ls)
                .normalize_or(Vec3::NEG_Y);
            // The wrist anchors sit on the crease, often the forearm's skin.
            let mut bones = vec![
                hand,
                pick(side, B::LeftThumbMetacarpal),
                pick(side, B::LeftLowerArm),
            ];
            bones.extend(
                Digit::ALL
                    .iter()
                    .skip(1)
                    .map(|&d| HumanBone::finger_bone(side, d, 0)),
            );
            let verts = self.soup.vertices_of(&bones);
            let wrist = self.pos(hj);
            let ids = layout::anchors_palm(side);
            let [wl, wt, im, lm] = ids.map(|k| self.anchor_ws(k));
            let rho = 0.3 * ((im + lm) * 0.5).distance((wl + wt) * 0.5);
            let plane = |p: Vec3| p - n * (p - wrist).dot(n);
            let height = |at: Vec3, q: f32| -> Option<f32> {
                let at = plane(at);
                let mut h: Vec<f32> = verts
                    .iter()
                    .filter(|v| plane(**v).distance(at) < rho)
                    .map(|v| (*v - wrist).dot(n))
                    .collect();
                (h.len() >= 4).then(|| quantile(&mut h, q)).flatten()
            };
            let mut fitted = 0;
            for (k, p) in ids.into_iter().zip([wl, wt, im, lm]) {
                if let Some(h) = height(p, 0.9) {
                    self.set_anchor_ws(k, plane(p) + n * h);
                    fitted += 1;
                }
            }
            if fitted < 4 {
                self.notes.push(format!(
                    "{} palm: {} of 4 anchors on the mesh",
                    side.name(),
                    fitted
                ));
            }
            let [wl, wt, im, lm] = ids.map(|k| self.anchor_ws(k));
            let [tp, ti, tl] = layout::palm_targets(side);
            for (j, p) in [(tp, (wl + wt) * 0.5), (ti, im), (tl, lm)] {
                if let Some(s) = self.body.target_slot(j) {
                    self.set_target_ws(s, p);
                }
            }
            if let Some(s) = self.body.target_slot(layout::dorsum_target(side)) {
                let t = self.target_ws(s);
                if let Some(h) = height(t, 0.1) {
                    self.set_target_ws(s, plane(t) + n * h);
                }
            }
            for e in layout::palm(side) {
                self.fits[e].vertices = verts.len();
            }
            self.palm_normal[layout::side_index(side)] = n;
        }
        Ok(())
    }

    pub(super) fn soles(&mut self) {
        for side in Side::BOTH {
            let foot = pick(side, B::LeftFoot);
            let Some(fj) = self.joint_of(foot) else {
                continue;
            };
            let verts = self.soup.vertices_of(&[foot, pick(side, B::LeftToes)]);
            if verts.len() < 4 * MIN_VERTICES {
                self.notes.push(format!(
                    "{} foot: {} vertices, anthropometric sole",
                    side.name(),
                    verts.len()
                ));
                continue;
            }
            let ids = layout::anchors_sole(side);
            let [hi, ho, bi, bo] = ids.map(|k| self.anchor_ws(k));
            let ankle = self.pos(fj);
            let h = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
            let fwd = h((bi + bo) * 0.5 - (hi + ho) * 0.5).normalize_or(self.forward);
            let med = h(hi - ho).normalize_or(-self.left * side.sign());
            let mut ys: Vec<f32> = verts.iter().map(|v| v.y).collect();
            let mut fs: Vec<f32> = verts.iter().map(|v| (*v - ankle).dot(fwd)).collect();
            let sole_y = quantile(&mut ys, 0.02).unwrap_or(ankle.y);
            let heel_f = quantile(&mut fs, 0.02).unwrap_or(0.0);
            let toe_f = quantile(&mut fs, 0.98).unwrap_or(0.0);
            let len = toe_f - heel_f;
            if !(len > 0.0 && sole_y <= ankle.y) {
                self.notes.push(format!(
                    "{} foot: degenerate vertices, anthropometric sole",
                    side.name()
                ));
                continue;
            }
            let f_heel = heel_f + 0.1 * len;
            let f_ball = match self.joint_of(pick(side, B::LeftToes)) {
                Some(t) => (self.pos(t) - ankle)
                    .dot(fwd)
                    .clamp(heel_f + 0.5 * len, toe_f - 0.05 * len),
                None => heel_f + 0.72 * len,
            };
            let widths = |fx: f32, old_in: f32, old_out: f32| -> (f32, f32) {
                let band: Vec<f32> = verts
                    .iter()
                    .filter(|v| ((**v - ankle).dot(fwd) - fx).abs() < 0.12 * len)
                    .map(|v| (*v - ankle).dot(med))
                    .collect();
                let mut a: Vec<f32> = band.clone();
                let mut b: Vec<f32> = band.iter().map(|x| -x).collect();
                let (wi, wo) = (
                    quantile(&mut a, 0.9).unwrap_or(-1.0),
                    quantile(&mut b, 0.9).unwrap_or(-1.0),
                );
                (
                    if wi > 0.0 { 0.85 * wi } else { old_in },
                    if wo > 0.0 { 0.85 * wo } else { old_out },
                )
            };
            let m_of = |p: Vec3| (p - ankle).dot(med);
            let (hin, hout) = widths(f_heel, m_of(hi), -m_of(ho));
            let (bin, bout) = widths(f_ball, m_of(bi), -m_of(bo));
            let at = |fx: f32, m: f32| {
                let p = ankle + fwd * fx + med * m;
                Vec3::new(p.x, sole_y, p.z)
            };
            let new = [
                at(f_heel, hin),
                at(f_heel, -hout),
                at(f_ball, bin),
                at(f_ball, -bout),
            ];
            for (k, p) in ids.into_iter().zip(new) {
                self.set_anchor_ws(k, p);
            }
            let [th, tbi, tbo] = layout::sole_targets(side);
            for (j, p) in [(th, (new[0] + new[1]) * 0.5), (tbi, new[2]), (tbo, new[3])] {
                if let Some(s) = self.body.target_slot(j) {
                    self.set_target_ws(s, p);
                }
            }
            for e in layout::sole(side) {
                self.fits[e].vertices = verts.len();
            }
        }
    }
    /// Re-winds every triangle outward (as the anthropometric builder does)
    /// and reports the triangles: source, residual, vertex count.
    pub(super) fn finish_triangles(&mut self) {
        /// The bones whose vertices a triangle group may own, and which body
        /// parts of theirs count.
        type Owners = (Vec<HumanBone>, fn(BodyPart) -> bool);
        let parts: Vec<Owners> = vec![
            (TRUNK_FIT.to_vec(), |p| {
                matches!(p, BodyPart::TrunkFront | BodyPart::TrunkBack)
            }),
            (HEAD.to_vec(), |p| p == BodyPart::Face),
            (
                vec![
                    B::LeftHand,
                    B::LeftLowerArm,
                    B::LeftThumbMetacarpal,
                    B::LeftIndexProximal,
                    B::LeftMiddleProximal,
                    B::LeftRingProximal,
                    B::LeftLittleProximal,
                ],
                |p| p == BodyPart::Palm(Side::Left),
            ),
            (
                vec![
                    B::RightHand,
                    B::RightLowerArm,
                    B::RightThumbMetacarpal,
                    B::RightIndexProximal,
                    B::RightMiddleProximal,
                    B::RightRingProximal,
                    B::RightLittleProximal,
                ],
                |p| p == BodyPart::Palm(Side::Right),
            ),
            (vec![B::LeftFoot, B::LeftToes], |p| {
                p == BodyPart::Sole(Side::Left)
            }),
            (vec![B::RightFoot, B::RightToes], |p| {
                p == BodyPart::Sole(Side::Right)
            }),
        ];
        for (bones, is_part) in parts {
            let idx = self.soup.triangles_of(&bones);
            let n_verts = self.soup.vertices_of(&bones).len();
            let bvh = TriangleBvh::new(&self.soup.positions, &idx);
            for t in 0..layout::TRIANGLE_COUNT {
                let part = ELEMENTS[t].part;
                if !is_part(part) {
                    continue;
                }
                let out = match part {
                    BodyPart::TrunkBack => -self.forward,
                    BodyPart::Palm(s) => self.palm_normal[layout::side_index(s)],
                    BodyPart::Sole(_) => Vec3::NEG_Y,
                    _ => self.forward,
                };
                let [a, b, c] = self.body.triangle_anchors[t];
                let [pa, pb, pc] = [a, b, c].map(|k| self.anchor_ws(k as usize));
                if (pb - pa).cross(pc - pa).dot(out) < 0.0 {
                    self.body.triangle_anchors[t] = [a, c, b];
                }
                let fitted = [a, b, c].iter().all(|&k| self.anchor_fitted[k as usize]);
                if !fitted || bvh.is_empty() {
                    self.fits[t].vertices = 0;
                    if self.fits[t].note.is_none() && !fitted {
                        self.fits[t].note =
                            Some("some anchors not on the mesh: anthropometric".into());
                    }
                    continue;
                }
                let d: Vec<f32> = [pa, pb, pc, (pa + pb + pc) / 3.0]
                    .iter()
                    .filter_map(|p| bvh.closest_point(*p))
                    .map(|h| h.distance())
                    .collect();
                self.fits[t].source = FitSource::Mesh;
                self.fits[t].residual = Some(rms(&d));
                self.fits[t].vertices = n_verts;
            }
        }
    }
}
