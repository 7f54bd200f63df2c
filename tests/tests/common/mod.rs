//! Helpers shared by the binary's integration tests.
#![allow(clippy::unwrap_used, dead_code)]

use std::process::Command;

/// Runs `semgeonav-hil` with `args`: (exit code, stdout, stderr).
pub fn hil(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The `semgeonav-bridge` binary (`SEMGEONAV_BRIDGE`, else the workspace build's).
pub fn bridge_binary() -> std::path::PathBuf {
    semgeonav_hil::bins::sibling_binary("semgeonav-bridge", "SEMGEONAV_BRIDGE").unwrap()
}

/// A fresh scratch folder `$TMP/semgeonav-NAME-PID` (emptied if it was there).
pub fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("semgeonav-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The Python with the test requirements: `SEMGEONAV_PYTHON`, else the set-up's venv.
pub fn python_interpreter() -> std::path::PathBuf {
    std::env::var_os("SEMGEONAV_PYTHON").map_or_else(
        || {
            std::path::PathBuf::from(std::env::var_os("HOME").unwrap())
                .join(".cache/semgeonav/venv/bin/python")
        },
        std::path::PathBuf::from,
    )
}
