//! The BVH reader and writer on the real files of `../shared/data/takes`
//! (counts and rates from its MANIFEST.md and the files' own headers).

use selftouch::io::bvh::{self, BvhOptions, BvhUnits, CMU_METRES_PER_UNIT};
use selftouch::Take;

/// (file, frames, frames per second, joints excluding End Sites, expected units)
const FILES: &[(&str, usize, f32, usize, BvhUnits)] = &[
    (
        "bvhpython_test_freebvh.bvh",
        69,
        30.0,
        55,
        BvhUnits::Centimetres,
    ),
    (
        "bvhpython_test_mocapbank.bvh",
        455,
        30.0,
        19,
        BvhUnits::Centimetres,
    ),
    (
        "dme_cmu_example.bvh",
        278,
        120.0,
        31,
        BvhUnits::Scale(CMU_METRES_PER_UNIT),
    ),
    (
        "dme_cmu_rest.bvh",
        1,
        24.0,
        31,
        BvhUnits::Scale(CMU_METRES_PER_UNIT),
    ),
    (
        "dme_xia_angry_13_000.bvh",
        140,
        120.0,
        31,
        BvhUnits::Scale(CMU_METRES_PER_UNIT),
    ),
    (
        "dme_xia_neutral_01_000.bvh",
        327,
        120.0,
        31,
        BvhUnits::Scale(CMU_METRES_PER_UNIT),
    ),
    ("opencollar_kneel.bvh", 89, 10.0, 19, BvhUnits::Inches),
    (
        "opencollar_oc_stand_boy03.bvh",
        100,
        30.0,
        19,
        BvhUnits::Inches,
    ),
    ("opencollar_tower.bvh", 71, 24.0, 69, BvhUnits::Inches),
];

fn takes_dir() -> Option<std::path::PathBuf> {
    match selftouch::shared_data_dir() {
        Some(d) => Some(d.join("takes")),
        None => {
            eprintln!("skipping: ../shared/data is absent");
            None
        }
    }
}

fn read(dir: &std::path::Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// Standing height of the rest pose, metres: the vertical (Y) extent of all
/// joint positions, End Sites included (head tip to toe tip).
fn rest_height_m(t: &Take) -> f32 {
    let p = t.skeleton.rest_positions();
    let (lo, hi) = p
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.y), hi.max(v.y))
        });
    hi - lo
}

fn is_end_site(t: &Take, i: usize) -> bool {
    t.skeleton.parents[i]
        .is_some_and(|p| t.skeleton.names[i] == format!("{}_end", t.skeleton.names[p]))
        && t.skeleton.children(i).is_empty()
}

#[test]
fn every_real_bvh_loads_with_manifest_counts_rates_and_a_human_height() {
    let Some(dir) = takes_dir() else { return };
    for &(file, frames, fps, joints, units) in FILES {
        let bytes = read(&dir, file);
        let t = bvh::parse_bytes(
            &bytes,
            &BvhOptions {
                name: file.into(),
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{file}: {e}"));
        let (_, d) =
            bvh::parse_with_units(std::str::from_utf8(&bytes).unwrap(), &BvhOptions::default())
                .unwrap();
        assert_eq!(t.frames.len(), frames, "{file}");
        assert!(
            (t.frame_rate() - fps).abs() < 0.01,
            "{file}: {} fps",
            t.frame_rate()
        );
        let real_joints = (0..t.skeleton.len())
            .filter(|&i| !is_end_site(&t, i))
            .count();
        assert_eq!(real_joints, joints, "{file}");
        assert_eq!(d.units, units, "{file}: {}", d.describe());
        assert_eq!(t.warnings[0].context, "BVH units");
        let h = rest_height_m(&t);
        assert!((1.2..=2.2).contains(&h), "{file}: rest height {h} m");
        assert!((h - d.rest_height_m()).abs() < 1e-3, "{file}");
        // End Sites never rotate.
        for f in &t.frames {
            for i in (0..t.skeleton.len()).filter(|&i| is_end_site(&t, i)) {
                assert_eq!(f.local_rotations[i], glam::Quat::IDENTITY);
            }
        }
        assert!(t
            .frames
            .iter()
            .all(|f| f.is_finite() && f.local_rotations.len() == t.skeleton.len()));
    }
}

#[test]
fn opencollar_quirks_junk_lines_tpose_frame0_and_mixed_rotation_orders() {
    let Some(dir) = takes_dir() else { return };
    let text = String::from_utf8(read(&dir, "opencollar_oc_stand_boy03.bvh")).unwrap();
    let t = bvh::parse(&text, &BvhOptions::default()).unwrap();
    let w = t
        .warnings
        .iter()
        .find(|w| w.message.contains("after the last declared frame"))
        .expect("junk-line warning");
    assert!(w.message.starts_with("24 non-empty line(s)"), "{w}");
    // Frame 0 is the Second Life reference T-pose.
    assert!(bvh::frame0_looks_like_tpose(&t));
    let dropped = bvh::parse(
        &text,
        &BvhOptions {
            drop_tpose_frame0: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(dropped.frames.len(), 99);
    assert_eq!(dropped.frames[0], t.frames[1]);
    // Mocap files do not start with a T-pose frame.
    let cmu = bvh::parse_bytes(&read(&dir, "dme_cmu_example.bvh"), &BvhOptions::default()).unwrap();
    assert!(!bvh::frame0_looks_like_tpose(&cmu));

    // kneel.bvh: the root is "Xrotation Zrotation Yrotation", lShldr "Zrotation
    // Yrotation Xrotation". Check the first data frame against the matrices
    // built by hand from the file's own numbers in each joint's order.
    let text = String::from_utf8(read(&dir, "opencollar_kneel.bvh")).unwrap();
    let t = bvh::parse(&text, &BvhOptions::default()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let motion = lines.iter().position(|l| l.trim() == "MOTION").unwrap();
    let v: Vec<f32> = lines[motion + 3]
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    let r = |axis: char, deg: f32| match axis {
        'X' => glam::Quat::from_rotation_x(deg.to_radians()),
        'Y' => glam::Quat::from_rotation_y(deg.to_radians()),
        _ => glam::Quat::from_rotation_z(deg.to_radians()),
    };
    let root_want = r('X', v[3]) * r('Z', v[4]) * r('Y', v[5]);
    assert!(t.frames[0].local_rotations[0].dot(root_want).abs() > 1.0 - 1e-6);
    assert!((t.frames[0].root_translation.y - v[1] * 0.0254).abs() < 1e-6);
    let sh = t.skeleton.find("lShldr").unwrap();
    // Columns: 6 root values, then 3 per joint in file order; End Sites have none.
    let col = 6 + 3 * (1..sh).filter(|&i| !is_end_site(&t, i)).count();
    let sh_want = r('Z', v[col]) * r('Y', v[col + 1]) * r('X', v[col + 2]);
    assert!(t.frames[0].local_rotations[sh].dot(sh_want).abs() > 1.0 - 1e-6);
}

#[test]
fn truncated_real_file_is_an_error_naming_a_line() {
    // kneel.bvh has no junk after its frames, so every proper prefix cut at a
    // line end is truncated: in the hierarchy, the MOTION header or the frames.
    let Some(dir) = takes_dir() else { return };
    let text = String::from_utf8(read(&dir, "opencollar_kneel.bvh")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let motion = lines.iter().position(|l| l.trim() == "MOTION").unwrap();
    let cuts = (0..motion + 4).chain((motion + 4..lines.len()).step_by(7));
    for cut in cuts {
        let prefix = lines[..cut].join("\n");
        let e =
            bvh::parse(&prefix, &BvhOptions::default()).expect_err(&format!("cut at line {cut}"));
        assert!(e.context.starts_with("BVH line "), "cut {cut}: {e}");
    }
    // A frame line cut in the middle of its values names that line.
    let cut = lines[..motion + 10].join("\n") + "\n" + &lines[motion + 10][..20];
    let e = bvh::parse(&cut, &BvhOptions::default()).unwrap_err();
    assert_eq!(e.context, format!("BVH line {}", motion + 11), "{e}");
    assert!(e.message.contains("too few"), "{e}");
}

#[test]
fn every_real_take_round_trips_through_write() {
    let Some(dir) = takes_dir() else { return };
    for &(file, ..) in FILES {
        let t = bvh::parse_bytes(&read(&dir, file), &BvhOptions::default()).unwrap();
        let back = bvh::parse(
            &bvh::write(&t),
            &BvhOptions {
                units: BvhUnits::Metres,
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(back.skeleton.names, t.skeleton.names, "{file}");
        assert_eq!(back.skeleton.parents, t.skeleton.parents, "{file}");
        assert_eq!(back.frames.len(), t.frames.len(), "{file}");
        assert!((back.frame_time_s - t.frame_time_s).abs() < 1e-9, "{file}");
        for (a, b) in t.skeleton.rest_local.iter().zip(&back.skeleton.rest_local) {
            assert!(a.translation.abs_diff_eq(b.translation, 1e-5), "{file}");
        }
        for (fa, fb) in t.frames.iter().zip(&back.frames) {
            assert!(
                fa.root_translation.abs_diff_eq(fb.root_translation, 1e-5),
                "{file}"
            );
            for (qa, qb) in fa.local_rotations.iter().zip(&fb.local_rotations) {
                let d = (*qa - *qb).length().min((*qa + *qb).length());
                assert!(d < 1e-5, "{file}: {qa} vs {qb}");
            }
        }
    }
}

/// xorshift64*: a small deterministic PRNG for the mutations.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// The file cut to its hierarchy, its MOTION header and its first `keep`
/// frame lines (`Frames:` adjusted), plus its last 3 lines (junk lines, if
/// any): the mutations then hit the hierarchy and header as often as the data.
fn shortened(text: &str, keep: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let m = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("MOTION"))
        .unwrap();
    let mut out: Vec<String> = lines[..=m].iter().map(|s| s.to_string()).collect();
    let frames: usize = lines[m + 1]
        .split_whitespace()
        .last()
        .unwrap()
        .parse()
        .unwrap();
    let keep = keep.min(frames);
    out.push(format!("Frames: {keep}"));
    out.push(lines[m + 2].to_string());
    out.extend(lines[m + 3..m + 3 + keep].iter().map(|s| s.to_string()));
    if lines.len() > m + 3 + frames {
        out.extend(lines[lines.len() - 3..].iter().map(|s| s.to_string()));
    }
    out.join("\n") + "\n"
}

fn mutate(rng: &mut Rng, base: &[u8]) -> Vec<u8> {
    let mut b = base.to_vec();
    const TOKENS: &[&[u8]] = &[
        b"nan",
        b"1e39",
        b"-",
        b"{",
        b"}",
        b"",
        b"JOINT x",
        b"End Site",
        b"99999999999999999999",
        b"0.0.0",
        b"\0",
        b"\xff",
        b"MOTION",
        b"CHANNELS 3",
    ];
    for _ in 0..1 + rng.below(3) {
        let line_starts: Vec<usize> = std::iter::once(0)
            .chain(
                b.iter()
                    .enumerate()
                    .filter(|(_, &c)| c == b'\n')
                    .map(|(i, _)| i + 1),
            )
            .collect();
        let line = |rng: &mut Rng, b: &[u8]| {
            let i = rng.below(line_starts.len());
            let s = line_starts[i].min(b.len());
            let e = line_starts.get(i + 1).copied().unwrap_or(b.len()).max(s);
            (s, e)
        };
        match rng.below(6) {
            0 => {
                let p = rng.below(b.len());
                if p < b.len() {
                    b[p] = rng.next() as u8;
                }
            }
            1 => b.truncate(rng.below(b.len() + 1)),
            2 => {
                let (s, e) = line(rng, &b);
                b.drain(s..e);
            }
            3 => {
                let (s, e) = line(rng, &b);
                let dup = b[s..e].to_vec();
                b.splice(s..s, dup);
            }
            4 => {
                let p = rng.below(b.len() + 1);
                let t = TOKENS[rng.below(TOKENS.len())];
                b.splice(p..p, t.iter().copied());
            }
            _ => {
                // Replace one whitespace-separated token.
                let p = rng.below(b.len());
                let s = b[..p]
                    .iter()
                    .rposition(|c| c.is_ascii_whitespace())
                    .map_or(0, |i| i + 1);
                let e = b[p..]
                    .iter()
                    .position(|c| c.is_ascii_whitespace())
                    .map_or(b.len(), |i| p + i);
                let t = TOKENS[rng.below(TOKENS.len())];
                b.splice(s..e.max(s), t.iter().copied());
            }
        }
    }
    b
}

fn check(file: &str, n: usize, bytes: &[u8], ok: &mut usize) {
    match bvh::parse_bytes(bytes, &BvhOptions::default()) {
        Ok(t) => {
            *ok += 1;
            assert!(t.frame_time_s > 0.0, "{file} mutant {n}");
            assert!(
                t.frames
                    .iter()
                    .all(|f| f.is_finite() && f.local_rotations.len() == t.skeleton.len()),
                "{file} mutant {n}"
            );
            assert!(
                t.skeleton.rest_local.iter().all(|r| r.is_finite()),
                "{file} mutant {n}"
            );
        }
        Err(e) => assert!(e.context.starts_with("BVH line "), "{file} mutant {n}: {e}"),
    }
}

#[test]
fn mutated_real_files_never_panic() {
    let Some(dir) = takes_dir() else { return };
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut ok, mut total) = (0, 0);
    for &(file, ..) in FILES {
        let full = read(&dir, file);
        let base = shortened(std::str::from_utf8(&full).unwrap(), 8);
        assert!(
            bvh::parse(&base, &BvhOptions::default()).is_ok(),
            "{file}: shortened base must parse"
        );
        for n in 0..300 {
            check(file, n, &mutate(&mut rng, base.as_bytes()), &mut ok);
            total += 1;
        }
        for n in 0..5 {
            check(file, 1000 + n, &mutate(&mut rng, &full), &mut ok);
            total += 1;
        }
    }
    // Both outcomes occur: the mutations are neither all harmless nor all fatal.
    assert!(ok > 0 && ok < total, "{ok} of {total} mutants parsed");
    eprintln!("{ok} of {total} mutants parsed");
}
