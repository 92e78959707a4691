//! The warp from one frame into the next: a pixel of frame t with its depth → the world point it
//! shows → that point carried with the object → where frame t+1 sees it. In f64: unprojecting
//! and projecting again through f32 matrices moved a pixel by up to 2·10⁻⁴ px at 480 × 600.

use glam::{DMat4, DVec2, DVec3, DVec4};

/// A frame's camera as its sidecar gives it, ready to unproject and project. Pixel space has its
/// origin at the top-left corner, y down, pixel centres at +0.5; depth is the distance along the
/// view axis in world units.
#[derive(Debug, Clone, Copy)]
pub struct FrameCamera {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// World → clip (projection × view).
    world_to_clip: DMat4,
    /// Clip → world.
    clip_to_world: DMat4,
    /// The camera's origin, world space.
    eye: DVec3,
    /// The unit view direction (camera −z), world space.
    axis: DVec3,
}

impl FrameCamera {
    /// The camera of world → camera `view` and camera → clip `projection` (OpenGL convention:
    /// camera space looks down −z, the image spans −1..1 in x and y of clip space over w), or
    /// what is wrong with them: a matrix that cannot be inverted, or a projection whose rays
    /// do not run along the view axis.
    pub fn new(view: DMat4, projection: DMat4, width: u32, height: u32) -> Result<FrameCamera, &'static str> {
        let view_to_world = invert(view).ok_or("`view` cannot be inverted")?;
        let world_to_clip = projection * view;
        let clip_to_world = invert(world_to_clip).ok_or("`projection` cannot be inverted")?;
        let origin = view_to_world * DVec4::W;
        let axis = view_to_world.transform_vector3(DVec3::NEG_Z).normalize_or_zero();
        if origin.w.abs() < 1e-12 || axis == DVec3::ZERO {
            return Err("`view` is not an affine world → camera matrix");
        }
        let camera = FrameCamera {
            width,
            height,
            world_to_clip,
            clip_to_world,
            eye: origin.truncate() / origin.w,
            axis,
        };
        let centre = DVec2::new(width as f64, height as f64) * 0.5;
        let (near, ray) = camera.ray(centre);
        if !(near.is_finite() && ray.dot(axis) > 1e-12) {
            return Err(
                "`projection` does not look along the view axis (expected OpenGL's convention, looking down −z)",
            );
        }
        Ok(camera)
    }

    /// A point on the line of sight through pixel position `px` (on the near plane) and the
    /// line's direction, away from the eye, world space.
    fn ray(&self, px: DVec2) -> (DVec3, DVec3) {
        let ndc = DVec2::new(
            2.0 * px.x / self.width as f64 - 1.0,
            1.0 - 2.0 * px.y / self.height as f64,
        );
        let at = |z: f64| {
            let p = self.clip_to_world * DVec4::new(ndc.x, ndc.y, z, 1.0);
            p.truncate() / p.w
        };
        let near = at(-1.0);
        (near, at(0.0) - near)
    }

    /// The world point seen at pixel position `px` at `depth` along the view axis.
    pub fn unproject(&self, px: DVec2, depth: f64) -> DVec3 {
        let (near, ray) = self.ray(px);
        near + ray * ((depth - (near - self.eye).dot(self.axis)) / ray.dot(self.axis))
    }

    /// Where a world point lands: its pixel position and its depth along the view axis; `None`
    /// behind the eye.
    pub fn project(&self, p: DVec3) -> Option<(DVec2, f64)> {
        let clip = self.world_to_clip * p.extend(1.0);
        let depth = (p - self.eye).dot(self.axis);
        if clip.w <= 0.0 || depth <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        let px = DVec2::new(
            0.5 * (ndc.x + 1.0) * self.width as f64,
            0.5 * (1.0 - ndc.y) * self.height as f64,
        );
        Some((px, depth))
    }
}

/// The inverse of `m`, when it has a finite one.
pub fn invert(m: DMat4) -> Option<DMat4> {
    let det = m.determinant();
    let inverse = m.inverse();
    (det.is_finite() && det != 0.0 && inverse.is_finite()).then_some(inverse)
}

/// The motion a point stuck to the object makes from one frame to the next, world space: the
/// next frame's object → world after this frame's world → object.
pub fn object_motion(from: DMat4, to: DMat4) -> DMat4 {
    to * from.inverse()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use glam::{Mat4, Vec2, Vec3};

    /// A 320 × 240 camera at (0.3, 0.2, 2) looking at the origin, with the renderer's matrices.
    fn camera() -> (Camera, FrameCamera) {
        let cam = Camera {
            eye: Vec3::new(0.3, 0.2, 2.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 30f32.to_radians(),
            width: 320,
            height: 240,
        };
        let f64_of = |m: Mat4| m.as_dmat4();
        let frame = FrameCamera::new(f64_of(cam.view()), f64_of(cam.projection(0.5, 4.0)), 320, 240).unwrap();
        (cam, frame)
    }

    #[test]
    fn projecting_matches_the_renderers_camera_and_unprojecting_inverts_it() {
        let (cam, frame) = camera();
        for p in [Vec3::ZERO, Vec3::new(0.2, -0.1, 0.3), Vec3::new(-0.4, 0.3, -0.5)] {
            let (px, depth) = cam.project(p);
            let (got, got_depth) = frame.project(p.as_dvec3()).unwrap();
            assert!((got - px.as_dvec2()).length() < 1e-3, "{p}: {got} vs {px}");
            assert!(
                (got_depth - depth as f64).abs() < 1e-6,
                "{p}: depth {got_depth} vs {depth}"
            );
            let back = frame.unproject(got, got_depth);
            assert!((back - p.as_dvec3()).length() < 1e-9, "{p}: back at {back}");
        }
        // The ray through a pixel centre meets the renderer's ray through it.
        let px = Vec2::new(40.5, 200.5);
        let seen = frame.unproject(px.as_dvec2(), 1.5);
        let along = cam.eye.as_dvec3() + cam.ray(px).as_dvec3() * (seen - cam.eye.as_dvec3()).length();
        assert!((seen - along).length() < 1e-6, "{seen} vs {along}");
        assert!(frame.project(DVec3::new(0.6, 0.4, 4.0)).is_none(), "behind the eye");
    }

    #[test]
    fn a_point_on_a_turning_object_lands_where_the_turn_takes_it() {
        let (cam, frame) = camera();
        // A point at pixel (100.5, 80.5), 1.8 deep, on an object turned 5° about y between frames.
        let px = DVec2::new(100.5, 80.5);
        let p = frame.unproject(px, 1.8);
        let (from, to) = (
            DMat4::from_rotation_y(0.3),
            DMat4::from_rotation_y(0.3 + 5f64.to_radians()),
        );
        let q = object_motion(from, to).transform_point3(p);
        let expected = DMat4::from_rotation_y(5f64.to_radians()).transform_point3(p);
        assert!((q - expected).length() < 1e-12, "{q} vs {expected}");
        let (landed, depth) = frame.project(q).unwrap();
        let (want, want_depth) = cam.project(expected.as_vec3());
        assert!((landed - want.as_dvec2()).length() < 1e-3 && (depth - want_depth as f64).abs() < 1e-6);
        // A camera that orbits with the object sees the point where it was.
        let orbit = DMat4::from_rotation_y(-5f64.to_radians());
        let moved = FrameCamera::new(
            cam.view().as_dmat4() * orbit,
            cam.projection(0.5, 4.0).as_dmat4(),
            320,
            240,
        )
        .unwrap();
        let (still, _) = moved.project(q).unwrap();
        assert!((still - px).length() < 1e-9, "{still} vs {px}");
    }

    #[test]
    fn matrices_that_are_not_a_camera_are_refused() {
        let (cam, _) = camera();
        let (view, projection) = (cam.view().as_dmat4(), cam.projection(0.5, 4.0).as_dmat4());
        assert!(
            FrameCamera::new(DMat4::ZERO, projection, 320, 240)
                .unwrap_err()
                .contains("`view`")
        );
        assert!(
            FrameCamera::new(view, DMat4::ZERO, 320, 240)
                .unwrap_err()
                .contains("`projection`")
        );
        // Looking down +z (a projection with w = +z) puts every pixel behind the eye.
        let flipped = projection * DMat4::from_scale(DVec3::new(1.0, 1.0, -1.0));
        assert!(
            FrameCamera::new(view, flipped, 320, 240)
                .unwrap_err()
                .contains("view axis")
        );
    }
}
