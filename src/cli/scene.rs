//! `dlonet scene SCENE [--json] [--svg FILE]`: validates a scene and lists
//! its faces, edges and vertices.

use std::path::PathBuf;

use serde_json::{json, Value};

use super::CliError;
use crate::scene::{FeatureRef, Scene};

/// Arguments of `dlonet scene`.
#[derive(Debug, clap::Args)]
pub struct SceneArgs {
    /// The scene file (TOML), or a folder holding its scene.toml.
    pub scene: PathBuf,
    /// Print JSON on stdout instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Also draw the scene (oblique, top and front views, labelled) into this SVG file.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
}

fn round(x: f64) -> f64 {
    // Print without float noise such as 0.050000000000000003 (1e-12 m grid).
    let r = (x * 1e12).round() / 1e12;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn v3(v: &[f64]) -> Value {
    json!([round(v[0]), round(v[1]), round(v[2])])
}

/// Stability parameters for listing a scene: the cable gripped at the first
/// task's grip distance (the paper's 6 cm when the scene has no task).
pub fn stability_params(s: &Scene) -> crate::contact::StabilityParams {
    let free_length = s.tasks().first().map_or(0.06, |t| t.grip.distance);
    crate::contact::StabilityParams::nominal(s.cable(), free_length)
}

/// The scene's features as the JSON document of DESIGN §12.
pub fn scene_json(s: &Scene) -> Value {
    let params = stability_params(s);
    let class = |f: FeatureRef| crate::contact::feature_stability(s, f, &params).letter().to_string();
    let faces: Vec<Value> = s
        .faces()
        .iter()
        .map(|f| {
            json!({
                "name": f.name,
                "normal": v3(f.normal.as_slice()),
                "area": round(f.area),
                "edges": f.edges.iter().map(|&e| s.edges()[e].name.clone()).collect::<Vec<_>>(),
                "vertices": f.vertices.iter().map(|&v| s.vertices()[v].name.clone()).collect::<Vec<_>>(),
            })
        })
        .collect();
    let edges: Vec<Value> = s
        .edges()
        .iter()
        .enumerate()
        .map(|(i, e)| {
            json!({
                "name": e.name,
                "faces": [s.faces()[e.faces[0]].name.clone(), s.faces()[e.faces[1]].name.clone()],
                "free_angle_deg": round(e.free_angle_deg),
                "convex": e.convex,
                "stability": class(FeatureRef::Edge(i)),
                "length": round(e.length),
                "ends": [v3(e.ends[0].coords.as_slice()), v3(e.ends[1].coords.as_slice())],
                "vertices": e.vertices.iter().map(|v| v.map(|v| s.vertices()[v].name.clone())).collect::<Vec<_>>(),
            })
        })
        .collect();
    let vertices: Vec<Value> = s
        .vertices()
        .iter()
        .enumerate()
        .map(|(i, v)| {
            json!({
                "name": v.name,
                "position": v3(v.position.coords.as_slice()),
                "stability": class(FeatureRef::Vertex(i)),
                "faces": v.faces.iter().map(|&f| s.faces()[f].name.clone()).collect::<Vec<_>>(),
                "edges": v.edges.iter().map(|&e| s.edges()[e].name.clone()).collect::<Vec<_>>(),
            })
        })
        .collect();
    let holes: Vec<Value> = s
        .holes()
        .iter()
        .map(|h| {
            json!({
                "name": h.name,
                "face": s.faces()[h.face].name,
                "center": v3(h.center.coords.as_slice()),
                "axis": v3(h.axis.as_slice()),
                "size": [round(h.size[0]), round(h.size[1])],
                "depth": round(h.depth),
            })
        })
        .collect();
    let tasks: Vec<Value> = s.tasks().iter().map(|t| json!({ "name": t.name })).collect();
    json!({
        "scene": s.name(),
        "file": s.file(),
        "solids": s.solids().len(),
        "critical_free_angle_deg": round(crate::contact::critical_free_angle_deg(&params)),
        "faces": faces,
        "edges": edges,
        "vertices": vertices,
        "holes": holes,
        "tasks": tasks,
    })
}

/// The scene's features as tables for people.
pub fn scene_text(s: &Scene) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(o, "scene {} ({}): {} solids", s.name(), s.file(), s.solids().len());
    let _ = writeln!(o, "\nfaces ({})", s.faces().len());
    let _ = writeln!(o, "  {:<6} {:>28}  {:>12}", "name", "normal", "area m^2");
    for f in s.faces() {
        let n = f.normal;
        let _ = writeln!(o, "  {:<6} ({:>7.4}, {:>7.4}, {:>7.4})  {:>12.6}", f.name, n.x, n.y, n.z, f.area);
    }
    let _ = writeln!(o, "\nedges ({})", s.edges().len());
    let _ =
        writeln!(o, "  {:<8} {:<10} {:>10}  {:<8} {:>9}", "name", "faces", "free deg", "kind", "length m");
    for e in s.edges() {
        let faces = format!("{}-{}", s.faces()[e.faces[0]].name, s.faces()[e.faces[1]].name);
        let kind = if e.convex { "convex" } else { "concave" };
        let _ = writeln!(
            o,
            "  {:<8} {:<10} {:>10.3}  {:<8} {:>9.5}",
            e.name, faces, e.free_angle_deg, kind, e.length
        );
    }
    let _ = writeln!(o, "\nvertices ({})", s.vertices().len());
    for v in s.vertices() {
        let p = v.position;
        let _ = writeln!(o, "  {:<10} ({:>8.4}, {:>8.4}, {:>8.4})", v.name, p.x + 0.0, p.y + 0.0, p.z + 0.0);
    }
    if !s.holes().is_empty() {
        let _ = writeln!(o, "\nholes");
        for h in s.holes() {
            let _ = writeln!(
                o,
                "  {:<4} in {:<4} {} x {} m, {} m deep",
                h.name,
                s.faces()[h.face].name,
                h.size[0],
                h.size[1],
                h.depth
            );
        }
    }
    if !s.tasks().is_empty() {
        let _ = writeln!(
            o,
            "\ntasks: {}",
            s.tasks().iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", ")
        );
    }
    o
}

/// Runs `dlonet scene`.
pub fn run(args: SceneArgs) -> Result<(), CliError> {
    let scene = Scene::load(&args.scene)?;
    if let Some(path) = &args.svg {
        let svg = crate::render::scene_svg(&scene);
        crate::io::write_atomic(path, svg.as_bytes())
            .map_err(|source| CliError::Write { path: path.display().to_string(), source })?;
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&scene_json(&scene)).unwrap_or_default());
    } else {
        out!("{}", scene_text(&scene));
    }
    Ok(())
}
