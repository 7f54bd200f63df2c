//! Generates the bridge's LCM message types from `lcm/*.lcm` and `lcm/external/*.lcm` into
//! `$OUT_DIR/lcm_types.rs`, which `src/msgs/types.rs` includes (see `build/lcm_types/`).

#[path = "build/lcm_types/mod.rs"]
mod lcm_types;

use std::path::{Path, PathBuf};

fn lcm_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "lcm") {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=lcm");
    println!("cargo:rerun-if-changed=lcm/external");
    println!("cargo:rerun-if-changed=build");
    let mut structs = Vec::new();
    for dir in ["lcm", "lcm/external"] {
        for path in lcm_files(Path::new(dir))? {
            let text = std::fs::read_to_string(&path)?;
            let name = format!("bridge/{}", path.display());
            structs.extend(lcm_types::parse(&name, &text)?);
        }
    }
    let code = lcm_types::generate(&structs)?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?).join("lcm_types.rs");
    std::fs::write(out, code)?;
    Ok(())
}
