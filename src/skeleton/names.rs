//! Joint-name conventions: tokenising a joint name and reading from it a
//! *hint* (side, body part, digit, segment number).
//!
//! Names are hints only: [`crate::skeleton::mapping`] decides from topology
//! and geometry and uses these hints to break ties and to raise or lower its
//! confidence. Conventions recognised (examples):
//!
//! | convention | examples |
//! |---|---|
//! | Mixamo | `mixamorig:LeftUpLeg`, `mixamorig:LeftHandIndex1` |
//! | Ready Player Me | `LeftUpLeg`, `LeftHandThumb2` (Mixamo names, no prefix) |
//! | VRM-like | `leftUpperArm`, `upper_arm.L`, `thumb_proximal.L` |
//! | Unreal mannequin | `pelvis`, `spine_01`, `clavicle_l`, `upperarm_l`, `lowerarm_l`, `thigh_l`, `calf_l`, `ball_l`, `thumb_01_l` (gdquest: `upperarm.l`) |
//! | Rigify | `DEF-upper_arm.L`, `DEF-forearm.L`, `DEF-thumb.01.L`, `DEF-f_index.01.L` |
//! | CMU BVH | `Hips`, `LowerBack`, `LHipJoint`, `LeftUpLeg`, `LeftLeg`, `LeftToeBase`, `LThumb`, `LeftFingerBase` |
//! | Poser / Second Life | `hip`, `abdomen`, `lCollar`, `lShldr`, `lForeArm`, `lThigh`, `lShin`, `mCollarLeft`, `mElbowLeft`, `mHandThumb1Left` |
//! | Quaternius | `UpperArm.L`, `Index1.L`, `Palm.L` |
//! | side markers | `.L/.R`, `_l/_r`, `Left/Right`, `L_/R_`, leading `l`/`r` before a capital |
//!
//! Ambiguous words stay ambiguous: `Shoulder` is a clavicle in Mixamo/CMU but
//! an upper arm elsewhere, so it yields [`Part::ShoulderOrUpperArm`] and
//! topology decides.

use super::humanoid::{Digit, Side};

/// The body part a name suggests.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Part {
    /// `hips`, `hip` (no side), `pelvis`.
    Hips,
    /// `spine`, `abdomen`, `lowerback`, `torso`.
    Spine,
    /// `chest`.
    Chest,
    /// `upperchest`.
    UpperChest,
    /// `neck`.
    Neck,
    /// `head`.
    Head,
    /// `eye`.
    Eye,
    /// `jaw`.
    Jaw,
    /// `clavicle`, `collar`.
    Clavicle,
    /// `shoulder` alone: clavicle or upper arm depending on convention.
    ShoulderOrUpperArm,
    /// `upperarm`, `upper_arm`, `arm` (Mixamo `LeftArm`), `shldr`.
    UpperArm,
    /// `forearm`, `lowerarm`, `elbow`.
    LowerArm,
    /// `hand`, `wrist`, `palm`.
    Hand,
    /// `upleg`, `thigh`, `upperleg`, sided `hip`.
    UpperLeg,
    /// `leg` (Mixamo `LeftLeg`), `calf`, `shin`, `knee`, `lowerleg`.
    LowerLeg,
    /// `foot`, `ankle`.
    Foot,
    /// `toe`, `toes`, `toebase`, `ball`.
    Toes,
    /// A finger or thumb.
    Digit(Digit),
}

/// What a joint name suggests. Every field is optional: an unrecognised
/// name gives the default (all `None`/`false`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NameHint {
    /// Side marker found in the name.
    pub side: Option<Side>,
    /// Body part suggested.
    pub part: Option<Part>,
    /// Trailing segment number (`Index2` → 2, `thumb_01` → 1).
    pub number: Option<u32>,
    /// The name marks an end site or nub (`_End`, `end`, `nub`, `top`, `tip`).
    pub nub: bool,
    /// The name marks a twist/roll/helper bone (`twist`, `roll`, `share`),
    /// or a control (below).
    pub helper: bool,
    /// The name marks a control or IK node (`ik`, `pole`, `target`, `ctrl`,
    /// `control`, `goal`, `locator`): not a body bone. Also `helper`.
    pub control: bool,
}

/// Splits a name into (ASCII) lower-case tokens: separators (`_ . : - space |`),
/// camelCase boundaries, letter/digit boundaries; known prefixes
/// (`mixamorig`, `DEF`, `ORG`, `Bip01`, …) are removed.
///
/// Example: `"mixamorig:LeftHandIndex1"` → `["left", "hand", "index", "1"]`;
/// `"lShldr"` → `["l", "shldr"]`; `"LThumb"` → `["l", "thumb"]`.
pub fn tokens(name: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let chars: Vec<char> = name.chars().collect();
    let mut cur = String::new();
    let flush = |cur: &mut String, out: &mut Vec<String>| {
        if !cur.is_empty() {
            // ASCII lower-casing: every keyword matched against is ASCII,
            // and it keeps the Unicode case tables out of the wasm builds.
            out.push(cur.to_ascii_lowercase());
            cur.clear();
        }
    };
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphanumeric() {
            flush(&mut cur, &mut out);
            continue;
        }
        if let Some(&prev) = cur.chars().last().as_ref() {
            let next = chars.get(i + 1).copied();
            let boundary = (prev.is_lowercase() && c.is_uppercase())
                || (prev.is_alphabetic() != c.is_alphabetic())
                // "LThumb": upper followed by upper+lower starts a new word
                || (prev.is_uppercase() && c.is_uppercase() && next.is_some_and(|n| n.is_lowercase()));
            if boundary {
                flush(&mut cur, &mut out);
            }
        }
        cur.push(c);
    }
    flush(&mut cur, &mut out);
    const PREFIXES: [&str; 8] = [
        "mixamorig",
        "def",
        "org",
        "mch",
        "bip",
        "bip01",
        "bip001",
        "armature",
    ];
    while out.len() > 1 && PREFIXES.contains(&out[0].as_str()) {
        out.remove(0);
        // "Bip01" tokenises as "bip" "01"
        if out.len() > 1 && out[0].chars().all(|c| c.is_ascii_digit()) {
            out.remove(0);
        }
    }
    // Trailing "armature" suffix (Godette `hand.l_Armature`).
    if out.len() > 1 && out.last().is_some_and(|t| t == "armature") {
        out.pop();
    }
    // Second Life's leading "m" (`mShoulderLeft`).
    if out.len() > 1 && out[0] == "m" {
        out.remove(0);
    }
    out
}

/// Reads the hint of one joint name (see the module table for conventions).
pub fn hint(name: &str) -> NameHint {
    let t = tokens(name);
    let mut h = NameHint::default();
    let n = t.len();
    let mut words: Vec<&str> = Vec::with_capacity(n);
    for (i, tok) in t.iter().enumerate() {
        let s = tok.as_str();
        let side = match s {
            "left" | "lft" => Some(Side::Left),
            "right" | "rt" | "rgt" => Some(Side::Right),
            // A lone l/r is a side marker at either end of the name.
            "l" if i == 0 || i + 1 == n => Some(Side::Left),
            "r" if i == 0 || i + 1 == n => Some(Side::Right),
            _ => None,
        };
        if side.is_some() {
            h.side = side;
            continue;
        }
        if s.chars().all(|c| c.is_ascii_digit()) {
            h.number = s.parse().ok();
            continue;
        }
        match s {
            "end" | "nub" | "top" | "tip" | "site" => h.nub = true,
            "twist" | "roll" | "share" | "helper" => h.helper = true,
            "ik" | "pole" | "target" | "ctrl" | "control" | "controller" | "goal" | "locator" => {
                h.helper = true;
                h.control = true;
            }
            _ => words.push(s),
        }
    }
    h.part = part_of(&words, h.side.is_some());
    h
}

fn digit_word(w: &str) -> Option<Digit> {
    Some(match w {
        "thumb" => Digit::Thumb,
        "index" | "pointer" => Digit::Index,
        "middle" | "mid" => Digit::Middle,
        "ring" => Digit::Ring,
        "pinky" | "little" | "pinkie" | "small" => Digit::Little,
        _ => return None,
    })
}

fn part_of(words: &[&str], sided: bool) -> Option<Part> {
    let has = |w: &str| words.contains(&w);
    // Quaternius' "MiddleHand" is the metacarpus, not a middle finger.
    if words.windows(2).any(|w| w == ["middle", "hand"]) {
        return None;
    }
    // Digits first: "LeftHandIndex1" names a finger, not the hand.
    if let Some(d) = words.iter().find_map(|w| digit_word(w)) {
        return Some(Part::Digit(d));
    }
    if has("hip") && has("joint") {
        return None;
    }
    let joined: String = words.concat();
    let j = joined.as_str();
    let part = if has("forearm")
        || (has("fore") && has("arm"))
        || j.contains("lowerarm")
        || has("elbow")
    {
        Part::LowerArm
    } else if j.contains("upperarm") || has("shldr") || (has("arm") && !has("fore")) {
        Part::UpperArm
    } else if has("clavicle") || has("collar") || has("clav") {
        Part::Clavicle
    } else if has("shoulder") {
        Part::ShoulderOrUpperArm
    } else if has("hand") || has("wrist") || has("palm") {
        Part::Hand
    } else if has("upleg")
        || (has("up") && has("leg"))
        || has("thigh")
        || j.contains("upperleg")
        || (has("hip") && sided && !has("joint"))
    {
        Part::UpperLeg
    } else if has("leg") || has("calf") || has("shin") || has("knee") || j.contains("lowerleg") {
        Part::LowerLeg
    } else if has("foot") || has("ankle") {
        Part::Foot
    } else if has("toe") || has("toes") || has("toebase") || has("ball") {
        Part::Toes
    } else if j.contains("upperchest") {
        Part::UpperChest
    } else if has("chest") {
        Part::Chest
    } else if has("spine")
        || has("abdomen")
        || has("lowerback")
        || (has("lower") && has("back"))
        || has("torso")
        || has("tummy")
    {
        Part::Spine
    } else if has("hips") || has("hip") || has("pelvis") {
        Part::Hips
    } else if has("neck") {
        Part::Neck
    } else if has("head") {
        Part::Head
    } else if has("eye") {
        Part::Eye
    } else if has("jaw") {
        Part::Jaw
    } else if has("finger") || has("fingers") {
        // A generic finger (Godette `Finger.l`, knight `Fingers.L`): no digit.
        return None;
    } else {
        return None;
    };
    Some(part)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokenises_common_conventions() {
        assert_eq!(
            tokens("mixamorig:LeftHandIndex1"),
            ["left", "hand", "index", "1"]
        );
        assert_eq!(tokens("lShldr"), ["l", "shldr"]);
        assert_eq!(tokens("LThumb"), ["l", "thumb"]);
        assert_eq!(tokens("DEF-f_index.01.L"), ["f", "index", "01", "l"]);
        assert_eq!(tokens("mShoulderLeft"), ["shoulder", "left"]);
        assert_eq!(tokens("hand.l_Armature"), ["hand", "l"]);
        assert_eq!(tokens("Bip01_L_UpperArm"), ["l", "upper", "arm"]);
    }

    #[test]
    fn hints_read_side_part_and_number() {
        let h = hint("mixamorig:LeftHandIndex1");
        assert_eq!(
            (h.side, h.part, h.number),
            (Some(Side::Left), Some(Part::Digit(Digit::Index)), Some(1))
        );
        assert_eq!(hint("lForeArm").part, Some(Part::LowerArm));
        assert_eq!(hint("lShldr").part, Some(Part::UpperArm));
        assert_eq!(hint("LeftShoulder").part, Some(Part::ShoulderOrUpperArm));
        assert_eq!(hint("clavicle_l").part, Some(Part::Clavicle));
        assert_eq!(hint("clavicle_l").side, Some(Side::Left));
        assert_eq!(hint("upperarm.r").side, Some(Side::Right));
        assert_eq!(hint("LeftUpLeg").part, Some(Part::UpperLeg));
        assert_eq!(hint("LeftLeg").part, Some(Part::LowerLeg));
        assert_eq!(hint("calf_l").part, Some(Part::LowerLeg));
        assert_eq!(hint("ball_l").part, Some(Part::Toes));
        assert_eq!(hint("mElbowLeft").part, Some(Part::LowerArm));
        assert_eq!(
            hint("DEF-f_pinky.02.R").part,
            Some(Part::Digit(Digit::Little))
        );
        assert_eq!(hint("hip").part, Some(Part::Hips));
        assert_eq!(hint("mHipLeft").part, Some(Part::UpperLeg));
        // CMU's LHipJoint is a pelvis offset, not the thigh: no part.
        assert_eq!(hint("LHipJoint").part, None);
        assert!(hint("mixamorig:HeadTop_End").nub);
        assert_eq!(hint("MiddleHand.L").part, None);
        assert_eq!(
            hint("LeftHandMiddle1").part,
            Some(Part::Digit(Digit::Middle))
        );
        assert!(hint("upperarm_twist_01_l").helper);
        assert!(!hint("upperarm_twist_01_l").control);
        for c in [
            "PoleTarget.L",
            "ik_foot_l",
            "CTRL_Hand.R",
            "leg-goal-left",
            "IKTarget_R",
        ] {
            let h = hint(c);
            assert!(h.control && h.helper, "{c}");
        }
        assert_eq!(hint("Index1.L").side, Some(Side::Left));
        assert_eq!(
            hint("j17"),
            NameHint {
                number: Some(17),
                ..NameHint::default()
            }
        );
    }
}
