//! The sRGB transfer function (IEC 61966-2-1), both ways. Colours arrive and leave as sRGB (scene
//! hex colours, glTF textures, PNG output) and every stage between works in linear RGB, where
//! light adds: [`to_linear`] on the way in, [`from_linear`] on the way out.

/// An 8-bit sRGB channel as linear light in [0, 1].
pub fn to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A linear channel as an sRGB value in [0, 1], clamped to that range first (the PNG writer
/// scales it to 8 or 16 bits).
pub fn from_linear(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_byte_survives_the_round_trip() {
        for c in 0..=255u8 {
            let back = (from_linear(to_linear(c)) * 255.0 + 0.5) as u8;
            assert_eq!(back, c, "{c} -> {} -> {back}", to_linear(c));
        }
    }

    #[test]
    fn known_values_and_clamping() {
        // Mid-grey: sRGB 128 is 21.6% linear light; linear 0.5 is sRGB 0.7354.
        assert!((to_linear(128) - 0.215_861).abs() < 1e-6, "{}", to_linear(128));
        assert!((from_linear(0.5) - 0.735_357).abs() < 1e-6, "{}", from_linear(0.5));
        assert_eq!(to_linear(0), 0.0);
        assert!((to_linear(255) - 1.0).abs() < 1e-6);
        // Out of range clamps: to black, and to white within rounding (1.055 - 0.055 in f32).
        assert_eq!(from_linear(-1.0), 0.0);
        assert_eq!(from_linear(2.0), from_linear(1.0));
        assert!((from_linear(1.0) - 1.0).abs() < 1e-6);
    }
}
