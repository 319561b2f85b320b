//! Every command and flag explains itself: a help line for each argument
//! (its syntax and unit where it takes a value), and the completions and
//! manual pages are generated from the same definition.

use cavsim::cli::app::Cli;
use clap::CommandFactory;

fn walk(cmd: &clap::Command, path: &str, missing: &mut Vec<String>) {
    if cmd.get_about().is_none() && path != "cavsim" {
        missing.push(format!("{path}: the command has no description"));
    }
    for a in cmd.get_arguments() {
        let id = a.get_id().as_str();
        if id == "help" || id == "version" {
            continue;
        }
        let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
        if help.trim().is_empty() {
            missing.push(format!("{path} --{id}: no help line"));
        }
    }
    for sub in cmd.get_subcommands() {
        if sub.get_name() != "help" {
            walk(sub, &format!("{path} {}", sub.get_name()), missing);
        }
    }
}

#[test]
fn every_argument_has_a_help_line() {
    let mut cmd = Cli::command();
    cmd.build();
    let mut missing = Vec::new();
    walk(&cmd, "cavsim", &mut missing);
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn completions_and_manual_pages_cover_every_command() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(["completions", "bash"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let bash = String::from_utf8(out.stdout).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(["man", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut cmd = Cli::command();
    cmd.build();
    for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
        let name = sub.get_name();
        assert!(
            bash.contains(&format!("cavsim__subcmd__{name})")),
            "completion of {name}"
        );
        let page = dir.path().join(format!("cavsim-{name}.1"));
        let text = std::fs::read_to_string(&page).unwrap();
        assert!(text.contains(".TH"), "{}", page.display());
        for a in sub.get_arguments().filter_map(|a| a.get_long()) {
            // roff spells a hyphen `\-`
            let roff = a.replace('-', "\\-");
            assert!(text.contains(&roff), "{} lacks --{a}", page.display());
        }
    }
}
