//! Colour and light: the reference colour of each particle under the scene's lights, palettes and
//! colour variation, and the impasto pass that lights the paint's relief.

pub mod color;
pub mod impasto;
pub mod light;
