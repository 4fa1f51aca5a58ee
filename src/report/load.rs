//! Reading trace files ([`crate::exec::trace`]) and checking them against
//! the scene the report draws.

use std::path::Path;

use super::ReportError;
use crate::exec::trace::{TraceEnd, TraceHeader, TraceStep, TRACE_FORMAT};
use crate::scene::Scene;

/// A trace as read: its header, its steps and its end.
#[derive(Clone, Debug)]
pub struct Trace {
    /// The file it was read from.
    pub file: String,
    /// The header line.
    pub header: TraceHeader,
    /// The step lines, in order.
    pub steps: Vec<TraceStep>,
    /// The end line.
    pub end: TraceEnd,
}

/// Reads the trace at `path`: every line JSON, the header first, the end
/// last (a trace without its end line was cut short).
pub fn read_trace(path: &Path) -> Result<Trace, ReportError> {
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|source| ReportError::Read { file: file.clone(), source })?;
    parse_trace(&text, &file)
}

/// Parses trace `text` read from `file` (see [`read_trace`]).
pub fn parse_trace(text: &str, file: &str) -> Result<Trace, ReportError> {
    let lines: Vec<&str> = text.lines().collect();
    let bad = |line: usize, expected: String| ReportError::Invalid { file: file.to_string(), line, expected };
    let truncated = |line: usize| ReportError::Truncated { file: file.to_string(), line };
    let mut header: Option<TraceHeader> = None;
    let mut steps = Vec::new();
    let mut end: Option<TraceEnd> = None;
    for (i, raw) in lines.iter().enumerate() {
        let line = i + 1;
        let last = line == lines.len();
        if end.is_some() {
            return Err(bad(line, "nothing after the end line".into()));
        }
        let value: serde_json::Value = match serde_json::from_str(raw) {
            Ok(v) => v,
            // A last line cut in the middle of its object.
            Err(e) if last && !text.ends_with('\n') && e.is_eof() => return Err(truncated(line)),
            Err(e) => {
                return Err(ReportError::NotJson { file: file.to_string(), line, what: e.to_string() });
            }
        };
        if line == 1 {
            let Some(h) = value.get("header") else {
                return Err(bad(
                    1,
                    "a header line {\"header\": {...}} (written by exec or run --trace)".into(),
                ));
            };
            // The format first: another file with a header (a net) is told as such.
            if h["format"].as_str() != Some(TRACE_FORMAT) {
                return Err(bad(
                    1,
                    format!("header.format {TRACE_FORMAT:?} (a trace), found {}", h["format"]),
                ));
            }
            let h: TraceHeader =
                serde_json::from_value(h.clone()).map_err(|e| bad(1, format!("a trace header: {e}")))?;
            header = Some(h);
            continue;
        }
        if let Some(e) = value.get("end") {
            end =
                Some(serde_json::from_value(e.clone()).map_err(|e| bad(line, format!("an end line: {e}")))?);
            continue;
        }
        let step: TraceStep =
            serde_json::from_value(value).map_err(|e| bad(line, format!("a step line: {e}")))?;
        if step.cable_nodes.len() < 2 {
            return Err(bad(line, "cable_nodes: at least two nodes".into()));
        }
        steps.push(step);
    }
    let Some(header) = header else { return Err(bad(1, "a header line; the file is empty".into())) };
    let Some(end) = end else { return Err(truncated(lines.len())) };
    Ok(Trace { file: file.to_string(), header, steps, end })
}

/// Checks that `trace` was recorded in `scene` (its name and fingerprint).
pub fn check_scene(trace: &Trace, scene: &Scene, scene_file: &str) -> Result<(), ReportError> {
    let hash = crate::net::file::scene_fingerprint(scene);
    let h = &trace.header;
    if h.scene_hash != hash || h.scene != scene.name() {
        return Err(ReportError::OtherScene {
            file: trace.file.clone(),
            found: format!("{} (fingerprint {})", h.scene, h.scene_hash),
            expected: format!("{} (fingerprint {hash}) of {scene_file}", scene.name()),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = r#"{"header":{"format":"dlonet-trace-1","scene":"s","scene_file":"s","scene_hash":"0","cable_hash":"0","task":"B","strategy":"open_loop","driver":"p","level":1.0,"seed":0,"environment":{"position":[0,0,0],"quaternion":[1,0,0,0]}}}"#;
    const STEP: &str = r#"{"step":0,"kind":"move","motion":"-z","status":"ok","cable_nodes":[[0,0,0],[0,0,1]],"gripper":{"position":[0,0,0],"quaternion":[1,0,0,0]},"wrench":[0,0,0,0,0,0],"true_situation":"E/G ∧ V_E/N"}"#;
    const END: &str = r#"{"end":{"success":true,"failure":null,"final_situation":"E/G & V_E/N","steps":1}}"#;

    #[test]
    fn a_whole_trace_reads() {
        let t = parse_trace(&format!("{HEADER}\n{STEP}\n{END}\n"), "t").unwrap();
        assert_eq!(t.steps.len(), 1);
        assert!(t.end.success);
    }

    #[test]
    fn a_cut_trace_is_truncated_with_its_line() {
        let cut = format!("{HEADER}\n{STEP}\n{}", &STEP[..40]);
        let e = parse_trace(&cut, "t.jsonl").unwrap_err().to_string();
        assert!(e.contains("t.jsonl:3") && e.contains("cut short"), "{e}");
        let no_end = format!("{HEADER}\n{STEP}\n");
        let e = parse_trace(&no_end, "t.jsonl").unwrap_err().to_string();
        assert!(e.contains("t.jsonl:2") && e.contains("cut short"), "{e}");
    }

    #[test]
    fn not_json_and_no_header_name_the_line() {
        let e = parse_trace("hello\n", "x").unwrap_err().to_string();
        assert!(e.contains("x:1") && e.contains("not JSON"), "{e}");
        let e = parse_trace(&format!("{STEP}\n{END}\n"), "x").unwrap_err().to_string();
        assert!(e.contains("x:1") && e.contains("header"), "{e}");
        let e = parse_trace(&format!("{HEADER}\n{{\"step\":1}}\n{END}\n"), "x").unwrap_err().to_string();
        assert!(e.contains("x:2") && e.contains("step line"), "{e}");
    }
}
