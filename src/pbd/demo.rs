//! Demonstrations: a timed gripper trajectory as a person at a haptic
//! device records it (DESIGN §8).
//!
//! # File format
//!
//! CSV, one sample a line, the first line the header
//! `t,x,y,z,qw,qx,qy,qz`: time (s), the grip point (m, world frame of the
//! scene) and the gripper's orientation as a unit quaternion (its +x axis is
//! the cable tangent at the grip, toward the manipulated end). Blank lines
//! are skipped; there are no comments.
//!
//! Checks, each error naming the file and the line:
//! - the header is exactly those eight names (spaces around a name allowed);
//! - every line has eight fields, each a finite number;
//! - time increases strictly from line to line;
//! - quaternions have unit length within [`QUATERNION_TOLERANCE`] (they are
//!   normalised), an error beyond;
//! - at least [`MIN_SAMPLES`] samples, a mean rate of at least
//!   [`MIN_RATE_HZ`] and no gap between two samples over [`MAX_GAP_S`]: the
//!   cable is simulated from sample to sample, and a sparse recording would
//!   skip the contact changes the program is made of (at a hand's 20-50
//!   mm/s, 20 Hz is one sample every 1-2.5 mm, about a cable radius).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// The header line of a demonstration file.
pub const HEADER: [&str; 8] = ["t", "x", "y", "z", "qw", "qx", "qy", "qz"];
/// A quaternion whose length differs from 1 by more than this is an error.
pub const QUATERNION_TOLERANCE: f64 = 1e-3;
/// Lowest mean sample rate, Hz.
pub const MIN_RATE_HZ: f64 = 20.0;
/// Longest time between two samples, s.
pub const MAX_GAP_S: f64 = 0.25;
/// Fewest samples in a demonstration.
pub const MIN_SAMPLES: usize = 2;

/// One sample of a demonstration: a time and a gripper pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoSample {
    /// Time, s.
    pub t: f64,
    /// Gripper pose (grip point in m, world frame).
    pub pose: Isometry3<f64>,
    /// The line of the file it was read from (1-based; 0 when not read from a file).
    pub line: usize,
}

/// A demonstrated gripper trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstration {
    /// Where it was read from (for messages).
    pub file: String,
    /// The samples, time strictly increasing.
    pub samples: Vec<DemoSample>,
}

/// A demonstration file that cannot be used; every variant names the file
/// and, where the problem is on one line, the line.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The file cannot be read.
    #[error("{file}: cannot read demonstration: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The first line is not the header.
    #[error("{file}:{line}: expected the header `t,x,y,z,qw,qx,qy,qz`, found `{found}`")]
    Header {
        /// The file.
        file: String,
        /// The line (1-based).
        line: usize,
        /// What the line holds.
        found: String,
    },
    /// A line without eight fields.
    #[error("{file}:{line}: expected 8 comma-separated fields (t,x,y,z,qw,qx,qy,qz), found {found}")]
    FieldCount {
        /// The file.
        file: String,
        /// The line (1-based).
        line: usize,
        /// How many fields the line has.
        found: usize,
    },
    /// A field that is not a number, or not a finite one.
    #[error("{file}:{line}: field `{field}`: expected a finite number, found `{text}`")]
    Number {
        /// The file.
        file: String,
        /// The line (1-based).
        line: usize,
        /// The field's name in the header.
        field: &'static str,
        /// The field's text.
        text: String,
    },
    /// Time does not increase.
    #[error("{file}:{line}: time {t} s is not after the previous sample's {previous} s (time must increase strictly)")]
    TimeOrder {
        /// The file.
        file: String,
        /// The line (1-based).
        line: usize,
        /// This sample's time, s.
        t: f64,
        /// The previous sample's time, s.
        previous: f64,
    },
    /// A quaternion that is not of unit length.
    #[error("{file}:{line}: quaternion (qw,qx,qy,qz) has length {norm}, expected 1 within {tolerance}")]
    Quaternion {
        /// The file.
        file: String,
        /// The line (1-based).
        line: usize,
        /// Its length.
        norm: f64,
        /// The accepted deviation from 1.
        tolerance: f64,
    },
    /// Too long between two samples.
    #[error("{file}:{line}: {gap:.3} s since the previous sample, more than {max} s (sample the demonstration more densely)")]
    Gap {
        /// The file.
        file: String,
        /// The line of the later sample (1-based).
        line: usize,
        /// The time between the samples, s.
        gap: f64,
        /// The largest gap allowed, s.
        max: f64,
    },
    /// Too few samples per second on average.
    #[error("{file}:{line}: mean sample rate {rate:.1} Hz up to this last sample, less than {min} Hz")]
    SampleRate {
        /// The file.
        file: String,
        /// The line of the last sample (1-based).
        line: usize,
        /// The mean rate, Hz.
        rate: f64,
        /// The lowest rate allowed, Hz.
        min: f64,
    },
    /// Too few samples to be a motion.
    #[error("{file}:{line}: {found} sample(s), a demonstration needs at least {min}")]
    TooFew {
        /// The file.
        file: String,
        /// The last line read (1-based).
        line: usize,
        /// How many samples there are.
        found: usize,
        /// The fewest allowed.
        min: usize,
    },
}

impl Demonstration {
    /// Reads and checks a demonstration file.
    pub fn load(path: &Path) -> Result<Demonstration, DemoError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|source| DemoError::Io { file: file.clone(), source })?;
        Demonstration::parse(&text, &file)
    }

    /// Parses and checks the text of a demonstration file; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Demonstration, DemoError> {
        let f = || file.to_string();
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let (header_line, header) = lines.by_ref().find(|(_, l)| !l.trim().is_empty()).unwrap_or((1, ""));
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        if names != HEADER {
            return Err(DemoError::Header { file: f(), line: header_line, found: header.to_string() });
        }
        let mut samples: Vec<DemoSample> = Vec::new();
        let mut last_line = header_line;
        for (line, text) in lines {
            last_line = line;
            if text.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = text.split(',').map(str::trim).collect();
            if fields.len() != HEADER.len() {
                return Err(DemoError::FieldCount { file: f(), line, found: fields.len() });
            }
            let mut v = [0.0; 8];
            for (k, (field, slot)) in fields.iter().zip(v.iter_mut()).enumerate() {
                *slot = field.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                    DemoError::Number { file: f(), line, field: HEADER[k], text: field.to_string() }
                })?;
            }
            let [t, x, y, z, qw, qx, qy, qz] = v;
            if let Some(prev) = samples.last() {
                if !(t > prev.t) {
                    return Err(DemoError::TimeOrder { file: f(), line, t, previous: prev.t });
                }
                if t - prev.t > MAX_GAP_S {
                    return Err(DemoError::Gap { file: f(), line, gap: t - prev.t, max: MAX_GAP_S });
                }
            }
            let q = Quaternion::new(qw, qx, qy, qz);
            let norm = q.norm();
            if !((norm - 1.0).abs() <= QUATERNION_TOLERANCE) {
                return Err(DemoError::Quaternion { file: f(), line, norm, tolerance: QUATERNION_TOLERANCE });
            }
            let pose = Isometry3::from_parts(
                Translation3::from(Vector3::new(x, y, z)),
                UnitQuaternion::from_quaternion(q),
            );
            samples.push(DemoSample { t, pose, line });
        }
        if samples.len() < MIN_SAMPLES {
            return Err(DemoError::TooFew {
                file: f(),
                line: last_line,
                found: samples.len(),
                min: MIN_SAMPLES,
            });
        }
        let (first, last) = (&samples[0], &samples[samples.len() - 1]);
        let rate = (samples.len() - 1) as f64 / (last.t - first.t);
        if rate < MIN_RATE_HZ {
            return Err(DemoError::SampleRate { file: f(), line: last.line, rate, min: MIN_RATE_HZ });
        }
        Ok(Demonstration { file: file.to_string(), samples })
    }

    /// The demonstration as the text of a file (header, then one sample a
    /// line; positions to 1e-7 m, quaternions to 1e-9).
    pub fn to_csv(&self) -> String {
        let mut out = HEADER.join(",");
        out.push('\n');
        for s in &self.samples {
            let p = s.pose.translation.vector;
            let q = s.pose.rotation.quaternion();
            let _ = writeln!(
                out,
                "{:.4},{:.7},{:.7},{:.7},{:.9},{:.9},{:.9},{:.9}",
                s.t, p.x, p.y, p.z, q.w, q.i, q.j, q.k
            );
        }
        out
    }
}
