//! The shipped example configuration lists every key with its built-in default.
#![allow(clippy::unwrap_used)]

use semgeonav_core::Config;

#[test]
fn example_config_equals_the_defaults() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/planner.toml"
    ))
    .unwrap();
    assert_eq!(Config::from_toml_str(&text).unwrap(), Config::default());
    // Every key is present: the file is exactly what the defaults serialize to.
    assert_eq!(
        toml::from_str::<toml::Table>(&text).unwrap(),
        toml::from_str::<toml::Table>(&Config::default().to_toml_string().unwrap()).unwrap()
    );
}
