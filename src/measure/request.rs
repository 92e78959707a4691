//! `impasto measure`'s input: an image measured on the face its flags give, or a scene or mesh
//! rendered and measured on its own face. The flags each kind takes are checked here, once.

use std::path::{Path, PathBuf};

use super::brushwork::{self, Brushwork, Region};
use crate::budget::Budget;
use crate::error::{Error, Result};
use crate::output::{self, alias};
use crate::render::{FrameBuffers, check_frame, render_frame, resolve_within};
use crate::scene::{Input, Scene};

/// What `impasto measure` is given beside its input.
#[derive(Debug, Clone, Default)]
pub struct MeasureRequest {
    /// An image's face as a box `x0, y0, x1, y1` (`--box`).
    pub region: Option<[u32; 4]>,
    /// An image's face as a mask (`--mask`).
    pub mask: Option<PathBuf>,
    /// The face's width in an image, pixels (`--face-width`).
    pub face_width: Option<f32>,
    /// A render's size was given (`--width`, `--height`).
    pub size: (Option<u32>, Option<u32>),
    /// Where a render's face mask goes (`--write-mask`).
    pub write_mask: Option<PathBuf>,
}

/// What `impasto measure` measures.
#[derive(Debug, Clone)]
pub enum Measured {
    /// An image, on the face given.
    Image(Region),
    /// A scene or mesh, rendered and measured on its own face.
    Render,
}

/// The first of some flags that was given.
fn first_given<'a>(flags: &[(&'a str, bool)]) -> Option<&'a str> {
    flags.iter().find(|(_, given)| *given).map(|(flag, _)| *flag)
}

impl MeasureRequest {
    /// What `input` is and how it is measured, refusing a flag that is not for its kind.
    pub fn measured(&self, input: &Path) -> Result<Measured> {
        let ext = input.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        if matches!(ext.as_deref(), Some("png" | "jpg" | "jpeg")) {
            let render_flags = [
                ("--width", self.size.0.is_some()),
                ("--height", self.size.1.is_some()),
                ("--write-mask", self.write_mask.is_some()),
            ];
            if let Some(flag) = first_given(&render_flags) {
                return Err(Error::Usage(format!(
                    "{flag}: {} is an image, measured at its own size on the face given; --width, --height and --write-mask are for a render",
                    input.display()
                )));
            }
            return match (self.region, &self.mask, self.face_width) {
                (Some(b), _, Some(width)) => Ok(Measured::Image(Region::Box(b, width))),
                (Some(_), _, None) => Err(Error::Usage(format!(
                    "--box: {} needs the face's width in pixels too: add --face-width PX",
                    input.display()
                ))),
                (None, Some(m), width) => Ok(Measured::Image(Region::Mask(m.clone(), width))),
                (None, None, _) => Err(Error::Usage(format!(
                    "{}: an image needs its face: --box X0,Y0,X1,Y1 --face-width PX, or --mask MASK.png",
                    input.display()
                ))),
            };
        }
        if Input::of(input).is_err() {
            return Err(Error::Usage(format!(
                "{}: expected an image (.png, .jpg), a scene file (.toml) or a mesh (.obj, .gltf, .glb)",
                input.display()
            )));
        }
        let image_flags = [
            ("--box", self.region.is_some()),
            ("--mask", self.mask.is_some()),
            ("--face-width", self.face_width.is_some()),
        ];
        if let Some(flag) = first_given(&image_flags) {
            return Err(Error::Usage(format!(
                "{flag}: {} is rendered and measured on its own face; --box, --mask and --face-width are for an image",
                input.display()
            )));
        }
        if let Some(path) = &self.write_mask {
            output::destination(path, &[output::Format::Png])?;
        }
        Ok(Measured::Render)
    }
}

/// Renders `scene` within `budget` and measures its face; its face mask goes to `write_mask`
/// (white: measured) when asked.
pub fn measure_scene(scene: &Scene, budget: &Budget, write_mask: Option<&Path>) -> Result<Brushwork> {
    let resolved = resolve_within(scene, budget, &|_| {})?;
    if let Some(path) = write_mask {
        alias::refuse_aliases(&[alias::Output::new("--write-mask", path)])?;
    }
    let model = resolved.build(&|_| {});
    let spec = model.frame_spec();
    let checked = check_frame(&model, &spec)?;
    let mut buffers = FrameBuffers::default();
    let frame = render_frame(&model, &checked, &mut buffers);
    if let Some(path) = write_mask {
        let mask = brushwork::frame_face(&model, &frame).mask;
        let grey: Vec<u8> = mask.data.iter().flat_map(|&b| [255 * b as u8; 3]).collect();
        output::write_atomic(
            path,
            &output::encode_rgb_png(&grey, spec.camera.width, spec.camera.height),
        )?;
    }
    brushwork::measure_frame(&model, &frame)
}
