//! What the tool's integration tests share: the board's address and the
//! `erl-drive` binary run against it.

use std::path::PathBuf;
use std::process::Command;

use host_sim::virtual_board::tcp;

/// The `--port` of a running virtual board.
pub fn target(b: &tcp::Running) -> String {
    format!("tcp:{}", b.addr)
}

/// Runs `erl-drive --port <board> --timeout 10 <args>`: (success, stdout,
/// stderr).
pub fn tool(b: &tcp::Running, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_erl-drive"))
        .arg("--port")
        .arg(target(b))
        .arg("--timeout")
        .arg("10")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A fresh folder for a test's files.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("drive-tool-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
