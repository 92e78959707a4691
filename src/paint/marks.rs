//! What makes a stroke read as paint along its length, drawn once per stroke: the bristle furrows
//! it carries and the shape of its two ends.
//!
//! Everything here is in the stroke's own coordinates (u across its width, v along its length,
//! both 0..1; ends in half widths), so a furrow or a ragged end stays on its stroke as a turntable
//! turns: only its fading at small sizes depends on the frame, as the brush's level of detail does.

use crate::rng::Stream;

/// A stroke's furrows and ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marks {
    /// Bristle furrows across the width (0: none). The 1887 faces' strokes, 8–12 px wide on a
    /// 400 px face, show three to five grooves each.
    pub furrows: f32,
    /// Where the first furrow lies across the width, in furrows (0..1); also shifts the clumps.
    pub phase: f32,
    /// How many furrows the grooves drift sideways over the stroke's length: bristles do not run
    /// exactly parallel to the stroke.
    pub slant: f32,
    /// Clumps of paint along each furrow over the stroke's length: a groove deepens and fills in
    /// as the bristles load and unload, so it breaks instead of running as one ribbon; also the
    /// pulses of the stroke's chatter (its paint standing higher and lighter), as many.
    pub clumps: f32,
    /// The lifting end's shape, in half widths cut back from the square end: `round` at the
    /// sides (a rounded end), `point` growing linearly from the centre line (a tapered one) and
    /// `ragged` per furrow (bristles lifting off one by one).
    pub lift: EndShape,
    /// The landing end's shape, as `lift`: blunter, as a loaded brush touches down.
    pub land: EndShape,
}

/// How far an end of a stroke is cut back from square, half widths: see [`Marks::lift`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndShape {
    /// Times the square of the distance from the centre line (0 there, 1 at the sides).
    pub round: f32,
    /// Times that distance.
    pub point: f32,
    /// Times a number 0..1 drawn per furrow.
    pub ragged: f32,
}

impl EndShape {
    /// A square end.
    pub const SQUARE: EndShape = EndShape {
        round: 0.0,
        point: 0.0,
        ragged: 0.0,
    };
}

impl Marks {
    /// No furrows and square ends: the brush profile swept as it is (contours, flow streaks).
    pub const NONE: Marks = Marks {
        furrows: 0.0,
        phase: 0.0,
        slant: 0.0,
        clumps: 0.0,
        lift: EndShape::SQUARE,
        land: EndShape::SQUARE,
    };

    /// A stroke's marks from its own stream (a `Purpose::Marks` stream).
    pub fn draw(s: &mut Stream) -> Marks {
        let furrows = 3.0 + 3.0 * s.f32();
        let phase = s.f32();
        let slant = 0.6 * s.signed();
        let clumps = 4.0 + 5.0 * s.f32();
        // Lifting ends taper to a point, some rounder, most broken into bristles, as the 1887
        // faces' strokes do.
        let lift = EndShape {
            round: 0.2 + 0.5 * s.f32(),
            point: 0.3 + 0.9 * s.f32(),
            ragged: 0.2 + 0.6 * s.f32(),
        };
        let land = EndShape {
            round: 0.2 + 0.5 * s.f32(),
            point: 0.0,
            ragged: 0.3 * s.f32(),
        };
        Marks {
            furrows,
            phase,
            slant,
            clumps,
            lift,
            land,
        }
    }
}
