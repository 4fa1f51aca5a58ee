//! Net files: JSON with a header (format version, the fingerprints of the
//! scene and the cable, the build's parameters and seed), written
//! atomically, read back with every index and statistic checked.
//!
//! The fingerprints are of what the net depends on, not of file bytes: the
//! scene's features, holes, tasks and uncertainty model, and the cable's
//! parameters. Reformatting a scene file leaves its nets valid; moving a
//! face or stiffening the cable makes them stale. FNV-1a (64 bit) over a
//! canonical text with every number written exactly (shortest round-trip
//! decimal): a fingerprint against mistakes, not a cryptographic hash.

use std::fmt::Write as _;
use std::path::Path;

use super::Net;
use crate::dlo::Dlo;
use crate::scene::Scene;

/// The format version written into and required of net files.
pub const NET_FORMAT: &str = "dlonet-net/3";

/// Why a net file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file cannot be written.
    #[error("{file}: cannot write: {source}")]
    Write {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not a net file's JSON (a truncated file, a number that is no number).
    #[error("{file}: line {line}, column {column}: {what}")]
    Parse {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser expected.
        what: String,
    },
    /// Another format version.
    #[error("{file}: format {found:?}, this dlonet reads {expected:?}; rebuild the net")]
    Version {
        /// The file.
        file: String,
        /// The file's format.
        found: String,
        /// [`NET_FORMAT`].
        expected: &'static str,
    },
    /// Built for another scene or cable than the one given.
    #[error("{file}: stale: built for {what} {found}, the {what} is now {expected}; rebuild the net")]
    Stale {
        /// The file.
        file: String,
        /// `scene` or `cable`.
        what: &'static str,
        /// The file's fingerprint.
        found: String,
        /// The fingerprint now.
        expected: String,
    },
    /// A field that is out of its range or refers to nothing.
    #[error("{file}: {field}: {problem}")]
    Invalid {
        /// The file.
        file: String,
        /// The field, as a JSON path (`links[3].outcomes[0].target`).
        field: String,
        /// What is wrong.
        problem: String,
    },
}

/// FNV-1a, 64 bit.
pub(crate) fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The fingerprint of what a net of `scene` depends on besides the cable:
/// its faces, edges, vertices and holes, its tasks and its uncertainty
/// model.
pub fn scene_fingerprint(scene: &Scene) -> String {
    let mut t = String::new();
    let p3 = |t: &mut String, p: &[f64]| {
        for v in p {
            let _ = write!(t, "{v:?},");
        }
        t.push(';');
    };
    for f in scene.faces() {
        let _ = write!(t, "F{}:", f.name);
        p3(&mut t, f.normal.as_slice());
        for ring in &f.outline {
            for p in ring {
                p3(&mut t, p.coords.as_slice());
            }
            t.push('|');
        }
    }
    for e in scene.edges() {
        let _ = write!(t, "E{}:{}:", e.name, e.convex);
        for p in &e.ends {
            p3(&mut t, p.coords.as_slice());
        }
    }
    for v in scene.vertices() {
        let _ = write!(t, "V{}:", v.name);
        p3(&mut t, v.position.coords.as_slice());
    }
    for h in scene.holes() {
        let _ = write!(t, "H{}:{}:", h.name, scene.faces()[h.face].name);
        p3(&mut t, h.center.coords.as_slice());
        p3(&mut t, h.axis.as_slice());
        p3(&mut t, h.width_direction.as_slice());
        p3(&mut t, &[h.size[0], h.size[1], h.depth]);
    }
    for task in scene.tasks() {
        let q = task.start.rotation.quaternion();
        let _ = write!(t, "T{}:{:?}:{:?}:", task.name, task.grip, task.goal);
        p3(&mut t, task.start.translation.vector.as_slice());
        p3(&mut t, &[q.w, q.i, q.j, q.k]);
    }
    let _ = write!(t, "U{:?}", scene.uncertainty());
    fnv1a(&t)
}

/// The fingerprint of a cable's parameters.
pub fn cable_fingerprint(dlo: &Dlo) -> String {
    fnv1a(&format!("{dlo:?}"))
}

/// Writes `net` to `path` atomically (an interrupted write leaves an
/// earlier file intact).
pub fn save(net: &Net, path: &Path) -> Result<(), NetError> {
    let file = path.display().to_string();
    let text = serde_json::to_string(net).map_err(|e| NetError::Write {
        file: file.clone(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })?;
    crate::io::write_atomic(path, text.as_bytes()).map_err(|source| NetError::Write { file, source })
}

/// Reads the net file at `path` and checks it: its format, its indices and
/// statistics, and, when `scene` is given, that it was built for that scene
/// and its cable.
pub fn load(path: &Path, scene: Option<&Scene>) -> Result<Net, NetError> {
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|source| NetError::Read { file: file.clone(), source })?;
    // The format first, so that another version is told as such and not as
    // a missing field.
    if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
        let found = v["header"]["format"].as_str().unwrap_or("none").to_string();
        if found != NET_FORMAT {
            return Err(NetError::Version { file, found, expected: NET_FORMAT });
        }
    }
    let net: Net = serde_json::from_str(&text).map_err(|e| NetError::Parse {
        file: file.clone(),
        line: e.line(),
        column: e.column(),
        what: e.to_string(),
    })?;
    validate(&net, &file)?;
    if let Some(scene) = scene {
        let checks = [
            ("scene", &net.header.scene_hash, scene_fingerprint(scene)),
            ("cable", &net.header.cable_hash, cable_fingerprint(scene.cable())),
        ];
        for (what, found, expected) in checks {
            if *found != expected {
                return Err(NetError::Stale { file, what, found: found.clone(), expected });
            }
        }
    }
    Ok(net)
}

/// Checks every index and statistic of `net` (read from `file`).
fn validate(net: &Net, file: &str) -> Result<(), NetError> {
    let bad = |field: String, problem: String| NetError::Invalid { file: file.to_string(), field, problem };
    let n = net.nodes.len();
    let node_ref = |field: String, i: usize| {
        if i < n {
            Ok(())
        } else {
            Err(bad(field, format!("node {i} does not exist (the net has {n})")))
        }
    };
    let finite = |field: String, v: f64| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(bad(field, format!("{v} is not a finite number")))
        }
    };
    if net.header.build.samples == 0 {
        return Err(bad("header.build.samples".into(), "must be at least 1".into()));
    }
    finite("header.build.level".into(), net.header.build.level)?;
    node_ref("start".into(), net.start)?;
    for (i, node) in net.nodes.iter().enumerate() {
        if let Some(l) = node.via.filter(|&l| l >= net.links.len()) {
            return Err(bad(
                format!("nodes[{i}].via"),
                format!("link {l} does not exist (the net has {})", net.links.len()),
            ));
        }
        for (j, p) in node.particles.iter().enumerate() {
            let at = format!("nodes[{i}].particles[{j}]");
            for (k, x) in p.nodes.iter().enumerate() {
                for v in x {
                    finite(format!("{at}.nodes[{k}]"), *v)?;
                }
            }
            for v in p.gripper.position.iter().chain(&p.gripper.quaternion) {
                finite(format!("{at}.gripper"), *v)?;
            }
        }
    }
    for (i, l) in net.links.iter().enumerate() {
        let at = format!("links[{i}]");
        node_ref(format!("{at}.source"), l.source)?;
        if let Some(r) = &l.recognition {
            finite(format!("{at}.recognition.margin_sd"), r.margin_sd)?;
        }
        if let Some(t) = l.intended {
            node_ref(format!("{at}.intended"), t)?;
        }
        let mut reached = 0;
        for (j, o) in l.outcomes.iter().enumerate() {
            let at = format!("{at}.outcomes[{j}]");
            node_ref(format!("{at}.target"), o.target)?;
            reached += o.count;
            for v in o.wrench_mean.iter().chain(&o.wrench_covariance) {
                finite(format!("{at}.wrench"), *v)?;
            }
            if o.wrench_covariance.len() != 36 {
                return Err(bad(format!("{at}.wrench_covariance"), "must have 36 entries (6 x 6)".into()));
            }
            finite(format!("{at}.distance_mean"), o.distance_mean)?;
            finite(format!("{at}.distance_sd"), o.distance_sd)?;
            if let Some(g) = &o.gripper {
                for v in g.mean.iter().chain(&g.covariance) {
                    finite(format!("{at}.gripper"), *v)?;
                }
            }
        }
        let r = &l.risks;
        let lost = r.force_limit + r.gripper_collision + r.cable_lost + r.simulation_failed;
        if reached + lost != l.trials {
            return Err(bad(
                format!("{at}.trials"),
                format!("{} trials, but outcomes and risks count {}", l.trials, reached + lost),
            ));
        }
        if l.successes > l.trials {
            return Err(bad(format!("{at}.successes"), format!("{} of {} trials", l.successes, l.trials)));
        }
        let [lo, hi] = l.success_interval;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 1.0) {
            return Err(bad(
                format!("{at}.success_interval"),
                format!("[{lo}, {hi}] is no interval in [0, 1]"),
            ));
        }
    }
    Ok(())
}
