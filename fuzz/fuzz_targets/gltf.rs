//! Bytes as a glTF asset through the glTF loader and `Surface::assemble`: binary GLB when they
//! start with the GLB magic, JSON `.gltf` otherwise (buffers then come from data URIs, or are
//! missing files).
#![no_main]

mod common;
mod mesh;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let name = if data.starts_with(b"glTF") {
        "mesh.glb"
    } else {
        "mesh.gltf"
    };
    mesh::load_and_assemble(&common::file(name, data));
});
