//! The model's surface, the first stage after the scene.
//!
//! In: mesh files (glTF 2.0 / GLB, OBJ) or the built-in procedural head, and each object's
//! placement (model matrix). Out: one `Surface` in world units (triangles, normals, UVs, vertex
//! colours, parts), the BVH that traces rays against it (`trace::Tracer`), and the triangle
//! `Adjacency` that walks slide on (`walk`).
//!
//! `load` reads files into `MeshData`; `head` builds the head's parts from the SDFs and
//! polygoniser of `sdf`; `geometry` places the meshes and merges them into the `Surface`.

pub mod geometry;
pub mod head;
pub mod load;
pub mod sdf;
pub mod trace;
pub mod walk;
