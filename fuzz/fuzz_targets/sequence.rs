//! Bytes as a turntable's command line, NUL-separated: each piece one flag, `--frames=72`,
//! `--range=1..12`, `--axis=z`, `--camera`, `--fps=24`, `-o=PATTERN`, `--gif=PATH`, `--width=`,
//! `--height=`, `--seed=`, `--set=KEY=VALUE`, `--depth=8|16`, `--aov=depth,normal`,
//! `--aov-file=`, `--linear`, `--show=`, `--up=`, `--palette=`; a first piece not starting with
//! `-` is a scene file (else the input is a bare mesh, which is not read). Runs what `impasto
//! turntable` checks before it renders, in its order: the flags as scene keys, the frame pattern
//! (`-o`, inside this process's temp folder), `check_fits`, `--range`, then every frame's outputs
//! (format, folder, sidecar and AOV names) and the alias check over them. It also asserts what a
//! sequence relies on: every frame's file name reads back as its number, and a pattern that fits
//! names every frame with the same length, so the frames sort in order.
#![no_main]

mod common;

use std::collections::BTreeSet;
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};

use impasto::Scene;
use impasto::output::{self, BitDepth, Format, FramePattern, alias::Output};
use impasto::render::{FrameOutputs, aov_suffix, frame_range};
use impasto::scene::Overrides;
use impasto::vocab::{Aov, AovFile, Axis, Palette, Show, UpAxis};

/// Frames whose outputs are each checked on disk: beyond it, the first and the last few (each
/// frame's check is a few system calls, and an input stays under 10 ms).
const CHECKED_FRAMES: u32 = 64;

/// The flags as clap would hand them over; `None` where clap refuses the command line.
#[derive(Default)]
struct Flags {
    scene: Option<Vec<u8>>,
    output: Option<PathBuf>,
    frames: Option<u32>,
    range: Option<String>,
    axis: Option<String>,
    camera: bool,
    fps: Option<u32>,
    gif: Option<PathBuf>,
    overrides: Overrides,
    palette: Option<String>,
    outputs: Option<FrameOutputs>,
    show: Option<Show>,
}

fn parse(data: &[u8]) -> Option<Flags> {
    let mut flags = Flags::default();
    let mut outputs = FrameOutputs {
        depth: BitDepth::Eight,
        aovs: Vec::new(),
        aov_file: AovFile::Separate,
        linear: false,
    };
    let mut aovs: Vec<String> = Vec::new();
    for (i, piece) in data.split(|&b| b == 0).enumerate() {
        if i == 0 && !piece.starts_with(b"-") {
            flags.scene = Some(piece.to_vec());
            continue;
        }
        let (flag, value) = match piece.iter().position(|&b| b == b'=') {
            Some(k) => (&piece[..k], Some(&piece[k + 1..])),
            None => (piece, None),
        };
        let text = || value.and_then(|v| std::str::from_utf8(v).ok()).map(str::to_string);
        let path = || value.map(|v| rooted(Path::new(std::ffi::OsStr::from_bytes(v))));
        let number = || text()?.parse::<u32>().ok();
        match (flag, value.is_some()) {
            (b"--camera", false) => flags.camera = true,
            (b"--linear", false) => outputs.linear = true,
            (b"--resume", false) => {}
            (b"-o" | b"--output", true) => flags.output = Some(path()?),
            (b"--gif", true) => flags.gif = Some(path()?),
            (b"--frames", true) => flags.frames = Some(number()?),
            (b"--fps", true) => flags.fps = Some(number()?),
            (b"--width", true) => flags.overrides.width = Some(number()?),
            (b"--height", true) => flags.overrides.height = Some(number()?),
            (b"--seed", true) => flags.overrides.seed = Some(text()?.parse().ok()?),
            (b"--range", true) => flags.range = Some(text()?),
            (b"--set", true) => flags.overrides.sets.push(text()?),
            (b"--axis", true) => flags.axis = Some(Axis::from_word(&text()?)?.word().into()),
            (b"--up", true) => flags.overrides.up = Some(UpAxis::from_word(&text()?)?),
            (b"--palette", true) => flags.palette = Some(Palette::from_word(&text()?)?.word().into()),
            (b"--show", true) => flags.show = Some(Show::from_word(&text()?)?),
            (b"--aov-file", true) => outputs.aov_file = AovFile::from_word(&text()?)?,
            (b"--depth", true) => {
                outputs.depth = match text()?.as_str() {
                    "8" => BitDepth::Eight,
                    "16" => BitDepth::Sixteen,
                    _ => return None,
                }
            }
            (b"--aov", true) => {
                for word in text()?.split(',') {
                    if word != "all" && Aov::from_word(word).is_none() {
                        return None;
                    }
                    aovs.push(word.to_string());
                }
            }
            _ => return None,
        }
    }
    outputs.aovs = Aov::ALL
        .iter()
        .copied()
        .filter(|a| aovs.iter().any(|n| n == a.word() || n == "all"))
        .collect();
    flags.outputs = Some(outputs);
    Some(flags)
}

/// `path` inside this process's temp folder, so the checks look at no file outside it.
fn rooted(path: &Path) -> PathBuf {
    let relative: PathBuf = path
        .components()
        .filter(|c| matches!(c, std::path::Component::Normal(_) | std::path::Component::ParentDir))
        .collect();
    common::dir().join(relative)
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some(flags) = parse(data) else { return };
    let (Some(out), Some(files)) = (&flags.output, &flags.outputs) else {
        return;
    };
    // The flags set the scene's [turntable] keys, as `impasto turntable` does.
    let mut overrides = flags.overrides.clone();
    if let Some(n) = flags.frames {
        overrides
            .flags
            .push((format!("turntable.frames={n}"), format!("--frames {n}")));
    }
    if let Some(a) = &flags.axis {
        overrides
            .flags
            .push((format!("turntable.axis={a}"), format!("--axis {a}")));
    }
    if flags.camera {
        overrides
            .flags
            .push(("turntable.camera=true".into(), "--camera".into()));
    }
    if let Some(f) = flags.fps {
        overrides
            .flags
            .push((format!("turntable.fps={f}"), format!("--fps {f}")));
    }
    if let Some(p) = &flags.palette {
        overrides.flags.push((format!("palette={p}"), format!("--palette {p}")));
    }
    let Ok(pattern) = FramePattern::parse(out) else { return };
    let scene = match &flags.scene {
        Some(text) => Scene::load_with(&common::file("turntable.toml", text), &overrides),
        None => Scene::for_mesh(Path::new("head.obj"), &overrides),
    };
    let Ok(scene) = scene else { return };
    let frames = scene.file.turntable.frames;
    assert!((1..=10_000).contains(&frames), "{frames} frames were accepted");
    let fits = pattern.check_fits(frames, out).is_ok();
    let Ok(range) = frame_range(flags.range.as_deref(), frames) else {
        return;
    };
    assert!(
        1 <= *range.start() && range.start() <= range.end() && *range.end() <= frames,
        "--range {:?} of {frames} frames gave {range:?}",
        flags.range
    );
    let name = |n: u32| pattern.path(n.into()).file_name().map(|s| s.as_bytes().to_vec());
    for n in [1, frames]
        .into_iter()
        .chain(range.clone().take(CHECKED_FRAMES as usize))
    {
        let file = name(n).expect("a frame's path has a file name");
        let back = std::str::from_utf8(&file).ok().and_then(|f| pattern.number(f));
        assert_eq!(back, Some(n.into()), "frame {n} of {out:?} is {file:?}");
        if fits {
            assert_eq!(file.len(), name(1).unwrap().len(), "frame {n} of {out:?} does not sort");
        }
    }
    if !fits {
        return;
    }
    let exr = pattern
        .path(1)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if flags.gif.is_some() && exr {
        return;
    }
    // Each frame's outputs, as `impasto turntable` checks them before it makes any folder.
    let mut outputs = Vec::new();
    let (first, last) = (*range.start(), *range.end());
    let checked: BTreeSet<u32> = (first..=last.min(first + CHECKED_FRAMES))
        .chain(last.saturating_sub(3).max(first)..=last)
        .collect();
    for n in checked {
        let path = pattern.path(n.into());
        let Ok(target) = output::destination(&path, &[Format::Png, Format::Exr]) else {
            return;
        };
        outputs.push(Output::new("-o", &path));
        if target.is_file {
            for aov in files.separate_aovs() {
                outputs.push(Output::new(aov.word(), output::beside(&path, aov_suffix(*aov))));
            }
            outputs.push(Output::new("sidecar", output::beside(&path, "json")));
        }
    }
    match &flags.gif {
        // The GIF may be named as one of the frames: that the check must refuse.
        Some(gif) => {
            if output::destination(gif, &[Format::Gif]).is_ok() {
                outputs.push(Output::new("--gif", gif));
                let _ = output::alias::refuse_aliases(&outputs);
            }
        }
        // Without it, no two files of a sequence are the same, and none is the scene file.
        None => {
            if let Err(e) = output::alias::refuse_aliases(&outputs) {
                panic!("{out:?}: {e}");
            }
        }
    }
});
