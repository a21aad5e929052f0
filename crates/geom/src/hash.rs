//! Deterministic hashing: per-point seeds and sample jitter that are the same
//! whatever thread or order computes them (no RNG state, no dependency).

use glam::Vec3;

/// SplitMix64 finaliser: a bijective 64-bit mix with good avalanche.
#[inline]
pub fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Hash of a position's exact bits (and a salt), so the same point always
/// gets the same directions, whatever thread or order computes it.
#[inline]
pub fn hash_position(p: Vec3, salt: u64) -> u64 {
    let a = splitmix64(u64::from(p.x.to_bits()) ^ salt);
    let b = splitmix64(a ^ u64::from(p.y.to_bits()));
    splitmix64(b ^ u64::from(p.z.to_bits()))
}

/// The top 24 bits of `h` as a float in [0, 1) (`unit_f32(h << 24)` gives
/// a second one from the next 24 bits).
#[inline]
pub fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_f32_stays_below_one() {
        assert!(unit_f32(u64::MAX) < 1.0);
        assert_eq!(unit_f32(0), 0.0);
    }

    #[test]
    fn nearby_positions_get_unrelated_hashes() {
        let a = hash_position(Vec3::new(1.0, 2.0, 3.0), 0);
        let b = hash_position(Vec3::new(1.0, 2.0, 3.000_001), 0);
        assert_ne!(a, b);
        assert!((a ^ b).count_ones() > 10);
    }
}
