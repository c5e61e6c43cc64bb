//! VMC: recorded OSC fixtures (checked against `rosc`, an independent OSC
//! implementation), decoding to closed-form right-handed poses, robustness
//! under mutation, avatar pose → VMC → performer frame round trip, and (with
//! feature `server`) a loopback UDP sender → receiver.
//!
//! The fixtures in `tests/fixtures/vmc/` are datagram streams: each
//! datagram is a u32 big-endian length then its bytes. They were written by
//! `rosc` from the content described in [`fixture_stream`] (run
//! `cargo test --test vmc -- --ignored write_fixtures` to rewrite them), so
//! they do not come from the codec under test.

use std::f32::consts::FRAC_PI_4;
use std::path::PathBuf;

use glam::{Affine3A, Quat, Vec3};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
use selftouch::generate::morphology::Morphology;
use selftouch::generate::skeleton::BodyLayout;
use selftouch::skeleton::{map_humanoid, HumanBone, HumanoidMap, Pose, Skeleton};
use selftouch::vmc::osc::{decode_messages, OscArg, OscWriter};
use selftouch::vmc::{VmcAssembler, VmcFrame, VmcPerformer, VmcPoseEncoder};

fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/vmc")
        .join(name)
}

fn bone_msg(name: &str, p: [f32; 3], q: [f32; 4]) -> OscPacket {
    let mut args = vec![OscType::String(name.into())];
    args.extend(p.iter().chain(q.iter()).map(|&v| OscType::Float(v)));
    OscPacket::Message(OscMessage {
        addr: "/VMC/Ext/Bone/Pos".into(),
        args,
    })
}

fn msg(addr: &str, args: Vec<OscType>) -> OscPacket {
    OscPacket::Message(OscMessage {
        addr: addr.into(),
        args,
    })
}

const S45: f32 = 0.707_106_77; // sin 45° = cos 45°

/// The recorded stream, as `rosc` packets (one per datagram), in the shape
/// VirtualMotionCapture sends (spec: protocol.vmc.info, Marionette side).
/// All values in Unity coordinates:
/// 1. a bundle: root at (0.1, 0, 0.2); hips 0.95 m above it; LeftUpperArm
///    rotated +90° about Unity Z (arm down); Head +90° about Unity Y (turned
///    to its right); LeftThumbProximal (VRM leftThumbMetacarpal) +90° about
///    Unity X; T = 12.5 s; OK 1.
/// 2. a blend shape message (ignored by the reader).
/// 3. a bone message naming a bone that does not exist ("LeftWing").
/// 4. a Head message with a NaN (kept: the previous Head value).
/// 5. a v2.1 root with scale and offset, then 6. OK 1 3 0 1 alone.
fn fixture_stream() -> Vec<OscPacket> {
    let frame = OscPacket::Bundle(OscBundle {
        timetag: OscTime::from((0, 1)),
        content: vec![
            msg(
                "/VMC/Ext/Root/Pos",
                ["root".into()]
                    .into_iter()
                    .map(OscType::String)
                    .chain([0.1, 0.0, 0.2, 0.0, 0.0, 0.0, 1.0].map(OscType::Float))
                    .collect(),
            ),
            bone_msg("Hips", [0.0, 0.95, 0.0], [0.0, 0.0, 0.0, 1.0]),
            bone_msg("LeftUpperArm", [-0.05, 0.0, 0.0], [0.0, 0.0, S45, S45]),
            bone_msg("Head", [0.0, 0.1, 0.0], [0.0, S45, 0.0, S45]),
            bone_msg(
                "LeftThumbProximal",
                [-0.02, 0.0, 0.03],
                [S45, 0.0, 0.0, S45],
            ),
            msg("/VMC/Ext/T", vec![OscType::Float(12.5)]),
            msg("/VMC/Ext/OK", vec![OscType::Int(1)]),
        ],
    });
    let mut nan_head = bone_msg("Head", [0.0, 0.1, 0.0], [0.0, 0.0, 0.0, 1.0]);
    if let OscPacket::Message(m) = &mut nan_head {
        m.args[4] = OscType::Float(f32::NAN);
    }
    vec![
        frame,
        msg(
            "/VMC/Ext/Blend/Val",
            vec![OscType::String("A".into()), OscType::Float(0.5)],
        ),
        bone_msg("LeftWing", [0.0; 3], [0.0, 0.0, 0.0, 1.0]),
        nan_head,
        msg(
            "/VMC/Ext/Root/Pos",
            std::iter::once(OscType::String("root".into()))
                .chain(
                    [
                        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 2.0, 0.0, 0.0, 0.0,
                    ]
                    .map(OscType::Float),
                )
                .collect(),
        ),
        msg(
            "/VMC/Ext/OK",
            vec![
                OscType::Int(1),
                OscType::Int(3),
                OscType::Int(0),
                OscType::Int(1),
            ],
        ),
    ]
}

fn encode_stream(packets: &[OscPacket]) -> Vec<u8> {
    let mut out = Vec::new();
    for p in packets {
        let bytes = rosc::encoder::encode(p).unwrap();
        out.extend_from_slice(&(bytes.len() as u32).to_be_bytes());
        out.extend_from_slice(&bytes);
    }
    out
}

fn split_stream(bytes: &[u8]) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 4 <= bytes.len() {
        let n = u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
        out.push(&bytes[i + 4..i + 4 + n]);
        i += 4 + n;
    }
    assert_eq!(i, bytes.len(), "fixture framing");
    out
}

#[test]
#[ignore = "rewrites the fixtures; run by hand"]
fn write_fixtures() {
    std::fs::create_dir_all(fixture_path("")).unwrap();
    std::fs::write(fixture_path("stream.bin"), encode_stream(&fixture_stream())).unwrap();
}

fn read_fixture() -> Vec<u8> {
    std::fs::read(fixture_path("stream.bin")).expect("tests/fixtures/vmc/stream.bin")
}

fn performer_skeleton(preset: &str) -> (Skeleton, HumanoidMap) {
    let (sk, hints) = BodyLayout::new(&Morphology::preset(preset).unwrap()).skeleton();
    let map = map_humanoid(&sk, &hints, None).unwrap();
    (sk, map)
}

fn same_rotation(a: Quat, b: Quat, tol: f32) -> bool {
    a.dot(b).abs() > 1.0 - tol
}

#[test]
fn fixture_is_what_rosc_encodes_and_our_codec_agrees() {
    let bytes = read_fixture();
    // The stored bytes are rosc's encoding of the described stream (NaN
    // compared bitwise, so re-encode and compare bytes).
    assert_eq!(bytes, encode_stream(&fixture_stream()));
    let datagrams = split_stream(&bytes);
    assert_eq!(datagrams.len(), 6);
    // Our decoder reads what rosc decodes; our writer re-encodes the bundle
    // byte for byte (same padding and element sizes).
    let msgs = decode_messages(datagrams[0]).unwrap();
    assert_eq!(msgs.len(), 7);
    assert_eq!(msgs[2].address, "/VMC/Ext/Bone/Pos");
    assert_eq!(msgs[2].args[0], OscArg::Str("LeftUpperArm"));
    let (_, OscPacket::Bundle(b)) = rosc::decoder::decode_udp(datagrams[0]).unwrap() else {
        panic!("bundle")
    };
    assert_eq!(b.content.len(), msgs.len());
    let mut w = OscWriter::new();
    w.begin_bundle(1);
    for m in &msgs {
        w.message(m.address, &m.args);
    }
    w.end_bundle();
    assert_eq!(w.bytes(), datagrams[0]);
    // And rosc reads what our writer writes for every argument kind VMC and
    // OSC 1.0 use.
    let mut w = OscWriter::new();
    w.message(
        "/t",
        &[
            OscArg::Int(-3),
            OscArg::Float(1.5),
            OscArg::Str("hello"),
            OscArg::Blob(&[9, 8, 7, 6, 5]),
            OscArg::Double(-2.25),
            OscArg::Long(1 << 40),
            OscArg::Bool(true),
            OscArg::Nil,
        ],
    );
    let (_, OscPacket::Message(m)) = rosc::decoder::decode_udp(w.bytes()).unwrap() else {
        panic!("message")
    };
    assert_eq!(
        m.args,
        vec![
            OscType::Int(-3),
            OscType::Float(1.5),
            OscType::String("hello".into()),
            OscType::Blob(vec![9, 8, 7, 6, 5]),
            OscType::Double(-2.25),
            OscType::Long(1 << 40),
            OscType::Bool(true),
            OscType::Nil,
        ]
    );
}

#[test]
fn fixture_decodes_to_closed_form_right_handed_values() {
    let bytes = read_fixture();
    let mut asm = VmcAssembler::new();
    let mut frames: Vec<VmcFrame> = Vec::new();
    for d in split_stream(&bytes) {
        asm.push_packet(d, |f| frames.push(f.clone())).unwrap();
    }
    // Frames end at each OK: datagram 1 and datagram 6.
    assert_eq!(frames.len(), 2);
    let f = &frames[0];
    assert_eq!(f.time_s, Some(12.5));
    assert!(f.status.unwrap().loaded);
    // Unity (0.1, 0, 0.2) → (−0.1, 0, 0.2).
    assert_eq!(f.root.unwrap().position_m, Vec3::new(-0.1, 0.0, 0.2));
    let bone = |f: &VmcFrame, b: HumanBone| f.bones[b.index()].unwrap();
    // +90° about Unity Z → −90° about +Z here (see vmc::bones).
    assert!(same_rotation(
        bone(f, HumanBone::LeftUpperArm).rotation,
        Quat::from_rotation_z(-std::f32::consts::FRAC_PI_2),
        1e-6
    ));
    assert_eq!(
        bone(f, HumanBone::LeftUpperArm).position_m,
        Vec3::new(0.05, 0.0, 0.0)
    );
    assert!(same_rotation(
        bone(f, HumanBone::Head).rotation,
        Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2),
        1e-6
    ));
    // Unity's thumb proximal is VRM 1.0's thumb metacarpal; +90° about X
    // stays +90° about X (x is kept, y and z flip).
    assert!(same_rotation(
        bone(f, HumanBone::LeftThumbMetacarpal).rotation,
        Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        1e-6
    ));
    assert!(f.bones[HumanBone::RightHand.index()].is_none());
    // Second frame: the NaN Head kept its previous value, the v2.1 root
    // carried a scale of 2, the OK its tracking status.
    let g = &frames[1];
    assert_eq!(bone(g, HumanBone::Head), bone(f, HumanBone::Head));
    assert_eq!(g.root.unwrap().scale, Vec3::splat(2.0));
    assert_eq!(g.status.unwrap().calibration_state, Some(3));
    assert_eq!(g.status.unwrap().tracking_ok, Some(true));
    assert_eq!(g.sequence, 1);
    let st = asm.stats();
    assert_eq!((st.packets, st.bad_packets, st.frames), (6, 0, 2));
    assert_eq!((st.unknown_bones, st.bad_values, st.ignored), (1, 1, 1));
    let w = asm.take_warnings();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w[0].to_string().contains("'LeftWing'"), "{}", w[0]);
    assert!(
        w[1].to_string().contains("bone 'Head'") && w[1].to_string().contains("NaN"),
        "{}",
        w[1]
    );
}

#[test]
fn fixture_frame_poses_the_performer_as_the_closed_form_says() {
    let bytes = read_fixture();
    let mut asm = VmcAssembler::new();
    let mut first = None;
    asm.push_packet(split_stream(&bytes)[0], |f| first = Some(f.clone()))
        .unwrap();
    let vmc = first.unwrap();
    let (sk, map) = performer_skeleton("performer");
    let mut perf = VmcPerformer::new(sk.clone(), &map).unwrap();
    let frame = perf.frame(&vmc, 0.0);
    assert_eq!(frame.time_s, 12.5);
    assert!(frame.tracking.head && frame.tracking.hands[0] && !frame.tracking.hands[1]);
    assert!(frame.tracking.fingers[0] && !frame.tracking.fingers[1]);
    let mut world = vec![Affine3A::IDENTITY; sk.len()];
    sk.world_transforms(&frame.pose, &mut world);
    let p = |b: HumanBone| Vec3::from(world[map.joint(b).unwrap()].translation);
    let rest = sk.rest_positions();
    let r = |b: HumanBone| rest[map.joint(b).unwrap()];
    // Hips at root + offset = (−0.1, 0.95, 0.2).
    assert!(p(HumanBone::Hips).abs_diff_eq(Vec3::new(-0.1, 0.95, 0.2), 1e-5));
    // The left arm (along +X in the T-pose) hangs down: hand − shoulder
    // joint = Rz(−90°)·(rest offset) = (0, −L, 0) for L along X.
    let arm_rest = r(HumanBone::LeftHand) - r(HumanBone::LeftUpperArm);
    let arm_now = p(HumanBone::LeftHand) - p(HumanBone::LeftUpperArm);
    let expect = Quat::from_rotation_z(-std::f32::consts::FRAC_PI_2) * arm_rest;
    assert!(arm_now.abs_diff_eq(expect, 1e-4), "{arm_now} vs {expect}");
    assert!(arm_now.y < -0.4, "arm down: {arm_now}");
    // The right arm, not sent, keeps its rest direction.
    let right_rest = r(HumanBone::RightHand) - r(HumanBone::RightUpperArm);
    let right_now = p(HumanBone::RightHand) - p(HumanBone::RightUpperArm);
    assert!(right_now.abs_diff_eq(right_rest, 1e-4));
    // The head turned to its right: its forward (+Z) now points −X.
    let head = world[map.joint(HumanBone::Head).unwrap()];
    assert!(head
        .transform_vector3(Vec3::Z)
        .abs_diff_eq(Vec3::NEG_X, 1e-5));
}

/// A deterministic pseudo-random stream for the mutation test.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
}

#[test]
fn mutated_packets_never_panic_and_are_counted() {
    let bytes = read_fixture();
    let originals: Vec<Vec<u8>> = split_stream(&bytes).iter().map(|d| d.to_vec()).collect();
    let mut rng = Lcg(0x5e1f_70c4);
    let mut asm = VmcAssembler::new();
    let (sk, map) = performer_skeleton("performer");
    let mut perf = VmcPerformer::new(sk, &map).unwrap();
    let mut frames = 0u64;
    let mut errors = 0u64;
    let n = 20_000;
    for _ in 0..n {
        let mut d = originals[(rng.next() % originals.len() as u64) as usize].clone();
        match rng.next() % 5 {
            0 => {
                let k = (rng.next() as usize) % d.len();
                d[k] ^= 1 << (rng.next() % 8);
            }
            1 => d.truncate((rng.next() as usize) % d.len()),
            2 => {
                // A length or size field to an extreme value.
                let k = ((rng.next() as usize) % d.len()) & !3;
                let v = [0u32, 3, 0x7fff_ffff, 0xffff_ffff][(rng.next() % 4) as usize];
                if k + 4 <= d.len() {
                    d[k..k + 4].copy_from_slice(&v.to_be_bytes());
                }
            }
            3 => {
                // A float to NaN / infinity somewhere.
                let k = ((rng.next() as usize) % d.len()) & !3;
                let v = [f32::NAN, f32::INFINITY, 1e30][(rng.next() % 3) as usize];
                if k + 4 <= d.len() {
                    d[k..k + 4].copy_from_slice(&v.to_bits().to_be_bytes());
                }
            }
            _ => {
                for _ in 0..4 {
                    let k = (rng.next() as usize) % d.len();
                    d[k] = rng.next() as u8;
                }
            }
        }
        let mut got = None;
        if asm.push_packet(&d, |f| got = Some(f.clone())).is_err() {
            errors += 1;
        }
        if let Some(f) = got {
            frames += 1;
            // Whatever got through is finite and posable.
            let pf = perf.frame(&f, 0.0);
            assert!(pf.pose.is_finite());
        }
    }
    let st = asm.stats();
    assert_eq!(st.packets, n);
    assert_eq!(st.bad_packets, errors);
    assert_eq!(st.frames, frames);
    assert!(errors > n / 4, "most mutations break the packet: {errors}");
    assert!(frames > 100, "some survive and complete frames: {frames}");
    assert!(asm.take_warnings().len() <= selftouch::vmc::receive::MAX_WARNINGS);
    eprintln!("mutation test: {n} packets, {errors} rejected, {frames} frames, stats {st:?}");
}

/// A pose with every humanoid bone rotated by a known amount.
fn test_pose(sk: &Skeleton, seed: u64) -> Pose {
    let mut rng = Lcg(seed);
    let mut pose = Pose::rest(sk);
    for q in pose.local_rotations.iter_mut() {
        let a = |r: &mut Lcg| (r.next() % 1000) as f32 / 1000.0 - 0.5;
        *q = Quat::from_euler(glam::EulerRot::YXZ, a(&mut rng), a(&mut rng), a(&mut rng)) * *q;
    }
    pose.root_translation += Vec3::new(0.3, -0.05, -0.2);
    pose
}

fn world_positions(sk: &Skeleton, pose: &Pose) -> Vec<Vec3> {
    let mut w = vec![Affine3A::IDENTITY; sk.len()];
    let mut p = vec![Vec3::ZERO; sk.len()];
    sk.joint_positions(pose, &mut w, &mut p);
    p
}

#[test]
fn avatar_pose_to_vmc_to_performer_frame_round_trips() {
    let (sk, map) = performer_skeleton("performer");
    let mut enc = VmcPoseEncoder::new(&sk, &map).unwrap();
    let mut asm = VmcAssembler::new();
    let mut perf = VmcPerformer::new(sk.clone(), &map).unwrap();
    let mut worst = 0.0f32;
    for seed in 0..5u64 {
        let pose = test_pose(&sk, seed);
        let packets = enc.encode(&sk, &pose, seed as f64 * 0.02).to_vec();
        assert!(
            packets.len() >= 2,
            "55 bones do not fit one 1400-byte datagram"
        );
        assert!(packets.iter().all(|p| p.len() <= 1400));
        let mut got = None;
        for p in &packets {
            asm.push_packet(p, |f| got = Some(f.clone())).unwrap();
        }
        let frame = perf.frame(&got.expect("the last packet ends the frame"), -1.0);
        assert!((frame.time_s - seed as f64 * 0.02).abs() < 1e-6);
        let a = world_positions(&sk, &pose);
        let b = world_positions(&sk, &frame.pose);
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max(x.distance(*y));
        }
    }
    eprintln!("round trip: worst joint error {worst:.2e} m over 5 poses × 55 joints");
    // f32 on the wire: the only loss is rounding of unit quaternions
    // (~6e-8 each) through ~12 chained rotations on ~1 m arms.
    assert!(worst < 2e-5, "{worst}");
    assert!(asm.take_warnings().is_empty());
}

#[test]
fn vmc_frames_feed_the_performer_encoder_unrepaired() {
    // One performer-frame type: a VMC frame goes into the solver's encoder
    // like any other input and needs no repair.
    let setup = selftouch::build::preset("performer").unwrap().1.setup;
    let mut enc = VmcPoseEncoder::new(&setup.skeleton, &setup.map).unwrap();
    let mut asm = VmcAssembler::new();
    let mut got = None;
    let pose = test_pose(&setup.skeleton, 9);
    for p in enc.encode(&setup.skeleton, &pose, 1.0).to_vec() {
        asm.push_packet(&p, |f| got = Some(f.clone())).unwrap();
    }
    let mut perf = VmcPerformer::new(setup.skeleton.clone(), &setup.map).unwrap();
    let frame = perf.frame(&got.unwrap(), 0.0);
    let mut encoder = selftouch::solve::performer::PerformerEncoder::new(setup).unwrap();
    let state = encoder.encode(&frame);
    assert_eq!(state.repaired_values, 0);
    assert_eq!(state.time_s, 1.0);
}

#[test]
fn onto_another_rig_bone_directions_follow() {
    // Sent from the performer, received on the ogre (other proportions):
    // every bone's world direction is the same in both (the canonical
    // transfer's consequence, skeleton::rest).
    let (src, src_map) = performer_skeleton("performer");
    let (dst, dst_map) = performer_skeleton("ogre");
    let pose = test_pose(&src, 3);
    let mut enc = VmcPoseEncoder::new(&src, &src_map).unwrap();
    let mut asm = VmcAssembler::new();
    let mut got = None;
    for p in enc.encode(&src, &pose, 0.0).to_vec() {
        asm.push_packet(&p, |f| got = Some(f.clone())).unwrap();
    }
    let mut perf = VmcPerformer::new(dst.clone(), &dst_map).unwrap();
    let frame = perf.frame(&got.unwrap(), 0.0);
    let a = world_positions(&src, &pose);
    let b = world_positions(&dst, &frame.pose);
    for bone in [
        HumanBone::LeftLowerArm,
        HumanBone::RightLowerLeg,
        HumanBone::Head,
        HumanBone::LeftIndexDistal,
    ] {
        let parent = bone.parent().unwrap();
        let d = |p: &[Vec3], m: &HumanoidMap| {
            (p[m.joint(bone).unwrap()] - p[m.joint(parent).unwrap()]).normalize()
        };
        let (da, db) = (d(&a, &src_map), d(&b, &dst_map));
        assert!(da.angle_between(db) < 1e-3, "{bone}: {da} vs {db}");
    }
    let _ = FRAC_PI_4;
}

#[cfg(feature = "server")]
#[test]
fn loopback_udp_sender_to_receiver() {
    use selftouch::vmc::udp::{VmcReceiver, VmcSender};
    use std::time::Duration;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let (sk, map) = performer_skeleton("performer");
        let mut rx = VmcReceiver::bind("127.0.0.1:0".parse().unwrap())
            .await
            .unwrap();
        let tx = VmcSender::new(rx.local_addr().unwrap()).await.unwrap();
        let mut enc = VmcPoseEncoder::new(&sk, &map).unwrap();
        let mut perf = VmcPerformer::new(sk.clone(), &map).unwrap();
        // A malformed datagram first: skipped, remembered.
        tx.send_packets(&[b"/VMC\0\0\0\0,f\0\0\x01".to_vec()])
            .await
            .unwrap();
        for k in 0..3u64 {
            let pose = test_pose(&sk, 100 + k);
            let sent = tx.send_pose(&mut enc, &sk, &pose, k as f64).await.unwrap();
            assert!(sent > 3000, "{sent} bytes");
            let f = tokio::time::timeout(Duration::from_secs(10), rx.recv_frame())
                .await
                .expect("a frame within 10 s on loopback")
                .unwrap();
            assert_eq!(f.sequence, k);
            let pf = perf.frame(&f, 0.0);
            let a = world_positions(&sk, &pose);
            let b = world_positions(&sk, &pf.pose);
            let worst = a
                .iter()
                .zip(&b)
                .map(|(x, y)| x.distance(*y))
                .fold(0.0, f32::max);
            assert!(worst < 2e-5, "frame {k}: {worst}");
        }
        assert_eq!(rx.stats().bad_packets, 1);
        assert!(rx
            .last_error()
            .unwrap()
            .to_string()
            .contains("VMC datagram from 127.0.0.1"));
    });
}
