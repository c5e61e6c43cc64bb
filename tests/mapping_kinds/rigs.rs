//! Rig builders for the kinds of file the mapping must handle, with joint
//! names generated in several styles (prefixes, case, separators, side
//! markers) so that no test can pass by matching one spelling.

use glam::Vec3;
use selftouch::{Skeleton, Transform};

/// How a joint name is spelled.
#[derive(Clone, Copy, Debug)]
pub struct Style {
    /// Text before every name (`mixamorig:`, `Armature|`, ``).
    pub prefix: &'static str,
    /// How the words of a name are joined.
    pub join: Join,
    /// How the side is written.
    pub side: SideMark,
}

/// How words are joined.
#[derive(Clone, Copy, Debug)]
pub enum Join {
    /// `RightForeArm`
    Camel,
    /// `right_fore_arm`
    SnakeLower,
    /// `RIGHT-FORE-ARM`
    KebabUpper,
}

/// Where the side goes.
#[derive(Clone, Copy, Debug)]
pub enum SideMark {
    /// `RightForeArm`, `right_fore_arm`
    WordFirst,
    /// `ForeArm.R`, `fore_arm.r`
    DotLast,
    /// `lForeArm` (Poser): a lone lower-case letter first.
    LetterFirst,
}

/// The styles every test runs over.
pub const STYLES: [Style; 5] = [
    Style {
        prefix: "",
        join: Join::Camel,
        side: SideMark::WordFirst,
    },
    Style {
        prefix: "mixamorig:",
        join: Join::Camel,
        side: SideMark::WordFirst,
    },
    Style {
        prefix: "Armature|",
        join: Join::SnakeLower,
        side: SideMark::DotLast,
    },
    Style {
        prefix: "",
        join: Join::KebabUpper,
        side: SideMark::WordFirst,
    },
    Style {
        prefix: "",
        join: Join::Camel,
        side: SideMark::LetterFirst,
    },
];

impl Style {
    /// The name of `words` (camel-case words, e.g. `["Fore", "Arm"]`) on
    /// `side` (`Some(true)` left, `Some(false)` right, `None` midline).
    pub fn name(&self, side: Option<bool>, words: &[&str]) -> String {
        let mut w: Vec<String> = words.iter().map(|s| s.to_string()).collect();
        let side_word = side.map(|l| if l { "Left" } else { "Right" });
        match (self.side, side_word) {
            (SideMark::WordFirst, Some(s)) => w.insert(0, s.to_string()),
            (SideMark::LetterFirst, Some(s)) => {
                // `lForeArm`: the letter, then the words.
                let letter = s[..1].to_ascii_lowercase();
                return format!("{}{letter}{}", self.prefix, w.concat());
            }
            _ => {}
        }
        let body = match self.join {
            Join::Camel => w.concat(),
            Join::SnakeLower => w.join("_").to_ascii_lowercase(),
            Join::KebabUpper => w.join("-").to_ascii_uppercase(),
        };
        match (self.side, side_word) {
            (SideMark::DotLast, Some(s)) => format!("{}{body}.{}", self.prefix, &s[..1]),
            _ => format!("{}{body}", self.prefix),
        }
    }
}

/// A skeleton under construction: world rest positions, identity rotations.
#[derive(Default, Clone)]
pub struct Rig {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    pub world: Vec<Vec3>,
}

impl Rig {
    /// Adds a joint at world position `p` (rest rotations are identity, so
    /// the local offset is `p − parent`). Returns its index.
    pub fn add(&mut self, name: String, parent: Option<usize>, p: Vec3) -> usize {
        self.names.push(name);
        self.parents.push(parent);
        self.world.push(p);
        self.names.len() - 1
    }
    /// Index of the joint named `name`.
    pub fn j(&self, name: &str) -> usize {
        self.names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no joint {name}"))
    }
    /// The skeleton, with every length scaled by `scale`.
    pub fn skeleton(&self, scale: f32) -> Skeleton {
        let rest = (0..self.names.len())
            .map(|i| {
                let base = self.parents[i].map_or(Vec3::ZERO, |p| self.world[p]);
                Transform::from_translation((self.world[i] - base) * scale)
            })
            .collect();
        Skeleton::new(self.names.clone(), self.parents.clone(), rest).unwrap()
    }
    /// BVH text of the rig (OFFSETs scaled by `scale`) with `frames` frames
    /// of zero rotations, the root translation at its rest offset; each
    /// joint's last child-less chain gets an End Site.
    pub fn bvh(&self, scale: f32, frames: usize) -> String {
        self.bvh_posed(scale, frames, &[])
    }
    /// As [`Rig::bvh`], every frame after the first rotating the joints of
    /// `posed` by their (Z, X, Y) angles in degrees (BVH channel order).
    pub fn bvh_posed(&self, scale: f32, frames: usize, posed: &[(usize, [f32; 3])]) -> String {
        let mut s = String::from("HIERARCHY\n");
        self.bvh_joint(0, 0, scale, &mut s);
        s.push_str(&format!(
            "MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n"
        ));
        let n = self.names.len();
        let p = self.world[0] * scale;
        for f in 0..frames {
            let mut row = vec![format!("{} {} {}", p.x, p.y, p.z)];
            for j in 0..n {
                let r = posed
                    .iter()
                    .find(|(k, _)| *k == j && f > 0)
                    .map_or([0.0; 3], |(_, r)| *r);
                row.push(format!("{} {} {}", r[0], r[1], r[2]));
            }
            s.push_str(&row.join(" "));
            s.push('\n');
        }
        s
    }
    fn bvh_joint(&self, j: usize, depth: usize, scale: f32, s: &mut String) {
        let ind = "  ".repeat(depth);
        let base = self.parents[j].map_or(Vec3::ZERO, |p| self.world[p]);
        let o = (self.world[j] - base) * scale;
        let kw = if depth == 0 { "ROOT" } else { "JOINT" };
        s.push_str(&format!("{ind}{kw} {}\n{ind}{{\n", self.names[j]));
        s.push_str(&format!("{ind}  OFFSET {} {} {}\n", o.x, o.y, o.z));
        if depth == 0 {
            s.push_str(&format!(
                "{ind}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
            ));
        } else {
            s.push_str(&format!(
                "{ind}  CHANNELS 3 Zrotation Xrotation Yrotation\n"
            ));
        }
        let kids: Vec<usize> = (0..self.names.len())
            .filter(|&k| self.parents[k] == Some(j))
            .collect();
        if kids.is_empty() {
            s.push_str(&format!(
                "{ind}  End Site\n{ind}  {{\n{ind}    OFFSET 0 {} 0\n{ind}  }}\n",
                2.0 * scale
            ));
        }
        for k in kids {
            self.bvh_joint(k, depth + 1, scale, s);
        }
        s.push_str(&format!("{ind}}}\n"));
    }
}

/// Which parts a humanoid rig carries.
#[derive(Clone, Copy, Debug)]
pub struct Parts {
    pub legs: bool,
    pub arms: bool,
    pub hands: bool,
    pub fingers: bool,
    pub head: bool,
    /// Extra end joints (`HeadEnd`, `RightArmEnd`, `RightForeArmEnd`) beside
    /// the chains, as Blender exports bone tails.
    pub end_joints: bool,
}

impl Parts {
    pub const FULL: Parts = Parts {
        legs: true,
        arms: true,
        hands: true,
        fingers: true,
        head: true,
        end_joints: true,
    };
}

/// A textbook (Mixamo-named) humanoid in centimetres, facing +Z, arms
/// `arm_down_deg` below horizontal: `Hips`, `Spine`, `Spine1`..`Spine3`,
/// `Neck`, `Neck1`, `Head`, `{S}Shoulder`, `{S}Arm`, `{S}ForeArm`,
/// `{S}Hand`, `{S}HandThumb1..4`, `{S}HandIndex1..4` … `{S}HandPinky1..4`,
/// `{S}UpLeg`, `{S}Leg`, `{S}Foot`, `{S}ToeBase`, spelled in `style`.
pub fn textbook(style: &Style, arm_down_deg: f32, parts: Parts) -> Rig {
    let mut r = Rig::default();
    let n = |side: Option<bool>, w: &[&str]| style.name(side, w);
    let hips = r.add(n(None, &["Hips"]), None, Vec3::new(0.0, 100.0, 0.0));
    let mut top = hips;
    if parts.arms || parts.head {
        let mut y = 100.0;
        for w in ["Spine", "Spine1", "Spine2", "Spine3"] {
            y += 9.0;
            let words: Vec<&str> = if w.len() > 5 {
                vec!["Spine", &w[5..]]
            } else {
                vec![w]
            };
            top = r.add(n(None, &words), Some(top), Vec3::new(0.0, y, -0.5));
        }
    }
    if parts.head {
        let neck = r.add(n(None, &["Neck"]), Some(top), Vec3::new(0.0, 144.0, 0.0));
        let neck1 = r.add(
            n(None, &["Neck", "1"]),
            Some(neck),
            Vec3::new(0.0, 148.0, 1.0),
        );
        let head = r.add(n(None, &["Head"]), Some(neck1), Vec3::new(0.0, 153.0, 1.0));
        if parts.end_joints {
            r.add(
                n(None, &["Head", "End"]),
                Some(head),
                Vec3::new(0.0, 171.0, 1.0),
            );
        }
    }
    let a = arm_down_deg.to_radians();
    for left in [true, false] {
        let sx = if left { 1.0 } else { -1.0 };
        let s = Some(left);
        if parts.arms {
            let sh = r.add(
                n(s, &["Shoulder"]),
                Some(top),
                Vec3::new(sx * 3.0, 138.0, -0.5),
            );
            let ua_p = Vec3::new(sx * 15.0, 138.0, -0.5);
            let ua = r.add(n(s, &["Arm"]), Some(sh), ua_p);
            let dir = Vec3::new(sx * a.cos(), -a.sin(), 0.0);
            let la_p = ua_p + dir * 28.0;
            let la = r.add(n(s, &["Fore", "Arm"]), Some(ua), la_p);
            if parts.end_joints {
                r.add(n(s, &["Arm", "End"]), Some(ua), la_p);
            }
            let hand_p = la_p + dir * 25.0;
            if parts.end_joints {
                r.add(n(s, &["Fore", "Arm", "End"]), Some(la), hand_p);
            }
            if parts.hands {
                let hand = r.add(n(s, &["Hand"]), Some(la), hand_p);
                if parts.fingers {
                    fingers(&mut r, style, left, hand, hand_p, dir);
                }
            }
        }
        if parts.legs {
            let ul_p = Vec3::new(sx * 9.0, 94.0, 0.0);
            let ul = r.add(n(s, &["Up", "Leg"]), Some(hips), ul_p);
            let ll = r.add(n(s, &["Leg"]), Some(ul), ul_p - Vec3::Y * 44.0);
            let ft = r.add(n(s, &["Foot"]), Some(ll), ul_p - Vec3::Y * 86.0);
            r.add(
                n(s, &["Toe", "Base"]),
                Some(ft),
                Vec3::new(sx * 9.0, 2.0, 14.0),
            );
        }
    }
    r
}

/// Thumb (forward, +Z) and four fingers (index front … pinky back) of four
/// joints each (the last a tip), Mixamo-named `{S}Hand{Digit}{1..4}`.
fn fingers(r: &mut Rig, style: &Style, left: bool, hand: usize, hand_p: Vec3, dir: Vec3) {
    for (k, d) in ["Thumb", "Index", "Middle", "Ring", "Pinky"]
        .iter()
        .enumerate()
    {
        let (base, seg) = if k == 0 {
            (
                hand_p + dir * 2.0 + Vec3::Z * 3.0,
                (dir + Vec3::Z).normalize() * 3.0,
            )
        } else {
            let dz = 3.0 - 1.5 * k as f32;
            (hand_p + dir * 8.0 + Vec3::Z * dz, dir * 3.0)
        };
        let mut parent = hand;
        for s in 1..=4 {
            let p = base + seg * (s - 1) as f32;
            let num = s.to_string();
            parent = r.add(style.name(Some(left), &["Hand", d, &num]), Some(parent), p);
        }
    }
}

/// A Second Life bento upper body in inches (no legs): `hip → mSpine1 →
/// mSpine2 → abdomen → mSpine3 → mSpine4 → chest → neck → head`, the
/// `mSpine` offsets going up and back down; collars, upper arms, forearms
/// and (with `hands`) hands.
pub fn bento_upper(style: &Style, hands: bool) -> Rig {
    let mut r = Rig::default();
    let n = |side: Option<bool>, w: &[&str]| style.name(side, w);
    let hip = r.add(n(None, &["Hip"]), None, Vec3::new(0.0, 41.0, 0.0));
    let s1 = r.add(
        n(None, &["M", "Spine", "1"]),
        Some(hip),
        Vec3::new(0.0, 44.3, 0.0),
    );
    let s2 = r.add(
        n(None, &["M", "Spine", "2"]),
        Some(s1),
        Vec3::new(0.0, 41.0, 0.0),
    );
    let ab = r.add(n(None, &["Abdomen"]), Some(s2), Vec3::new(0.0, 44.3, 0.0));
    let s3 = r.add(
        n(None, &["M", "Spine", "3"]),
        Some(ab),
        Vec3::new(0.0, 52.4, -0.6),
    );
    let s4 = r.add(
        n(None, &["M", "Spine", "4"]),
        Some(s3),
        Vec3::new(0.0, 44.3, 0.0),
    );
    let chest = r.add(n(None, &["Chest"]), Some(s4), Vec3::new(0.0, 52.4, -0.6));
    let neck = r.add(n(None, &["Neck"]), Some(chest), Vec3::new(0.0, 62.3, -1.0));
    r.add(n(None, &["Head"]), Some(neck), Vec3::new(0.0, 65.3, -1.0));
    for left in [true, false] {
        let sx = if left { 1.0 } else { -1.0 };
        let s = Some(left);
        let c = r.add(
            n(s, &["Collar"]),
            Some(chest),
            Vec3::new(sx * 2.8, 58.9, -1.4),
        );
        let u = r.add(n(s, &["Shldr"]), Some(c), Vec3::new(sx * 5.9, 58.9, -1.4));
        let f = r.add(
            n(s, &["Fore", "Arm"]),
            Some(u),
            Vec3::new(sx * 16.8, 58.9, -1.4),
        );
        if hands {
            r.add(n(s, &["Hand"]), Some(f), Vec3::new(sx * 26.3, 58.9, -1.4));
        }
    }
    r
}

/// Hips and two legs only, in inches: `hip`, `{s}Thigh`, `{s}Shin`, `{s}Foot`.
pub fn legs_only(style: &Style) -> Rig {
    let mut r = Rig::default();
    let n = |side: Option<bool>, w: &[&str]| style.name(side, w);
    let hip = r.add(n(None, &["Hip"]), None, Vec3::new(0.0, 41.0, 0.0));
    for left in [false, true] {
        let sx = if left { 1.0 } else { -1.0 };
        let s = Some(left);
        let t = r.add(n(s, &["Thigh"]), Some(hip), Vec3::new(sx * 3.7, 38.0, 0.0));
        let k = r.add(n(s, &["Shin"]), Some(t), Vec3::new(sx * 3.7, 21.0, 0.3));
        r.add(n(s, &["Foot"]), Some(k), Vec3::new(sx * 3.7, 3.2, -0.8));
    }
    r
}

/// A stylised robot in metres, like the IK-style game rigs: a floor `Root`
/// carrying both feet (IK-style), two pole targets and `Body`; `Body`
/// carries a pelvis-offset `Hips` (with the spine) and both legs (upper and
/// lower leg only); each forearm carries three metacarpals named as the
/// palm (`Palm1..3`), each with a two-joint finger, and a two-joint thumb.
/// `digit_names`: fingers named `Index`, `Middle`, `Ring` (else `FingerA..C`).
pub fn robot(style: &Style, digit_names: bool) -> Rig {
    let mut r = Rig::default();
    let n = |side: Option<bool>, w: &[&str]| style.name(side, w);
    let root = r.add(n(None, &["Root"]), None, Vec3::ZERO);
    let body = r.add(n(None, &["Body"]), Some(root), Vec3::new(0.0, 0.62, 0.0));
    let hips = r.add(n(None, &["Hips"]), Some(body), Vec3::new(0.0, 0.60, 0.0));
    let ab = r.add(n(None, &["Abdomen"]), Some(hips), Vec3::new(0.0, 0.75, 0.0));
    let torso = r.add(n(None, &["Torso"]), Some(ab), Vec3::new(0.0, 0.95, 0.0));
    let neck = r.add(n(None, &["Neck"]), Some(torso), Vec3::new(0.0, 1.20, 0.0));
    r.add(n(None, &["Head"]), Some(neck), Vec3::new(0.0, 1.30, 0.0));
    for left in [true, false] {
        let sx = if left { 1.0 } else { -1.0 };
        let s = Some(left);
        let sh = r.add(
            n(s, &["Shoulder"]),
            Some(torso),
            Vec3::new(sx * 0.12, 1.15, 0.0),
        );
        let ua = r.add(
            n(s, &["Upper", "Arm"]),
            Some(sh),
            Vec3::new(sx * 0.22, 1.15, 0.0),
        );
        let la = r.add(
            n(s, &["Lower", "Arm"]),
            Some(ua),
            Vec3::new(sx * 0.45, 1.15, 0.0),
        );
        let wrist = Vec3::new(sx * 0.66, 1.15, 0.0);
        let digits: [&str; 3] = if digit_names {
            ["Index", "Middle", "Ring"]
        } else {
            ["Finger", "Finger", "Finger"]
        };
        for (k, d) in digits.iter().enumerate() {
            let z = 0.03 - 0.03 * k as f32; // front (+Z) to back
            let num = (k + 1).to_string();
            let palm = r.add(n(s, &["Palm", &num]), Some(la), wrist);
            let base = wrist + Vec3::new(sx * 0.06, 0.0, z);
            let letter = ["A", "B", "C"][k];
            let w1: Vec<&str> = if digit_names {
                vec![d, "1"]
            } else {
                vec![d, letter, "1"]
            };
            let w2: Vec<&str> = if digit_names {
                vec![d, "2"]
            } else {
                vec![d, letter, "2"]
            };
            let f1 = r.add(n(s, &w1), Some(palm), base);
            r.add(n(s, &w2), Some(f1), base + Vec3::new(sx * 0.03, 0.0, 0.0));
        }
        let t1 = r.add(
            n(s, &["Thumb"]),
            Some(la),
            wrist + Vec3::new(sx * 0.02, 0.0, 0.06),
        );
        r.add(
            n(s, &["Thumb", "2"]),
            Some(t1),
            wrist + Vec3::new(sx * 0.04, 0.0, 0.09),
        );
        let ul = r.add(
            n(s, &["Upper", "Leg"]),
            Some(body),
            Vec3::new(sx * 0.1, 0.58, 0.0),
        );
        r.add(
            n(s, &["Lower", "Leg"]),
            Some(ul),
            Vec3::new(sx * 0.1, 0.32, 0.0),
        );
        let ft = r.add(n(s, &["Foot"]), Some(root), Vec3::new(sx * 0.1, 0.06, 0.0));
        r.add(n(s, &["Toe"]), Some(ft), Vec3::new(sx * 0.1, 0.0, 0.12));
        r.add(
            n(s, &["Pole", "Target"]),
            Some(root),
            Vec3::new(sx * 0.15, 0.45, 0.4),
        );
    }
    r
}

/// `rig` with control and IK nodes mixed in: per side a `{S}FootIK` at the
/// root lying at the foot, a `{S}KneePole` in front of the knee with a child,
/// a `{S}HandIKTarget` under the hand, and a `RootCtrl` above everything
/// (a control carrying the body: looked through). Returns the new rig and
/// the indices of the control joints that must stay unmapped.
pub fn with_controls(rig: &Rig, style: &Style) -> (Rig, Vec<usize>) {
    let mut r = Rig::default();
    let n = |side: Option<bool>, w: &[&str]| style.name(side, w);
    let ctrl = r.add(n(None, &["Root", "Ctrl"]), None, Vec3::ZERO);
    for i in 0..rig.names.len() {
        let p = rig.parents[i].map_or(ctrl, |p| p + 1);
        r.add(rig.names[i].clone(), Some(p), rig.world[i]);
    }
    let mut controls = Vec::new();
    for left in [true, false] {
        let s = Some(left);
        let foot = r.j(&n(s, &["Foot"]));
        let knee = r.j(&n(s, &["Leg"]));
        let hand = r.j(&n(s, &["Hand"]));
        let (pf, pk, ph) = (r.world[foot], r.world[knee], r.world[hand]);
        controls.push(r.add(n(s, &["Foot", "IK"]), Some(ctrl), pf));
        let pole = r.add(n(s, &["Knee", "Pole"]), Some(ctrl), pk + Vec3::Z * 50.0);
        controls.push(pole);
        controls.push(r.add(
            n(s, &["Knee", "Pole", "Tip"]),
            Some(pole),
            pk + Vec3::Z * 60.0,
        ));
        controls.push(r.add(
            n(s, &["Hand", "IK", "Target"]),
            Some(hand),
            ph + Vec3::Y * 5.0,
        ));
    }
    (r, controls)
}
