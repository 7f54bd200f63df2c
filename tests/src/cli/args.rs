//! Command-line values shared by the `semgeonav-hil` subcommands, each an enumeration that
//! clap parses and lists in `--help`: the generated scenarios (`eval`, `sim`, `sim-robot`,
//! `mock-go2`) and `eval`'s `--method`. The planner modes themselves come from
//! [`semgeonav_bridge::cli::mode_parser`]'s vocabulary, [`Mode::ALL`].

use clap::ValueEnum;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use semgeonav_core::Mode;
use semgeonav_hil::sim::scenario::Scenario;

/// The generated scenarios (`--scenario`); a world file comes with `--world`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScenarioName {
    /// Obstacle-free.
    Free,
    /// One static obstacle.
    Single,
    /// Several static obstacles.
    Multi,
}

impl From<ScenarioName> for Scenario {
    fn from(s: ScenarioName) -> Self {
        match s {
            ScenarioName::Free => Scenario::Free,
            ScenarioName::Single => Scenario::Single,
            ScenarioName::Multi => Scenario::Multi,
        }
    }
}

/// `--method`: one planner mode, or all of them side by side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Methods {
    /// Every mode of [`Mode::ALL`], in that order.
    All,
    /// One mode.
    One(Mode),
}

impl Methods {
    /// The modes to evaluate.
    pub fn modes(self) -> Vec<Mode> {
        match self {
            Methods::All => Mode::ALL.to_vec(),
            Methods::One(m) => vec![m],
        }
    }
}

/// `--method`: a planner mode by name, or `all`.
pub fn methods_parser() -> impl TypedValueParser<Value = Methods> {
    PossibleValuesParser::new(Mode::ALL.map(Mode::name).into_iter().chain(["all"])).try_map(|s| {
        match s.as_str() {
            "all" => Ok(Methods::All),
            name => name.parse::<Mode>().map(Methods::One),
        }
    })
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Args {
        #[arg(long, value_enum)]
        scenario: Option<ScenarioName>,
        #[arg(long, value_parser = methods_parser(), default_value = "all")]
        method: Methods,
    }

    #[test]
    fn scenarios_and_methods_parse_by_name_and_others_are_refused_with_the_list() {
        let a = Args::try_parse_from(["x", "--scenario", "single", "--method", "ttc"]).unwrap();
        assert_eq!(a.scenario.map(Scenario::from), Some(Scenario::Single));
        assert_eq!(a.method, Methods::One(Mode::Ttc));
        assert_eq!(a.method.modes(), [Mode::Ttc]);
        let a = Args::try_parse_from(["x"]).unwrap();
        assert_eq!(a.method, Methods::All);
        assert_eq!(a.method.modes(), Mode::ALL);
        let e = Args::try_parse_from(["x", "--method", "fast"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("fast") && e.contains("gradient") && e.contains("all"),
            "{e}"
        );
        let e = Args::try_parse_from(["x", "--scenario", "w.toml"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("free") && e.contains("multi"), "{e}");
    }
}
