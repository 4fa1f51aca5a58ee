//! The Slurm job-array script against a real Slurm on this machine
//! (issue 13): `scripts/slurm-test.sh` installs Slurm and munge when
//! missing, starts the daemons, runs a 4-task array and its merge, and
//! compares the merge byte for byte with the sweep run in one process.
//! Needs root and takes about a minute: `cargo test --release --test slurm
//! -- --ignored --nocapture`.

use std::process::Command;

#[test]
#[ignore = "needs root; installs and starts Slurm (about a minute)"]
fn a_slurm_array_and_its_merge_give_the_single_run_byte_for_byte() {
    let root = env!("CARGO_MANIFEST_DIR");
    let o = Command::new("bash")
        .arg(format!("{root}/scripts/slurm-test.sh"))
        .env("DLONET", env!("CARGO_BIN_EXE_dlonet"))
        .current_dir(root)
        .output()
        .expect("bash runs");
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    println!("{out}");
    assert!(o.status.success(), "slurm-test.sh failed:\n{out}\n{err}");
    assert!(out.contains("slurm-test: ok: merged result of 4 array tasks byte-identical"), "{out}");
}
