//! Writes a demonstration of paper_block's sub-task A or B, a member of the
//! seeded family `dlonet::pbd::family` (see there for how a person at a
//! haptic device is modelled):
//!
//! ```text
//! cargo run --release --example make_demo -- SCENE TASK SEED OUT.csv [--shipped]
//! ```
//!
//! `--shipped` draws with the style the shipped demonstrations were drawn
//! with (50 Hz, the shipped speed and noise, no pauses or drift, for B the
//! dip onto F1); with this simulator the shipped files are
//!
//! ```text
//! cargo run --release --example make_demo -- scenes/paper_block/scene.toml A 1 scenes/paper_block/demo_a.csv --shipped
//! cargo run --release --example make_demo -- scenes/paper_block/scene.toml B 9 scenes/paper_block/demo_b.csv --shipped
//! ```

use std::path::Path;

use dlonet::pbd::family::{demo_with_style, DemoStyle};
use dlonet::scene::Scene;

fn fail(msg: String) -> ! {
    eprintln!("make_demo: {msg}");
    std::process::exit(2)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (shipped, args): (Vec<&String>, Vec<&String>) = args.iter().partition(|a| *a == "--shipped");
    let [scene_path, task, seed, out] = args.as_slice() else {
        fail("usage: make_demo SCENE TASK SEED OUT.csv [--shipped]".into());
    };
    let seed: u64 = seed.parse().unwrap_or_else(|_| fail(format!("seed `{seed}` is not an integer")));
    let scene = Scene::load(Path::new(scene_path)).unwrap_or_else(|e| fail(e.to_string()));
    let style = if shipped.is_empty() { DemoStyle::draw(task, seed) } else { DemoStyle::shipped(task) };
    let member = demo_with_style(scene, task, seed, &style).unwrap_or_else(|e| fail(e.to_string()));
    let demo = &member.demo;
    std::fs::write(out, demo.to_csv()).unwrap_or_else(|e| fail(format!("{out}: {e}")));
    eprintln!(
        "{out}: {} samples, {:.1} s, {:.0} Hz, speed x {:.2}, touch {:?}",
        demo.samples.len(),
        demo.samples.last().map_or(0.0, |s| s.t),
        style.rate_hz,
        style.speed_factor,
        member.touch_window
    );
}
