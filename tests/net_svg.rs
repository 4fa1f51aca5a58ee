//! `dlonet net show NET --svg FILE`: the drawing of a small net (paper_block
//! task A, 4 particles) is well-formed XML (roxmltree) with one node element
//! per net node, the start and goal marks where the net file has them, the
//! highlighted links exactly the most reliable path's (as `net show --json`
//! prints it and as the library finds it), layers that the path and the
//! other arrows respect, and bad output paths refused with exit 2.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn dlonet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dlonet")).args(args).current_dir(root()).output().expect("dlonet runs")
}

/// A folder of this test's own (`test` names it: tests run in parallel and
/// each removes its folder).
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dlonet-net-svg-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn path(p: &Path) -> &str {
    p.to_str().expect("path")
}

/// Builds paper_block's task A with 4 particles into `net`.
fn build_a(net: &Path) {
    let o = dlonet(&[
        "net",
        "build",
        "scenes/paper_block",
        "--task",
        "A",
        "--samples",
        "4",
        "-o",
        path(net),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn show(net: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["net", "show", path(net), "--scene", "scenes/paper_block"];
    args.extend_from_slice(extra);
    dlonet(&args)
}

fn num(n: &roxmltree::Node, k: &str) -> usize {
    n.attribute(k)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("<{}> without numeric {k}", n.tag_name().name()))
}

fn classes<'a>(n: &roxmltree::Node<'a, '_>) -> Vec<&'a str> {
    n.attribute("class").map_or(Vec::new(), |c| c.split_whitespace().collect())
}

#[test]
fn the_drawing_marks_nodes_path_and_layers_as_the_net_says() {
    let dir = temp_dir("marks");
    let (net, svg) = (dir.join("a.net.json"), dir.join("a.svg"));
    build_a(&net);
    let o = show(&net, &["--json", "--svg", path(&svg)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).expect("json");
    let file: Value = serde_json::from_slice(&std::fs::read(&net).expect("net")).expect("net json");
    let nodes = file["nodes"].as_array().expect("nodes");
    let links = file["links"].as_array().expect("links");
    let start = file["start"].as_u64().expect("start") as usize;

    let text = std::fs::read_to_string(&svg).expect("svg");
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("not well-formed XML: {e}"));
    let svg_el = doc.root_element();
    assert_eq!(svg_el.tag_name().name(), "svg");
    assert_eq!(svg_el.tag_name().namespace(), Some("http://www.w3.org/2000/svg"));
    assert!(doc.descendants().any(|n| n.attribute("id") == Some("legend")), "no legend");

    // One node element per node; the start and goal marks per the file.
    let groups: Vec<_> =
        doc.descendants().filter(|n| n.tag_name().name() == "g" && classes(n).contains(&"node")).collect();
    assert_eq!(groups.len(), nodes.len());
    let mut layer = BTreeMap::new();
    for g in &groups {
        let i = num(g, "data-node");
        assert!(layer.insert(i, num(g, "data-layer")).is_none(), "node {i} twice");
        let c = classes(g);
        assert_eq!(c.contains(&"start"), i == start, "start mark on node {i}");
        assert_eq!(c.contains(&"goal"), nodes[i]["goal"] == true, "goal mark on node {i}");
        assert!(!c.contains(&"unreachable"), "a built net's node {i} is reached");
        let label: String = g.descendants().filter_map(|t| t.text()).collect::<Vec<_>>().join(" ");
        let situation = nodes[i]["situation"].as_str().expect("situation");
        let first_term = situation.split(" ∧ ").next().expect("term");
        assert!(label.contains(first_term), "node {i}'s label {label:?} lacks {first_term:?}");
    }
    assert_eq!(layer.keys().copied().collect::<Vec<_>>(), (0..nodes.len()).collect::<Vec<_>>());
    assert_eq!(layer[&start], 0);

    // Arrows: (kind, link, source, target).
    let arrows: Vec<(&str, usize, usize, usize)> = doc
        .descendants()
        .filter(|n| {
            n.tag_name().name() == "g" && classes(n).contains(&"link") && n.has_attribute("data-link")
        })
        .map(|g| {
            let kind = classes(&g).into_iter().find(|c| *c != "link").expect("kind");
            (kind, num(&g, "data-link"), num(&g, "data-source"), num(&g, "data-target"))
        })
        .collect();
    for &(kind, l, s, t) in &arrows {
        assert_eq!(links[l]["source"].as_u64(), Some(s as u64), "arrow of link {l}");
        let reached = links[l]["outcomes"]
            .as_array()
            .expect("outcomes")
            .iter()
            .any(|o| o["target"].as_u64() == Some(t as u64) && o["count"].as_u64() > Some(0));
        assert!(reached, "{kind} arrow of link {l} to {t}, which it never reached");
        if kind == "explore" {
            assert!(layer[&s] < layer[&t], "explore arrow {s} -> {t} does not go right");
        }
    }
    // A chain of arrows from the start reaches every node: each other node
    // is entered from a column left of it.
    for v in (0..nodes.len()).filter(|&v| v != start) {
        assert!(
            arrows.iter().any(|&(_, _, s, t)| t == v && layer[&s] < layer[&v]),
            "node {v} is entered from no column left of it"
        );
    }

    // The highlighted links: the best path's, in order from the start.
    let best: Vec<(usize, usize, usize)> =
        arrows.iter().filter(|a| a.0 == "best").map(|&(_, l, s, t)| (l, s, t)).collect();
    let printed = summary["best_path"].as_array().cloned().unwrap_or_default();
    assert_eq!(summary["goal_reachable"], !printed.is_empty());
    assert_eq!(best.len(), printed.len(), "highlighted {best:?}");
    let mut at = start;
    for (k, step) in printed.iter().enumerate() {
        let &(l, _, t) = best.iter().find(|b| b.1 == at).unwrap_or_else(|| panic!("no best arrow from {at}"));
        assert_eq!(nodes[t]["situation"], step["situation"], "path step {k}");
        assert_eq!(links[l]["step"]["direction_words"], step["motion"], "path step {k}");
        assert_eq!(links[l]["trials"], step["trials"], "path step {k}");
        // The path goes right: from layer L to a layer > L.
        assert!(layer[&t] > layer[&at], "path step {k}: layer {} to {}", layer[&at], layer[&t]);
        at = t;
    }
    if !printed.is_empty() {
        assert_eq!(nodes[at]["goal"], true, "the highlighted path ends off the goal");
    }
    let loaded = dlonet::net::load(&net, None).expect("load");
    let lib = dlonet::net::path::best_path(&loaded);
    let expected: BTreeSet<(usize, usize, usize)> = lib.map_or(BTreeSet::new(), |b| {
        b.links.iter().zip(b.nodes.windows(2)).map(|(&l, w)| (l, w[0], w[1])).collect()
    });
    assert_eq!(best.iter().copied().collect::<BTreeSet<_>>(), expected);

    // Written atomically: nothing else is left in the folder.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().into_string().expect("name"))
        .collect();
    names.sort();
    assert_eq!(names, vec!["a.net.json", "a.svg"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_svg_path_that_cannot_be_written_exits_2_naming_it() {
    let dir = temp_dir("bad");
    let net = dir.join("a.net.json");
    build_a(&net);
    let missing = dir.join("no-such-folder").join("a.svg");
    for bad in [missing.as_path(), dir.as_path()] {
        let o = show(&net, &["--svg", path(bad)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", bad.display());
        assert!(err.contains(path(bad)) && err.contains("cannot write"), "{err}");
    }
    let names: Vec<_> =
        std::fs::read_dir(&dir).expect("dir").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(names.len(), 1, "left behind: {names:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
