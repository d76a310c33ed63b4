//! What the command-line test binaries share: interrupting a run of the built binary
//! with SIGINT once it is under way (its series has a given number of lines), as a
//! user's Ctrl-C would.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Start the binary with `args`, send it SIGINT once `csv` has at least `lines`
/// lines (failing the test after `timeout` with `what never started`), and return
/// its output.
pub fn interrupt_once_under_way(
    args: &[&str],
    csv: &Path,
    lines: usize,
    timeout: Duration,
    what: &str,
) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while std::fs::read_to_string(csv).map_or(0, |t| t.lines().count()) < lines {
        assert!(start.elapsed() < timeout, "{what} never started");
        std::thread::sleep(Duration::from_millis(2));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    child.wait_with_output().unwrap()
}
