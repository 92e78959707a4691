//! Whether a camera can see: the scene's check of a placed camera and the check before each frame
//! share it.

use glam::Vec3;

/// What is wrong with a camera at `eye` looking at `target` with `up`, if anything: at its target
/// it looks nowhere, and along `up` its image has no "right" (within 0.5°, where the view turns
/// about the axis at the slightest change).
pub fn view_problem(eye: Vec3, target: Vec3, up: Vec3) -> Option<String> {
    let view = target - eye;
    let scale = eye.abs().max(target.abs()).max_element().max(1.0);
    let Some(dir) = view.try_normalize().filter(|_| view.length() > 1e-6 * scale) else {
        return Some("the camera position is at its target: it looks nowhere".into());
    };
    (dir.cross(up).length() < 0.5f32.to_radians().sin()).then(|| {
        "the camera looks along the up axis, which leaves the image no \"right\": tilt it, or set camera.up to another axis".into()
    })
}
