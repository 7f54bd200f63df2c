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
