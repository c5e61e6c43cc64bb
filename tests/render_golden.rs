//! Screenshot test of the renderer on a native adapter (software Vulkan:
//! Debian's `mesa-vulkan-drivers` + `libvulkan1` give lavapipe).
//!
//! The scene: the generated `ogre` in its rest pose with the left elbow bent
//! 80° upwards, plus overlays (points, lines, a capsule wireframe). Compared
//! with `tests/golden/render_ogre.png` by mean absolute error; regenerate
//! with `SELFTOUCH_UPDATE_GOLDEN=1`. On a mismatch the actual image and an
//! amplified diff go to `test-artifacts/`.
//!
//! A second scene (`tests/golden/render_scene.png`, 384×256): two avatars
//! side by side (the ogre with its elbow bent, the man with an MToon
//! material), a static prop avatar with a checker-textured back board, a
//! MASK quad cut into stripes by its texture's alpha and two overlapping
//! BLEND quads (sorted back to front), and overlays: a translucent capsule
//! lit as a contact, a penetrating head sphere, target points and
//! retro-projection arrows. Besides the golden comparison, pixel checks
//! that can fail on their own: texture cells differ, mask stripes show what
//! is behind, the nearer blend quad dominates the overlap, the contact
//! capsule is green, the same scene drawn into a BGRA view through
//! `render_view_as` equals the RGBA one.
//!
//! No adapter: the test prints why and skips, except when `CI` is set, where
//! it fails (CI must not skip silently).
#![cfg(feature = "render")]

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};
use selftouch::avatar::{AlphaMode, Image, Material, Mesh, MeshBinding, Toon};
use selftouch::generate::{build_avatar, Morphology};
use selftouch::geometry::skinning::{inverse_rest_world, skin_matrices};
use selftouch::render::overlay::{contact_color, CONTACT_RGBA, PENETRATION_RGBA};
use selftouch::render::{
    render_to_image, wgpu, AvatarGpuInput, Camera, Overlays, RenderTarget, Renderer,
};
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
    compare_golden("render_ogre", &img, W, H);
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

// ---------------------------------------------------------------- scene 2

const SW: u32 = 384;
const SH: u32 = 256;
const OGRE_X: f32 = -0.6;
const MAN_X: f32 = 0.6;

fn scene_camera() -> Camera {
    Camera {
        target: Vec3::new(0.0, 1.0, 0.0),
        yaw: 0.0,
        pitch: 0.12,
        distance: 4.4,
        aspect: SW as f32 / SH as f32,
        ..Camera::default()
    }
}

fn scene_pixel(p: Vec3) -> (i32, i32) {
    let q = scene_camera().view_proj().project_point3(p);
    (
        ((q.x + 1.0) * 0.5 * SW as f32) as i32,
        ((1.0 - q.y) * 0.5 * SH as f32) as i32,
    )
}

fn scene_rgb(img: &[u8], (x, y): (i32, i32)) -> [f64; 3] {
    // Mean over a 3×3 window.
    let mut acc = [0.0; 3];
    for dy in -1..=1 {
        for dx in -1..=1 {
            let i = 4 * ((y + dy) as usize * SW as usize + (x + dx) as usize);
            for k in 0..3 {
                acc[k] += img[i + k] as f64 / 9.0;
            }
        }
    }
    acc
}

fn png_rgba(w: u32, h: u32, rgba: &[u8]) -> Image {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().unwrap().write_image_data(rgba).unwrap();
    }
    Image {
        mime: "image/png".into(),
        bytes,
    }
}

/// A quad facing +Z: corners `lo` (x, y) and `hi` at depth `z`, uvs 0..1
/// (v down), static.
fn quad(name: &str, lo: (f32, f32), hi: (f32, f32), z: f32, material: usize) -> Mesh {
    Mesh {
        name: name.into(),
        positions: vec![
            Vec3::new(lo.0, lo.1, z),
            Vec3::new(hi.0, lo.1, z),
            Vec3::new(hi.0, hi.1, z),
            Vec3::new(lo.0, hi.1, z),
        ],
        normals: vec![Vec3::Z; 4],
        uvs: vec![
            glam::Vec2::new(0.0, 1.0),
            glam::Vec2::new(1.0, 1.0),
            glam::Vec2::new(1.0, 0.0),
            glam::Vec2::new(0.0, 0.0),
        ],
        indices: vec![0, 1, 2, 0, 2, 3],
        binding: MeshBinding::Static,
        material: Some(material),
        regions: vec![],
    }
}

/// Board checker: 4×4 cells, red and white, white top-left.
const BOARD_LO: (f32, f32) = (-1.6, 0.0);
const BOARD_HI: (f32, f32) = (1.6, 2.2);
const BOARD_Z: f32 = -0.9;
/// Mask quad: 8 columns alternating opaque green / transparent.
const MASK_LO: (f32, f32) = (-1.1, 0.15);
const MASK_HI: (f32, f32) = (-0.1, 0.55);
const MASK_Z: f32 = 0.5;
/// Blend quads: red behind, blue in front, overlapping in x 0.6..0.9.
const RED_LO: (f32, f32) = (0.3, 0.9);
const RED_HI: (f32, f32) = (0.9, 1.3);
const RED_Z: f32 = 0.45;
const BLUE_LO: (f32, f32) = (0.6, 1.0);
const BLUE_HI: (f32, f32) = (1.2, 1.4);
const BLUE_Z: f32 = 0.6;

/// Static props on an avatar without joints (so it casts no contact shadow).
fn props(base: &Avatar, blue_first: bool) -> Avatar {
    // 4×4 cells of 16×16 pixels (crisp under linear filtering).
    let mut board = Vec::new();
    for y in 0..64 {
        for x in 0..64 {
            let white = ((x / 16) + (y / 16)) % 2 == 0;
            board.extend_from_slice(if white {
                &[240, 240, 240, 255]
            } else {
                &[200, 30, 30, 255]
            });
        }
    }
    let mut stripes = Vec::new();
    for _y in 0..2 {
        for x in 0..8 {
            stripes.extend_from_slice(&[60, 220, 90, if x % 2 == 0 { 255 } else { 0 }]);
        }
    }
    let mut a = base.clone();
    a.name = "props".into();
    a.skeleton = selftouch::Skeleton {
        names: vec![],
        parents: vec![],
        rest_local: vec![],
    };
    a.node_of_joint.clear();
    a.humanoid_hints.clear();
    a.images = vec![png_rgba(64, 64, &board), png_rgba(8, 2, &stripes)];
    a.materials = vec![
        Material {
            name: "board".into(),
            base_color: [1.0; 4],
            base_color_image: Some(0),
            ..Material::default()
        },
        Material {
            name: "stripes".into(),
            base_color: [1.0; 4],
            base_color_image: Some(1),
            alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
            double_sided: true,
            ..Material::default()
        },
        Material {
            name: "red glass".into(),
            base_color: [0.9, 0.05, 0.05, 0.5],
            alpha_mode: AlphaMode::Blend,
            ..Material::default()
        },
        Material {
            name: "blue glass".into(),
            base_color: [0.05, 0.1, 0.9, 0.5],
            alpha_mode: AlphaMode::Blend,
            ..Material::default()
        },
    ];
    // Blue listed before red by default: only sorting puts red (farther) first.
    a.meshes = vec![
        quad("board", BOARD_LO, BOARD_HI, BOARD_Z, 0),
        quad("stripes", MASK_LO, MASK_HI, MASK_Z, 1),
    ];
    let (blue, red) = (
        quad("blue", BLUE_LO, BLUE_HI, BLUE_Z, 3),
        quad("red", RED_LO, RED_HI, RED_Z, 2),
    );
    if blue_first {
        a.meshes.extend([blue, red]);
    } else {
        a.meshes.extend([red, blue]);
    }
    a
}

fn man_mtoon() -> Avatar {
    let mut a = build_avatar(&Morphology::preset("man").expect("preset"), "man");
    a.materials[0].toon = Some(Toon {
        shade_color: [0.25, 0.12, 0.3],
        shading_shift: -0.1,
        shading_toony: 0.9,
    });
    a
}

fn contact_capsule(ogre: &Avatar, s: &[Mat4]) -> (Vec3, Vec3) {
    let (elbow, hand) = forearm(ogre, s);
    let shift = Vec3::new(OGRE_X, 0.0, 0.0);
    (elbow + shift, hand + shift)
}

fn man_head(man: &Avatar) -> Vec3 {
    man.skeleton.rest_positions()[HumanBone::Head.index()] + Vec3::new(MAN_X, 0.08, 0.0)
}

fn scene_overlays(ogre: &Avatar, s: &[Mat4], man: &Avatar) -> Overlays {
    let mut o = Overlays::default();
    let (e, h) = contact_capsule(ogre, s);
    // Contact within 1 cm: lit.
    let lit = contact_color(0.004);
    o.add_capsule_surface(e, h, 0.08, [lit[0], lit[1], lit[2], 0.55], 16);
    // Penetration: a head sphere drawn red.
    let head = man_head(man);
    let pen = contact_color(-0.01);
    o.add_sphere_surface(head, 0.13, [pen[0], pen[1], pen[2], 0.45], 16);
    o.add_sphere_wireframe(head, 0.13, pen, 16);
    // Targets and retro-projection vectors towards the head.
    for (i, t) in [Vec3::new(0.25, 1.2, 0.3), Vec3::new(0.3, 0.95, 0.35)]
        .into_iter()
        .enumerate()
    {
        o.points.push((t, 0.025, [1.0, 0.85, 0.1, 1.0]));
        o.add_arrow(
            t,
            head + Vec3::new(-0.1, -0.05 * i as f32, 0.1),
            [1.0, 0.85, 0.1, 1.0],
            0.06,
        );
    }
    o.add_triangle_wireframe(e, h, e + Vec3::new(0.0, -0.3, 0.2), [1.0, 0.3, 1.0, 1.0]);
    o
}

struct Scene {
    renderer: Renderer,
}

fn build_scene(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    format: wgpu::TextureFormat,
    blue_first: bool,
) -> Scene {
    let ogre = ogre();
    let man = man_mtoon();
    let props = props(&man, blue_first);
    let mut r = Renderer::new(device, queue, format);
    let s = skin(&ogre, 80f32.to_radians());
    let ogre_id = r.add_avatar(&AvatarGpuInput::from_avatar(&ogre).unwrap());
    r.set_avatar_pose(ogre_id, Mat4::from_translation(Vec3::X * OGRE_X), &s)
        .unwrap();
    let man_id = r.add_avatar(&AvatarGpuInput::from_avatar(&man).unwrap());
    let rest = vec![Mat4::IDENTITY; man.skeleton.len()];
    r.set_avatar_pose(man_id, Mat4::from_translation(Vec3::X * MAN_X), &rest)
        .unwrap();
    let props_id = r.add_avatar(&AvatarGpuInput::from_avatar(&props).unwrap());
    let warnings = r.load_avatar_textures(props_id, &props).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    r.set_avatar_pose(props_id, Mat4::IDENTITY, &[]).unwrap();
    r.set_overlays(&scene_overlays(&ogre, &s, &man));
    Scene { renderer: r }
}

fn compare_golden(name: &str, img: &[u8], w: u32, h: u32) {
    let golden = root().join(format!("tests/golden/{name}.png"));
    if std::env::var_os("SELFTOUCH_UPDATE_GOLDEN").is_some() {
        write_png(&golden, img, w, h);
        eprintln!("render_golden: wrote {}", golden.display());
        return;
    }
    let Some((want, gw, gh)) = read_png(&golden) else {
        panic!(
            "{} missing or unreadable; run with SELFTOUCH_UPDATE_GOLDEN=1 to create it",
            golden.display()
        )
    };
    assert_eq!((gw, gh), (w, h), "golden image size");
    let err = mean_abs_error(img, &want);
    eprintln!("render_golden: {name} mean abs error {err:.3}");
    if err > MAX_MEAN_ABS_ERROR {
        let dir = root().join("test-artifacts");
        write_png(&dir.join(format!("{name}.actual.png")), img, w, h);
        // Per-channel |Δ| × 4, to see where the images part.
        let diff: Vec<u8> = img
            .chunks(4)
            .zip(want.chunks(4))
            .flat_map(|(p, q)| {
                let d = |k: usize| (p[k].abs_diff(q[k]) as u32 * 4).min(255) as u8;
                [d(0), d(1), d(2), 255]
            })
            .collect();
        write_png(&dir.join(format!("{name}.diff.png")), &diff, w, h);
        panic!(
            "{name}: mean absolute error {err:.2} > {MAX_MEAN_ABS_ERROR} (actual and diff in {})",
            dir.display()
        );
    }
}

#[test]
fn scene_with_two_avatars_textures_alpha_and_overlays() {
    let Some((device, queue)) = gpu_or_skip() else {
        return;
    };
    let mut scene = build_scene(&device, &queue, wgpu::TextureFormat::Rgba8UnormSrgb, true);
    let t0 = std::time::Instant::now();
    let img = render_to_image(
        &mut scene.renderer,
        &device,
        &queue,
        SW,
        SH,
        &scene_camera(),
    )
    .expect("render");
    eprintln!(
        "render_golden: scene {SW}×{SH} render + read-back took {:.1} ms",
        t0.elapsed().as_secs_f64() * 1e3
    );
    compare_golden("render_scene", &img, SW, SH);

    // Texture: two neighbouring checker cells in the board's top row (above
    // the avatars' heads) differ strongly, one red (r ≫ g), one white.
    let cell_w = (BOARD_HI.0 - BOARD_LO.0) / 4.0;
    let cell_h = (BOARD_HI.1 - BOARD_LO.1) / 4.0;
    let cell = |cx: usize| {
        scene_pixel(Vec3::new(
            BOARD_LO.0 + (cx as f32 + 0.5) * cell_w,
            BOARD_HI.1 - 0.5 * cell_h,
            BOARD_Z,
        ))
    };
    let (white, red) = (scene_rgb(&img, cell(0)), scene_rgb(&img, cell(1)));
    assert!(
        white[1] > 150.0 && red[0] > 2.0 * red[1],
        "checker cells white {white:?} red {red:?}"
    );

    // Mask: an opaque stripe is green; the transparent stripe next to it
    // shows the board behind (not green-dominant).
    let col_w = (MASK_HI.0 - MASK_LO.0) / 8.0;
    let stripe = |c: usize| {
        scene_pixel(Vec3::new(
            MASK_LO.0 + (c as f32 + 0.5) * col_w,
            0.5 * (MASK_LO.1 + MASK_HI.1),
            MASK_Z,
        ))
    };
    let (opaque, hole) = (scene_rgb(&img, stripe(0)), scene_rgb(&img, stripe(1)));
    assert!(
        opaque[1] > opaque[0] + 60.0 && opaque[1] > opaque[2] + 40.0,
        "opaque stripe {opaque:?}"
    );
    assert!(
        (hole[1] - opaque[1]).abs() > 30.0 || hole[0] > hole[1],
        "transparent stripe {hole:?} looks like the opaque one {opaque:?}"
    );

    // Blend order: listing the quads the other way round changes nothing
    // (they are sorted), and in the overlap the nearer (blue) quad, drawn
    // last, weighs most: blue > red channel.
    let mut swapped = build_scene(&device, &queue, wgpu::TextureFormat::Rgba8UnormSrgb, false);
    let img2 = render_to_image(
        &mut swapped.renderer,
        &device,
        &queue,
        SW,
        SH,
        &scene_camera(),
    )
    .expect("render");
    let err = mean_abs_error(&img, &img2);
    assert!(err < 0.01, "blend result depends on mesh order: {err:.3}");
    let overlap = scene_pixel(Vec3::new(0.85, 1.15, BLUE_Z));
    let o = scene_rgb(&img, overlap);
    assert!(
        o[2] > o[0],
        "blend overlap {o:?}: back-to-front order broken"
    );
    // Red alone (left of the overlap, below the blue quad) is red.
    let r_only = scene_rgb(&img, scene_pixel(Vec3::new(0.4, 0.95, RED_Z)));
    assert!(r_only[0] > r_only[2] + 20.0, "red quad {r_only:?}");

    // The contact capsule is drawn lit (green channel dominant) over the
    // ogre's forearm midpoint, whatever is behind it.
    let ogre = ogre();
    let s = skin(&ogre, 80f32.to_radians());
    let (e, h) = contact_capsule(&ogre, &s);
    // (Sampled beside the axis, off the magenta triangle's edge.)
    let c = scene_rgb(
        &img,
        scene_pixel(0.5 * (e + h) + Vec3::new(0.05, 0.0, 0.08)),
    );
    assert!(
        c[1] > c[0] + 20.0 && c[1] > c[2] + 20.0 && CONTACT_RGBA[1] > 0.9,
        "contact capsule {c:?}"
    );
    // The penetrating head sphere is red-dominant.
    let hd = scene_rgb(&img, scene_pixel(man_head(&man_mtoon()) + Vec3::Z * 0.13));
    assert!(
        hd[0] > hd[1] + 30.0 && PENETRATION_RGBA[0] == 1.0,
        "head sphere {hd:?}"
    );
}

#[test]
fn render_view_as_draws_into_a_foreign_format() {
    // The renderer is built for Rgba8UnormSrgb; the caller hands it a
    // Bgra8UnormSrgb texture (as a WebXR layer might). Same scene, same
    // bytes after swapping channels.
    let Some((device, queue)) = gpu_or_skip() else {
        return;
    };
    let mut scene = build_scene(&device, &queue, wgpu::TextureFormat::Rgba8UnormSrgb, true);
    let want = render_to_image(
        &mut scene.renderer,
        &device,
        &queue,
        SW,
        SH,
        &scene_camera(),
    )
    .unwrap();
    let format = wgpu::TextureFormat::Bgra8UnormSrgb;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("foreign"),
        size: wgpu::Extent3d {
            width: SW,
            height: SH,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let target = RenderTarget {
        color: &view,
        width: SW,
        height: SH,
        viewport: None,
        clear: true,
    };
    let mut enc = device.create_command_encoder(&Default::default());
    let v = scene_camera().view();
    scene
        .renderer
        .render_view_as(&mut enc, &target, format, &v)
        .unwrap();
    // Refused: a depth format, a viewport outside the texture.
    assert!(scene
        .renderer
        .render_view_as(&mut enc, &target, wgpu::TextureFormat::Depth32Float, &v)
        .is_err());
    let outside = RenderTarget {
        viewport: Some([SW as f32 - 10.0, 0.0, 20.0, 20.0]),
        ..target
    };
    assert!(scene
        .renderer
        .render_view_as(&mut enc, &outside, format, &v)
        .is_err());
    let got = read_back(&device, &queue, enc, &texture, SW, SH);
    let got: Vec<u8> = got
        .chunks(4)
        .flat_map(|p| [p[2], p[1], p[0], p[3]])
        .collect();
    let err = mean_abs_error(&got, &want);
    assert!(err < 0.5, "BGRA view differs from RGBA by {err:.2}");
}

fn read_back(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    mut enc: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    w: u32,
    h: u32,
) -> Vec<u8> {
    let pitch = (4 * w).div_ceil(256) * 256;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: (pitch * h) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(pitch),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    let index = queue.submit([enc.finish()]);
    buffer
        .slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: None,
        })
        .unwrap();
    let mapped = buffer.slice(..).get_mapped_range().unwrap();
    let mut out = Vec::new();
    for row in mapped.chunks(pitch as usize).take(h as usize) {
        out.extend_from_slice(&row[..4 * w as usize]);
    }
    out
}

#[test]
fn real_avatar_textures_decode_and_mtoon_is_read() {
    // Godette (VRM 0.x) carries PNG and JPEG textures and MToon materials;
    // the MToon test file (VRM 1.0) VRMC_materials_mtoon.
    let Some(dir) = selftouch::shared_data_dir() else {
        eprintln!("skipped: shared data absent (../shared/data)");
        return;
    };
    let mut decoded_jpeg = 0;
    for (file, want_toon) in [
        ("godot-vrm_Godette_vrm_v4.vrm", true),
        ("vrm-spec_VRMC_materials_mtoon_UV_Animation_Test.vrm", true),
        ("quaternius_KnightCharacter.glb", false),
    ] {
        let path = dir.join("avatars").join(file);
        let avatar = selftouch::io::read_avatar_path(&path).expect("read");
        for (i, image) in avatar.images.iter().enumerate() {
            let img = selftouch::render::decode_image(image, &format!("{file} image {i}"))
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(img.pixels.len(), 4 * (img.width * img.height) as usize);
            if image.bytes.starts_with(&[0xFF, 0xD8]) {
                decoded_jpeg += 1;
            }
        }
        let toons = avatar.materials.iter().filter(|m| m.toon.is_some()).count();
        assert_eq!(toons > 0, want_toon, "{file}: {toons} MToon materials");
        for m in avatar.materials.iter().filter_map(|m| m.toon) {
            assert!(
                (0.0..=1.0).contains(&m.shading_toony)
                    && m.shade_color.iter().all(|c| c.is_finite())
            );
        }
    }
    assert!(decoded_jpeg >= 1, "no JPEG among the test avatars' images");
    // And the renderer takes Godette's textures without warnings.
    let Some((device, queue)) = gpu_or_skip() else {
        return;
    };
    let avatar =
        selftouch::io::read_avatar_path(&dir.join("avatars/godot-vrm_Godette_vrm_v4.vrm")).unwrap();
    let mut r = Renderer::new(&device, &queue, wgpu::TextureFormat::Rgba8UnormSrgb);
    let id = r.add_avatar(&AvatarGpuInput::from_avatar(&avatar).unwrap());
    let warnings = r.load_avatar_textures(id, &avatar).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let img = render_to_image(&mut r, &device, &queue, 64, 64, &camera()).unwrap();
    // Not just the background: some pixel differs from the top-left one.
    assert!(img.chunks(4).any(|p| p[..3] != img[..3]));
}
