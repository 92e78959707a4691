//! Loading the real meshes in `../shared/meshes` (skipped when that folder is absent, required in CI).

mod common;

use glam::Vec3;
use impasto::surface::geometry::Surface;
use impasto::surface::load::load_mesh_file;

fn surface(name: &str) -> Option<Surface> {
    let path = common::mesh(name)?;
    Some(Surface::assemble(
        load_mesh_file(&path).unwrap_or_else(|e| panic!("{e}")),
    ))
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

#[test]
fn obj_snowden_bust_without_normals() {
    let Some(s) = surface("snowden.obj") else { return };
    assert_eq!(s.triangles.len(), 109_259);
    assert_eq!(s.positions.len(), s.normals.len());
    assert_eq!(s.parts.len(), 1);
    let (lo, hi) = s.bounds();
    assert!(close(lo, Vec3::new(-2.558, -5.906, -3.044), 2e-3) && close(hi, Vec3::new(3.857, 3.352, 2.161), 2e-3));
    // Normals were computed (the file has none) and are unit length.
    assert!(s.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
}

#[test]
fn obj_quads_are_triangulated_and_uvs_kept() {
    let Some(s) = surface("suzanne.obj") else { return };
    // 500 faces give 968 triangles; the two at lines 1170 and 1171 share their corners (a fin
    // wound both ways), so one is dropped as a duplicate.
    assert_eq!(s.triangles.len(), 967);
    assert_eq!(s.duplicate_triangles, 1);
    let Some(spot) = surface("spot.obj") else { return };
    assert_eq!(spot.triangles.len(), 5856);
    assert_eq!(spot.uvs.len(), spot.positions.len());
}

#[test]
fn gltf_multi_part_with_node_transforms() {
    let Some(path) = common::mesh("flight_helmet/FlightHelmet.gltf") else {
        return;
    };
    let items = load_mesh_file(&path).unwrap();
    assert_eq!(items.len(), 6, "six nodes with a mesh each");
    let s = Surface::assemble(items);
    assert_eq!(s.parts.len(), 6);
    assert_eq!(s.triangles.len(), 94_722);
    let (lo, hi) = s.bounds();
    assert!(close(lo, Vec3::new(-0.2036, -2.1e-5, -0.1715), 1e-3), "{lo}");
    assert!(close(hi, Vec3::new(0.1629, 0.716, 0.2), 1e-3), "{hi}");
    assert!(
        s.parts.iter().all(|p| p.texture.is_some()),
        "base colour textures are kept"
    );
}

#[test]
fn glb_head_scan_uses_its_node_transform() {
    let Some(s) = surface("LeePerrySmith.glb") else { return };
    assert_eq!(s.triangles.len(), 17_684);
    let (lo, hi) = s.bounds();
    assert!(close(lo, Vec3::new(-4.276, -3.973, -2.59), 2e-3), "{lo}");
    assert!(close(hi, Vec3::new(4.276, 3.973, 2.59), 2e-3), "{hi}");
}

#[test]
fn gltf_unwelded_suzanne() {
    let Some(s) = surface("suzanne_gltf/Suzanne.gltf") else {
        return;
    };
    assert_eq!(s.triangles.len(), 3936);
    assert_eq!(s.positions.len(), 11_808);
    // Flow welds by position: 2,012 distinct positions.
    let topo = impasto::field::flow::Topology::new(&s);
    assert_eq!(topo.positions.len(), 2012);
}
