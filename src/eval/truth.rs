//! The contact ground truth the evaluation compares against: read from a
//! take's `*.contacts.json` (version 1, see [`crate::generate::takes`];
//! hand-made files give frame spans instead, see [`read_contacts`]),
//! detected on the performer's body mesh for takes that have none
//! ([`super::mesh_truth`]), or, without a mesh, on its calibrated coarse
//! surface ([`detect_coarse`]).

use serde_json::Value;

use crate::egocentric::layout::{ELEMENT_COUNT, TARGET_COUNT};
use crate::egocentric::EgoFrame;
use crate::error::{Error, Result};
use crate::generate::Region;
use crate::skeleton::HumanBone;

use super::regions::{element_regions, target_region};

/// The second side of a contact pair.
#[derive(Clone, Debug, PartialEq)]
pub enum PairSide {
    /// Any of these regions (codes of [`Region`]).
    Regions(Vec<u16>),
    /// The floor plane `y = 0`.
    Floor,
}

/// Where a contact lies relative to a bone in the performer's bind pose
/// (the generator's convention, see [`crate::generate::RegionLocation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthLocation {
    /// The bone.
    pub bone: HumanBone,
    /// 0 at the bone's joint, 1 at its end.
    pub fraction_along: f32,
    /// Angle around the bone axis, radians.
    pub angle_rad: f32,
    /// Distance from the axis, metres.
    pub radial_m: f32,
}

/// One pair whose contact is tracked over the take.
#[derive(Clone, Debug, PartialEq)]
pub struct TruthPair {
    /// A readable name, `"palm_r–belly"`.
    pub label: String,
    /// The first side: any of these regions.
    pub a: Vec<u16>,
    /// The other side.
    pub b: PairSide,
    /// Per frame: whether the performer has this contact.
    pub active: Vec<bool>,
    /// Per frame, when known: where the contact is on side `a`.
    pub location_a: Vec<Option<TruthLocation>>,
    /// Per frame, when known: where the contact is on side `b`.
    pub location_b: Vec<Option<TruthLocation>>,
    /// Distance within which the avatar reproduces this contact, metres;
    /// `None`: [`crate::metrics::CONTACT_DISTANCE_M`] (1.5 cm).
    pub tolerance_m: Option<f32>,
}

/// Where the truth came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TruthSource {
    /// A `*.contacts.json` document (measured on the performer's mesh).
    Document,
    /// Detected on the performer's coarse surface (within 1 cm).
    Coarse,
    /// Detected on the performer's body mesh ([`super::mesh_truth`]).
    Mesh,
    /// A hand-made document giving frame spans (see [`read_contacts`]).
    HandMade,
}

impl TruthSource {
    /// The record's name: `document`, `coarse`, `mesh` or `hand-made`.
    pub fn name(self) -> &'static str {
        match self {
            TruthSource::Document => "document",
            TruthSource::Coarse => "coarse",
            TruthSource::Mesh => "mesh",
            TruthSource::HandMade => "hand-made",
        }
    }
}

/// The contacts of a take.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactTruth {
    /// The take's category (`"semantic"`, `"self_contact"`, `"ground"`,
    /// `"control"`, `"locomotion"`; `"unknown"` for detected truth).
    pub kind: String,
    /// Number of frames.
    pub frame_count: usize,
    /// The pairs.
    pub pairs: Vec<TruthPair>,
    /// Where it came from.
    pub source: TruthSource,
}

impl ContactTruth {
    /// Frames where at least one pair is in contact.
    pub fn contact_frames(&self) -> usize {
        (0..self.frame_count)
            .filter(|&f| self.pairs.iter().any(|p| p.active[f]))
            .count()
    }
}

fn region_code(name: &str, ctx: &str) -> Result<u16> {
    Region::from_name(name)
        .map(Region::code)
        .ok_or_else(|| Error::invalid(ctx.to_string(), format!("unknown region '{name}'")))
}

fn location(v: &Value) -> Option<TruthLocation> {
    let bone = HumanBone::from_vrm1_name(v.get("bone")?.as_str()?)?;
    let f = |k: &str| v.get(k).and_then(Value::as_f64).map(|x| x as f32);
    Some(TruthLocation {
        bone,
        fraction_along: f("fraction_along")?,
        angle_rad: f("angle_rad")?,
        radial_m: f("radial_m")?,
    })
}

/// Reads a contacts document, version 1 (see [`crate::generate::takes`]).
/// `frame_count` is the take's (the document must have as many frames).
///
/// A hand-made document gives `spans` instead of (or besides) `frames`,
/// and must state `frame_count`: each span is `{"a": region or [regions],
/// "b": region, [regions] or "floor", "first": frame, "last": frame
/// (inclusive), "tolerance_m": metres > 0, "note": text (optional)}` —
/// the contact holds on every frame of the span and counts as reproduced
/// when the two sides come within `tolerance_m`. Any other key in a span
/// is an error (a misspelt tolerance must not silently become the
/// default). The truth's source is then [`TruthSource::HandMade`].
///
/// # Errors
/// When the text is not JSON, the format or version is not
/// `selftouch-contacts` 1 (a newer version is named), a region is unknown,
/// a frame index is out of range, or a span field is missing or invalid;
/// the context names the field (`spans[2].tolerance_m`) or frame.
pub fn read_contacts(text: &str, frame_count: usize) -> Result<ContactTruth> {
    let ctx = "contacts document";
    let doc: Value =
        serde_json::from_str(text).map_err(|e| Error::invalid(ctx, format!("not JSON: {e}")))?;
    if doc.get("format").and_then(Value::as_str) != Some("selftouch-contacts") {
        return Err(Error::invalid(ctx, "format is not \"selftouch-contacts\""));
    }
    match doc.get("version").and_then(Value::as_u64) {
        Some(1) => {}
        Some(v) => {
            return Err(Error::invalid(
                ctx,
                format!("version {v} is not supported (this selftouch reads version 1)"),
            ))
        }
        None => return Err(Error::invalid(ctx, "missing version")),
    }
    let kind = doc
        .get("kind")
        .and_then(Value::as_str)
        .unwrap_or("unknown")
        .to_string();
    let declared = doc.get("frame_count").and_then(Value::as_u64);
    if declared.is_some_and(|n| n as usize != frame_count) {
        return Err(Error::invalid(
            ctx,
            format!(
                "frame_count {} but the take has {frame_count} frames",
                declared.unwrap_or(0)
            ),
        ));
    }
    let mut pairs: Vec<TruthPair> = Vec::new();
    let side_b = |name: &str, c: &str| -> Result<PairSide> {
        Ok(if name == "floor" {
            PairSide::Floor
        } else {
            PairSide::Regions(vec![region_code(name, c)?])
        })
    };
    let new_pair = |a: &str, b: &str, c: &str| -> Result<TruthPair> {
        Ok(TruthPair {
            label: format!("{a}–{b}"),
            a: vec![region_code(a, c)?],
            b: side_b(b, c)?,
            active: vec![false; frame_count],
            location_a: vec![None; frame_count],
            location_b: vec![None; frame_count],
            tolerance_m: None,
        })
    };
    for (k, p) in doc
        .get("pairs")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let c = format!("{ctx}, pairs[{k}]");
        let a = p.get("a").and_then(Value::as_str).unwrap_or("");
        let b = p.get("b").and_then(Value::as_str).unwrap_or("");
        pairs.push(new_pair(a, b, &c)?);
    }
    let spans = doc.get("spans");
    if spans.is_some() && declared.is_none() {
        return Err(Error::invalid(
            ctx,
            "a document with spans must state frame_count",
        ));
    }
    if let Some(spans) = spans {
        let spans = spans
            .as_array()
            .ok_or_else(|| Error::invalid(format!("{ctx}, spans"), "not an array"))?;
        for (k, sp) in spans.iter().enumerate() {
            pairs.push(read_span(sp, &format!("{ctx}, spans[{k}]"), frame_count)?);
        }
    }
    let frames = match doc.get("frames").and_then(Value::as_array) {
        Some(f) => f.as_slice(),
        None if spans.is_some() => &[],
        None => return Err(Error::invalid(ctx, "missing frames")),
    };
    for (k, fr) in frames.iter().enumerate() {
        let c = format!("{ctx}, frames[{k}]");
        let f = fr.get("frame").and_then(Value::as_u64).unwrap_or(k as u64) as usize;
        if f >= frame_count {
            return Err(Error::invalid(
                c,
                format!("frame {f} out of range of {frame_count}"),
            ));
        }
        for ct in fr
            .get("contacts")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let a = ct.get("region_a").and_then(Value::as_str).unwrap_or("");
            let b = ct.get("region_b").and_then(Value::as_str).unwrap_or("");
            let label = format!("{a}–{b}");
            let label_rev = format!("{b}–{a}");
            let idx = match pairs
                .iter()
                .position(|p| p.label == label || p.label == label_rev)
            {
                Some(i) => i,
                None => {
                    pairs.push(new_pair(a, b, &c)?);
                    pairs.len() - 1
                }
            };
            let p = &mut pairs[idx];
            let (la, lb) = (
                ct.get("a").and_then(location),
                ct.get("b").and_then(location),
            );
            let reversed = p.label == label_rev && label != label_rev;
            p.active[f] = true;
            if reversed {
                p.location_a[f] = lb;
                p.location_b[f] = la;
            } else {
                p.location_a[f] = la;
                p.location_b[f] = lb;
            }
        }
    }
    Ok(ContactTruth {
        kind,
        frame_count,
        pairs,
        source: if spans.is_some() {
            TruthSource::HandMade
        } else {
            TruthSource::Document
        },
    })
}

/// One side of a span: a region name or a non-empty array of them.
fn span_regions(v: Option<&Value>, ctx: &str) -> Result<Vec<u16>> {
    let names: Vec<&str> = match v {
        Some(Value::String(s)) => vec![s.as_str()],
        Some(Value::Array(a)) if !a.is_empty() => a
            .iter()
            .map(|x| {
                x.as_str()
                    .ok_or_else(|| Error::invalid(ctx.to_string(), "not a region name"))
            })
            .collect::<Result<_>>()?,
        Some(_) => {
            return Err(Error::invalid(
                ctx.to_string(),
                "a region name or a non-empty array of region names",
            ))
        }
        None => return Err(Error::invalid(ctx.to_string(), "missing")),
    };
    names.iter().map(|n| region_code(n, ctx)).collect()
}

/// One span of a hand-made document (see [`read_contacts`]).
fn read_span(sp: &Value, ctx: &str, frame_count: usize) -> Result<TruthPair> {
    const KEYS: [&str; 6] = ["a", "b", "first", "last", "tolerance_m", "note"];
    let obj = sp
        .as_object()
        .ok_or_else(|| Error::invalid(ctx.to_string(), "not an object"))?;
    if let Some(k) = obj.keys().find(|k| !KEYS.contains(&k.as_str())) {
        return Err(Error::invalid(
            format!("{ctx}.{k}"),
            format!("unknown field (known: {})", KEYS.join(", ")),
        ));
    }
    let a = span_regions(sp.get("a"), &format!("{ctx}.a"))?;
    let b = match sp.get("b") {
        Some(Value::String(s)) if s == "floor" => PairSide::Floor,
        v => PairSide::Regions(span_regions(v, &format!("{ctx}.b"))?),
    };
    let frame = |key: &str| -> Result<usize> {
        let f =
            sp.get(key).and_then(Value::as_u64).ok_or_else(|| {
                Error::invalid(format!("{ctx}.{key}"), "missing or not a frame index")
            })? as usize;
        if f >= frame_count {
            return Err(Error::invalid(
                format!("{ctx}.{key}"),
                format!("frame {f} out of range of {frame_count}"),
            ));
        }
        Ok(f)
    };
    let (first, last) = (frame("first")?, frame("last")?);
    if last < first {
        return Err(Error::invalid(
            format!("{ctx}.last"),
            format!("{last} is before first ({first})"),
        ));
    }
    let tol = sp
        .get("tolerance_m")
        .and_then(Value::as_f64)
        .filter(|t| t.is_finite() && *t > 0.0)
        .ok_or_else(|| {
            Error::invalid(
                format!("{ctx}.tolerance_m"),
                "missing or not a distance > 0 (metres)",
            )
        })? as f32;
    let name = |rs: &[u16]| {
        rs.iter()
            .filter_map(|&r| Region::from_code(r).map(Region::name))
            .collect::<Vec<_>>()
            .join("|")
    };
    let bname = match &b {
        PairSide::Floor => "floor".to_string(),
        PairSide::Regions(r) => name(r),
    };
    Ok(TruthPair {
        label: format!("{}–{bname}", name(&a)),
        a,
        b,
        active: (0..frame_count)
            .map(|f| (first..=last).contains(&f))
            .collect(),
        location_a: vec![None; frame_count],
        location_b: vec![None; frame_count],
        tolerance_m: Some(tol),
    })
}

/// Whether target `j` of an encoded frame is within `threshold_m` of
/// element `i` (only pairs the encoder measured: eligible and present).
pub fn coarse_near(ego: &EgoFrame, j: usize, i: usize, threshold_m: f32) -> bool {
    let k = EgoFrame::at(j, i);
    ego.has_target(j) && ego.raw_weight[k] > 0.0 && ego.distance[k] <= threshold_m
}

/// Whether target `j` is within `threshold_m` of the floor.
pub fn coarse_floor(ego: &EgoFrame, j: usize, threshold_m: f32) -> bool {
    ego.has_target(j) && ego.floor_height[j] <= threshold_m
}

/// Contact detection on a calibrated coarse surface, for takes without a
/// contacts document: per frame (`egos[f]`, the performer's encoded
/// frames), every target within `threshold_m` (the issue's 1 cm) of an
/// element it may touch (the encoder's own-chain rule) or of the floor. A
/// pair is (the target's region, the element's regions or the floor, see
/// [`super::regions`]), one per (target region, element): the three palm
/// points of a hand on one trunk triangle are one pair.
pub fn detect_coarse(egos: &[EgoFrame], threshold_m: f32) -> ContactTruth {
    let n = egos.len();
    // Key: (target region code, element id or ELEMENT_COUNT for the floor).
    let mut keys: Vec<(u16, usize)> = Vec::new();
    let mut pairs: Vec<TruthPair> = Vec::new();
    for (f, ego) in egos.iter().enumerate() {
        for j in 0..TARGET_COUNT {
            let Some(tr) = target_region(j) else { continue };
            let hits = (0..ELEMENT_COUNT)
                .filter(|&i| coarse_near(ego, j, i, threshold_m))
                .chain(coarse_floor(ego, j, threshold_m).then_some(ELEMENT_COUNT));
            for i in hits {
                let key = (tr.code(), i);
                let idx = match keys.iter().position(|k| *k == key) {
                    Some(x) => x,
                    None => {
                        keys.push(key);
                        let (b, bname) = if i == ELEMENT_COUNT {
                            (PairSide::Floor, "floor".to_string())
                        } else {
                            let rs = element_regions(i);
                            (
                                PairSide::Regions(rs.iter().map(|r| r.code()).collect()),
                                crate::egocentric::layout::ELEMENTS[i].name.to_string(),
                            )
                        };
                        pairs.push(TruthPair {
                            label: format!("{}–{bname}", tr.name()),
                            a: vec![tr.code()],
                            b,
                            active: vec![false; n],
                            location_a: vec![None; n],
                            location_b: vec![None; n],
                            tolerance_m: None,
                        });
                        pairs.len() - 1
                    }
                };
                pairs[idx].active[f] = true;
            }
        }
    }
    ContactTruth {
        kind: "unknown".into(),
        frame_count: n,
        pairs,
        source: TruthSource::Coarse,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"{"format":"selftouch-contacts","version":1,"kind":"semantic",
      "frame_count":3,"pairs":[{"a":"index_distal_r","b":"lips"}],
      "frames":[{"frame":0,"contacts":[]},
        {"frame":1,"contacts":[{"region_a":"index_distal_r","region_b":"lips",
          "a":{"bone":"rightIndexDistal","fraction_along":0.5,"angle_rad":3.0,"radial_m":0.007},
          "b":{"bone":"head","fraction_along":0.06,"angle_rad":0.0,"radial_m":0.09}}]},
        {"frame":2,"contacts":[{"region_a":"lips","region_b":"index_distal_r","a":null,"b":null},
                               {"region_a":"sole_l","region_b":"floor","a":null,"b":null}]}]}"#;

    #[test]
    fn reads_pairs_frames_and_locations() {
        let t = read_contacts(DOC, 3).unwrap();
        assert_eq!(t.kind, "semantic");
        assert_eq!(t.pairs.len(), 2, "the floor pair is added when first seen");
        let p = &t.pairs[0];
        assert_eq!(p.active, vec![false, true, true]);
        assert_eq!(p.a, vec![Region::IndexDistalR.code()]);
        assert_eq!(p.b, PairSide::Regions(vec![Region::Lips.code()]));
        let la = p.location_a[1].unwrap();
        assert_eq!(la.bone, HumanBone::RightIndexDistal);
        assert_eq!(la.fraction_along, 0.5);
        assert_eq!(p.location_b[1].unwrap().bone, HumanBone::Head);
        assert_eq!(t.pairs[1].b, PairSide::Floor);
        assert_eq!(t.contact_frames(), 2);
    }

    const SPANS: &str = r#"{"format":"selftouch-contacts","version":1,"kind":"self_contact",
      "frame_count":10,"spans":[
        {"a":["palm_l","back_of_hand_l"],"b":"knee_l","first":2,"last":5,"tolerance_m":0.04,"note":"x"},
        {"a":"sole_r","b":"floor","first":0,"last":9,"tolerance_m":0.02}]}"#;

    #[test]
    fn reads_hand_made_spans() {
        let t = read_contacts(SPANS, 10).unwrap();
        assert_eq!(t.source, TruthSource::HandMade);
        let p = &t.pairs[0];
        assert_eq!(p.a, vec![Region::PalmL.code(), Region::BackOfHandL.code()]);
        assert_eq!(p.b, PairSide::Regions(vec![Region::KneeL.code()]));
        let on: Vec<usize> = (0..10).filter(|&f| p.active[f]).collect();
        assert_eq!(on, vec![2, 3, 4, 5], "first and last are inclusive");
        assert_eq!(p.tolerance_m, Some(0.04));
        assert_eq!(t.pairs[1].b, PairSide::Floor);
        assert_eq!(t.contact_frames(), 10);
    }

    /// Each broken span names its field.
    #[test]
    fn bad_spans_name_their_field() {
        for (from, to, field) in [
            (
                "\"tolerance_m\":0.04",
                "\"tolerance\":0.04",
                "spans[0].tolerance",
            ),
            (
                "\"tolerance_m\":0.04",
                "\"tolerance_m\":-1",
                "spans[0].tolerance_m",
            ),
            ("\"last\":5", "\"last\":1", "spans[0].last"),
            ("\"last\":9", "\"last\":10", "spans[1].last"),
            ("\"knee_l\"", "\"kne_l\"", "spans[0].b"),
            ("[\"palm_l\",\"back_of_hand_l\"]", "[]", "spans[0].a"),
            ("\"first\":2,", "", "spans[0].first"),
        ] {
            let doc = SPANS.replacen(from, to, 1);
            assert_ne!(doc, SPANS, "{from}");
            let e = read_contacts(&doc, 10).unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        let e = read_contacts(&SPANS.replace("\"frame_count\":10,", ""), 10).unwrap_err();
        assert!(e.to_string().contains("frame_count"), "{e}");
    }

    #[test]
    fn rejects_bad_documents_clearly() {
        let e = read_contacts(&DOC.replace("\"version\":1", "\"version\":2"), 3).unwrap_err();
        assert!(e.to_string().contains("version 2"), "{e}");
        assert!(read_contacts(DOC, 4)
            .unwrap_err()
            .to_string()
            .contains("frame_count"));
        assert!(read_contacts(&DOC.replace("\"lips\"}]", "\"lipz\"}]"), 3).is_err());
        assert!(read_contacts("[", 3).is_err());
        assert!(read_contacts(&DOC.replace("selftouch-contacts", "x"), 3).is_err());
    }
}
