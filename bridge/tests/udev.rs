//! Syntax and content checks of `udev/99-semgeonav.rules` (udevadm cannot run in the test
//! environment: no udev daemon, no devices).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

#[derive(Debug)]
struct Token {
    key: String,
    attr: Option<String>,
    op: String,
    value: String,
}

const MATCH_KEYS: [&str; 9] = [
    "ACTION",
    "SUBSYSTEM",
    "SUBSYSTEMS",
    "KERNEL",
    "KERNELS",
    "ATTRS",
    "DRIVERS",
    "TEST",
    "ENV",
];
const ASSIGN_KEYS: [&str; 7] = ["SYMLINK", "MODE", "GROUP", "OWNER", "TAG", "RUN", "ENV"];

/// Splits one rule into `KEY{attr}OP"value"` tokens, refusing anything else.
fn parse_rule(line: &str, n: usize) -> Vec<Token> {
    let mut tokens = Vec::new();
    let mut rest = line.trim();
    while !rest.is_empty() {
        let key_end = rest
            .find(|c: char| !(c.is_ascii_uppercase() || c == '_'))
            .unwrap_or_else(|| panic!("line {n}: no operator in {rest:?}"));
        let key = rest[..key_end].to_owned();
        assert!(!key.is_empty(), "line {n}: expected a key at {rest:?}");
        rest = &rest[key_end..];
        let mut attr = None;
        if let Some(r) = rest.strip_prefix('{') {
            let close = r
                .find('}')
                .unwrap_or_else(|| panic!("line {n}: unclosed {{"));
            attr = Some(r[..close].to_owned());
            rest = &r[close + 1..];
        }
        let op = ["==", "!=", "+=", "-=", ":=", "="]
            .into_iter()
            .find(|op| rest.starts_with(op))
            .unwrap_or_else(|| panic!("line {n}: bad operator at {rest:?}"));
        rest = &rest[op.len()..];
        let r = rest
            .strip_prefix('"')
            .unwrap_or_else(|| panic!("line {n}: value of {key} is not quoted"));
        let close = r
            .find('"')
            .unwrap_or_else(|| panic!("line {n}: unclosed quote"));
        let value = r[..close].to_owned();
        rest = r[close + 1..].trim_start();
        if let Some(r) = rest.strip_prefix(',') {
            rest = r.trim_start();
            assert!(!rest.is_empty(), "line {n}: trailing comma");
        } else {
            assert!(rest.is_empty(), "line {n}: expected ',' at {rest:?}");
        }
        let is_match = op == "==" || op == "!=";
        if is_match {
            assert!(
                MATCH_KEYS.contains(&key.as_str()) || key == "ATTR",
                "line {n}: {key} cannot be matched"
            );
        } else {
            assert!(
                ASSIGN_KEYS.contains(&key.as_str()) || key == "ATTR",
                "line {n}: {key} cannot be assigned"
            );
        }
        if matches!(key.as_str(), "ATTR" | "ATTRS") {
            assert!(attr.is_some(), "line {n}: {key} needs {{attribute}}");
        }
        tokens.push(Token {
            key,
            attr,
            op: op.to_owned(),
            value,
        });
    }
    tokens
}

fn rules() -> Vec<(usize, Vec<Token>)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../udev/99-semgeonav.rules");
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(n, l)| (n, parse_rule(l, n)))
        .collect()
}

fn value<'a>(rule: &'a [Token], key: &str, attr: Option<&str>) -> Option<&'a str> {
    rule.iter()
        .find(|t| t.key == key && t.attr.as_deref() == attr)
        .map(|t| t.value.as_str())
}

#[test]
fn every_rule_parses_and_matches_on_vendor_and_product() {
    let rules = rules();
    assert!(rules.len() >= 10);
    for (n, rule) in &rules {
        let matches = rule.iter().filter(|t| t.op == "==" || t.op == "!=").count();
        let assigns = rule.len() - matches;
        assert!(matches >= 2 && assigns >= 1, "line {n}: {rule:?}");
        let vendor =
            value(rule, "ATTRS", Some("idVendor")).or(value(rule, "ATTR", Some("idVendor")));
        let product =
            value(rule, "ATTRS", Some("idProduct")).or(value(rule, "ATTR", Some("idProduct")));
        for id in [vendor, product] {
            let id = id.unwrap_or_else(|| panic!("line {n}: no vendor / product match"));
            assert!(
                id.len() == 4
                    && id
                        .chars()
                        .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()),
                "line {n}: USB ids are 4 lower-case hex digits: {id}"
            );
        }
        if let Some(mode) = value(rule, "MODE", None) {
            assert!(
                mode.len() == 4 && mode.chars().all(|c| ('0'..='7').contains(&c)),
                "line {n}: MODE {mode}"
            );
            assert!(
                value(rule, "GROUP", None).is_some(),
                "line {n}: MODE without GROUP"
            );
        }
    }
}

#[test]
fn the_estop_is_matched_by_serial_and_gets_its_stable_name() {
    let rules = rules();
    let estop: Vec<_> = rules
        .iter()
        .filter(|(_, r)| value(r, "SYMLINK", None) == Some("semgeonav-estop"))
        .collect();
    assert!(estop.len() >= 2, "FTDI and CP210x");
    for (n, r) in estop {
        assert_eq!(value(r, "SUBSYSTEM", None), Some("tty"), "line {n}");
        assert!(
            value(r, "ATTRS", Some("serial")).is_some(),
            "line {n}: by serial"
        );
        assert_eq!(value(r, "GROUP", None), Some("dialout"), "line {n}");
        assert_eq!(value(r, "MODE", None), Some("0660"), "line {n}");
        let op = r.iter().find(|t| t.key == "SYMLINK").unwrap().op.as_str();
        assert_eq!(op, "+=", "line {n}: SYMLINK adds a name");
    }
    // The bridge's default device is this name.
    let cfg = semgeonav_bridge::transport::estop::EstopConfig::default();
    assert_eq!(cfg.device, "/dev/semgeonav-estop");
}

#[test]
fn the_realsense_cameras_are_covered() {
    let rules = rules();
    for id in ["0ad3", "0b07", "0b3a", "0b5c"] {
        let usb = rules.iter().any(|(_, r)| {
            value(r, "SUBSYSTEM", None) == Some("usb")
                && value(r, "ATTR", Some("idVendor")) == Some("8086")
                && value(r, "ATTR", Some("idProduct")) == Some(id)
                && value(r, "GROUP", None) == Some("plugdev")
        });
        let v4l = rules.iter().any(|(_, r)| {
            value(r, "SUBSYSTEM", None) == Some("video4linux")
                && value(r, "ATTRS", Some("idProduct")) == Some(id)
        });
        assert!(usb && v4l, "8086:{id}");
    }
}

#[test]
fn the_parser_refuses_broken_rules() {
    for bad in [
        r#"SUBSYSTEM=="tty", MODE=0660"#,
        r#"SUBSYSTEM=="tty" MODE="0660""#,
        r#"SUBSYSTEM=="tty", MODE=~"0660""#,
        r#"ATTRS=="x", MODE="0660""#,
        r#"SYMLINK=="x", MODE="0660""#,
        r#"SUBSYSTEM=="tty", MODE="0660","#,
    ] {
        let r = std::panic::catch_unwind(|| parse_rule(bad, 1));
        assert!(r.is_err(), "accepted {bad}");
    }
}
