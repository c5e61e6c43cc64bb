//! Screenshot test of the renderer on a native adapter (software Vulkan:
//! Debian's `mesa-vulkan-drivers` + `libvulkan1` give lavapipe).
//!
//! The scene: the generated `ogre` in its rest pose with the left elbow bent
//! 80° upwards, plus overlays (points, lines, a capsule wireframe). Compared
//! with `tests/golden/render_ogre.png` by mean absolute error; regenerate
//! with `SELFTOUCH_UPDATE_GOLDEN=1`. On a mismatch the actual image and an
//! amplified diff go to `test-artifacts/`.
//!
//! No adapter: the test prints why and skips, except when `CI` is set, where
//! it fails (CI must not skip silently).
#![cfg(feature = "render")]

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};
use selftouch::generate::{build_avatar, Morphology};
use selftouch::geometry::skinning::{inverse_rest_world, skin_matrices};
use selftouch::render::{render_to_image, wgpu, AvatarGpuInput, Camera, Overlays, Renderer};
use selftouch::{Avatar, HumanBone, Pose};

const W: u32 = 256;
const H: u32 = 256;
/// Mean absolute error allowed, in 8-bit units averaged over R, G, B: small
/// enough that a moved limb (thousands of pixels off by ~100) fails.
const MAX_MEAN_ABS_ERROR: f64 = 1.5;

fn gpu() -> Result<(wgpu::Device, wgpu::Queue, String), String> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    if std::env::var_os("WGPU_BACKEND").is_none() {
        desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
    }
    let instance = wgpu::Instance::new(desc);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    // Prefer Vulkan (lavapipe made the golden image), then anything.
    adapters.sort_by_key(|a| {
        if a.get_info().backend == wgpu::Backend::Vulkan {
            0
        } else {
            1
        }
    });
    let adapter = adapters.into_iter().next().ok_or_else(|| {
        "no wgpu adapter found (install Debian's mesa-vulkan-drivers and libvulkan1 for the lavapipe \
         software Vulkan driver; WGPU_BACKEND may restrict backends)"
            .to_string()
    })?;
    let info = adapter.get_info();
    let label = format!(
        "{} ({:?}, {:?}, driver {})",
        info.name, info.backend, info.device_type, info.driver_info
    );
    // The WebGL2 limits, so a native run catches what the browser would refuse.
    let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("render_golden"),
        required_features: wgpu::Features::empty(),
        required_limits: limits,
        experimental_features: Default::default(),
        memory_hints: Default::default(),
        trace: Default::default(),
    }))
    .map_err(|e| format!("adapter {label} refused a device with WebGL2 limits: {e}"))?;
    Ok((device, queue, label))
}

/// The device, or `None` after printing why (a panic under `CI`).
fn gpu_or_skip() -> Option<(wgpu::Device, wgpu::Queue)> {
    match gpu() {
        Ok((d, q, label)) => {
            eprintln!("render_golden: adapter {label}");
            Some((d, q))
        }
        Err(why) if std::env::var_os("CI").is_some() => {
            panic!("render_golden: {why} (CI is set, so this fails)")
        }
        Err(why) => {
            eprintln!("render_golden: SKIPPED: {why}");
            None
        }
    }
}

fn ogre() -> Avatar {
    build_avatar(&Morphology::preset("ogre").expect("preset"), "ogre")
}

/// Skin matrices of `avatar` with the left elbow bent by `elbow` radians
/// about +Z (the T-pose forearm along +X turns towards +Y, i.e. up).
fn skin(avatar: &Avatar, elbow: f32) -> Vec<Mat4> {
    let sk = &avatar.skeleton;
    let mut pose = Pose::rest(sk);
    let e = HumanBone::LeftLowerArm.index();
    pose.local_rotations[e] = Quat::from_rotation_z(elbow) * pose.local_rotations[e];
    let mut world = vec![glam::Affine3A::IDENTITY; sk.len()];
    sk.world_transforms(&pose, &mut world);
    let mut out = vec![glam::Affine3A::IDENTITY; sk.len()];
    skin_matrices(&world, &inverse_rest_world(sk), &mut out);
    out.iter().map(|m| Mat4::from(*m)).collect()
}

/// World positions of the left elbow and hand for the bent pose.
fn forearm(avatar: &Avatar, skin: &[Mat4]) -> (Vec3, Vec3) {
    let rest = avatar.skeleton.rest_positions();
    let (e, h) = (HumanBone::LeftLowerArm.index(), HumanBone::LeftHand.index());
    (
        skin[e].transform_point3(rest[e]),
        skin[h].transform_point3(rest[h]),
    )
}

fn camera() -> Camera {
    Camera {
        target: Vec3::new(0.0, 1.05, 0.0),
        yaw: 0.35,
        pitch: 0.18,
        distance: 4.6,
        aspect: 1.0,
        ..Camera::default()
    }
}

fn overlays(avatar: &Avatar, skin: &[Mat4]) -> Overlays {
    let (elbow, hand) = forearm(avatar, skin);
    let rest = avatar.skeleton.rest_positions();
    let rh = rest[HumanBone::RightHand.index()];
    let re = rest[HumanBone::RightLowerArm.index()];
    let mut o = Overlays::default();
    o.points.push((hand, 0.04, [1.0, 0.1, 0.1, 1.0]));
    o.points.push((rh, 0.04, [0.1, 0.4, 1.0, 1.0]));
    o.points
        .push((Vec3::new(0.0, 1.3, 0.35), 0.03, [1.0, 0.9, 0.1, 1.0]));
    o.lines
        .push((hand, Vec3::new(0.0, 1.3, 0.35), [1.0, 0.9, 0.1, 1.0]));
    o.add_capsule_wireframe(re, rh, 0.07, [0.2, 1.0, 0.4, 1.0], 12);
    o.add_triangle_wireframe(
        elbow,
        hand,
        elbow + Vec3::new(0.0, 0.0, 0.3),
        [1.0, 0.3, 1.0, 1.0],
    );
    o
}

fn render(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    elbow: f32,
    with_overlays: bool,
) -> (Vec<u8>, std::time::Duration) {
    let avatar = ogre();
    let mut r = Renderer::new(device, queue, wgpu::TextureFormat::Rgba8UnormSrgb);
    let id = r.add_avatar(&AvatarGpuInput::from_avatar(&avatar).expect("convert"));
    let s = skin(&avatar, elbow);
    r.set_avatar_pose(id, Mat4::IDENTITY, &s).expect("pose");
    if with_overlays {
        r.set_overlays(&overlays(&avatar, &s));
    }
    let t0 = std::time::Instant::now();
    let img = render_to_image(&mut r, device, queue, W, H, &camera()).expect("render");
    (img, t0.elapsed())
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn write_png(path: &Path, rgba: &[u8], w: u32, h: u32) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut enc = png::Encoder::new(f, w, h);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.write_header().unwrap().write_image_data(rgba).unwrap();
}

fn read_png(path: &Path) -> Option<(Vec<u8>, u32, u32)> {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).ok()?));
    let mut reader = dec.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).ok()?;
    assert_eq!(
        (info.color_type, info.bit_depth),
        (png::ColorType::Rgba, png::BitDepth::Eight),
        "golden must be RGBA8"
    );
    buf.truncate(info.buffer_size());
    Some((buf, info.width, info.height))
}

fn mean_abs_error(a: &[u8], b: &[u8]) -> f64 {
    let sum: u64 = a
        .chunks(4)
        .zip(b.chunks(4))
        .map(|(p, q)| (0..3).map(|k| p[k].abs_diff(q[k]) as u64).sum::<u64>())
        .sum();
    sum as f64 / (3 * a.len() / 4) as f64
}

/// Pixel (x, y) of world point `p` (y down, top row 0).
fn pixel_of(p: Vec3) -> (i32, i32) {
    let q = camera().view_proj().project_point3(p);
    (
        ((q.x + 1.0) * 0.5 * W as f32) as i32,
        ((1.0 - q.y) * 0.5 * H as f32) as i32,
    )
}

fn window_diff(a: &[u8], b: &[u8], (cx, cy): (i32, i32), r: i32) -> f64 {
    let mut sum = 0u64;
    let mut n = 0u64;
    for y in (cy - r).max(0)..=(cy + r).min(H as i32 - 1) {
        for x in (cx - r).max(0)..=(cx + r).min(W as i32 - 1) {
            let i = 4 * (y as usize * W as usize + x as usize);
            sum += (0..3)
                .map(|k| a[i + k].abs_diff(b[i + k]) as u64)
                .sum::<u64>();
            n += 3;
        }
    }
    sum as f64 / n.max(1) as f64
}

#[test]
fn ogre_with_bent_elbow_matches_golden() {
    let Some((device, queue)) = gpu_or_skip() else {
        return;
    };
    let (img, took) = render(&device, &queue, 80f32.to_radians(), true);
    eprintln!(
        "render_golden: {W}×{H} render + read-back took {:.1} ms",
        took.as_secs_f64() * 1e3
    );
    let golden = root().join("tests/golden/render_ogre.png");
    if std::env::var_os("SELFTOUCH_UPDATE_GOLDEN").is_some() {
        write_png(&golden, &img, W, H);
        eprintln!("render_golden: wrote {}", golden.display());
        return;
    }
    let Some((want, gw, gh)) = read_png(&golden) else {
        panic!(
            "{} missing or unreadable; run with SELFTOUCH_UPDATE_GOLDEN=1 to create it",
            golden.display()
        )
    };
    assert_eq!((gw, gh), (W, H), "golden image size");
    let err = mean_abs_error(&img, &want);
    if err > MAX_MEAN_ABS_ERROR {
        let dir = root().join("test-artifacts");
        write_png(&dir.join("render_ogre.actual.png"), &img, W, H);
        let diff: Vec<u8> = img
            .chunks(4)
            .zip(want.chunks(4))
            .flat_map(|(p, q)| {
                let d = |k: usize| (p[k].abs_diff(q[k]) as u32 * 4).min(255) as u8;
                [d(0), d(1), d(2), 255]
            })
            .collect();
        write_png(&dir.join("render_ogre.diff.png"), &diff, W, H);
        panic!(
            "mean absolute error {err:.2} > {MAX_MEAN_ABS_ERROR} (actual and diff in {})",
            dir.display()
        );
    }
}

#[test]
fn skinning_moves_the_forearm() {
    let Some((device, queue)) = gpu_or_skip() else {
        return;
    };
    let avatar = ogre();
    let (bent, _) = render(&device, &queue, 80f32.to_radians(), false);
    let (straight, _) = render(&device, &queue, 0.0, false);
    // Midpoint of the bent forearm: skin there when bent, background when
    // straight (the straight forearm lies along +X at shoulder height).
    let s = skin(&avatar, 80f32.to_radians());
    let (elbow, hand) = forearm(&avatar, &s);
    let bent_mid = pixel_of(0.5 * (elbow + hand));
    let d = window_diff(&bent, &straight, bent_mid, 2);
    assert!(
        d > 25.0,
        "bent forearm region differs by only {d:.1} at {bent_mid:?}"
    );
    // And where the straight forearm was, the bent render shows background.
    let rest = avatar.skeleton.rest_positions();
    let straight_mid =
        pixel_of(0.5 * (rest[HumanBone::LeftLowerArm.index()] + rest[HumanBone::LeftHand.index()]));
    let d = window_diff(&bent, &straight, straight_mid, 2);
    assert!(
        d > 25.0,
        "straight forearm region differs by only {d:.1} at {straight_mid:?}"
    );
    // Far from the arm (the right foot) nothing changed.
    let foot = pixel_of(rest[HumanBone::RightFoot.index()]);
    let d = window_diff(&bent, &straight, foot, 2);
    assert!(d < 1.0, "right foot changed by {d:.1}");
}

#[test]
fn unorm_target_encodes_srgb_like_srgb_target() {
    // WebGPU canvases are Rgba8Unorm (the shader encodes), WebGL2 ones
    // Rgba8UnormSrgb (the hardware encodes): both must give the same bytes
    // up to rounding.
    let Some((device, queue)) = gpu_or_skip() else {
        return;
    };
    let avatar = ogre();
    let s = skin(&avatar, 0.5);
    let mut images = Vec::new();
    for format in [
        wgpu::TextureFormat::Rgba8UnormSrgb,
        wgpu::TextureFormat::Rgba8Unorm,
    ] {
        let mut r = Renderer::new(&device, &queue, format);
        let id = r.add_avatar(&AvatarGpuInput::from_avatar(&avatar).unwrap());
        r.set_avatar_pose(id, Mat4::IDENTITY, &s).unwrap();
        images.push(render_to_image(&mut r, &device, &queue, 64, 64, &camera()).unwrap());
    }
    let err = mean_abs_error(&images[0], &images[1]);
    assert!(
        err < 1.0,
        "sRGB and unorm targets differ by {err:.2} on average"
    );
    let big: Vec<(usize, [u8; 4], [u8; 4])> = images[0]
        .chunks(4)
        .zip(images[1].chunks(4))
        .enumerate()
        .filter(|(_, (a, b))| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 3))
        .map(|(i, (a, b))| (i, a.try_into().unwrap(), b.try_into().unwrap()))
        .collect();
    assert!(
        big.len() <= 8,
        "{} pixels differ by more than 3: {:?}",
        big.len(),
        &big[..big.len().min(6)]
    );
}
