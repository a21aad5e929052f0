//! The sRGB transfer function (IEC 61966-2-1), both ways: glTF reads
//! `baseColorTexture` and base colour PNGs as sRGB and lights in linear
//! values, so every colour crosses it on the way in or out.

/// sRGB-encoded 0..=1 → linear 0..=1.
pub fn to_linear(c: f32) -> f32 {
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear → sRGB-encoded 0..=1 (clamped to 0..=1 first).
pub fn from_linear(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_directions_invert_each_other_and_meet_at_the_knee() {
        for i in 0..=255 {
            let c = i as f32 / 255.0;
            assert!((from_linear(to_linear(c)) - c).abs() < 1e-5, "{c}");
        }
        // the linear segment and the power curve join without a step
        let below = to_linear(0.040_45);
        let above = ((0.040_45f32 + 0.055) / 1.055).powf(2.4);
        assert!((below - above).abs() < 1e-6);
        assert_eq!(from_linear(-1.0), 0.0);
        assert!((from_linear(2.0) - 1.0).abs() < 1e-6);
    }
}
