//! `dlonet report`, `exec --trace` and `dlonet demo` (issue 15): the page
//! rendered in a real headless browser (Debian's chromium) loads without
//! script errors and draws a picture that is not blank; a closed-loop run
//! of task B shows `V_E/E34^S` beside the picture at the step where its end
//! reaches E34; traces of another scene, truncated traces and files that
//! are not traces are refused with exit 2, the file and line named.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod binary;
use binary::{dlonet, ok, s, temp};

use serde_json::Value;

/// A closed-loop run of task B at level 1 whose end reaches E34 (found
/// with `dlonet run scenes/paper_block nets/paper_block-B.net.json --seed S`).
const SEED: &str = "5";

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// The traces of task B in the world of [`SEED`]: (open loop, closed loop).
fn traces(dir: &Path) -> (PathBuf, PathBuf) {
    let (ol, cl) = (dir.join("ol.jsonl"), dir.join("cl.jsonl"));
    let common = ["--seed", SEED, "--level", "1", "--trace"];
    let o = dlonet(
        &[&["exec", "scenes/paper_block", "scenes/paper_block/program_b.json"], &common[..], &[s(&ol)]]
            .concat(),
        None,
    );
    ok(&o);
    let o = dlonet(
        &[&["run", "scenes/paper_block", "nets/paper_block-B.net.json"], &common[..], &[s(&cl)]].concat(),
        None,
    );
    ok(&o);
    (ol, cl)
}

/// The JSON the page embeds.
fn page_data(html: &str) -> Value {
    let start = "<script type=\"application/json\" id=\"data\">";
    let from = html.find(start).expect("data script") + start.len();
    let to = from + html[from..].find("</script>").expect("end of the data script");
    serde_json::from_str(&html[from..to]).expect("the data is JSON")
}

/// chromium headless with software WebGL on `url`, with `what` (its
/// `--dump-dom` or `--screenshot=FILE`); stdout.
fn chromium(url: &str, what: &str) -> String {
    let o = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--window-size=1760,560",
            "--virtual-time-budget=3000",
            what,
            url,
        ])
        .output()
        .expect("chromium runs (Debian: apt-get install chromium)");
    assert!(o.status.success(), "chromium: {}", stderr(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The text of every element `<div class="CLASS">` in `dom`, in order.
fn divs(dom: &str, class: &str) -> Vec<String> {
    let open = format!("<div class=\"{class}\">");
    dom.match_indices(&open)
        .map(|(i, _)| {
            let rest = &dom[i + open.len()..];
            rest[..rest.find("</div>").unwrap_or(0)].to_string()
        })
        .collect()
}

/// An attribute's value in the element with `id`.
fn attribute(dom: &str, id: &str, name: &str) -> String {
    let at = dom.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("no #{id} in the page"));
    let tag = &dom[dom[..at].rfind('<').unwrap_or(0)..];
    let tag = &tag[..tag.find('>').unwrap_or(tag.len())];
    let key = format!("{name}=\"");
    let v = &tag[tag.find(&key).unwrap_or_else(|| panic!("no {name} on #{id}: {tag}")) + key.len()..];
    v[..v.find('"').unwrap_or(0)].to_string()
}

#[test]
fn report_renders_in_chromium_and_shows_e34_at_the_step_the_end_reaches_it() {
    let dir = temp("report", "chromium");
    let (ol, cl) = traces(&dir);
    let page = dir.join("report.html");
    ok(&dlonet(&["report", s(&ol), s(&cl), "-o", s(&page)], None));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.len() < 3_000_000, "{} bytes", html.len());
    assert!(!html.contains("http://") && !html.contains("https://"), "the page fetches nothing");
    let data = page_data(&html);
    let runs = data["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[1]["strategy"], "closed_loop");
    // The step of the closed loop where the end reaches E34.
    let steps = runs[1]["steps"].as_array().unwrap();
    let k = steps
        .iter()
        .position(|st| st["situation"].as_str().unwrap().contains("V_E/E34^S"))
        .expect("the closed loop of this seed reaches E34");
    let url = format!("file://{}#step={k}&follow=1", page.display());
    let dom = chromium(&url, "--dump-dom");
    assert!(dom.contains("<span id=\"status\">OK</span>"), "status: {:.3000}", dom);
    // Both pictures drawn: many colours, most pixels unlike the background.
    let distinct: Vec<usize> =
        attribute(&dom, "pixels", "data-distinct").split(',').map(|x| x.parse().unwrap()).collect();
    let drawn: Vec<usize> =
        attribute(&dom, "pixels", "data-other").split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(distinct.len(), 2);
    for (d, n) in distinct.iter().zip(&drawn) {
        assert!(*d >= 20 && *n >= 50_000, "a blank picture: {d} colours, {n} pixels drawn");
    }
    // The closed-loop pane (the second) shows the step and its situation
    // (the panes come before the page's template of a pane).
    let panes = &dom[..dom.find("<template").expect("the pane template")];
    let situations = divs(panes, "situation");
    assert_eq!(situations.len(), 2, "{situations:?}");
    assert!(situations[1].contains("V_E/E34^S"), "{situations:?}");
    assert_eq!(situations[1], steps[k]["situation"].as_str().unwrap());
    let stepno = divs(panes, "stepno");
    assert!(stepno[1].starts_with(&format!("step {k} of {}", steps.len())), "{stepno:?}");
    // The picture as a file.
    let shot = dir.join("report.png");
    chromium(&url, &format!("--screenshot={}", shot.display()));
    let png = std::fs::read(&shot).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 20_000, "{} bytes", png.len());
}

#[test]
fn exec_trace_has_a_header_every_step_and_an_end() {
    let dir = temp("report", "exec-trace");
    let t = dir.join("t.jsonl");
    let o = dlonet(
        &[
            "exec",
            "scenes/paper_block",
            "scenes/paper_block/program_b.json",
            "--seed",
            SEED,
            "--level",
            "1",
            "--trace",
            s(&t),
            "--json",
        ],
        None,
    );
    ok(&o);
    let report: Value = serde_json::from_slice(&o.stdout).unwrap();
    let text = std::fs::read_to_string(&t).unwrap();
    let lines: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let header = &lines[0]["header"];
    assert_eq!(header["scene"], "paper_block");
    assert_eq!(header["strategy"], "open_loop");
    assert_eq!(header["seed"], 5);
    let steps = &lines[1..lines.len() - 1];
    assert_eq!(steps.len(), report["steps"].as_array().unwrap().len());
    for (i, st) in steps.iter().enumerate() {
        assert_eq!(st["step"], i);
        assert!(st["true_situation"].as_str().unwrap().contains('∧'), "{st}");
        assert!(st["cable_nodes"].as_array().unwrap().len() > 10);
    }
    assert_eq!(lines.last().unwrap()["end"]["success"], report["success"]);
}

#[test]
fn a_trace_of_another_scene_is_refused_with_exit_2() {
    let dir = temp("report", "other-scene");
    let (_, cl) = traces(&dir);
    let other = dir.join("u.jsonl");
    ok(&dlonet(&["run", "scenes/u_channel", "nets/u_channel-insert.net.json", "--trace", s(&other)], None));
    let o = dlonet(&["report", s(&cl), s(&other), "-o", s(&dir.join("r.html"))], None);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(&format!("{}:1: a trace of scene u_channel", other.display())), "{e}");
    assert!(e.contains("not of scene paper_block"), "{e}");
    assert!(!dir.join("r.html").exists());
    // And a trace against another scene given on the command line.
    let o =
        dlonet(&["report", s(&cl), "--scene", "scenes/unguided_hole", "-o", s(&dir.join("r.html"))], None);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not of scene unguided_hole"), "{}", stderr(&o));
}

#[test]
fn truncated_traces_and_other_files_are_refused_with_exit_2() {
    let dir = temp("report", "truncated");
    let (_, cl) = traces(&dir);
    let text = std::fs::read_to_string(&cl).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let report = |file: &Path| dlonet(&["report", s(file), "-o", s(&dir.join("r.html"))], None);
    // Cut in the middle of the third line.
    let cut = dir.join("cut.jsonl");
    std::fs::write(&cut, format!("{}\n{}\n{}", lines[0], lines[1], &lines[2][..lines[2].len() / 2])).unwrap();
    let o = report(&cut);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{}:3: the trace is cut short", cut.display())), "{}", stderr(&o));
    // Whole lines, but no end line.
    let short = dir.join("short.jsonl");
    std::fs::write(&short, lines[..4].join("\n") + "\n").unwrap();
    let o = report(&short);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{}:4: the trace is cut short", short.display())), "{}", stderr(&o));
    // Not JSON.
    let junk = dir.join("junk.jsonl");
    std::fs::write(&junk, "time,x,y\n0,1,2\n").unwrap();
    let o = report(&junk);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{}:1: not JSON", junk.display())), "{}", stderr(&o));
    // A net is JSON but no trace.
    let o = report(Path::new("nets/paper_block-B.net.json"));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o)
            .contains("nets/paper_block-B.net.json:1: expected header.format \"dlonet-trace-1\" (a trace)"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("r.html").exists());
}

#[test]
fn demo_quick_prints_the_table_and_where_the_report_is() {
    let dir = temp("report", "demo");
    let clock = std::time::Instant::now();
    let o = dlonet(&["demo", "--quick", "-o", s(&dir)], None);
    ok(&o);
    assert!(clock.elapsed().as_secs() < 60, "{:?}", clock.elapsed());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("open loop") && out.contains("closed loop"), "{out}");
    let report = dir.join("report.html");
    assert!(out.contains(&format!("report: {}", report.display())), "{out}");
    // A row per world, the totals counting the rows' successes.
    let rows: Vec<&str> =
        out.lines().filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit())).collect();
    assert_eq!(rows.len(), 8, "{out}");
    let total = out.lines().find(|l| l.trim_start().starts_with("total")).unwrap();
    // The closed-loop column starts after the seed (5), the open loop (44)
    // and their spaces.
    let cl_successes = rows.iter().filter(|r| r.get(54..).unwrap_or("").starts_with("success")).count();
    assert!(total.trim_end().ends_with(&format!("{cl_successes}/8 succeed")), "{total} / {rows:?}");
    let html = std::fs::read_to_string(&report).unwrap();
    assert_eq!(page_data(&html)["runs"].as_array().unwrap().len(), 16);
    assert!(html.len() < 3_000_000, "{}", html.len());
    // The traces beside it make the same report again.
    let again = dir.join("again.html");
    let t = dir.join("traces").join("B-closed_loop-seed0.jsonl");
    ok(&dlonet(&["report", s(&t), "-o", s(&again)], None));
}

#[test]
fn sweep_report_holds_the_plot_the_table_and_a_run_of_each_failure_cause() {
    let dir = temp("report", "sweep");
    let page = dir.join("sweep.html");
    let out = dir.join("out");
    let o = dlonet(
        &[
            "sweep",
            "scenes/paper_block",
            "--task",
            "B",
            "--strategies",
            "open-loop",
            "--levels",
            "1,2",
            "--trials",
            "4",
            "-o",
            s(&out),
            "--report",
            s(&page),
        ],
        None,
    );
    ok(&o);
    let sweep: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    // The (level, cause) pairs of the failed trials, each with its first trial's seed.
    let mut first: std::collections::BTreeMap<(String, String), (u64, u64)> = Default::default();
    for r in sweep["records"].as_array().unwrap() {
        if let Some(cause) = r["failure"].as_str() {
            let key = (r["level"].to_string(), cause.to_string());
            let e = first.entry(key).or_insert((r["trial"].as_u64().unwrap(), r["seed"].as_u64().unwrap()));
            if r["trial"].as_u64().unwrap() < e.0 {
                *e = (r["trial"].as_u64().unwrap(), r["seed"].as_u64().unwrap());
            }
        }
    }
    assert!(!first.is_empty(), "no failures to show: {sweep}");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("<svg") && html.contains("| open-loop |"), "plot and table");
    let runs = page_data(&html)["runs"].as_array().unwrap().clone();
    assert_eq!(runs.len(), first.len());
    for (run, ((_, cause), (_, seed))) in runs.iter().zip(&first) {
        assert!(run["title"].as_str().unwrap().ends_with(&format!("seed {seed}")), "{}", run["title"]);
        assert_eq!(run["success"], false);
        // The rerun fails as the sweep's trial did (the cause in words).
        let words = cause.replace('_', " ");
        assert!(run["failure"].as_str().unwrap().starts_with(&words), "{} / {cause}", run["failure"]);
        assert_eq!(html.matches("<button data-run=").count(), first.len());
    }
}
