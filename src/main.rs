//! The `impasto` command line: parse the arguments (`cli::args`), hand each command to the
//! library, print its one summary line, or one error line and exit 1.

mod cli;

use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use cli::args::{Cli, Command};
use impasto::Error;
use impasto::measure::request::{MeasureRequest, Measured, measure_scene};
use impasto::render::inspect::{self, ParticlesRequest};
use impasto::render::sequence::{TurntableRun, render_turntable};
use impasto::render::{bake, frame_target, render_still};
use impasto::uvmaps::request::{PatternFlags, PatternOutputs, write_pattern};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return cli::parse_error(e),
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Runs one command; its summary line goes to stderr unless `-q`.
fn run(cli: Cli) -> Result<(), Error> {
    let quiet = cli.quiet;
    let say = |line: String| {
        if !quiet {
            eprintln!("{line}");
        }
    };
    let start = Instant::now();
    let seconds = || start.elapsed().as_secs_f32();
    match cli.command {
        Command::Render { input, output, frame } => {
            let outputs = frame.outputs();
            let target = frame_target(&output, &outputs)?;
            let scene = frame.model.scene(&input, Vec::new(), (frame.width, frame.height))?;
            let spinner = cli::spinner(quiet);
            let progress = |stage: &str| spinner.set_message(stage.to_string());
            let pool = frame.model.work.pool()?;
            let report =
                pool.install(|| render_still(&scene, &frame.model.budget(), &target, &outputs, frame.show, &progress))?;
            spinner.finish_and_clear();
            warn(&report.warnings);
            let dropped: Vec<String> = [(report.dropped.0, "degenerate"), (report.dropped.1, "duplicate")]
                .iter()
                .filter(|(n, _)| *n > 0)
                .map(|(n, what)| format!("{n} {what}"))
                .collect();
            let dropped = match dropped.is_empty() {
                true => String::new(),
                false => format!(" ({} dropped)", dropped.join(", ")),
            };
            say(format!(
                "{}: {}x{}, {} strokes drawn, {} visible, {} triangles{dropped}, {:.1}s ({})",
                output.display(),
                report.size.0,
                report.size.1,
                report.strokes_drawn,
                report.strokes_visible,
                report.triangles,
                seconds(),
                cli::stage_times(&report.timings)
            ));
        }
        Command::Turntable {
            input,
            output,
            frames,
            range,
            axis,
            camera,
            resume,
            gif,
            fps,
            frame,
        } => {
            // The flags set the scene's [turntable] keys, so they are checked as the file's are.
            let mut sets = Vec::new();
            if let Some(n) = frames {
                sets.push((format!("turntable.frames={n}"), format!("--frames {n}")));
            }
            if let Some(a) = axis {
                sets.push((format!("turntable.axis={a}"), format!("--axis {a}")));
            }
            if camera {
                sets.push(("turntable.camera=true".into(), "--camera".into()));
            }
            if let Some(f) = fps {
                sets.push((format!("turntable.fps={f}"), format!("--fps {f}")));
            }
            let pattern = impasto::output::FramePattern::parse(&output)?;
            let scene = frame.model.scene(&input, sets, (frame.width, frame.height))?;
            let outputs = frame.outputs();
            let run = TurntableRun {
                pattern: &pattern,
                output: &output,
                range: range.as_deref(),
                resume,
                gif: gif.as_deref(),
                outputs: &outputs,
                show: frame.show,
            };
            let spinner = cli::spinner(quiet);
            let progress = |stage: &str| spinner.set_message(stage.to_string());
            let mut frames_bar = None;
            let mut frame_done = |done: usize, total: usize, took: std::time::Duration| {
                let bar = frames_bar.get_or_insert_with(|| {
                    spinner.finish_and_clear();
                    cli::bar(quiet, total as u64, "frames")
                });
                bar.set_position(done as u64);
                bar.set_message(format!("{:.2}s a frame, ", took.as_secs_f32()));
            };
            let pool = frame.model.work.pool()?;
            let report =
                pool.install(|| render_turntable(&scene, &frame.model.budget(), &run, &progress, &mut frame_done))?;
            spinner.finish_and_clear();
            if let Some(bar) = frames_bar {
                bar.finish_and_clear();
            }
            warn(&report.warnings);
            let resumed = match resume {
                true => format!(
                    " ({} kept, {} re-rendered over stale frames)",
                    report.kept, report.stale
                ),
                false => String::new(),
            };
            let timings = match report.timings.is_empty() {
                true => String::new(),
                false => format!(" ({})", cli::stage_times(&report.timings)),
            };
            say(format!(
                "{}: frames {}..{} of {}, {} rendered{resumed}, {:.1}s{timings}",
                output.display(),
                report.frames.start(),
                report.frames.end(),
                report.revolution,
                report.rendered,
                seconds(),
            ));
            if !quiet && which("ffmpeg") {
                let pattern = output.to_string_lossy();
                let digits = pattern.matches('#').count();
                let numbered = pattern.replacen(&"#".repeat(digits), &format!("%0{digits}d"), 1);
                eprintln!(
                    "an MP4 of it: ffmpeg -framerate {} -start_number {} -i '{numbered}' -c:v libx264 -pix_fmt yuv420p -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' turntable.mp4",
                    report.fps,
                    report.frames.start()
                );
            }
        }
        Command::Particles {
            input,
            output,
            layer,
            amount,
            spacing,
            seed,
            sets,
            stats,
            max_particles,
            work,
        } => {
            let request = ParticlesRequest {
                layer: layer.as_deref(),
                amount,
                spacing,
                seed,
                sets: &sets,
            };
            let budget = impasto::budget::Budget::new(max_particles);
            let layers = work
                .pool()?
                .install(|| inspect::write_particles(&input, &output, &request, &budget))?;
            if stats {
                for l in &layers {
                    let s = &l.stats;
                    println!(
                        "{}: {} particles on area {:.6}, relative radius {:.3}, mean nearest neighbour {:.3} d_max, density CV across triangle sizes {:.4}",
                        l.name, s.count, s.area, s.relative_radius, s.mean_nearest, s.density_cv
                    );
                }
            }
            let count: usize = layers.iter().map(|l| l.particles.len()).sum();
            say(format!(
                "{}: {count} particles in {} layers, {:.1}s",
                output.display(),
                layers.len(),
                seconds()
            ));
        }
        Command::Flow { input, output, field } => {
            let mode = field.mode.map(|m| m.0);
            let vertices = field
                .work
                .pool()?
                .install(|| inspect::write_flow(&input, &output, mode, &field.sets))?;
            say(format!(
                "{}: the flow field on {vertices} vertices, {:.1}s",
                output.display(),
                seconds()
            ));
        }
        Command::Coherence { frames, json } => {
            let report = impasto::coherence::measure(&impasto::coherence::Frames::from_args(&frames))?;
            print!("{}", if json { report.json() } else { report.table() });
            say(format!(
                "{} pairs of frames compared, {:.1}s",
                report.pairs.len(),
                seconds()
            ));
        }
        Command::Measure {
            input,
            region,
            mask,
            face_width,
            width,
            height,
            json,
            write_mask,
            model,
        } => {
            let request = MeasureRequest {
                region,
                mask,
                face_width,
                size: (width, height),
                write_mask,
            };
            let figures = match request.measured(&input)? {
                Measured::Image(region) => impasto::measure::brushwork::measure_image(&input, &region)?,
                Measured::Render => {
                    let scene = model.scene(&input, Vec::new(), (width, height))?;
                    let budget = model.budget();
                    model
                        .work
                        .pool()?
                        .install(|| measure_scene(&scene, &budget, request.write_mask.as_deref()))?
                }
            };
            match json {
                true => println!("{}", serde_json::to_string_pretty(&figures).expect("figures serialise")),
                false => print!("{}", figures.table()),
            }
            say(format!(
                "{}: a face {:.0} px wide measured on {} pixels, {:.1}s",
                input.display(),
                figures.face_width,
                figures.pixels,
                seconds()
            ));
        }
        Command::Flowmap {
            input,
            output,
            size,
            padding,
            field,
        } => {
            let mode = field.mode.map(|m| m.0);
            field
                .work
                .pool()?
                .install(|| inspect::write_flowmap(&input, &output, size, padding, mode, &field.sets))?;
            say(format!(
                "{}: a {}x{} flow map, {:.1}s",
                output.display(),
                size.0,
                size.1,
                seconds()
            ));
        }
        Command::Bake {
            input,
            output,
            size,
            padding,
            color,
            model,
        } => {
            let spec = bake::BakeSpec { size, padding, color };
            let scene = model.scene(&input, Vec::new(), (None, None))?;
            let spinner = cli::spinner(quiet);
            let progress = |stage: &str| spinner.set_message(stage.to_string());
            let rows = std::sync::OnceLock::new();
            let on_rows = |n: usize| {
                let bar = rows.get_or_init(|| {
                    spinner.finish_and_clear();
                    cli::bar(quiet, u64::from(size), "texel rows")
                });
                bar.set_position(n as u64);
            };
            let warn = |line: &str| spinner.suspend(|| eprintln!("warning: {line}"));
            let pool = model.work.pool()?;
            let hooks = bake::BakeHooks {
                stage: &progress,
                rows: &on_rows,
                warn: &warn,
            };
            let report = pool.install(|| bake::bake_scene(&scene, &model.budget(), (&input, &output), &spec, hooks))?;
            spinner.finish_and_clear();
            if let Some(bar) = rows.get() {
                bar.finish_and_clear();
            }
            say(format!(
                "{}: {}x{} textures, {:.1}% of the charts' {} texels under a stroke, {} triangles, {:.1}s (prepare {:.2}s, bake {:.2}s)",
                report.file.display(),
                report.size,
                report.size,
                100.0 * report.painted as f64 / report.inside.max(1) as f64,
                report.inside,
                report.triangles,
                seconds(),
                report.times.0.as_secs_f32(),
                report.times.1.as_secs_f32(),
            ));
        }
        Command::Pattern {
            pattern: p,
            output,
            displacement,
            normal,
            work,
        } => {
            let flags = PatternFlags {
                layers: p.layers,
                color: p.color,
                flow: p.flow,
                brush: p.brush,
                mask: p.mask,
                amount: p.amount,
                stroke_size: p.stroke_size,
                stroke_size_variation: p.stroke_size_variation,
                seed: p.seed,
                size: p.size,
                levels: p.levels,
                output_range: p.output_range,
                normal_strength: p.normal_strength,
            };
            let outputs = PatternOutputs {
                pattern: &output,
                displacement: displacement.as_deref(),
                normal: normal.as_deref(),
            };
            let input = flags.input(&outputs)?;
            let (w, h) = work.pool()?.install(|| write_pattern(&input, &outputs))?;
            let relief = [displacement.as_deref(), normal.as_deref()].iter().flatten().count();
            say(format!(
                "{}: a {w}x{h} pattern and {relief} relief maps, {:.1}s",
                output.display(),
                seconds()
            ));
        }
        Command::Lights { preset } => {
            print!("{}", impasto::scene::preset_toml(preset));
            say(format!("lights {preset}: printed as the TOML of a [lighting] table"));
        }
        Command::Brushes { output } => {
            let written = impasto::output::brushes::write_catalogue(&output, &impasto::paint::brush::catalogue())?;
            say(format!(
                "{}: {} brush profiles written",
                output.display(),
                written.len()
            ));
        }
    }
    Ok(())
}

/// Prints what the run found that the user may not expect, `-q` or not.
fn warn(warnings: &[String]) {
    for text in warnings {
        eprintln!("warning: {text}");
    }
}

/// Whether a program is on the PATH.
fn which(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(program).is_file()))
}
