//! The pinhole camera: world → camera → pixel, and automatic three-quarter framing of a model.

use glam::{Mat4, Vec2, Vec3, Vec4};

/// A perspective camera. Camera space is right-handed, looking down −z (OpenGL convention);
/// pixel space has its origin at the top-left corner, y down, pixel centres at +0.5.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    /// World position of the eye.
    pub eye: Vec3,
    /// World point looked at.
    pub target: Vec3,
    /// World up; the image's up is its part across the view direction.
    pub up: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// World → camera (rows: right, up, backward; the eye at the origin).
    pub fn view(&self) -> Mat4 {
        let (r, u, b) = self.basis();
        Mat4::from_cols(
            Vec4::new(r.x, u.x, b.x, 0.0),
            Vec4::new(r.y, u.y, b.y, 0.0),
            Vec4::new(r.z, u.z, b.z, 0.0),
            Vec4::new(-r.dot(self.eye), -u.dot(self.eye), -b.dot(self.eye), 1.0),
        )
    }

    /// Camera → clip, OpenGL convention (depth −1..1 between `near` and `far`).
    pub fn projection(&self, near: f32, far: f32) -> Mat4 {
        let f = 1.0 / (0.5 * self.fov_y).tan();
        let aspect = self.width as f32 / self.height as f32;
        Mat4::from_cols(
            Vec4::new(f / aspect, 0.0, 0.0, 0.0),
            Vec4::new(0.0, f, 0.0, 0.0),
            Vec4::new(0.0, 0.0, (far + near) / (near - far), -1.0),
            Vec4::new(0.0, 0.0, 2.0 * far * near / (near - far), 0.0),
        )
    }

    /// Focal length in pixels.
    pub fn focal(&self) -> f32 {
        0.5 * self.height as f32 / (0.5 * self.fov_y).tan()
    }

    /// Unit camera axes in world space: right, up, backward (toward the viewer).
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let back = (self.eye - self.target).normalize();
        let right = self.up.cross(back).normalize();
        (right, back.cross(right), back)
    }

    /// The axes and focal length worked out once, for work that projects or casts many times.
    pub fn lens(&self) -> Lens {
        let (right, up, back) = self.basis();
        Lens {
            eye: self.eye,
            right,
            up,
            back,
            focal: self.focal(),
            half: Vec2::new(0.5 * self.width as f32, 0.5 * self.height as f32),
        }
    }

    /// World point → (pixel position, depth along the view axis in world units). Depth ≤ 0 is behind the eye.
    pub fn project(&self, p: Vec3) -> (Vec2, f32) {
        self.lens().project(p)
    }

    /// Unit world direction of the ray through pixel position `px`.
    pub fn ray(&self, px: Vec2) -> Vec3 {
        self.lens().ray(px)
    }

    /// A three-quarter view of `points`: the camera turned `azimuth_deg` about `up` from `front`,
    /// raised `elevation_deg`, at the distance where the model fills `fill` of the frame height
    /// (or width, whichever binds), the model centred in the frame.
    #[allow(clippy::too_many_arguments)]
    pub fn frame(
        points: &[Vec3],
        up: Vec3,
        front: Vec3,
        azimuth_deg: f32,
        elevation_deg: f32,
        fill: f32,
        fov_y_deg: f32,
        width: u32,
        height: u32,
    ) -> Camera {
        let lo = points.iter().copied().fold(Vec3::splat(f32::MAX), Vec3::min);
        let hi = points.iter().copied().fold(Vec3::splat(f32::MIN), Vec3::max);
        let mut target = 0.5 * (lo + hi);
        let side = up.cross(front).normalize();
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        let dir = (front * az.cos() * el.cos() - side * az.sin() * el.cos() + up * el.sin()).normalize();
        let radius = 0.5 * (hi - lo).length().max(1e-6);
        let mut cam = Camera {
            eye: target + dir * radius * 4.0,
            target,
            up,
            fov_y: fov_y_deg.to_radians(),
            width,
            height,
        };
        // The projected extent is nearly inverse to distance: a few fixed-point steps converge.
        for _ in 0..4 {
            let (mut plo, mut phi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
            for p in points {
                let (px, _) = cam.project(*p);
                plo = plo.min(px);
                phi = phi.max(px);
            }
            let span = phi - plo;
            let scale = (span.y / (fill * height as f32)).max(span.x / (fill * width as f32));
            // Re-centre: move the target so the projected box centre lands on the frame centre.
            let (r, u, _) = cam.basis();
            let centre = 0.5 * (plo + phi) - Vec2::new(width as f32, height as f32) * 0.5;
            let dist = (cam.eye - cam.target).length();
            let world_per_px = dist / cam.focal();
            target += r * centre.x * world_per_px - u * centre.y * world_per_px;
            cam.target = target;
            cam.eye = target + dir * dist * scale;
        }
        cam
    }
}

/// A camera's axes and focal length, computed once: a 1280 × 720 frame casts 0.9 M rays and
/// projects about 0.3 M stroke points, and recomputing a tangent and two normalisations for each
/// cost 5% of the frame.
#[derive(Debug, Clone, Copy)]
pub struct Lens {
    /// World position of the eye.
    pub eye: Vec3,
    /// Unit world axis to the image's right.
    pub right: Vec3,
    /// Unit world axis to the image's top.
    pub up: Vec3,
    /// Unit world axis backward, toward the viewer.
    pub back: Vec3,
    /// Focal length in pixels.
    pub focal: f32,
    /// Half the image size in pixels: the principal point.
    pub half: Vec2,
}

impl Lens {
    /// World point → (pixel position, depth along the view axis in world units). Depth ≤ 0 is behind the eye.
    pub fn project(&self, p: Vec3) -> (Vec2, f32) {
        let d = p - self.eye;
        let depth = -d.dot(self.back);
        let f = self.focal / depth.max(1e-9);
        let px = Vec2::new(self.half.x + d.dot(self.right) * f, self.half.y - d.dot(self.up) * f);
        (px, depth)
    }

    /// Unit world direction of the ray through pixel position `px`.
    pub fn ray(&self, px: Vec2) -> Vec3 {
        let x = (px.x - self.half.x) / self.focal;
        let y = (self.half.y - px.y) / self.focal;
        (self.right * x + self.up * y - self.back).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_and_ray_agree() {
        let cam = Camera {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 0.6,
            width: 200,
            height: 100,
        };
        let p = Vec3::new(0.3, -0.2, 0.5);
        let (px, depth) = cam.project(p);
        assert!((depth - 4.5).abs() < 1e-5);
        let d = cam.ray(px);
        let back = cam.eye + d * ((p - cam.eye).length());
        assert!((back - p).length() < 1e-4);
        let (centre, _) = cam.project(Vec3::ZERO);
        assert!((centre - Vec2::new(100.0, 50.0)).length() < 1e-4);
        // The view matrix agrees with the basis; the projection maps the depth range to −1..1.
        let pc = cam.view().transform_point3(p);
        assert!((pc.z + 4.5).abs() < 1e-5);
        let clip = cam.projection(1.0, 10.0) * pc.extend(1.0);
        let ndc_x = clip.x / clip.w;
        assert!((ndc_x - (px.x / 100.0 - 1.0)).abs() < 1e-4);
        let near = cam.projection(1.0, 10.0) * glam::Vec4::new(0.0, 0.0, -1.0, 1.0);
        assert!((near.z / near.w + 1.0).abs() < 1e-5);
        // y up in the world is y down in pixels.
        assert!(cam.project(Vec3::Y * 0.1).0.y < 50.0);
    }

    #[test]
    fn framing_fills_the_requested_fraction() {
        let pts: Vec<Vec3> = (0..=8)
            .flat_map(|i| (0..=8).map(move |j| Vec3::new(i as f32 * 0.1, j as f32 * 0.3, 0.2 * i as f32)))
            .collect();
        let cam = Camera::frame(&pts, Vec3::Y, Vec3::Z, 30.0, 5.0, 0.8, 30.0, 400, 500);
        let ys: Vec<f32> = pts.iter().map(|p| cam.project(*p).0.y).collect();
        let span = ys.iter().cloned().fold(f32::MIN, f32::max) - ys.iter().cloned().fold(f32::MAX, f32::min);
        assert!((span / 500.0 - 0.8).abs() < 0.02, "{span}");
    }
}
