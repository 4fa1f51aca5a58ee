//! Demonstration files: the format's checks, each error naming the file and
//! the line (library and `dlonet teach`, exit status 2), and the shipped
//! demonstrations.

use std::path::Path;
use std::process::Command;

use dlonet::pbd::{DemoError, Demonstration};

const HEADER: &str = "t,x,y,z,qw,qx,qy,qz";

/// `n` samples at `rate` Hz along +x from the origin, identity orientation.
fn lines(n: usize, rate: f64) -> Vec<String> {
    (0..n).map(|i| format!("{},{},0,0.1,1,0,0,0", i as f64 / rate, i as f64 * 1e-3)).collect()
}

fn text(rows: &[String]) -> String {
    format!("{HEADER}\n{}\n", rows.join("\n"))
}

fn parse(rows: &[String]) -> Result<Demonstration, DemoError> {
    Demonstration::parse(&text(rows), "bad.csv")
}

/// The error's line, and its message must name the file and that line.
fn line_of(e: &DemoError) -> usize {
    let line = match e {
        DemoError::Header { line, .. }
        | DemoError::FieldCount { line, .. }
        | DemoError::Number { line, .. }
        | DemoError::TimeOrder { line, .. }
        | DemoError::Quaternion { line, .. }
        | DemoError::Gap { line, .. }
        | DemoError::SampleRate { line, .. }
        | DemoError::TooFew { line, .. } => *line,
        DemoError::Io { .. } => panic!("unexpected I/O error: {e}"),
    };
    let msg = e.to_string();
    assert!(msg.starts_with(&format!("bad.csv:{line}:")), "message does not name file and line: {msg}");
    line
}

#[test]
fn a_well_formed_demonstration_reads_with_quaternions_normalised() {
    let mut rows = lines(30, 50.0);
    // Length 1.0008: within the 1e-3 tolerance, normalised.
    rows[3] = "0.06,0.003,0,0.1,1.0008,0,0,0".into();
    let d = parse(&rows).expect("valid");
    assert_eq!(d.samples.len(), 30);
    assert_eq!(d.samples[3].line, 5);
    let q = d.samples[3].pose.rotation.quaternion();
    assert!((q.norm() - 1.0).abs() < 1e-12);
    assert!((d.samples[29].pose.translation.vector.x - 0.029).abs() < 1e-12);
    // Spaces around fields, CRLF line ends and blank lines are accepted.
    let crlf = format!(" t , x ,y,z,qw,qx,qy,qz\r\n{}\r\n\r\n", lines(30, 50.0).join("\r\n"));
    assert_eq!(Demonstration::parse(&crlf, "crlf.csv").expect("crlf").samples.len(), 30);
}

#[test]
fn writing_and_reading_back_keeps_the_samples() {
    let d = parse(&lines(25, 40.0)).expect("valid");
    let back = Demonstration::parse(&d.to_csv(), "again.csv").expect("reads back");
    assert_eq!(back.samples.len(), d.samples.len());
    for (a, b) in d.samples.iter().zip(&back.samples) {
        assert!((a.t - b.t).abs() < 1e-9);
        assert!((a.pose.translation.vector - b.pose.translation.vector).norm() < 1e-7);
        assert!(a.pose.rotation.angle_to(&b.pose.rotation) < 1e-8);
    }
}

#[test]
fn a_wrong_header_is_line_1() {
    let e = Demonstration::parse("time,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n", "bad.csv").unwrap_err();
    assert!(matches!(e, DemoError::Header { .. }), "{e}");
    assert_eq!(line_of(&e), 1);
    let e = Demonstration::parse("", "bad.csv").unwrap_err();
    assert!(matches!(e, DemoError::Header { .. }), "{e}");
    assert_eq!(line_of(&e), 1);
}

#[test]
fn a_short_line_names_its_line() {
    let mut rows = lines(30, 50.0);
    rows[1] = "0.02,0.001,0,0.1,1,0,0".into();
    let e = parse(&rows).unwrap_err();
    assert!(matches!(e, DemoError::FieldCount { found: 7, .. }), "{e}");
    assert_eq!(line_of(&e), 3);
}

#[test]
fn text_where_a_number_belongs_names_line_and_field() {
    let mut rows = lines(30, 50.0);
    rows[2] = "0.04,0.002,abc,0.1,1,0,0,0".into();
    let e = parse(&rows).unwrap_err();
    assert!(matches!(&e, DemoError::Number { field: "y", text, .. } if text == "abc"), "{e}");
    assert_eq!(line_of(&e), 4);
}

#[test]
fn non_finite_values_are_rejected() {
    for (k, bad) in [(0, "NaN"), (3, "inf"), (7, "-inf")] {
        let mut rows = lines(30, 50.0);
        let mut fields: Vec<String> = rows[5].split(',').map(String::from).collect();
        fields[k] = bad.into();
        rows[5] = fields.join(",");
        let e = parse(&rows).unwrap_err();
        assert!(matches!(e, DemoError::Number { .. }), "{bad}: {e}");
        assert_eq!(line_of(&e), 7);
    }
}

#[test]
fn time_must_increase_strictly() {
    let mut rows = lines(30, 50.0);
    rows[4] = rows[3].clone();
    let e = parse(&rows).unwrap_err();
    assert!(matches!(e, DemoError::TimeOrder { .. }), "{e}");
    assert_eq!(line_of(&e), 6);
    let mut rows = lines(30, 50.0);
    rows[10] = "0.1,0.01,0,0.1,1,0,0,0".into(); // back in time (0.2 expected)
    let e = parse(&rows).unwrap_err();
    assert!(matches!(e, DemoError::TimeOrder { .. }), "{e}");
    assert_eq!(line_of(&e), 12);
}

#[test]
fn a_quaternion_far_from_unit_length_is_an_error() {
    let mut rows = lines(30, 50.0);
    rows[1] = "0.02,0.001,0,0.1,1.01,0,0,0".into();
    let e = parse(&rows).unwrap_err();
    assert!(matches!(e, DemoError::Quaternion { norm, .. } if (norm - 1.01).abs() < 1e-12), "{e}");
    assert_eq!(line_of(&e), 3);
    let mut rows = lines(30, 50.0);
    rows[8] = "0.16,0.008,0,0.1,0,0,0,0".into();
    let e = parse(&rows).unwrap_err();
    assert!(matches!(e, DemoError::Quaternion { .. }), "{e}");
    assert_eq!(line_of(&e), 10);
}

#[test]
fn a_gap_over_a_quarter_second_is_an_error() {
    let mut rows = lines(30, 50.0);
    for (i, r) in rows.iter_mut().enumerate().skip(10) {
        *r = format!("{},{},0,0.1,1,0,0,0", i as f64 / 50.0 + 0.3, i as f64 * 1e-3);
    }
    let e = parse(&rows).unwrap_err();
    assert!(matches!(e, DemoError::Gap { gap, .. } if (gap - 0.32).abs() < 1e-9), "{e}");
    assert_eq!(line_of(&e), 12);
}

#[test]
fn a_sparse_recording_is_below_the_minimal_rate() {
    // 0.1 s apart: no gap over 0.25 s, but 10 Hz on average.
    let e = parse(&lines(30, 10.0)).unwrap_err();
    assert!(matches!(e, DemoError::SampleRate { rate, .. } if (rate - 10.0).abs() < 1e-9), "{e}");
    assert_eq!(line_of(&e), 31);
}

#[test]
fn one_sample_is_not_a_demonstration() {
    let e = parse(&lines(1, 50.0)).unwrap_err();
    assert!(matches!(e, DemoError::TooFew { found: 1, .. }), "{e}");
    assert_eq!(line_of(&e), 2);
}

#[test]
fn teach_rejects_a_malformed_demonstration_with_exit_2() {
    let dir = std::env::temp_dir().join(format!("dlonet_pbd_demo_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("broken.csv");
    let mut rows = lines(30, 50.0);
    rows[6] = "0.12,0.006,0,0.1,0.5,0.5,0.5,0.6".into();
    std::fs::write(&path, text(&rows)).expect("write");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block/scene.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_dlonet"))
        .args(["teach", scene.to_str().unwrap(), path.to_str().unwrap()])
        .output()
        .expect("runs");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.csv:8:") && err.contains("quaternion"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn the_shipped_demonstrations_are_valid_and_human_like() {
    for name in ["demo_a.csv", "demo_b.csv"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block").join(name);
        let d = Demonstration::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(d.samples.len() > 200, "{name}");
        // 50 Hz, and no jumps: a hand moves less than 2 mm in 20 ms.
        for w in d.samples.windows(2) {
            assert!((w[1].t - w[0].t - 0.02).abs() < 1e-6, "{name}: line {}", w[1].line);
            let step = (w[1].pose.translation.vector - w[0].pose.translation.vector).norm();
            assert!(step < 2e-3, "{name}: line {}: {step} m", w[1].line);
        }
        // Tremor: while the hand rests at the start (0.6 s), it is not still.
        let rest: Vec<_> = d.samples.iter().take_while(|s| s.t < 0.5).collect();
        let mean = rest.iter().map(|s| s.pose.translation.vector).sum::<nalgebra::Vector3<f64>>()
            / rest.len() as f64;
        let rms = (rest.iter().map(|s| (s.pose.translation.vector - mean).norm_squared()).sum::<f64>()
            / rest.len() as f64)
            .sqrt();
        assert!(rms > 5e-5 && rms < 1.5e-3, "{name}: tremor {rms} m RMS");
    }
}
