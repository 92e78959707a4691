//! Limits checked before the work they bound: the particles of a scene, and the memory a render
//! needs against what the machine has, so a runaway `spacing` or image size is refused at once
//! with its numbers instead of growing to where the allocator aborts.

use crate::error::{Error, Result};

/// Particles a scene may seed in all unless `--max-particles` says otherwise: 40× the default
/// portrait's 100k, and about 15 s of seeding on two cores.
pub const DEFAULT_MAX_PARTICLES: u64 = 4_000_000;

/// Particles one layer may seed: 2^24 − 1, as many ranks as a particle id holds beside its layer
/// (the id packing of `particles::seed` asserts that it holds them).
pub const MAX_LAYER_PARTICLES: u64 = (1 << 24) - 1;

/// Bytes per seeding candidate at its peak: 1M particles from 2.5M candidates on a 1.13M-triangle
/// head peak at 529 MB against 161 MB for the loaded mesh alone.
const BYTES_PER_CANDIDATE: f64 = 150.0;

/// Bytes a particle keeps through a render (record, colours, occlusion, its stroke path on the
/// surface: 9 points and normals, 256 bytes), rounded up: tracing the default portrait's 96.7k
/// paths once per model raises its peak from 279 MB to 325 MB, 475 bytes a particle.
const BYTES_PER_PARTICLE: f64 = 480.0;

/// Bytes per image pixel over a render's buffers: the default portrait peaks at 250 MB at 512×640
/// and 663 MB at 2048×2560, 84 bytes a pixel more; AOVs copy some buffers while they encode.
const BYTES_PER_PIXEL: f64 = 120.0;

/// What a scene may use.
#[derive(Debug, Clone, Copy)]
pub struct Budget {
    /// Particles in all layers together.
    pub max_particles: u64,
    /// Bytes the process can still use, and what bounds them as a phrase with `{}` for the
    /// figure (`MemAvailable`, `ulimit -v`, the cgroup); `None` where none can be read.
    pub memory: Option<(u64, &'static str)>,
}

impl Default for Budget {
    fn default() -> Self {
        Budget::new(DEFAULT_MAX_PARTICLES)
    }
}

/// One layer's planned work, for the budget.
pub struct LayerDemand {
    /// Where the layer's count is set, for the error: `portrait.toml:31:1: layer `skin``.
    pub source: String,
    /// The particles it seeds (`seed::LayerPlan::particles`), unrounded.
    pub particles: f64,
    /// The candidates its elimination reads (`seed::LayerPlan::candidates`).
    pub candidates: f64,
}

impl Budget {
    /// A budget of `max_particles`, with the memory this machine has available when it is made.
    pub fn new(max_particles: u64) -> Budget {
        Budget {
            max_particles,
            memory: available_memory(),
        }
    }

    /// Refuses layers whose particles exceed the budget, a layer over the ids' capacity, or a
    /// render (`pixels` of image, whose size `image_source` sets) that needs more memory than the
    /// process can have.
    pub fn check(&self, layers: &[LayerDemand], pixels: u64, image_source: &str) -> Result<()> {
        let per_layer = MAX_LAYER_PARTICLES as f64;
        for l in layers {
            if l.particles.is_nan() || l.particles > per_layer {
                return Err(Error::Budget(format!(
                    "{}: about {} particles, more than the {} one layer can hold; use a larger spacing or a smaller amount",
                    l.source,
                    count(l.particles),
                    count(per_layer)
                )));
            }
        }
        let total = layers.iter().map(|l| l.particles).fold(0.0, |a, b| a + b);
        if total > self.max_particles as f64 {
            let (worst, _) =
                layers.iter().enumerate().fold(
                    (0, f64::MIN),
                    |(k, m), (i, l)| if l.particles > m { (i, l.particles) } else { (k, m) },
                );
            return Err(Error::Budget(format!(
                "{}: about {} particles ({} in all layers), over the limit of {}; use a larger spacing or a smaller amount, or raise the limit with --max-particles",
                layers[worst].source,
                count(layers[worst].particles),
                count(total),
                count(self.max_particles as f64)
            )));
        }
        let Some((available, bound)) = self.memory else {
            return Ok(());
        };
        let seeding = layers
            .iter()
            .map(|l| l.candidates * BYTES_PER_CANDIDATE)
            .fold(0.0, f64::max);
        let kept = total * BYTES_PER_PARTICLE;
        let image = pixels as f64 * BYTES_PER_PIXEL;
        let need = seeding.max(image) + kept;
        if need > available as f64 {
            return Err(Error::Budget(format!(
                "{image_source}: needs about {} of memory (image {}, particles {}, seeding {}) and {}; use a smaller image or fewer particles",
                bytes(need),
                bytes(image),
                bytes(kept),
                bytes(seeding),
                bound.replace("{}", &bytes(available as f64))
            )));
        }
        Ok(())
    }
}

/// Refuses `need` bytes that the process cannot have; the error is a phrase with the estimate and
/// the limit: "needs about 8.1 GB of memory, and the machine has 3.5 GB available".
pub fn check_memory(need: f64) -> std::result::Result<(), String> {
    match available_memory() {
        Some((available, bound)) if need > available as f64 => Err(format!(
            "needs about {} of memory, and {}",
            bytes(need),
            bound.replace("{}", &bytes(available as f64))
        )),
        _ => Ok(()),
    }
}

/// The memory this process can use, in bytes, and what bounds it: the least of the machine's
/// `MemAvailable`, the process's address-space limit (`ulimit -v`, less 512 MB for the thread
/// stacks and allocator arenas it reserves without using) and its cgroup's `memory.max`.
fn available_memory() -> Option<(u64, &'static str)> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let available = meminfo.as_deref().and_then(|info| {
        let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
        let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some((kb * 1024, "the machine has {} available"))
    });
    let address_space = std::fs::read_to_string("/proc/self/limits").ok().and_then(|limits| {
        let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
        let soft: u64 = line["Max address space".len()..]
            .split_whitespace()
            .next()?
            .parse()
            .ok()?;
        Some((
            soft.saturating_sub(512 << 20),
            "the process may use {} (its address-space limit)",
        ))
    });
    // cgroup v2 (`0::/path`, `memory.max`) or v1 (`N:memory:/path`, `memory.limit_in_bytes`), at the
    // process's own path and at the root (inside a container the root is the container's).
    let cgroups = std::fs::read_to_string("/proc/self/cgroup").unwrap_or_default();
    let mut files = vec![
        "/sys/fs/cgroup/memory.max".to_string(),
        "/sys/fs/cgroup/memory/memory.limit_in_bytes".to_string(),
    ];
    for line in cgroups.lines() {
        if let Some(path) = line.strip_prefix("0::") {
            files.push(format!("/sys/fs/cgroup{}/memory.max", path.trim_end_matches('/')));
        } else if let Some((_, path)) = line.split_once(":memory:") {
            files.push(format!(
                "/sys/fs/cgroup/memory{}/memory.limit_in_bytes",
                path.trim_end_matches('/')
            ));
        }
    }
    let cgroup = files
        .iter()
        .filter_map(|f| std::fs::read_to_string(f).ok()?.trim().parse::<u64>().ok())
        .min()
        .map(|bytes| (bytes, "the process may use {} (its cgroup's memory limit)"));
    [available, address_space, cgroup]
        .into_iter()
        .flatten()
        .min_by_key(|(bytes, _)| *bytes)
}

/// A count for people: `12,345,678`, or `3.4e21` beyond what digits help with.
pub(crate) fn count(n: f64) -> String {
    if n.is_nan() || n >= 1e15 {
        return format!("{n:.1e}");
    }
    let digits = format!("{:.0}", n);
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// A size for people: `1.2 GB`.
fn bytes(b: f64) -> String {
    match b {
        b if b >= 1e9 => format!("{:.1} GB", b / 1e9),
        b => format!("{:.0} MB", (b / 1e6).ceil()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(particles: f64) -> LayerDemand {
        LayerDemand {
            source: "s.toml:3:1: layer `skin`".into(),
            particles,
            candidates: 2.5 * particles,
        }
    }

    #[test]
    fn refuses_over_the_particle_limit_and_names_the_layer() {
        let budget = Budget {
            max_particles: 1000,
            memory: None,
        };
        assert!(budget.check(&[layer(600.0), layer(400.0)], 0, "s.toml:1:1").is_ok());
        let e = budget
            .check(&[layer(600.0), layer(401.0)], 0, "s.toml:1:1")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.toml:3:1: layer `skin`") && e.contains("1,001 in all") && e.contains("1,000"),
            "{e}"
        );
        let e = budget
            .check(&[layer(f64::INFINITY)], 0, "s.toml:1:1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("one layer can hold"), "{e}");
    }

    #[test]
    fn refuses_what_memory_cannot_hold() {
        let budget = Budget {
            max_particles: u64::MAX,
            memory: Some((1 << 30, "the machine has {} available")),
        };
        assert!(budget.check(&[layer(100_000.0)], 1024 * 1280, "s.toml:1:1").is_ok());
        let e = budget
            .check(&[layer(100_000.0)], 16384 * 16384, "s.toml:1:1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("memory") && e.contains("image 32.2 GB"), "{e}");
        let e = budget
            .check(&[layer(10_000_000.0)], 0, "s.toml:1:1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("seeding 3.8 GB"), "{e}");
    }

    #[test]
    fn counts_read_well() {
        assert_eq!(count(12_345_678.0), "12,345,678");
        assert_eq!(count(999.0), "999");
        assert_eq!(count(3.4e21), "3.4e21");
    }
}
