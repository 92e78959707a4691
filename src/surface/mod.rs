//! The model's surface: meshes read from glTF and OBJ or built (the procedural head), placed and
//! assembled into one `Surface` of parts; the BVH that traces rays against it; walks across its
//! triangles.

pub mod geometry;
pub mod head;
pub mod load;
pub mod sdf;
pub mod trace;
pub mod walk;
