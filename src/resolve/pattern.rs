//! A `placement = "uv"` layer's pattern: its layers file read, checked against the model's UVs and
//! stamped.

use crate::error::{Error, Result};
use crate::paint::pattern::PatternTexture;
use crate::particles::seed::ID_RANK_BITS;
use crate::scene::{LayerSpec, Scene, Seg};
use crate::surface::geometry::Surface;
use crate::uvmaps;

/// The largest side of a uv layer's pattern: its lookup pyramid (five f32 a texel, a third more
/// for the levels, and the stroke indices) takes 450 MB at 4096², 1.8 GB at 8192².
const MAX_UV_PATTERN_SIDE: u32 = 4096;

/// Layer `i`'s pattern (`spec.pattern`, a layers file), stamped with its displacement and stroke
/// indices, after checking that every part it covers (`parts`, empty for all) has UVs to look it
/// up with: a part whose triangles span no UV area (a mesh without UVs gets zero UVs) is refused.
pub(super) fn uv_pattern(
    scene: &Scene,
    surface: &Surface,
    i: usize,
    spec: &LayerSpec,
    parts: &[u32],
) -> Result<PatternTexture> {
    let mut uv_area = vec![0.0f32; surface.parts.len()];
    if !surface.uvs.is_empty() {
        for (tri, &part) in surface.triangles.iter().zip(&surface.triangle_part) {
            let [a, b, c] = tri.map(|v| surface.uvs[v as usize]);
            uv_area[part as usize] += (b - a).perp_dot(c - a).abs();
        }
    }
    let covered: Vec<u32> = if parts.is_empty() {
        (0..surface.parts.len() as u32).collect()
    } else {
        parts.to_vec()
    };
    let at = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key(k)];
    if let Some(&bare) = covered
        .iter()
        .find(|&&p| uv_area[p as usize] <= 0.0 || uv_area[p as usize].is_nan())
    {
        return Err(scene.error(
            &at(if spec.parts.is_empty() { "placement" } else { "parts" }),
            format!(
                "layer `{}` has placement = \"uv\", and part `{}` has no UVs to look its pattern up with; paint that part with a surface layer, or leave it out of `parts`",
                spec.name, surface.parts[bare as usize].name
            ),
        ));
    }
    let path = scene.resolve(spec.pattern.as_deref().unwrap_or_default());
    let input = uvmaps::layers::read_layers_file(&path).map_err(|e| match e {
        Error::Io { source, .. } => scene.error(
            &at("pattern"),
            format!("cannot read the pattern layers file {}: {source}", path.display()),
        ),
        other => other,
    })?;
    let (pattern_spec, relief) = uvmaps::layers::check(&input)?;
    if pattern_spec.width.max(pattern_spec.height) > MAX_UV_PATTERN_SIDE {
        return Err(scene.error(
            &at("pattern"),
            format!(
                "the pattern is {} × {}: a uv layer's pattern may be at most {MAX_UV_PATTERN_SIDE} pixels a side (its lookup pyramid takes 27 bytes a pixel)",
                pattern_spec.width, pattern_spec.height
            ),
        ));
    }
    let strokes: u64 = pattern_spec.layers.iter().map(|l| l.amount as u64).sum();
    if strokes >= 1 << ID_RANK_BITS {
        return Err(scene.error(
            &at("pattern"),
            format!(
                "the pattern has {strokes} strokes; a layer's stroke ids hold at most {}",
                (1u64 << ID_RANK_BITS) - 1
            ),
        ));
    }
    let pattern = uvmaps::generate(&pattern_spec);
    let displacement = uvmaps::displace::displacement(&pattern, &relief.levels);
    Ok(PatternTexture::new(
        pattern.width(),
        pattern.height(),
        pattern.premultiplied(),
        &displacement.heights,
        uvmaps::stroke_indices(&pattern_spec),
    ))
}
