//! What the mesh targets share: the mesh half of a render.

/// The mesh half of a render: load, then assemble into one surface and build its topology.
pub fn load_and_assemble(path: &std::path::Path) {
    if let Ok(items) = impasto::surface::load::load_mesh_file(path) {
        let surface = impasto::surface::geometry::Surface::assemble(items);
        let _ = impasto::field::flow::Topology::new(&surface);
    }
}
