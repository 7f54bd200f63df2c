//! Prints the built-in default configuration as TOML (the source of `examples/planner.toml`).

fn main() -> Result<(), semgeonav_core::Error> {
    print!("{}", semgeonav_core::Config::default().to_toml_string()?);
    Ok(())
}
