//! Helpers shared by the benchmarks.

use std::path::Path;

use impasto::surface::geometry::Surface;

/// The real head scan `../shared/meshes/snowden.obj` (109k triangles), or `None` with a note when
/// the shared folder is absent, so the benchmarks skip rather than fail.
pub fn snowden() -> Option<Surface> {
    shared_mesh("snowden.obj")
}

/// A mesh of `../shared/meshes` (`None`, with a note, when absent).
pub fn shared_mesh(name: &str) -> Option<Surface> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/meshes")
        .join(name);
    match impasto::surface::load::load_mesh_file(&path) {
        Ok(items) => Some(Surface::assemble(items)),
        Err(e) => {
            eprintln!("skipped: {e}");
            None
        }
    }
}
