//! `docs/configuration.md` against the shipped files: its key tables hold every key of
//! `bridge/config/default.toml` and of `examples/planner.toml` (under `planner.`), each
//! once and with the file's default, and no key either file lacks.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every leaf of a TOML table as `a.b.key` -> value.
fn flatten(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, toml::Value>) {
    for (key, value) in table {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(inner) => flatten(&path, inner, out),
            leaf => {
                out.insert(path, leaf.clone());
            }
        }
    }
}

fn file_keys(path: &str, prefix: &str) -> BTreeMap<String, toml::Value> {
    let text = std::fs::read_to_string(root().join(path)).unwrap();
    let table: toml::Table = text.parse().unwrap();
    let mut out = BTreeMap::new();
    flatten(prefix, &table, &mut out);
    out
}

/// The rows `` | `key` | `default` | ... `` of the page's tables, each default parsed as TOML.
fn documented_keys(text: &str) -> (BTreeMap<String, toml::Value>, Vec<String>) {
    let mut keys = BTreeMap::new();
    let mut twice = Vec::new();
    for line in text.lines() {
        let cells: Vec<&str> = line.split(" | ").collect();
        if cells.len() < 3 {
            continue;
        }
        let (Some(key), Some(default)) = (
            cells[0]
                .strip_prefix("| `")
                .and_then(|k| k.strip_suffix('`')),
            cells[1].strip_prefix('`').and_then(|d| d.strip_suffix('`')),
        ) else {
            continue;
        };
        let is_key = key.contains('.')
            && key
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '.');
        if !is_key {
            continue; // a table of modes, sections or terms, not of keys
        }
        let value: toml::Table = format!("v = {default}")
            .parse()
            .unwrap_or_else(|e| panic!("{key}: default `{default}` is not TOML: {e}"));
        if keys.insert(key.to_string(), value["v"].clone()).is_some() {
            twice.push(key.to_string());
        }
    }
    (keys, twice)
}

#[test]
fn the_configuration_page_lists_every_key_of_both_files_with_its_default() {
    let page = std::fs::read_to_string(root().join("docs/configuration.md")).unwrap();
    let (documented, twice) = documented_keys(&page);
    assert!(twice.is_empty(), "documented twice: {twice:?}");

    let mut shipped = file_keys("bridge/config/default.toml", "");
    let planner = file_keys("examples/planner.toml", "planner");
    assert_eq!(shipped.get("planner.mode"), planner.get("planner.mode"));
    shipped.extend(planner);
    assert!(shipped.len() > 150, "only {} keys", shipped.len());

    let missing: Vec<&String> = shipped
        .keys()
        .filter(|k| !documented.contains_key(*k))
        .collect();
    let unknown: Vec<&String> = documented
        .keys()
        .filter(|k| !shipped.contains_key(*k))
        .collect();
    let wrong: Vec<String> = shipped
        .iter()
        .filter_map(|(k, v)| {
            let d = documented.get(k)?;
            (d != v).then(|| format!("{k}: documented {d}, default {v}"))
        })
        .collect();
    assert!(missing.is_empty(), "keys not documented: {missing:?}");
    assert!(
        unknown.is_empty(),
        "documented keys no file has: {unknown:?}"
    );
    assert!(
        wrong.is_empty(),
        "documented defaults differ:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn key_rows_are_read_as_the_page_writes_them() {
    let (keys, twice) = documented_keys(
        "| key | default | meaning |\n\
         |---|---|---|\n\
         | `a.b` | `[0.6, 1.0]` | rows |\n\
         | `a.c` | `\"x\"` | a \\| b |\n\
         | `full` | yes | a mode |\n\
         | `[cost.*]` | `planner::cost` | a section |\n\
         | `a.b` | `1` | again |\n",
    );
    assert_eq!(keys.len(), 2);
    assert_eq!(keys["a.b"], toml::Value::Integer(1));
    assert_eq!(keys["a.c"], toml::Value::String("x".into()));
    assert_eq!(twice, ["a.b"]);
}
