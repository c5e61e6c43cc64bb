//! A reflected avatar (negative-determinant `world_from_model`, what the
//! WebXR virtual mirror uses) is drawn with its front faces kept: with the
//! camera and light symmetric about the mirror plane, its image is exactly
//! the unreflected image flipped left–right. Without the front-face swap the
//! renderer would cull the outside and show the inside of the far side.
//!
//! Native adapter (lavapipe); no adapter: prints why and skips, except under
//! `CI`, where it fails.
#![cfg(feature = "render")]

use glam::{Mat4, Quat, Vec3};
use selftouch::generate::{build_avatar, Morphology};
use selftouch::geometry::skinning::{inverse_rest_world, skin_matrices};
use selftouch::render::{render_to_image, wgpu, AvatarGpuInput, Camera, Renderer};
use selftouch::{HumanBone, Pose};

const W: u32 = 192;
const H: u32 = 192;

fn gpu_or_skip() -> Option<(wgpu::Device, wgpu::Queue)> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    if std::env::var_os("WGPU_BACKEND").is_none() {
        desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
    }
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .into_iter()
        .min_by_key(|a| (a.get_info().backend != wgpu::Backend::Vulkan) as u8);
    let Some(adapter) = adapter else {
        if std::env::var_os("CI").is_some() {
            panic!("render_mirror: no wgpu adapter (CI is set, so this fails)");
        }
        eprintln!("render_mirror: SKIPPED: no wgpu adapter (mesa-vulkan-drivers + libvulkan1)");
        return None;
    };
    let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("render_mirror"),
        required_limits: limits,
        ..Default::default()
    }))
    .expect("device with WebGL2 limits");
    Some((device, queue))
}

#[test]
fn a_reflected_avatar_is_the_flipped_image() {
    let Some((device, queue)) = gpu_or_skip() else {
        return;
    };
    let avatar = build_avatar(&Morphology::preset("ogre").unwrap(), "ogre");
    // Bend the left elbow up so the avatar is not left–right symmetric.
    let sk = &avatar.skeleton;
    let mut pose = Pose::rest(sk);
    let e = HumanBone::LeftLowerArm.index();
    pose.local_rotations[e] = Quat::from_rotation_z(1.4) * pose.local_rotations[e];
    let mut world = vec![glam::Affine3A::IDENTITY; sk.len()];
    sk.world_transforms(&pose, &mut world);
    let mut skin = vec![glam::Affine3A::IDENTITY; sk.len()];
    skin_matrices(&world, &inverse_rest_world(sk), &mut skin);
    let skin: Vec<Mat4> = skin.iter().map(|m| Mat4::from(*m)).collect();

    let mut r = Renderer::new(&device, &queue, wgpu::TextureFormat::Rgba8UnormSrgb);
    // Symmetric about x = 0: light in the y–z plane, no (checkered) floor,
    // camera on the z axis (yaw 0).
    r.settings.light_dir_ws = Vec3::new(0.0, 1.0, 0.6);
    r.settings.floor = false;
    let id = r.add_avatar(&AvatarGpuInput::from_avatar(&avatar).unwrap());
    let camera = Camera {
        target: Vec3::new(0.0, 1.1, 0.0),
        yaw: 0.0,
        pitch: 0.1,
        distance: 4.5,
        aspect: 1.0,
        ..Camera::default()
    };
    let mut shot = |world_from_model: Mat4| {
        r.set_avatar_pose(id, world_from_model, &skin).unwrap();
        render_to_image(&mut r, &device, &queue, W, H, &camera).unwrap()
    };
    let plain = shot(Mat4::IDENTITY);
    let reflected = shot(Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)));
    let diff = |flip: bool| {
        let mut s = 0u64;
        for y in 0..H as usize {
            for x in 0..W as usize {
                let xb = if flip { W as usize - 1 - x } else { x };
                let (i, j) = (4 * (y * W as usize + x), 4 * (y * W as usize + xb));
                for c in 0..3 {
                    s += (reflected[i + c] as i32 - plain[j + c] as i32).unsigned_abs() as u64;
                }
            }
        }
        s as f64 / (3 * W * H) as f64
    };
    let (flipped, straight) = (diff(true), diff(false));
    eprintln!("render_mirror: reflected vs plain flipped {flipped:.3}, unflipped {straight:.3}");
    // The reflection identity holds up to rasterisation ties on edges.
    assert!(flipped < 0.5, "reflected ≠ flipped plain: {flipped}");
    // And the raised forearm moved sides: the unflipped images differ.
    assert!(
        straight > 4.0 * flipped.max(0.05),
        "{straight} vs {flipped}"
    );
}
