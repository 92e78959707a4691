//! Frame-number patterns: `DIR/NAME.####.png`, where the run of `#` stands for the zero-padded
//! frame number, and the frames of one on disk.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A checked frame pattern: the folder, the file name around its run of `#`, and the run's length.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FramePattern {
    /// The folder the frames are in (`.` for a bare file name).
    pub dir: PathBuf,
    /// The file name before the `#`s.
    pub prefix: String,
    /// The file name after them.
    pub suffix: String,
    /// How many `#`: the frame number's digits, zero-padded (more digits when it does not fit).
    pub digits: usize,
}

impl FramePattern {
    /// Checks `pattern`: one run of `#` in the file name (not in the folder).
    pub fn parse(pattern: &Path) -> Result<FramePattern> {
        let shown = pattern.display();
        let example = "expected a pattern like frames/head.####.png, the `#`s standing for the frame number";
        let name = pattern
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(|| Error::Usage(format!("{shown}: no file name (or not UTF-8); {example}")))?;
        if pattern.parent().is_some_and(|d| d.to_string_lossy().contains('#')) {
            return Err(Error::Usage(format!(
                "{shown}: `#` in the folder; the frame number goes in the file name: {example}"
            )));
        }
        let Some(start) = name.find('#') else {
            return Err(Error::Usage(format!(
                "{shown}: no `#` to stand for the frame number; {example}"
            )));
        };
        let digits = name[start..].chars().take_while(|&c| c == '#').count();
        let (prefix, suffix) = (&name[..start], &name[start + digits..]);
        if suffix.contains('#') {
            return Err(Error::Usage(format!(
                "{shown}: two runs of `#`; {example} (one run, any length)"
            )));
        }
        let dir = match pattern.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(FramePattern {
            dir,
            prefix: prefix.to_string(),
            suffix: suffix.to_string(),
            digits,
        })
    }

    /// The file of frame `number`.
    pub fn path(&self, number: u64) -> PathBuf {
        let (prefix, suffix, digits) = (&self.prefix, &self.suffix, self.digits);
        self.dir.join(format!("{prefix}{number:0digits$}{suffix}"))
    }

    /// The frame number of a file name, if it is one of this pattern's: exactly what `path` writes
    /// (zero-padded to `digits`; longer only without a leading zero).
    pub fn number(&self, name: &str) -> Option<u64> {
        let digits = name.strip_prefix(&self.prefix)?.strip_suffix(&self.suffix)?;
        let padded = digits.len() == self.digits || (digits.len() > self.digits && !digits.starts_with('0'));
        if !padded || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        digits.parse().ok()
    }

    /// Refuses a sequence of `frames` whose last number needs more digits than the pattern has,
    /// so that every frame's file sorts in order.
    pub fn check_fits(&self, frames: u32, pattern: &Path) -> Result<()> {
        let needed = frames.to_string().len();
        if needed > self.digits {
            return Err(Error::Usage(format!(
                "{}: {frames} frames need {needed} digits, the pattern has {} `#`",
                pattern.display(),
                self.digits
            )));
        }
        Ok(())
    }

    /// The frames of this pattern in its folder, by frame number.
    pub fn on_disk(&self) -> Result<Vec<(u64, PathBuf)>> {
        let entries = std::fs::read_dir(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        let mut frames = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|e| Error::io(&self.dir, e))?;
            if let Some(number) = entry.file_name().to_str().and_then(|n| self.number(n)) {
                frames.push((number, entry.path()));
            }
        }
        frames.sort();
        Ok(frames)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pattern_names_its_frames_and_reads_them_back() {
        let p = FramePattern::parse(Path::new("out/head.####.png")).unwrap();
        assert_eq!((p.prefix.as_str(), p.suffix.as_str(), p.digits), ("head.", ".png", 4));
        assert_eq!(p.path(7), Path::new("out/head.0007.png"));
        assert_eq!(p.path(123_456), Path::new("out/head.123456.png"));
        assert_eq!(p.number("head.0007.png"), Some(7));
        assert_eq!(p.number("head.123456.png"), Some(123_456));
        // Not this pattern's: too short, padded too far, an AOV beside the frame, another name.
        for other in [
            "head.007.png",
            "head.00007.png",
            "head.0007.base.png",
            "hand.0007.png",
            "head.00x7.png",
        ] {
            assert_eq!(p.number(other), None, "{other}");
        }
        let bare = FramePattern::parse(Path::new("t#.png")).unwrap();
        assert_eq!(
            (bare.dir.as_path(), bare.digits, bare.path(3)),
            (Path::new("."), 1, "./t3.png".into())
        );
    }

    #[test]
    fn a_pattern_refuses_more_frames_than_its_digits_hold() {
        let p = FramePattern::parse(Path::new("a#.png")).unwrap();
        assert!(p.check_fits(9, Path::new("a#.png")).is_ok());
        let e = p.check_fits(10, Path::new("a#.png")).unwrap_err().to_string();
        assert!(e.contains("10 frames need 2 digits, the pattern has 1 `#`"), "{e}");
    }

    #[test]
    fn bad_patterns_are_refused_by_name() {
        for (pattern, says) in [
            ("out/head.png", "no `#`"),
            ("out/a#b#.png", "two runs of `#`"),
            ("out#/head.##.png", "`#` in the folder"),
        ] {
            let e = FramePattern::parse(Path::new(pattern)).unwrap_err().to_string();
            assert!(e.starts_with(pattern) && e.contains(says), "{pattern}: {e}");
        }
    }
}
