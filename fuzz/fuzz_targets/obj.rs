//! Bytes as an OBJ file through the OBJ loader and `Surface::assemble`.
#![no_main]

mod common;
mod mesh;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    mesh::load_and_assemble(&common::file("mesh.obj", data));
});
