//! The built-in head: a stylised bearded man after Van Gogh's self-portraits, as
//! separate watertight parts (skin, eyes, hair, beard, eyebrows, and the coat and shirt of
//! the bust) built from SDFs.

use crate::noise::{fbm, smoothstep};
use crate::surface::sdf::{
    SurfaceCells, TriMesh, capsule, ellipsoid, polygonise, polygonise_cells, polygonise_traced, round_box,
    smooth_intersection, smooth_subtraction, smooth_union, sphere,
};
use glam::{Mat3, Vec3};
use rayon::prelude::*;

/// One separately meshed part of the head with its flat base colour (linear RGB) and, for the
/// eyes, vertex colours (white, iris, pupil) multiplying it.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadPart {
    /// The part's name, as layers select it.
    pub name: &'static str,
    /// Its mesh, in metres.
    pub mesh: TriMesh,
    /// Flat base colour, linear RGB.
    pub base_color: Vec3,
    /// Vertex colours multiplying the base colour (the eyes), if any.
    pub colors: Option<Vec<Vec3>>,
}

/// Grid spacing in metres that gives about 1.5 mm features at head scale.
pub const DEFAULT_CELL: f32 = 0.0016;

/// The bust (the coat, the shirt and the body under them) is modelled at life size in a frame of
/// its own and set under the head scaled by this about the top of its collar at the back, then
/// raised: at 0.9 the shoulders span 0.4 m against the head's 0.16 m, the two-and-a-half head
/// widths of the self-portraits (life size gives 2.8), and the 2.8 cm lift brings the collar up
/// to the beard, so the chin sits on the collar as in the paintings.
const BUST_SCALE: f32 = 0.9;
const BUST_PIVOT: Vec3 = Vec3::new(0.0, -0.16, NECK_Z);
const BUST_LIFT: f32 = 0.028;
/// The neck's axis (vertical, through x = 0 and this z), shared by the head and the bust.
const NECK_Z: f32 = -0.03;
/// The neck's radius in the bust's frame (the collars hug it) and in the head's.
const COLLAR_NECK_R: f32 = 0.055;
const NECK_R: f32 = COLLAR_NECK_R * BUST_SCALE;
/// Height of the flat cut closing the neck (hidden inside the shirt collar) and of the one
/// closing the coat at the bottom of the bust, in the bust's frame and in the head's.
const BUST_NECK_CUT: f32 = -0.24;
const BUST_COAT_CUT: f32 = -0.38;
const NECK_CUT: f32 = BUST_PIVOT.y + (BUST_NECK_CUT - BUST_PIVOT.y) * BUST_SCALE + BUST_LIFT;
const COAT_CUT: f32 = BUST_PIVOT.y + (BUST_COAT_CUT - BUST_PIVOT.y) * BUST_SCALE + BUST_LIFT;
/// The clothes are broad and smooth, so they are meshed on grids this much coarser.
const COAT_CELL_SCALE: f32 = 2.0;
const SHIRT_CELL_SCALE: f32 = 1.25;
/// Eyeball radius and the two eyeball centres (the left eye is at +x, the head's left).
const EYE_R: f32 = 0.0125;
const EYE_L: Vec3 = Vec3::new(0.032, -0.004, 0.06);
const EYE_R_POS: Vec3 = Vec3::new(-0.032, -0.004, 0.06);
/// Cranium ellipsoid, shared by the skin and the hair shell.
/// Deep at the back (20.8 cm from the brow to the back of the skull, 1.36 times its width) and
/// tall, so the forehead stands high above the brows and the skull outweighs the face.
const CRANIUM_C: Vec3 = Vec3::new(0.0, 0.02, -0.022);
const CRANIUM_R: Vec3 = Vec3::new(0.079, 0.097, 0.108);

/// Centre of the left ear (mirrored for the right).
/// Between the brows' and the nose's heights, behind the jaw, 1 cm proud of the skull.
const EAR: Vec3 = Vec3::new(0.079, -0.017, -0.022);
/// The left moustache lock, from under the nose to over the mouth corner.
const MOUSTACHE: (Vec3, Vec3) = (Vec3::new(0.004, -0.058, 0.102), Vec3::new(0.027, -0.074, 0.085));

/// Semi-axes (in y and z) of the ellipse that bounds the beard seen from the side.
const BEARD_LINE: (f32, f32) = (0.112, 0.11);

/// Hair is combed back along meridians around this pole (forward and up).
const SWEEP_POLE: Vec3 = Vec3::new(0.0, 0.447_213_6, 0.894_427_2);

/// Blue-grey eyes; Van Gogh's red-orange hair and beard (linear RGB).
const EYE_COLOR: Vec3 = Vec3::new(0.07, 0.1, 0.11);
const HAIR_COLOR: Vec3 = Vec3::new(0.62, 0.12, 0.02);

/// Precomputed frames for the tilted features, so evaluation does no trigonometry.
struct Head {
    ear: Mat3,
    jaw: Mat3,
    nose: Mat3,
    brow: Mat3,
    shoulder: Mat3,
}

/// Mirror into the +x half so symmetric features are written once.
fn sym(p: Vec3) -> Vec3 {
    Vec3::new(p.x.abs(), p.y, p.z)
}

/// Signed distance to the plane through `o` with normal `n` (need not be unit):
/// positive on the side `n` points to, which is the side a cut removes.
fn plane(p: Vec3, o: Vec3, n: Vec3) -> f32 {
    n.normalize().dot(p - o)
}

impl Head {
    fn new() -> Head {
        Head {
            // Ears lean back at the top and flare out at the back.
            ear: Mat3::from_rotation_y(-0.35) * Mat3::from_rotation_x(0.25),
            // The jaw's lower edge climbs from the chin toward the ear.
            jaw: Mat3::from_rotation_x(-0.25),
            // The nose bridge runs down and forward.
            nose: Mat3::from_rotation_x(0.56),
            // The brows droop a little at their outer ends.
            brow: Mat3::from_rotation_z(0.18) * Mat3::from_rotation_y(-0.35),
            // The trapezius slopes down from the neck to the shoulder point.
            shoulder: Mat3::from_rotation_z(0.45),
        }
    }

    fn skin(&self, p: Vec3) -> f32 {
        let s = sym(p);
        let mut d = ellipsoid(p - CRANIUM_C, CRANIUM_R);

        // Lower face: a rounded box narrowing toward the chin and the front, its
        // lower edge rising toward the ear, so the jaw reads as a few clear planes.
        let jp = self.jaw * (p - Vec3::new(0.0, -0.066, 0.016));
        let taper = (1.0 + 0.9 * smoothstep(0.01, 0.06, -jp.y)) * (1.0 + 0.35 * smoothstep(0.0, 0.06, jp.z));
        let jaw = round_box(Vec3::new(jp.x * taper, jp.y, jp.z), Vec3::new(0.054, 0.05, 0.06), 0.028) / taper;
        d = smooth_union(d, jaw, 0.03);
        d = blend_in(d, near(p, Vec3::new(0.0, -0.106, 0.07), 0.025), 0.015, || {
            ellipsoid(p - Vec3::new(0.0, -0.106, 0.07), Vec3::new(0.022, 0.016, 0.018))
        });
        // Muzzle: the dental arch pushing the mouth forward.
        d = blend_in(d, near(p, Vec3::new(0.0, -0.068, 0.062), 0.035), 0.015, || {
            ellipsoid(p - Vec3::new(0.0, -0.068, 0.062), Vec3::new(0.032, 0.028, 0.03))
        });

        // Cheekbones with their arches back to the ears, and the brow ridge: the hard
        // planes of a gaunt face.
        d = blend_in(d, near(s, Vec3::new(0.057, -0.014, 0.03), 0.046), 0.015, || {
            let bone = ellipsoid(s - Vec3::new(0.047, -0.016, 0.055), Vec3::new(0.023, 0.013, 0.019));
            let arch = capsule(s, Vec3::new(0.05, -0.014, 0.045), Vec3::new(0.068, -0.01, 0.0), 0.008);
            bone.min(arch)
        });
        d = blend_in(d, near(s, Vec3::new(0.025, 0.015, 0.072), 0.042), 0.016, || {
            capsule(s, Vec3::new(0.0, 0.017, 0.0825), Vec3::new(0.05, 0.015, 0.064), 0.0115)
        });

        // Eye sockets carved deep under the brow; heavy lids leave an almond opening.
        let eye_bound = near(s, EYE_L + Vec3::new(0.0, 0.002, 0.006), 0.026);
        d = carve_out(d, eye_bound, 0.008, || {
            ellipsoid(s - EYE_L - Vec3::new(0.0, 0.003, 0.011), Vec3::new(0.019, 0.012, 0.012))
        });
        d = blend_in(d, eye_bound, 0.004, || {
            let lid = sphere(s - EYE_L, EYE_R + 0.0024);
            let over = plane(s, EYE_L + Vec3::new(0.0, 0.0045, 0.0), Vec3::new(-0.15, -1.0, 0.0));
            let under = plane(s, EYE_L - Vec3::new(0.0, 0.004, 0.0), Vec3::new(-0.05, 1.0, 0.0));
            smooth_intersection(lid, over, 0.0015).min(smooth_intersection(lid, under, 0.0015))
        });

        // Hollow cheeks under the cheekbones.
        d = carve_out(d, near(s, Vec3::new(0.054, -0.046, 0.062), 0.021), 0.015, || {
            ellipsoid(s - Vec3::new(0.054, -0.046, 0.062), Vec3::new(0.018, 0.02, 0.0135))
        });

        // A strong, straight nose: a wedge widening down the bridge, a tip and wings.
        d = blend_in(d, near(p, Vec3::new(0.0, -0.022, 0.094), 0.045), 0.008, || {
            let np = self.nose * (p - Vec3::new(0.0, -0.017, 0.0975));
            let widen = 1.0 + 0.9 * smoothstep(-0.025, 0.025, -np.y);
            let bridge = round_box(
                Vec3::new(np.x * 1.9 / widen, np.y, np.z + 0.008),
                Vec3::new(0.0125, 0.028, 0.012),
                0.005,
            ) * widen
                / 1.9;
            let tip = sphere(p - Vec3::new(0.0, -0.04, 0.1085), 0.0095);
            let wing = ellipsoid(s - Vec3::new(0.0125, -0.046, 0.093), Vec3::new(0.008, 0.0065, 0.0085));
            smooth_union(smooth_union(bridge, tip, 0.01), wing, 0.006)
        });
        d = carve_out(d, near(s, Vec3::new(0.008, -0.052, 0.099), 0.005), 0.002, || {
            ellipsoid(s - Vec3::new(0.008, -0.052, 0.099), Vec3::new(0.004, 0.0025, 0.004))
        });

        // Lips, parted by a shallow slit.
        let lips_bound = near(p, Vec3::new(0.0, -0.076, 0.09), 0.026);
        d = blend_in(d, lips_bound, 0.008, || {
            let upper = ellipsoid(p - Vec3::new(0.0, -0.07, 0.09), Vec3::new(0.021, 0.006, 0.008));
            let lower = ellipsoid(p - Vec3::new(0.0, -0.081, 0.088), Vec3::new(0.018, 0.0065, 0.009));
            upper.min(lower)
        });
        d = carve_out(d, lips_bound, 0.002, || {
            ellipsoid(p - Vec3::new(0.0, -0.0755, 0.098), Vec3::new(0.021, 0.0012, 0.01))
        });

        // Ears: a thin plate 6 cm tall rimmed by the rolled helix, with a fleshy lobe below and
        // the bowl of the concha carved inside the rim, on a root that joins it to the head. In
        // the ear's frame x points out of the head, y up and z forward.
        d = blend_in(d, near(s, EAR, 0.038), 0.005, || {
            let ep = self.ear * (s - EAR);
            let plate = ellipsoid(ep, Vec3::new(0.0045, 0.03, 0.0175));
            // Distance to the rim's centre line, an ellipse 3 mm inside the plate's outline.
            let e = Vec3::new(0.0, ep.y / 0.027, ep.z / 0.0148).length();
            let helix = Vec3::new(ep.x - 0.0015, (e - 1.0) * 0.0148, 0.0).length() - 0.0034;
            let lobe = ellipsoid(ep - Vec3::new(0.0005, -0.025, 0.004), Vec3::new(0.0048, 0.0095, 0.0078));
            let root = ellipsoid(ep - Vec3::new(-0.007, -0.002, 0.005), Vec3::new(0.0075, 0.02, 0.0095));
            let ear = smooth_union(smooth_union(plate, helix, 0.003), lobe, 0.004).min(root);
            let concha = ellipsoid(ep - Vec3::new(0.0055, -0.003, -0.001), Vec3::new(0.0042, 0.017, 0.0095));
            smooth_subtraction(smooth_union(ear, root, 0.004), concha, 0.0025)
        });

        // Neck, cut flat.
        let neck = capsule(
            p,
            Vec3::new(0.0, -0.04, NECK_Z),
            Vec3::new(0.0, NECK_CUT - 0.04, NECK_Z),
            NECK_R,
        );
        d = smooth_union(d, neck, 0.03);
        d.max(NECK_CUT - p.y)
    }

    fn hair(&self, p: Vec3) -> f32 {
        let q = p - CRANIUM_C;
        let base = ellipsoid(q, CRANIUM_R);
        // Cut below by a plane rising steeply from the nape under the skull to above the ears, and in front
        // by a high hairline receding at the temples.
        let below = plane(p, Vec3::new(0.0, -0.075, -0.09), Vec3::new(0.0, -1.0, 1.2));
        let hairline_z = 0.052 - 9.0 * p.x * p.x;
        let front = plane(p, Vec3::new(0.0, 0.085, hairline_z), Vec3::new(0.0, -0.35, 1.0));
        // The shell lies between base + 4 mm inside and base + at most 20 mm outside:
        // away from that band (or the cuts) a cheap bound is enough.
        let coarse = ((base - 0.02) / 1.6).max(-(base + 0.004)).max(below).max(front);
        if coarse > 0.01 {
            return coarse;
        }
        // Locks are combed back from the hairline: they follow meridians of a pole
        // pointing forward and up, so noise is tight across meridians and loose
        // along them. Measuring across as arc length keeps locks a constant width
        // and lets them merge calmly toward the poles; the longitude seam lies in
        // the face and the nape, where the hair is cut away.
        let r = q.length();
        let cos_along = (q.dot(SWEEP_POLE) / r.max(1e-6)).clamp(-1.0, 1.0);
        let across = q.x.atan2(q.dot(SWEEP_POLE.cross(Vec3::X))) * r * (1.0 - cos_along * cos_along).sqrt();
        let locks = fbm(Vec3::new(across * 90.0, cos_along.acos() * 2.0, r * 25.0), 3, 11);
        let lumps = fbm(q * 30.0, 2, 23);
        let ridge = 1.0 - 2.0 * locks.abs();
        let thick = 0.008 + 0.005 * ridge + 0.002 * lumps;
        // Fuller at the back and sides, flat over the forehead.
        let fuller = 0.004 * smoothstep(0.0, 0.09, -q.z);
        let shell = ((base - thick - fuller) / 1.6).max(-(base + 0.004));
        smooth_intersection(smooth_intersection(shell, below, 0.004), front, 0.006)
    }

    fn beard(&self, p: Vec3) -> f32 {
        let s = sym(p);
        // Beard line: from the sideburn in front of the ear down to the mouth corner;
        // behind and below, seen from the side, it is a curve following the jaw
        // from the sideburn round under the jaw angle and forward under the chin.
        let cheek = plane(s, Vec3::new(0.0, 0.01, -0.005), Vec3::new(0.0, 1.0, 0.85));
        let jaw_line = ellipsoid(
            Vec3::new(0.0, p.y + 0.04 - 5.0 * p.x * p.x, p.z - 0.07),
            Vec3::new(1.0, BEARD_LINE.0, BEARD_LINE.1),
        );
        let ear = near(s, EAR + Vec3::new(0.0, 0.004, -0.004), 0.026);
        let region = smooth_intersection(cheek, jaw_line, 0.012).max(-ear);
        // Moustache: two drooping locks from under the nose over the mouth corners.
        let m_bound = capsule(s, MOUSTACHE.0, MOUSTACHE.1, 0.009);
        if region > 0.016 && m_bound > 0.01 {
            return (region - 0.006).min(m_bound);
        }
        let base = self.skin(p);
        let curls = fbm(Vec3::new(p.x * 80.0, p.y * 25.0, p.z * 80.0), 3, 37) + fbm(p * 35.0, 2, 43);
        // Short on the cheeks, fuller at the chin; around the jaw it fills out to a
        // rounded mass rather than copying the jaw's flat planes.
        let chin = smoothstep(0.09, 0.13, -p.y) * (1.0 - smoothstep(0.0, 0.04, s.x));
        let thick = 0.007 + 0.003 * curls + 0.008 * smoothstep(0.07, 0.11, -p.y) + 0.007 * chin;
        let mass = ellipsoid(p - Vec3::new(0.0, -0.066, 0.035), Vec3::new(0.064, 0.075, 0.08)) - 0.003 * curls;
        let fill = (base - mass).min(thick + 0.006);
        let thick = -smooth_union(-thick, -fill, 0.006);
        // A smooth mask instead of a cut: the hair thins to nothing over the last
        // centimetre or so and dives under the skin, so every edge is soft.
        let t = smoothstep(-0.005, 0.02, -region);
        let thick = thick * t - 0.006 * (1.0 - t);
        let shell = ((base - thick) / 1.5).max(-(base + 0.004));
        let lower_lip = ellipsoid(p - Vec3::new(0.0, -0.081, 0.1), Vec3::new(0.017, 0.0065, 0.02));
        let beard = smooth_subtraction(shell, lower_lip, 0.003).max(region - 0.006);
        let moustache = capsule(s, MOUSTACHE.0, MOUSTACHE.1, 0.0065) - 0.0015 * fbm(p * 250.0, 2, 41);
        smooth_union(beard, moustache / 1.4, 0.006)
    }

    /// The body under the clothes: chest, the trapezius sloping from the neck to the
    /// shoulder points, deltoids and the tops of the arms, as one smooth solid.
    fn torso(&self, p: Vec3) -> f32 {
        let s = sym(p);
        let chest = round_box(
            p - Vec3::new(0.0, -0.42, NECK_Z - 0.005),
            Vec3::new(0.17, 0.17, 0.1),
            0.06,
        );
        let slope = round_box(
            self.shoulder * (s - Vec3::new(0.09, -0.258, NECK_Z - 0.01)),
            Vec3::new(0.115, 0.035, 0.072),
            0.03,
        );
        let deltoid = ellipsoid(
            s - Vec3::new(0.166, -0.298, NECK_Z - 0.008),
            Vec3::new(0.04, 0.045, 0.056),
        );
        let arm = capsule(
            s,
            Vec3::new(0.168, -0.3, NECK_Z - 0.012),
            Vec3::new(0.19, -0.44, NECK_Z - 0.012),
            0.035,
        );
        // The root of the neck and the upper chest, filling between the two slopes.
        let root = ellipsoid(p - Vec3::new(0.0, -0.252, NECK_Z + 0.01), Vec3::new(0.09, 0.05, 0.08));
        let d = smooth_union(smooth_union(chest, slope, 0.04), root, 0.04);
        let d = smooth_union(d, deltoid, 0.03);
        smooth_union(d, arm, 0.03)
    }

    /// The coat's field at a world point: its life-size field in the bust's frame, scaled.
    fn coat(&self, p: Vec3) -> f32 {
        self.coat_in_bust(to_bust(p)) * BUST_SCALE
    }

    /// The shirt's field at a world point.
    fn shirt(&self, p: Vec3) -> f32 {
        self.shirt_in_bust(to_bust(p)) * BUST_SCALE
    }

    fn coat_in_bust(&self, p: Vec3) -> f32 {
        let s = sym(p);
        let body = self.torso(p);
        // Cheap bound away from the surface (the collar and lapels stand at most 2 cm
        // proud of the body).
        let coarse = body.max(BUST_COAT_CUT - p.y);
        if coarse > 0.03 {
            return coarse - 0.02;
        }
        // The openings, lapels and buttons are drawn in x and y; this keeps them
        // to the front.
        let ahead = NECK_Z - p.z;
        let (open, vest) = (jacket_vee(s).max(ahead), vest_vee(s).max(ahead));
        // Lapels: a band beside the jacket's opening, widening down the chest and
        // standing proud of the cloth, easing down at its outer edge like a fold.
        let width = 0.02 + 0.2 * (-0.19 - p.y).max(0.0);
        let lapel = 0.006
            * (1.0 - smoothstep(width - 0.012, width, jacket_vee(s)))
            * smoothstep(0.195, 0.205, -p.y)
            * smoothstep(NECK_Z, NECK_Z + 0.02, p.z);
        let mut d = body - lapel;
        // Collar: a band around the neck, standing higher at the back, flaring down
        // into the shoulders; the opening cuts it open at the front.
        let q = Vec3::new(p.x, 0.0, p.z - NECK_Z);
        let rho = q.length();
        let front = q.z / rho.max(1e-6);
        let flare = 0.071 + 0.3 * (-0.2 - p.y).max(0.0);
        let top = -0.157 - 0.018 * (front + 1.0);
        let collar = smooth_intersection(
            // Thinning to nothing below, so it dives into the shoulders without a ledge.
            (rho - flare).abs() - 0.009 + 0.4 * (-0.215 - p.y).max(0.0),
            p.y - top,
            0.006,
        );
        d = smooth_union(d, collar, 0.012);
        // A little unevenness in the cloth.
        d += 0.0015 * fbm(p * 18.0, 2, 61);
        // The jacket opens onto the waistcoat 9 mm below its surface, the waistcoat onto
        // the shirt; buttons close the waistcoat below its opening.
        d = smooth_subtraction(d, smooth_intersection(open, -(body + 0.009), 0.005), 0.008);
        d = smooth_subtraction(d, smooth_intersection(vest, -(body + 0.022), 0.005), 0.005);
        for y in [-0.316, -0.351] {
            let button = (Vec3::new(p.x, p.y - y, 0.0).length() - 0.0065)
                .max(body + 0.005)
                .max(ahead);
            d = smooth_union(d, button, 0.002);
        }
        d.max(BUST_COAT_CUT - p.y)
    }

    fn shirt_in_bust(&self, p: Vec3) -> f32 {
        let s = sym(p);
        // Collar: a solid band hugging the neck, which ends hidden inside it.
        let rho = Vec3::new(p.x, 0.0, p.z - NECK_Z).length();
        let collar = smooth_intersection(rho - COLLAR_NECK_R - 0.006, (p.y + 0.203).abs() - 0.044, 0.004);
        // The collar's ends part in a narrow V at the throat, over a button.
        let notch = (s.x - 0.003 - 0.45 * (p.y + 0.196)).max(-p.z + NECK_Z);
        let collar = smooth_subtraction(collar, notch, 0.002);
        let button = sphere(p - Vec3::new(0.0, -0.214, NECK_Z + COLLAR_NECK_R + 0.005), 0.004);
        let collar = smooth_union(collar, button, 0.002);
        // Front: a layer under the clothes seen through the waistcoat's opening.
        let body = self.torso(p);
        let front = (body + 0.015)
            .max(-(body + 0.035))
            .max(vest_vee(s) - 0.01)
            .max(NECK_Z - p.z);
        smooth_union(collar, front, 0.01)
    }

    fn eyebrows(&self, p: Vec3) -> f32 {
        let s = sym(p);
        let bp = self.brow * (s - Vec3::new(0.034, 0.018, 0.0775));
        let tufts = 0.001 * fbm(p * 300.0, 2, 51);
        (ellipsoid(bp, Vec3::new(0.023, 0.0052, 0.0065)) - tufts) / 1.3
    }
}

/// Signed distance (in x and y) to the V of the jacket's opening, from the collar down
/// to where the lapels meet; negative inside. Takes the mirrored point.
fn jacket_vee(s: Vec3) -> f32 {
    plane(s, Vec3::new(0.0, -0.37, 0.0), Vec3::new(0.18, -0.075, 0.0))
}

/// The same for the narrower V of the waistcoat, showing the shirt.
fn vest_vee(s: Vec3) -> f32 {
    plane(s, Vec3::new(0.0, -0.3, 0.0), Vec3::new(0.11, -0.045, 0.0))
}

/// A world point in the bust's life-size frame.
fn to_bust(p: Vec3) -> Vec3 {
    BUST_PIVOT + (p - BUST_PIVOT - Vec3::Y * BUST_LIFT) / BUST_SCALE
}

/// Distance to a bounding sphere: a lower bound on the distance to anything inside.
fn near(p: Vec3, c: Vec3, r: f32) -> f32 {
    (p - c).length() - r
}

/// Smooth union with a feature evaluated only where its bounding-sphere distance
/// `bound` says it could change `d` (skipping is exact: the blend is then a no-op).
fn blend_in(d: f32, bound: f32, k: f32, feature: impl FnOnce() -> f32) -> f32 {
    if bound >= d + k {
        d
    } else {
        smooth_union(d, feature(), k)
    }
}

/// Smooth subtraction of a feature, skipped (exactly) where it cannot matter.
fn carve_out(d: f32, bound: f32, k: f32, feature: impl FnOnce() -> f32) -> f32 {
    if bound >= k - d {
        d
    } else {
        smooth_subtraction(d, feature(), k)
    }
}

/// Where an eye's catch light sits, turned from its gaze up toward the presets' keys (all of them
/// high): 8.5° off the gaze, on the pupil's rim, as the 1887 portraits place it, and low enough
/// that the heavy upper lid leaves it in sight.
const CATCH_TURN: Vec3 = Vec3::new(0.0, 0.15, 0.0);

/// An eyeball's white, iris, pupil and catch light by the angle from its gaze (forward, a little
/// inward) and from the catch light's direction, each region's edge soft so the eye reads as
/// painted, not cut out. The iris is dark (0.09 linear luminance against the white's 0.58), so it
/// reads as a disc on the eye in the shade of the socket, not as a grey ball.
fn eye_colors(mesh: &TriMesh, centre: Vec3) -> Vec<Vec3> {
    const WHITE: Vec3 = Vec3::new(0.62, 0.58, 0.5);
    const PUPIL: Vec3 = Vec3::new(0.012, 0.012, 0.015);
    const CATCH: Vec3 = Vec3::new(1.0, 0.97, 0.9);
    let gaze = Vec3::new(-centre.x * 2.0, 0.0, 1.0).normalize();
    let catch = (gaze + CATCH_TURN).normalize();
    let degrees = |p: Vec3, axis: Vec3| {
        (p - centre)
            .normalize_or_zero()
            .dot(axis)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    };
    mesh.positions
        .iter()
        .map(|&p| {
            let angle = degrees(p, gaze);
            let iris = 1.0 - ((angle - 23.0) / 4.0).clamp(0.0, 1.0);
            let pupil = 1.0 - ((angle - 11.0) / 3.0).clamp(0.0, 1.0);
            let light = 1.0 - ((degrees(p, catch) - 6.0) / 2.0).clamp(0.0, 1.0);
            WHITE.lerp(EYE_COLOR, iris).lerp(PUPIL, pupil).lerp(CATCH, light)
        })
        .collect()
}

/// Part names in output order.
const NAMES: [&str; 8] = [
    "skin",
    "eye_left",
    "eye_right",
    "hair",
    "beard",
    "eyebrows",
    "coat",
    "shirt",
];

/// Polygonisation box of each part (min, max), with room to spare all round so no
/// part is ever closed off by a box wall.
fn part_box(name: &str) -> (Vec3, Vec3) {
    let eye = Vec3::splat(EYE_R + 0.005);
    match name {
        "skin" => (Vec3::new(-0.11, NECK_CUT - 0.01, -0.14), Vec3::new(0.11, 0.13, 0.14)),
        "eye_left" => (EYE_L - eye, EYE_L + eye),
        "eye_right" => (EYE_R_POS - eye, EYE_R_POS + eye),
        "hair" => (Vec3::new(-0.11, -0.11, -0.17), Vec3::new(0.11, 0.15, 0.09)),
        "beard" => (Vec3::new(-0.1, -0.17, -0.045), Vec3::new(0.1, 0.05, 0.13)),
        "coat" => (Vec3::new(-0.26, COAT_CUT - 0.02, -0.18), Vec3::new(0.26, -0.12, 0.15)),
        "shirt" => (Vec3::new(-0.1, -0.39, -0.12), Vec3::new(0.1, -0.12, 0.12)),
        _ => (Vec3::new(-0.07, -0.005, 0.05), Vec3::new(0.07, 0.04, 0.1)),
    }
}

/// The slope bound each part's field is trusted with inside the polygoniser's narrow band: the
/// smallest of 1.5, 2, 2.5 and 3 with which the band meshes the part at [`DEFAULT_CELL`] exactly as
/// evaluating every point near the surface does (test `the_band_leaves_every_part_unchanged`). The
/// lips' slit, a 1.2 mm ellipsoid whose distance estimate is steep, makes the beard (which embeds
/// the skin) need 3; the lapels' ramps the coat 2.5; the locks' noise the hair 2; the ear's plate,
/// an ellipsoid 4.5 mm thick and 60 mm tall, the skin 2.
fn band_bound(name: &str) -> f32 {
    match name {
        "beard" => 3.0,
        "coat" => 2.5,
        "hair" | "skin" => 2.0,
        _ => 1.5,
    }
}

/// A part's signed distance field.
fn part_field<'h>(head: &'h Head, name: &str) -> Box<dyn Fn(Vec3) -> f32 + Sync + 'h> {
    match name {
        "skin" => Box::new(|p| head.skin(p)),
        "eye_left" => Box::new(|p| sphere(p - EYE_L, EYE_R)),
        "eye_right" => Box::new(|p| sphere(p - EYE_R_POS, EYE_R)),
        "hair" => Box::new(|p| head.hair(p)),
        "beard" => Box::new(|p| head.beard(p)),
        "coat" => Box::new(|p| head.coat(p)),
        "shirt" => Box::new(|p| head.shirt(p)),
        _ => Box::new(|p| head.eyebrows(p)),
    }
}

/// A part's polygonising box (min, max) and grid spacing at head cell `cell` (the clothes' grids
/// are coarser).
fn part_grid(name: &str, cell: f32) -> (Vec3, Vec3, f32) {
    let scale = match name {
        "coat" => COAT_CELL_SCALE,
        "shirt" => SHIRT_CELL_SCALE,
        _ => 1.0,
    };
    let (min, max) = part_box(name);
    (min, max, cell * scale)
}

/// One part's mesh at head cell `cell`, its field trusted with slope bound `lipschitz` inside the
/// narrow band.
fn mesh_part(head: &Head, name: &str, cell: f32, lipschitz: f32) -> TriMesh {
    let (min, max, cell) = part_grid(name, cell);
    polygonise(&*part_field(head, name), min, max, cell, lipschitz)
}

/// The cells each part's surface crosses at [`DEFAULT_CELL`] (in [`NAMES`] order), committed
/// deflated in `head-cells.bin` (68 kB): meshing only those cells evaluates the fields 2.25M times
/// (1.58M of them moving the vertices onto the surface) where searching the grid for them takes
/// 4.2M, and builds the head in 0.55 s on one thread instead of 1.18 s. Test
/// `the_embedded_cells_are_the_polygonisers` holds them equal to what the polygoniser finds.
const EMBEDDED_CELLS: &[u8] = include_bytes!("head-cells.bin");

/// Each part's mesh at [`DEFAULT_CELL`] and the cells its surface crosses, found by searching the
/// grid: what `head-cells.bin` holds.
pub fn traced_parts() -> Vec<(TriMesh, SurfaceCells)> {
    let head = Head::new();
    NAMES
        .par_iter()
        .map(|&name| {
            let (min, max, cell) = part_grid(name, DEFAULT_CELL);
            polygonise_traced(&*part_field(&head, name), min, max, cell, band_bound(name))
        })
        .collect()
}

/// The parts' crossed cells as `head-cells.bin` holds them: deflated (level 9), one after another.
pub fn encode_cells(cells: &[SurfaceCells]) -> Vec<u8> {
    let mut raw = Vec::new();
    for c in cells {
        c.write(&mut raw);
    }
    miniz_oxide::deflate::compress_to_vec(&raw, 9)
}

/// The parts' crossed cells from `encode_cells`' bytes; `None` if they do not decode.
pub fn decode_cells(bytes: &[u8]) -> Option<Vec<SurfaceCells>> {
    let raw = miniz_oxide::inflate::decompress_to_vec(bytes).ok()?;
    let mut rest = raw.as_slice();
    let cells: Option<Vec<SurfaceCells>> = NAMES.iter().map(|_| SurfaceCells::read(&mut rest)).collect();
    cells.filter(|_| rest.is_empty())
}

/// Build every part of the head on a grid of spacing `cell` (metres); smaller is finer.
/// Parts are meshed side by side, each in parallel inside, so the small ones and the serial
/// steps of the large ones fill the cores. At [`DEFAULT_CELL`] each part is meshed from its
/// embedded crossed cells (the same mesh), unless they no longer fit its field.
pub fn build_head(cell: f32) -> Vec<HeadPart> {
    let head = Head::new();
    let embedded = (cell == DEFAULT_CELL).then(|| decode_cells(EMBEDDED_CELLS)).flatten();
    NAMES
        .par_iter()
        .enumerate()
        .map(|(i, &name)| {
            let from_cells = embedded.as_ref().and_then(|cells| {
                let (min, max, cell) = part_grid(name, cell);
                polygonise_cells(&*part_field(&head, name), min, max, cell, &cells[i])
            });
            let mesh = from_cells.unwrap_or_else(|| mesh_part(&head, name, cell, band_bound(name)));
            let (base_color, colors) = match name {
                "skin" => (Vec3::new(0.69, 0.36, 0.19), None),
                "eye_left" => (Vec3::ONE, Some(eye_colors(&mesh, EYE_L))),
                "eye_right" => (Vec3::ONE, Some(eye_colors(&mesh, EYE_R_POS))),
                "hair" | "beard" => (HAIR_COLOR, None),
                "coat" => (Vec3::new(0.08, 0.14, 0.32), None),
                "shirt" => (Vec3::new(0.6, 0.58, 0.5), None),
                _ => (Vec3::new(0.27, 0.06, 0.015), None),
            };
            HeadPart {
                name,
                mesh,
                base_color,
                colors,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::sdf::tests::{assert_no_degenerate, assert_watertight, volume};

    fn bounds(mesh: &TriMesh) -> (Vec3, Vec3) {
        mesh.positions
            .iter()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            })
    }

    #[test]
    fn coarse_parts_are_named_closed_and_outward() {
        let parts = build_head(0.004);
        let names: Vec<&str> = parts.iter().map(|p| p.name).collect();
        assert_eq!(names, NAMES);
        for part in &parts {
            assert!(!part.mesh.triangles.is_empty(), "{} is empty", part.name);
            assert_eq!(part.mesh.positions.len(), part.mesh.normals.len());
            assert_watertight(&part.mesh);
            assert_no_degenerate(&part.mesh);
            assert!(volume(&part.mesh) > 0.0, "{} is inside out", part.name);
            assert!(part.base_color.cmpge(Vec3::ZERO).all() && part.base_color.cmple(Vec3::ONE).all());
            // Nothing reaches its box walls, so no surface was closed off by them.
            let (lo, hi) = bounds(&part.mesh);
            let (bmin, bmax) = part_box(part.name);
            assert!(
                lo.cmpgt(bmin + 0.004).all() && hi.cmplt(bmax - 0.004).all(),
                "{} touches its box",
                part.name
            );
        }
    }

    #[test]
    fn deterministic_across_calls_and_thread_counts() {
        let run = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| build_head(0.004))
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, build_head(0.004));
    }

    #[test]
    fn default_cell_is_dense_closed_and_plausibly_sized() {
        let parts = build_head(DEFAULT_CELL);
        let total: usize = parts.iter().map(|p| p.mesh.triangles.len()).sum();
        assert!(total >= 60_000, "only {total} triangles");
        for part in &parts {
            assert_watertight(&part.mesh);
            assert_no_degenerate(&part.mesh);
        }
        let (lo, hi) = bounds(&parts[0].mesh);
        // Neck cut flat at the bottom, crown about 0.11 m up, nose tip forward.
        assert!((lo.y - NECK_CUT).abs() < 0.003, "neck bottom {}", lo.y);
        assert!((0.1..0.12).contains(&hi.y), "crown {}", hi.y);
        assert!((0.1..0.13).contains(&hi.z), "nose tip {}", hi.z);
        assert!(lo.z > -0.14 && hi.x < 0.1 && lo.x > -0.1);
        // Chin to crown about 0.26 m (the chin is the lowest point of the beard's front).
        let beard = bounds(&parts[4].mesh);
        assert!(
            (0.21..0.27).contains(&(hi.y - beard.0.y)),
            "chin to crown {}",
            hi.y - beard.0.y
        );
        let hair = bounds(&parts[3].mesh);
        assert!(hair.1.y > hi.y && hair.1.y < hi.y + 0.025, "hair top {}", hair.1.y);
        // The bust: cut flat at chest height, shoulders no wider than about 0.22 m
        // either side, the shirt inside the coat's width and above its cut.
        let coat = bounds(&parts[6].mesh);
        let shirt = bounds(&parts[7].mesh);
        assert!((coat.0.y - COAT_CUT).abs() < 0.004, "coat bottom {}", coat.0.y);
        assert!(
            (0.18..0.222).contains(&coat.1.x) && coat.0.x > -0.222,
            "shoulders {:?}",
            coat
        );
        assert!(coat.1.y < -0.12 && coat.1.y > NECK_CUT, "coat top {}", coat.1.y);
        assert!(shirt.0.y > COAT_CUT && shirt.1.y < coat.1.y + 0.01, "shirt {:?}", shirt);
        assert!(shirt.1.x < coat.1.x && shirt.0.x > coat.0.x);
        let total: usize = parts.iter().map(|p| p.mesh.triangles.len()).sum();
        assert!(total < 550_000, "{total} triangles");
    }

    #[test]
    fn the_band_leaves_every_part_unchanged() {
        // Evaluating every point of the blocks near the surface is the definition; the band's
        // bounds must not move a vertex at the default cell.
        let head = Head::new();
        let differ: Vec<&str> = NAMES
            .into_iter()
            .filter(|name| {
                mesh_part(&head, name, DEFAULT_CELL, band_bound(name))
                    != mesh_part(&head, name, DEFAULT_CELL, f32::INFINITY)
            })
            .collect();
        assert!(differ.is_empty(), "{differ:?} differ with the band");
    }

    #[test]
    fn the_embedded_cells_are_the_polygonisers() {
        // The cells the polygoniser finds at the default cell are the committed ones, and meshing
        // only them gives its mesh. `REPLACE=1` rewrites `head-cells.bin` after a change to a field.
        let traced = traced_parts();
        let cells: Vec<SurfaceCells> = traced.iter().map(|(_, c)| c.clone()).collect();
        if std::env::var("REPLACE").is_ok_and(|v| v == "1") {
            let path = concat!(env!("CARGO_MANIFEST_DIR"), "/src/surface/head-cells.bin");
            std::fs::write(path, encode_cells(&cells)).unwrap();
            return;
        }
        assert!(
            decode_cells(EMBEDDED_CELLS) == Some(cells),
            "head-cells.bin is stale: run `REPLACE=1 cargo test --release --lib the_embedded_cells`"
        );
        let head = Head::new();
        for (name, (mesh, cells)) in NAMES.iter().zip(&traced) {
            let (min, max, cell) = part_grid(name, DEFAULT_CELL);
            let from_cells = polygonise_cells(&*part_field(&head, name), min, max, cell, cells);
            assert!(
                from_cells.as_ref() == Some(mesh),
                "{name} differs when meshed from its cells"
            );
        }
        let built = build_head(DEFAULT_CELL);
        assert!(built.iter().zip(&traced).all(|(part, (mesh, _))| part.mesh == *mesh));
    }

    #[test]
    fn clothes_are_solid_and_ordered() {
        let parts = build_head(0.004);
        let names: Vec<&str> = parts.iter().map(|p| p.name).collect();
        assert_eq!(&names[6..], ["coat", "shirt"]);
        // Solids, not shells: each has one closed surface with plenty of volume.
        assert!(volume(&parts[6].mesh) > 0.008, "coat volume {}", volume(&parts[6].mesh));
        assert!(
            volume(&parts[7].mesh) > 0.0003,
            "shirt volume {}",
            volume(&parts[7].mesh)
        );
        assert_eq!(parts[6].base_color, Vec3::new(0.08, 0.14, 0.32));
        assert_eq!(parts[7].base_color, Vec3::new(0.6, 0.58, 0.5));
    }

    /// Whether a ray from `origin` along `dir` (unit) meets the skin, beard, shirt or
    /// coat within 0.4 m.
    fn ray_hits(head: &Head, origin: Vec3, dir: Vec3) -> bool {
        (0..2000).any(|i| {
            let p = origin + dir * (i as f32 * 0.0002);
            head.skin(p) < 0.0 || head.beard(p) < 0.0 || head.shirt(p) < 0.0 || head.coat(p) < 0.0
        })
    }

    #[test]
    fn neck_runs_into_the_clothes_without_a_gap() {
        let head = Head::new();
        // The neck's flat cut is buried in the shirt collar all round.
        for i in 0..64 {
            let a = i as f32 / 64.0 * std::f32::consts::TAU;
            let p = Vec3::new(
                a.sin() * (NECK_R - 0.001),
                NECK_CUT + 0.001,
                NECK_Z + a.cos() * (NECK_R - 0.001),
            );
            assert!(head.skin(p) < 0.0 && head.shirt(p) < 0.0, "neck cut exposed at {p}");
        }
        // Seen from the front and from three-quarters either way, nothing shows
        // through between the chin and the bottom of the bust near the middle.
        for yaw in [0.0f32, 0.65, -0.65] {
            let dir = Vec3::new(-yaw.sin(), 0.0, -yaw.cos());
            let side = Vec3::new(yaw.cos(), 0.0, -yaw.sin());
            for iy in 0..=40 {
                let y = -0.13 + (COAT_CUT + 0.01 + 0.13) * iy as f32 / 40.0;
                // Across the neck's 9.9 cm width.
                for ix in -5..=5 {
                    let origin = Vec3::new(0.0, y, NECK_Z) + side * (ix as f32 * 0.009) - dir * 0.2;
                    assert!(ray_hits(&head, origin, dir), "see-through at yaw {yaw} {origin}");
                }
            }
        }
    }

    /// Thickness of the beard over the skin along +x at height `y` and depth `z`
    /// (zero where there is no beard).
    fn beard_thickness(head: &Head, y: f32, z: f32) -> f32 {
        let mut x = 0.0;
        while head.skin(Vec3::new(x, y, z)) < 0.0 {
            x += 0.0001;
        }
        let skin_x = x;
        let mut outer = skin_x;
        x -= 0.003;
        while x < skin_x + 0.04 {
            if head.beard(Vec3::new(x, y, z)) < 0.0 {
                outer = x;
            }
            x += 0.0001;
        }
        (outer - skin_x).max(0.0)
    }

    #[test]
    fn beard_thins_out_at_its_back_edge_instead_of_being_cut() {
        let head = Head::new();
        for y in [-0.065f32, -0.09] {
            let profile: Vec<f32> = (0..40)
                .map(|i| beard_thickness(&head, y, 0.03 - i as f32 * 0.002))
                .collect();
            assert!(profile[0] > 0.006, "beard too thin at y {y}: {profile:?}");
            assert_eq!(*profile.last().unwrap(), 0.0, "beard reaches the nape at y {y}");
            for w in profile.windows(2) {
                assert!((w[0] - w[1]).abs() < 0.0015, "beard cut off at y {y}: {profile:?}");
            }
        }
    }

    /// First z (marching forward from `z0`) where the skin surface is crossed outward.
    fn skin_front(head: &Head, x: f32, y: f32, z0: f32) -> f32 {
        let mut z = z0;
        while head.skin(Vec3::new(x, y, z)) < 0.0 && z < 0.2 {
            z += 0.0002;
        }
        z
    }

    #[test]
    fn eyes_sit_deep_in_their_sockets() {
        let head = Head::new();
        for c in [EYE_L, EYE_R_POS] {
            // The cornea is exposed, the back of the eyeball is buried in the head.
            assert!(head.skin(c + Vec3::Z * EYE_R) > 0.0);
            assert!(head.skin(c - Vec3::Z * EYE_R) < 0.0);
            // Deep-set: brow above and cheek below both stand in front of the cornea.
            let cornea = c.z + EYE_R;
            assert!(skin_front(&head, c.x, c.y + 0.016, 0.0) > cornea + 0.004);
            assert!(skin_front(&head, c.x, c.y - 0.018, 0.0) > cornea - 0.004);
            // Lids cover the top and bottom of the eyeball.
            assert!(head.skin(c + Vec3::new(0.0, 0.009, 0.008)) < 0.0);
            assert!(head.skin(c + Vec3::new(0.0, -0.009, 0.008)) < 0.0);
        }
    }
}
