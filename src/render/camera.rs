//! [`Camera`]: an orbit camera (pure maths, no GPU) and [`View`], the plain
//! matrices the renderer draws with (also what a WebXR frame hands over).

use glam::{Mat4, Vec3};

/// The matrices of one rendered view.
///
/// `clip_from_world = clip_from_view · view_from_world`; clip space is wgpu's
/// (x, y in −1..1 with +y up, depth 0..1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// World (metres) → eye frame (right-handed, looking down −Z).
    pub view_from_world: Mat4,
    /// Eye frame → clip space (depth 0..1).
    pub clip_from_view: Mat4,
    /// Eye position in world space, metres.
    pub eye_ws: Vec3,
}

impl View {
    /// Builds a view from a WebXR-style pair: the eye's world pose
    /// (`world_from_view`, rigid) and a projection with depth 0..1.
    ///
    /// Identity: `from_pose(v.view_from_world.inverse(), p).view_from_world == v.view_from_world`.
    pub fn from_pose(world_from_view: Mat4, clip_from_view: Mat4) -> Self {
        Self {
            view_from_world: world_from_view.inverse(),
            clip_from_view,
            eye_ws: world_from_view.w_axis.truncate(),
        }
    }

    /// `clip_from_view · view_from_world`.
    pub fn clip_from_world(&self) -> Mat4 {
        self.clip_from_view * self.view_from_world
    }
}

/// Right-handed look-at: the eye frame has the eye at the origin, looking
/// down −Z towards `target`, with `up` projected to +Y.
///
/// Identity: `look_at_rh(eye, target, up) · eye = 0` and `target` maps to
/// `(0, 0, −|target − eye|)`. Precondition: `target ≠ eye`, `up` not parallel
/// to the viewing direction (else the result is not finite).
pub fn look_at_rh(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        glam::Vec4::new(s.x, u.x, -f.x, 0.0),
        glam::Vec4::new(s.y, u.y, -f.y, 0.0),
        glam::Vec4::new(s.z, u.z, -f.z, 0.0),
        glam::Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// Right-handed perspective projection with depth 0..1 (wgpu / WebGPU):
/// `fov_y` radians, `aspect` = width / height, planes in metres
/// (`0 < near < far`).
///
/// Identity: a point at view depth `−near` maps to NDC z = 0, at `−far` to 1;
/// a point at `(0, d·tan(fov_y/2), −d)` maps to NDC y = 1.
pub fn perspective_rh(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let h = 1.0 / (0.5 * fov_y).tan();
    let w = h / aspect;
    let r = far / (near - far);
    Mat4::from_cols(
        glam::Vec4::new(w, 0.0, 0.0, 0.0),
        glam::Vec4::new(0.0, h, 0.0, 0.0),
        glam::Vec4::new(0.0, 0.0, r, -1.0),
        glam::Vec4::new(0.0, 0.0, r * near, 0.0),
    )
}

/// An orbit camera around `target`.
///
/// The eye sits at `target + distance · (cos pitch · sin yaw, sin pitch,
/// cos pitch · cos yaw)`: yaw 0, pitch 0 looks from +Z towards −Z (the
/// generated avatars face +Z, so that is a front view); positive pitch looks
/// down from above. Up is +Y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Point looked at, world space, metres.
    pub target: Vec3,
    /// Rotation about +Y, radians.
    pub yaw: f32,
    /// Elevation, radians, kept within ±[`Camera::MAX_PITCH`] by the helpers.
    pub pitch: f32,
    /// Eye–target distance, metres (> 0).
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Width / height of the viewport.
    pub aspect: f32,
    /// Near plane, metres (> 0).
    pub near: f32,
    /// Far plane, metres (> near).
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            target: Vec3::new(0.0, 1.0, 0.0),
            yaw: 0.0,
            pitch: 0.15,
            distance: 3.5,
            fov_y: 40f32.to_radians(),
            aspect: 1.0,
            near: 0.05,
            far: 100.0,
        }
    }
}

impl Camera {
    /// Largest |pitch| the helpers allow, radians (just short of the pole,
    /// where `look_at` with +Y up degenerates).
    pub const MAX_PITCH: f32 = 1.55;
    /// Smallest distance [`Camera::zoom`] allows, metres.
    pub const MIN_DISTANCE: f32 = 0.05;
    /// Largest distance [`Camera::zoom`] allows, metres.
    pub const MAX_DISTANCE: f32 = 500.0;

    /// Unit vector from the target to the eye.
    pub fn eye_direction(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Eye position, world space, metres.
    pub fn eye(&self) -> Vec3 {
        self.target + self.distance * self.eye_direction()
    }

    /// World → eye frame (right-handed look-at, +Y up).
    pub fn view_from_world(&self) -> Mat4 {
        look_at_rh(self.eye(), self.target, Vec3::Y)
    }

    /// Perspective projection, depth 0..1 (wgpu convention).
    pub fn clip_from_view(&self) -> Mat4 {
        perspective_rh(self.fov_y, self.aspect.max(1e-6), self.near, self.far)
    }

    /// `clip_from_view · view_from_world`: the target maps to clip (0, 0).
    pub fn view_proj(&self) -> Mat4 {
        self.clip_from_view() * self.view_from_world()
    }

    /// The [`View`] the renderer draws with.
    pub fn view(&self) -> View {
        View {
            view_from_world: self.view_from_world(),
            clip_from_view: self.clip_from_view(),
            eye_ws: self.eye(),
        }
    }

    /// Mouse orbit: a drag of (`dx_px`, `dy_px`) pixels turns the camera by
    /// `radians_per_px` per pixel (dragging right turns the scene right,
    /// dragging down raises the eye). Distance and target are unchanged.
    pub fn orbit(&mut self, dx_px: f32, dy_px: f32, radians_per_px: f32) {
        self.yaw = (self.yaw - dx_px * radians_per_px).rem_euclid(std::f32::consts::TAU);
        self.pitch = (self.pitch + dy_px * radians_per_px).clamp(-Self::MAX_PITCH, Self::MAX_PITCH);
    }

    /// Wheel zoom: `steps` > 0 moves closer, each step dividing the distance
    /// by 1.1; clamped to [`Camera::MIN_DISTANCE`]..[`Camera::MAX_DISTANCE`].
    pub fn zoom(&mut self, steps: f32) {
        self.distance =
            (self.distance * 1.1f32.powf(-steps)).clamp(Self::MIN_DISTANCE, Self::MAX_DISTANCE);
    }

    /// Pan: moves the target in the view plane so that the point under the
    /// cursor follows a drag of (`dx_px`, `dy_px`) pixels (y down, screen
    /// convention) in a viewport `viewport_height_px` tall.
    pub fn pan(&mut self, dx_px: f32, dy_px: f32, viewport_height_px: f32) {
        if viewport_height_px <= 0.0 {
            return;
        }
        // World metres per pixel at the target's depth.
        let m_per_px = 2.0 * self.distance * (0.5 * self.fov_y).tan() / viewport_height_px;
        let forward = -self.eye_direction();
        let right = forward.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        self.target += (-dx_px * right + dy_px * up) * m_per_px;
    }

    /// Points the camera at the centre of the box `min..max` (metres) and
    /// sets the distance so that its bounding sphere fits the vertical and
    /// horizontal field of view. Angles are kept.
    pub fn frame_bounds(&mut self, min: Vec3, max: Vec3) {
        let radius = 0.5 * (max - min).length();
        self.target = 0.5 * (min + max);
        let half_fov = 0.5
            * self
                .fov_y
                .min(2.0 * ((0.5 * self.fov_y).tan() * self.aspect).atan());
        self.distance = (radius / half_fov.sin()).clamp(Self::MIN_DISTANCE, Self::MAX_DISTANCE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ndc(m: Mat4, p: Vec3) -> Vec3 {
        m.project_point3(p)
    }

    #[test]
    fn perspective_closed_form() {
        // Near plane → depth 0, far plane → depth 1, top of the frustum at
        // distance d → NDC y = 1, right edge → NDC x = 1 (x scaled by aspect).
        let (fov, aspect, n, f) = (1.0f32, 2.0, 0.1, 50.0);
        let p = perspective_rh(fov, aspect, n, f);
        assert!(p.project_point3(Vec3::new(0.0, 0.0, -n)).z.abs() < 1e-6);
        assert!((p.project_point3(Vec3::new(0.0, 0.0, -f)).z - 1.0).abs() < 1e-5);
        let d = 3.0;
        let t = (0.5 * fov).tan();
        assert!((p.project_point3(Vec3::new(0.0, d * t, -d)).y - 1.0).abs() < 1e-5);
        assert!((p.project_point3(Vec3::new(d * t * aspect, 0.0, -d)).x - 1.0).abs() < 1e-5);
    }

    #[test]
    fn look_at_closed_form() {
        // The eye goes to the origin, the target to −Z at its distance, and
        // the matrix is rigid (orthonormal rotation part).
        let (eye, target) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.5, 0.0));
        let m = look_at_rh(eye, target, Vec3::Y);
        assert!(m.transform_point3(eye).length() < 1e-5);
        let t = m.transform_point3(target);
        assert!((t - Vec3::new(0.0, 0.0, -(target - eye).length())).length() < 1e-5);
        let r = glam::Mat3::from_mat4(m);
        assert!((r * r.transpose()).abs_diff_eq(glam::Mat3::IDENTITY, 1e-5));
        // +Y stays up: a point above the target has positive eye-frame y.
        assert!(m.transform_point3(target + Vec3::Y).y > t.y);
    }

    #[test]
    fn target_maps_to_screen_centre() {
        // The look-at puts the target on the optical axis, so it projects to
        // NDC x = y = 0 for any angles, and its depth lies strictly in 0..1.
        for &(yaw, pitch) in &[(0.0, 0.0), (1.0, 0.5), (-2.5, -1.2), (3.0, 1.5)] {
            let c = Camera {
                yaw,
                pitch,
                target: Vec3::new(0.3, 1.2, -0.7),
                aspect: 1.6,
                ..Camera::default()
            };
            let p = ndc(c.view_proj(), c.target);
            assert!(p.x.abs() < 1e-5 && p.y.abs() < 1e-5, "{p:?}");
            assert!(p.z > 0.0 && p.z < 1.0);
        }
    }

    #[test]
    fn front_view_and_up() {
        // yaw = pitch = 0: eye on +Z; a point above the target projects above
        // the centre, a point at +X (the avatar's left, camera's right) right.
        let c = Camera {
            pitch: 0.0,
            ..Camera::default()
        };
        assert!((c.eye() - (c.target + Vec3::Z * c.distance)).length() < 1e-6);
        let m = c.view_proj();
        assert!(ndc(m, c.target + Vec3::Y * 0.1).y > 0.0);
        assert!(ndc(m, c.target + Vec3::X * 0.1).x > 0.0);
    }

    #[test]
    fn orbit_keeps_distance_and_target() {
        let mut c = Camera::default();
        let t = c.target;
        for i in 0..50 {
            c.orbit(37.0 - i as f32, 13.0 * (i % 3) as f32 - 10.0, 0.01);
            assert!(((c.eye() - c.target).length() - c.distance).abs() < 1e-4);
            assert_eq!(c.target, t);
            assert!(c.pitch.abs() <= Camera::MAX_PITCH);
        }
    }

    #[test]
    fn zoom_is_geometric_and_clamped() {
        let mut c = Camera {
            distance: 2.0,
            ..Camera::default()
        };
        c.zoom(1.0);
        assert!((c.distance - 2.0 / 1.1).abs() < 1e-6);
        c.zoom(-2.0);
        assert!((c.distance - 2.0 * 1.1).abs() < 1e-5);
        c.zoom(1e4);
        assert_eq!(c.distance, Camera::MIN_DISTANCE);
    }

    #[test]
    fn pan_moves_target_in_view_plane_by_pixels() {
        // A drag of h/2 pixels at the target's depth covers half the visible
        // height: distance · tan(fov/2) metres; and it is perpendicular to
        // the viewing direction.
        let mut c = Camera {
            yaw: 0.7,
            pitch: 0.3,
            ..Camera::default()
        };
        let (t0, dir) = (c.target, c.eye_direction());
        c.pan(0.0, 300.0, 600.0);
        let d = c.target - t0;
        assert!(d.dot(dir).abs() < 1e-5);
        assert!((d.length() - c.distance * (0.5 * c.fov_y).tan()).abs() < 1e-4);
        // Dragging down moves the target up (content follows the cursor down).
        assert!(d.y > 0.0);
        // The original target now projects below the centre by half the
        // screen: NDC y = −1.
        let p = ndc(c.view_proj(), t0);
        assert!((p.y + 1.0).abs() < 1e-3, "{p:?}");
    }

    #[test]
    fn frame_bounds_fits_sphere() {
        let mut c = Camera {
            aspect: 0.5,
            ..Camera::default()
        };
        let (min, max) = (Vec3::new(-0.5, 0.0, -0.2), Vec3::new(0.5, 1.8, 0.2));
        c.frame_bounds(min, max);
        // Every box corner projects inside the NDC square.
        for i in 0..8 {
            let p = Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            );
            let q = ndc(c.view_proj(), p);
            assert!(q.x.abs() <= 1.0 && q.y.abs() <= 1.0, "{q:?}");
        }
    }

    #[test]
    fn view_from_pose_round_trips() {
        let c = Camera {
            yaw: 0.4,
            pitch: 0.2,
            ..Camera::default()
        };
        let v = View::from_pose(c.view_from_world().inverse(), c.clip_from_view());
        assert!(v.view_from_world.abs_diff_eq(c.view_from_world(), 1e-5));
        assert!((v.eye_ws - c.eye()).length() < 1e-4);
    }
}
