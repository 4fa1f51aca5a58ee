//! Running the `dlonet` binary from a test: its command, a folder of the
//! test's own, and a small net of paper_block task A built once per test
//! binary.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The crate's root (scenes, nets).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `dlonet ARGS` in the crate's root, on `threads` rayon threads if given.
pub fn dlonet(args: &[&str], threads: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dlonet"));
    c.args(args).current_dir(root());
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    c.output().expect("dlonet runs")
}

/// A folder of this test's own (`group` and `test` name it).
pub fn temp(group: &str, test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dlonet-{group}-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The command succeeded (else its stderr is the message).
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A net of paper_block task A with `samples` particles, built once for
/// the test binary into `group`'s folder.
pub fn net_a(group: &str, samples: &str) -> &'static Path {
    static NET: OnceLock<PathBuf> = OnceLock::new();
    NET.get_or_init(|| {
        let p = temp(group, "net").join("a.net.json");
        let o = dlonet(
            &[
                "net",
                "build",
                "scenes/paper_block",
                "--task",
                "A",
                "--samples",
                samples,
                "-o",
                s(&p),
                "--json",
            ],
            None,
        );
        ok(&o);
        p
    })
}
