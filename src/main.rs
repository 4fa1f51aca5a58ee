use clap::Parser;
use std::process::ExitCode;

/// The error and its causes, each cause once: a library error that already
/// says its cause in its message (`file: cannot read: No such file ...`)
/// is not followed by the same cause again.
fn message(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !out.contains(&text) {
            out = format!("{out}: {text}");
        }
    }
    out
}

fn main() -> ExitCode {
    let cli = dlonet::cli::Cli::parse();
    match dlonet::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = e.exit_code();
            eprintln!("error: {}", message(&anyhow::Error::from(e)));
            ExitCode::from(code)
        }
    }
}
