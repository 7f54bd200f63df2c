//! Where the workspace's binaries are, for tests and benchmarks that run them as processes.

use std::path::{Path, PathBuf};

/// The binary `name` that the same cargo build put beside the running test or benchmark
/// (`target/<profile>/deps/<test>-<hash>` -> `target/<profile>/<name>`), or the path in the
/// environment variable `env` when it is set. The error says how to build it.
pub fn sibling_binary(name: &str, env: &str) -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os(env) {
        return Ok(PathBuf::from(p));
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let path = exe
        .parent()
        .and_then(Path::parent)
        .map(|dir| dir.join(name))
        .ok_or_else(|| format!("{} has no parent folder", exe.display()))?;
    if path.is_file() {
        Ok(path)
    } else {
        Err(format!(
            "{} is missing: build it first (cargo build --workspace) or set {env}",
            path.display()
        ))
    }
}
