//! The scene a bare mesh is painted with: fitted to a head's size, framed automatically, and the
//! default layers.

use std::path::Path;

use super::layer::{
    default_accents, default_dryness, default_field_scale, default_group_size, default_pickup, default_runout,
};
use super::schema::{default_height, default_width};
use super::{
    CameraSpec, CanvasSpec, LayerSpec, LightingSpec, MeshSource, MeshSpec, Overrides, Scene, SceneFile, ShaderSpec,
    TurntableSpec,
};
use crate::error::Result;
use crate::vocab::{FlowMode, LayerColor, LayerKind, LayerPlacement, UpAxis};

impl Scene {
    /// The default look for a bare mesh: fitted to a head's size, framed automatically, broad light.
    pub fn for_mesh(path: &Path, overrides: &Overrides) -> Result<Scene> {
        let file = SceneFile {
            seed: 0,
            width: default_width(),
            height: default_height(),
            camera: CameraSpec {
                up: UpAxis::Auto,
                ..CameraSpec::default()
            },
            meshes: vec![MeshSpec {
                source: MeshSource::Path(path.to_string_lossy().into_owned()),
                name: None,
                translate: [0.0; 3],
                rotate: [0.0; 3],
                scale: 1.0,
                fit: Some(MESH_FIT_HEIGHT),
                parts: Default::default(),
            }],
            lighting: LightingSpec {
                exposure: BARE_EXPOSURE,
                ..LightingSpec::default()
            },
            canvas: CanvasSpec::default(),
            shader: ShaderSpec::default(),
            palette: None,
            flesh: None,
            layers: default_layers(MESH_FIT_HEIGHT),
            guides: Vec::new(),
            turntable: TurntableSpec::default(),
        };
        let mut scene = Scene {
            file,
            path: None,
            source: String::new(),
            spans: Default::default(),
            origins: Vec::new(),
        };
        scene.apply(overrides)?;
        scene.check()?;
        Ok(scene)
    }
}

/// Height bare meshes are fitted to: a head's, so the default layers' sizes suit them.
pub const MESH_FIT_HEIGHT: f32 = 0.25;

/// The bare-mesh layers' `spacing_along`: hatches side by side in stripes. On a 5° turntable of
/// LeePerrySmith.glb at 480 × 600 the share of pixels keeping their stroke is 72% at 1, 76% at 2
/// and 78% at 3, and the painting's frame-to-frame difference falls from 0.039 to 0.036.
const BARE_SPACING_ALONG: f32 = 3.0;

/// A bare mesh's exposure: the default portrait's. At 1 the flesh's lights clip in the broad light,
/// flattening their values: the face's value step on LeePerrySmith.glb is 0.037 at 1, 0.042 at 0.75.
const BARE_EXPOSURE: f32 = 0.75;

/// The default layers for a bare mesh, scaled to its size (`extent` = bounding-box height).
pub fn default_layers(extent: f32) -> Vec<LayerSpec> {
    let s = extent / 0.25;
    let layer =
        |name: &str, brush: &str, spacing: f32, size: f32, length: f32, jitter: f32, thickness: f32| LayerSpec {
            name: name.into(),
            kind: LayerKind::Paint,
            placement: LayerPlacement::Surface,
            pattern: None,
            brush: brush.into(),
            parts: Vec::new(),
            amount: None,
            spacing: Some(spacing * s),
            spacing_along: BARE_SPACING_ALONG,
            size: Some(size * s),
            length,
            size_variation: 0.3,
            color: LayerColor::Reference,
            color_jitter: jitter,
            accents: default_accents(),
            field_colors: Vec::new(),
            field_scale: default_field_scale(),
            mix: None,
            dryness: default_dryness(),
            runout: default_runout(),
            pickup: default_pickup(),
            thickness,
            opacity: 1.0,
            flow: FlowMode::CurvatureMin,
            angle: 0.0,
            group_turn: 0.0,
            group_size: default_group_size(),
            angle_jitter: 0.0,
            density: Vec::new(),
            masks: Vec::new(),
            underpainting: false,
        };
    // Long hatches as on the default portrait's face, a third broader: a bare head is framed to
    // fill 80% of the frame, so its face is wider in pixels (774 px on LeePerrySmith.glb at
    // 1024 × 1280 against the portrait's 356), and the median visible stroke, 1/16 of it, longer.
    // Their colour jitter is the portrait's (0.07 at most): it turns hue four times as far as value
    // (0.9 rad against 0.22 of the value per unit), so the painter's mix breaks the colour instead;
    // on LeePerrySmith.glb (flesh mix amount 0.7) the face's hue step is 6.8° at 0.25–0.45, 6.0° at
    // 0.05–0.07. The base's strokes, half the face's visible ones, are 5 widths long: at 4.5 the
    // median visible skin stroke on LeePerrySmith.glb is 48.3 px, under 1/16 of its face's 774 px;
    // at 5, 51.7 px.
    //
    // Their strokes lie in groups that turn together from the form, the base 40° one way and the
    // mid layer 45° the other across the underpainting, which follows the form (turned in groups
    // of 4 widths by up to 40° it left 3.0% of snowden.obj's face bare, 1.8% unturned), and the lights 70°
    // across, as the 1887 face is hatched: on LeePerrySmith.glb at 800 × 1000 the face's coherence
    // (`impasto measure`) reads 0.48 (0.76 with every stroke along the form), on snowden.obj 0.45
    // (0.74). Groups of 8–12 widths, a stroke long, left it at 0.51–0.58 once the stripes covered
    // the face. Lights 6 widths long read less as straws but took the median visible skin stroke
    // on LeePerrySmith.glb to 45.5 px, under the 48.4 px of a hatch.
    // Under them, an underpainting in broad, thin strokes 1.6 times the base's width: without it
    // 18–25% of a bare head showed the smooth base between the hatches, with it and the stripes'
    // cover (particles::stripes) 0.2–0.7% at 800 × 1000. The mid and light hatches, thin strokes
    // over the base, lie 0.009 and 0.016 apart: covering, at 0.0054 and 0.0078 they took three
    // and five times their strokes and the 5° turntable of LeePerrySmith.glb at 480 × 600 kept
    // 79.6% of its pixels on their stroke (80.8% at 0.009 and 0.016).
    let turned = |l: LayerSpec, angle: f32, group_turn: f32, group_size: f32| LayerSpec {
        angle,
        group_turn,
        group_size,
        angle_jitter: 6.0,
        ..l
    };
    let under = LayerSpec {
        underpainting: true,
        ..layer("underpainting", "general", 0.0055, 0.008, 4.0, 0.03, 0.4)
    };
    vec![
        under,
        turned(
            layer("base", "general", 0.004, 0.005, 5.0, 0.035, 0.8),
            -40.0,
            45.0,
            4.0,
        ),
        turned(layer("mid", "long", 0.009, 0.004, 10.5, 0.04, 1.0), 45.0, 35.0, 4.0),
        turned(
            layer("lights", "long", 0.016, 0.0029, 11.0, 0.045, 1.3),
            -70.0,
            25.0,
            6.0,
        ),
    ]
}
