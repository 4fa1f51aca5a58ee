//! `dlonet net build|show|program` (issue 12): a net is the same file
//! whatever the thread count; its most reliable path becomes a program that
//! `exec` runs; a stale or broken net is refused with exit 2.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn dlonet(args: &[&str], threads: Option<&str>) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dlonet"));
    c.args(args).current_dir(root());
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    c.output().expect("dlonet runs")
}

/// A file in a folder of this test's own (`test` names it: tests run in
/// parallel and each removes its folder).
fn temp(test: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dlonet-net-build-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// `dlonet net SUB NET --scene scenes/paper_block EXTRA...`.
fn net_of_paper_block(sub: &str, net: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["net", sub, net.to_str().expect("path"), "--scene", "scenes/paper_block"];
    args.extend_from_slice(extra);
    dlonet(&args, None)
}

/// `dlonet net build` of paper_block's task A with `samples` particles
/// into `out`, with `extra` arguments and `threads` rayon threads.
fn build_a(out: &Path, samples: &str, extra: &[&str], threads: Option<&str>) -> std::process::Output {
    let mut args = vec![
        "net",
        "build",
        "scenes/paper_block",
        "--task",
        "A",
        "--samples",
        samples,
        "-o",
        out.to_str().expect("path"),
    ];
    args.extend_from_slice(extra);
    dlonet(&args, threads)
}

fn build(out: &Path, threads: &str) {
    let o = build_a(out, "4", &["--json"], Some(threads));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_net_is_the_same_file_on_one_and_two_threads_and_its_path_runs() {
    let (one, two) = (temp("threads", "one.net.json"), temp("threads", "two.net.json"));
    build(&one, "1");
    build(&two, "2");
    assert!(
        std::fs::read(&one).expect("one") == std::fs::read(&two).expect("two"),
        "nets differ by thread count"
    );
    let show = net_of_paper_block("show", &one, &["--json"]);
    assert!(show.status.success(), "{}", String::from_utf8_lossy(&show.stderr));
    let v: serde_json::Value = serde_json::from_slice(&show.stdout).expect("json");
    assert!(v["nodes"].as_u64().expect("nodes") >= 2);
    // The DOT file: every node once, the best path's links in bold.
    let dot = temp("threads", "net.dot");
    let o = net_of_paper_block("show", &one, &["--dot", dot.to_str().expect("path")]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(&dot).expect("dot");
    assert!(text.starts_with("digraph net {") && text.trim_end().ends_with('}'));
    let nodes = v["nodes"].as_u64().expect("nodes") as usize;
    let is_node = |l: &&str| {
        let l = l.trim_start();
        l.starts_with('n') && l[1..].starts_with(|c: char| c.is_ascii_digit()) && l.contains("[shape=")
    };
    assert_eq!(text.lines().filter(is_node).count(), nodes);
    let path_len = v["best_path"].as_array().map_or(0, Vec::len);
    assert_eq!(text.matches("penwidth=3").count(), path_len);
    if v["goal_reachable"] == true {
        let p = v["best_path_success"].as_f64().expect("success");
        assert!(p > 0.0 && p <= 1.0);
        // Following the most reliable path is one of the policies value
        // iteration weighs (within its horizon, twice the path's length),
        // up to a tie (TIE, 1e-9, to the shorter motion) at each step.
        let value = v["policy_start_value"].as_f64().expect("value");
        let slack = path_len as f64 * dlonet::navigate::policy::TIE;
        assert!(value >= p - slack - 1e-12 && value <= 1.0 + 1e-12, "{value} {p}");
        let program = temp("threads", "path.json");
        let o = net_of_paper_block("program", &one, &["-o", program.to_str().expect("path")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let run = dlonet(&["exec", "scenes/paper_block", program.to_str().expect("path"), "--json"], None);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    }
    let _ = std::fs::remove_dir_all(one.parent().expect("dir"));
}

#[test]
fn a_stale_or_broken_net_is_refused_with_exit_2() {
    let net = temp("stale", "stale.net.json");
    build(&net, "2");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&net).expect("read")).expect("json");
    v["header"]["cable_hash"] = "0000000000000000".into();
    std::fs::write(&net, serde_json::to_string(&v).expect("text")).expect("write");
    let n = net.to_str().expect("path");
    for (sub, extra) in [("show", vec![]), ("program", vec!["-o", "/tmp/never.json"])] {
        let o = net_of_paper_block(sub, &net, &extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(n) && err.contains("stale") && err.contains("cable"), "{err}");
    }
    std::fs::write(&net, "{\"header\": {\"format\": \"dlonet-net/1\"").expect("write");
    let o = net_of_paper_block("show", &net, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("line"));
    // Without a terminal the progress bar draws nothing.
    let quiet = temp("stale", "quiet.net.json");
    let o = build_a(&quiet, "2", &[], None);
    assert!(o.status.success());
    assert!(o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("written to"));
    let o = dlonet(&["net", "build", "scenes/paper_block", "--task", "Z"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no task \"Z\""));
    let _ = std::fs::remove_dir_all(net.parent().expect("dir"));
}
