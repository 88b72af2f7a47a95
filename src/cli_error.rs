//! The command-line parse errors of the two binaries (`flexovesicle`,
//! `flexovesicle-validate`) as one line on stderr, as the README promises.

/// A command-line parse error as one line (`error: ...`, with the allowed values, the
/// missing options and a suggested option where clap has them; usage and tips dropped).
pub fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let mut msg = lines
        .next()
        .unwrap_or("error: bad command line")
        .to_string();
    for l in lines {
        if l.starts_with('[') || l.starts_with("--") || l.starts_with('<') {
            msg.push(' ');
            msg.push_str(l);
        } else if let Some(tip) = l.strip_prefix("tip: ").filter(|t| t.contains("similar")) {
            msg.push_str(&format!(" ({tip})"));
        }
    }
    msg
}

/// What a binary does with a parse error `e`: `--help` and `--version` print in full and
/// exit 0; any other error is one line on stderr ([`one_line`]) and exit 2.
pub fn exit_for(e: &clap::Error) -> std::process::ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = e.print();
            std::process::ExitCode::SUCCESS
        }
        _ => {
            eprintln!("{}", one_line(e));
            std::process::ExitCode::from(2)
        }
    }
}
