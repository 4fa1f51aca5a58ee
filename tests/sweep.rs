//! `dlonet sweep` and `sweep merge` (issue 13, DESIGN §11): the same files
//! on one and two threads, shards merged byte for byte into the unsharded
//! run, cells that equal a recount of the per-trial records, Wilson
//! intervals equal to hand-computed ones, trial seeds paired across
//! strategies and clear of the net's particle seeds, the plot's lines,
//! and bad input refused with exit 2 and the field named.
//!
//! Small sweeps of paper_block task A (its open-loop program runs in about
//! 0.05 s a trial), with a net of 4 particles built once for the binary.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Output;

mod binary;
use binary::{dlonet, ok, s};

use serde_json::Value;

/// A net of task A with 4 particles, built once.
fn net_a() -> &'static Path {
    binary::net_a("sweep", "4")
}

fn temp(test: &str) -> PathBuf {
    binary::temp("sweep", test)
}

/// The sweep of these tests: open-loop and net-path at levels 0.5 and 1,
/// 4 trials each, into `out`, with `extra` arguments.
fn sweep(out: &Path, extra: &[&str], threads: Option<&str>) -> Output {
    sweep_of(out, "0.5,1", "4", extra, threads)
}

/// The same at `levels` with `trials` trials.
fn sweep_of(out: &Path, levels: &str, trials: &str, extra: &[&str], threads: Option<&str>) -> Output {
    let mut args = vec![
        "sweep",
        "scenes/paper_block",
        "--task",
        "A",
        "--strategies",
        "open-loop,net-path",
        "--levels",
        levels,
        "--trials",
        trials,
        "--net",
        s(net_a()),
        "-o",
        s(out),
    ];
    args.extend_from_slice(extra);
    dlonet(&args, threads)
}

const FILES: [&str; 3] = ["sweep.json", "sweep.csv", "trials.csv"];

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> Value {
    serde_json::from_slice(&read(p)).expect("json")
}

#[test]
fn one_and_two_threads_write_the_same_files_and_json_is_the_file() {
    let dir = temp("threads");
    let (one, two) = (dir.join("one"), dir.join("two"));
    let o1 = sweep(&one, &["--json"], Some("1"));
    ok(&o1);
    ok(&sweep(&two, &[], Some("2")));
    for f in FILES {
        assert!(read(&one.join(f)) == read(&two.join(f)), "{f} differs between 1 and 2 threads");
    }
    assert_eq!(o1.stdout, read(&one.join("sweep.json")), "--json prints sweep.json");
    // Without a terminal the progress bar draws nothing.
    assert!(o1.stderr.is_empty(), "{}", String::from_utf8_lossy(&o1.stderr));
    let t1 = json(&one.join("timing.json"));
    assert_eq!(t1["threads"], 1);
    assert_eq!(t1["trial_wall_seconds"].as_array().map(Vec::len), Some(16));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn three_shards_merge_into_the_unsharded_run_byte_for_byte() {
    let dir = temp("shards");
    let whole = dir.join("whole");
    ok(&sweep(&whole, &["--plot", s(&dir.join("whole.svg"))], None));
    let shards: Vec<PathBuf> = (1..=3).map(|i| dir.join(format!("shard{i}"))).collect();
    let mut counts = 0;
    for (i, d) in shards.iter().enumerate() {
        ok(&sweep(d, &["--shard", &format!("{}/3", i + 1)], None));
        let v = json(&d.join("sweep.json"));
        assert_eq!(v["shard"]["index"], i + 1);
        counts += v["records"].as_array().expect("records").len();
    }
    assert_eq!(counts, 16, "the shards split the 16 trials");
    // Any order of the folders.
    let merged = dir.join("merged");
    let o = dlonet(
        &[
            "sweep",
            "merge",
            s(&shards[2]),
            s(&shards[0]),
            s(&shards[1]),
            "-o",
            s(&merged),
            "--plot",
            s(&dir.join("merged.svg")),
        ],
        None,
    );
    ok(&o);
    for f in FILES {
        assert!(read(&merged.join(f)) == read(&whole.join(f)), "merged {f} differs from the unsharded run");
    }
    assert!(read(&dir.join("merged.svg")) == read(&dir.join("whole.svg")), "plots differ");
    // Two shards only: refused, naming what is missing.
    let o = dlonet(&["sweep", "merge", s(&shards[0]), s(&shards[1]), "-o", s(&dir.join("partial"))], None);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("records") && err.contains("of 16 trials") && err.contains("missing"), "{err}");
    // A shard twice: refused as overlapping.
    let o = dlonet(
        &[
            "sweep",
            "merge",
            s(&shards[0]),
            s(&shards[1]),
            s(&shards[2]),
            s(&shards[0]),
            "-o",
            s(&dir.join("dup")),
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("overlapping"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Wilson 95 % interval of k of 4 (z = 1.96), worked by hand:
/// z^2 = 3.8416, centre (k/4 + 0.4802) / 1.9604, half-width
/// 1.96 / 1.9604 * sqrt(p (1 - p) / 4 + 0.060025).
const WILSON_OF_4: [(f64, f64); 5] =
    [(0.0, 0.489900), (0.045586, 0.699364), (0.150036, 0.849964), (0.300636, 0.954414), (0.510100, 1.0)];

#[test]
fn cells_are_a_recount_of_the_records_with_hand_computed_intervals() {
    let dir = temp("recount");
    ok(&sweep(&dir, &[], None));
    let v = json(&dir.join("sweep.json"));
    let records = v["records"].as_array().expect("records");
    assert_eq!(records.len(), 16);
    let results = v["results"].as_array().expect("results");
    assert_eq!(results.len(), 4);
    for c in results {
        let of: Vec<&Value> =
            records.iter().filter(|r| r["strategy"] == c["strategy"] && r["level"] == c["level"]).collect();
        let n = of.len();
        let k = of.iter().filter(|r| r["success"] == true).count();
        assert_eq!((c["trials"].as_u64(), c["successes"].as_u64()), (Some(n as u64), Some(k as u64)));
        assert_eq!(c["success_rate"].as_f64(), Some(k as f64 / n as f64));
        let mut causes: BTreeMap<String, u64> = BTreeMap::new();
        for r in of.iter().filter(|r| r["success"] == false) {
            *causes.entry(r["failure"].as_str().expect("a cause").to_string()).or_default() += 1;
        }
        let found: BTreeMap<String, u64> =
            serde_json::from_value(c["failures"].clone()).expect("failures by cause");
        assert_eq!(found, causes);
        let mean = |key: &str| of.iter().map(|r| r[key].as_f64().expect("number")).sum::<f64>() / n as f64;
        assert!((c["mean_motion_m"].as_f64().expect("m") - mean("motion_m")).abs() < 1e-12);
        assert!((c["mean_robot_time_s"].as_f64().expect("s") - mean("robot_time_s")).abs() < 1e-9);
        let (lo, hi) = WILSON_OF_4[k];
        assert!((c["ci_low"].as_f64().expect("lo") - lo).abs() < 1e-5, "{k}/4: {c}");
        assert!((c["ci_high"].as_f64().expect("hi") - hi).abs() < 1e-5, "{k}/4: {c}");
    }
    // The CSV files say the same, row for row.
    let csv = String::from_utf8(read(&dir.join("trials.csv"))).expect("utf-8");
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), records.len());
    for (row, r) in rows.iter().zip(records) {
        assert_eq!(row[0], r["strategy"].as_str().expect("strategy"));
        assert_eq!(row[4], r["seed"].to_string());
        assert_eq!(row[5], r["success"].to_string());
    }
    let cells_csv = String::from_utf8(read(&dir.join("sweep.csv"))).expect("utf-8");
    for (line, c) in cells_csv.lines().skip(1).zip(results) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[3].parse::<u64>().ok(), c["successes"].as_u64());
        assert_eq!(f[5].parse::<f64>().ok(), c["ci_low"].as_f64());
    }
    // Paired: both strategies ran (level, trial) in the same world; no
    // trial world is one of the net's particles.
    let mut seed_of: BTreeMap<(u64, u64), u64> = BTreeMap::new();
    for r in records {
        let key = (r["level_index"].as_u64().expect("level"), r["trial"].as_u64().expect("trial"));
        let seed = r["seed"].as_u64().expect("seed");
        assert_eq!(*seed_of.entry(key).or_insert(seed), seed, "unpaired seeds at {key:?}");
    }
    let net = json(net_a());
    let particles: BTreeSet<u64> = net["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .flat_map(|n| {
            n["particles"].as_array().expect("particles").iter().map(|p| p["seed"].as_u64().expect("seed"))
        })
        .collect();
    assert!(particles.len() >= 4);
    assert!(seed_of.values().all(|s| !particles.contains(s)), "a trial seed is a particle seed of the net");
    assert_eq!(seed_of.values().collect::<BTreeSet<_>>().len(), 8, "every (level, trial) has its own world");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The points of each `<polyline>` of stroke width 2 (the strategies'
/// lines; axes and ticks are width 1), with their stroke colour.
fn series_lines(svg: &str) -> Vec<(String, Vec<(f64, f64)>)> {
    let attr = |tag: &str, name: &str| {
        let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        Some(tag[at..at + tag[at..].find('"')?].to_string())
    };
    svg.split("<polyline")
        .skip(1)
        .filter_map(|rest| {
            let tag = &rest[..rest.find('>')?];
            (attr(tag, "stroke-width")? == "2").then_some(())?;
            let points = attr(tag, "points")?
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').expect("x,y");
                    (x.parse().expect("x"), y.parse().expect("y"))
                })
                .collect();
            Some((attr(tag, "stroke")?, points))
        })
        .collect()
}

#[test]
fn the_plot_has_one_line_per_strategy_through_its_rates() {
    let dir = temp("plot");
    let svg = dir.join("plot.svg");
    ok(&sweep_of(&dir.join("out"), "0.5,0.75,1", "2", &["--plot", s(&svg)], None));
    let text = String::from_utf8(read(&svg)).expect("utf-8");
    let doc = roxmltree::Document::parse(&text).expect("the plot is XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let lines = series_lines(&text);
    assert_eq!(lines.len(), 2, "one line per strategy");
    assert_ne!(lines[0].0, lines[1].0, "strategies in different colours");
    let v = json(&dir.join("out").join("sweep.json"));
    let results = v["results"].as_array().expect("results");
    for (i, strategy) in ["open-loop", "net-path"].into_iter().enumerate() {
        let rates: Vec<f64> = results
            .iter()
            .filter(|c| c["strategy"] == strategy)
            .map(|c| c["success_rate"].as_f64().expect("rate"))
            .collect();
        let points = &lines[i].1;
        assert_eq!(points.len(), 3, "a point per level");
        assert!(points.windows(2).all(|w| w[0].0 < w[1].0), "levels left to right");
        // SVG y grows downward: a higher rate is drawn higher.
        for a in 0..3 {
            for b in 0..3 {
                if rates[a] > rates[b] {
                    assert!(points[a].1 < points[b].1, "{strategy}: rates {rates:?}, points {points:?}");
                } else if rates[a] == rates[b] {
                    assert_eq!(points[a].1, points[b].1);
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `args`, expects exit 2 and every one of `names` in the message.
fn refused(args: &[&str], names: &[&str]) {
    let o = dlonet(args, None);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in names {
        assert!(err.contains(n), "{args:?}: {n:?} not in: {err}");
    }
}

#[test]
fn bad_input_exits_2_naming_the_field() {
    let dir = temp("bad");
    let base = ["sweep", "scenes/paper_block", "--task", "A", "--trials", "1", "-o", s(&dir)];
    let with =
        |extra: &[&'static str]| -> Vec<String> { base.iter().chain(extra).map(|a| a.to_string()).collect() };
    let run = |extra: &[&'static str], names: &[&str]| {
        let args = with(extra);
        refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), names);
    };
    run(&["--strategies", "open-loop", "--levels", "-1,0.5"], &["--levels", "-1"]);
    run(&["--strategies", "open-loop", "--levels", "1", "--shard", "5/4"], &["--shard", "5/4"]);
    run(&["--strategies", "open-loop", "--levels", "1", "--shard", "0/0"], &["--shard", "0/0"]);
    run(
        &["--strategies", "open-loop", "--levels", "1", "--program", "/nonexistent/p.json"],
        &["/nonexistent/p.json"],
    );
    // The closed loop is plugged in (navigate::closed_loop): it needs a net.
    run(&["--strategies", "net", "--levels", "1"], &["--net"]);
    run(&["--strategies", "net-path", "--levels", "1"], &["--net"]);
    run(&["--strategies", "closed", "--levels", "1"], &["--strategies", "open-loop, net-path, net"]);
    run(&["--strategies", "open-loop,open-loop", "--levels", "1"], &["--strategies", "twice"]);
    run(&["--strategies", "open-loop", "--levels", "1,1"], &["--levels", "twice"]);
    // A net of another task, of another scene, and a stale one.
    let net_b = dir.join("b.net.json");
    ok(&dlonet(
        &[
            "net",
            "build",
            "scenes/paper_block",
            "--task",
            "B",
            "--samples",
            "2",
            "--max-nodes",
            "4",
            "-o",
            s(&net_b),
        ],
        None,
    ));
    let b = net_b.to_str().expect("path").to_string();
    let args = with(&["--strategies", "net-path", "--levels", "1", "--net"]);
    let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
    a.push(&b);
    refused(&a, &[&b, "header.task", "\"B\""]);
    let mut v = json(net_a());
    v["header"]["scene"] = "u_channel".into();
    let other = dir.join("other-scene.net.json");
    std::fs::write(&other, v.to_string()).expect("write");
    let o = other.to_str().expect("path").to_string();
    a.pop();
    a.push(&o);
    refused(&a, &[&o, "header.scene", "u_channel"]);
    let mut v = json(net_a());
    v["header"]["cable_hash"] = "0000000000000000".into();
    std::fs::write(&other, v.to_string()).expect("write");
    refused(&a, &[&o, "stale", "cable"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweeps_of_other_settings_do_not_merge() {
    let dir = temp("settings");
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec![
            "sweep",
            "scenes/paper_block",
            "--task",
            "A",
            "--strategies",
            "open-loop",
            "--json",
            "-o",
            s(&out),
        ];
        args.extend_from_slice(extra);
        ok(&dlonet(&args, None));
        out
    };
    let a = run("a", &["--levels", "0.5", "--trials", "2", "--shard", "1/2"]);
    let b = run("b", &["--levels", "0.5", "--trials", "2", "--shard", "2/2"]);
    let merged = dir.join("merged");
    ok(&dlonet(&["sweep", "merge", s(&a), s(&b), "-o", s(&merged)], None));
    let other_trials = run("t", &["--levels", "0.5", "--trials", "3", "--shard", "2/2"]);
    let other_levels = run("l", &["--levels", "1", "--trials", "2", "--shard", "2/2"]);
    let other_strategies = dir.join("s");
    ok(&dlonet(
        &[
            "sweep",
            "scenes/paper_block",
            "--task",
            "A",
            "--strategies",
            "open-loop,net-path",
            "--net",
            s(net_a()),
            "--levels",
            "0.5",
            "--trials",
            "2",
            "--shard",
            "2/2",
            "--json",
            "-o",
            s(&other_strategies),
        ],
        None,
    ));
    let other_task = dir.join("task");
    ok(&dlonet(
        &[
            "sweep",
            "scenes/paper_block",
            "--task",
            "B",
            "--strategies",
            "open-loop",
            "--levels",
            "0.5",
            "--trials",
            "1",
            "--json",
            "-o",
            s(&other_task),
        ],
        None,
    ));
    // The scene changed between the shards: only its fingerprint tells.
    let other_scene = dir.join("scene");
    std::fs::create_dir_all(&other_scene).expect("dir");
    let mut v = json(&b.join("sweep.json"));
    v["settings"]["scene_hash"] = "0123456789abcdef".into();
    std::fs::write(other_scene.join("sweep.json"), v.to_string()).expect("write");
    for (d, field) in [
        (&other_trials, "settings.trials"),
        (&other_levels, "settings.levels"),
        (&other_strategies, "settings.strategies"),
        (&other_task, "settings.task"),
        (&other_scene, "settings.scene_hash"),
    ] {
        let file = d.join("sweep.json");
        refused(&["sweep", "merge", s(&a), s(d), "-o", s(&dir.join("never"))], &[s(&file), field]);
    }
    // A sweep file whose cells were edited is refused.
    let mut v = json(&merged.join("sweep.json"));
    v["results"][0]["successes"] = 99.into();
    let edited = dir.join("edited");
    std::fs::create_dir_all(&edited).expect("dir");
    std::fs::write(edited.join("sweep.json"), v.to_string()).expect("write");
    refused(&["sweep", "merge", s(&edited), "-o", s(&dir.join("never"))], &["results", "recount"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_record_is_what_exec_reports_for_its_seed_and_level() {
    let dir = temp("exec");
    ok(&sweep(&dir.join("out"), &[], None));
    let v = json(&dir.join("out").join("sweep.json"));
    let records = v["records"].as_array().expect("records");
    let path = dir.join("path.json");
    ok(&dlonet(&["net", "program", s(net_a()), "--scene", "scenes/paper_block", "-o", s(&path)], None));
    // The first trial of each strategy at each level.
    for r in records.iter().filter(|r| r["trial"] == 0) {
        let program = match r["strategy"].as_str() {
            Some("open-loop") => "scenes/paper_block/program_a.json".to_string(),
            _ => s(&path).to_string(),
        };
        let (seed, level) = (r["seed"].to_string(), r["level"].to_string());
        let o = dlonet(
            &["exec", "scenes/paper_block", &program, "--seed", &seed, "--level", &level, "--json"],
            None,
        );
        ok(&o);
        let e: Value = serde_json::from_slice(&o.stdout).expect("exec json");
        assert_eq!(e["success"], r["success"], "{r}");
        assert_eq!(e["motion_length_m"], r["motion_m"], "{r}");
        assert_eq!(e["robot_time_s"], r["robot_time_s"], "{r}");
        let cause = if e["failure"].is_null() { Value::Null } else { e["failure"]["cause"].clone() };
        assert_eq!(cause, r["failure"], "{r}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
