//! Frame time of the renderer on a native adapter (lavapipe on a machine
//! without a GPU), for 1 and 8 avatars side by side, with overlays.
//!
//! Run: `cargo run --release --features render --example render_bench`
//! (`-- WIDTH HEIGHT FRAMES` to change the defaults 1280 720 40). Each frame
//! poses every avatar (skin upload), replaces the overlays, records the
//! scene into an offscreen texture, submits and waits for the GPU (no
//! read-back). Prints the median and 90th percentile per scene size.
//!
//! Kept beside the criterion benches (the top level is fixed); an example
//! rather than a criterion bench because one sample is a whole GPU frame.

use std::time::Instant;

use glam::{Affine3A, Mat4, Quat, Vec3};
use selftouch::generate::{build_avatar, Morphology};
use selftouch::geometry::skinning::{inverse_rest_world, skin_matrices};
use selftouch::render::overlay::contact_color;
use selftouch::render::{wgpu, AvatarGpuInput, Camera, Overlays, Renderer};
use selftouch::{HumanBone, Pose};

fn device() -> (wgpu::Device, wgpu::Queue, String) {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    if std::env::var_os("WGPU_BACKEND").is_none() {
        desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
    }
    let instance = wgpu::Instance::new(desc);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    adapters.sort_by_key(|a| (a.get_info().backend != wgpu::Backend::Vulkan) as u8);
    let adapter = adapters
        .into_iter()
        .next()
        .expect("no wgpu adapter (install mesa-vulkan-drivers for lavapipe)");
    let info = adapter.get_info();
    let label = format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type);
    let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
    let (d, q) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("render_bench"),
        required_features: wgpu::Features::empty(),
        required_limits: limits,
        experimental_features: Default::default(),
        memory_hints: Default::default(),
        trace: Default::default(),
    }))
    .expect("device");
    (d, q, label)
}

fn main() {
    let args: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (w, h, frames) = (
        *args.first().unwrap_or(&1280),
        *args.get(1).unwrap_or(&720),
        *args.get(2).unwrap_or(&40) as usize,
    );
    let (device, queue, label) = device();
    println!("adapter: {label}; {w}×{h}, {frames} frames per scene");
    let avatar = build_avatar(&Morphology::preset("ogre").expect("preset"), "ogre");
    let input = AvatarGpuInput::from_avatar(&avatar).expect("convert");
    let sk = &avatar.skeleton;
    let inv_rest = inverse_rest_world(sk);
    let triangles: usize = input.meshes.iter().map(|m| m.indices.len() / 3).sum();
    println!(
        "avatar: generated ogre, {} joints, {triangles} triangles",
        sk.len()
    );
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("bench target"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    for n in [1usize, 8] {
        let mut r = Renderer::new(&device, &queue, format);
        let ids: Vec<_> = (0..n).map(|_| r.add_avatar(&input)).collect();
        let mut camera = Camera {
            aspect: w as f32 / h as f32,
            ..Camera::default()
        };
        let span = 0.9 * (n as f32 - 1.0);
        camera.frame_bounds(
            Vec3::new(-0.5 * span - 0.6, 0.0, -0.3),
            Vec3::new(0.5 * span + 0.6, 2.0, 0.3),
        );
        let mut pose = Pose::rest(sk);
        let mut world = vec![Affine3A::IDENTITY; sk.len()];
        let mut skin = vec![Affine3A::IDENTITY; sk.len()];
        let mut skin4 = vec![Mat4::IDENTITY; sk.len()];
        let mut overlays = Overlays::default();
        let mut times = Vec::with_capacity(frames);
        for f in 0..frames + 3 {
            let t0 = Instant::now();
            overlays.clear();
            for (k, &id) in ids.iter().enumerate() {
                let e = HumanBone::LeftLowerArm.index();
                pose.local_rotations[e] =
                    Quat::from_rotation_z(0.02 * (f + 7 * k) as f32) * sk.rest_local[e].rotation;
                sk.world_transforms(&pose, &mut world);
                skin_matrices(&world, &inv_rest, &mut skin);
                for (o, m) in skin4.iter_mut().zip(&skin) {
                    *o = Mat4::from(*m);
                }
                let x = -0.5 * span + 0.9 * k as f32;
                r.set_avatar_pose(id, Mat4::from_translation(Vec3::X * x), &skin4)
                    .expect("pose");
                // Overlays like the page's: 20 capsules, 10 targets with arrows.
                for c in 0..20 {
                    let a = Vec3::new(x, 0.1 + 0.08 * c as f32, 0.1);
                    overlays.add_capsule_wireframe(
                        a,
                        a + Vec3::X * 0.1,
                        0.04,
                        contact_color(0.005 * c as f32),
                        12,
                    );
                }
                for t in 0..10 {
                    let p = Vec3::new(x + 0.2, 0.8 + 0.05 * t as f32, 0.25);
                    overlays.points.push((p, 0.015, [1.0, 0.85, 0.1, 1.0]));
                    overlays.add_arrow(
                        p,
                        p + Vec3::new(-0.1, 0.05, 0.0),
                        [1.0, 0.85, 0.1, 1.0],
                        0.03,
                    );
                }
                overlays.add_sphere_surface(
                    Vec3::new(x, 1.75, 0.0),
                    0.12,
                    [1.0, 0.1, 0.1, 0.3],
                    16,
                );
            }
            r.set_overlays(&overlays);
            let mut enc = device.create_command_encoder(&Default::default());
            r.render(&mut enc, &view, w, h, &camera);
            let index = queue.submit([enc.finish()]);
            device
                .poll(wgpu::PollType::Wait {
                    submission_index: Some(index),
                    timeout: None,
                })
                .expect("poll");
            if f >= 3 {
                times.push(t0.elapsed().as_secs_f64() * 1e3);
            }
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let p90 = times[(times.len() * 9 / 10).min(times.len() - 1)];
        println!(
            "{n} avatar(s): median {median:.1} ms/frame, p90 {p90:.1} ms ({} overlay lines, {} points, {} surface triangles)",
            overlays.lines.len(),
            overlays.points.len(),
            overlays.surfaces.len()
        );
    }
}
