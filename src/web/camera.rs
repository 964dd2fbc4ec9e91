//! Orbit camera of the web viewer (glam, every target, tested natively).
//!
//! World frame of the models: z up, x anterior (the body faces +x), y to the body's left, millimetres.
//! The camera orbits a target point: `yaw_rad` turns about +z (0 puts the eye on +x, in front of the body),
//! `pitch_rad` lifts the eye above the horizontal plane (+90 deg looks straight down). Projection is wgpu's
//! clip space (right-handed view, depth in [0, 1]).
//!
//! Screen quantities at the interface are CSS pixels; the renderer's surface size is
//! `css * device_pixel_ratio`, see [`Camera::physical_size`].

use glam::{Mat4, Vec3, Vec4};

/// Vertical field of view.
const FOV_Y_RAD: f32 = 30.0 * std::f32::consts::PI / 180.0;
/// Radians of orbit per CSS pixel of drag.
const ORBIT_RAD_PER_PX: f32 = 0.008;
/// Margin around fitted spheres and boxes (1 = touching the viewport's edge).
const FIT_MARGIN: f32 = 1.08;

/// The five standard views of the viewer's toolbar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StandardView {
    /// Eye in front of the body (+x), looking along -x.
    Front,
    /// Eye behind the body (-x), looking along +x.
    Back,
    /// Eye on the body's left (+y), looking along -y.
    Left,
    /// Eye on the body's right (-y), looking along +y.
    Right,
    /// Eye above (+z), looking down, anterior up on the screen.
    Top,
}

impl StandardView {
    /// `front`, `back`, `left`, `right` or `top`.
    pub fn from_name(name: &str) -> Option<StandardView> {
        match name {
            "front" => Some(StandardView::Front),
            "back" => Some(StandardView::Back),
            "left" => Some(StandardView::Left),
            "right" => Some(StandardView::Right),
            "top" => Some(StandardView::Top),
            _ => None,
        }
    }

    /// (yaw, pitch) in radians.
    fn angles_rad(self) -> (f32, f32) {
        use std::f32::consts::{FRAC_PI_2, PI};
        match self {
            StandardView::Front => (0.0, 0.0),
            StandardView::Back => (PI, 0.0),
            StandardView::Left => (FRAC_PI_2, 0.0),
            StandardView::Right => (-FRAC_PI_2, 0.0),
            // Yaw pi while looking down: anterior (+x) up the screen, the body's left on the viewer's left.
            StandardView::Top => (PI, FRAC_PI_2),
        }
    }
}

/// Orbit camera: target, distance, yaw and pitch, and the viewport it projects to.
#[derive(Clone, Debug)]
pub struct Camera {
    target: Vec3,
    distance_mm: f32,
    yaw_rad: f32,
    pitch_rad: f32,
    /// Radius of the scene last fitted; sets the depth range.
    scene_radius_mm: f32,
    css_width: f32,
    css_height: f32,
    device_pixel_ratio: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera::new()
    }
}

impl Camera {
    /// Front view of a 2 m sphere at the origin in a 1x1 CSS px viewport; call [`Camera::resize`] and
    /// [`Camera::fit`].
    pub fn new() -> Camera {
        let mut camera = Camera {
            target: Vec3::ZERO,
            distance_mm: 1.0,
            yaw_rad: 0.0,
            pitch_rad: 0.0,
            scene_radius_mm: 1000.0,
            css_width: 1.0,
            css_height: 1.0,
            device_pixel_ratio: 1.0,
        };
        camera.fit([-1000.0; 3], [1000.0; 3]);
        camera
    }

    /// Sets the viewport in CSS pixels and the device pixel ratio (non-finite or non-positive values are
    /// ignored and the old ones kept).
    pub fn resize(&mut self, css_width: f32, css_height: f32, device_pixel_ratio: f32) {
        if css_width.is_finite() && css_width > 0.0 {
            self.css_width = css_width;
        }
        if css_height.is_finite() && css_height > 0.0 {
            self.css_height = css_height;
        }
        if device_pixel_ratio.is_finite() && device_pixel_ratio > 0.0 {
            self.device_pixel_ratio = device_pixel_ratio;
        }
    }

    /// Viewport in CSS pixels.
    pub fn css_size(&self) -> [f32; 2] {
        [self.css_width, self.css_height]
    }

    /// Surface size in device pixels, at least 1x1, capped at `max_dim` per side.
    pub fn physical_size(&self, max_dim: u32) -> (u32, u32) {
        let side = |css: f32| {
            let px = (css * self.device_pixel_ratio).round();
            (px.max(1.0) as u32).clamp(1, max_dim.max(1))
        };
        (side(self.css_width), side(self.css_height))
    }

    fn aspect(&self) -> f32 {
        self.css_width / self.css_height
    }

    /// Unit vector from the target to the eye.
    fn back_dir(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        Vec3::new(cp * cy, cp * sy, sp)
    }

    /// Screen right in world coordinates (horizontal: orbiting never rolls).
    fn right_dir(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        Vec3::new(-sy, cy, 0.0)
    }

    /// Screen up in world coordinates.
    fn up_dir(&self) -> Vec3 {
        self.back_dir().cross(self.right_dir())
    }

    /// Eye position (mm).
    pub fn eye(&self) -> Vec3 {
        self.target + self.distance_mm * self.back_dir()
    }

    /// The point the camera orbits about (mm).
    pub fn target(&self) -> Vec3 {
        self.target
    }

    /// Eye-to-target distance (mm).
    pub fn distance_mm(&self) -> f32 {
        self.distance_mm
    }

    /// Unit viewing direction (eye to target).
    pub fn forward(&self) -> Vec3 {
        -self.back_dir()
    }

    /// Orbits by a drag of (dx, dy) CSS px: right turns the model to the right, down tips its top toward the
    /// viewer. Pitch stays within +-90 deg.
    pub fn orbit(&mut self, dx_css: f32, dy_css: f32) {
        if !(dx_css.is_finite() && dy_css.is_finite()) {
            return;
        }
        use std::f32::consts::{FRAC_PI_2, PI, TAU};
        self.yaw_rad -= dx_css * ORBIT_RAD_PER_PX;
        self.yaw_rad = (self.yaw_rad + PI).rem_euclid(TAU) - PI;
        self.pitch_rad = (self.pitch_rad + dy_css * ORBIT_RAD_PER_PX).clamp(-FRAC_PI_2, FRAC_PI_2);
    }

    /// World millimetres per CSS pixel at the target's depth.
    fn mm_per_css_px(&self) -> f32 {
        2.0 * self.distance_mm * (FOV_Y_RAD * 0.5).tan() / self.css_height
    }

    /// Pans by a drag of (dx, dy) CSS px: the point under the cursor follows it (at the target's depth).
    pub fn pan(&mut self, dx_css: f32, dy_css: f32) {
        if !(dx_css.is_finite() && dy_css.is_finite()) {
            return;
        }
        let s = self.mm_per_css_px();
        self.target += self.right_dir() * (-dx_css * s) + self.up_dir() * (dy_css * s);
    }

    /// Zooms by `factor`: above 1 moves closer (the model looks `factor` times larger), below 1 away.
    /// Non-finite or non-positive factors are ignored.
    pub fn zoom(&mut self, factor: f32) {
        if !(factor.is_finite() && factor > 0.0) {
            return;
        }
        let min = self.scene_radius_mm * 1e-4;
        let max = self.scene_radius_mm * 1e3;
        self.distance_mm = (self.distance_mm / factor).clamp(min.max(1e-3), max.max(1.0));
    }

    /// Distance at which a sphere of `radius_mm` fills the viewport's shorter side.
    fn distance_for_radius(&self, radius_mm: f32) -> f32 {
        let half_y = FOV_Y_RAD * 0.5;
        let half_x = (half_y.tan() * self.aspect()).atan();
        let half = half_y.min(half_x);
        radius_mm * FIT_MARGIN / half.sin()
    }

    /// Centres the box (mm) and moves the eye so that all of it is in view; keeps the direction.
    /// Degenerate or non-finite boxes leave the camera unchanged.
    pub fn fit(&mut self, min: [f32; 3], max: [f32; 3]) {
        let (lo, hi) = (Vec3::from(min), Vec3::from(max));
        if !(lo.is_finite() && hi.is_finite()) || hi.cmplt(lo).any() {
            return;
        }
        let radius = (0.5 * (hi - lo).length()).max(1.0);
        let centre = 0.5 * (lo + hi);
        self.target = centre;
        self.scene_radius_mm = radius;
        // The nearest eye distance at which every corner lies inside the frustum (with the margin): a
        // corner at (x right, y up, z toward the eye) from the centre needs d >= z + |x| / tan(half fov x),
        // and likewise for y. Never closer than the sphere's radius, so the eye stays outside the box.
        let tan_y = (FOV_Y_RAD * 0.5).tan() / FIT_MARGIN;
        let tan_x = tan_y * self.aspect();
        let (right, up, back) = (self.right_dir(), self.up_dir(), self.back_dir());
        let mut distance = radius * 1.01;
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            ) - centre;
            let z = corner.dot(back);
            distance = distance
                .max(z + corner.dot(right).abs() / tan_x)
                .max(z + corner.dot(up).abs() / tan_y);
        }
        self.distance_mm = distance;
    }

    /// Centres `centre` (mm) and moves the eye so that a sphere of `radius_mm` fills the view; keeps the
    /// direction and the depth range of the scene.
    pub fn look_at(&mut self, centre: [f32; 3], radius_mm: f32) {
        let c = Vec3::from(centre);
        if !(c.is_finite() && radius_mm.is_finite() && radius_mm > 0.0) {
            return;
        }
        self.target = c;
        self.distance_mm = self.distance_for_radius(radius_mm);
    }

    /// Turns to a standard view; keeps target and distance.
    pub fn set_view(&mut self, view: StandardView) {
        let (yaw, pitch) = view.angles_rad();
        self.yaw_rad = yaw;
        self.pitch_rad = pitch;
    }

    /// View matrix (world to right-handed view space).
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, self.up_dir())
    }

    /// Near and far planes (mm): the scene sphere about the target with room for posing.
    fn depth_range(&self) -> (f32, f32) {
        let r = 2.0 * self.scene_radius_mm;
        let near = (self.distance_mm - r)
            .max(self.distance_mm * 0.01)
            .max(1e-3);
        let far = (self.distance_mm + r).max(near * 2.0);
        (near, far)
    }

    /// Projection matrix (wgpu clip space, depth in [0, 1]).
    pub fn proj(&self) -> Mat4 {
        let (near, far) = self.depth_range();
        glam::camera::rh::proj::directx::perspective(FOV_Y_RAD, self.aspect(), near, far)
    }

    /// World to clip space.
    pub fn view_proj(&self) -> Mat4 {
        self.proj() * self.view()
    }

    /// CSS pixel position (origin top left, y down) of a world point, or `None` when it lies outside the
    /// viewport or the depth range.
    pub fn project(&self, point: [f32; 3]) -> Option<[f32; 2]> {
        let clip = self.view_proj() * Vec4::new(point[0], point[1], point[2], 1.0);
        if clip.w.is_nan() || clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        let inside = ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && (0.0..=1.0).contains(&ndc.z);
        if !inside {
            return None;
        }
        Some([
            (ndc.x + 1.0) * 0.5 * self.css_width,
            (1.0 - ndc.y) * 0.5 * self.css_height,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BODY_MIN: [f32; 3] = [-150.0, -300.0, 0.0];
    const BODY_MAX: [f32; 3] = [150.0, 300.0, 1750.0];

    fn fitted(w: f32, h: f32) -> Camera {
        let mut c = Camera::new();
        c.resize(w, h, 2.0);
        c.fit(BODY_MIN, BODY_MAX);
        c
    }

    fn corners(min: [f32; 3], max: [f32; 3]) -> Vec<[f32; 3]> {
        (0..8)
            .map(|i| {
                [
                    if i & 1 == 0 { min[0] } else { max[0] },
                    if i & 2 == 0 { min[1] } else { max[1] },
                    if i & 4 == 0 { min[2] } else { max[2] },
                ]
            })
            .collect()
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    #[test]
    fn front_view_looks_along_minus_x_at_the_body() {
        let mut c = fitted(800.0, 600.0);
        c.set_view(StandardView::Front);
        assert!(close(c.forward(), Vec3::NEG_X), "{:?}", c.forward());
        assert!(c.eye().x > BODY_MAX[0]);
        // The body's left (+y) is on the viewer's right, its head at the top.
        let left = c.project([0.0, 200.0, 875.0]).expect("in view");
        let head = c.project([0.0, 0.0, 1600.0]).expect("in view");
        assert!(left[0] > 400.0, "{left:?}");
        assert!(head[1] < 300.0, "{head:?}");
    }

    #[test]
    fn standard_views_look_along_their_axes() {
        let mut c = fitted(800.0, 600.0);
        for (view, dir) in [
            (StandardView::Back, Vec3::X),
            (StandardView::Left, Vec3::NEG_Y),
            (StandardView::Right, Vec3::Y),
            (StandardView::Top, Vec3::NEG_Z),
        ] {
            c.set_view(view);
            assert!(close(c.forward(), dir), "{view:?}: {:?}", c.forward());
            assert!(c.view().is_finite(), "{view:?}");
        }
        // Top: anterior up the screen.
        c.set_view(StandardView::Top);
        let front = c.project([100.0, 0.0, 875.0]).expect("in view");
        assert!(front[1] < 300.0, "{front:?}");
        assert_eq!(StandardView::from_name("left"), Some(StandardView::Left));
        assert_eq!(StandardView::from_name("side"), None);
    }

    #[test]
    fn target_projects_to_the_viewport_centre() {
        let mut c = fitted(1024.0, 512.0);
        for (dx, dy) in [(0.0, 0.0), (37.0, -12.0), (-300.0, 80.0), (1000.0, 1000.0)] {
            c.orbit(dx, dy);
            let p = c.project(c.target().into()).expect("target in view");
            assert!(
                (p[0] - 512.0).abs() < 1e-2 && (p[1] - 256.0).abs() < 1e-2,
                "{p:?}"
            );
        }
    }

    #[test]
    fn fit_puts_all_bbox_corners_inside_the_viewport() {
        for (w, h) in [(800.0, 600.0), (300.0, 900.0), (1920.0, 200.0)] {
            let mut c = Camera::new();
            c.resize(w, h, 1.5);
            for view in [StandardView::Front, StandardView::Left, StandardView::Top] {
                c.set_view(view);
                c.orbit(23.0, 17.0);
                c.fit(BODY_MIN, BODY_MAX);
                let mut extent = 0.0f32;
                for p in corners(BODY_MIN, BODY_MAX) {
                    let s = c.project(p);
                    let [x, y] =
                        s.unwrap_or_else(|| panic!("{w}x{h} {view:?}: corner {p:?} outside"));
                    extent = extent.max((x / w - 0.5).abs().max((y / h - 0.5).abs()) * 2.0);
                }
                // Tight: the box reaches the margin on some side.
                assert!(
                    extent > 0.85,
                    "{w}x{h} {view:?}: the box spans only {extent}"
                );
            }
        }
    }

    #[test]
    fn pan_moves_the_point_under_the_cursor_with_it() {
        let mut c = fitted(800.0, 600.0);
        let p0 = c.project(c.target().into()).expect("in view");
        let t = c.target();
        c.pan(40.0, -25.0);
        let p1 = c.project(t.into()).expect("in view");
        assert!((p1[0] - p0[0] - 40.0).abs() < 0.05, "{p0:?} {p1:?}");
        assert!((p1[1] - p0[1] + 25.0).abs() < 0.05, "{p0:?} {p1:?}");
    }

    #[test]
    fn zoom_scales_the_image() {
        let mut c = fitted(800.0, 600.0);
        let p = [0.0, 100.0, 875.0];
        let before = c.project(p).expect("in view")[0] - 400.0;
        c.zoom(2.0);
        let after = c.project(p).expect("in view")[0] - 400.0;
        assert!((after / before - 2.0).abs() < 0.05, "{before} {after}");
        let d = c.distance_mm();
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            c.zoom(bad);
        }
        assert_eq!(c.distance_mm(), d);
    }

    #[test]
    fn orbit_keeps_pitch_within_the_poles_and_stays_finite() {
        let mut c = fitted(800.0, 600.0);
        c.orbit(0.0, 1e6);
        assert!(c.view_proj().is_finite());
        assert!(close(c.forward(), Vec3::NEG_Z));
        c.orbit(0.0, -1e6);
        assert!(c.view_proj().is_finite());
        assert!(close(c.forward(), Vec3::Z));
        c.orbit(f32::NAN, 1.0);
        assert!(c.view_proj().is_finite());
    }

    #[test]
    fn look_at_centres_the_point_and_frames_its_sphere() {
        let mut c = fitted(800.0, 600.0);
        let centre = [20.0, -150.0, 400.0];
        c.look_at(centre, 10.0);
        let p = c.project(centre).expect("in view");
        assert!(
            (p[0] - 400.0).abs() < 1e-2 && (p[1] - 300.0).abs() < 1e-2,
            "{p:?}"
        );
        let edge = c.project([20.0, -150.0, 410.0]).expect("in view");
        assert!(edge[1] > 0.0 && edge[1] < 300.0 - 200.0, "{edge:?}");
        // The rest of the body is still within the depth range.
        let clip = c.view_proj() * Vec4::new(-150.0, -150.0, 400.0, 1.0);
        assert!((0.0..=1.0).contains(&(clip.z / clip.w)), "{clip:?}");
    }

    #[test]
    fn points_behind_the_eye_or_off_screen_do_not_project() {
        let c = fitted(800.0, 600.0);
        let behind = c.eye() + (c.eye() - c.target());
        assert_eq!(c.project(behind.into()), None);
        assert_eq!(c.project([0.0, 1e5, 875.0]), None);
    }

    #[test]
    fn physical_size_follows_the_device_pixel_ratio() {
        let mut c = Camera::new();
        c.resize(801.0, 600.0, 1.5);
        assert_eq!(c.physical_size(8192), (1202, 900));
        assert_eq!(c.physical_size(1000), (1000, 900));
        c.resize(0.0, f32::NAN, -1.0);
        assert_eq!(c.css_size(), [801.0, 600.0]);
    }
}
