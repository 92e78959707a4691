//! From particles to a painted canvas: the camera's view of the surface, stroke paths traced along
//! the flow (turned as a painter turns them) and projected to the screen, contour lines along the
//! silhouettes, brushes, the canvas with its ground and backdrop, and the compositor that sweeps
//! the strokes into colour, paint height and stroke ids; and a uv layer's pattern map looked up
//! with the mesh's UVs at the points the camera sees.

pub mod brush;
pub mod canvas;
pub mod compositor;
pub mod contour;
pub mod direction;
/// The compositor's lanes; crate-private because the AVX2 build is sound only behind detection.
mod lanes;
pub mod marks;
pub mod pattern;
mod raster;
pub mod stroke;
pub mod view;
