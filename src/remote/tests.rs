//! Tests of the wire format: every field round-trips, the byte layout
//! matches the tables of the module docs, every malformed frame is refused
//! with a clear error, and random mutations never panic.

use glam::{Quat, Vec3};

use super::quat::angle_between;
use super::test_rng::Rng;
use super::*;
use crate::error::ErrorKind;
use crate::skeleton::Pose;
use crate::solve::{PerformerFrame, Tracking};

fn pose(rng: &mut Rng, n: usize) -> Pose {
    Pose {
        local_rotations: (0..n).map(|_| rng.quat()).collect(),
        root_translation: Vec3::new(0.25, 0.98, -1.5),
    }
}

fn performer(seq: u16, n: usize) -> Frame {
    let mut rng = Rng(7 + n as u64);
    Frame {
        seq,
        message: Message::Performer(PerformerFrame {
            pose: pose(&mut rng, n),
            tracking: Tracking {
                hands: [true, false],
                fingers: [false, true],
                feet: [true, true],
                head: false,
            },
            time_s: 12.345_678_9,
        }),
    }
}

fn avatar(seq: u16, n: usize) -> Frame {
    let mut rng = Rng(99);
    Frame {
        seq,
        message: Message::Avatar(AvatarFrame {
            pose: pose(&mut rng, n),
            time_s: 0.5,
        }),
    }
}

fn hello() -> Frame {
    Frame {
        seq: 65535,
        message: Message::Hello(Hello::avatar(&AvatarDescription {
            asset: "assets/avatars/ogre.glb".into(),
            joint_names: vec!["hips".into(), "spine".into(), "é".into()],
        })),
    }
}

fn assert_pose_close(a: &Pose, b: &Pose) {
    assert_eq!(a.local_rotations.len(), b.local_rotations.len());
    assert_eq!(
        a.root_translation, b.root_translation,
        "root is not quantised"
    );
    for (j, (qa, qb)) in a.local_rotations.iter().zip(&b.local_rotations).enumerate() {
        let e = angle_between(*qa, *qb);
        assert!(e < 1.6e-4, "joint {j}: {e} rad");
    }
}

#[test]
fn performer_frame_round_trips_every_field() {
    let f = performer(41, 55);
    let bytes = f.to_bytes().unwrap();
    // 30 fixed bytes + 6 per rotation (module docs).
    assert_eq!(bytes.len(), 30 + 6 * 55);
    let back = Frame::read(&bytes).unwrap();
    assert_eq!(back.seq, 41);
    let (Message::Performer(a), Message::Performer(b)) = (&f.message, &back.message) else {
        panic!("kind changed: {back:?}");
    };
    assert_eq!(b.time_s, a.time_s, "time is an f64, exact");
    assert_eq!(b.tracking, a.tracking);
    assert_pose_close(&a.pose, &b.pose);
    // Every combination of tracking bits survives.
    for bits in 0u8..128 {
        let t = Tracking {
            hands: [bits & 1 != 0, bits & 2 != 0],
            fingers: [bits & 4 != 0, bits & 8 != 0],
            feet: [bits & 16 != 0, bits & 32 != 0],
            head: bits & 64 != 0,
        };
        let f = Frame {
            seq: 0,
            message: Message::Performer(PerformerFrame {
                pose: Pose {
                    local_rotations: vec![],
                    root_translation: Vec3::ZERO,
                },
                tracking: t,
                time_s: 0.0,
            }),
        };
        let bytes = f.to_bytes().unwrap();
        assert_eq!(
            bytes[14], bits,
            "bit i of byte 14 is the i-th part of the docs' table"
        );
        assert_eq!(Frame::read(&bytes).unwrap(), f);
    }
}

#[test]
fn avatar_and_hello_round_trip() {
    let f = avatar(3, 80);
    let back = Frame::read(&f.to_bytes().unwrap()).unwrap();
    let (Message::Avatar(a), Message::Avatar(b)) = (&f.message, &back.message) else {
        panic!("kind changed");
    };
    assert_eq!((back.seq, b.time_s), (3, a.time_s));
    assert_pose_close(&a.pose, &b.pose);

    let h = hello();
    let bytes = h.to_bytes().unwrap();
    let back = Frame::read(&bytes).unwrap();
    assert_eq!(back, h, "a hello is carried byte for byte");
    let Message::Hello(hb) = &back.message else {
        panic!()
    };
    assert_eq!(hb.avatar_description().unwrap().joint_names[2], "é");
    assert!(hb
        .calibration()
        .unwrap_err()
        .message
        .contains("avatar description"));
    let header = validate(&bytes).unwrap();
    assert_eq!(header.count, hb.json.len());
}

#[test]
fn calibration_hello_carries_the_document() {
    // The project's own golden calibration (an avatar's; the hello carries
    // any calibration document the same way).
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden/calibration_child_v1.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let calibration = crate::calibrate::Calibration::from_json(&text).unwrap();
    let f = Frame {
        seq: 1,
        message: Message::Hello(Hello::performer(&calibration)),
    };
    let bytes = f.to_bytes().unwrap();
    println!(
        "calibration hello: {} bytes (document {} bytes pretty)",
        bytes.len(),
        text.len()
    );
    assert!(bytes.len() < text.len(), "compact JSON is smaller");
    let Message::Hello(h) = Frame::read(&bytes).unwrap().message else {
        panic!()
    };
    assert_eq!(h.subject, HelloSubject::PerformerCalibration);
    assert_eq!(h.calibration().unwrap(), calibration);
    assert!(h.avatar_description().is_err());
}

#[test]
fn byte_layout_matches_the_tables() {
    // One identity joint, root (1, 2, 3), time 2.0, seq 0x0102, all tracked.
    let f = Frame {
        seq: 0x0102,
        message: Message::Performer(PerformerFrame::tracked(
            Pose {
                local_rotations: vec![Quat::IDENTITY],
                root_translation: Vec3::new(1.0, 2.0, 3.0),
            },
            2.0,
        )),
    };
    let b = f.to_bytes().unwrap();
    let mut want = vec![b'S', b'T', 1, 2, 0x02, 0x01];
    want.extend_from_slice(&2.0f64.to_le_bytes());
    want.extend_from_slice(&[0x7f, 0, 1, 0]);
    for v in [1.0f32, 2.0, 3.0] {
        want.extend_from_slice(&v.to_le_bytes());
    }
    // Identity: largest is w (index 3), kept x, y, z at code 16383 (zero).
    let word: u64 = (3 << 45) | (16383 << 30) | (16383 << 15) | 16383;
    want.extend_from_slice(&word.to_le_bytes()[..6]);
    assert_eq!(b, want);

    // Hello: subject, reserved, u32 length, JSON.
    let h = Frame {
        seq: 7,
        message: Message::Hello(Hello {
            subject: HelloSubject::PerformerCalibration,
            json: "{}".into(),
        }),
    };
    assert_eq!(
        h.to_bytes().unwrap(),
        [b'S', b'T', 1, 1, 7, 0, 1, 0, 2, 0, 0, 0, b'{', b'}']
    );
}

#[test]
fn sequence_numbers_wrap() {
    // 0 comes right after 65535.
    assert_eq!(seq_delta(0, 65535), 1);
    assert_eq!(seq_delta(65535, 0), -1);
    assert_eq!(seq_delta(5, 5), 0);
    for b in [0u16, 1000, 65000, 65535] {
        for k in [0u16, 1, 90, 32767] {
            assert_eq!(seq_delta(b.wrapping_add(k), b), k as i16);
        }
    }
}

fn err_of(bytes: &[u8]) -> crate::Error {
    let e = validate(bytes).expect_err("should be refused");
    assert_eq!(
        Frame::read(bytes).unwrap_err(),
        e,
        "read and validate agree"
    );
    e
}

#[test]
fn rejects_malformed_frames() {
    let good = performer(1, 3).to_bytes().unwrap();
    // Truncated at every length.
    for n in 0..good.len() {
        let e = err_of(&good[..n]);
        assert_eq!(e.kind, ErrorKind::Parse, "{n}: {e}");
    }
    assert!(err_of(&good[..4]).message.contains("truncated"));
    // One trailing byte.
    let mut b = good.clone();
    b.push(0);
    assert!(err_of(&b)
        .message
        .contains("3 joints need 48 bytes, the frame has 49"));
    // Magic.
    let mut b = good.clone();
    b[0] = b'X';
    assert!(err_of(&b).message.contains("magic"));
    // Version: another version is `Unsupported`, and says which it reads.
    let mut b = good.clone();
    b[2] = 2;
    let e = err_of(&b);
    assert_eq!(e.kind, ErrorKind::Unsupported);
    assert_eq!(
        e.to_string(),
        "remote frame byte 2: wire version 2 (this selftouch reads version 1)"
    );
    // Kind.
    for k in [0u8, 4, 255] {
        let mut b = good.clone();
        b[3] = k;
        assert!(err_of(&b).message.contains("unknown frame kind"));
    }
    // Count exceeding the size, and past the maximum.
    let mut b = good.clone();
    b[16..18].copy_from_slice(&4u16.to_le_bytes());
    assert!(err_of(&b).message.contains("4 joints need 54 bytes"));
    let mut b = good.clone();
    b[16..18].copy_from_slice(&u16::MAX.to_le_bytes());
    assert_eq!(err_of(&b).context, "remote frame byte 16");
    // Non-finite time and root.
    for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut b = good.clone();
        b[6..14].copy_from_slice(&v.to_le_bytes());
        assert!(err_of(&b).message.contains("not finite"));
    }
    for off in [18, 22, 26] {
        let mut b = good.clone();
        b[off..off + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(err_of(&b).context, format!("remote frame byte {off}"));
    }
    // Reserved bits and bytes.
    let mut b = good.clone();
    b[14] |= 0x80;
    assert!(err_of(&b).message.contains("reserved"));
    let mut b = good.clone();
    b[15] = 1;
    assert!(err_of(&b).message.contains("reserved"));
    let mut a = avatar(0, 1).to_bytes().unwrap();
    a[14] = 1;
    assert!(err_of(&a).message.contains("no tracking flags"));
    // A rotation that is no unit quaternion: joint 1's three kept codes at
    // the top (squares sum to 1.5).
    let mut b = good.clone();
    let word: u64 = (3 << 45) | (32766 << 30) | (32766 << 15) | 32766;
    b[36..42].copy_from_slice(&word.to_le_bytes()[..6]);
    let e = err_of(&b);
    assert_eq!(e.context, "remote frame byte 36");
    assert!(e.message.starts_with("rotation 1:"), "{e}");
}

#[test]
fn rejects_malformed_hellos() {
    let good = hello().to_bytes().unwrap();
    let mut b = good.clone();
    b[6] = 4;
    assert!(err_of(&b).message.contains("hello subject"));
    let mut b = good.clone();
    b[7] = 1;
    assert!(err_of(&b).message.contains("reserved"));
    let mut b = good.clone();
    b.pop();
    assert!(err_of(&b).message.contains("but"));
    let mut b = good.clone();
    b[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(err_of(&b).message.contains("JSON length 4294967295"));
    let mut b = good.clone();
    let last = b.len() - 1;
    b[last] = 0xff;
    let e = err_of(&b);
    assert!(e.message.contains("UTF-8"));
    assert_eq!(e.context, format!("remote frame byte {last}"));
}

#[test]
fn writer_refuses_what_it_cannot_carry() {
    let with = |edit: &dyn Fn(&mut PerformerFrame)| {
        let mut f = performer(0, 2);
        if let Message::Performer(p) = &mut f.message {
            edit(p);
        }
        f
    };
    let f = with(&|p| p.pose.local_rotations[1] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0));
    let mut out = vec![9u8];
    let e = f.write(&mut out).unwrap_err();
    assert_eq!(e.context, "remote pose joint 1");
    assert_eq!(out, [9], "nothing appended on error");
    assert!(
        with(&|p| p.pose.local_rotations[1] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0))
            .to_bytes()
            .is_err()
    );
    let e = with(&|p| p.time_s = f64::INFINITY).to_bytes().unwrap_err();
    assert!(e.message.contains("not finite"));
    assert!(with(&|p| p.pose.root_translation.y = f32::NAN)
        .to_bytes()
        .is_err());
    let e = with(&|p| p.pose.local_rotations = vec![Quat::IDENTITY; MAX_JOINTS + 1])
        .to_bytes()
        .unwrap_err();
    assert!(e.message.contains("at most 1024"));
    let f = with(&|p| p.pose.local_rotations = vec![Quat::IDENTITY; MAX_JOINTS]);
    assert_eq!(f.to_bytes().unwrap().len(), 30 + 6 * MAX_JOINTS);
}

#[test]
fn read_pose_reuses_its_buffer() {
    let f = avatar(9, 20);
    let bytes = f.to_bytes().unwrap();
    let mut p = Pose {
        local_rotations: Vec::with_capacity(64),
        root_translation: Vec3::ZERO,
    };
    let cap = p.local_rotations.capacity();
    let (h, t) = read_pose(&bytes, &mut p).unwrap();
    assert_eq!((h.kind, h.seq, h.count, t), (Kind::Avatar, 9, 20, 0.5));
    assert_eq!(p.local_rotations.capacity(), cap);
    let Message::Avatar(a) = &f.message else {
        panic!()
    };
    assert_pose_close(&a.pose, &p);
    assert!(read_pose(&hello().to_bytes().unwrap(), &mut p).is_err());
}

#[test]
fn mutated_frames_never_panic_and_validate_agrees_with_read() {
    let seeds = [
        performer(1, 55).to_bytes().unwrap(),
        avatar(2, 4).to_bytes().unwrap(),
        hello().to_bytes().unwrap(),
    ];
    let mut rng = Rng(0xdead_beef);
    let (mut ok, mut refused) = (0, 0);
    for i in 0..60_000 {
        let mut b = seeds[i % seeds.len()].clone();
        for _ in 0..1 + rng.next_u64() % 4 {
            let r = rng.next_u64();
            let pos = (r >> 8) as usize % (b.len() + 1);
            match r % 5 {
                0 if pos < b.len() => b[pos] ^= 1 << (r >> 3 & 7),
                1 if pos < b.len() => b[pos] = (r >> 16) as u8,
                2 => b.truncate(pos),
                3 => b.insert(pos, (r >> 24) as u8),
                _ if pos < b.len() => {
                    b.remove(pos);
                }
                _ => {}
            }
        }
        match (validate(&b), Frame::read(&b)) {
            (Ok(h), Ok(f)) => {
                ok += 1;
                assert_eq!(h.seq, f.seq);
            }
            (Err(a), Err(b)) => {
                refused += 1;
                assert_eq!(a, b);
                assert!(!a.message.is_empty() && a.context.starts_with("remote frame byte"));
            }
            (a, b) => panic!("validate {a:?} but read {b:?}"),
        }
    }
    // Bit flips inside rotations and JSON stay valid, so both outcomes occur.
    assert!(ok > 1000 && refused > 1000, "ok {ok}, refused {refused}");
}
