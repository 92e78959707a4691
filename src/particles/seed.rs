//! Stroke particles: blue-noise points seeded once on the surface, by area, with stable ids.
//!
//! Candidates are spread over the selected triangles by area (never by UV or triangle count),
//! thinned by the layer's density field and hard masks, then reduced to the wanted count by
//! weighted sample elimination (`eliminate`), which gives Poisson-disk spacing in 3D (Euclidean, so
//! thin and touching parts keep their spacing). Soft masks then thin the set further in the
//! order of a progressive (blue-noise) ranking, so half a mask keeps a sparser blue-noise set
//! rather than fading strokes. Last, a relaxation slides the closest pairs apart along the surface
//! (`relax`, `walk::slide`): elimination alone leaves a relative radius of 0.6-0.67, the
//! relaxation lifts it to 0.76.

use std::sync::Arc;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::noise::smoothstep;
use crate::particles::{self, OnSurface};
use crate::rng::{Purpose, Stream, hash};
use crate::surface::geometry::{Surface, Texture};
use crate::surface::walk::{self, Adjacency};

/// One stroke particle. 52 bytes: the part index is 32 bits, as models may have more than 65,536 parts.
///
/// `id` is unique across layers: the layer index in the top 8 bits, the particle's rank within its
/// layer below, so changing one layer never renumbers another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Particle {
    /// World position on the surface.
    pub position: Vec3,
    /// Unit shading normal there.
    pub normal: Vec3,
    /// The surface triangle it lies on.
    pub triangle: u32,
    /// Barycentric (u, v) in `triangle` (weights 1 − u − v, u, v).
    pub bary: Vec2,
    /// Unique across layers: `layer << ID_RANK_BITS | rank` (the rank within the layer).
    pub id: u32,
    /// Index of the layer that seeded it.
    pub layer: u16,
    /// The surface part of its triangle.
    pub part: u32,
    /// Stroke size factor (1 = the layer's nominal size): the local density scale times the
    /// particle's own size variation.
    pub size: f32,
}

#[cfg(test)]
impl Particle {
    /// A particle of layer 0 and size 1 at `position` facing `normal`, for tests.
    pub(crate) fn at(position: Vec3, normal: Vec3, id: u32) -> Particle {
        Particle {
            position,
            normal,
            triangle: 0,
            bary: Vec2::ZERO,
            id,
            layer: 0,
            part: 0,
            size: 1.0,
        }
    }
}

/// The bits of `Particle::id` that hold the rank within a layer.
pub const ID_RANK_BITS: u32 = 24;
const _: () = assert!(
    crate::budget::MAX_LAYER_PARTICLES < 1 << ID_RANK_BITS,
    "a layer's ranks overflow the id"
);

/// Candidates per kept particle. Elimination alone needs 4-5 for its best (relative radius 0.67-0.70)
/// and its cost grows with the square of this ratio; the relaxation after it does the rest. On a
/// head scan subdivided to 1.75M triangles, 1M particles: ρ after relaxation 0.69 with 2, 0.76
/// with 2.5 and 3, in 2.3 / 2.6 / 3.4 s; density CV 0.018 with 2 against 0.011 with 2.5.
const CANDIDATES_PER_PARTICLE: f64 = 2.5;

/// Triangles per parallel task of candidate generation.
const GENERATE_BLOCK: usize = 1024;

impl Particle {
    /// The particle's own random stream: a function of (scene seed, layer, id) only.
    pub fn stream(&self, seed: u64, purpose: Purpose) -> Stream {
        Stream::new(hash(&[seed, self.layer as u64, self.id as u64, purpose.key()]))
    }
}

/// How many particles a layer gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Count {
    /// Exactly this many (before soft masks thin them).
    Amount(u32),
    /// Spacing in world units at density scale 1: the densest-packing distance d, so the count is
    /// area / (d² √3 / 2).
    Spacing(f32),
}

/// A soft region in object space: weight 1 inside, 0 beyond `falloff` outside, smooth between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Where the weight is 1.
    pub shape: Shape,
    /// Width of the soft edge, world units.
    pub falloff: f32,
    /// Weight 1 outside instead, 0 inside.
    pub invert: bool,
}

/// The inside of a [`Region`], in object space (world units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A ball.
    Sphere {
        /// Its centre.
        centre: Vec3,
        /// Its radius.
        radius: f32,
    },
    /// An axis-aligned box.
    Box {
        /// Its centre.
        centre: Vec3,
        /// Half its extent along each axis.
        half: Vec3,
    },
    /// The half-space the normal points into.
    Plane {
        /// A point on the bounding plane.
        point: Vec3,
        /// The plane's unit normal, pointing inside.
        normal: Vec3,
    },
}

impl Region {
    /// The weight at `p`: 1 inside, falling by a smoothstep of the distance outside over
    /// `falloff` (at once without one), inverted if asked.
    pub fn weight(&self, p: Vec3) -> f32 {
        let d = match self.shape {
            Shape::Sphere { centre, radius } => (p - centre).length() - radius,
            Shape::Box { centre, half } => {
                let q = (p - centre).abs() - half;
                q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
            }
            Shape::Plane { point, normal } => -(p - point).dot(normal),
        };
        let w = if d <= 0.0 {
            1.0
        } else if self.falloff > 0.0 {
            1.0 - smoothstep(0.0, 1.0, d / self.falloff)
        } else {
            0.0
        };
        if self.invert { 1.0 - w } else { w }
    }
}

/// A spacing multiplier over a region: `scale` 0.5 inside means strokes twice as close (and half the size).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Density {
    /// Where the scale applies, softly.
    pub region: Region,
    /// The spacing multiplier at full weight (blended towards 1 as the weight falls).
    pub scale: f32,
}

/// Where a layer lays paint; masks multiply. 0 = none, 1 = full density.
#[derive(Debug, Clone)]
pub enum Mask {
    /// A soft region's weight.
    Region(Region),
    /// A vertex-colour channel (0 = r, 1 = g, 2 = b).
    VertexColor(usize),
    /// A greyscale image the mesh's UVs look up (the mask is the user's data: the one place UVs count).
    Texture(Arc<Texture>),
    /// Surfaces facing `direction`: smooth from n·d = −falloff to +falloff.
    Facing {
        /// Unit direction, world space.
        direction: Vec3,
        /// Half the width of the soft band, in n·d.
        falloff: f32,
    },
    /// Mean curvature (1/world units), convex (> 0) or concave (< 0) side, full at `scale`.
    Curvature {
        /// The convex side (mean curvature > 0) rather than the concave.
        convex: bool,
        /// The curvature at which the mask is full, 1/world units.
        scale: f32,
    },
}

/// How one layer is seeded.
#[derive(Debug, Clone)]
pub struct Placement {
    /// The layer's index: the top bits of its particles' ids, and a key of their random streams.
    pub layer: u16,
    /// Part indices the layer covers (empty = all).
    pub parts: Vec<u32>,
    /// How many particles.
    pub count: Count,
    /// Spacing multipliers over regions; they multiply where they overlap.
    pub density: Vec<Density>,
    /// Where paint goes; they multiply.
    pub masks: Vec<Mask>,
    /// Each particle's size factor varies by up to ± this fraction (0.3: 0.7 to 1.3).
    pub size_variation: f32,
}

impl Placement {
    /// A placement over whole parts with uniform density.
    pub fn uniform(layer: u16, parts: Vec<u32>, count: Count) -> Placement {
        Placement {
            layer,
            parts,
            count,
            density: Vec::new(),
            masks: Vec::new(),
            size_variation: 0.0,
        }
    }

    fn needs_curvature(&self) -> bool {
        self.masks.iter().any(|m| matches!(m, Mask::Curvature { .. }))
    }
}

/// Per-vertex mean curvature, for curvature masks (see `flow::mean_curvature`).
pub type Curvature<'a> = Option<&'a [f32]>;

/// Candidate points and what masks and density see of them, as arrays: the elimination reads
/// the positions in place.
struct Candidates {
    triangle: Vec<u32>,
    bary: Vec<Vec2>,
    position: Vec<Vec3>,
    /// Spacing scale of each; empty without a density field (all 1).
    scale: Vec<f32>,
    /// Mask value of each; empty without masks (all 1).
    mask: Vec<f32>,
}

impl Candidates {
    /// `len` candidates (the arrays of the fields asked for), to be written in place.
    fn zeroed(len: usize, scaled: bool, masked: bool) -> Self {
        Candidates {
            triangle: vec![0; len],
            bary: vec![Vec2::ZERO; len],
            position: vec![Vec3::ZERO; len],
            scale: vec![0.0; if scaled { len } else { 0 }],
            mask: vec![0.0; if masked { len } else { 0 }],
        }
    }

    fn len(&self) -> usize {
        self.position.len()
    }

    fn scale(&self, i: usize) -> f32 {
        self.scale.get(i).copied().unwrap_or(1.0)
    }

    fn mask(&self, i: usize) -> f32 {
        self.mask.get(i).copied().unwrap_or(1.0)
    }

    /// The candidates `..len` as [`CandidatesMut`].
    fn as_mut(&mut self) -> CandidatesMut<'_> {
        CandidatesMut {
            triangle: &mut self.triangle,
            bary: &mut self.bary,
            position: &mut self.position,
            scale: &mut self.scale,
            mask: &mut self.mask,
        }
    }

    /// Moves the pieces `(start, len)` (in order, not overlapping) together, dropping the rest.
    fn compact(&mut self, pieces: &[(usize, usize)]) {
        fn close<T: Copy>(v: &mut Vec<T>, pieces: &[(usize, usize)]) {
            if v.is_empty() {
                return;
            }
            let mut end = 0;
            for &(start, len) in pieces {
                v.copy_within(start..start + len, end);
                end += len;
            }
            v.truncate(end);
        }
        close(&mut self.triangle, pieces);
        close(&mut self.bary, pieces);
        close(&mut self.position, pieces);
        close(&mut self.scale, pieces);
        close(&mut self.mask, pieces);
    }
}

/// A stretch of [`Candidates`] one parallel task writes.
struct CandidatesMut<'a> {
    triangle: &'a mut [u32],
    bary: &'a mut [Vec2],
    position: &'a mut [Vec3],
    scale: &'a mut [f32],
    mask: &'a mut [f32],
}

impl<'a> CandidatesMut<'a> {
    /// The first `n` candidates and the rest.
    fn split_at(self, n: usize) -> (Self, Self) {
        fn split<T>(v: &mut [T], n: usize) -> (&mut [T], &mut [T]) {
            let n = n.min(v.len());
            v.split_at_mut(n)
        }
        let (triangle, triangle_rest) = split(self.triangle, n);
        let (bary, bary_rest) = split(self.bary, n);
        let (position, position_rest) = split(self.position, n);
        let (scale, scale_rest) = split(self.scale, n);
        let (mask, mask_rest) = split(self.mask, n);
        (
            CandidatesMut {
                triangle,
                bary,
                position,
                scale,
                mask,
            },
            CandidatesMut {
                triangle: triangle_rest,
                bary: bary_rest,
                position: position_rest,
                scale: scale_rest,
                mask: mask_rest,
            },
        )
    }
}

/// A particle's place while relaxation moves it.
#[derive(Clone, Copy)]
struct Spot {
    triangle: u32,
    bary: Vec2,
    position: Vec3,
    /// Of the triangle's plane.
    normal: Vec3,
}

impl OnSurface for Spot {
    fn position(&self) -> Vec3 {
        self.position
    }
    fn normal(&self) -> Vec3 {
        self.normal
    }
}

/// What seeding a layer will make, found from a fixed probe before anything of the layer's size is
/// allocated, so a budget can refuse it first.
pub struct LayerPlan {
    /// The selected triangles, and the area before each of them (one entry more).
    selected: Vec<u32>,
    below: Vec<f64>,
    /// `∫ [mask > 0] / s² dA` over the selected triangles.
    effective: f64,
    /// The smallest density scale, which bounds the candidate rate.
    s_min: f32,
    /// The particle count the placement asks for, unrounded and unbounded.
    particles: f64,
}

impl LayerPlan {
    /// The number of particles the layer gets (before soft masks thin them).
    pub fn particles(&self) -> f64 {
        self.particles
    }

    /// The number of candidates the elimination reads: the largest allocation of seeding, about
    /// 150 bytes each (1M particles from 2.5M candidates peak at 370 MB above the loaded mesh).
    pub fn candidates(&self) -> f64 {
        let total = self.below[self.below.len() - 1];
        if self.effective <= 0.0 {
            return 0.0;
        }
        CANDIDATES_PER_PARTICLE * self.particles * total / self.effective / (self.s_min * self.s_min) as f64
    }
}

/// Plans one layer: its triangles, its effective area and its particle count.
pub fn plan_layer(surface: &Surface, curvature: Curvature, seed: u64, place: &Placement) -> LayerPlan {
    debug_assert!(!place.needs_curvature() || curvature.is_some());
    let selected: Vec<u32> = (0..surface.triangles.len() as u32)
        .into_par_iter()
        .filter(|&t| place.parts.is_empty() || place.parts.contains(&surface.triangle_part[t as usize]))
        .collect();
    let areas: Vec<f64> = selected
        .par_iter()
        .map(|&t| surface.triangle_area(t as usize) as f64)
        .collect();
    // Area before each selected triangle, and in all.
    let mut below = Vec::with_capacity(areas.len() + 1);
    below.push(0.0);
    for a in &areas {
        below.push(below[below.len() - 1] + a);
    }
    drop(areas);
    let total = below[below.len() - 1];
    // The smallest spacing scale bounds the candidate rate; candidates are then kept with
    // probability (s_min / s)², giving a density proportional to 1 / s².
    let s_min = place
        .density
        .iter()
        .map(|d| d.scale.min(1.0))
        .fold(1.0f32, |a, b| a * b)
        .max(1e-3);
    let mut plan = LayerPlan {
        selected,
        below,
        effective: 0.0,
        s_min,
        particles: 0.0,
    };
    if !total.is_finite() {
        // Areas overflowed: no count could be right, and the budget refuses an infinite one.
        plan.particles = f64::INFINITY;
        return plan;
    }
    if total <= 0.0 {
        return plan;
    }

    // Estimate the effective area ∫ [mask > 0] / s² dA from a fixed probe set.
    let probe_rate = 4096.0 / total;
    let probe = generate(
        surface,
        &plan.selected,
        &plan.below,
        probe_rate,
        seed,
        Purpose::AreaProbe,
        place,
        curvature,
        1.0,
    );
    if probe.len() == 0 {
        return plan;
    }
    plan.effective = (0..probe.len())
        .map(|i| 1.0 / (probe.scale(i) * probe.scale(i)) as f64)
        .sum::<f64>()
        / probe_rate.max(1e-300);
    plan.particles = match place.count {
        Count::Amount(n) => n as f64,
        Count::Spacing(d) => plan.effective / (d as f64 * d as f64 * 3f64.sqrt() / 2.0),
    };
    plan
}

/// Seeds one layer. Deterministic in (surface, seed, placement), whatever the thread count.
pub fn seed_layer(
    surface: &Surface,
    adjacency: &Adjacency,
    curvature: Curvature,
    seed: u64,
    place: &Placement,
) -> Vec<Particle> {
    let plan = plan_layer(surface, curvature, seed, place);
    seed_planned(surface, adjacency, curvature, seed, place, plan)
}

/// Seeds one layer as `plan_layer` planned it (with the same surface, seed and placement).
pub fn seed_planned(
    surface: &Surface,
    adjacency: &Adjacency,
    curvature: Curvature,
    seed: u64,
    place: &Placement,
    plan: LayerPlan,
) -> Vec<Particle> {
    let LayerPlan {
        selected,
        below,
        effective,
        s_min,
        particles,
    } = plan;
    if effective <= 0.0 {
        return Vec::new();
    }
    let target = particles.round().min(((1u64 << ID_RANK_BITS) - 1) as f64) as usize;
    if target == 0 {
        return Vec::new();
    }

    // The candidates proper, at CANDIDATES_PER_PARTICLE × the target rate, then elimination.
    let rate = CANDIDATES_PER_PARTICLE * target as f64 / effective / (s_min * s_min) as f64;
    let candidates = generate(
        surface,
        &selected,
        &below,
        rate,
        seed,
        Purpose::Candidates,
        place,
        curvature,
        s_min,
    );
    let uniform = place.density.is_empty();
    let kept = particles::eliminate(
        &candidates.position,
        (!uniform).then_some(&candidates.scale[..]),
        effective,
        target,
    );

    // Soft masks thin the set in blue-noise order, so the density follows the mask.
    let soft = candidates.mask.par_iter().any(|&m| m < 1.0);
    // With a soft mask, ∫ mask / s² dA: the effective area the thinned set covers at its own spacing.
    let area = if soft {
        kept.iter().map(|&i| candidates.mask(i as usize) as f64).sum::<f64>() / kept.len().max(1) as f64 * effective
    } else {
        effective
    };
    let kept: Vec<u32> = if soft {
        let field =
            |f: fn(&Candidates, usize) -> f32| kept.iter().map(|&i| f(&candidates, i as usize)).collect::<Vec<f32>>();
        let kept_points: Vec<Vec3> = kept.iter().map(|&i| candidates.position[i as usize]).collect();
        thin_by_mask(
            &field(Candidates::mask),
            &kept_points,
            &field(Candidates::scale),
            effective,
            seed,
            place.layer,
        )
        .into_iter()
        .map(|k| kept[k as usize])
        .collect()
    } else {
        kept
    };

    // Relaxation moves the particles along the surface (never onto an unselected part or where a
    // hard mask is zero), so their closest pairs spread apart. Where a soft mask thinned them,
    // their spacing is 1/√mask wider (bounded, so a faint mask does not make the grid coarse).
    let mut located: Vec<Spot> = kept
        .par_iter()
        .map(|&i| {
            let i = i as usize;
            Spot {
                triangle: candidates.triangle[i],
                bary: candidates.bary[i],
                position: candidates.position[i],
                normal: surface.face_normal(candidates.triangle[i] as usize),
            }
        })
        .collect();
    let spaced = !uniform || soft;
    let spacing: Vec<f32> = if spaced {
        kept.par_iter()
            .map(|&i| candidates.scale(i as usize) / candidates.mask(i as usize).clamp(1.0 / 16.0, 1.0).sqrt())
            .collect()
    } else {
        Vec::new()
    };
    let allowed = |t: usize, bary: Vec2| {
        (place.parts.is_empty() || place.parts.contains(&surface.triangle_part[t]))
            && (place.masks.is_empty() || {
                let (p, n, uv) = surface.point(t, bary);
                place
                    .masks
                    .iter()
                    .all(|m| mask_value(m, surface, curvature, t, bary, p, n, uv) > 0.0)
            })
    };
    particles::relax(
        &mut located,
        |spot, step| {
            let length = step.length();
            if !(length > 0.0 && length.is_finite()) {
                return *spot;
            }
            let stop = walk::slide(
                surface,
                adjacency,
                spot.triangle as usize,
                spot.bary,
                step / length,
                length,
                -1.0,
            );
            let s = walk::along_border(surface, adjacency, stop, -1.0);
            if allowed(s.triangle, s.bary) {
                Spot {
                    triangle: s.triangle as u32,
                    bary: s.bary,
                    position: surface.position(s.triangle, s.bary),
                    normal: surface.face_normal(s.triangle),
                }
            } else {
                *spot
            }
        },
        spaced.then_some(&spacing[..]),
        area,
    );
    located
        .par_iter()
        .zip(&kept)
        .enumerate()
        .map(|(rank, (&Spot { triangle, bary, .. }, &i))| {
            let (position, normal, _) = surface.point(triangle as usize, bary);
            let mut p = Particle {
                position,
                normal,
                triangle,
                bary,
                id: (place.layer as u32) << ID_RANK_BITS | rank as u32,
                layer: place.layer,
                part: surface.triangle_part[triangle as usize],
                size: 1.0,
            };
            p.size = candidates.scale(i as usize)
                * (1.0 + place.size_variation * p.stream(seed, Purpose::ParticleSize).signed());
            p
        })
        .collect()
}

/// Area-uniform candidates at `rate` per unit area over the selected triangles, each kept with
/// probability (s_min / s)², none where the masks are zero. Counts per triangle come from the area
/// before it (`below`, one entry more than `selected`) and a random offset (systematic sampling),
/// so tiny and huge triangles both get exactly their share; positions from per-triangle streams
/// of `purpose` (the probe's differ from the candidates proper).
#[allow(clippy::too_many_arguments)]
fn generate(
    surface: &Surface,
    selected: &[u32],
    below: &[f64],
    rate: f64,
    seed: u64,
    purpose: Purpose,
    place: &Placement,
    curvature: Curvature,
    s_min: f32,
) -> Candidates {
    let layer = place.layer as u64;
    let carry = Stream::new(hash(&[seed, layer, Purpose::CandidateCarry.key()])).f32() as f64;
    // Where each triangle's candidates start (one entry more than `selected`).
    let offsets: Vec<usize> = below
        .par_iter()
        .map(|&a| ((carry + a * rate).floor() - carry.floor()) as usize)
        .collect();
    let scaled = !place.density.is_empty();
    let masked = !place.masks.is_empty();
    let mut out = Candidates::zeroed(offsets[selected.len()], scaled, masked);
    // Blocks of triangles, each writing its own stretch; rejected candidates leave gaps there,
    // closed afterwards.
    let block_starts: Vec<usize> = (0..selected.len()).step_by(GENERATE_BLOCK).collect();
    let mut blocks = Vec::with_capacity(block_starts.len());
    let mut rest = out.as_mut();
    for &k in &block_starts {
        let end = (k + GENERATE_BLOCK).min(selected.len());
        let (own, tail) = rest.split_at(offsets[end] - offsets[k]);
        blocks.push((k..end, own));
        rest = tail;
    }
    let kept: Vec<usize> = blocks
        .into_par_iter()
        .map(|(triangles, own)| {
            let mut n_kept = 0;
            for k in triangles {
                let t = selected[k];
                let [a, b, c] = surface.corners(t as usize);
                for j in 0..(offsets[k + 1] - offsets[k]) as u64 {
                    let mut s = Stream::new(hash(&[seed, layer, purpose.key(), t as u64, j]));
                    let (mut u, mut v) = (s.f32(), s.f32());
                    if u + v > 1.0 {
                        (u, v) = (1.0 - u, 1.0 - v);
                    }
                    let bary = Vec2::new(u, v);
                    let position = a * (1.0 - u - v) + b * u + c * v;
                    let scale = place.density.iter().fold(1.0f32, |acc, d| {
                        acc * (1.0 + (d.scale - 1.0) * d.region.weight(position))
                    });
                    let ratio = s_min / scale;
                    if ratio < 1.0 && s.f32() >= ratio * ratio {
                        continue;
                    }
                    // Normal and UV only for the masks that read them.
                    if masked {
                        let (_, normal, uv) = surface.point(t as usize, bary);
                        let mask = place.masks.iter().fold(1.0f32, |acc, m| {
                            acc * mask_value(m, surface, curvature, t as usize, bary, position, normal, uv)
                        });
                        if mask <= 0.0 {
                            continue;
                        }
                        own.mask[n_kept] = mask;
                    }
                    if scaled {
                        own.scale[n_kept] = scale;
                    }
                    own.triangle[n_kept] = t;
                    own.bary[n_kept] = bary;
                    own.position[n_kept] = position;
                    n_kept += 1;
                }
            }
            n_kept
        })
        .collect();
    if kept.iter().sum::<usize>() < out.len() {
        let pieces: Vec<(usize, usize)> = block_starts.iter().map(|&k| offsets[k]).zip(kept).collect();
        out.compact(&pieces);
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn mask_value(
    m: &Mask,
    surface: &Surface,
    curvature: Curvature,
    t: usize,
    bary: Vec2,
    p: Vec3,
    n: Vec3,
    uv: Vec2,
) -> f32 {
    match m {
        Mask::Region(r) => r.weight(p),
        Mask::VertexColor(c) => surface.vertex_color(t, bary)[*c].clamp(0.0, 1.0),
        Mask::Texture(tex) => tex.texel(uv)[0] as f32 / 255.0,
        Mask::Facing { direction, falloff } => smoothstep(0.0, 1.0, 0.5 + 0.5 * n.dot(*direction) / falloff.max(1e-6)),
        Mask::Curvature { convex, scale } => {
            let Some(h) = curvature else { return 1.0 };
            let h = surface.interpolate(h, t, bary);
            smoothstep(0.0, 1.0, if *convex { h } else { -h } / scale.max(1e-12))
        }
    }
}

/// Keeps particle k when its mask value exceeds its progressive rank (0 = most important): the
/// ranks come from eliminating the set down by halves, so every prefix is itself blue noise.
fn thin_by_mask(masks: &[f32], points: &[Vec3], scales: &[f32], area: f64, seed: u64, layer: u16) -> Vec<u32> {
    let n = points.len();
    let mut threshold = vec![0.0f32; n];
    let mut current: Vec<u32> = (0..n as u32).collect();
    while current.len() > 1 {
        let pts: Vec<Vec3> = current.iter().map(|&i| points[i as usize]).collect();
        let sc: Vec<f32> = current.iter().map(|&i| scales[i as usize]).collect();
        let half = current.len() / 2;
        let survivors = particles::eliminate(&pts, Some(&sc), area, half);
        let mut survive = vec![false; current.len()];
        for &s in &survivors {
            survive[s as usize] = true;
        }
        let band = current.len() as f32 / n as f32;
        for (k, &i) in current.iter().enumerate() {
            if !survive[k] {
                // Within a band the order is random: jitter the threshold across it.
                let mut s = Stream::new(hash(&[seed, layer as u64, Purpose::MaskThreshold.key(), i as u64]));
                threshold[i as usize] = band * (0.5 + 0.5 * s.f32());
            }
        }
        current = survivors.iter().map(|&s| current[s as usize]).collect();
    }
    (0..n as u32)
        .filter(|&k| masks[k as usize] > threshold[k as usize])
        .collect()
}

/// Spacing statistics of a seeded set (`impasto particles --stats`).
#[derive(Debug, Clone, Copy)]
pub struct SeedStats {
    /// How many particles.
    pub count: usize,
    /// Area the particles cover (the selected triangles), world units².
    pub area: f64,
    /// Relative radius ρ = d_min / d_max (d_max the densest-packing distance for this count and area).
    pub relative_radius: f32,
    /// Mean nearest-neighbour distance / d_max.
    pub mean_nearest: f32,
    /// Coefficient of variation of the density (count / area) across four groups of triangles
    /// sorted by size, each holding a quarter of the area: 0 when density ignores triangle size.
    pub density_cv: f32,
}

/// Measures `particles` seeded over the triangles of `parts` (empty = all).
pub fn stats(surface: &Surface, parts: &[u32], particles: &[Particle]) -> SeedStats {
    let mut tris: Vec<(f64, u32)> = (0..surface.triangles.len() as u32)
        .filter(|&t| parts.is_empty() || parts.contains(&surface.triangle_part[t as usize]))
        .map(|t| (surface.triangle_area(t as usize) as f64, t))
        .collect();
    tris.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let area: f64 = tris.iter().map(|t| t.0).sum();
    // Group by triangle size, a quarter of the area each.
    let mut group = vec![0u8; surface.triangles.len()];
    let mut group_area = [0.0f64; 4];
    let mut acc = 0.0;
    for &(a, t) in &tris {
        let g = ((acc / area * 4.0) as usize).min(3);
        group[t as usize] = g as u8;
        group_area[g] += a;
        acc += a;
    }
    let mut counts = [0usize; 4];
    for p in particles {
        counts[group[p.triangle as usize] as usize] += 1;
    }
    let densities: Vec<f64> = (0..4)
        .filter(|&g| group_area[g] > 0.0)
        .map(|g| counts[g] as f64 / group_area[g])
        .collect();
    let mean = densities.iter().sum::<f64>() / densities.len().max(1) as f64;
    let var = densities.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / densities.len().max(1) as f64;
    let points: Vec<Vec3> = particles.iter().map(|p| p.position).collect();
    let n = points.len();
    let d_max = if n > 0 {
        (2.0 * area / (3f64.sqrt() * n as f64)).sqrt() as f32
    } else {
        0.0
    };
    SeedStats {
        count: n,
        area,
        relative_radius: particles::relative_radius(&points, area),
        mean_nearest: if d_max > 0.0 {
            particles::mean_nearest_neighbour(&points) / d_max
        } else {
            0.0
        },
        density_cv: if mean > 0.0 { (var.sqrt() / mean) as f32 } else { 0.0 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::geometry::{MeshData, Part, Vertices};
    use glam::Mat4;

    /// A unit square whose left half is 2 triangles and right half 2·40² triangles.
    fn uneven_square() -> Surface {
        let mut m = MeshData::new(vec![Part {
            name: "sq".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let p = [
            Vec3::ZERO,
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(0.5, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        m.append(0, Vertices::new(&p), [[0, 1, 2], [0, 2, 3]]);
        let n = 40;
        let mut q = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                q.push(Vec3::new(0.5 + 0.5 * i as f32 / n as f32, j as f32 / n as f32, 0.0));
            }
        }
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let a = (j * (n + 1) + i) as u32;
                tris.push([a, a + 1, a + n as u32 + 2]);
                tris.push([a, a + n as u32 + 2, a + n as u32 + 1]);
            }
        }
        m.append(0, Vertices::new(&q), tris);
        Surface::assemble(vec![("sq".into(), Mat4::IDENTITY, m)])
    }

    #[test]
    fn count_and_density_follow_area_not_triangles() {
        let s = uneven_square();
        let place = Placement {
            size_variation: 0.3,
            ..Placement::uniform(0, vec![], Count::Amount(4000))
        };
        let ps = seed_layer(&s, &Adjacency::new(&s), None, 7, &place);
        assert_eq!(ps.len(), 4000);
        let left = ps.iter().filter(|p| p.position.x < 0.5).count() as f32;
        assert!(
            (left / ps.len() as f32 - 0.5).abs() < 0.03,
            "left share {}",
            left / ps.len() as f32
        );
        assert!(
            ps.iter()
                .all(|p| p.position.z.abs() < 1e-6 && (0.0..=1.0).contains(&p.position.y))
        );
        assert!(ps.iter().all(|p| (0.7..=1.3).contains(&p.size)));
    }

    #[test]
    fn deterministic_and_ids_unique_across_layers() {
        let s = uneven_square();
        let a = Placement::uniform(0, vec![], Count::Spacing(0.05));
        let b = Placement::uniform(1, vec![], Count::Spacing(0.05));
        let pa = seed_layer(&s, &Adjacency::new(&s), None, 3, &a);
        assert_eq!(pa, seed_layer(&s, &Adjacency::new(&s), None, 3, &a));
        let pb = seed_layer(&s, &Adjacency::new(&s), None, 3, &b);
        assert!(pa.iter().all(|p| pb.iter().all(|q| q.id != p.id)));
        assert_eq!(std::mem::size_of::<Particle>(), 52);
        // Spacing is the densest-packing distance: count = area / (d² √3 / 2).
        let expected = 1.0 / (0.05f64 * 0.05 * 3f64.sqrt() / 2.0);
        assert!((pa.len() as f64 - expected).abs() < 2.0, "{} vs {expected}", pa.len());
    }

    #[test]
    fn regions_are_soft_and_invertible() {
        let r = Region {
            shape: Shape::Sphere {
                centre: Vec3::ZERO,
                radius: 1.0,
            },
            falloff: 0.5,
            invert: false,
        };
        assert_eq!(r.weight(Vec3::ZERO), 1.0);
        assert_eq!(r.weight(Vec3::X * 2.0), 0.0);
        assert!((r.weight(Vec3::X * 1.25) - 0.5).abs() < 1e-6);
        let b = Region {
            shape: Shape::Box {
                centre: Vec3::ZERO,
                half: Vec3::ONE,
            },
            falloff: 0.0,
            invert: true,
        };
        assert_eq!(b.weight(Vec3::ZERO), 0.0);
        assert_eq!(b.weight(Vec3::X * 1.5), 1.0);
        let p = Region {
            shape: Shape::Plane {
                point: Vec3::ZERO,
                normal: Vec3::Y,
            },
            falloff: 0.0,
            invert: false,
        };
        assert_eq!(p.weight(Vec3::Y), 1.0);
        assert_eq!(p.weight(-Vec3::Y), 0.0);
    }
}
