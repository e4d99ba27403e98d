//! The seven luring scenarios (paper IV-A) and their success criteria (V-C). A scenario is parsed once, at
//! the edge (a command line, a log's markers, a config's keys), into [`Scenario`]; past the edge no code
//! compares scenario names.

pub mod success;

pub use success::{FailureKind, Outcome, success, success_reference};

use serde::{Deserialize, Serialize};

/// One scenario. Written (logs, JSON, TOML keys, the command line) by its kebab-case name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Scenario {
    Stop,
    GoThere,
    ComeHere,
    FollowMe,
    ComeAround,
    JumpOver,
    Zigzag,
}

impl Scenario {
    /// Every scenario, in the paper's order.
    pub const ALL: [Scenario; 7] = [
        Scenario::Stop,
        Scenario::GoThere,
        Scenario::ComeHere,
        Scenario::FollowMe,
        Scenario::ComeAround,
        Scenario::JumpOver,
        Scenario::Zigzag,
    ];

    /// The name logs, reports and the command line use.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Stop => "stop",
            Scenario::GoThere => "go-there",
            Scenario::ComeHere => "come-here",
            Scenario::FollowMe => "follow-me",
            Scenario::ComeAround => "come-around",
            Scenario::JumpOver => "jump-over",
            Scenario::Zigzag => "zigzag",
        }
    }

    /// Its place in [`Scenario::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The seven names, comma-separated (for messages).
    pub fn names() -> String {
        Scenario::ALL.map(Scenario::name).join(", ")
    }
}

impl std::fmt::Display for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A name that is not a scenario.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not a scenario (one of stop, go-there, come-here, follow-me, come-around, jump-over, zigzag)")]
pub struct UnknownScenario(pub String);

impl std::str::FromStr for Scenario {
    type Err = UnknownScenario;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scenario::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| UnknownScenario(s.to_string()))
    }
}

/// Scenarios asked for on a command line: one name, or `all`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScenarioChoice {
    All,
    One(Scenario),
}

impl ScenarioChoice {
    pub fn scenarios(self) -> Vec<Scenario> {
        match self {
            ScenarioChoice::All => Scenario::ALL.to_vec(),
            ScenarioChoice::One(s) => vec![s],
        }
    }
}

impl std::str::FromStr for ScenarioChoice {
    type Err = UnknownScenario;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "all" { Ok(ScenarioChoice::All) } else { s.parse().map(ScenarioChoice::One) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_text_serde_and_the_order() {
        for (i, s) in Scenario::ALL.into_iter().enumerate() {
            assert_eq!(s.index(), i);
            assert_eq!(s.name().parse::<Scenario>(), Ok(s));
            assert_eq!(serde_json::to_string(&s).unwrap(), format!("\"{}\"", s.name()));
            let back: Scenario = serde_json::from_str(&format!("\"{s}\"")).unwrap();
            assert_eq!(back, s);
            let v = <Scenario as clap::ValueEnum>::to_possible_value(&s).unwrap();
            assert_eq!(v.get_name(), s.name());
        }
        let e = "jumpover".parse::<Scenario>().unwrap_err().to_string();
        assert!(e.contains("`jumpover`") && e.contains(&Scenario::names()), "{e}");
        assert_eq!("all".parse::<ScenarioChoice>().unwrap().scenarios().len(), 7);
        assert_eq!("zigzag".parse::<ScenarioChoice>(), Ok(ScenarioChoice::One(Scenario::Zigzag)));
        assert!("swim".parse::<ScenarioChoice>().is_err());
    }
}
