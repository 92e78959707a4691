//! The regression corpus: every case of `tests/corpus/cases.toml` through the real CLI, each in a
//! fresh folder, under a 60 s time limit and a 4 GB address-space limit. Invalid input must end in
//! exit 1 with one stderr line naming the file (and key); valid input must render. All cases run,
//! two at a time, and the failures are reported together.

mod common;

use std::fs;
use std::io::{ErrorKind, Read};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use serde::Deserialize;

/// The bound on any run: a case past it is killed and fails.
const TIME_LIMIT: Duration = Duration::from_secs(60);
/// The memory bound, as `ulimit -v` takes it (KiB): 4 GiB of address space.
const MEMORY_LIMIT_KIB: u64 = 4 * 1024 * 1024;
/// Cases run at once: the machine has two cores.
const WORKERS: usize = 2;
/// `O_NONBLOCK` on Linux, so the FIFO reader opens without waiting for a writer that may never come.
const O_NONBLOCK: i32 = 0o4000;

#[derive(Deserialize)]
struct Manifest {
    case: Vec<Case>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    #[serde(default)]
    files: Vec<String>,
    #[serde(default)]
    generate: Vec<String>,
    args: Vec<String>,
    expect: Expect,
    #[serde(default)]
    stderr: Vec<String>,
    #[serde(default)]
    unwanted: Vec<String>,
    output: Option<Special>,
    #[serde(default)]
    setup: Vec<String>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum Expect {
    Ok,
    Error,
}

/// A file put at the `-o` path before the run.
#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum Special {
    /// A FIFO, drained by a thread: it must get the PNG and stay a FIFO.
    Fifo,
    /// A link to `target.png`: the target gets the PNG, the link stays.
    Symlink,
    /// A read-only file: refused, left as it was.
    Readonly,
}

/// What the readonly output holds before the run; it must hold it after.
const KEEP: &[u8] = b"a file the render must not replace";
/// What the symlink's target holds before the run.
const OLD: &[u8] = b"the old target";

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

#[test]
fn every_corpus_case_fails_cleanly_or_renders() {
    let text = fs::read_to_string(corpus_dir().join("cases.toml")).unwrap();
    let manifest: Manifest = toml::from_str(&text).unwrap();
    let cases = Arc::new(manifest.case);
    let mut names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), cases.len(), "case names must be unique");

    let start = Instant::now();
    let next = Arc::new(AtomicUsize::new(0));
    let results = Arc::new(Mutex::new(Vec::new()));
    let workers: Vec<_> = (0..WORKERS)
        .map(|_| {
            let (cases, next, results) = (cases.clone(), next.clone(), results.clone());
            thread::spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(case) = cases.get(i) else { break };
                    let t = Instant::now();
                    let outcome = run_case(case);
                    results.lock().unwrap().push((i, t.elapsed(), outcome));
                }
            })
        })
        .collect();
    for w in workers {
        w.join().unwrap();
    }
    let mut results = Arc::try_unwrap(results).ok().unwrap().into_inner().unwrap();
    results.sort_by_key(|r| r.0);
    let mut failures = Vec::new();
    for (i, took, outcome) in &results {
        let name = &cases[*i].name;
        match outcome {
            Ok(()) => eprintln!("ok    {name} ({:.1} s)", took.as_secs_f32()),
            Err(why) => {
                eprintln!("FAIL  {name} ({:.1} s): {why}", took.as_secs_f32());
                failures.push(format!("{name}: {why}"));
            }
        }
    }
    eprintln!(
        "{} cases in {:.1} s, {} failed",
        cases.len(),
        start.elapsed().as_secs_f32(),
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{} of {} corpus cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// Runs one case; `Err` says what happened instead of what the manifest expects.
fn run_case(case: &Case) -> Result<(), String> {
    let root = common::scratch(&format!("corpus/{}", case.name));
    let (dir, out) = (root.join("in"), root.join("out"));
    fs::create_dir_all(&dir).unwrap();
    fs::create_dir_all(&out).unwrap();
    for f in &case.files {
        fs::copy(corpus_dir().join(f), dir.join(f)).unwrap_or_else(|e| panic!("{}: copy {f}: {e}", case.name));
    }
    for rule in &case.generate {
        generate(rule, &dir).unwrap_or_else(|e| panic!("{}: generate {rule}: {e}", case.name));
    }
    let fill = |a: &str| {
        a.replace("{dir}", dir.to_str().unwrap())
            .replace("{out}", out.to_str().unwrap())
    };
    for step in &case.setup {
        set_up(&fill(step), &root).unwrap_or_else(|e| panic!("{}: setup {step}: {e}", case.name));
    }
    let args: Vec<String> = case.args.iter().map(|a| fill(a)).collect();
    // The `-o` path, which `output` and "ok" need.
    let target_path = args.iter().position(|a| a == "-o").map(|i| PathBuf::from(&args[i + 1]));
    let target = || {
        target_path
            .clone()
            .unwrap_or_else(|| panic!("{}: args have no `-o OUT`", case.name))
    };

    let fifo_done = Arc::new(AtomicBool::new(false));
    let fifo = match case.output {
        Some(Special::Fifo) => {
            let made = Command::new("mkfifo").arg(target()).status().unwrap();
            assert!(made.success(), "{}: mkfifo failed", case.name);
            Some(drain_fifo(target(), fifo_done.clone()))
        }
        Some(Special::Symlink) => {
            fs::write(out.join("target.png"), OLD).unwrap();
            std::os::unix::fs::symlink("target.png", target()).unwrap();
            None
        }
        Some(Special::Readonly) => {
            fs::write(target(), KEEP).unwrap();
            fs::set_permissions(target(), fs::Permissions::from_mode(0o444)).unwrap();
            None
        }
        None => None,
    };
    let before = listing(&out);
    let inputs_before = snapshot(&dir);
    let outputs_before = snapshot(&out);

    let run = run_limited(&args, &root);
    fifo_done.store(true, Ordering::Release);
    let fifo_bytes = fifo.map(|t| t.join().unwrap());
    let (status, stderr) = run?;

    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    let said = lines.last().copied().unwrap_or("(nothing on stderr)");
    if stderr.contains("panicked") {
        return Err(format!("panicked: {}", first_line_with(&stderr, "panicked")));
    }
    if let Some(sig) = signal(status) {
        // The first line says why (`memory allocation of N bytes failed`); the last is a backtrace note.
        let why = lines.first().copied().unwrap_or("(nothing on stderr)");
        return Err(format!("killed by signal {sig}: {why}"));
    }
    let leftovers = temporaries(&out)
        .into_iter()
        .chain(temporaries(&dir))
        .collect::<Vec<_>>();
    if !leftovers.is_empty() {
        return Err(format!("left temporary files {leftovers:?}"));
    }
    let code = status.code().unwrap_or(-1);
    match case.expect {
        Expect::Error => {
            if code == 0 {
                return Err("exit 0: rendered instead of failing".into());
            }
            if code != 1 {
                return Err(format!("exit {code} (expected 1): {said}"));
            }
            if lines.len() != 1 {
                return Err(format!(
                    "{} stderr lines (expected one): {}",
                    lines.len(),
                    lines.join(" | ")
                ));
            }
            let missing: Vec<&String> = case.stderr.iter().filter(|w| !said.contains(w.as_str())).collect();
            if !missing.is_empty() {
                return Err(format!("error lacks {missing:?}: {said}"));
            }
            let blamed: Vec<&String> = case.unwanted.iter().filter(|w| said.contains(w.as_str())).collect();
            if !blamed.is_empty() {
                return Err(format!("error says {blamed:?}: {said}"));
            }
            let after = listing(&out);
            if after != before {
                return Err(format!("output folder changed: {before:?} -> {after:?}: {said}"));
            }
            if let Some(changed) = first_change(&outputs_before, &snapshot(&out)) {
                return Err(format!("output folder changed at {changed}: {said}"));
            }
            if let Some(changed) = first_change(&inputs_before, &snapshot(&dir)) {
                return Err(format!("input changed at {changed}: {said}"));
            }
            if case.output == Some(Special::Readonly) {
                let target = target();
                let meta = fs::metadata(&target).map_err(|e| format!("read-only file gone: {e}"))?;
                if fs::read(&target).ok().as_deref() != Some(KEEP) || meta.permissions().mode() & 0o222 != 0 {
                    return Err(format!("read-only file was changed: {said}"));
                }
            }
            Ok(())
        }
        Expect::Ok => {
            if code != 0 {
                return Err(format!("exit {code}: {said}"));
            }
            // Commands that only read (`coherence`) have no `-o`.
            let Some(target) = target_path.clone() else {
                return Ok(());
            };
            let png = match case.output {
                Some(Special::Fifo) => {
                    let is_fifo = fs::symlink_metadata(&target).is_ok_and(|m| m.file_type().is_fifo());
                    if !is_fifo {
                        return Err("the FIFO at the output path was replaced".into());
                    }
                    fifo_bytes.unwrap_or_default()
                }
                Some(Special::Symlink) => {
                    let link = fs::read_link(&target).ok();
                    if link.as_deref() != Some(Path::new("target.png")) {
                        return Err(format!("the symlink was replaced (now {link:?})"));
                    }
                    fs::read(out.join("target.png")).unwrap_or_default()
                }
                _ => {
                    let first = first_frame(&target);
                    fs::read(&first).map_err(|e| format!("exit 0 but no output {}: {e}", first.display()))?
                }
            };
            image::load_from_memory_with_format(&png, image::ImageFormat::Png)
                .map(|_| ())
                .map_err(|e| format!("exit 0 but the output ({} bytes) is not a PNG: {e}", png.len()))
        }
    }
}

/// Runs the CLI under the time and memory limits; stdout and stderr go to files in `root`.
fn run_limited(args: &[String], root: &Path) -> Result<(ExitStatus, String), String> {
    let stderr_path = root.join("stderr.txt");
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_LIMIT_KIB}; exec \"$@\""))
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_impasto"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(fs::File::create(root.join("stdout.txt")).unwrap())
        .stderr(fs::File::create(&stderr_path).unwrap())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("ran past {} s (killed)", TIME_LIMIT.as_secs()));
        }
        thread::sleep(Duration::from_millis(20));
    };
    Ok((status, fs::read_to_string(&stderr_path).unwrap_or_default()))
}

/// Reads a FIFO from a thread until the run is over (`done`) and the FIFO is empty. Non-blocking,
/// so it returns even when the run never opens the FIFO (today's code renames a file over it).
fn drain_fifo(path: PathBuf, done: Arc<AtomicBool>) -> JoinHandle<Vec<u8>> {
    thread::spawn(move || {
        let mut fifo = fs::OpenOptions::new()
            .read(true)
            .custom_flags(O_NONBLOCK)
            .open(&path)
            .unwrap();
        let (mut bytes, mut buf) = (Vec::new(), vec![0; 1 << 16]);
        loop {
            let finished = done.load(Ordering::Acquire);
            match fifo.read(&mut buf) {
                Ok(0) if finished => break,
                Ok(n) if n > 0 => bytes.extend_from_slice(&buf[..n]),
                Ok(_) => thread::sleep(Duration::from_millis(5)),
                Err(e) if e.kind() == ErrorKind::WouldBlock => thread::sleep(Duration::from_millis(5)),
                Err(e) => panic!("reading the FIFO {}: {e}", path.display()),
            }
        }
        bytes
    })
}

/// One `setup` step, its `{dir}` and `{out}` filled in: `dir:PATH` makes a folder, `file:PATH` a
/// file, `readonly:PATH` a read-only file, `link:PATH:TARGET` a symbolic link. Every PATH is
/// inside the case's folder `root`.
fn set_up(step: &str, root: &Path) -> Result<(), String> {
    let (kind, rest) = step.split_once(':').ok_or("expected KIND:PATH")?;
    let (path, target) = match rest.split_once(':') {
        Some((p, t)) if kind == "link" => (Path::new(p), Some(t)),
        _ => (Path::new(rest), None),
    };
    if !path.starts_with(root) || path.components().any(|c| c == std::path::Component::ParentDir) {
        return Err(format!("{} is outside the case's folder", path.display()));
    }
    let done = match (kind, target) {
        ("dir", None) => fs::create_dir_all(path),
        ("file", None) => fs::write(path, KEEP),
        ("readonly", None) => {
            fs::write(path, KEEP).and_then(|()| fs::set_permissions(path, fs::Permissions::from_mode(0o444)))
        }
        ("link", Some(target)) => std::os::unix::fs::symlink(target, path),
        _ => return Err(format!("unknown step `{kind}`")),
    };
    done.map_err(|e| e.to_string())
}

/// Files up to this size are snapshotted by their bytes, larger ones by length and time.
const SNAPSHOT_READ_BYTES: u64 = 64 << 20;

/// Every entry under `dir` (symlinks not followed): its path, kind, permission bits and, for a
/// regular file, a hash of its bytes; a link's target. FIFOs and devices are never opened.
fn snapshot(dir: &Path) -> Vec<(PathBuf, String)> {
    use std::hash::{Hash, Hasher};
    let mut entries = Vec::new();
    let mut folders = vec![dir.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            let meta = fs::symlink_metadata(&path).unwrap();
            let mode = meta.permissions().mode() & 0o7777;
            let what = if meta.file_type().is_symlink() {
                format!("link to {}", fs::read_link(&path).unwrap().display())
            } else if meta.is_dir() {
                folders.push(path.clone());
                format!("folder {mode:o}")
            } else if meta.is_file() && meta.len() > SNAPSHOT_READ_BYTES {
                // The sparse 100 GiB inputs: their length and modification time tell a change.
                format!(
                    "file {mode:o} {} bytes, modified {:?}",
                    meta.len(),
                    meta.modified().unwrap()
                )
            } else if meta.is_file() {
                let mut h = std::collections::hash_map::DefaultHasher::new();
                fs::read(&path).unwrap().hash(&mut h);
                format!("file {mode:o} {:016x}", h.finish())
            } else {
                format!("special {mode:o}")
            };
            entries.push((path, what));
        }
    }
    entries.sort();
    entries
}

/// The first entry that differs between two snapshots, described.
fn first_change(before: &[(PathBuf, String)], after: &[(PathBuf, String)]) -> Option<String> {
    let describe =
        |e: Option<&(PathBuf, String)>| e.map_or("nothing".to_string(), |(p, w)| format!("{}: {w}", p.display()));
    (0..before.len().max(after.len()))
        .find(|&i| before.get(i) != after.get(i))
        .map(|i| format!("{} became {}", describe(before.get(i)), describe(after.get(i))))
}

/// Inputs too large to commit, from a `RULE:N:FILE` line.
fn generate(rule: &str, dir: &Path) -> Result<(), String> {
    let parts: Vec<&str> = rule.split(':').collect();
    let [kind, n, file] = parts.as_slice() else {
        return Err("expected RULE:N:FILE".into());
    };
    let n: usize = n.parse().map_err(|e| format!("N: {e}"))?;
    if *kind == "folder" {
        return fs::create_dir(dir.join(file)).map_err(|e| e.to_string());
    }
    if *kind == "sparse" {
        // N GiB that take no disk: a reader that trusts the length allocates it all.
        let f = fs::File::create(dir.join(file)).map_err(|e| e.to_string())?;
        return f.set_len((n as u64) << 30).map_err(|e| e.to_string());
    }
    if *kind == "fifo" {
        // A FIFO no one writes: a reader that opens it blocks, so it must be refused unopened.
        let made = Command::new("mkfifo")
            .arg(dir.join(file))
            .status()
            .map_err(|e| e.to_string())?;
        return made.success().then_some(()).ok_or_else(|| "mkfifo failed".to_string());
    }
    let bytes = match *kind {
        "obj-groups" => obj_groups(n).into_bytes(),
        "obj-grid" => obj_grid(n).into_bytes(),
        "obj-repeated-triangle" => obj_repeated_triangle(n).into_bytes(),
        "png-side" => png_header(n as u32),
        "exr-side" => exr_header(n as i32),
        "exr-rgb" => exr_rgb(n as u32),
        // N bytes of a file a killed run or a broken frame left: a stale temporary, a 0-byte frame.
        "bytes" => vec![b'x'; n],
        _ => return Err(format!("unknown rule `{kind}`")),
    };
    fs::write(dir.join(file), bytes).map_err(|e| e.to_string())
}

/// One square of `n` quads (two triangles each) in one group, `ceil(√n)` a side.
fn obj_grid(n: usize) -> String {
    use std::fmt::Write;
    let side = (n as f64).sqrt().ceil() as usize;
    let mut s = String::new();
    for y in 0..=side {
        for x in 0..=side {
            writeln!(s, "v {:.5} {:.5} 0", x as f64 / side as f64, y as f64 / side as f64).unwrap();
        }
    }
    for q in 0..n {
        let a = (q / side) * (side + 1) + q % side + 1;
        writeln!(
            s,
            "f {a} {} {}\nf {a} {} {}",
            a + 1,
            a + side + 2,
            a + side + 2,
            a + side + 1
        )
        .unwrap();
    }
    s
}

/// The start of a greyscale PNG whose header says `side` × `side` pixels, with a token of pixel
/// data: a reader that trusts the header before budgeting it allocates `side`² bytes.
fn png_header(side: u32) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&side.to_be_bytes());
    ihdr.extend_from_slice(&side.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(
        &mut png,
        b"IDAT",
        &[0x78, 0x9c, 0x63, 0x00, 0x00, 0x00, 0x01, 0x00, 0x01],
    );
    chunk(&mut png, b"IEND", &[]);
    png
}

/// CRC-32 (ISO-HDLC), as PNG chunks carry it.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A one-pixel depth AOV (`Z`) whose data and display windows say `side` × `side` pixels.
fn exr_header(side: i32) -> Vec<u8> {
    use impasto::output::{Channel, encode_exr};
    let mut exr = encode_exr(1, 1, vec![Channel::F32("Z", vec![1.0])]);
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = exr
            .windows(name.len())
            .position(|w| w == name)
            .expect("an EXR header has both windows")
            + name.len()
            + 4;
        exr[at + 8..at + 12].copy_from_slice(&(side - 1).to_le_bytes());
        exr[at + 12..at + 16].copy_from_slice(&(side - 1).to_le_bytes());
    }
    exr
}

/// A `2n` × `n` float RGB OpenEXR environment: a bright sky over a dark ground.
fn exr_rgb(n: u32) -> Vec<u8> {
    use impasto::output::{Channel, encode_exr};
    let pixels = (2 * n * n) as usize;
    let sky = |i: usize| if i < pixels / 2 { 2.0 } else { 0.1 };
    let plane = |scale: f32| (0..pixels).map(|i| sky(i) * scale).collect();
    encode_exr(
        2 * n,
        n,
        vec![
            Channel::F32("R", plane(1.0)),
            Channel::F32("G", plane(0.9)),
            Channel::F32("B", plane(0.8)),
        ],
    )
}

/// A square grid of `n` quads over a gentle dome, each quad its own group: one surface of `n` parts.
fn obj_groups(n: usize) -> String {
    use std::fmt::Write;
    let side = (n as f64).sqrt().ceil() as usize;
    let mut s = String::new();
    for y in 0..=side {
        for x in 0..=side {
            let (u, v) = (x as f64 / side as f64 - 0.5, y as f64 / side as f64 - 0.5);
            writeln!(s, "v {u:.5} {v:.5} {:.5}", 0.3 * (1.0 - u * u - v * v)).unwrap();
        }
    }
    for q in 0..n {
        let (x, y) = (q % side, q / side);
        let a = y * (side + 1) + x + 1;
        let (b, c, d) = (a + 1, a + side + 2, a + side + 1);
        writeln!(s, "g g{q}\nf {a} {b} {c}\nf {a} {c} {d}").unwrap();
    }
    s
}

/// One triangle, `n` times in each winding.
fn obj_repeated_triangle(n: usize) -> String {
    let mut s = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    s.push_str(&"f 1 2 3\n".repeat(n));
    s.push_str(&"f 1 3 2\n".repeat(n));
    s
}

/// Names in a folder (symlinks not followed), sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn temporaries(dir: &Path) -> Vec<String> {
    listing(dir).into_iter().filter(|n| n.ends_with(".tmp")).collect()
}

/// A sequence's frame 1 (`t.##.png` → `t.01.png`); any other output as it is.
fn first_frame(target: &Path) -> PathBuf {
    let name = target.file_name().unwrap().to_string_lossy();
    let digits = name.matches('#').count();
    if digits == 0 {
        return target.to_path_buf();
    }
    target.with_file_name(name.replacen(&"#".repeat(digits), &format!("{:0digits$}", 1), 1))
}

fn signal(status: ExitStatus) -> Option<i32> {
    use std::os::unix::process::ExitStatusExt;
    status.signal()
}

fn first_line_with<'a>(text: &'a str, word: &str) -> &'a str {
    text.lines().find(|l| l.contains(word)).unwrap_or(text)
}
