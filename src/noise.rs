//! Deterministic noise from integer hashes: value noise in one and two dimensions (the brush
//! profiles), gradient noise and its fractal sum in three (the built-in head, the colour field),
//! and the smoothstep they and their callers share.
//!
//! Everything is a pure function of its arguments (no tables of random numbers, no state), so the
//! same call gives the same bits on every thread. The two hashes stay distinct because each fixes
//! committed output: `hash` the brush PNGs in `brushes/`, `lattice_hash` the head's mesh.

use glam::Vec3;

/// The lowbias32 integer hash (good avalanche for two multiplies).
pub fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// A hash of two words, for (seed, index) pairs.
pub fn hash2(a: u32, b: u32) -> u32 {
    hash(a ^ hash(b.wrapping_add(0x9e37_79b9)))
}

/// A uniform value in [0, 1) from a seed and an index (24 bits of `hash2`).
pub fn unit(seed: u32, i: u32) -> f32 {
    (hash2(seed, i) >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// `a` at `t = 0` to `b` at `t = 1`.
pub fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// The cubic smoothstep: 0 below `e0`, 1 above `e1`, `3t² − 2t³` between (`e0 < e1`).
/// `smoothstep(0.0, 1.0, t)` is the cubic of `t` clamped to [0, 1], bit for bit.
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// 1-D value noise in [0, 1]: `unit` values at the integers, blended by the smoothstep.
pub fn value_noise1(seed: u32, x: f32) -> f32 {
    let i = x.floor();
    let f = smoothstep(0.0, 1.0, x - i);
    let i = i as i32 as u32;
    lerp(unit(seed, i), unit(seed, i.wrapping_add(1)), f)
}

/// 2-D value noise in [0, 1]: each lattice row hashes its own seed.
pub fn value_noise2(seed: u32, x: f32, y: f32) -> f32 {
    let (xi, yi) = (x.floor(), y.floor());
    let (fx, fy) = (smoothstep(0.0, 1.0, x - xi), smoothstep(0.0, 1.0, y - yi));
    let (xi, yi) = (xi as i32 as u32, yi as i32 as u32);
    let row = |y: u32| {
        let s = hash2(seed, y);
        lerp(unit(s, xi), unit(s, xi.wrapping_add(1)), fx)
    };
    lerp(row(yi), row(yi.wrapping_add(1)), fy)
}

/// Integer lattice hash (murmur3 finaliser) of a 3-D lattice point, with the coordinates'
/// multiplied terms passed in so that the eight corners of a cell share them.
fn lattice_hash(seed: u32, x: u32, y: u32, z: u32) -> u32 {
    let mut h = seed ^ x ^ y ^ z;
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^ (h >> 16)
}

/// `k / 511.5 − 1` for every 10-bit `k`: a lattice gradient component in [-1, 1], looked up
/// rather than divided (three divisions per corner were a third of the head's build time).
static GRADIENT_COMPONENT: [f32; 1024] = {
    let mut table = [0.0; 1024];
    let mut k = 0;
    while k < 1024 {
        table[k] = k as f32 / 511.5 - 1.0;
        k += 1;
    }
    table
};

/// `x.floor()` without the libm call baseline x86-64 makes for it, and without branches (the
/// head's coordinates change sign at random, which cost a misprediction a call): truncation,
/// less one where that rounded up; magnitudes of 2²³ and more (and NaN) are their own floor,
/// and an integral `x` (−0 included) is returned as it is.
fn floor(x: f32) -> f32 {
    let small = x.abs() < 8_388_608.0;
    let t = if small { x as i32 as f32 } else { x };
    let below = t - f32::from(u8::from(t > x));
    if t == x || !small { x } else { below }
}

/// Deterministic 3-D gradient noise (Perlin style, quintic fade), roughly in [-1, 1], zero on
/// lattice points; its gradient magnitude stays below about 3.
pub fn gradient_noise(p: Vec3, seed: u32) -> f32 {
    let cell = Vec3::new(floor(p.x), floor(p.y), floor(p.z));
    let f = p - cell;
    let (ix, iy, iz) = (cell.x as i32, cell.y as i32, cell.z as i32);
    let fade = f * f * f * (f * (f * 6.0 - Vec3::splat(15.0)) + Vec3::splat(10.0));
    let hx = [ix, ix.wrapping_add(1)].map(|x| (x as u32).wrapping_mul(0x8da6_b343));
    let hy = [iy, iy.wrapping_add(1)].map(|y| (y as u32).wrapping_mul(0xd816_3841));
    let hz = [iz, iz.wrapping_add(1)].map(|z| (z as u32).wrapping_mul(0xcb1a_b31f));
    // The eight corners as arrays (corner c at offset (c & 1, c >> 1 & 1, c >> 2)), so the
    // hashes and the dot products run four lanes at a time.
    let mut h = [0u32; 8];
    for (c, h) in h.iter_mut().enumerate() {
        *h = lattice_hash(seed, hx[c & 1], hy[(c >> 1) & 1], hz[c >> 2]);
    }
    let component = |c: usize, shift: u32| GRADIENT_COMPONENT[((h[c] >> shift) & 0x3ff) as usize];
    let gx: [f32; 8] = std::array::from_fn(|c| component(c, 0));
    let gy: [f32; 8] = std::array::from_fn(|c| component(c, 10));
    let gz: [f32; 8] = std::array::from_fn(|c| component(c, 20));
    let mut d = [0f32; 8];
    for c in 0..8 {
        let o = [f.x - (c & 1) as f32, f.y - ((c >> 1) & 1) as f32, f.z - (c >> 2) as f32];
        d[c] = gx[c] * o[0] + gy[c] * o[1] + gz[c] * o[2];
    }
    let x00 = lerp(d[0], d[1], fade.x);
    let x10 = lerp(d[2], d[3], fade.x);
    let x01 = lerp(d[4], d[5], fade.x);
    let x11 = lerp(d[6], d[7], fade.x);
    let y0 = lerp(x00, x10, fade.y);
    let y1 = lerp(x01, x11, fade.y);
    lerp(y0, y1, fade.z)
}

/// Fractal sum of `octaves` octaves of [`gradient_noise`], amplitude halving and frequency
/// doubling per octave, each octave with its own seed; the result stays roughly in [-1, 1].
pub fn fbm(p: Vec3, octaves: u32, seed: u32) -> f32 {
    let mut sum = 0.0;
    let mut amp = 0.5;
    let mut freq = 1.0;
    for o in 0..octaves {
        sum += amp * gradient_noise(p * freq, seed.wrapping_add(o.wrapping_mul(0x9e37_79b9)));
        amp *= 0.5;
        freq *= 2.0;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gradient noise written plainly (libm floor, a division per gradient component, the hash
    /// of each corner from scratch): the definition the fast one must match bit for bit.
    fn plain_gradient_noise(p: Vec3, seed: u32) -> f32 {
        let hash3 = |x: i32, y: i32, z: i32| {
            let mut h = seed
                ^ (x as u32).wrapping_mul(0x8da6_b343)
                ^ (y as u32).wrapping_mul(0xd816_3841)
                ^ (z as u32).wrapping_mul(0xcb1a_b31f);
            h ^= h >> 16;
            h = h.wrapping_mul(0x85eb_ca6b);
            h ^= h >> 13;
            h = h.wrapping_mul(0xc2b2_ae35);
            h ^ (h >> 16)
        };
        let cell = p.floor();
        let f = p - cell;
        let (ix, iy, iz) = (cell.x as i32, cell.y as i32, cell.z as i32);
        let fade = f * f * f * (f * (f * 6.0 - Vec3::splat(15.0)) + Vec3::splat(10.0));
        let corner = |dx: i32, dy: i32, dz: i32| {
            let h = hash3(ix + dx, iy + dy, iz + dz);
            let c = |shift: u32| ((h >> shift) & 0x3ff) as f32 / 511.5 - 1.0;
            Vec3::new(c(0), c(10), c(20)).dot(f - Vec3::new(dx as f32, dy as f32, dz as f32))
        };
        let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), fade.x);
        let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), fade.x);
        let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), fade.x);
        let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), fade.x);
        lerp(lerp(x00, x10, fade.y), lerp(x01, x11, fade.y), fade.z)
    }

    #[test]
    fn gradient_noise_matches_its_plain_definition_bit_for_bit() {
        let mut state = 7u32;
        let mut next = || {
            state = hash(state);
            (state >> 8) as f32 / 16_777_216.0
        };
        // Head-scale points at the frequencies the head uses, integers, signed zeros, and
        // magnitudes past 2^23 where every float is an integer.
        let mut points: Vec<Vec3> = (0..20_000)
            .map(|_| (Vec3::new(next(), next(), next()) - 0.5) * 0.6 * (1 << (next() * 9.0) as u32) as f32)
            .collect();
        points.extend([
            Vec3::ZERO,
            Vec3::splat(-0.0),
            Vec3::new(-1.0, 2.0, -3.0),
            Vec3::new(-0.5, 0.5, -1e-30),
            Vec3::new(9e6, -1.2e7, 3e9),
        ]);
        for (k, p) in points.iter().enumerate() {
            let seed = k as u32 * 0x9e37_79b9;
            let (fast, plain) = (gradient_noise(*p, seed), plain_gradient_noise(*p, seed));
            assert_eq!(fast.to_bits(), plain.to_bits(), "at {p} seed {seed}: {fast} vs {plain}");
        }
    }

    #[test]
    fn floor_matches_the_library_floor() {
        for x in [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_8,
            -2.999_999_8,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -1e10,
            1e-40,
            -1e-40,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "{x}");
        }
        assert!(floor(f32::NAN).is_nan());
    }

    #[test]
    fn smoothstep_clamps_and_eases() {
        assert_eq!(smoothstep(1.0, 3.0, 0.0), 0.0);
        assert_eq!(smoothstep(1.0, 3.0, 4.0), 1.0);
        assert_eq!(smoothstep(1.0, 3.0, 2.0), 0.5);
        assert!(smoothstep(0.0, 1.0, 0.1) < 0.1 && smoothstep(0.0, 1.0, 0.9) > 0.9);
    }

    #[test]
    fn value_noise_stays_in_range_and_hits_the_lattice_values() {
        for i in 0..200 {
            let x = i as f32 * 0.37 - 30.0;
            let v = value_noise1(5, x);
            let w = value_noise2(5, x, 0.61 * x);
            assert!((0.0..=1.0).contains(&v) && (0.0..=1.0).contains(&w), "{v} {w}");
        }
        assert_eq!(value_noise1(9, 4.0), unit(9, 4));
        assert_eq!(value_noise1(9, -3.0), unit(9, -3i32 as u32));
    }
}
