//! The scene drawing: well-formed XML (checked by an independent parser,
//! roxmltree), every face, edge and vertex named on it, the paper's names
//! labelled in the oblique view, no two labels of a view overlapping, and
//! the legend wrapped to the page.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use dlonet::scene::Scene;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(rel: &str) -> Scene {
    Scene::load(&root().join(rel)).unwrap_or_else(|e| panic!("{e}"))
}

/// All feature names of a scene.
fn names(s: &Scene) -> Vec<String> {
    s.faces()
        .iter()
        .map(|f| f.name.clone())
        .chain(s.edges().iter().map(|e| e.name.clone()))
        .chain(s.vertices().iter().map(|v| v.name.clone()))
        .collect()
}

fn attr(n: &roxmltree::Node, k: &str) -> f64 {
    n.attribute(k)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("<{}> without numeric {k}", n.tag_name().name()))
}

/// What the drawing says: labels per view, legend lines, page width.
struct Drawing {
    /// (view id, label text, label box [x0, y0, x1, y1]).
    labels: Vec<(String, String, [f64; 4])>,
    legend: Vec<String>,
    width: f64,
}

fn read(svg: &str) -> Drawing {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not well-formed XML: {e}"));
    let svg_el = doc.root_element();
    assert_eq!(svg_el.tag_name().name(), "svg");
    assert_eq!(svg_el.tag_name().namespace(), Some("http://www.w3.org/2000/svg"));
    let width = attr(&svg_el, "width");
    let mut labels = Vec::new();
    for view in doc.descendants().filter(|n| n.attribute("class") == Some("view")) {
        let id = view.attribute("id").unwrap_or_default().trim_start_matches("view-").to_string();
        let group = view
            .children()
            .find(|n| n.attribute("class") == Some("labels"))
            .unwrap_or_else(|| panic!("view {id} has no labels group"));
        // Each label is a background rect followed by its text.
        let els: Vec<_> = group.children().filter(|n| n.is_element()).collect();
        for (k, t) in els.iter().enumerate() {
            if t.tag_name().name() != "text" {
                continue;
            }
            let r = els[k - 1];
            assert_eq!(r.tag_name().name(), "rect");
            let (x, y) = (attr(&r, "x"), attr(&r, "y"));
            let b = [x, y, x + attr(&r, "width"), y + attr(&r, "height")];
            labels.push((id.clone(), t.text().unwrap_or_default().to_string(), b));
        }
    }
    let legend = doc
        .descendants()
        .find(|n| n.attribute("id") == Some("legend"))
        .expect("a legend")
        .children()
        .filter(|n| n.tag_name().name() == "text")
        .map(|n| n.text().unwrap_or_default().to_string())
        .collect();
    Drawing { labels, legend, width }
}

fn check(scene: &Scene, svg: &str, must_label_in_oblique: &[&str]) {
    let d = read(svg);
    // Every name is on the drawing: a label in some view, or an item of the
    // legend's list ("NAME (x, y, z)").
    let labelled: BTreeSet<&str> = d.labels.iter().map(|l| l.1.as_str()).collect();
    let listed: BTreeSet<String> = d
        .legend
        .iter()
        .flat_map(|l| l.split(";  ").map(|it| it.split(" (").next().unwrap_or("").to_string()))
        .collect();
    for n in names(scene) {
        assert!(
            labelled.contains(n.as_str()) || listed.contains(&n),
            "{}: {n} is not on the drawing",
            scene.name()
        );
    }
    // Labels name only real features.
    let all: BTreeSet<String> = names(scene).into_iter().collect();
    for l in &d.labels {
        assert!(all.contains(&l.1), "label {} names no feature", l.1);
    }
    for n in must_label_in_oblique {
        assert!(
            d.labels.iter().any(|l| l.0 == "oblique" && l.1 == *n),
            "{n} not labelled in the oblique view"
        );
    }
    // Labels of one view do not overlap, and stay on the page.
    for (i, a) in d.labels.iter().enumerate() {
        assert!(a.2[0] >= 0.0 && a.2[2] <= d.width, "label {} leaves the page", a.1);
        for b in &d.labels[i + 1..] {
            let overlap = a.2[0] < b.2[2] && b.2[0] < a.2[2] && a.2[1] < b.2[3] && b.2[1] < a.2[3];
            assert!(!(a.0 == b.0 && overlap), "labels {} and {} overlap in view {}", a.1, b.1, a.0);
        }
    }
    // The legend fits the page: at 11 px sans-serif a character is at most
    // about 0.6 em = 6.6 px wide, and the text starts 30 px in.
    for l in &d.legend {
        assert!(30.0 + 6.6 * l.chars().count() as f64 <= d.width - 30.0 + 1e-9, "legend line too long: {l}");
    }
}

/// The paper's names (DESIGN §6): the oblique view shows them all.
const PAPER: [&str; 12] = ["F1", "F2", "F3", "F4", "F5", "F8", "E12", "E23", "E14", "E24", "E34", "V148"];

#[test]
fn paper_block_drawing_names_every_feature() {
    let s = load("scenes/paper_block/scene.toml");
    check(&s, &dlonet::render::scene_svg(&s), &PAPER);
}

#[test]
fn committed_paper_block_svg_names_every_feature() {
    // The README's picture: the committed file itself must pass the checks.
    let s = load("scenes/paper_block/scene.toml");
    let svg = std::fs::read_to_string(root().join("docs/paper_block.svg")).expect("docs/paper_block.svg");
    check(&s, &svg, &PAPER);
}

#[test]
fn cli_writes_the_drawing() {
    let out = std::env::temp_dir().join(format!("dlonet_svg_{}.svg", std::process::id()));
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_dlonet"))
        .args(["scene", "scenes/paper_block/scene.toml", "--svg"])
        .arg(&out)
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .status()
        .expect("run dlonet");
    assert!(status.success());
    let svg = std::fs::read_to_string(&out).expect("the SVG file");
    let _ = std::fs::remove_file(&out);
    check(&load("scenes/paper_block/scene.toml"), &svg, &PAPER);
}
#[test]
fn other_scenes_drawings_name_every_feature() {
    for rel in
        ["scenes/unguided_hole/scene.toml", "scenes/u_channel/scene.toml", "tests/data/cube_with_hole.toml"]
    {
        if !Path::new(&root().join(rel)).exists() {
            panic!("{rel} missing");
        }
        let s = load(rel);
        check(&s, &dlonet::render::scene_svg(&s), &[]);
    }
}
