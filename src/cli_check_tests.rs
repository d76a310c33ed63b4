//! `onsager check` end to end: a built-in model passes with exit status 0 and a
//! JSON report with `pass: true`; a kernel perturbed through the hidden
//! fault-injection hook fails with a non-zero exit and a report naming the
//! kernel; bad arguments are refused with a message.

use std::process::{Command, Output};

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

#[test]
fn a_builtin_model_passes_and_reports_json() {
    let o = onsager(&["check", "wbm", "--states", "40", "--seed", "3", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON value");
    assert_eq!(v["pass"], serde_json::Value::Bool(true));
    assert_eq!(v["model"], "Wbm");
    assert_eq!(v["states"], 40);
    let slopes = v["taylor"]["slopes"].as_array().expect("slopes");
    let last = slopes.last().and_then(|s| s.as_f64()).expect("a slope");
    assert!((last - 2.0).abs() <= 0.1, "{last}");
}

#[test]
fn a_perturbed_kernel_fails_with_a_report_naming_it() {
    let o = onsager(&[
        "check",
        "dissolutive-wetting",
        "--states",
        "40",
        "--inject-fault",
        "local_potential:0:1e-6",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!o.status.success(), "{out}");
    assert!(out.contains("CHECK FAILED"), "{out}");
    let line = out
        .lines()
        .find(|l| l.contains("local_potential = reference twin"))
        .expect("the twin comparison of local_potential");
    assert!(line.contains("FAIL"), "{out}");
}

#[test]
fn bad_arguments_are_refused() {
    for args in [
        &["check", "no-such-model"][..],
        &["check", "wbm", "--states", "0"],
        &["check", "wbm", "--inject-fault", "nonsense"],
        &["check", "wbm", "--inject-fault", "no_kernel:0:1"],
    ] {
        let o = onsager(args);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).starts_with("error: "),
            "{args:?}"
        );
        assert!(o.stdout.is_empty(), "{args:?}");
    }
}
