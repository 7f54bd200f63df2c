//! Command-line value parsers shared by the binaries, so an enumeration is parsed once and
//! `--help` lists its values.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use semgeonav_core::Mode;

/// `--mode`: one of the planner modes (`full`, `gradient`, `ttc`, `apf`, `raw`).
pub fn mode_parser() -> impl TypedValueParser<Value = Mode> {
    PossibleValuesParser::new(Mode::ALL.map(Mode::name)).try_map(|s| s.parse::<Mode>())
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Args {
        #[arg(long, value_parser = mode_parser())]
        mode: Option<Mode>,
    }

    #[test]
    fn modes_parse_by_name_and_others_are_refused_with_the_list() {
        let a = Args::try_parse_from(["x", "--mode", "apf"]).unwrap();
        assert_eq!(a.mode, Some(Mode::Apf));
        let e = Args::try_parse_from(["x", "--mode", "fast"]).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("full") && text.contains("raw"), "{text}");
    }
}
