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

/// A folder of this test's own (`group` and `test` name it), in this
/// process's folder under `dlonet-tests` in the system's temporary folder.
/// The first call removes the folders of test processes that are gone
/// (where `/proc` tells), so runs do not pile up files there; a failed
/// run's files stay until the next.
pub fn temp(group: &str, test: &str) -> PathBuf {
    static SWEPT: OnceLock<()> = OnceLock::new();
    let tests = std::env::temp_dir().join("dlonet-tests");
    SWEPT.get_or_init(|| sweep_gone(&tests));
    let dir = tests.join(std::process::id().to_string()).join(format!("{group}-{test}"));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Removes the folders under `tests` named after processes that no longer
/// run (Linux's `/proc`; elsewhere nothing is removed).
fn sweep_gone(tests: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(tests) else { return };
    for e in entries.flatten() {
        let name = e.file_name();
        let gone = name
            .to_str()
            .and_then(|n| n.parse::<u32>().ok())
            .is_some_and(|pid| pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists());
        if gone {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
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
