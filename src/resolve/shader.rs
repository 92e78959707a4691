//! The `[shader]` table as the impasto pass's typed settings.

use crate::impasto::Shader;
use crate::scene::ShaderSpec;

/// The typed settings of `[shader]`.
pub(super) fn shader(s: &ShaderSpec) -> Shader {
    Shader {
        relief: s.relief,
        levels: s.levels,
        levels_gamma: s.levels_gamma,
        diffuse: s.diffuse,
        specular: s.specular,
        roughness: s.roughness,
        ior: s.ior,
        reflection: s.reflection,
        subsurface: s.subsurface,
        subsurface_wrap: s.subsurface_wrap,
        subsurface_tint: s.subsurface_tint.into(),
        exposure: s.exposure,
        contrast: s.contrast,
        saturation: s.saturation,
        white_balance: s.white_balance.into(),
        toe: s.toe,
        shoulder: s.shoulder,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scene's defaults are the pass's own: a scene without `[shader]` shades as the thesis.
    #[test]
    fn the_default_table_gives_the_default_shader() {
        assert_eq!(shader(&ShaderSpec::default()), Shader::default());
    }
}
